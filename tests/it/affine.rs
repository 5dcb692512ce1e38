//! The affine method (rCBF-L, paper (8)) on the known-mass ACC: the generated split against the generated
//! point functions, the dual formulation against vertex enumeration (box and non-box Θ), MM ⊆ L, and the
//! closed loop.

use rcbf::solver::robust_l_value;
use rcbf::{AffineRow, ControlStatus, Model, Polytope, SafetyFilter};
use rcbf_models::rng::Rng;
use rcbf_models::{AccKnownMass, AccKnownMassAffine};

struct Split {
    phi: [f64; 4],
    rho: [f64; 4],
    psi: [f64; 4],
    tau: [f64; 1],
    sigma: f64,
}

fn split(model: &AccKnownMassAffine, x: &[f64]) -> Split {
    let mut s = Split {
        phi: [0.0; 4],
        rho: [0.0; 4],
        psi: [0.0; 4],
        tau: [0.0],
        sigma: 0.0,
    };
    s.sigma = model
        .barrier_affine(0, x, &mut s.phi, &mut s.rho, &mut s.psi, &mut s.tau)
        .expect("declared affine");
    s
}

impl Split {
    fn row(&self) -> AffineRow {
        AffineRow {
            phi: self.phi.to_vec(),
            rho: self.rho.to_vec(),
            psi: self.psi.to_vec(),
            sigma: self.sigma,
            tau: self.tau.to_vec(),
        }
    }
}

/// ḣ + α(h) from the generated point functions: q + L_g h·u.
fn hdot_alpha(model: &AccKnownMassAffine, x: &[f64], th: &[f64], thd: &[f64], u: f64) -> f64 {
    let (mut lg, mut dh) = ([0.0], [0.0; 4]);
    let pt = model.barrier_point(0, x, th, thd, &mut lg, &mut dh);
    pt.q + lg[0] * u
}

fn vertex_min(
    model: &AccKnownMassAffine,
    x: &[f64],
    theta: &Polytope,
    rate: &Polytope,
    u: f64,
) -> f64 {
    let vd = rate.vertices();
    let mut best = f64::INFINITY;
    for v in theta.vertices() {
        for w in &vd {
            best = best.min(hdot_alpha(model, x, &v, w, u));
        }
    }
    best
}

fn check_exactness(theta: &Polytope, rate: &Polytope, draws: usize, seed: u64) {
    let model = AccKnownMassAffine::default();
    let mut rng = Rng::new(seed);
    let mut worst = 0.0f64;
    for _ in 0..draws {
        let x = [rng.uniform(0.0, 30.0), rng.uniform(0.0, 120.0)];
        let u = rng.uniform(-4855.95, 4855.95);
        let sp = split(&model, &x);
        // The split reproduces ḣ + α(h) at random θ, θ̇.
        let th: Vec<f64> = theta
            .bounding_box()
            .iter()
            .map(|b| rng.uniform(b.lo, b.hi))
            .collect();
        let thd: Vec<f64> = rate
            .bounding_box()
            .iter()
            .map(|b| rng.uniform(b.lo, b.hi))
            .collect();
        let direct = hdot_alpha(&model, &x, &th, &thd, u);
        let via: f64 = (0..4)
            .map(|i| (sp.phi[i] + sp.rho[i] * u) * th[i] + sp.psi[i] * thd[i])
            .sum::<f64>()
            + sp.sigma
            + sp.tau[0] * u;
        assert!(
            (direct - via).abs() <= 1e-10 * (1.0 + direct.abs()),
            "split {via} vs direct {direct}"
        );
        // The LP-dual robust value equals the minimum over the vertices of Θ × Θ_d.
        let dual = robust_l_value(theta, rate, &sp.row(), &[u]).expect("solved");
        let vert = vertex_min(&model, &x, theta, rate, u);
        let scale = 1.0 + vert.abs() + sp.tau[0].abs() * u.abs();
        let rel = (dual - vert).abs() / scale;
        worst = worst.max(rel);
        assert!(
            rel <= 1e-9,
            "dual {dual} vs vertices {vert} at x={x:?} u={u}"
        );
    }
    eprintln!(
        "rCBF-L exactness: worst |dual − vertex min| / scale = {worst:.2e} over {draws} draws"
    );
}

#[test]
fn l_margin_equals_the_vertex_minimum_on_the_box() {
    let model = AccKnownMassAffine::default();
    let theta = Polytope::from_box(model.default_param_box()).expect("box");
    let rate = Polytope::from_box(model.default_rate_box()).expect("box");
    check_exactness(&theta, &rate, 1000, 31);
}

#[test]
fn l_margin_equals_the_vertex_minimum_on_a_non_box_polytope() {
    // Θ: the box with a corner cut off, f1/6 + f2/0.3 ≤ 1.9 (high f1 and high f2 together excluded), and the
    // lead speed coupled to f0: vl ≤ 15 + 10 f0. Θ_d: the declared rate box.
    let model = AccKnownMassAffine::default();
    let b = model.default_param_box();
    let mut a = Vec::new();
    let mut q = Vec::new();
    for (i, iv) in b.iter().enumerate() {
        let mut up = [0.0; 4];
        up[i] = 1.0;
        a.extend(up);
        q.push(iv.hi);
        let mut dn = [0.0; 4];
        dn[i] = -1.0;
        a.extend(dn);
        q.push(-iv.lo);
    }
    a.extend([0.0, 1.0 / 6.0, 1.0 / 0.3, 0.0]);
    q.push(1.9);
    a.extend([-10.0, 0.0, 0.0, 1.0]);
    q.push(15.0);
    let theta = Polytope::new(4, a, q).expect("valid polytope");
    assert!(theta.is_box().is_none());
    assert!(theta.vertices().len() > 16, "the cuts add vertices");
    let rate = Polytope::from_box(model.default_rate_box()).expect("box");
    check_exactness(&theta, &rate, 300, 32);
}

