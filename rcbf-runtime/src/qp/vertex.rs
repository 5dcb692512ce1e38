//! The vertex rows of the dense path of [`RobustQp`](super::RobustQp): every robust row written as a few
//! linear rows in $(\tilde u, \tilde\delta)$, for the Goldfarb–Idnani solver of [`crate::dense`].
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
//! This is exact, like the auxiliary-variable forms of the Clarabel path, and keeps the QP in $m + 1$ variables. It
//! applies when there are at most [`MAX_VARS`] variables, every polytopic $\Theta$ has enumerated vertices, and the
//! rows of a solve fit in [`MAX_ROWS`]; otherwise the Clarabel path is used (with
//! [`QpSolver::Auto`](super::QpSolver::Auto)) or the solve is refused
//! ([`QpSolver::Dense`](super::QpSolver::Dense)). Each vertex row is divided by its largest coefficient and
//! tightened by the margin, as on the Clarabel path. The solve itself is in `dense_path.rs`, the max-margin rows in
//! `max_margin.rs`.

use super::error::{RowKind, RowRef};
use super::layout::{InputSet, LForm, LSet, SetForm, Structure};
use super::rows::{RobustRow, Rows};
use crate::dense::{dim, fixed_n, DenseError, DenseQp, DenseStatus};

/// Largest number of variables ($m$ plus $\delta$) of the dense path.
pub const MAX_VARS: usize = 24;

/// Largest number of rows (vertex rows plus input rows) of the dense path of the QP (17) itself.
pub const MAX_ROWS: usize = 256;

/// Largest number of rows of the max-margin fallback and of the conflict search after an infeasible step
/// (the max-margin rows, and the QP rows when only the conflict set is sought). These run only when a step is
/// infeasible, so that the dense solver serves them for many more barriers than the QP path (which hands larger
/// steps to Clarabel); the row capacity is allocated at construction, as large as the layout can need up to
/// this limit (a few megabytes at most).
pub const MAX_WIDE_ROWS: usize = 16384;

/// Why the dense path cannot take a solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum NotDense {
    /// More rows than the limit of the fill.
    TooManyRows,
}

/// How the vertex rows of one robust row enter the dense problem: the coefficient on the last column (the
/// $\tilde\delta$ or $t$ column), the tightening, and the row they belong to (for conflict reports).
#[derive(Clone, Copy, Debug)]
pub(super) struct Entry {
    pub(super) extra: f64,
    pub(super) margin: f64,
    pub(super) owner: (RowKind, usize),
}

/// Which row limit a fill has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Width {
    /// [`MAX_ROWS`]: the QP of a step.
    Qp,
    /// The full capacity (up to [`MAX_WIDE_ROWS`]): the conflict search of an infeasible step.
    Wide,
}

