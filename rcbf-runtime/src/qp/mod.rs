//! The QP layer: [`RobustQp`], one QP with robust rows of both kinds, mixed-monotone rows (rCBF-MM (5),
//! rCLF-MM (14)/(17b)) and robust-linear rows (rCBF-L (8), rCLF-L (16)), on a dense active-set solver or
//! Clarabel (docs/method.md, "The quadratic programs"); and [`FilterQp`], the paper's shared-split QP (10)
//! over Clarabel, kept standalone to check that formulation.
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
//! **Scaling** (as in [`FilterQp`]): $u = s \circ \tilde u$ with $s_j = \max(|\underline u_j|,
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
//! force one. The dense path (`vertex.rs`, `dense_path.rs`) writes each robust row as the linear rows of its
//! vertices — an MM row with $k$ uncertain entries of $L_g h$ as $2^k$ rows, an L row over a box as $2^{|K|}$ rows
//! for the parameters $K$ whose $\rho$ row is non-zero (the others are reduced in closed form), an L row over a
//! polytope as one row per vertex — exact, like the auxiliary-variable form, in only $m$ (+1 for $\delta$)
//! variables. It applies with at most [`DENSE_MAX_VARS`] variables, enumerated vertices for every polytopic
//! $\Theta$ and at most [`DENSE_MAX_ROWS`] rows in a step. Its rows are scaled and tightened like Clarabel's, its
//! answer goes through the same check, and a solve allocates nothing. An infeasible step leaves the conflicting
//! rows in [`RobustQp::conflict`] (the dense solver's Farkas certificate, also computed after a Clarabel solve),
//! and [`RobustQp::solve_max_margin`] gives the input that maximises the smallest normalised barrier margin (the
//! controllers' fallback). These two run only on infeasible steps and take up to [`DENSE_MAX_WIDE_ROWS`] rows (the
//! capacity is allocated at construction, as large as the layout can need): many more barriers than the QP path
//! itself, which hands steps beyond [`DENSE_MAX_ROWS`] rows to Clarabel. They need the dense path to apply to the
//! layout ([`DENSE_MAX_VARS`] variables, vertices for every polytopic $\Theta$).
//!
//! # Guarantees
//! Every Clarabel status other than `Solved` is an error (after one retry at Clarabel's default tolerances, as
//! in [`FilterQp`]). A returned $u$ lies in $\mathcal U$ (box: clamped; polytope: checked within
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
//!
//! # Where things are
//! * `mod.rs` (here): [`RobustQp`] and the strategy of a solve, written out in [`RobustQp::solve`]: the dense
//!   path, then Clarabel, the one `f64` check of an answer, and the rescue of a relaxed step reported
//!   infeasible; the shared tolerances.
//! * `rows.rs`: the rows ([`RobustRow`], [`AffineRow`], [`AffineClfRow`]) and [`Rows`], the slices a solve
//!   reads, with their validation.
//! * `layout.rs`: [`RobustQpLayout`], [`InputSet`], the validated structure, the parameter sets as the solvers
//!   use them, and the scaling (rows, $\delta$, objective).
//! * `vertex.rs` and `dense_path.rs`: the vertex rows and the dense solve; `clarabel_path.rs`: the
//!   auxiliary-variable form over Clarabel and [`robust_l_value`]; `verify.rs`: the check of an answer,
//!   [`l_margin`] and [`l_clf_max`]; `max_margin.rs`: the fallback [`RobustQp::solve_max_margin`];
//!   `error.rs`: [`RobustQpError`], [`RowKind`], [`RowRef`]; `filter_qp.rs`: [`FilterQp`].
//!
//! [`Polytope`]: crate::polytope::Polytope
//! [`Polytope::new`]: crate::polytope::Polytope::new
//! [`Polytope::min_linear`]: crate::polytope::Polytope::min_linear

// The assembly, scaling and verification loops index several parallel slices (data, scales, rows) by the same
// input or parameter index; index loops read more clearly than zips there.
#![allow(clippy::needless_range_loop)]

use std::fmt;

mod clarabel_path;
mod dense_path;
mod error;
pub mod filter_qp;
mod layout;
mod max_margin;
mod rows;
mod verify;
mod vertex;

