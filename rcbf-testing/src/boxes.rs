//! Over a state box: `barrier_row_box` by every `Bounding`, `barrier_box`, `barrier_affine_box`, `f_box` and
//! `g_box` against the point values at the points of X × Θ × Θ_d (or of X alone for the affine split's
//! pieces), with no tolerance; and the affine split against ḣ + α(h).
//!
//! A state box X is a random box inside the configured states: per coordinate a width of 10^(−12u) of the
//! range (u uniform in [0, 1]), or 0 with probability 1/8, at a random place; so that boxes from nearly points
//! to the whole range are tried. Θ × Θ_d alternates between the configured boxes and a random sub-box.

use crate::compare::{bounding_label, boundings, box_text, Place, Sink};
use crate::config::Setup;
use crate::report::{Check, Failure, Line};
use crate::rng::Rng;
use crate::sample::{explore, Acc};
use crate::sound::{draw, param_boxes};
use rcbf_runtime::{BarrierMethod, BoundForm, Bounding, Interval, Model, ParamBoxes};

/// A random box inside `range` (module docs).
fn state_box(rng: &mut Rng, range: &[Interval]) -> Vec<Interval> {
    range
        .iter()
        .map(|r| {
            let w = if rng.below(8) == 0 {
                0.0
            } else {
                (r.hi - r.lo) * 10f64.powf(-12.0 * rng.unit())
            };
            let lo = (r.lo + (r.hi - r.lo - w) * rng.unit()).clamp(r.lo, r.hi);
            Interval::new(lo, (lo + w).min(r.hi))
        })
        .collect()
}

fn points(z: &[f64]) -> Vec<Interval> {
    z.iter().map(|&v| Interval::point(v)).collect()
}

/// The affine pieces over X: σ, φ, ρ, ψ, τ as one list.
fn affine_box<M: Model + ?Sized>(model: &M, i: usize, xb: &[Interval]) -> Option<Vec<Interval>> {
    let (m, p) = (model.n_input(), model.n_param());
    let (mut phi, mut rho, mut psi, mut tau) = (
        vec![Interval::ZERO; p],
        vec![Interval::ZERO; p * m],
        vec![Interval::ZERO; p],
        vec![Interval::ZERO; m],
    );
    let sigma = model.barrier_affine_box(i, xb, &mut phi, &mut rho, &mut psi, &mut tau)?;
    Some([vec![sigma], phi, rho, psi, tau].concat())
}

/// The names of the affine pieces, in the order of [`affine_box`].
fn affine_names<M: Model + ?Sized>(model: &M) -> Vec<String> {
    let (ts, us) = (model.param_names(), model.input_names());
    let mut v = vec!["sigma".to_string()];
    v.extend(ts.iter().map(|t| format!("phi[{t}]")));
    v.extend(
        ts.iter()
            .flat_map(|t| us.iter().map(move |u| format!("rho[{t}, {u}]"))),
    );
    v.extend(ts.iter().map(|t| format!("psi[{t}]")));
    v.extend(us.iter().map(|u| format!("tau[{u}]")));
    v
}