pub(super) struct DensePath {
    pub(super) qp: DenseQp,
    /// Columns: $\tilde u$ ($m$), then $\tilde\delta$ or $t$ (if any).
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) a: Vec<f64>,
    pub(super) b: Vec<f64>,
    pub(super) owner: Vec<(RowKind, usize)>,
    /// The divisor of every row (its largest coefficient in scaled units, or 1).
    pub(super) nrm: Vec<f64>,
    pub(super) rows: usize,
    /// The row capacity (at least [`MAX_ROWS`], at most [`MAX_WIDE_ROWS`]).
    pub(super) cap: usize,
    /// The row limit of the current fill: [`MAX_ROWS`] for the QP, `cap` for the wide fills.
    pub(super) limit: usize,
    /// How many rows at the start of `a`, `b`, `owner` and `nrm` hold the constant rows of the QP's fill (the
    /// input set and $\tilde\delta \ge 0$, which depend only on the layout), if they still do: a QP fill then
    /// starts after them instead of rebuilding and re-normalising them. `None` after any other fill.
    qp_prefix: Option<usize>,
    g: Vec<f64>,
    c: Vec<f64>,
    pub(super) coef: Vec<f64>,
    /// Work space of [`DensePath::mm_rows`] (`m` each): the other coefficient of every input, and the bit of
    /// the vertex number that chooses between the two.
    alt: Vec<f64>,
    sel: Vec<usize>,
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
                .l_sets()
                .any(|l| matches!(l.form, SetForm::Poly { .. }) && l.vertices.is_none())
        {
            return None;
        }
        let pmax = st.p_max();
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
            qp_prefix: None,
            g: vec![0.0; n * n],
            c: vec![0.0; n],
            coef: vec![0.0; m],
            alt: vec![0.0; m],
            sel: vec![0; m],
            kset: Vec::with_capacity(pmax),
            theta_v: vec![0.0; pmax],
        })
    }

    /// Starts a fill with `n` columns and the row limit of `width` (rows from the first on: the constant rows
    /// of the QP's fill are overwritten).
    pub(super) fn start(&mut self, n: usize, width: Width) {
        self.qp_prefix = None;
        self.begin(n, width);
    }

    /// [`DensePath::start`] without forgetting the QP's constant rows.
    fn begin(&mut self, n: usize, width: Width) {
        self.n = n;
        self.rows = 0;
        self.limit = match width {
            Width::Qp => MAX_ROWS,
            Width::Wide => self.cap,
        };
    }

    /// Appends the row $\text{coef}^\top \tilde u + e\, z_m \ge \text{rhs}$ (`e = how.extra` on column $m$),
    /// normalised by its largest coefficient and tightened by `how.margin`.
    pub(super) fn push(&mut self, rhs: f64, how: Entry) -> Result<(), NotDense> {
        if self.rows >= self.limit {
            return Err(NotDense::TooManyRows);
        }
        let (m, n) = (self.m, self.n);
        let r = self.rows;
        let row = &mut self.a[r * n..(r + 1) * n];
        row[..m].copy_from_slice(&self.coef[..m]);
        let nrm = normalise(row, m, how.extra);
        self.b[r] = rhs / nrm + how.margin;
        self.owner[r] = how.owner;
        self.nrm[r] = nrm;
        self.rows += 1;
        Ok(())
    }

    /// The rows of the input set (not tightened).
    pub(super) fn input_rows(&mut self, st: &Structure) -> Result<(), NotDense> {
        let m = st.m;
        let at = |index| Entry {
            extra: 0.0,
            margin: 0.0,
            owner: (RowKind::InputSet, index),
        };
        match &st.input {
            InputSet::Box(_) => {
                for j in 0..m {
                    self.coef.iter_mut().for_each(|c| *c = 0.0);
                    self.coef[j] = 1.0;
                    self.push(st.lo[j] / st.s[j], at(2 * j))?;
                    self.coef[j] = -1.0;
                    self.push(-st.hi[j] / st.s[j], at(2 * j + 1))?;
                }
            }
            InputSet::Polytope(poly) => {
                for (k, (row, &bk)) in poly.a().chunks_exact(m).zip(poly.b()).enumerate() {
                    for j in 0..m {
                        self.coef[j] = -row[j] * st.s[j];
                    }
                    self.push(-bk, at(k))?;
                }
            }
        }
        Ok(())
    }

    /// The vertex rows of an MM row in barrier form (`sign = 1`: barrier; `-1`: CLF, i.e.
    /// $\min_{G} (-G) u + \delta \ge -\mathrm{rhs}$).
    ///
    /// The same rows, in the same order and to the bit, as pushing each vertex's coefficients through
    /// [`DensePath::push`]: the two candidate coefficients of every input are formed once (not once per
    /// vertex), and each row is written in place with the buffers borrowed once for all of them, at a
    /// constant number of inputs up to 4 (`fixed_n!`).
    pub(super) fn mm_rows(
        &mut self,
        s: &[f64],
        row: &RobustRow,
        sign: f64,
        how: Entry,
    ) -> Result<(), NotDense> {
        fixed_n!(self.m, self.mm_rows_m(s, row, sign, how))
    }

    /// [`DensePath::mm_rows`] with `m` as the constant `M`.
    fn mm_rows_m<const M: usize>(
        &mut self,
        s: &[f64],
        row: &RobustRow,
        sign: f64,
        how: Entry,
    ) -> Result<(), NotDense> {
        let m = dim::<M>(self.m);
        let DensePath {
            n,
            a,
            b,
            owner,
            nrm: nrms,
            rows,
            limit,
            coef,
            alt,
            sel,
            ..
        } = self;
        let n = *n;
        let (base, alt, sel) = (&mut coef[..m], &mut alt[..m], &mut sel[..m]);
        let (g_lo, g_hi, s) = (&row.g_lo[..m], &row.g_hi[..m], &s[..m]);
        // The coefficient of every input at the vertices where it takes its first value (`base`) and its
        // other one (`alt`), and the bit of the vertex number that chooses (0 for an input with one value).
        let mut k = 0usize;
        for j in 0..m {
            let (lo, hi) = (g_lo[j], g_hi[j]);
            (base[j], alt[j]) = if sign > 0.0 {
                (lo * s[j], hi * s[j])
            } else {
                (-hi * s[j], -lo * s[j])
            };
            sel[j] = 0;
            if lo < hi {
                if k < usize::BITS as usize {
                    sel[j] = 1 << k;
                }
                k += 1;
            }
        }
        if k >= usize::BITS as usize || (1usize << k) > *limit {
            return Err(NotDense::TooManyRows);
        }
        let (first, count) = (*rows, 1usize << k);
        if first + count > *limit {
            return Err(NotDense::TooManyRows);
        }
        let (extra, rhs) = (how.extra, sign * row.rhs);
        let out = a[first * n..(first + count) * n].chunks_exact_mut(n);
        let b = &mut b[first..first + count];
        let owner = &mut owner[first..first + count];
        let nrms = &mut nrms[first..first + count];
        for (mask, (((out, bi), oi), ni)) in out.zip(b).zip(owner).zip(nrms).enumerate() {
            for j in 0..m {
                out[j] = if mask & sel[j] != 0 { alt[j] } else { base[j] };
            }
            let d = normalise(out, m, extra);
            *bi = rhs / d + how.margin;
            *oi = how.owner;
            *ni = d;
        }
        *rows = first + count;
        Ok(())
    }

    /// The vertex rows of an L row in barrier form: $\min_\theta \mathrm{sg}(\phi + \rho u)^\top \theta +
    /// \mathrm{sg}\,\tau u + k + \text{extra}\cdot z_m \ge 0$.
    pub(super) fn l_rows(
        &mut self,
        s: &[f64],
        set: &LSet,
        d: LForm<'_>,
        how: Entry,
    ) -> Result<(), NotDense> {
        let (m, p) = (self.m, set.p);
        let LForm {
            phi,
            rho,
            tau,
            sign: sg,
            k,
        } = d;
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
                        self.coef[j] *= s[j];
                    }
                    self.push(-cst, how)?;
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
                        self.coef[j] = sg * tau[j] * s[j];
                    }
                    return self.push(-(k + best), how);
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
                        self.coef[j] *= s[j];
                    }
                    self.push(-cst, how)?;
                }
            }
        }
        Ok(())
    }

    /// The rows of the QP (17): input set, $\tilde\delta \ge 0$, every robust row; $\delta = d_s\tilde\delta$.
    /// At most [`MAX_ROWS`] rows, or the full capacity for [`Width::Wide`].
    pub(super) fn fill_qp(
        &mut self,
        st: &Structure,
        rows: Rows<'_>,
        psi: &[f64],
        ds: f64,
        margin: f64,
        width: Width,
    ) -> Result<(), NotDense> {
        let s = &st.s;
        // The input rows and the row of delta come first and depend only on the layout (`st` does not change
        // after construction, and neither does the number of columns of a QP fill): they are built once and
        // kept while no other fill has overwritten them.
        self.begin(st.m + usize::from(st.relax.is_some()), width);
        match self.qp_prefix {
            Some(k) if k <= self.limit => self.rows = k,
            Some(_) => return Err(NotDense::TooManyRows),
            None => {
                self.input_rows(st)?;
                if st.relax.is_some() {
                    self.coef.iter_mut().for_each(|c| *c = 0.0);
                    let delta_row = Entry {
                        extra: 1.0,
                        margin: 0.0,
                        owner: (RowKind::InputSet, usize::MAX),
                    };
                    self.push(0.0, delta_row)?;
                }
                self.qp_prefix = Some(self.rows);
            }
        }
        let dcoef = if st.relax.is_some() { ds } else { 0.0 };
        let entry = |extra, owner| Entry {
            extra,
            margin,
            owner,
        };
        for (i, row) in rows.mm_barriers.iter().enumerate() {
            self.mm_rows(s, row, 1.0, entry(0.0, (RowKind::MmBarrier, i)))?;
        }
        for (i, row) in rows.mm_clfs.iter().enumerate() {
            self.mm_rows(s, row, -1.0, entry(dcoef, (RowKind::MmClf, i)))?;
        }
        for (i, ((row, set), &psi)) in rows
            .l_barriers
            .iter()
            .zip(&st.l_barriers)
            .zip(psi)
            .enumerate()
        {
            let form = LForm::barrier(row).with_k(row.sigma + psi);
            self.l_rows(s, &set.theta, form, entry(0.0, (RowKind::LBarrier, i)))?;
        }
        for (i, (row, set)) in rows.l_clfs.iter().zip(&st.l_clfs).enumerate() {
            let form = LForm::clf(row).with_k(row.rhs - row.sigma);
            self.l_rows(s, set, form, entry(dcoef, (RowKind::LClf, i)))?;
        }
        Ok(())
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
    rows = rows.saturating_add((st.n_mm_barriers + st.n_mm_clfs).saturating_mul(pow2(st.m)));
    for set in st.l_sets() {
        let r = match (&set.form, &set.vertices) {
            (SetForm::Box { .. }, _) => pow2(set.p),
            (SetForm::Poly { .. }, Some(v)) => v.len().max(1),
            (SetForm::Poly { .. }, None) => usize::MAX,
        };
        rows = rows.saturating_add(r);
    }
    rows
}

/// Divides the raw coefficients in `row[..m]` by their largest magnitude, counting `extra` (the coefficient
/// of column `m`, written divided into `row[m]` when the row has that column: `row` is `m` or `m + 1` long),
/// or by 1 if all are 0; returns the divisor. The normalisation of every dense row ([`DensePath::push`],
/// [`DensePath::mm_rows`]). A comparison rather than `f64::max`: the same value (both skip a NaN), fewer
/// instructions.
#[inline(always)]
fn normalise(row: &mut [f64], m: usize, extra: f64) -> f64 {
    let (head, tail) = row.split_at_mut(m);
    let mut d = extra.abs();
    for v in head.iter() {
        if v.abs() > d {
            d = v.abs();
        }
    }
    let d = if d > 0.0 { d } else { 1.0 };
    for v in head.iter_mut() {
        *v /= d;
    }
    if let Some(t) = tail.first_mut() {
        *t = extra / d;
    }
    d
}
