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
//! by [`crate::qp::RobustQp`], with the dense active-set solver of [`crate::dense`] by default and
//! Clarabel selectable, and an infeasible step gets the controller's [`Fallback`].

use crate::controller::{ControlStatus, Fallback, RobustController};
pub use crate::error::FilterError;
use crate::model::{BarrierMethod, Bounding, Model};
use crate::polytope::Polytope;
use crate::qp::QpSolver;
pub use crate::qp::{AffineRow, RobustRow};
use rcbf_interval::Interval;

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
