//! A dense solver for small strictly convex QPs: the dual active-set method of Goldfarb and Idnani.
//!
//! [`DenseQp`] solves
//! $$\min_z \tfrac12 z^\top G z + c^\top z \quad\text{s.t.}\quad a_i^\top z \ge b_i,\ i = 1, \dots, r,$$
//! with $G$ symmetric positive definite, $z \in \mathbb R^n$. It is meant for the QPs of a safety filter or a
//! CLF-CBF controller: a few inputs and a relaxation (n up to a few tens), a few dozen rows, solved at every
//! control period. Every buffer is allocated by [`DenseQp::new`] for the largest `(n, r)` it will see; a solve
//! allocates nothing.
//!
//! # Method
//! Goldfarb & Idnani, "A numerically stable dual method for solving strictly convex quadratic programs",
//! Math. Programming 27 (1983). With $G = L L^\top$ the method keeps $J = L^{-\top} Q$ and the upper triangular
//! $R$ of the QR factorisation of $L^{-1} N$, where $N$ holds the normals of the active rows, so that
//! $J^\top N = [R; 0]$. It starts at the unconstrained minimiser $-G^{-1}c$ (dual feasible, with no active row)
//! and adds a violated row at a time; a row whose multiplier would turn negative is dropped on the way. Every
//! iterate is dual feasible, so the primal objective increases monotonically, no row is ever added twice in a
//! row and the method ends after finitely many steps (in exact arithmetic). When a violated row cannot be made
//! feasible (its normal is a non-negative combination of the active normals, with no active multiplier to
//! release), the problem is infeasible: the violated row and the active rows with non-zero weight in that
//! combination form an infeasible subset ([`DenseQp::conflict`]), a Farkas certificate.
//!
//! Updates of $J$ and $R$ use Givens rotations, as in the paper; nothing is refactorised during a solve.
//!
//! **Code.** This module holds the data, the objective (its Jacobi scaling, its Cholesky factorisation and
//! $L^{-\top}$, computed on nalgebra by the crate's private `linalg` module) and the answer;
//! `dense/active_set.rs` the solve: the choice of the row to add, the primal and dual steps, the Givens updates
//! of $J$ and $R$ (hand-written: nalgebra has no update of a QR factorisation, and its rotations overflow where
//! `hypot` does not, see `linalg`), the infeasibility certificates, the refinement and the final check.
//!
//! **Scaling.** The method works in the variables $y = D^{-1} z$, $D = \mathrm{diag}(G)^{-1/2}$ (Jacobi
//! scaling: $\tilde G = D G D$ has unit diagonal, the rows become $D a_i$), so that variables on very
//! different scales do not cost the small ones their accuracy; [`DenseQp::z`] is $D y$. The tolerances below
//! are in these variables.
//!
//! **Warm start.** Among the violated rows, a row that was active at the previous solve is added first (then
//! the most violated by normalised distance). For a control loop, where the active set changes rarely from one
//! period to the next, the first additions are then usually the final active set. Before any of that, when
//! at most two rows were active at the previous solve (the usual case for a few inputs), the optimum on
//! exactly those rows is computed in closed form (a 1×1 or 2×2 system for the multipliers) and taken if it
//! meets every condition under which the iteration reports an optimum: non-negative multipliers, the active
//! rows held to `FINAL_TOL / 4` and every row passing the final check below. Otherwise the iteration runs
//! from the unconstrained minimiser as it would have (`DenseQp::warm_optimum` in `dense/active_set.rs`). An
//! optimum that the iteration finds on at most two active rows is replaced by the same closed form on that set
//! (if it passes the same checks), so that the answer is the same bits whichever way the set was found: it
//! does not depend on the previous solve.
//!
//! **Objective.** A controller passes the same $G$ at every step but for the relaxation's weight, a
//! diagonal entry of a variable that no off-diagonal entry couples to another; after Jacobi scaling that
//! entry is 1 whatever the weight, so $\tilde G$, its factor and $J_0$ do not change. [`DenseQp::set_objective`]
//! therefore compares the lower triangle of $G$ bitwise with the factored one (a changed diagonal entry is
//! allowed on an uncoupled variable) and then only recomputes the scaling and $\tilde c$, not $\tilde G$;
//! when $\tilde c$ too is bitwise the last one (a constant reference) the unconstrained minimiser is kept.
//! Every value is the one the full computation gives, to the bit (the test
//! `shortcuts_match_the_full_computation_bit_for_bit` compares both over a controller-like sequence).
//!
//! **Small sizes.** The loops over the rows (their scaling, the final check, the closed form of the warm
//! start) run with the number of variables as a constant up to 4 (`fixed_n!`), so that they are unrolled
//! without bounds checks; the finiteness of the data is one running sum (infinite or NaN when an entry is),
//! with the scans that name a bad entry only when it is not finite. The operations and their order are the
//! same at every size, and so are the results.
//!
//! **Tolerances.** A row counts as violated when $a_i^\top y - b_i < -\epsilon_i$ with
//! $\epsilon_i =$ [`FEAS_TOL`] $\cdot \max(1, |b_i|, \sum_k |a_{ik} y_k|, \sum_k |a_{ik}|\, y^{max}_k)$
//! ($y^{max}_k$ the largest $|y_k|$ of the unconstrained minimiser and of every iterate so far: the path can
//! run through values far larger than the answer, and their rounding stays in every later iterate); a
//! direction counts as zero when $\|J_2^\top a\|^2 \le$ [`DEP_TOL`]$^2 \|J^\top a\|^2$ (the new normal is,
//! to rounding, in the span of the active normals). Callers that need a row to hold exactly tighten it
//! beforehand (the robust QP tightens every row by [`crate::qp::ROW_MARGIN`] and re-checks the
//! answer). A step length that overflows is [`DenseError::NonFinite`].
//!
//! **Infeasibility claims.** A dependent violated row $a_p = N r$, $r \le 0$, is reported infeasible only when
//! the Farkas certificate holds in the data: the gap $b_p - r^\top b_N$ exceeds the row's feasibility tolerance
//! plus the rounding of the certificate and of the iterates, [`FEAS_TOL`] $(|b_p| + \sum_j |r_j b_j| + \sum_k
//! (|a_{pk}| + \sum_j |r_j a_{jk}|)\, y^{max}_k)$. Otherwise the row holds wherever the active rows do and its
//! violation is the rounding of the iterate (e.g. the two rows $y_j \ge 0$, $-y_j \ge 0$ of a fixed
//! variable after large excursions of the others): it is set aside until the next addition to the active set,
//! and the other violated rows are tried. If the solve would end with a row still set aside and violated
//! beyond $\epsilon_i + 4 \rho \max(|b_i|, \sum_k |a_{ik} y_k|)$, $\rho$ the largest relative residual of
//! an active row (the accuracy the solve reached: active rows hold with equality in exact arithmetic), its
//! certificate stands and the answer is [`DenseStatus::Infeasible`].
//!
//! **Refinement.** An optimum is refined by up to two steps that remove the residual of the active rows
//! (`DenseQp::refine`), each kept only if it lowers that residual, keeps the multipliers non-negative and
//! makes no row worse than the worst one was.
//!
//! **Final check.** The tolerances above grow with the largest iterate, so that rounding on the way is not
//! mistaken for infeasibility; with data spanning hundreds of orders of magnitude (diagonal entries of $G$
//! 1e300 apart, a row with entries 1e-139 and 1) the path can run through values so large that this allowance
//! swamps a row that the answer violates outright. Before `Optimal` is reported, every row is therefore
//! checked at the answer against a tolerance that does not depend on the path: row $i$ passes when
//! $a_i^\top y - b_i \ge -(\epsilon + \min(4\rho, \epsilon_f)) \max(1, |b_i| + \sum_k |a_{ik} y_k|)$, with
//! $\epsilon =$ [`FEAS_TOL`], $\epsilon_f =$ [`FINAL_TOL`] and $\rho$ the largest relative residual of an
//! active row. This allowance is never smaller than the one the iterations use once $y^{max}$ is reset to
//! $|y|$, so a failing row is one the method will act on: it goes on from the current active set with that
//! reset (the row is added, or found implied, or infeasible with a certificate), at most [`FINAL_PASSES`]
//! times. An answer that still fails is [`DenseError::Inaccurate`], never `Optimal`. The check costs one pass
//! over the rows, O(rows · n), and allocates nothing; it is skipped when it cannot fail: the last search for
//! a violated row ran at the same point with allowances no larger than the final ones, no row is set aside,
//! and the active rows' residual is below `FINAL_TOL / 4` (the usual case in a control loop).
//!
//! The answer is primal and dual: [`DenseQp::z`], [`DenseQp::multipliers`] (one per row, zero for inactive
//! rows), so that the KKT conditions $G z + c = \sum_i \lambda_i a_i$, $\lambda \ge 0$, $a_i^\top z \ge b_i$,
//! $\lambda_i (a_i^\top z - b_i) = 0$ can be checked by the caller ([`DenseQp::kkt_residual`]).

