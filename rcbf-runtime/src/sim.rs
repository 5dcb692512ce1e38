//! Closed-loop simulation of a [`Model`] under a sampled-data controller, with CSV export.
//!
//! At the control instants $t_k = k\,T$ ($k = 0, 1, \dots$ while $t_k <$ `duration`, computed as `k * T`
//! without accumulation) the simulator evaluates the true parameter $\theta^*(t_k)$, calls the controller,
//! records the step, then holds $u$ constant and integrates
//! $\dot x = f(x, \theta^*(t)) + g(x, \theta^*(t))\,u$ over $[t_k, t_k + T]$ with `substeps` classic RK4 steps.
//! $\theta^*$ is evaluated at every RK4 stage time ($t$, $t + h/2$, $t + h/2$, $t + h$), so time-varying
//! parameters are followed inside a control period. The minimum of every barrier $h_i(x(t), \theta^*(t))$ is
//! tracked over all integration points (the control instants and the end of every sub-step).
//!
//! # The true parameter is checked against $\Theta$ and $\Theta_d$
//!
//! A robust controller's guarantee covers only $\theta^*(t) \in \Theta$ with $\dot\theta^*(t) \in \Theta_d$, so a
//! simulation with a $\theta^*$ outside them proves nothing. The simulator checks every value it samples (at the
//! control instants and every RK4 stage) against the parameter box, and the rate against the rate box: the
//! model's declared boxes for [`simulate`], the boxes given in [`ParamSets`] for [`simulate_with`] (for a
//! controller whose sets were changed; a polytope is checked through its bounding box, a necessary condition
//! only). A violation stops the run with [`SimError::ParamOutside`] or [`SimError::RateOutside`], naming the
//! parameter, the time, the value and the box.
//!
//! An error rather than a flag on the record, because every value computed after a violation (the states, the
//! barrier values, `min_h`) is outside what the controller promises: a flag would leave a trajectory that
//! looks like evidence and is none unless every caller remembers to read it. A trajectory that leaves the boxes
//! on purpose (to show what happens outside them) is simulated with [`simulate_with`] and wider [`ParamSets`].
//!
//! - **Values** are compared exactly: `lo <= θ_i <= hi`, no tolerance.
//! - **Rates reported by the trajectory** ([`ParamTrajectory::rate`], which [`crate::scenario::Scenario`]
//!   implements) are compared exactly at every sampled time.
//! - **Difference quotients** check the rate of any trajectory, closures included: between consecutive
//!   sampled times $t_0 < t_1$ at least a quarter of a sub-step apart (the stage times $t$, $t + h/2$, $t + h$;
//!   the end of a period and the next control instant are the same instant up to the rounding of the time, and
//!   are not compared), the quotient $(\theta_i(t_1) - \theta_i(t_0))/(t_1 - t_0)$ is enclosed in outward-rounded
//!   arithmetic with each of the two values widened by $e_i = 2^{-40}\,\max(|\underline\theta_i|,
//!   |\overline\theta_i|)$, the rounding error a value computed in floating point may carry (about 4000 ulps of
//!   the box's magnitude), and a violation is reported when that enclosure misses $\Theta_{d,i}$. For an absolutely
//!   continuous $\theta_i$ with $\dot\theta_i \in \Theta_{d,i}$ almost everywhere,
//!   $\theta_i(t_1) - \theta_i(t_0) = \int_{t_0}^{t_1} \dot\theta_i \in (t_1 - t_0)\,\Theta_{d,i}$, so a reported
//!   quotient proves that the trajectory the values come from (up to $e_i$) leaves $\Theta_d$ between $t_0$ and
//!   $t_1$, or jumps. The converse is weaker: a rate that leaves $\Theta_d$ and comes back between two samples, or
//!   exceeds it by less than $2e_i/(t_1 - t_0)$, is not seen. What the simulation computes depends on $\theta^*$
//!   only through the sampled values, and when every quotient is inside $\Theta_d$ the linear interpolant of the
//!   samples is a trajectory inside $\Theta$ (a box is convex) with its rate inside $\Theta_d$ that produces the
//!   same run.

