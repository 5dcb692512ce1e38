//! Fuzz targets for the safety filter, the CLF-CBF controller and the simulator, written as proptest properties
//! over the models of `rcbf_models` (AccKnownMass, AccKnownMassAffine, AccUnknownMass, Shoulder,
//! ShoulderAffine).
//!
//! Each case builds a [`RobustController`] (with or without the CLF row) or a [`SafetyFilter`] and runs a
//! sequence of calls on it: parameter, rate and input boxes (perturbed defaults, arbitrary, inverted, NaN,
//! infinite, wrong lengths), parameter polytopes, costs (`Cost::Identity`, `Cost::Constant` arbitrary,
//! including non positive definite and non-finite), CLF weights, fallbacks, solvers, bounding forms, control
//! steps at arbitrary states and references (plausible, huge, NaN, infinite, wrong lengths) and `margin` with
//! arbitrary arguments. Properties:
//! * no panic;
//! * every `Ok(ControlStatus::Solved)` has `u` inside the input box and `margin(i, u) >= -tol` for every
//!   barrier, where `tol` is twice the library's own `VERIFY_TOL` relative to the row's scale (MM rows: the
//!   terms of `min_G G u - rhs`; affine rows: the terms of the split (7) at the worst corner of the sets);
//! * every `Ok(ControlStatus::Fallback { worst_margin })` has `u` inside the input box and a finite margin.
//!
//! A second target runs [`simulate`] with arbitrary [`SimConfig`]s (non-positive, NaN, infinite and huge
//! periods and durations, zero and huge substep counts), initial states and fallbacks, with the controller in
//! the loop: it must return `Err` or `Ok`, never panic (the true parameter turns NaN after a budget of
//! evaluations, so that a configuration with billions of steps ends with an error instead of running for
//! ever).
//!
//! Number of cases per property: `PROPTEST_CASES` (defaults in the code, a few seconds in all in the dev
//! profile). Long run:
//!
//! ```sh
//! PROPTEST_CASES=1000000 cargo test --release -p rcbf --test fuzz
//! ```
//!
//! Failures are not persisted (`failure_persistence: None`); a failing case found by a long run is minimised by
//! proptest, printed, and belongs in a regression test below.

use std::cell::Cell;

use proptest::prelude::*;
use proptest::test_runner::Config;
use rcbf::solver::VERIFY_TOL;
use rcbf::{
    simulate, BoundForm, Bounding, ControlStatus, Cost, Fallback, FilterError, Interval, Model,
    Polytope, QpSolver, RobustController, SafetyFilter, SimConfig,
};
use rcbf_models::{AccKnownMass, AccKnownMassAffine, AccUnknownMass, Shoulder, ShoulderAffine};

fn config(default_cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default_cases);
    let mut c = Config {
        failure_persistence: None,
        // Every case solves QPs: bound the time spent minimising a failure.
        max_shrink_time: 120_000,
        ..Config::with_cases(cases)
    };
    // A fixed seed unless PROPTEST_RNG_SEED is set, so that the suite (and CI) is deterministic; a long run
    // sets its own seed.
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        c.rng_seed = proptest::test_runner::RngSeed::Fixed(0x5EED_F022);
    }
    c
}

// ---------------------------------------------------------------------------------------------------------
// Numbers and boxes.

const SPECIAL: [f64; 16] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    5e-324,
    f64::MIN_POSITIVE,
    f64::MAX,
    f64::MIN,
    1e300,
    -1e300,
    1e20,
    -1e20,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
    1e-300,
];

fn log_mag(e0: i32, e1: i32) -> impl Strategy<Value = f64> {
    (any::<bool>(), e0..e1, 1.0..10.0f64).prop_map(|(neg, e, m)| {
        let v = m * 10f64.powi(e);
        if neg {
            -v
        } else {
            v
        }
    })
}

fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        2 => prop::sample::select(&SPECIAL[..]),
        1 => any::<f64>(),
        1 => log_mag(-320, 309),
    ]
}

/// A value in `[lo, hi]` (stretched by half the width on both sides), or sometimes anything.
fn around(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    let w = (hi - lo).abs().max(1e-3);
    prop_oneof![
        20 => (lo - 0.5 * w)..(hi + 0.5 * w),
        2 => log_mag(-6, 7),
        1 => wild(),
    ]
}