// The factor updates index several square buffers by row and column; index loops read more clearly there.
#![allow(clippy::needless_range_loop)]

/// Calls the method `$f::<N>` of `$s` with the number of variables `$n` as the constant `N` for `n` up to 4
/// (the QPs of a control step: one to three inputs and the relaxation), and `$f::<0>` (`n` read at run time)
/// otherwise. The methods' loops then have constant trip counts at the small sizes and are unrolled without
/// bounds checks; each computes the same operations in the same order whatever `N` is, so the results are the
/// same bits. (Measured with callgrind: the row loops of a solve took about half the instructions at `n = 4`.)
macro_rules! fixed_n {
    ($n:expr, $s:ident . $f:ident ( $($arg:expr),* $(,)? )) => {
        match $n {
            1 => $s.$f::<1>($($arg),*),
            2 => $s.$f::<2>($($arg),*),
            3 => $s.$f::<3>($($arg),*),
            4 => $s.$f::<4>($($arg),*),
            _ => $s.$f::<0>($($arg),*),
        }
    };
}

pub(crate) use fixed_n;

/// The number of variables in a method called through `fixed_n!`: the constant `N`, or `n` when `N` is 0.
#[inline(always)]
pub(crate) fn dim<const N: usize>(n: usize) -> usize {
    debug_assert!(N == 0 || N == n);
    if N == 0 {
        n
    } else {
        N
    }
}

