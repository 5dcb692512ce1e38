//! One QP with robust rows of both kinds: mixed-monotone rows (rCBF-MM (5), rCLF-MM (14)/(17b)) and
//! robust-linear rows (rCBF-L (8), rCLF-L (16)) over Clarabel (docs/method.md, "The quadratic programs").
//!
//! [`RobustQp::solve`] returns
//! $$(u, \delta) = \arg\min_{u \in \mathcal U,\ \delta} \tfrac12 (u - k)^\top H (u - k) + p\,\delta^2$$
//! subject to
//! * MM barrier rows: $\min_{G \in [g_{lo}, g_{hi}]} G u \ge \mathrm{rhs}$;
//! * MM CLF rows: $\max_{G \in [g_{lo}, g_{hi}]} G u \le \mathrm{rhs} + \delta$;
//! * L barrier rows: $(\phi + \rho u)^\top \theta + \psi^\top \dot\theta + \sigma + \tau u \ge 0$ for all
//!   $\theta \in \Theta$, $\dot\theta \in \Theta_d$ (paper (7), (8));
//! * L CLF rows: $(\phi_V + \rho_V u)^\top \theta + \sigma_V + \tau_V u \le \mathrm{rhs} + \delta$ for all
//!   $\theta \in \Theta$ (paper (15), (16));
//!
//! where $\mathcal U$ is a finite box or a bounded [`Polytope`], $H$ is symmetric positive definite and $\delta$
//! (weight $p > 0$, [`RobustQpLayout::relax`]) enters only the CLF rows. Without `relax` there is no $\delta$
//! and the CLF rows are hard constraints.
//!
//! # Formulation
//! **CLF rows are barrier rows of the negated data.** $\max_G G u \le \mathrm{rhs} + \delta$ is
//! $\min_{G' \in [-g_{hi}, -g_{lo}]} G' u + \delta \ge -\mathrm{rhs}$, and the rCLF-L row is the rCBF-L row with
//! $(\phi, \rho, \tau) \to -(\phi_V, \rho_V, \tau_V)$ and constant $\mathrm{rhs} - \sigma_V + \delta$; its dual
//! ($P_\theta^\top \mu = \phi_V + \rho_V u$, $q_\theta^\top \mu + \sigma_V + \tau_V u \le \mathrm{rhs} + \delta$)
//! is exactly the rCLF-L (16) block, with the opposite sign of the barrier block. One code path builds both.
//!
//! **MM rows: split-free form** (docs/method.md, "Exact forms of the robust rows"): every MM row has its own
//! $t \in \mathbb R^m$,
//! $t_j \le g_{lo,j} u_j$, $t_j \le g_{hi,j} u_j$, $\sum_j t_j \ge \mathrm{rhs}$. It is exact (the largest
//! $\sum t$ is $\sum_j \min(g_{lo,j} u_j, g_{hi,j} u_j)$), keeps $P = H$ on $u$ only (strictly convex, no
//! regularisation $\varepsilon_P$ and no bias of $u$ as with the shared split $u = u^+ - u^-$, where $P$ is
//! singular along $u^+ = u^-$), needs no argument about minimal splits when MM, CLF and L rows are mixed, and
//! $u$ appears linearly in the L rows without an extra $S z = u$ coupling. The cost is $m$ extra variables per
//! MM row, negligible for the few inputs and rows of a safety filter. The bounds $t_j \ge -2$ (normalised
//! units, below) keep the feasible set bounded and cut no $u$.
//!
//! **L rows.** For a box $\Theta$ the box reduction (docs/method.md, "rCBF-L"): $t \in \mathbb R^p$,
//! $t_i \le \underline\theta_i c_i$, $t_i \le \overline\theta_i c_i$ with $c = \phi + \rho u$,
//! $\sum t + \sigma + \Psi_{min} + \tau u \ge 0$ (plus bounds $t_i \ge -(\text{largest } |\theta_i c_i|) - 1$).
//! For a general polytope $\Theta = \{P_\theta \theta \le q_\theta\}$ LP duality (8): a dual block
//! $\mu \ge 0$ of its own for every row (rows never share $\mu$, docs/method.md, "Corrections to the paper", item 10),
//! $P_\theta^\top \mu = -(\phi + \rho u)$ (`ZeroConeT` rows), $-q_\theta^\top \mu + \sigma + \Psi_{min} + \tau u
//! \ge 0$; strong duality makes it exact because $\Theta$ is nonempty and bounded ([`Polytope::new`] proves
//! both). The $\dot\theta$ part does not involve $u$ and is reduced exactly before the solve:
//! $\Psi_{min} = \min_{\dot\theta \in \Theta_d} \psi^\top \dot\theta$ — the closed form with outward rounding
//! for a box ([`Polytope::min_linear`]), the minimum over the vertices of $\Theta_d$ (enumerated once at
//! construction) for a polytope with at most [`MAX_VERTEX_DIM`] dimensions and [`MAX_VERTEX_COST`] row subsets,
//! and otherwise a small Clarabel LP per solve ([`Polytope::min_linear`]; accurate to about `1e-10` relative,
//! not rigorous). Rows of $P_\theta$ are normalised to largest entry 1; $\mu$ is scaled by the size of $c$.
//!
//! **Scaling** (as in [`crate::qp`]): $u = s \circ \tilde u$ with $s_j = \max(|\underline u_j|,
//! |\overline u_j|)$ of the bounding box of $\mathcal U$ (1 if 0), so $|\tilde u_j| \le 1$; the objective is
//! divided by $\max_j (S H S)_{jj}$; $\delta = d_s \tilde\delta$ with $d_s$ the largest normalisation of the CLF
//! rows, clamped so that the weight $2 p d_s^2 / c$ of $\tilde\delta^2$ stays within `1e-8..1e8` (see
//! "Relaxation" under "Guarantees" for the steps where that leaves the needed $\tilde\delta$ huge). Every robust
//! row is divided by its largest coefficient (in scaled units) and tightened by [`ROW_MARGIN`]; when the
//! tightened problem is infeasible the solve is repeated without the margin (the answer is verified either
//! way).
//!
//! Decision vector $z = [\tilde u\ (m);\ \tilde\delta\ (0/1);\ \text{aux of every row}]$; cones
//! `[ZeroConeT(equalities of polytopic L rows), NonnegativeConeT(everything else)]`. The sparsity pattern (every
//! entry that can be non-zero is explicit) and the solver are built once; each solve updates $P$, $q$, $A$, $b$
//! in place.
//!
//! # Solvers
//! [`QpSolver::Auto`] (the default) solves with the dense active-set solver of [`crate::dense`] whenever it
//! applies, and with Clarabel (the formulation above) otherwise; [`QpSolver::Dense`] and [`QpSolver::Clarabel`]
//! force one. The dense path (module `vertex`) writes each robust row as the linear rows of its vertices — an MM
//! row with $k$ uncertain entries of $L_g h$ as $2^k$ rows, an L row over a box as $2^{|K|}$ rows for the
//! parameters $K$ whose $\rho$ row is non-zero (the others are reduced in closed form), an L row over a polytope
//! as one row per vertex — exact, like the auxiliary-variable form, in only $m$ (+1 for $\delta$) variables. It
//! applies with at most [`DENSE_MAX_VARS`] variables, enumerated vertices for every polytopic $\Theta$ and at most
//! [`DENSE_MAX_ROWS`] rows in a step. Its rows are scaled and tightened like Clarabel's, its answer goes through
//! the same check, and a solve allocates nothing. An infeasible step leaves the conflicting rows in
//! [`RobustQp::conflict`] (the dense solver's Farkas certificate, also computed after a Clarabel solve), and
//! [`RobustQp::solve_max_margin`] gives the input that maximises the smallest normalised barrier margin (the
//! controllers' fallback). These two run only on infeasible steps and take up to [`DENSE_MAX_WIDE_ROWS`] rows
//! (the capacity is allocated at construction, as large as the layout can need): many more barriers than the
//! QP path itself, which hands steps beyond [`DENSE_MAX_ROWS`] rows to Clarabel. They need the dense path
//! to apply to the layout ([`DENSE_MAX_VARS`] variables, vertices for every polytopic $\Theta$).
//!
//! # Guarantees
//! Every Clarabel status other than `Solved` is an error (after one retry at Clarabel's default tolerances, as
//! in [`crate::qp`]). A returned $u$ lies in $\mathcal U$ (box: clamped; polytope: checked within
//! [`VERIFY_TOL`]) and every row has been re-checked in plain `f64`: MM rows by the interval product; L rows by
//! the exact robust extremum over $\Theta$ — closed form for a box, minimum over the stored vertices for a
//! polytope — plus $\Psi_{min}$. The tolerance is [`VERIFY_TOL`] times $\max(1, \text{sum of the absolute
//! values of the terms})$. L rows with a polytope $\Theta$ too large for vertex enumeration are not re-checked;
//! their margin is reported as NaN.
//!
//! **Relaxation.** With [`RobustQpLayout::relax`] the CLF rows hold for a large enough $\delta$, so a step is
//! infeasible only if the barrier rows and $\mathcal U$ are. When the clamp of $d_s$ leaves the needed
//! $\tilde\delta$ huge, or $p$ dwarfs the cost, a solver can lose the $\delta$ direction and report the step
//! infeasible. Such a report is therefore checked: the barrier rows alone are solved (dense path, when it
//! applies; if they are infeasible the step is, with their conflict set); at their optimum $u_0$, with the
//! $\delta_0$ the CLF rows need there, $\delta^* \le \bar\delta = (\delta_0^2 + \tfrac12 (u_0 - k)^\top H (u_0 -
//! k) / p)^{1/2}$, and the step is solved again with $d_s = \bar\delta$, unclamped (the dense solver unless
//! [`QpSolver::Clarabel`], then Clarabel unless [`QpSolver::Dense`]; Clarabel's objective is divided by the
//! weight of $\tilde\delta^2$ when it exceeds `2e8`). Without the dense path $\bar\delta$ is the largest
//! $\delta$ the CLF rows can ask for over the bounding box of $\mathcal U$. The answer is verified as always; if
//! the re-solve fails although the barrier rows are feasible, the error is [`RobustQpError::DenseFailed`] or
//! [`RobustQpError::SolverFailed`], never `Infeasible`. Feasible steps never take this path.

// The assembly and verification loops index several parallel slices (data, scales, rows) by the same input or
// parameter index; index loops read more clearly than zips there.
#![allow(clippy::needless_range_loop)]

use std::fmt;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use rcbf_interval::Interval;

use crate::dense::{DenseError, DenseStatus};
use crate::polytope::Polytope;

mod vertex;
use vertex::{DensePath, MARGIN_REF_CLAMP, MARGIN_REG};
pub use vertex::{
    MAX_ROWS as DENSE_MAX_ROWS, MAX_VARS as DENSE_MAX_VARS, MAX_WIDE_ROWS as DENSE_MAX_WIDE_ROWS,
};

/// One rCBF-MM (or rCLF-MM) row: $\min_{G \in [g_{lo}, g_{hi}]} G u \ge \mathrm{rhs}$ (the box is
/// componentwise), as a view of the controller's buffers.
#[derive(Clone, Copy, Debug)]
pub struct MmRow<'a> {
    /// Lower corner of the box of row vectors $G$ (length $m$).
    pub g_lo: &'a [f64],
    /// Upper corner of the box of row vectors $G$ (length $m$, `g_lo[j] <= g_hi[j]`).
    pub g_hi: &'a [f64],
    /// Right-hand side.
    pub rhs: f64,
}

/// Which solver a [`RobustQp`] uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum QpSolver {
    /// The dense active-set solver ([`crate::dense`]) whenever it applies to the step (see the module
    /// documentation, "Solvers"), Clarabel otherwise.
    #[default]
    Auto,
    /// Only the dense solver: a step it cannot take is an error ([`RobustQpError::DenseNotApplicable`]).
    Dense,
    /// Only Clarabel (the dense solver still computes the conflict set of an infeasible step when it applies).
    Clarabel,
}

