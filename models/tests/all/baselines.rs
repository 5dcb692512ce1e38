//! The comparison controllers of `rcbf_models::baselines` on the known-mass ACC (paper §4.1, Fig. 1).
//!
//! (a) the update-law signs: pointwise, the composite functions of the adaptive proofs have exactly the time
//!     derivative the rows bound (W = V + ½ θ̃ᵀΓ_V⁻¹θ̃ for the aCLF, h̄ = h_a − ½ θ̃ᵀΓ_h⁻¹θ̃ for the aCBF,
//!     h − ½ θ̃ᵀΓ⁻¹θ̃ for the RaCBF); along simulated trajectories with constant θ*, W does not increase
//!     beyond T (δ_k − α_V(V_k)) + O(T²) per control period, and not at all when δ is negligible;
//! (b) the gain constructors meet the lower bounds of Taylor & Ames and of Lopez et al.;
//! (c) constant lead speed, start 0.3 m inside the true TTC set with an optimistic guess of v_l: RaCBF
//!     violates D − T_c (v − v_l*) ≥ 0 (Fig. 1 left), the oracle does not;
//! (d) the lead vehicle braking at the rate bound from the same start: both adaptive methods violate it.
//!
//! The numbers of (c) and (d) are printed (`cargo test -p rcbf-models --test all baselines:: -- --nocapture`).
//!
//! Scenario of (c) and (d): θ* = (0.05, 4, 0.2, v_l*(t)) (the least friction of Θ), x0 = (14 m/s, 2.1 m), so
//! h(x0, θ*(0)) = 2.1 − 1.8 (14 − 13) = 0.3 m; the initial estimate θ̂0 = (0.1, 5, 0.25, 16): the nominal friction
//! and the fastest lead speed of Θ, admissible but optimistic by 3 m/s. (c): v_l* = 13 m/s constant; (d): v_l*
//! starts at 13 m/s and falls at 0.5 m/s² (the rate bound), reflecting at 10 m/s (a bang-bang profile of
//! `scenario.rs`). Control period 10 ms, 10 RK4 sub-steps, 20 s; the simulator's fallback when a QP fails is
//! full braking. A guess equal to v_l*(0) gave no violation for RaCBF in any run tried (its update law drives
//! v̂_l down to 10 m/s at rate γ_a ≥ ‖ϑ̃‖²/(2h0) and its tightening ½‖ϑ̃‖²/γ_a equals h(x0, θ̂0) at the bound),
//! so the time variation in (d) deepens the transient violation of (c) rather than causing one alone.

use rcbf::{simulate, Interval, Model, SimConfig, StepStatus, Trajectory};
use rcbf_models::baselines::{
    barrier_regressor, clf_regressor, saturated_square, scenario_rate, Acbf, BaselineError,
    NominalCbf, OracleCbf, QpWeights, Racbf, DEFAULT_SATURATION, NOMINAL_THETA, N_PARAM,
};
use rcbf_models::rng::Rng;
use rcbf_models::scenario::{Profile, Scenario};
use rcbf_models::AccKnownMass;

const PERIOD: f64 = 0.01;
const U_MAX: f64 = 4855.95;
/// Largest dip of the oracle below h = 0 accepted: its row holds at the control instants only, and the
/// sampled loop that rides the boundary dips by at most 7.4e-4 m in the runs of this file (10 ms period).
const ORACLE_TOL: f64 = 2e-3;
/// A violation counts when h(x, θ*) falls below −VIOLATION (50 times the oracle's tolerance).
const VIOLATION: f64 = 0.05;

fn model() -> AccKnownMass {
    AccKnownMass::default()
}

fn param_box() -> [Interval; N_PARAM] {
    let b = model().default_param_box();
    [b[0], b[1], b[2], b[3]]
}

fn run<E: std::fmt::Display>(
    x0: [f64; 2],
    scenario: &Scenario,
    period: f64,
    duration: f64,
    controller: impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
) -> Trajectory {
    let cfg = SimConfig {
        control_period: period,
        substeps: 10,
        duration,
    };
    simulate(
        &model(),
        &x0,
        |t, th: &mut [f64]| scenario.theta(t, th),
        controller,
        &[-U_MAX],
        &cfg,
    )
    .expect("simulation runs")
}

