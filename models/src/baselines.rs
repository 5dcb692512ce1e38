//! The controllers the paper compares against on the known-mass adaptive cruise control ([`AccKnownMass`],
//! paper §4.1, Fig. 1), all as CLF-CBF quadratic programs of the form (17):
//!
//! - [`Acbf`]: adaptive CLF + adaptive CBF of Taylor & Ames (2020) (docs/method.md, "aCBF of Taylor and Ames");
//! - [`Racbf`]: robust adaptive CBF of Lopez, Slotine & How (2020) with projection, and the adaptive CLF of
//!   Taylor & Ames as its companion (docs/method.md, "RaCBF of Lopez, Slotine and How");
//! - [`NominalCbf`]: the CLF-CBF QP with the nominal parameters, no adaptation;
//! - [`OracleCbf`]: the same QP knowing θ*(t) and θ̇*(t) exactly: the reference the cost of robustness is
//!   measured against.
//!
//! # The model in the baselines' form
//!
//! x = (v, d), θ = (f0, f1, f2, v_l) and ẋ = f(x) + F(x) θ + g u with f = [0; −v],
//! F = [[−1/m, −v/m, −v²/m, 0], [0, 0, 0, 1]], g = [1/m; 0]. The time-to-collision barrier is
//! h(x, θ) = d − T_c (v − v_l), so ∂h/∂x = [−T_c, 1], ∂h/∂θ = [0, 0, 0, T_c], and the two regressors the update
//! laws use are
//!
//! - Y_h(x) = (∂h/∂x F(x))ᵀ = [T_c/m, T_c v/m, T_c v²/m, 1]ᵀ ([`barrier_regressor`]);
//! - Y_V(x) = (∂V/∂x F(x))ᵀ = −(2 (v − v_d)/m) [1, v, v², 0]ᵀ for V = (v − v_d)² ([`clf_regressor`]).
//!
//! The rows themselves (h, L_f h, L_g h, V, L_f V, L_g V at a point θ) come from the code `rcbf_model!` generated
//! for [`AccKnownMass`] (`barrier_point`, `lyapunov_point`), so the baselines use the same derivation as the
//! robust filter; the regressors are written by hand and checked against the generated code in
//! `models/tests/all/baselines.rs`.
//!
//! # The common QP
//!
//! Every controller solves, at each control instant, with [`RobustQp`] (one MM barrier row and one MM CLF row
//! with g_lo = g_hi, i.e. plain linear rows, and a relaxation δ):
//!
//! min over u ∈ U, δ of ½ H u² + p δ²  s.t.  L_g V u ≤ −L_f V(θ_V) − α_V(V) + δ,  (CBF row of the method),
//!
//! with the same data for all four:
//!
//! - **H = 1/m²** ([`QpWeights::input`]): the cost is ½ (u/m)², half the squared commanded acceleration, so that
//!   δ is traded against an acceleration, not against newtons. The reference input is 0 as in the paper's (17a)
//!   (no nominal controller inside the QP).
//! - **p = 1** ([`QpWeights::slack`]; δ is in m²/s³): with it the relaxed CLF leaves a steady-state speed
//!   error of about 0.2 m/s at v_d = 24 m/s (the balance ½a² against p δ², a ≈ F_r/m ≈ 0.16 m/s²), and far from
//!   v_d the QP asks for the full input, so the CBF row is what limits the approach to the lead vehicle.
//! - **α_V(V) = 5 V**, the rate the model declares (`lyapunov speed ..., alpha(V) = 5*V`), and
//!   **α(h) = γ h** with the model's γ = 1 s⁻¹ for the rows that have a class-K term (nominal, oracle, RaCBF).
//! - **U = [−4855.95, 4855.95] N**, the model's input box.
//!
//! No answer of a QP that was not solved (and verified by [`RobustQp`]) is ever returned: [`BaselineError::Qp`] carries the
//! [`RobustQpError`], and the output slice is left untouched. In [`rcbf::simulate`] the fallback input is then
//! applied for that period (the tests use full braking).
//!
//! # Estimators in a sampled-data loop
//!
//! The simulator ([`rcbf::simulate`]) calls the controller once per control period and holds its input. The
//! adaptive controllers integrate their estimates inside [`Acbf::control`] / [`Racbf::control`]: the call at
//! t_k first advances θ̂ from the previous call's time t_{k−1} to t_k with the rate computed there (forward Euler,
//! the update law held over the period like the input), then solves the QP with θ̂(t_k), then stores the rate
//! θ̂̇(x(t_k), θ̂(t_k)) for the next call. Every update law here depends on x and θ̂ only, never on u, so the
//! estimate advances even when the QP fails. The controllers are therefore plain closures for the simulator:
//!
//! ```
//! use rcbf::{simulate, SimConfig};
//! use rcbf_models::baselines::{Acbf, DEFAULT_SATURATION, NOMINAL_THETA};
//! use rcbf_models::scenario::{Profile, Scenario};
//! use rcbf_models::AccKnownMass;
//!
//! let model = AccKnownMass::default();
//! let x0 = [14.0, 30.0];
//! let mut acbf = Acbf::with_gain_bound(model.clone(), &x0, NOMINAL_THETA, DEFAULT_SATURATION, 1.0)?;
//! let lead = Scenario {
//!     profiles: [0.05, 4.0, 0.2, 12.0].map(Profile::Constant).to_vec(),
//! };
//! let cfg = SimConfig { control_period: 0.01, substeps: 10, duration: 1.0 };
//! let traj = simulate(
//!     &model,
//!     &x0,
//!     |t, th: &mut [f64]| lead.theta(t, th),
//!     |t, x: &[f64], u: &mut [f64]| acbf.control(t, x, u),
//!     &[-4855.95],
//!     &cfg,
//! )?;
//! assert_eq!(acbf.history().len(), traj.records.len());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! and keep, per call, the estimates and δ in [`Acbf::history`] / [`Racbf::history`] for plots and checks.
//! [`Acbf::reset`] / [`Racbf::reset`] start a new run; a call with a time earlier than the previous one is an
//! error ([`BaselineError::TimeWentBack`]).

