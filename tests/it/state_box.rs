//! The state-box methods (`f_box`, `g_box`, `barrier_box`, `barrier_row_box`, `barrier_affine_box`) against
//! sampling, with no tolerance: for random state boxes X inside the model's declared region (or a range chosen
//! here for a model without one), with widths from 1e−12 of the range to all of it, the declared or a random
//! sub-box of Θ × Θ_d, and every `Bounding` (every form, joint and separate rates),
//! every point value at x ∈ X, θ ∈ Θ, θ̇ ∈ Θ_d lies inside the enclosure to the bit.
//!
//! Points per box: the centre, the corners (all of them up to 2^8, otherwise 256 random ones), random points
//! (an endpoint per coordinate with probability 1/8), and a hill climb from the best point seen toward the
//! minimum and toward the maximum of every output. The point values are those of the point methods
//! (`barrier_point` for q and L_g h, `barrier`, `f`, `g`, `barrier_affine`).
//!
//! An enclosure may be undefined (a NaN endpoint: an argument outside the domain of sqrt somewhere on the box,
//! which every caller reports as an error); otherwise it must contain every value, an infinite value included,
//! and a point where the value is NaN needs an enclosure that is not finite. The models of `models/` and the
//! zoo must have finite enclosures on their ranges (so that containment is not vacuous); the in-test models
//! have singular places that depend on the state (a divisor whose box contains 0 only for some x, `abs` and
//! `sign` of state-parameter differences, `sqrt` across its domain edge, `tan` across its pole).
//!
//! Also: at a degenerate box X = [x, x], `barrier_row_box` equals `barrier_row` at x and `barrier_box` equals
//! the h of `barrier_enclosure`, bit for bit; and the natural enclosures are monotone in X (a sub-box's
//! enclosure lies inside the box's), which the Jacobian-based forms need not be (see
//! [`jacobian_forms_over_sub_boxes`]).

use crate::common::sub_box_around;
use crate::zoo::Zoo;
use rcbf::{BarrierMethod, BoundForm, Bounding, Interval, Model, ParamBoxes};
use rcbf_models::rng::Rng;
use rcbf_models::synthetic::{SyntheticP1, SyntheticP4};
use rcbf_models::zoo::BoundZoo;
use rcbf_models::{
    AccKnownMass, AccKnownMassAffine, AccUnknownMass, AccUnknownMassAffine, AccUnknownMassPacejka,
    Shoulder, ShoulderAffine,
};

rcbf::rcbf_model! {
    /// Singular places that move with the state: the pole x1 = b of f1 (a divisor whose enclosure contains 0
    /// only on boxes near it), the kinks of |x1 − a| and |x1 − b|, the jump of sign(x2 − b), sqrt(x1 + 1.5 − a)
    /// across its domain edge and tan(0.8 x2 + b) across its poles ±π/2.
    pub model BoxSingular {
        state x1, x2;
        input u in [-1.0, 1.0];
        param a in [0.5, 1.5];
        param b in [-0.5, 0.5], rate in [-0.2, 0.2];

        f = [a*x2/(x1 - b) + abs(x1 - a)*b, sign(x2 - b)*a*b + sqrt(x1 + 1.5 - a)*a - tan(0.8*x2 + b)];
        g = [[1 + b*x1], [a/(1 + x2^2)]];

        barrier div = 1 - x1^2 - x2*b + a*x1, alpha(h) = h;
        barrier kinks = 2 - abs(x1 - b)*a - sign(x2)*x2 + b*x2^2, alpha(h) = 2*h + h^3;
    }
}

rcbf::rcbf_model! {
    /// The affine split over state boxes: its pieces have a pole at x1 = 0.3, the kinks of |x1| and sign(x2),
    /// sqrt(x1 + 1) across its domain edge and tan(0.8 x2) across its poles.
    pub model BoxSingularAffine {
        state x1, x2;
        input u in [-1.0, 1.0];
        param a in [0.5, 1.5];
        param b in [-0.5, 0.5], rate in [-0.2, 0.2];

        f = [a*x2/(x1 - 0.3) + b*abs(x1), b*sqrt(x1 + 1) - tan(0.8*x2)*a];
        g = [[1 + sign(x2)*x1], [1/(1 + x2^2)]];

        barrier h = 1 - x1^2 - x2^2/2 + 0.1*b, alpha(h) = h, method = affine;
    }
}

