//! The robust CLF-CBF controller (17) on the known-mass ACC: closed loops with rCLF-MM + rCBF-MM and rCLF-L +
//! rCBF-L, dense solver against Clarabel, the fallback on states constructed to be infeasible, and typed errors.

use rcbf::{
    simulate, ControlStatus, Cost, DimensionError, Fallback, FilterError, Interval, Model,
    QpSolver, RobustController, SimConfig,
};
use rcbf_models::rng::Rng;
use rcbf_models::scenario::Scenario;
use rcbf_models::{AccKnownMass, AccKnownMassAffine};

const PERIOD: f64 = 0.01;
const U_MAX: f64 = 4855.95;

/// H = 2/m² (the input in units of acceleration) and p = 2e-2, the weights of the CBF-CLF reproductions of
/// the ACC example (docs/method.md, "Weights of the ACC QPs"): tracking matters, the barrier always wins.
fn controller<M: Model>(model: M, solver: QpSolver) -> RobustController<M> {
    let mut c = RobustController::new(model).expect("controller");
    c.set_cost(Cost::Constant(vec![2.0 / (1650.0f64 * 1650.0)]))
        .expect("cost");
    c.set_clf_weight(2e-2).expect("weight");
    c.set_solver(solver).expect("solver");
    c
}

struct Run {
    min_h: f64,
    bad_steps: usize,
    states: Vec<Vec<f64>>,
    final_v: f64,
    final_vl: f64,
}

fn run(seed: u64, affine: bool, solver: QpSolver) -> Run {
    let acc = AccKnownMass::default();
    let mut rng = Rng::new(1000 + seed);
    let scenario = Scenario::random(
        &mut rng,
        acc.default_param_box(),
        acc.default_rate_box(),
        (seed % 3) as usize,
        30.0,
    );
    let v0 = rng.uniform(10.0, 14.0);
    let h0 = rng.uniform(0.05, 20.0);
    let x0 = [v0, acc.tc * (v0 - 10.0) + h0];
    let mut mm = controller(acc.clone(), solver);
    let mut l = controller(AccKnownMassAffine::default(), solver);
    let cfg = SimConfig {
        control_period: PERIOD,
        substeps: 4,
        duration: 30.0,
    };
    let traj = simulate(
        &acc,
        &x0,
        |t, th: &mut [f64]| scenario.theta(t, th),
        |_t, x: &[f64], u: &mut [f64]| {
            if affine {
                l.control(x, &[0.0], u)
            } else {
                mm.control(x, &[0.0], u)
            }
        },
        &[-U_MAX],
        &cfg,
    )
    .expect("simulation");
    let last = traj.records.last().unwrap();
    Run {
        min_h: traj.min_h(0),
        bad_steps: traj.failures() + traj.fallbacks(),
        states: traj.records.iter().map(|r| r.x.clone()).collect(),
        final_v: last.x[0],
        final_vl: last.theta[3],
    }
}

/// ε of the sampled-data argument in closed_loop.rs, for v ≤ 30 m/s.
fn epsilon() -> f64 {
    let acc = AccKnownMass::default();
    let v_max = 30.0;
    let fr_max = 0.15 + 6.0 * v_max + 0.3 * v_max * v_max;
    let dq_dv = 1.0 + acc.gamma * acc.tc + acc.tc * (6.0 + 0.6 * v_max) / acc.m;
    let l = dq_dv * (U_MAX + fr_max) / acc.m + acc.gamma * (v_max - 10.0);
    l * PERIOD / acc.gamma
}

#[test]
fn clf_cbf_controller_is_safe_and_tracks() {
    let eps = epsilon();
    for affine in [false, true] {
        let mut worst = f64::INFINITY;
        let mut tracked = 0;
        for seed in 0..60 {
            let r = run(seed, affine, QpSolver::Auto);
            assert_eq!(r.bad_steps, 0, "seed {seed}: failed or fallback steps");
            assert!(r.min_h >= -eps, "seed {seed}: min h = {} < -{eps}", r.min_h);
            worst = worst.min(r.min_h);
            // Safe and below v_d: the ego vehicle either reaches v_d = 24 or follows the lead (a lead slower
            // than v_d caps the speed near v_l); it must not stall far below both.
            let target = 24.0f64.min(r.final_vl);
            if r.final_v >= target - 3.0 {
                tracked += 1;
            }
        }
        assert!(
            tracked >= 55,
            "only {tracked}/60 runs reach min(v_d, v_l) - 3 m/s"
        );
        eprintln!(
            "CLF-CBF ({}): worst min h = {worst:.4} m over 60 runs, {tracked}/60 track",
            if affine { "L" } else { "MM" }
        );
    }
}

