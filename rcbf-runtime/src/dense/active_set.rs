//! The solve of [`DenseQp`]: the dual active-set iteration of Goldfarb and Idnani (module documentation of
//! [`crate::dense`]), the Givens updates of $J$ and $R$ when a row enters or leaves the active set, the
//! infeasibility certificates, the refinement of an optimum and its final check.
//!
//! The triangular solves with $R$ go through [`crate::linalg`] (nalgebra). The rotations of [`DenseQp::add`]
//! and [`DenseQp::drop`] are written out: nalgebra has no update of a QR factorisation by a column, and its
//! `GivensRotation` squares the entries without scaling, so it overflows for entries beyond about `1e154` (and
//! divides by an underflowed zero below about `1e-162`), where `f64::hypot` does not; the tests of this solver
//! run data across the whole range of `f64`.

use super::{dim, DenseError, DenseQp, DenseStatus, DEP_TOL, FEAS_TOL, FINAL_PASSES, FINAL_TOL};
use crate::dimension::DimensionError;
use crate::linalg::{solve_upper, solve_upper_transposed};

/// `f64::max(a, b)` for an `a` that is not NaN (then both give `b` when `b > a` and `a` otherwise, a NaN
/// `b` included): one comparison, without the NaN handling of `f64::max`, on the row loops of a solve.
#[inline(always)]
fn max_nn(a: f64, b: f64) -> f64 {
    if b > a {
        b
    } else {
        a
    }
}

/// What step 1 of the iteration found ([`DenseQp::pick_row`]).
enum Pick {
    /// The row to add and its feasibility tolerance.
    Row(usize, f64),
    /// No violated row.
    Nothing,
    /// A row whose value at the iterate overflows.
    NonFinite(usize),
    /// A violated row with no non-zero entry: no point satisfies it.
    Empty(usize),
}