#[test]
fn every_input_admitted_by_mm_is_admitted_by_l() {
    let mut mm = SafetyFilter::new(AccKnownMass::default()).expect("filter");
    let mut l = SafetyFilter::new(AccKnownMassAffine::default()).expect("filter");
    let mut rng = Rng::new(33);
    let (mut mm_only, mut l_only, mut both) = (0usize, 0usize, 0usize);
    for _ in 0..1000 {
        let x = [rng.uniform(0.0, 30.0), rng.uniform(0.0, 120.0)];
        mm.assemble(&x).expect("rows");
        l.assemble(&x).expect("rows");
        for k in 0..=100 {
            let u = -4855.95 + 2.0 * 4855.95 * f64::from(k) / 100.0;
            let in_mm = mm.margin(0, &[u]).unwrap() >= 0.0;
            let lm = l.margin(0, &[u]).unwrap();
            let in_l = lm >= -1e-9 * (1.0 + lm.abs());
            match (in_mm, in_l) {
                (true, true) => both += 1,
                (true, false) => mm_only += 1,
                (false, true) => l_only += 1,
                _ => {}
            }
        }
    }
    eprintln!("inputs admitted: both {both}, L only {l_only}, MM only {mm_only}");
    assert_eq!(
        mm_only, 0,
        "an input admitted by rCBF-MM is rejected by rCBF-L"
    );
    assert!(
        both > 10_000,
        "too few admitted inputs to be a test: {both}"
    );
}

rcbf::rcbf_model! {
    /// The ACC with two barriers of different methods in one QP: an MM time-to-collision row and an affine
    /// row on a stricter time to collision.
    pub model AccMixed {
        state v, d;
        input u in [-4855.95, 4855.95];
        param f0 in [0.05, 0.15];
        param f1 in [4.0, 6.0];
        param f2 in [0.2, 0.3];
        param vl in [10.0, 16.0], rate in [-0.5, 0.5];
        const m = 1650.0;
        const tc = 1.8;
        f = [-(f0 + f1*v + f2*v^2)/m, vl - v];
        g = [[1/m], [0]];
        barrier ttc = d - tc*(v - vl), alpha(h) = h;
        barrier ttc_strict = d - 2*(v - vl), alpha(h) = 2*h, method = affine;
    }
}

#[test]
fn mm_and_l_rows_in_one_qp() {
    let mut f = SafetyFilter::new(AccMixed::default()).expect("filter");
    assert_eq!(f.method(0), rcbf::BarrierMethod::MixedMonotone);
    assert_eq!(f.method(1), rcbf::BarrierMethod::Affine);
    let mut rng = Rng::new(35);
    let mut active = 0;
    for _ in 0..300 {
        // Near the stricter barrier's robust boundary (worst case vl = 10), where it is feasible.
        let v = rng.uniform(10.0, 13.0);
        let x = [v, 2.0 * (v - 10.0) + rng.uniform(0.2, 4.0)];
        let k = [rng.uniform(0.0, 4855.95)];
        let mut u = [0.0];
        f.filter(&x, &k, &mut u).expect("feasible here");
        let (m0, m1) = (f.margin(0, &u).unwrap(), f.margin(1, &u).unwrap());
        assert!(
            m0 >= -1e-9 && m1 >= -1e-9 * (1.0 + m1.abs()),
            "x={x:?}: margins {m0} {m1}"
        );
        if u[0] < k[0] - 1.0 {
            active += 1;
        }
    }
    assert!(active > 100, "the rows were rarely active ({active})");
}

#[test]
fn mm_and_l_filters_agree_where_both_are_exact() {
    // For the ACC the MM enclosure is exact (the quantities are rewritten in single-use form) and the L row is
    // exact, so both filters admit the same inputs up to rounding and return the same input.
    let mut mm = SafetyFilter::new(AccKnownMass::default()).expect("filter");
    let mut l = SafetyFilter::new(AccKnownMassAffine::default()).expect("filter");
    let mut rng = Rng::new(34);
    for _ in 0..300 {
        let x = [rng.uniform(5.0, 25.0), rng.uniform(0.0, 60.0)];
        let k = [rng.uniform(-4855.95, 4855.95)];
        let (mut u1, mut u2) = ([0.0], [0.0]);
        let r1 = mm.filter(&x, &k, &mut u1);
        let r2 = l.filter(&x, &k, &mut u2);
        match (r1, r2) {
            // Solved by both, or infeasible for both: then both apply the max-margin input, which must agree too.
            (Ok(ControlStatus::Solved), Ok(ControlStatus::Solved))
            | (Ok(ControlStatus::Fallback { .. }), Ok(ControlStatus::Fallback { .. })) => assert!(
                (u1[0] - u2[0]).abs() <= 1e-5 * 4855.95,
                "x={x:?}: MM {u1:?} vs L {u2:?}"
            ),
            (a, b) => panic!("x={x:?}: MM {a:?} vs L {b:?}"),
        }
    }
}
