//! Tests of the robust QP: exactness of the L-row formulations against vertex enumeration, optimality against
//! sampling, the relaxation, and the error cases.

use rcbf_runtime::{
    l_clf_max, l_margin, robust_l_value, AffineClfRow, AffineRow, DimensionError, InputSet,
    Interval, Polytope, RobustQp, RobustQpError, RobustQpLayout, RobustRow, RowKind, Rows,
};

/// SplitMix64: a small deterministic generator (no external dependency).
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
}

const MASS: f64 = 1650.0;
const TC: f64 = 1.8;
const GAMMA: f64 = 1.0;
/// 0.3 M g.
const U_MAX: f64 = 4855.95;

fn acc_theta() -> Polytope {
    Polytope::from_box(&[
        Interval::new(0.05, 0.15),
        Interval::new(4.0, 6.0),
        Interval::new(0.2, 0.3),
        Interval::new(10.0, 16.0),
    ])
    .unwrap()
}

fn acc_theta_d(p: usize) -> Polytope {
    let mut bx = vec![Interval::point(0.0); p];
    bx[3.min(p - 1)] = Interval::new(-0.5, 0.5);
    Polytope::from_box(&bx).unwrap()
}

/// ACC rCBF-L data (paper (7)) at speed `v` and distance `d`: `(phi, rho, psi, sigma, tau)`.
struct Row {
    phi: Vec<f64>,
    rho: Vec<f64>,
    psi: Vec<f64>,
    sigma: f64,
    tau: Vec<f64>,
}

impl Row {
    fn data(&self) -> AffineRow {
        AffineRow {
            phi: self.phi.clone(),
            rho: self.rho.clone(),
            psi: self.psi.clone(),
            sigma: self.sigma,
            tau: self.tau.clone(),
        }
    }
}

fn acc_row(v: f64, d: f64) -> Row {
    Row {
        phi: vec![
            TC / MASS,
            TC * v / MASS,
            TC * v * v / MASS,
            1.0 + GAMMA * TC,
        ],
        rho: vec![0.0; 4],
        psi: vec![0.0, 0.0, 0.0, TC],
        sigma: -v + GAMMA * (d - TC * v),
        tau: vec![-TC / MASS],
    }
}

/// Unknown-mass ACC with two inputs (traction force and an auxiliary force): theta_5 = 1/M multiplies u.
fn unknown_mass_theta() -> Polytope {
    Polytope::from_box(&[
        Interval::new(0.05, 0.15),
        Interval::new(4.0, 6.0),
        Interval::new(0.2, 0.3),
        Interval::new(10.0, 16.0),
        Interval::new(1.0 / 2000.0, 1.0 / 1400.0),
    ])
    .unwrap()
}

fn unknown_mass_row(v: f64, d: f64) -> Row {
    // f0, f1 v, f2 v^2 are forces divided by the unknown mass: theta_1..3 carry 1/M in this variant (bilinear
    // terms are avoided by taking theta_i as the force coefficient over the mass, docs/method.md,
    // "Corrections to the paper", item 17).
    let mut rho = vec![0.0; 10];
    rho[8] = -TC;
    rho[9] = -0.5 * TC;
    Row {
        phi: vec![TC, TC * v, TC * v * v, 1.0 + GAMMA * TC, 0.0],
        rho,
        psi: vec![0.0, 0.0, 0.0, TC, 0.0],
        sigma: -v + GAMMA * (d - TC * v),
        tau: vec![0.0, 0.0],
    }
}

/// Sum of the absolute values of the terms of (7) at the worst vertex: the scale of the relative tolerance.
fn l_scale(theta: &Polytope, theta_d: &Polytope, row: &AffineRow, u: &[f64]) -> f64 {
    let m = u.len();
    let mut s = row.sigma.abs();
    for (i, iv) in theta.bounding_box().iter().enumerate() {
        let c = row.phi[i] + (0..m).map(|j| row.rho[i * m + j] * u[j]).sum::<f64>();
        s += c.abs() * iv.lo.abs().max(iv.hi.abs());
    }
    for (i, iv) in theta_d.bounding_box().iter().enumerate() {
        s += row.psi[i].abs() * iv.lo.abs().max(iv.hi.abs());
    }
    s += row
        .tau
        .iter()
        .zip(u)
        .map(|(t, u)| (t * u).abs())
        .sum::<f64>();
    s.max(1.0)
}

fn check_exact(theta: &Polytope, theta_d: &Polytope, row: &AffineRow, u: &[f64], tol: f64) {
    let exact = l_margin(theta, theta_d, row, u);
    let qp = robust_l_value(theta, theta_d, row, u).unwrap();
    let scale = l_scale(theta, theta_d, row, u);
    assert!(
        (qp - exact).abs() <= tol * scale,
        "formulation {qp} vs vertices {exact} (scale {scale}, u {u:?})"
    );
}

#[test]
fn exactness_acc_box_theta() {
    let mut rng = Rng(1);
    let (theta, theta_d) = (acc_theta(), acc_theta_d(4));
    for _ in 0..1000 {
        let row = acc_row(rng.range(0.0, 30.0), rng.range(0.0, 100.0));
        let u = [rng.range(-U_MAX, U_MAX)];
        check_exact(&theta, &theta_d, &row.data(), &u, 1e-9);
    }
}

