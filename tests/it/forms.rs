//! The enclosure forms (issue "Tight, rigorous bounds"): soundness of every form by sampling, tightness on the
//! friction term, `Default` never wider than a single form, the forms tightening where they should, the kink
//! rule, and outward rounding of the generated code at degenerate boxes.
//!
//! The zoo is `rcbf_models::zoo::BoundZoo` (its `bound` items on the boxes of `examples/bound_tightness.rs`)
//! and the barriers of `crate::zoo::Zoo` and `rcbf_models::AccKnownMass`.

use crate::common::*;
use crate::zoo::Zoo;
use rcbf::{BoundForm, Bounding, Interval, Model, ParamBoxes};
use rcbf_models::rng::Rng;
use rcbf_models::zoo::BoundZoo;
use rcbf_models::AccKnownMass;

type Pt = fn(&BoundZoo, &[f64], &[f64]) -> f64;
type En = fn(&BoundZoo, &[f64], &[Interval], BoundForm) -> Result<Interval, rcbf::EnclosureError>;

const PI: f64 = std::f64::consts::PI;
// Parameter indices of BoundZoo: xi, t1, t2, t3, im, f1, f2.
const XI: usize = 0;
const T1: usize = 1;
const T2: usize = 2;
const T3: usize = 3;
const IM: usize = 4;
const F1: usize = 5;
const F2: usize = 6;

const SINGLE: [BoundForm; 4] = [
    BoundForm::Natural,
    BoundForm::Remainder,
    BoundForm::Centered,
    BoundForm::Mixed,
];

/// One `bound` item of BoundZoo on one box.
struct Entry {
    name: String,
    pt: Pt,
    en: En,
    bx: Vec<Interval>,
    x: [f64; 2],
}

fn iv(lo: f64, hi: f64) -> Interval {
    Interval::new(lo, hi)
}

/// The declared parameter box of BoundZoo with some coordinates replaced.
fn zoo_box(overrides: &[(usize, Interval)]) -> Vec<Interval> {
    let mut b = BoundZoo::default().default_param_box().to_vec();
    for &(j, v) in overrides {
        b[j] = v;
    }
    b
}

fn entry(name: &str, pt: Pt, en: En, overrides: &[(usize, Interval)], x: [f64; 2]) -> Entry {
    Entry {
        name: name.to_string(),
        pt,
        en,
        bx: zoo_box(overrides),
        x,
    }
}

/// Every `bound` item on its declared box and on the boxes the report uses.
fn entries() -> Vec<Entry> {
    let o = [0.0, 0.0];
    let away = [(T1, iv(0.2, 0.4)), (T2, iv(0.5, 0.6)), (T3, iv(0.3, 0.5))];
    let small = [(T1, iv(0.1, 0.3)), (T2, iv(0.1, 0.3)), (T3, iv(0.1, 0.3))];
    vec![
        entry(
            "friction, declared box",
            BoundZoo::friction,
            BoundZoo::friction_enclosure,
            &[],
            o,
        ),
        entry(
            "friction ±π·1e−6",
            BoundZoo::friction,
            BoundZoo::friction_enclosure,
            &[(XI, iv(-PI * 1e-6, PI * 1e-6))],
            o,
        ),
        entry(
            "friction [−0.1, 0.1]",
            BoundZoo::friction,
            BoundZoo::friction_enclosure,
            &[(XI, iv(-0.1, 0.1))],
            o,
        ),
        entry(
            "friction [−1, 1]",
            BoundZoo::friction,
            BoundZoo::friction_enclosure,
            &[(XI, iv(-1.0, 1.0))],
            o,
        ),
        entry(
            "friction [0.05, 0.15]",
            BoundZoo::friction,
            BoundZoo::friction_enclosure,
            &[(XI, iv(0.05, 0.15))],
            o,
        ),
        entry(
            "bilinear_sin",
            BoundZoo::bilinear_sin,
            BoundZoo::bilinear_sin_enclosure,
            &[],
            o,
        ),
        entry(
            "acc_accel at (20, 2000)",
            BoundZoo::acc_accel,
            BoundZoo::acc_accel_enclosure,
            &[],
            [20.0, 2000.0],
        ),
        entry(
            "dependency [−1, 1]",
            BoundZoo::dependency,
            BoundZoo::dependency_enclosure,
            &[],
            o,
        ),
        entry(
            "dependency [0.4, 0.6]",
            BoundZoo::dependency,
            BoundZoo::dependency_enclosure,
            &[(T1, iv(0.4, 0.6))],
            o,
        ),
        entry(
            "exp_minus [−1, 1]",
            BoundZoo::exp_minus,
            BoundZoo::exp_minus_enclosure,
            &[],
            o,
        ),
        entry(
            "exp_minus [0.6, 0.8]",
            BoundZoo::exp_minus,
            BoundZoo::exp_minus_enclosure,
            &[(T1, iv(0.6, 0.8))],
            o,
        ),
        entry(
            "wide_sin",
            BoundZoo::wide_sin,
            BoundZoo::wide_sin_enclosure,
            &[],
            o,
        ),
        entry(
            "kinks [−1, 1]³",
            BoundZoo::kinks,
            BoundZoo::kinks_enclosure,
            &[],
            o,
        ),
        entry(
            "kinks away",
            BoundZoo::kinks,
            BoundZoo::kinks_enclosure,
            &away,
            o,
        ),
        entry(
            "rational [−1, 1]³",
            BoundZoo::rational,
            BoundZoo::rational_enclosure,
            &[],
            o,
        ),
        entry(
            "rational [0.1, 0.3]³",
            BoundZoo::rational,
            BoundZoo::rational_enclosure,
            &small,
            o,
        ),
    ]
}

