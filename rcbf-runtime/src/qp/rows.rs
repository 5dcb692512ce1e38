//! The robust rows, in the one representation that the controller assembles and the QP reads: owned rows
//! ([`RobustRow`], [`AffineRow`], [`AffineClfRow`]) that the controller keeps contiguously per kind and fills
//! in place at every state, and [`Rows`], the four slices of them that a solve borrows. No row is copied or
//! rebuilt between the assembly and the solver.

use super::error::{RobustQpError, RowKind};
use crate::dimension::DimensionError;

/// A mixed-monotone row: rCBF-MM (5) for a barrier, rCLF-MM (14) for a Lyapunov function. Its box of row
/// vectors $G \in [g_{lo}, g_{hi}]$ (componentwise) encloses $L_g h$ (or $L_g V$) over the parameter sets.
///
/// * As a barrier row it reads $\min_{G \in [g_{lo}, g_{hi}]} G u \ge \mathrm{rhs}$, with
///   $\mathrm{rhs} = -\underline{(L_f h + \alpha(h) + \partial h/\partial\theta\,\dot\theta)}$ when the
///   controller assembles it.
/// * As a CLF row it reads $\max_{G \in [g_{lo}, g_{hi}]} G u \le \mathrm{rhs} + \delta$, with
///   $\mathrm{rhs} = -\overline{(L_f V + \alpha_V(V))}$.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobustRow {
    /// Lower bounds of $L_g h$ (length $m$).
    pub g_lo: Vec<f64>,
    /// Upper bounds of $L_g h$ (length $m$, `g_lo[j] <= g_hi[j]`).
    pub g_hi: Vec<f64>,
    /// Right-hand side (see the type's documentation for its sign).
    pub rhs: f64,
}

impl RobustRow {
    /// $\min_{G \in [g_{lo}, g_{hi}]} G u$ in `f64` (the left-hand side of a barrier row), summed over the
    /// inputs in order; `u` has length $m$.
    pub fn min_gu(&self, u: &[f64]) -> f64 {
        let mut s = 0.0;
        for ((&lo, &hi), &uj) in self.g_lo.iter().zip(&self.g_hi).zip(u) {
            s += (lo * uj).min(hi * uj);
        }
        s
    }

    /// $\max_{G \in [g_{lo}, g_{hi}]} G u$ in `f64` (the left-hand side of a CLF row).
    pub fn max_gu(&self, u: &[f64]) -> f64 {
        let mut s = 0.0;
        for ((&lo, &hi), &uj) in self.g_lo.iter().zip(&self.g_hi).zip(u) {
            s += (lo * uj).max(hi * uj);
        }
        s
    }

    /// `(min_gu(u), term_magnitude(u))` for a barrier row, `(max_gu(u), term_magnitude(u))` for a CLF row
    /// (`barrier` false), in one pass over the inputs: the same sums, in the same order, to the bit.
    pub(crate) fn gu_and_magnitude(&self, u: &[f64], barrier: bool) -> (f64, f64) {
        let (mut s, mut mag) = (0.0, 0.0);
        for ((&lo, &hi), &uj) in self.g_lo.iter().zip(&self.g_hi).zip(u) {
            let (p, q) = (lo * uj, hi * uj);
            s += if barrier { p.min(q) } else { p.max(q) };
            mag += p.abs().max(q.abs());
        }
        (s, mag)
    }

    /// $\sum_j \max(|g_{lo,j} u_j|, |g_{hi,j} u_j|)$: the magnitude of the terms of $G u$, the scale of the
    /// relative tolerance with which an answer is checked against the row.
    pub(crate) fn term_magnitude(&self, u: &[f64]) -> f64 {
        let mut s = 0.0;
        for ((&lo, &hi), &uj) in self.g_lo.iter().zip(&self.g_hi).zip(u) {
            s += (lo * uj).abs().max((hi * uj).abs());
        }
        s
    }
}

/// The affine split (7) of a barrier at a state: the rCBF-L row
/// $(\phi + \rho u)^\top \theta + \psi^\top \dot\theta + \sigma + \tau u \ge 0$ for all $\theta \in \Theta$,
/// $\dot\theta \in \Theta_d$ (paper (7), (8)).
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

