//! The evaluation of issue 17 (`rcbf_models::joint_eval`, `rcbf_models::oracle`) as tests that can fail:
//!
//! - every enclosure of the five non-affine models is sound (`rcbf::testing::check`, no tolerance);
//! - the oracle is honest: its value at (x, u) is attained at a parameter of Θ (re-evaluated here from f, g and
//!   finite differences of h, independently of the generated derivatives), and on a model where the minimum
//!   is known in closed form it finds it;
//! - today's rCBF-MM row is sound against the oracle at every sampled (x, u) of every case: no admitted input
//!   has a negative oracle margin (exactly: the oracle's values are ḣ + α(h) at actual θ, so a negative one
//!   refutes the row);
//! - the joint row (the library's `JointRow::ON` on every barrier) is sound against the oracle at every
//!   sampled pair, admits every pair today's row admits, and at the states whose estimated true margin is at
//!   least 0.05 it admits a robust input of the grid at >= 95 % of them (issue 17), on every case;
//! - the closed loop under adversarial θ*(t), with today's row and with the joint row: no violation of the
//!   true safe set while the rows are met, and the joint row never falls back more often than today's, and
//!   less often in total;
//! - the measured figures are printed (`cargo test -p rcbf-models --test all joint_eval -- --nocapture`).
//!
//! The states per case here (`STATES`) are fewer than the report's 1000 (examples/joint_eval.rs,
//! docs/joint.md) to keep the suite's time modest; the seeds differ, so the two measurements are independent
//! samples.

use rcbf::testing::{check, Config};
use rcbf::{Interval, Model};
use rcbf_models::joint_eval::{
    closed_loop, evaluate, for_each_case, joint, joint_row_margin, oracle_states, today, Case,
    CaseVisitor, JointRowUnderTest, RowUnderTest, TodayRow,
};
use rcbf_models::oracle::ThetaSamples;
use rcbf_models::{Altitude, CompassBoat, GradeBraking, InvertedPendulum, UnicycleObstacle};

const STATES: usize = 300;
const RUNS: usize = 10;

#[test]
fn the_nonaffine_models_pass_the_checks() {
    let cfg = Config::default().seed(17).samples(4_000);
    let reports = [
        check(&UnicycleObstacle::default(), &cfg),
        check(&InvertedPendulum::default(), &cfg),
        check(&GradeBraking::default(), &cfg),
        check(&Altitude::default(), &cfg),
        check(&CompassBoat::default(), &cfg),
    ];
    for r in &reports {
        println!("{r}");
    }
    for r in &reports {
        r.assert_ok();
    }
}

/// ḣ + α(h) at (x, θ, θ̇, u) from f, g and central differences of h alone (no generated derivative).
fn hdot_by_differences<M: Model>(
    m: &M,
    x: &[f64],
    theta: &[f64],
    theta_dot: &[f64],
    u: &[f64],
    gamma: f64,
) -> f64 {
    let (n, k) = (m.n_state(), m.n_input());
    let mut f = vec![0.0; n];
    let mut g = vec![0.0; n * k];
    m.f(x, theta, &mut f);
    m.g(x, theta, &mut g);
    let mut xdot = f.clone();
    for i in 0..n {
        for j in 0..k {
            xdot[i] += g[i * k + j] * u[j];
        }
    }
    let mut s = 0.0;
    let mut z = x.to_vec();
    for i in 0..n {
        let e = 1e-6 * (1.0 + x[i].abs());
        z[i] = x[i] + e;
        let hp = m.barrier(0, &z, theta);
        z[i] = x[i] - e;
        let hm = m.barrier(0, &z, theta);
        z[i] = x[i];
        s += (hp - hm) / (2.0 * e) * xdot[i];
    }
    let mut th = theta.to_vec();
    for i in 0..theta.len() {
        if theta_dot[i] == 0.0 {
            continue;
        }
        let e = 1e-6 * (1.0 + theta[i].abs());
        let old = th[i];
        th[i] = old + e;
        let hp = m.barrier(0, x, &th);
        th[i] = old - e;
        let hm = m.barrier(0, x, &th);
        th[i] = old;
        s += (hp - hm) / (2.0 * e) * theta_dot[i];
    }
    s + gamma * m.barrier(0, x, theta)
}