#[test]
fn exactness_unknown_mass_rho_nonzero() {
    let mut rng = Rng(2);
    let (theta, theta_d) = (unknown_mass_theta(), acc_theta_d(5));
    for _ in 0..1000 {
        let mut row = unknown_mass_row(rng.range(0.0, 30.0), rng.range(0.0, 100.0));
        // Random extra coupling of u into the other components.
        for r in row.rho.iter_mut().take(8) {
            *r = rng.range(-1e-3, 1e-3);
        }
        let u = [rng.range(-U_MAX, U_MAX), rng.range(-U_MAX, U_MAX)];
        check_exact(&theta, &theta_d, &row.data(), &u, 1e-9);
    }
}

/// A 3-D simplex {theta >= lo, sum(theta - lo) <= 2} and a rotated box around a centre.
fn simplex3(lo: [f64; 3]) -> Polytope {
    let mut a = Vec::new();
    let mut b = Vec::new();
    for (j, &l) in lo.iter().enumerate() {
        let mut row = vec![0.0; 3];
        row[j] = -1.0;
        a.extend_from_slice(&row);
        b.push(-l);
    }
    a.extend_from_slice(&[1.0, 1.0, 1.0]);
    b.push(2.0 + lo.iter().sum::<f64>());
    Polytope::new(3, a, b).unwrap()
}

fn rotated_box3(angle: f64, centre: [f64; 3], half: [f64; 3]) -> Polytope {
    let (c, s) = (angle.cos(), angle.sin());
    // R = rotation about the axis (1, 1, 1)/sqrt 3 would do too; here Rz(angle) * Rx(angle / 2).
    let (c2, s2) = ((angle / 2.0).cos(), (angle / 2.0).sin());
    let rz = [c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0];
    let rx = [1.0, 0.0, 0.0, 0.0, c2, -s2, 0.0, s2, c2];
    let mut r = [0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            r[i * 3 + j] = (0..3).map(|k| rz[i * 3 + k] * rx[k * 3 + j]).sum();
        }
    }
    // {theta : |R^T (theta - centre)|_i <= half_i}.
    let mut a = Vec::new();
    let mut b = Vec::new();
    for sign in [1.0, -1.0] {
        for i in 0..3 {
            let row: Vec<f64> = (0..3).map(|j| sign * r[j * 3 + i]).collect();
            let off: f64 = (0..3).map(|j| row[j] * centre[j]).sum();
            a.extend_from_slice(&row);
            b.push(half[i] + off);
        }
    }
    Polytope::new(3, a, b).unwrap()
}

fn random_row(rng: &mut Rng, p: usize, m: usize) -> Row {
    Row {
        phi: (0..p).map(|_| rng.range(-3.0, 3.0)).collect(),
        rho: (0..p * m).map(|_| rng.range(-1.0, 1.0)).collect(),
        psi: (0..p).map(|_| rng.range(-2.0, 2.0)).collect(),
        sigma: rng.range(-10.0, 10.0),
        tau: (0..m).map(|_| rng.range(-2.0, 2.0)).collect(),
    }
}

#[test]
fn exactness_polytopic_theta() {
    let mut rng = Rng(3);
    let sets = [
        (simplex3([0.5, -1.0, 2.0]), acc_theta_d(3)),
        (
            rotated_box3(0.7, [1.0, 4.0, -2.0], [0.5, 1.0, 2.0]),
            simplex3([-0.5, -0.5, -0.5]),
        ),
        (
            simplex3([0.0, 0.0, 0.0]),
            rotated_box3(-1.3, [0.0, 0.0, 0.0], [0.1, 0.2, 0.3]),
        ),
        // A box theta with sign-changing c (the box reduction with both bounds active) and a polytopic
        // theta_d.
        (
            Polytope::from_box(&[
                Interval::new(-1.0, 2.0),
                Interval::new(0.5, 1.5),
                Interval::new(-3.0, -2.0),
            ])
            .unwrap(),
            simplex3([-0.2, 0.0, -1.0]),
        ),
    ];
    for (theta, theta_d) in &sets {
        for _ in 0..250 {
            let row = random_row(&mut rng, 3, 2);
            let u = [rng.range(-5.0, 5.0), rng.range(-5.0, 5.0)];
            check_exact(theta, theta_d, &row.data(), &u, 1e-9);
        }
    }
}

/// ½ (u - k)^T H (u - k).
fn objective(h: &[f64], k: &[f64], u: &[f64]) -> f64 {
    let m = k.len();
    let mut v = 0.0;
    for i in 0..m {
        for j in 0..m {
            v += 0.5 * (u[i] - k[i]) * h[i * m + j] * (u[j] - k[j]);
        }
    }
    v
}

fn random_spd(rng: &mut Rng, m: usize) -> Vec<f64> {
    let l: Vec<f64> = (0..m * m).map(|_| rng.range(-1.0, 1.0)).collect();
    let mut h = vec![0.0; m * m];
    for i in 0..m {
        for j in 0..m {
            h[i * m + j] = (0..m).map(|k| l[i * m + k] * l[j * m + k]).sum::<f64>();
        }
        h[i * m + i] += 0.2;
    }
    h
}

/// Exact projection for one input: the feasible set of a concave robust margin is an interval; bisection for
/// its end nearest to `k`.
fn project_1d(f: impl Fn(f64) -> f64, lo: f64, hi: f64, k: f64) -> Option<f64> {
    let k = k.clamp(lo, hi);
    if f(k) >= 0.0 {
        return Some(k);
    }
    // Find a feasible point by the maximum of the concave margin (ternary search).
    let (mut a, mut b) = (lo, hi);
    for _ in 0..200 {
        let (x1, x2) = (a + (b - a) / 3.0, b - (b - a) / 3.0);
        if f(x1) < f(x2) {
            a = x1;
        } else {
            b = x2;
        }
    }
    let best = 0.5 * (a + b);
    if f(best) < 0.0 {
        return None;
    }
    let (mut inside, mut outside) = (best, k);
    for _ in 0..200 {
        let mid = 0.5 * (inside + outside);
        if f(mid) >= 0.0 {
            inside = mid;
        } else {
            outside = mid;
        }
    }
    Some(inside)
}

