//! Reliability campaign (issue "Reliability", item "Campaign"): for every model and method, many random
//! true-parameter trajectories θ*(t) inside Θ with θ̇* inside Θ_d — constant, constant at box corners, sines at
//! the rate bound, bang-bang at the rate bound switching at random times, piecewise-constant rates — from random
//! initial states inside the robust safe set where the robust rows can be met
//! (`rcbf_models::campaign` documents the draws), in parallel.
//!
//! Per model and method it prints the runs, the runs whose min over t of h(x(t), θ*(t)) (every RK4 sub-step,
//! `Trajectory::min_h`) is below 0 and below −ε (the sampled-data tolerance ε = L T / γ where derived: the ACC
//! models), the worst margin and its seed, QP failures (steps and runs) and fallback steps, and writes
//! `results/campaign.csv` (one row per run) and `results/campaign.md` (the table).
//!
//! Models × methods:
//! - `AccKnownMass` / `AccKnownMassAffine`: the QP (17) ([`RobustController`], H = 1/m², p = 1, reference 0)
//!   with rCLF-MM + rCBF-MM and with rCLF-L + rCBF-L; the safety filter (10) around the cruise controller with
//!   rCBF-MM and rCBF-L; the baselines aCBF, RaCBF and nominal CBF, each with the nominal initial estimate and
//!   with a random admissible one (in Θ, with h(x0, θ̂0) > 0 so that the gain bound exists), and the oracle CBF.
//! - `AccUnknownMass` (MM) / `AccUnknownMassAffine` (L): the QP (17), H = 1/1650², p = 1.
//! - `Shoulder` (MM) / `ShoulderAffine` (L): the QP (17), H = I, p = 1, reference 0; with the paper's literal
//!   data (τ_e = 0.11: the rest point 1.0022 lies outside the safe set, no guarantee claimed) and with the
//!   variant τ_e = −0.11 (rest point 0.9978 < φ_max).
//!
//! Run: `cargo run --release --example campaign` (all runs), or
//! `cargo run --release --example campaign -- --runs 100` (fewer per model and method), or
//! `cargo run --release --example campaign -- --one <model> <method> <seed>` to replay one run and write its
//! trajectory to `results/campaign_run.csv` (model and method as in the CSV). `--fallback-fail` (with either)
//! is an experiment: the robust controllers fail on an infeasible step and the simulator's fallback applies
//! (full braking; full damping on every joint) instead of the max-margin input; it writes
//! `results/campaign_fallback_fail.{csv,md}`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use rcbf::{
    simulate, Cost, Fallback, Model, RobustController, SafetyFilter, SimConfig, StepStatus,
};
use rcbf_models::baselines::{
    Acbf, NominalCbf, OracleCbf, Racbf, DEFAULT_SATURATION, NOMINAL_THETA,
};
use rcbf_models::campaign::{
    acc_known_epsilon, acc_start, acc_unknown_epsilon, rows_met, shoulder_start, Kind, Probe,
    ThetaPath,
};
use rcbf_models::rng::Rng;
use rcbf_models::scenario::Scenario;
use rcbf_models::{
    AccKnownMass, AccKnownMassAffine, AccUnknownMass, AccUnknownMassAffine, CruiseController,
    Shoulder, ShoulderAffine,
};

const PERIOD: f64 = 0.01;
const ACC_DURATION: f64 = 25.0;
const ACC_SUBSTEPS: usize = 4;
const SHOULDER_DURATION: f64 = 8.0;
const SHOULDER_SUBSTEPS: usize = 10;
const U_MAX: f64 = 4855.95;
/// Speeds over which ε of the ACC models is derived.
const V_EPS: f64 = 30.0;
/// The τ_e of the shoulder variant.
const TAUE_VARIANT: f64 = -0.11;

/// `--fallback-fail`: the robust controllers use [`Fallback::Fail`], so that on an infeasible step the
/// simulator's fallback applies (full braking for the ACC, full damping br = 20 on every joint for the
/// shoulder) instead of the default [`Fallback::MaxMargin`] input. An experiment, not the default.
static FALLBACK_FAIL: AtomicBool = AtomicBool::new(false);

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Family {
    AccKnown,
    AccUnknown,
    ShoulderVariant,
    ShoulderLiteral,
}