use std::fmt;
use std::io::{self, Write};
use std::path::Path;

use rcbf_interval::Interval;

use crate::dimension::DimensionError;
use crate::model::Model;

/// A true-parameter trajectory $\theta^*(t)$ for [`simulate_with`]: its values and, when it knows them, its
/// rates. Every closure `FnMut(f64, &mut [f64])` is one (without rates); [`crate::scenario::Scenario`]
/// implements it with its exact rates.
pub trait ParamTrajectory {
    /// Writes $\theta^*(t)$ into `out` (length `n_param`).
    fn theta(&mut self, t: f64, out: &mut [f64]);
    /// Writes $\dot\theta^*(t)$ into `out` and returns `true`, or returns `false` when the trajectory does not
    /// know its rate (the default; the simulator then checks difference quotients only).
    fn rate(&mut self, t: f64, out: &mut [f64]) -> bool {
        let _ = (t, out);
        false
    }
}

/// A closure `theta_star(t, out)` is a trajectory without rates (write its argument types,
/// `|t: f64, out: &mut [f64]|`, where the compiler cannot infer them).
impl<T: FnMut(f64, &mut [f64])> ParamTrajectory for T {
    fn theta(&mut self, t: f64, out: &mut [f64]) {
        self(t, out);
    }
}

/// The boxes $\Theta$ and $\Theta_d$ that the simulated $\theta^*(t)$ must stay in (module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamSets<'a> {
    /// $\Theta$, one interval per parameter (an infinite end checks nothing on that side).
    pub theta: &'a [Interval],
    /// $\Theta_d$, one interval per parameter.
    pub rate: &'a [Interval],
}

impl<'a> ParamSets<'a> {
    /// The model's declared boxes, what [`simulate`] checks.
    pub fn declared<M: Model + ?Sized>(model: &'a M) -> ParamSets<'a> {
        ParamSets {
            theta: model.default_param_box(),
            rate: model.default_rate_box(),
        }
    }
}

/// How a rate violation was found ([`SimError::RateOutside`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RateEvidence {
    /// The trajectory's own rate ([`ParamTrajectory::rate`]) at the time of the error.
    Reported,
    /// The difference quotient between the sample at `since` and the one at the time of the error.
    Quotient {
        /// The earlier sample's time.
        since: f64,
    },
}

impl fmt::Display for RateEvidence {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RateEvidence::Reported => write!(f, "its reported rate"),
            RateEvidence::Quotient { since } => {
                write!(f, "the difference quotient since t = {since}")
            }
        }
    }
}

/// Timing of a closed-loop simulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimConfig {
    /// Control period $T$ (s): the input is held constant over $[kT, (k+1)T)$. Finite and $> 0$.
    pub control_period: f64,
    /// Number of equal RK4 steps per control period (at least 1).
    pub substeps: usize,
    /// The simulation has a control instant at every $kT <$ `duration`. Finite and $> 0$.
    pub duration: f64,
}

/// Outcome of the controller at one control instant.
#[derive(Debug, Clone, PartialEq)]
pub enum StepStatus {
    /// The controller returned an input.
    Ok,
    /// The controller found no input satisfying its robust rows and applied its own fallback input
    /// ([`crate::control::ControlStatus::Fallback`]); the smallest normalised barrier margin it achieved.
    Fallback(f64),
    /// The controller failed (message of its error); the simulator's fallback input was applied.
    Failed(String),
}

impl From<()> for StepStatus {
    fn from(_: ()) -> Self {
        StepStatus::Ok
    }
}

impl From<crate::control::ControlStatus> for StepStatus {
    fn from(s: crate::control::ControlStatus) -> Self {
        match s {
            crate::control::ControlStatus::Solved => StepStatus::Ok,
            crate::control::ControlStatus::Fallback { worst_margin } => {
                StepStatus::Fallback(worst_margin)
            }
        }
    }
}

