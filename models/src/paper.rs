//! The paper's simulation section (§4, Figs. 1–3) as data and one runner, shared by `examples/paper`
//! (figures, table, CSVs: `cargo run --release --example paper`) and `tests/it/claims.rs` (the claims as
//! assertions). [`scenarios`] lists every scenario; [`run`] simulates one method on one and returns a
//! [`RunResult`]. The paper fixes only the models' data; every other choice is made here, with its reason.
//!
//! # Common to every run
//! - Control period T = 10 ms with the input held, 10 RK4 sub-steps per period (as `examples/acc_known_mass.rs`);
//!   θ*(t) from [`crate::scenario`] profiles, evaluated at every RK4 stage.
//! - Every controller solves a QP of the form (17) with reference 0 (the paper's (17a) has no nominal input).
//!   rCBF-MM and rCBF-L are [`RobustController::new`] on the MM and the affine model (barrier and CLF rows of the
//!   declared method), with the default infeasibility handling [`rcbf::Fallback::MaxMargin`] (counted as
//!   `fallbacks`) and the default solver (the dense one).
//! - When a controller returns an error the simulator applies a fixed input (counted as `failures`): full
//!   braking for the ACC (as `models/tests/all/baselines.rs`), full damping b_r = 20 for the shoulder (the most
//!   dissipative input; at the near-rest states where it happens it exerts almost no torque).
//! - Metrics: `min_h` = [`Trajectory::min_h`] (every RK4 point), minimum over the barriers; `violation_steps`
//!   counts control instants with some h_i(x, θ*) < 0 (strictly: the oracle riding h = 0 counts too);
//!   tracking error = RMS over the control instants of v − v_d (ACC, v_d = 24 m/s) or φ1 − φ_e (shoulder);
//!   wall time by [`Instant`] around the controller call (the adaptive laws' updates included; the maximum
//!   includes preemption on a shared machine).
//!
//! # ACC, known mass (Fig. 1)
//! - Methods: rCBF-MM + rCLF-MM ([`AccKnownMass`]), rCBF-L + rCLF-L ([`AccKnownMassAffine`]), aCBF, RaCBF,
//!   nominal and oracle CBF ([`crate::baselines`]). The baselines simulate [`AccKnownMass`]; each robust
//!   controller its own model (the same dynamics).
//! - Same weights for all: H = 1/m², p = 1 (`QpWeights::for_model`), set on the robust controllers with
//!   `set_cost(Cost::Constant(vec![1/m²]))` and `set_clf_weight(1)`.
//! - θ* = least friction (0.05, 4, 0.2) ([`LEAST_FRICTION`], the corner of Θ that helps the ego close in, as in
//!   the baselines tests) and the lead speed v_l*(t).
//! - x0 = (12 m/s, 3.9 m) ([`ACC_X0`], the exploratory case of `baselines.rs`): h(x0, θ) ≥ 0.3 m for every
//!   θ ∈ Θ (worst case v_l = 10: 3.9 − 1.8·2), so x0 ∈ S_Θ, and with v_l*(0) = 10 m/s it is 0.3 m from the true
//!   boundary too; v0 ≤ 14.5 m/s keeps the robust row feasible there (`acc.rs`).
//! - θ̂0 = (0.1, 5, 0.25, 13) (`NOMINAL_THETA`: the nominal friction and the middle of the lead-speed box, what
//!   an adaptive design would guess; the nominal CBF uses it). Gains at the papers' lower bounds (factor 1):
//!   Taylor & Ames' Γ_h with α_s = 5 m (`DEFAULT_SATURATION`), Lopez et al.'s Γ with projection and without the
//!   ∂h/∂θ̂ rate term (`Racbf` as the paper describes it), Γ_V = diag(widths²).
//! - Fig. 1 left ([`fig1_left`]): v_l* = 10 m/s constant, 30 s.
//! - Fig. 1 right ([`fig1_right`]): v_l*(t) = [`lead_varying`], 10 → 13 → 10 m/s, |v̇_l| ≤ 0.5 m/s², 30 s; the
//!   same x0 and θ̂0, so that the two figures differ only in v_l*. **What breaks the adaptive methods here is
//!   their transient, not the time variation**: the violations happen at t ≈ 0.26 s (RaCBF) and ≈ 1.1 s (aCBF),
//!   before the lead has changed speed appreciably, and are no deeper than with the constant lead. RaCBF's law
//!   lowers v̂_l and the friction estimates at every step (its regressor is positive), so the projected
//!   estimate reaches the worst corner v̂_l = 10 m/s within about a second (Γ ≈ 3.5 here), after which its row
//!   is robust to every v_l*(t) ∈ [10, 16]. A lead that brakes at t = 0 must start above 10 m/s, which puts x0
//!   farther from the true boundary: starts at 10.5, 11, 12, 13 m/s braking at 0.5 m/s² gave RaCBF min h =
//!   +0.64, +1.68, +3.70, +5.65 m (aCBF −2.03, −1.54, +0.58, +1.91 m). With an optimistic θ̂0 (v̂_l = 16 m/s)
//!   RaCBF violates for every lead that starts at ≤ 11 m/s (−0.32 to −1.77 m; not from 12 or 13 m/s), but the
//!   aCBF's QP is then infeasible on 2800 of the 3000 steps.
//!
//! # ACC, unknown mass (Fig. 2, [`fig2`])
//! - rCBF-MM + rCLF-MM on [`AccUnknownMass`] (magic formula), rCBF-L + rCLF-L on [`AccUnknownMassAffine`]
//!   (|f0| ≤ 1 N as f0/m). Each is simulated with its own model, whose parameters differ in the first entry:
//!   θ* = (ξ*, f1/m*, f2/m*, v_l*(t), 1/m*) for MM and (f0/m*, …) with f0/m* = μ_s g MF(ξ*) ([`f0_over_m`], from
//!   the MM model's drift) for L: the same physical car (to rounding).
//! - True car: m* = 1800 kg ([`UNKNOWN_MASS_TRUE`], inside [1400, 1900] and not the 1650 kg that the weight H
//!   uses), nominal f1 = 5, f2 = 0.25, ξ* = 1e−6 ([`XI_TRUE`]); the lead of Fig. 1 right; x0 = (12, 3.9)
//!   (v0 ≤ 13.5 m/s, `acc_unknown.rs`). H = 1/1650² (the nominal mass: a weight, not a model of the car), p = 1.
//!
//! # Shoulder (Fig. 3)
//! - x0 = rest at φ = 0 (`shoulder::X0`), 5 s; H = I (the three inputs share their unit), p = 1.
//! - Methods: rCLF-MM only ([`ClfOnly`]: the QP (17) without barrier rows, on [`RobustQp`] directly —
//!   `rcbf_model!` rejects a model without barriers, and a model copy in `models/src` would also need a reviewed
//!   snapshot, `models/tests/all/snapshots.rs`); rCBF-MM ([`Shoulder`]); rCBF-L ([`ShoulderAffine`]); "b_h exactly
//!   known" (the rCBF-MM controller with Θ = {θ*}, Θ_d = {0} by `set_param_box`/`set_rate_box`: constant θ*
//!   only, a box cannot follow θ*(t)).
//! - Data: the paper's τ_e = 0.11 puts the rest point φ_e + τ_e/K = 1.0022 outside φ ≤ φ_max = 1, and damping
//!   cannot move an equilibrium (`shoulder.rs`), so on the literal data every method ends above φ_max and the
//!   claim "without exceeding φ_max" cannot hold. The variant τ_e = −0.11 ([`TAUE_VARIANT`], set on the
//!   model's public field in the controller and the simulated system) puts it at 0.9978: the smallest change
//!   (one sign, same magnitude; the sign of an external torque is a convention of direction) that makes the
//!   claim meaningful while keeping the approach dynamics. Alternatives: φ_e = 0.99 (rest 0.9922), φ_max = 1.01,
//!   or τ_e = 0 (rest exactly on the boundary: degenerate). Both data sets are run: [`fig3`], [`fig3_varying`]
//!   (variant) and [`fig3_literal`], [`fig3_literal_varying`] (paper).
//! - θ*: b_h = 3 constant ([`BH_TRUE`]), and [`shoulder_varying`] inside Θ = [2, 4], |ḃ_h| ≤ 1.
//! - Near rest (|w_i| < 1e−4 rad/s) the CLF row's L_g V = −2w²/I vanishes. An earlier `RobustQp` scaled δ by
//!   that row's largest coefficient, whose square underflowed to a weight the dense solver rejected as not
//!   positive definite (hundreds of failed steps per run); δ is now scaled by the row's right-hand side as
//!   well and its weight is kept within 1e−8..1e8 of the input block.
//!
//! # Sampled-data tolerance
//! [`acc_epsilon`] bounds how far h(x, θ*) can fall below 0 between control instants when every robust row was
//! solved: ε ≈ L T/(2γ), 0.07–0.08 m in the ACC scenarios (the comparison bound L T/γ of
//! `tests/it/closed_loop.rs`, 0.14–0.16 m here, would not separate RaCBF's −0.098 m from sampling).