impl Family {
    const ALL: [Family; 4] = [
        Family::AccKnown,
        Family::AccUnknown,
        Family::ShoulderVariant,
        Family::ShoulderLiteral,
    ];

    fn id(self) -> &'static str {
        match self {
            Family::AccKnown => "acc-known",
            Family::AccUnknown => "acc-unknown",
            Family::ShoulderVariant => "shoulder-variant",
            Family::ShoulderLiteral => "shoulder-literal",
        }
    }

    fn label(self) -> &'static str {
        match self {
            Family::AccKnown => "ACC, known mass",
            Family::AccUnknown => "ACC, unknown mass",
            Family::ShoulderVariant => "Shoulder, variant τe = −0.11 (guarantee claimed)",
            Family::ShoulderLiteral => "Shoulder, paper's literal data τe = 0.11 (no guarantee)",
        }
    }

    /// Seed stream of the family's draws (both shoulder data sets share one: paired starts).
    fn tag(self) -> u64 {
        match self {
            Family::AccKnown => 1,
            Family::AccUnknown => 2,
            Family::ShoulderVariant | Family::ShoulderLiteral => 3,
        }
    }

    fn methods(self) -> Vec<Method> {
        match self {
            Family::AccKnown => vec![
                Method::QpMm,
                Method::QpL,
                Method::FilterMm,
                Method::FilterL,
                Method::Acbf(Guess::Nominal),
                Method::Acbf(Guess::Random),
                Method::Racbf(Guess::Nominal),
                Method::Racbf(Guess::Random),
                Method::Nominal(Guess::Nominal),
                Method::Nominal(Guess::Random),
                Method::Oracle,
            ],
            _ => vec![Method::QpMm, Method::QpL],
        }
    }

    fn epsilon(self) -> Option<f64> {
        match self {
            Family::AccKnown => {
                let m = AccKnownMass::default();
                Some(acc_known_epsilon(m.m, m.tc, m.gamma, PERIOD, V_EPS))
            }
            Family::AccUnknown => {
                let m = AccUnknownMass::default();
                Some(acc_unknown_epsilon(m.tc, m.gamma, PERIOD, V_EPS))
            }
            // h is discontinuous at w_i = 0 (sign(w_i)): no Lipschitz bound across the jump, no ε derived.
            _ => None,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Guess {
    Nominal,
    Random,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Method {
    QpMm,
    QpL,
    FilterMm,
    FilterL,
    Acbf(Guess),
    Racbf(Guess),
    Nominal(Guess),
    Oracle,
}

impl Method {
    fn robust(self) -> bool {
        matches!(
            self,
            Method::QpMm | Method::QpL | Method::FilterMm | Method::FilterL
        )
    }

    fn id(self) -> String {
        let g = |g: Guess| match g {
            Guess::Nominal => "nominal-guess",
            Guess::Random => "random-guess",
        };
        match self {
            Method::QpMm => "qp17-mm".into(),
            Method::QpL => "qp17-l".into(),
            Method::FilterMm => "filter-mm".into(),
            Method::FilterL => "filter-l".into(),
            Method::Acbf(x) => format!("acbf-{}", g(x)),
            Method::Racbf(x) => format!("racbf-{}", g(x)),
            Method::Nominal(x) => format!("nominal-cbf-{}", g(x)),
            Method::Oracle => "oracle-cbf".into(),
        }
    }

    fn label(self, family: Family) -> String {
        let acc = family == Family::AccKnown;
        let g = |g: Guess| match g {
            Guess::Nominal => "θ̂0 nominal",
            Guess::Random => "θ̂0 random",
        };
        match self {
            Method::QpMm if acc => "QP (17) rCLF-MM + rCBF-MM, `AccKnownMass`".into(),
            Method::QpL if acc => "QP (17) rCLF-L + rCBF-L, `AccKnownMassAffine`".into(),
            Method::QpMm if family == Family::AccUnknown => {
                "QP (17) rCLF-MM + rCBF-MM, `AccUnknownMass`".into()
            }
            Method::QpL if family == Family::AccUnknown => {
                "QP (17) rCLF-L + rCBF-L, `AccUnknownMassAffine`".into()
            }
            Method::QpMm => "QP (17) rCLF-MM + rCBF-MM, `Shoulder`".into(),
            Method::QpL => "QP (17) rCLF-L + rCBF-L, `ShoulderAffine`".into(),
            Method::FilterMm => "filter (10) rCBF-MM + cruise, `AccKnownMass`".into(),
            Method::FilterL => "filter (10) rCBF-L + cruise, `AccKnownMassAffine`".into(),
            Method::Acbf(x) => format!("aCBF (Taylor & Ames), {}", g(x)),
            Method::Racbf(x) => format!("RaCBF (Lopez et al.), {}", g(x)),
            Method::Nominal(x) => format!("nominal CBF, {}", g(x)),
            Method::Oracle => "oracle CBF (knows θ*, θ̇*)".into(),
        }
    }
}

fn parse_family(s: &str) -> Option<Family> {
    Family::ALL.into_iter().find(|f| f.id() == s)
}

fn parse_method(f: Family, s: &str) -> Option<Method> {
    f.methods().into_iter().find(|m| m.id() == s)
}

/// What a run starts from: θ*(t), x0 and a random admissible initial estimate for the baselines.
struct Setup {
    path: ThetaPath,
    x0: Vec<f64>,
    /// h_rob(x0) for the ACC (min over Θ of h), min_i h_i(x0) for the shoulder.
    h0: f64,
    guess: [f64; 4],
}

fn shoulder_model(family: Family) -> Shoulder {
    let mut m = Shoulder::default();
    if family == Family::ShoulderVariant {
        m.taue = TAUE_VARIANT;
    }
    m
}

fn shoulder_affine(family: Family) -> ShoulderAffine {
    let mut m = ShoulderAffine::default();
    if family == Family::ShoulderVariant {
        m.taue = TAUE_VARIANT;
    }
    m
}

/// The run's draws. The MM and L models of a family share the rng stream (same seed: same kind, the same
/// relative positions in Θ, the same x0), so their runs are paired. `affine` picks the L model's boxes.
fn setup(family: Family, seed: u64, affine: bool) -> Setup {
    let mut rng = Rng::new(seed.wrapping_mul(0x1000_0000_01B3) ^ (family.tag() << 56));
    let kind = Kind::of_seed(seed);
    match family {
        Family::AccKnown => {
            let m = AccKnownMass::default();
            let path = ThetaPath::random(
                &mut rng,
                m.default_param_box(),
                m.default_rate_box(),
                kind,
                ACC_DURATION,
            );
            let mut fm = SafetyFilter::new(m.clone()).expect("valid boxes");
            let mut fl = SafetyFilter::new(AccKnownMassAffine::default()).expect("valid boxes");
            let (x0, h0) = acc_start(&mut rng, m.tc, |x| {
                rows_met(&mut fm, x, &[-U_MAX]) && rows_met(&mut fl, x, &[-U_MAX])
            });
            // A random admissible initial estimate: in Θ and h(x0, θ̂0) > 0 (the gain bounds need it).
            let b = m.default_param_box();
            let guess = loop {
                let g = [0, 1, 2, 3].map(|i| rng.uniform(b[i].lo, b[i].hi));
                if m.barrier(0, &x0, &g) > 0.0 {
                    break g;
                }
            };
            Setup {
                path,
                x0: x0.to_vec(),
                h0,
                guess,
            }
        }
        Family::AccUnknown => {
            let (mm, l) = (AccUnknownMass::default(), AccUnknownMassAffine::default());
            let (tb, rb) = if affine {
                (l.default_param_box(), l.default_rate_box())
            } else {
                (mm.default_param_box(), mm.default_rate_box())
            };
            let path = ThetaPath::random(&mut rng, tb, rb, kind, ACC_DURATION);
            let mut fm = SafetyFilter::new(mm.clone()).expect("valid boxes");
            let mut fl = SafetyFilter::new(l).expect("valid boxes");
            let (x0, h0) = acc_start(&mut rng, mm.tc, |x| {
                rows_met(&mut fm, x, &[-U_MAX]) && rows_met(&mut fl, x, &[-U_MAX])
            });
            Setup {
                path,
                x0: x0.to_vec(),
                h0,
                guess: [0.0; 4],
            }
        }
        Family::ShoulderVariant | Family::ShoulderLiteral => {
            let (mm, l) = (shoulder_model(family), shoulder_affine(family));
            let path = ThetaPath::random(
                &mut rng,
                mm.default_param_box(),
                mm.default_rate_box(),
                kind,
                SHOULDER_DURATION,
            );
            let mut fm = SafetyFilter::new(mm.clone()).expect("valid boxes");
            let mut fl = SafetyFilter::new(l).expect("valid boxes");
            let best = [20.0; 3];
            let (x0, _) = shoulder_start(&mut rng, &mm, mm.phimax, |x| {
                rows_met(&mut fm, x, &best) && rows_met(&mut fl, x, &best)
            });
            let h0 = (0..3)
                .map(|i| mm.barrier(i, &x0, &[3.0; 3]))
                .fold(f64::INFINITY, f64::min);
            Setup {
                path,
                x0: x0.to_vec(),
                h0,
                guess: [0.0; 4],
            }
        }
    }
}

#[derive(Clone, Debug)]
struct Outcome {
    family: Family,
    method: Method,
    seed: u64,
    kind: Kind,
    min_h: f64,
    argmin_t: f64,
    argmin_barrier: String,
    /// min h before the first control step whose rows were not met (fallback or failure): the part of the
    /// run the guarantee covers.
    clean_min_h: f64,
    /// The time of that first step (infinite if every step was solved).
    clean_until: f64,
    steps: usize,
    failures: usize,
    fallbacks: usize,
    /// The range of v (ACC) at the control instants, for the validity of ε.
    v_range: (f64, f64),
    x0: Vec<f64>,
    h0: f64,
    theta_hat0: Option<[f64; 4]>,
    error: Option<String>,
}

/// Simulates `true_model` under `controller` from the setup, recording min h and its time with a [`Probe`].
fn run_loop<M, C, S, E>(
    (family, method, seed): (Family, Method, u64),
    s: &Setup,
    true_model: &M,
    controller: C,
    (fallback, cfg): (&[f64], &SimConfig),
    theta_hat0: Option<[f64; 4]>,
    save: Option<&str>,
) -> Outcome
where
    M: Model,
    C: FnMut(f64, &[f64], &mut [f64]) -> Result<S, E>,
    S: Into<StepStatus>,
    E: std::fmt::Display,
{
    let mut controller = controller;
    let probe = Probe::new(true_model);
    let result = simulate(
        &probe,
        &s.x0,
        |t, th: &mut [f64]| {
            probe.set_time(t);
            s.path.theta(t, th)
        },
        |t, x: &[f64], u: &mut [f64]| {
            let r = controller(t, x, u).map(Into::<StepStatus>::into);
            if !matches!(r, Ok(StepStatus::Ok)) || u.iter().any(|v| !v.is_finite()) {
                probe.end_clean(t);
            }
            r
        },
        fallback,
        cfg,
    );
    let mut o = Outcome {
        family,
        method,
        seed,
        kind: s.path.kind,
        min_h: f64::NEG_INFINITY,
        argmin_t: f64::NAN,
        argmin_barrier: String::new(),
        clean_min_h: f64::NEG_INFINITY,
        clean_until: f64::NAN,
        steps: 0,
        failures: 0,
        fallbacks: 0,
        v_range: (f64::NAN, f64::NAN),
        x0: s.x0.clone(),
        h0: s.h0,
        theta_hat0,
        error: None,
    };
    match result {
        Ok(traj) => {
            let (h, t, i) = probe.minimum();
            let traj_min = (0..traj.min_h.len())
                .map(|b| traj.min_h(b))
                .fold(f64::INFINITY, f64::min);
            assert_eq!(h, traj_min, "the probe missed an evaluation");
            o.min_h = h;
            o.argmin_t = t;
            o.argmin_barrier = traj.barrier_names[i].clone();
            o.clean_min_h = probe.clean_minimum();
            o.clean_until = probe.clean_until();
            o.steps = traj.records.len();
            o.failures = traj.failures();
            o.fallbacks = traj.fallbacks();
            o.v_range = traj
                .records
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
                    (a.min(r.x[0]), b.max(r.x[0]))
                });
            if let Some(path) = save {
                traj.save_csv(path).expect("write the run's CSV");
            }
        }
        Err(e) => o.error = Some(e.to_string()),
    }
    o
}

/// A baseline controller as the simulator calls it.
type BaselineFn<'a> = dyn FnMut(f64, &[f64], &mut [f64]) -> Result<(), String> + 'a;

fn run(family: Family, method: Method, seed: u64, save: Option<&str>) -> Outcome {
    let affine = matches!(method, Method::QpL | Method::FilterL);
    let s = setup(family, seed, affine);
    let acc_cfg = SimConfig {
        control_period: PERIOD,
        substeps: ACC_SUBSTEPS,
        duration: ACC_DURATION,
    };
    let shoulder_cfg = SimConfig {
        control_period: PERIOD,
        substeps: SHOULDER_SUBSTEPS,
        duration: SHOULDER_DURATION,
    };
    let brake = [-U_MAX];
    let acc_cost = |m: f64| Cost::Constant(vec![1.0 / (m * m)]);
    macro_rules! qp17 {
        ($model:expr, $cost:expr, $cfg:expr, $fallback:expr) => {{
            let model = $model;
            let mut ctrl = RobustController::new(model.clone()).expect("valid boxes");
            if FALLBACK_FAIL.load(Ordering::Relaxed) {
                ctrl.set_fallback(Fallback::Fail)
                    .expect("Fail needs nothing");
            }
            ctrl.set_cost($cost).expect("valid cost");
            ctrl.set_clf_weight(1.0).expect("valid weight");
            let r = vec![0.0; model.n_input()];
            run_loop(
                (family, method, seed),
                &s,
                &model,
                |_t, x: &[f64], u: &mut [f64]| ctrl.control(x, &r, u),
                ($fallback, $cfg),
                None,
                save,
            )
        }};
    }
    macro_rules! filter {
        ($model:expr) => {{
            let model = $model;
            let mut filter = SafetyFilter::new(model.clone()).expect("valid boxes");
            if FALLBACK_FAIL.load(Ordering::Relaxed) {
                filter
                    .set_fallback(Fallback::Fail)
                    .expect("Fail needs nothing");
            }
            let nominal = CruiseController::default();
            run_loop(
                (family, method, seed),
                &s,
                &model,
                |_t, x: &[f64], u: &mut [f64]| {
                    let k = [nominal.control_with(model.m, model.vd, x)];
                    filter.filter(x, &k, u)
                },
                (&brake, &acc_cfg),
                None,
                save,
            )
        }};
    }
    let guess = |g: Guess| match g {
        Guess::Nominal => NOMINAL_THETA,
        Guess::Random => s.guess,
    };
    let acc = AccKnownMass::default();
    let base = |ctrl: &mut BaselineFn<'_>, hat: Option<[f64; 4]>| {
        run_loop(
            (family, method, seed),
            &s,
            &acc,
            ctrl,
            (&brake, &acc_cfg),
            hat,
            save,
        )
    };
    match (family, method) {
        (Family::AccKnown, Method::QpMm) => qp17!(acc.clone(), acc_cost(acc.m), &acc_cfg, &brake),
        (Family::AccKnown, Method::QpL) => {
            qp17!(
                AccKnownMassAffine::default(),
                acc_cost(acc.m),
                &acc_cfg,
                &brake
            )
        }
        (Family::AccKnown, Method::FilterMm) => filter!(acc.clone()),
        (Family::AccKnown, Method::FilterL) => filter!(AccKnownMassAffine::default()),
        (Family::AccKnown, Method::Acbf(g)) => {
            let hat = guess(g);
            let mut c = Acbf::with_gain_bound(acc.clone(), &s.x0, hat, DEFAULT_SATURATION, 1.0)
                .expect("admissible guess");
            base(
                &mut |t, x, u| c.control(t, x, u).map_err(|e| e.to_string()),
                Some(hat),
            )
        }
        (Family::AccKnown, Method::Racbf(g)) => {
            let hat = guess(g);
            let mut c =
                Racbf::with_gain_bound(acc.clone(), &s.x0, hat, 1.2).expect("admissible guess");
            base(
                &mut |t, x, u| c.control(t, x, u).map_err(|e| e.to_string()),
                Some(hat),
            )
        }
        (Family::AccKnown, Method::Nominal(g)) => {
            let hat = guess(g);
            let mut c = NominalCbf::new(acc.clone());
            c.theta = hat;
            base(
                &mut |t, x, u| c.control(t, x, u).map_err(|e| e.to_string()),
                Some(hat),
            )
        }
        (Family::AccKnown, Method::Oracle) => {
            let mut c = OracleCbf::new(
                acc.clone(),
                Scenario {
                    profiles: Vec::new(),
                },
            );
            let (mut th, mut thd) = ([0.0; 4], [0.0; 4]);
            base(
                &mut |t, x, u| {
                    s.path.theta(t, &mut th);
                    s.path.rate(t, &mut thd);
                    c.control_with(x, &th, &thd, u).map_err(|e| e.to_string())
                },
                None,
            )
        }
        (Family::AccUnknown, Method::QpMm) => {
            qp17!(
                AccUnknownMass::default(),
                acc_cost(1650.0),
                &acc_cfg,
                &brake
            )
        }
        (Family::AccUnknown, Method::QpL) => qp17!(
            AccUnknownMassAffine::default(),
            acc_cost(1650.0),
            &acc_cfg,
            &brake
        ),
        (Family::ShoulderVariant | Family::ShoulderLiteral, Method::QpMm) => qp17!(
            shoulder_model(family),
            Cost::Identity,
            &shoulder_cfg,
            &[20.0; 3]
        ),
        (Family::ShoulderVariant | Family::ShoulderLiteral, Method::QpL) => qp17!(
            shoulder_affine(family),
            Cost::Identity,
            &shoulder_cfg,
            &[20.0; 3]
        ),
        _ => unreachable!("no such run: {family:?} {method:?}"),
    }
}

