//! The safety-filter QP (paper eq. (10) with rCBF-MM rows (5)) over Clarabel.
//!
//! Given a nominal input $k \in \mathbb R^m$, a finite input box $[\underline u, \overline u]$ and $r$ robust
//! rows, each meaning $\min_{G \in [g_{lo}, g_{hi}]} G u \ge \mathrm{rhs}$, [`FilterQp::solve`] returns
//! $$u = \arg\min \tfrac12 \|u - k\|^2 \quad \text{s.t. the rows and the box.}$$
//!
//! # Formulation
//! With the split $u = u^+ - u^-$, $u^\pm \ge 0$, every robust row is the single linear row
//! $g_{lo} u^+ - g_{hi} u^- \ge \mathrm{rhs}$; this is exact (docs/method.md, "Exact forms of the robust rows": the
//! maximum over splits is
//! attained at the minimal split and equals $\sum_j \min(g_{lo,j} u_j, g_{hi,j} u_j)$).
//!
//! The decision vector is $z = [\tilde u^+; \tilde u^-]$ in scaled units, $u = s \circ (\tilde u^+ - \tilde u^-)$
//! with $s_j = \max(|\underline u_j|, |\overline u_j|)$ (1 if that is 0), so that the variables are of order 1
//! (an unscaled adaptive-cruise QP in newtons makes Clarabel fail, docs/method.md, "Clarabel"). The objective
//! $\tfrac12 \sum_j w_j (\tilde u_j - k_j / s_j)^2$ with $w_j = s_j^2 / \max_l s_l^2$ is
//! $\tfrac12\|u - k\|^2 / \max_l s_l^2$: the same argmin. $P = [[W, -W], [-W, W]] + \varepsilon_P\,
//! \mathrm{diag}(W, W)$ ([`EPS_P`], upper triangle only), $q = [-W\tilde k; W\tilde k]$.
//!
//! Accuracy: Clarabel resolves the objective relative to its largest weight, so every $u_j$ is accurate to about
//! $10^{-7} \max_l s_l$ (measured: below $3\cdot10^{-7}$); inputs whose box scales differ by many orders of
//! magnitude get their small inputs only to that absolute accuracy (the row check still holds).
//!
//! Rows ($Az \le b$, one `NonnegativeConeT`), in this order:
//! 1. each robust row $-(g_{lo} \circ s)\tilde u^+ + (g_{hi} \circ s)\tilde u^- \le -\mathrm{rhs}$, divided by the
//!    largest absolute coefficient of the row and tightened by a margin (see [`ROW_MARGIN`]);
//! 2. $\tilde u^+ - \tilde u^- \le \overline u / s$, $-\tilde u^+ + \tilde u^- \le -\underline u / s$;
//! 3. $\tilde u^+ \le \max(\overline u, 0)/s$, $\tilde u^- \le \max(-\underline u, 0)/s$ (these keep the feasible
//!    set of $z$ bounded; they do not change the set of $u$);
//! 4. $-\tilde u^+ \le 0$, $-\tilde u^- \le 0$.
//!
//! The sparsity pattern (with explicit entries for every coefficient that can be non-zero) and the Clarabel
//! solver are built once; each solve updates $q$, $A$ and $b$ in place ($P$ only when the box changes).
//!
//! # Guarantees
//! Every solver status other than `Solved` is an error, never an answer. A returned $u$ lies in the box and has
//! been checked in plain `f64` against every robust row:
//! $\sum_j \min(g_{lo,j} u_j, g_{hi,j} u_j) \ge \mathrm{rhs} - \mathrm{tol}$ with
//! $\mathrm{tol} = 10^{-9} \max(1, |\mathrm{rhs}|, \sum_j \max(|g_{lo,j}|, |g_{hi,j}|)\,|u_j|)$.

use std::fmt;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use rcbf_interval::Interval;

use super::rows::RobustRow;
use super::{ROW_MARGIN, TOL, TOL_RETRY, VERIFY_TOL};
use crate::dimension::DimensionError;

/// Relative regularisation $\varepsilon_P$: $\varepsilon_P w_j$ is added to the diagonal entries of $P$ for
/// $\tilde u^+_j$ and $\tilde u^-_j$. It makes $P$ positive definite (the split alone leaves $P$ singular along
/// $u^+ = u^-$ shifts), selects the minimal split, and shrinks $u$ towards 0 by a relative $10^{-9}$ at most.
/// It is proportional to $w_j$ rather than a constant $\varepsilon_P I$: with input scales $10^{4.5}$ apart,
/// $w_j \approx 10^{-9}$ and a constant $10^{-9}$ moved $u_j$ by 40 % of its box (measured).
pub const EPS_P: f64 = 1e-9;