impl fmt::Display for QpSolver {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            QpSolver::Auto => "auto",
            QpSolver::Dense => "dense",
            QpSolver::Clarabel => "clarabel",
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

/// Margin (normalised units: the row divided by its largest coefficient in scaled units) by which every robust
/// row is tightened, so that an answer within Clarabel's feasibility tolerance still satisfies the untightened
/// row. Dropped when the tightened problem is infeasible.
pub const ROW_MARGIN: f64 = 1e-9;

/// Clarabel's duality-gap and feasibility tolerance (absolute and relative) of the first attempt. Tighter than
/// Clarabel's `1e-8` for the reasons given at [`crate::qp::TOL_GAP`]; the feasibility tolerance is tightened as
/// well because the equality rows of polytopic L rows enter the robust margin through $\mu$.
pub const TOL: f64 = 1e-10;

/// Clarabel's default tolerances, used for one retry when [`TOL`] cannot be reached.
pub const TOL_RETRY: f64 = 1e-8;

/// Relative tolerance of the final `f64` check of every row (see the module documentation).
pub const VERIFY_TOL: f64 = 1e-9;

/// Largest dimension of a polytope $\Theta$ or $\Theta_d$ whose vertices are enumerated at construction.
pub const MAX_VERTEX_DIM: usize = 8;

/// Largest number of row subsets ([`Polytope::vertex_enumeration_cost`]) examined at construction.
pub const MAX_VERTEX_COST: u64 = 200_000;

/// Bound (normalised units) of the auxiliary variables of MM rows: $t_j \ge -$ `MM_T_BOUND`; the tight value
/// is at least $-1$ because $|\tilde u_j| \le 1$ and the row is divided by its largest coefficient.
const MM_T_BOUND: f64 = 2.0;

/// The input set $\mathcal U$.
#[derive(Clone, Debug, PartialEq)]
pub enum InputSet {
    /// A finite box, one interval per input.
    Box(Vec<Interval>),
    /// A bounded polytope $\{A_U u \le b_U\}$ of dimension `n_input`.
    Polytope(Polytope),
}

/// Number and kind of rows and the sets of a [`RobustQp`]; fixed for the life of the QP.
#[derive(Clone, Debug)]
pub struct RobustQpLayout {
    /// Number of inputs $m \ge 1$.
    pub n_input: usize,
    /// The input set $\mathcal U$.
    pub input_set: InputSet,
    /// Number of MM barrier rows.
    pub mm_barriers: usize,
    /// Number of MM CLF rows.
    pub mm_clfs: usize,
    /// One `(Theta, Theta_d)` per L barrier row (both of dimension $p$ of that row).
    pub l_barriers: Vec<(Polytope, Polytope)>,
    /// One $\Theta$ per L CLF row.
    pub l_clfs: Vec<Polytope>,
    /// `Some(p)`: the relaxation $\delta$ with weight $p > 0$ in the CLF rows; `None`: hard CLF rows.
    pub relax: Option<f64>,
}

/// Data of an rCBF-L row (paper (7)): for all $\theta \in \Theta$, $\dot\theta \in \Theta_d$:
/// $(\phi + \rho u)^\top \theta + \psi^\top \dot\theta + \sigma + \tau u \ge 0$.
#[derive(Clone, Copy, Debug)]
pub struct LRowData<'a> {
    /// $\phi \in \mathbb R^p$.
    pub phi: &'a [f64],
    /// $\rho \in \mathbb R^{p \times m}$, row-major.
    pub rho: &'a [f64],
    /// $\psi \in \mathbb R^p$.
    pub psi: &'a [f64],
    /// $\sigma$.
    pub sigma: f64,
    /// $\tau \in \mathbb R^m$.
    pub tau: &'a [f64],
}

/// Data of an rCLF-L row (paper (15), (16)): for all $\theta \in \Theta$:
/// $(\phi_V + \rho_V u)^\top \theta + \sigma_V + \tau_V u \le \mathrm{rhs} + \delta$.
#[derive(Clone, Copy, Debug)]
pub struct LClfData<'a> {
    /// $\phi_V \in \mathbb R^p$.
    pub phi: &'a [f64],
    /// $\rho_V \in \mathbb R^{p \times m}$, row-major.
    pub rho: &'a [f64],
    /// $\sigma_V$.
    pub sigma: f64,
    /// $\tau_V \in \mathbb R^m$.
    pub tau: &'a [f64],
    /// Right-hand side (e.g. $-\alpha_3(V)$).
    pub rhs: f64,
}

/// The kind of a row, for error reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RowKind {
    /// A row of the input polytope.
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

/// Errors of [`RobustQp`] and [`robust_l_value`].
#[derive(Debug, Clone, PartialEq)]
pub enum RobustQpError {
    /// A slice, count or set dimension is wrong.
    Dimension {
        /// Which argument.
        what: &'static str,
        /// The required length.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// An input value is NaN or infinite.
    NonFinite {
        /// Which value, e.g. `l_barriers[0].rho[3]`.
        what: String,
    },
    /// An interval of the input box is not finite or has `lo > hi`.
    InvalidBox {
        /// Index of the input.
        input: usize,
        /// Lower bound given.
        lo: f64,
        /// Upper bound given.
        hi: f64,
    },
    /// An MM row has `g_lo[input] > g_hi[input]`.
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
    NotSymmetric {
        /// Row index.
        row: usize,
        /// Column index.
        col: usize,
    },
    /// The Cholesky factorisation of the scaled $H$ met a pivot below `1e-14` (relative).
    NotPositiveDefinite,
    /// The relaxation weight is not finite and positive.
    InvalidRelax {
        /// The weight given.
        p: f64,
    },
    /// The rows and the input set have no common point (the dense solver found an infeasible subset, or
    /// Clarabel reported `PrimalInfeasible` or `AlmostPrimalInfeasible`; also without the row margins). The
    /// conflicting rows are in [`RobustQp::conflict`]. With a relaxation, the barrier rows and the input set
    /// have no common point (checked by the dense path when it applies; see "Relaxation" in the module
    /// documentation).
    Infeasible,
    /// Clarabel ended with a status other than `Solved` (and not an infeasibility certificate), or refused the
    /// data, or the answer's relaxation $\delta$ is not finite (a CLF row beyond the range of `f64`); `status`
    /// is the status's `Debug` name, the setup/update error, or what was wrong.
    SolverFailed {
        /// Clarabel's status (or error) name.
        status: String,
    },
    /// [`QpSolver::Dense`] was selected but the dense solver cannot take this layout or step (too many
    /// variables or rows, or a polytopic $\Theta$ without enumerated vertices).
    DenseNotApplicable {
        /// Why.
        reason: &'static str,
    },
    /// The dense solver stopped without an answer (its iteration limit: rounding made it cycle).
    DenseFailed {
        /// What happened.
        reason: &'static str,
    },
    /// The solver reported an optimum but the answer violates a row by more than the tolerance.
    Inaccurate {
        /// The kind of the violated row.
        kind: RowKind,
        /// Its index among the rows of that kind.
        row: usize,
        /// By how much (positive).
        violation: f64,
    },
}

impl fmt::Display for RobustQpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RobustQpError::Dimension {
                what,
                expected,
                found,
            } => write!(
                f,
                "wrong length of {what}: expected {expected}, found {found}"
            ),
            RobustQpError::NonFinite { what } => write!(f, "non-finite value in {what}"),
            RobustQpError::InvalidBox { input, lo, hi } => write!(
                f,
                "invalid box for input {input}: [{lo}, {hi}] (must be finite with lo <= hi)"
            ),
            RobustQpError::InvalidMmRow {
                kind,
                row,
                input,
                g_lo,
                g_hi,
            } => write!(
                f,
                "invalid {kind} {row}: g_lo[{input}] = {g_lo} > g_hi[{input}] = {g_hi}"
            ),
            RobustQpError::NotSymmetric { row, col } => {
                write!(f, "objective matrix h is not symmetric at ({row}, {col})")
            }
            RobustQpError::NotPositiveDefinite => {
                write!(f, "objective matrix h is not positive definite")
            }
            RobustQpError::InvalidRelax { p } => write!(
                f,
                "invalid relaxation weight {p} (must be finite and positive)"
            ),
            RobustQpError::Infeasible => write!(f, "robust qp is infeasible"),
            RobustQpError::DenseNotApplicable { reason } => {
                write!(f, "the dense qp solver does not apply: {reason}")
            }
            RobustQpError::DenseFailed { reason } => write!(f, "dense qp solver failed: {reason}"),
            RobustQpError::SolverFailed { status } => {
                write!(f, "robust qp solver failed: {status}")
            }
            RobustQpError::Inaccurate {
                kind,
                row,
                violation,
            } => write!(f, "robust qp answer violates {kind} {row} by {violation:e}"),
        }
    }
}

impl std::error::Error for RobustQpError {}

/// The answer of [`RobustQp::solve`]: the input, the relaxation and the verified margin of every row
/// (`>= -tolerance`; NaN for an L row that cannot be re-checked, see the module documentation).
#[derive(Clone, Copy, Debug)]
pub struct RobustSolution<'a> {
    /// The input $u$.
    pub u: &'a [f64],
    /// The relaxation $\delta \ge 0$ (0 without [`RobustQpLayout::relax`]).
    pub delta: f64,
    /// $\min_G G u - \mathrm{rhs}$ per MM barrier row.
    pub mm_barrier_margins: &'a [f64],
    /// $\mathrm{rhs} + \delta - \max_G G u$ per MM CLF row.
    pub mm_clf_margins: &'a [f64],
    /// $\min_{\theta, \dot\theta} [\dots]$ of (7) per L barrier row.
    pub l_barrier_margins: &'a [f64],
    /// $\mathrm{rhs} + \delta - \max_\theta [\dots]$ of (15) per L CLF row.
    pub l_clf_margins: &'a [f64],
    /// The solver that produced the answer ([`QpSolver::Dense`] or [`QpSolver::Clarabel`]).
    pub solver: QpSolver,
}

/// The answer of [`RobustQp::solve_max_margin`].
#[derive(Clone, Copy, Debug)]
pub struct MaxMarginSolution<'a> {
    /// The input $u \in \mathcal U$.
    pub u: &'a [f64],
    /// The smallest normalised margin $t$ over the barrier rows at `u` (negative: no input satisfies every
    /// row; see [`RobustQp::solve_max_margin`]): the solver's value, lowered to the smallest verified margin of
    /// a row divided by its largest coefficient where that is smaller.
    pub t: f64,
    /// The verified margin of every MM barrier row at `u`, in the rows' own units (may be negative).
    pub mm_barrier_margins: &'a [f64],
    /// The verified margin of every L barrier row at `u` (may be negative).
    pub l_barrier_margins: &'a [f64],
}

// ----------------------------------------------------------------------------------------------------------
// Sets as the QP uses them.

#[derive(Debug)]
enum SetForm {
    Box {
        lo: Vec<f64>,
        hi: Vec<f64>,
    },
    Poly {
        r: usize,
        /// Rows normalised to largest absolute entry 1 (row-major, `r x p`).
        an: Vec<f64>,
        qn: Vec<f64>,
        qmax: f64,
    },
}

/// $\Theta$ of an L row.
#[derive(Debug)]
struct LSet {
    p: usize,
    form: SetForm,
    /// $\max(|lo_i|, |hi_i|)$ of the bounding box.
    mag: Vec<f64>,
    /// Vertices (polytopes only, when small enough).
    vertices: Option<Vec<Vec<f64>>>,
}

fn small_vertices(set: &Polytope) -> Option<Vec<Vec<f64>>> {
    (set.dim() <= MAX_VERTEX_DIM && set.vertex_enumeration_cost() <= MAX_VERTEX_COST)
        .then(|| set.vertices())
}

fn box_mag(set: &Polytope) -> Vec<f64> {
    set.bounding_box()
        .iter()
        .map(|iv| iv.lo.abs().max(iv.hi.abs()))
        .collect()
}