#[test]
fn controller_dense_and_clarabel_trajectories_agree() {
    let mut worst: f64 = 0.0;
    for seed in 0..15 {
        for affine in [false, true] {
            let d = run(seed, affine, QpSolver::Dense);
            let c = run(seed, affine, QpSolver::Clarabel);
            assert_eq!(d.bad_steps + c.bad_steps, 0);
            for (xd, xc) in d.states.iter().zip(&c.states) {
                for (a, b) in xd.iter().zip(xc) {
                    let e = (a - b).abs() / (1.0 + b.abs());
                    worst = worst.max(e);
                    assert!(e <= 1e-6, "seed {seed}: {xd:?} vs {xc:?}");
                }
            }
        }
    }
    eprintln!("controller, dense vs Clarabel: largest relative state difference {worst:e}");
}

#[test]
fn infeasible_states_get_the_max_margin_fallback() {
    // At v = 30 m/s and d = 0 the TTC barrier is far below zero for every θ: no force in U keeps
    // ḣ + γh ≥ 0 robustly. The fallback must brake fully (the input that maximises the worst-case margin).
    check_fallback(RobustController::new(AccKnownMass::default()).unwrap());
    check_fallback(RobustController::new(AccKnownMassAffine::default()).unwrap());
}

fn check_fallback<M: Model>(mut c: RobustController<M>) {
    let mut u = [0.0];
    let st = c.control(&[30.0, 0.0], &[1000.0], &mut u).unwrap();
    let ControlStatus::Fallback { worst_margin } = st else {
        panic!("expected a fallback, got {st:?}");
    };
    assert!(worst_margin < 0.0, "{worst_margin}");
    assert!((u[0] + U_MAX).abs() <= 1e-6 * U_MAX, "u = {u:?}");
    let names = c.describe_conflict();
    assert!(
        names.iter().any(|n| n.starts_with("barrier `ttc`"))
            && names.iter().any(|n| n == "lower bound of input `u`"),
        "{names:?}"
    );
    assert!(c.margin(0, &u).unwrap() < 0.0);
    // With Fallback::Fail the same step is a typed error that names the rows.
    c.set_fallback(Fallback::Fail).unwrap();
    match c.control(&[30.0, 0.0], &[1000.0], &mut u) {
        Err(FilterError::Infeasible { conflict }) => assert_eq!(conflict, names),
        other => panic!("expected Infeasible, got {other:?}"),
    }
    let msg = FilterError::Infeasible { conflict: names }.to_string();
    assert!(
        msg.contains("barrier `ttc`") && msg.contains("input `u`"),
        "{msg}"
    );
    // A feasible state afterwards is solved normally.
    assert_eq!(
        c.control(&[20.0, 60.0], &[0.0], &mut u).unwrap(),
        ControlStatus::Solved
    );
}

#[test]
fn bad_input_is_a_typed_error() {
    let mut c = RobustController::new(AccKnownMass::default()).unwrap();
    let mut u = [0.0];
    assert!(matches!(
        c.control(&[f64::NAN, 1.0], &[0.0], &mut u),
        Err(FilterError::NonFinite { .. })
    ));
    assert!(matches!(
        c.control(&[1.0], &[0.0], &mut u),
        Err(FilterError::Dimension(DimensionError { what: "x", .. }))
    ));
    assert!(matches!(
        c.control(&[10.0, 50.0], &[f64::INFINITY], &mut u),
        Err(FilterError::NonFinite { .. })
    ));
    assert!(matches!(
        c.set_cost(Cost::Constant(vec![1.0, 2.0])),
        Err(FilterError::Dimension(DimensionError { .. }))
    ));
    c.set_cost(Cost::Constant(vec![-1.0])).unwrap();
    assert!(matches!(
        c.control(&[10.0, 50.0], &[0.0], &mut u),
        Err(FilterError::RobustQp(
            rcbf::RobustQpError::NotPositiveDefinite
        ))
    ));
    c.set_cost(Cost::State(Box::new(|_x, h| h[0] = f64::NAN)))
        .unwrap();
    assert!(matches!(
        c.control(&[10.0, 50.0], &[0.0], &mut u),
        Err(FilterError::NonFinite { .. })
    ));
    c.set_cost(Cost::Identity).unwrap();
    assert!(c.set_clf_weight(0.0).is_err());
    assert!(c.set_clf_weight(f64::NAN).is_err());
    assert!(matches!(
        c.set_param_box(&[Interval::new(1.0, 0.0); 4]),
        Err(FilterError::InvalidBox { .. })
    ));
    let mut f = RobustController::without_clf(AccKnownMass::default()).unwrap();
    assert!(matches!(
        f.set_clf_weight(1.0),
        Err(FilterError::NoLyapunov)
    ));
    assert_eq!(
        c.control(&[10.0, 50.0], &[0.0], &mut u).unwrap(),
        ControlStatus::Solved
    );
}