mod active_set;

use crate::dimension::DimensionError;
use crate::linalg::Cholesky;

/// Relative feasibility tolerance of a row (see the module documentation).
pub const FEAS_TOL: f64 = 1e-13;

/// Relative tolerance below which the primal step direction counts as zero.
pub const DEP_TOL: f64 = 1e-12;

/// Largest relative allowance for the residual of the active rows in the final check of an optimum (module
/// documentation, "Final check").
pub const FINAL_TOL: f64 = 1e-9;

/// How many times a solve goes on after an optimum that fails the final check, before it reports
/// [`DenseError::Inaccurate`].
pub const FINAL_PASSES: u32 = 2;

/// How a [`DenseQp::solve`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DenseStatus {
    /// The optimum: [`DenseQp::z`] satisfies every row within the final check's tolerance (module
    /// documentation, "Final check") and the multipliers are non-negative.
    Optimal,
    /// No point satisfies every row; [`DenseQp::conflict`] lists an infeasible subset of rows.
    Infeasible,
    /// The iteration limit ([`DenseQp::max_iterations`]) was reached: rounding made the method cycle. Not an
    /// answer.
    MaxIterations,
}

/// Errors of [`DenseQp::set_objective`] and [`DenseQp::solve`] (bad data; the solve itself reports
/// [`DenseStatus`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DenseError {
    /// More variables or rows than the capacity given to [`DenseQp::new`], or slices of the wrong length.
    #[error("dense qp: {0}")]
    Dimension(#[from] DimensionError),
    /// A NaN or infinite entry.
    #[error("dense qp: non-finite entry {index} of {what}")]
    NonFinite {
        /// Which argument.
        what: &'static str,
        /// Index of the entry.
        index: usize,
    },
    /// The Cholesky factorisation of $G$ met a pivot that is not positive (relative to its own diagonal entry).
    #[error("dense qp: the objective matrix is not positive definite (pivot {column})")]
    NotPositiveDefinite {
        /// The column of the failing pivot.
        column: usize,
    },
    /// [`DenseQp::solve`] was called before [`DenseQp::set_objective`].
    #[error("dense qp: solve called before set_objective")]
    NoObjective,
    /// The method ended at a point that violates this row beyond the final check's tolerance (module
    /// documentation, "Final check"), also after going on from there: rounding (data spanning hundreds of
    /// orders of magnitude) left no answer it can vouch for. Not an answer, and no claim of infeasibility.
    #[error(
        "dense qp: the method ended with row {row} violated beyond the final check (rounding)"
    )]
    Inaccurate {
        /// The violated row.
        row: usize,
    },
}