use std::fmt;
use std::time::Instant;

use rcbf::solver::{RobustQp, RobustQpLayout, Rows};
use rcbf::{
    simulate, ControlStatus, Cost, FilterError, InputSet, Interval, Model, RobustController,
    RobustQpError, RobustRow, SimConfig, SimError, StepStatus, Trajectory,
};

use crate::baselines::{
    Acbf, BaselineError, NominalCbf, OracleCbf, Racbf, DEFAULT_SATURATION, NOMINAL_THETA, N_PARAM,
};
use crate::scenario::{Profile, Scenario};
use crate::{
    AccKnownMass, AccKnownMassAffine, AccUnknownMass, AccUnknownMassAffine, Shoulder,
    ShoulderAffine,
};

/// Control period T of every run (s).
pub const CONTROL_PERIOD: f64 = 0.01;
/// RK4 sub-steps per control period (as in `examples/acc_known_mass.rs`).
pub const SUBSTEPS: usize = 10;
/// The ACC input bound |u| ≤ 0.3·1650·9.81 N.
pub const ACC_U_MAX: f64 = 4855.95;
/// The shoulder input bound |b_r,i| ≤ 20 N·m·s/rad.
pub const SHOULDER_U_MAX: f64 = 20.0;
/// τ_e of the paper (N·m): the rest point φ_e + τ_e/K = 1.0022 lies outside φ ≤ φ_max = 1.
pub const TAUE_LITERAL: f64 = 0.11;
/// τ_e of the documented variant (N·m): the rest point φ_e + τ_e/K = 0.9978 lies inside the safe set.
pub const TAUE_VARIANT: f64 = -0.11;
/// The true human damping b_h of the paper (N·m·s/rad).
pub const BH_TRUE: f64 = 3.0;
/// Initial ACC state (v, d) of every ACC scenario: h(x0, θ) ≥ 0.3 m for every θ ∈ Θ.
pub const ACC_X0: [f64; 2] = [12.0, 3.9];
/// The true mass of the unknown-mass scenario (kg).
pub const UNKNOWN_MASS_TRUE: f64 = 1800.0;
/// The true wheel slip ξ* of the unknown-mass scenario.
pub const XI_TRUE: f64 = 1e-6;
/// The QP weight p of δ² for every method (as `QpWeights::slack` of the baselines).
pub const CLF_WEIGHT: f64 = 1.0;

