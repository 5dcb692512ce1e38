//! The dense active-set solver against Clarabel.
//!
//! 1. Generic strictly convex QPs (`DenseQp`): 6000 random instances with 1–8 variables and 0–24 rows, a third
//!    of them made infeasible by a Farkas combination of their rows. For feasible ones the dense answer must
//!    satisfy the KKT conditions (stationarity, primal feasibility, complementarity) to `1e-9` of the data's
//!    scale and match Clarabel's objective to `1e-7` relative; for infeasible ones Clarabel must agree, and
//!    the conflict set the dense solver reports must itself be infeasible (checked by Clarabel on those rows
//!    alone).
//! 2. The robust QP (`RobustQp`) with `QpSolver::Dense` against `QpSolver::Clarabel`: 5000 random layouts and
//!    data (1–3 inputs, box or polytopic input set, MM barrier and CLF rows, L rows over boxes and polytopes,
//!    with and without the relaxation). Both must agree on feasibility; feasible answers must have the same
//!    input to `1e-6` (relative to the input scale; the objective is strictly convex in u) and the same
//!    objective to `1e-6` relative.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use rcbf_runtime::{
    AffineClfRow, AffineRow, DenseQp, DenseStatus, InputSet, Interval, Polytope, QpSolver,
    RobustQp, RobustQpError, RobustQpLayout, RobustRow, Rows,
};

/// SplitMix64.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unif(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unif()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// Clarabel on `min 1/2 z'Gz + c'z s.t. a z >= b` (dense data); returns the status and `z`.
fn clarabel_qp(n: usize, g: &[f64], c: &[f64], a: &[f64], b: &[f64]) -> (SolverStatus, Vec<f64>) {
    let rows = b.len();
    // P: upper triangle, column-major.
    let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
    for col in 0..n {
        for row in 0..=col {
            rowval.push(row);
            nzval.push(g[row * n + col]);
        }
        colptr.push(rowval.len());
    }
    let p = CscMatrix::new(n, n, colptr, rowval, nzval);
    let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
    for col in 0..n {
        for row in 0..rows {
            rowval.push(row);
            nzval.push(-a[row * n + col]);
        }
        colptr.push(rowval.len());
    }
    let am = CscMatrix::new(rows, n, colptr, rowval, nzval);
    let bm: Vec<f64> = b.iter().map(|v| -v).collect();
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .tol_gap_abs(1e-11)
        .tol_gap_rel(1e-11)
        .tol_feas(1e-11)
        .max_iter(400)
        .build()
        .unwrap();
    let cones = if rows > 0 {
        vec![SupportedConeT::NonnegativeConeT(rows)]
    } else {
        vec![]
    };
    let mut s = DefaultSolver::new(&p, c, &am, &bm, &cones, settings).unwrap();
    s.solve();
    (s.solution.status, s.solution.x.clone())
}

fn objective(n: usize, g: &[f64], c: &[f64], z: &[f64]) -> f64 {
    let mut f = 0.0;
    for i in 0..n {
        f += c[i] * z[i];
        for k in 0..n {
            f += 0.5 * z[i] * g[i * n + k] * z[k];
        }
    }
    f
}