/// Every `Bounding`: every form, joint and separate.
fn boundings() -> Vec<Bounding> {
    BoundForm::ALL
        .iter()
        .flat_map(|&form| [true, false].map(|joint| Bounding { form, joint }))
        .collect()
}

/// The extremes of the point values of one output seen so far.
#[derive(Clone, Copy, Debug)]
struct Seen {
    /// The smallest and largest non-NaN values (infinities included).
    min: f64,
    max: f64,
    /// A NaN value was seen.
    nan: bool,
}

impl Seen {
    const NONE: Seen = Seen {
        min: f64::INFINITY,
        max: f64::NEG_INFINITY,
        nan: false,
    };

    fn add(&mut self, v: f64) {
        if v.is_nan() {
            self.nan = true;
        } else {
            self.min = self.min.min(v);
            self.max = self.max.max(v);
        }
    }
}

/// Whether the enclosure `e` is consistent with the values seen: undefined (reported by every caller, never a
/// bound), or not inverted and containing every value exactly; a NaN value needs an enclosure that is not
/// finite (a finite enclosure claims a bound where the quantity is undefined).
fn consistent(e: Interval, s: &Seen) -> bool {
    if e.is_nan() {
        return true;
    }
    if e.lo > e.hi || (s.nan && e.is_finite()) {
        return false;
    }
    s.min >= e.lo && s.max <= e.hi
}

/// Whether `a` lies inside `b` (an undefined `b` contains everything; an undefined `a` is inside nothing else).
fn inside(a: Interval, b: Interval) -> bool {
    b.is_nan() || (!a.is_nan() && b.lo <= a.lo && a.hi <= b.hi)
}

/// A point function with `k` outputs over a box.
type PointFn<'a> = &'a mut dyn FnMut(&[f64], &mut [f64]);

/// The values of `k` outputs of `eval` over the box `bx` (see the module docs for the points).
fn explore(bx: &[Interval], k: usize, eval: PointFn<'_>, rng: &mut Rng) -> Vec<Seen> {
    let d = bx.len();
    let free: Vec<usize> = (0..d).filter(|&j| bx[j].lo < bx[j].hi).collect();
    let mut seen = vec![Seen::NONE; k];
    // Per output, the point with the smallest and with the largest finite value, and those values.
    let mut best: Vec<[(f64, Vec<f64>); 2]> = (0..k)
        .map(|_| [(f64::INFINITY, Vec::new()), (f64::NEG_INFINITY, Vec::new())])
        .collect();
    let mut out = vec![0.0; k];
    let mut probe =
        |p: &[f64], out: &mut [f64], seen: &mut [Seen], best: &mut [[(f64, Vec<f64>); 2]]| {
            eval(p, out);
            for j in 0..k {
                let v = out[j];
                seen[j].add(v);
                if v.is_finite() {
                    if v < best[j][0].0 {
                        best[j][0] = (v, p.to_vec());
                    }
                    if v > best[j][1].0 {
                        best[j][1] = (v, p.to_vec());
                    }
                }
            }
        };
    let mut p: Vec<f64> = bx.iter().map(|b| b.mid()).collect();
    probe(&p, &mut out, &mut seen, &mut best);
    // Corners.
    let n_corners = if free.len() <= 8 {
        1usize << free.len()
    } else {
        256
    };
    for c in 0..n_corners {
        let mask = if free.len() <= 8 {
            c as u64
        } else {
            rng.next_u64()
        };
        for (bit, &j) in free.iter().enumerate() {
            p[j] = if mask >> bit & 1 == 1 {
                bx[j].hi
            } else {
                bx[j].lo
            };
        }
        probe(&p, &mut out, &mut seen, &mut best);
    }
    // Random points.
    for _ in 0..64 {
        for (pj, b) in p.iter_mut().zip(bx) {
            *pj = match rng.below(16) {
                0 => b.lo,
                1 => b.hi,
                _ => (b.lo + (b.hi - b.lo) * rng.unit()).clamp(b.lo, b.hi),
            };
        }
        probe(&p, &mut out, &mut seen, &mut best);
    }
    // A coordinate hill climb toward each extreme of each output, from the best point seen.
    for j in 0..k {
        for dir in 0..2 {
            let (mut cur, start) = best[j][dir].clone();
            if start.is_empty() {
                continue;
            }
            let mut p = start;
            let mut step: Vec<f64> = bx.iter().map(|b| (b.hi - b.lo) / 4.0).collect();
            let better =
                |v: f64, cur: f64| v.is_finite() && if dir == 0 { v < cur } else { v > cur };
            for _ in 0..40 {
                let mut improved = false;
                for &c in &free {
                    for s in [step[c], -step[c]] {
                        let old = p[c];
                        p[c] = (old + s).clamp(bx[c].lo, bx[c].hi);
                        probe(&p, &mut out, &mut seen, &mut best);
                        if better(out[j], cur) {
                            cur = out[j];
                            improved = true;
                        } else {
                            p[c] = old;
                        }
                    }
                }
                if !improved {
                    let mut live = false;
                    for &c in &free {
                        step[c] /= 2.0;
                        live |= step[c] > (bx[c].hi - bx[c].lo) * 1e-9;
                    }
                    if !live {
                        break;
                    }
                }
            }
        }
    }
    seen
}

