//! A state $x$ to the robust rows: where every row of the QP is built.
//!
//! [`ControlCore::assemble`] fills the rows that the controller allocated at construction, in place and in the
//! QP's order (no allocation):
//! * an **rCBF-MM row (5)** per barrier declared `method = mixed_monotone` (the default): the generated
//!   enclosures [`Model::barrier_row`] over the box of $\Theta \times \Theta_d$, tightened by the barrier's
//!   [`Bounding`](crate::model::Bounding), give $[L_g h]$ and a lower bound $\underline q$ of
//!   $q = L_f h + \alpha(h) + \tfrac{\partial h}{\partial\theta}\dot\theta$; the row asks
//!   $\min_{G \in [L_g h]} G u \ge -\underline q$;
//! * an **rCBF-L row (8)** per barrier declared `method = affine`: the split (7) $(\phi, \rho, \psi, \sigma,
//!   \tau)$ of [`Model::barrier_affine`] at $x$, evaluated in `f64`; the QP takes the polytopes $\Theta$,
//!   $\Theta_d$ themselves;
//! * the **CLF row**, rCLF-MM (14) from [`Model::lyapunov_enclosure`] or rCLF-L (16) from
//!   [`Model::lyapunov_affine`].
//!
//! With a sample period ([`ControlCore::set_sample_period`]) the barrier rows are formed over the enclosure
//! $X_T$ of the states over the period instead (built in `sampled.rs`): the MM rows from
//! [`Model::barrier_row_box`], the L rows centred from [`Model::barrier_affine_box`]; the CLF row stays at $x$.
//!
//! Every value is checked before it reaches the solver: a state or split that is not finite, or an enclosure
//! that is unbounded or undefined (NaN), is an error. For an enclosure the error names the parameters
//! responsible (`unbounded`, on the error path only).

use super::ControlCore;
use crate::dimension::DimensionError;
use crate::error::FilterError;
use crate::model::{BarrierMethod, Model, ParamBoxes};
use rcbf_interval::Interval;

impl<M: Model> ControlCore<M> {
    /// Assemble the robust rows at state `x` into `rows`, in place: the MM rows ([`ControlCore::mm_row`]), the
    /// affine splits ([`ControlCore::affine_row`]) and the CLF row. Nothing reaches the rows that is not
    /// finite: an unbounded enclosure is an error naming the barrier, the quantity and the parameters
    /// responsible ([`FilterError::UnboundedEnclosure`]).
    ///
    /// With a sample period the rows hold over the period for every input of the input set's box (the
    /// enclosure's input box is reset to it); the control step narrows that box itself (`sampled.rs`).
    pub(super) fn assemble(&mut self, x: &[f64]) -> Result<(), FilterError> {
        self.assemble_rows_whole(x)
    }

    /// The rows over the period for every input of the input set's box (at `x` without a period).
    pub(super) fn assemble_rows_whole(&mut self, x: &[f64]) -> Result<(), FilterError> {
        if let Some(s) = self.sampled.as_mut() {
            s.ubox.copy_from_slice(self.sets.input_box());
        }
        self.assemble_rows(x, true)
    }