#[test]
fn generic_qps_match_clarabel_and_satisfy_kkt() {
    let mut rng = Rng(0xD15E);
    let mut qp = DenseQp::new(8, 25);
    let (mut feasible, mut infeasible, mut no_reference) = (0, 0, 0);
    for case in 0..6000 {
        let n = 1 + rng.below(8);
        let rows = rng.below(24);
        // G = B B^T + 0.05 I, scaled by a random magnitude.
        let mag = 10f64.powf(rng.range(-2.0, 2.0));
        let bm: Vec<f64> = (0..n * n).map(|_| rng.range(-1.0, 1.0)).collect();
        let mut g = vec![0.0; n * n];
        for i in 0..n {
            for k in 0..n {
                let v: f64 = (0..n).map(|l| bm[i * n + l] * bm[k * n + l]).sum();
                g[i * n + k] = mag * (v + if i == k { 0.05 } else { 0.0 });
            }
        }
        let c: Vec<f64> = (0..n).map(|_| mag * rng.range(-3.0, 3.0)).collect();
        let zf: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
        let mut a: Vec<f64> = (0..rows * n).map(|_| rng.range(-1.0, 1.0)).collect();
        let mut b: Vec<f64> = (0..rows)
            .map(|i| {
                let v: f64 = (0..n).map(|k| a[i * n + k] * zf[k]).sum();
                v - rng.range(0.0, 1.0)
            })
            .collect();
        let make_infeasible = rows >= 2 && case % 3 == 0;
        if make_infeasible {
            // Row r+1 = -(sum of lambda_i row_i) with a right-hand side above -(sum lambda_i b_i).
            let lam: Vec<f64> = (0..rows).map(|_| rng.range(0.0, 1.0)).collect();
            let (mut row, mut rhs) = (vec![0.0; n], 0.0);
            for i in 0..rows {
                for k in 0..n {
                    row[k] -= lam[i] * a[i * n + k];
                }
                rhs -= lam[i] * b[i];
            }
            a.extend(row);
            b.push(rhs + rng.range(0.05, 1.0));
        }
        qp.set_objective(&g, &c).unwrap();
        let st = qp.solve(&a, &b).unwrap();
        let (cst, cz) = clarabel_qp(n, &g, &c, &a, &b);
        match st {
            DenseStatus::Optimal => {
                feasible += 1;
                assert!(
                    !matches!(cst, SolverStatus::PrimalInfeasible),
                    "case {case}: dense optimal, Clarabel infeasible"
                );
                let z = qp.z().to_vec();
                let scale = 1.0
                    + mag * (1.0 + z.iter().fold(0.0f64, |m, v| m.max(v.abs())))
                    + qp.multipliers().iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let (stat, prim, comp) = qp.kkt_residual(&a, &b);
                assert!(
                    stat <= 1e-9 * scale && prim <= 1e-9 * (1.0 + scale) && comp <= 1e-9 * scale,
                    "case {case}: kkt {stat:e} {prim:e} {comp:e} (scale {scale:e})"
                );
                if cst != SolverStatus::Solved {
                    // Clarabel gives no reference here (its small-QP failures: docs/method.md, "Clarabel"); the KKT
                    // check above stands alone.
                    no_reference += 1;
                    continue;
                }
                let (fd, fc) = (objective(n, &g, &c, &z), objective(n, &g, &c, &cz));
                assert!(
                    (fd - fc).abs() <= 1e-7 * (1.0 + fd.abs()),
                    "case {case}: objective dense {fd} clarabel {fc}"
                );
            }
            DenseStatus::Infeasible => {
                infeasible += 1;
                assert!(
                    matches!(
                        cst,
                        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
                    ),
                    "case {case}: dense infeasible, Clarabel {cst:?}"
                );
                // The conflict rows alone are infeasible.
                let conflict = qp.conflict().to_vec();
                assert!(!conflict.is_empty(), "case {case}: empty conflict");
                let sub_a: Vec<f64> = conflict
                    .iter()
                    .flat_map(|&r| a[r * n..(r + 1) * n].to_vec())
                    .collect();
                let sub_b: Vec<f64> = conflict.iter().map(|&r| b[r]).collect();
                let (sst, _) = clarabel_qp(n, &g, &c, &sub_a, &sub_b);
                assert!(
                    matches!(
                        sst,
                        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
                    ),
                    "case {case}: conflict {conflict:?} is not infeasible for Clarabel ({sst:?})"
                );
            }
            DenseStatus::MaxIterations => panic!("case {case}: iteration limit"),
        }
        assert_eq!(
            make_infeasible,
            st == DenseStatus::Infeasible,
            "case {case}: constructed {} but dense says {st:?}",
            if make_infeasible {
                "infeasible"
            } else {
                "feasible"
            }
        );
    }
    println!(
        "{feasible} feasible ({no_reference} without a Clarabel reference), {infeasible} infeasible"
    );
    assert!(
        feasible >= 3000 && infeasible >= 1500,
        "{feasible} feasible, {infeasible} infeasible"
    );
    assert!(
        no_reference <= 60,
        "Clarabel failed on {no_reference} feasible instances"
    );
}

