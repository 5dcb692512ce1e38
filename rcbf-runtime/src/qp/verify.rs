//! The plain-`f64` check of an answer of [`RobustQp`] against every row, whichever solver
//! produced it, and the exact robust values of L rows by vertex enumeration ([`l_margin`], [`l_clf_max`]).
//!
//! MM rows are checked by the interval product, L rows by the exact robust extremum over $\Theta$ (closed form
//! for a box, the minimum over the stored vertices for a polytope) plus $\Psi_{min}$; the tolerance is
//! [`VERIFY_TOL`] times $\max(1, \text{sum of the absolute values of the terms})$. An L row over a polytope too
//! large for vertex enumeration is not re-checked: its margin is NaN.

use super::error::{RobustQpError, RowKind};
use super::layout::{InputSet, LForm, LSet};
use super::rows::{AffineClfRow, AffineRow, Rows};
use super::{RobustQp, VERIFY_TOL};
use crate::polytope::Polytope;

/// $c = \mathrm{sign}\,(\phi + \rho u)$ into `c`; returns the magnitude $|\sigma| + \sum_i
/// \mathrm{mag}_i |c_i| + \sum_j |\tau_j u_j|$ and $\tau u$.
fn affine_terms(d: &LForm<'_>, sigma: f64, set: &LSet, u: &[f64], c: &mut [f64]) -> (f64, f64) {
    let m = u.len();
    let mut mag = sigma.abs();
    for (ip, ci) in c.iter_mut().enumerate() {
        let mut v = d.phi[ip];
        for j in 0..m {
            v += d.rho[ip * m + j] * u[j];
        }
        *ci = if d.sign > 0.0 { v } else { -v };
        mag += set.mag[ip] * v.abs();
    }
    let mut tu = 0.0;
    for j in 0..m {
        tu += d.tau[j] * u[j];
        mag += (d.tau[j] * u[j]).abs();
    }
    (mag, tu)
}

impl RobustQp {
    /// The check of an answer: the margins of every row at `self.u` (into `self.margins`), and
    /// [`RobustQpError::Inaccurate`] for the first row violated by more than the tolerance.
    pub(super) fn verify(&mut self, rows: Rows<'_>, delta: f64) -> Result<(), RobustQpError> {
        self.margins_at(rows, delta, true)
    }

    /// The margins of every row at `self.u` (into `self.margins`), negative ones allowed; a polytopic input
    /// set is still checked.
    pub(super) fn evaluate(&mut self, rows: Rows<'_>, delta: f64) -> Result<(), RobustQpError> {
        self.margins_at(rows, delta, false)
    }

    /// `self.margins` by kind: MM barriers, MM CLFs, L barriers, L CLFs.
    pub(super) fn margins_by_kind(&self) -> (&[f64], &[f64], &[f64], &[f64]) {
        let (mmb, rest) = self.margins.split_at(self.st.n_mm_barriers);
        let (mmc, rest) = rest.split_at(self.st.n_mm_clfs);
        let (lb, lc) = rest.split_at(self.st.l_barriers.len());
        (mmb, mmc, lb, lc)
    }

    fn margins_at(
        &mut self,
        rows: Rows<'_>,
        delta: f64,
        strict: bool,
    ) -> Result<(), RobustQpError> {
        let m = self.st.m;
        let u = &self.u;
        if let InputSet::Polytope(poly) = &self.st.input {
            for (k, (row, &bk)) in poly.a().chunks_exact(m).zip(poly.b()).enumerate() {
                let (mut v, mut mag) = (0.0, 0.0);
                for j in 0..m {
                    v += row[j] * u[j];
                    mag += (row[j] * u[j]).abs();
                }
                if v - bk > VERIFY_TOL * (1.0 + bk.abs() + mag) {
                    return Err(RobustQpError::Inaccurate {
                        kind: RowKind::InputSet,
                        row: k,
                        violation: v - bk,
                    });
                }
            }
        }
        let mut idx = 0;
        for (kind, mm_rows) in [
            (RowKind::MmBarrier, rows.mm_barriers),
            (RowKind::MmClf, rows.mm_clfs),
        ] {
            for (i, row) in mm_rows.iter().enumerate() {
                let (lhs, mag) = row.gu_and_magnitude(u, kind == RowKind::MmBarrier);
                let margin = if kind == RowKind::MmBarrier {
                    lhs - row.rhs
                } else {
                    row.rhs + delta - lhs
                };
                // delta enters the CLF rows only: a barrier row's tolerance must not grow with it.
                let scale = 1f64.max(row.rhs.abs()).max(mag);
                let tol = VERIFY_TOL
                    * if kind == RowKind::MmBarrier {
                        scale
                    } else {
                        scale.max(delta)
                    };
                if strict && margin < -tol {
                    return Err(RobustQpError::Inaccurate {
                        kind,
                        row: i,
                        violation: -margin,
                    });
                }
                self.margins[idx] = margin;
                idx += 1;
            }
        }
        for (i, ((row, set), &psi)) in rows
            .l_barriers
            .iter()
            .zip(&self.st.l_barriers)
            .zip(&self.psi)
            .enumerate()
        {
            let c = &mut self.c[..set.theta.p];
            let (mut mag, tu) = affine_terms(&LForm::barrier(row), row.sigma, &set.theta, u, c);
            for (ip, psi) in row.psi.iter().enumerate() {
                mag += set.theta_d.mag[ip] * psi.abs();
            }
            let margin = set.theta.min_dot(c).map(|v| v + psi + row.sigma + tu);
            self.margins[idx] = check_l(RowKind::LBarrier, i, margin, mag, strict)?;
            idx += 1;
        }
        for (i, (row, set)) in rows.l_clfs.iter().zip(&self.st.l_clfs).enumerate() {
            let c = &mut self.c[..set.p];
            let (mut mag, tu) = affine_terms(&LForm::clf(row), row.sigma, set, u, c);
            mag += row.rhs.abs() + delta;
            let margin = set.min_dot(c).map(|v| v + row.rhs + delta - row.sigma - tu);
            self.margins[idx] = check_l(RowKind::LClf, i, margin, mag, strict)?;
            idx += 1;
        }
        Ok(())
    }
}

