//! The dense path of [`RobustQp`](super::RobustQp): every robust row written as a few linear rows in
//! $(\tilde u, \tilde\delta)$, solved by the Goldfarb–Idnani solver of [`crate::dense`].
//!
//! A robust row is the minimum of finitely many linear functions of $u$, so it holds iff each of them is
//! $\ge 0$ (the *vertex rows*):
//! * MM rows: $\min_{G \in [g_{lo}, g_{hi}]} G u = \min$ over the vertices of the box $[g_{lo}, g_{hi}]$; only
//!   inputs with $g_{lo,j} < g_{hi,j}$ need both choices, so a row with $k$ uncertain entries of $L_g h$ gives
//!   $2^k$ rows (one for an exactly known $L_g h$).
//! * L rows over a box $\Theta$: $\min_\theta (\phi + \rho u)^\top\theta = \sum_{i \notin K}
//!   \min(\underline\theta_i \phi_i, \overline\theta_i \phi_i) + \min$ over the vertices of the box of the
//!   parameters $K = \{i : \rho_{i\cdot} \ne 0\}$ that multiply $u$: $2^{|K|}$ rows (one when $g$ does not
//!   depend on $\theta$, as for the ACC with known mass).
//! * L rows over a polytope $\Theta$ with enumerated vertices: one row per vertex (one row when $\rho = 0$).
//!
//! This is exact, like the auxiliary-variable forms of the Clarabel path, and keeps the QP in $m + 1$
//! variables. It applies when there are at most [`MAX_VARS`] variables, every polytopic $\Theta$ has
//! enumerated vertices, and the rows of a solve fit in [`MAX_ROWS`]; otherwise the Clarabel path is used
//! (with [`QpSolver::Auto`](super::QpSolver::Auto)) or the solve is refused ([`QpSolver::Dense`]).
//! Each vertex row is divided by its largest coefficient and tightened by the margin, as on the Clarabel path.

use super::{InputSet, LClfData, LRowData, LSet, MmRow, RowKind, RowRef, SetForm, Structure};
use crate::dense::{DenseError, DenseQp, DenseStatus};

/// Largest number of variables ($m$ plus $\delta$) of the dense path.
pub const MAX_VARS: usize = 24;

/// Largest number of rows (vertex rows plus input rows) of the dense path of the QP (17) itself.
pub const MAX_ROWS: usize = 256;

/// Largest number of rows of the max-margin fallback and of the conflict search after an infeasible step
/// (`DensePath::fill_max_margin`, and the QP rows when only the conflict set is sought). These run only
/// when a step is infeasible, so that the dense solver serves them for many more barriers than the QP path
/// (which hands larger steps to Clarabel); the row capacity is allocated at construction, as large as the
/// layout can need up to this limit (a few megabytes at most).
pub const MAX_WIDE_ROWS: usize = 16384;

/// Weight of the regularisation of the max-margin fallback (see [`DensePath::fill_max_margin`]).
pub(super) const MARGIN_REG: f64 = 1e-6;

/// Share of the total multiplier on the rows carrying $t$ above which a row blocks $t$
/// ([`DensePath::blocking`]).
pub(super) const BLOCK_FRAC: f64 = 1e-3;

/// Bound on the scaled reference $|\tilde k_j|$ in the max-margin objective (the scaled input box lies in
/// $[-1, 1]$): the reference only breaks ties there, and a far-away one would otherwise swamp both the margin
/// term and the test for blocking rows.
pub(super) const MARGIN_REF_CLAMP: f64 = 2.0;

/// Why the dense path cannot take a solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum NotDense {
    /// More rows than [`MAX_ROWS`].
    TooManyRows,
}