/// Every form's enclosure, in the order of `BoundForm::ALL`.
fn all_forms(z: &BoundZoo, en: En, x: &[f64], bx: &[Interval]) -> [Interval; 6] {
    BoundForm::ALL
        .map(|f| en(z, x, bx, f).expect("the zoo's quantities are defined on their boxes"))
}

fn form_index(f: BoundForm) -> usize {
    BoundForm::ALL.iter().position(|&g| g == f).expect("a form")
}

fn every_bounding() -> Vec<Bounding> {
    BoundForm::ALL
        .iter()
        .flat_map(|&form| [true, false].map(|joint| Bounding { form, joint }))
        .collect()
}

/// Point and enclosure checks of one `bound` item: `boxes` boxes (alternately the whole box and a random sub-box
/// around a drawn point), `per_box` points per box. With `states`, the state x is drawn per box. Returns the
/// number of (point, box) samples, each checked against all six forms; counts non-finite enclosures.
fn sample_bound(
    z: &BoundZoo,
    item: &Entry,
    states: Option<&[Interval]>,
    boxes: usize,
    per_box: usize,
    rng: &mut Rng,
    non_finite: &mut usize,
) -> usize {
    let Entry {
        name: what,
        pt,
        en,
        bx,
        x: x0,
    } = item;
    let (pt, en, x0) = (*pt, *en, *x0);
    let mut samples = 0;
    let mut p = vec![0.0; bx.len()];
    let mut x = x0;
    for b in 0..boxes {
        if let Some(sb) = states {
            draw(rng, sb, &mut x);
        }
        draw(rng, bx, &mut p);
        let sub = if b % 2 == 0 {
            bx.to_vec()
        } else {
            sub_box_around(rng, bx, &p)
        };
        let encl = all_forms(z, en, &x, &sub);
        *non_finite += encl.iter().filter(|e| !e.is_finite()).count();
        for k in 0..per_box {
            if k > 0 {
                draw(rng, &sub, &mut p);
            }
            let v = pt(z, &x, &p);
            for (f, e) in BoundForm::ALL.iter().zip(&encl) {
                assert!(
                    e.contains(v),
                    "{what}: {f:?} {e:?} does not contain {v:e} at x={x:?} θ={p:?} box={sub:?}"
                );
            }
            samples += 1;
        }
    }
    samples
}

