//! The Clarabel path of [`RobustQp`]: every robust row as a block of auxiliary variables
//! (the split-free form of MM rows, the box reduction or the dual block $\mu$ of L rows; see "Formulation" in
//! the documentation of [`crate::qp`]), one sparse problem whose pattern and solver are built once and whose
//! values are updated in place at every solve. Also [`robust_l_value`], one L row's block as an LP of its own.

use std::fmt;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use super::error::RobustQpError;
use super::layout::{l_norms, mm_norm, DotSet, InputSet, LForm, LSet, SetForm, Structure};
use super::rows::{check_finite, check_l_barrier, AffineClfRow, AffineRow, RobustRow, Rows};
use super::{RobustQp, Scales, ROW_MARGIN, TOL, TOL_RETRY};
use crate::dimension::DimensionError;
use crate::polytope::Polytope;

/// Bound (normalised units) of the auxiliary variables of MM rows: $t_j \ge -$ `MM_T_BOUND`; the tight value
/// is at least $-1$ because $|\tilde u_j| \le 1$ and the row is divided by its largest coefficient.
const MM_T_BOUND: f64 = 2.0;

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

/// The size of an L row's block: auxiliary variables, equality rows, inequality rows.
fn l_block(set: &LSet) -> (usize, usize, usize) {
    match &set.form {
        SetForm::Box { .. } => (set.p, 0, 3 * set.p + 1),
        SetForm::Poly { r, .. } => (*r, set.p, 1 + r),
    }
}

