//! The rows to an input: one control step solves the QP on the rows that `assemble.rs` built, applies the
//! [`Fallback`] when the barrier rows have no common point, and names the conflicting rows; and the margin of
//! any input against the rows of the last step.
//!
//! The answer is never unchecked: a solved step is verified row by row inside
//! [`RobustQp::solve`](crate::qp::RobustQp::solve) (`qp/verify.rs`), and a fallback step's margins are
//! recomputed in `f64` by [`RobustQp::solve_max_margin`](crate::qp::RobustQp::solve_max_margin).

use super::{ControlCore, ControlStatus, Cost, Fallback};
use crate::args::AsSlice;
use crate::dimension::DimensionError;
use crate::error::FilterError;
use crate::model::{BarrierMethod, Model};
use crate::qp::{l_margin, InputSet, RobustQpError, RowKind, RowRef};

impl<M: Model> ControlCore<M> {
    /// The conflicting rows of the last infeasible step (empty otherwise).
    pub fn conflict(&self) -> &[RowRef] {
        self.qp.conflict()
    }

    /// The conflicting rows of the last infeasible step, named: "barrier `ttc`", "upper bound of input `u`",
    /// "row 2 of the input polytope", "the CLF row".
    pub fn describe_conflict(&self) -> Vec<String> {
        let names = self.model.barrier_names();
        let inputs = self.model.input_names();
        self.qp
            .conflict()
            .iter()
            .map(|r| match r.kind {
                RowKind::MmBarrier => {
                    format!("barrier `{}` (rCBF-MM)", names[self.mm_index[r.index]])
                }
                RowKind::LBarrier => format!("barrier `{}` (rCBF-L)", names[self.l_index[r.index]]),
                RowKind::MmClf | RowKind::LClf => "the CLF row".to_string(),
                RowKind::InputSet => match self.sets.input_set() {
                    InputSet::Box(_) => format!(
                        "{} bound of input `{}`",
                        if r.index % 2 == 0 { "lower" } else { "upper" },
                        inputs[r.index / 2]
                    ),
                    InputSet::Polytope(_) => format!("row {} of the input polytope", r.index),
                },
            })
            .collect()
    }

    /// The named conflict of the last infeasible step, or, where the dense solver's certificate is not
    /// available (a layout or a step beyond it), every barrier row and the input set: the whole problem is an
    /// infeasible subset too, if not a small one. Never empty after an infeasible step.
    fn conflict_or_everything(&self) -> Vec<String> {
        let named = self.describe_conflict();
        if !named.is_empty() {
            return named;
        }
        let names = self.model.barrier_names();
        let mut all: Vec<String> = self
            .methods
            .iter()
            .enumerate()
            .map(|(i, m)| match m {
                BarrierMethod::MixedMonotone => format!("barrier `{}` (rCBF-MM)", names[i]),
                BarrierMethod::Affine => format!("barrier `{}` (rCBF-L)", names[i]),
            })
            .collect();
        all.push("the input set".to_string());
        all
    }

    /// One step at state `x` with reference `reference` (length $m$): assembles the rows, evaluates the cost,
    /// solves the QP and writes the input to `u_out`; on an infeasible step, the fallback.
    pub(super) fn step(
        &mut self,
        x: &[f64],
        reference: &[f64],
        u_out: &mut [f64],
    ) -> Result<ControlStatus, FilterError> {
        self.status = None;
        let m = self.model.n_input();
        for (what, len) in [("reference", reference.len()), ("u_out", u_out.len())] {
            DimensionError::check(what, m, len)?;
        }
        if let Some(k) = reference.iter().position(|v| !v.is_finite()) {
            return Err(FilterError::NonFinite {
                what: format!(
                    "reference input `{}` = {}",
                    self.model.input_names()[k],
                    reference[k]
                ),
            });
        }
        match &mut self.cost {
            Cost::State(f) => f(x, &mut self.h),
            Cost::Declared => {
                self.model.cost(x, &mut self.h);
            }
            Cost::Identity | Cost::Constant(_) => {}
        }
        if matches!(self.cost, Cost::State(_) | Cost::Declared) {
            if let Some(i) = self.h.iter().position(|v| !v.is_finite()) {
                return Err(FilterError::NonFinite {
                    what: format!("cost matrix H(x) entry {i} = {}", self.h[i]),
                });
            }
        }
        if self.sampled.is_some() {
            return self.sampled_step(x, reference, u_out);
        }
        self.assemble(x)?;
        let solved = self.solve_rows(reference, u_out)?;
        // The joint rows (joint.rs): only where a joint barrier's row binds or nothing is feasible.
        if self.joint_step(x, reference, u_out, solved)? {
            return Ok(ControlStatus::Solved);
        }
        self.infeasible_step(reference, u_out)
    }

    /// Solve the QP on the assembled rows: `true` with the answer in `u_out` (and the status recorded),
    /// `false` when the barrier rows have no common point in the input set.
    pub(super) fn solve_rows(
        &mut self,
        reference: &[f64],
        u_out: &mut [f64],
    ) -> Result<bool, FilterError> {
        match self.qp.solve(&self.h, reference, self.rows.rows()) {
            Ok(sol) => {
                u_out.copy_from_slice(sol.u);
                self.delta = sol.delta;
                self.status = Some(ControlStatus::Solved);
                Ok(true)
            }
            Err(RobustQpError::Infeasible) => Ok(false),
            Err(e) => Err(e.into()),
        }
    }

    /// The fallback of an infeasible step on the assembled rows.
    pub(super) fn infeasible_step(
        &mut self,
        reference: &[f64],
        u_out: &mut [f64],
    ) -> Result<ControlStatus, FilterError> {
        match self.fallback {
            Fallback::Fail => Err(FilterError::Infeasible {
                conflict: self.conflict_or_everything(),
            }),
            Fallback::MaxMargin => {
                let sol = self.qp.solve_max_margin(reference, self.rows.rows())?;
                u_out.copy_from_slice(sol.u);
                self.delta = 0.0;
                let st = ControlStatus::Fallback {
                    worst_margin: sol.t,
                };
                self.status = Some(st);
                Ok(st)
            }
        }
    }

    /// A lower bound of $\min_{\theta, \dot\theta} \dot h_i + \alpha(h_i)$ at `(x, u)` from the rows of the last
    /// assembled state (the last `assemble`, `control` or `filter` call): for an MM row $\min_G G u -
    /// \text{rhs}$ (rigorous); for an affine row the exact minimum over the vertices of $\Theta \times \Theta_d$
    /// (in `f64`). `u` is any [`AsSlice`] vector (a slice, an array, a `Vec`, a nalgebra vector). Errors: a
    /// barrier index out of range or a `u` of the wrong length or not finite.
    pub fn margin(&self, barrier: usize, u: &(impl AsSlice + ?Sized)) -> Result<f64, FilterError> {
        let u = u.as_f64_slice();
        self.check_barrier(barrier)?;
        let m = self.model.n_input();
        DimensionError::check("u", m, u.len())?;
        if let Some(k) = u.iter().position(|v| !v.is_finite()) {
            return Err(FilterError::NonFinite {
                what: format!("input `{}` = {}", self.model.input_names()[k], u[k]),
            });
        }
        if self.methods[barrier] == BarrierMethod::Affine {
            return Ok(l_margin(
                self.sets.param_set(),
                self.sets.rate_set(),
                self.affine_row(barrier),
                u,
            ));
        }
        let r = self.mm_row(barrier);
        Ok(r.min_gu(u) - r.rhs)
    }
}