/// Barrier soundness of one model: every `Bounding`, q and the L_g h slice against `barrier_point`.
fn sample_barriers(
    model: &dyn Model,
    draws: usize,
    per_box: usize,
    rng: &mut Rng,
    non_finite: &mut usize,
) -> usize {
    let (n, m, p) = (model.n_state(), model.n_input(), model.n_param());
    let sbox = state_box(model);
    let boundings = every_bounding();
    let (mut x, mut th, mut thd) = (vec![0.0; n], vec![0.0; p], vec![0.0; p]);
    let (mut lg, mut dh) = (vec![0.0; m], vec![0.0; p]);
    let mut dhi = vec![Interval::ZERO; p];
    let mut encl: Vec<(Interval, Vec<Interval>)> =
        vec![(Interval::ZERO, vec![Interval::ZERO; m]); boundings.len()];
    let mut samples = 0;
    for d in 0..draws {
        draw(rng, &sbox, &mut x);
        draw(rng, model.default_param_box(), &mut th);
        draw(rng, model.default_rate_box(), &mut thd);
        let (tb, rb) = if d % 2 == 0 {
            (
                model.default_param_box().to_vec(),
                model.default_rate_box().to_vec(),
            )
        } else {
            (
                sub_box_around(rng, model.default_param_box(), &th),
                sub_box_around(rng, model.default_rate_box(), &thd),
            )
        };
        for i in 0..model.n_barrier() {
            for (b, (q, lgi)) in boundings.iter().zip(encl.iter_mut()) {
                *q = model
                    .barrier_enclosure(i, &x, ParamBoxes::new(&tb, &rb), *b, lgi, &mut dhi)
                    .q;
                *non_finite += usize::from(!q.is_finite());
                *non_finite += lgi.iter().filter(|e| !e.is_finite()).count();
            }
            for k in 0..per_box {
                if k > 0 {
                    draw(rng, &tb, &mut th);
                    draw(rng, &rb, &mut thd);
                }
                let pt = model.barrier_point(i, &x, &th, &thd, &mut lg, &mut dh);
                for (b, (q, lgi)) in boundings.iter().zip(&encl) {
                    assert!(
                        q.contains(pt.q),
                        "{}/{}: q = {:e} outside {q:?} with {b:?} at x={x:?} θ={th:?} θ̇={thd:?} Θ={tb:?} Θd={rb:?}",
                        model.name(),
                        model.barrier_names()[i],
                        pt.q
                    );
                    for j in 0..m {
                        assert!(
                            lgi[j].contains(lg[j]),
                            "{}/{}: L_g h[{j}] = {:e} outside {:?} with {b:?} at x={x:?} θ={th:?} Θ={tb:?}",
                            model.name(),
                            model.barrier_names()[i],
                            lg[j],
                            lgi[j]
                        );
                    }
                }
                samples += 1;
            }
        }
    }
    samples
}

#[test]
fn every_form_contains_every_sample() {
    let z = BoundZoo::default();
    let mut rng = Rng::new(0xF0_4D5);
    let mut non_finite = 0usize;
    let mut bound_samples = 0usize;
    for e in entries() {
        bound_samples += sample_bound(&z, &e, None, 1000, 8, &mut rng, &mut non_finite);
    }
    // acc_accel at random states.
    let states = [iv(0.0, 30.0), iv(-5000.0, 5000.0)];
    let acc_accel = entry(
        "acc_accel, random states",
        BoundZoo::acc_accel,
        BoundZoo::acc_accel_enclosure,
        &[],
        [0.0, 0.0],
    );
    bound_samples += sample_bound(
        &z,
        &acc_accel,
        Some(&states),
        3000,
        8,
        &mut rng,
        &mut non_finite,
    );
    let zoo_samples = sample_barriers(&Zoo::default(), 3000, 4, &mut rng, &mut non_finite);
    let acc_samples = sample_barriers(&AccKnownMass::default(), 3000, 4, &mut rng, &mut non_finite);
    let total = bound_samples + zoo_samples + acc_samples;
    eprintln!(
        "forms soundness: {total} samples ({bound_samples} on BoundZoo items × 6 forms, {zoo_samples} on Zoo \
         barriers and {acc_samples} on AccKnownMass × 12 boundings), {non_finite} non-finite enclosures"
    );
    assert_eq!(non_finite, 0, "{non_finite} non-finite enclosures");
    assert!(total >= 100_000, "only {total} samples");
}