#[test]
fn acc_single_l_row_matches_exact_projection() {
    let mut rng = Rng(4);
    let (theta, theta_d) = (acc_theta(), acc_theta_d(4));
    let mut qp = RobustQp::new(RobustQpLayout {
        n_input: 1,
        input_set: InputSet::Box(vec![Interval::new(-U_MAX, U_MAX)]),
        mm_barriers: 0,
        mm_clfs: 0,
        l_barriers: vec![(theta.clone(), theta_d.clone())],
        l_clfs: vec![],
        relax: None,
    })
    .unwrap();
    let (mut solved, mut infeasible, mut active) = (0, 0, 0);
    for it in 0..500 {
        // Half the states as in the exactness test, half with the margin at u = 0 in [-4, 4] (the force moves
        // it by at most tc u_max / M = 5.3), where the row is active for most references. The margin has slope
        // gamma = 1 in d.
        let v = rng.range(0.0, 30.0);
        let d = if it % 2 == 0 {
            rng.range(0.0, 100.0)
        } else {
            let at0 = l_margin(&theta, &theta_d, &acc_row(v, 0.0).data(), &[0.0]);
            (-at0 + rng.range(-4.0, 4.0)).max(0.0)
        };
        let row = acc_row(v, d);
        // Mostly accelerating references, which the barrier often has to reduce.
        let k = [rng.range(-0.2 * U_MAX, U_MAX)];
        let f = |u: f64| l_margin(&theta, &theta_d, &row.data(), &[u]);
        let exact = project_1d(f, -U_MAX, U_MAX, k[0]);
        match (
            qp.solve(&[1.0], &k, Rows::new(&[], &[], &[row.data()], &[])),
            exact,
        ) {
            (Ok(sol), Some(x)) => {
                solved += 1;
                let u = sol.u[0];
                if (x - k[0]).abs() > 1.0 {
                    active += 1;
                }
                assert!(
                    (u - x).abs() <= 1e-6 * U_MAX,
                    "u {u} vs exact {x} (k {k:?})"
                );
                let tol = 1e-9 * l_scale(&theta, &theta_d, &row.data(), &[u]);
                assert!(f(u) >= -tol, "robust margin {} at {u}", f(u));
                assert!((sol.l_barrier_margins[0] - f(u)).abs() <= tol);
            }
            (Err(RobustQpError::Infeasible), None) => infeasible += 1,
            (Err(RobustQpError::Infeasible), Some(x)) => {
                // Only acceptable at the edge: the best margin is within the tolerance of 0.
                let best = f(x);
                assert!(
                    best.abs() < 1e-6,
                    "infeasible reported but {x} has margin {best}"
                );
            }
            (other, ex) => panic!("{other:?} vs exact {ex:?}"),
        }
    }
    assert!(
        solved > 200 && active > 100 && infeasible > 5,
        "{solved} {active} {infeasible}"
    );
}

/// Samples `n` points of a box, returns the best objective among those with `feasible(u)`.
fn best_sample(
    rng: &mut Rng,
    bx: &[Interval],
    n: usize,
    feasible: impl Fn(&[f64]) -> bool,
    obj: impl Fn(&[f64]) -> f64,
) -> (usize, f64) {
    let mut count = 0;
    let mut best = f64::INFINITY;
    for _ in 0..n {
        let u: Vec<f64> = bx.iter().map(|iv| rng.range(iv.lo, iv.hi)).collect();
        if feasible(&u) {
            count += 1;
            best = best.min(obj(&u));
        }
    }
    (count, best)
}

fn mm_min(g_lo: &[f64], g_hi: &[f64], u: &[f64]) -> f64 {
    u.iter()
        .zip(g_lo.iter().zip(g_hi))
        .map(|(&u, (&l, &h))| (l * u).min(h * u))
        .sum()
}

fn mm_max(g_lo: &[f64], g_hi: &[f64], u: &[f64]) -> f64 {
    u.iter()
        .zip(g_lo.iter().zip(g_hi))
        .map(|(&u, (&l, &h))| (l * u).max(h * u))
        .sum()
}