pub(super) struct DensePath {
    pub(super) qp: DenseQp,
    /// Columns: $\tilde u$ ($m$), then $\tilde\delta$ or $t$ (if any).
    n: usize,
    m: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    owner: Vec<(RowKind, usize)>,
    /// The divisor of every row (its largest coefficient in scaled units, or 1).
    nrm: Vec<f64>,
    rows: usize,
    /// The row capacity (at least [`MAX_ROWS`], at most [`MAX_WIDE_ROWS`]).
    cap: usize,
    /// The row limit of the current fill: [`MAX_ROWS`] for the QP, `cap` for the wide fills.
    limit: usize,
    g: Vec<f64>,
    c: Vec<f64>,
    coef: Vec<f64>,
    idx: Vec<usize>,
    kset: Vec<usize>,
    theta_v: Vec<f64>,
}

impl DensePath {
    /// `None` if the layout can never use the dense path (too many variables, or a polytopic $\Theta$ without
    /// vertices).
    pub(super) fn new(st: &Structure) -> Option<DensePath> {
        let m = st.m;
        let n = m + 1;
        if n > MAX_VARS
            || st
                .lsets
                .iter()
                .any(|l| matches!(l.form, SetForm::Poly { .. }) && l.vertices.is_none())
        {
            return None;
        }
        let pmax = st.lsets.iter().map(|l| l.p).max().unwrap_or(0);
        let cap = row_bound(st).clamp(MAX_ROWS, MAX_WIDE_ROWS);
        Some(DensePath {
            qp: DenseQp::new(n, cap),
            n,
            m,
            a: vec![0.0; cap * n],
            b: vec![0.0; cap],
            owner: vec![(RowKind::InputSet, 0); cap],
            nrm: vec![1.0; cap],
            rows: 0,
            cap,
            limit: MAX_ROWS,
            g: vec![0.0; n * n],
            c: vec![0.0; n],
            coef: vec![0.0; m],
            idx: Vec::with_capacity(m),
            kset: Vec::with_capacity(pmax),
            theta_v: vec![0.0; pmax],
        })
    }

    /// Appends the row $\text{coef}^\top \tilde u + e\, z_m \ge \text{rhs}$ (`e` on column $m$, the
    /// $\tilde\delta$ or $t$ column), normalised by its largest coefficient and tightened by `margin`.
    fn push(
        &mut self,
        n: usize,
        extra: f64,
        rhs: f64,
        margin: f64,
        owner: (RowKind, usize),
    ) -> Result<(), NotDense> {
        if self.rows >= self.limit {
            return Err(NotDense::TooManyRows);
        }
        let m = self.m;
        let mut nrm = extra.abs();
        for &v in &self.coef {
            nrm = nrm.max(v.abs());
        }
        let nrm = if nrm > 0.0 { nrm } else { 1.0 };
        let r = self.rows;
        let row = &mut self.a[r * n..(r + 1) * n];
        for j in 0..m {
            row[j] = self.coef[j] / nrm;
        }
        if n > m {
            row[m] = extra / nrm;
        }
        self.b[r] = rhs / nrm + margin;
        self.owner[r] = owner;
        self.nrm[r] = nrm;
        self.rows += 1;
        Ok(())
    }

    fn input_rows(&mut self, st: &Structure, n: usize) -> Result<(), NotDense> {
        let m = st.m;
        match &st.input {
            InputSet::Box(_) => {
                for j in 0..m {
                    self.coef.iter_mut().for_each(|c| *c = 0.0);
                    self.coef[j] = 1.0;
                    self.push(n, 0.0, st.lo[j] / st.s[j], 0.0, (RowKind::InputSet, 2 * j))?;
                    self.coef[j] = -1.0;
                    self.push(
                        n,
                        0.0,
                        -st.hi[j] / st.s[j],
                        0.0,
                        (RowKind::InputSet, 2 * j + 1),
                    )?;
                }
            }
            InputSet::Polytope(poly) => {
                for (k, (row, &bk)) in poly.a().chunks_exact(m).zip(poly.b()).enumerate() {
                    for j in 0..m {
                        self.coef[j] = -row[j] * st.s[j];
                    }
                    self.push(n, 0.0, -bk, 0.0, (RowKind::InputSet, k))?;
                }
            }
        }
        Ok(())
    }