/// Padding (scaled units) of the bounds $\tilde u^+ \le \max(\overline u, 0)/s$, $\tilde u^- \le
/// \max(-\underline u, 0)/s$. Without it a box on one side of 0 pins $\tilde u^+$ or $\tilde u^-$ to 0 by two
/// opposite inequalities; the feasible set then has no interior and Clarabel's answer was off by up to
/// $4\cdot10^{-7}$ of the box size (measured). The padded bounds still keep the feasible set of $z$ bounded and
/// do not change the set of $u$; the regularisation $\varepsilon_P$ selects the minimal split.
pub const SPLIT_BOUND_PAD: f64 = 1.0;

/// Errors of [`FilterQp`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    /// A slice or count has the wrong length.
    #[error(transparent)]
    Dimension(#[from] DimensionError),
    /// An input value is NaN or infinite.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Which value, e.g. `rows[2].g_lo[0]`.
        what: String,
    },
    /// An input interval is not finite or has `lo > hi`.
    #[error("invalid box for input {input}: [{lo}, {hi}] (must be finite with lo <= hi)")]
    InvalidBox {
        /// Index of the input.
        input: usize,
        /// Lower bound given.
        lo: f64,
        /// Upper bound given.
        hi: f64,
    },
    /// A robust row has `g_lo[input] > g_hi[input]`.
    #[error("invalid robust row {row}: g_lo[{input}] = {g_lo} > g_hi[{input}] = {g_hi}")]
    InvalidRow {
        /// Index of the row.
        row: usize,
        /// Index of the input.
        input: usize,
        /// `g_lo[input]`.
        g_lo: f64,
        /// `g_hi[input]`.
        g_hi: f64,
    },
    /// The rows and the box have no common point (Clarabel reported `PrimalInfeasible` or
    /// `AlmostPrimalInfeasible`, or a single row cannot be met anywhere in the box).
    #[error("safety-filter qp is infeasible")]
    Infeasible,
    /// Clarabel ended with a status other than `Solved` (and not an infeasibility certificate), or refused the
    /// data; `status` is the status's `Debug` name or the setup/update error.
    #[error("safety-filter qp solver failed: {status}")]
    SolverFailed {
        /// Clarabel's status (or error) name.
        status: String,
    },
    /// Clarabel reported `Solved` but the answer violates robust row `row` by more than the tolerance.
    #[error("safety-filter qp answer violates robust row {row} by {violation:e}")]
    Inaccurate {
        /// Index of the violated row.
        row: usize,
        /// `rhs - min_G G u` (positive).
        violation: f64,
    },
}

/// The safety-filter QP with a fixed number of inputs and robust rows, reused from step to step.
pub struct FilterQp {
    m: usize,
    r: usize,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// Scale $s_j$.
    s: Vec<f64>,
    /// Objective weights $w_j$.
    w: Vec<f64>,
    /// Values of the upper triangle of $P$, in pattern order.
    p_nz: Vec<f64>,
    /// Values of $A$, in pattern order (column-major; `r + 4` entries per column).
    a_nz: Vec<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    u: Vec<f64>,
    p_dirty: bool,
    iterations: u32,
    /// Always `Some` after [`FilterQp::new`] returns.
    solver: Option<DefaultSolver<f64>>,
}

impl fmt::Debug for FilterQp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FilterQp")
            .field("n_input", &self.m)
            .field("n_rows", &self.r)
            .field("lo", &self.lo)
            .field("hi", &self.hi)
            .finish_non_exhaustive()
    }
}

fn check_box(input_box: &[Interval], m: usize) -> Result<(), QpError> {
    if input_box.len() != m {
        return Err(DimensionError {
            what: "input_box",
            expected: m,
            found: input_box.len(),
        }
        .into());
    }
    for (j, iv) in input_box.iter().enumerate() {
        if !(iv.lo.is_finite() && iv.hi.is_finite() && iv.lo <= iv.hi) {
            return Err(QpError::InvalidBox {
                input: j,
                lo: iv.lo,
                hi: iv.hi,
            });
        }
    }
    Ok(())
}

fn setup_error(e: impl fmt::Display) -> QpError {
    QpError::SolverFailed {
        status: e.to_string(),
    }
}