use rcbf::solver::{RobustQp, RobustQpLayout, Rows};
use rcbf::{InputSet, Interval, Model, RobustQpError, RobustRow};

use crate::acc::AccKnownMass;
use crate::scenario::{Profile, Scenario};

/// Number of parameters θ = (f0, f1, f2, v_l).
pub const N_PARAM: usize = 4;

/// The nominal parameters of [`NominalCbf`]: the friction coefficients of Ames et al. (0.1 N, 5 N·s/m,
/// 0.25 N·s²/m², docs/method.md, "ACC with known mass") and the middle of the lead-speed box [10, 16], 13 m/s.
pub const NOMINAL_THETA: [f64; N_PARAM] = [0.1, 5.0, 0.25, 13.0];

/// Index of v_l in θ.
const VL: usize = 3;

/// Errors of the baseline controllers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BaselineError {
    /// The QP was not solved (infeasible rows, solver failure, inaccurate answer, bad data).
    #[error("baseline qp: {0}")]
    Qp(#[from] RobustQpError),
    /// A slice has the wrong length.
    #[error("{0}")]
    Dimension(#[from] rcbf::DimensionError),
    /// A value is NaN or infinite.
    #[error("non-finite {what}")]
    NonFinite {
        /// Which value.
        what: String,
    },
    /// `control` was called with a time before the previous call's (use `reset` to start a new run).
    #[error("control called at t = {t} after t = {previous} (reset the controller for a new run)")]
    TimeWentBack {
        /// The previous call's time.
        previous: f64,
        /// The time given.
        t: f64,
    },
    /// A gain cannot be chosen or is invalid (e.g. the start is outside the set the bound needs).
    #[error("invalid gain: {message}")]
    InvalidGain {
        /// What is wrong.
        message: String,
    },
}

/// The weights of the QP (17a) shared by all four controllers (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpWeights {
    /// H (the 1×1 matrix of ½ u H u), in 1/N². Default 1/m².
    pub input: f64,
    /// p, the weight of δ². Default 1.
    pub slack: f64,
}

impl QpWeights {
    /// H = 1/m², p = 1.
    pub fn for_model(model: &AccKnownMass) -> Self {
        QpWeights {
            input: 1.0 / (model.m * model.m),
            slack: 1.0,
        }
    }
}

/// (∂h/∂x F(x))ᵀ = [T_c/m, T_c v/m, T_c v²/m, 1]ᵀ for the TTC barrier: the coefficient of θ in L_f h.
pub fn barrier_regressor(model: &AccKnownMass, x: &[f64]) -> [f64; N_PARAM] {
    let v = x[0];
    let k = model.tc / model.m;
    [k, k * v, k * v * v, 1.0]
}

/// (∂V/∂x F(x))ᵀ = −(2 (v − v_d)/m) [1, v, v², 0]ᵀ for V = (v − v_d)²: the coefficient of θ in L_f V.
pub fn clf_regressor(model: &AccKnownMass, x: &[f64]) -> [f64; N_PARAM] {
    let v = x[0];
    let k = -2.0 * (v - model.vd) / model.m;
    [k, k * v, k * v * v, 0.0]
}

/// θ̇*(t) of a scenario (the right derivative): 0 for constant profiles, a ω cos(ω t + φ) for sines, and for
/// bang-bang profiles the slope (`up` or `down`) of the segment that starts at t, picked by the sign of the
/// profile's increment over the next 1e-7 s (exact: the profile is piecewise linear with these two slopes).
pub fn scenario_rate(scenario: &Scenario, t: f64, out: &mut [f64]) {
    for (o, p) in out.iter_mut().zip(&scenario.profiles) {
        *o = match p {
            Profile::Constant(_) => 0.0,
            Profile::Sine { a, w, phase, .. } => a * w * (w * t + phase).cos(),
            Profile::BangBang { up, down, .. } => {
                let step = p.at(t + 1e-7) - p.at(t);
                if step > 0.0 {
                    *up
                } else if step < 0.0 {
                    *down
                } else {
                    0.0
                }
            }
        };
    }
}

fn check_io(x: &[f64], u: &[f64]) -> Result<(), BaselineError> {
    rcbf::DimensionError::check("x", 2, x.len())?;
    rcbf::DimensionError::check("u", 1, u.len())?;
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(BaselineError::NonFinite {
            what: format!("x[{i}]"),
        });
    }
    Ok(())
}

fn check_finite(what: &str, v: &[f64]) -> Result<(), BaselineError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(BaselineError::NonFinite {
            what: format!("{what}[{i}]"),
        }),
        None => Ok(()),
    }
}

/// The answer of the common QP.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpAnswer {
    /// The input u (N).
    pub u: f64,
    /// The relaxation δ ≥ 0 of the CLF row.
    pub delta: f64,
}

/// The common QP (17) with one CLF row and one CBF row, built lazily so that the public weights and input box
/// of the controllers can be changed between calls (the layout, which holds p and U, is rebuilt when they
/// change).
#[derive(Debug, Default)]
struct AccQp {
    built: Option<(RobustQp, f64, Interval)>,
    /// The CBF row and the CLF row of the last call, rewritten in place (no allocation after the first call).
    cbf: [RobustRow; 1],
    clf: [RobustRow; 1],
}

/// A CLF row L_gV u ≤ rhs + δ or a CBF row L_gh u ≥ rhs.
#[derive(Clone, Copy, Debug)]
struct Row {
    g: f64,
    rhs: f64,
}

impl Row {
    /// Writes the row into `out` as an MM row with g_lo = g_hi = g.
    fn write(self, out: &mut RobustRow) {
        for v in [&mut out.g_lo, &mut out.g_hi] {
            v.clear();
            v.push(self.g);
        }
        out.rhs = self.rhs;
    }
}