pub use clarabel_path::robust_l_value;
pub use error::{RobustQpError, RowKind, RowRef};
pub use filter_qp::{FilterQp, QpError};
pub use layout::{InputSet, RobustQpLayout, MAX_VERTEX_COST, MAX_VERTEX_DIM};
pub use max_margin::MaxMarginSolution;
pub(crate) use rows::{zero_affine_clf_row, zero_affine_row, zero_mm_row, RowStore};
pub use rows::{AffineClfRow, AffineRow, RobustRow, Rows};
pub use verify::{l_clf_max, l_margin};
pub use vertex::{
    MAX_ROWS as DENSE_MAX_ROWS, MAX_VARS as DENSE_MAX_VARS, MAX_WIDE_ROWS as DENSE_MAX_WIDE_ROWS,
};

use clarabel_path::ClarabelPath;
use dense_path::DenseOutcome;
use layout::{Objective, Structure};
use vertex::{DensePath, Width};

// ----------------------------------------------------------------------------------------------------------
// Tolerances, shared by both QPs.

/// Margin (normalised units: the row divided by its largest coefficient in scaled units) by which every robust
/// row is tightened, so that an answer within the solver's feasibility tolerance still satisfies the
/// untightened row. [`RobustQp`] drops it when the tightened problem is infeasible; [`FilterQp`] uses
/// $\min(\text{ROW\_MARGIN}, \tfrac12 \mathrm{slack}_i)$ for row $i$, where $\mathrm{slack}_i$ is how much the
/// row alone could be over-satisfied inside the box (normalised), so that a row feasible in the box on its own
/// never becomes infeasible because of the margin. In input units the margin moves the answer by at most about
/// $10^{-9}$ of the box size.
pub const ROW_MARGIN: f64 = 1e-9;

/// Clarabel's duality-gap tolerance (absolute and relative) of the first attempt of every solve, and in
/// [`RobustQp`] its feasibility tolerance as well.
///
/// Clarabel's default (`1e-8`) is too loose for the answer $u$: the optimal value contains a constant of the
/// size of $\tfrac12 \tilde k^\top \tilde H \tilde k$ and the objective is flat (quadratic) around an interior
/// optimum, so a gap of $10^{-8}$ leaves $u$ off by up to about $\sqrt{10^{-8}}$ of the scale. Measured on the
/// random 1-input tests of [`FilterQp`]: errors up to $3.6\cdot10^{-6} s$ with `1e-8`, below
/// $2\cdot10^{-7} s$ with `1e-10`. [`RobustQp`] tightens the feasibility tolerance too, because the equality
/// rows of polytopic L rows enter the robust margin through $\mu$. When the tight tolerance cannot be reached
/// (Clarabel ends with `AlmostSolved`, `InsufficientProgress`, ... — observed in about 1 of 2000 random
/// instances) the solve is repeated once at [`TOL_RETRY`]; the answer is checked against the rows either way.
pub const TOL: f64 = 1e-10;

/// Clarabel's default tolerance, used for the one retry when [`TOL`] cannot be reached.
pub const TOL_RETRY: f64 = 1e-8;

/// Relative tolerance of the final `f64` check of every row of both QPs (see the module documentation).
pub const VERIFY_TOL: f64 = 1e-9;

// ----------------------------------------------------------------------------------------------------------
// The solver choice and the answer.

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

/// The scales of one solve: $d_s$ ($\delta = d_s \tilde\delta$) and the objective scale $c$ ($\tilde H = S H S
/// / c$).
#[derive(Clone, Copy, Debug)]
struct Scales {
    ds: f64,
    c_obj: f64,
}

/// How a pass over the solvers ended without an error.
#[derive(Clone, Copy, Debug)]
enum Pass {
    /// An answer that passed the check: $\delta$ (`u` holds $u$, `used` the solver).
    Solved(f64),
    /// The named solver found the rows infeasible.
    Infeasible(QpSolver),
}