impl DenseQp {
    /// Solves for the rows `a` (`rows x n`, row-major) and `b` (length `rows`). An overflow during the solve
    /// (data near the limits of `f64`) is [`DenseError::NonFinite`], never a panic or a non-finite answer.
    pub fn solve(&mut self, a: &[f64], b: &[f64]) -> Result<DenseStatus, DenseError> {
        // The rows in the scaled variables (the buffer is moved out for the solve, without allocating).
        let mut at = std::mem::take(&mut self.ascaled);
        let n = self.n;
        // Whether every entry of `a`, of the scaled rows and of `b` is finite, found in the same pass as the
        // scaling (then `solve_scaled` does not scan them again; otherwise it finds and reports the first bad
        // entry).
        let finite = self.has_objective
            && n > 0
            && a.len() == b.len() * n
            && a.len() <= at.len()
            && fixed_n!(n, self.scale_rows(a, b, &mut at[..a.len()]));
        let res = self.solve_scaled(a, &at, b, finite);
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

    /// Step 1 of the iteration: the violated row to add among the rows neither active nor set aside, a
    /// previously active one first, then the most violated by normalised distance, with its feasibility
    /// tolerance (module documentation, "Tolerances"); `n` as the constant `N` (`fixed_n!`). `loose` is set
    /// when, for some row, the allowance of the path exceeds the final check's. The rows are visited in order
    /// and the first overflow or empty row ends the search, as in the loop this was written out of.
    fn pick_row<const N: usize>(&self, a: &[f64], b: &[f64], loose: &mut bool) -> Pick {
        let n = dim::<N>(self.n);
        let (z, ymax) = (&self.z[..n], &self.ymax[..n]);
        let mut pick: Option<(usize, bool, f64, f64)> = None;
        for i in 0..b.len() {
            if self.is_active[i] || self.skip[i] {
                continue;
            }
            let row = &a[i * n..(i + 1) * n];
            let (mut v, mut mag, mut nrm, mut rz) = (0.0, 0.0, 0.0, 0.0);
            for k in 0..n {
                let t = row[k] * z[k];
                v += t;
                mag += t.abs();
                nrm += row[k] * row[k];
                rz += row[k].abs() * ymax[k];
            }
            let slack = v - b[i];
            let tol = FEAS_TOL * max_nn(max_nn(max_nn(1.0, b[i].abs()), mag), rz);
            // The allowance of the path exceeds the final check's for this row.
            *loose |= rz > max_nn(1.0, b[i].abs() + mag);
            if !(slack.is_finite() && nrm.is_finite()) {
                return Pick::NonFinite(i);
            }
            if slack >= -tol || nrm == 0.0 {
                if slack < -tol {
                    return Pick::Empty(i);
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
        match pick {
            Some((p, _, _, tol)) => Pick::Row(p, tol),
            None => Pick::Nothing,
        }
    }

    /// The rows `a` (`b.len() x n`, `n > 0`) in the scaled variables into `at` (of the same length),
    /// $\tilde a_{ik} = a_{ik} d_k$. `true` when every entry of `a`, `at` and `b` is finite; `false` when one
    /// is not, and also (rarely: data near the limits of `f64`) when they are but their sum overflows.
    fn scale_rows<const N: usize>(&self, a: &[f64], b: &[f64], at: &mut [f64]) -> bool {
        let n = dim::<N>(self.n);
        let d = &self.dsc[..n];
        // A non-finite `v` makes `v * d` non-finite or NaN (`d` is finite and positive), and an infinite or
        // NaN term makes the sum infinite or NaN: one addition per entry instead of a test and a branch. (A
        // `false` from an overflow of the sum only sends the caller to its scans, which then find nothing.)
        let mut sum = 0.0;
        // Row by row (an integer division per entry, `i % n`, cost more than the products).
        for ((row, out), &br) in a.chunks_exact(n).zip(at.chunks_exact_mut(n)).zip(b) {
            for k in 0..n {
                out[k] = row[k] * d[k];
                sum += out[k];
            }
            sum += br;
        }
        sum.is_finite()
    }

    /// [`DenseQp::solve`] on the rows `a` (checked) in the scaled variables (`at`); `finite`: every entry of
    /// `a`, `at` and `b` is already known finite (otherwise they are scanned here).
    fn solve_scaled(
        &mut self,
        a: &[f64],
        at: &[f64],
        b: &[f64],
        finite: bool,
    ) -> Result<DenseStatus, DenseError> {
        if !self.has_objective {
            return Err(DenseError::NoObjective);
        }
        let (n, rows, s) = (self.n, b.len(), self.cap_n);
        if rows > self.cap_r {
            return Err(DimensionError {
                what: "number of rows (capacity)",
                expected: self.cap_r,
                found: rows,
            }
            .into());
        }
        DimensionError::check("row matrix (rows * n)", rows * n, a.len())?;
        if !finite {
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
        }
        // From here on the rows are those of the scaled variables.
        let a = &at[..rows * n];
        if !finite {
            if let Some(i) = a.iter().position(|v| !v.is_finite()) {
                return Err(DenseError::NonFinite {
                    what: "scaled row matrix (overflow)",
                    index: i,
                });
            }
        }
        if rows != self.rows {
            self.was_active.iter_mut().for_each(|a| *a = false);
            self.n_warm = 0;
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
        self.z[..n].copy_from_slice(&self.z0[..n]);

        // Every `Optimal` goes through a final check of every row against a tolerance relative to the row's
        // terms at the answer (not to the largest iterate so far, see "Final check" in the module
        // documentation). A row that fails it sends the method on from the current active set with the
        // rounding allowance reset to the answer's size, at most `FINAL_PASSES` times.
        let mut passes = 0;
        // Whether the last pass of step 1 used, for some row, a larger allowance than the final check's.
        let mut loose;
        // Whether the warm start's shortcut gave the answer (then it is already the closed form below).
        let shortcut = self.warm_optimum(a, b);
        let status = 'solve: {
            if shortcut {
                break 'solve DenseStatus::Optimal;
            }
            // The iteration's start (the shortcut reads neither: it works from J0 and z0).
            self.j[..s * s].copy_from_slice(&self.j0[..s * s]);
            // The size of the unconstrained minimiser, and of every iterate since, enters the rounding error of
            // the later iterates (a variable held at 0 by two rows drifts by the rounding of the others'
            // excursions).
            for k in 0..n {
                self.ymax[k] = self.z0[k].abs();
            }
            loop {
                let status = 'outer: loop {
                    // Step 1: the violated row to add (a previously active one first, then the most violated).
                    loose = false;
                    let pick = match fixed_n!(n, self.pick_row(a, b, &mut loose)) {
                        Pick::Row(p, tol_p) => Some((p, tol_p)),
                        Pick::Nothing => None,
                        Pick::NonFinite(i) => {
                            return Err(DenseError::NonFinite {
                                what: "a row's value at an iterate (overflow)",
                                index: i,
                            })
                        }
                        Pick::Empty(i) => {
                            // 0 >= b_i > 0: a row that no point satisfies.
                            self.conflict.push(i);
                            break 'outer DenseStatus::Infeasible;
                        }
                    };
                    let Some((p, tol_p)) = pick else {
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
                                act = act.max(
                                    (v - b[r]).abs() / mag.max(b[r].abs()).max(f64::MIN_POSITIVE),
                                );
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
                        self.rdir[..q].copy_from_slice(&self.d[..q]);
                        solve_upper(&self.r, q, s, &mut self.rdir[..q]);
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
            }
        };
        if status == DenseStatus::Optimal && !shortcut && (1..=2.min(n)).contains(&self.q) {
            // The same closed form as the warm start's shortcut on the final active set, so that the answer
            // is the same bits whether the shortcut or the iteration found that set (it does not depend on the
            // previous solve); kept only if it passes the same checks, else the iteration's point stays.
            let q = self.q;
            let mut set = [self.active[0], if q == 2 { self.active[1] } else { 0 }];
            if q == 2 && set[1] < set[0] {
                set.swap(0, 1);
            }
            let order = [self.active[0], if q == 2 { self.active[1] } else { 0 }];
            self.ymax[..n].copy_from_slice(&self.z[..n]);
            if !self.closed_form(a, b, set, q) {
                self.z[..n].copy_from_slice(&self.ymax[..n]);
                self.active[..q].copy_from_slice(&order[..q]);
                self.q = q;
            }
        }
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
                // `was_active` is true exactly at `warm[..n_warm]`: clear those, not every row.
                for &i in &self.warm[..self.n_warm] {
                    self.was_active[i] = false;
                }
                for jx in 0..self.q {
                    let i = self.active[jx];
                    self.lambda[i] = self.u[jx].max(0.0);
                    self.was_active[i] = true;
                }
                let q = self.q;
                self.warm[..q].copy_from_slice(&self.active[..q]);
                self.warm[..q].sort_unstable();
                self.n_warm = q;
            }
            _ => self.q = self.q.min(n),
        }
        Ok(status)
    }

    /// The warm start's shortcut (module documentation, "Warm start"): the optimum on the rows that were
    /// active at the previous solve, when there are at most two of them and it is the optimum of this one.
    ///
    /// With those rows $N$ held with equality, the KKT point is $y = y_0 + \tilde G^{-1} N \lambda$ with
    /// $(N^\top \tilde G^{-1} N) \lambda = b_N - N^\top y_0$, where $\tilde G^{-1} = J_0 J_0^\top$: a 1×1 or 2×2
    /// system. It is taken only if its matrix is well conditioned, every $\lambda_j \ge 0$, the active rows
    /// hold to `FINAL_TOL / 4` relative and every row passes the final check (module documentation, "Final
    /// check"): then $y$ satisfies every condition under which the iteration reports `Optimal` (stationarity by
    /// construction, the multipliers, every row), and it is the optimum the iteration would reach (the QP is
    /// strictly convex), without its row scans and factor updates. Otherwise (a new active set, a dependent
    /// pair, a negative multiplier) `false`, with nothing changed that the iteration reads: it starts from
    /// the unconstrained minimiser as without the shortcut.
    fn warm_optimum(&mut self, a: &[f64], b: &[f64]) -> bool {
        let n = self.n;
        // The rows of the last optimum in increasing order (`warm`, the rows where `was_active` is true);
        // more than two, or more than `n`, are left to the iteration.
        let q = self.n_warm;
        if q > 2 || q > n {
            return false;
        }
        let warm = [
            if q > 0 { self.warm[0] } else { 0 },
            if q > 1 { self.warm[1] } else { 0 },
        ];
        if self.closed_form(a, b, warm, q) {
            for &row in &warm[..q] {
                self.is_active[row] = true;
            }
            true
        } else {
            self.q = 0;
            self.z[..n].copy_from_slice(&self.z0[..n]);
            false
        }
    }

    /// The optimum with the rows `set[..q]` (`q <= 2`, increasing) held with equality, in closed form (see
    /// [`DenseQp::warm_optimum`]): on success `z`, `active[..q]`, `q` and the multipliers `u[..q]` hold it
    /// and the result is `true`; `false` when it fails a check (then `z`, `active` and `q` are overwritten).
    fn closed_form(&mut self, a: &[f64], b: &[f64], warm: [usize; 2], q: usize) -> bool {
        fixed_n!(self.n, self.closed_form_n(a, b, warm, q))
    }

    /// [`DenseQp::closed_form`] with `n` as the constant `N` (`fixed_n!`).
    fn closed_form_n<const N: usize>(
        &mut self,
        a: &[f64],
        b: &[f64],
        warm: [usize; 2],
        q: usize,
    ) -> bool {
        let (n, s) = (dim::<N>(self.n), self.cap_n);
        // W = J0^T N (n x q) and the residual r = b_N - N^T y0.
        let mut lam = [0.0f64; 2];
        if q > 0 {
            let mut m = [[0.0f64; 2]; 2];
            let mut r = [0.0f64; 2];
            for jx in 0..q {
                let row = &a[warm[jx] * n..(warm[jx] + 1) * n];
                let mut v = b[warm[jx]];
                for k in 0..n {
                    v -= row[k] * self.z0[k];
                }
                r[jx] = v;
            }
            // M = W^T W with W[k][jx] = sum_i J0[i][k] a_{warm[jx], i}.
            for k in 0..n {
                let mut wk = [0.0f64; 2];
                for jx in 0..q {
                    let row = &a[warm[jx] * n..(warm[jx] + 1) * n];
                    let mut v = 0.0;
                    for i in 0..n {
                        v += self.j0[i * s + k] * row[i];
                    }
                    wk[jx] = v;
                }
                self.d[k] = wk[0];
                self.step[k] = wk[1];
                for j1 in 0..q {
                    for j2 in 0..q {
                        m[j1][j2] += wk[j1] * wk[j2];
                    }
                }
            }
            if q == 1 {
                if m[0][0].is_nan() || m[0][0] <= 0.0 {
                    return false;
                }
                lam[0] = r[0] / m[0][0];
            } else {
                let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
                // A nearly dependent pair is left to the iteration (its dependence tests).
                if det.is_nan() || det <= 1e-8 * m[0][0] * m[1][1] {
                    return false;
                }
                lam[0] = (r[0] * m[1][1] - m[0][1] * r[1]) / det;
                lam[1] = (m[0][0] * r[1] - m[1][0] * r[0]) / det;
            }
            let valid = |l: f64| l.is_finite() && l >= 0.0;
            if !(valid(lam[0]) && valid(lam[1])) {
                return false;
            }
        }
        // y = y0 + J0 (W lambda), into z (the iteration starts from z0 and J0 again if the shortcut fails).
        // With no row, y0 itself, as the iteration leaves it (adding a zero would turn a -0.0 into +0.0).
        if q == 0 {
            self.z[..n].copy_from_slice(&self.z0[..n]);
        } else {
            for k in 0..n {
                self.rdir[k] =
                    self.d[k] * lam[0] + if q == 2 { self.step[k] * lam[1] } else { 0.0 };
            }
            for i in 0..n {
                let mut v = self.z0[i];
                for k in 0..n {
                    v += self.j0[i * s + k] * self.rdir[k];
                }
                self.z[i] = v;
            }
        }
        self.active[..q].copy_from_slice(&warm[..q]);
        self.q = q;
        let accepted = self.z[..n].iter().all(|v| v.is_finite()) && {
            let act = self.active_residual_n::<N>(a, b);
            act <= 0.25 * FINAL_TOL && self.final_violation_n::<N>(a, b, act).is_none()
        };
        if accepted {
            self.u[..q].copy_from_slice(&lam[..q]);
        }
        accepted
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
            // w = R^{-T} rho, with rho the residual of the active rows.
            for i in 0..q {
                let row = self.active[i];
                let mut v = b[row];
                for k in 0..n {
                    v -= a[row * n + k] * self.z[k];
                }
                self.rdir[i] = v;
            }
            solve_upper_transposed(&self.r, q, s, &mut self.rdir[..q]);
            // Delta u = R^{-1} w, into d.
            self.d[..q].copy_from_slice(&self.rdir[..q]);
            solve_upper(&self.r, q, s, &mut self.d[..q]);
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
        self.final_violation_at(a, b, self.active_residual(a, b))
    }

    /// [`DenseQp::final_violation`] with the active rows' residual `act` (`active_residual`) already known.
    fn final_violation_at(&self, a: &[f64], b: &[f64], act: f64) -> Option<usize> {
        fixed_n!(self.n, self.final_violation_n(a, b, act))
    }

    /// [`DenseQp::final_violation_at`] with `n` as the constant `N` (`fixed_n!`).
    fn final_violation_n<const N: usize>(&self, a: &[f64], b: &[f64], act: f64) -> Option<usize> {
        let n = dim::<N>(self.n);
        let rel = FEAS_TOL + (4.0 * act).min(FINAL_TOL);
        // A NaN residual (it cannot be: the data and the iterate are finite) would make every row fail.
        let rel = if rel.is_nan() { 0.0 } else { rel };
        let z = &self.z[..n];
        let a = &a[..b.len() * n];
        for (row, &br) in b.iter().enumerate() {
            let ar = &a[row * n..row * n + n];
            let (mut v, mut mag) = (-br, br.abs());
            for k in 0..n {
                let t = ar[k] * z[k];
                v += t;
                mag += t.abs();
            }
            // (NaN fails.)
            if v.is_nan() || v < -rel * max_nn(1.0, mag) {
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
        fixed_n!(self.n, self.active_residual_n(a, b))
    }

    /// [`DenseQp::active_residual`] with `n` as the constant `N` (`fixed_n!`).
    fn active_residual_n<const N: usize>(&self, a: &[f64], b: &[f64]) -> f64 {
        let n = dim::<N>(self.n);
        let z = &self.z[..n];
        let mut worst = 0.0f64;
        for &row in &self.active[..self.q] {
            let ar = &a[row * n..(row + 1) * n];
            let (mut v, mut mag) = (b[row], b[row].abs());
            for k in 0..n {
                let t = ar[k] * z[k];
                v -= t;
                mag += t.abs();
            }
            worst = max_nn(worst, v.abs() / max_nn(f64::MIN_POSITIVE, mag));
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
}