// ----------------------------------------------------------------------------------------------------------
// The robust QP, dense against Clarabel.

fn random_box(rng: &mut Rng, p: usize, point_prob: f64) -> Vec<Interval> {
    (0..p)
        .map(|_| {
            let c = rng.range(-2.0, 2.0);
            if rng.unif() < point_prob {
                Interval::point(c)
            } else {
                let w = rng.range(0.05, 1.0);
                Interval::new(c - w, c + w)
            }
        })
        .collect()
}

/// A polytope in `p` dimensions: a box cut by one random half-space through an interior point.
fn random_polytope(rng: &mut Rng, p: usize) -> Polytope {
    let bx = random_box(rng, p, 0.0);
    let mut a = Vec::new();
    let mut b = Vec::new();
    for (i, iv) in bx.iter().enumerate() {
        let mut e = vec![0.0; p];
        e[i] = 1.0;
        a.extend(&e);
        b.push(iv.hi);
        e[i] = -1.0;
        a.extend(&e);
        b.push(-iv.lo);
    }
    let w: Vec<f64> = (0..p).map(|_| rng.range(-1.0, 1.0)).collect();
    let mid: f64 = w
        .iter()
        .zip(&bx)
        .map(|(w, iv)| w * 0.5 * (iv.lo + iv.hi))
        .sum();
    a.extend(&w);
    b.push(mid + 0.1);
    Polytope::new(p, a, b).unwrap()
}

struct LData {
    phi: Vec<f64>,
    rho: Vec<f64>,
    psi: Vec<f64>,
    sigma: f64,
    tau: Vec<f64>,
    rhs: f64,
}

fn random_l(rng: &mut Rng, p: usize, m: usize) -> LData {
    LData {
        phi: (0..p).map(|_| rng.range(-1.0, 1.0)).collect(),
        rho: (0..p * m)
            .map(|_| {
                if rng.unif() < 0.5 {
                    0.0
                } else {
                    rng.range(-1.0, 1.0)
                }
            })
            .collect(),
        psi: (0..p).map(|_| rng.range(-1.0, 1.0)).collect(),
        sigma: rng.range(-1.5, 2.5),
        tau: (0..m).map(|_| rng.range(-2.0, 2.0)).collect(),
        rhs: rng.range(-2.0, 1.0),
    }
}