/// A reusable Goldfarb–Idnani solver with fixed capacity (see the module documentation).
#[derive(Clone, Debug)]
pub struct DenseQp {
    cap_n: usize,
    cap_r: usize,
    n: usize,
    has_objective: bool,
    /// $G$ (row-major, stride `cap_n`), kept for [`DenseQp::kkt_residual`].
    g: Vec<f64>,
    c: Vec<f64>,
    /// $J$, row-major with stride `cap_n`.
    j: Vec<f64>,
    /// $J$ at the unconstrained start, $L^{-\top}$.
    j0: Vec<f64>,
    /// The Cholesky factor $L$ of the scaled $\tilde G$.
    chol: Cholesky,
    /// $R$, upper triangular, row-major with stride `cap_n`.
    r: Vec<f64>,
    /// The iterate in the scaled variables $y = D^{-1} z$.
    z: Vec<f64>,
    z0: Vec<f64>,
    /// The answer $z = D y$ of the last solve.
    zout: Vec<f64>,
    /// The largest $|y_k|$ of the unconstrained minimiser and of every iterate of the current solve.
    ymax: Vec<f64>,
    /// The Jacobi scaling $D = \mathrm{diag}(G)^{-1/2}$, the scaled $\tilde G = D G D$ and $\tilde c = D c$.
    dsc: Vec<f64>,
    gs: Vec<f64>,
    cs: Vec<f64>,
    /// The number of variables of the $\tilde G$ whose factor `chol` and `j0` hold (0: none). A controller
    /// with a constant cost passes the same $G$ at every step, and its scaled $\tilde G$ is then bitwise the
    /// same (the relaxation's diagonal weight, which changes with the step, scales to 1): the factorisation
    /// is reused instead of recomputed, which gives bit for bit the same factor.
    factored_n: usize,
    /// Whether `g` holds the (symmetrised) matrix whose scaled $\tilde G$ `chol` and `j0` factor, up to the
    /// diagonal entries of the variables that `coupled` says are not coupled (see `DenseQp::keeps_factor`).
    g_factored: bool,
    /// Per variable: whether an off-diagonal entry of its row of `g` is non-zero.
    coupled: Vec<bool>,
    /// The rows of the current solve in the scaled variables, $\tilde a_i = D a_i$ (`cap_r x cap_n`).
    ascaled: Vec<f64>,
    d: Vec<f64>,
    step: Vec<f64>,
    rdir: Vec<f64>,
    /// Multipliers of the active rows, plus one slot for the row being added.
    u: Vec<f64>,
    active: Vec<usize>,
    q: usize,
    is_active: Vec<bool>,
    was_active: Vec<bool>,
    /// The rows where `was_active` is true (the active set of the last optimum), increasing: `warm[..n_warm]`.
    warm: Vec<usize>,
    n_warm: usize,
    /// Rows set aside until the next addition: implied by the active rows (see "Infeasibility claims").
    skip: Vec<bool>,
    skipped: bool,
    lambda: Vec<f64>,
    conflict: Vec<usize>,
    iterations: u32,
    max_iterations: u32,
    rows: usize,
}

impl DenseQp {
    /// A solver for up to `max_vars` variables and `max_rows` rows. All memory is allocated here.
    pub fn new(max_vars: usize, max_rows: usize) -> DenseQp {
        let n2 = max_vars * max_vars;
        DenseQp {
            cap_n: max_vars,
            cap_r: max_rows,
            n: 0,
            has_objective: false,
            g: vec![0.0; n2],
            c: vec![0.0; max_vars],
            j: vec![0.0; n2],
            j0: vec![0.0; n2],
            chol: Cholesky::with_capacity(max_vars),
            r: vec![0.0; n2],
            z: vec![0.0; max_vars],
            z0: vec![0.0; max_vars],
            zout: vec![0.0; max_vars],
            ymax: vec![0.0; max_vars],
            dsc: vec![1.0; max_vars],
            gs: vec![0.0; n2],
            cs: vec![0.0; max_vars],
            factored_n: 0,
            g_factored: false,
            coupled: vec![true; max_vars],
            ascaled: vec![0.0; max_vars * max_rows],
            d: vec![0.0; max_vars],
            step: vec![0.0; max_vars],
            rdir: vec![0.0; max_vars],
            u: vec![0.0; max_vars + 1],
            active: vec![0; max_vars],
            q: 0,
            is_active: vec![false; max_rows],
            was_active: vec![false; max_rows],
            warm: vec![0; max_vars],
            n_warm: 0,
            skip: vec![false; max_rows],
            skipped: false,
            lambda: vec![0.0; max_rows],
            conflict: Vec::with_capacity(max_vars + 1),
            iterations: 0,
            max_iterations: 0,
            rows: 0,
        }
    }

    /// The capacity `(max_vars, max_rows)`.
    pub fn capacity(&self) -> (usize, usize) {
        (self.cap_n, self.cap_r)
    }