impl AccQp {
    fn solve(
        &mut self,
        weights: &QpWeights,
        input_box: Interval,
        clf: Row,
        cbf: Row,
    ) -> Result<QpAnswer, BaselineError> {
        let stale = match &self.built {
            Some((_, p, b)) => *p != weights.slack || *b != input_box,
            None => true,
        };
        if stale {
            let qp = RobustQp::new(RobustQpLayout {
                n_input: 1,
                input_set: InputSet::Box(vec![input_box]),
                mm_barriers: 1,
                mm_clfs: 1,
                l_barriers: vec![],
                l_clfs: vec![],
                relax: Some(weights.slack),
            })?;
            self.built = Some((qp, weights.slack, input_box));
        }
        let (qp, _, _) = self.built.as_mut().expect("built above");
        cbf.write(&mut self.cbf[0]);
        clf.write(&mut self.clf[0]);
        let sol = qp.solve(
            &[weights.input],
            &[0.0],
            Rows::new(&self.cbf, &self.clf, &[], &[]),
        )?;
        Ok(QpAnswer {
            u: sol.u[0],
            delta: sol.delta,
        })
    }
}

/// The CLF row L_g V u ≤ −L_f V(θ) − α_V(V) + δ at a parameter θ (the aCLF's Λ_V = θ̂_V: V is θ̂-independent).
fn clf_row(model: &AccKnownMass, x: &[f64], theta: &[f64]) -> Row {
    let mut lg = [0.0];
    let p = model
        .lyapunov_point(x, theta, &mut lg)
        .expect("AccKnownMass declares a Lyapunov function");
    Row {
        g: lg[0],
        rhs: -p.lf_v_alpha,
    }
}

/// Per control call of an adaptive controller: the estimates used at `t` and the QP's answer.
#[derive(Clone, Debug, PartialEq)]
pub struct EstimateSample {
    /// Time of the call.
    pub t: f64,
    /// The estimate used by the barrier row (Taylor & Ames: ψ̂ of the aCBF; Lopez: θ̂ of the RaCBF).
    pub theta_cbf: [f64; N_PARAM],
    /// The estimate used by the CLF row.
    pub theta_clf: [f64; N_PARAM],
    /// The QP's answer, `None` when the QP failed (the simulator's fallback was applied).
    pub answer: Option<QpAnswer>,
}

/// Sampled-data integration of the estimates: the rates computed at the previous call, applied at the next.
#[derive(Clone, Debug, Default, PartialEq)]
struct Pending {
    t: f64,
    rate_cbf: [f64; N_PARAM],
    rate_clf: [f64; N_PARAM],
}

fn advance(
    pending: &Option<Pending>,
    t: f64,
    cbf: &mut [f64; N_PARAM],
    clf: &mut [f64; N_PARAM],
) -> Result<(), BaselineError> {
    if !t.is_finite() {
        return Err(BaselineError::NonFinite {
            what: "t".to_string(),
        });
    }
    if let Some(p) = pending {
        if t < p.t {
            return Err(BaselineError::TimeWentBack { previous: p.t, t });
        }
        let dt = t - p.t;
        for i in 0..N_PARAM {
            cbf[i] += dt * p.rate_cbf[i];
            clf[i] += dt * p.rate_clf[i];
        }
    }
    Ok(())
}

fn max_error_sq(theta_hat0: &[f64; N_PARAM], theta_box: &[Interval; N_PARAM]) -> f64 {
    theta_hat0
        .iter()
        .zip(theta_box)
        .map(|(&c, b)| {
            let e = (c - b.lo).abs().max((b.hi - c).abs());
            e * e
        })
        .sum()
}

fn check_gains(what: &str, g: &[f64; N_PARAM]) -> Result<(), BaselineError> {
    match g.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
        Some(i) => Err(BaselineError::InvalidGain {
            message: format!("{what}[{i}] = {} must be finite and positive", g[i]),
        }),
        None => Ok(()),
    }
}

// ---------------------------------------------------------------------------------------------------------
// Taylor & Ames.