    /// [`ControlCore::assemble`], with `over_period` false for the rows at `x` even when a sample period is
    /// set, and true for the rows over the period's enclosure for the inputs of the enclosure's input box
    /// (`sampled.ubox`).
    pub(super) fn assemble_rows(
        &mut self,
        x: &[f64],
        over_period: bool,
    ) -> Result<(), FilterError> {
        let n = self.model.n_state();
        DimensionError::check("x", n, x.len())?;
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(FilterError::NonFinite {
                what: format!("state `{}` = {}", self.model.state_names()[i], x[i]),
            });
        }
        let sampled = self.sampled.as_mut().filter(|_| over_period);
        let over_period = sampled.is_some();
        if let Some(s) = sampled {
            s.enclose(&self.model, x, self.sets.param_box())?;
        }
        for i in 0..self.methods.len() {
            let name = self.model.barrier_names()[i];
            let sampled = self.sampled.as_mut().filter(|_| over_period);
            if let (BarrierMethod::Affine, Some(s)) = (self.methods[i], sampled) {
                let lr = &mut self.rows.l_barriers[self.slot[i]];
                let boxes = (self.sets.param_box(), self.sets.rate_box());
                // `let else`, not `ok_or`: the error value would be built and dropped at every step.
                let Some(()) = s.affine_row(&self.model, i, boxes, lr) else {
                    return Err(FilterError::NonFiniteSplit { barrier: name });
                };
                continue;
            }
            if self.methods[i] == BarrierMethod::Affine {
                let lr = &mut self.rows.l_barriers[self.slot[i]];
                let Some(sigma) = self.model.barrier_affine(
                    i,
                    x,
                    &mut lr.phi,
                    &mut lr.rho,
                    &mut lr.psi,
                    &mut lr.tau,
                ) else {
                    return Err(FilterError::NonFiniteSplit { barrier: name });
                };
                lr.sigma = sigma;
                if !lr.is_finite() {
                    return Err(FilterError::NonFiniteSplit { barrier: name });
                }
                continue;
            }
            let boxes = ParamBoxes::new(self.sets.param_box(), self.sets.rate_box());
            // Over the period: the same row data over the enclosure X_T of the states (sampled.rs).
            let x_box = self
                .sampled
                .as_ref()
                .filter(|_| over_period)
                .map(|s| s.x_box.as_slice());
            let q = match x_box {
                None => self
                    .model
                    .barrier_row(i, x, boxes, self.bounding[i], &mut self.lg),
                Some(xb) => {
                    self.model
                        .barrier_row_box(i, xb, boxes, self.bounding[i], &mut self.lg)
                }
            };
            let over = if x_box.is_some() {
                " over the sample period's state box"
            } else {
                ""
            };
            // An undefined or unbounded bound must not reach the solver: check NaN and infinity explicitly
            // (`first_unbounded`: a sum first, the scan that names the entry only if it is not finite).
            if let Some(k) = first_unbounded(&self.lg) {
                let b = self.bounding[i];
                return Err(self.unbounded(
                    name,
                    format!("L_g h[{}]{over}", self.model.input_names()[k]),
                    |m, t, r, lg| {
                        let boxes = ParamBoxes::new(t, r);
                        match x_box {
                            None => m.barrier_row(i, x, boxes, b, lg),
                            Some(xb) => m.barrier_row_box(i, xb, boxes, b, lg),
                        };
                        lg[k].lo.is_finite() && lg[k].hi.is_finite()
                    },
                ));
            }
            if !q.lo.is_finite() {
                let b = self.bounding[i];
                return Err(self.unbounded(
                    name,
                    format!("L_f h + alpha(h) + dh/dtheta * rate{over}"),
                    |m, t, r, lg| {
                        let boxes = ParamBoxes::new(t, r);
                        match x_box {
                            None => m.barrier_row(i, x, boxes, b, lg),
                            Some(xb) => m.barrier_row_box(i, xb, boxes, b, lg),
                        }
                        .lo
                        .is_finite()
                    },
                ));
            }
            let row = &mut self.rows.mm_barriers[self.slot[i]];
            copy_bounds(&self.lg, &mut row.g_lo, &mut row.g_hi);
            // The row asks L_g h·u ≥ −q.lo, with q.lo a rigorous lower bound of
            // L_f h + α(h) + ∂h/∂θ·θ̇ over Θ × Θ_d.
            row.rhs = -q.lo;
        }
        match self.clf.map(|c| c.method) {
            None => {}
            Some(BarrierMethod::MixedMonotone) => {
                let Some(e) = self
                    .model
                    .lyapunov_enclosure(x, self.sets.param_box(), &mut self.lg)
                else {
                    return Err(FilterError::NoLyapunov);
                };
                if let Some(k) = first_unbounded(&self.lg) {
                    return Err(self.unbounded(
                        "lyapunov",
                        format!("L_g V[{}]", self.model.input_names()[k]),
                        |m, t, _, lg| {
                            m.lyapunov_enclosure(x, t, lg).is_some()
                                && lg[k].lo.is_finite()
                                && lg[k].hi.is_finite()
                        },
                    ));
                }
                let row = &mut self.rows.mm_clfs[0];
                copy_bounds(&self.lg, &mut row.g_lo, &mut row.g_hi);
                let upper = e.lf_v_alpha.hi.min((e.lf_v + e.alpha_v).hi);
                if !upper.is_finite() {
                    return Err(self.unbounded(
                        "lyapunov",
                        "L_f V + alpha_V(V)".into(),
                        |m, t, _, lg| {
                            m.lyapunov_enclosure(x, t, lg).is_some_and(|e| {
                                e.lf_v_alpha.hi.min((e.lf_v + e.alpha_v).hi).is_finite()
                            })
                        },
                    ));
                }
                // max_G G u <= -upper + delta.
                self.rows.mm_clfs[0].rhs = -upper;
            }
            Some(BarrierMethod::Affine) => {
                let lr = &mut self.rows.l_clfs[0];
                let Some(sigma) =
                    self.model
                        .lyapunov_affine(x, &mut lr.phi, &mut lr.rho, &mut lr.tau)
                else {
                    return Err(FilterError::NoLyapunov);
                };
                lr.sigma = sigma;
                if !lr.is_finite() {
                    return Err(FilterError::NonFiniteSplit {
                        barrier: "lyapunov",
                    });
                }
            }
        }
        Ok(())
    }

    /// The error for a non-finite enclosure, with the parameters responsible: each parameter's interval (then
    /// each rate's) is collapsed in turn to a point, the others kept, and `finite` re-evaluates the quantity
    /// (error path only: it allocates). The midpoint is tried first; since a pole may sit exactly there
    /// (`1/a` on [−1, 1]), two points off the centre are tried next, and a parameter is responsible if any of
    /// the three makes the enclosure finite.
    fn unbounded(
        &self,
        barrier: &'static str,
        quantity: String,
        finite: impl Fn(&M, &[Interval], &[Interval], &mut [Interval]) -> bool,
    ) -> FilterError {
        // Fractions of the width at which an interval is collapsed; the off-centre ones are irrational-looking
        // so that a pole at a "round" value (0, the midpoint, a quarter) is unlikely to be hit.
        const PROBES: [f64; 3] = [0.5, 0.309_016_994, 0.690_983_006];
        let at = |iv: Interval, f: f64| {
            if f == 0.5 {
                iv.mid()
            } else {
                (iv.lo + f * (iv.hi - iv.lo)).clamp(iv.lo, iv.hi)
            }
        };
        let names = self.model.param_names();
        let mut lg = vec![Interval::ZERO; self.model.n_input()];
        let (mut t, mut r) = (
            self.sets.param_box().to_vec(),
            self.sets.rate_box().to_vec(),
        );
        let mut responsible = Vec::new();
        for i in 0..t.len() {
            if !t[i].is_point() {
                let keep = t[i];
                let hit = PROBES.iter().any(|&f| {
                    t[i] = Interval::point(at(keep, f));
                    finite(&self.model, &t, &r, &mut lg)
                });
                if hit {
                    responsible.push(format!("`{}` in [{}, {}]", names[i], keep.lo, keep.hi));
                }
                t[i] = keep;
            }
        }
        for i in 0..r.len() {
            if !r[i].is_point() {
                let keep = r[i];
                let hit = PROBES.iter().any(|&f| {
                    r[i] = Interval::point(at(keep, f));
                    finite(&self.model, &t, &r, &mut lg)
                });
                if hit {
                    responsible.push(format!(
                        "the rate of `{}` in [{}, {}]",
                        names[i], keep.lo, keep.hi
                    ));
                }
                r[i] = keep;
            }
        }
        let tm: Vec<Interval> = t.iter().map(|iv| Interval::point(iv.mid())).collect();
        let rm: Vec<Interval> = r.iter().map(|iv| Interval::point(iv.mid())).collect();
        let at_midpoint_finite = finite(&self.model, &tm, &rm, &mut lg);
        FilterError::UnboundedEnclosure {
            barrier,
            quantity,
            responsible,
            at_midpoint_finite,
        }
    }
}

/// The first entry of `lg` with a bound that is NaN or infinite, if any. A sum of the bounds first (one
/// addition per bound, the usual case at every step): it is finite when every bound is (an infinite or NaN
/// bound makes it infinite or NaN); only when it is not, or overflows, are the entries scanned.
#[inline]
fn first_unbounded(lg: &[Interval]) -> Option<usize> {
    let sum = lg.iter().fold(0.0, |s, g| s + g.lo + g.hi);
    if sum.is_finite() {
        return None;
    }
    lg.iter()
        .position(|g| !(g.lo.is_finite() && g.hi.is_finite()))
}

/// The bounds of `lg` into a row's `g_lo` and `g_hi` (all of length m).
#[inline]
fn copy_bounds(lg: &[Interval], g_lo: &mut [f64], g_hi: &mut [f64]) {
    for ((lo, hi), g) in g_lo.iter_mut().zip(g_hi.iter_mut()).zip(lg) {
        *lo = g.lo;
        *hi = g.hi;
    }
}
