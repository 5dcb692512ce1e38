//! Soundness at a state: the enclosures over Θ × Θ_d at a random state x (every `Bounding` of
//! `barrier_enclosure`, and `barrier_row` with the barrier's declared bounding, the row the filter uses; the Lyapunov enclosure over Θ; the
//! `bound` items by every form) against the point values at the points of the box, with no tolerance.
//!
//! Boxes alternate between the configured Θ × Θ_d and a random sub-box of it around a random point (tight boxes
//! are where a missing outward rounding shows).

use crate::compare::{bounding_label, boundings, box_text, Place, Sink};
use crate::config::{BoundItem, Setup};
use crate::report::{Check, Line};
use crate::rng::Rng;
use crate::sample::{explore, Acc};
use rcbf_runtime::{BoundForm, Bounding, Interval, Model, ParamBoxes};

/// A random point of a box.
pub(crate) fn draw(rng: &mut Rng, b: &[Interval]) -> Vec<f64> {
    b.iter().map(|iv| rng.uniform(iv.lo, iv.hi)).collect()
}

/// A random sub-box of `b` that contains the point `p`.
pub(crate) fn sub_box_around(rng: &mut Rng, b: &[Interval], p: &[f64]) -> Vec<Interval> {
    b.iter()
        .zip(p)
        .map(|(iv, &x)| {
            let lo = rng.uniform(iv.lo, x);
            let hi = rng.uniform(x, iv.hi);
            Interval::new(lo.min(x), hi.max(x))
        })
        .collect()
}

/// The parameter boxes of box number `k`: the configured ones for even `k`, a random sub-box otherwise.
pub(crate) fn param_boxes(
    setup: &Setup,
    rng: &mut Rng,
    k: usize,
) -> (Vec<Interval>, Vec<Interval>) {
    if k % 2 == 0 {
        return (setup.theta.clone(), setup.theta_dot.clone());
    }
    let th = draw(rng, &setup.theta);
    let thd = draw(rng, &setup.theta_dot);
    (
        sub_box_around(rng, &setup.theta, &th),
        sub_box_around(rng, &setup.theta_dot, &thd),
    )
}

/// The number of boxes for `samples` random points at `per_box` per box.
pub(crate) fn n_boxes(samples: usize, per_box: usize) -> usize {
    samples.div_ceil(per_box).max(1)
}

/// The names of a barrier's outputs at a point, in the order of the evaluator: q, L_g h per input, h, α(h),
/// L_f h, L_f h + α(h), the rate term, ∂h/∂θ per parameter.
pub(crate) fn barrier_outputs<M: Model + ?Sized>(model: &M, i: usize) -> Vec<String> {
    let b = model.barrier_names()[i];
    let mut v = vec![format!("{b}: q")];
    v.extend(
        model
            .input_names()
            .iter()
            .map(|u| format!("{b}: L_g h[{u}]")),
    );
    for w in [
        "h",
        "alpha(h)",
        "L_f h",
        "L_f h + alpha(h)",
        "dh/dtheta * rate",
    ] {
        v.push(format!("{b}: {w}"));
    }
    v.extend(model.param_names().iter().map(|t| format!("{b}: dh/d{t}")));
    v
}

