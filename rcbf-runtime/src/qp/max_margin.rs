//! The fallback of an infeasible step: [`RobustQp::solve_max_margin`], the input that maximises the smallest
//! normalised barrier margin, lexicographically, on the dense solver; and the rows of its stages.

use super::dense_path::dense_error;
use super::error::{RobustQpError, RowKind};
use super::layout::{l_norms, mm_norm, LForm, Structure};
use super::rows::Rows;
use super::vertex::{DensePath, Entry, NotDense, Width};
use super::{QpSolver, RobustQp};
use crate::dense::{DenseError, DenseStatus};

/// Weight of the regularisation of the max-margin fallback (see [`RobustQp::solve_max_margin`]).
const MARGIN_REG: f64 = 1e-6;

/// Share of the total multiplier on the rows carrying $t$ above which a row blocks $t$
/// ([`DensePath::blocking`]).
const BLOCK_FRAC: f64 = 1e-3;

/// Bound on the scaled reference $|\tilde k_j|$ in the max-margin objective (the scaled input box lies in
/// $[-1, 1]$): the reference only breaks ties there, and a far-away one would otherwise swamp both the margin
/// term and the test for blocking rows.
const MARGIN_REF_CLAMP: f64 = 2.0;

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

impl RobustQp {
    /// The fallback for an infeasible step: the input $u \in \mathcal U$ that maximises the smallest
    /// normalised margin $t$ of the *barrier* rows (the CLF rows are ignored),
    /// $$\max_{u \in \mathcal U,\ t \le 1} t \quad\text{s.t. every vertex row of every barrier} \ge t,$$
    /// where each vertex row (see "Solvers" in the documentation of [`crate::qp`]) is divided by its largest
    /// coefficient in scaled inputs $\tilde u = u / s$. The LP is solved by the dense solver with the
    /// regularisation $\tfrac{\epsilon}{2}(\|\tilde u - \tilde k\|^2 + t^2)$, $\epsilon = 10^{-6}$ (strictly
    /// convex, and among near-optimal inputs it prefers the one closest to the reference `k`; each
    /// $\tilde k_j = k_j / s_j$ is clamped to $[-2, 2]$, twice the scaled input box, so that a far-away
    /// reference cannot swamp the margin); the $t$ it finds is within $\tfrac{\epsilon}{2}(4m + 1)$ of the
    /// largest achievable. When the barrier rows are feasible this gives $t \ge 0$ (up to that amount) and a
    /// $u$ that satisfies them all; otherwise $t < 0$ and $u$ is the least-violating input. The returned
    /// margins are checked in plain `f64` (they are not required to be non-negative).
    ///
    /// The maximisation is lexicographic (progressive filling): after the first stage, the barriers whose rows
    /// block $t$ (a row carrying at least 10⁻³ of the total multiplier of the $t$ rows; rows that are active
    /// only because of the pull towards $\tilde k$ carry about $10^{-6}$ of it) are held at that level and the
    /// smallest margin of the others is maximised again, until every barrier is held or the remaining ones all
    /// reach $t \ge 0$. With decoupled barriers (one per joint of a robot, say) a barrier that cannot be saved
    /// then does not pull the inputs of the others away from what keeps them safe. The returned `t` is the
    /// first stage's (the smallest margin).
    ///
    /// Errors: those of [`RobustQp::solve`] for bad data, and [`RobustQpError::DenseNotApplicable`] when the
    /// dense solver does not apply (the fallback needs it): more than
    /// [`DENSE_MAX_VARS`](super::DENSE_MAX_VARS) variables, a polytopic $\Theta$ without enumerated vertices,
    /// or more than [`DENSE_MAX_WIDE_ROWS`](super::DENSE_MAX_WIDE_ROWS) rows (the limit is not
    /// [`DENSE_MAX_ROWS`](super::DENSE_MAX_ROWS), that of the QP path).
    pub fn solve_max_margin(
        &mut self,
        reference: &[f64],
        rows: Rows<'_>,
    ) -> Result<MaxMarginSolution<'_>, RobustQpError> {
        // The conflict set of the preceding infeasible solve is kept.
        self.check_step(reference, rows)?;
        let RobustQp {
            st,
            dense,
            psi,
            fixed,
            block,
            u,
            ..
        } = self;
        let m = st.m;
        let n = m + 1;
        let Some(dp) = dense.as_mut() else {
            return Err(RobustQpError::DenseNotApplicable {
                reason: "the max-margin fallback needs the dense solver",
            });
        };
        let s = &st.s;
        dp.set_objective(n, |g, c| {
            for j in 0..m {
                g[j * n + j] = 1.0;
                c[j] = -(reference[j] / s[j]).clamp(-MARGIN_REF_CLAMP, MARGIN_REF_CLAMP);
            }
            g[m * n + m] = 1.0;
            c[m] = -1.0 / MARGIN_REG;
        })
        .map_err(dense_error)?;
        // Lexicographic max-min (progressive filling): maximise the smallest margin t; fix the barriers whose
        // rows block it at that level; maximise the smallest margin of the others; and so on, until every
        // barrier is fixed or the free ones all reach t >= 0. A barrier that cannot be saved thus does not drag
        // the inputs of the others away from what keeps them safe.
        let nbar = st.n_mm_barriers + st.l_barriers.len();
        fixed.iter_mut().for_each(|f| *f = None);
        let mut t_first = f64::NAN;
        for stage in 0..=nbar {
            if dp.fill_max_margin(st, rows, psi, fixed).is_err() {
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
                u[j] = s[j] * z[j];
            }
            if t >= 0.0 {
                break;
            }
            block.iter_mut().for_each(|b| *b = false);
            dp.blocking(st.n_mm_barriers, block);
            let mut any = false;
            for b in 0..nbar {
                if fixed[b].is_none() && block[b] {
                    fixed[b] = Some(t);
                    any = true;
                }
            }
            if !any || fixed.iter().all(|f| f.is_some()) {
                break;
            }
        }
        for j in 0..m {
            if !u[j].is_finite() {
                return Err(RobustQpError::DenseFailed {
                    reason: "non-finite max-margin solution",
                });
            }
            u[j] = st.clamp_input(j, u[j]);
        }
        self.used = QpSolver::Dense;
        self.evaluate(rows, 0.0)?;
        // Report no more than the verified margins allow: a row that the solver's tolerance let slip below 0
        // makes t negative.
        let (mm_barrier_margins, _, l_barrier_margins, _) = self.margins_by_kind();
        let mut t = t_first;
        for (row, &margin) in rows.mm_barriers.iter().zip(mm_barrier_margins) {
            t = t.min(margin / mm_norm(&self.st.s, row));
        }
        for ((row, set), &margin) in rows
            .l_barriers
            .iter()
            .zip(&self.st.l_barriers)
            .zip(l_barrier_margins)
        {
            let v = margin / l_norms(&set.theta, &self.st.s, &LForm::barrier(row)).1;
            if v.is_finite() {
                t = t.min(v);
            }
        }
        Ok(MaxMarginSolution {
            u: &self.u,
            t,
            mm_barrier_margins,
            l_barrier_margins,
        })
    }
}