// ---------------------------------------------------------------------------------------------------------
// Summary.

#[derive(Default)]
struct Row {
    runs: usize,
    violations: usize,
    below_eps: usize,
    worst: (f64, u64, f64),
    unmet_runs: usize,
    clean_violations: usize,
    clean_below_eps: usize,
    failure_steps: usize,
    failure_runs: usize,
    fallback_steps: usize,
    fallback_runs: usize,
    outside_eps_region: usize,
    errors: usize,
    violating_seeds: Vec<u64>,
    clean_violating_seeds: Vec<u64>,
}

fn summarise(outcomes: &[Outcome]) -> BTreeMap<(Family, Method), Row> {
    let mut rows: BTreeMap<(Family, Method), Row> = BTreeMap::new();
    for o in outcomes {
        let r = rows.entry((o.family, o.method)).or_insert_with(|| Row {
            worst: (f64::INFINITY, 0, f64::NAN),
            ..Row::default()
        });
        r.runs += 1;
        if o.error.is_some() {
            r.errors += 1;
        }
        if o.min_h < 0.0 {
            r.violations += 1;
            r.violating_seeds.push(o.seed);
        }
        r.unmet_runs += usize::from(o.clean_until.is_finite());
        if o.clean_min_h < 0.0 {
            r.clean_violations += 1;
            r.clean_violating_seeds.push(o.seed);
        }
        if let Some(eps) = o.family.epsilon() {
            if o.min_h < -eps {
                r.below_eps += 1;
            }
            if o.clean_min_h < -eps {
                r.clean_below_eps += 1;
            }
            if !(o.v_range.0 >= 0.0 && o.v_range.1 <= V_EPS) {
                r.outside_eps_region += 1;
            }
        }
        if o.min_h < r.worst.0 {
            r.worst = (o.min_h, o.seed, o.argmin_t);
        }
        r.failure_steps += o.failures;
        r.failure_runs += usize::from(o.failures > 0);
        r.fallback_steps += o.fallbacks;
        r.fallback_runs += usize::from(o.fallbacks > 0);
    }
    rows
}