    /// The vertex rows of an MM row in barrier form (`sign = 1`: barrier; `-1`: CLF, i.e.
    /// $\min_{G} (-G) u + \delta \ge -\mathrm{rhs}$), with `extra` on the last column.
    #[allow(clippy::too_many_arguments)]
    fn mm_rows(
        &mut self,
        st: &Structure,
        n: usize,
        row: &MmRow<'_>,
        sign: f64,
        extra: f64,
        margin: f64,
        owner: (RowKind, usize),
    ) -> Result<(), NotDense> {
        let m = st.m;
        self.idx.clear();
        for j in 0..m {
            if row.g_lo[j] < row.g_hi[j] {
                self.idx.push(j);
            }
        }
        let k = self.idx.len();
        if k >= usize::BITS as usize || (1usize << k) > self.limit {
            return Err(NotDense::TooManyRows);
        }
        for mask in 0..(1usize << k) {
            for j in 0..m {
                self.coef[j] = if sign > 0.0 {
                    row.g_lo[j]
                } else {
                    -row.g_hi[j]
                } * st.s[j];
            }
            for (bit, &j) in self.idx.iter().enumerate() {
                if mask >> bit & 1 == 1 {
                    self.coef[j] = if sign > 0.0 {
                        row.g_hi[j]
                    } else {
                        -row.g_lo[j]
                    } * st.s[j];
                }
            }
            self.push(n, extra, sign * row.rhs, margin, owner)?;
        }
        Ok(())
    }

    /// The vertex rows of an L row in barrier form: $\min_\theta \mathrm{sg}(\phi + \rho u)^\top \theta +
    /// \mathrm{sg}\,\tau u + k + \text{extra}\cdot z_m \ge 0$.
    #[allow(clippy::too_many_arguments)]
    fn l_rows(
        &mut self,
        st: &Structure,
        set: &LSet,
        n: usize,
        (phi, rho, tau): (&[f64], &[f64], &[f64]),
        sg: f64,
        k: f64,
        extra: f64,
        margin: f64,
        owner: (RowKind, usize),
    ) -> Result<(), NotDense> {
        let (m, p) = (st.m, set.p);
        let rho_zero = |i: usize| rho[i * m..(i + 1) * m].iter().all(|&v| v == 0.0);
        match &set.form {
            SetForm::Box { lo, hi } => {
                self.kset.clear();
                let mut base = k;
                for i in 0..p {
                    if rho_zero(i) {
                        base += (sg * phi[i] * lo[i]).min(sg * phi[i] * hi[i]);
                    } else {
                        self.kset.push(i);
                    }
                }
                let nk = self.kset.len();
                if nk >= usize::BITS as usize || (1usize << nk) > self.limit {
                    return Err(NotDense::TooManyRows);
                }
                for mask in 0..(1usize << nk) {
                    let mut cst = base;
                    for j in 0..m {
                        self.coef[j] = sg * tau[j];
                    }
                    for (bit, &i) in self.kset.iter().enumerate() {
                        let th = if mask >> bit & 1 == 1 { hi[i] } else { lo[i] };
                        cst += sg * phi[i] * th;
                        for j in 0..m {
                            self.coef[j] += sg * rho[i * m + j] * th;
                        }
                    }
                    for j in 0..m {
                        self.coef[j] *= st.s[j];
                    }
                    self.push(n, extra, -cst, margin, owner)?;
                }
            }
            SetForm::Poly { .. } => {
                let verts = set
                    .vertices
                    .as_ref()
                    .expect("DensePath::new admits only polytopes with vertices");
                let all_zero = (0..p).all(rho_zero);
                if all_zero {
                    let mut best = f64::INFINITY;
                    for v in verts {
                        let d: f64 = (0..p).map(|i| sg * phi[i] * v[i]).sum();
                        best = best.min(d);
                    }
                    for j in 0..m {
                        self.coef[j] = sg * tau[j] * st.s[j];
                    }
                    return self.push(n, extra, -(k + best), margin, owner);
                }
                for v in verts {
                    self.theta_v[..p].copy_from_slice(v);
                    let mut cst = k;
                    for j in 0..m {
                        self.coef[j] = sg * tau[j];
                    }
                    for i in 0..p {
                        let th = self.theta_v[i];
                        cst += sg * phi[i] * th;
                        for j in 0..m {
                            self.coef[j] += sg * rho[i * m + j] * th;
                        }
                    }
                    for j in 0..m {
                        self.coef[j] *= st.s[j];
                    }
                    self.push(n, extra, -cst, margin, owner)?;
                }
            }
        }
        Ok(())
    }