/// Barrier `i` at `boxes` random states.
pub(crate) fn barrier<M: Model + ?Sized>(
    model: &M,
    i: usize,
    setup: &Setup,
    (boxes, per_box): (usize, usize),
    rng: &mut Rng,
    sink: &mut Sink,
) -> Vec<Line> {
    let (m, p) = (model.n_input(), model.n_param());
    let names = barrier_outputs(model, i);
    let bs = boundings();
    let forms: Vec<String> = bs.iter().map(|&b| bounding_label(b)).collect();
    let natural = ["natural".to_string()];
    let mut accs: Vec<Acc> = names
        .iter()
        .enumerate()
        .map(|(j, n)| {
            let line = Line::new(n.clone(), Check::Soundness);
            Acc::new(line, if j <= m { &forms } else { &natural })
        })
        .collect();
    let climb: Vec<usize> = (0..=m).collect();
    let (mut lg, mut dh) = (vec![0.0; m], vec![0.0; p]);
    let (mut lgi, mut dhi) = (vec![Interval::ZERO; m], vec![Interval::ZERO; p]);
    let mut rows = vec![Interval::ZERO; m];
    let declared = model.barrier_bounding(i);
    for k in 0..boxes {
        let x = draw(rng, &setup.states);
        let (tb, rb) = param_boxes(setup, rng, k);
        let pb = ParamBoxes::new(&tb, &rb);
        // Every enclosure of the box: per bounding, the outputs from barrier_enclosure, then q and L_g h from
        // barrier_row.
        let mut encl: Vec<(Vec<Interval>, Vec<Interval>)> = Vec::with_capacity(bs.len());
        for &b in &bs {
            let en = model.barrier_enclosure(i, &x, pb, b, &mut lgi, &mut dhi);
            let mut all = vec![en.q];
            all.extend(&lgi);
            all.extend([en.h, en.alpha_h, en.lf_h, en.lf_h_alpha, en.rate_term]);
            all.extend(&dhi);
            // The row the filter forms: barrier_row with the barrier's declared bounding only (with the others
            // it equals barrier_enclosure's q and L_g h, which are checked above).
            let mut row = Vec::new();
            if b == declared {
                row.push(model.barrier_row(i, &x, pb, b, &mut rows));
                row.extend(&rows);
            }
            encl.push((all, row));
        }
        let space: Vec<Interval> = [&tb[..], &rb[..]].concat();
        let mut eval = |z: &[f64], out: &mut [f64]| {
            let pt = model.barrier_point(i, &x, &z[..p], &z[p..], &mut lg, &mut dh);
            out[0] = pt.q;
            out[1..=m].copy_from_slice(&lg);
            out[m + 1..m + 6].copy_from_slice(&[
                pt.h,
                pt.alpha_h,
                pt.lf_h,
                pt.lf_h_alpha,
                pt.rate_term,
            ]);
            out[m + 6..].copy_from_slice(&dh);
        };
        let (seen, count) = explore(&space, names.len(), &mut eval, per_box, &climb, rng);
        let split = |z: &[f64]| (x.clone(), z[..p].to_vec(), z[p..].to_vec());
        let text = || format!("Θ = {}, Θ_d = {}", box_text(&tb), box_text(&rb));
        let place = Place {
            split: &split,
            boxes: &text,
        };
        let (mut lg2, mut dh2) = (vec![Interval::ZERO; m], vec![Interval::ZERO; p]);
        for (j, acc) in accs.iter_mut().enumerate() {
            acc.line.points += count;
            acc.line.boxes += 1;
            let mut nat = |z: &[f64]| {
                let (t, r): (Vec<Interval>, Vec<Interval>) = (
                    z[..p].iter().map(|&v| Interval::point(v)).collect(),
                    z[p..].iter().map(|&v| Interval::point(v)).collect(),
                );
                let b = Bounding {
                    form: BoundForm::Natural,
                    joint: true,
                };
                let en =
                    model.barrier_enclosure(i, &x, ParamBoxes::new(&t, &r), b, &mut lg2, &mut dh2);
                let mut all = vec![en.q];
                all.extend(&lg2);
                all.extend([en.h, en.alpha_h, en.lf_h, en.lf_h_alpha, en.rate_term]);
                all.extend(&dh2);
                all[j]
            };
            for (f, (all, row)) in encl.iter().enumerate() {
                if j <= m {
                    sink.enclosure(
                        acc,
                        (Some(f), &forms[f]),
                        all[j],
                        &seen[j],
                        &place,
                        &mut nat,
                    );
                    if let Some(&r) = row.get(j) {
                        let label = format!("{}, barrier_row", forms[f]);
                        sink.enclosure(acc, (None, &label), r, &seen[j], &place, &mut nat);
                    }
                } else {
                    // A natural enclosure, whatever the bounding barrier_enclosure was called with.
                    let label = format!("natural, barrier_enclosure with {}", forms[f]);
                    let ratio = (f == 0).then_some(0);
                    sink.enclosure(acc, (ratio, &label), all[j], &seen[j], &place, &mut nat);
                }
            }
        }
    }
    accs.into_iter().map(Acc::finish).collect()
}