impl DensePath {
    /// The rows of one stage of the max-margin problem: input set, every *barrier* row with $-t$ on the last
    /// column (normalised like the QP rows, so $t$ is the smallest normalised margin), and $t \le 1$. A barrier
    /// `b` with `fixed[b] = Some(level)` (MM barriers first, then L barriers) is held at its level instead: its
    /// rows are $\ge$ level (less $10^{-9}$ relative, so that the previous stage's optimum stays feasible) and
    /// do not involve $t$.
    fn fill_max_margin(
        &mut self,
        st: &Structure,
        rows: Rows<'_>,
        psi: &[f64],
        fixed: &[Option<f64>],
    ) -> Result<(), NotDense> {
        let s = &st.s;
        self.start(st.m + 1, Width::Wide);
        self.input_rows(st)?;
        let entry = |owner| Entry {
            extra: 0.0,
            margin: 0.0,
            owner,
        };
        for (i, row) in rows.mm_barriers.iter().enumerate() {
            let first = self.rows;
            self.mm_rows(s, row, 1.0, entry((RowKind::MmBarrier, i)))?;
            self.set_t_column(first, fixed[i]);
        }
        let nb = rows.mm_barriers.len();
        for (i, ((row, set), &psi)) in rows
            .l_barriers
            .iter()
            .zip(&st.l_barriers)
            .zip(psi)
            .enumerate()
        {
            let first = self.rows;
            let form = LForm::barrier(row).with_k(row.sigma + psi);
            self.l_rows(s, &set.theta, form, entry((RowKind::LBarrier, i)))?;
            self.set_t_column(first, fixed[nb + i]);
        }
        self.coef.iter_mut().for_each(|c| *c = 0.0);
        let t_row = Entry {
            extra: -1.0,
            ..entry((RowKind::InputSet, usize::MAX))
        };
        self.push(-1.0, t_row)
    }