/// One control instant of a trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Time $t_k$.
    pub t: f64,
    /// State $x(t_k)$.
    pub x: Vec<f64>,
    /// Input applied on $[t_k, t_k + T)$ (the fallback if the controller failed).
    pub u: Vec<f64>,
    /// True parameter $\theta^*(t_k)$.
    pub theta: Vec<f64>,
    /// $h_i(x(t_k), \theta^*(t_k))$ for every barrier.
    pub h: Vec<f64>,
    /// Whether the controller succeeded.
    pub status: StepStatus,
}

/// The result of [`simulate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Names of the states.
    pub state_names: Vec<String>,
    /// Names of the inputs.
    pub input_names: Vec<String>,
    /// Names of the parameters.
    pub param_names: Vec<String>,
    /// Names of the barriers.
    pub barrier_names: Vec<String>,
    /// One record per control instant.
    pub records: Vec<Record>,
    /// Per barrier, the minimum of $h_i(x(t), \theta^*(t))$ over every integration point.
    pub min_h: Vec<f64>,
}

impl Trajectory {
    /// Number of records whose status is [`StepStatus::Failed`].
    pub fn failures(&self) -> usize {
        self.records
            .iter()
            .filter(|r| matches!(r.status, StepStatus::Failed(_)))
            .count()
    }

    /// Number of records whose status is [`StepStatus::Fallback`].
    pub fn fallbacks(&self) -> usize {
        self.records
            .iter()
            .filter(|r| matches!(r.status, StepStatus::Fallback(_)))
            .count()
    }

    /// Minimum of $h_{\text{barrier}}(x(t), \theta^*(t))$ over every integration point (control instants and
    /// the end of every RK4 sub-step), not only the records. Panics if `barrier` is out of range.
    pub fn min_h(&self, barrier: usize) -> f64 {
        self.min_h[barrier]
    }

    /// Writes the records as CSV: header `t`, state names, input names, parameter names, `h_<barrier>` names,
    /// `status`; one row per record. Numbers are written so that they parse back to the same `f64`; the status
    /// is always quoted (`"ok"` or `"failed: <message>"`), and a header field is quoted when it needs to be.
    pub fn write_csv<W: Write>(&self, mut w: W) -> io::Result<()> {
        let mut header: Vec<String> = vec!["t".to_string()];
        header.extend(self.state_names.iter().cloned());
        header.extend(self.input_names.iter().cloned());
        header.extend(self.param_names.iter().cloned());
        header.extend(self.barrier_names.iter().map(|b| format!("h_{b}")));
        header.push("status".to_string());
        let header: Vec<String> = header.iter().map(|f| csv_field(f)).collect();
        writeln!(w, "{}", header.join(","))?;
        let mut line = String::new();
        for r in &self.records {
            line.clear();
            push_num(&mut line, r.t);
            for &v in r.x.iter().chain(&r.u).chain(&r.theta).chain(&r.h) {
                line.push(',');
                push_num(&mut line, v);
            }
            line.push(',');
            let status = match &r.status {
                StepStatus::Ok => "ok".to_string(),
                StepStatus::Fallback(t) => format!("fallback: worst margin {t:e}"),
                StepStatus::Failed(msg) => format!("failed: {msg}"),
            };
            line.push_str(&quote(&status));
            writeln!(w, "{line}")?;
        }
        w.flush()
    }

    /// Writes the CSV of [`Trajectory::write_csv`] to the file `path` (created or truncated).
    pub fn save_csv(&self, path: impl AsRef<Path>) -> io::Result<()> {
        let file = std::fs::File::create(path)?;
        self.write_csv(io::BufWriter::new(file))
    }
}

fn quote(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        quote(s)
    } else {
        s.to_string()
    }
}

