//! The verifier on hand-written linear models whose conditions are known in closed form: where the brake's
//! row can be met, where the funnel's two walls conflict, and the report's behaviour (exit status, errors,
//! budget, progress, determinism, JSON).

use crate::common;

use std::sync::atomic::{AtomicU64, Ordering};

use common::{brake, brake_condition, brake_gain, funnel, json_ok, Linear};
use rcbf_interval::Interval;
use rcbf_runtime::{BarrierMethod, Model};
use rcbf_verify::{verify, Config, JointStatus, Report, Status, Stop, VerifyError};

/// The closed-form condition of the brake family (see `common::brake`) at the cell's worst corner (largest p
/// and v: the condition decreases in both), with the input term `gain * amax`.
fn condition_at_worst(gain_amax: f64, leaf: &rcbf_verify::Leaf) -> Interval {
    let p = Interval::point(leaf.cell[0].hi);
    let v = Interval::point(leaf.cell[1].hi);
    brake_condition(gain_amax, 1.0, p, v)
}

/// Every proven cell lies where the condition holds, every refuted cell meets the set where it fails (both
/// tested with the rigorous interval value at the worst corner: `hi >= 0` cannot fail where the condition
/// holds, `lo < 0` cannot fail where it fails).
fn check_brake_agrees(report: &Report, gain_amax: f64) {
    let (mut proven, mut refuted) = (0, 0);
    for leaf in &report.leaves {
        let c = condition_at_worst(gain_amax, leaf);
        match leaf.status[0] {
            Status::Proven => {
                proven += 1;
                assert!(
                    c.hi >= 0.0,
                    "proven cell {:?} where the condition fails ({c})",
                    leaf.cell
                );
            }
            Status::Refuted => {
                refuted += 1;
                assert!(
                    c.lo < 0.0,
                    "refuted cell {:?} where the condition holds ({c})",
                    leaf.cell
                );
            }
            _ => {}
        }
    }
    assert!(
        proven > 0 && refuted > 0,
        "{proven} proven, {refuted} refuted"
    );
}

fn run(model: &Linear, config: &Config<'_>) -> Report {
    let report = verify(model, config).expect("verify runs");
    println!("{report}");
    json_ok(&report.to_json())
        .unwrap_or_else(|e| panic!("invalid JSON ({e}):\n{}", report.to_json()));
    // The leaves tile the region (depths below 53: the sum of their volumes is exact).
    let total: f64 = report.leaves.iter().map(|l| l.volume()).sum();
    assert_eq!(total, 1.0);
    report
}

#[test]
fn brake_mm_agrees_with_the_closed_form() {
    let model = brake(1.0, 1.0, BarrierMethod::MixedMonotone);
    let report = run(&model, &Config::new().band(0.1).max_depth(18).threads(2));
    assert_eq!(report.exit_code(), 1);
    let b = &report.barriers[0];
    assert!(b.counterexamples > 0);
    assert!(b.fractions.decided() >= 0.99, "{:?}", b.fractions);
    assert!(
        b.fractions.refuted > 0.05 && b.fractions.proven > 0.05,
        "{:?}",
        b.fractions
    );
    check_brake_agrees(&report, 1.0);
    assert!(common::check_counterexamples(&model, &report) > 0);
    assert_eq!(common::check_proven(&model, &report, 100_000, 1), 100_000);
    // The worst counterexample is where the condition is most negative: largest v, smallest h.
    let w = &b.worst[0];
    assert!(
        w.worst_value < 0.0 && w.margin <= w.worst_value + 1e-9,
        "{w:?}"
    );
}

#[test]
fn brake_affine_agrees_with_the_closed_form() {
    let model = brake(1.0, 1.0, BarrierMethod::Affine);
    let report = run(&model, &Config::new().band(0.1).max_depth(18));
    assert_eq!(report.exit_code(), 1);
    assert!(report.barriers[0].fractions.decided() >= 0.99);
    check_brake_agrees(&report, 1.0);
    assert!(common::check_counterexamples(&model, &report) > 0);
    assert_eq!(common::check_proven(&model, &report, 100_000, 2), 100_000);
}

#[test]
fn uncertain_gain_both_methods() {
    // L_g h = −(1 + k), k ∈ [−0.5, 0.5]: braking earns 0.5 amax at worst.
    for method in [BarrierMethod::MixedMonotone, BarrierMethod::Affine] {
        let model = brake_gain(2.0, method);
        let report = run(&model, &Config::new().band(0.1).max_depth(16));
        assert_eq!(report.exit_code(), 1, "{method:?}");
        check_brake_agrees(&report, 1.0);
        assert!(common::check_counterexamples(&model, &report) > 0);
        assert_eq!(common::check_proven(&model, &report, 100_000, 3), 100_000);
    }
}

