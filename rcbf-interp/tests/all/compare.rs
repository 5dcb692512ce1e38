//! The interpreted model against the compiled one, method by method: point values and enclosures equal to the
//! bit at random states, parameters and boxes; the state-box methods equal to the compiled ones to the bit,
//! containing every sampled point value, and at a degenerate box equal to the point-state methods.

use crate::common::*;
use rcbf::{BoundForm, Bounding, Interval, Model, ParamBoxes};
use rcbf_interp::InterpretedModel;
use rcbf_models::rng::Rng;

/// What one comparison exercised (so that a test can require that its draws reached the paths it is about).
#[derive(Debug, Default)]
pub(crate) struct Counts {
    /// Enclosure calls compared.
    pub(crate) enclosures: usize,
    /// Of those, enclosures whose tightened q or L_g h differ from the natural enclosure (the forms ran and
    /// did something).
    pub(crate) tightened: usize,
    /// Point values checked against a state-box enclosure.
    pub(crate) contained: usize,
    /// State-box calls compared with the compiled state-box methods.
    pub(crate) compiled_box: usize,
}

/// Names, dimensions, declared boxes and options.
fn compare_description(a: &InterpretedModel, b: &dyn Model) {
    assert_eq!(a.name(), b.name());
    assert_eq!(a.state_names(), b.state_names());
    assert_eq!(a.input_names(), b.input_names());
    assert_eq!(a.param_names(), b.param_names());
    assert_eq!(a.barrier_names(), b.barrier_names());
    assert_eq!(a.has_lyapunov(), b.has_lyapunov());
    assert_same_iv("input box", a.default_input_box(), b.default_input_box());
    assert_same_iv("param box", a.default_param_box(), b.default_param_box());
    assert_same_iv("rate box", a.default_rate_box(), b.default_rate_box());
    assert_eq!(a.default_region().is_some(), b.default_region().is_some());
    if let (Some(ra), Some(rb)) = (a.default_region(), b.default_region()) {
        assert_same_iv("region", ra, rb);
    }
    assert!(a.has_state_box());
    for i in 0..b.n_barrier() + 1 {
        assert_eq!(a.barrier_method(i), b.barrier_method(i), "barrier {i}");
        assert_eq!(a.barrier_bounding(i), b.barrier_bounding(i), "barrier {i}");
    }
}

/// The point methods at (x, θ, θ̇).
fn compare_points(a: &InterpretedModel, b: &dyn Model, x: &[f64], th: &[f64], thd: &[f64]) {
    let (n, m, p) = (b.n_state(), b.n_input(), b.n_param());
    let (mut fa, mut fb) = (vec![0.0; n], vec![0.0; n]);
    a.f(x, th, &mut fa);
    b.f(x, th, &mut fb);
    assert_same("f", &fa, &fb);
    let (mut ga, mut gb) = (vec![0.0; n * m], vec![0.0; n * m]);
    a.g(x, th, &mut ga);
    b.g(x, th, &mut gb);
    assert_same("g", &ga, &gb);
    let (mut ca, mut cb) = (vec![0.0; m * m], vec![0.0; m * m]);
    assert_eq!(a.cost(x, &mut ca), b.cost(x, &mut cb));
    assert_same("cost", &ca, &cb);
    for i in 0..b.n_barrier() {
        assert!(same(a.barrier(i, x, th), b.barrier(i, x, th)), "h_{i}");
        let (mut la, mut lb) = (vec![0.0; m], vec![0.0; m]);
        let (mut da, mut db) = (vec![0.0; p], vec![0.0; p]);
        let pa = a.barrier_point(i, x, th, thd, &mut la, &mut da);
        let pb = b.barrier_point(i, x, th, thd, &mut lb, &mut db);
        let fields =
            |q: rcbf::BarrierPoint| [q.h, q.alpha_h, q.lf_h, q.lf_h_alpha, q.rate_term, q.q];
        assert_same("barrier_point", &fields(pa), &fields(pb));
        assert_same("L_g h", &la, &lb);
        assert_same("dh/dθ", &da, &db);
        let mut sa = [vec![0.0; p], vec![0.0; p * m], vec![0.0; p], vec![0.0; m]];
        let mut sb = sa.clone();
        let [pha, rha, psa, taa] = &mut sa;
        let [phb, rhb, psb, tab] = &mut sb;
        let (ra, rb) = (
            a.barrier_affine(i, x, pha, rha, psa, taa),
            b.barrier_affine(i, x, phb, rhb, psb, tab),
        );
        assert_eq!(ra.is_some(), rb.is_some());
        if let (Some(ra), Some(rb)) = (ra, rb) {
            assert!(same(ra, rb), "σ");
        }
        for (k, (u, v)) in sa.iter().zip(&sb).enumerate() {
            assert_same(&format!("split piece {k}"), u, v);
        }
    }
    let mut sa = [vec![0.0; p], vec![0.0; p * m], vec![0.0; m]];
    let mut sb = sa.clone();
    let [pha, rha, taa] = &mut sa;
    let [phb, rhb, tab] = &mut sb;
    let (ra, rb) = (
        a.lyapunov_affine(x, pha, rha, taa),
        b.lyapunov_affine(x, phb, rhb, tab),
    );
    assert_eq!(ra.is_some(), rb.is_some());
    if let (Some(ra), Some(rb)) = (ra, rb) {
        assert!(same(ra, rb), "σ_V");
    }
    for (k, (u, v)) in sa.iter().zip(&sb).enumerate() {
        assert_same(&format!("V split piece {k}"), u, v);
    }
    let (va, vb) = (a.lyapunov(x, th), b.lyapunov(x, th));
    assert_eq!(va.is_some(), vb.is_some());
    if let (Some(va), Some(vb)) = (va, vb) {
        assert!(same(va, vb), "V");
    }
    let (mut la, mut lb) = (vec![0.0; m], vec![0.0; m]);
    let (pa, pb) = (
        a.lyapunov_point(x, th, &mut la),
        b.lyapunov_point(x, th, &mut lb),
    );
    assert_eq!(pa.is_some(), pb.is_some());
    if let (Some(pa), Some(pb)) = (pa, pb) {
        assert_same(
            "lyapunov_point",
            &[pa.v, pa.alpha_v, pa.lf_v, pa.lf_v_alpha],
            &[pb.v, pb.alpha_v, pb.lf_v, pb.lf_v_alpha],
        );
        assert_same("L_g V", &la, &lb);
    }
}