#[test]
fn the_oracle_values_are_attained_at_parameters_of_the_box() {
    // The unicycle: one barrier, γ = 1, θ = (b, oy) with a rate only for b. At random states and inputs the
    // oracle's sampled minimum is the value at a stored θ; recomputing it from f, g and differences of h, with
    // the θ̇ vertex that minimises the rate term, gives the same number to the differences' accuracy, and no
    // vertex θ̇ gives less at that θ.
    let m = UnicycleObstacle::default();
    let mut rng = rcbf_models::rng::Rng::new(5);
    for _ in 0..50 {
        let x = [
            rng.uniform(-3.0, 3.0),
            rng.uniform(-2.0, 2.0),
            rng.uniform(-3.0, 3.0),
        ];
        let u = [rng.uniform(-1.0, 1.0)];
        let s = ThetaSamples::new(&m, 0, &x, rng.next_u64());
        let (v, idx) = s.sampled_min(&u);
        let theta = s.theta(idx);
        let rate = m.default_rate_box();
        let best = [rate[0].lo, rate[0].hi]
            .iter()
            .map(|&bd| hdot_by_differences(&m, &x, theta, &[bd, 0.0], &u, 1.0))
            .fold(f64::INFINITY, f64::min);
        assert!(
            (best - v).abs() <= 1e-6 * (1.0 + v.abs()),
            "x = {x:?}, u = {u:?}: oracle {v}, differences {best}"
        );
    }
}

/// min over a grid of (β, cur, ox) of ḣ + h for [`CompassBoat`] (h does not depend on θ, so there is no rate
/// term): 2 (p − o)·R(β)(u + (cur, 0)) + h, with `nb` steps of β, the ends of cur (it enters linearly) and
/// `no` steps of ox.
fn boat_reference(x: [f64; 2], u: [f64; 2], nb: usize, no: usize) -> f64 {
    let b = CompassBoat::default().default_param_box();
    let mut reference = f64::INFINITY;
    for i in 0..=nb {
        let beta = b[0].lo + b[0].width() * i as f64 / nb as f64;
        for cur in [b[1].lo, b[1].hi] {
            for k in 0..=no {
                let ox = b[2].lo + b[2].width() * k as f64 / no as f64;
                let (dx, dy) = (x[0] - ox, x[1]);
                let (c, s) = (beta.cos(), beta.sin());
                let (vx, vy) = (u[0] + cur, u[1]);
                let (wx, wy) = (c * vx - s * vy, s * vx + c * vy);
                reference = reference.min(2.0 * (dx * wx + dy * wy) + dx * dx + dy * dy - 1.0);
            }
        }
    }
    reference
}

#[test]
fn the_oracle_finds_a_known_minimum() {
    // CompassBoat: the minimum over a fine grid of Θ is the reference; the oracle's refined value (sampling and
    // pattern search) must be within 1e−7 of it or below it, at a point where it is negative and at one where
    // it is positive (where `margin` refines by itself).
    let m = CompassBoat::default();
    for (x, u) in [([-2.0, 0.5], [0.6, -0.2]), ([-2.0, 1.5], [-0.6, 0.5])] {
        let reference = boat_reference(x, u, 8000, 400);
        let mut s = ThetaSamples::new(&m, 0, &x, 3);
        let refined = s.refined_min(&m, 0, &x, &u);
        let margin = s.margin(&m, 0, &x, &u);
        println!(
            "x = {x:?}, u = {u:?}: oracle {refined} (margin {margin}), grid reference {reference}"
        );
        assert!(
            refined <= reference + 1e-7,
            "the oracle missed the minimum: {refined} > {reference}"
        );
        assert_eq!(margin >= 0.0, reference >= 0.0, "the sign differs");
    }
}

/// The static measurement of every case with today's row and with the joint row: soundness of both, the
/// joint row's gain and its 95 % asserted, figures printed.
struct Soundness {
    failures: Vec<String>,
}