    /// Forgets the warm start: the next [`DenseQp::solve`] adds its rows in the order of a first solve (the
    /// most violated first), not the rows active at the last optimum first. Its answer is then a function of
    /// the data alone, whatever was solved before (the batch API needs that to be deterministic).
    pub fn forget_warm_start(&mut self) {
        self.was_active.iter_mut().for_each(|a| *a = false);
        self.n_warm = 0;
    }

    /// Sets $G$ (`n x n`, row-major, symmetric positive definite; only the lower triangle is read) and $c$
    /// (length `n`), factorises $G$ and computes the unconstrained minimiser. The warm-start memory is kept
    /// when `n` is unchanged.
    pub fn set_objective(&mut self, g: &[f64], c: &[f64]) -> Result<(), DenseError> {
        let n = c.len();
        if n > self.cap_n {
            return Err(DimensionError {
                what: "number of variables (capacity)",
                expected: self.cap_n,
                found: n,
            }
            .into());
        }
        DimensionError::check("objective matrix (n * n)", n * n, g.len())?;
        // (`x * 0.0` is 0 for a finite `x` and NaN otherwise; the scans that name the entry run only then.)
        let zero = g.iter().chain(c).fold(0.0, |acc, v| acc + v * 0.0);
        if zero != 0.0 {
            if let Some(i) = g.iter().position(|v| !v.is_finite()) {
                return Err(DenseError::NonFinite {
                    what: "objective matrix",
                    index: i,
                });
            }
            if let Some(i) = c.iter().position(|v| !v.is_finite()) {
                return Err(DenseError::NonFinite {
                    what: "linear term",
                    index: i,
                });
            }
        }
        // Whether `z0` is the unconstrained minimiser of the last objective (which `set_objective_n` may keep).
        let had_objective = self.has_objective;
        self.has_objective = false;
        fixed_n!(n, self.set_objective_n(g, c, had_objective))
    }

    /// Whether the (checked) `g` is the matrix whose scaled $\tilde G$ is factored, but for diagonal entries
    /// of variables that no off-diagonal entry couples to another: then $\tilde G$ is bitwise the factored
    /// one (1 on those diagonal entries, and the off-diagonal ones $d_i g_{ik} d_k = \pm 0$ whatever $d_i$ is),
    /// and [`DenseQp::set_objective`] keeps its factor without forming $\tilde G$ again. This is the case of
    /// a controller's QP at every step: a constant cost and the relaxation's weight, which changes with the
    /// step, on a variable of its own.
    fn keeps_factor<const N: usize>(&self, g: &[f64]) -> bool {
        let n = dim::<N>(self.n);
        if !(self.g_factored && self.factored_n == n && g.len() == n * n) {
            return false;
        }
        let s = self.cap_n;
        let mut same = true;
        for i in 0..n {
            let (gi, own) = (&g[i * n..(i + 1) * n], &self.g[i * s..i * s + n]);
            // The lower triangle is the one read.
            for k in 0..i {
                same &= gi[k].to_bits() == own[k].to_bits();
            }
            same &= gi[i].to_bits() == own[i].to_bits() || !self.coupled[i];
        }
        same
    }