/// A random box inside `range`: per coordinate a width of 10^(−12u) of the range's width (u uniform in [0, 1]),
/// or 0 with probability 1/8, at a random place.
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

/// A random sub-box of `b` (a random box inside each coordinate).
fn sub_box(rng: &mut Rng, b: &[Interval]) -> Vec<Interval> {
    b.iter()
        .map(|iv| {
            let (s, t) = (rng.uniform(iv.lo, iv.hi), rng.uniform(iv.lo, iv.hi));
            Interval::new(s.min(t), s.max(t))
        })
        .collect()
}

/// What the checks of one model counted.
#[derive(Default, Debug)]
struct Counts {
    enclosures: usize,
    undefined: usize,
    unbounded: usize,
    points: usize,
    failures: Vec<String>,
}

impl Counts {
    fn check(&mut self, e: Interval, s: &Seen, what: impl FnOnce() -> String) {
        self.enclosures += 1;
        if e.is_nan() {
            self.undefined += 1;
        } else if !e.is_finite() {
            self.unbounded += 1;
        }
        if !consistent(e, s) && self.failures.len() < 20 {
            self.failures
                .push(format!("{}: {e:?} vs seen {s:?}", what()));
        }
    }
}

/// The row of barrier `i` over X × Θ × Θ_d against its point values, for every bounding; and h over X × Θ.
fn check_row(
    model: &dyn Model,
    i: usize,
    (xb, tb, rb): (&[Interval], &[Interval], &[Interval]),
    rng: &mut Rng,
    c: &mut Counts,
) {
    let (n, m, p) = (model.n_state(), model.n_input(), model.n_param());
    let space: Vec<Interval> = [xb, tb, rb].concat();
    let (mut lg, mut dh) = (vec![0.0; m], vec![0.0; p]);
    let mut eval = |z: &[f64], out: &mut [f64]| {
        let (x, th, thd) = (&z[..n], &z[n..n + p], &z[n + p..]);
        let pt = model.barrier_point(i, x, th, thd, &mut lg, &mut dh);
        out[0] = pt.q;
        out[1..1 + m].copy_from_slice(&lg);
        out[1 + m] = model.barrier(i, x, th);
    };
    let seen = explore(&space, m + 2, &mut eval, rng);
    c.points += 1;
    let name = model.barrier_names()[i];
    let mut lgi = vec![Interval::ZERO; m];
    for b in boundings() {
        let q = model.barrier_row_box(i, xb, ParamBoxes::new(tb, rb), b, &mut lgi);
        let at = || format!("X = {xb:?}, Θ = {tb:?}, Θd = {rb:?}");
        c.check(q, &seen[0], || format!("{name}: q with {b:?} at {}", at()));
        for k in 0..m {
            c.check(lgi[k], &seen[1 + k], || {
                format!("{name}: L_g h[{k}] with {b:?} at {}", at())
            });
        }
    }
    let h = model.barrier_box(i, xb, tb);
    c.check(h, &seen[1 + m], || {
        format!("{name}: h at X = {xb:?}, Θ = {tb:?}")
    });
}