impl CaseVisitor for Soundness {
    fn visit<M: Model + Clone>(&mut self, case: Case<M>) {
        let (grid, states) = oracle_states(&case, STATES, 1017);
        let mut row = TodayRow::new(case.model.clone()).unwrap();
        let r = evaluate(&mut row, &grid, &states);
        println!(
            "{}: {} states x {} inputs; today's row admits {:.3} of the true robust set ({}/{}), a robust input at {:.3} of the states with margin >= 0.05 ({}/{}); unsound pairs {}",
            case.name,
            r.states,
            grid.len(),
            r.fraction_admitted(),
            r.admitted_robust,
            r.robust_pairs,
            r.fraction_robust_states(),
            r.robust_states_admitting,
            r.robust_states,
            r.unsound
        );
        if r.unsound > 0 {
            self.failures.push(format!(
                "{}: {} admitted pairs with a negative oracle margin, worst {:?}",
                case.name, r.unsound, r.worst_unsound
            ));
        }
        if r.robust_pairs == 0 || r.robust_states == 0 {
            self.failures
                .push(format!("{}: nothing robust was sampled: {r:?}", case.name));
        }
        let mut jrow = JointRowUnderTest::new(case.model.clone()).unwrap();
        let j = evaluate(&mut jrow, &grid, &states);
        println!(
            "{}: the joint row admits {:.3} of the true robust set ({}/{}), a robust input at {:.3} of the states with margin >= 0.05 ({}/{}); unsound pairs {}",
            case.name,
            j.fraction_admitted(),
            j.admitted_robust,
            j.robust_pairs,
            j.fraction_robust_states(),
            j.robust_states_admitting,
            j.robust_states,
            j.unsound
        );
        if j.unsound > 0 {
            self.failures.push(format!(
                "{}: the joint row admits {} pairs with a negative oracle margin, worst {:?}",
                case.name, j.unsound, j.worst_unsound
            ));
        }
        if j.admitted_robust < r.admitted_robust {
            self.failures.push(format!(
                "{}: the joint row admits fewer robust pairs ({}) than today's ({})",
                case.name, j.admitted_robust, r.admitted_robust
            ));
        }
        if j.fraction_robust_states() < 0.95 {
            self.failures.push(format!(
                "{}: the joint row admits a robust input at only {}/{} of the states with margin >= 0.05",
                case.name, j.robust_states_admitting, j.robust_states
            ));
        }
    }
}

#[test]
fn todays_and_the_joint_row_are_sound_and_the_joint_row_admits_95_percent() {
    let mut v = Soundness {
        failures: Vec::new(),
    };
    for_each_case(&mut v);
    assert!(v.failures.is_empty(), "{:#?}", v.failures);
}

/// The joint row against today's row: the joint row must admit everything today's admits (⊇) at every
/// sampled pair.
struct Adapter {
    failures: Vec<String>,
}

impl CaseVisitor for Adapter {
    fn visit<M: Model + Clone>(&mut self, case: Case<M>) {
        let grid = case.u_grid();
        let mut today_row = TodayRow::new(case.model.clone()).unwrap();
        let mut filter = joint(case.model.clone()).unwrap();
        let mut rng = rcbf_models::rng::Rng::new(23);
        for k in 0..40 {
            let x = case.sample_state(&mut rng, k);
            for u in &grid {
                let t = today_row.margin(&x, u);
                let j = (0..case.model.n_barrier())
                    .map(|i| joint_row_margin(&mut filter, i, &x, u).unwrap())
                    .fold(f64::INFINITY, f64::min);
                if t >= 0.0 && j < 0.0 {
                    self.failures.push(format!(
                        "{}: x = {x:?}, u = {u:?}: today {t}, joint {j}",
                        case.name
                    ));
                }
            }
        }
    }
}

#[test]
fn the_joint_row_admits_everything_todays_row_admits() {
    let mut v = Adapter {
        failures: Vec::new(),
    };
    for_each_case(&mut v);
    assert!(
        v.failures.is_empty(),
        "{:#?}",
        &v.failures[..v.failures.len().min(5)]
    );
}

struct Loops {
    failures: Vec<String>,
    today_fallbacks: usize,
    joint_fallbacks: usize,
}