    /// The rows of the QP (17): input set, $\tilde\delta \ge 0$, every robust row; $\delta = d_s\tilde\delta$.
    /// At most [`MAX_ROWS`] rows, or the full capacity when `wide` (the conflict search of an infeasible
    /// step).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn fill_qp(
        &mut self,
        wide: bool,
        st: &Structure,
        mm_b: &[MmRow<'_>],
        mm_c: &[MmRow<'_>],
        l_b: &[LRowData<'_>],
        l_c: &[LClfData<'_>],
        psi: &[f64],
        ds: f64,
        margin: f64,
    ) -> Result<(), NotDense> {
        let n = st.m + usize::from(st.relax.is_some());
        self.rows = 0;
        self.limit = if wide { self.cap } else { MAX_ROWS };
        self.input_rows(st, n)?;
        let dcoef = if st.relax.is_some() { ds } else { 0.0 };
        if st.relax.is_some() {
            self.coef.iter_mut().for_each(|c| *c = 0.0);
            self.push(n, 1.0, 0.0, 0.0, (RowKind::InputSet, usize::MAX))?;
        }
        for (i, row) in mm_b.iter().enumerate() {
            self.mm_rows(st, n, row, 1.0, 0.0, margin, (RowKind::MmBarrier, i))?;
        }
        for (i, row) in mm_c.iter().enumerate() {
            self.mm_rows(st, n, row, -1.0, dcoef, margin, (RowKind::MmClf, i))?;
        }
        let nb = st.dsets.len();
        for (i, row) in l_b.iter().enumerate() {
            let k = row.sigma + psi[i];
            self.l_rows(
                st,
                &st.lsets[i],
                n,
                (row.phi, row.rho, row.tau),
                1.0,
                k,
                0.0,
                margin,
                (RowKind::LBarrier, i),
            )?;
        }
        for (i, row) in l_c.iter().enumerate() {
            let k = row.rhs - row.sigma;
            self.l_rows(
                st,
                &st.lsets[nb + i],
                n,
                (row.phi, row.rho, row.tau),
                -1.0,
                k,
                dcoef,
                margin,
                (RowKind::LClf, i),
            )?;
        }
        self.n = n;
        Ok(())
    }

    /// The rows of one stage of the max-margin problem: input set, every *barrier* row with $-t$ on the last
    /// column (normalised like the QP rows, so $t$ is the smallest normalised margin), and $t \le 1$. A barrier
    /// `b` with `fixed[b] = Some(level)` (MM barriers first, then L barriers) is held at its level instead: its rows
    /// are $\ge$ level (less $10^{-9}$ relative, so that the previous stage's optimum stays feasible) and do not
    /// involve $t$.
    pub(super) fn fill_max_margin(
        &mut self,
        st: &Structure,
        mm_b: &[MmRow<'_>],
        l_b: &[LRowData<'_>],
        psi: &[f64],
        fixed: &[Option<f64>],
    ) -> Result<(), NotDense> {
        let n = st.m + 1;
        self.rows = 0;
        self.limit = self.cap;
        self.input_rows(st, n)?;
        for (i, row) in mm_b.iter().enumerate() {
            let first = self.rows;
            self.mm_rows(st, n, row, 1.0, 0.0, 0.0, (RowKind::MmBarrier, i))?;
            self.set_t_column(n, first, fixed[i]);
        }
        let nb = mm_b.len();
        for (i, row) in l_b.iter().enumerate() {
            let k = row.sigma + psi[i];
            let first = self.rows;
            self.l_rows(
                st,
                &st.lsets[i],
                n,
                (row.phi, row.rho, row.tau),
                1.0,
                k,
                0.0,
                0.0,
                (RowKind::LBarrier, i),
            )?;
            self.set_t_column(n, first, fixed[nb + i]);
        }
        self.coef.iter_mut().for_each(|c| *c = 0.0);
        self.push(n, -1.0, -1.0, 0.0, (RowKind::InputSet, usize::MAX))?;
        self.n = n;
        Ok(())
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
    pub(super) fn blocking(&self, n_mm: usize, out: &mut [bool]) {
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
    fn set_t_column(&mut self, n: usize, first: usize, fixed: Option<f64>) {
        let m = self.m;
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

    /// Sets the objective $\tfrac12 z^\top G z + c^\top z$ (`g` is `n x n` row-major).
    pub(super) fn set_objective(
        &mut self,
        n: usize,
        fill: impl FnOnce(&mut [f64], &mut [f64]),
    ) -> Result<(), DenseError> {
        let (g, c) = (&mut self.g[..n * n], &mut self.c[..n]);
        g.iter_mut().for_each(|v| *v = 0.0);
        c.iter_mut().for_each(|v| *v = 0.0);
        fill(g, c);
        self.qp.set_objective(&self.g[..n * n], &self.c[..n])
    }

    pub(super) fn solve(&mut self) -> Result<DenseStatus, DenseError> {
        let (n, r) = (self.n, self.rows);
        self.qp.solve(&self.a[..r * n], &self.b[..r])
    }

    pub(super) fn z(&self) -> &[f64] {
        self.qp.z()
    }

    /// The owners of the rows of the dense solver's conflict set, deduplicated, in order.
    /// (Rows without an owner, the $\delta \ge 0$ and $t \le 1$ rows, are left out.)
    pub(super) fn conflict_owners(&self, out: &mut Vec<RowRef>) {
        out.clear();
        for &r in self.qp.conflict() {
            let (kind, index) = self.owner[r];
            let o = RowRef { kind, index };
            if index != usize::MAX && !out.contains(&o) {
                out.push(o);
            }
        }
    }
}

/// The most rows a fill can need for the layout (saturating): the input rows, the $\tilde\delta$ or $t$ row,
/// $2^m$ vertex rows for every MM row (every entry of $L_g h$ uncertain), $2^p$ for every L row over a box and
/// one per vertex over a polytope.
fn row_bound(st: &Structure) -> usize {
    let pow2 = |k: usize| {
        if k >= usize::BITS as usize - 1 {
            usize::MAX
        } else {
            1usize << k
        }
    };
    let input = match &st.input {
        InputSet::Box(_) => 2 * st.m,
        InputSet::Polytope(poly) => poly.b().len(),
    };
    let mut rows = input.saturating_add(1);
    rows = rows.saturating_add((st.n_mm_b + st.n_mm_c).saturating_mul(pow2(st.m)));
    for set in &st.lsets {
        let r = match (&set.form, &set.vertices) {
            (SetForm::Box { .. }, _) => pow2(set.p),
            (SetForm::Poly { .. }, Some(v)) => v.len().max(1),
            (SetForm::Poly { .. }, None) => usize::MAX,
        };
        rows = rows.saturating_add(r);
    }
    rows
}