fn table(rows: &BTreeMap<(Family, Method), Row>) -> String {
    let mut s = String::new();
    let mut last = None;
    for (&(family, method), r) in rows {
        if last != Some(family) {
            let eps = match family.epsilon() {
                Some(e) => format!("ε = L·T/γ = {e:.4} m (for v ∈ [0, {V_EPS}] m/s)"),
                None => "ε not derived (h jumps at w_i = 0)".to_string(),
            };
            let _ = writeln!(s, "\n### {} — {eps}\n", family.label());
            let _ = writeln!(
                s,
                "| method | runs | min h < 0 | min h < −ε | worst min h (seed, t) | runs with a step not solved | min h < 0 (< −ε) before it | QP failures: steps (runs) | fallback steps (runs) | v ∉ [0, {V_EPS}] | sim errors |"
            );
            let _ = writeln!(s, "|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|");
            last = Some(family);
        }
        let (below, clean) = match family.epsilon() {
            Some(_) => (
                r.below_eps.to_string(),
                format!("{} ({})", r.clean_violations, r.clean_below_eps),
            ),
            None => ("—".into(), format!("{} (—)", r.clean_violations)),
        };
        let outside = match family.epsilon() {
            Some(_) => r.outside_eps_region.to_string(),
            None => "—".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.6} ({}, {:.2} s) | {} | {} | {} ({}) | {} ({}) | {} | {} |",
            method.label(family),
            r.runs,
            r.violations,
            below,
            r.worst.0,
            r.worst.1,
            r.worst.2,
            r.unmet_runs,
            clean,
            r.failure_steps,
            r.failure_runs,
            r.fallback_steps,
            r.fallback_runs,
            outside,
            r.errors
        );
    }
    s
}