/// The enclosure methods at x over (Θ, Θ_d), every form, joint and separate.
fn compare_enclosures(
    a: &InterpretedModel,
    b: &dyn Model,
    x: &[f64],
    boxes: ParamBoxes<'_>,
    counts: &mut Counts,
) {
    let (m, p) = (b.n_input(), b.n_param());
    for i in 0..b.n_barrier() {
        // The natural enclosures, joint and separate.
        let mut natural: [Option<(Interval, Vec<Interval>)>; 2] = [None, None];
        for form in BoundForm::ALL {
            for joint in [true, false] {
                let bounding = Bounding { form, joint };
                let (mut la, mut lb) = (vec![Interval::ZERO; m], vec![Interval::ZERO; m]);
                let (mut da, mut db) = (vec![Interval::ZERO; p], vec![Interval::ZERO; p]);
                let ea = a.barrier_enclosure(i, x, boxes, bounding, &mut la, &mut da);
                let eb = b.barrier_enclosure(i, x, boxes, bounding, &mut lb, &mut db);
                let what = format!("barrier {i} {bounding:?} at x = {x:?}, {boxes:?}");
                let fields = |e: rcbf::BarrierEnclosure| {
                    [e.h, e.alpha_h, e.lf_h, e.lf_h_alpha, e.rate_term, e.q]
                };
                assert_same_iv(&format!("enclosure, {what}"), &fields(ea), &fields(eb));
                assert_same_iv(&format!("L_g h, {what}"), &la, &lb);
                assert_same_iv(&format!("dh/dθ, {what}"), &da, &db);
                let mut lr = vec![Interval::ZERO; m];
                let qa = a.barrier_row(i, x, boxes, bounding, &mut lr);
                let qb = b.barrier_row(i, x, boxes, bounding, &mut lb);
                assert!(same_iv(qa, qb), "row q: {qa:?} vs {qb:?}, {what}");
                assert_same_iv(&format!("row L_g h, {what}"), &lr, &lb);
                // The row and the enclosure agree (both are the generated ones).
                assert!(same_iv(qa, ea.q), "row vs enclosure, {what}");
                counts.enclosures += 1;
                let slot = &mut natural[usize::from(joint)];
                if form == BoundForm::Natural {
                    *slot = Some((ea.q, la.clone()));
                } else if let Some((nq, nl)) = slot {
                    if !same_iv(*nq, ea.q) || nl.iter().zip(&la).any(|(u, v)| !same_iv(*u, *v)) {
                        counts.tightened += 1;
                    }
                }
            }
        }
    }
    let (mut la, mut lb) = (vec![Interval::ZERO; m], vec![Interval::ZERO; m]);
    let (ea, eb) = (
        a.lyapunov_enclosure(x, boxes.theta, &mut la),
        b.lyapunov_enclosure(x, boxes.theta, &mut lb),
    );
    assert_eq!(ea.is_some(), eb.is_some());
    if let (Some(ea), Some(eb)) = (ea, eb) {
        assert_same_iv(
            "lyapunov_enclosure",
            &[ea.v, ea.alpha_v, ea.lf_v, ea.lf_v_alpha],
            &[eb.v, eb.alpha_v, eb.lf_v, eb.lf_v_alpha],
        );
        assert_same_iv("L_g V enclosure", &la, &lb);
    }
}