/// The affine split (15) of a Lyapunov function at a state: the rCLF-L row
/// $(\phi_V + \rho_V u)^\top \theta + \sigma_V + \tau_V u \le \mathrm{rhs} + \delta$ for all $\theta \in \Theta$
/// (paper (15), (16)). There is no rate term: $V$ does not depend on $\theta$. The controller's row has
/// $\mathrm{rhs} = 0$ (its decay $\alpha_V(V)$ is part of $\sigma_V$).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AffineClfRow {
    /// $\phi_V$ (length $p$).
    pub phi: Vec<f64>,
    /// $\rho_V$ ($p \times m$, row-major).
    pub rho: Vec<f64>,
    /// $\sigma_V$.
    pub sigma: f64,
    /// $\tau_V$ (length $m$).
    pub tau: Vec<f64>,
    /// Right-hand side.
    pub rhs: f64,
}

impl AffineRow {
    /// Whether every entry is finite.
    pub(crate) fn is_finite(&self) -> bool {
        self.sigma.is_finite()
            && [&self.phi, &self.rho, &self.psi, &self.tau]
                .iter()
                .all(|v| v.iter().all(|x| x.is_finite()))
    }
}

impl AffineClfRow {
    /// Whether every entry is finite.
    pub(crate) fn is_finite(&self) -> bool {
        self.sigma.is_finite()
            && self.rhs.is_finite()
            && [&self.phi, &self.rho, &self.tau]
                .iter()
                .all(|v| v.iter().all(|x| x.is_finite()))
    }
}

/// The rows of one solve of [`RobustQp`](super::RobustQp), by kind, in the order of the layout
/// ([`RobustQpLayout`](super::RobustQpLayout)): exactly as many of each kind as the layout declares, L rows
/// with the $p$ of their sets. Only borrowed: build it from wherever the rows live.
#[derive(Clone, Copy, Debug, Default)]
pub struct Rows<'a> {
    /// MM barrier rows, $\min_G G u \ge \mathrm{rhs}$.
    pub mm_barriers: &'a [RobustRow],
    /// MM CLF rows, $\max_G G u \le \mathrm{rhs} + \delta$.
    pub mm_clfs: &'a [RobustRow],
    /// L barrier rows (one per `(Theta, Theta_d)` of the layout).
    pub l_barriers: &'a [AffineRow],
    /// L CLF rows (one per $\Theta$ of the layout's `l_clfs`).
    pub l_clfs: &'a [AffineClfRow],
}

impl<'a> Rows<'a> {
    /// The rows by kind: MM barriers, MM CLFs, L barriers, L CLFs.
    pub const fn new(
        mm_barriers: &'a [RobustRow],
        mm_clfs: &'a [RobustRow],
        l_barriers: &'a [AffineRow],
        l_clfs: &'a [AffineClfRow],
    ) -> Rows<'a> {
        Rows {
            mm_barriers,
            mm_clfs,
            l_barriers,
            l_clfs,
        }
    }

    /// The barrier rows alone (the CLF rows dropped).
    pub(super) fn barriers_only(self) -> Rows<'a> {
        Rows {
            mm_clfs: &[],
            l_clfs: &[],
            ..self
        }
    }
}

/// The rows a controller owns, contiguous per kind and in the QP's order, filled in place at every state.
#[derive(Clone, Debug, Default)]
pub(crate) struct RowStore {
    pub(crate) mm_barriers: Vec<RobustRow>,
    pub(crate) mm_clfs: Vec<RobustRow>,
    pub(crate) l_barriers: Vec<AffineRow>,
    pub(crate) l_clfs: Vec<AffineClfRow>,
}

impl RowStore {
    /// The view a solve takes.
    pub(crate) fn rows(&self) -> Rows<'_> {
        Rows {
            mm_barriers: &self.mm_barriers,
            mm_clfs: &self.mm_clfs,
            l_barriers: &self.l_barriers,
            l_clfs: &self.l_clfs,
        }
    }
}

/// The zero MM row for `m` inputs.
pub(crate) fn zero_mm_row(m: usize) -> RobustRow {
    RobustRow {
        g_lo: vec![0.0; m],
        g_hi: vec![0.0; m],
        rhs: 0.0,
    }
}

/// The zero affine split for `p` parameters and `m` inputs.
pub(crate) fn zero_affine_row(p: usize, m: usize) -> AffineRow {
    AffineRow {
        phi: vec![0.0; p],
        rho: vec![0.0; p * m],
        psi: vec![0.0; p],
        sigma: 0.0,
        tau: vec![0.0; m],
    }
}