#[test]
fn l_rows_and_mixed_rows_are_optimal_against_sampling() {
    let mut rng = Rng(5);
    let m = 2;
    let bx = vec![Interval::new(-2.0, 3.0), Interval::new(-1.0, 1.5)];
    let theta_a = rotated_box3(0.7, [1.0, 0.5, -0.5], [0.3, 0.2, 0.4]);
    let theta_d_a = simplex3([-0.1, -0.1, -0.1]);
    let theta_b = unknown_mass_theta();
    let theta_d_b = acc_theta_d(5);
    for mixed in [false, true] {
        let mut qp = RobustQp::new(RobustQpLayout {
            n_input: m,
            input_set: InputSet::Box(bx.clone()),
            mm_barriers: usize::from(mixed),
            mm_clfs: 0,
            l_barriers: vec![
                (theta_a.clone(), theta_d_a.clone()),
                (theta_b.clone(), theta_d_b.clone()),
            ],
            l_clfs: vec![],
            relax: None,
        })
        .unwrap();
        let (mut checked, mut active) = (0, 0);
        for _ in 0..60 {
            let h = random_spd(&mut rng, m);
            let k: Vec<f64> = bx.iter().map(|iv| rng.range(iv.lo, iv.hi)).collect();
            let ra = random_row(&mut rng, 3, m);
            // A small-magnitude unknown-mass row (u in [-3, 3] instead of newtons).
            let mut rb = unknown_mass_row(rng.range(0.0, 3.0), rng.range(0.0, 12.0));
            rb.rho[8] = -TC * 1000.0 * rng.range(0.5, 1.5);
            rb.rho[9] = TC * 1000.0 * rng.range(-1.0, 1.0);
            let g_lo = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
            let g_hi = [g_lo[0] + rng.range(0.0, 0.5), g_lo[1] + rng.range(0.0, 0.5)];
            let mm = RobustRow {
                g_lo: g_lo.to_vec(),
                g_hi: g_hi.to_vec(),
                rhs: rng.range(-1.0, 0.5),
            };
            let mm_rows: Vec<RobustRow> = if mixed { vec![mm.clone()] } else { vec![] };
            let feasible = |u: &[f64]| {
                l_margin(&theta_a, &theta_d_a, &ra.data(), u) >= 0.0
                    && l_margin(&theta_b, &theta_d_b, &rb.data(), u) >= 0.0
                    && (!mixed || mm_min(&g_lo, &g_hi, u) >= mm.rhs)
            };
            let res = qp.solve(
                &h,
                &k,
                Rows::new(&mm_rows, &[], &[ra.data(), rb.data()], &[]),
            );
            let (count, best) = best_sample(&mut rng, &bx, 400, feasible, |u| objective(&h, &k, u));
            match res {
                Ok(sol) => {
                    let u = sol.u.to_vec();
                    for (i, (t, d, r)) in [
                        (&theta_a, &theta_d_a, ra.data()),
                        (&theta_b, &theta_d_b, rb.data()),
                    ]
                    .into_iter()
                    .enumerate()
                    {
                        let exact = l_margin(t, d, &r, &u);
                        let tol = 1e-9 * l_scale(t, d, &r, &u);
                        assert!(exact >= -tol, "l row {i}: margin {exact}");
                        assert!((sol.l_barrier_margins[i] - exact).abs() <= tol);
                    }
                    if mixed {
                        assert!(mm_min(&g_lo, &g_hi, &u) >= mm.rhs - 1e-9);
                    }
                    let f = objective(&h, &k, &u);
                    assert!(f <= best + 1e-7, "qp objective {f} > sampled {best}");
                    if f > 1e-6 {
                        active += 1;
                    }
                    checked += 1;
                }
                Err(RobustQpError::Infeasible) => {
                    assert_eq!(
                        count, 0,
                        "infeasible reported but {count} samples are feasible"
                    )
                }
                Err(e) => panic!("{e}"),
            }
        }
        assert!(checked > 20 && active > 10, "{checked} {active}");
    }
}

#[test]
fn clf_rows_with_relaxation() {
    // One input in [-2, 2]; barrier (L, box theta): theta u >= 1 for theta in [1, 2] -> u >= 1.
    // MM CLF: max_{G in [1, 1.5]} G u <= rhs + delta; L CLF: theta u <= rhs + delta for theta in [0.5, 1].
    let theta_bar = Polytope::from_box(&[Interval::new(1.0, 2.0)]).unwrap();
    let theta_d = Polytope::from_box(&[Interval::point(0.0)]).unwrap();
    let theta_clf = simplex_1d(0.5, 1.0);
    let mut qp = RobustQp::new(RobustQpLayout {
        n_input: 1,
        input_set: InputSet::Box(vec![Interval::new(-2.0, 2.0)]),
        mm_barriers: 0,
        mm_clfs: 1,
        l_barriers: vec![(theta_bar.clone(), theta_d.clone())],
        l_clfs: vec![theta_clf.clone()],
        relax: Some(10.0),
    })
    .unwrap();
    let bar = [AffineRow {
        phi: vec![0.0],
        rho: vec![1.0],
        psi: vec![0.0],
        sigma: -1.0,
        tau: vec![0.0],
    }];
    let clf = |rhs: f64| AffineClfRow {
        phi: vec![0.0],
        rho: vec![1.0],
        sigma: 0.0,
        tau: vec![0.0],
        rhs,
    };
    let mm = |rhs: f64| RobustRow {
        g_lo: vec![1.0],
        g_hi: vec![1.5],
        rhs,
    };
    let p = 10.0;
    // Satisfiable: k = 1.2 meets the barrier (u >= 1), the MM CLF (1.5 u <= 2) and the L CLF (u <= 1.5).
    let sol = qp
        .solve(
            &[1.0],
            &[1.2],
            Rows::new(&[], &[mm(2.0)], &bar, &[clf(1.5)]),
        )
        .unwrap();
    assert!((sol.u[0] - 1.2).abs() < 1e-7, "{:?}", sol.u);
    assert!(sol.delta.abs() < 1e-8, "delta {}", sol.delta);
    // Not satisfiable together: the MM CLF needs 1.5 u <= 0.9 (u <= 0.6) but the barrier needs u >= 1.
    for k in [0.0, 1.0, 1.8] {
        let sol = qp
            .solve(&[1.0], &[k], Rows::new(&[], &[mm(0.9)], &bar, &[clf(5.0)]))
            .unwrap();
        let (u, delta) = (sol.u[0], sol.delta);
        assert!(u >= 1.0 - 1e-9 && delta > 0.5, "u {u} delta {delta}");
        assert!(mm_max(&[1.0], &[1.5], &[u]) <= 0.9 + delta + 1e-9);
        // Optimal against a fine grid of u (delta chosen optimally for each u).
        let cost = |u: f64| {
            let d = (1.5 * u - 0.9).max(0.0);
            0.5 * (u - k) * (u - k) + p * d * d
        };
        let best = (0..=40000)
            .map(|i| 1.0 + i as f64 * 1e-4)
            .map(cost)
            .fold(f64::INFINITY, f64::min);
        // The row margin (1e-9 of the normalised row) moves u by a few 1e-9 at an active barrier.
        assert!(
            cost(u) <= best + 1e-7 * (1.0 + best),
            "cost {} vs grid {best}",
            cost(u)
        );
        assert!(sol.mm_clf_margins[0] >= -1e-9);
    }
    // The L CLF binding: theta u <= 0.8 + delta with theta up to 1 -> delta >= 0.2 at u >= 1.
    let sol = qp
        .solve(
            &[1.0],
            &[1.0],
            Rows::new(&[], &[mm(10.0)], &bar, &[clf(0.8)]),
        )
        .unwrap();
    let lhs = l_clf_max(&theta_clf, &clf(0.8), sol.u);
    assert!(sol.delta > 0.1 && lhs <= 0.8 + sol.delta + 1e-9);
    assert!((sol.l_clf_margins[0] - (0.8 + sol.delta - lhs)).abs() < 1e-9);
}