/// An MM row in barrier form: $\min_{G \in [g'_{lo}, g'_{hi}]} G u \ge \mathrm{rhs}'$, with
/// $(g', \mathrm{rhs}') = (g, \mathrm{rhs})$ for a barrier (`sign = 1`) and $([-g_{hi}, -g_{lo}], -\mathrm{rhs})$
/// for a CLF (`sign = -1`).
fn fill_mm(e: &mut Emit<'_>, s: &[f64], row: &RobustRow, sign: f64, pos: Pos, margin: f64) {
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

/// An L row in barrier form (box reduction or dual block); returns the normalisation of its sum row.
fn fill_l(e: &mut Emit<'_>, set: &LSet, s: &[f64], d: &LForm<'_>, pos: Pos, margin: f64) -> f64 {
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

/// The blocks of the Clarabel problem: decision vector $z = [\tilde u\ (m);\ \tilde\delta\ (0/1);\ \text{aux of
/// every row}]$, rows `[equalities of polytopic L rows; input set; the inequalities of every row]`.
#[derive(Debug)]
struct Blocks {
    /// Block positions: MM barriers, MM CLFs, L barriers, L CLFs.
    pos: Vec<Pos>,
    /// The column of $\tilde\delta$ (with a relaxation).
    delta_col: Option<usize>,
    n_var: usize,
    n_eq: usize,
    n_con: usize,
}

impl Blocks {
    fn new(st: &Structure) -> Blocks {
        let m = st.m;
        let n_input_rows = match &st.input {
            InputSet::Box(_) => 2 * m,
            InputSet::Polytope(poly) => poly.rows(),
        };
        let mut n_var = m + usize::from(st.relax.is_some());
        let mut n_eq = 0;
        let mut n_ineq = n_input_rows;
        let mut pos = Vec::new();
        for _ in 0..st.n_mm_barriers + st.n_mm_clfs {
            pos.push((n_var, 0, n_ineq));
            n_var += m;
            n_ineq += 3 * m + 1;
        }
        for set in st.l_sets() {
            let (aux, eq, ineq) = l_block(set);
            pos.push((n_var, n_eq, n_ineq));
            n_var += aux;
            n_eq += eq;
            n_ineq += ineq;
        }
        let pos = pos
            .into_iter()
            .map(|(col, eq, ineq)| Pos {
                col,
                eq,
                ineq: n_eq + ineq,
                delta: None,
                omega: None,
            })
            .collect();
        Blocks {
            pos,
            delta_col: st.relax.map(|_| m),
            n_var,
            n_eq,
            n_con: n_eq + n_ineq,
        }
    }

    /// Emits every row; `ds` is the scale of $\delta$ and `psi` the $\Psi_{min}$ of each L barrier row.
    fn emit(
        &self,
        e: &mut Emit<'_>,
        st: &Structure,
        rows: Rows<'_>,
        psi: &[f64],
        ds: f64,
        margin: f64,
    ) {
        let (m, s) = (st.m, &st.s);
        let base = self.n_eq;
        match &st.input {
            InputSet::Box(_) => {
                for j in 0..m {
                    e.u(base + j, j, 1.0);
                    e.rhs(base + j, st.hi[j] / s[j]);
                    e.u(base + m + j, j, -1.0);
                    e.rhs(base + m + j, -st.lo[j] / s[j]);
                }
            }
            InputSet::Polytope(poly) => {
                for (k, (row, &bk)) in poly.a().chunks_exact(m).zip(poly.b()).enumerate() {
                    let n = (0..m).fold(0.0f64, |a, j| a.max((row[j] * s[j]).abs()));
                    let n = if n > 0.0 { n } else { 1.0 };
                    for j in 0..m {
                        if row[j] != 0.0 {
                            e.u(base + k, j, row[j] * s[j] / n);
                        }
                    }
                    e.rhs(base + k, bk / n);
                }
            }
        }
        let with_delta = |p: Pos| Pos {
            delta: self.delta_col.map(|c| (c, ds)),
            ..p
        };
        let mut pos = self.pos.iter().copied();
        let mut next = || pos.next().expect("one block per row");
        for row in rows.mm_barriers {
            fill_mm(e, s, row, 1.0, next(), margin);
        }
        for row in rows.mm_clfs {
            fill_mm(e, s, row, -1.0, with_delta(next()), margin);
        }
        for ((row, set), &psi) in rows.l_barriers.iter().zip(&st.l_barriers).zip(psi) {
            let form = LForm::barrier(row).with_k(row.sigma + psi);
            fill_l(e, &set.theta, s, &form, next(), margin);
        }
        for (row, set) in rows.l_clfs.iter().zip(&st.l_clfs) {
            let form = LForm::clf(row).with_k(row.rhs - row.sigma);
            fill_l(e, set, s, &form, with_delta(next()), margin);
        }
    }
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

fn cones(n_eq: usize, n_con: usize) -> Vec<SupportedConeT<f64>> {
    let mut cones = Vec::new();
    if n_eq > 0 {
        cones.push(SupportedConeT::ZeroConeT(n_eq));
    }
    cones.push(SupportedConeT::NonnegativeConeT(n_con - n_eq));
    cones
}

// ----------------------------------------------------------------------------------------------------------
// The path.

/// The Clarabel problem of a [`RobustQp`], built once for its structure.
pub(super) struct ClarabelPath {
    solver: DefaultSolver<f64>,
    blocks: Blocks,
    /// Triplet buffer (reused), the pattern map and the values of `A` in pattern order.
    trip: Vec<(usize, usize, f64)>,
    pattern: Vec<(usize, usize)>,
    perm: Vec<usize>,
    a_nz: Vec<f64>,
    p_nz: Vec<f64>,
    /// $q$ divided by the objective scale of the Clarabel path.
    q_obj: Vec<f64>,
    b: Vec<f64>,
}

impl ClarabelPath {
    /// The pattern (from placeholder rows: every entry that can be non-zero is explicit) and the solver.
    pub(super) fn new(st: &Structure) -> Result<ClarabelPath, RobustQpError> {
        let m = st.m;
        let blocks = Blocks::new(st);
        let (n_var, n_con) = (blocks.n_var, blocks.n_con);

        // Placeholder data (all ones) for the pattern and the initial values.
        let mm = RobustRow {
            g_lo: vec![1.0; m],
            g_hi: vec![1.0; m],
            rhs: 0.0,
        };
        let mm_barriers = vec![mm.clone(); st.n_mm_barriers];
        let mm_clfs = vec![mm; st.n_mm_clfs];
        let l_barriers: Vec<AffineRow> = st
            .l_barriers
            .iter()
            .map(|l| AffineRow {
                phi: vec![1.0; l.theta.p],
                rho: vec![1.0; l.theta.p * m],
                psi: vec![1.0; l.theta.p],
                sigma: 0.0,
                tau: vec![1.0; m],
            })
            .collect();
        let l_clfs: Vec<AffineClfRow> = st
            .l_clfs
            .iter()
            .map(|l| AffineClfRow {
                phi: vec![1.0; l.p],
                rho: vec![1.0; l.p * m],
                sigma: 0.0,
                tau: vec![1.0; m],
                rhs: 0.0,
            })
            .collect();
        let rows = Rows {
            mm_barriers: &mm_barriers,
            mm_clfs: &mm_clfs,
            l_barriers: &l_barriers,
            l_clfs: &l_clfs,
        };
        let psi = vec![0.0; st.l_barriers.len()];
        let mut trip = Vec::new();
        let mut b = vec![0.0; n_con];
        blocks.emit(
            &mut Emit {
                trip: &mut trip,
                b: &mut b,
                u_fixed: None,
            },
            st,
            rows,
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
            } else if Some(c) == blocks.delta_col {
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
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones(blocks.n_eq, n_con), settings(TOL))
            .map_err(setup_error)?;
        if !solver.is_data_update_allowed() {
            return Err(RobustQpError::SolverFailed {
                status: "clarabel refuses in-place data updates".to_string(),
            });
        }
        Ok(ClarabelPath {
            solver,
            blocks,
            trip,
            pattern,
            perm,
            a_nz,
            p_nz,
            q_obj: q,
            b,
        })
    }

    /// Number of variables and of constraints.
    pub(super) fn size(&self) -> (usize, usize) {
        (self.blocks.n_var, self.blocks.n_con)
    }
}

impl RobustQp {
    /// The Clarabel path: on success `self.u` holds $u$ and the result is $\delta$.
    pub(super) fn solve_clarabel(
        &mut self,
        rows: Rows<'_>,
        sc: Scales,
    ) -> Result<f64, RobustQpError> {
        let RobustQp {
            st,
            clarabel: cp,
            obj,
            psi,
            u,
            iterations,
            ..
        } = self;
        let m = st.m;
        let Scales { ds, c_obj } = sc;
        // Objective: P_uu = H~ (upper triangle, column-major), q_u = -(S H k)/c, P_dd = 2 p ds^2 / c.
        for col in 0..m {
            for row in 0..=col {
                cp.p_nz[col * (col + 1) / 2 + row] = obj.hs[row * m + col];
            }
        }
        if let Some(p) = st.relax {
            let last = cp.p_nz.len() - 1;
            cp.p_nz[last] = 2.0 * p * ds * ds / c_obj;
        }
        // A reference far outside the input set makes q large against P (whose largest diagonal entry is 1
        // here); Clarabel then reports DualInfeasible from |k|/s of about 1e6. Dividing the objective by
        // max(1, |q|) changes neither the minimiser nor the rows.
        let mut sigma = obj.q.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        // The re-solve of a relaxed step (`relax_rescue`) does not clamp the weight of δ̃²: beyond the 1e8 of
        // `Structure::delta_scale` (2e8: clear of its rounding), the objective is divided by it too (then δ
        // dominates and u breaks ties).
        if st.relax.is_some() {
            let w = cp.p_nz[cp.p_nz.len() - 1];
            if w > 2e8 {
                sigma = sigma.max(w);
            }
        }
        // The u block of q; the other entries stay 0.
        for (qo, q) in cp.q_obj.iter_mut().zip(&obj.q) {
            *qo = q / sigma;
        }
        if sigma > 1.0 {
            cp.p_nz.iter_mut().for_each(|v| *v /= sigma);
        }
        cp.solver.update_P(&cp.p_nz).map_err(setup_error)?;
        cp.solver.update_q(&cp.q_obj).map_err(setup_error)?;

        let mut margin = ROW_MARGIN;
        loop {
            cp.trip.clear();
            cp.b.iter_mut().for_each(|v| *v = 0.0);
            cp.blocks.emit(
                &mut Emit {
                    trip: &mut cp.trip,
                    b: &mut cp.b,
                    u_fixed: None,
                },
                st,
                rows,
                psi,
                ds,
                margin,
            );
            debug_assert_eq!(cp.trip.len(), cp.pattern.len());
            for (t, (&(r, c, v), &pat)) in cp.trip.iter().zip(&cp.pattern).enumerate() {
                debug_assert_eq!((r, c), pat);
                cp.a_nz[cp.perm[t]] = v;
            }
            if let Some(i) = cp.a_nz.iter().position(|v| !v.is_finite()) {
                return Err(RobustQpError::NonFinite {
                    what: format!("assembled constraint matrix entry {i} (overflow)"),
                });
            }
            if let Some(i) = cp.b.iter().position(|v| !v.is_finite()) {
                return Err(RobustQpError::NonFinite {
                    what: format!("assembled right-hand side entry {i} (overflow)"),
                });
            }
            cp.solver.update_A(&cp.a_nz).map_err(setup_error)?;
            cp.solver.update_b(&cp.b).map_err(setup_error)?;
            *iterations += solve_with_retry(&mut cp.solver)?;
            match cp.solver.solution.status {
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
        let x = &cp.solver.solution.x;
        for j in 0..m {
            let v = st.s[j] * x[j];
            if !v.is_finite() {
                return Err(RobustQpError::SolverFailed {
                    status: "Solved with a non-finite solution".to_string(),
                });
            }
            u[j] = st.clamp_input(j, v);
        }
        Ok(match cp.blocks.delta_col {
            Some(c) => (ds * x[c]).max(0.0),
            None => 0.0,
        })
    }
}

/// The robust margin of an rCBF-L row at a fixed `u` *as the QP formulates it*: the same block of rows that
/// [`RobustQp`] builds (box reduction for a box $\Theta$, the dual block $\mu$ otherwise, and
/// the same $\Psi_{min}$), with $u$ moved to the right-hand side and the constant replaced by a variable
/// $\omega$ that is maximised: $\max\{\omega : \exists\, t \text{ or } \mu \text{ with } \sum t + \sigma +
/// \Psi_{min} + \tau u \ge \omega, \dots\}$. Solved by Clarabel (at [`TOL`]); by LP duality it equals
/// [`l_margin`](super::l_margin) up to the solver's accuracy. Meant for tests of the formulation.
///
/// Errors: [`RobustQpError::Dimension`], [`RobustQpError::NonFinite`], [`RobustQpError::SolverFailed`].
pub fn robust_l_value(
    theta: &Polytope,
    theta_d: &Polytope,
    row: &AffineRow,
    u: &[f64],
) -> Result<f64, RobustQpError> {
    let (p, m) = (theta.dim(), u.len());
    DimensionError::check(
        "dimension of theta_d (= dimension of theta)",
        p,
        theta_d.dim(),
    )?;
    check_l_barrier(0, row, p, m)?;
    check_finite(("u", "value"), 0, u)?;
    let set = LSet::new(theta);
    let psi = DotSet::new(theta_d).psi_min(&row.psi)?;
    let s: Vec<f64> = u
        .iter()
        .map(|v| if *v != 0.0 { v.abs() } else { 1.0 })
        .collect();
    let ut: Vec<f64> = u.iter().zip(&s).map(|(u, s)| u / s).collect();
    let (n_aux, n_eq, n_ineq) = l_block(&set);
    let n_con = n_eq + n_ineq;
    let omega = n_aux;
    let pos = Pos {
        col: 0,
        eq: 0,
        ineq: n_eq,
        delta: None,
        omega: Some(omega),
    };
    // The constant only shifts omega: it is added after the solve, so that a large one (Clarabel treats
    // bounds beyond 1e20 as infinite) does not reach the solver.
    let form = LForm::barrier(row);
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
        &form,
        pos,
        0.0,
    );
    let (a, _) = build_csc(n_con, n_aux + 1, &trip);
    let pm = CscMatrix::zeros((n_aux + 1, n_aux + 1));
    let mut q = vec![0.0; n_aux + 1];
    q[omega] = -1.0;
    let mut solver = DefaultSolver::new(&pm, &q, &a, &b, &cones(n_eq, n_con), settings(TOL))
        .map_err(setup_error)?;
    solve_with_retry(&mut solver)?;
    match solver.solution.status {
        SolverStatus::Solved => Ok(ns * solver.solution.x[omega] + (row.sigma + psi)),
        other => Err(RobustQpError::SolverFailed {
            status: format!("{other:?}"),
        }),
    }
}