/// Shortest round-trip representation; exponent form for very small or large magnitudes.
fn push_num(out: &mut String, v: f64) {
    use std::fmt::Write as _;
    let a = v.abs();
    if v != 0.0 && v.is_finite() && !(1e-5..1e16).contains(&a) {
        let _ = write!(out, "{v:e}");
    } else {
        let _ = write!(out, "{v}");
    }
}

/// Errors of [`simulate`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A slice has the wrong length for the model.
    #[error("{0}")]
    Dimension(#[from] DimensionError),
    /// A value became (or was given as) NaN or infinite.
    #[error("non-finite {what} at t = {t}")]
    NonFinite {
        /// Which value, e.g. `x[1]`, `theta[0]`, `h_dist`.
        what: String,
        /// Simulation time at which it was detected.
        t: f64,
    },
    /// The configuration is invalid.
    #[error("invalid simulation config: {message}")]
    InvalidConfig {
        /// What is wrong.
        message: String,
    },
    /// $\theta^*(t)$ left the parameter box $\Theta$ (module documentation).
    #[error("theta* leaves the parameter box at t = {t}: {param} = {value:e} is not in {bound}")]
    ParamOutside {
        /// The parameter, by name.
        param: String,
        /// The sampled time.
        t: f64,
        /// Its value.
        value: f64,
        /// Its interval of $\Theta$.
        bound: Interval,
    },
    /// The rate of $\theta^*(t)$ left the rate box $\Theta_d$ (module documentation).
    #[error("the rate of theta* leaves the rate box at t = {t}: {param} changes at {rate} by {evidence}, not in {bound}")]
    RateOutside {
        /// The parameter, by name.
        param: String,
        /// The sampled time.
        t: f64,
        /// The rate: a point for a reported rate, the widened enclosure of a difference quotient.
        rate: Interval,
        /// Its interval of $\Theta_d$.
        bound: Interval,
        /// How it was found.
        evidence: RateEvidence,
    },
}

fn validate_config(cfg: &SimConfig) -> Result<(), SimError> {
    let bad = |message: String| Err(SimError::InvalidConfig { message });
    if !(cfg.control_period.is_finite() && cfg.control_period > 0.0) {
        return bad(format!(
            "control_period must be finite and > 0, got {}",
            cfg.control_period
        ));
    }
    if !(cfg.duration.is_finite() && cfg.duration > 0.0) {
        return bad(format!(
            "duration must be finite and > 0, got {}",
            cfg.duration
        ));
    }
    if cfg.substeps == 0 {
        return bad("substeps must be at least 1, got 0".to_string());
    }
    Ok(())
}

fn first_non_finite(v: &[f64]) -> Option<usize> {
    v.iter().position(|x| !x.is_finite())
}

/// Samples θ*(t) and checks it against the boxes (module documentation).
struct ThetaCheck<'a, P: ?Sized> {
    source: &'a mut P,
    sets: ParamSets<'a>,
    names: &'a [&'static str],
    /// The last sample that a quotient starts from.
    prev: Option<f64>,
    prev_theta: Vec<f64>,
    rate: Vec<f64>,
    /// Samples closer than this are the same instant up to the rounding of the time.
    min_gap: f64,
}