#[test]
fn a_valid_barrier_is_proven_everywhere() {
    let model = brake(10.0, 1.0, BarrierMethod::MixedMonotone);
    let report = run(&model, &Config::new());
    assert_eq!(report.exit_code(), 0);
    assert!(report.all_proven());
    let f = report.barriers[0].fractions;
    assert_eq!((f.proven, f.refuted, f.undecided), (1.0, 0.0, 0.0));
    assert!(f.band_volume > 0.0);
    assert!(report
        .to_string()
        .ends_with("verify result: ok: every band proven"));
    assert_eq!(common::check_proven(&model, &report, 100_000, 4), 100_000);
}

#[test]
fn the_safe_set_fails_where_the_band_does_and_more() {
    let model = brake(1.0, 1.0, BarrierMethod::MixedMonotone);
    let band = run(&model, &Config::new().band(0.1).max_depth(14));
    let safe = run(&model, &Config::new().safe_set(true).max_depth(14));
    assert!(safe.barriers[0].fractions.band_volume > 2.0 * band.barriers[0].fractions.band_volume);
    assert_eq!(safe.exit_code(), 1);
    check_brake_agrees(&safe, 1.0);
    assert_eq!(common::check_proven(&model, &safe, 100_000, 5), 100_000);
}

#[test]
fn funnel_walls_are_valid_alone_and_conflict_at_the_apex() {
    for method in [BarrierMethod::MixedMonotone, BarrierMethod::Affine] {
        let model = funnel(0.5, method);
        let report = run(&model, &Config::new().band(0.05).max_depth(16));
        for b in &report.barriers {
            assert_eq!(b.counterexamples, 0, "{method:?}: wall {} alone", b.name);
            assert_eq!(b.fractions.refuted_cells, 0);
        }
        let j = report.joint.as_ref().expect("two barriers");
        assert!(
            j.counterexamples > 0 && j.fractions.refuted > 0.0,
            "{method:?}: {j:?}"
        );
        assert_eq!(report.exit_code(), 1);
        // The sum of the two rows needs u_y ≥ 1.3 − y: jointly proven cells lie at y ≥ 0.3, refuted ones reach
        // below it.
        for leaf in &report.leaves {
            let need = Interval::point(1.3) - Interval::point(leaf.cell[1].lo);
            match leaf.joint {
                JointStatus::Proven => assert!(need.lo <= 1.0, "joint proven at {:?}", leaf.cell),
                JointStatus::Refuted => assert!(need.hi > 1.0, "joint refuted at {:?}", leaf.cell),
                _ => {}
            }
        }
        assert!(common::check_counterexamples(&model, &report) > 0);
        assert_eq!(common::check_proven(&model, &report, 100_000, 6), 100_000);
    }
}

#[test]
fn the_thread_count_does_not_change_the_result() {
    let model = funnel(0.5, BarrierMethod::MixedMonotone);
    let config = |t| Config::new().band(0.05).max_depth(12).threads(t);
    let one = verify(&model, &config(1)).unwrap();
    let two = verify(&model, &config(2)).unwrap();
    assert_eq!(one.threads, 1);
    assert_eq!(one.leaves, two.leaves);
    assert_eq!(one.barriers, two.barriers);
    assert_eq!(one.joint, two.joint);
    assert_eq!(one.cells_evaluated, two.cells_evaluated);
}

#[test]
fn a_dyn_model_works() {
    let model = brake(1.0, 1.0, BarrierMethod::MixedMonotone);
    let dynm: &(dyn Model + Sync) = &model;
    let a = verify(dynm, &Config::new().max_depth(8)).unwrap();
    let b = verify(&model, &Config::new().max_depth(8)).unwrap();
    assert_eq!(a.leaves, b.leaves);
}

#[test]
fn undecided_cells_and_no_counterexample_give_exit_status_2() {
    let model = brake(1.0, 1.0, BarrierMethod::MixedMonotone);
    let report = run(&model, &Config::new().max_depth(0).samples(0));
    assert_eq!(report.leaves.len(), 1);
    assert_eq!(report.leaves[0].status[0], Status::Undecided);
    assert_eq!(report.exit_code(), 2);
    assert!(report.to_string().contains("UNDECIDED"));
}