/// The exact range of a function of ξ that is monotone increasing on [lo, hi]: checks monotonicity on 10 000
/// sorted random points (and the endpoints), then returns [f(lo), f(hi)].
fn monotone_range(z: &BoundZoo, lo: f64, hi: f64, rng: &mut Rng) -> Interval {
    let mut xs: Vec<f64> = (0..10_000).map(|_| rng.uniform(lo, hi)).collect();
    xs.push(lo);
    xs.push(hi);
    xs.sort_by(f64::total_cmp);
    let mut th = [0.0; 7];
    let mut f = |xi: f64| {
        th[XI] = xi;
        BoundZoo::friction(z, &[0.0, 0.0], &th)
    };
    let mut prev = f(xs[0]);
    for &xi in &xs[1..] {
        let v = f(xi);
        assert!(
            v >= prev,
            "friction not monotone on [{lo:e}, {hi:e}] at ξ = {xi:e}"
        );
        prev = v;
    }
    iv(f(lo), f(hi))
}

#[test]
fn tightest_is_within_one_and_five_percent_on_friction() {
    let z = BoundZoo::default();
    let mut rng = Rng::new(41);
    for (lo, hi, tol) in [(-PI * 1e-6, PI * 1e-6, 0.01), (-0.1, 0.1, 0.05)] {
        let truth = monotone_range(&z, lo, hi, &mut rng);
        let bx = zoo_box(&[(XI, iv(lo, hi))]);
        let e = BoundZoo::friction_enclosure(&z, &[0.0, 0.0], &bx, BoundForm::Tightest).unwrap();
        assert!(e.lo <= truth.lo && truth.hi <= e.hi, "{e:?} ⊉ {truth:?}");
        let ratio = e.width() / (truth.hi - truth.lo);
        eprintln!("friction on [{lo:e}, {hi:e}]: Tightest width / true width = {ratio:.6}");
        assert!(ratio <= 1.0 + tol, "ratio {ratio} on [{lo:e}, {hi:e}]");
    }
}

/// The barriers' q at a few states on the declared boxes, by every form, for joint and separate bounding.
fn barrier_cases() -> Vec<(String, [Interval; 6])> {
    let zoo = Zoo::default();
    let acc = AccKnownMass::default();
    let zoo_x: [&[f64]; 3] = [&[0.3, -0.5, 1.0], &[-1.2, 0.8, -0.4], &[1.5, 1.5, 1.9]];
    let acc_x: [&[f64]; 3] = [&[20.0, 30.0], &[14.0, 8.0], &[5.0, 60.0]];
    let mut out = Vec::new();
    for (model, xs) in [(&zoo as &dyn Model, zoo_x), (&acc as &dyn Model, acc_x)] {
        let mut lgi = vec![Interval::ZERO; model.n_input()];
        let mut dhi = vec![Interval::ZERO; model.n_param()];
        for x in xs {
            for i in 0..model.n_barrier() {
                for joint in [true, false] {
                    let q = BoundForm::ALL.map(|form| {
                        model
                            .barrier_enclosure(
                                i,
                                x,
                                ParamBoxes::new(
                                    model.default_param_box(),
                                    model.default_rate_box(),
                                ),
                                Bounding { form, joint },
                                &mut lgi,
                                &mut dhi,
                            )
                            .q
                    });
                    let name = format!(
                        "{}/{} q at x={x:?}, joint={joint}",
                        model.name(),
                        model.barrier_names()[i]
                    );
                    out.push((name, q));
                }
            }
        }
    }
    out
}

#[test]
fn default_is_no_wider_than_any_single_form() {
    let z = BoundZoo::default();
    let mut cases: Vec<(String, [Interval; 6])> = entries()
        .iter()
        .map(|e| (e.name.clone(), all_forms(&z, e.en, &e.x, &e.bx)))
        .collect();
    cases.extend(barrier_cases());
    let d = form_index(BoundForm::Default);
    let t = form_index(BoundForm::Tightest);
    for (name, encl) in &cases {
        let def = encl[d];
        for single in SINGLE {
            let s = encl[form_index(single)];
            assert!(
                def.lo >= s.lo && def.hi <= s.hi,
                "{name}: Default {def:?} is wider than {single:?} {s:?}"
            );
        }
        let tight = encl[t];
        assert!(
            tight.lo >= def.lo && tight.hi <= def.hi,
            "{name}: Tightest {tight:?} ⊄ Default {def:?}"
        );
    }
}