/// The system of a scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Plant {
    /// [`AccKnownMass`] (and [`AccKnownMassAffine`] for rCBF-L).
    AccKnownMass,
    /// [`AccUnknownMass`] (and [`AccUnknownMassAffine`] for rCBF-L).
    AccUnknownMass,
    /// [`Shoulder`] (and [`ShoulderAffine`] for rCBF-L) with this τ_e, in the controller's model and in the
    /// simulated system.
    Shoulder {
        /// τ_e (N·m).
        taue: f64,
    },
}

/// A controller compared in the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// QP (17): rCLF-MM (14) + rCBF-MM (5), [`RobustController`] on the MM model.
    RcbfMm,
    /// QP (17) with rCLF-L (16) + rCBF-L (8), [`RobustController`] on the affine model.
    RcbfL,
    /// Taylor & Ames' aCLF + aCBF ([`Acbf`]).
    Acbf,
    /// Lopez et al.'s RaCBF with the aCLF ([`Racbf`]).
    Racbf,
    /// The CLF-CBF QP with the nominal parameters ([`NominalCbf`]).
    NominalCbf,
    /// The CLF-CBF QP that knows θ*(t) and θ̇*(t) ([`OracleCbf`]).
    OracleCbf,
    /// The shoulder without a barrier: QP (17) with the rCLF-MM row only ([`ClfOnly`]).
    ClfOnly,
    /// The shoulder's rCBF-MM + rCLF-MM controller with Θ = {θ*} (b_h exactly known; constant θ* only).
    KnownBh,
}

impl Method {
    /// The label of tables and legends.
    pub fn label(self) -> &'static str {
        match self {
            Method::RcbfMm => "rCBF-MM + rCLF-MM",
            Method::RcbfL => "rCBF-L + rCLF-L",
            Method::Acbf => "aCBF + aCLF",
            Method::Racbf => "RaCBF + aCLF",
            Method::NominalCbf => "nominal CBF",
            Method::OracleCbf => "oracle CBF",
            Method::ClfOnly => "rCLF-MM only (no CBF)",
            Method::KnownBh => "rCBF-MM, b_h known",
        }
    }

    /// A file-name fragment.
    pub fn slug(self) -> &'static str {
        match self {
            Method::RcbfMm => "rcbf_mm",
            Method::RcbfL => "rcbf_l",
            Method::Acbf => "acbf",
            Method::Racbf => "racbf",
            Method::NominalCbf => "nominal",
            Method::OracleCbf => "oracle",
            Method::ClfOnly => "clf_only",
            Method::KnownBh => "known_bh",
        }
    }

    /// Whether the method is one of the paper's robust controllers.
    pub fn is_robust(self) -> bool {
        matches!(self, Method::RcbfMm | Method::RcbfL)
    }
}