impl CaseVisitor for Loops {
    fn visit<M: Model + Clone>(&mut self, case: Case<M>) {
        let r = closed_loop(&case, today, RUNS, 900).unwrap();
        let j = closed_loop(&case, joint, RUNS, 900).unwrap();
        println!(
            "{}: joint row: {} fallback steps in {} runs (today {} in {}), {} runs with h < 0 ({} while the rows were met), clean min h {:.3e}",
            case.name,
            j.fallback_steps,
            j.runs_with_fallback,
            r.fallback_steps,
            r.runs_with_fallback,
            j.violations,
            j.clean_violations,
            j.clean_min_h
        );
        if j.clean_violations > 0 || j.errors.0 > 0 {
            self.failures
                .push(format!("{} (joint row): {j:?}", case.name));
        }
        if j.fallback_steps > r.fallback_steps {
            self.failures.push(format!(
                "{}: the joint row falls back more often ({}) than today's ({})",
                case.name, j.fallback_steps, r.fallback_steps
            ));
        }
        self.today_fallbacks += r.fallback_steps;
        self.joint_fallbacks += j.fallback_steps;
        println!(
            "{}: {} runs, {} steps, {} fallback steps in {} runs, {} runs with h < 0 ({} while the rows were met), min h {:.3e} (clean {:.3e})",
            case.name,
            r.runs,
            r.steps,
            r.fallback_steps,
            r.runs_with_fallback,
            r.violations,
            r.clean_violations,
            r.min_h,
            r.clean_min_h
        );
        if r.clean_violations > 0 || r.errors.0 > 0 {
            self.failures.push(format!("{}: {r:?}", case.name));
        }
    }
}

#[test]
fn the_closed_loops_stay_safe_while_the_rows_are_met() {
    let mut v = Loops {
        failures: Vec::new(),
        today_fallbacks: 0,
        joint_fallbacks: 0,
    };
    for_each_case(&mut v);
    assert!(v.failures.is_empty(), "{:#?}", v.failures);
    assert!(
        v.joint_fallbacks < v.today_fallbacks,
        "the joint row does not fall back less often: {} against today's {}",
        v.joint_fallbacks,
        v.today_fallbacks
    );
}

#[test]
fn the_unicycle_enclosure_of_lg_h_straddles_zero_heading_at_the_obstacle() {
    // The case the joint row is for: at (−2, 0) heading at the obstacle, the enclosure of L_g h over Θ contains
    // both signs, so today's row charges either turn with its worst sign.
    let m = UnicycleObstacle::default();
    let mut lg = [Interval::ZERO];
    let q = m.barrier_row(
        0,
        &[-2.0, 0.0, 0.0],
        rcbf::ParamBoxes::new(m.default_param_box(), m.default_rate_box()),
        m.barrier_bounding(0),
        &mut lg,
    );
    assert!(lg[0].lo < 0.0 && lg[0].hi > 0.0, "L_g h = {}", lg[0]);
    assert!(q.is_finite());
}

/// A row that admits more than today's: its margin shifted up.
struct Shifted<R>(R, f64);

impl<R: RowUnderTest> RowUnderTest for Shifted<R> {
    fn margin(&mut self, x: &[f64], u: &[f64]) -> f64 {
        self.0.margin(x, u) + self.1
    }
}

#[test]
fn the_soundness_count_refutes_a_row_that_admits_too_much() {
    // The soundness check can fail: today's unicycle row shifted up by 0.5 (a row that forgets a part of the
    // worst case) admits inputs whose oracle margin is negative, and the count sees them.
    struct One(usize);
    impl CaseVisitor for One {
        fn visit<M: Model + Clone>(&mut self, case: Case<M>) {
            if case.name != "UnicycleObstacle" {
                return;
            }
            let (grid, states) = oracle_states(&case, 100, 4);
            let honest = evaluate(
                &mut TodayRow::new(case.model.clone()).unwrap(),
                &grid,
                &states,
            );
            let shifted = evaluate(
                &mut Shifted(TodayRow::new(case.model.clone()).unwrap(), 0.5),
                &grid,
                &states,
            );
            assert_eq!(honest.unsound, 0);
            println!(
                "shifted row: {} unsound pairs of {}",
                shifted.unsound, shifted.pairs
            );
            self.0 = shifted.unsound;
        }
    }
    let mut v = One(0);
    for_each_case(&mut v);
    assert!(v.0 > 0, "the shifted row was not refuted");
}