#[test]
fn default_is_no_wider_than_any_single_form_on_random_sub_boxes() {
    let z = BoundZoo::default();
    let mut rng = Rng::new(46);
    let (d, t) = (
        form_index(BoundForm::Default),
        form_index(BoundForm::Tightest),
    );
    // (what, forms) on random sub-boxes of every entry and of the barriers' declared boxes.
    let mut cases: Vec<(String, String, [Interval; 6])> = Vec::new();
    let mut p = [0.0; 7];
    for e in entries() {
        for _ in 0..500 {
            draw(&mut rng, &e.bx, &mut p);
            let b = sub_box_around(&mut rng, &e.bx, &p);
            cases.push((
                e.name.clone(),
                format!("{b:?}"),
                all_forms(&z, e.en, &e.x, &b),
            ));
        }
    }
    for model in [&Zoo::default() as &dyn Model, &AccKnownMass::default()] {
        let (n, m, np) = (model.n_state(), model.n_input(), model.n_param());
        let (mut x, mut th, mut thd) = (vec![0.0; n], vec![0.0; np], vec![0.0; np]);
        let (mut lgi, mut dhi) = (vec![Interval::ZERO; m], vec![Interval::ZERO; np]);
        for _ in 0..300 {
            draw(&mut rng, &state_box(model), &mut x);
            draw(&mut rng, model.default_param_box(), &mut th);
            draw(&mut rng, model.default_rate_box(), &mut thd);
            let tb = sub_box_around(&mut rng, model.default_param_box(), &th);
            let rb = sub_box_around(&mut rng, model.default_rate_box(), &thd);
            for i in 0..model.n_barrier() {
                for joint in [true, false] {
                    let q = BoundForm::ALL.map(|form| {
                        let b = Bounding { form, joint };
                        model
                            .barrier_enclosure(
                                i,
                                &x,
                                ParamBoxes::new(&tb, &rb),
                                b,
                                &mut lgi,
                                &mut dhi,
                            )
                            .q
                    });
                    cases.push((
                        format!("{} q, joint={joint}", model.name()),
                        format!("x={x:?} Θ={tb:?} Θd={rb:?}"),
                        q,
                    ));
                }
            }
        }
    }
    let mut wider = 0;
    let mut where_wider = std::collections::BTreeSet::new();
    for (name, at, e) in &cases {
        let name = format!("{name} on {at}");
        assert!(
            e[t].is_subset(e[d]),
            "{name}: Tightest {:?} ⊄ Default {:?}",
            e[t],
            e[d]
        );
        for single in SINGLE {
            let s = e[form_index(single)];
            if e[d].lo >= s.lo && e[d].hi <= s.hi {
                continue;
            }
            // Regression: Default used to skip the centered and mixed forms where the remainder form had zero
            // penalty, and could then be an ulp wider than one of them (e.g. `kinks` on sub-boxes of
            // t1 ∈ [0.2, 0.4], t2 ∈ [0.5, 0.6], t3 ∈ [0.3, 0.5]). Default must be inside every single form.
            eprintln!("{name}: Default {:?} wider than {single:?} {s:?}", e[d]);
            wider += 1;
            where_wider.insert(format!(
                "{}: {single:?}",
                &name[..name.find(" on ").unwrap_or(name.len())]
            ));
        }
    }
    eprintln!(
        "Default vs single forms on {} random sub-boxes: {wider} (case, form) pairs where Default is wider: {where_wider:?}",
        cases.len()
    );
    assert_eq!(
        wider, 0,
        "Default wider than a single form: {where_wider:?}"
    );
}

