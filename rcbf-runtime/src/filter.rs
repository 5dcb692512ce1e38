//! The robust safety filter: the QP (10) of the paper with one robust row per barrier, rCBF-MM (5) or rCBF-L (8).
//!
//! At a measured state $x$, each barrier's row is
//! $$\underline{L_g h}\,u^+ - \overline{L_g h}\,u^- \ge -\underline{(L_f h + \alpha(h))} - \underline{\tfrac{\partial h}{\partial\theta}\dot\theta},$$
//! where the bars are the generated enclosures over $\Theta \times \Theta_d$. This is (5) with the natural
//! inclusion as decomposition function, with two corrections to the paper (docs/method.md, "Corrections to the
//! paper", items 2 and 3): the rate term is
//! bounded by the interval dot product (the paper's $\Delta$ is not a lower bound when $p > 1$), and $\alpha$ is
//! bounded over the enclosure of $h$ rather than composed with a lower bound of $h$ (so it need not be
//! monotone). Any input with $\min_{G \in [\underline{L_g h}, \overline{L_g h}]} G u \ge$ right-hand side
//! satisfies $\dot h + \alpha(h) \ge 0$ for every $\theta \in \Theta$, $\dot\theta \in \Theta_d$.
//!
//! A barrier declared with `method = affine` instead gives the rCBF-L row (8): the generated affine split (7) at
//! $x$, with $\Theta = \{P_\theta\theta \le q_\theta\}$ and $\Theta_d$ polytopes, by LP duality (exact: necessary
//! and sufficient). Its data are computed in `f64` (not outward-rounded), and the returned input is checked in
//! `f64` against the exact robust minimum over the vertices of the sets (tolerance 1e-9 relative). MM rows
//! use the bounding box of the polytopes (Assumption 1).
//!
//! The filter is the [`RobustController`] without a CLF row (module [`crate::controller`]): the QP is solved
//! by [`crate::qp_robust::RobustQp`], with the dense active-set solver of [`crate::dense`] by default and
//! Clarabel selectable, and an infeasible step gets the controller's [`Fallback`].

use crate::controller::{ControlStatus, Fallback, RobustController};
use crate::model::{BarrierMethod, Bounding, Model};
use crate::polytope::{Polytope, PolytopeError};
use crate::qp::MmRow;
use crate::qp_robust::{LRowData, QpSolver, RobustQpError};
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
    /// An enclosure was unbounded or undefined (NaN), e.g. a division by an interval containing zero. It is
    /// never handed to a solver.
    UnboundedEnclosure {
        /// The barrier (`lyapunov` for the Lyapunov function).
        barrier: &'static str,
        /// The quantity (`L_g h[u]`, `L_f h + alpha(h) + dh/dtheta * rate`, `L_g V[u]`, `L_f V + alpha_V(V)`).
        quantity: String,
        /// The parameters (or rates) responsible: those whose interval, collapsed to a point (its midpoint, or
        /// one of two points off the centre) with every other interval kept, makes the enclosure finite, each as ``"`m` in [-1, 1]"`` or
        /// ``"the rate of `vl` in [-0.5, 0.5]"``. Empty when no single parameter is responsible; then
        /// `at_midpoint_finite` says whether the enclosure is finite with every parameter at its midpoint.
        responsible: Vec<String>,
        /// Whether the quantity is finite at the midpoint of Θ × Θ_d (false: the state itself is outside the
        /// quantity's domain, whatever the parameters).
        at_midpoint_finite: bool,
    },
    /// The QP failed: the solver did not report an optimum, or its answer failed the check, or its data were
    /// invalid (e.g. a cost matrix that is not positive definite). Infeasibility is [`FilterError::Infeasible`]
    /// or a fallback.
    RobustQp(RobustQpError),
    /// A parameter set is not a valid polytope (empty, unbounded, wrong dimension, not finite).
    Polytope(PolytopeError),
    /// The affine split of a barrier declared with `method = affine` has a non-finite entry at this state.
    NonFiniteSplit {
        /// The barrier (`lyapunov` for the split of the Lyapunov function).
        barrier: &'static str,
    },
    /// No input satisfies every robust barrier row (with [`Fallback::Fail`]); the conflicting rows, named.
    Infeasible {
        /// An infeasible subset of the rows, e.g. ``["barrier `ttc` (rCBF-MM)", "lower bound of input `u`"]``.
        conflict: Vec<String>,
    },
    /// [`Fallback::MaxMargin`] was chosen (it is the default) for a layout on which it can never run
    /// ([`crate::qp_robust::RobustQp::fallback_unavailable`]): reported when the controller is built or its sets
    /// change, not at the first infeasible step. Build it with `with_fallback(model, Fallback::Fail)` instead;
    /// an infeasible step then names its conflicting rows.
    FallbackUnavailable {
        /// Why.
        reason: &'static str,
    },
    /// A CLF setting was given for a model without a Lyapunov function.
    NoLyapunov,
    /// [`crate::controller::Cost::Declared`] was chosen for a model that declares no `cost`.
    NoCost,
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
            FilterError::UnboundedEnclosure {
                barrier,
                quantity,
                responsible,
                at_midpoint_finite,
            } => {
                write!(
                    f,
                    "the enclosure of {quantity} for `{barrier}` over the parameter box is unbounded or undefined"
                )?;
                if !responsible.is_empty() {
                    write!(
                        f,
                        ": it is finite when the interval of {} is collapsed to a point (for example, a \
                         division by an interval that contains 0, or a pole of tan inside the box)",
                        responsible.join(", or of ")
                    )
                } else if *at_midpoint_finite {
                    write!(
                        f,
                        ": no single parameter is responsible (it is finite with every parameter at its \
                         midpoint); shrink the box"
                    )
                } else {
                    write!(
                        f,
                        ": it is undefined at this state even at the midpoint of the parameter box"
                    )
                }
            }
            FilterError::RobustQp(e) => write!(f, "robust QP failed: {e}"),
            FilterError::Polytope(e) => write!(f, "invalid parameter set: {e}"),
            FilterError::NonFiniteSplit { barrier } => write!(
                f,
                "the affine split of barrier `{barrier}` is not finite at this state"
            ),
            FilterError::Infeasible { conflict } => write!(
                f,
                "no input satisfies the robust rows; an infeasible subset: {}",
                conflict.join(", ")
            ),
            FilterError::FallbackUnavailable { reason } => write!(
                f,
                "the max-margin fallback cannot run on this layout: {reason}; build the filter with \
                 `with_fallback(model, Fallback::Fail)`, which reports the conflicting rows instead"
            ),
            FilterError::NoLyapunov => write!(f, "the model declares no Lyapunov function"),
            FilterError::NoCost => write!(f, "the model declares no `cost`"),
        }
    }
}