/// Index of the first record whose QP failed (the fallback was applied), if any.
fn first_failure(tr: &Trajectory) -> Option<usize> {
    tr.records
        .iter()
        .position(|r| !matches!(r.status, StepStatus::Ok))
}

/// (min over the records of h(x, θ*), its time), over the records before the first failure: the violation
/// that the controller's own inputs caused.
fn min_before_failure(tr: &Trajectory) -> (f64, f64) {
    let end = first_failure(tr).unwrap_or(tr.records.len());
    tr.records[..end]
        .iter()
        .map(|r| (r.h[0], r.t))
        .fold(
            (f64::INFINITY, f64::NAN),
            |a, b| if b.0 < a.0 { b } else { a },
        )
}

fn print_run(name: &str, tr: &Trajectory) {
    let (m, t) = min_before_failure(tr);
    println!(
        "{name:<22} min_t h(x, theta*) = {:>9.4} m; QP failures {:>4} (first at t = {}); before it: min {:.4} m at t = {:.2} s",
        tr.min_h(0),
        tr.failures(),
        first_failure(tr).map_or("-".to_string(), |i| format!("{:.2}", tr.records[i].t)),
        m,
        t
    );
}

fn least_friction(vl: Profile) -> Scenario {
    Scenario {
        profiles: vec![
            Profile::Constant(0.05),
            Profile::Constant(4.0),
            Profile::Constant(0.2),
            vl,
        ],
    }
}

const X0: [f64; 2] = [14.0, 2.1];
const THETA_HAT0: [f64; N_PARAM] = [0.1, 5.0, 0.25, 16.0];

fn braking_lead() -> Profile {
    Profile::BangBang {
        start: 13.0,
        sign: -1.0,
        switches: vec![],
        lo: 10.0,
        hi: 16.0,
        up: 0.5,
        down: -0.5,
    }
}

// ---------------------------------------------------------------------------------------------------------
// The model's pieces.

#[test]
fn regressors_are_the_theta_coefficients_of_the_generated_lie_derivatives() {
    let acc = model();
    let mut rng = Rng::new(11);
    for _ in 0..200 {
        let x = [rng.uniform(0.0, 30.0), rng.uniform(0.0, 80.0)];
        let th: Vec<f64> = param_box()
            .iter()
            .map(|b| rng.uniform(b.lo, b.hi))
            .collect();
        let (yh, yv) = (barrier_regressor(&acc, &x), clf_regressor(&acc, &x));
        let (mut lg, mut dh) = ([0.0], [0.0; N_PARAM]);
        let lf_h = |t: &[f64], lg: &mut [f64], dh: &mut [f64]| {
            acc.barrier_point(0, &x, t, &[0.0; N_PARAM], lg, dh).lf_h
        };
        let lf_v = |t: &[f64]| acc.lyapunov_point(&x, t, &mut [0.0]).unwrap().lf_v;
        let base_h = lf_h(&th, &mut lg, &mut dh);
        let base_v = lf_v(&th);
        for i in 0..N_PARAM {
            let mut t1 = th.clone();
            t1[i] += 1.0;
            // L_f h and L_f V are affine in θ: the unit increment is the coefficient.
            let dh_i = lf_h(&t1, &mut lg, &mut dh) - base_h;
            let dv_i = lf_v(&t1) - base_v;
            assert!(
                (dh_i - yh[i]).abs() <= 1e-9 * (1.0 + base_h.abs()),
                "Y_h[{i}]"
            );
            assert!(
                (dv_i - yv[i]).abs() <= 1e-9 * (1.0 + base_v.abs()),
                "Y_V[{i}]"
            );
        }
        assert_eq!(dh, [0.0, 0.0, 0.0, acc.tc]);
        assert_eq!(lg, [-acc.tc / acc.m]);
    }
}