/// Every state-box enclosure of a model over X × (Θ, Θ_d): f, g, each h, each barrier's row for every
/// bounding, and each affine split.
struct BoxEnclosures {
    f: Vec<Interval>,
    g: Vec<Interval>,
    h: Vec<Interval>,
    /// Per barrier and bounding: q and L_g h.
    rows: Vec<(Interval, Vec<Interval>)>,
    /// Per barrier: σ and φ, ρ, ψ, τ.
    splits: Vec<Option<(Interval, [Vec<Interval>; 4])>>,
}

fn boundings() -> impl Iterator<Item = Bounding> {
    BoundForm::ALL
        .into_iter()
        .flat_map(|form| [true, false].map(|joint| Bounding { form, joint }))
}

fn box_enclosures(model: &dyn Model, xb: &[Interval], boxes: ParamBoxes<'_>) -> BoxEnclosures {
    let (n, m, p) = (model.n_state(), model.n_input(), model.n_param());
    let mut f = vec![Interval::ZERO; n];
    model.f_box(xb, boxes.theta, &mut f);
    let mut g = vec![Interval::ZERO; n * m];
    model.g_box(xb, boxes.theta, &mut g);
    let mut h = Vec::new();
    let mut rows = Vec::new();
    let mut splits = Vec::new();
    for i in 0..model.n_barrier() {
        h.push(model.barrier_box(i, xb, boxes.theta));
        for bounding in boundings() {
            let mut lg = vec![Interval::ZERO; m];
            let q = model.barrier_row_box(i, xb, boxes, bounding, &mut lg);
            rows.push((q, lg));
        }
        let mut s = [
            vec![Interval::ZERO; p],
            vec![Interval::ZERO; p * m],
            vec![Interval::ZERO; p],
            vec![Interval::ZERO; m],
        ];
        let [phi, rho, psi, tau] = &mut s;
        splits.push(
            model
                .barrier_affine_box(i, xb, phi, rho, psi, tau)
                .map(|sigma| (sigma, s)),
        );
    }
    BoxEnclosures {
        f,
        g,
        h,
        rows,
        splits,
    }
}

fn assert_same_boxes(what: &str, a: &BoxEnclosures, b: &BoxEnclosures) {
    assert_same_iv(&format!("f_box, {what}"), &a.f, &b.f);
    assert_same_iv(&format!("g_box, {what}"), &a.g, &b.g);
    assert_same_iv(&format!("barrier_box, {what}"), &a.h, &b.h);
    for (k, (ra, rb)) in a.rows.iter().zip(&b.rows).enumerate() {
        assert!(
            same_iv(ra.0, rb.0),
            "row_box {k} q: {:?} vs {:?}, {what}",
            ra.0,
            rb.0
        );
        assert_same_iv(&format!("row_box {k} L_g h, {what}"), &ra.1, &rb.1);
    }
    for (sa, sb) in a.splits.iter().zip(&b.splits) {
        assert_eq!(sa.is_some(), sb.is_some());
        if let (Some(sa), Some(sb)) = (sa, sb) {
            assert!(same_iv(sa.0, sb.0), "σ box, {what}");
            for (u, v) in sa.1.iter().zip(&sb.1) {
                assert_same_iv(&format!("split box, {what}"), u, v);
            }
        }
    }
}