#[test]
fn robust_qp_dense_matches_clarabel() {
    let mut rng = Rng(0x0B0E);
    let (mut feasible, mut infeasible, mut compared) = (0, 0, 0);
    for case in 0..5000 {
        let m = 1 + rng.below(3);
        let input_set = if rng.unif() < 0.8 {
            InputSet::Box(random_box(&mut rng, m, 0.0))
        } else {
            InputSet::Polytope(random_polytope(&mut rng, m))
        };
        let n_mm_b = rng.below(3);
        let n_mm_c = rng.below(2);
        let n_lb = rng.below(2);
        let n_lc = rng.below(2);
        let p = 1 + rng.below(3);
        let mut l_barriers = Vec::new();
        for _ in 0..n_lb {
            let th = if rng.unif() < 0.5 {
                Polytope::from_box(&random_box(&mut rng, p, 0.2)).unwrap()
            } else {
                random_polytope(&mut rng, p)
            };
            let td = Polytope::from_box(&random_box(&mut rng, p, 0.3)).unwrap();
            l_barriers.push((th, td));
        }
        let l_clfs: Vec<Polytope> = (0..n_lc)
            .map(|_| Polytope::from_box(&random_box(&mut rng, p, 0.2)).unwrap())
            .collect();
        let relax =
            (n_mm_c + n_lc > 0 && rng.unif() < 0.8).then(|| 10f64.powf(rng.range(-2.0, 2.0)));
        let layout = RobustQpLayout {
            n_input: m,
            input_set,
            mm_barriers: n_mm_b,
            mm_clfs: n_mm_c,
            l_barriers,
            l_clfs,
            relax,
        };
        let mut dense = RobustQp::with_solver(layout.clone(), QpSolver::Dense).unwrap();
        let mut clar = RobustQp::with_solver(layout, QpSolver::Clarabel).unwrap();
        // Data.
        let mm: Vec<(Vec<f64>, Vec<f64>, f64)> = (0..n_mm_b + n_mm_c)
            .map(|_| {
                let lo: Vec<f64> = (0..m).map(|_| rng.range(-2.0, 2.0)).collect();
                let hi: Vec<f64> = lo
                    .iter()
                    .map(|l| {
                        if rng.unif() < 0.3 {
                            *l
                        } else {
                            l + rng.range(0.0, 1.0)
                        }
                    })
                    .collect();
                (lo, hi, rng.range(-2.0, 1.0))
            })
            .collect();
        let rows: Vec<RobustRow> = mm
            .iter()
            .map(|(lo, hi, rhs)| RobustRow {
                g_lo: lo.clone(),
                g_hi: hi.clone(),
                rhs: *rhs,
            })
            .collect();
        let lb: Vec<LData> = (0..n_lb).map(|_| random_l(&mut rng, p, m)).collect();
        let lc: Vec<LData> = (0..n_lc).map(|_| random_l(&mut rng, p, m)).collect();
        let lbr: Vec<AffineRow> = lb
            .iter()
            .map(|d| AffineRow {
                phi: d.phi.clone(),
                rho: d.rho.clone(),
                psi: d.psi.clone(),
                sigma: d.sigma,
                tau: d.tau.clone(),
            })
            .collect();
        let lcr: Vec<AffineClfRow> = lc
            .iter()
            .map(|d| AffineClfRow {
                phi: d.phi.clone(),
                rho: d.rho.clone(),
                sigma: d.sigma,
                tau: d.tau.clone(),
                rhs: d.rhs,
            })
            .collect();
        let mut h = vec![0.0; m * m];
        for i in 0..m {
            h[i * m + i] = rng.range(0.5, 2.0);
        }
        if m > 1 {
            let off = rng.range(-0.3, 0.3);
            h[1] = off;
            h[m] = off;
        }
        let k: Vec<f64> = (0..m).map(|_| rng.range(-3.0, 3.0)).collect();
        let (b_rows, c_rows) = rows.split_at(n_mm_b);
        let step = Rows::new(b_rows, c_rows, &lbr, &lcr);
        let rd = dense.solve(&h, &k, step);
        let rc = clar.solve(&h, &k, step);
        match (rd, rc) {
            (Ok(d), Ok(c)) => {
                feasible += 1;
                compared += 1;
                let us = 1.0 + k.iter().chain(c.u).fold(0.0f64, |a, v| a.max(v.abs()));
                for j in 0..m {
                    assert!(
                        (d.u[j] - c.u[j]).abs() <= 1e-6 * us,
                        "case {case}: u dense {:?} clarabel {:?}",
                        d.u,
                        c.u
                    );
                }
                let obj = |u: &[f64], delta: f64| {
                    let mut f = relax.map_or(0.0, |p| p * delta * delta);
                    for i in 0..m {
                        for j in 0..m {
                            f += 0.5 * (u[i] - k[i]) * h[i * m + j] * (u[j] - k[j]);
                        }
                    }
                    f
                };
                let (fd, fc) = (obj(d.u, d.delta), obj(c.u, c.delta));
                assert!(
                    (fd - fc).abs() <= 1e-6 * (1.0 + fc.abs()),
                    "case {case}: objective dense {fd} clarabel {fc}"
                );
                assert_eq!(d.solver, QpSolver::Dense);
                assert_eq!(c.solver, QpSolver::Clarabel);
            }
            (Err(RobustQpError::Infeasible), Err(RobustQpError::Infeasible)) => {
                infeasible += 1;
                assert!(
                    !dense.conflict().is_empty(),
                    "case {case}: no conflict reported"
                );
            }
            (d, c) => panic!(
                "case {case}: dense {:?} vs clarabel {:?}",
                d.map(|s| s.u.to_vec()),
                c.map(|s| s.u.to_vec())
            ),
        }
    }
    println!("{feasible} feasible, {infeasible} infeasible");
    assert!(
        feasible >= 1000 && infeasible >= 500,
        "{feasible} feasible ({compared} compared), {infeasible} infeasible"
    );
}
