//! The interval evaluator encloses the `f64` evaluator, exactly (no tolerance): for random expressions (and
//! their derivatives, which is what generated code bounds) over random boxes, every finite `f64` value at a
//! point of the box lies in the interval value of the box.

use crate::common;

use common::*;
use rcbf_interval::Interval;
use rcbf_symbolic::{eval_interval, simplify, Differentiator, Env, Graph, Id, Limits, Var};

/// A random box: per variable a centre in [-2, 2] and a width 10^w with w uniform in [-12, log10 2].
fn random_box(rng: &mut Rng) -> [Interval; 3] {
    [0; 3].map(|_| {
        let c = rng.range(-2.0, 2.0);
        let w = 10f64.powf(rng.range(-12.0, 2f64.log10()));
        let (lo, hi) = (c - w / 2.0, c + w / 2.0);
        assert!(lo < hi);
        Interval::new(lo, hi)
    })
}

fn eval_box(g: &Graph, e: Id, b: &[Interval; 3]) -> Interval {
    let x = [b[0], b[2]];
    let th = [b[1]];
    eval_interval(
        g,
        e,
        &Env {
            x: &x,
            u: &[],
            theta: &th,
            theta_dot: &[],
            consts: &[],
        },
    )
}

/// The 8 corners, then uniform points.
fn box_point(rng: &mut Rng, b: &[Interval; 3], k: usize) -> [f64; 3] {
    if k < 8 {
        [0, 1, 2].map(|i| if k >> i & 1 == 0 { b[i].lo } else { b[i].hi })
    } else {
        [0, 1, 2].map(|i| rng.range(b[i].lo, b[i].hi))
    }
}

#[derive(Default, Debug)]
struct Stats {
    boxes: usize,
    nan_boxes: usize,
    unbounded_boxes: usize,
    checked: usize,
    nonfinite_points: usize,
}

fn check(g: &Graph, e: Id, rng: &mut Rng, boxes: usize, points: usize, stats: &mut Stats) {
    for _ in 0..boxes {
        let b = random_box(rng);
        let enc = eval_box(g, e, &b);
        stats.boxes += 1;
        if enc.is_nan() {
            stats.nan_boxes += 1;
            continue;
        }
        if !enc.is_finite() {
            stats.unbounded_boxes += 1;
        }
        assert!(
            enc.lo <= enc.hi,
            "inverted enclosure {enc} of {}",
            g.display(e, &name)
        );
        for k in 0..points {
            let z = box_point(rng, &b, k);
            let v = eval_at(g, e, &z);
            if !v.is_finite() {
                stats.nonfinite_points += 1;
                continue;
            }
            stats.checked += 1;
            assert!(
                enc.contains(v),
                "{v:e} at {z:?} is not in {enc} over box {:?} for {}",
                b.map(|i| i.to_string()),
                g.display(e, &name)
            );
        }
    }
}

#[test]
fn interval_evaluation_encloses_point_evaluation() {
    let mut rng = Rng::new(31337);
    let mut prng = Rng::new(271828);
    let mut stats = Stats::default();
    let mut dstats = Stats::default();
    let mut sstats = Stats::default();
    let expressions = 250;
    for _ in 0..expressions {
        let mut g = Graph::new();
        let e = Gen::new(&mut g, &mut rng).generate().root;
        check(&g, e, &mut prng, 4, 100, &mut stats);
        let d = Differentiator::new().diff(&mut g, e, Var::state(0));
        check(&g, d, &mut prng, 2, 100, &mut dstats);
        let (s, _) = simplify(&mut g, d, Limits::default());
        check(&g, s, &mut prng, 2, 100, &mut sstats);
    }
    for (what, s) in [
        ("expressions", &stats),
        ("derivatives", &dstats),
        ("simplified derivatives", &sstats),
    ] {
        eprintln!(
            "intervals, {what}: {} boxes ({} NaN enclosures, {} unbounded), {} points checked, {} non-finite points skipped",
            s.boxes, s.nan_boxes, s.unbounded_boxes, s.checked, s.nonfinite_points
        );
        assert!(
            2 * (s.nan_boxes + s.unbounded_boxes) < s.boxes,
            "{what}: {s:?}"
        );
        assert!(s.checked > 50 * s.boxes, "{what}: {s:?}");
    }
}

#[test]
fn point_boxes_give_tight_enclosures() {
    // On a degenerate box the enclosure contains the point value and is at most a few ulps wide (relative to
    // the largest intermediate magnitude) for the smooth parts; this catches an evaluator that returns
    // ENTIRE or a wrong-sign interval everywhere (which would satisfy containment trivially).
    let mut rng = Rng::new(99);
    let mut prng = Rng::new(100);
    let (mut tight, mut total) = (0, 0);
    for _ in 0..200 {
        let mut g = Graph::new();
        let e = Gen::new(&mut g, &mut rng).generate().root;
        let z = point(&mut prng);
        let v = eval_at(&g, e, &z);
        if !v.is_finite() {
            continue;
        }
        let b = z.map(Interval::point);
        let enc = eval_box(&g, e, &b);
        total += 1;
        assert!(
            enc.contains(v),
            "{v} not in {enc} for {}",
            g.display(e, &name)
        );
        let m = max_intermediate(&g, e, &z);
        if enc.width() <= 1e-10 * (1.0 + m) {
            tight += 1;
        }
    }
    assert!(total >= 150);
    // Powers, divisions and tan amplify widths; most enclosures are still tight.
    assert!(tight * 10 >= total * 9, "{tight} of {total} tight");
}

#[test]
fn known_enclosures() {
    let mut g = Graph::new();
    let x = g.var(Var::state(0));
    let p = g.var(Var::param(0));
    let b = [
        Interval::new(-1.0, 2.0),
        Interval::new(0.5, 0.75),
        Interval::new(0.0, 0.0),
    ];
    // x^2 over [-1, 2] is [0, 4] (powi, not x*x which would give [-2, 4]).
    let x2 = g.powi(x, 2);
    assert_eq!(eval_box(&g, x2, &b), Interval::new(0.0, 4.0));
    let xx = g.mul(x, x);
    // (A general product is widened by one ulp.)
    assert_eq!(
        eval_box(&g, xx, &b),
        Interval::new((-2.0f64).next_down(), 4.0f64.next_up())
    );
    // x - x is folded to 0 by the smart constructor.
    let z = g.sub(x, x);
    assert_eq!(eval_box(&g, z, &b), Interval::ZERO);
    // 1/p over [0.5, 0.75] is [4/3, 2], outward rounded: each endpoint quotient moved one ulp outward, the
    // exact 2 as well (the interval crate's rounding policy for quotients of boxes).
    let one = g.num(1.0);
    let r = g.div(one, p);
    let i = eval_box(&g, r, &b);
    assert!(
        i.lo == (1.0f64 / 0.75).next_down() && i.hi == 2.0f64.next_up(),
        "{i}"
    );
    // 1/x over a box containing 0 is unbounded, not NaN.
    let r = g.div(one, x);
    assert_eq!(eval_box(&g, r, &b), Interval::ENTIRE);
    // min and max are exact.
    let mn = g.min(x, p);
    assert_eq!(eval_box(&g, mn, &b), Interval::new(-1.0, 0.75));
}