rcbf::rcbf_model! {
    /// The known-mass ACC with the cost declared in the model: H = 2/m² (a constant) — and a state-dependent
    /// variant below.
    pub model AccWithCost {
        state v, d;
        input u in [-4855.95, 4855.95];
        param f0 in [0.05, 0.15];
        param f1 in [4.0, 6.0];
        param f2 in [0.2, 0.3];
        param vl in [10.0, 16.0], rate in [-0.5, 0.5];
        const m = 1650.0;
        const tc = 1.8;
        const vd = 24.0;
        const gamma = 1.0;

        f = [-(f0 + f1*v + f2*v^2)/m, vl - v];
        g = [[1/m], [0]];
        cost = [[2/m^2]];

        barrier ttc = d - tc*(v - vl), alpha(h) = gamma*h;
        lyapunov speed = (v - vd)^2, alpha(V) = 5*V;
    }

    /// H(x) = (1 + v²)/m²: a declared cost that depends on the state.
    pub model AccStateCost {
        state v, d;
        input u in [-4855.95, 4855.95];
        param f0 in [0.05, 0.15];
        param f1 in [4.0, 6.0];
        param f2 in [0.2, 0.3];
        param vl in [10.0, 16.0], rate in [-0.5, 0.5];
        const m = 1650.0;
        const tc = 1.8;
        const vd = 24.0;
        const gamma = 1.0;

        f = [-(f0 + f1*v + f2*v^2)/m, vl - v];
        g = [[1/m], [0]];
        cost = [[(1 + v^2)/m^2]];

        barrier ttc = d - tc*(v - vl), alpha(h) = gamma*h;
        lyapunov speed = (v - vd)^2, alpha(V) = 5*V;
    }
}

#[test]
fn declared_cost_is_used_by_default_and_matches_the_runtime_cost() {
    let mut declared = RobustController::new(AccWithCost::default()).unwrap();
    let mut h = [0.0];
    assert!(declared.model().cost(&[10.0, 5.0], &mut h));
    assert_eq!(h[0], 2.0 / (1650.0f64 * 1650.0));
    let mut constant = RobustController::new(AccKnownMass::default()).unwrap();
    constant
        .set_cost(Cost::Constant(vec![2.0 / (1650.0f64 * 1650.0)]))
        .unwrap();
    let mut state = RobustController::new(AccStateCost::default()).unwrap();
    let mut state_rt = RobustController::new(AccKnownMass::default()).unwrap();
    state_rt
        .set_cost(Cost::State(Box::new(|x, h| {
            h[0] = (1.0 + x[0] * x[0]) / (1650.0 * 1650.0)
        })))
        .unwrap();
    let mut rng = Rng::new(77);
    for _ in 0..200 {
        let v = rng.uniform(10.0, 20.0);
        let x = [v, 1.8 * (v - 10.0) + rng.uniform(6.0, 40.0)];
        let (mut a, mut b, mut c, mut d) = ([0.0], [0.0], [0.0], [0.0]);
        declared.control(&x, &[0.0], &mut a).unwrap();
        constant.control(&x, &[0.0], &mut b).unwrap();
        state.control(&x, &[0.0], &mut c).unwrap();
        state_rt.control(&x, &[0.0], &mut d).unwrap();
        assert_eq!(a, b, "x = {x:?}");
        assert_eq!(c, d, "x = {x:?}");
    }
    // A model without a declared cost cannot use Cost::Declared.
    assert!(matches!(
        constant.set_cost(Cost::Declared),
        Err(FilterError::NoCost)
    ));
}