/// [lo, hi] as a polytope that is not recognised as a box (scaled rows).
fn simplex_1d(lo: f64, hi: f64) -> Polytope {
    let p = Polytope::new(1, vec![2.0, -3.0], vec![2.0 * hi, -3.0 * lo]).unwrap();
    assert!(p.is_box().is_none());
    p
}

#[test]
fn polytopic_input_set() {
    // U = triangle {u >= -1 componentwise, u0 + u1 <= 1}; one L row pushing u0 up.
    let u_set =
        Polytope::new(2, vec![-1.0, 0.0, 0.0, -1.0, 1.0, 1.0], vec![1.0, 1.0, 1.0]).unwrap();
    let theta = Polytope::from_box(&[Interval::new(1.0, 2.0)]).unwrap();
    let theta_d = Polytope::from_box(&[Interval::new(-0.1, 0.1)]).unwrap();
    let mut qp = RobustQp::new(RobustQpLayout {
        n_input: 2,
        input_set: InputSet::Polytope(u_set.clone()),
        mm_barriers: 0,
        mm_clfs: 0,
        l_barriers: vec![(theta.clone(), theta_d.clone())],
        l_clfs: vec![],
        relax: None,
    })
    .unwrap();
    // theta u0 + theta_dot - 0.5 >= 0 -> u0 >= 0.6 (worst theta = 1, theta_dot = -0.1).
    let row = [AffineRow {
        phi: vec![0.0],
        rho: vec![1.0, 0.0],
        psi: vec![1.0],
        sigma: -0.5,
        tau: vec![0.0, 0.0],
    }];
    let sol = qp
        .solve(
            &[1.0, 0.0, 0.0, 1.0],
            &[0.0, 1.0],
            Rows::new(&[], &[], &row, &[]),
        )
        .unwrap();
    // Projection of (0, 1) onto {u0 >= 0.6, u0 + u1 <= 1}: (0.6, 0.4).
    assert!(
        (sol.u[0] - 0.6).abs() < 1e-6 && (sol.u[1] - 0.4).abs() < 1e-6,
        "{:?}",
        sol.u
    );
    assert!(u_set.contains(sol.u, 1e-9));
    // u0 >= 2.5 is outside U.
    let row = [AffineRow {
        sigma: -2.6,
        ..row[0].clone()
    }];
    assert_eq!(
        qp.solve(
            &[1.0, 0.0, 0.0, 1.0],
            &[0.0, 1.0],
            Rows::new(&[], &[], &row, &[])
        )
        .unwrap_err(),
        RobustQpError::Infeasible
    );
}