/// The Lyapunov function at `boxes` random states: V, α_V(V), L_f V, L_f V + α_V(V), L_g V per input.
pub(crate) fn lyapunov<M: Model + ?Sized>(
    model: &M,
    setup: &Setup,
    (boxes, per_box): (usize, usize),
    rng: &mut Rng,
    sink: &mut Sink,
) -> Vec<Line> {
    let m = model.n_input();
    let mut names: Vec<String> = ["V", "alpha(V)", "L_f V", "L_f V + alpha(V)"]
        .iter()
        .map(|w| format!("V: {w}"))
        .collect();
    names.extend(model.input_names().iter().map(|u| format!("V: L_g V[{u}]")));
    let forms = ["enclosure".to_string()];
    let mut accs: Vec<Acc> = names
        .iter()
        .map(|n| Acc::new(Line::new(n.clone(), Check::Soundness), &forms))
        .collect();
    let climb: Vec<usize> = (0..names.len()).collect();
    let mut lg = vec![0.0; m];
    let mut lgi = vec![Interval::ZERO; m];
    let outputs = |e: rcbf_runtime::LyapunovEnclosure, lgi: &[Interval]| {
        let mut v = vec![e.v, e.alpha_v, e.lf_v, e.lf_v_alpha];
        v.extend(lgi);
        v
    };
    for k in 0..boxes {
        let x = draw(rng, &setup.states);
        let (tb, _) = param_boxes(setup, rng, k);
        let Some(en) = model.lyapunov_enclosure(&x, &tb, &mut lgi) else {
            return Vec::new();
        };
        let encl = outputs(en, &lgi);
        let mut eval = |z: &[f64], out: &mut [f64]| {
            if let Some(pt) = model.lyapunov_point(&x, z, &mut lg) {
                out[..4].copy_from_slice(&[pt.v, pt.alpha_v, pt.lf_v, pt.lf_v_alpha]);
                out[4..].copy_from_slice(&lg);
            } else {
                out.fill(f64::NAN);
            }
        };
        let (seen, count) = explore(&tb, names.len(), &mut eval, per_box, &climb, rng);
        let split = |z: &[f64]| (x.clone(), z.to_vec(), Vec::new());
        let text = || format!("Θ = {}", box_text(&tb));
        let place = Place {
            split: &split,
            boxes: &text,
        };
        let mut lg2 = vec![Interval::ZERO; m];
        for (j, acc) in accs.iter_mut().enumerate() {
            acc.line.points += count;
            acc.line.boxes += 1;
            let mut nat = |z: &[f64]| {
                let t: Vec<Interval> = z.iter().map(|&v| Interval::point(v)).collect();
                model
                    .lyapunov_enclosure(&x, &t, &mut lg2)
                    .map_or(Interval::NAN, |e| outputs(e, &lg2)[j])
            };
            sink.enclosure(
                acc,
                (Some(0), "lyapunov_enclosure"),
                encl[j],
                &seen[j],
                &place,
                &mut nat,
            );
        }
    }
    accs.into_iter().map(Acc::finish).collect()
}

/// A `bound` item at `boxes` random states, by every form. An `Err` is accepted where the natural form says
/// the quantity is undefined on the box (`EnclosureError::Undefined`, which the natural form decides alone) and
/// counted; `Inconsistent` is a failure (the forms disagreed).
pub(crate) fn bound_item(
    item: &BoundItem,
    setup: &Setup,
    (boxes, per_box): (usize, usize),
    rng: &mut Rng,
    sink: &mut Sink,
) -> Line {
    let forms: Vec<String> = BoundForm::ALL.iter().map(|f| format!("{f:?}")).collect();
    let mut acc = Acc::new(
        Line::new(format!("bound: {}", item.name), Check::Soundness),
        &forms,
    );
    for k in 0..boxes {
        let x = draw(rng, &setup.states);
        let (tb, _) = param_boxes(setup, rng, k);
        let encl = BoundForm::ALL.map(|f| (item.enclosure)(&x, &tb, f));
        let mut eval = |z: &[f64], out: &mut [f64]| out[0] = (item.value)(&x, z);
        let (seen, count) = explore(&tb, 1, &mut eval, per_box, &[0], rng);
        acc.line.points += count;
        acc.line.boxes += 1;
        let split = |z: &[f64]| (x.clone(), z.to_vec(), Vec::new());
        let text = || format!("Θ = {}", box_text(&tb));
        let place = Place {
            split: &split,
            boxes: &text,
        };
        let mut nat = |z: &[f64]| {
            let t: Vec<Interval> = z.iter().map(|&v| Interval::point(v)).collect();
            (item.enclosure)(&x, &t, BoundForm::Natural).unwrap_or(Interval::NAN)
        };
        for (f, e) in encl.iter().enumerate() {
            match e {
                Ok(e) => {
                    let label = forms[f].clone();
                    sink.enclosure(&mut acc, (Some(f), &label), *e, &seen[0], &place, &mut nat);
                }
                Err(rcbf_runtime::EnclosureError::Undefined { .. }) => acc.line.unbounded += 1,
                Err(err) => {
                    let (state, theta, _) = split(&seen[0].min_at);
                    let (quantity, detail) =
                        (acc.line.quantity.clone(), format!("{err} over {}", text()));
                    sink.fail(&mut acc.line, || crate::report::Failure {
                        quantity,
                        check: Check::Soundness,
                        form: Some(forms[f].clone()),
                        state,
                        theta,
                        theta_dot: Vec::new(),
                        value: seen[0].min,
                        enclosure: None,
                        expected: None,
                        detail,
                    });
                }
            }
        }
    }
    acc.finish()
}