/// The adaptive CLF + adaptive CBF of Taylor & Ames, "Adaptive Safety with Control Barrier Functions" (ACC
/// 2020), docs/method.md, "aCBF of Taylor and Ames", on the known-mass ACC.
///
/// **aCBF.** h_a(x, θ̂) is the saturated square of the TTC barrier h(x, θ̂) = d − T_c (v − v̂_l):
///
/// h_a = α_s² − (h − α_s)² for h < α_s, α_s² otherwise  ([`Acbf::saturation`] = α_s, in metres),
///
/// the shape of the two public ACC reproductions (docs/method.md, "aCBF of Taylor and Ames"). It is C¹, h_a ≥ 0 ⇔ h
/// ≥ 0, so
/// C_θ̂ = {h_a ≥ 0} is the estimated TTC set, and ∂h_a/∂h = c := 2 (α_s − h)⁺ vanishes for h ≥ α_s: Taylor &
/// Ames' condition has no class-K term (∂h_a/∂x [f + F Λ_h + g u] ≥ 0, not ≥ −α(h_a)), which with the plain
/// h would forbid every decrease of h anywhere; the saturation confines it to the band h < α_s. Why not h
/// itself: then the row would be ḣ ≥ 0 everywhere and the car could never close in on the lead vehicle.
///
/// The row, with the tuning function Λ_h = θ̂_h − Γ_h (∂h_a/∂θ̂)ᵀ = θ̂_h − Γ_h c [0, 0, 0, T_c]ᵀ (this is
/// where the dependence of h on v̂_l enters: it accounts for ∂h_a/∂θ̂ · θ̂̇_h exactly), is
/// c · (L_f h(x, Λ_h) + L_g h u) ≥ 0; for c > 0 it is divided by c, for c = 0 it is vacuous (a row that every
/// u ∈ U satisfies by 1 m/s is passed instead of a zero row).
///
/// **Update law** (no projection: Taylor & Ames have none): θ̂̇_h = −Γ_h (∂h_a/∂x F)ᵀ = −Γ_h c Y_h(x). With
/// h̄ = h_a − ½ θ̃ᵀ Γ_h⁻¹ θ̃ (θ̃ = θ* − θ̂_h, θ* constant), dh̄/dt = c (L_f h(x, Λ_h) + L_g h u) ≥ 0, so
/// h_a(x, θ̂_h) ≥ ½ θ̃ᵀ Γ_h⁻¹ θ̃ ≥ 0 for all t if it holds at t = 0: that is the gain bound
/// λ_min(Γ_h) ≥ ‖θ̃_max‖² / (2 h_a(x0, θ̂0)), ‖θ̃_max‖ = max over Θ of ‖θ − θ̂0‖ ([`Acbf::with_gain_bound`]).
///
/// **aCLF** (Krstić–Kokotović tuning functions): V = (v − v_d)² does not depend on θ̂, so Λ_V = θ̂_V and the row is
/// L_g V u ≤ −L_f V(θ̂_V) − 5 V + δ, with the update law θ̂̇_V = Γ_V (∂V/∂x F)ᵀ = Γ_V Y_V(x). Then
/// W = V + ½ θ̃ᵀ Γ_V⁻¹ θ̃ has Ẇ = L_f V(θ̂_V) + L_g V u ≤ −5 V + δ (the θ̃ terms cancel).
///
/// **Separate estimates** θ̂_V (CLF) and θ̂_h (CBF), as in a third-party implementation
/// (TaylorController, docs/method.md, "aCBF of Taylor and Ames"): with one shared estimate the two update laws would
/// be summed and
/// neither cancellation argument (W, h̄) would hold alone. Both start at the same θ̂0. Γ_V is not constrained by
/// any bound; the default [`Acbf::default_clf_gain`] is Γ_V = diag(w_i²) (w the widths of Θ, per second), so that
/// every normalised component θ_i / w_i adapts at the same rate (a scalar Γ_V would move f1 and f2, whose
/// regressor entries differ by the factor v, at very different relative speeds).
///
/// **Saturation** [`DEFAULT_SATURATION`] = 5 m. The tuning function lowers v̂_l by Γ_h c T_c ≤ 2 α_s γ T_c in
/// the row; with the gain at its bound and h(x0, θ̂0) ≥ α_s (so h_a(x0, θ̂0) = α_s²) that is at most
/// ‖θ̃_max‖² T_c / α_s, about 18/α_s m/s for a guess in the middle of Θ (‖θ̃_max‖² ≈ 10), against a braking
/// authority T_c (u_max + F_r)/m ≈ 5.4 m/s. In trial runs (x0 = (12 m/s, 3.9 m), v_l* = 10 m/s, θ̂0 the
/// nominal values, 30 s) α_s = 1 m and 3 m gave 2934 and 111 infeasible QPs of 3000, α_s = 5 m none.
///
/// **Where it fails.** The row asks for ḣ(Λ_h) ≥ 0 as soon as h(x, θ̂_h) < α_s, so a car that enters the band
/// closing faster than the braking authority meets an infeasible QP ([`BaselineError::Qp`]); this is the
/// condition's doing, not α_s's. The estimate keeps moving meanwhile (the law depends on x only) and,
/// unprojected, can diverge during a long infeasible stretch (in this model full braking drives v below 0).
#[derive(Debug)]
pub struct Acbf {
    /// The model (constants m, T_c, v_d).
    pub model: AccKnownMass,
    /// The QP weights (shared with the other baselines).
    pub weights: QpWeights,
    /// The input box U.
    pub input_box: Interval,
    /// α_s of the saturated square (m).
    pub saturation: f64,
    /// Γ_h, diagonal (λ_min(Γ_h) is the smallest entry).
    pub gamma_cbf: [f64; N_PARAM],
    /// Γ_V, diagonal.
    pub gamma_clf: [f64; N_PARAM],
    theta_cbf: [f64; N_PARAM],
    theta_clf: [f64; N_PARAM],
    theta0: [f64; N_PARAM],
    pending: Option<Pending>,
    history: Vec<EstimateSample>,
    qp: AccQp,
}

/// The default α_s of [`Acbf`] (m).
pub const DEFAULT_SATURATION: f64 = 5.0;

/// Γ_V = diag(w_i²) per second, w the widths of Θ (see [`Acbf`]).
fn width_sq_gain(theta_box: &[Interval; N_PARAM]) -> [f64; N_PARAM] {
    let mut g = [0.0; N_PARAM];
    for (gi, b) in g.iter_mut().zip(theta_box) {
        *gi = (b.hi - b.lo) * (b.hi - b.lo);
    }
    g
}

fn param_box(model: &AccKnownMass) -> [Interval; N_PARAM] {
    let b = model.default_param_box();
    [b[0], b[1], b[2], b[3]]
}

impl Acbf {
    /// A controller with explicit gains, starting from the estimate `theta_hat0` (both estimates).
    pub fn new(
        model: AccKnownMass,
        theta_hat0: [f64; N_PARAM],
        saturation: f64,
        gamma_cbf: [f64; N_PARAM],
        gamma_clf: [f64; N_PARAM],
    ) -> Result<Acbf, BaselineError> {
        check_finite("theta_hat0", &theta_hat0)?;
        check_gains("gamma_cbf", &gamma_cbf)?;
        check_gains("gamma_clf", &gamma_clf)?;
        if !(saturation.is_finite() && saturation > 0.0) {
            return Err(BaselineError::InvalidGain {
                message: format!("saturation {saturation} must be finite and positive"),
            });
        }
        let input_box = model.default_input_box()[0];
        Ok(Acbf {
            weights: QpWeights::for_model(&model),
            input_box,
            saturation,
            gamma_cbf,
            gamma_clf,
            theta_cbf: theta_hat0,
            theta_clf: theta_hat0,
            theta0: theta_hat0,
            pending: None,
            history: Vec::new(),
            qp: AccQp::default(),
            model,
        })
    }

    /// The default Γ_V = diag(w_i²) of the model's parameter box (see [`Acbf`]).
    pub fn default_clf_gain(model: &AccKnownMass) -> [f64; N_PARAM] {
        width_sq_gain(&param_box(model))
    }