/// The margin of an L row (NaN when it cannot be computed), or the error for a violated row.
fn check_l(
    kind: RowKind,
    row: usize,
    margin: Option<f64>,
    mag: f64,
    strict: bool,
) -> Result<f64, RobustQpError> {
    let tol = VERIFY_TOL * mag.max(1.0);
    match margin {
        Some(v) if strict && v < -tol => Err(RobustQpError::Inaccurate {
            kind,
            row,
            violation: -v,
        }),
        Some(v) => Ok(v),
        None => Ok(f64::NAN),
    }
}

// ----------------------------------------------------------------------------------------------------------
// Reference values.

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// $c = \phi + \rho u$.
fn affine_c(phi: &[f64], rho: &[f64], u: &[f64]) -> Vec<f64> {
    let m = u.len();
    phi.iter()
        .enumerate()
        .map(|(i, &p)| p + dot(&rho[i * m..(i + 1) * m], u))
        .collect()
}

/// The exact robust margin of an rCBF-L row at `u`: the minimum of $(\phi + \rho u)^\top \theta + \psi^\top
/// \dot\theta + \sigma + \tau u$ over all pairs of vertices of $\Theta$ and $\Theta_d$
/// ([`Polytope::vertices`], enumerated on every call: for verification and tests).
///
/// # Panics
/// When the lengths of `row` and `u` do not match the sets ($p$ = `theta.dim()` = `theta_d.dim()`,
/// $m$ = `u.len()`).
pub fn l_margin(theta: &Polytope, theta_d: &Polytope, row: &AffineRow, u: &[f64]) -> f64 {
    let (p, m) = (theta.dim(), u.len());
    assert!(
        theta_d.dim() == p
            && row.phi.len() == p
            && row.psi.len() == p
            && row.rho.len() == p * m
            && row.tau.len() == m,
        "l_margin: lengths do not match the sets"
    );
    let c = affine_c(&row.phi, &row.rho, u);
    let base = row.sigma + dot(&row.tau, u);
    let vd = theta_d.vertices();
    let mut best = f64::INFINITY;
    for v in theta.vertices() {
        for w in &vd {
            best = best.min(dot(&c, &v) + dot(&row.psi, w) + base);
        }
    }
    best
}

/// The exact robust left-hand side of an rCLF-L row at `u`: the maximum of $(\phi_V + \rho_V u)^\top \theta +
/// \sigma_V + \tau_V u$ over the vertices of $\Theta$ (compare with `row.rhs + delta`).
///
/// # Panics
/// When the lengths of `row` and `u` do not match `theta`.
pub fn l_clf_max(theta: &Polytope, row: &AffineClfRow, u: &[f64]) -> f64 {
    let (p, m) = (theta.dim(), u.len());
    assert!(
        row.phi.len() == p && row.rho.len() == p * m && row.tau.len() == m,
        "l_clf_max: lengths do not match the set"
    );
    let c = affine_c(&row.phi, &row.rho, u);
    let base = row.sigma + dot(&row.tau, u);
    theta
        .vertices()
        .iter()
        .map(|v| dot(&c, v) + base)
        .fold(f64::NEG_INFINITY, f64::max)
}