/// Barrier `i` over `boxes` random state boxes: q and L_g h by every bounding, h, and the affine pieces.
pub(crate) fn barrier<M: Model + ?Sized>(
    model: &M,
    i: usize,
    setup: &Setup,
    (boxes, per_box): (usize, usize),
    rng: &mut Rng,
    sink: &mut Sink,
) -> Vec<Line> {
    let (n, m, p) = (model.n_state(), model.n_input(), model.n_param());
    let b = model.barrier_names()[i];
    let bs = boundings();
    let forms: Vec<String> = bs.iter().map(|&b| bounding_label(b)).collect();
    let mut accs: Vec<Acc> = vec![Acc::new(
        Line::new(format!("{b}: q"), Check::StateBox),
        &forms,
    )];
    for u in model.input_names() {
        accs.push(Acc::new(
            Line::new(format!("{b}: L_g h[{u}]"), Check::StateBox),
            &forms,
        ));
    }
    accs.push(Acc::new(
        Line::new(format!("{b}: h"), Check::StateBox),
        &["natural".to_string()],
    ));
    let affine = model.barrier_method(i) == BarrierMethod::Affine;
    let pieces = affine_names(model);
    let mut aff = affine.then(|| {
        Acc::new(
            Line::new(format!("{b}: affine pieces"), Check::StateBox),
            &pieces,
        )
    });
    let (mut lg, mut dh) = (vec![0.0; m], vec![0.0; p]);
    let mut lgi = vec![Interval::ZERO; m];
    let (mut phi, mut rho, mut psi, mut tau) =
        (vec![0.0; p], vec![0.0; p * m], vec![0.0; p], vec![0.0; m]);
    for k in 0..boxes {
        let xb = state_box(rng, &setup.states);
        let (tb, rb) = param_boxes(setup, rng, k);
        let pb = ParamBoxes::new(&tb, &rb);
        let encl: Vec<Vec<Interval>> = bs
            .iter()
            .map(|&bd| {
                let q = model.barrier_row_box(i, &xb, pb, bd, &mut lgi);
                [&[q][..], &lgi].concat()
            })
            .collect();
        let h = model.barrier_box(i, &xb, &tb);
        let space: Vec<Interval> = [&xb[..], &tb[..], &rb[..]].concat();
        let mut eval = |z: &[f64], out: &mut [f64]| {
            let (x, th, thd) = (&z[..n], &z[n..n + p], &z[n + p..]);
            let pt = model.barrier_point(i, x, th, thd, &mut lg, &mut dh);
            out[0] = pt.q;
            out[1..=m].copy_from_slice(&lg);
            out[m + 1] = model.barrier(i, x, th);
        };
        let (seen, count) = explore(&space, m + 2, &mut eval, per_box, &[0], rng);
        let split = |z: &[f64]| (z[..n].to_vec(), z[n..n + p].to_vec(), z[n + p..].to_vec());
        let text = || {
            format!(
                "X = {}, Θ = {}, Θ_d = {}",
                box_text(&xb),
                box_text(&tb),
                box_text(&rb)
            )
        };
        let place = Place {
            split: &split,
            boxes: &text,
        };
        let mut lg2 = vec![Interval::ZERO; m];
        for (j, acc) in accs.iter_mut().enumerate() {
            acc.line.points += count;
            acc.line.boxes += 1;
            let mut nat = |z: &[f64]| {
                let (x, th, thd) = (points(&z[..n]), points(&z[n..n + p]), points(&z[n + p..]));
                if j == m + 1 {
                    return model.barrier_box(i, &x, &th);
                }
                let nb = Bounding {
                    form: BoundForm::Natural,
                    joint: true,
                };
                let q = model.barrier_row_box(i, &x, ParamBoxes::new(&th, &thd), nb, &mut lg2);
                if j == 0 {
                    q
                } else {
                    lg2[j - 1]
                }
            };
            if j == m + 1 {
                sink.enclosure(acc, (Some(0), "barrier_box"), h, &seen[j], &place, &mut nat);
            } else {
                for (f, e) in encl.iter().enumerate() {
                    let label = format!("{}, barrier_row_box", forms[f]);
                    sink.enclosure(acc, (Some(f), &label), e[j], &seen[j], &place, &mut nat);
                }
            }
        }
        if let Some(acc) = aff.as_mut() {
            let Some(pieces_box) = affine_box(model, i, &xb) else {
                continue;
            };
            let mut eval = |x: &[f64], out: &mut [f64]| {
                let sigma = model
                    .barrier_affine(i, x, &mut phi, &mut rho, &mut psi, &mut tau)
                    .unwrap_or(f64::NAN);
                out[0] = sigma;
                let mut o = 1;
                for s in [&phi, &rho, &psi, &tau] {
                    out[o..o + s.len()].copy_from_slice(s);
                    o += s.len();
                }
            };
            let (seen, count) = explore(&xb, pieces.len(), &mut eval, per_box, &[], rng);
            acc.line.points += count;
            acc.line.boxes += 1;
            let split = |z: &[f64]| (z.to_vec(), Vec::new(), Vec::new());
            let text = || format!("X = {}", box_text(&xb));
            let place = Place {
                split: &split,
                boxes: &text,
            };
            for (j, e) in pieces_box.iter().enumerate() {
                let mut nat =
                    |z: &[f64]| affine_box(model, i, &points(z)).map_or(Interval::NAN, |v| v[j]);
                let label = format!("{}, barrier_affine_box", pieces[j]);
                sink.enclosure(acc, (Some(j), &label), *e, &seen[j], &place, &mut nat);
            }
        }
    }
    let mut lines: Vec<Line> = accs.into_iter().map(Acc::finish).collect();
    lines.extend(aff.map(Acc::finish));
    lines
}