/// One scenario of the paper's §4.
#[derive(Clone, Debug, PartialEq)]
pub struct PaperScenario {
    /// File stem of its figure and CSVs (e.g. `fig1_left`).
    pub name: &'static str,
    /// Title of its figure and table section.
    pub title: &'static str,
    /// The system.
    pub plant: Plant,
    /// Initial state.
    pub x0: Vec<f64>,
    /// θ*(t) in the parameter order of the MM model (and of the baselines).
    pub theta_star: Scenario,
    /// θ*(t) in the parameter order of the affine model where it differs ([`AccUnknownMassAffine`]: f0/m in
    /// place of ξ); `None` where both models have the same parameters.
    pub theta_star_affine: Option<Scenario>,
    /// Initial estimate θ̂0 of the adaptive baselines (known-mass ACC only).
    pub theta_hat0: [f64; N_PARAM],
    /// Simulated time (s).
    pub duration: f64,
    /// The methods compared, in table and legend order.
    pub methods: Vec<Method>,
}

/// Errors of [`run`].
#[derive(Debug, thiserror::Error)]
pub enum PaperError {
    /// The method does not apply to the scenario's plant (or needs a constant θ*).
    #[error("{} does not apply to {scenario}", .method.label())]
    NotApplicable {
        /// The scenario.
        scenario: &'static str,
        /// The method.
        method: Method,
    },
    /// A controller could not be built.
    #[error("controller: {0}")]
    Filter(#[from] FilterError),
    /// A baseline could not be built.
    #[error("baseline: {0}")]
    Baseline(#[from] BaselineError),
    /// A QP could not be built.
    #[error("qp: {0}")]
    Qp(#[from] RobustQpError),
    /// The simulation stopped.
    #[error("simulation: {0}")]
    Sim(#[from] SimError),
}

/// The outcome of one scenario × method.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// The scenario's name.
    pub scenario: &'static str,
    /// The method.
    pub method: Method,
    /// The records (t, x, u, θ*, h(x, θ*) per barrier, status) at every control instant.
    pub trajectory: Trajectory,
    /// min over t (every RK4 point) and over the barriers of h(x(t), θ*(t)).
    pub min_h: f64,
    /// Number of control steps with min over the barriers of h(x(t_k), θ*(t_k)) < 0.
    pub violation_steps: usize,
    /// RMS over the control instants of the tracking error (v − v_d for the ACC, φ1 − φ_e for the shoulder).
    pub tracking_rms: f64,
    /// Mean wall time of a controller call (µs).
    pub mean_step_us: f64,
    /// Largest wall time of a controller call (µs): on a shared machine, an OS preemption rather than the
    /// controller.
    pub max_step_us: f64,
    /// Median wall time of a controller call (µs, nearest rank).
    pub median_step_us: f64,
    /// 99th percentile of the wall time of a controller call (µs, nearest rank): the tail without the rare
    /// preemptions that the maximum shows.
    pub p99_step_us: f64,
    /// Steps whose controller returned an error (the simulator's fallback input was applied).
    pub failures: usize,
    /// Steps on which the robust controller's rows were infeasible and its max-margin input was applied.
    pub fallbacks: usize,
}

impl RunResult {
    /// The largest value of state `i` over the control instants.
    pub fn max_state(&self, i: usize) -> f64 {
        self.trajectory
            .records
            .iter()
            .map(|r| r.x[i])
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// min over the records before the first failed or fallback step of min over the barriers of h: the
    /// violation that the controller's own, solved inputs caused (the whole run if none failed).
    pub fn min_h_before_failure(&self) -> f64 {
        self.trajectory
            .records
            .iter()
            .take_while(|r| matches!(r.status, StepStatus::Ok))
            .map(|r| r.h.iter().copied().fold(f64::INFINITY, f64::min))
            .fold(f64::INFINITY, f64::min)
    }
}

// ---------------------------------------------------------------------------------------------------------
// The scenarios.

/// The friction of the known-mass scenarios: the least friction of Θ (f0, f1, f2) = (0.05, 4, 0.2), the
/// corner that helps the ego vehicle close in most.
pub const LEAST_FRICTION: [f64; 3] = [0.05, 4.0, 0.2];

/// The lead vehicle of the time-varying scenarios: v_l*(t) = 11.5 − 1.5 cos(ω t), ω = (1/3)(1 − 1e−9) rad/s:
/// from 10 m/s (at rest relative to its lowest speed, so that the start is as close to the true boundary as
/// in Fig. 1 left) up to 13 m/s and back, period 18.8 s, accelerating and braking at up to the rate bound
/// 0.5 m/s² (reached at mid-swing; scaled by 1 − 1e−9 to stay inside Θ_d).
pub fn lead_varying() -> Profile {
    Profile::Sine {
        c: 11.5,
        a: 1.5,
        w: (1.0 - 1e-9) / 3.0,
        phase: -std::f64::consts::FRAC_PI_2,
    }
}

fn known_mass(vl: Profile) -> Scenario {
    let [f0, f1, f2] = LEAST_FRICTION;
    Scenario {
        profiles: vec![
            Profile::Constant(f0),
            Profile::Constant(f1),
            Profile::Constant(f2),
            vl,
        ],
    }
}

/// f0/m = μ_s g MF(ξ) of [`AccUnknownMass`] (the paper's magic formula) at a slip ξ, from the generated drift.
pub fn f0_over_m(xi: f64) -> f64 {
    let m = AccUnknownMass::default();
    let mut f = [0.0; 2];
    // At v = 0 the drift of v is −f0/m.
    m.f(&[0.0, 0.0], &[xi, 0.0, 0.0, 10.0, 0.0], &mut f);
    -f[0]
}

fn known_mass_methods() -> Vec<Method> {
    vec![
        Method::RcbfMm,
        Method::RcbfL,
        Method::Acbf,
        Method::Racbf,
        Method::NominalCbf,
        Method::OracleCbf,
    ]
}

/// Fig. 1 left: known mass, constant lead speed v_l* = 10 m/s, start 0.3 m inside the true and the robust
/// safe set.
pub fn fig1_left() -> PaperScenario {
    PaperScenario {
        name: "fig1_left",
        title: "Fig. 1 (left): ACC, known mass, constant lead speed",
        plant: Plant::AccKnownMass,
        x0: ACC_X0.to_vec(),
        theta_star: known_mass(Profile::Constant(10.0)),
        theta_star_affine: None,
        theta_hat0: NOMINAL_THETA,
        duration: 30.0,
        methods: known_mass_methods(),
    }
}

/// Fig. 1 right: known mass, time-varying lead speed ([`lead_varying`]).
pub fn fig1_right() -> PaperScenario {
    PaperScenario {
        name: "fig1_right",
        title: "Fig. 1 (right): ACC, known mass, time-varying lead speed",
        theta_star: known_mass(lead_varying()),
        ..fig1_left()
    }
}

/// Fig. 2: unknown mass (true m* = [`UNKNOWN_MASS_TRUE`], f1 = 5, f2 = 0.25, ξ* = [`XI_TRUE`]), time-varying
/// lead speed.
pub fn fig2() -> PaperScenario {
    let (m, f1, f2) = (UNKNOWN_MASS_TRUE, 5.0, 0.25);
    let rest = |first: f64| Scenario {
        profiles: vec![
            Profile::Constant(first),
            Profile::Constant(f1 / m),
            Profile::Constant(f2 / m),
            lead_varying(),
            Profile::Constant(1.0 / m),
        ],
    };
    PaperScenario {
        name: "fig2",
        title: "Fig. 2: ACC, unknown mass, time-varying lead speed",
        plant: Plant::AccUnknownMass,
        x0: ACC_X0.to_vec(),
        theta_star: rest(XI_TRUE),
        theta_star_affine: Some(rest(f0_over_m(XI_TRUE))),
        theta_hat0: NOMINAL_THETA,
        duration: 30.0,
        methods: vec![Method::RcbfMm, Method::RcbfL],
    }
}

fn shoulder_constant() -> Scenario {
    Scenario {
        profiles: vec![Profile::Constant(BH_TRUE); 3],
    }
}

/// The time-varying human damping: b_h,i(t) = 3 + sin(t + φ_i) (the whole box [2, 4] at the rate bound
/// 1 N·m·s/rad per second, scaled by 1 − 1e−9), joint 1 starting downwards (less damping: the harmful
/// direction), joints 2 and 3 shifted by a third of a period.
pub fn shoulder_varying() -> Scenario {
    let w = 1.0 - 1e-9;
    let pi = std::f64::consts::PI;
    Scenario {
        profiles: (0..3)
            .map(|i| Profile::Sine {
                c: BH_TRUE,
                a: 1.0,
                w,
                phase: pi + i as f64 * 2.0 * pi / 3.0,
            })
            .collect(),
    }
}

fn shoulder(
    name: &'static str,
    title: &'static str,
    taue: f64,
    theta: Scenario,
    known: bool,
) -> PaperScenario {
    let mut methods = vec![Method::ClfOnly, Method::RcbfMm, Method::RcbfL];
    if known {
        methods.push(Method::KnownBh);
    }
    PaperScenario {
        name,
        title,
        plant: Plant::Shoulder { taue },
        x0: crate::shoulder::X0.to_vec(),
        theta_star: theta,
        theta_star_affine: None,
        theta_hat0: NOMINAL_THETA,
        duration: 5.0,
        methods,
    }
}

/// Fig. 3 on the variant data (τ_e = −0.11), b_h* = 3.
pub fn fig3() -> PaperScenario {
    shoulder(
        "fig3",
        "Fig. 3: shoulder, variant tau_e = -0.11, b_h = 3",
        TAUE_VARIANT,
        shoulder_constant(),
        true,
    )
}

/// Fig. 3 on the paper's data (τ_e = 0.11), b_h* = 3.
pub fn fig3_literal() -> PaperScenario {
    shoulder(
        "fig3_literal",
        "Fig. 3 (literal data): shoulder, tau_e = 0.11, b_h = 3",
        TAUE_LITERAL,
        shoulder_constant(),
        true,
    )
}

/// The variant data with time-varying b_h*(t) ([`shoulder_varying`]).
pub fn fig3_varying() -> PaperScenario {
    shoulder(
        "fig3_varying",
        "Shoulder, variant tau_e = -0.11, time-varying b_h",
        TAUE_VARIANT,
        shoulder_varying(),
        false,
    )
}

/// The paper's data with time-varying b_h*(t).
pub fn fig3_literal_varying() -> PaperScenario {
    shoulder(
        "fig3_literal_varying",
        "Shoulder (literal data), tau_e = 0.11, time-varying b_h",
        TAUE_LITERAL,
        shoulder_varying(),
        false,
    )
}

/// Every scenario, in the order of the paper's figures.
pub fn scenarios() -> Vec<PaperScenario> {
    vec![
        fig1_left(),
        fig1_right(),
        fig2(),
        fig3(),
        fig3_varying(),
        fig3_literal(),
        fig3_literal_varying(),
    ]
}

// ---------------------------------------------------------------------------------------------------------
// The CLF-only controller of the shoulder.

/// The QP (17) without barrier rows: min ½ (u − r)ᵀ H (u − r) + p δ² over u ∈ U, δ subject to the rCLF-MM row
/// (14) relaxed by δ, assembled exactly as [`RobustController`] assembles it (the enclosures of
/// [`Model::lyapunov_enclosure`] over the parameter box). `rcbf_model!` rejects a model without barriers and
/// the controller has no switch to drop them, so this calls [`RobustQp`] directly.
pub struct ClfOnly<M: Model> {
    model: M,
    theta_box: Vec<Interval>,
    h: Vec<f64>,
    qp: RobustQp,
    lg: Vec<Interval>,
    /// The rCLF-MM row, rewritten in place at every step.
    clf: [RobustRow; 1],
}

impl<M: Model> ClfOnly<M> {
    /// For `model` with its declared Θ and U, the cost matrix `h` (m × m) and CLF weight `p`.
    pub fn new(model: M, h: Vec<f64>, p: f64) -> Result<Self, RobustQpError> {
        let m = model.n_input();
        let layout = RobustQpLayout {
            n_input: m,
            input_set: InputSet::Box(model.default_input_box().to_vec()),
            mm_barriers: 0,
            mm_clfs: 1,
            l_barriers: vec![],
            l_clfs: vec![],
            relax: Some(p),
        };
        let qp = RobustQp::new(layout)?;
        Ok(ClfOnly {
            theta_box: model.default_param_box().to_vec(),
            h,
            qp,
            lg: vec![Interval::ZERO; m],
            clf: [RobustRow {
                g_lo: vec![0.0; m],
                g_hi: vec![0.0; m],
                rhs: 0.0,
            }],
            model,
        })
    }

    /// One step at `x` with reference `r`: writes u.
    pub fn control(
        &mut self,
        x: &[f64],
        r: &[f64],
        u: &mut [f64],
    ) -> Result<ControlStatus, RobustQpError> {
        let e = self
            .model
            .lyapunov_enclosure(x, &self.theta_box, &mut self.lg)
            .ok_or(RobustQpError::NonFinite {
                what: "the model declares no Lyapunov function".into(),
            })?;
        let row = &mut self.clf[0];
        for (k, g) in self.lg.iter().enumerate() {
            row.g_lo[k] = g.lo;
            row.g_hi[k] = g.hi;
        }
        let upper = e.lf_v_alpha.hi.min((e.lf_v + e.alpha_v).hi);
        row.rhs = -upper;
        let sol = self
            .qp
            .solve(&self.h, r, Rows::new(&[], &self.clf, &[], &[]))?;
        u.copy_from_slice(sol.u);
        Ok(ControlStatus::Solved)
    }
}

// ---------------------------------------------------------------------------------------------------------
// The runner.

fn config(s: &PaperScenario) -> SimConfig {
    SimConfig {
        control_period: CONTROL_PERIOD,
        substeps: SUBSTEPS,
        duration: s.duration,
    }
}

/// Simulates `model` under `ctrl(t, x, u)`, timing every call.
fn timed<M, C, S, E>(
    model: &M,
    s: &PaperScenario,
    theta: &Scenario,
    fallback: &[f64],
    mut ctrl: C,
) -> Result<(Trajectory, Vec<f64>), SimError>
where
    M: Model + ?Sized,
    C: FnMut(f64, &[f64], &mut [f64]) -> Result<S, E>,
    S: Into<StepStatus>,
    E: fmt::Display,
{
    let mut times = Vec::with_capacity((s.duration / CONTROL_PERIOD) as usize + 1);
    let traj = simulate(
        model,
        &s.x0,
        |t, th: &mut [f64]| theta.theta(t, th),
        |t, x: &[f64], u: &mut [f64]| {
            let start = Instant::now();
            let r = ctrl(t, x, u);
            times.push(start.elapsed().as_secs_f64());
            r
        },
        fallback,
        &config(s),
    )?;
    Ok((traj, times))
}

fn robust<M: Model>(model: M, h: Vec<f64>) -> Result<RobustController<M>, FilterError> {
    let mut c = RobustController::new(model)?;
    c.set_cost(Cost::Constant(h))?;
    c.set_clf_weight(CLF_WEIGHT)?;
    Ok(c)
}

/// Runs a robust controller (reference 0, as in (17a)) on its own model.
fn run_robust<M: Model + Clone>(
    model: M,
    s: &PaperScenario,
    theta: &Scenario,
    h: Vec<f64>,
    fallback: &[f64],
    point_box: bool,
) -> Result<(Trajectory, Vec<f64>), PaperError> {
    let mut c = robust(model.clone(), h)?;
    if point_box {
        let mut th = vec![0.0; model.n_param()];
        theta.theta(0.0, &mut th);
        let b: Vec<Interval> = th.iter().map(|&v| Interval::point(v)).collect();
        c.set_param_box(&b)?;
        c.set_rate_box(&vec![Interval::ZERO; model.n_param()])?;
    }
    let r = vec![0.0; model.n_input()];
    Ok(timed(&model, s, theta, fallback, |_t, x, u| {
        c.control(x, &r, u)
    })?)
}

fn acc_h() -> Vec<f64> {
    // H = 1/m² with the nominal mass, the weight of the baselines (QpWeights::for_model).
    let m = AccKnownMass::default().m;
    vec![1.0 / (m * m)]
}

/// Simulates `method` on `scenario` (see the module documentation for every choice).
pub fn run(s: &PaperScenario, method: Method) -> Result<RunResult, PaperError> {
    let not_applicable = || PaperError::NotApplicable {
        scenario: s.name,
        method,
    };
    let (traj, times) = match s.plant {
        Plant::AccKnownMass => {
            let fb = [-ACC_U_MAX];
            let model = AccKnownMass::default();
            let th = &s.theta_star;
            match method {
                Method::RcbfMm => run_robust(model, s, th, acc_h(), &fb, false)?,
                Method::RcbfL => {
                    run_robust(AccKnownMassAffine::default(), s, th, acc_h(), &fb, false)?
                }
                Method::Acbf => {
                    let mut c = Acbf::with_gain_bound(
                        model.clone(),
                        &s.x0,
                        s.theta_hat0,
                        DEFAULT_SATURATION,
                        1.0,
                    )?;
                    timed(&model, s, th, &fb, |t, x, u| c.control(t, x, u))?
                }
                Method::Racbf => {
                    let mut c = Racbf::with_gain_bound(model.clone(), &s.x0, s.theta_hat0, 1.0)?;
                    timed(&model, s, th, &fb, |t, x, u| c.control(t, x, u))?
                }
                Method::NominalCbf => {
                    let mut c = NominalCbf::new(model.clone());
                    timed(&model, s, th, &fb, |t, x, u| c.control(t, x, u))?
                }
                Method::OracleCbf => {
                    let mut c = OracleCbf::new(model.clone(), th.clone());
                    timed(&model, s, th, &fb, |t, x, u| c.control(t, x, u))?
                }
                _ => return Err(not_applicable()),
            }
        }
        Plant::AccUnknownMass => {
            let fb = [-ACC_U_MAX];
            match method {
                Method::RcbfMm => run_robust(
                    AccUnknownMass::default(),
                    s,
                    &s.theta_star,
                    acc_h(),
                    &fb,
                    false,
                )?,
                Method::RcbfL => {
                    let th = s.theta_star_affine.as_ref().unwrap_or(&s.theta_star);
                    run_robust(AccUnknownMassAffine::default(), s, th, acc_h(), &fb, false)?
                }
                _ => return Err(not_applicable()),
            }
        }
        Plant::Shoulder { taue } => {
            let fb = [SHOULDER_U_MAX; 3];
            let mm = Shoulder {
                taue,
                ..Shoulder::default()
            };
            let id = vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
            let th = &s.theta_star;
            match method {
                Method::RcbfMm => run_robust(mm, s, th, id, &fb, false)?,
                Method::RcbfL => {
                    let l = ShoulderAffine {
                        taue,
                        ..ShoulderAffine::default()
                    };
                    run_robust(l, s, th, id, &fb, false)?
                }
                Method::KnownBh => {
                    if th
                        .profiles
                        .iter()
                        .any(|p| !matches!(p, Profile::Constant(_)))
                    {
                        return Err(not_applicable());
                    }
                    run_robust(mm, s, th, id, &fb, true)?
                }
                Method::ClfOnly => {
                    let mut c = ClfOnly::new(mm.clone(), id, CLF_WEIGHT)?;
                    let r = [0.0; 3];
                    timed(&mm, s, th, &fb, |_t, x, u| c.control(x, &r, u))?
                }
                _ => return Err(not_applicable()),
            }
        }
    };
    Ok(summarise(s, method, traj, &times))
}

fn summarise(s: &PaperScenario, method: Method, traj: Trajectory, times: &[f64]) -> RunResult {
    let min_h = traj.min_h.iter().copied().fold(f64::INFINITY, f64::min);
    let violation_steps = traj
        .records
        .iter()
        .filter(|r| r.h.iter().any(|&h| h < 0.0))
        .count();
    let err = |x: &[f64]| match s.plant {
        Plant::AccKnownMass | Plant::AccUnknownMass => x[0] - AccKnownMass::default().vd,
        Plant::Shoulder { .. } => x[0] - Shoulder::default().phie,
    };
    let n = traj.records.len().max(1) as f64;
    let tracking_rms = (traj.records.iter().map(|r| err(&r.x).powi(2)).sum::<f64>() / n).sqrt();
    let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
    let max = times.iter().copied().fold(0.0, f64::max);
    let mut sorted = times.to_vec();
    sorted.sort_by(f64::total_cmp);
    // Nearest rank: the smallest time with at least a fraction q of the calls at or below it.
    let rank = |q: f64| {
        let k = (q * sorted.len() as f64).ceil() as usize;
        sorted.get(k.max(1) - 1).copied().unwrap_or(0.0)
    };
    RunResult {
        scenario: s.name,
        method,
        min_h,
        violation_steps,
        tracking_rms,
        mean_step_us: mean * 1e6,
        max_step_us: max * 1e6,
        median_step_us: rank(0.5) * 1e6,
        p99_step_us: rank(0.99) * 1e6,
        failures: traj.failures(),
        fallbacks: traj.fallbacks(),
        trajectory: traj,
    }
}

/// The sampled-data tolerance ε of the ACC: how far h(x, θ*) can fall below 0 under robust rows that were
/// solved at every control instant (the argument of `tests/it/closed_loop.rs`, integrated more tightly).
///
/// The row makes Q = ḣ + γh ≥ 0 at (x(t_k), θ, θ̇) for every θ ∈ Θ, θ̇ ∈ Θ_d, hence for θ*(t), θ̇*(t) at any t
/// of the period; so the true q(t) ≥ −L (t − t_k), where L bounds the change of Q through the motion of the
/// state: L = sup|∂Q/∂v|·sup|v̇| + γ sup|ḋ| with |∂Q/∂v| ≤ 1 + γT_c + T_c |∂v̇/∂v|,
/// |v̇| ≤ u_max/m_min + F_r(v_max)/m_min, |ḋ| ≤ max(16 − v_min, v_max − 10) over the speeds [`v_min`, `v_max`]
/// the run visits (the upper ends of the model's boxes, per unit mass). With e = −h, ė ≤ −γe + L s on
/// s = t − t_k ∈ [0, T], so e(t_k + s) ≤ max(e_k, 0) + L s²/2 and e_{k+1} ≤ max(e_k, 0) e^{−γT} + L T²/2; from
/// h(x0) ≥ 0 by induction max(e_k, 0) ≤ e* = (L T²/2)/(1 − e^{−γT}), and
/// ε = e* + L T²/2 ≈ L T/(2γ) (half the comparison bound L T/γ of `closed_loop.rs`).
pub fn acc_epsilon(plant: Plant, v_min: f64, v_max: f64) -> f64 {
    let (tc, gamma) = (1.8, 1.0);
    // Upper ends of the boxes: per unit mass for both models.
    let (inv_m, f0m, f1m, f2m) = match plant {
        Plant::AccUnknownMass => (0.0007143, 0.000715, 0.0043, 0.000215),
        _ => (1.0 / 1650.0, 0.15 / 1650.0, 6.0 / 1650.0, 0.3 / 1650.0),
    };
    let dvdot_dv = f1m + 2.0 * f2m * v_max;
    let dq_dv = 1.0 + gamma * tc + tc * dvdot_dv;
    let vdot = inv_m * ACC_U_MAX + f0m + f1m * v_max + f2m * v_max * v_max;
    let ddot = (16.0 - v_min).max(v_max - 10.0);
    let l = dq_dv * vdot + gamma * ddot;
    let step = 0.5 * l * CONTROL_PERIOD * CONTROL_PERIOD;
    step / (1.0 - (-gamma * CONTROL_PERIOD).exp()) + step
}
