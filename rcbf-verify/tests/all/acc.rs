//! The known-mass ACC over v ∈ [0, 35] m/s, d ∈ [0, 100] m (issue 15's acceptance test): at least 99 % of the
//! band decided within a fixed depth, and the refuted part agrees with the closed-form condition of the MM row.
//!
//! **The condition.** With h = d − T_c (v − v_l), L_f h = T_c F_r(v)/m + v_l − v, L_g h = −T_c/m and
//! ∂h/∂v_l · v̇_l = T_c v̇_l, the row's q is smallest at the least friction (f0, f1, f2) = (0.05, 4, 0.2), v_l = 10
//! and v̇_l = −0.5 (for v ≥ 0), and the best input is full braking u = −u_max, so some input meets the row at
//! (v, d) exactly when
//!
//! C(v, d) = T_c (0.05 + 4 v + 0.2 v²)/m + 10 − v + γ (d − T_c (v − 10)) − 0.5 T_c + T_c u_max/m ≥ 0,
//!
//! the model's documented v − 10 ≲ 4.5 + γ h_rob with h_rob = d − T_c (v − 10). On the region C decreases in v
//! (∂C/∂v = T_c (4 + 0.4 v)/m − 1 − γ T_c < 0) and increases in d, so on a cell it is smallest at (v_hi, d_lo).
//! Every parameter occurs once in q (v_l twice, both increasing), so the filter's enclosure is exact up to
//! rounding and the verifier should agree with C on both sides.
//!
//! **The budget** (depth 20) was measured to fit well within the 60 s on two cores (see the report of the
//! run printed by the test and docs/verify.md); the test asserts the decided fraction at that depth, not the
//! time.

use crate::common;

use rcbf_interval::Interval;
use rcbf_models::{AccKnownMass, AccKnownMassAffine};
use rcbf_runtime::Model;
use rcbf_verify::{verify, Config, Report, Status};

const UMAX: f64 = 4855.95;

fn region() -> [Interval; 2] {
    [Interval::new(0.0, 35.0), Interval::new(0.0, 100.0)]
}

/// C at the point (v, d), as a rigorous interval.
fn condition(m: f64, tc: f64, gamma: f64, v: f64, d: f64) -> Interval {
    let c = Interval::point;
    let (v, d) = (c(v), c(d));
    let fr = c(0.05) + c(4.0) * v + c(0.2) * v * v;
    c(tc) * fr / c(m) + c(10.0) - v + c(gamma) * (d - c(tc) * (v - c(10.0))) - c(0.5 * tc)
        + c(tc) * c(UMAX) / c(m)
}

fn check_agrees(report: &Report, m: f64, tc: f64, gamma: f64) -> (usize, usize) {
    let (mut proven, mut refuted) = (0, 0);
    for leaf in &report.leaves {
        let c = condition(m, tc, gamma, leaf.cell[0].hi, leaf.cell[1].lo);
        match leaf.status[0] {
            Status::Proven => {
                proven += 1;
                assert!(c.hi >= 0.0, "proven cell {:?} where C < 0 ({c})", leaf.cell);
            }
            Status::Refuted => {
                refuted += 1;
                assert!(
                    c.lo < 0.0,
                    "refuted cell {:?} where C >= 0 ({c})",
                    leaf.cell
                );
            }
            _ => {}
        }
    }
    for c in &report.barriers[0].worst {
        let v = condition(m, tc, gamma, c.x[0], c.x[1]);
        assert!(v.lo < 0.0, "counterexample {c:?} where C >= 0 ({v})");
    }
    (proven, refuted)
}

fn run(model: &(dyn Model + Sync), depth: u32) -> Report {
    let report =
        verify(model, &Config::new().region(&region()).max_depth(depth)).expect("verify runs");
    println!("{report}");
    report
}

#[test]
fn known_mass_mm_is_decided_and_agrees_with_the_closed_form() {
    let model = AccKnownMass::default();
    let report = run(&model, 20);
    let b = &report.barriers[0];
    assert_eq!(
        report.exit_code(),
        1,
        "the ACC fails at high speed close to the lead"
    );
    assert!(b.fractions.decided() >= 0.99, "{:?}", b.fractions);
    let (p, r) = check_agrees(&report, model.m, model.tc, model.gamma);
    assert!(p > 0 && r > 0);
    assert!(common::check_counterexamples(&model, &report) > 0);
    assert_eq!(common::check_proven(&model, &report, 100_000, 11), 100_000);
}

#[test]
fn known_mass_affine_is_decided_and_agrees_with_the_closed_form() {
    let model = AccKnownMassAffine::default();
    let report = run(&model, 20);
    let b = &report.barriers[0];
    assert_eq!(report.exit_code(), 1);
    assert!(b.fractions.decided() >= 0.99, "{:?}", b.fractions);
    let (p, r) = check_agrees(&report, model.m, model.tc, model.gamma);
    assert!(p > 0 && r > 0);
    assert!(common::check_counterexamples(&model, &report) > 0);
    assert_eq!(common::check_proven(&model, &report, 100_000, 12), 100_000);
}
