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
//! The filter is the [`RobustController`] without a CLF row and with $H = I$ (module [`crate::control`]): the
//! rows are built by the same code (`assemble.rs`), the QP is solved by [`crate::qp::RobustQp`], with the dense
//! active-set solver of [`crate::dense`] by default and Clarabel selectable, and an infeasible step gets the
//! controller's [`Fallback`]. Its settings and accessors are those of [`ControlCore`], which it dereferences
//! to; it adds only what differs: its constructors, [`SafetyFilter::assemble`] (which returns the MM rows) and
//! [`SafetyFilter::filter`].

use std::ops::{Deref, DerefMut};

use super::{ControlCore, ControlStatus, Fallback, RobustController};
use crate::args::{AsSlice, AsSliceMut};
use crate::error::FilterError;
use crate::model::Model;
use crate::qp::RobustRow;

/// A robust safety filter for a model: (10) with rCBF-MM and rCBF-L rows, the input closest to a nominal input
/// $k(x)$ that satisfies every robust row. It is the [`RobustController`] without the CLF row and with
/// $H = I$: the same rows, the same solvers (the dense active-set solver by default, Clarabel selectable with
/// [`ControlCore::set_solver`]) and the same infeasibility handling ([`Fallback`]).
///
/// Its settings and accessors (the sets, the solver, the fallback, the bounding of each barrier, the rows, the
/// conflict and the margins of the last step) are those of [`ControlCore`], which it dereferences to:
/// `filter.set_param_box(..)`, `filter.margin(i, u)`. The cost and the CLF weight, which a filter does not
/// have, are not reachable from it.
#[derive(Debug)]
pub struct SafetyFilter<M: Model> {
    inner: RobustController<M>,
}

impl<M: Model> Deref for SafetyFilter<M> {
    type Target = ControlCore<M>;

    fn deref(&self) -> &ControlCore<M> {
        &self.inner.core
    }
}

impl<M: Model> DerefMut for SafetyFilter<M> {
    fn deref_mut(&mut self) -> &mut ControlCore<M> {
        &mut self.inner.core
    }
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

    /// The controller underneath: the same [`ControlCore`] as the filter dereferences to, read-only.
    pub fn controller(&self) -> &RobustController<M> {
        &self.inner
    }

    /// Assemble the robust rows at state `x` (also done by [`SafetyFilter::filter`]); returns the MM row of
    /// every barrier (meaningful for MM barriers; affine barriers: [`ControlCore::affine_row`]). `x` is any
    /// [`AsSlice`] vector.
    pub fn assemble(&mut self, x: &(impl AsSlice + ?Sized)) -> Result<Vec<RobustRow>, FilterError> {
        let core = &mut self.inner.core;
        core.assemble(x.as_f64_slice())?;
        Ok((0..core.model().n_barrier())
            .map(|i| core.mm_row(i).clone())
            .collect())
    }

    /// The filtered input: the input closest to `u_nominal` (in the Euclidean norm) that satisfies every robust
    /// row and the input set; with no such input, the [`Fallback`] (by default the input that maximises the
    /// smallest worst-case barrier margin, reported as [`ControlStatus::Fallback`]). Never an unchecked
    /// solution.
    ///
    /// The vectors are slices, arrays, `Vec`s or nalgebra vectors ([`AsSlice`], [`AsSliceMut`]), borrowed in
    /// place: no allocation for any of them.
    pub fn filter(
        &mut self,
        x: &(impl AsSlice + ?Sized),
        u_nominal: &(impl AsSlice + ?Sized),
        u_out: &mut (impl AsSliceMut + ?Sized),
    ) -> Result<ControlStatus, FilterError> {
        self.inner.core.step(
            x.as_f64_slice(),
            u_nominal.as_f64_slice(),
            u_out.as_f64_slice_mut(),
        )
    }
}