#[test]
fn errors() {
    let (theta, theta_d) = (acc_theta(), acc_theta_d(4));
    let layout = || RobustQpLayout {
        n_input: 1,
        input_set: InputSet::Box(vec![Interval::new(-U_MAX, U_MAX)]),
        mm_barriers: 1,
        mm_clfs: 0,
        l_barriers: vec![(theta.clone(), theta_d.clone())],
        l_clfs: vec![],
        relax: None,
    };
    let mut qp = RobustQp::new(layout()).unwrap();
    let mm = [RobustRow {
        g_lo: vec![1.0],
        g_hi: vec![2.0],
        rhs: -1e9,
    }];
    // Infeasible L row: at v = 30, d = 0 no force in the box keeps the margin >= 0.
    let row = acc_row(30.0, 0.0);
    assert!(l_margin(&theta, &theta_d, &row.data(), &[-U_MAX]) < 0.0);
    assert_eq!(
        qp.solve(&[1.0], &[0.0], Rows::new(&mm, &[], &[row.data()], &[]))
            .unwrap_err(),
        RobustQpError::Infeasible
    );
    // A feasible one still works afterwards.
    let ok = acc_row(10.0, 80.0);
    assert!(qp
        .solve(&[1.0], &[0.0], Rows::new(&mm, &[], &[ok.data()], &[]))
        .is_ok());
    // NaN data.
    let mut bad = acc_row(10.0, 80.0);
    bad.phi[2] = f64::NAN;
    assert!(matches!(
        qp.solve(&[1.0], &[0.0], Rows::new(&mm, &[], &[bad.data()], &[])),
        Err(RobustQpError::NonFinite { what }) if what == "l_barriers[0].phi[2]"
    ));
    assert!(matches!(
        qp.solve(&[1.0], &[f64::NAN], Rows::new(&mm, &[], &[ok.data()], &[])),
        Err(RobustQpError::NonFinite { .. })
    ));
    assert!(matches!(
        qp.solve(
            &[f64::INFINITY],
            &[0.0],
            Rows::new(&mm, &[], &[ok.data()], &[])
        ),
        Err(RobustQpError::NonFinite { .. })
    ));
    // Wrong lengths.
    let mut short = acc_row(10.0, 80.0);
    short.psi.pop();
    assert!(matches!(
        qp.solve(&[1.0], &[0.0], Rows::new(&mm, &[], &[short.data()], &[])),
        Err(RobustQpError::Dimension(DimensionError { .. }))
    ));
    assert!(matches!(
        qp.solve(&[1.0], &[0.0, 0.0], Rows::new(&mm, &[], &[ok.data()], &[])),
        Err(RobustQpError::Dimension(DimensionError { what: "k", .. }))
    ));
    assert!(matches!(
        qp.solve(&[1.0], &[0.0], Rows::new(&[], &[], &[ok.data()], &[])),
        Err(RobustQpError::Dimension(DimensionError {
            what: "mm_barriers",
            ..
        }))
    ));
    assert!(matches!(
        qp.solve(&[1.0, 0.0], &[0.0], Rows::new(&mm, &[], &[ok.data()], &[])),
        Err(RobustQpError::Dimension(DimensionError { .. }))
    ));
    // Invalid MM row and H.
    let inverted = RobustRow {
        g_lo: vec![2.0],
        g_hi: vec![1.0],
        rhs: 0.0,
    };
    assert!(matches!(
        qp.solve(
            &[1.0],
            &[0.0],
            Rows::new(&[inverted], &[], &[ok.data()], &[])
        ),
        Err(RobustQpError::InvalidMmRow {
            kind: RowKind::MmBarrier,
            ..
        })
    ));
    assert_eq!(
        qp.solve(&[-1.0], &[0.0], Rows::new(&mm, &[], &[ok.data()], &[]))
            .unwrap_err(),
        RobustQpError::NotPositiveDefinite
    );
    let mut qp2 = RobustQp::new(RobustQpLayout {
        n_input: 2,
        input_set: InputSet::Box(vec![Interval::new(-1.0, 1.0); 2]),
        mm_barriers: 0,
        mm_clfs: 0,
        l_barriers: vec![],
        l_clfs: vec![],
        relax: None,
    })
    .unwrap();
    assert_eq!(
        qp2.solve(
            &[1.0, 2.0, 2.0, 1.0],
            &[0.0, 0.0],
            Rows::new(&[], &[], &[], &[])
        )
        .unwrap_err(),
        RobustQpError::NotPositiveDefinite
    );
    assert_eq!(
        qp2.solve(
            &[1.0, 0.5, 0.0, 1.0],
            &[0.0, 0.0],
            Rows::new(&[], &[], &[], &[])
        )
        .unwrap_err(),
        RobustQpError::NotSymmetric { row: 1, col: 0 }
    );
    let sol = qp2
        .solve(
            &[2.0, 0.5, 0.5, 1.0],
            &[3.0, 0.2],
            Rows::new(&[], &[], &[], &[]),
        )
        .unwrap();
    assert!((sol.u[0] - 1.0).abs() < 1e-7);
    // Layout errors.
    let mut l = layout();
    l.input_set = InputSet::Box(vec![Interval::new(1.0, 0.0)]);
    assert!(matches!(
        RobustQp::new(l),
        Err(RobustQpError::InvalidBox { input: 0, .. })
    ));
    let mut l = layout();
    l.l_barriers = vec![(theta.clone(), acc_theta_d(3))];
    assert!(matches!(
        RobustQp::new(l),
        Err(RobustQpError::Dimension(DimensionError { .. }))
    ));
    let mut l = layout();
    l.relax = Some(0.0);
    assert_eq!(
        RobustQp::new(l).unwrap_err(),
        RobustQpError::InvalidRelax { p: 0.0 }
    );
    let mut l = layout();
    l.n_input = 0;
    assert!(matches!(
        RobustQp::new(l),
        Err(RobustQpError::Dimension(DimensionError { .. }))
    ));
    assert_eq!(
        RobustQpError::Infeasible.to_string(),
        "robust qp is infeasible"
    );
}