/// A vector with entries `around` the given ranges, sometimes of the wrong length.
fn vec_around(ranges: Vec<(f64, f64)>) -> BoxedStrategy<Vec<f64>> {
    let n = ranges.len();
    let right = ranges
        .into_iter()
        .map(|(lo, hi)| around(lo, hi).boxed())
        .collect::<Vec<_>>();
    prop_oneof![
        40 => right,
        1 => prop::collection::vec(wild(), 0..n + 2),
    ]
    .boxed()
}

/// A perturbation of a default box: each interval stretched, shrunk or shifted; sometimes a point, an
/// inverted, NaN or infinite interval, or a box of the wrong length.
fn box_around(default: &[Interval]) -> BoxedStrategy<Vec<Interval>> {
    let n = default.len();
    let one = |iv: Interval| {
        let w = iv.width().max(1e-3 * (1.0 + iv.mag()));
        prop_oneof![
            12 => (-0.5..2.0f64, -0.5..2.0f64, -1.0..1.0f64).prop_map(move |(a, b, s)| {
                let (lo, hi) = (iv.lo - a * w + s * w, iv.hi + b * w + s * w);
                Interval::new(lo.min(hi), lo.max(hi))
            }),
            3 => Just(iv),
            1 => (-1.0..1.0f64).prop_map(move |s| Interval::point(iv.mid() + s * w)),
            1 => (wild(), wild()).prop_map(|(a, b)| Interval::new(a, b)),
        ]
    };
    let right = default.iter().map(|&iv| one(iv)).collect::<Vec<_>>();
    let wrong = prop::collection::vec(
        (-1.0..1.0f64, 0.0..1.0f64).prop_map(|(a, w)| Interval::new(a, a + w)),
        0..n + 2,
    );
    prop_oneof![30 => right, 1 => wrong].boxed()
}

/// A polytope `{A z <= b}` around a box: the box's rows scaled, plus cuts through its middle; or arbitrary rows.
fn polytope_around(default: &[Interval]) -> BoxedStrategy<(usize, Vec<f64>, Vec<f64>)> {
    let d = default.len();
    let def = default.to_vec();
    let built = (
        box_around(default),
        prop::collection::vec(0.5..2.0f64, 2 * d),
        prop::collection::vec((prop::collection::vec(-1.0..1.0f64, d), 0.0..1.0f64), 0..3),
    )
        .prop_map(move |(bx, sc, cuts)| {
            let bx = if bx.len() == d && bx.iter().all(|iv| iv.is_finite() && iv.lo <= iv.hi) {
                bx
            } else {
                def.clone()
            };
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for j in 0..d {
                for (k, sign) in [(j, 1.0), (d + j, -1.0)] {
                    let mut row = vec![0.0; d];
                    row[j] = sign * sc[k];
                    a.extend_from_slice(&row);
                    b.push(sc[k] * if sign > 0.0 { bx[j].hi } else { -bx[j].lo });
                }
            }
            for (nrm, off) in cuts {
                let (v, r): (f64, f64) = nrm.iter().zip(&bx).fold((0.0, 0.0), |(v, r), (x, iv)| {
                    (v + x * iv.mid(), r + (x * iv.width()).abs())
                });
                a.extend_from_slice(&nrm);
                b.push(v + off * r);
            }
            (d, a, b)
        });
    let free = (
        prop::collection::vec(prop_oneof![4 => -2.0..2.0f64, 1 => wild()], d * 3),
        prop::collection::vec(prop_oneof![4 => -20.0..20.0f64, 1 => wild()], 3),
    )
        .prop_map(move |(a, b)| (d, a, b));
    prop_oneof![6 => built, 1 => free, 1 => (0usize..6).prop_map(|k| (k, vec![1.0; k], vec![1.0]))]
        .boxed()
}

fn cost(m: usize) -> BoxedStrategy<CostSpec> {
    let pd = (
        prop::collection::vec(-1.0..1.0f64, m * m),
        prop_oneof![1e-9..1e-6f64, 1e-3..1.0f64],
        log_mag(-9, 3),
    )
        .prop_map(move |(b, eps, mag)| {
            let mut h = vec![0.0; m * m];
            for i in 0..m {
                for k in 0..m {
                    let v: f64 = (0..m).map(|l| b[i * m + l] * b[k * m + l]).sum();
                    h[i * m + k] = mag.abs() * (v + if i == k { eps } else { 0.0 });
                }
            }
            CostSpec::Constant(h)
        });
    prop_oneof![
        2 => Just(CostSpec::Identity),
        6 => pd,
        2 => prop::collection::vec(prop_oneof![4 => -10.0..10.0f64, 1 => wild()], m * m)
            .prop_map(CostSpec::Constant),
        1 => prop::collection::vec(-1.0..1.0f64, 0..m * m + 2).prop_map(CostSpec::Constant),
    ]
    .boxed()
}

