//! The robust safety filter: the QP (10) of the paper with one rCBF-MM row (5) per barrier.
//!
//! At a measured state $x$, each barrier's row is
//! $$\underline{L_g h}\,u^+ - \overline{L_g h}\,u^- \ge -\underline{(L_f h + \alpha(h))} - \underline{\tfrac{\partial h}{\partial\theta}\dot\theta},$$
//! where the bars are the generated enclosures over $\Theta \times \Theta_d$. This is (5) with the natural
//! inclusion as decomposition function, with two corrections to the paper (algorithms.md §4.6): the rate term is
//! bounded by the interval dot product (the paper's $\Delta$ is not a lower bound when $p > 1$), and $\alpha$ is
//! bounded over the enclosure of $h$ rather than composed with a lower bound of $h$ (so it need not be
//! monotone). Any input with $\min_{G \in [\underline{L_g h}, \overline{L_g h}]} G u \ge$ right-hand side
//! satisfies $\dot h + \alpha(h) \ge 0$ for every $\theta \in \Theta$, $\dot\theta \in \Theta_d$.

use crate::model::{Bounding, Model};
use crate::qp::{FilterQp, MmRow, QpError};
use rcbf_interval::Interval;
use std::fmt;

/// Why the filter returned no input.
#[derive(Clone, Debug, PartialEq)]
pub enum FilterError {
    /// A slice had the wrong length.
    Dimension {
        /// Which argument.
        what: &'static str,
        /// The length the model needs.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A state, a nominal input or a box bound was NaN or infinite.
    NonFinite {
        /// What it was.
        what: String,
    },
    /// A box was inverted, NaN, or (for the input) unbounded.
    InvalidBox {
        /// Which box and entry.
        what: String,
    },
    /// An enclosure was unbounded or undefined (NaN), e.g. a division by an interval containing zero.
    UnboundedEnclosure {
        /// The barrier.
        barrier: &'static str,
        /// The quantity (`L_g h`, `L_f h + alpha(h)`, `dh/dtheta * rate`).
        quantity: String,
    },
    /// The QP failed: infeasible, or the solver did not report `Solved`.
    Qp(QpError),
}

impl fmt::Display for FilterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FilterError::Dimension {
                what,
                expected,
                found,
            } => write!(f, "`{what}` has length {found}, expected {expected}"),
            FilterError::NonFinite { what } => write!(f, "{what} is not finite"),
            FilterError::InvalidBox { what } => write!(f, "invalid box: {what}"),
            FilterError::UnboundedEnclosure { barrier, quantity } => write!(
                f,
                "the enclosure of {quantity} for barrier `{barrier}` over the parameter box is unbounded or undefined"
            ),
            FilterError::Qp(e) => write!(f, "safety-filter QP failed: {e}"),
        }
    }
}

impl std::error::Error for FilterError {}

impl From<QpError> for FilterError {
    fn from(e: QpError) -> Self {
        FilterError::Qp(e)
    }
}

fn check_box(b: &[Interval], what: &str, n: usize, need_finite: bool) -> Result<(), FilterError> {
    if b.len() != n {
        return Err(FilterError::InvalidBox {
            what: format!("{what} has {} entries, expected {n}", b.len()),
        });
    }
    for (i, iv) in b.iter().enumerate() {
        if iv.lo.is_nan() || iv.hi.is_nan() || iv.lo > iv.hi {
            return Err(FilterError::InvalidBox {
                what: format!("{what}[{i}] = [{}, {}]", iv.lo, iv.hi),
            });
        }
        if need_finite && !(iv.lo.is_finite() && iv.hi.is_finite()) {
            return Err(FilterError::InvalidBox {
                what: format!("{what}[{i}] = [{}, {}] must be finite", iv.lo, iv.hi),
            });
        }
    }
    Ok(())
}

/// One robust row as assembled at the last call, for inspection.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobustRow {
    /// Lower bounds of $L_g h$ (length $m$).
    pub g_lo: Vec<f64>,
    /// Upper bounds of $L_g h$.
    pub g_hi: Vec<f64>,
    /// Right-hand side: $-\underline{(L_f h + \alpha(h))} - \underline{\partial h/\partial\theta\,\dot\theta}$.
    pub rhs: f64,
}

/// A robust safety filter for a model: (10) with rCBF-MM rows.
pub struct SafetyFilter<M: Model> {
    model: M,
    theta_box: Vec<Interval>,
    rate_box: Vec<Interval>,
    input_box: Vec<Interval>,
    qp: FilterQp,
    bounding: Vec<Bounding>,
    lg: Vec<Interval>,
    rows: Vec<RobustRow>,
}

impl<M: Model> SafetyFilter<M> {
    /// A filter with the model's declared boxes. The input box must be finite.
    pub fn new(model: M) -> Result<Self, FilterError> {
        let (m, p, nb) = (model.n_input(), model.n_param(), model.n_barrier());
        let input_box = model.default_input_box().to_vec();
        check_box(&input_box, "input box", m, true)?;
        let theta_box = model.default_param_box().to_vec();
        let rate_box = model.default_rate_box().to_vec();
        check_box(&theta_box, "parameter box", p, true)?;
        check_box(&rate_box, "rate box", p, true)?;
        let qp = FilterQp::new(m, nb, &input_box)?;
        let bounding = (0..nb).map(|i| model.barrier_bounding(i)).collect();
        Ok(SafetyFilter {
            bounding,
            model,
            theta_box,
            rate_box,
            input_box,
            qp,
            lg: vec![Interval::ZERO; m],
            rows: vec![
                RobustRow {
                    g_lo: vec![0.0; m],
                    g_hi: vec![0.0; m],
                    rhs: 0.0
                };
                nb
            ],
        })
    }