/// The affine split's pieces of barrier `i` over X: σ, φ, ρ, ψ, τ.
fn affine_box(model: &dyn Model, i: usize, xb: &[Interval]) -> Option<Vec<Interval>> {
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

fn check_affine(model: &dyn Model, i: usize, xb: &[Interval], rng: &mut Rng, c: &mut Counts) {
    let (m, p) = (model.n_input(), model.n_param());
    let k = 1 + 2 * p + p * m + m;
    let (mut phi, mut rho, mut psi, mut tau) =
        (vec![0.0; p], vec![0.0; p * m], vec![0.0; p], vec![0.0; m]);
    let mut eval = |x: &[f64], out: &mut [f64]| {
        let sigma = model
            .barrier_affine(i, x, &mut phi, &mut rho, &mut psi, &mut tau)
            .expect("an affine barrier");
        let all = [&[sigma][..], &phi, &rho, &psi, &tau].concat();
        out.copy_from_slice(&all);
    };
    let seen = explore(xb, k, &mut eval, rng);
    let pieces = affine_box(model, i, xb).expect("an affine barrier has a split over boxes");
    for (j, (e, s)) in pieces.iter().zip(&seen).enumerate() {
        c.check(*e, s, || {
            format!(
                "{}: affine piece {j} at X = {xb:?}",
                model.barrier_names()[i]
            )
        });
    }
}

/// f and g over X × Θ.
fn fg_box(model: &dyn Model, xb: &[Interval], tb: &[Interval]) -> Vec<Interval> {
    let (n, m) = (model.n_state(), model.n_input());
    let (mut f, mut g) = (vec![Interval::ZERO; n], vec![Interval::ZERO; n * m]);
    model.f_box(xb, tb, &mut f);
    model.g_box(xb, tb, &mut g);
    [f, g].concat()
}

fn check_fg(
    model: &dyn Model,
    (xb, tb): (&[Interval], &[Interval]),
    rng: &mut Rng,
    c: &mut Counts,
) {
    let (n, m) = (model.n_state(), model.n_input());
    let space: Vec<Interval> = [xb, tb].concat();
    let mut eval = |z: &[f64], out: &mut [f64]| {
        let (x, th) = (&z[..n], &z[n..]);
        let (f, g) = out.split_at_mut(n);
        model.f(x, th, f);
        model.g(x, th, g);
    };
    let seen = explore(&space, n + n * m, &mut eval, rng);
    for (j, (e, s)) in fg_box(model, xb, tb).iter().zip(&seen).enumerate() {
        let what = if j < n {
            format!("f[{j}]")
        } else {
            format!("g[{}]", j - n)
        };
        c.check(*e, s, || {
            format!("{}: {what} at X = {xb:?}, Θ = {tb:?}", model.name())
        });
    }
}

/// The parameter and rate boxes of a draw: the declared ones, or random sub-boxes around a random point.
fn param_boxes(model: &dyn Model, rng: &mut Rng, declared: bool) -> (Vec<Interval>, Vec<Interval>) {
    let (tb, rb) = (model.default_param_box(), model.default_rate_box());
    if declared {
        return (tb.to_vec(), rb.to_vec());
    }
    let th: Vec<f64> = tb.iter().map(|b| rng.uniform(b.lo, b.hi)).collect();
    let thd: Vec<f64> = rb.iter().map(|b| rng.uniform(b.lo, b.hi)).collect();
    (sub_box_around(rng, tb, &th), sub_box_around(rng, rb, &thd))
}

/// The states sampled: the model's declared region, or `fallback` for a model without one.
fn region(model: &dyn Model, fallback: &[Interval]) -> Vec<Interval> {
    model.default_region().unwrap_or(fallback).to_vec()
}

/// Sample `boxes` state boxes of the model's region (`fallback` without one), with alternately the declared
/// and random parameter boxes, and check every state-box method; `regular` models must have only finite
/// enclosures there.
fn check_model(model: &dyn Model, fallback: &[Interval], boxes: usize, seed: u64, regular: bool) {
    assert!(model.has_state_box(), "{}", model.name());
    let range = &region(model, fallback)[..];
    let mut rng = Rng::new(seed);
    let mut c = Counts::default();
    for draw in 0..boxes {
        let xb = state_box(&mut rng, range);
        let (tb, rb) = param_boxes(model, &mut rng, draw % 2 == 0);
        for i in 0..model.n_barrier() {
            check_row(model, i, (&xb, &tb, &rb), &mut rng, &mut c);
            if model.barrier_method(i) == BarrierMethod::Affine {
                check_affine(model, i, &xb, &mut rng, &mut c);
            } else {
                assert!(affine_box(model, i, &xb).is_none());
            }
        }
        check_fg(model, (&xb, &tb), &mut rng, &mut c);
    }
    println!(
        "{}: {} state boxes, {} enclosures ({} undefined, {} unbounded)",
        model.name(),
        boxes,
        c.enclosures,
        c.undefined,
        c.unbounded
    );
    assert!(
        c.failures.is_empty(),
        "{}:\n{}",
        model.name(),
        c.failures.join("\n")
    );
    if regular {
        assert_eq!(
            c.undefined + c.unbounded,
            0,
            "{}: non-finite enclosures",
            model.name()
        );
    } else {
        // The singular places are only near some boxes: most enclosures are finite, so most checks bite.
        assert!(
            c.undefined + c.unbounded < c.enclosures / 2,
            "{}: {c:?}",
            model.name()
        );
    }
}

/// The state ranges of `tests/it/soundness.rs`, used where a model declares no region.
fn acc_range() -> Vec<Interval> {
    vec![Interval::new(0.0, 30.0), Interval::new(0.0, 120.0)]
}

fn shoulder_range() -> Vec<Interval> {
    [
        vec![Interval::new(-1.5, 1.5); 3],
        vec![Interval::new(-5.0, 5.0); 3],
    ]
    .concat()
}

#[test]
fn acc_state_box_enclosures_contain_every_sample() {
    check_model(
        &AccKnownMass::default(),
        &acc_range(),
        60,
        0xB0C5_0001,
        true,
    );
    check_model(
        &AccKnownMassAffine::default(),
        &acc_range(),
        60,
        0xB0C5_0002,
        true,
    );
    check_model(
        &AccUnknownMass::default(),
        &acc_range(),
        60,
        0xB0C5_0003,
        true,
    );
    check_model(
        &AccUnknownMassPacejka::default(),
        &acc_range(),
        60,
        0xB0C5_0004,
        true,
    );
    check_model(
        &AccUnknownMassAffine::default(),
        &acc_range(),
        60,
        0xB0C5_0005,
        true,
    );
}

#[test]
fn shoulder_state_box_enclosures_contain_every_sample() {
    check_model(
        &Shoulder::default(),
        &shoulder_range(),
        30,
        0xB0C5_0006,
        true,
    );
    check_model(
        &ShoulderAffine::default(),
        &shoulder_range(),
        30,
        0xB0C5_0007,
        true,
    );
}

#[test]
fn zoo_and_synthetic_state_box_enclosures_contain_every_sample() {
    check_model(
        &Zoo::default(),
        &[Interval::new(-2.0, 2.0); 3],
        60,
        0xB0C5_0008,
        true,
    );
    let bound_zoo = [Interval::new(0.0, 30.0), Interval::new(-5.0, 5.0)];
    check_model(&BoundZoo::default(), &bound_zoo, 20, 0xB0C5_0009, true);
    let synthetic = [Interval::new(-3.0, 3.0); 2];
    check_model(&SyntheticP1::default(), &synthetic, 60, 0xB0C5_000A, true);
    check_model(&SyntheticP4::default(), &synthetic, 40, 0xB0C5_000B, true);
}

#[test]
fn singular_state_box_enclosures_contain_every_sample() {
    let range = [Interval::new(-2.0, 2.0); 2];
    check_model(&BoxSingular::default(), &range, 300, 0xB0C5_000C, false);
    check_model(
        &BoxSingularAffine::default(),
        &range,
        300,
        0xB0C5_000D,
        false,
    );
}

/// Every model of the tests above, with its state range.
fn every_model() -> Vec<(Box<dyn Model>, Vec<Interval>)> {
    let square = vec![Interval::new(-2.0, 2.0); 2];
    let models: Vec<(Box<dyn Model>, Vec<Interval>)> = vec![
        (Box::new(AccKnownMass::default()), acc_range()),
        (Box::new(AccKnownMassAffine::default()), acc_range()),
        (Box::new(AccUnknownMass::default()), acc_range()),
        (Box::new(AccUnknownMassPacejka::default()), acc_range()),
        (Box::new(AccUnknownMassAffine::default()), acc_range()),
        (Box::new(Shoulder::default()), shoulder_range()),
        (Box::new(ShoulderAffine::default()), shoulder_range()),
        (Box::new(Zoo::default()), vec![Interval::new(-2.0, 2.0); 3]),
        (
            Box::new(SyntheticP4::default()),
            vec![Interval::new(-3.0, 3.0); 2],
        ),
        (Box::new(BoxSingular::default()), square.clone()),
        (Box::new(BoxSingularAffine::default()), square),
    ];
    models
        .into_iter()
        .map(|(m, fallback)| {
            let r = region(m.as_ref(), &fallback);
            (m, r)
        })
        .collect()
}

/// Every output of the state-box methods as one list: per barrier the row (q, then L_g h) for each bounding and
/// h, the affine pieces, then f and g.
fn all_outputs(
    model: &dyn Model,
    xb: &[Interval],
    (tb, rb): (&[Interval], &[Interval]),
    forms: &[Bounding],
) -> Vec<Interval> {
    let mut out = Vec::new();
    let mut lgi = vec![Interval::ZERO; model.n_input()];
    for i in 0..model.n_barrier() {
        for &b in forms {
            out.push(model.barrier_row_box(i, xb, ParamBoxes::new(tb, rb), b, &mut lgi));
            out.extend(&lgi);
        }
        out.push(model.barrier_box(i, xb, tb));
        out.extend(affine_box(model, i, xb).unwrap_or_default());
    }
    out.extend(fg_box(model, xb, tb));
    out
}

#[test]
fn degenerate_state_box_is_the_point_row_bit_for_bit() {
    let mut rng = Rng::new(0xB0C5_0010);
    let mut compared = 0usize;
    for (model, range) in every_model() {
        let (n, m) = (model.n_state(), model.n_input());
        let p = model.n_param();
        for draw in 0..200 {
            let x: Vec<f64> = range.iter().map(|r| rng.uniform(r.lo, r.hi)).collect();
            let xb: Vec<Interval> = x.iter().map(|&v| Interval::point(v)).collect();
            let (tb, rb) = param_boxes(model.as_ref(), &mut rng, draw % 2 == 0);
            let (mut lg_pt, mut lg_box) = (vec![Interval::ZERO; m], vec![Interval::ZERO; m]);
            let mut dh = vec![Interval::ZERO; p];
            for i in 0..model.n_barrier() {
                for b in boundings() {
                    let boxes = ParamBoxes::new(&tb, &rb);
                    let q_pt = model.barrier_row(i, &x, boxes, b, &mut lg_pt);
                    let q_box = model.barrier_row_box(i, &xb, boxes, b, &mut lg_box);
                    let bits = |v: &[Interval]| -> Vec<(u64, u64)> {
                        v.iter().map(|e| (e.lo.to_bits(), e.hi.to_bits())).collect()
                    };
                    assert_eq!(
                        bits(&[q_pt]),
                        bits(&[q_box]),
                        "{}: q with {b:?} at x = {x:?}: {q_pt:?} vs {q_box:?}",
                        model.name()
                    );
                    assert_eq!(
                        bits(&lg_pt),
                        bits(&lg_box),
                        "{}: L_g h with {b:?} at x = {x:?}",
                        model.name()
                    );
                    compared += 1;
                }
                let natural = Bounding {
                    form: BoundForm::Natural,
                    joint: true,
                };
                let en = model.barrier_enclosure(
                    i,
                    &x,
                    ParamBoxes::new(&tb, &rb),
                    natural,
                    &mut lg_pt,
                    &mut dh,
                );
                let h = model.barrier_box(i, &xb, &tb);
                assert_eq!(
                    (en.h.lo.to_bits(), en.h.hi.to_bits()),
                    (h.lo.to_bits(), h.hi.to_bits()),
                    "{}: h at x = {x:?}",
                    model.name()
                );
            }
            assert_eq!(n, x.len());
        }
    }
    assert!(compared > 10_000, "{compared}");
}

#[test]
fn natural_state_box_enclosures_are_monotone_in_the_box() {
    let natural = [true, false].map(|joint| Bounding {
        form: BoundForm::Natural,
        joint,
    });
    let mut rng = Rng::new(0xB0C5_0011);
    let mut compared = 0usize;
    for (model, range) in every_model() {
        for draw in 0..200 {
            let xb = state_box(&mut rng, &range);
            let sub = sub_box(&mut rng, &xb);
            let (tb, rb) = param_boxes(model.as_ref(), &mut rng, draw % 2 == 0);
            let big = all_outputs(model.as_ref(), &xb, (&tb, &rb), &natural);
            let small = all_outputs(model.as_ref(), &sub, (&tb, &rb), &natural);
            for (j, (s, b)) in small.iter().zip(&big).enumerate() {
                assert!(
                    inside(*s, *b),
                    "{}: output {j} over the sub-box {sub:?} is {s:?}, outside {b:?} over {xb:?}",
                    model.name()
                );
                compared += 1;
            }
        }
    }
    assert!(compared > 10_000, "{compared}");
}

/// The Jacobian-based forms over a sub-box of X: each is monotone in X for a fixed sign pattern, but the
/// remainder form picks the least-penalty pattern from the Jacobian over the box, which may change on a
/// sub-box and give a bound above the box's (its intersection with the natural enclosure stays sound). So the
/// state-box row is not monotone in X in general, and a caller that refines X (the verifier) intersects a
/// cell's enclosure with its parent's. What this test requires is that a sub-box's enclosure and the box's
/// overlap (both contain the sub-box's values), and it reports how often the sub-box's is not inside.
#[test]
fn jacobian_forms_over_sub_boxes() {
    let forms: Vec<Bounding> = boundings()
        .into_iter()
        .filter(|b| b.form != BoundForm::Natural)
        .collect();
    let mut rng = Rng::new(0xB0C5_0012);
    let (mut compared, mut not_inside) = (0usize, 0usize);
    for (model, range) in every_model() {
        for draw in 0..100 {
            let xb = state_box(&mut rng, &range);
            let sub = sub_box(&mut rng, &xb);
            let (tb, rb) = param_boxes(model.as_ref(), &mut rng, draw % 2 == 0);
            let big = all_outputs(model.as_ref(), &xb, (&tb, &rb), &forms);
            let small = all_outputs(model.as_ref(), &sub, (&tb, &rb), &forms);
            for (j, (s, b)) in small.iter().zip(&big).enumerate() {
                compared += 1;
                if s.is_nan() || b.is_nan() {
                    continue;
                }
                assert!(
                    s.lo <= b.hi && b.lo <= s.hi,
                    "{}: output {j} over the sub-box {sub:?} is {s:?}, disjoint from {b:?} over {xb:?}",
                    model.name()
                );
                if !inside(*s, *b) {
                    not_inside += 1;
                }
            }
        }
    }
    println!("Jacobian forms: {not_inside} of {compared} sub-box enclosures not inside the box's");
    assert!(compared > 10_000, "{compared}");
}