impl LSet {
    fn new(set: &Polytope) -> LSet {
        let p = set.dim();
        let form = match set.is_box() {
            Some(bx) => SetForm::Box {
                lo: bx.iter().map(|iv| iv.lo).collect(),
                hi: bx.iter().map(|iv| iv.hi).collect(),
            },
            None => {
                let mut an = set.a().to_vec();
                let mut qn = set.b().to_vec();
                for (row, q) in an.chunks_exact_mut(p).zip(qn.iter_mut()) {
                    let m = row.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                    if m > 0.0 {
                        row.iter_mut().for_each(|v| *v /= m);
                        *q /= m;
                    }
                }
                let qmax = qn.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                SetForm::Poly {
                    r: set.rows(),
                    an,
                    qn,
                    qmax,
                }
            }
        };
        let vertices = match form {
            SetForm::Box { .. } => None,
            SetForm::Poly { .. } => small_vertices(set),
        };
        LSet {
            p,
            form,
            mag: box_mag(set),
            vertices,
        }
    }

    fn n_aux(&self) -> usize {
        match &self.form {
            SetForm::Box { .. } => self.p,
            SetForm::Poly { r, .. } => *r,
        }
    }

    fn n_eq(&self) -> usize {
        match &self.form {
            SetForm::Box { .. } => 0,
            SetForm::Poly { .. } => self.p,
        }
    }

    fn n_ineq(&self) -> usize {
        match &self.form {
            SetForm::Box { .. } => 3 * self.p + 1,
            SetForm::Poly { r, .. } => 1 + r,
        }
    }

    /// Exact $\min_{\theta \in \Theta} c^\top \theta$ (closed form or vertices); `None` without vertices.
    fn min_dot(&self, c: &[f64]) -> Option<f64> {
        match &self.form {
            SetForm::Box { lo, hi } => Some(
                c.iter()
                    .zip(lo.iter().zip(hi))
                    .map(|(c, (l, h))| (c * l).min(c * h))
                    .sum(),
            ),
            SetForm::Poly { .. } => self.vertices.as_ref().map(|vs| {
                vs.iter()
                    .map(|v| v.iter().zip(c).map(|(a, b)| a * b).sum::<f64>())
                    .fold(f64::INFINITY, f64::min)
            }),
        }
    }
}

/// $\Theta_d$ of an L barrier row.
#[derive(Debug)]
struct DotSet {
    set: Polytope,
    vertices: Option<Vec<Vec<f64>>>,
    mag: Vec<f64>,
}

impl DotSet {
    fn new(set: &Polytope) -> DotSet {
        DotSet {
            vertices: if set.is_box().is_some() {
                None
            } else {
                small_vertices(set)
            },
            mag: box_mag(set),
            set: set.clone(),
        }
    }

    /// $\Psi_{min} = \min_{\dot\theta \in \Theta_d} \psi^\top \dot\theta$ (see the module documentation).
    fn psi_min(&self, psi: &[f64]) -> Result<f64, RobustQpError> {
        if self.set.is_box().is_none() {
            if let Some(vs) = &self.vertices {
                return Ok(vs
                    .iter()
                    .map(|v| v.iter().zip(psi).map(|(a, b)| a * b).sum::<f64>())
                    .fold(f64::INFINITY, f64::min));
            }
        }
        self.set
            .min_linear(psi)
            .map_err(|e| RobustQpError::SolverFailed {
                status: format!("theta_d lp: {e}"),
            })
    }
}

// ----------------------------------------------------------------------------------------------------------
// Assembly: one code path emits the pattern (at construction, with placeholder data) and the values.

/// Collects `(row, col, value)` triplets and `b`. With `u_fixed`, $\tilde u$ is data and its terms go to `b`.
struct Emit<'a> {
    trip: &'a mut Vec<(usize, usize, f64)>,
    b: &'a mut [f64],
    u_fixed: Option<&'a [f64]>,
}

impl Emit<'_> {
    fn u(&mut self, row: usize, j: usize, v: f64) {
        match self.u_fixed {
            Some(uf) => self.b[row] -= v * uf[j],
            None => self.trip.push((row, j, v)),
        }
    }
    fn x(&mut self, row: usize, col: usize, v: f64) {
        self.trip.push((row, col, v));
    }
    fn rhs(&mut self, row: usize, v: f64) {
        self.b[row] += v;
    }
}

/// Where a row's block lives: first auxiliary column, first equality row, first inequality row (global), and
/// the column of $\tilde\delta$ (with $d_s$) and of $\omega$ (only in [`robust_l_value`]).
#[derive(Clone, Copy, Debug)]
struct Pos {
    col: usize,
    eq: usize,
    ineq: usize,
    delta: Option<(usize, f64)>,
    omega: Option<usize>,
}

/// An MM row in barrier form: $\min_{G \in [g'_{lo}, g'_{hi}]} G u \ge \mathrm{rhs}'$, with
/// $(g', \mathrm{rhs}') = (g, \mathrm{rhs})$ for a barrier (`sign = 1`) and $([-g_{hi}, -g_{lo}], -\mathrm{rhs})$
/// for a CLF (`sign = -1`).
fn mm_norm(s: &[f64], row: &MmRow<'_>) -> f64 {
    let n = (0..s.len()).fold(0.0f64, |a, j| {
        a.max(row.g_lo[j].abs().max(row.g_hi[j].abs()) * s[j])
    });
    if n > 0.0 {
        n
    } else {
        1.0
    }
}

fn fill_mm(e: &mut Emit<'_>, s: &[f64], row: &MmRow<'_>, sign: f64, pos: Pos, margin: f64) {
    let m = s.len();
    let n = mm_norm(s, row);
    let r0 = pos.ineq;
    for j in 0..m {
        let (gl, gh) = if sign > 0.0 {
            (row.g_lo[j], row.g_hi[j])
        } else {
            (-row.g_hi[j], -row.g_lo[j])
        };
        e.x(r0 + j, pos.col + j, 1.0);
        e.u(r0 + j, j, -gl * s[j] / n);
        e.x(r0 + m + j, pos.col + j, 1.0);
        e.u(r0 + m + j, j, -gh * s[j] / n);
        e.x(r0 + 2 * m, pos.col + j, -1.0);
        e.x(r0 + 2 * m + 1 + j, pos.col + j, -1.0);
        e.rhs(r0 + 2 * m + 1 + j, MM_T_BOUND);
    }
    if let Some((dc, ds)) = pos.delta {
        e.x(r0 + 2 * m, dc, -ds / n);
    }
    if let Some(oc) = pos.omega {
        e.x(r0 + 2 * m, oc, 1.0);
    }
    e.rhs(r0 + 2 * m, -sign * row.rhs / n - margin);
}

/// An L row in barrier form: $\min_{\theta \in \Theta} c'^\top\theta + \tau' u + K \ge 0$ with
/// $c' = \mathrm{sign}\,(\phi + \rho u)$, $\tau' = \mathrm{sign}\,\tau$.
#[derive(Clone, Copy)]
struct LGen<'a> {
    phi: &'a [f64],
    rho: &'a [f64],
    tau: &'a [f64],
    sign: f64,
    k: f64,
}

/// The normalisations of an L row: `(n_c, n_s)`; `n_c` = largest $|\phi_i| + \sum_j |\rho_{ij}| s_j$ (scale of
/// $c$; box form: times the largest $|\theta_i|$ of that component), `n_s` of the sum row.
fn l_norms(set: &LSet, s: &[f64], d: &LGen<'_>) -> (f64, f64) {
    let m = s.len();
    let cm = |i: usize| d.phi[i].abs() + (0..m).map(|j| d.rho[i * m + j].abs() * s[j]).sum::<f64>();
    let tmax = (0..m).fold(0.0f64, |a, j| a.max(d.tau[j].abs() * s[j]));
    let nz = |v: f64| if v > 0.0 { v } else { 1.0 };
    match &set.form {
        SetForm::Box { .. } => {
            let n = (0..set.p).fold(tmax, |a, i| a.max(set.mag[i] * cm(i)));
            let n = nz(n);
            (n, n)
        }
        SetForm::Poly { qmax, .. } => {
            let nc = nz((0..set.p).fold(0.0f64, |a, i| a.max(cm(i))));
            (nc, nz((nc * qmax).max(tmax)))
        }
    }
}

fn fill_l(e: &mut Emit<'_>, set: &LSet, s: &[f64], d: &LGen<'_>, pos: Pos, margin: f64) -> f64 {
    let (m, p) = (s.len(), set.p);
    let (nc, ns) = l_norms(set, s, d);
    let sg = d.sign;
    match &set.form {
        SetForm::Box { lo, hi } => {
            let n = ns;
            let r0 = pos.ineq;
            for i in 0..p {
                for (r, th) in [(r0 + i, lo[i]), (r0 + p + i, hi[i])] {
                    e.x(r, pos.col + i, 1.0);
                    for j in 0..m {
                        e.u(r, j, -th * sg * d.rho[i * m + j] * s[j] / n);
                    }
                    e.rhs(r, th * sg * d.phi[i] / n);
                }
                e.x(r0 + 2 * p, pos.col + i, -1.0);
                let cm =
                    d.phi[i].abs() + (0..m).map(|j| d.rho[i * m + j].abs() * s[j]).sum::<f64>();
                e.x(r0 + 2 * p + 1 + i, pos.col + i, -1.0);
                e.rhs(r0 + 2 * p + 1 + i, set.mag[i] * cm / n + 1.0);
            }
            let rs = r0 + 2 * p;
            for j in 0..m {
                e.u(rs, j, -sg * d.tau[j] * s[j] / n);
            }
            if let Some((dc, ds)) = pos.delta {
                e.x(rs, dc, -ds / n);
            }
            if let Some(oc) = pos.omega {
                e.x(rs, oc, 1.0);
            }
            e.rhs(rs, d.k / n - margin);
        }
        SetForm::Poly { r, an, qn, .. } => {
            let r = *r;
            for i in 0..p {
                let row = pos.eq + i;
                for k in 0..r {
                    let a = an[k * p + i];
                    if a != 0.0 {
                        e.x(row, pos.col + k, a);
                    }
                }
                for j in 0..m {
                    e.u(row, j, sg * d.rho[i * m + j] * s[j] / nc);
                }
                e.rhs(row, -sg * d.phi[i] / nc);
            }
            let rs = pos.ineq;
            for (k, &q) in qn.iter().enumerate() {
                e.x(rs, pos.col + k, nc / ns * q);
                e.x(rs + 1 + k, pos.col + k, -1.0);
            }
            for j in 0..m {
                e.u(rs, j, -sg * d.tau[j] * s[j] / ns);
            }
            if let Some((dc, ds)) = pos.delta {
                e.x(rs, dc, -ds / ns);
            }
            if let Some(oc) = pos.omega {
                e.x(rs, oc, 1.0);
            }
            e.rhs(rs, d.k / ns - margin);
        }
    }
    ns
}

/// Builds the CSC pattern of `trip` (no duplicates) and the map triplet index -> position in `nzval`.
fn build_csc(
    n_rows: usize,
    n_cols: usize,
    trip: &[(usize, usize, f64)],
) -> (CscMatrix<f64>, Vec<usize>) {
    let mut order: Vec<usize> = (0..trip.len()).collect();
    order.sort_by_key(|&k| (trip[k].1, trip[k].0));
    let mut colptr = vec![0usize; n_cols + 1];
    let mut rowval = Vec::with_capacity(trip.len());
    let mut nzval = Vec::with_capacity(trip.len());
    let mut perm = vec![0usize; trip.len()];
    for (pos, &k) in order.iter().enumerate() {
        let (r, c, v) = trip[k];
        assert!(
            pos == 0 || (trip[order[pos - 1]].1, trip[order[pos - 1]].0) != (c, r),
            "internal error: duplicate matrix entry ({r}, {c})"
        );
        colptr[c + 1] += 1;
        rowval.push(r);
        nzval.push(v);
        perm[k] = pos;
    }
    for c in 0..n_cols {
        colptr[c + 1] += colptr[c];
    }
    (CscMatrix::new(n_rows, n_cols, colptr, rowval, nzval), perm)
}