/// Which pass over the solvers a step is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stage {
    /// The step as given: the dense solver's infeasibility certificate is final.
    First,
    /// The re-solve of a relaxed step reported infeasible: the barrier rows are known feasible (or could not be
    /// checked), so a dense "infeasible" is rounding and Clarabel, when the choice allows it, gets a say.
    Rescue,
}

// ----------------------------------------------------------------------------------------------------------
// The QP.

/// The robust QP with a fixed layout, reused from step to step.
pub struct RobustQp {
    st: Structure,
    clarabel: ClarabelPath,
    dense: Option<Box<DensePath>>,
    choice: QpSolver,
    /// The scaled objective of the current step.
    obj: Objective,
    /// $\Psi_{min}$ of every L barrier row at the current step.
    psi: Vec<f64>,
    /// Work space of the check ($c = \phi + \rho u$ of an L row).
    c: Vec<f64>,
    u: Vec<f64>,
    /// The margin of every row at `u`: MM barriers, MM CLFs, L barriers, L CLFs.
    margins: Vec<f64>,
    iterations: u32,
    /// Max-margin stages: the level of each fixed barrier, and which barriers block (MM first, then L).
    fixed: Vec<Option<f64>>,
    block: Vec<bool>,
    conflict: Vec<RowRef>,
    used: QpSolver,
}