/// The zero affine CLF split for `p` parameters and `m` inputs.
pub(crate) fn zero_affine_clf_row(p: usize, m: usize) -> AffineClfRow {
    AffineClfRow {
        phi: vec![0.0; p],
        rho: vec![0.0; p * m],
        sigma: 0.0,
        tau: vec![0.0; m],
        rhs: 0.0,
    }
}

// ----------------------------------------------------------------------------------------------------------
// Validation helpers (the messages are formatted only on error).

pub(super) fn check_len(what: &'static str, v: &[f64], n: usize) -> Result<(), RobustQpError> {
    Ok(DimensionError::check(what, n, v.len())?)
}

/// `what` is `(collection, field)`, e.g. `("mm_barriers", "g_lo")`.
pub(super) fn check_finite(what: (&str, &str), i: usize, v: &[f64]) -> Result<(), RobustQpError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(j) => Err(RobustQpError::NonFinite {
            what: format!("{}[{i}].{}[{j}]", what.0, what.1),
        }),
        None => Ok(()),
    }
}

fn check_scalar(what: (&str, &str), i: usize, v: f64) -> Result<(), RobustQpError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(RobustQpError::NonFinite {
            what: format!("{}[{i}].{}", what.0, what.1),
        })
    }
}

pub(super) fn check_mm(kind: RowKind, rows: &[RobustRow], m: usize) -> Result<(), RobustQpError> {
    // One pass that only says whether every row is valid (the usual case, at every control step); the
    // checks below, which find and name the first problem, run only when it is not. A product `v * 0.0` is
    // 0 for a finite `v` and NaN for an infinite or NaN one, so the sum of them is 0 exactly when every
    // entry is finite; `lo <= hi` is false for a NaN too.
    let mut valid = true;
    let mut zero = 0.0;
    for row in rows {
        valid &= row.g_lo.len() == m && row.g_hi.len() == m;
        zero += row.rhs * 0.0;
        for (&lo, &hi) in row.g_lo.iter().zip(&row.g_hi) {
            zero += lo * 0.0 + hi * 0.0;
            valid &= lo <= hi;
        }
    }
    if valid && zero == 0.0 {
        return Ok(());
    }
    let name = match kind {
        RowKind::MmBarrier => "mm_barriers",
        _ => "mm_clfs",
    };
    for (i, row) in rows.iter().enumerate() {
        check_len("g_lo of an mm row", &row.g_lo, m)?;
        check_len("g_hi of an mm row", &row.g_hi, m)?;
        check_finite((name, "g_lo"), i, &row.g_lo)?;
        check_finite((name, "g_hi"), i, &row.g_hi)?;
        check_scalar((name, "rhs"), i, row.rhs)?;
        for (j, (&lo, &hi)) in row.g_lo.iter().zip(&row.g_hi).enumerate() {
            if lo > hi {
                return Err(RobustQpError::InvalidMmRow {
                    kind,
                    row: i,
                    input: j,
                    g_lo: lo,
                    g_hi: hi,
                });
            }
        }
    }
    Ok(())
}

pub(super) fn check_l_barrier(
    i: usize,
    row: &AffineRow,
    p: usize,
    m: usize,
) -> Result<(), RobustQpError> {
    check_len("phi of an l barrier row", &row.phi, p)?;
    check_len("rho of an l barrier row (p * m)", &row.rho, p * m)?;
    check_len("psi of an l barrier row", &row.psi, p)?;
    check_len("tau of an l barrier row", &row.tau, m)?;
    check_finite(("l_barriers", "phi"), i, &row.phi)?;
    check_finite(("l_barriers", "rho"), i, &row.rho)?;
    check_finite(("l_barriers", "psi"), i, &row.psi)?;
    check_finite(("l_barriers", "tau"), i, &row.tau)?;
    check_scalar(("l_barriers", "sigma"), i, row.sigma)
}

pub(super) fn check_l_clf(
    i: usize,
    row: &AffineClfRow,
    p: usize,
    m: usize,
) -> Result<(), RobustQpError> {
    check_len("phi of an l clf row", &row.phi, p)?;
    check_len("rho of an l clf row (p * m)", &row.rho, p * m)?;
    check_len("tau of an l clf row", &row.tau, m)?;
    check_finite(("l_clfs", "phi"), i, &row.phi)?;
    check_finite(("l_clfs", "rho"), i, &row.rho)?;
    check_finite(("l_clfs", "tau"), i, &row.tau)?;
    check_scalar(("l_clfs", "sigma"), i, row.sigma)?;
    check_scalar(("l_clfs", "rhs"), i, row.rhs)
}