    /// [`DenseQp::set_objective`] after the checks of its arguments, with `n` as the constant `N`
    /// (`fixed_n!`).
    fn set_objective_n<const N: usize>(
        &mut self,
        g: &[f64],
        c: &[f64],
        had_objective: bool,
    ) -> Result<(), DenseError> {
        let n = dim::<N>(c.len());
        let s = self.cap_n;
        if n == self.n && self.keeps_factor::<N>(g) {
            // The same values as below, without the symmetrisation, the scaled matrix and its comparison
            // with the factored one (`keeps_factor`): only the diagonal, the scaling and the linear term.
            let mut same_cs = had_objective;
            for i in 0..n {
                let gii = g[i * n + i];
                self.g[i * s + i] = gii;
                if gii.is_nan() || gii <= 0.0 {
                    self.g_factored = false;
                    return Err(DenseError::NotPositiveDefinite { column: i });
                }
                self.dsc[i] = 1.0 / gii.sqrt();
                self.c[i] = c[i];
                let cs = self.dsc[i] * c[i];
                same_cs &= cs.to_bits() == self.cs[i].to_bits();
                self.cs[i] = cs;
            }
            if let Some(i) = self.cs[..n].iter().position(|v| !v.is_finite()) {
                return Err(DenseError::NonFinite {
                    what: "scaled linear term (overflow)",
                    index: i,
                });
            }
            // With the same factor and the same scaled linear term as the last objective, `z0` is already
            // its minimiser (a controller whose reference does not change: the relaxation's variable, whose
            // weight changes, has the minimiser 0 whatever the weight).
            return self.unconstrained_minimiser::<N>(!same_cs);
        }
        // Until the factor below is again the one of `g` (an error on the way leaves none).
        self.g_factored = false;
        if n != self.n {
            self.was_active.iter_mut().for_each(|a| *a = false);
            self.n_warm = 0;
        }
        self.n = n;
        for i in 0..n {
            for k in 0..n {
                // Symmetrise from the lower triangle.
                self.g[i * s + k] = if k <= i { g[i * n + k] } else { g[k * n + i] };
            }
            self.c[i] = c[i];
        }
        // Jacobi scaling: the factorisation and the iterations work in y = D^{-1} z with unit diagonal, so that
        // variables on very different scales (a diagonal ratio of 1e19, say) do not cost the accuracy of the
        // small ones.
        for i in 0..n {
            let gii = self.g[i * s + i];
            if gii.is_nan() || gii <= 0.0 {
                return Err(DenseError::NotPositiveDefinite { column: i });
            }
            self.dsc[i] = 1.0 / gii.sqrt();
        }
        // Whether the scaled matrix is bitwise the one already factored (then the factor is kept).
        let mut same = self.factored_n == n;
        for i in 0..n {
            for k in 0..n {
                let v = if i == k {
                    1.0
                } else {
                    self.dsc[i] * self.g[i * s + k] * self.dsc[k]
                };
                same &= v.to_bits() == self.gs[i * s + k].to_bits();
                self.gs[i * s + k] = v;
            }
            self.cs[i] = self.dsc[i] * c[i];
        }
        if !same {
            // Invalid until the factorisation below succeeds (an error on the way leaves none).
            self.factored_n = 0;
        }
        if let Some(i) = self.gs[..s * n].iter().position(|v| !v.is_finite()) {
            return Err(DenseError::NonFinite {
                what: "scaled objective matrix (overflow)",
                index: i,
            });
        }
        if let Some(i) = self.cs[..n].iter().position(|v| !v.is_finite()) {
            return Err(DenseError::NonFinite {
                what: "scaled linear term (overflow)",
                index: i,
            });
        }
        // G~ = L L^T. The pivot test is relative to the diagonal entry, which is 1 here: a pivot lost to
        // cancellation is a sign of near-singularity, a variable on a much smaller scale than the others is not.
        if !same {
            self.chol
                .factor(&self.gs, n, s, 1e-15)
                .map_err(|e| DenseError::NotPositiveDefinite { column: e.column })?;
            // J0 = L^{-T} (upper triangular), the J of the unconstrained start.
            self.chol.inverse_transpose_into(&mut self.j0, s);
            self.factored_n = n;
        }
        for i in 0..n {
            self.coupled[i] = (0..n).any(|k| k != i && self.g[i * s + k] != 0.0);
        }
        self.g_factored = true;
        self.unconstrained_minimiser::<N>(true)
    }

    /// $y_0 = -\tilde G^{-1} \tilde c$ from the factor (when `compute`; otherwise `z0` already holds it),
    /// and its check: the end of [`DenseQp::set_objective`].
    fn unconstrained_minimiser<const N: usize>(&mut self, compute: bool) -> Result<(), DenseError> {
        let (n, s) = (dim::<N>(self.n), self.cap_n);
        // y0 = -G~^{-1} c~ = -J0 (J0^T c~): two products with the J0 just computed (the pair of triangular solves
        // with L through nalgebra cost about 270 instructions more at n = 2, measured with callgrind).
        if compute {
            for k in 0..n {
                let mut v = 0.0;
                for i in 0..n {
                    v += self.j0[i * s + k] * self.cs[i];
                }
                self.d[k] = v;
            }
            for i in 0..n {
                let mut v = 0.0;
                for k in 0..n {
                    v += self.j0[i * s + k] * self.d[k];
                }
                self.z0[i] = -v;
            }
        }
        // (Also when `z0` is kept: the scaling `dsc` may have changed.)
        if let Some(i) = (0..n).position(|i| !(self.dsc[i] * self.z0[i]).is_finite()) {
            return Err(DenseError::NonFinite {
                what: "unconstrained minimiser -G^-1 c (overflow)",
                index: i,
            });
        }
        self.has_objective = true;
        Ok(())
    }