    /// The scalar bound of the gain: ‖θ̃_max‖² / (2 h_a(x0, θ̂0)) with ‖θ̃_max‖ = max over the box of
    /// ‖θ − θ̂0‖ (the farthest corner). Errors if h_a(x0, θ̂0) ≤ 0 (the start is outside C_θ̂0: no gain works).
    pub fn gain_bound(
        model: &AccKnownMass,
        x0: &[f64],
        theta_hat0: &[f64; N_PARAM],
        theta_box: &[Interval; N_PARAM],
        saturation: f64,
    ) -> Result<f64, BaselineError> {
        let ha = saturated_square(model.barrier(0, x0, theta_hat0), saturation);
        if ha.is_nan() || ha <= 0.0 {
            return Err(BaselineError::InvalidGain {
                message: format!("h_a(x0, theta_hat0) = {ha} must be positive"),
            });
        }
        Ok(max_error_sq(theta_hat0, theta_box) / (2.0 * ha))
    }

    /// A controller with Γ_h = k · bound · I, the bound of [`Acbf::gain_bound`] over the model's parameter box
    /// (`factor` k ≥ 1; Black et al.'s implementation uses k = 1), and Γ_V = [`Acbf::default_clf_gain`].
    pub fn with_gain_bound(
        model: AccKnownMass,
        x0: &[f64],
        theta_hat0: [f64; N_PARAM],
        saturation: f64,
        factor: f64,
    ) -> Result<Acbf, BaselineError> {
        if !(factor.is_finite() && factor >= 1.0) {
            return Err(BaselineError::InvalidGain {
                message: format!("gain factor {factor} must be at least 1"),
            });
        }
        let bound = Self::gain_bound(&model, x0, &theta_hat0, &param_box(&model), saturation)?;
        let gamma_clf = Self::default_clf_gain(&model);
        Acbf::new(
            model,
            theta_hat0,
            saturation,
            [factor * bound; N_PARAM],
            gamma_clf,
        )
    }

    /// h_a(x, θ̂_h) at the current estimate.
    pub fn h_a(&self, x: &[f64]) -> f64 {
        saturated_square(self.model.barrier(0, x, &self.theta_cbf), self.saturation)
    }

    /// The current estimate of the aCBF, θ̂_h.
    pub fn estimate_cbf(&self) -> [f64; N_PARAM] {
        self.theta_cbf
    }

    /// The current estimate of the aCLF, θ̂_V.
    pub fn estimate_clf(&self) -> [f64; N_PARAM] {
        self.theta_clf
    }

    /// One sample per call of [`Acbf::control`] since the last reset.
    pub fn history(&self) -> &[EstimateSample] {
        &self.history
    }

    /// Forgets the run: both estimates back to θ̂0, no pending update, empty history.
    pub fn reset(&mut self) {
        self.theta_cbf = self.theta0;
        self.theta_clf = self.theta0;
        self.pending = None;
        self.history.clear();
    }

    /// The update laws at x and the current estimates: (θ̂̇_h, θ̂̇_V) = (−Γ_h c Y_h(x), Γ_V Y_V(x)).
    pub fn update_law(&self, x: &[f64]) -> ([f64; N_PARAM], [f64; N_PARAM]) {
        let c = self.slope(x);
        let yh = barrier_regressor(&self.model, x);
        let yv = clf_regressor(&self.model, x);
        let mut rh = [0.0; N_PARAM];
        let mut rv = [0.0; N_PARAM];
        for i in 0..N_PARAM {
            rh[i] = -self.gamma_cbf[i] * c * yh[i];
            rv[i] = self.gamma_clf[i] * yv[i];
        }
        (rh, rv)
    }

    /// The tuning function Λ_h = θ̂_h − Γ_h c [0, 0, 0, T_c]ᵀ at x.
    pub fn tuning(&self, x: &[f64]) -> [f64; N_PARAM] {
        let mut l = self.theta_cbf;
        l[VL] -= self.gamma_cbf[VL] * self.slope(x) * self.model.tc;
        l
    }

    /// c = ∂h_a/∂h at (x, θ̂_h).
    fn slope(&self, x: &[f64]) -> f64 {
        let h = self.model.barrier(0, x, &self.theta_cbf);
        2.0 * (self.saturation - h).max(0.0)
    }

    /// The input at time `t` for the state `x` (see the module documentation for the estimator's timing).
    pub fn control(&mut self, t: f64, x: &[f64], u_out: &mut [f64]) -> Result<(), BaselineError> {
        check_io(x, u_out)?;
        advance(&self.pending, t, &mut self.theta_cbf, &mut self.theta_clf)?;
        check_finite("theta_hat_cbf", &self.theta_cbf)?;
        check_finite("theta_hat_clf", &self.theta_clf)?;
        let (rate_cbf, rate_clf) = self.update_law(x);
        self.pending = Some(Pending {
            t,
            rate_cbf,
            rate_clf,
        });
        let clf = clf_row(&self.model, x, &self.theta_clf);
        let c = self.slope(x);
        let lambda = self.tuning(x);
        let (mut lg, mut dh) = ([0.0], [0.0; N_PARAM]);
        let bp = self
            .model
            .barrier_point(0, x, &lambda, &[0.0; N_PARAM], &mut lg, &mut dh);
        let cbf = if c > 0.0 {
            Row {
                g: lg[0],
                rhs: -bp.lf_h,
            }
        } else {
            // Vacuous: min over U of L_g h u, less 1 m/s.
            let worst = (lg[0] * self.input_box.lo).min(lg[0] * self.input_box.hi);
            Row {
                g: lg[0],
                rhs: worst - 1.0,
            }
        };
        let answer = self.qp.solve(&self.weights, self.input_box, clf, cbf);
        self.history.push(EstimateSample {
            t,
            theta_cbf: self.theta_cbf,
            theta_clf: self.theta_clf,
            answer: answer.as_ref().ok().copied(),
        });
        u_out[0] = answer?.u;
        Ok(())
    }
}

/// α_s² − (h − α_s)² below α_s, α_s² above.
pub fn saturated_square(h: f64, saturation: f64) -> f64 {
    if h < saturation {
        saturation * saturation - (h - saturation) * (h - saturation)
    } else {
        saturation * saturation
    }
}

// ---------------------------------------------------------------------------------------------------------
// Lopez et al.