impl<P: ParamTrajectory + ?Sized> ThetaCheck<'_, P> {
    fn name(&self, i: usize) -> String {
        match self.names.get(i) {
            Some(n) => format!("{n} (theta[{i}])"),
            None => format!("theta[{i}]"),
        }
    }

    fn sample(&mut self, t: f64, theta: &mut [f64]) -> Result<(), SimError> {
        self.source.theta(t, theta);
        if let Some(i) = first_non_finite(theta) {
            return Err(SimError::NonFinite {
                what: format!("theta[{i}]"),
                t,
            });
        }
        for (i, (&v, &b)) in theta.iter().zip(self.sets.theta).enumerate() {
            if !b.contains(v) {
                return Err(SimError::ParamOutside {
                    param: self.name(i),
                    t,
                    value: v,
                    bound: b,
                });
            }
        }
        if self.source.rate(t, &mut self.rate) {
            for (i, (&r, &b)) in self.rate.iter().zip(self.sets.rate).enumerate() {
                if !b.contains(r) {
                    return Err(SimError::RateOutside {
                        param: self.name(i),
                        t,
                        rate: Interval::point(r),
                        bound: b,
                        evidence: RateEvidence::Reported,
                    });
                }
            }
        }
        match self.prev {
            Some(t0) if t - t0 < self.min_gap => return Ok(()),
            Some(t0) => {
                let p = Interval::point;
                let dt = p(t) - p(t0);
                for (i, &v) in theta.iter().enumerate() {
                    let b = self.sets.theta[i];
                    let e = ROUNDING_ALLOWANCE * b.lo.abs().max(b.hi.abs());
                    let e = if e.is_finite() { e } else { 0.0 };
                    // Each value may be off by e: the difference by 2e (added in outward-rounded arithmetic).
                    let widened = p(v) - p(self.prev_theta[i]) + Interval::new(-2.0 * e, 2.0 * e);
                    let q = widened / dt;
                    let r = self.sets.rate[i];
                    if q.lo > r.hi || q.hi < r.lo {
                        return Err(SimError::RateOutside {
                            param: self.name(i),
                            t,
                            rate: q,
                            bound: r,
                            evidence: RateEvidence::Quotient { since: t0 },
                        });
                    }
                }
            }
            None => {}
        }
        self.prev = Some(t);
        self.prev_theta.copy_from_slice(theta);
        Ok(())
    }
}

/// The absolute error allowed each sampled value in a difference quotient, relative to its box's magnitude.
const ROUNDING_ALLOWANCE: f64 = 1.0 / (1u64 << 40) as f64;

fn validate_sets(sets: &ParamSets<'_>, p: usize) -> Result<(), SimError> {
    DimensionError::check("parameter box", p, sets.theta.len())?;
    DimensionError::check("rate box", p, sets.rate.len())?;
    for (which, b) in sets
        .theta
        .iter()
        .map(|b| ("parameter", b))
        .chain(sets.rate.iter().map(|b| ("rate", b)))
    {
        if b.is_nan() || b.lo > b.hi {
            return Err(SimError::InvalidConfig {
                message: format!("the {which} box has the interval {b}, which is empty"),
            });
        }
    }
    Ok(())
}

/// Per-run work buffers of the integrator.
struct Work {
    n: usize,
    m: usize,
    f: Vec<f64>,
    g: Vec<f64>,
    theta: Vec<f64>,
    xs: Vec<f64>,
    k: [Vec<f64>; 4],
}

impl Work {
    /// $\dot x$ at `(x, theta)` with input `u`, written to `self.k[stage]`.
    // Index loops over several parallel slices read more clearly than zipped iterators here.
    #[allow(clippy::needless_range_loop)]
    fn rhs<M: Model + ?Sized>(&mut self, model: &M, stage: usize, x: &[f64], u: &[f64]) {
        model.f(x, &self.theta, &mut self.f);
        model.g(x, &self.theta, &mut self.g);
        let out = &mut self.k[stage];
        for i in 0..self.n {
            let gi = &self.g[i * self.m..(i + 1) * self.m];
            out[i] = self.f[i] + gi.iter().zip(u).map(|(a, b)| a * b).sum::<f64>();
        }
    }
}