// ---------------------------------------------------------------------------------------------------------
// Calls.

#[derive(Clone, Debug)]
enum CostSpec {
    Identity,
    Constant(Vec<f64>),
}

#[derive(Clone, Debug)]
enum Op {
    ParamBox(Vec<Interval>),
    RateBox(Vec<Interval>),
    InputBox(Vec<Interval>),
    ParamPolytope(usize, Vec<f64>, Vec<f64>),
    RatePolytope(usize, Vec<f64>, Vec<f64>),
    Cost(CostSpec),
    ClfWeight(f64),
    Fallback(bool),
    Solver(QpSolver),
    Bounding(usize, BoundForm, bool),
    Control(Vec<f64>, Vec<f64>),
    Margin(usize, Vec<f64>),
}

/// What a model looks like to the strategies.
#[derive(Clone, Debug)]
struct Shape {
    n_barrier: usize,
    params: Vec<Interval>,
    rates: Vec<Interval>,
    inputs: Vec<Interval>,
    /// Plausible ranges of the states.
    states: Vec<(f64, f64)>,
}

fn shape<M: Model>(model: &M, states: Vec<(f64, f64)>) -> Shape {
    Shape {
        n_barrier: model.n_barrier(),
        params: model.default_param_box().to_vec(),
        rates: model.default_rate_box().to_vec(),
        inputs: model.default_input_box().to_vec(),
        states,
    }
}

fn op(sh: &Shape) -> BoxedStrategy<Op> {
    let inputs: Vec<(f64, f64)> = sh.inputs.iter().map(|iv| (iv.lo, iv.hi)).collect();
    let nb = sh.n_barrier;
    prop_oneof![
        2 => box_around(&sh.params).prop_map(Op::ParamBox),
        2 => box_around(&sh.rates).prop_map(Op::RateBox),
        2 => box_around(&sh.inputs).prop_map(Op::InputBox),
        1 => polytope_around(&sh.params).prop_map(|(d, a, b)| Op::ParamPolytope(d, a, b)),
        1 => polytope_around(&sh.rates).prop_map(|(d, a, b)| Op::RatePolytope(d, a, b)),
        2 => cost(sh.inputs.len()).prop_map(Op::Cost),
        1 => prop_oneof![4 => log_mag(-4, 4).prop_map(f64::abs), 1 => wild()].prop_map(Op::ClfWeight),
        1 => any::<bool>().prop_map(Op::Fallback),
        1 => prop::sample::select(vec![QpSolver::Auto, QpSolver::Dense, QpSolver::Clarabel])
            .prop_map(Op::Solver),
        1 => (
            0..nb + 1,
            prop::sample::select(vec![
                BoundForm::Natural,
                BoundForm::Remainder,
                BoundForm::Centered,
                BoundForm::Mixed,
                BoundForm::Default,
                BoundForm::Tightest,
            ]),
            any::<bool>(),
        )
            .prop_map(|(i, f, j)| Op::Bounding(i, f, j)),
        12 => (vec_around(sh.states.clone()), vec_around(inputs.clone()))
            .prop_map(|(x, r)| Op::Control(x, r)),
        1 => (0..nb + 2, vec_around(inputs)).prop_map(|(i, u)| Op::Margin(i, u)),
    ]
    .boxed()
}

/// The object under test: the controller with or without its CLF row, or the safety filter.
enum Target<M: Model> {
    Controller(RobustController<M>),
    Filter(SafetyFilter<M>),
}

impl<M: Model> Target<M> {
    fn ctrl(&self) -> &RobustController<M> {
        match self {
            Target::Controller(c) => c,
            Target::Filter(f) => f.controller(),
        }
    }

    fn margin(&self, i: usize, u: &[f64]) -> Result<f64, FilterError> {
        match self {
            Target::Controller(c) => c.margin(i, u),
            Target::Filter(f) => f.margin(i, u),
        }
    }

