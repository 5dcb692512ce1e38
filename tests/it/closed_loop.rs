//! Closed loop: the robust safety filter on the known-mass ACC under 200 random true-parameter trajectories
//! θ*(t) — constant, sinusoidal and bang-bang lead-vehicle speeds, random friction coefficients inside Θ —
//! from random initial states near the boundary of the robust safe set.
//!
//! The filter enforces ḣ + γh ≥ 0 for every θ ∈ Θ, θ̇ ∈ Θ_d at each control instant t_k, and the input is then
//! held for one control period T. Within the period the true q(t) = ḣ(t) + γ h(t) can only fall through the
//! motion of the state (the parameter and its rate are covered by the robust condition at every value):
//! q(t) ≥ −L (t − t_k) with L = sup |∂Q/∂v|·|v̇| + |∂Q/∂d|·|ḋ|, Q = ḣ + γh. For this model
//! ∂Q/∂v = −1 − γT_c + T_c F_r'(v)/m, ∂Q/∂d = γ, |v̇| ≤ (u_max + F_r(v))/m, |ḋ| = |v_l − v|. By the comparison
//! lemma, h ≥ −L T / γ =: ε. `epsilon()` evaluates L at the worst case over the region the runs visit
//! (v ≤ 30 m/s, so |v_l − v| ≤ 20 m/s).

use rcbf::{simulate, ControlStatus, Model, QpSolver, SafetyFilter, SimConfig};
use rcbf_models::rng::Rng;
use rcbf_models::scenario::Scenario;
use rcbf_models::{AccKnownMass, AccKnownMassAffine, CruiseController};

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Unfiltered,
    Mm,
    Affine,
}

const PERIOD: f64 = 0.01;
const V_MAX: f64 = 30.0;

fn epsilon(acc: &AccKnownMass) -> f64 {
    let (f1, f2) = (6.0, 0.3); // upper ends of Θ
    let fr_max = 0.15 + f1 * V_MAX + f2 * V_MAX * V_MAX;
    let u_max = 4855.95;
    let dq_dv = 1.0 + acc.gamma * acc.tc + acc.tc * (f1 + 2.0 * f2 * V_MAX) / acc.m;
    let vdot = (u_max + fr_max) / acc.m;
    let ddot = V_MAX - 10.0;
    let l = dq_dv * vdot + acc.gamma * ddot;
    l * PERIOD / acc.gamma
}

struct Outcome {
    min_h: f64,
    /// Failed steps plus fallback steps: either means that the robust row could not be met.
    failures: usize,
    max_v: f64,
    /// (x, u) at every control instant.
    states: Vec<(Vec<f64>, Vec<f64>)>,
}

fn run(seed: u64, mode: Mode) -> Outcome {
    run_with(seed, mode, QpSolver::Auto)
}

fn run_with(seed: u64, mode: Mode, solver: QpSolver) -> Outcome {
    let acc = AccKnownMass::default();
    let mut rng = Rng::new(seed);
    let kind = (seed % 3) as usize;
    let duration = 25.0;
    let scenario = Scenario::random(
        &mut rng,
        acc.default_param_box(),
        acc.default_rate_box(),
        kind,
        duration,
    );
    // Initial state: speed in [10, 14] m/s, robust margin h(x0, θ) ≥ h0 ∈ [0.01, 2] m for all θ ∈ Θ. The robust
    // row is satisfiable with |u| ≤ 4855.95 N only where v − 10 ≲ 4.5 + γ·h_rob (see the model's docs): faster
    // starts this close to the boundary have no safe input at all, whatever the controller.
    let v0 = rng.uniform(10.0, 14.0);
    let h0 = rng.uniform(0.01, 2.0);
    let x0 = [v0, acc.tc * (v0 - 10.0) + h0];
    let nominal = CruiseController::default();
    let mut filter = SafetyFilter::new(acc.clone()).expect("valid boxes");
    let mut filter_l = SafetyFilter::new(AccKnownMassAffine::default()).expect("valid boxes");
    filter.set_solver(solver).expect("solver");
    filter_l.set_solver(solver).expect("solver");
    let cfg = SimConfig {
        control_period: PERIOD,
        substeps: 4,
        duration,
    };
    let traj = simulate(
        &acc,
        &x0,
        |t, th: &mut [f64]| scenario.theta(t, th),
        |_t, x: &[f64], u: &mut [f64]| {
            let k = [nominal.control(&acc, x)];
            match mode {
                Mode::Mm => filter.filter(x, &k, u),
                Mode::Affine => filter_l.filter(x, &k, u),
                Mode::Unfiltered => {
                    u[0] = k[0];
                    Ok::<_, rcbf::FilterError>(ControlStatus::Solved)
                }
            }
        },
        &[-4855.95],
        &cfg,
    )
    .expect("simulation runs");
    Outcome {
        min_h: traj.min_h(0),
        failures: traj.failures() + traj.fallbacks(),
        max_v: traj.records.iter().map(|r| r.x[0]).fold(f64::MIN, f64::max),
        states: traj
            .records
            .iter()
            .map(|r| (r.x.clone(), r.u.clone()))
            .collect(),
    }
}