/// Simulates the closed loop of `model` from `x0` (see the module documentation).
///
/// * `theta_star(t, theta)` writes the true parameter at time `t` (length `n_param`); it must stay in the
///   model's declared parameter box with its rate in the declared rate box (checked at every sample, module
///   documentation; [`simulate_with`] takes other boxes and trajectories that know their rates);
/// * `controller(t, x, u)` writes the input at the control instant `t` for the state `x` (length `n_input`;
///   `u` is pre-filled with `fallback`) and returns `Ok(status)` with `()` or a
///   [`crate::control::ControlStatus`] (recorded as [`StepStatus::Ok`] or [`StepStatus::Fallback`]). On
///   `Err(e)`, or if it writes a non-finite input, the step's status is [`StepStatus::Failed`] with the message
///   and `fallback` is applied;
/// * `fallback` is the input applied when the controller fails (length `n_input`, finite).
///
/// Errors: [`SimError::InvalidConfig`] for a bad `cfg`, [`SimError::Dimension`] for wrong lengths of `x0` or
/// `fallback`, [`SimError::NonFinite`] for a non-finite `x0` or `fallback`, or when the state, $\theta^*$ or a
/// barrier value becomes non-finite (the error names the value and the time; the run stops there), and
/// [`SimError::ParamOutside`] or [`SimError::RateOutside`] when $\theta^*$ leaves the declared boxes.
pub fn simulate<M, T, C, S, E>(
    model: &M,
    x0: &[f64],
    mut theta_star: T,
    controller: C,
    fallback: &[f64],
    cfg: &SimConfig,
) -> Result<Trajectory, SimError>
where
    M: Model + ?Sized,
    T: FnMut(f64, &mut [f64]),
    C: FnMut(f64, &[f64], &mut [f64]) -> Result<S, E>,
    S: Into<StepStatus>,
    E: fmt::Display,
{
    simulate_with(
        model,
        x0,
        &mut theta_star,
        ParamSets::declared(model),
        controller,
        fallback,
        cfg,
    )
}