#[test]
fn the_cell_budget_stops_the_search_and_progress_is_reported() {
    let model = brake(1.0, 1.0, BarrierMethod::MixedMonotone);
    let calls = AtomicU64::new(0);
    let last = AtomicU64::new(0);
    let config = Config::new().max_cells(300).progress(|p| {
        calls.fetch_add(1, Ordering::Relaxed);
        assert!(p.cells_evaluated >= last.load(Ordering::Relaxed));
        last.store(p.cells_evaluated, Ordering::Relaxed);
        assert!(p.level_done <= p.level_len);
    });
    let report = verify(&model, &config).unwrap();
    drop(config);
    assert_eq!(report.stopped, Some(Stop::CellLimit));
    assert!((300..=301).contains(&report.cells_evaluated));
    assert!(calls.load(Ordering::Relaxed) > 0);
    assert_eq!(last.load(Ordering::Relaxed), report.cells_evaluated);
    assert!(report.leaves.iter().all(|l| l.evaluated));
    // The leaves still tile the region: their volumes sum to 1.
    let total: f64 = report.leaves.iter().map(|l| l.volume()).sum();
    assert_eq!(total, 1.0);
    // A budget of nothing leaves the region itself, unevaluated.
    let none = verify(&model, &Config::new().max_cells(0)).unwrap();
    assert_eq!(none.leaves.len(), 1);
    assert!(!none.leaves[0].evaluated);
    assert_eq!(none.exit_code(), 2);
    assert!(report.to_string().contains("stopped at the cell budget"));
    assert!(report.to_json().contains("\"stopped\": \"cell_limit\""));
}

#[test]
fn a_time_limit_of_zero_stops_before_the_first_cell() {
    let model = brake(1.0, 1.0, BarrierMethod::MixedMonotone);
    let report = verify(&model, &Config::new().time_limit(std::time::Duration::ZERO)).unwrap();
    assert_eq!(report.stopped, Some(Stop::TimeLimit));
    assert_eq!(report.cells_evaluated, 0);
    assert_eq!(report.exit_code(), 2);
    assert!(report.to_json().contains("\"stopped\": \"time_limit\""));
}

#[test]
fn configuration_errors_name_the_remedy() {
    let mut model = brake(1.0, 1.0, BarrierMethod::MixedMonotone);
    let iv = Interval::new;
    let err = |m: &Linear, c: Config<'_>| verify(m, &c).unwrap_err();
    assert!(matches!(
        err(&model, Config::new().region(&[iv(0.0, 1.0)])),
        VerifyError::Dimension(_)
    ));
    assert!(matches!(
        err(&model, Config::new().region(&[iv(1.0, 0.0), iv(0.0, 1.0)])),
        VerifyError::InvalidInterval {
            what: "region",
            index: 0,
            ..
        }
    ));
    assert!(matches!(
        err(&model, Config::new().input_box(&[Interval::ENTIRE])),
        VerifyError::UnboundedInput { name: "a", .. }
    ));
    assert!(matches!(
        err(&model, Config::new().band(0.0)),
        VerifyError::InvalidBand { .. }
    ));
    assert!(matches!(
        err(&model, Config::new().band(f64::NAN)),
        VerifyError::InvalidBand { .. }
    ));
    assert!(matches!(
        err(&model, Config::new().band_for(3, 0.1)),
        VerifyError::BarrierIndex { index: 3, count: 1 }
    ));
    assert!(err(&model, Config::new().input_box(&[Interval::ENTIRE]))
        .to_string()
        .contains("Config::input_box"));
    model.region = None;
    let e = err(&model, Config::new());
    assert_eq!(e, VerifyError::NoRegion);
    assert!(e.to_string().contains("region"));
    model.region = brake(1.0, 1.0, BarrierMethod::MixedMonotone).region;
    model.state_box = false;
    assert!(matches!(
        err(&model, Config::new()),
        VerifyError::NoStateBox { .. }
    ));
    model.state_box = true;
    model.barriers.clear();
    assert!(matches!(
        err(&model, Config::new()),
        VerifyError::NoBarrier { .. }
    ));
}

#[test]
fn the_default_band_is_one_percent_of_the_spread_of_h() {
    let model = brake(1.0, 1.0, BarrierMethod::MixedMonotone);
    let report = verify(&model, &Config::new().max_depth(2)).unwrap();
    // h = 1 + o − p − v at o = 0 over [−2, 2]²: from −3 to 5.
    assert_eq!(report.barriers[0].eps, 0.01 * 8.0);
}