/// The robust adaptive CBF of Lopez, Slotine & How, "Robust Adaptive Control Barrier Functions" (L-CSS 2020),
/// docs/method.md, "RaCBF of Lopez, Slotine and How", without set-membership identification (as in the paper's
/// comparison), with the aCLF of
/// Taylor & Ames as companion.
///
/// **RaCBF.** The barrier is the TTC barrier at the estimate, h(x, θ̂) = d − T_c (v − v̂_l), tightened by the
/// largest possible estimation error: h_r = h(x, θ̂) − ½ ϑ̃ᵀ Γ⁻¹ ϑ̃ with ϑ̃ = θ̄ − θ̲ (the widths of Θ: with θ̂
/// projected onto Θ, ‖θ* − θ̂‖ can be at most that, whatever θ̂0). The row is
///
/// L_f h(x, θ̂) + L_g h u + [∂h/∂θ̂ · θ̂̇] ≥ −γ h_r   (γ the model's, α(h) = γ h).
///
/// **The ∂h/∂θ̂ · θ̂̇ term** (docs/method.md, "RaCBF of Lopez, Slotine and How": Lopez's RaCBF is for h(x); here h
/// depends on θ through
/// v_l). By default ([`Racbf::rate_term`] = false) the row is Lopez's as published, evaluated at h(x, θ̂): the
/// term is dropped, which is how the paper's comparison applies RaCBF to the TTC barrier (it states that the
/// baselines only enforce D − T_c (v − v̂_l) ≥ 0) and what reproduces its Fig. 1 (left). Then not even S_θ̂ is
/// invariant while v̂_l moves. With `true` the row contains T_c · (θ̂̇)_{v_l}, the rate of v̂_l that the update
/// law and the projection apply over the next period; this is what the proof needs for a θ̂-dependent h: with
/// V = h(x, θ̂) − ½ θ̃ᵀ Γ⁻¹ θ̃ (θ* constant), V̇ = L_f h(x, θ̂) + L_g h u + ∂h/∂θ̂ θ̂̇ + θ̃ᵀ Γ⁻¹ (θ̂̇ − θ̂̇_raw)
/// ≥ −γ h_r ≥ −γ V (the projection term is ≥ 0 for a box and diagonal Γ), so h(x, θ̂) ≥ ½ θ̃ᵀ Γ⁻¹ θ̃ holds.
/// The corrected row asks for −T_c γ_a (often several m/s) more braking while v̂_l falls, which near the
/// boundary exceeds the input bound: the QP is then infeasible (see `models/tests/all/baselines.rs` for numbers).
///
/// **Update law with projection**: θ̂̇ = Proj_Θ(−Γ Y_h(x)), where Proj zeroes a component that sits on a face
/// of the box and points outwards, and the Euler step is clipped to Θ (for a diagonal Γ the clip is the
/// Γ⁻¹-weighted projection onto the box). Note that every entry of Y_h is positive (for v > 0): the law moves
/// every estimate down, towards the least friction and the slowest lead vehicle, whatever the data, until it
/// reaches the lower corner of Θ. From then on h(x, θ̂) ≤ h(x, θ*) for every θ* ∈ Θ, and since
/// Y_hᵀ (θ* − θ̂) ≥ 0 the true rate of h(x, θ̂) is at least the row's left side, so wherever the QP is feasible
/// the row keeps h_r ≥ 0 and the true constraint holds, even for a time-varying θ*. A violation of the true
/// constraint can only happen in the transient, while v̂_l > v_l*.
///
/// **Gain**: Γ = γ_a I with γ_a ≥ ‖ϑ̃‖² / (2 h(x0, θ̂0)), which is x0 ∈ C_r ([`Racbf::with_gain_bound`]).
///
/// **aCLF**: as in [`Acbf`] (row L_g V u ≤ −L_f V(θ̂_V) − 5 V + δ, θ̂̇_V = Γ_V Y_V(x), Γ_V = diag(w_i²)), a
/// separate estimate started at θ̂0, projected onto Θ like the RaCBF's (the projection only decreases
/// W = V + ½ θ̃ᵀ Γ_V⁻¹ θ̃ further).
#[derive(Debug)]
pub struct Racbf {
    /// The model (constants m, T_c, v_d, γ).
    pub model: AccKnownMass,
    /// The QP weights (shared with the other baselines).
    pub weights: QpWeights,
    /// The input box U.
    pub input_box: Interval,
    /// Θ: the projection's box and the source of ϑ̃.
    pub theta_box: [Interval; N_PARAM],
    /// Γ of the RaCBF, diagonal.
    pub gamma_cbf: [f64; N_PARAM],
    /// Γ_V of the aCLF, diagonal.
    pub gamma_clf: [f64; N_PARAM],
    /// Whether the barrier row contains ∂h/∂θ̂ · θ̂̇ (see above; default false, Lopez as published).
    pub rate_term: bool,
    theta_cbf: [f64; N_PARAM],
    theta_clf: [f64; N_PARAM],
    theta0: [f64; N_PARAM],
    pending: Option<Pending>,
    history: Vec<EstimateSample>,
    qp: AccQp,
}

fn project_rate(theta: &[f64; N_PARAM], b: &[Interval; N_PARAM], rate: &mut [f64; N_PARAM]) {
    for i in 0..N_PARAM {
        if (theta[i] <= b[i].lo && rate[i] < 0.0) || (theta[i] >= b[i].hi && rate[i] > 0.0) {
            rate[i] = 0.0;
        }
    }
}

fn clip(theta: &mut [f64; N_PARAM], b: &[Interval; N_PARAM]) {
    for i in 0..N_PARAM {
        theta[i] = theta[i].clamp(b[i].lo, b[i].hi);
    }
}