    /// Replace the parameter box $\Theta$.
    pub fn set_param_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        check_box(b, "parameter box", self.model.n_param(), true)?;
        self.theta_box.copy_from_slice(b);
        Ok(())
    }

    /// Replace the rate box $\Theta_d$.
    pub fn set_rate_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        check_box(b, "rate box", self.model.n_param(), true)?;
        self.rate_box.copy_from_slice(b);
        Ok(())
    }

    /// Replace the input box $\mathcal U$.
    pub fn set_input_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        check_box(b, "input box", self.model.n_input(), true)?;
        self.qp.set_input_box(b)?;
        self.input_box.copy_from_slice(b);
        Ok(())
    }

    /// How barrier `i`'s row is bounded (the declared `bound = ...` and `rate = ...` by default).
    pub fn bounding(&self, i: usize) -> Bounding {
        self.bounding[i]
    }

    /// Change how barrier `i`'s row is bounded.
    pub fn set_bounding(&mut self, i: usize, b: Bounding) {
        self.bounding[i] = b;
    }

    /// The model (its constants can be changed through [`SafetyFilter::model_mut`]).
    pub fn model(&self) -> &M {
        &self.model
    }

    /// Mutable access to the model's constants.
    pub fn model_mut(&mut self) -> &mut M {
        &mut self.model
    }

    /// The parameter box in use.
    pub fn param_box(&self) -> &[Interval] {
        &self.theta_box
    }

    /// The rate box in use.
    pub fn rate_box(&self) -> &[Interval] {
        &self.rate_box
    }

    /// The input box in use.
    pub fn input_box(&self) -> &[Interval] {
        &self.input_box
    }

    /// Assemble the robust rows at state `x` (also done by [`SafetyFilter::filter`]).
    pub fn assemble(&mut self, x: &[f64]) -> Result<&[RobustRow], FilterError> {
        let n = self.model.n_state();
        if x.len() != n {
            return Err(FilterError::Dimension {
                what: "x",
                expected: n,
                found: x.len(),
            });
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(FilterError::NonFinite {
                what: format!("state `{}` = {}", self.model.state_names()[i], x[i]),
            });
        }
        for (i, row) in self.rows.iter_mut().enumerate() {
            let q = self.model.barrier_row(
                i,
                x,
                &self.theta_box,
                &self.rate_box,
                self.bounding[i],
                &mut self.lg,
            );
            let name = self.model.barrier_names()[i];
            for (k, g) in self.lg.iter().enumerate() {
                if !g.lo.is_finite() || !g.hi.is_finite() {
                    return Err(FilterError::UnboundedEnclosure {
                        barrier: name,
                        quantity: format!("L_g h[{}]", self.model.input_names()[k]),
                    });
                }
                row.g_lo[k] = g.lo;
                row.g_hi[k] = g.hi;
            }
            // `f64::max`-style masking must not hide an undefined bound: check NaN and infinity explicitly.
            if q.lo.is_nan() || !q.lo.is_finite() {
                return Err(FilterError::UnboundedEnclosure {
                    barrier: name,
                    quantity: "L_f h + alpha(h) + dh/dtheta * rate".into(),
                });
            }
            // The row asks L_g h·u ≥ −q.lo, with q.lo a rigorous lower bound of
            // L_f h + α(h) + ∂h/∂θ·θ̇ over Θ × Θ_d.
            let low = q.lo;
            row.rhs = -low;
        }
        Ok(&self.rows)
    }

    /// The filtered input: the input closest to `u_nominal` (in the Euclidean norm) that satisfies every robust
    /// row and the input box. Anything but a solved QP is an error.
    pub fn filter(
        &mut self,
        x: &[f64],
        u_nominal: &[f64],
        u_out: &mut [f64],
    ) -> Result<(), FilterError> {
        let m = self.model.n_input();
        for (what, len) in [("u_nominal", u_nominal.len()), ("u_out", u_out.len())] {
            if len != m {
                return Err(FilterError::Dimension {
                    what,
                    expected: m,
                    found: len,
                });
            }
        }
        if let Some(k) = u_nominal.iter().position(|v| !v.is_finite()) {
            return Err(FilterError::NonFinite {
                what: format!(
                    "nominal input `{}` = {}",
                    self.model.input_names()[k],
                    u_nominal[k]
                ),
            });
        }
        self.assemble(x)?;
        let rows: Vec<MmRow<'_>> = self
            .rows
            .iter()
            .map(|r| MmRow {
                g_lo: &r.g_lo,
                g_hi: &r.g_hi,
                rhs: r.rhs,
            })
            .collect();
        let u = self.qp.solve(u_nominal, &rows)?;
        u_out.copy_from_slice(u);
        Ok(())
    }

    /// A rigorous lower bound of $\min_{\theta, \dot\theta} \dot h_i + \alpha(h_i)$ at `(x, u)` from the rows of the
    /// last [`SafetyFilter::assemble`] or [`SafetyFilter::filter`] call: $\min_G G u - \text{rhs}$.
    pub fn margin(&self, barrier: usize, u: &[f64]) -> f64 {
        let r = &self.rows[barrier];
        let mut s = 0.0;
        for (k, &uk) in u.iter().enumerate() {
            s += (r.g_lo[k] * uk).min(r.g_hi[k] * uk);
        }
        s - r.rhs
    }
}