#[test]
fn the_forms_tighten_where_they_should() {
    let z = BoundZoo::default();
    let n = form_index(BoundForm::Natural);
    let d = form_index(BoundForm::Default);
    for (name, en, j, b) in [
        (
            "dependency",
            BoundZoo::dependency_enclosure as En,
            T1,
            iv(0.4, 0.6),
        ),
        (
            "exp_minus",
            BoundZoo::exp_minus_enclosure as En,
            T1,
            iv(0.6, 0.8),
        ),
    ] {
        let e = all_forms(&z, en, &[0.0, 0.0], &zoo_box(&[(j, b)]));
        let factor = e[n].width() / e[d].width();
        eprintln!("{name} on {b:?}: Natural width / Default width = {factor:.3}");
        assert!(
            factor >= 2.0,
            "{name}: Natural {:?}, Default {:?}",
            e[n],
            e[d]
        );
    }
    // friction near 0: the natural extension is about twice the range, the remainder form is the range.
    let mut rng = Rng::new(43);
    let (lo, hi) = (-PI * 1e-6, PI * 1e-6);
    let truth = monotone_range(&z, lo, hi, &mut rng);
    let w = truth.hi - truth.lo;
    let bx = zoo_box(&[(XI, iv(lo, hi))]);
    let nat = BoundZoo::friction_enclosure(&z, &[0.0, 0.0], &bx, BoundForm::Natural).unwrap();
    let rem = BoundZoo::friction_enclosure(&z, &[0.0, 0.0], &bx, BoundForm::Remainder).unwrap();
    let (rn, rr) = (nat.width() / w, rem.width() / w);
    eprintln!("friction ±π·1e−6: Natural / true = {rn:.6}, Remainder / true = {rr:.6}");
    assert!((1.9..=2.1).contains(&rn), "Natural ratio {rn}");
    assert!(rr <= 1.01, "Remainder ratio {rr}");
}

/// Whether a kink of `kinks` (|t1|, |t2|, max(t3, t1/2)) lies in the box (touching counts).
fn straddles_a_kink(b: &[Interval]) -> bool {
    let half = iv(0.5 * b[T1].lo, 0.5 * b[T1].hi);
    b[T1].contains(0.0) || b[T2].contains(0.0) || !(b[T3].lo > half.hi || half.lo > b[T3].hi)
}

#[test]
fn kinks_keep_the_natural_enclosure_across_kinks() {
    let z = BoundZoo::default();
    let x = [0.0, 0.0];
    let fixed = [
        zoo_box(&[]),
        // Only |t1| straddles.
        zoo_box(&[(T1, iv(-0.1, 0.3)), (T2, iv(0.5, 0.6)), (T3, iv(0.3, 0.5))]),
        // Only |t2| straddles.
        zoo_box(&[(T1, iv(0.2, 0.4)), (T2, iv(-0.1, 0.1)), (T3, iv(0.3, 0.5))]),
        // Only max(t3, t1/2) straddles.
        zoo_box(&[(T1, iv(0.2, 0.8)), (T2, iv(0.5, 0.6)), (T3, iv(0.3, 0.5))]),
    ];
    let mut rng = Rng::new(44);
    let mut boxes: Vec<Vec<Interval>> = fixed.to_vec();
    let mut p = [0.0; 7];
    let full = zoo_box(&[]);
    while boxes.len() < 2000 {
        draw(&mut rng, &full, &mut p);
        let b = sub_box_around(&mut rng, &full, &p);
        if straddles_a_kink(&b) {
            boxes.push(b);
        }
    }
    for b in &boxes {
        assert!(straddles_a_kink(b));
        let e = all_forms(&z, BoundZoo::kinks_enclosure, &x, b);
        for (f, ef) in BoundForm::ALL.iter().zip(&e) {
            assert!(
                ef.lo.to_bits() == e[0].lo.to_bits() && ef.hi.to_bits() == e[0].hi.to_bits(),
                "kinks: {f:?} {ef:?} differs from Natural {:?} on {b:?}",
                e[0]
            );
        }
    }
    // Away from the kinks the forms may differ from Natural but stay inside it and sound.
    let away = zoo_box(&[(T1, iv(0.2, 0.4)), (T2, iv(0.5, 0.6)), (T3, iv(0.3, 0.5))]);
    assert!(!straddles_a_kink(&away));
    let mut checked = 0;
    for k in 0..500 {
        draw(&mut rng, &away, &mut p);
        let b = if k == 0 {
            away.clone()
        } else {
            sub_box_around(&mut rng, &away, &p)
        };
        let e = all_forms(&z, BoundZoo::kinks_enclosure, &x, &b);
        for _ in 0..8 {
            let v = BoundZoo::kinks(&z, &x, &p);
            for (f, ef) in BoundForm::ALL.iter().zip(&e) {
                assert!(
                    ef.is_finite() && ef.contains(v),
                    "kinks away: {f:?} {ef:?} ∌ {v:e} at {p:?}"
                );
                assert!(
                    ef.is_subset(e[0]),
                    "kinks away: {f:?} {ef:?} ⊄ Natural {:?}",
                    e[0]
                );
            }
            checked += 1;
            draw(&mut rng, &b, &mut p);
        }
    }
    assert_eq!(checked, 4000);
}