impl FilterQp {
    /// Builds the QP for `n_input` inputs and `n_rows` robust rows over `input_box` (length `n_input`, every
    /// interval finite with `lo <= hi`). `n_input` must be at least 1.
    pub fn new(n_input: usize, n_rows: usize, input_box: &[Interval]) -> Result<FilterQp, QpError> {
        if n_input == 0 {
            return Err(DimensionError {
                what: "n_input (at least 1)",
                expected: 1,
                found: 0,
            }
            .into());
        }
        check_box(input_box, n_input)?;
        let (m, r) = (n_input, n_rows);
        let n = 2 * m;
        let n_con = r + 6 * m;

        // P: upper triangle, column j < m: (j, j); column m + j: (j, m + j), (m + j, m + j).
        let mut p_colptr = Vec::with_capacity(n + 1);
        let mut p_rowval = Vec::with_capacity(3 * m);
        p_colptr.push(0);
        for j in 0..m {
            p_rowval.push(j);
            p_colptr.push(p_rowval.len());
        }
        for j in 0..m {
            p_rowval.push(j);
            p_rowval.push(m + j);
            p_colptr.push(p_rowval.len());
        }

        // A: every column has the r robust rows, then four box rows (ascending row indices).
        let per_col = r + 4;
        let mut a_colptr = Vec::with_capacity(n + 1);
        let mut a_rowval = Vec::with_capacity(n * per_col);
        let mut a_nz = Vec::with_capacity(n * per_col);
        a_colptr.push(0);
        for c in 0..n {
            let (j, plus) = if c < m { (c, true) } else { (c - m, false) };
            for i in 0..r {
                a_rowval.push(i);
                // Placeholder of the size of a normalised row, for Clarabel's equilibration.
                a_nz.push(if plus { -1.0 } else { 1.0 });
            }
            let sign = if plus { 1.0 } else { -1.0 };
            a_rowval.push(r + j);
            a_nz.push(sign);
            a_rowval.push(r + m + j);
            a_nz.push(-sign);
            a_rowval.push(if plus { r + 2 * m + j } else { r + 3 * m + j });
            a_nz.push(1.0);
            a_rowval.push(if plus { r + 4 * m + j } else { r + 5 * m + j });
            a_nz.push(-1.0);
            a_colptr.push(a_rowval.len());
        }

        let mut qp = FilterQp {
            m,
            r,
            lo: vec![0.0; m],
            hi: vec![0.0; m],
            s: vec![1.0; m],
            w: vec![1.0; m],
            p_nz: vec![0.0; p_rowval.len()],
            a_nz,
            q: vec![0.0; n],
            b: vec![0.0; n_con],
            u: vec![0.0; m],
            p_dirty: false,
            iterations: 0,
            solver: None,
        };
        qp.apply_box(input_box);
        for i in 0..r {
            qp.b[i] = 1.0;
        }
        let p = CscMatrix::new(n, n, p_colptr, p_rowval, qp.p_nz.clone());
        let a = CscMatrix::new(n_con, n, a_colptr, a_rowval, qp.a_nz.clone());
        let cones = [SupportedConeT::NonnegativeConeT(n_con)];
        let solver = DefaultSolver::new(&p, &qp.q, &a, &qp.b, &cones, Self::settings(TOL))
            .map_err(setup_error)?;
        if !solver.is_data_update_allowed() {
            return Err(QpError::SolverFailed {
                status: "clarabel refuses in-place data updates".to_string(),
            });
        }
        qp.solver = Some(solver);
        qp.p_dirty = false;
        Ok(qp)
    }

    /// Clarabel settings: presolve and zero dropping off (both would forbid in-place updates), quiet, duality
    /// gap tolerances `gap` (absolute and relative), other settings at Clarabel's defaults.
    fn settings(gap: f64) -> DefaultSettings<f64> {
        DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .tol_gap_abs(gap)
            .tol_gap_rel(gap)
            .build()
            .expect("constant Clarabel settings are valid")
    }