    /// The iteration limit of the last solve: `10 * (n + rows) + 10` additions and drops.
    pub fn max_iterations(&self) -> u32 {
        self.max_iterations
    }

    /// Additions and drops of the last solve.
    pub fn iterations(&self) -> u32 {
        self.iterations
    }

    /// The solution of the last solve (length `n`; meaningful for [`DenseStatus::Optimal`]).
    pub fn z(&self) -> &[f64] {
        &self.zout[..self.n]
    }

    /// The multiplier of every row of the last solve (zero for rows not active).
    pub fn multipliers(&self) -> &[f64] {
        &self.lambda[..self.rows]
    }

    /// The rows active at the last solve.
    pub fn active_set(&self) -> &[usize] {
        &self.active[..self.q]
    }

    /// After [`DenseStatus::Infeasible`]: an infeasible subset of the rows (the violated row that could not be
    /// added, first, then the active rows in its certificate).
    pub fn conflict(&self) -> &[usize] {
        &self.conflict
    }

    /// KKT residuals of the last solve for the rows `a`, `b`: `(stationarity, primal, complementarity)`, each the
    /// largest absolute violation: $\|G z + c - \sum_i \lambda_i a_i\|_\infty$, $\max_i (b_i - a_i^\top z)^+$ and
    /// $\max_i \lambda_i |a_i^\top z - b_i|$. (Dual feasibility $\lambda \ge 0$ holds by construction.)
    pub fn kkt_residual(&self, a: &[f64], b: &[f64]) -> (f64, f64, f64) {
        let (n, s) = (self.n, self.cap_n);
        let mut stat = 0.0f64;
        for i in 0..n {
            let mut v = self.c[i];
            for k in 0..n {
                v += self.g[i * s + k] * self.zout[k];
            }
            for (r, &l) in self.lambda[..b.len()].iter().enumerate() {
                v -= l * a[r * n + i];
            }
            stat = stat.max(v.abs());
        }
        let (mut prim, mut comp) = (0.0f64, 0.0f64);
        for (r, &br) in b.iter().enumerate() {
            let v: f64 = (0..n).map(|k| a[r * n + k] * self.zout[k]).sum::<f64>() - br;
            prim = prim.max(-v);
            comp = comp.max(self.lambda[r] * v.abs());
        }
        (stat, prim, comp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_projection() {
        // min 1/2 |z - (2, -3)|^2 s.t. -1 <= z <= 1.
        let mut qp = DenseQp::new(2, 4);
        qp.set_objective(&[1.0, 0.0, 0.0, 1.0], &[-2.0, 3.0])
            .unwrap();
        let a = [1.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0, -1.0];
        let b = [-1.0, -1.0, -1.0, -1.0];
        assert_eq!(qp.solve(&a, &b).unwrap(), DenseStatus::Optimal);
        assert_eq!(qp.z(), &[1.0, -1.0]);
        assert_eq!(qp.multipliers(), &[0.0, 1.0, 2.0, 0.0]);
        let (st, pr, co) = qp.kkt_residual(&a, &b);
        assert!(st < 1e-15 && pr <= 0.0 && co < 1e-15, "{st} {pr} {co}");
    }

    #[test]
    fn infeasible_pair_is_reported() {
        // z >= 1 and -z >= 0 (z <= 0) plus an irrelevant row.
        let mut qp = DenseQp::new(1, 3);
        qp.set_objective(&[1.0], &[0.0]).unwrap();
        let a = [1.0, -1.0, 1.0];
        let b = [1.0, 0.0, -5.0];
        assert_eq!(qp.solve(&a, &b).unwrap(), DenseStatus::Infeasible);
        let mut c = qp.conflict().to_vec();
        c.sort();
        assert_eq!(c, vec![0, 1]);
    }

    #[test]
    fn drop_then_add() {
        // min 1/2 |z|^2 - z1 - z2 s.t. z1 + z2 >= 3 (active), z1 - z2 >= 2 (active), then the unique corner.
        let mut qp = DenseQp::new(2, 2);
        qp.set_objective(&[1.0, 0.0, 0.0, 1.0], &[-1.0, -1.0])
            .unwrap();
        let a = [1.0, 1.0, 1.0, -1.0];
        let b = [3.0, 2.0];
        assert_eq!(qp.solve(&a, &b).unwrap(), DenseStatus::Optimal);
        let z = qp.z();
        assert!(
            (z[0] - 2.5).abs() < 1e-14 && (z[1] - 0.5).abs() < 1e-14,
            "{z:?}"
        );
        let (st, pr, co) = qp.kkt_residual(&a, &b);
        assert!(st < 1e-14 && pr < 1e-14 && co < 1e-14);
    }

    /// A small deterministic generator for the tests below (uniform in [-1, 1)).
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    /// The shortcuts of `set_objective` (the factor and the minimiser kept when only an uncoupled diagonal
    /// entry or nothing changed) give the same bits as forming and factoring everything again, and the
    /// warm start's list is exactly the rows where `was_active` is true, over a sequence of objectives and
    /// rows like a controller's (a coupled block, a relaxation variable of its own, a changing weight).
    #[test]
    fn shortcuts_match_the_full_computation_bit_for_bit() {
        let mut st = 7u64;
        let mut qp = DenseQp::new(4, 12);
        let (n, rows) = (4, 12);
        let mut base = [0.0; 16];
        for i in 0..3 {
            for k in 0..3 {
                base[i * n + k] = if i == k {
                    2.0
                } else {
                    0.3 * (i + k) as f64 - 0.4
                };
            }
        }
        base[15] = 1.0;
        let mut c = [0.0; 4];
        let a0: Vec<f64> = (0..rows * n).map(|_| lcg(&mut st)).collect();
        let b0: Vec<f64> = (0..rows).map(|_| 0.4 * lcg(&mut st) - 0.25).collect();
        for step in 0..400 {
            let mut g = base;
            // The relaxation's weight changes at every step; now and then the cost, the coupled block's
            // diagonal, an off-diagonal entry, or the reference (linear term) changes too.
            g[15] = 10f64.powf(4.0 * lcg(&mut st));
            match step % 7 {
                0 => g[5] = 2.0 + lcg(&mut st).abs(),
                1 => g[4] = 0.5 * lcg(&mut st),
                2 => c = [lcg(&mut st), lcg(&mut st), lcg(&mut st), 0.0],
                3 => c = [0.0; 4],
                4 => g[12] = 0.1,
                _ => {}
            }
            let r = if step % 50 == 49 { rows - 1 } else { rows };
            // Rows near fixed ones, so that the active set often stays (the warm start's shortcut).
            let a: Vec<f64> = (0..r * n).map(|i| a0[i] + 0.05 * lcg(&mut st)).collect();
            let b: Vec<f64> = (0..r).map(|i| b0[i] + 0.05 * lcg(&mut st)).collect();
            if step % 60 == 59 {
                qp.forget_warm_start();
            }
            let mut full = qp.clone();
            full.g_factored = false;
            full.factored_n = 0;
            full.has_objective = false;
            let (x, y) = (qp.set_objective(&g, &c), full.set_objective(&g, &c));
            assert_eq!(x, y, "step {step}");
            if x.is_err() {
                continue;
            }
            assert_eq!(qp.dsc, full.dsc, "step {step}");
            let zb = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(zb(&qp.z0[..n]), zb(&full.z0[..n]), "step {step}");
            let (x, y) = (qp.solve(&a, &b), full.solve(&a, &b));
            assert_eq!(x, y, "step {step}");
            assert_eq!(zb(qp.z()), zb(full.z()), "step {step}");
            assert_eq!(zb(qp.multipliers()), zb(full.multipliers()), "step {step}");
            let listed: Vec<usize> = (0..qp.cap_r).filter(|&i| qp.was_active[i]).collect();
            assert_eq!(listed, qp.warm[..qp.n_warm].to_vec(), "step {step}");
        }
    }

    #[test]
    fn bad_data_is_an_error() {
        let mut qp = DenseQp::new(2, 2);
        assert_eq!(qp.solve(&[], &[]), Err(DenseError::NoObjective));
        assert!(matches!(
            qp.set_objective(&[1.0, 2.0, 2.0, 1.0], &[0.0, 0.0]),
            Err(DenseError::NotPositiveDefinite { column: 1 })
        ));
        assert!(matches!(
            qp.set_objective(&[1.0; 9], &[0.0; 3]),
            Err(DenseError::Dimension(DimensionError { .. }))
        ));
        qp.set_objective(&[1.0, 0.0, 0.0, 1.0], &[0.0, 0.0])
            .unwrap();
        assert!(matches!(
            qp.solve(&[f64::NAN, 0.0], &[0.0]),
            Err(DenseError::NonFinite { .. })
        ));
        assert!(matches!(
            qp.solve(&[0.0; 6], &[0.0; 3]),
            Err(DenseError::Dimension(DimensionError { .. }))
        ));
    }
}