/// a + b = s + err exactly (Knuth's TwoSum).
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// im·(u − f1 v − f2 v²) as rn + err exactly, with rn the rounded product, when every step before the last
/// product is exact (checked with error-free transformations); `None` otherwise.
fn acc_accel_exact(v: f64, u: f64, im: f64, f1: f64, f2: f64) -> Option<(f64, f64)> {
    let a = f1 * v;
    let vv = v * v;
    let b = f2 * vv;
    if f1.mul_add(v, -a) != 0.0 || v.mul_add(v, -vv) != 0.0 || f2.mul_add(vv, -b) != 0.0 {
        return None;
    }
    let (s1, e1) = two_sum(u, -a);
    let (s2, e2) = two_sum(s1, -b);
    if e1 != 0.0 || e2 != 0.0 {
        return None;
    }
    let rn = im * s2;
    Some((rn, im.mul_add(s2, -rn)))
}

#[test]
fn degenerate_boxes_are_rounded_outward() {
    let z = BoundZoo::default();
    let mut rng = Rng::new(45);
    // (v, u, im, f1, f2): 0.1-like inputs where the exact value is not a double.
    let mut cases = vec![
        (0.0, 0.1, 0.0006, 5.0, 0.25),
        (0.0, 0.3, 0.0007, 4.1, 0.21),
        (0.5, 2000.0, 0.0006, 4.5, 0.25),
        (2.0, 12.5, 0.0006, 4.0, 0.25),
    ];
    for _ in 0..2000 {
        let v = [0.0, 0.25, 0.5, 1.0, 2.0, 4.0][rng.below(6)];
        let u = (rng.uniform(-5000.0, 5000.0) * 1024.0).round() / 1024.0;
        let im = rng.uniform(0.0005, 0.0007);
        let f1 = (rng.uniform(4.0, 6.0) * 64.0).round() / 64.0;
        let f2 = (rng.uniform(0.2, 0.3) * 64.0).round() / 64.0;
        cases.push((v, u, im, f1, f2));
    }
    let mut inexact = 0;
    for (k, &(v, u, im, f1, f2)) in cases.iter().enumerate() {
        let (rn, err) =
            acc_accel_exact(v, u, im, f1, f2).expect("the inner sum is exact by construction");
        let x = [v, u];
        let mut th = [0.0; 7];
        (th[IM], th[F1], th[F2]) = (im, f1, f2);
        let bx = th.map(Interval::point);
        let value = BoundZoo::acc_accel(&z, &x, &th);
        for form in BoundForm::ALL {
            let e = BoundZoo::acc_accel_enclosure(&z, &x, &bx, form).unwrap();
            assert!(
                e.contains(value),
                "{form:?} {e:?} ∌ point value {value:e} at {x:?}, {th:?}"
            );
            assert!(e.contains(rn), "{form:?} {e:?} ∌ {rn:e}");
            // The exact value is rn + err: strictly above rn needs hi > rn, strictly below needs lo < rn.
            if err > 0.0 {
                assert!(
                    e.hi > rn,
                    "{form:?} {e:?}: exact value {rn:e} + {err:e} not enclosed"
                );
            } else if err < 0.0 {
                assert!(
                    e.lo < rn,
                    "{form:?} {e:?}: exact value {rn:e} − {:e} not enclosed",
                    -err
                );
            }
            if err != 0.0 {
                // Round-to-nearest would give [rn, rn] here.
                assert!(
                    e.lo < e.hi,
                    "{form:?}: degenerate {e:?} for an inexact value"
                );
            }
        }
        if k < 4 {
            assert!(err != 0.0, "case {k} was meant to be inexact");
        }
        inexact += usize::from(err != 0.0);
    }
    eprintln!(
        "outward rounding: {inexact} of {} degenerate boxes with an inexact value",
        cases.len()
    );
    assert!(inexact > cases.len() / 2);
}
