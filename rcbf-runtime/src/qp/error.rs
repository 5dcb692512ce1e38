//! [`RobustQpError`], the error of [`RobustQp`](super::RobustQp) and of
//! [`robust_l_value`](super::robust_l_value), and the names of rows it reports ([`RowKind`], [`RowRef`]).

use std::fmt;

use crate::dimension::DimensionError;

/// The kind of a row, for error and conflict reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RowKind {
    /// A row of the input set.
    InputSet,
    /// An MM barrier row.
    MmBarrier,
    /// An MM CLF row.
    MmClf,
    /// An L barrier row.
    LBarrier,
    /// An L CLF row.
    LClf,
}

impl fmt::Display for RowKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            RowKind::InputSet => "input-set row",
            RowKind::MmBarrier => "mm barrier row",
            RowKind::MmClf => "mm clf row",
            RowKind::LBarrier => "l barrier row",
            RowKind::LClf => "l clf row",
        })
    }
}

/// A row of the QP, for conflict reports: its kind and its index among the rows of that kind. For
/// [`RowKind::InputSet`] with a box, index `2 j` is the lower and `2 j + 1` the upper bound of input `j`; with a
/// polytope, the row of $A_U u \le b_U$.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RowRef {
    /// The kind of row.
    pub kind: RowKind,
    /// Its index among the rows of that kind.
    pub index: usize,
}

/// Errors of [`RobustQp`](super::RobustQp) and [`robust_l_value`](super::robust_l_value).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobustQpError {
    /// A slice, count or set dimension is wrong.
    #[error(transparent)]
    Dimension(#[from] DimensionError),
    /// An input value is NaN or infinite.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Which value, e.g. `l_barriers[0].rho[3]`.
        what: String,
    },
    /// An interval of the input box is not finite or has `lo > hi`.
    #[error("invalid box for input {input}: [{lo}, {hi}] (must be finite with lo <= hi)")]
    InvalidBox {
        /// Index of the input.
        input: usize,
        /// Lower bound given.
        lo: f64,
        /// Upper bound given.
        hi: f64,
    },
    /// An MM row has `g_lo[input] > g_hi[input]`.
    #[error("invalid {kind} {row}: g_lo[{input}] = {g_lo} > g_hi[{input}] = {g_hi}")]
    InvalidMmRow {
        /// MM barrier or MM CLF.
        kind: RowKind,
        /// Index of the row.
        row: usize,
        /// Index of the input.
        input: usize,
        /// `g_lo[input]`.
        g_lo: f64,
        /// `g_hi[input]`.
        g_hi: f64,
    },
    /// `h[row * m + col]` and `h[col * m + row]` differ by more than `1e-12` of the largest entry.
    #[error("objective matrix h is not symmetric at ({row}, {col})")]
    NotSymmetric {
        /// Row index.
        row: usize,
        /// Column index.
        col: usize,
    },
    /// The Cholesky factorisation of the scaled $H$ met a pivot below `1e-14` (relative).
    #[error("objective matrix h is not positive definite")]
    NotPositiveDefinite,
    /// The relaxation weight is not finite and positive.
    #[error("invalid relaxation weight {p} (must be finite and positive)")]
    InvalidRelax {
        /// The weight given.
        p: f64,
    },
    /// The rows and the input set have no common point (the dense solver found an infeasible subset, or
    /// Clarabel reported `PrimalInfeasible` or `AlmostPrimalInfeasible`; also without the row margins). The
    /// conflicting rows are in [`RobustQp::conflict`](super::RobustQp::conflict). With a relaxation, the
    /// barrier rows and the input set have no common point (checked by the dense path when it applies; see
    /// "Relaxation" in the documentation of [`crate::qp`]).
    #[error("robust qp is infeasible")]
    Infeasible,
    /// Clarabel ended with a status other than `Solved` (and not an infeasibility certificate), or refused the
    /// data, or the answer's relaxation $\delta$ is not finite (a CLF row beyond the range of `f64`); `status`
    /// is the status's `Debug` name, the setup/update error, or what was wrong.
    #[error("robust qp solver failed: {status}")]
    SolverFailed {
        /// Clarabel's status (or error) name.
        status: String,
    },
    /// [`QpSolver::Dense`](super::QpSolver::Dense) was selected but the dense solver cannot take this layout
    /// or step (too many variables or rows, or a polytopic $\Theta$ without enumerated vertices).
    #[error("the dense qp solver does not apply: {reason}")]
    DenseNotApplicable {
        /// Why.
        reason: &'static str,
    },
    /// The dense solver stopped without an answer (its iteration limit: rounding made it cycle).
    #[error("dense qp solver failed: {reason}")]
    DenseFailed {
        /// What happened.
        reason: &'static str,
    },
    /// The solver reported an optimum but the answer violates a row by more than the tolerance.
    #[error("robust qp answer violates {kind} {row} by {violation:e}")]
    Inaccurate {
        /// The kind of the violated row.
        kind: RowKind,
        /// Its index among the rows of that kind.
        row: usize,
        /// By how much (positive).
        violation: f64,
    },
}