impl Racbf {
    /// A controller with explicit gains, starting from `theta_hat0` ∈ Θ (both estimates).
    pub fn new(
        model: AccKnownMass,
        theta_hat0: [f64; N_PARAM],
        gamma_cbf: [f64; N_PARAM],
        gamma_clf: [f64; N_PARAM],
    ) -> Result<Racbf, BaselineError> {
        check_finite("theta_hat0", &theta_hat0)?;
        check_gains("gamma_cbf", &gamma_cbf)?;
        check_gains("gamma_clf", &gamma_clf)?;
        let theta_box = param_box(&model);
        if let Some(i) = (0..N_PARAM).find(|&i| !theta_box[i].contains(theta_hat0[i])) {
            return Err(BaselineError::InvalidGain {
                message: format!(
                    "theta_hat0[{i}] = {} is outside the parameter box [{}, {}]",
                    theta_hat0[i], theta_box[i].lo, theta_box[i].hi
                ),
            });
        }
        Ok(Racbf {
            weights: QpWeights::for_model(&model),
            input_box: model.default_input_box()[0],
            theta_box,
            gamma_cbf,
            gamma_clf,
            rate_term: false,
            theta_cbf: theta_hat0,
            theta_clf: theta_hat0,
            theta0: theta_hat0,
            pending: None,
            history: Vec::new(),
            qp: AccQp::default(),
            model,
        })
    }

    /// The scalar bound ‖ϑ̃‖² / (2 h(x0, θ̂0)), ϑ̃ = θ̄ − θ̲. Errors if h(x0, θ̂0) ≤ 0.
    pub fn gain_bound(
        model: &AccKnownMass,
        x0: &[f64],
        theta_hat0: &[f64; N_PARAM],
        theta_box: &[Interval; N_PARAM],
    ) -> Result<f64, BaselineError> {
        let h0 = model.barrier(0, x0, theta_hat0);
        if h0.is_nan() || h0 <= 0.0 {
            return Err(BaselineError::InvalidGain {
                message: format!("h(x0, theta_hat0) = {h0} must be positive"),
            });
        }
        Ok(worst_error_sq(theta_box) / (2.0 * h0))
    }

    /// A controller with Γ = k · bound · I ([`Racbf::gain_bound`] over the model's box, `factor` k ≥ 1; Black
    /// et al.'s implementation uses k = 1.2) and Γ_V = diag(w_i²).
    pub fn with_gain_bound(
        model: AccKnownMass,
        x0: &[f64],
        theta_hat0: [f64; N_PARAM],
        factor: f64,
    ) -> Result<Racbf, BaselineError> {
        if !(factor.is_finite() && factor >= 1.0) {
            return Err(BaselineError::InvalidGain {
                message: format!("gain factor {factor} must be at least 1"),
            });
        }
        let bound = Self::gain_bound(&model, x0, &theta_hat0, &param_box(&model))?;
        let gamma_clf = width_sq_gain(&param_box(&model));
        Racbf::new(model, theta_hat0, [factor * bound; N_PARAM], gamma_clf)
    }

    /// ½ ϑ̃ᵀ Γ⁻¹ ϑ̃, the tightening of the safe set.
    pub fn tightening(&self) -> f64 {
        0.5 * self
            .theta_box
            .iter()
            .zip(&self.gamma_cbf)
            .map(|(b, g)| (b.hi - b.lo) * (b.hi - b.lo) / g)
            .sum::<f64>()
    }

    /// h_r = h(x, θ̂) − ½ ϑ̃ᵀ Γ⁻¹ ϑ̃ at the current estimate.
    pub fn h_r(&self, x: &[f64]) -> f64 {
        self.model.barrier(0, x, &self.theta_cbf) - self.tightening()
    }

    /// The current estimate of the RaCBF.
    pub fn estimate_cbf(&self) -> [f64; N_PARAM] {
        self.theta_cbf
    }

    /// The current estimate of the aCLF.
    pub fn estimate_clf(&self) -> [f64; N_PARAM] {
        self.theta_clf
    }

    /// One sample per call of [`Racbf::control`] since the last reset.
    pub fn history(&self) -> &[EstimateSample] {
        &self.history
    }

    /// Forgets the run: both estimates back to θ̂0, no pending update, empty history.
    pub fn reset(&mut self) {
        self.theta_cbf = self.theta0;
        self.theta_clf = self.theta0;
        self.pending = None;
        self.history.clear();
    }

    /// The projected update laws at x and the current estimates:
    /// (Proj(−Γ Y_h(x)), Proj(Γ_V Y_V(x))).
    pub fn update_law(&self, x: &[f64]) -> ([f64; N_PARAM], [f64; N_PARAM]) {
        let yh = barrier_regressor(&self.model, x);
        let yv = clf_regressor(&self.model, x);
        let mut rh = [0.0; N_PARAM];
        let mut rv = [0.0; N_PARAM];
        for i in 0..N_PARAM {
            rh[i] = -self.gamma_cbf[i] * yh[i];
            rv[i] = self.gamma_clf[i] * yv[i];
        }
        project_rate(&self.theta_cbf, &self.theta_box, &mut rh);
        project_rate(&self.theta_clf, &self.theta_box, &mut rv);
        (rh, rv)
    }

    /// The input at time `t` for the state `x` (see the module documentation for the estimator's timing).
    pub fn control(&mut self, t: f64, x: &[f64], u_out: &mut [f64]) -> Result<(), BaselineError> {
        check_io(x, u_out)?;
        advance(&self.pending, t, &mut self.theta_cbf, &mut self.theta_clf)?;
        clip(&mut self.theta_cbf, &self.theta_box);
        clip(&mut self.theta_clf, &self.theta_box);
        check_finite("theta_hat_cbf", &self.theta_cbf)?;
        check_finite("theta_hat_clf", &self.theta_clf)?;
        let (rate_cbf, rate_clf) = self.update_law(x);
        self.pending = Some(Pending {
            t,
            rate_cbf,
            rate_clf,
        });
        let clf = clf_row(&self.model, x, &self.theta_clf);
        let theta_dot = if self.rate_term {
            rate_cbf
        } else {
            [0.0; N_PARAM]
        };
        let (mut lg, mut dh) = ([0.0], [0.0; N_PARAM]);
        let bp = self
            .model
            .barrier_point(0, x, &self.theta_cbf, &theta_dot, &mut lg, &mut dh);
        let hr = bp.h - self.tightening();
        let cbf = Row {
            g: lg[0],
            rhs: -(bp.lf_h + bp.rate_term + self.model.gamma * hr),
        };
        let answer = self.qp.solve(&self.weights, self.input_box, clf, cbf);
        self.history.push(EstimateSample {
            t,
            theta_cbf: self.theta_cbf,
            theta_clf: self.theta_clf,
            answer: answer.as_ref().ok().copied(),
        });
        u_out[0] = answer?.u;
        Ok(())
    }
}