impl std::error::Error for FilterError {}

impl From<RobustQpError> for FilterError {
    fn from(e: RobustQpError) -> Self {
        FilterError::RobustQp(e)
    }
}

impl From<PolytopeError> for FilterError {
    fn from(e: PolytopeError) -> Self {
        FilterError::Polytope(e)
    }
}

pub(crate) fn check_box(
    b: &[Interval],
    what: &str,
    n: usize,
    need_finite: bool,
) -> Result<(), FilterError> {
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
    /// Right-hand side: $-\underline{(L_f h + \alpha(h) + \partial h/\partial\theta\,\dot\theta)}$.
    pub rhs: f64,
}

/// The affine split (7) of a barrier at the last assembled state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AffineRow {
    /// φ (length $p$).
    pub phi: Vec<f64>,
    /// ρ ($p \times m$, row-major).
    pub rho: Vec<f64>,
    /// ψ (length $p$).
    pub psi: Vec<f64>,
    /// σ.
    pub sigma: f64,
    /// τ (length $m$).
    pub tau: Vec<f64>,
}

impl RobustRow {
    pub(crate) fn view(&self) -> MmRow<'_> {
        MmRow {
            g_lo: &self.g_lo,
            g_hi: &self.g_hi,
            rhs: self.rhs,
        }
    }
}

impl AffineRow {
    pub(crate) fn is_finite(&self) -> bool {
        self.sigma.is_finite()
            && [&self.phi, &self.rho, &self.psi, &self.tau]
                .iter()
                .all(|v| v.iter().all(|x| x.is_finite()))
    }

    pub(crate) fn data(&self) -> LRowData<'_> {
        LRowData {
            phi: &self.phi,
            rho: &self.rho,
            psi: &self.psi,
            sigma: self.sigma,
            tau: &self.tau,
        }
    }
}

/// A robust safety filter for a model: (10) with rCBF-MM and rCBF-L rows, the input closest to a nominal input
/// $k(x)$ that satisfies every robust row. It is the [`RobustController`] without the CLF row and with
/// $H = I$: the same rows, the same solvers (the dense active-set solver by default, Clarabel selectable with
/// [`SafetyFilter::set_solver`]) and the same infeasibility handling ([`Fallback`]).
#[derive(Debug)]
pub struct SafetyFilter<M: Model> {
    inner: RobustController<M>,
}

impl<M: Model> SafetyFilter<M> {
    /// A filter with the model's declared boxes. The input box must be finite.
    ///
    /// Errors: [`FilterError::FallbackUnavailable`] for a layout on which the default max-margin fallback can
    /// never run (use [`SafetyFilter::with_fallback`] with [`Fallback::Fail`]), and bad declared boxes.
    pub fn new(model: M) -> Result<Self, FilterError> {
        Ok(SafetyFilter {
            inner: RobustController::without_clf(model)?,
        })
    }

    /// As [`SafetyFilter::new`], with the given fallback for infeasible steps.
    pub fn with_fallback(model: M, fallback: Fallback) -> Result<Self, FilterError> {
        Ok(SafetyFilter {
            inner: RobustController::without_clf_with_fallback(model, fallback)?,
        })
    }

    /// The controller underneath (for its accessors).
    pub fn controller(&self) -> &RobustController<M> {
        &self.inner
    }