/// [`simulate`] with a [`ParamTrajectory`] (such as a [`crate::scenario::Scenario`], whose rates are then
/// checked exactly as well) and the boxes `sets` it must stay in ([`ParamSets::declared`] for the model's own).
///
/// Errors: those of [`simulate`], [`SimError::Dimension`] for boxes of the wrong length and
/// [`SimError::InvalidConfig`] for an empty interval in them.
// Index loops over several parallel slices (x, stages) read more clearly than zipped iterators here.
#[allow(clippy::needless_range_loop)]
pub fn simulate_with<M, P, C, S, E>(
    model: &M,
    x0: &[f64],
    theta_star: &mut P,
    sets: ParamSets<'_>,
    mut controller: C,
    fallback: &[f64],
    cfg: &SimConfig,
) -> Result<Trajectory, SimError>
where
    M: Model + ?Sized,
    P: ParamTrajectory + ?Sized,
    C: FnMut(f64, &[f64], &mut [f64]) -> Result<S, E>,
    S: Into<StepStatus>,
    E: fmt::Display,
{
    validate_config(cfg)?;
    let (n, m, p, nb) = (
        model.n_state(),
        model.n_input(),
        model.n_param(),
        model.n_barrier(),
    );
    DimensionError::check("x0", n, x0.len())?;
    DimensionError::check("fallback", m, fallback.len())?;
    validate_sets(&sets, p)?;
    if let Some(i) = first_non_finite(x0) {
        return Err(SimError::NonFinite {
            what: format!("x0[{i}]"),
            t: 0.0,
        });
    }
    if let Some(i) = first_non_finite(fallback) {
        return Err(SimError::NonFinite {
            what: format!("fallback[{i}]"),
            t: 0.0,
        });
    }

    let barrier_names: Vec<String> = model
        .barrier_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let period = cfg.control_period;
    let h_step = period / cfg.substeps as f64;
    // Reserve for up to 65 536 records (a few MB); longer runs grow the vector as they go, rather than
    // reserving gigabytes up front for a long duration that may end early with an error.
    let n_steps_hint = (cfg.duration / period).ceil().min(65_536.0) as usize + 1;

    let mut w = Work {
        n,
        m,
        f: vec![0.0; n],
        g: vec![0.0; n * m],
        theta: vec![0.0; p],
        xs: vec![0.0; n],
        k: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
    };
    let mut x = x0.to_vec();
    let mut u = vec![0.0; m];
    let mut min_h = vec![f64::INFINITY; nb];
    let mut records = Vec::with_capacity(n_steps_hint);

    // Samples θ*(t) into w.theta, checking it against the boxes.
    let mut check = ThetaCheck {
        source: theta_star,
        sets,
        names: model.param_names(),
        prev: None,
        prev_theta: vec![0.0; p],
        rate: vec![0.0; p],
        min_gap: 0.25 * h_step,
    };
    let mut eval_theta = |t: f64, theta: &mut [f64]| check.sample(t, theta);
    let barrier = |i: usize, x: &[f64], theta: &[f64], t: f64| -> Result<f64, SimError> {
        let h = model.barrier(i, x, theta);
        if h.is_finite() {
            Ok(h)
        } else {
            Err(SimError::NonFinite {
                what: format!("h_{}", barrier_names[i]),
                t,
            })
        }
    };

    let mut k: usize = 0;
    loop {
        // k * period, not an accumulated sum.
        let t_k = k as f64 * period;
        if t_k >= cfg.duration {
            break;
        }
        k += 1;
        eval_theta(t_k, &mut w.theta)?;
        u.copy_from_slice(fallback);
        let status = match controller(t_k, &x, &mut u) {
            Ok(st) => match first_non_finite(&u) {
                None => st.into(),
                Some(j) => {
                    let msg = format!("controller returned a non-finite input u[{j}] = {}", u[j]);
                    u.copy_from_slice(fallback);
                    StepStatus::Failed(msg)
                }
            },
            Err(e) => {
                u.copy_from_slice(fallback);
                StepStatus::Failed(e.to_string())
            }
        };
        let mut h = Vec::with_capacity(nb);
        for (i, mh) in min_h.iter_mut().enumerate() {
            let v = barrier(i, &x, &w.theta, t_k)?;
            *mh = mh.min(v);
            h.push(v);
        }
        records.push(Record {
            t: t_k,
            x: x.clone(),
            u: u.clone(),
            theta: w.theta.clone(),
            h,
            status,
        });

        for j in 0..cfg.substeps {
            let t = t_k + j as f64 * h_step;
            let t_end = if j + 1 == cfg.substeps {
                t_k + period
            } else {
                t_k + (j + 1) as f64 * h_step
            };
            let hs = t_end - t;
            let t_mid = t + 0.5 * hs;
            // Stage 1.
            eval_theta(t, &mut w.theta)?;
            w.rhs(model, 0, &x, &u);
            // Stage 2.
            eval_theta(t_mid, &mut w.theta)?;
            for i in 0..n {
                w.xs[i] = x[i] + 0.5 * hs * w.k[0][i];
            }
            let xs = std::mem::take(&mut w.xs);
            w.rhs(model, 1, &xs, &u);
            // Stage 3 (same time as stage 2: θ* is unchanged).
            let mut xs = xs;
            for i in 0..n {
                xs[i] = x[i] + 0.5 * hs * w.k[1][i];
            }
            w.rhs(model, 2, &xs, &u);
            // Stage 4.
            eval_theta(t_end, &mut w.theta)?;
            for i in 0..n {
                xs[i] = x[i] + hs * w.k[2][i];
            }
            w.rhs(model, 3, &xs, &u);
            w.xs = xs;
            for i in 0..n {
                x[i] += hs / 6.0 * (w.k[0][i] + 2.0 * w.k[1][i] + 2.0 * w.k[2][i] + w.k[3][i]);
            }
            if let Some(i) = first_non_finite(&x) {
                return Err(SimError::NonFinite {
                    what: format!("x[{i}]"),
                    t: t_end,
                });
            }
            // w.theta holds θ*(t_end) from stage 4.
            for (i, mh) in min_h.iter_mut().enumerate() {
                *mh = mh.min(barrier(i, &x, &w.theta, t_end)?);
            }
        }
    }

    Ok(Trajectory {
        state_names: model.state_names().iter().map(|s| s.to_string()).collect(),
        input_names: model.input_names().iter().map(|s| s.to_string()).collect(),
        param_names: model.param_names().iter().map(|s| s.to_string()).collect(),
        barrier_names,
        records,
        min_h,
    })
}