/// The state-box methods over X: the compiled ones to the bit; every sampled point value inside; at a
/// degenerate X, the point-state enclosures.
fn check_boxes(
    rng: &mut Rng,
    a: &InterpretedModel,
    b: &dyn Model,
    xb: &[Interval],
    boxes: ParamBoxes<'_>,
    counts: &mut Counts,
) {
    let (n, m, p) = (b.n_state(), b.n_input(), b.n_param());
    let what = format!("X = {xb:?}, {boxes:?}");
    let ea = box_enclosures(a, xb, boxes);
    assert!(
        b.has_state_box(),
        "rcbf_model! generates the state-box methods"
    );
    assert_same_boxes(&what, &ea, &box_enclosures(b, xb, boxes));
    counts.compiled_box += 1;
    let thetas = points_in(rng, boxes.theta, 3);
    let mut thd = vec![0.0; p];
    for x in points_in(rng, xb, 6) {
        for _ in 0..4 {
            let th = &thetas[rng.below(thetas.len())];
            draw(rng, boxes.theta_dot, &mut thd);
            let at = format!("x = {x:?}, θ = {th:?}, θ̇ = {thd:?}, {what}");
            let mut f = vec![0.0; n];
            a.f(&x, th, &mut f);
            for (k, (v, e)) in f.iter().zip(&ea.f).enumerate() {
                assert!(e.contains(*v), "f[{k}] = {v:e} outside {e:?} at {at}");
            }
            let mut g = vec![0.0; n * m];
            a.g(&x, th, &mut g);
            for (k, (v, e)) in g.iter().zip(&ea.g).enumerate() {
                assert!(e.contains(*v), "g[{k}] = {v:e} outside {e:?} at {at}");
            }
            let mut rows = ea.rows.iter();
            for i in 0..b.n_barrier() {
                let h = a.barrier(i, &x, th);
                assert!(
                    ea.h[i].contains(h),
                    "h_{i} = {h:e} outside {:?} at {at}",
                    ea.h[i]
                );
                let (mut lg, mut dh) = (vec![0.0; m], vec![0.0; p]);
                let pt = a.barrier_point(i, &x, th, &thd, &mut lg, &mut dh);
                for bounding in boundings() {
                    let (q, lgi) = rows.next().expect("a row per bounding");
                    assert!(
                        q.contains(pt.q),
                        "q_{i} = {:e} outside {q:?} with {bounding:?} at {at}",
                        pt.q
                    );
                    for (k, (v, e)) in lg.iter().zip(lgi).enumerate() {
                        assert!(
                            e.contains(*v),
                            "L_g h_{i}[{k}] = {v:e} outside {e:?} with {bounding:?} at {at}"
                        );
                    }
                    counts.contained += 1;
                }
                if let Some((sigma, pieces)) = &ea.splits[i] {
                    let mut s = [vec![0.0; p], vec![0.0; p * m], vec![0.0; p], vec![0.0; m]];
                    let [phi, rho, psi, tau] = &mut s;
                    let sp = a
                        .barrier_affine(i, &x, phi, rho, psi, tau)
                        .expect("a split");
                    assert!(
                        sigma.contains(sp),
                        "σ_{i} = {sp:e} outside {sigma:?} at {at}"
                    );
                    for (u, e) in s.iter().zip(pieces) {
                        for (v, e) in u.iter().zip(e) {
                            assert!(e.contains(*v), "split piece {v:e} outside {e:?} at {at}");
                        }
                    }
                }
            }
        }
    }
    // A degenerate box is the measured state: the point-state enclosures, to the bit.
    let mut x = vec![0.0; n];
    draw(rng, xb, &mut x);
    let point: Vec<Interval> = x.iter().map(|&v| Interval::point(v)).collect();
    let ep = box_enclosures(a, &point, boxes);
    let mut rows = ep.rows.iter();
    for i in 0..b.n_barrier() {
        let mut lg = vec![Interval::ZERO; m];
        let mut dh = vec![Interval::ZERO; p];
        for bounding in boundings() {
            let (q, lgb) = rows.next().expect("a row per bounding");
            let qp = a.barrier_row(i, &x, boxes, bounding, &mut lg);
            assert!(
                same_iv(*q, qp),
                "row_box at [x, x] {q:?} vs row {qp:?}, x = {x:?}"
            );
            assert_same_iv("row_box L_g h at [x, x]", lgb, &lg);
        }
        let e = a.barrier_enclosure(i, &x, boxes, Bounding::default(), &mut lg, &mut dh);
        assert!(same_iv(ep.h[i], e.h), "barrier_box at [x, x]");
    }
}

/// Compare `a` with `b` at `draws` random states of `state_box` with random parameters and sub-boxes.
pub(crate) fn compare(
    a: &InterpretedModel,
    b: &dyn Model,
    state_box: &[Interval],
    draws: usize,
    seed: u64,
) -> Counts {
    compare_description(a, b);
    let (n, p) = (b.n_state(), b.n_param());
    let mut rng = Rng::new(seed);
    let mut counts = Counts::default();
    let (mut x, mut th, mut thd) = (vec![0.0; n], vec![0.0; p], vec![0.0; p]);
    let (pbox, rbox) = (b.default_param_box(), b.default_rate_box());
    for draw_no in 0..draws {
        draw(&mut rng, state_box, &mut x);
        draw(&mut rng, pbox, &mut th);
        draw(&mut rng, rbox, &mut thd);
        compare_points(a, b, &x, &th, &thd);
        let (tb, rb) = if draw_no % 3 == 0 {
            (pbox.to_vec(), rbox.to_vec())
        } else {
            (sub_box(&mut rng, pbox, &th), sub_box(&mut rng, rbox, &thd))
        };
        let boxes = ParamBoxes::new(&tb, &rb);
        compare_enclosures(a, b, &x, boxes, &mut counts);
        if draw_no % 4 == 0 {
            let xb = sub_box(&mut rng, state_box, &x);
            check_boxes(&mut rng, a, b, &xb, boxes, &mut counts);
        }
    }
    counts
}
