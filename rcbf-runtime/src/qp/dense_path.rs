//! The dense path of a solve of [`RobustQp`]: the vertex rows of `vertex.rs` solved by the
//! Goldfarb–Idnani solver of [`crate::dense`], with the scaled objective of the step; no allocation.

use super::error::RobustQpError;
use super::rows::Rows;
use super::vertex::Width;
use super::{RobustQp, Scales, ROW_MARGIN};
use crate::dense::{DenseError, DenseStatus};

/// The result of the dense path of a solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum DenseOutcome {
    /// Solved; $\delta$ (finite). `RobustQp::u` holds $u$, not yet verified.
    Solved(f64),
    /// Infeasible; the conflict is in `RobustQp::conflict`.
    Infeasible,
    /// The dense path cannot take this step.
    NotApplicable(&'static str),
    /// The dense solver stopped without an answer.
    Failed(&'static str),
}

/// The error of the dense solver as an error of the QP (bad data that validation let through, or overflow).
pub(super) fn dense_error(e: DenseError) -> RobustQpError {
    match e {
        DenseError::NotPositiveDefinite { .. } => RobustQpError::NotPositiveDefinite,
        DenseError::NonFinite { what, index } => RobustQpError::NonFinite {
            what: format!("dense qp {what} entry {index} (overflow in assembly)"),
        },
        other => RobustQpError::SolverFailed {
            status: format!("dense qp: {other}"),
        },
    }
}

impl RobustQp {
    /// The dense path at the scales `sc`: on success `self.u` holds $u$ and the result is $\delta$; an
    /// infeasible step leaves its conflicting rows in `self.conflict`. [`Width::Wide`]: up to the full row
    /// capacity instead of [`DENSE_MAX_ROWS`](super::DENSE_MAX_ROWS) (the conflict search of an infeasible
    /// step).
    pub(super) fn solve_dense(
        &mut self,
        rows: Rows<'_>,
        sc: Scales,
        width: Width,
    ) -> Result<DenseOutcome, RobustQpError> {
        let RobustQp {
            st,
            dense,
            obj,
            psi,
            u,
            conflict,
            ..
        } = self;
        let Some(dp) = dense.as_mut() else {
            return Ok(DenseOutcome::NotApplicable(
                "the layout does not fit the dense solver",
            ));
        };
        let Scales { ds, c_obj } = sc;
        let m = st.m;
        let n = m + usize::from(st.relax.is_some());
        let (hs, q) = (&obj.hs, &obj.q);
        let wd = st.relax.map(|p| 2.0 * p * ds * ds / c_obj);
        dp.set_objective(n, |g, c| {
            for i in 0..m {
                for j in 0..m {
                    g[i * n + j] = hs[i * m + j];
                }
                c[i] = q[i];
            }
            if let Some(w) = wd {
                g[m * n + m] = w;
            }
        })
        .map_err(dense_error)?;
        let mut margin = ROW_MARGIN;
        loop {
            if dp.fill_qp(st, rows, psi, ds, margin, width).is_err() {
                return Ok(DenseOutcome::NotApplicable("more rows than DENSE_MAX_ROWS"));
            }
            let status = match dp.solve() {
                Err(DenseError::Inaccurate { .. }) => {
                    return Ok(DenseOutcome::Failed(
                        "the dense answer failed its final check (rounding)",
                    ))
                }
                other => other.map_err(dense_error)?,
            };
            match status {
                DenseStatus::Optimal => break,
                DenseStatus::Infeasible if margin > 0.0 => margin = 0.0,
                DenseStatus::Infeasible => {
                    dp.conflict_owners(conflict);
                    return Ok(DenseOutcome::Infeasible);
                }
                DenseStatus::MaxIterations => {
                    return Ok(DenseOutcome::Failed("iteration limit reached"))
                }
            }
        }
        let z = dp.z();
        for j in 0..m {
            let v = st.s[j] * z[j];
            if !v.is_finite() {
                return Ok(DenseOutcome::Failed("non-finite solution"));
            }
            u[j] = st.clamp_input(j, v);
        }
        let delta = match st.relax {
            Some(_) => (ds * z[m]).max(0.0),
            None => 0.0,
        };
        if !delta.is_finite() {
            return Ok(DenseOutcome::Failed("non-finite relaxation"));
        }
        Ok(DenseOutcome::Solved(delta))
    }
}
