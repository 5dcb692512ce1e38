//! The bounding box of a polytope that is not a box (module documentation of [`crate::polytope`], "Box by
//! certificate"): the structural checks of zero rows and columns, two Clarabel LPs per coordinate, and the bound
//! each LP's dual solution proves, evaluated in outward-rounded interval arithmetic.

use super::{
    lp_settings, max_abs, solver_error, Polytope, PolytopeError, RowScale, BBOX_PAD,
    CERT_RESIDUAL_TOL, LP_FEAS_TOL, LP_TOL, LP_TOL_RETRY,
};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use rcbf_interval::Interval;

impl Polytope {
    /// The certified, padded bounding box and the hull of the LP optima (module docs): structural checks of
    /// zero rows and columns, then for every coordinate two Clarabel LPs on the normalised rows (one solver,
    /// `q` updated in place), each checked a posteriori through its dual solution.
    // Column-major assembly indexes `a` and the kept rows by the same row index.
    #[allow(clippy::needless_range_loop)]
    pub(super) fn lp_bounding_box(&self) -> Result<(Vec<Interval>, Vec<Interval>), PolytopeError> {
        let n = self.dim;
        // Rows kept for the LP, with their normalisation (largest |entry|).
        let mut keep: Vec<(usize, f64)> = Vec::new();
        for (k, (row, &bk)) in self.a.chunks_exact(n).zip(&self.b).enumerate() {
            let m = max_abs(row);
            if m == 0.0 {
                if bk < 0.0 {
                    return Err(PolytopeError::Empty);
                }
                continue; // 0 z <= b_k with b_k >= 0: vacuous.
            }
            let bn = bk / m;
            if bn == f64::INFINITY {
                continue; // constrains z only beyond the range of f64: dropping it enlarges the set.
            }
            if !bn.is_finite() {
                return Err(PolytopeError::NonFinite {
                    what: format!("b[{k}] / max_j |a[{k}][j]| (overflow)"),
                });
            }
            keep.push((k, m));
        }
        let cols: Vec<usize> = (0..n)
            .filter(|&j| keep.iter().any(|&(k, _)| self.a[k * n + j] != 0.0))
            .collect();
        // A coordinate that no kept row involves: unbounded (once the LPs of the others show nonemptiness).
        let free = (0..n).find(|j| !cols.contains(j));
        if cols.is_empty() {
            return Err(PolytopeError::Unbounded { coordinate: 0 });
        }
        let (r, nc) = (keep.len(), cols.len());
        let mut colptr = Vec::with_capacity(nc + 1);
        let mut rowval = Vec::with_capacity(nc * r);
        let mut nzval = Vec::with_capacity(nc * r);
        colptr.push(0);
        for &j in &cols {
            for (i, &(k, m)) in keep.iter().enumerate() {
                rowval.push(i);
                nzval.push(self.a[k * n + j] / m);
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(r, nc, colptr, rowval, nzval);
        let b: Vec<f64> = keep.iter().map(|&(k, m)| self.b[k] / m).collect();
        let p = CscMatrix::zeros((nc, nc));
        let mut q = vec![0.0; nc];
        let cones = [SupportedConeT::NonnegativeConeT(r)];
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, lp_settings(LP_TOL))
            .map_err(solver_error)?;
        // For coordinate j: the duals and optimal points of min z_j (side 0) and max z_j (side 1).
        let mut duals: Vec<[Vec<f64>; 2]> = Vec::with_capacity(nc);
        let mut points: Vec<Vec<f64>> = Vec::with_capacity(2 * nc);
        let mut reach = vec![Interval::ZERO; n];
        for (jj, &j) in cols.iter().enumerate() {
            let mut ends = [0.0; 2];
            let mut zs: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
            for (e, sign) in [(0usize, 1.0f64), (1, -1.0)] {
                q.iter_mut().for_each(|v| *v = 0.0);
                q[jj] = sign;
                solver.update_q(&q).map_err(solver_error)?;
                solver.solve();
                if !matches!(
                    solver.solution.status,
                    SolverStatus::Solved
                        | SolverStatus::PrimalInfeasible
                        | SolverStatus::AlmostPrimalInfeasible
                        | SolverStatus::DualInfeasible
                        | SolverStatus::AlmostDualInfeasible
                ) {
                    solver
                        .update_settings(lp_settings(LP_TOL_RETRY))
                        .map_err(solver_error)?;
                    solver.solve();
                    solver
                        .update_settings(lp_settings(LP_TOL))
                        .map_err(solver_error)?;
                }
                match solver.solution.status {
                    SolverStatus::Solved => {
                        ends[e] = solver.solution.x[jj];
                        zs[e] = solver.solution.z.clone();
                        let mut x = vec![0.0; n];
                        for (c, &jc) in cols.iter().enumerate() {
                            x[jc] = solver.solution.x[c];
                        }
                        points.push(x);
                    }
                    SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                        return Err(PolytopeError::Empty)
                    }
                    SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                        return Err(PolytopeError::Unbounded { coordinate: j })
                    }
                    other => {
                        return Err(PolytopeError::Solver {
                            status: format!("{other:?}"),
                        })
                    }
                }
            }
            if !(ends[0].is_finite() && ends[1].is_finite()) {
                return Err(PolytopeError::Solver {
                    status: "Solved with a non-finite solution".to_string(),
                });
            }
            reach[j] = Interval::new(ends[0].min(ends[1]), ends[0].max(ends[1]));
            duals.push(zs);
        }
        if let Some(j) = free {
            return Err(PolytopeError::Unbounded { coordinate: j });
        }
        // Nonempty within LP_FEAS_TOL: some optimal point satisfies every (normalised) row.
        if !points
            .iter()
            .any(|x| self.rows_hold(x, LP_FEAS_TOL, RowScale::Normalised))
        {
            return Err(PolytopeError::Unverified {
                coordinate: 0,
                reason: format!(
                    "no lp optimum satisfies the normalised rows within {LP_FEAS_TOL:e} \
                     (nonemptiness not shown)"
                ),
            });
        }
        // Dual certificates (module docs): side 0 (min z_j) has A^T z = -e_j, bounding -z_j; side 1 (max z_j)
        // has A^T z = e_j, bounding z_j. `u[j][e]` encloses y^T b above, `res[j][e]` the l1 norm of r above.
        let mut u = vec![[0.0f64; 2]; n];
        let mut res = vec![[0.0f64; 2]; n];
        let (mut rho, mut umax) = (0.0f64, 0.0f64);
        for (jj, &j) in cols.iter().enumerate() {
            for e in 0..2 {
                let t = if e == 0 { -1.0 } else { 1.0 };
                // Multipliers of the original rows; any y >= 0 is a valid certificate, so rounding here is free.
                let y: Vec<(usize, f64)> = keep
                    .iter()
                    .zip(&duals[jj][e])
                    .map(|(&(k, m), &zk)| (k, zk.max(0.0) / m))
                    .filter(|&(_, yk)| yk != 0.0)
                    .collect();
                let mut l1 = Interval::ZERO;
                for i in 0..n {
                    let mut ri = Interval::point(if i == j { -t } else { 0.0 });
                    for &(k, yk) in &y {
                        ri = ri + Interval::point(yk) * Interval::point(self.a[k * n + i]);
                    }
                    l1 = l1 + Interval::point(ri.mag());
                }
                let mut yb = Interval::ZERO;
                for &(k, yk) in &y {
                    yb = yb + Interval::point(yk) * Interval::point(self.b[k]);
                }
                let (uj, rj) = (yb.hi, l1.hi);
                if !(uj.is_finite() && rj.is_finite()) {
                    return Err(PolytopeError::Unverified {
                        coordinate: j,
                        reason: "non-finite dual certificate (overflow or NaN)".to_string(),
                    });
                }
                if rj > CERT_RESIDUAL_TOL {
                    return Err(PolytopeError::Unverified {
                        coordinate: j,
                        reason: format!(
                            "dual certificate residual {rj:.1e} above {CERT_RESIDUAL_TOL:e}"
                        ),
                    });
                }
                u[j][e] = uj;
                res[j][e] = rj;
                rho = rho.max(rj);
                umax = umax.max(uj);
            }
        }
        // |z|_inf <= U + rho |z|_inf for every point, hence |z|_inf <= U / (1 - rho) (rounded up).
        let zmax = (Interval::point(umax) / (Interval::ONE - Interval::point(rho))).hi;
        let mut bounds = vec![Interval::ZERO; n];
        for j in 0..n {
            let side = |e: usize| {
                (Interval::point(u[j][e]) + Interval::point(res[j][e]) * Interval::point(zmax)).hi
            };
            let (lo, hi) = (-side(0), side(1));
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(PolytopeError::Unverified {
                    coordinate: j,
                    reason: "non-finite certified bound".to_string(),
                });
            }
            if lo > hi {
                // Rigorous: no point satisfies both certified inequalities.
                return Err(PolytopeError::Empty);
            }
            bounds[j] = Interval::new(lo, hi);
        }
        let scale = bounds
            .iter()
            .fold(0.0f64, |a, iv| a.max(iv.lo.abs()).max(iv.hi.abs()));
        let pad = (Interval::point(BBOX_PAD) * (Interval::ONE + Interval::point(scale))).hi;
        for iv in &mut bounds {
            *iv = Interval::new(
                (Interval::point(iv.lo) - Interval::point(pad)).lo,
                (Interval::point(iv.hi) + Interval::point(pad)).hi,
            );
        }
        if bounds.iter().any(|iv| !iv.is_finite()) {
            return Err(PolytopeError::Unverified {
                coordinate: 0,
                reason: "non-finite padded bound".to_string(),
            });
        }
        Ok((bounds, reach))
    }
}