/// The max-margin fallback with decoupled barriers (one input each, as the joints of the shoulder model): every
/// barrier that can be met on its own is met, and every other one gets the best margin its input can give.
/// Before the blocking test took the size of the multipliers into account, a barrier with room to spare was
/// held at the level of the worst one (its row was active only through the pull towards the reference), and
/// the campaign saw joints pushed over their limits by the fallback.
#[test]
fn max_margin_decoupled_barriers_are_each_at_their_best() {
    let mut rng = Rng(0x5EED_FA11);
    let m = 3;
    for trial in 0..500 {
        let lo: Vec<f64> = (0..m).map(|_| rng.range(-20.0, 0.0)).collect();
        let hi: Vec<f64> = lo.iter().map(|l| l + rng.range(0.0, 40.0)).collect();
        let layout = RobustQpLayout {
            n_input: m,
            input_set: InputSet::Box(
                lo.iter()
                    .zip(&hi)
                    .map(|(&l, &h)| Interval::new(l, h))
                    .collect(),
            ),
            mm_barriers: m,
            mm_clfs: 0,
            l_barriers: vec![],
            l_clfs: vec![],
            relax: None,
        };
        let mut qp = RobustQp::new(layout).unwrap();
        // Row i: min(a_lo u_i, a_hi u_i) >= rhs_i, with an uncertain coefficient [a_lo, a_hi].
        let mut g_lo = vec![vec![0.0; m]; m];
        let mut g_hi = vec![vec![0.0; m]; m];
        let mut rhs = vec![0.0; m];
        for i in 0..m {
            let a = rng.range(-3.0, 3.0);
            let w = rng.range(0.0, 1.0) * rng.range(0.0, 1.0);
            g_lo[i][i] = a - w;
            g_hi[i][i] = a + w;
            rhs[i] = rng.range(-30.0, 60.0);
        }
        let rows: Vec<RobustRow> = (0..m)
            .map(|i| RobustRow {
                g_lo: g_lo[i].clone(),
                g_hi: g_hi[i].clone(),
                rhs: rhs[i],
            })
            .collect();
        let margin = |i: usize, u: f64| (g_lo[i][i] * u).min(g_hi[i][i] * u) - rhs[i];
        let k: Vec<f64> = (0..m).map(|_| rng.range(-60.0, 60.0)).collect();
        let sol = qp
            .solve_max_margin(&k, Rows::new(&rows, &[], &[], &[]))
            .unwrap();
        for i in 0..m {
            // The margin is concave and piecewise linear in u_i: its maximum is at an end or at 0.
            let best = [lo[i], hi[i], 0.0f64.clamp(lo[i], hi[i])]
                .iter()
                .map(|&u| margin(i, u))
                .fold(f64::NEG_INFINITY, f64::max);
            let got = margin(i, sol.u[i]);
            let tol = 1e-6 * (1.0 + rhs[i].abs() + 20.0 * (g_lo[i][i].abs() + g_hi[i][i].abs()));
            assert!(
                (lo[i]..=hi[i]).contains(&sol.u[i]),
                "trial {trial}: u = {:?} outside the box",
                sol.u
            );
            if best >= 0.0 {
                assert!(
                    got >= -tol,
                    "trial {trial}, barrier {i}: margin {got} although {best} is achievable (u = {:?})",
                    sol.u
                );
            } else {
                assert!(
                    got >= best - tol,
                    "trial {trial}, barrier {i}: margin {got}, best {best} (u = {:?})",
                    sol.u
                );
            }
        }
    }
}

/// `n` barriers on two inputs in `[-1, 1]^2`, barrier `i` asking for `d_i . u >= 0.1` along the direction
/// `d_i` at angle `2 pi i / n`: infeasible at every size (the directions go all the way round, so that some
/// `d_i . u` is not positive). MM form: `L_g h = d_i +- 0.05` (both entries uncertain: four vertex rows per
/// barrier); affine form over `theta in [0.9, 1.1]`: `theta (d_i . u - 0.1) >= 0` (two vertex rows).
struct Ring {
    affine: bool,
    g_lo: Vec<Vec<f64>>,
    g_hi: Vec<Vec<f64>>,
    rows: Vec<Row>,
}

impl Ring {
    fn new(n: usize, affine: bool) -> Ring {
        let dir = |i: usize| {
            let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            [a.cos(), a.sin()]
        };
        let g_lo = (0..n).map(|i| dir(i).map(|v| v - 0.05).to_vec()).collect();
        let g_hi = (0..n).map(|i| dir(i).map(|v| v + 0.05).to_vec()).collect();
        let rows = (0..n)
            .map(|i| Row {
                phi: vec![-0.1],
                rho: dir(i).to_vec(),
                psi: vec![0.0],
                sigma: 0.0,
                tau: vec![0.0, 0.0],
            })
            .collect();
        Ring {
            affine,
            g_lo,
            g_hi,
            rows,
        }
    }

    /// The worst-case margin of barrier `i` at `u`.
    fn margin(&self, i: usize, u: &[f64]) -> f64 {
        if self.affine {
            let d: f64 = (0..2).map(|j| self.rows[i].rho[j] * u[j]).sum::<f64>() - 0.1;
            (0.9 * d).min(1.1 * d)
        } else {
            (0..2)
                .map(|j| (self.g_lo[i][j] * u[j]).min(self.g_hi[i][j] * u[j]))
                .sum::<f64>()
                - 0.1
        }
    }

    /// The normalisation of barrier `i` in the max-margin problem: the largest coefficient of `u` over its
    /// vertex rows.
    fn norm(&self, i: usize) -> f64 {
        if self.affine {
            1.1 * self.rows[i].rho.iter().fold(0.0f64, |a, v| a.max(v.abs()))
        } else {
            (0..2).fold(0.0f64, |a, j| {
                a.max(self.g_lo[i][j].abs()).max(self.g_hi[i][j].abs())
            })
        }
    }

    /// A QP over the barriers `which` only.
    fn qp(&self, which: &[usize], solver: rcbf_runtime::QpSolver) -> RobustQp {
        let theta = Polytope::from_box(&[Interval::new(0.9, 1.1)]).unwrap();
        let theta_d = Polytope::from_box(&[Interval::point(0.0)]).unwrap();
        let layout = RobustQpLayout {
            n_input: 2,
            input_set: InputSet::Box(vec![Interval::new(-1.0, 1.0); 2]),
            mm_barriers: if self.affine { 0 } else { which.len() },
            mm_clfs: 0,
            l_barriers: if self.affine {
                vec![(theta, theta_d); which.len()]
            } else {
                vec![]
            },
            l_clfs: vec![],
            relax: None,
        };
        RobustQp::with_solver(layout, solver).unwrap()
    }