/// f and g over `boxes` random state boxes and Θ.
pub(crate) fn dynamics<M: Model + ?Sized>(
    model: &M,
    setup: &Setup,
    (boxes, per_box): (usize, usize),
    rng: &mut Rng,
    sink: &mut Sink,
) -> Vec<Line> {
    let (n, m, p) = (model.n_state(), model.n_input(), model.n_param());
    let states = model.state_names();
    let fnames: Vec<String> = states.iter().map(|s| format!("f[{s}]")).collect();
    let gnames: Vec<String> = states
        .iter()
        .flat_map(|s| {
            model
                .input_names()
                .iter()
                .map(move |u| format!("g[{s}, {u}]"))
        })
        .collect();
    let mut fa = Acc::new(Line::new("f".to_string(), Check::StateBox), &fnames);
    let mut ga = Acc::new(Line::new("g".to_string(), Check::StateBox), &gnames);
    let (mut fi, mut gi) = (vec![Interval::ZERO; n], vec![Interval::ZERO; n * m]);
    for k in 0..boxes {
        let xb = state_box(rng, &setup.states);
        let (tb, _) = param_boxes(setup, rng, k);
        model.f_box(&xb, &tb, &mut fi);
        model.g_box(&xb, &tb, &mut gi);
        let space: Vec<Interval> = [&xb[..], &tb[..]].concat();
        let mut eval = |z: &[f64], out: &mut [f64]| {
            let (f, g) = out.split_at_mut(n);
            model.f(&z[..n], &z[n..], f);
            model.g(&z[..n], &z[n..], g);
        };
        let (seen, count) = explore(&space, n + n * m, &mut eval, per_box, &[], rng);
        let split = |z: &[f64]| (z[..n].to_vec(), z[n..].to_vec(), Vec::new());
        let text = || format!("X = {}, Θ = {}", box_text(&xb), box_text(&tb));
        let place = Place {
            split: &split,
            boxes: &text,
        };
        for acc in [&mut fa, &mut ga] {
            acc.line.points += count;
            acc.line.boxes += 1;
        }
        let nat_out = |z: &[f64]| {
            let (mut f, mut g) = (vec![Interval::ZERO; n], vec![Interval::ZERO; n * m]);
            model.f_box(&points(&z[..n]), &points(&z[n..]), &mut f);
            model.g_box(&points(&z[..n]), &points(&z[n..]), &mut g);
            [f, g].concat()
        };
        for j in 0..n + n * m {
            let (acc, e, f) = if j < n {
                (&mut fa, fi[j], j)
            } else {
                (&mut ga, gi[j - n], j - n)
            };
            let mut nat = |z: &[f64]| nat_out(z)[j];
            let label = if j < n { &fnames[f] } else { &gnames[f] };
            sink.enclosure(acc, (Some(f), label), e, &seen[j], &place, &mut nat);
        }
        let _ = p;
    }
    vec![fa.finish(), ga.finish()]
}

/// The affine split of barrier `i` (or of V, with `i = None`) against ḣ + α(h) = q + L_g h·u (V̇ + α_V(V) =
/// L_f V + α_V(V) + L_g V·u) at `points` random (x, θ, θ̇, u), tolerance 10⁻⁹·(1 + |direct| + Σ|terms|) with
/// the terms of the split's sum: both sides are sums of the same few products, each exact to an ulp of the
/// largest, evaluated in a different order and simplified separately; a wrong split is off by a whole term.
pub(crate) fn split<M: Model + ?Sized>(
    model: &M,
    i: Option<usize>,
    setup: &Setup,
    points: usize,
    rng: &mut Rng,
    sink: &mut Sink,
) -> Option<Line> {
    let (m, p) = (model.n_input(), model.n_param());
    let (mut phi, mut rho, mut psi, mut tau) =
        (vec![0.0; p], vec![0.0; p * m], vec![0.0; p], vec![0.0; m]);
    let (mut lg, mut dh) = (vec![0.0; m], vec![0.0; p]);
    let name = i.map_or("V".to_string(), |i| model.barrier_names()[i].to_string());
    let mut line = Line::new(format!("{name}: affine split"), Check::Affine);
    for _ in 0..points {
        let x = draw(rng, &setup.states);
        let th = draw(rng, &setup.theta);
        let thd = draw(rng, &setup.theta_dot);
        let u = draw(rng, &setup.inputs);
        let (sigma, direct) = match i {
            Some(i) => {
                let sigma = model.barrier_affine(i, &x, &mut phi, &mut rho, &mut psi, &mut tau)?;
                let pt = model.barrier_point(i, &x, &th, &thd, &mut lg, &mut dh);
                (
                    sigma,
                    pt.q + lg.iter().zip(&u).map(|(a, b)| a * b).sum::<f64>(),
                )
            }
            None => {
                let sigma = model.lyapunov_affine(&x, &mut phi, &mut rho, &mut tau)?;
                psi.fill(0.0);
                let pt = model.lyapunov_point(&x, &th, &mut lg)?;
                (
                    sigma,
                    pt.lf_v_alpha + lg.iter().zip(&u).map(|(a, b)| a * b).sum::<f64>(),
                )
            }
        };
        let mut terms = vec![sigma];
        for j in 0..p {
            terms.push(phi[j] * th[j]);
            terms.extend((0..m).map(|k| rho[j * m + k] * u[k] * th[j]));
            terms.push(psi[j] * thd[j]);
        }
        terms.extend((0..m).map(|k| tau[k] * u[k]));
        let via: f64 = terms.iter().sum();
        let scale: f64 = terms.iter().map(|t| t.abs()).sum();
        let tol = 1e-9 * (1.0 + direct.abs() + scale);
        line.points += 1;
        let err = (direct - via).abs();
        if err <= tol {
            line.record_worst(err / tol, || format!("x = {x:?}, θ = {th:?}, u = {u:?}"));
            continue;
        }
        let quantity = line.quantity.clone();
        sink.fail(&mut line, || Failure {
            quantity,
            check: Check::Affine,
            form: None,
            state: x.clone(),
            theta: th.clone(),
            theta_dot: if i.is_some() { thd.clone() } else { Vec::new() },
            value: via,
            enclosure: None,
            expected: Some(direct),
            detail: format!(
                "the split at u = {u:?} differs from the point functions by more than {tol:e}"
            ),
        });
    }
    Some(line)
}
