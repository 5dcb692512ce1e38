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
//! **Scaling.** The method works in the variables $y = D^{-1} z$, $D = \mathrm{diag}(G)^{-1/2}$ (Jacobi
//! scaling: $\tilde G = D G D$ has unit diagonal, the rows become $D a_i$), so that variables on very
//! different scales do not cost the small ones their accuracy; [`DenseQp::z`] is $D y$. The tolerances below
//! are in these variables.
//!
//! **Warm start.** Among the violated rows, a row that was active at the previous solve is added first (then
//! the most violated by normalised distance). For a control loop, where the active set changes rarely from one
//! period to the next, the first additions are then usually the final active set.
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

use std::fmt;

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
#[derive(Clone, Debug, PartialEq)]
pub enum DenseError {
    /// More variables or rows than the capacity given to [`DenseQp::new`], or slices of the wrong length.
    Dimension {
        /// Which argument.
        what: &'static str,
        /// The length required (or the capacity).
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A NaN or infinite entry.
    NonFinite {
        /// Which argument.
        what: &'static str,
        /// Index of the entry.
        index: usize,
    },
    /// The Cholesky factorisation of $G$ met a pivot that is not positive (relative to its own diagonal entry).
    NotPositiveDefinite {
        /// The column of the failing pivot.
        column: usize,
    },
    /// [`DenseQp::solve`] was called before [`DenseQp::set_objective`].
    NoObjective,
    /// The method ended at a point that violates this row beyond the final check's tolerance (module
    /// documentation, "Final check"), also after going on from there: rounding (data spanning hundreds of
    /// orders of magnitude) left no answer it can vouch for. Not an answer, and no claim of infeasibility.
    Inaccurate {
        /// The violated row.
        row: usize,
    },
}

impl fmt::Display for DenseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DenseError::Dimension {
                what,
                expected,
                found,
            } => write!(
                f,
                "dense qp: {what} has length {found}, expected {expected}"
            ),
            DenseError::NonFinite { what, index } => {
                write!(f, "dense qp: non-finite entry {index} of {what}")
            }
            DenseError::NotPositiveDefinite { column } => write!(
                f,
                "dense qp: the objective matrix is not positive definite (pivot {column})"
            ),
            DenseError::NoObjective => write!(f, "dense qp: solve called before set_objective"),
            DenseError::Inaccurate { row } => write!(
                f,
                "dense qp: the method ended with row {row} violated beyond the final check (rounding)"
            ),
        }
    }
}