impl fmt::Debug for RobustQp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (n_var, n_con) = self.size();
        f.debug_struct("RobustQp")
            .field("n_input", &self.st.m)
            .field("input_set", &self.st.input)
            .field("mm_barriers", &self.st.n_mm_barriers)
            .field("mm_clfs", &self.st.n_mm_clfs)
            .field("l_barriers", &self.st.l_barriers.len())
            .field("l_clfs", &self.st.l_clfs.len())
            .field("n_var", &n_var)
            .field("n_con", &n_con)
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
        let st = Structure::new(layout)?;
        let clarabel = ClarabelPath::new(&st)?;
        let dense = DensePath::new(&st).map(Box::new);
        if choice == QpSolver::Dense && dense.is_none() {
            return Err(RobustQpError::DenseNotApplicable {
                reason: "more variables than DENSE_MAX_VARS, or a polytopic theta without enumerated vertices",
            });
        }
        let (m, n_barriers) = (st.m, st.n_mm_barriers + st.l_barriers.len());
        Ok(RobustQp {
            choice,
            dense,
            clarabel,
            obj: Objective::new(m),
            psi: vec![0.0; st.l_barriers.len()],
            c: vec![0.0; st.p_max()],
            u: vec![0.0; m],
            margins: vec![0.0; st.n_rows()],
            iterations: 0,
            fixed: vec![None; n_barriers],
            block: vec![false; n_barriers],
            conflict: Vec::with_capacity(DENSE_MAX_VARS + 2),
            used: QpSolver::Clarabel,
            st,
        })
    }

    /// Number of inputs $m$.
    pub fn n_input(&self) -> usize {
        self.st.m
    }

    /// Forgets the dense solver's warm start ([`DenseQp::forget_warm_start`](crate::dense::DenseQp)): the
    /// next solve is the one a newly built QP would make on the same data. (Clarabel keeps no warm start.)
    pub fn forget_warm_start(&mut self) {
        if let Some(d) = self.dense.as_mut() {
            d.qp.forget_warm_start();
        }
    }

    /// Number of variables and of constraints of the Clarabel problem.
    pub fn size(&self) -> (usize, usize) {
        self.clarabel.size()
    }

    /// Clarabel's iteration count of the last solve (all attempts; 0 if Clarabel was not reached).
    pub fn iterations(&self) -> u32 {
        self.iterations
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

    /// Solves the QP for $H$ (`h`, full symmetric positive definite `m x m`, row-major), the reference $k$
    /// (`reference`, length $m$) and the rows (exactly as many of each kind as in the layout; L rows with the
    /// $p$ of their sets).
    ///
    /// The strategy:
    /// 1. validate the data, compute $\Psi_{min}$ of every L barrier row, scale $H$, $k$ and $\delta$;
    /// 2. one pass over the solvers of the choice: the dense path (unless [`QpSolver::Clarabel`]), then
    ///    Clarabel (unless [`QpSolver::Dense`], or the dense answer passed); every answer gets the one `f64`
    ///    check, and a dense answer that fails it goes on to Clarabel with [`QpSolver::Auto`];
    /// 3. a relaxed step reported infeasible is rescued (see "Relaxation" in the module documentation); an
    ///    infeasibility that Clarabel reported gets its conflict set from the dense solver.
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
        reference: &[f64],
        rows: Rows<'_>,
    ) -> Result<RobustSolution<'_>, RobustQpError> {
        self.iterations = 0;
        self.conflict.clear();
        self.check_step(reference, rows)?;
        let c_obj = self.obj.load_h(h, &self.st.s)?;
        let sc = Scales {
            ds: self.st.delta_scale(rows, c_obj),
            c_obj,
        };
        self.obj.set_reference(reference, &self.st.s);
        let delta = match self.run(rows, sc, Stage::First)? {
            Pass::Solved(delta) => delta,
            Pass::Infeasible(_) if self.st.relax.is_some() => {
                self.relax_rescue(reference, rows, sc)?
            }
            Pass::Infeasible(solver) => {
                if solver == QpSolver::Clarabel {
                    // The conflict set from the dense solver's certificate, with its full row capacity
                    // (`DENSE_MAX_WIDE_ROWS`): only infeasible steps take this path.
                    let _ = self.solve_dense(rows, sc, Width::Wide);
                }
                return Err(RobustQpError::Infeasible);
            }
        };
        // A rescued step may leave the conflict set of its first pass behind.
        self.conflict.clear();
        let (mm_barrier_margins, mm_clf_margins, l_barrier_margins, l_clf_margins) =
            self.margins_by_kind();
        Ok(RobustSolution {
            u: &self.u,
            delta,
            mm_barrier_margins,
            mm_clf_margins,
            l_barrier_margins,
            l_clf_margins,
            solver: self.used,
        })
    }

    /// Checks the reference and the rows, and computes $\Psi_{min}$ of every L barrier row.
    fn check_step(&mut self, reference: &[f64], rows: Rows<'_>) -> Result<(), RobustQpError> {
        rows::check_len("k", reference, self.st.m)?;
        if let Some(j) = reference.iter().position(|v| !v.is_finite()) {
            return Err(RobustQpError::NonFinite {
                what: format!("k[{j}]"),
            });
        }
        self.st.check_rows(&rows)?;
        for ((psi, row), set) in self
            .psi
            .iter_mut()
            .zip(rows.l_barriers)
            .zip(&self.st.l_barriers)
        {
            *psi = set.theta_d.psi_min(&row.psi)?;
        }
        Ok(())
    }

    /// One pass over the solvers of the choice at the scales `sc`, until an answer passes the check (the one
    /// place that checks an answer of either solver).
    fn run(&mut self, rows: Rows<'_>, sc: Scales, stage: Stage) -> Result<Pass, RobustQpError> {
        let order: &[QpSolver] = match self.choice {
            QpSolver::Auto => &[QpSolver::Dense, QpSolver::Clarabel],
            QpSolver::Dense => &[QpSolver::Dense],
            QpSolver::Clarabel => &[QpSolver::Clarabel],
        };
        for (i, &solver) in order.iter().enumerate() {
            let last = i + 1 == order.len();
            let delta = if solver == QpSolver::Dense {
                match self.solve_dense(rows, sc, Width::Qp)? {
                    DenseOutcome::Solved(delta) => delta,
                    DenseOutcome::Infeasible if last || stage == Stage::First => {
                        return Ok(Pass::Infeasible(solver))
                    }
                    DenseOutcome::NotApplicable(reason) if last => {
                        return Err(RobustQpError::DenseNotApplicable { reason })
                    }
                    DenseOutcome::Failed(reason) if last => {
                        return Err(RobustQpError::DenseFailed { reason })
                    }
                    DenseOutcome::Infeasible
                    | DenseOutcome::NotApplicable(_)
                    | DenseOutcome::Failed(_) => continue,
                }
            } else {
                self.used = QpSolver::Clarabel;
                match self.solve_clarabel(rows, sc) {
                    Ok(delta) if delta.is_finite() => delta,
                    Ok(delta) => {
                        return Err(RobustQpError::SolverFailed {
                            status: format!("the relaxation delta of the answer is {delta}"),
                        })
                    }
                    Err(RobustQpError::Infeasible) => return Ok(Pass::Infeasible(solver)),
                    Err(e) => return Err(e),
                }
            };
            match self.verify(rows, delta) {
                Ok(()) => {
                    self.used = solver;
                    return Ok(Pass::Solved(delta));
                }
                Err(e) if last => return Err(e),
                // A dense answer that fails the check (rounding: a reference far outside the input set, say)
                // is retried with Clarabel rather than reported.
                Err(_) => {}
            }
        }
        // Not reached: the last solver of every order answers, fails or reports infeasibility.
        Err(RobustQpError::SolverFailed {
            status: "no solver applies".to_string(),
        })
    }

    /// A relaxed step that a solver reported infeasible. The CLF rows hold for a large enough $\delta$, so the
    /// step is infeasible only if the barrier rows and $\mathcal U$ are; the report is usually the scale $d_s$
    /// of $\delta$ (clamped by `Structure::delta_scale` to keep the weight of $\tilde\delta^2$ below `1e8`),
    /// which leaves the needed $\tilde\delta$ huge, so that the solver loses the $\delta$ direction.
    ///
    /// 1. The barrier rows alone (dense path, when it applies): infeasible means the step is (the conflict
    ///    set is theirs); otherwise their optimum $u_0$ and the $\delta_0$ the CLF rows need there give the
    ///    bound $\delta^* \le \bar\delta = \sqrt{\delta_0^2 + \tfrac12 (u_0 - k)^\top H (u_0 - k) / p}$ (the
    ///    optimum costs no more than $(u_0, \delta_0)$). Without the dense path $\bar\delta$ is the largest
    ///    $\delta$ the CLF rows can ask for over the bounding box of $\mathcal U$.
    /// 2. The step is solved again with $d_s = \bar\delta$ (not clamped), one more pass over the solvers.
    ///
    /// On success `self.u` holds the verified $u$, `self.used` the solver, and the result is $\delta$. When
    /// the re-solve fails although the barrier rows are feasible the error is [`RobustQpError::DenseFailed`]
    /// or [`RobustQpError::SolverFailed`], not `Infeasible`.
    fn relax_rescue(
        &mut self,
        reference: &[f64],
        rows: Rows<'_>,
        sc: Scales,
    ) -> Result<f64, RobustQpError> {
        let p = self.st.relax.expect("relax_rescue needs a relaxation");
        let mut bound = None;
        let mut barriers_feasible = false;
        match self.solve_dense(rows.barriers_only(), sc, Width::Wide)? {
            DenseOutcome::Infeasible => return Err(RobustQpError::Infeasible),
            DenseOutcome::Solved(_) => {
                barriers_feasible = true;
                self.evaluate(rows, 0.0)?;
                let (_, mm_clf, _, l_clf) = self.margins_by_kind();
                let d0 = mm_clf.iter().chain(l_clf).fold(0.0f64, |a, v| a.max(-v));
                let cost = self.obj.cost(&self.u, reference, &self.st.s);
                bound = Some((d0 * d0 + sc.c_obj * cost.max(0.0) / p).sqrt());
            }
            DenseOutcome::NotApplicable(_) | DenseOutcome::Failed(_) => {}
        }
        let bound = bound.unwrap_or_else(|| self.st.delta_bound(rows));
        let ds = if bound.is_finite() && bound > 0.0 {
            bound
        } else {
            sc.ds
        };
        match self.run(rows, Scales { ds, ..sc }, Stage::Rescue)? {
            Pass::Solved(delta) => Ok(delta),
            Pass::Infeasible(solver) => {
                self.conflict.clear();
                const WHY: &str =
                    "a relaxed step reported infeasible although the barrier rows are feasible";
                Err(match (barriers_feasible, solver) {
                    (false, _) => RobustQpError::Infeasible,
                    (true, QpSolver::Dense) => RobustQpError::DenseFailed { reason: WHY },
                    (true, _) => RobustQpError::SolverFailed {
                        status: WHY.to_string(),
                    },
                })
            }
        }
    }
}