    /// Applies one call; returns the control status of a control step.
    fn apply(&mut self, op: &Op, u: &mut [f64]) -> Option<Result<ControlStatus, FilterError>> {
        let poly = |d: usize, a: &[f64], b: &[f64]| Polytope::new(d, a.to_vec(), b.to_vec());
        match (self, op) {
            (Target::Controller(c), Op::ParamBox(b)) => drop(c.set_param_box(b)),
            (Target::Filter(f), Op::ParamBox(b)) => drop(f.set_param_box(b)),
            (Target::Controller(c), Op::RateBox(b)) => drop(c.set_rate_box(b)),
            (Target::Filter(f), Op::RateBox(b)) => drop(f.set_rate_box(b)),
            (Target::Controller(c), Op::InputBox(b)) => drop(c.set_input_box(b)),
            (Target::Filter(f), Op::InputBox(b)) => drop(f.set_input_box(b)),
            (t, Op::ParamPolytope(d, a, b)) => {
                if let Ok(p) = poly(*d, a, b) {
                    match t {
                        Target::Controller(c) => drop(c.set_param_polytope(p)),
                        Target::Filter(f) => drop(f.set_param_polytope(p)),
                    }
                }
            }
            (t, Op::RatePolytope(d, a, b)) => {
                if let Ok(p) = poly(*d, a, b) {
                    match t {
                        Target::Controller(c) => drop(c.set_rate_polytope(p)),
                        Target::Filter(f) => drop(f.set_rate_polytope(p)),
                    }
                }
            }
            (Target::Controller(c), Op::Cost(cs)) => drop(c.set_cost(match cs {
                CostSpec::Identity => Cost::Identity,
                CostSpec::Constant(h) => Cost::Constant(h.clone()),
            })),
            (Target::Controller(c), Op::ClfWeight(p)) => drop(c.set_clf_weight(*p)),
            (Target::Filter(_), Op::Cost(_) | Op::ClfWeight(_)) => {}
            (Target::Controller(c), Op::Fallback(fail)) => drop(c.set_fallback(fallback(*fail))),
            (Target::Filter(f), Op::Fallback(fail)) => drop(f.set_fallback(fallback(*fail))),
            (Target::Controller(c), Op::Solver(s)) => drop(c.set_solver(*s)),
            (Target::Filter(f), Op::Solver(s)) => drop(f.set_solver(*s)),
            (Target::Controller(c), Op::Bounding(i, form, joint)) => drop(c.set_bounding(
                *i,
                Bounding {
                    form: *form,
                    joint: *joint,
                },
            )),
            (Target::Filter(f), Op::Bounding(i, form, joint)) => drop(f.set_bounding(
                *i,
                Bounding {
                    form: *form,
                    joint: *joint,
                },
            )),
            (Target::Controller(c), Op::Control(x, r)) => return Some(c.control(x, r, u)),
            (Target::Filter(f), Op::Control(x, r)) => return Some(f.filter(x, r, u)),
            (t, Op::Margin(i, v)) => drop(t.margin(*i, v)),
        }
        None
    }
}

fn fallback(fail: bool) -> Fallback {
    if fail {
        Fallback::Fail
    } else {
        Fallback::MaxMargin
    }
}

/// `u` lies in the controller's input box.
fn in_box(ctrl_box: &[Interval], u: &[f64]) -> bool {
    u.len() == ctrl_box.len()
        && u.iter()
            .zip(ctrl_box)
            .all(|(v, iv)| v.is_finite() && iv.lo <= *v && *v <= iv.hi)
}

/// The scale of barrier `i`'s margin at `u` (the sum of the absolute values of its terms).
fn margin_scale<M: Model>(c: &RobustController<M>, i: usize, u: &[f64]) -> f64 {
    if c.method(i) == rcbf::BarrierMethod::Affine {
        let r = c.affine_row(i);
        let m = u.len();
        let mut s = r.sigma.abs();
        for (k, iv) in c.param_set().bounding_box().iter().enumerate() {
            let ck = r.phi[k].abs() + (0..m).map(|j| (r.rho[k * m + j] * u[j]).abs()).sum::<f64>();
            s += ck * iv.mag();
        }
        for (k, iv) in c.rate_set().bounding_box().iter().enumerate() {
            s += r.psi[k].abs() * iv.mag();
        }
        s += r.tau.iter().zip(u).map(|(t, u)| (t * u).abs()).sum::<f64>();
        s.max(1.0)
    } else {
        let r = c.mm_row(i);
        let mag: f64 = (0..u.len())
            .map(|j| (r.g_lo[j] * u[j]).abs().max((r.g_hi[j] * u[j]).abs()))
            .sum();
        1f64.max(r.rhs.abs()).max(mag)
    }
}