    /// Stores a validated box: bounds, scales, weights, the values of `P` and the box part of `b`.
    fn apply_box(&mut self, input_box: &[Interval]) {
        let (m, r) = (self.m, self.r);
        for (j, iv) in input_box.iter().enumerate() {
            self.lo[j] = iv.lo;
            self.hi[j] = iv.hi;
            let s = iv.lo.abs().max(iv.hi.abs());
            self.s[j] = if s > 0.0 { s } else { 1.0 };
        }
        let smax2 = self.s.iter().fold(0.0f64, |a, &s| a.max(s * s));
        for j in 0..m {
            self.w[j] = self.s[j] * self.s[j] / smax2;
        }
        // P pattern: [ (0,0) .. (m-1,m-1) ] then per column m + j: (j, m + j), (m + j, m + j).
        for j in 0..m {
            let reg = EPS_P * self.w[j];
            self.p_nz[j] = self.w[j] + reg;
            self.p_nz[m + 2 * j] = -self.w[j];
            self.p_nz[m + 2 * j + 1] = self.w[j] + reg;
        }
        for j in 0..m {
            let s = self.s[j];
            self.b[r + j] = self.hi[j] / s;
            self.b[r + m + j] = -self.lo[j] / s;
            self.b[r + 2 * m + j] = self.hi[j].max(0.0) / s + SPLIT_BOUND_PAD;
            self.b[r + 3 * m + j] = (-self.lo[j]).max(0.0) / s + SPLIT_BOUND_PAD;
            self.b[r + 4 * m + j] = 0.0;
            self.b[r + 5 * m + j] = 0.0;
        }
        self.p_dirty = true;
    }

    /// Replaces the input box (length `n_input`, finite, `lo <= hi`). `P` is updated at the next solve.
    pub fn set_input_box(&mut self, input_box: &[Interval]) -> Result<(), QpError> {
        check_box(input_box, self.m)?;
        self.apply_box(input_box);
        Ok(())
    }