impl std::error::Error for DenseError {}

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
            r: vec![0.0; n2],
            z: vec![0.0; max_vars],
            z0: vec![0.0; max_vars],
            zout: vec![0.0; max_vars],
            ymax: vec![0.0; max_vars],
            dsc: vec![1.0; max_vars],
            gs: vec![0.0; n2],
            cs: vec![0.0; max_vars],
            ascaled: vec![0.0; max_vars * max_rows],
            d: vec![0.0; max_vars],
            step: vec![0.0; max_vars],
            rdir: vec![0.0; max_vars],
            u: vec![0.0; max_vars + 1],
            active: vec![0; max_vars],
            q: 0,
            is_active: vec![false; max_rows],
            was_active: vec![false; max_rows],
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

    /// Sets $G$ (`n x n`, row-major, symmetric positive definite; only the lower triangle is read) and $c$
    /// (length `n`), factorises $G$ and computes the unconstrained minimiser. The warm-start memory is kept
    /// when `n` is unchanged.
    pub fn set_objective(&mut self, g: &[f64], c: &[f64]) -> Result<(), DenseError> {
        let n = c.len();
        if n > self.cap_n {
            return Err(DenseError::Dimension {
                what: "number of variables (capacity)",
                expected: self.cap_n,
                found: n,
            });
        }
        if g.len() != n * n {
            return Err(DenseError::Dimension {
                what: "objective matrix (n * n)",
                expected: n * n,
                found: g.len(),
            });
        }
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
        self.has_objective = false;
        if n != self.n {
            self.was_active.iter_mut().for_each(|a| *a = false);
        }
        self.n = n;
        let s = self.cap_n;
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
        for i in 0..n {
            for k in 0..n {
                self.gs[i * s + k] = self.dsc[i] * self.g[i * s + k] * self.dsc[k];
            }
            self.gs[i * s + i] = 1.0;
            self.cs[i] = self.dsc[i] * c[i];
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
        // Cholesky G~ = L L^T, L stored in `r` (lower) for the moment.
        for col in 0..n {
            let mut dgn = self.gs[col * s + col];
            for k in 0..col {
                dgn -= self.r[col * s + k] * self.r[col * s + k];
            }
            // Relative to the column's own diagonal entry (a variable on a much smaller scale than the others
            // is not a sign of near-singularity; a pivot lost to cancellation is).
            if dgn.is_nan() || dgn <= 1e-15 || dgn <= 0.0 {
                return Err(DenseError::NotPositiveDefinite { column: col });
            }
            let l = dgn.sqrt();
            self.r[col * s + col] = l;
            for i in col + 1..n {
                let mut v = self.gs[i * s + col];
                for k in 0..col {
                    v -= self.r[i * s + k] * self.r[col * s + k];
                }
                self.r[i * s + col] = v / l;
            }
        }
        // J0 = L^{-T}: solve L^T J0 = I column by column (J0 is upper triangular).
        for col in 0..n {
            for i in (0..n).rev() {
                let mut v = if i == col { 1.0 } else { 0.0 };
                for k in i + 1..n {
                    // (L^T)[i][k] = L[k][i]
                    v -= self.r[k * s + i] * self.j0[k * s + col];
                }
                self.j0[i * s + col] = v / self.r[i * s + i];
            }
        }
        // y0 = -G~^{-1} c~ = -J0 (J0^T c~).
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

    /// Solves for the rows `a` (`rows x n`, row-major) and `b` (length `rows`). An overflow during the solve
    /// (data near the limits of `f64`) is [`DenseError::NonFinite`], never a panic or a non-finite answer.
    pub fn solve(&mut self, a: &[f64], b: &[f64]) -> Result<DenseStatus, DenseError> {
        // The rows in the scaled variables (the buffer is moved out for the solve, without allocating).
        let mut at = std::mem::take(&mut self.ascaled);
        let n = self.n;
        if self.has_objective && a.len() == b.len() * n && a.len() <= at.len() {
            for (i, v) in a.iter().enumerate() {
                at[i] = v * self.dsc[i % n.max(1)];
            }
        }
        let res = self.solve_scaled(a, &at, b);
        self.ascaled = at;
        for i in 0..n {
            self.zout[i] = self.dsc[i] * self.z[i];
        }
        if let Ok(DenseStatus::Optimal) = res {
            if let Some(i) = self.zout[..n].iter().position(|v| !v.is_finite()) {
                return Err(DenseError::NonFinite {
                    what: "the solution or a multiplier (overflow)",
                    index: i,
                });
            }
        }
        res
    }

    /// [`DenseQp::solve`] on the rows `a` (checked) in the scaled variables (`at`).
    fn solve_scaled(
        &mut self,
        a: &[f64],
        at: &[f64],
        b: &[f64],
    ) -> Result<DenseStatus, DenseError> {
        if !self.has_objective {
            return Err(DenseError::NoObjective);
        }
        let (n, rows, s) = (self.n, b.len(), self.cap_n);
        if rows > self.cap_r {
            return Err(DenseError::Dimension {
                what: "number of rows (capacity)",
                expected: self.cap_r,
                found: rows,
            });
        }
        if a.len() != rows * n {
            return Err(DenseError::Dimension {
                what: "row matrix (rows * n)",
                expected: rows * n,
                found: a.len(),
            });
        }
        if let Some(i) = a.iter().position(|v| !v.is_finite()) {
            return Err(DenseError::NonFinite {
                what: "row matrix",
                index: i,
            });
        }
        if let Some(i) = b.iter().position(|v| !v.is_finite()) {
            return Err(DenseError::NonFinite {
                what: "right-hand side",
                index: i,
            });
        }
        // From here on the rows are those of the scaled variables.
        let a = &at[..rows * n];
        if let Some(i) = a.iter().position(|v| !v.is_finite()) {
            return Err(DenseError::NonFinite {
                what: "scaled row matrix (overflow)",
                index: i,
            });
        }
        if rows != self.rows {
            self.was_active.iter_mut().for_each(|a| *a = false);
        }
        self.rows = rows;
        self.iterations = 0;
        self.max_iterations = 10 * (n + rows) as u32 + 10;
        self.conflict.clear();
        self.q = 0;
        self.is_active[..rows].iter_mut().for_each(|a| *a = false);
        if self.skipped {
            self.skip.iter_mut().for_each(|a| *a = false);
            self.skipped = false;
        }
        self.lambda[..rows].iter_mut().for_each(|l| *l = 0.0);
        self.j[..s * s].copy_from_slice(&self.j0[..s * s]);
        self.z[..n].copy_from_slice(&self.z0[..n]);
        // The size of the unconstrained minimiser, and of every iterate since, enters the rounding error of
        // the later iterates (a variable held at 0 by two rows drifts by the rounding of the others' excursions).
        for k in 0..n {
            self.ymax[k] = self.z0[k].abs();
        }

        // Every `Optimal` goes through a final check of every row against a tolerance relative to the row's
        // terms at the answer (not to the largest iterate so far, see "Final check" in the module
        // documentation). A row that fails it sends the method on from the current active set with the
        // rounding allowance reset to the answer's size, at most `FINAL_PASSES` times.
        let mut passes = 0;
        // Whether the last pass of step 1 used, for some row, a larger allowance than the final check's.
        let mut loose;
        let status = loop {
            let status = 'outer: loop {
                // Step 1: the violated row to add (a previously active one first, then the most violated).
                let mut pick: Option<(usize, bool, f64, f64)> = None;
                loose = false;
                for i in 0..rows {
                    if self.is_active[i] || self.skip[i] {
                        continue;
                    }
                    let row = &a[i * n..(i + 1) * n];
                    let (mut v, mut mag, mut nrm, mut rz) = (0.0, 0.0, 0.0, 0.0);
                    for k in 0..n {
                        let t = row[k] * self.z[k];
                        v += t;
                        mag += t.abs();
                        nrm += row[k] * row[k];
                        rz += row[k].abs() * self.ymax[k];
                    }
                    let slack = v - b[i];
                    let tol = FEAS_TOL * 1f64.max(b[i].abs()).max(mag).max(rz);
                    // The allowance of the path exceeds the final check's for this row.
                    loose |= rz > 1f64.max(b[i].abs() + mag);
                    if !(slack.is_finite() && nrm.is_finite()) {
                        return Err(DenseError::NonFinite {
                            what: "a row's value at an iterate (overflow)",
                            index: i,
                        });
                    }
                    if slack >= -tol || nrm == 0.0 {
                        if slack < -tol {
                            // 0 >= b_i > 0: a row that no point satisfies.
                            self.conflict.push(i);
                            break 'outer DenseStatus::Infeasible;
                        }
                        continue;
                    }
                    let viol = -slack / nrm.sqrt();
                    let warm = self.was_active[i];
                    let better = match pick {
                        None => true,
                        Some((_, w, best, _)) => (warm && !w) || (warm == w && viol > best),
                    };
                    if better {
                        pick = Some((i, warm, viol, tol));
                    }
                }
                let Some((p, _, _, tol_p)) = pick else {
                    // A row set aside must hold at the end like any other: otherwise its certificate stands (the
                    // active set has not changed since it was set aside) and the rows have no common point.
                    if self.skipped {
                        // The accuracy the solve reached: the largest residual of an active row (each holds with
                        // equality in exact arithmetic) relative to the size of its terms. A set-aside row is implied
                        // by the active ones, so it is violated by no more than that rounding if the problem is
                        // feasible.
                        let mut act = 0.0f64;
                        for &r in &self.active[..self.q] {
                            let row = &a[r * n..(r + 1) * n];
                            let (mut v, mut mag) = (0.0, 0.0);
                            for k in 0..n {
                                v += row[k] * self.z[k];
                                mag += (row[k] * self.z[k]).abs();
                            }
                            act = act
                                .max((v - b[r]).abs() / mag.max(b[r].abs()).max(f64::MIN_POSITIVE));
                        }
                        for i in 0..rows {
                            if !self.skip[i] {
                                continue;
                            }
                            let row = &a[i * n..(i + 1) * n];
                            let (mut v, mut mag, mut rz) = (0.0, 0.0, 0.0);
                            for k in 0..n {
                                v += row[k] * self.z[k];
                                mag += (row[k] * self.z[k]).abs();
                                rz += row[k].abs() * self.ymax[k];
                            }
                            let tol = FEAS_TOL * 1f64.max(b[i].abs()).max(mag).max(rz);
                            if v - b[i] < -(tol + 4.0 * act * mag.max(b[i].abs())) {
                                self.conflict.push(i);
                                self.conflict.extend_from_slice(&self.active[..self.q]);
                                break 'outer DenseStatus::Infeasible;
                            }
                        }
                    }
                    break DenseStatus::Optimal;
                };
                let ap = &a[p * n..(p + 1) * n];
                self.u[self.q] = 0.0;
                // Step 2: move towards the row p, dropping rows on the way.
                loop {
                    self.iterations += 1;
                    if self.iterations > self.max_iterations {
                        break 'outer DenseStatus::MaxIterations;
                    }
                    let q = self.q;
                    // d = J^T a_p.
                    let mut dn = 0.0;
                    for k in 0..n {
                        let mut v = 0.0;
                        for i in 0..n {
                            v += self.j[i * s + k] * ap[i];
                        }
                        self.d[k] = v;
                        dn += v * v;
                    }
                    // Primal direction z = J2 d2; its product with a_p is |d2|^2.
                    let mut zn = 0.0;
                    for k in q..n {
                        zn += self.d[k] * self.d[k];
                    }
                    for i in 0..n {
                        let mut v = 0.0;
                        for k in q..n {
                            v += self.j[i * s + k] * self.d[k];
                        }
                        self.step[i] = v;
                    }
                    // Dual direction r = R^{-1} d1.
                    for i in (0..q).rev() {
                        let mut v = self.d[i];
                        for k in i + 1..q {
                            v -= self.r[i * s + k] * self.rdir[k];
                        }
                        self.rdir[i] = v / self.r[i * s + i];
                    }
                    // Partial step: the first active multiplier to reach zero.
                    let mut t1 = f64::INFINITY;
                    let mut drop = usize::MAX;
                    for jx in 0..q {
                        if self.rdir[jx] > 0.0 {
                            let ratio = self.u[jx] / self.rdir[jx];
                            if ratio < t1 {
                                t1 = ratio;
                                drop = jx;
                            }
                        }
                    }
                    if !(dn.is_finite() && zn.is_finite()) {
                        return Err(DenseError::NonFinite {
                            what: "a step direction (overflow)",
                            index: p,
                        });
                    }
                    // At most n linearly independent rows can be active: a further one is dependent, whatever
                    // rounding says.
                    let dependent = q == n || zn <= DEP_TOL * DEP_TOL * dn;
                    let mut t2 = f64::INFINITY;
                    if !dependent {
                        let mut v = 0.0;
                        for k in 0..n {
                            v += ap[k] * self.z[k];
                        }
                        t2 = ((b[p] - v) / zn).max(0.0);
                        if !t2.is_finite() {
                            // The step to row p overflows: the data are beyond what f64 can solve (this is
                            // no proof of dependence, and a row set aside on it would be ignored).
                            return Err(DenseError::NonFinite {
                                what: "step length (overflow)",
                                index: p,
                            });
                        }
                    }
                    let t = t1.min(t2);
                    if t.is_infinite() && self.u[q] == 0.0 && self.implied(a, b, p, tol_p) {
                        // a_p = N r with r <= 0 and b_p <= r^T b_N: row p holds wherever the active rows do; its
                        // violation is the rounding of the iterate. Set it aside until the active set changes.
                        self.skip[p] = true;
                        self.skipped = true;
                        continue 'outer;
                    }
                    if t.is_infinite() {
                        // a_p = N r with r <= 0 and b_p > r^T b_N: with the active rows, row p has no common point.
                        self.conflict.push(p);
                        for jx in 0..q {
                            if self.rdir[jx] < 0.0 {
                                self.conflict.push(self.active[jx]);
                            }
                        }
                        break 'outer DenseStatus::Infeasible;
                    }
                    for jx in 0..q {
                        self.u[jx] -= t * self.rdir[jx];
                    }
                    self.u[q] += t;
                    if !dependent {
                        for i in 0..n {
                            self.z[i] += t * self.step[i];
                            self.ymax[i] = self.ymax[i].max(self.z[i].abs());
                        }
                    }
                    if t2 <= t1 {
                        self.add(p);
                        if self.skipped {
                            self.skip[..rows].iter_mut().for_each(|a| *a = false);
                            self.skipped = false;
                        }
                        break;
                    }
                    self.drop(drop);
                }
            };
            if status != DenseStatus::Optimal {
                break status;
            }
            // The last pass of step 1 checked every row that is neither active nor set aside, at this
            // point, against the iterations' tolerance; when that tolerance was within the final one for
            // every row (`loose` false), the point has not moved since and the active rows are accurate,
            // the final check cannot fail and is skipped (the usual case on the hot path).
            let unchanged = self.refine(a, b);
            let proven =
                !loose && !self.skipped && unchanged.is_some_and(|res| res <= 0.25 * FINAL_TOL);
            let verdict = if proven {
                None
            } else {
                self.final_violation(a, b)
            };
            match verdict {
                None => break status,
                Some(row) if passes >= FINAL_PASSES => {
                    self.q = self.q.min(n);
                    return Err(DenseError::Inaccurate { row });
                }
                Some(_) => {
                    passes += 1;
                    for k in 0..n {
                        self.ymax[k] = self.z[k].abs();
                    }
                    if self.skipped {
                        self.skip[..rows].iter_mut().for_each(|a| *a = false);
                        self.skipped = false;
                    }
                }
            }
        };
        if status == DenseStatus::Optimal {
            let bad_z = self.z[..n].iter().position(|v| !v.is_finite());
            let bad_u = self.u[..self.q].iter().position(|v| !v.is_finite());
            if let Some(i) = bad_z.or(bad_u) {
                return Err(DenseError::NonFinite {
                    what: "the solution or a multiplier (overflow)",
                    index: i,
                });
            }
        }
        match status {
            DenseStatus::Optimal => {
                self.was_active[..rows].iter_mut().for_each(|a| *a = false);
                for jx in 0..self.q {
                    let i = self.active[jx];
                    self.lambda[i] = self.u[jx].max(0.0);
                    self.was_active[i] = true;
                }
            }
            _ => self.q = self.q.min(n),
        }
        Ok(status)
    }

    /// Whether the certificate $a_p = N r$, $r \le 0$ (in `self.rdir`) is consistent: the gap $b_p - r^\top
    /// b_N$ is at most row `p`'s feasibility tolerance `tol_p` plus the rounding of the certificate and of the
    /// iterates (module documentation, "Infeasibility claims"; scaled variables). Then row `p` holds wherever
    /// the active rows hold (to that rounding) and does not make the problem infeasible.
    fn implied(&self, a: &[f64], b: &[f64], p: usize, tol_p: f64) -> bool {
        let n = self.n;
        let (mut gap, mut mag) = (b[p], b[p].abs());
        for jx in 0..self.q {
            let (r, row) = (self.rdir[jx], self.active[jx]);
            gap -= r * b[row];
            mag += (r * b[row]).abs();
        }
        // The rounding of the iterates, coordinate by coordinate, through a_p and the certificate's rows.
        let mut rz = 0.0;
        for k in 0..n {
            let mut w = a[p * n + k].abs();
            for jx in 0..self.q {
                w += self.rdir[jx].abs() * a[self.active[jx] * n + k].abs();
            }
            rz += w * (FEAS_TOL * self.ymax[k]);
        }
        // Products first, so that data near the range of f64 does not overflow the allowance to infinity
        // (which would accept any gap); a non-finite allowance or gap is no proof of consistency.
        let allow = tol_p + FEAS_TOL * mag + rz;
        allow.is_finite() && gap <= allow
    }

    /// Two steps of iterative refinement on the final active set: the residual $\rho = b_A - N^\top y$ of
    /// the active rows (zero in exact arithmetic; the rounding of every iterate on the way, which can pass
    /// through values far larger than the answer, accumulates in it) is removed by the correction $\Delta y
    /// = J_1 R^{-\top} \rho$ of least $\tilde G$-norm, and the multipliers by $R^{-1} R^{-\top} \rho$, which
    /// keeps stationarity ($N = \tilde G J_1 R$).
    ///
    /// Returns the relative residual of the active rows when the point is left as it was (the usual case),
    /// `None` when a step was kept.
    fn refine(&mut self, a: &[f64], b: &[f64]) -> Option<f64> {
        let (n, s, q) = (self.n, self.cap_n, self.q);
        if q == 0 {
            return Some(0.0);
        }
        let mut before = self.active_residual(a, b);
        // Nothing to gain below a few ulps (the usual case: the path stayed near the answer).
        if before <= 1e-15 || !before.is_finite() {
            return Some(before);
        }
        let first = before;
        let mut viol_before = self.worst_violation(a, b);
        for step in 0..2 {
            if before <= 1e-15 {
                return None;
            }
            // w = R^{-T} rho (forward substitution; R is upper triangular).
            for i in 0..q {
                let row = self.active[i];
                let mut v = b[row];
                for k in 0..n {
                    v -= a[row * n + k] * self.z[k];
                }
                for k in 0..i {
                    v -= self.r[k * s + i] * self.rdir[k];
                }
                self.rdir[i] = v / self.r[i * s + i];
            }
            // Delta u = R^{-1} w (back substitution), into d.
            for i in (0..q).rev() {
                let mut v = self.rdir[i];
                for k in i + 1..q {
                    v -= self.r[i * s + k] * self.d[k];
                }
                self.d[i] = v / self.r[i * s + i];
            }
            // Keep the current point (in `step` and `zout`, free here) to undo a step that does not help: with
            // nearly dependent active rows R is ill-conditioned and the correction can be worse than the
            // residual it removes.
            self.step[..n].copy_from_slice(&self.z[..n]);
            self.zout[..q].copy_from_slice(&self.u[..q]);
            for i in 0..n {
                let mut v = 0.0;
                for jx in 0..q {
                    v += self.j[i * s + jx] * self.rdir[jx];
                }
                self.z[i] += v;
            }
            for jx in 0..q {
                self.u[jx] += self.d[jx];
            }
            let after = self.active_residual(a, b);
            let viol_after = self.worst_violation(a, b);
            let multipliers_ok = self.u[..q].iter().all(|v| v.is_finite() && *v >= 0.0);
            // The correction moves along the active rows' normals and may push an inactive row over its
            // bound: it must not make any row worse than the worst one was.
            let better = after < before && viol_after <= viol_before.max(1e-15);
            if !better || !multipliers_ok {
                self.z[..n].copy_from_slice(&self.step[..n]);
                self.u[..q].copy_from_slice(&self.zout[..q]);
                return (step == 0).then_some(first);
            }
            before = after;
            viol_before = viol_after;
        }
        None
    }

    /// The final check of an optimum (module documentation, "Final check"): the first row that the current
    /// point violates by more than its relative tolerance, `None` when every row passes. O(rows · n), no
    /// allocation.
    fn final_violation(&self, a: &[f64], b: &[f64]) -> Option<usize> {
        let n = self.n;
        let rel = FEAS_TOL + (4.0 * self.active_residual(a, b)).min(FINAL_TOL);
        // A NaN residual (it cannot be: the data and the iterate are finite) would make every row fail.
        let rel = if rel.is_nan() { 0.0 } else { rel };
        for (row, &br) in b.iter().enumerate() {
            let (mut v, mut mag) = (-br, br.abs());
            for k in 0..n {
                let t = a[row * n + k] * self.z[k];
                v += t;
                mag += t.abs();
            }
            // (NaN fails.)
            if v.is_nan() || v < -rel * mag.max(1.0) {
                return Some(row);
            }
        }
        None
    }

    /// The largest violation of any row relative to the size of its terms (0 when every row holds).
    fn worst_violation(&self, a: &[f64], b: &[f64]) -> f64 {
        let n = self.n;
        let mut worst = 0.0f64;
        for (row, &br) in b.iter().enumerate() {
            let (mut v, mut mag) = (-br, br.abs());
            for k in 0..n {
                let t = a[row * n + k] * self.z[k];
                v += t;
                mag += t.abs();
            }
            if v < 0.0 {
                worst = worst.max(-v / mag.max(f64::MIN_POSITIVE));
            }
        }
        worst
    }

    /// The largest residual of an active row relative to the size of its terms.
    fn active_residual(&self, a: &[f64], b: &[f64]) -> f64 {
        let n = self.n;
        let mut worst = 0.0f64;
        for &row in &self.active[..self.q] {
            let (mut v, mut mag) = (b[row], b[row].abs());
            for k in 0..n {
                let t = a[row * n + k] * self.z[k];
                v -= t;
                mag += t.abs();
            }
            worst = worst.max(v.abs() / mag.max(f64::MIN_POSITIVE));
        }
        worst
    }

    /// Adds row `p` (whose `d = J^T a_p` is in `self.d`) to the active set.
    fn add(&mut self, p: usize) {
        let (n, s, q) = (self.n, self.cap_n, self.q);
        for k in (q + 1..n).rev() {
            let (a, b) = (self.d[k - 1], self.d[k]);
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (cs, sn) = (a / h, b / h);
            self.d[k - 1] = h;
            self.d[k] = 0.0;
            for i in 0..n {
                let (x, y) = (self.j[i * s + k - 1], self.j[i * s + k]);
                self.j[i * s + k - 1] = cs * x + sn * y;
                self.j[i * s + k] = -sn * x + cs * y;
            }
        }
        for i in 0..=q {
            self.r[i * s + q] = self.d[i];
        }
        for i in q + 1..n {
            self.r[i * s + q] = 0.0;
        }
        self.active[q] = p;
        self.is_active[p] = true;
        self.q = q + 1;
    }

    /// Drops the active row at position `l`; the multiplier of the row being added (at `u[q]`) moves with it.
    fn drop(&mut self, l: usize) {
        let (n, s, q) = (self.n, self.cap_n, self.q);
        self.is_active[self.active[l]] = false;
        for k in l..q - 1 {
            self.active[k] = self.active[k + 1];
            for i in 0..q {
                self.r[i * s + k] = self.r[i * s + k + 1];
            }
        }
        for k in l..=q - 1 {
            self.u[k] = self.u[k + 1];
        }
        for i in 0..q {
            self.r[i * s + q - 1] = 0.0;
        }
        // Restore the triangle: rotate rows k, k+1 of R (and columns k, k+1 of J).
        for k in l..q - 1 {
            let (a, b) = (self.r[k * s + k], self.r[(k + 1) * s + k]);
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (cs, sn) = (a / h, b / h);
            for col in k..q - 1 {
                let (x, y) = (self.r[k * s + col], self.r[(k + 1) * s + col]);
                self.r[k * s + col] = cs * x + sn * y;
                self.r[(k + 1) * s + col] = -sn * x + cs * y;
            }
            self.r[(k + 1) * s + k] = 0.0;
            for i in 0..n {
                let (x, y) = (self.j[i * s + k], self.j[i * s + k + 1]);
                self.j[i * s + k] = cs * x + sn * y;
                self.j[i * s + k + 1] = -sn * x + cs * y;
            }
        }
        self.q = q - 1;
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
            Err(DenseError::Dimension { .. })
        ));
        qp.set_objective(&[1.0, 0.0, 0.0, 1.0], &[0.0, 0.0])
            .unwrap();
        assert!(matches!(
            qp.solve(&[f64::NAN, 0.0], &[0.0]),
            Err(DenseError::NonFinite { .. })
        ));
        assert!(matches!(
            qp.solve(&[0.0; 6], &[0.0; 3]),
            Err(DenseError::Dimension { .. })
        ));
    }
}