fn check_step<M: Model>(
    t: &Target<M>,
    res: &Result<ControlStatus, FilterError>,
    u: &[f64],
) -> Result<(), TestCaseError> {
    let c = t.ctrl();
    let ibox = c.input_box();
    match res {
        Ok(ControlStatus::Solved) => {
            prop_assert!(
                in_box(ibox, u),
                "Solved with u = {u:?} outside the input box {ibox:?}"
            );
            let delta = c.delta();
            prop_assert!(delta >= 0.0, "delta = {delta:e}");
            for i in 0..c.model().n_barrier() {
                let m = t.margin(i, u);
                let Ok(m) = m else {
                    return Err(TestCaseError::fail(format!(
                        "margin({i}, {u:?}) failed after a solved step: {m:?}"
                    )));
                };
                let scale = margin_scale(c, i, u);
                let tol = 2.0 * VERIFY_TOL * scale;
                prop_assert!(
                    m >= -tol,
                    "Solved but barrier {i} has margin {m:e} (tol {tol:e}) at u = {u:?}; row {:?} / {:?}",
                    c.mm_row(i),
                    c.affine_row(i)
                );
            }
        }
        Ok(ControlStatus::Fallback { worst_margin }) => {
            prop_assert!(
                in_box(ibox, u),
                "Fallback with u = {u:?} outside the input box {ibox:?}"
            );
            prop_assert!(
                worst_margin.is_finite(),
                "Fallback with worst margin {worst_margin:e}"
            );
        }
        Err(e) => {
            let _ = e.to_string();
            let _ = c.describe_conflict();
        }
    }
    Ok(())
}

/// Builds the target (`kind` 0: controller with its CLF row, 1: without, 2: safety filter) and runs the calls.
fn run<M: Model + Clone>(model: &M, kind: u8, ops: &[Op]) -> Result<(), TestCaseError> {
    let mut t = match kind {
        0 => Target::Controller(RobustController::new(model.clone()).expect("default controller")),
        1 => Target::Controller(
            RobustController::without_clf(model.clone()).expect("default controller"),
        ),
        _ => Target::Filter(SafetyFilter::new(model.clone()).expect("default filter")),
    };
    let m = model.n_input();
    for op in ops {
        let mut u = vec![0.0; m];
        if let Some(res) = t.apply(op, &mut u) {
            check_step(&t, &res, &u)?;
        }
        let c = t.ctrl();
        let _ = (
            c.last_status(),
            c.conflict(),
            c.param_box(),
            c.rate_box(),
            c.last_solver(),
        );
    }
    Ok(())
}

fn ops(sh: Shape) -> impl Strategy<Value = (u8, Vec<Op>)> {
    (0u8..3, prop::collection::vec(op(&sh), 1..12))
}

fn acc_states() -> Vec<(f64, f64)> {
    vec![(0.0, 35.0), (0.0, 120.0)]
}

fn shoulder_states() -> Vec<(f64, f64)> {
    let mut s = vec![(-1.2, 1.2); 3];
    s.extend([(-3.0, 3.0); 3]);
    s
}

// ---------------------------------------------------------------------------------------------------------
// Simulation.

#[derive(Clone, Debug)]
struct SimCase {
    cfg: SimConfig,
    x0: Vec<f64>,
    fallback: Vec<f64>,
    /// Reference of the controller; `None`: the controller closure fails (returns an error).
    reference: Option<Vec<f64>>,
    /// The true parameter: the box midpoint moved by this fraction of the width (NaN-free), or `None`: NaN.
    theta: Option<f64>,
    budget: usize,
}