#[test]
fn scenario_rate_is_the_derivative_of_the_profiles() {
    let sc = Scenario {
        profiles: vec![
            Profile::Constant(0.1),
            Profile::Sine {
                c: 13.0,
                a: 2.0,
                w: 0.2,
                phase: 0.3,
            },
            braking_lead(),
            Profile::BangBang {
                start: 12.0,
                sign: 1.0,
                switches: vec![3.0, 7.5],
                lo: 10.0,
                hi: 16.0,
                up: 0.4,
                down: -0.3,
            },
        ],
    };
    let (mut r, mut a, mut b) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    for k in 0..400 {
        let t = 0.0371 + 0.1 * k as f64;
        scenario_rate(&sc, t, &mut r);
        let e = 1e-6;
        sc.theta(t, &mut a);
        sc.theta(t + e, &mut b);
        for i in 0..4 {
            let fd = (b[i] - a[i]) / e;
            assert!(
                (fd - r[i]).abs() < 1e-6,
                "t {t}, profile {i}: {} vs {fd}",
                r[i]
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// (a) The update-law signs.

/// ẋ = f(x, θ*) + g u from the generated model (the true dynamics, not the baselines' regressors).
fn xdot(x: &[f64], theta: &[f64], u: f64) -> [f64; 2] {
    let acc = model();
    let (mut f, mut g) = ([0.0; 2], [0.0; 2]);
    acc.f(x, theta, &mut f);
    acc.g(x, theta, &mut g);
    [f[0] + g[0] * u, f[1] + g[1] * u]
}

#[test]
fn composite_functions_have_the_derivative_the_rows_bound() {
    let acc = model();
    let bx = param_box();
    let mut rng = Rng::new(5);
    let close = |a: f64, b: f64, what: &str| {
        assert!(
            (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs())),
            "{what}: {a} vs {b}"
        );
    };
    for _ in 0..500 {
        let theta_star: Vec<f64> = bx.iter().map(|b| rng.uniform(b.lo, b.hi)).collect();
        // Interior estimates, so that the projection of RaCBF is inactive.
        let hat: [f64; N_PARAM] = std::array::from_fn(|i| {
            rng.uniform(
                bx[i].lo + 0.01 * bx[i].width(),
                bx[i].hi - 0.01 * bx[i].width(),
            )
        });
        let x = [rng.uniform(1.0, 30.0), rng.uniform(0.0, 60.0)];
        let u = rng.uniform(-U_MAX, U_MAX);
        let gam: [f64; N_PARAM] = std::array::from_fn(|_| rng.uniform(0.05, 5.0));
        let gam_v: [f64; N_PARAM] = std::array::from_fn(|_| rng.uniform(0.05, 5.0));
        let xd = xdot(&x, &theta_star, u);
        let tilde: [f64; N_PARAM] = std::array::from_fn(|i| theta_star[i] - hat[i]);
        let (dh_dx, dh_dtheta) = ([-acc.tc, 1.0], [0.0, 0.0, 0.0, acc.tc]);
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();

        // aCLF: W = V + ½ θ̃ᵀΓ_V⁻¹θ̃, θ̃̇ = −θ̂̇_V: Ẇ = ∂V/∂x ẋ − θ̃ᵀΓ_V⁻¹ θ̂̇_V must equal the CLF row's left side
        // L_f V(θ̂_V) + L_g V u (which the row bounds by −α_V(V) + δ).
        let sat = rng.uniform(1.0, 10.0);
        let acbf = Acbf::new(acc.clone(), hat, sat, gam, gam_v).unwrap();
        let (rate_h, rate_v) = acbf.update_law(&x);
        let dv_dx = [2.0 * (x[0] - acc.vd), 0.0];
        let w_dot = dot(&dv_dx, &xd)
            - (0..N_PARAM)
                .map(|i| tilde[i] * rate_v[i] / gam_v[i])
                .sum::<f64>();
        let mut lgv = [0.0];
        let lp = acc.lyapunov_point(&x, &hat, &mut lgv).unwrap();
        close(w_dot, lp.lf_v + lgv[0] * u, "aCLF: dW/dt");

        // aCBF: h̄ = h_a(x, θ̂_h) − ½ θ̃ᵀΓ_h⁻¹θ̃: dh̄/dt = ∂h_a/∂x ẋ + ∂h_a/∂θ̂ θ̂̇_h + θ̃ᵀΓ_h⁻¹θ̂̇_h must equal
        // c (L_f h(x, Λ_h) + L_g h u), the left side of the aCBF row (≥ 0).
        let h = acc.barrier(0, &x, &hat);
        let c = 2.0 * (sat - h).max(0.0);
        let hbar_dot = c * dot(&dh_dx, &xd)
            + c * dot(&dh_dtheta, &rate_h)
            + (0..N_PARAM)
                .map(|i| tilde[i] * rate_h[i] / gam[i])
                .sum::<f64>();
        let lambda = acbf.tuning(&x);
        let (mut lg, mut dh) = ([0.0], [0.0; N_PARAM]);
        let bp = acc.barrier_point(0, &x, &lambda, &[0.0; N_PARAM], &mut lg, &mut dh);
        close(hbar_dot, c * (bp.lf_h + lg[0] * u), "aCBF: dh_bar/dt");
        // The saturated square's slope is c.
        let e = 1e-6;
        let slope = (saturated_square(h + e, sat) - saturated_square(h - e, sat)) / (2.0 * e);
        assert!((slope - c).abs() < 1e-5, "d h_a/dh {slope} vs {c}");

        // RaCBF: h(x, θ̂) − ½ θ̃ᵀΓ⁻¹θ̃ has derivative ∂h/∂x ẋ + ∂h/∂θ̂ θ̂̇ + θ̃ᵀΓ⁻¹θ̂̇, which must equal
        // L_f h(x, θ̂) + L_g h u + ∂h/∂θ̂ θ̂̇ (the left side of the row with the rate term).
        let racbf = Racbf::new(acc.clone(), hat, gam, gam_v).unwrap();
        let (rate_r, _) = racbf.update_law(&x);
        let v_dot = dot(&dh_dx, &xd)
            + dot(&dh_dtheta, &rate_r)
            + (0..N_PARAM)
                .map(|i| tilde[i] * rate_r[i] / gam[i])
                .sum::<f64>();
        let bp = acc.barrier_point(0, &x, &hat, &rate_r, &mut lg, &mut dh);
        close(v_dot, bp.lf_h + bp.rate_term + lg[0] * u, "RaCBF: dV/dt");
    }
}

/// Control period of the trajectory checks of W: short, so that the O(T²) error of the sampled loop is far
/// below the O(T) change that a wrong sign of the update law would cause.
const PERIOD_W: f64 = 1e-3;

/// Per control period k → k+1 of an adaptive run: W_{k+1} − W_k − T (δ_k − α_V(V_k)), and W_{k+1} − W_k.
fn w_increments(
    tr: &Trajectory,
    clf_estimates: &[[f64; N_PARAM]],
    deltas: &[Option<f64>],
    gamma_clf: &[f64; N_PARAM],
    theta_star: &[f64],
) -> Vec<(f64, f64)> {
    let acc = model();
    let w = |k: usize| {
        let v = tr.records[k].x[0] - acc.vd;
        v * v
            + 0.5
                * (0..N_PARAM)
                    .map(|i| (theta_star[i] - clf_estimates[k][i]).powi(2) / gamma_clf[i])
                    .sum::<f64>()
    };
    (0..tr.records.len() - 1)
        .filter_map(|k| {
            let delta = deltas[k]?;
            let v = tr.records[k].x[0] - acc.vd;
            let dw = w(k + 1) - w(k);
            Some((dw - PERIOD_W * (delta - 5.0 * v * v), dw))
        })
        .collect()
}

#[test]
fn composite_clf_function_decreases_along_trajectories() {
    let acc = model();
    let theta_star = [0.05, 4.0, 0.2, 12.0];
    let sc = least_friction(Profile::Constant(12.0));
    // Two starts: close behind the lead (the barrier rows bind, δ is large) and far behind it near v_d.
    for (x0, p) in [([14.0, 20.0], 1.0), ([23.5, 500.0], 1e6)] {
        for which in ["acbf", "racbf"] {
            let (tr, est, del, gam) = if which == "acbf" {
                let mut c =
                    Acbf::with_gain_bound(acc.clone(), &x0, NOMINAL_THETA, DEFAULT_SATURATION, 1.0)
                        .unwrap();
                c.weights.slack = p;
                let tr = run(x0, &sc, PERIOD_W, 10.0, |t, x, u| c.control(t, x, u));
                let h = c.history();
                (
                    tr,
                    h.iter().map(|s| s.theta_clf).collect::<Vec<_>>(),
                    h.iter()
                        .map(|s| s.answer.map(|a| a.delta))
                        .collect::<Vec<_>>(),
                    c.gamma_clf,
                )
            } else {
                // Factor 20: with the bound met exactly, h_r(x0) = 0 and the row forbids any decrease of h,
                // which no input achieves at a closing speed of 10 m/s; W does not involve Γ_h.
                let mut c = Racbf::with_gain_bound(acc.clone(), &x0, NOMINAL_THETA, 20.0).unwrap();
                c.weights.slack = p;
                let tr = run(x0, &sc, PERIOD_W, 10.0, |t, x, u| c.control(t, x, u));
                let h = c.history();
                (
                    tr,
                    h.iter().map(|s| s.theta_clf).collect::<Vec<_>>(),
                    h.iter()
                        .map(|s| s.answer.map(|a| a.delta))
                        .collect::<Vec<_>>(),
                    c.gamma_clf,
                )
            };
            let inc = w_increments(&tr, &est, &del, &gam, &theta_star);
            println!(
                "{which}: {} solved steps of {}",
                inc.len(),
                tr.records.len()
            );
            assert!(
                inc.len() + 1 >= tr.records.len() - 1,
                "{which}: a QP failed"
            );
            let worst_excess = inc.iter().map(|i| i.0).fold(f64::NEG_INFINITY, f64::max);
            let worst_rise = inc.iter().map(|i| i.1).fold(f64::NEG_INFINITY, f64::max);
            let max_delta = del.iter().flatten().fold(0.0f64, |a, &d| a.max(d));
            println!(
                "{which} x0 {x0:?} p {p}: max over k of W_k+1 - W_k - T(delta_k - 5 V_k) = {worst_excess:.3e}, \
                 of W_k+1 - W_k = {worst_rise:.3e}, max delta {max_delta:.3e}"
            );
            // The excess is the error of the sampled loop: with u held, V over one period is
            // V_k + T V̇_k + ½ T² V̈ with V̈ = 2 v̇² + 2 (v − v_d) v̈ ≤ 2 v̇_max² + 2 (it stays below 30 m/s:
            // v̇_max = (u_max + F_r(30))/m = 3.22 m/s², |v̈| ≤ F_r'(30) v̇_max / m ≤ 0.05 m/s³), and the Euler step
            // of θ̂ adds ½ T² Y_Vᵀ Γ_V Y_V ≤ T² (below 1 for these states). A wrong sign of the update law would
            // add 2 T θ̃ᵀ Y_V instead, about 3e-4 here at the start.
            let vdot_max = (U_MAX + 0.15 + 6.0 * 30.0 + 0.3 * 900.0) / acc.m;
            let tol = (vdot_max * vdot_max + 2.0) * PERIOD_W * PERIOD_W;
            assert!(worst_excess <= tol, "{which}: {worst_excess} > {tol}");
            if p > 1.0 {
                // δ negligible (p = 1e6): W itself does not increase beyond the same term.
                assert!(max_delta * PERIOD_W <= tol, "{which}: delta {max_delta}");
                assert!(worst_rise <= tol, "{which}: W rose by {worst_rise}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// (b) Gains.

fn vertices() -> Vec<[f64; N_PARAM]> {
    let b = param_box();
    (0..16)
        .map(|m| std::array::from_fn(|i| if m >> i & 1 == 1 { b[i].hi } else { b[i].lo }))
        .collect()
}

#[test]
fn gain_constructors_meet_the_lower_bounds() {
    let acc = model();
    let mut rng = Rng::new(3);
    let bx = param_box();
    let mut checked = 0;
    while checked < 300 {
        let hat: [f64; N_PARAM] = std::array::from_fn(|i| rng.uniform(bx[i].lo, bx[i].hi));
        let x0 = [rng.uniform(5.0, 25.0), rng.uniform(0.0, 40.0)];
        let sat = rng.uniform(0.5, 20.0);
        let k = if rng.unit() < 0.5 {
            1.0
        } else {
            rng.uniform(1.0, 3.0)
        };
        let h0 = acc.barrier(0, &x0, &hat);
        if h0 <= 0.0 {
            // Outside the estimated set: no gain satisfies either bound.
            assert!(matches!(
                Acbf::with_gain_bound(acc.clone(), &x0, hat, sat, k),
                Err(BaselineError::InvalidGain { .. })
            ));
            assert!(matches!(
                Racbf::with_gain_bound(acc.clone(), &x0, hat, k),
                Err(BaselineError::InvalidGain { .. })
            ));
            continue;
        }
        checked += 1;
        // Taylor & Ames: λ_min(Γ_h) ≥ ‖θ̃_max‖² / (2 h_a(x0, θ̂0)), and so ½ θ̃ᵀΓ_h⁻¹θ̃ ≤ h_a(x0, θ̂0) for every
        // θ* ∈ Θ (the worst case is a vertex).
        let a = Acbf::with_gain_bound(acc.clone(), &x0, hat, sat, k).unwrap();
        let ha = a.h_a(&x0);
        let err_max = vertices()
            .iter()
            .map(|v| (0..N_PARAM).map(|i| (v[i] - hat[i]).powi(2)).sum::<f64>())
            .fold(0.0f64, f64::max);
        let lam_min = a.gamma_cbf.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(lam_min * 2.0 * ha >= err_max * (1.0 - 1e-12));
        for v in vertices() {
            let q: f64 = (0..N_PARAM)
                .map(|i| (v[i] - hat[i]).powi(2) / a.gamma_cbf[i])
                .sum();
            assert!(0.5 * q <= ha * (1.0 + 1e-12), "vertex {v:?}");
        }
        // Lopez et al.: γ ≥ ‖ϑ̃‖² / (2 h(x0)), ϑ̃ = θ̄ − θ̲, i.e. x0 ∈ C_r: h_r(x0) ≥ 0 (= 0 at k = 1).
        let r = Racbf::with_gain_bound(acc.clone(), &x0, hat, k).unwrap();
        let width_sq: f64 = bx.iter().map(|b| b.width() * b.width()).sum();
        let gam_min = r.gamma_cbf.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(gam_min * 2.0 * h0 >= width_sq * (1.0 - 1e-12));
        assert!(r.h_r(&x0) >= -1e-12 * h0, "h_r(x0) = {}", r.h_r(&x0));
        assert!((r.h_r(&x0) - h0 * (1.0 - 1.0 / k)).abs() <= 1e-9 * h0);
    }
    // Invalid arguments.
    let x0 = [14.0, 10.0];
    assert!(Acbf::with_gain_bound(acc.clone(), &x0, NOMINAL_THETA, 5.0, 0.9).is_err());
    assert!(Racbf::with_gain_bound(acc.clone(), &x0, NOMINAL_THETA, 0.5).is_err());
    let outside = [0.1, 5.0, 0.25, 17.0];
    assert!(matches!(
        Racbf::with_gain_bound(acc.clone(), &x0, outside, 1.0),
        Err(BaselineError::InvalidGain { .. })
    ));
    assert!(Acbf::with_gain_bound(acc.clone(), &x0, NOMINAL_THETA, 0.0, 1.0).is_err());
}

// ---------------------------------------------------------------------------------------------------------
// (c), (d) Violations of the true TTC constraint.

struct Runs {
    acbf: Trajectory,
    racbf: Trajectory,
    racbf_rate: Trajectory,
    nominal: Trajectory,
    oracle: Trajectory,
}

fn all_controllers(sc: &Scenario) -> Runs {
    let acc = model();
    let mut acbf =
        Acbf::with_gain_bound(acc.clone(), &X0, THETA_HAT0, DEFAULT_SATURATION, 1.0).unwrap();
    let mut racbf = Racbf::with_gain_bound(acc.clone(), &X0, THETA_HAT0, 1.0).unwrap();
    let mut racbf_rate = Racbf::with_gain_bound(acc.clone(), &X0, THETA_HAT0, 1.0).unwrap();
    racbf_rate.rate_term = true;
    let mut nominal = NominalCbf::new(acc.clone());
    let mut oracle = OracleCbf::new(acc.clone(), sc.clone());
    let runs = Runs {
        acbf: run(X0, sc, PERIOD, 20.0, |t, x, u| acbf.control(t, x, u)),
        racbf: run(X0, sc, PERIOD, 20.0, |t, x, u| racbf.control(t, x, u)),
        racbf_rate: run(X0, sc, PERIOD, 20.0, |t, x, u| racbf_rate.control(t, x, u)),
        nominal: run(X0, sc, PERIOD, 20.0, |t, x, u| nominal.control(t, x, u)),
        oracle: run(X0, sc, PERIOD, 20.0, |t, x, u| oracle.control(t, x, u)),
    };
    println!(
        "gains: aCBF Gamma_h = {:.4} I (saturation {DEFAULT_SATURATION} m), RaCBF gamma = {:.4} I",
        acbf.gamma_cbf[0], racbf.gamma_cbf[0]
    );
    print_run("aCBF (Taylor-Ames)", &runs.acbf);
    print_run("RaCBF (Lopez)", &runs.racbf);
    print_run("RaCBF + dh/dthat rate", &runs.racbf_rate);
    print_run("nominal CBF", &runs.nominal);
    print_run("oracle CBF", &runs.oracle);
    runs
}

fn assert_oracle_safe(tr: &Trajectory) {
    assert_eq!(tr.failures(), 0, "the oracle's QP failed");
    assert!(tr.min_h(0) >= -ORACLE_TOL, "oracle: {}", tr.min_h(0));
}

/// The violation happened under the controller's own inputs: before its first QP failure.
fn assert_violates(name: &str, tr: &Trajectory) -> f64 {
    let (m, _) = min_before_failure(tr);
    assert!(m < -VIOLATION, "{name} kept h(x, theta*) >= {m}");
    m
}

#[test]
fn racbf_violates_the_true_ttc_constraint_with_a_constant_lead_speed_and_the_oracle_does_not() {
    println!("(c) v_l* = 13 m/s constant, x0 = {X0:?}, theta_hat0 = {THETA_HAT0:?}");
    let runs = all_controllers(&least_friction(Profile::Constant(13.0)));
    assert_violates("RaCBF", &runs.racbf);
    assert_oracle_safe(&runs.oracle);
}

#[test]
fn both_adaptive_methods_violate_the_true_ttc_constraint_when_the_lead_brakes() {
    println!("(d) v_l* from 13 m/s at -0.5 m/s^2 (bang-bang in [10, 16]), x0 = {X0:?}, theta_hat0 = {THETA_HAT0:?}");
    let varying = all_controllers(&least_friction(braking_lead()));
    let a = assert_violates("aCBF", &varying.acbf);
    let r = assert_violates("RaCBF", &varying.racbf);
    assert_oracle_safe(&varying.oracle);
    // The braking lead deepens both violations compared with the constant lead speed of (c).
    let constant = all_controllers(&least_friction(Profile::Constant(13.0)));
    assert!(a < min_before_failure(&constant.acbf).0);
    assert!(r < min_before_failure(&constant.racbf).0);
}

// ---------------------------------------------------------------------------------------------------------
// Interface.

#[test]
fn errors_are_typed_and_leave_the_input_untouched() {
    let acc = model();
    // At h(x, θ̂) = 0.3 m < α_s the aCBF row demands more braking than U allows: an infeasible QP.
    let x0 = [14.0, 0.3 + acc.tc * (14.0 - 13.0)];
    let mut a =
        Acbf::with_gain_bound(acc.clone(), &x0, NOMINAL_THETA, DEFAULT_SATURATION, 1.0).unwrap();
    let mut u = [123.0];
    let e = a.control(0.0, &x0, &mut u).unwrap_err();
    assert!(
        matches!(e, BaselineError::Qp(rcbf::RobustQpError::Infeasible)),
        "{e}"
    );
    assert_eq!(u, [123.0]);
    assert_eq!(a.history().len(), 1);
    assert!(a.history()[0].answer.is_none());
    // The estimate still advances (the update laws do not depend on u).
    let before = a.estimate_cbf();
    let _ = a.control(0.01, &x0, &mut u);
    assert!(a.estimate_cbf()[3] < before[3]);
    // Time must not go back; reset starts a new run.
    assert!(matches!(
        a.control(0.005, &x0, &mut u),
        Err(BaselineError::TimeWentBack { .. })
    ));
    a.reset();
    assert_eq!(a.estimate_cbf(), NOMINAL_THETA);
    assert!(a.history().is_empty());
    // Dimensions and non-finite states.
    let mut n = NominalCbf::new(acc.clone());
    assert!(matches!(
        n.control(0.0, &[1.0], &mut u),
        Err(BaselineError::Dimension(rcbf::DimensionError {
            what: "x",
            ..
        }))
    ));
    assert!(matches!(
        n.control(0.0, &[f64::NAN, 1.0], &mut u),
        Err(BaselineError::NonFinite { .. })
    ));
    assert!(matches!(
        n.control(0.0, &[14.0, 30.0], &mut [0.0, 0.0]),
        Err(BaselineError::Dimension(rcbf::DimensionError {
            what: "u",
            ..
        }))
    ));
    n.control(0.0, &[14.0, 30.0], &mut u).unwrap();
    assert!(u[0].abs() <= U_MAX);
    assert_eq!(n.last().unwrap().u, u[0]);
}

#[test]
fn all_four_share_the_qp_weights() {
    let acc = model();
    let w = QpWeights::for_model(&acc);
    assert_eq!(w.input, 1.0 / (acc.m * acc.m));
    assert_eq!(w.slack, 1.0);
    let x0 = [14.0, 30.0];
    let a =
        Acbf::with_gain_bound(acc.clone(), &x0, NOMINAL_THETA, DEFAULT_SATURATION, 1.0).unwrap();
    let r = Racbf::with_gain_bound(acc.clone(), &x0, NOMINAL_THETA, 1.0).unwrap();
    let n = NominalCbf::new(acc.clone());
    let o = OracleCbf::new(acc.clone(), least_friction(Profile::Constant(13.0)));
    for (ww, bx) in [
        (a.weights, a.input_box),
        (r.weights, r.input_box),
        (n.weights, n.input_box),
        (o.weights, o.input_box),
    ] {
        assert_eq!(ww, w);
        assert_eq!(bx, acc.default_input_box()[0]);
    }
    // With the true parameters and rate, nominal and oracle solve the same QP.
    let sc = least_friction(Profile::Constant(13.0));
    let mut n = NominalCbf::new(acc.clone());
    n.theta = [0.05, 4.0, 0.2, 13.0];
    let mut o = OracleCbf::new(acc.clone(), sc);
    let (mut un, mut uo) = ([0.0], [0.0]);
    for x in [[14.0, 30.0], [14.0, 2.5], [20.0, 100.0]] {
        n.control(0.0, &x, &mut un).unwrap();
        o.control(0.0, &x, &mut uo).unwrap();
        assert!((un[0] - uo[0]).abs() <= 1e-6 * U_MAX, "{un:?} vs {uo:?}");
    }
}

/// `source()` walks from the paper runner's error through the baseline's to the QP's.
#[test]
fn errors_chain_to_their_cause() {
    use rcbf_models::paper::PaperError;
    use std::error::Error;
    let e = PaperError::from(BaselineError::from(rcbf::RobustQpError::Infeasible));
    let chain: Vec<String> = std::iter::successors(Some(&e as &dyn Error), |e| (*e).source())
        .map(|e| e.to_string())
        .collect();
    assert_eq!(chain.len(), 3, "{chain:?}");
    assert!(chain[0].starts_with("baseline: baseline qp: "), "{chain:?}");
    assert!(
        chain[0].ends_with(&chain[1]) && chain[1].ends_with(&chain[2]),
        "{chain:?}"
    );
    let qp = e
        .source()
        .and_then(|b| b.source())
        .and_then(|q| q.downcast_ref::<rcbf::RobustQpError>());
    assert_eq!(qp, Some(&rcbf::RobustQpError::Infeasible));
    // A wrong length: the baseline's error and the shared dimension error under it.
    let mut n = NominalCbf::new(AccKnownMass::default());
    let e = n.control(0.0, &[1.0], &mut [0.0]).unwrap_err();
    let dim = e
        .source()
        .and_then(|d| d.downcast_ref::<rcbf::DimensionError>());
    assert_eq!(
        dim,
        Some(&rcbf::DimensionError {
            what: "x",
            expected: 2,
            found: 1
        })
    );
}