    /// Replace the parameter box $\Theta$.
    pub fn set_param_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        self.inner.set_param_box(b)
    }

    /// Replace the rate box $\Theta_d$.
    pub fn set_rate_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        self.inner.set_rate_box(b)
    }

    /// Replace $\Theta$ by a polytope $\{P_\theta \theta \le q_\theta\}$. Affine rows use it exactly; MM rows use its
    /// bounding box (Assumption 1 of the paper).
    pub fn set_param_polytope(&mut self, set: Polytope) -> Result<(), FilterError> {
        self.inner.set_param_polytope(set)
    }

    /// Replace $\Theta_d$ by a polytope; MM rows use its bounding box.
    pub fn set_rate_polytope(&mut self, set: Polytope) -> Result<(), FilterError> {
        self.inner.set_rate_polytope(set)
    }

    /// Replace the input box $\mathcal U$.
    pub fn set_input_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        self.inner.set_input_box(b)
    }

    /// Replace the input set by a bounded polytope.
    pub fn set_input_polytope(&mut self, set: Polytope) -> Result<(), FilterError> {
        self.inner.set_input_polytope(set)
    }

    /// Choose the QP solver.
    pub fn set_solver(&mut self, solver: QpSolver) -> Result<(), FilterError> {
        self.inner.set_solver(solver)
    }

    /// Choose the fallback for infeasible steps ([`Fallback::MaxMargin`] by default).
    pub fn set_fallback(&mut self, fallback: Fallback) -> Result<(), FilterError> {
        self.inner.set_fallback(fallback)
    }

    /// How barrier `i`'s row is bounded (the declared `bound = ...` and `rate = ...` by default).
    pub fn bounding(&self, i: usize) -> Bounding {
        self.inner.bounding(i)
    }

    /// Change how barrier `i`'s row is bounded (an error for an index out of range).
    pub fn set_bounding(&mut self, i: usize, b: Bounding) -> Result<(), FilterError> {
        self.inner.set_bounding(i, b)
    }

    /// The method of barrier `i`'s row (declared with `method = ...`).
    pub fn method(&self, i: usize) -> BarrierMethod {
        self.inner.method(i)
    }

    /// The model (its constants can be changed through [`SafetyFilter::model_mut`]).
    pub fn model(&self) -> &M {
        self.inner.model()
    }

    /// Mutable access to the model's constants.
    pub fn model_mut(&mut self) -> &mut M {
        self.inner.model_mut()
    }

    /// The parameter box in use (for MM rows).
    pub fn param_box(&self) -> &[Interval] {
        self.inner.param_box()
    }

    /// The rate box in use (for MM rows).
    pub fn rate_box(&self) -> &[Interval] {
        self.inner.rate_box()
    }

    /// The parameter polytope in use (for affine rows).
    pub fn param_set(&self) -> &Polytope {
        self.inner.param_set()
    }

    /// The rate polytope in use (for affine rows).
    pub fn rate_set(&self) -> &Polytope {
        self.inner.rate_set()
    }

    /// The bounding box of the input set.
    pub fn input_box(&self) -> &[Interval] {
        self.inner.input_box()
    }

    /// The affine split of barrier `i` at the last assembled state (meaningful for affine barriers).
    pub fn affine_row(&self, i: usize) -> &AffineRow {
        self.inner.affine_row(i)
    }

    /// Assemble the robust rows at state `x` (also done by [`SafetyFilter::filter`]); returns the MM row of
    /// every barrier (meaningful for MM barriers; affine barriers: [`SafetyFilter::affine_row`]).
    pub fn assemble(&mut self, x: &[f64]) -> Result<Vec<RobustRow>, FilterError> {
        self.inner.assemble(x)?;
        Ok((0..self.inner.model().n_barrier())
            .map(|i| self.inner.mm_row(i).clone())
            .collect())
    }

    /// The filtered input: the input closest to `u_nominal` (in the Euclidean norm) that satisfies every robust
    /// row and the input set; with no such input, the [`Fallback`] (by default the input that maximises the
    /// smallest worst-case barrier margin, reported as [`ControlStatus::Fallback`]). Never an unchecked
    /// solution.
    pub fn filter(
        &mut self,
        x: &[f64],
        u_nominal: &[f64],
        u_out: &mut [f64],
    ) -> Result<ControlStatus, FilterError> {
        self.inner.control(x, u_nominal, u_out)
    }

    /// The conflicting rows of the last infeasible step, named (see [`RobustController::describe_conflict`]).
    pub fn describe_conflict(&self) -> Vec<String> {
        self.inner.describe_conflict()
    }

    /// A lower bound of $\min_{\theta, \dot\theta} \dot h_i + \alpha(h_i)$ at `(x, u)` from the rows of the last
    /// [`SafetyFilter::assemble`] or [`SafetyFilter::filter`] call: for an MM row $\min_G G u - \text{rhs}$
    /// (rigorous); for an affine row the exact minimum over the vertices of $\Theta \times \Theta_d$ (in `f64`).
    /// Errors: a barrier index out of range, or a `u` of the wrong length or not finite.
    pub fn margin(&self, barrier: usize, u: &[f64]) -> Result<f64, FilterError> {
        self.inner.margin(barrier, u)
    }
}