/// The speed range is written for the ACC only (x[0] is an angle for the shoulder).
fn num_or_empty(v: Option<f64>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

fn csv(outcomes: &[Outcome]) -> String {
    let mut s = String::from(
        "model,method,seed,kind,min_h,argmin_t,argmin_barrier,min_h_before_unmet,first_unmet_t,steps,failures,fallbacks,h0,x0,theta_hat0,v_min,v_max,error\n",
    );
    let join = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x}"))
            .collect::<Vec<_>>()
            .join(";")
    };
    for o in outcomes {
        let _ = writeln!(
            s,
            "{},{},{},{},{:e},{},{},{:e},{},{},{},{},{},{},{},{},{},\"{}\"",
            o.family.id(),
            o.method.id(),
            o.seed,
            o.kind.name(),
            o.min_h,
            o.argmin_t,
            o.argmin_barrier,
            o.clean_min_h,
            o.clean_until,
            o.steps,
            o.failures,
            o.fallbacks,
            o.h0,
            join(&o.x0),
            o.theta_hat0.map(|h| join(&h)).unwrap_or_default(),
            num_or_empty(o.family.epsilon().map(|_| o.v_range.0)),
            num_or_empty(o.family.epsilon().map(|_| o.v_range.1)),
            o.error.as_deref().unwrap_or("").replace('"', "\"\"")
        );
    }
    s
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(i) = args.iter().position(|a| a == "--fallback-fail") {
        args.remove(i);
        FALLBACK_FAIL.store(true, Ordering::Relaxed);
    }
    if args.first().map(String::as_str) == Some("--one") {
        let [_, f, m, seed] = &args[..] else {
            return Err("usage: --one <model> <method> <seed>".into());
        };
        let family = parse_family(f).ok_or("unknown model")?;
        let method = parse_method(family, m).ok_or("unknown method for this model")?;
        std::fs::create_dir_all("results")?;
        let o = run(
            family,
            method,
            seed.parse()?,
            Some("results/campaign_run.csv"),
        );
        println!("{o:#?}\nwrote results/campaign_run.csv");
        return Ok(());
    }
    let runs: u64 = match args.first().map(String::as_str) {
        Some("--runs") => args.get(1).ok_or("--runs N")?.parse()?,
        Some(a) => return Err(format!("unknown argument {a}").into()),
        None => 1000,
    };

    let mut jobs = Vec::new();
    for family in Family::ALL {
        for method in family.methods() {
            for seed in 0..runs {
                jobs.push((family, method, seed));
            }
        }
    }
    // The ensemble's draws are checked once per (family, seed) before the runs.
    for family in Family::ALL {
        for seed in 0..runs {
            for affine in [false, true] {
                let s = setup(family, seed, affine);
                let (tb, rb): (&[rcbf::Interval], &[rcbf::Interval]) = match (family, affine) {
                    (Family::AccKnown, _) => (
                        AccKnownMass::default().default_param_box(),
                        AccKnownMass::default().default_rate_box(),
                    ),
                    (Family::AccUnknown, false) => (
                        AccUnknownMass::default().default_param_box(),
                        AccUnknownMass::default().default_rate_box(),
                    ),
                    (Family::AccUnknown, true) => (
                        AccUnknownMassAffine::default().default_param_box(),
                        AccUnknownMassAffine::default().default_rate_box(),
                    ),
                    _ => (
                        Shoulder::default().default_param_box(),
                        Shoulder::default().default_rate_box(),
                    ),
                };
                s.path
                    .check(tb, rb)
                    .map_err(|e| format!("{} seed {seed}: {e}", family.id()))?;
            }
        }
    }

    let start = Instant::now();
    let pb = ProgressBar::new(jobs.len() as u64);
    pb.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} runs, eta {eta} {msg}",
        )?
        .progress_chars("=> "),
    );
    let outcomes: Vec<Outcome> = jobs
        .par_iter()
        .map(|&(f, m, seed)| {
            let o = run(f, m, seed, None);
            pb.inc(1);
            o
        })
        .collect();
    pb.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();

    let rows = summarise(&outcomes);
    let mut md = String::from("# Reliability campaign\n\n");
    if FALLBACK_FAIL.load(Ordering::Relaxed) {
        md.push_str(
            "**Experiment `--fallback-fail`**: on an infeasible step the robust controllers fail and the \
             simulator applies full braking (ACC) or full damping on every joint (shoulder).\n\n",
        );
    }
    let _ = writeln!(
        md,
        "`cargo run --release --example campaign`: {} runs ({runs} per model and method), control period {PERIOD} s \
         (input held), RK4 with {ACC_SUBSTEPS} sub-steps (ACC, {ACC_DURATION} s simulated) or {SHOULDER_SUBSTEPS} \
         (shoulder, {SHOULDER_DURATION} s); min h over every sub-step, h(x(t), θ*(t)) of the true parameters; \
         {} threads, {wall:.1} s wall. Scenario kinds cycle with the seed (constant, corner, sine, bang-bang, \
         piecewise). Initial states: inside the robust safe set where every robust row (MM and L) can be met; \
         see `rcbf_models::campaign`.",
        outcomes.len(),
        rayon::current_num_threads()
    );
    md.push_str(&table(&rows));
    md.push_str(
        "\nViolating seeds of the robust methods (min h < 0; `--one <model> <method> <seed>` replays one):\n\n",
    );
    let list = |v: &[u64]| {
        let mut s: Vec<String> = v.iter().take(30).map(|s| s.to_string()).collect();
        if v.len() > 30 {
            s.push("…".into());
        }
        s.join(" ")
    };
    for (&(family, method), r) in &rows {
        if method.robust() && !r.violating_seeds.is_empty() {
            let _ = writeln!(
                md,
                "- {} / {}: {} runs (seeds {}); before the first step not solved: {} runs (seeds {})",
                family.id(),
                method.id(),
                r.violating_seeds.len(),
                list(&r.violating_seeds),
                r.clean_violating_seeds.len(),
                list(&r.clean_violating_seeds),
            );
        }
    }
    std::fs::create_dir_all("results")?;
    let stem = if FALLBACK_FAIL.load(Ordering::Relaxed) {
        "results/campaign_fallback_fail"
    } else {
        "results/campaign"
    };
    std::fs::write(format!("{stem}.csv"), csv(&outcomes))?;
    std::fs::write(format!("{stem}.md"), &md)?;
    println!("{md}");
    println!("wrote {stem}.csv and {stem}.md");
    Ok(())
}