fn settings(tol: f64) -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .build()
        .expect("constant Clarabel settings are valid")
}

fn setup_error(e: impl fmt::Display) -> RobustQpError {
    RobustQpError::SolverFailed {
        status: e.to_string(),
    }
}

/// Solves once at [`TOL`] and, unless `Solved` or infeasible, once more at [`TOL_RETRY`]; returns the
/// iteration count.
fn solve_with_retry(solver: &mut DefaultSolver<f64>) -> Result<u32, RobustQpError> {
    solver.solve();
    let mut it = solver.solution.iterations;
    if !matches!(
        solver.solution.status,
        SolverStatus::Solved
            | SolverStatus::PrimalInfeasible
            | SolverStatus::AlmostPrimalInfeasible
    ) {
        solver
            .update_settings(settings(TOL_RETRY))
            .map_err(setup_error)?;
        solver.solve();
        it += solver.solution.iterations;
        solver.update_settings(settings(TOL)).map_err(setup_error)?;
    }
    Ok(it)
}

// ----------------------------------------------------------------------------------------------------------
// Validation helpers.

fn check_len(what: &'static str, v: &[f64], n: usize) -> Result<(), RobustQpError> {
    if v.len() == n {
        Ok(())
    } else {
        Err(RobustQpError::Dimension {
            what,
            expected: n,
            found: v.len(),
        })
    }
}