/// ‖ϑ̃‖² = Σ (θ̄_i − θ̲_i)².
fn worst_error_sq(theta_box: &[Interval; N_PARAM]) -> f64 {
    theta_box
        .iter()
        .map(|b| (b.hi - b.lo) * (b.hi - b.lo))
        .sum()
}

// ---------------------------------------------------------------------------------------------------------
// Non-adaptive references.

/// The CLF-CBF QP at a fixed parameter θ and rate θ̇: CLF row with L_f V(θ), CBF row
/// L_f h(θ) + L_g h u + ∂h/∂θ θ̇ + γ h(x, θ) ≥ 0.
fn point_qp(
    model: &AccKnownMass,
    qp: &mut AccQp,
    weights: &QpWeights,
    input_box: Interval,
    x: &[f64],
    theta: &[f64],
    theta_dot: &[f64],
) -> Result<QpAnswer, BaselineError> {
    let clf = clf_row(model, x, theta);
    let (mut lg, mut dh) = ([0.0], [0.0; N_PARAM]);
    let bp = model.barrier_point(0, x, theta, theta_dot, &mut lg, &mut dh);
    let cbf = Row {
        g: lg[0],
        rhs: -bp.q,
    };
    qp.solve(weights, input_box, clf, cbf)
}

/// The CLF-CBF QP that trusts the nominal parameters ([`NOMINAL_THETA`] by default) and assumes them constant:
/// CBF row L_f h(θ_n) + L_g h u + γ h(x, θ_n) ≥ 0, CLF row with L_f V(θ_n). No adaptation.
#[derive(Debug)]
pub struct NominalCbf {
    /// The model.
    pub model: AccKnownMass,
    /// The QP weights (shared with the other baselines).
    pub weights: QpWeights,
    /// The input box U.
    pub input_box: Interval,
    /// θ_n.
    pub theta: [f64; N_PARAM],
    last: Option<QpAnswer>,
    qp: AccQp,
}

impl NominalCbf {
    /// With θ_n = [`NOMINAL_THETA`].
    pub fn new(model: AccKnownMass) -> NominalCbf {
        NominalCbf {
            weights: QpWeights::for_model(&model),
            input_box: model.default_input_box()[0],
            theta: NOMINAL_THETA,
            last: None,
            qp: AccQp::default(),
            model,
        }
    }

    /// The answer of the last successful call.
    pub fn last(&self) -> Option<QpAnswer> {
        self.last
    }

    /// The input for the state `x` (`t` is unused: the controller is static).
    pub fn control(&mut self, _t: f64, x: &[f64], u_out: &mut [f64]) -> Result<(), BaselineError> {
        check_io(x, u_out)?;
        check_finite("theta", &self.theta)?;
        let a = point_qp(
            &self.model,
            &mut self.qp,
            &self.weights,
            self.input_box,
            x,
            &self.theta,
            &[0.0; N_PARAM],
        )?;
        self.last = Some(a);
        u_out[0] = a.u;
        Ok(())
    }
}

/// The CLF-CBF QP that knows the true θ*(t) and θ̇*(t) (from a [`Scenario`]): CBF row
/// L_f h(θ*) + L_g h u + T_c v̇_l* + γ h(x, θ*) ≥ 0 (the rate term of ḣ included), CLF row with L_f V(θ*).
/// In continuous time it keeps h(x, θ*(t)) ≥ 0 exactly wherever its QP is feasible; in the sampled loop the
/// row holds at the control instants only.
#[derive(Debug)]
pub struct OracleCbf {
    /// The model.
    pub model: AccKnownMass,
    /// The QP weights (shared with the other baselines).
    pub weights: QpWeights,
    /// The input box U.
    pub input_box: Interval,
    /// The true parameter trajectory.
    pub scenario: Scenario,
    last: Option<QpAnswer>,
    qp: AccQp,
}

impl OracleCbf {
    /// An oracle for the true parameters of `scenario`.
    pub fn new(model: AccKnownMass, scenario: Scenario) -> OracleCbf {
        OracleCbf {
            weights: QpWeights::for_model(&model),
            input_box: model.default_input_box()[0],
            scenario,
            last: None,
            qp: AccQp::default(),
            model,
        }
    }

    /// The answer of the last successful call.
    pub fn last(&self) -> Option<QpAnswer> {
        self.last
    }

    /// The input for the state `x` at time `t`, with θ*(t) and θ̇*(t) ([`scenario_rate`]) of the scenario.
    pub fn control(&mut self, t: f64, x: &[f64], u_out: &mut [f64]) -> Result<(), BaselineError> {
        let (mut th, mut thd) = ([0.0; N_PARAM], [0.0; N_PARAM]);
        self.scenario.theta(t, &mut th);
        scenario_rate(&self.scenario, t, &mut thd);
        self.control_with(x, &th, &thd, u_out)
    }

    /// The input for the state `x` with a given θ* and θ̇*.
    pub fn control_with(
        &mut self,
        x: &[f64],
        theta: &[f64],
        theta_dot: &[f64],
        u_out: &mut [f64],
    ) -> Result<(), BaselineError> {
        check_io(x, u_out)?;
        for (what, v) in [("theta", theta), ("theta_dot", theta_dot)] {
            rcbf::DimensionError::check(what, N_PARAM, v.len())?;
            check_finite(what, v)?;
        }
        let a = point_qp(
            &self.model,
            &mut self.qp,
            &self.weights,
            self.input_box,
            x,
            theta,
            theta_dot,
        )?;
        self.last = Some(a);
        u_out[0] = a.u;
        Ok(())
    }
}