    fn mm(&self, which: &[usize]) -> Vec<RobustRow> {
        if self.affine {
            return vec![];
        }
        which
            .iter()
            .map(|&i| RobustRow {
                g_lo: self.g_lo[i].clone(),
                g_hi: self.g_hi[i].clone(),
                rhs: 0.1,
            })
            .collect()
    }

    fn l(&self, which: &[usize]) -> Vec<AffineRow> {
        if !self.affine {
            return vec![];
        }
        which.iter().map(|&i| self.rows[i].data()).collect()
    }
}

/// The fallback and the conflict set at every number of barriers, also beyond `DENSE_MAX_ROWS` vertex rows
/// (which the QP itself hands to Clarabel): the max-margin input exists and is optimal, the conflict set
/// is non-empty, and the barriers it names are infeasible on their own (with either solver).
#[test]
fn many_barriers_fallback_and_conflict_at_every_size() {
    use rcbf_runtime::QpSolver;
    let h = [1.0, 0.0, 0.0, 1.0];
    let k = [0.3, -0.2];
    for affine in [false, true] {
        for n in [3, 30, 100, 300, 1000] {
            let ring = Ring::new(n, affine);
            let all: Vec<usize> = (0..n).collect();
            let (mm, l) = (ring.mm(&all), ring.l(&all));
            for solver in [QpSolver::Auto, QpSolver::Clarabel] {
                let mut qp = ring.qp(&all, solver);
                let t0 = std::time::Instant::now();
                let r = qp
                    .solve(&h, &k, Rows::new(&mm, &[], &l, &[]))
                    .map(|s| s.u.to_vec());
                let t_solve = t0.elapsed();
                assert!(
                    matches!(r, Err(RobustQpError::Infeasible)),
                    "{n} barriers (affine {affine}, {solver:?}): {r:?}"
                );
                let conflict = qp.conflict().to_vec();
                assert!(
                    !conflict.is_empty(),
                    "{n} barriers (affine {affine}, {solver:?}): empty conflict"
                );
                let kind = if affine {
                    RowKind::LBarrier
                } else {
                    RowKind::MmBarrier
                };
                let named: Vec<usize> = conflict
                    .iter()
                    .filter(|c| c.kind == kind)
                    .map(|c| c.index)
                    .collect();
                assert!(
                    conflict
                        .iter()
                        .all(|c| (c.kind == kind && c.index < n) || c.kind == RowKind::InputSet),
                    "{conflict:?}"
                );
                assert!(!named.is_empty(), "{conflict:?}");
                // The named barriers alone (with the input box) have no common point.
                for sub in [QpSolver::Clarabel, QpSolver::Dense] {
                    let mut q2 = ring.qp(&named, sub);
                    let r2 = q2
                        .solve(
                            &h,
                            &k,
                            Rows::new(&ring.mm(&named), &[], &ring.l(&named), &[]),
                        )
                        .map(|s| s.u.to_vec());
                    assert!(
                        matches!(r2, Err(RobustQpError::Infeasible)),
                        "{n} barriers (affine {affine}): the conflict {named:?} alone gives {r2:?} ({sub:?})"
                    );
                }
                let t0 = std::time::Instant::now();
                let sol = qp
                    .solve_max_margin(&k, Rows::new(&mm, &[], &l, &[]))
                    .unwrap_or_else(|e| panic!("{n} barriers (affine {affine}, {solver:?}): {e}"));
                let t_mm = t0.elapsed();
                let (u, t) = (sol.u.to_vec(), sol.t);
                let margins = if affine {
                    sol.l_barrier_margins.to_vec()
                } else {
                    sol.mm_barrier_margins.to_vec()
                };
                assert!(u.iter().all(|v| v.abs() <= 1.0), "u = {u:?}");
                assert_eq!(margins.len(), n);
                // The reported margins are those of u, and t is the smallest normalised one.
                let mut smallest = f64::INFINITY;
                for (i, &reported) in margins.iter().enumerate() {
                    let got = ring.margin(i, &u);
                    assert!(
                        (reported - got).abs() <= 1e-9,
                        "{n} barriers (affine {affine}): margin {i} reported {reported}, recomputed {got}"
                    );
                    smallest = smallest.min(got / ring.norm(i));
                }
                assert!(
                    t < 0.0 && t <= smallest + 1e-7,
                    "t = {t}, smallest {smallest}"
                );
                // No input does better than t by more than the regularisation allows (the maximum over a grid
                // plus what the normalised margins, Lipschitz with constant 2 in each coordinate, gain within
                // half a step).
                let step = 0.02;
                let steps = (2.0 / step) as usize;
                let mut best = f64::NEG_INFINITY;
                for a in 0..=steps {
                    for b in 0..=steps {
                        let v = [-1.0 + a as f64 * step, -1.0 + b as f64 * step];
                        let w = (0..n)
                            .map(|i| ring.margin(i, &v) / ring.norm(i))
                            .fold(f64::INFINITY, f64::min);
                        best = best.max(w);
                    }
                }
                assert!(
                    best < 0.0 && t >= best - 1e-5,
                    "{n} barriers (affine {affine}): t = {t}, but the grid reaches {best} (u = {u:?})"
                );
                eprintln!(
                    "{n} barriers (affine {affine}, {solver:?}): infeasible solve {t_solve:?}, conflict {named:?}, \
                     max-margin {t_mm:?}"
                );
            }
        }
    }
}