/// `what` is `(collection, field)`, e.g. `("mm_barriers", "g_lo")`; the message is formatted only on error.
fn check_finite(what: (&str, &str), i: usize, v: &[f64]) -> Result<(), RobustQpError> {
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

fn check_mm(kind: RowKind, rows: &[MmRow<'_>], m: usize) -> Result<(), RobustQpError> {
    let name = match kind {
        RowKind::MmBarrier => "mm_barriers",
        _ => "mm_clfs",
    };
    for (i, row) in rows.iter().enumerate() {
        check_len("g_lo of an mm row", row.g_lo, m)?;
        check_len("g_hi of an mm row", row.g_hi, m)?;
        check_finite((name, "g_lo"), i, row.g_lo)?;
        check_finite((name, "g_hi"), i, row.g_hi)?;
        check_scalar((name, "rhs"), i, row.rhs)?;
        for j in 0..m {
            if row.g_lo[j] > row.g_hi[j] {
                return Err(RobustQpError::InvalidMmRow {
                    kind,
                    row: i,
                    input: j,
                    g_lo: row.g_lo[j],
                    g_hi: row.g_hi[j],
                });
            }
        }
    }
    Ok(())
}

fn check_l_barrier(i: usize, row: &LRowData<'_>, p: usize, m: usize) -> Result<(), RobustQpError> {
    check_len("phi of an l barrier row", row.phi, p)?;
    check_len("rho of an l barrier row (p * m)", row.rho, p * m)?;
    check_len("psi of an l barrier row", row.psi, p)?;
    check_len("tau of an l barrier row", row.tau, m)?;
    check_finite(("l_barriers", "phi"), i, row.phi)?;
    check_finite(("l_barriers", "rho"), i, row.rho)?;
    check_finite(("l_barriers", "psi"), i, row.psi)?;
    check_finite(("l_barriers", "tau"), i, row.tau)?;
    check_scalar(("l_barriers", "sigma"), i, row.sigma)
}

fn check_l_clf(i: usize, row: &LClfData<'_>, p: usize, m: usize) -> Result<(), RobustQpError> {
    check_len("phi of an l clf row", row.phi, p)?;
    check_len("rho of an l clf row (p * m)", row.rho, p * m)?;
    check_len("tau of an l clf row", row.tau, m)?;
    check_finite(("l_clfs", "phi"), i, row.phi)?;
    check_finite(("l_clfs", "rho"), i, row.rho)?;
    check_finite(("l_clfs", "tau"), i, row.tau)?;
    check_scalar(("l_clfs", "sigma"), i, row.sigma)?;
    check_scalar(("l_clfs", "rhs"), i, row.rhs)
}

// ----------------------------------------------------------------------------------------------------------
// The QP.

/// The fixed structure of a [`RobustQp`].
#[derive(Debug)]
struct Structure {
    m: usize,
    input: InputSet,
    /// Input box (box input set) for clamping.
    lo: Vec<f64>,
    hi: Vec<f64>,
    s: Vec<f64>,
    n_mm_b: usize,
    n_mm_c: usize,
    /// Theta of the L barrier rows, then of the L CLF rows.
    lsets: Vec<LSet>,
    dsets: Vec<DotSet>,
    relax: Option<f64>,
    /// Block positions: MM barriers, MM CLFs, L barriers, L CLFs.
    pos: Vec<Pos>,
    n_var: usize,
    n_eq: usize,
    n_con: usize,
}

impl Structure {
    fn delta_col(&self) -> Option<usize> {
        self.relax.map(|_| self.m)
    }

    /// Emits every row; `ds` is the scale of $\delta$ and `psi` the $\Psi_{min}$ of each L barrier row.
    #[allow(clippy::too_many_arguments)]
    fn fill(
        &self,
        e: &mut Emit<'_>,
        mm_b: &[MmRow<'_>],
        mm_c: &[MmRow<'_>],
        l_b: &[LRowData<'_>],
        l_c: &[LClfData<'_>],
        psi: &[f64],
        ds: f64,
        margin: f64,
    ) {
        let m = self.m;
        let base = self.n_eq;
        match &self.input {
            InputSet::Box(_) => {
                for j in 0..m {
                    e.u(base + j, j, 1.0);
                    e.rhs(base + j, self.hi[j] / self.s[j]);
                    e.u(base + m + j, j, -1.0);
                    e.rhs(base + m + j, -self.lo[j] / self.s[j]);
                }
            }
            InputSet::Polytope(poly) => {
                for (k, (row, &bk)) in poly.a().chunks_exact(m).zip(poly.b()).enumerate() {
                    let n = (0..m).fold(0.0f64, |a, j| a.max((row[j] * self.s[j]).abs()));
                    let n = if n > 0.0 { n } else { 1.0 };
                    for j in 0..m {
                        if row[j] != 0.0 {
                            e.u(base + k, j, row[j] * self.s[j] / n);
                        }
                    }
                    e.rhs(base + k, bk / n);
                }
            }
        }
        let with_delta = |p: Pos| Pos {
            delta: self.delta_col().map(|c| (c, ds)),
            ..p
        };
        let mut b = 0;
        for row in mm_b {
            fill_mm(e, &self.s, row, 1.0, self.pos[b], margin);
            b += 1;
        }
        for row in mm_c {
            fill_mm(e, &self.s, row, -1.0, with_delta(self.pos[b]), margin);
            b += 1;
        }
        for (i, row) in l_b.iter().enumerate() {
            let g = LGen {
                phi: row.phi,
                rho: row.rho,
                tau: row.tau,
                sign: 1.0,
                k: row.sigma + psi[i],
            };
            fill_l(e, &self.lsets[i], &self.s, &g, self.pos[b], margin);
            b += 1;
        }
        for (i, row) in l_c.iter().enumerate() {
            let g = LGen {
                phi: row.phi,
                rho: row.rho,
                tau: row.tau,
                sign: -1.0,
                k: row.rhs - row.sigma,
            };
            let set = &self.lsets[self.dsets.len() + i];
            fill_l(e, set, &self.s, &g, with_delta(self.pos[b]), margin);
            b += 1;
        }
    }

    /// The largest $\delta$ the CLF rows can ask for over the bounding box of $\mathcal U$ (and $\Theta$): for
    /// each row the largest value of its left-hand side there less its right-hand side (0 or more).
    fn delta_bound(&self, mm_c: &[MmRow<'_>], l_c: &[LClfData<'_>]) -> f64 {
        let (m, s) = (self.m, &self.s);
        let mut bound = 0.0f64;
        for row in mm_c {
            let lhs: f64 = (0..m)
                .map(|j| row.g_lo[j].abs().max(row.g_hi[j].abs()) * s[j])
                .sum();
            bound = bound.max(lhs - row.rhs);
        }
        for (i, row) in l_c.iter().enumerate() {
            let set = &self.lsets[self.dsets.len() + i];
            let mut lhs = row.sigma;
            for ip in 0..set.p {
                let c = row.phi[ip].abs()
                    + (0..m)
                        .map(|j| row.rho[ip * m + j].abs() * s[j])
                        .sum::<f64>();
                lhs += set.mag[ip] * c;
            }
            lhs += (0..m).map(|j| row.tau[j].abs() * s[j]).sum::<f64>();
            bound = bound.max(lhs - row.rhs);
        }
        bound
    }

    /// $d_s$: the largest normalisation of the CLF rows (1 without CLF rows).
    fn delta_scale(&self, mm_c: &[MmRow<'_>], l_c: &[LClfData<'_>], c_obj: f64) -> f64 {
        // Each CLF row's own scale: its largest coefficient in scaled inputs, or its right-hand side when L_g V
        // (nearly) vanishes, where the row reads δ ≥ −rhs.
        let mut ds = 0.0f64;
        for row in mm_c {
            ds = ds.max(mm_norm(&self.s, row)).max(row.rhs.abs());
        }
        for (i, row) in l_c.iter().enumerate() {
            let g = LGen {
                phi: row.phi,
                rho: row.rho,
                tau: row.tau,
                sign: -1.0,
                k: 0.0,
            };
            let (_, ns) = l_norms(&self.lsets[self.dsets.len() + i], &self.s, &g);
            ds = ds.max(ns).max((row.rhs - row.sigma).abs());
        }
        if !(ds.is_finite() && ds > 0.0) {
            ds = 1.0;
        }
        // Keep the weight of δ̃² within 1e-8..1e8 of the (normalised, order-one) input block, so that the
        // objective stays well conditioned whatever the size of the CLF data.
        if let Some(p) = self.relax {
            let w = 2.0 * p * ds * ds / c_obj;
            if w < 1e-8 {
                ds = (1e-8 * c_obj / (2.0 * p)).sqrt();
            } else if w > 1e8 {
                ds = (1e8 * c_obj / (2.0 * p)).sqrt();
            }
        }
        ds
    }
}

/// The robust QP with a fixed layout, reused from step to step.
pub struct RobustQp {
    st: Structure,
    /// Triplet buffer (reused), the pattern map and the values of `A` in pattern order.
    trip: Vec<(usize, usize, f64)>,
    pattern: Vec<(usize, usize)>,
    perm: Vec<usize>,
    a_nz: Vec<f64>,
    p_nz: Vec<f64>,
    q: Vec<f64>,
    /// `q` divided by the objective scale of the Clarabel path.
    q_obj: Vec<f64>,
    b: Vec<f64>,
    psi: Vec<f64>,
    /// Scaled $H$ (`m x m`) and Cholesky work space.
    hs: Vec<f64>,
    chol: Vec<f64>,
    c: Vec<f64>,
    u: Vec<f64>,
    margins: Vec<f64>,
    iterations: u32,
    solver: DefaultSolver<f64>,
    choice: QpSolver,
    dense: Option<Box<DensePath>>,
    /// Max-margin stages: the level of each fixed barrier, and which barriers block (MM first, then L).
    fixed: Vec<Option<f64>>,
    block: Vec<bool>,
    conflict: Vec<RowRef>,
    used: QpSolver,
}

impl fmt::Debug for RobustQp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RobustQp")
            .field("n_input", &self.st.m)
            .field("input_set", &self.st.input)
            .field("mm_barriers", &self.st.n_mm_b)
            .field("mm_clfs", &self.st.n_mm_c)
            .field("l_barriers", &self.st.dsets.len())
            .field("l_clfs", &(self.st.lsets.len() - self.st.dsets.len()))
            .field("n_var", &self.st.n_var)
            .field("n_con", &self.st.n_con)
            .finish_non_exhaustive()
    }
}

impl RobustQp {
    /// Builds the QP for `layout`: validates it (`n_input >= 1`, a finite box with `lo <= hi` or a polytope of
    /// dimension `n_input`, matching dimensions of every `(Theta, Theta_d)`, a finite positive relaxation
    /// weight), enumerates the vertices of small polytopic $\Theta$ / $\Theta_d$ and sets up Clarabel.
    pub fn new(layout: RobustQpLayout) -> Result<RobustQp, RobustQpError> {
        RobustQp::with_solver(layout, QpSolver::Auto)
    }

    /// [`RobustQp::new`] with a choice of solver. [`QpSolver::Dense`] fails here with
    /// [`RobustQpError::DenseNotApplicable`] when the layout can never use the dense solver (more than
    /// [`DENSE_MAX_VARS`] variables, or a polytopic $\Theta$ too large for vertex enumeration).
    pub fn with_solver(
        layout: RobustQpLayout,
        choice: QpSolver,
    ) -> Result<RobustQp, RobustQpError> {
        let m = layout.n_input;
        if m == 0 {
            return Err(RobustQpError::Dimension {
                what: "n_input (at least 1)",
                expected: 1,
                found: 0,
            });
        }
        if let Some(p) = layout.relax {
            if !(p.is_finite() && p > 0.0) {
                return Err(RobustQpError::InvalidRelax { p });
            }
        }
        let (lo, hi, n_input_rows) = match &layout.input_set {
            InputSet::Box(bx) => {
                if bx.len() != m {
                    return Err(RobustQpError::Dimension {
                        what: "input box",
                        expected: m,
                        found: bx.len(),
                    });
                }
                for (j, iv) in bx.iter().enumerate() {
                    if !(iv.lo.is_finite() && iv.hi.is_finite() && iv.lo <= iv.hi) {
                        return Err(RobustQpError::InvalidBox {
                            input: j,
                            lo: iv.lo,
                            hi: iv.hi,
                        });
                    }
                }
                (
                    bx.iter().map(|iv| iv.lo).collect::<Vec<_>>(),
                    bx.iter().map(|iv| iv.hi).collect::<Vec<_>>(),
                    2 * m,
                )
            }
            InputSet::Polytope(poly) => {
                if poly.dim() != m {
                    return Err(RobustQpError::Dimension {
                        what: "dimension of the input polytope",
                        expected: m,
                        found: poly.dim(),
                    });
                }
                let bb = poly.bounding_box();
                (
                    bb.iter().map(|iv| iv.lo).collect(),
                    bb.iter().map(|iv| iv.hi).collect(),
                    poly.rows(),
                )
            }
        };
        let s: Vec<f64> = lo
            .iter()
            .zip(&hi)
            .map(|(l, h)| {
                let s = l.abs().max(h.abs());
                if s > 0.0 {
                    s
                } else {
                    1.0
                }
            })
            .collect();
        for (theta, theta_d) in &layout.l_barriers {
            if theta_d.dim() != theta.dim() {
                return Err(RobustQpError::Dimension {
                    what: "dimension of theta_d (= dimension of theta)",
                    expected: theta.dim(),
                    found: theta_d.dim(),
                });
            }
        }
        let mut lsets: Vec<LSet> = layout
            .l_barriers
            .iter()
            .map(|(t, _)| LSet::new(t))
            .collect();
        lsets.extend(layout.l_clfs.iter().map(LSet::new));
        let dsets: Vec<DotSet> = layout
            .l_barriers
            .iter()
            .map(|(_, d)| DotSet::new(d))
            .collect();

        // Positions of the blocks.
        let mut n_var = m + usize::from(layout.relax.is_some());
        let mut n_eq = 0;
        let mut n_ineq = n_input_rows;
        let mut pos = Vec::new();
        let mm_ineq = 3 * m + 1;
        for _ in 0..layout.mm_barriers + layout.mm_clfs {
            pos.push((n_var, 0, n_ineq));
            n_var += m;
            n_ineq += mm_ineq;
        }
        for set in &lsets {
            pos.push((n_var, n_eq, n_ineq));
            n_var += set.n_aux();
            n_eq += set.n_eq();
            n_ineq += set.n_ineq();
        }
        let pos: Vec<Pos> = pos
            .into_iter()
            .map(|(col, eq, ineq)| Pos {
                col,
                eq,
                ineq: n_eq + ineq,
                delta: None,
                omega: None,
            })
            .collect();
        let n_con = n_eq + n_ineq;
        let st = Structure {
            m,
            input: layout.input_set,
            lo,
            hi,
            s,
            n_mm_b: layout.mm_barriers,
            n_mm_c: layout.mm_clfs,
            lsets,
            dsets,
            relax: layout.relax,
            pos,
            n_var,
            n_eq,
            n_con,
        };

        // Placeholder data (all ones) for the pattern and the initial values.
        let ones = vec![1.0; m];
        let pmax = st.lsets.iter().map(|l| l.p).max().unwrap_or(0);
        let ones_p = vec![1.0; pmax];
        let ones_pm = vec![1.0; pmax * m];
        let mm = MmRow {
            g_lo: &ones,
            g_hi: &ones,
            rhs: 0.0,
        };
        let mm_b = vec![mm; st.n_mm_b];
        let mm_c = vec![mm; st.n_mm_c];
        let l_b: Vec<LRowData<'_>> = st.lsets[..st.dsets.len()]
            .iter()
            .map(|l| LRowData {
                phi: &ones_p[..l.p],
                rho: &ones_pm[..l.p * m],
                psi: &ones_p[..l.p],
                sigma: 0.0,
                tau: &ones,
            })
            .collect();
        let l_c: Vec<LClfData<'_>> = st.lsets[st.dsets.len()..]
            .iter()
            .map(|l| LClfData {
                phi: &ones_p[..l.p],
                rho: &ones_pm[..l.p * m],
                sigma: 0.0,
                tau: &ones,
                rhs: 0.0,
            })
            .collect();
        let psi = vec![0.0; st.dsets.len()];
        let mut trip = Vec::new();
        let mut b = vec![0.0; n_con];
        st.fill(
            &mut Emit {
                trip: &mut trip,
                b: &mut b,
                u_fixed: None,
            },
            &mm_b,
            &mm_c,
            &l_b,
            &l_c,
            &psi,
            1.0,
            0.0,
        );
        let (a, perm) = build_csc(n_con, n_var, &trip);
        let pattern: Vec<(usize, usize)> = trip.iter().map(|&(r, c, _)| (r, c)).collect();
        let a_nz = a.nzval.clone();

        // P: upper triangle of the u block (explicit), then delta.
        let mut p_colptr = vec![0usize];
        let mut p_rowval = Vec::new();
        for c in 0..n_var {
            if c < m {
                p_rowval.extend(0..=c);
            } else if Some(c) == st.delta_col() {
                p_rowval.push(c);
            }
            p_colptr.push(p_rowval.len());
        }
        let mut p_nz = vec![0.0; p_rowval.len()];
        // Identity placeholder.
        for c in 0..m {
            p_nz[c * (c + 1) / 2 + c] = 1.0;
        }
        if st.relax.is_some() {
            let last = p_nz.len() - 1;
            p_nz[last] = 1.0;
        }
        let p = CscMatrix::new(n_var, n_var, p_colptr, p_rowval, p_nz.clone());
        let q = vec![0.0; n_var];
        let mut cones = Vec::new();
        if n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(n_eq));
        }
        cones.push(SupportedConeT::NonnegativeConeT(n_con - n_eq));
        let solver =
            DefaultSolver::new(&p, &q, &a, &b, &cones, settings(TOL)).map_err(setup_error)?;
        if !solver.is_data_update_allowed() {
            return Err(RobustQpError::SolverFailed {
                status: "clarabel refuses in-place data updates".to_string(),
            });
        }
        let n_rows_total = st.n_mm_b + st.n_mm_c + st.lsets.len();
        let dense = DensePath::new(&st).map(Box::new);
        if choice == QpSolver::Dense && dense.is_none() {
            return Err(RobustQpError::DenseNotApplicable {
                reason: "more variables than DENSE_MAX_VARS, or a polytopic theta without enumerated vertices",
            });
        }
        Ok(RobustQp {
            choice,
            dense,
            fixed: vec![None; st.n_mm_b + st.dsets.len()],
            block: vec![false; st.n_mm_b + st.dsets.len()],
            conflict: Vec::with_capacity(DENSE_MAX_VARS + 2),
            used: QpSolver::Clarabel,
            trip,
            pattern,
            perm,
            a_nz,
            p_nz,
            q_obj: q.clone(),
            q,
            b,
            psi,
            hs: vec![0.0; m * m],
            chol: vec![0.0; m * m],
            c: vec![0.0; pmax],
            u: vec![0.0; m],
            margins: vec![0.0; n_rows_total],
            iterations: 0,
            solver,
            st,
        })
    }

    /// Number of inputs $m$.
    pub fn n_input(&self) -> usize {
        self.st.m
    }

    /// Number of variables and of constraints of the Clarabel problem.
    pub fn size(&self) -> (usize, usize) {
        (self.st.n_var, self.st.n_con)
    }

    /// Clarabel's iteration count of the last solve (all attempts; 0 if Clarabel was not reached).
    pub fn iterations(&self) -> u32 {
        self.iterations
    }

    /// Validates $H$ (finite, symmetric to `1e-12` relative), stores the scaled $\tilde H = S H S / c$ with
    /// $c = \max_j (SHS)_{jj}$ and checks it by a Cholesky attempt. Returns $c$.
    fn load_h(&mut self, h: &[f64]) -> Result<f64, RobustQpError> {
        let m = self.st.m;
        check_len("h (m * m)", h, m * m)?;
        if let Some(k) = h.iter().position(|v| !v.is_finite()) {
            return Err(RobustQpError::NonFinite {
                what: format!("h[{k}]"),
            });
        }
        let hmax = h.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for i in 0..m {
            for j in 0..i {
                if (h[i * m + j] - h[j * m + i]).abs() > 1e-12 * hmax {
                    return Err(RobustQpError::NotSymmetric { row: i, col: j });
                }
            }
        }
        let s = &self.st.s;
        let mut c = 0.0f64;
        for i in 0..m {
            c = c.max(h[i * m + i] * s[i] * s[i]);
        }
        if c.is_nan() || c <= 0.0 || c.is_infinite() {
            return Err(RobustQpError::NotPositiveDefinite);
        }
        for i in 0..m {
            for j in 0..m {
                self.hs[i * m + j] = 0.5 * (h[i * m + j] + h[j * m + i]) * s[i] * s[j] / c;
            }
        }
        // Cholesky (lower, in `chol`).
        for j in 0..m {
            let mut d = self.hs[j * m + j];
            for k in 0..j {
                d -= self.chol[j * m + k] * self.chol[j * m + k];
            }
            // Relative to the pivot's own diagonal entry: an input with a narrow interval has a tiny scaled
            // diagonal entry, which is not a sign of near-singularity.
            if d.is_nan() || d <= 1e-14 * self.hs[j * m + j] {
                return Err(RobustQpError::NotPositiveDefinite);
            }
            let d = d.sqrt();
            self.chol[j * m + j] = d;
            for i in j + 1..m {
                let mut v = self.hs[i * m + j];
                for k in 0..j {
                    v -= self.chol[i * m + k] * self.chol[j * m + k];
                }
                self.chol[i * m + j] = v / d;
            }
        }
        Ok(c)
    }

    /// Checks the counts and data of the rows and `k`, and computes $\Psi_{min}$ of every L barrier row.
    fn check_rows(
        &mut self,
        k: &[f64],
        mm_barriers: &[MmRow<'_>],
        mm_clfs: &[MmRow<'_>],
        l_barriers: &[LRowData<'_>],
        l_clfs: &[LClfData<'_>],
    ) -> Result<(), RobustQpError> {
        let m = self.st.m;
        let n_lb = self.st.dsets.len();
        check_len("k", k, m)?;
        if let Some(j) = k.iter().position(|v| !v.is_finite()) {
            return Err(RobustQpError::NonFinite {
                what: format!("k[{j}]"),
            });
        }
        let counts = [
            ("mm_barriers", mm_barriers.len(), self.st.n_mm_b),
            ("mm_clfs", mm_clfs.len(), self.st.n_mm_c),
            ("l_barriers", l_barriers.len(), n_lb),
            ("l_clfs", l_clfs.len(), self.st.lsets.len() - n_lb),
        ];
        for (what, found, expected) in counts {
            if found != expected {
                return Err(RobustQpError::Dimension {
                    what,
                    expected,
                    found,
                });
            }
        }
        check_mm(RowKind::MmBarrier, mm_barriers, m)?;
        check_mm(RowKind::MmClf, mm_clfs, m)?;
        for (i, row) in l_barriers.iter().enumerate() {
            check_l_barrier(i, row, self.st.lsets[i].p, m)?;
        }
        for (i, row) in l_clfs.iter().enumerate() {
            check_l_clf(i, row, self.st.lsets[n_lb + i].p, m)?;
        }
        for (i, row) in l_barriers.iter().enumerate() {
            self.psi[i] = self.st.dsets[i].psi_min(row.psi)?;
        }
        Ok(())
    }

    /// The rows of the last infeasible solve that conflict: an infeasible subset of the rows, found by the
    /// dense solver's certificate ([`crate::dense::DenseQp::conflict`]), with up to [`DENSE_MAX_WIDE_ROWS`]
    /// vertex rows. Empty after a feasible solve, and when the dense solver does not apply to the layout
    /// (more than [`DENSE_MAX_VARS`] variables, a polytopic $\Theta$ without enumerated vertices) or to the
    /// step (more than [`DENSE_MAX_WIDE_ROWS`] rows).
    pub fn conflict(&self) -> &[RowRef] {
        &self.conflict
    }

    /// Why [`RobustQp::solve_max_margin`] and the conflict search can never run on this layout, if they cannot:
    /// both need the dense solver, which does not apply to more than [`DENSE_MAX_VARS`] variables or to a
    /// polytopic $\Theta$ without enumerated vertices. (A step with more than [`DENSE_MAX_WIDE_ROWS`] vertex rows
    /// is refused at the step: the row count depends on the state.)
    pub fn fallback_unavailable(&self) -> Option<&'static str> {
        self.dense.is_none().then_some(
            "the max-margin fallback needs the dense solver, which does not apply to more than DENSE_MAX_VARS \
             variables or to a polytopic parameter set without enumerated vertices",
        )
    }

    /// The solver of the last successful solve.
    pub fn last_solver(&self) -> QpSolver {
        self.used
    }

    /// The solver choice made at construction.
    pub fn solver_choice(&self) -> QpSolver {
        self.choice
    }

    /// Solves the QP for $H$ (`h`, full symmetric positive definite `m x m`, row-major), the reference `k`
    /// (length $m$) and the rows (exactly as many of each kind as in the layout; L rows with the $p$ of their
    /// sets).
    ///
    /// Errors: [`RobustQpError::Dimension`], [`RobustQpError::NonFinite`], [`RobustQpError::InvalidMmRow`],
    /// [`RobustQpError::NotSymmetric`], [`RobustQpError::NotPositiveDefinite`] for bad data;
    /// [`RobustQpError::Infeasible`] (with [`RobustQp::conflict`]); [`RobustQpError::SolverFailed`] for any
    /// other Clarabel status than `Solved`; [`RobustQpError::DenseNotApplicable`] and
    /// [`RobustQpError::DenseFailed`] with [`QpSolver::Dense`]; [`RobustQpError::Inaccurate`] when the answer
    /// fails the `f64` check. Never an unverified $u$.
    ///
    /// With the dense solver a solve allocates no memory (unless it fails: error messages are strings).
    pub fn solve(
        &mut self,
        h: &[f64],
        k: &[f64],
        mm_barriers: &[MmRow<'_>],
        mm_clfs: &[MmRow<'_>],
        l_barriers: &[LRowData<'_>],
        l_clfs: &[LClfData<'_>],
    ) -> Result<RobustSolution<'_>, RobustQpError> {
        self.iterations = 0;
        self.conflict.clear();
        let m = self.st.m;
        let n_lb = self.st.dsets.len();
        self.check_rows(k, mm_barriers, mm_clfs, l_barriers, l_clfs)?;
        let c_obj = self.load_h(h)?;
        let ds = self.st.delta_scale(mm_clfs, l_clfs, c_obj);
        // q_u = -(S H k)/c in scaled units.
        let s = &self.st.s;
        for i in 0..m {
            let mut v = 0.0;
            for j in 0..m {
                v += self.hs[i * m + j] * k[j] / s[j];
            }
            self.q[i] = -v;
        }
        let mut delta = None;
        // A rescued relaxed step (see `relax_rescue`) is verified and has set `self.used`.
        let mut rescued = false;
        if self.choice != QpSolver::Clarabel && self.dense.is_some() {
            match self.solve_dense(false, mm_barriers, mm_clfs, l_barriers, l_clfs, ds, c_obj)? {
                DenseOutcome::Solved(d) => delta = Some(d),
                DenseOutcome::Infeasible if self.st.relax.is_some() => {
                    let d =
                        self.relax_rescue(k, mm_barriers, mm_clfs, l_barriers, l_clfs, ds, c_obj)?;
                    delta = Some(d);
                    rescued = true;
                }
                DenseOutcome::Infeasible => return Err(RobustQpError::Infeasible),
                DenseOutcome::NotApplicable(reason) if self.choice == QpSolver::Dense => {
                    return Err(RobustQpError::DenseNotApplicable { reason })
                }
                DenseOutcome::Failed(reason) if self.choice == QpSolver::Dense => {
                    return Err(RobustQpError::DenseFailed { reason })
                }
                DenseOutcome::NotApplicable(_) | DenseOutcome::Failed(_) => {}
            }
        }
        let mut verified = rescued;
        if let (Some(d), QpSolver::Auto, false) = (delta, self.choice, rescued) {
            // An answer of the dense solver that fails the f64 check (rounding: a reference far outside the
            // input set, say) is retried with Clarabel rather than reported.
            let bad = !d.is_finite()
                || matches!(
                    self.verify(mm_barriers, mm_clfs, l_barriers, l_clfs, d, true),
                    Err(RobustQpError::Inaccurate { .. })
                );
            if bad {
                delta = None;
            } else {
                verified = true;
            }
        }
        let delta = match delta {
            Some(d) => {
                if !rescued {
                    self.used = QpSolver::Dense;
                }
                d
            }
            None => {
                let d = self.solve_clarabel(mm_barriers, mm_clfs, l_barriers, l_clfs, ds, c_obj);
                if matches!(d, Err(RobustQpError::Infeasible)) && self.st.relax.is_some() {
                    verified = true;
                    self.relax_rescue(k, mm_barriers, mm_clfs, l_barriers, l_clfs, ds, c_obj)?
                } else {
                    if matches!(d, Err(RobustQpError::Infeasible)) && self.dense.is_some() {
                        // The conflict set from the dense solver's certificate, with the full row
                        // capacity (`vertex::MAX_WIDE_ROWS`): only infeasible steps take this path.
                        let _ = self.solve_dense(
                            true,
                            mm_barriers,
                            mm_clfs,
                            l_barriers,
                            l_clfs,
                            ds,
                            c_obj,
                        );
                    }
                    self.used = QpSolver::Clarabel;
                    d?
                }
            }
        };
        if !delta.is_finite() {
            return Err(RobustQpError::SolverFailed {
                status: format!("the relaxation delta of the answer is {delta}"),
            });
        }
        if !verified {
            self.verify(mm_barriers, mm_clfs, l_barriers, l_clfs, delta, true)?;
        }
        let (nb, nc) = (self.st.n_mm_b, self.st.n_mm_c);
        let (mmb, rest) = self.margins.split_at(nb);
        let (mmc, rest) = rest.split_at(nc);
        let (lb, lc) = rest.split_at(n_lb);
        Ok(RobustSolution {
            u: &self.u,
            delta,
            mm_barrier_margins: mmb,
            mm_clf_margins: mmc,
            l_barrier_margins: lb,
            l_clf_margins: lc,
            solver: self.used,
        })
    }

    /// A relaxed step that a solver reported infeasible. The CLF rows hold for a large enough $\delta$, so the
    /// step is infeasible only if the barrier rows and $\mathcal U$ are; the report is usually the scale $d_s$
    /// of $\delta$ (clamped by [`Structure::delta_scale`] to keep the weight of $\tilde\delta^2$ below `1e8`),
    /// which leaves the needed $\tilde\delta$ huge, so that the solver loses the $\delta$ direction.
    ///
    /// 1. The barrier rows alone (dense path, when it applies): infeasible means the step is (the conflict
    ///    set is theirs); otherwise their optimum $u_0$ and the $\delta_0$ the CLF rows need there give the
    ///    bound $\delta^* \le \bar\delta = \sqrt{\delta_0^2 + \tfrac12 (u_0 - k)^\top H (u_0 - k) / p}$ (the
    ///    optimum costs no more than $(u_0, \delta_0)$). Without the dense path $\bar\delta$ is the largest
    ///    $\delta$ the CLF rows can ask for over the bounding box of $\mathcal U$.
    /// 2. The step is solved again with $d_s = \bar\delta$ (not clamped): the dense solver (unless
    ///    [`QpSolver::Clarabel`]), then Clarabel (unless [`QpSolver::Dense`]).
    ///
    /// On success `self.u` holds the verified $u$, `self.used` the solver, and the result is $\delta$. When
    /// the re-solve fails although the barrier rows are feasible the error is [`RobustQpError::DenseFailed`]
    /// or [`RobustQpError::SolverFailed`], not `Infeasible`.
    #[allow(clippy::too_many_arguments)]
    fn relax_rescue(
        &mut self,
        k: &[f64],
        mm_b: &[MmRow<'_>],
        mm_c: &[MmRow<'_>],
        l_b: &[LRowData<'_>],
        l_c: &[LClfData<'_>],
        ds: f64,
        c_obj: f64,
    ) -> Result<f64, RobustQpError> {
        let p = self.st.relax.expect("relax_rescue needs a relaxation");
        let m = self.st.m;
        let mut bound = None;
        let mut barriers_feasible = false;
        if self.dense.is_some() {
            match self.solve_dense(true, mm_b, &[], l_b, &[], ds, c_obj)? {
                DenseOutcome::Infeasible => return Err(RobustQpError::Infeasible),
                DenseOutcome::Solved(_) => {
                    barriers_feasible = true;
                    self.verify(mm_b, mm_c, l_b, l_c, 0.0, false)?;
                    let c0 = self.st.n_mm_b;
                    let lc0 = c0 + self.st.n_mm_c + self.st.dsets.len();
                    let clf = self.margins[c0..c0 + self.st.n_mm_c]
                        .iter()
                        .chain(&self.margins[lc0..]);
                    let d0 = clf.fold(0.0f64, |a, v| a.max(-v));
                    let s = &self.st.s;
                    let mut cost = 0.0;
                    for i in 0..m {
                        for j in 0..m {
                            cost +=
                                0.5 * (self.u[i] - k[i]) * self.hs[i * m + j] * (self.u[j] - k[j])
                                    / (s[i] * s[j]);
                        }
                    }
                    bound = Some((d0 * d0 + c_obj * cost.max(0.0) / p).sqrt());
                }
                DenseOutcome::NotApplicable(_) | DenseOutcome::Failed(_) => {}
            }
        }
        let bound = bound.unwrap_or_else(|| self.st.delta_bound(mm_c, l_c));
        let ds2 = if bound.is_finite() && bound > 0.0 {
            bound
        } else {
            ds
        };
        if self.choice != QpSolver::Clarabel {
            match self.solve_dense(false, mm_b, mm_c, l_b, l_c, ds2, c_obj)? {
                DenseOutcome::Solved(d) if d.is_finite() => {
                    match self.verify(mm_b, mm_c, l_b, l_c, d, true) {
                        Ok(()) => {
                            self.used = QpSolver::Dense;
                            return Ok(d);
                        }
                        Err(e) if self.choice == QpSolver::Dense => return Err(e),
                        Err(_) => {}
                    }
                }
                DenseOutcome::NotApplicable(reason) if self.choice == QpSolver::Dense => {
                    return Err(RobustQpError::DenseNotApplicable { reason })
                }
                _ if self.choice == QpSolver::Dense => {
                    self.conflict.clear();
                    return Err(if barriers_feasible {
                        RobustQpError::DenseFailed {
                            reason: "a relaxed step reported infeasible although the barrier rows are feasible",
                        }
                    } else {
                        RobustQpError::Infeasible
                    });
                }
                _ => {}
            }
        }
        self.used = QpSolver::Clarabel;
        match self.solve_clarabel(mm_b, mm_c, l_b, l_c, ds2, c_obj) {
            Ok(d) if d.is_finite() => {
                self.verify(mm_b, mm_c, l_b, l_c, d, true)?;
                Ok(d)
            }
            Ok(d) => Err(RobustQpError::SolverFailed {
                status: format!("the relaxation delta of the answer is {d}"),
            }),
            Err(RobustQpError::Infeasible) if barriers_feasible => {
                self.conflict.clear();
                Err(RobustQpError::SolverFailed {
                    status:
                        "a relaxed step reported infeasible although the barrier rows are feasible"
                            .to_string(),
                })
            }
            Err(e) => Err(e),
        }
    }

    /// The dense path: on success `self.u` holds $u$ and the result is $\delta$. `wide`: up to the full row
    /// capacity of the dense path instead of [`DENSE_MAX_ROWS`] (the conflict search of an infeasible step).
    #[allow(clippy::too_many_arguments)]
    fn solve_dense(
        &mut self,
        wide: bool,
        mm_b: &[MmRow<'_>],
        mm_c: &[MmRow<'_>],
        l_b: &[LRowData<'_>],
        l_c: &[LClfData<'_>],
        ds: f64,
        c_obj: f64,
    ) -> Result<DenseOutcome, RobustQpError> {
        let Some(dp) = self.dense.as_mut() else {
            return Ok(DenseOutcome::NotApplicable(
                "the layout does not fit the dense solver",
            ));
        };
        let m = self.st.m;
        let n = m + usize::from(self.st.relax.is_some());
        let (hs, q) = (&self.hs, &self.q);
        let wd = self.st.relax.map(|p| 2.0 * p * ds * ds / c_obj);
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
            if dp
                .fill_qp(wide, &self.st, mm_b, mm_c, l_b, l_c, &self.psi, ds, margin)
                .is_err()
            {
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
                    dp.conflict_owners(&mut self.conflict);
                    return Ok(DenseOutcome::Infeasible);
                }
                DenseStatus::MaxIterations => {
                    return Ok(DenseOutcome::Failed("iteration limit reached"))
                }
            }
        }
        let z = dp.z();
        for j in 0..m {
            let u = self.st.s[j] * z[j];
            if !u.is_finite() {
                return Ok(DenseOutcome::Failed("non-finite solution"));
            }
            self.u[j] = match self.st.input {
                InputSet::Box(_) => u.clamp(self.st.lo[j], self.st.hi[j]),
                InputSet::Polytope(_) => u,
            };
        }
        let delta = match self.st.relax {
            Some(_) => (ds * z[m]).max(0.0),
            None => 0.0,
        };
        if !delta.is_finite() {
            return Ok(DenseOutcome::Failed("non-finite relaxation"));
        }
        Ok(DenseOutcome::Solved(delta))
    }

    /// The Clarabel path: on success `self.u` holds $u$ and the result is $\delta$.
    fn solve_clarabel(
        &mut self,
        mm_barriers: &[MmRow<'_>],
        mm_clfs: &[MmRow<'_>],
        l_barriers: &[LRowData<'_>],
        l_clfs: &[LClfData<'_>],
        ds: f64,
        c_obj: f64,
    ) -> Result<f64, RobustQpError> {
        let m = self.st.m;
        // Objective: P_uu = H~ (upper triangle, column-major), q_u = -(S H k)/c, P_dd = 2 p ds^2 / c.
        for col in 0..m {
            for row in 0..=col {
                self.p_nz[col * (col + 1) / 2 + row] = self.hs[row * m + col];
            }
        }
        if let Some(p) = self.st.relax {
            let last = self.p_nz.len() - 1;
            self.p_nz[last] = 2.0 * p * ds * ds / c_obj;
        }
        // A reference far outside the input set makes q large against P (whose largest diagonal entry is 1
        // here); Clarabel then reports DualInfeasible from |k|/s of about 1e6. Dividing the objective by
        // max(1, |q|) changes neither the minimiser nor the rows.
        let mut sigma = self.q.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        // The re-solve of a relaxed step (`relax_rescue`) does not clamp the weight of δ̃²: beyond the 1e8 of
        // `Structure::delta_scale` (2e8: clear of its rounding), the objective is divided by it too (then δ
        // dominates and u breaks ties).
        if self.st.relax.is_some() {
            let w = self.p_nz[self.p_nz.len() - 1];
            if w > 2e8 {
                sigma = sigma.max(w);
            }
        }
        for (qo, q) in self.q_obj.iter_mut().zip(&self.q) {
            *qo = q / sigma;
        }
        if sigma > 1.0 {
            self.p_nz.iter_mut().for_each(|v| *v /= sigma);
        }
        self.solver.update_P(&self.p_nz).map_err(setup_error)?;
        self.solver.update_q(&self.q_obj).map_err(setup_error)?;

        let mut margin = ROW_MARGIN;
        loop {
            self.trip.clear();
            self.b.iter_mut().for_each(|v| *v = 0.0);
            self.st.fill(
                &mut Emit {
                    trip: &mut self.trip,
                    b: &mut self.b,
                    u_fixed: None,
                },
                mm_barriers,
                mm_clfs,
                l_barriers,
                l_clfs,
                &self.psi,
                ds,
                margin,
            );
            debug_assert_eq!(self.trip.len(), self.pattern.len());
            for (t, (&(r, c, v), &pat)) in self.trip.iter().zip(&self.pattern).enumerate() {
                debug_assert_eq!((r, c), pat);
                self.a_nz[self.perm[t]] = v;
            }
            if let Some(i) = self.a_nz.iter().position(|v| !v.is_finite()) {
                return Err(RobustQpError::NonFinite {
                    what: format!("assembled constraint matrix entry {i} (overflow)"),
                });
            }
            if let Some(i) = self.b.iter().position(|v| !v.is_finite()) {
                return Err(RobustQpError::NonFinite {
                    what: format!("assembled right-hand side entry {i} (overflow)"),
                });
            }
            self.solver.update_A(&self.a_nz).map_err(setup_error)?;
            self.solver.update_b(&self.b).map_err(setup_error)?;
            self.iterations += solve_with_retry(&mut self.solver)?;
            match self.solver.solution.status {
                SolverStatus::Solved => break,
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                    if margin > 0.0 {
                        margin = 0.0;
                        continue;
                    }
                    return Err(RobustQpError::Infeasible);
                }
                other => {
                    return Err(RobustQpError::SolverFailed {
                        status: format!("{other:?}"),
                    })
                }
            }
        }
        let x = &self.solver.solution.x;
        for j in 0..m {
            let u = self.st.s[j] * x[j];
            if !u.is_finite() {
                return Err(RobustQpError::SolverFailed {
                    status: "Solved with a non-finite solution".to_string(),
                });
            }
            self.u[j] = match self.st.input {
                InputSet::Box(_) => u.clamp(self.st.lo[j], self.st.hi[j]),
                InputSet::Polytope(_) => u,
            };
        }
        Ok(match self.st.delta_col() {
            Some(c) => (ds * x[c]).max(0.0),
            None => 0.0,
        })
    }

    /// The fallback for an infeasible step: the input $u \in \mathcal U$ that maximises the smallest
    /// normalised margin $t$ of the *barrier* rows (the CLF rows are ignored),
    /// $$\max_{u \in \mathcal U,\ t \le 1} t \quad\text{s.t. every vertex row of every barrier} \ge t,$$
    /// where each vertex row (module [`vertex`](self), "The dense path") is divided by its largest coefficient
    /// in scaled inputs $\tilde u = u / s$. The LP is solved by the dense solver with the regularisation
    /// $\tfrac{\epsilon}{2}(\|\tilde u - \tilde k\|^2 + t^2)$, $\epsilon = 10^{-6}$ (strictly convex, and
    /// among near-optimal inputs it prefers the one closest to `k`; each $\tilde k_j = k_j / s_j$ is clamped to
    /// $[-2, 2]$, twice the scaled input box, so that a far-away reference cannot swamp the margin); the $t$ it
    /// finds is within
    /// $\tfrac{\epsilon}{2}(4m + 1)$ of the largest achievable. When the barrier rows are feasible this gives
    /// $t \ge 0$ (up to that amount) and a $u$ that satisfies them all; otherwise $t < 0$ and $u$ is the
    /// least-violating input. The returned margins are checked in plain `f64` (they are not required to be
    /// non-negative).
    ///
    /// The maximisation is lexicographic (progressive filling): after the first stage, the barriers whose rows
    /// block $t$ (a row carrying at least 10⁻³ of the total multiplier of the $t$ rows; rows that are active
    /// only because of the pull towards $\tilde k$ carry about $10^{-6}$ of it) are held at that level and the smallest margin of the others is
    /// maximised again, until every barrier is held or the remaining ones all reach $t \ge 0$. With decoupled
    /// barriers (one per joint of a robot, say) a barrier that cannot be saved then does not pull the inputs of
    /// the others away from what keeps them safe. The returned `t` is the first stage's (the smallest margin).
    ///
    /// Errors: those of [`RobustQp::solve`] for bad data, and [`RobustQpError::DenseNotApplicable`] when the
    /// dense solver does not apply (the fallback needs it): more than [`DENSE_MAX_VARS`] variables, a
    /// polytopic $\Theta$ without enumerated vertices, or more than [`DENSE_MAX_WIDE_ROWS`] rows (the limit
    /// is not [`DENSE_MAX_ROWS`], that of the QP path).
    pub fn solve_max_margin(
        &mut self,
        k: &[f64],
        mm_barriers: &[MmRow<'_>],
        mm_clfs: &[MmRow<'_>],
        l_barriers: &[LRowData<'_>],
        l_clfs: &[LClfData<'_>],
    ) -> Result<MaxMarginSolution<'_>, RobustQpError> {
        // The conflict set of the preceding infeasible solve is kept.
        self.check_rows(k, mm_barriers, mm_clfs, l_barriers, l_clfs)?;
        let m = self.st.m;
        let n = m + 1;
        let Some(dp) = self.dense.as_mut() else {
            return Err(RobustQpError::DenseNotApplicable {
                reason: "the max-margin fallback needs the dense solver",
            });
        };
        let s = &self.st.s;
        dp.set_objective(n, |g, c| {
            for j in 0..m {
                g[j * n + j] = 1.0;
                c[j] = -(k[j] / s[j]).clamp(-MARGIN_REF_CLAMP, MARGIN_REF_CLAMP);
            }
            g[m * n + m] = 1.0;
            c[m] = -1.0 / MARGIN_REG;
        })
        .map_err(dense_error)?;
        // Lexicographic max-min (progressive filling): maximise the smallest margin t; fix the barriers whose
        // rows block it at that level; maximise the smallest margin of the others; and so on, until every
        // barrier is fixed or the free ones all reach t >= 0. A barrier that cannot be saved thus does not drag
        // the inputs of the others away from what keeps them safe.
        let nbar = self.st.n_mm_b + self.st.dsets.len();
        self.fixed.iter_mut().for_each(|f| *f = None);
        let mut t_first = f64::NAN;
        for stage in 0..=nbar {
            if dp
                .fill_max_margin(&self.st, mm_barriers, l_barriers, &self.psi, &self.fixed)
                .is_err()
            {
                return Err(RobustQpError::DenseNotApplicable {
                    reason: "more rows than DENSE_MAX_WIDE_ROWS",
                });
            }
            let status = match dp.solve() {
                Err(DenseError::Inaccurate { .. }) => {
                    return Err(RobustQpError::DenseFailed {
                        reason:
                            "the max-margin answer failed the dense solver's final check (rounding)",
                    })
                }
                other => other.map_err(dense_error)?,
            };
            match status {
                DenseStatus::Optimal => {}
                DenseStatus::Infeasible if stage > 0 => {
                    // Rounding made the held levels inconsistent: keep the previous stage's answer.
                    break;
                }
                DenseStatus::Infeasible => {
                    // Only the input set can be empty here, and Polytope::new rules that out.
                    return Err(RobustQpError::DenseFailed {
                        reason: "the max-margin problem is infeasible (empty input set?)",
                    });
                }
                DenseStatus::MaxIterations => {
                    return Err(RobustQpError::DenseFailed {
                        reason: "iteration limit reached in the max-margin problem",
                    })
                }
            }
            let z = dp.z();
            let t = z[m];
            if stage == 0 {
                t_first = t;
            }
            for j in 0..m {
                self.u[j] = self.st.s[j] * z[j];
            }
            if t >= 0.0 {
                break;
            }
            self.block.iter_mut().for_each(|b| *b = false);
            dp.blocking(self.st.n_mm_b, &mut self.block);
            let mut any = false;
            for b in 0..nbar {
                if self.fixed[b].is_none() && self.block[b] {
                    self.fixed[b] = Some(t);
                    any = true;
                }
            }
            if !any || self.fixed.iter().all(|f| f.is_some()) {
                break;
            }
        }
        let t = t_first;
        for j in 0..m {
            let u = self.u[j];
            if !u.is_finite() {
                return Err(RobustQpError::DenseFailed {
                    reason: "non-finite max-margin solution",
                });
            }
            self.u[j] = match self.st.input {
                InputSet::Box(_) => u.clamp(self.st.lo[j], self.st.hi[j]),
                InputSet::Polytope(_) => u,
            };
        }
        self.used = QpSolver::Dense;
        self.verify(mm_barriers, mm_clfs, l_barriers, l_clfs, 0.0, false)?;
        let nb = self.st.n_mm_b;
        let n_lb = self.st.dsets.len();
        let lb0 = nb + self.st.n_mm_c;
        // Report no more than the verified margins allow: a row that the solver's tolerance let slip below 0
        // makes t negative.
        let mut t = t;
        for (i, row) in mm_barriers.iter().enumerate() {
            t = t.min(self.margins[i] / mm_norm(&self.st.s, row));
        }
        for (i, row) in l_barriers.iter().enumerate() {
            let g = LGen {
                phi: row.phi,
                rho: row.rho,
                tau: row.tau,
                sign: 1.0,
                k: 0.0,
            };
            let v = self.margins[lb0 + i] / l_norms(&self.st.lsets[i], &self.st.s, &g).1;
            if v.is_finite() {
                t = t.min(v);
            }
        }
        Ok(MaxMarginSolution {
            u: &self.u,
            t,
            mm_barrier_margins: &self.margins[..nb],
            l_barrier_margins: &self.margins[lb0..lb0 + n_lb],
        })
    }

    /// The `f64` check of every row at `self.u`; fills `self.margins`.
    fn verify(
        &mut self,
        mm_b: &[MmRow<'_>],
        mm_c: &[MmRow<'_>],
        l_b: &[LRowData<'_>],
        l_c: &[LClfData<'_>],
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
        for (kind, rows) in [(RowKind::MmBarrier, mm_b), (RowKind::MmClf, mm_c)] {
            for (i, row) in rows.iter().enumerate() {
                let (mut lhs, mut mag) = (0.0, 0.0);
                for j in 0..m {
                    let (a, b) = (row.g_lo[j] * u[j], row.g_hi[j] * u[j]);
                    lhs += if kind == RowKind::MmBarrier {
                        a.min(b)
                    } else {
                        a.max(b)
                    };
                    mag += a.abs().max(b.abs());
                }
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
        let n_lb = l_b.len();
        for i in 0..n_lb + l_c.len() {
            let (phi, rho, tau, sigma) = if i < n_lb {
                (l_b[i].phi, l_b[i].rho, l_b[i].tau, l_b[i].sigma)
            } else {
                let r = &l_c[i - n_lb];
                (r.phi, r.rho, r.tau, r.sigma)
            };
            let set = &self.st.lsets[i];
            let c = &mut self.c[..set.p];
            let mut mag = sigma.abs();
            for (ip, ci) in c.iter_mut().enumerate() {
                let mut v = phi[ip];
                for j in 0..m {
                    v += rho[ip * m + j] * u[j];
                }
                *ci = if i < n_lb { v } else { -v };
                mag += set.mag[ip] * v.abs();
            }
            let mut tu = 0.0;
            for j in 0..m {
                tu += tau[j] * u[j];
                mag += (tau[j] * u[j]).abs();
            }
            let (kind, row, margin) = if i < n_lb {
                let d = &self.st.dsets[i];
                for (ip, psi) in l_b[i].psi.iter().enumerate() {
                    mag += d.mag[ip] * psi.abs();
                }
                let margin = set.min_dot(c).map(|v| v + self.psi[i] + sigma + tu);
                (RowKind::LBarrier, i, margin)
            } else {
                let r = &l_c[i - n_lb];
                mag += r.rhs.abs() + delta;
                let margin = set.min_dot(c).map(|v| v + r.rhs + delta - sigma - tu);
                (RowKind::LClf, i - n_lb, margin)
            };
            let tol = VERIFY_TOL * mag.max(1.0);
            match margin {
                Some(v) if strict && v < -tol => {
                    return Err(RobustQpError::Inaccurate {
                        kind,
                        row,
                        violation: -v,
                    })
                }
                Some(v) => self.margins[idx] = v,
                None => self.margins[idx] = f64::NAN,
            }
            idx += 1;
        }
        Ok(())
    }
}

/// The result of the dense path of a solve.
enum DenseOutcome {
    /// Solved; $\delta$.
    Solved(f64),
    /// Infeasible; the conflict is in `RobustQp::conflict`.
    Infeasible,
    /// The dense path cannot take this step.
    NotApplicable(&'static str),
    /// The dense solver stopped without an answer.
    Failed(&'static str),
}

fn dense_error(e: DenseError) -> RobustQpError {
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
pub fn l_margin(theta: &Polytope, theta_d: &Polytope, row: &LRowData<'_>, u: &[f64]) -> f64 {
    let (p, m) = (theta.dim(), u.len());
    assert!(
        theta_d.dim() == p
            && row.phi.len() == p
            && row.psi.len() == p
            && row.rho.len() == p * m
            && row.tau.len() == m,
        "l_margin: lengths do not match the sets"
    );
    let c = affine_c(row.phi, row.rho, u);
    let base = row.sigma + dot(row.tau, u);
    let vd = theta_d.vertices();
    let mut best = f64::INFINITY;
    for v in theta.vertices() {
        for w in &vd {
            best = best.min(dot(&c, &v) + dot(row.psi, w) + base);
        }
    }
    best
}

/// The exact robust left-hand side of an rCLF-L row at `u`: the maximum of $(\phi_V + \rho_V u)^\top \theta +
/// \sigma_V + \tau_V u$ over the vertices of $\Theta$ (compare with `row.rhs + delta`).
///
/// # Panics
/// When the lengths of `row` and `u` do not match `theta`.
pub fn l_clf_max(theta: &Polytope, row: &LClfData<'_>, u: &[f64]) -> f64 {
    let (p, m) = (theta.dim(), u.len());
    assert!(
        row.phi.len() == p && row.rho.len() == p * m && row.tau.len() == m,
        "l_clf_max: lengths do not match the set"
    );
    let c = affine_c(row.phi, row.rho, u);
    let base = row.sigma + dot(row.tau, u);
    theta
        .vertices()
        .iter()
        .map(|v| dot(&c, v) + base)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The robust margin of an rCBF-L row at a fixed `u` *as the QP formulates it*: the same block of rows that
/// [`RobustQp`] builds (box reduction for a box $\Theta$, the dual block $\mu$ otherwise, and the same
/// $\Psi_{min}$), with $u$ moved to the right-hand side and the constant replaced by a variable $\omega$ that is
/// maximised: $\max\{\omega : \exists\, t \text{ or } \mu \text{ with } \sum t + \sigma + \Psi_{min} + \tau u
/// \ge \omega, \dots\}$. Solved by Clarabel (at [`TOL`]); by LP duality it equals [`l_margin`] up to the
/// solver's accuracy. Meant for tests of the formulation.
///
/// Errors: [`RobustQpError::Dimension`], [`RobustQpError::NonFinite`], [`RobustQpError::SolverFailed`].
pub fn robust_l_value(
    theta: &Polytope,
    theta_d: &Polytope,
    row: &LRowData<'_>,
    u: &[f64],
) -> Result<f64, RobustQpError> {
    let (p, m) = (theta.dim(), u.len());
    if theta_d.dim() != p {
        return Err(RobustQpError::Dimension {
            what: "dimension of theta_d (= dimension of theta)",
            expected: p,
            found: theta_d.dim(),
        });
    }
    check_l_barrier(0, row, p, m)?;
    check_finite(("u", "value"), 0, u)?;
    let set = LSet::new(theta);
    let psi = DotSet::new(theta_d).psi_min(row.psi)?;
    let s: Vec<f64> = u
        .iter()
        .map(|v| if *v != 0.0 { v.abs() } else { 1.0 })
        .collect();
    let ut: Vec<f64> = u.iter().zip(&s).map(|(u, s)| u / s).collect();
    let (n_aux, n_eq) = (set.n_aux(), set.n_eq());
    let n_con = n_eq + set.n_ineq();
    let omega = n_aux;
    let pos = Pos {
        col: 0,
        eq: 0,
        ineq: n_eq,
        delta: None,
        omega: Some(omega),
    };
    let g = LGen {
        phi: row.phi,
        rho: row.rho,
        tau: row.tau,
        sign: 1.0,
        // The constant only shifts omega: it is added after the solve, so that a large one (Clarabel treats
        // bounds beyond 1e20 as infinite) does not reach the solver.
        k: 0.0,
    };
    let mut trip = Vec::new();
    let mut b = vec![0.0; n_con];
    let ns = fill_l(
        &mut Emit {
            trip: &mut trip,
            b: &mut b,
            u_fixed: Some(&ut),
        },
        &set,
        &s,
        &g,
        pos,
        0.0,
    );
    let (a, _) = build_csc(n_con, n_aux + 1, &trip);
    let pm = CscMatrix::zeros((n_aux + 1, n_aux + 1));
    let mut q = vec![0.0; n_aux + 1];
    q[omega] = -1.0;
    let mut cones = Vec::new();
    if n_eq > 0 {
        cones.push(SupportedConeT::ZeroConeT(n_eq));
    }
    cones.push(SupportedConeT::NonnegativeConeT(n_con - n_eq));
    let mut solver =
        DefaultSolver::new(&pm, &q, &a, &b, &cones, settings(TOL)).map_err(setup_error)?;
    solve_with_retry(&mut solver)?;
    match solver.solution.status {
        SolverStatus::Solved => Ok(ns * solver.solution.x[omega] + (row.sigma + psi)),
        other => Err(RobustQpError::SolverFailed {
            status: format!("{other:?}"),
        }),
    }
}