#[test]
fn three_inputs_three_barriers_with_an_input_polytope() {
    // The shoulder exoskeleton: three damping inputs, three joint barriers, the CLF (23). The input set is the
    // box |br_i| <= 20 cut by a total-damping budget |br1| + |br2| + |br3| <= 30 (a polytope).
    let mut c = RobustController::new(rcbf_models::Shoulder::default()).unwrap();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for signs in 0..8u32 {
        let s: Vec<f64> = (0..3)
            .map(|k| if signs >> k & 1 == 1 { 1.0 } else { -1.0 })
            .collect();
        a.extend(&s);
        b.push(30.0);
    }
    for k in 0..3 {
        let mut e = [0.0; 3];
        e[k] = 1.0;
        a.extend(e);
        b.push(20.0);
        e[k] = -1.0;
        a.extend(e);
        b.push(20.0);
    }
    let budget = rcbf::Polytope::new(3, a, b).unwrap();
    c.set_input_polytope(budget.clone()).unwrap();
    let mut rng = Rng::new(5);
    let (mut solved, mut active) = (0, 0);
    for _ in 0..300 {
        let x: Vec<f64> = (0..6)
            .map(|k| {
                if k < 3 {
                    rng.uniform(-0.6, 0.6)
                } else {
                    rng.uniform(-1.5, 1.5)
                }
            })
            .collect();
        let mut u = [0.0; 3];
        match c.control(&x, &[0.0; 3], &mut u) {
            Ok(ControlStatus::Solved) => {
                solved += 1;
                assert!(
                    budget.contains(&u, 1e-9),
                    "u = {u:?} outside the input polytope"
                );
                for i in 0..3 {
                    assert!(
                        c.margin(i, &u).unwrap() >= -1e-9 * 20.0,
                        "barrier {i} at {x:?}"
                    );
                }
                if u.iter().map(|v| v.abs()).sum::<f64>() > 30.0 - 1e-6 {
                    active += 1;
                }
            }
            Ok(ControlStatus::Fallback { .. }) => {}
            Err(e) => panic!("{e}"),
        }
    }
    assert!(solved >= 250, "only {solved}/300 solved");
    assert!(active > 0, "the budget row was never active");
}

/// The campaign start of seed 272 (shoulder, variant τ_e = −0.11): joint 1 moving towards its limit with
/// h_1 = 0.03, joints 2 and 3 at rest, where the spring accelerates them at about 190 rad/s² and their rows
/// cannot be met. The max-margin fallback must then keep joint 1's row met while doing its best for the
/// others: the run stays in the true safe set. (The earlier fallback held every joint at the worst one's
/// level and let joint 1 reach h = −0.116 within 0.04 s.) θ* is held at the campaign run's values, then at
/// the worst case bh = 2 for every joint.
#[test]
fn shoulder_fallback_keeps_the_joints_that_can_be_saved() {
    let model = rcbf_models::Shoulder {
        taue: rcbf_models::paper::TAUE_VARIANT,
        ..Default::default()
    };
    let x0 = [
        0.6062244818717666,
        -0.863563281629264,
        -0.6626456251346506,
        2.696822938770633,
        0.0,
        0.0,
    ];
    for theta in [[2.2476, 3.8954, 3.0017], [2.0; 3]] {
        let mut c = RobustController::new(model.clone()).unwrap();
        c.set_clf_weight(1.0).unwrap();
        let cfg = SimConfig {
            control_period: 0.01,
            substeps: 10,
            duration: 2.0,
        };
        let traj = simulate(
            &model,
            &x0,
            |_t, th: &mut [f64]| th.copy_from_slice(&theta),
            |_t, x: &[f64], u: &mut [f64]| c.control(x, &[0.0; 3], u),
            &[20.0; 3],
            &cfg,
        )
        .unwrap();
        assert!(traj.fallbacks() > 0, "theta {theta:?}: no fallback step");
        assert_eq!(traj.failures(), 0, "theta {theta:?}");
        for i in 0..3 {
            assert!(
                traj.min_h(i) >= 0.0,
                "theta {theta:?}: joint {} reaches h = {}",
                i + 1,
                traj.min_h(i)
            );
        }
    }
}
