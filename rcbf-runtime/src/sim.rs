//! Closed-loop simulation of a [`Model`] under a sampled-data controller, with CSV export.
//!
//! At the control instants $t_k = k\,T$ ($k = 0, 1, \dots$ while $t_k <$ `duration`, computed as `k * T`
//! without accumulation) the simulator evaluates the true parameter $\theta^*(t_k)$, calls the controller,
//! records the step, then holds $u$ constant and integrates
//! $\dot x = f(x, \theta^*(t)) + g(x, \theta^*(t))\,u$ over $[t_k, t_k + T]$ with `substeps` classic RK4 steps.
//! $\theta^*$ is evaluated at every RK4 stage time ($t$, $t + h/2$, $t + h/2$, $t + h$), so time-varying
//! parameters are followed inside a control period. The minimum of every barrier $h_i(x(t), \theta^*(t))$ is
//! tracked over all integration points (the control instants and the end of every sub-step).

use std::fmt;
use std::io::{self, Write};
use std::path::Path;

use crate::dimension::DimensionError;
use crate::model::Model;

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
/// * `theta_star(t, theta)` writes the true parameter at time `t` (length `n_param`);
/// * `controller(t, x, u)` writes the input at the control instant `t` for the state `x` (length `n_input`;
///   `u` is pre-filled with `fallback`) and returns `Ok(status)` with `()` or a
///   [`crate::control::ControlStatus`] (recorded as [`StepStatus::Ok`] or [`StepStatus::Fallback`]). On
///   `Err(e)`, or if it writes a non-finite input, the step's status is [`StepStatus::Failed`] with the message
///   and `fallback` is applied;
/// * `fallback` is the input applied when the controller fails (length `n_input`, finite).
///
/// Errors: [`SimError::InvalidConfig`] for a bad `cfg`, [`SimError::Dimension`] for wrong lengths of `x0` or
/// `fallback`, [`SimError::NonFinite`] for a non-finite `x0` or `fallback`, or when the state, $\theta^*$ or a
/// barrier value becomes non-finite (the error names the value and the time; the run stops there).
// Index loops over several parallel slices (x, stages) read more clearly than zipped iterators here.
#[allow(clippy::needless_range_loop)]
pub fn simulate<M, T, C, S, E>(
    model: &M,
    x0: &[f64],
    mut theta_star: T,
    mut controller: C,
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
    validate_config(cfg)?;
    let (n, m, p, nb) = (
        model.n_state(),
        model.n_input(),
        model.n_param(),
        model.n_barrier(),
    );
    DimensionError::check("x0", n, x0.len())?;
    DimensionError::check("fallback", m, fallback.len())?;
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

    // Evaluates θ*(t) into w.theta, checking it.
    let mut eval_theta = |t: f64, theta: &mut [f64]| -> Result<(), SimError> {
        theta_star(t, theta);
        match first_non_finite(theta) {
            Some(i) => Err(SimError::NonFinite {
                what: format!("theta[{i}]"),
                t,
            }),
            None => Ok(()),
        }
    };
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