    /// The current input box.
    pub fn input_box(&self) -> impl Iterator<Item = Interval> + '_ {
        self.lo
            .iter()
            .zip(&self.hi)
            .map(|(&lo, &hi)| Interval::new(lo, hi))
    }

    /// Number of inputs $m$.
    pub fn n_input(&self) -> usize {
        self.m
    }

    /// Number of robust rows $r$.
    pub fn n_rows(&self) -> usize {
        self.r
    }

    /// Clarabel's iteration count of the last solve (0 if the last call did not reach Clarabel; the sum of both
    /// attempts when the solve was retried, see [`TOL`]).
    pub fn iterations(&self) -> u32 {
        self.iterations
    }

    fn validate(&self, u_nominal: &[f64], rows: &[RobustRow]) -> Result<(), QpError> {
        let m = self.m;
        if u_nominal.len() != m {
            return Err(DimensionError {
                what: "u_nominal",
                expected: m,
                found: u_nominal.len(),
            }
            .into());
        }
        if rows.len() != self.r {
            return Err(DimensionError {
                what: "rows",
                expected: self.r,
                found: rows.len(),
            }
            .into());
        }
        if let Some(j) = u_nominal.iter().position(|v| !v.is_finite()) {
            return Err(QpError::NonFinite {
                what: format!("u_nominal[{j}]"),
            });
        }
        for (i, row) in rows.iter().enumerate() {
            if row.g_lo.len() != m {
                return Err(DimensionError {
                    what: "g_lo of a robust row",
                    expected: m,
                    found: row.g_lo.len(),
                }
                .into());
            }
            if row.g_hi.len() != m {
                return Err(DimensionError {
                    what: "g_hi of a robust row",
                    expected: m,
                    found: row.g_hi.len(),
                }
                .into());
            }
            if !row.rhs.is_finite() {
                return Err(QpError::NonFinite {
                    what: format!("rows[{i}].rhs"),
                });
            }
            for j in 0..m {
                let (gl, gh) = (row.g_lo[j], row.g_hi[j]);
                if !gl.is_finite() {
                    return Err(QpError::NonFinite {
                        what: format!("rows[{i}].g_lo[{j}]"),
                    });
                }
                if !gh.is_finite() {
                    return Err(QpError::NonFinite {
                        what: format!("rows[{i}].g_hi[{j}]"),
                    });
                }
                if gl > gh {
                    return Err(QpError::InvalidRow {
                        row: i,
                        input: j,
                        g_lo: gl,
                        g_hi: gh,
                    });
                }
            }
        }
        Ok(())
    }

    /// Solves the QP for the nominal input `u_nominal` (length `n_input`) and the robust rows `rows`
    /// (exactly `n_rows` of them, each with slices of length `n_input`), returning the filtered input.
    ///
    /// Errors: [`QpError::Dimension`], [`QpError::NonFinite`], [`QpError::InvalidRow`] for bad inputs;
    /// [`QpError::Infeasible`] when no input in the box meets the rows; [`QpError::SolverFailed`] for any
    /// other Clarabel status than `Solved`; [`QpError::Inaccurate`] when the answer fails the `f64` row check.
    pub fn solve(&mut self, u_nominal: &[f64], rows: &[RobustRow]) -> Result<&[f64], QpError> {
        self.iterations = 0;
        self.validate(u_nominal, rows)?;
        let (m, r) = (self.m, self.r);
        let per_col = r + 4;

        // Robust rows: coefficients in A (columns j and m + j, entry i) and b.
        for (i, row) in rows.iter().enumerate() {
            let mut norm = 0.0f64;
            // Largest value of sum_j min(g_lo u, g_hi u) over the box (separable, concave per input: the
            // maximum of each term is at lo, hi or 0).
            let mut best = 0.0f64;
            for j in 0..m {
                let (gl, gh, s) = (row.g_lo[j], row.g_hi[j], self.s[j]);
                norm = norm.max((gl * s).abs()).max((gh * s).abs());
                let term = |u: f64| (gl * u).min(gh * u);
                let (lo, hi) = (self.lo[j], self.hi[j]);
                let mut t = term(lo).max(term(hi));
                if lo <= 0.0 && 0.0 <= hi {
                    t = t.max(0.0);
                }
                best += t;
            }
            if best < row.rhs {
                // This row alone cannot be met anywhere in the box.
                return Err(QpError::Infeasible);
            }
            if norm == 0.0 {
                // 0 >= rhs holds (checked above): the row does not constrain u. Keep a trivially slack row.
                for j in 0..m {
                    self.a_nz[j * per_col + i] = 0.0;
                    self.a_nz[(m + j) * per_col + i] = 0.0;
                }
                self.b[i] = 1.0;
                continue;
            }
            for j in 0..m {
                let s = self.s[j];
                self.a_nz[j * per_col + i] = -(row.g_lo[j] * s) / norm;
                self.a_nz[(m + j) * per_col + i] = (row.g_hi[j] * s) / norm;
            }
            let slack = (best - row.rhs) / norm;
            let margin = ROW_MARGIN.min(0.5 * slack);
            self.b[i] = -row.rhs / norm - margin;
        }
        for j in 0..m {
            let kt = u_nominal[j] / self.s[j];
            self.q[j] = -self.w[j] * kt;
            self.q[m + j] = self.w[j] * kt;
        }

        let solver = self
            .solver
            .as_mut()
            .expect("solver is built in FilterQp::new");
        if self.p_dirty {
            solver.update_P(&self.p_nz).map_err(setup_error)?;
            self.p_dirty = false;
        }
        solver.update_q(&self.q).map_err(setup_error)?;
        solver.update_A(&self.a_nz).map_err(setup_error)?;
        solver.update_b(&self.b).map_err(setup_error)?;
        solver.solve();
        self.iterations = solver.solution.iterations;
        if !matches!(
            solver.solution.status,
            SolverStatus::Solved
                | SolverStatus::PrimalInfeasible
                | SolverStatus::AlmostPrimalInfeasible
        ) {
            // Retry once at Clarabel's default tolerance (see TOL); the data is still loaded.
            solver
                .update_settings(Self::settings(TOL_RETRY))
                .map_err(setup_error)?;
            solver.solve();
            self.iterations += solver.solution.iterations;
            solver
                .update_settings(Self::settings(TOL))
                .map_err(setup_error)?;
        }
        let sol = &solver.solution;
        match sol.status {
            SolverStatus::Solved => {}
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                return Err(QpError::Infeasible)
            }
            other => {
                return Err(QpError::SolverFailed {
                    status: format!("{other:?}"),
                })
            }
        }
        for j in 0..m {
            let u = self.s[j] * (sol.x[j] - sol.x[m + j]);
            if !u.is_finite() {
                return Err(QpError::SolverFailed {
                    status: "Solved with a non-finite solution".to_string(),
                });
            }
            self.u[j] = u.clamp(self.lo[j], self.hi[j]);
        }

        // Independent check of every robust row in plain f64.
        for (i, row) in rows.iter().enumerate() {
            let lhs = row.min_gu(&self.u[..m]);
            let mut mag = 0.0;
            for j in 0..m {
                mag += row.g_lo[j].abs().max(row.g_hi[j].abs()) * self.u[j].abs();
            }
            let tol = VERIFY_TOL * 1.0f64.max(row.rhs.abs()).max(mag);
            if lhs < row.rhs - tol {
                return Err(QpError::Inaccurate {
                    row: i,
                    violation: row.rhs - lhs,
                });
            }
        }
        Ok(&self.u)
    }
}
