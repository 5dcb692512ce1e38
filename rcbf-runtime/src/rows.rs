//! The robust rows as the controller assembles them at a state, kept for inspection and handed to the QP as
//! borrowed views.

use crate::qp_robust::{LRowData, MmRow};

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
