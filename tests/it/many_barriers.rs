//! The fallback and the conflict report at every number of barriers: ring models (`many_barriers_models.rs`,
//! written by `many_barriers_gen.py`) with 30, 100 and 300 barriers, the safe set a regular polygon around
//! the origin, at a state far outside it where no input is feasible. Beyond `DENSE_MAX_ROWS` vertex rows the
//! QP itself is solved by Clarabel; the max-margin fallback and the conflict set use the dense solver with
//! its wide capacity (`DENSE_MAX_WIDE_ROWS`).

use rcbf::{ControlStatus, Fallback, FilterError, Model, QpSolver, RobustController, SafetyFilter};

include!("many_barriers_models.rs");

/// The barrier indices named in a conflict description ("barrier `b17` (rCBF-MM)").
fn named_barriers(names: &[String]) -> Vec<usize> {
    names
        .iter()
        .filter_map(|s| s.strip_prefix("barrier `b"))
        .filter_map(|s| s.split('`').next())
        .map(|s| s.parse().expect("barrier index"))
        .collect()
}

/// An upper bound of $\max_{u \in [-1, 1]^2} \min_{i \in \text{which}} \text{margin}_i(u)$: the maximum over a
/// grid of spacing `step` plus the most a margin can change within `step / 2` in each coordinate
/// ($\sum_j |(L_g h)_j| \le 1.1 (|c_i| + |s_i|) \le 2.2$).
fn max_min_margin_bound<M: Model>(c: &RobustController<M>, which: &[usize], step: f64) -> f64 {
    let k = (2.0 / step).ceil() as usize;
    let mut best = f64::NEG_INFINITY;
    for a in 0..=k {
        for b in 0..=k {
            let u = [
                (-1.0 + a as f64 * step).min(1.0),
                (-1.0 + b as f64 * step).min(1.0),
            ];
            let m = which
                .iter()
                .map(|&i| c.margin(i, &u).unwrap())
                .fold(f64::INFINITY, f64::min);
            best = best.max(m);
        }
    }
    best + 1.1 * 2.0 * step / 2.0
}

fn check<M: Model + Clone>(model: M, n: usize) {
    assert_eq!(model.n_barrier(), n);
    // At x = (5, 0) barrier 0 is h = -4 and needs -t u1 >= 4: no input in the box keeps it.
    let x = [5.0, 0.0];
    let reference = [0.3, 0.2];
    for solver in [QpSolver::Auto, QpSolver::Clarabel] {
        let mut c = RobustController::new(model.clone()).unwrap();
        c.set_solver(solver).unwrap();
        let mut u = [0.0; 2];
        let t0 = std::time::Instant::now();
        let st = c.control(&x, &reference, &mut u);
        let elapsed = t0.elapsed();
        let Ok(ControlStatus::Fallback { worst_margin }) = st else {
            panic!("{n} barriers ({solver:?}): expected the max-margin fallback, got {st:?}");
        };
        assert!(worst_margin < 0.0, "{worst_margin}");
        // The worst barrier is b0 (h = -4): its margin -4 - t u1 is largest at u1 = -1.
        assert!(
            (u[0] + 1.0).abs() <= 1e-6,
            "{n} barriers ({solver:?}): u = {u:?}"
        );
        assert!(u[1].abs() <= 1.0);
        assert!(c.margin(0, &u).unwrap() < 0.0);
        let names = c.describe_conflict();
        let named = named_barriers(&names);
        assert!(
            !named.is_empty() && named.iter().all(|&i| i < n),
            "{n} barriers ({solver:?}): conflict {names:?}"
        );
        // The named barriers alone have no common point in the input box.
        let bound = max_min_margin_bound(&c, &named, 0.02);
        assert!(
            bound < 0.0,
            "{n} barriers ({solver:?}): the conflict {named:?} alone reaches {bound} >= 0"
        );
        eprintln!(
            "{n} barriers ({solver:?}): fallback step {elapsed:?}, u = {u:?}, worst margin {worst_margin}, \
             conflict {names:?}"
        );
        // With Fallback::Fail the same step is the typed error, with the same non-empty conflict.
        c.set_fallback(Fallback::Fail).unwrap();
        match c.control(&x, &reference, &mut u) {
            Err(FilterError::Infeasible { conflict }) => assert_eq!(conflict, names),
            other => panic!("{n} barriers ({solver:?}): expected Infeasible, got {other:?}"),
        }
        // A state inside the polygon is solved normally.
        c.set_fallback(Fallback::MaxMargin).unwrap();
        assert_eq!(
            c.control(&[0.1, 0.0], &reference, &mut u).unwrap(),
            ControlStatus::Solved
        );
    }
    // The safety filter (the same core) with Fallback::Fail.
    let mut f = SafetyFilter::new(model).unwrap();
    f.set_fallback(Fallback::Fail).unwrap();
    let mut u = [0.0; 2];
    match f.filter(&x, &reference, &mut u) {
        Err(FilterError::Infeasible { conflict }) => {
            assert!(!conflict.is_empty(), "{n} barriers: empty conflict");
            assert_eq!(conflict, f.describe_conflict());
        }
        other => panic!("{n} barriers: expected Infeasible, got {other:?}"),
    }
}

#[test]
fn ring_30_barriers_fallback_and_conflict() {
    check(Ring30::default(), 30);
}

#[test]
fn ring_100_barriers_fallback_and_conflict() {
    check(Ring100::default(), 100);
}

#[test]
fn ring_300_barriers_fallback_and_conflict() {
    check(Ring300::default(), 300);
}

#[test]
fn ring_300_affine_barriers_fallback_and_conflict() {
    check(Ring300Affine::default(), 300);
}