    /// Which barriers block $t$ at the last stage's optimum; `out[b]` is set, the others are left alone.
    ///
    /// A row that carries $t$ has multiplier $\lambda_r = \lambda^{LP}_r / \epsilon + \mu_r$: the dual
    /// of the max-$t$ LP scaled by $1/\epsilon$, plus a part $\mu_r$ of the size of $\|\tilde u - \tilde k\|$ from
    /// the regularisation, which makes rows active that do not block $t$ at all (a barrier with room to spare
    /// is pulled down to the level $t$ by the pull towards $\tilde k$). The rows carrying $t$ have
    /// $\sum \lambda_r = 1/\epsilon - t$, so a barrier blocks when one of its rows carries at least
    /// [`BLOCK_FRAC`] of that sum; at least one does (no more than $n$ rows are active), and the
    /// regularisation part stays far below it because $\tilde k$ is clamped (`solve_max_margin`).
    fn blocking(&self, n_mm: usize, out: &mut [bool]) {
        let lambda = self.qp.multipliers();
        let n = self.n;
        let m = n - 1;
        let carries_t = |r: usize| self.a[r * n + m] == -1.0 && self.owner[r].1 != usize::MAX;
        let total: f64 = (0..self.rows)
            .filter(|&r| carries_t(r))
            .map(|r| lambda[r].max(0.0))
            .sum();
        let threshold = BLOCK_FRAC * total;
        for r in 0..self.rows {
            if carries_t(r) && lambda[r] > 0.0 && lambda[r] >= threshold {
                match self.owner[r] {
                    (RowKind::MmBarrier, i) => out[i] = true,
                    (RowKind::LBarrier, i) => out[n_mm + i] = true,
                    _ => {}
                }
            }
        }
    }

    /// Divides the rows `first..` (one barrier's vertex rows) by their largest divisor instead of their own,
    /// so that $t$ measures the barrier's margin (the minimum of its vertex rows) in one unit; then puts $-1$
    /// on their $t$ column, or, for a barrier fixed at `level`, raises their right-hand side to the level
    /// instead. (With a divisor per vertex row, $t$ would maximise the smallest vertex row *each in its own
    /// unit*, which is not the largest margin of the barrier when its vertex rows differ in size.)
    fn set_t_column(&mut self, first: usize, fixed: Option<f64>) {
        let (m, n) = (self.m, self.n);
        let common = self.nrm[first..self.rows]
            .iter()
            .fold(0.0f64, |a, &v| a.max(v));
        for r in first..self.rows {
            let f = self.nrm[r] / common;
            self.a[r * n..(r + 1) * n].iter_mut().for_each(|v| *v *= f);
            self.b[r] *= f;
            self.nrm[r] = common;
        }
        for r in first..self.rows {
            match fixed {
                None => self.a[r * n + m] = -1.0,
                Some(level) => {
                    self.a[r * n + m] = 0.0;
                    self.b[r] += level - 1e-9 * (1.0 + level.abs());
                }
            }
        }
    }
}