#[test]
fn dense_and_clarabel_give_the_same_trajectories() {
    // The dense active-set solver (the default) and Clarabel on the same 40 scenarios, MM and L rows: the
    // closed loops must agree to 1e-6 (relative) in every state and input at every control instant.
    let mut worst: f64 = 0.0;
    for seed in 0..40 {
        for mode in [Mode::Mm, Mode::Affine] {
            let d = run_with(seed, mode, QpSolver::Dense);
            let c = run_with(seed, mode, QpSolver::Clarabel);
            assert_eq!(d.failures + c.failures, 0, "seed {seed}: failures");
            assert_eq!(d.states.len(), c.states.len());
            for (k, ((xd, ud), (xc, uc))) in d.states.iter().zip(&c.states).enumerate() {
                for (a, b) in xd.iter().zip(xc) {
                    let e = (a - b).abs() / (1.0 + b.abs());
                    worst = worst.max(e);
                    assert!(e <= 1e-6, "seed {seed} step {k}: x {xd:?} vs {xc:?}");
                }
                let e = (ud[0] - uc[0]).abs() / 4855.95;
                worst = worst.max(e);
                assert!(e <= 1e-6, "seed {seed} step {k}: u {ud:?} vs {uc:?}");
            }
        }
    }
    eprintln!("dense vs Clarabel: largest relative difference over 80 closed loops = {worst:e}");
}

#[test]
fn robust_filter_keeps_the_true_safe_set_under_200_trajectories() {
    let acc = AccKnownMass::default();
    let eps = epsilon(&acc);
    assert!(eps > 0.0 && eps < 0.5, "ε = {eps}");
    let mut worst = f64::INFINITY;
    for seed in 0..200 {
        let o = run(seed, Mode::Mm);
        assert_eq!(o.failures, 0, "seed {seed}: {} QP failures", o.failures);
        assert!(
            o.max_v <= V_MAX,
            "seed {seed}: speed {} leaves the region ε was derived for",
            o.max_v
        );
        assert!(
            o.min_h >= -eps,
            "seed {seed}: min h(x, θ*) = {} < −ε = {}",
            o.min_h,
            -eps
        );
        worst = worst.min(o.min_h);
    }
    eprintln!(
        "robust filter: worst min_t h(x(t), θ*(t)) over 200 runs = {worst:.6} m (ε = {eps:.4} m)"
    );
}

#[test]
fn the_scenarios_are_dangerous_without_the_filter() {
    // The same trajectories with the nominal controller alone: most runs collide with the true safe set's
    // boundary, so the robust test above is not passing because the scenarios are easy.
    let eps = epsilon(&AccKnownMass::default());
    let violating = (0..200)
        .filter(|&s| run(s, Mode::Unfiltered).min_h < -eps)
        .count();
    assert!(
        violating >= 150,
        "only {violating} of 200 unfiltered runs violate the safe set"
    );
}

#[test]
fn affine_filter_keeps_the_true_safe_set_under_200_trajectories() {
    // The same scenarios, initial states and ε with the rCBF-L row (8).
    let eps = epsilon(&AccKnownMass::default());
    let mut worst = f64::INFINITY;
    for seed in 0..200 {
        let o = run(seed, Mode::Affine);
        assert_eq!(o.failures, 0, "seed {seed}: {} QP failures", o.failures);
        assert!(o.max_v <= V_MAX, "seed {seed}: speed {}", o.max_v);
        assert!(
            o.min_h >= -eps,
            "seed {seed}: min h(x, θ*) = {} < −ε = {}",
            o.min_h,
            -eps
        );
        worst = worst.min(o.min_h);
    }
    eprintln!(
        "affine filter: worst min_t h(x(t), θ*(t)) over 200 runs = {worst:.6} m (ε = {eps:.4} m)"
    );
}