fn sim_case() -> impl Strategy<Value = SimCase> {
    let period = prop_oneof![
        6 => 1e-3..0.05f64,
        2 => log_mag(-8, 2).prop_map(f64::abs),
        1 => Just(0.0),
        1 => -1.0..0.0f64,
        2 => wild(),
    ];
    let substeps = prop_oneof![
        6 => 1usize..5,
        1 => Just(0usize),
        1 => Just(usize::MAX),
        1 => 1000usize..100_000,
    ];
    let duration = prop_oneof![
        6 => 0.0..0.3f64,
        2 => log_mag(-8, 8).prop_map(f64::abs),
        1 => -1.0..0.0f64,
        2 => wild(),
    ];
    let acc = acc_states();
    (
        (period, substeps, duration),
        vec_around(acc.clone()),
        vec_around(vec![(-4855.95, 4855.95)]),
        prop_oneof![6 => vec_around(vec![(-4855.95, 4855.95)]).prop_map(Some), 1 => Just(None)],
        prop_oneof![6 => (-0.5..0.5f64).prop_map(Some), 1 => Just(None)],
        prop_oneof![4 => 1usize..400, 1 => 400usize..4000],
    )
        .prop_map(
            |((control_period, substeps, duration), x0, fallback, reference, theta, budget)| {
                SimCase {
                    cfg: SimConfig {
                        control_period,
                        substeps,
                        duration,
                    },
                    x0,
                    fallback,
                    reference,
                    theta,
                    budget,
                }
            },
        )
}

fn sim_target(case: &SimCase) -> Result<(), TestCaseError> {
    let model = AccKnownMass::default();
    let mut ctrl = RobustController::new(model.clone()).expect("default controller");
    let params = model.default_param_box().to_vec();
    let calls = Cell::new(0usize);
    let res = simulate(
        &model,
        &case.x0,
        |_t, th: &mut [f64]| {
            calls.set(calls.get() + 1);
            for (v, iv) in th.iter_mut().zip(&params) {
                *v = match case.theta {
                    // The budget: after it, a NaN parameter ends the run with an error.
                    Some(f) if calls.get() <= case.budget => iv.mid() + f * iv.width(),
                    _ => f64::NAN,
                };
            }
        },
        |_t, x: &[f64], u: &mut [f64]| match &case.reference {
            Some(r) => ctrl.control(x, r, u),
            None => Err(FilterError::NoLyapunov),
        },
        &case.fallback,
        &case.cfg,
    );
    if let Ok(traj) = res {
        let cfg = &case.cfg;
        prop_assert!(
            cfg.control_period > 0.0 && cfg.duration > 0.0 && cfg.substeps > 0,
            "Ok for the invalid configuration {cfg:?}"
        );
        prop_assert!(!traj.records.is_empty(), "Ok without a record");
        for w in traj.records.windows(2) {
            prop_assert!(w[0].t < w[1].t);
        }
        for r in &traj.records {
            prop_assert!(r.t < cfg.duration);
            prop_assert!(r.x.iter().chain(&r.u).chain(&r.h).all(|v| v.is_finite()));
            for (i, h) in r.h.iter().enumerate() {
                prop_assert!(traj.min_h(i) <= *h);
            }
        }
        let mut csv = Vec::new();
        prop_assert!(traj.write_csv(&mut csv).is_ok());
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(300))]

    #[test]
    fn fuzz_acc_known_mass((kind, ops) in ops(shape(&AccKnownMass::default(), acc_states()))) {
        run(&AccKnownMass::default(), kind, &ops)?;
    }

    #[test]
    fn fuzz_acc_known_mass_affine(
        (kind, ops) in ops(shape(&AccKnownMassAffine::default(), acc_states()))
    ) {
        run(&AccKnownMassAffine::default(), kind, &ops)?;
    }

    #[test]
    fn fuzz_acc_unknown_mass((kind, ops) in ops(shape(&AccUnknownMass::default(), acc_states()))) {
        run(&AccUnknownMass::default(), kind, &ops)?;
    }

    #[test]
    fn fuzz_shoulder((kind, ops) in ops(shape(&Shoulder::default(), shoulder_states()))) {
        run(&Shoulder::default(), kind, &ops)?;
    }

    #[test]
    fn fuzz_shoulder_affine((kind, ops) in ops(shape(&ShoulderAffine::default(), shoulder_states()))) {
        run(&ShoulderAffine::default(), kind, &ops)?;
    }

    #[test]
    fn fuzz_simulate(case in sim_case()) {
        sim_target(&case)?;
    }
}
