//! The evaluation of a robust barrier row against the true robust input set (issue 17): how much of the set
//! of inputs that are robust in truth a row admits, whether everything it admits is robust, and what the
//! closed loop does with it.
//!
//! # The row under test
//! A [`RowUnderTest`] gives, at a state x and an input u, its margin: u is admitted iff the margin is ≥ 0. For
//! a model with several barriers it is the smallest of the barriers' margins (the filter's QP must meet every
//! row). [`TodayRow`] is the rCBF-MM row the library builds now (assembled at x by the safety filter, margin
//! min over G ∈ [L_g h] of G u − rhs, [`rcbf::ControlCore::margin`]). [`JointRowUnderTest`] is the joint row of
//! issue 17 ([`joint_row_margin`]).
//!
//! # The static measurement ([`evaluate`])
//! At `states` seeded states of each [`Case`] (half of them near the boundary, every one inside the sampled
//! robust safe set, [`Case::sample_state`]) and at every input of a grid of U ([`Case::u_grid`]: `levels`
//! equally spaced values per input, plus 0 where U contains it, so that the maximiser of today's row, whose
//! margin is concave and piecewise linear with kinks at u_j = 0 only, is on the grid), it computes the
//! oracle's m(x, u) ([`crate::oracle`], the minimum over the barriers) and the row's margin, and counts:
//!
//! - **soundness**: pairs the row admits with oracle m(x, u) < 0. The oracle's value is ḣ + α(h) at an actual
//!   θ ∈ Θ and θ̇ ∈ Θ_d, so such a pair refutes the row (up to the rounding of one f64 point evaluation; the
//!   report keeps the worst such value so a failure shows its size);
//! - **the fraction of the true robust set admitted**: over all pairs with oracle m ≥ 0, the share the row
//!   admits (pooled over the states and the grid);
//! - **robust states**: states whose estimated true margin max over the grid of m(x, u) is ≥
//!   [`MARGIN_THRESHOLD`] = 0.05, and the share of them at which the row admits some input of the grid.
//!
//! The state margin is a lower estimate in u (a grid) of an upper estimate in θ (sampling and descent): the
//! threshold 0.05 leaves room for both.
//!
//! # The closed loop ([`closed_loop`])
//! Runs of [`rcbf::simulate_with`] from seeded starts ([`Case::start`]) under seeded adversarial θ*(t) of every
//! kind of [`rcbf::scenario::Kind`] (inside Θ with the rate inside Θ_d, checked by the simulator), with the
//! filter that a configuration function builds from the model (today: [`SafetyFilter::new`]) wrapping the
//! case's nominal controller. It counts fallback steps (the rows could not all be met) and violations of the
//! true safe set: min over the integration points (every control instant and the end of every RK4 sub-step)
//! of h_i(x(t), θ*(t)) < 0, overall and in the clean part of each run (before its first fallback step, where
//! the rows were met, by [`crate::campaign::Probe`]).
//!
//! Decisions made here: the static grid's resolution (`levels`) is chosen per case so that the measurement
//! stays within seconds per thousand states; the closed loop's control period is small against each model's
//! time constants (the sampled-data dip between control instants is not what this evaluation measures, and a
//! violation it causes would be reported, not hidden).

use rcbf::scenario::{Kind, Scenario};
use rcbf::{
    simulate_with, ControlStatus, FilterError, Interval, Model, ParamSets, SafetyFilter, SimConfig,
};

use crate::campaign::Probe;
use crate::nonaffine::{Altitude, CompassBoat, GradeBraking, InvertedPendulum, UnicycleObstacle};
use crate::oracle::{level, ThetaSamples};
use crate::rng::Rng;
use crate::{AccKnownMass, AccUnknownMass, CruiseController, Shoulder};

/// The state margin above which a state counts as robust with room to spare.
pub const MARGIN_THRESHOLD: f64 = 0.05;

/// A robust row (or a set of rows, one per barrier) under test.
pub trait RowUnderTest {
    /// The row's margin at the state `x` and input `u`: u is admitted iff it is ≥ 0. For several barriers the
    /// smallest margin. A row that cannot be formed at x returns −∞ (it admits nothing).
    fn margin(&mut self, x: &[f64], u: &[f64]) -> f64;
}

/// Today's rCBF-MM rows, through the public runtime API: the safety filter assembles the rows at x (once per
/// state: the last state is remembered), and the margin of barrier i at u is [`rcbf::ControlCore::margin`],
/// min over G ∈ [g_lo, g_hi] of G u − rhs.
pub struct TodayRow<M: Model> {
    filter: SafetyFilter<M>,
    last: Vec<f64>,
    ok: bool,
}

impl<M: Model> TodayRow<M> {
    /// The rows of a filter built with the model's declared sets.
    pub fn new(model: M) -> Result<Self, FilterError> {
        Ok(TodayRow {
            filter: SafetyFilter::new(model)?,
            last: Vec::new(),
            ok: false,
        })
    }
}

impl<M: Model> RowUnderTest for TodayRow<M> {
    fn margin(&mut self, x: &[f64], u: &[f64]) -> f64 {
        if self.last != x {
            self.ok = self.filter.assemble(x).is_ok();
            self.last = x.to_vec();
        }
        if !self.ok {
            return f64::NEG_INFINITY;
        }
        (0..self.filter.model().n_barrier())
            .map(|i| self.filter.margin(i, u).unwrap_or(f64::NEG_INFINITY))
            .fold(f64::INFINITY, f64::min)
    }
}

/// The margin of barrier `barrier` certified at `(x, u)` by the rows of `filter` as configured: the runtime's
/// [`rcbf::ControlCore::row_margin`], the larger of today's row and, where the filter's joint row is on
/// ([`joint`]), the joint bound over its cells.
pub fn joint_row_margin<M: Model>(
    filter: &mut SafetyFilter<M>,
    barrier: usize,
    x: &[f64],
    u: &[f64],
) -> Result<f64, FilterError> {
    filter.row_margin(barrier, x, u)
}

/// The joint rows of every barrier through [`joint_row_margin`].
pub struct JointRowUnderTest<M: Model> {
    filter: SafetyFilter<M>,
}

impl<M: Model> JointRowUnderTest<M> {
    /// The rows of the filter [`joint`] builds (the model's declared sets, the joint row on every barrier).
    pub fn new(model: M) -> Result<Self, FilterError> {
        Ok(JointRowUnderTest {
            filter: joint(model)?,
        })
    }
}

impl<M: Model> RowUnderTest for JointRowUnderTest<M> {
    fn margin(&mut self, x: &[f64], u: &[f64]) -> f64 {
        (0..self.filter.model().n_barrier())
            .map(|i| joint_row_margin(&mut self.filter, i, x, u).unwrap_or(f64::NEG_INFINITY))
            .fold(f64::INFINITY, f64::min)
    }
}

/// A nominal controller: writes k(x) (length m).
pub type Nominal = fn(&[f64], &mut [f64]);

/// One model of the evaluation with what the measurements need.
#[derive(Clone, Debug)]
pub struct Case<M: Model + Clone> {
    /// The name in the tables.
    pub name: &'static str,
    /// The model (also the simulated plant).
    pub model: M,
    /// The box the static measurement draws states from (then keeps those inside the sampled robust safe set).
    pub sample_box: Vec<(f64, f64)>,
    /// Draws the static measurement's candidate states instead of the box, for a family of states that a box
    /// cannot describe (`None`: uniform in the box).
    pub draw: Option<fn(&mut Rng) -> Vec<f64>>,
    /// Near the boundary: every other state has min over the sampled θ of h in [0, `band`].
    pub band: f64,
    /// Grid points per input of U (0 is added where U contains it).
    pub levels: usize,
    /// The nominal controller of the closed loop.
    pub nominal: Nominal,
    /// Draws a candidate start of the closed loop (kept when inside the sampled robust safe set and the rows can
    /// be met there).
    pub start: fn(&mut Rng) -> Vec<f64>,
    /// Control period (s).
    pub period: f64,
    /// Duration of a run (s).
    pub duration: f64,
}

/// The corners of Θ and its centre: the parameters at which a state is checked to be inside the robust safe
/// set.
fn theta_checks(theta: &[Interval]) -> Vec<Vec<f64>> {
    let p = theta.len();
    let mut out = vec![theta.iter().map(|b| b.mid()).collect::<Vec<_>>()];
    for c in 0..(1usize << p.min(10)) {
        out.push(
            theta
                .iter()
                .enumerate()
                .map(|(j, b)| if c >> j & 1 == 1 { b.hi } else { b.lo })
                .collect(),
        );
    }
    out
}

impl<M: Model + Clone> Case<M> {
    /// min over the barriers, the corners and the centre of Θ of h(x, θ).
    pub fn h_min(&self, x: &[f64]) -> f64 {
        let checks = theta_checks(self.model.default_param_box());
        let mut h = f64::INFINITY;
        for th in &checks {
            for i in 0..self.model.n_barrier() {
                h = h.min(self.model.barrier(i, x, th));
            }
        }
        h
    }

    /// The `k`-th state of the static measurement from `rng`: uniform in the sample box (or from `draw`), inside the sampled
    /// robust safe set (h_min ≥ 0), and for even `k` also near its boundary (h_min ≤ band).
    pub fn sample_state(&self, rng: &mut Rng, k: usize) -> Vec<f64> {
        for _ in 0..10_000_000 {
            let x: Vec<f64> = match self.draw {
                Some(draw) => draw(rng),
                None => self
                    .sample_box
                    .iter()
                    .map(|&(lo, hi)| rng.uniform(lo, hi))
                    .collect(),
            };
            let h = self.h_min(&x);
            if h >= 0.0 && (k % 2 == 1 || h <= self.band) {
                return x;
            }
        }
        panic!("{}: no state inside the sampled robust safe set", self.name);
    }

    /// The grid of U: `levels` equally spaced values per input (ends included) and 0 where U contains it,
    /// row-major over the inputs (input 0 varies fastest).
    pub fn u_grid(&self) -> Vec<Vec<f64>> {
        let ub = self.model.default_input_box();
        let axes: Vec<Vec<f64>> = ub
            .iter()
            .map(|&b| {
                let mut a: Vec<f64> = (0..self.levels).map(|i| level(b, i, self.levels)).collect();
                if b.contains(0.0) && !a.contains(&0.0) {
                    a.push(0.0);
                }
                a.sort_by(f64::total_cmp);
                a
            })
            .collect();
        let total: usize = axes.iter().map(Vec::len).product();
        (0..total)
            .map(|mut idx| {
                axes.iter()
                    .map(|a| {
                        let v = a[idx % a.len()];
                        idx /= a.len();
                        v
                    })
                    .collect()
            })
            .collect()
    }
}

/// The oracle's m(x, u) for every barrier's samples, the smallest over the barriers (stops at the first
/// negative one: u is not robust).
fn oracle_margin<M: Model>(model: &M, samples: &mut [ThetaSamples], x: &[f64], u: &[f64]) -> f64 {
    let mut m = f64::INFINITY;
    for (i, s) in samples.iter_mut().enumerate() {
        m = m.min(s.margin(model, i, x, u));
        if m < 0.0 {
            break;
        }
    }
    m
}

/// What [`evaluate`] measured for one row on one case.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StaticReport {
    /// States measured.
    pub states: usize,
    /// (state, input) pairs measured.
    pub pairs: usize,
    /// Pairs with oracle m(x, u) ≥ 0 (the true robust set, sampled).
    pub robust_pairs: usize,
    /// Robust pairs the row admits.
    pub admitted_robust: usize,
    /// Pairs the row admits.
    pub admitted: usize,
    /// Pairs the row admits whose oracle margin is negative (refutations of the row's soundness).
    pub unsound: usize,
    /// The most negative oracle margin among the unsound pairs, with the pair (0 and empty when none).
    pub worst_unsound: (f64, Vec<f64>, Vec<f64>),
    /// States whose estimated true margin is ≥ [`MARGIN_THRESHOLD`].
    pub robust_states: usize,
    /// Robust states at which the row admits some input of the grid.
    pub robust_states_admitting: usize,
    /// States at which the row admits no input of the grid.
    pub states_admitting_nothing: usize,
    /// States whose estimated true margin is ≥ 0 but at which the row admits nothing.
    pub missed_states: usize,
}

impl StaticReport {
    /// The share of the true robust set (pairs) that the row admits.
    pub fn fraction_admitted(&self) -> f64 {
        self.admitted_robust as f64 / self.robust_pairs as f64
    }

    /// The share of robust states (margin ≥ 0.05) at which the row admits a robust input.
    pub fn fraction_robust_states(&self) -> f64 {
        self.robust_states_admitting as f64 / self.robust_states as f64
    }
}

/// The per-state result of the oracle: for every input of the grid, the oracle's margin.
#[derive(Clone, Debug)]
pub struct StateOracle {
    /// The state.
    pub x: Vec<f64>,
    /// m(x, u) per input of the grid (the grid's order).
    pub margins: Vec<f64>,
}

/// The oracle at the `states` seeded states of `case` (the seed fixes the states and the oracle's random
/// samples), over the case's grid of U. Computed once and shared by every row under test.
pub fn oracle_states<M: Model + Clone>(
    case: &Case<M>,
    states: usize,
    seed: u64,
) -> (Vec<Vec<f64>>, Vec<StateOracle>) {
    let grid = case.u_grid();
    let mut rng = Rng::new(seed);
    let model = &case.model;
    let out = (0..states)
        .map(|k| {
            let x = case.sample_state(&mut rng, k);
            let mut samples: Vec<ThetaSamples> = (0..model.n_barrier())
                .map(|i| ThetaSamples::new(model, i, &x, rng.next_u64()))
                .collect();
            let margins = grid
                .iter()
                .map(|u| oracle_margin(model, &mut samples, &x, u))
                .collect();
            StateOracle { x, margins }
        })
        .collect();
    (grid, out)
}

/// The static measurement of `row` against the oracle's states (see the module documentation).
pub fn evaluate(
    row: &mut dyn RowUnderTest,
    grid: &[Vec<f64>],
    states: &[StateOracle],
) -> StaticReport {
    let mut r = StaticReport {
        states: states.len(),
        ..StaticReport::default()
    };
    for s in states {
        let mut best = f64::NEG_INFINITY;
        let mut admits_any = false;
        for (u, &m) in grid.iter().zip(&s.margins) {
            r.pairs += 1;
            let admitted = row.margin(&s.x, u) >= 0.0;
            best = best.max(m);
            if admitted {
                r.admitted += 1;
                admits_any = true;
                if m < 0.0 {
                    r.unsound += 1;
                    if m < r.worst_unsound.0 {
                        r.worst_unsound = (m, s.x.clone(), u.clone());
                    }
                }
            }
            if m >= 0.0 {
                r.robust_pairs += 1;
                if admitted {
                    r.admitted_robust += 1;
                }
            }
        }
        if !admits_any {
            r.states_admitting_nothing += 1;
            if best >= 0.0 {
                r.missed_states += 1;
            }
        }
        if best >= MARGIN_THRESHOLD {
            r.robust_states += 1;
            if admits_any {
                r.robust_states_admitting += 1;
            }
        }
    }
    r
}

/// The pairs of the oracle's states and the grid that `inner` admits and `outer` does not: 0 iff `outer`'s
/// admitted set contains `inner`'s on the sample (the joint row against today's: ⊇).
pub fn not_contained(
    inner: &mut dyn RowUnderTest,
    outer: &mut dyn RowUnderTest,
    grid: &[Vec<f64>],
    states: &[StateOracle],
) -> usize {
    let mut n = 0;
    for s in states {
        for u in grid {
            if inner.margin(&s.x, u) >= 0.0 && outer.margin(&s.x, u) < 0.0 {
                n += 1;
            }
        }
    }
    n
}

/// What [`closed_loop`] measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoopReport {
    /// Runs.
    pub runs: usize,
    /// Control steps over all runs.
    pub steps: usize,
    /// Steps at which the filter fell back (its rows could not all be met).
    pub fallback_steps: usize,
    /// Runs with at least one fallback step.
    pub runs_with_fallback: usize,
    /// Runs in which h(x(t), θ*(t)) < 0 at some integration point.
    pub violations: usize,
    /// Runs in which h < 0 before the first fallback step (while the rows were met).
    pub clean_violations: usize,
    /// The smallest h over the clean parts of the runs.
    pub clean_min_h: f64,
    /// The smallest h over the runs.
    pub min_h: f64,
    /// Runs that ended in a simulator error or a failed step (with the first message).
    pub errors: (usize, String),
}

/// A configuration of the filter under test: builds it from the model.
pub type Configure<M> = fn(M) -> Result<SafetyFilter<M>, FilterError>;

/// Today's configuration: the filter with the model's declared sets, rCBF-MM rows, max-margin fallback.
pub fn today<M: Model>(model: M) -> Result<SafetyFilter<M>, FilterError> {
    SafetyFilter::new(model)
}

/// The configuration with the joint row of issue 17: [`today`]'s filter with the library's recommended joint
/// setting ([`rcbf::JointRow::ON`]) on every barrier. A barrier without joint data (no parameter shared by
/// $q$ and $L_g h$, or declared `method = affine`) keeps today's row, as `set_joint` documents.
pub fn joint<M: Model>(model: M) -> Result<SafetyFilter<M>, FilterError> {
    let mut f = SafetyFilter::new(model)?;
    for i in 0..f.model().n_barrier() {
        f.set_joint(i, rcbf::JointRow::ON)?;
    }
    Ok(f)
}

/// A start of the closed loop: drawn by the case, kept when inside the sampled robust safe set with margin
/// and the rows of a filter built by `configure` can be met there by some input of the grid.
fn loop_start<M: Model + Clone>(
    case: &Case<M>,
    filter: &mut SafetyFilter<M>,
    rng: &mut Rng,
) -> Vec<f64> {
    let grid = case.u_grid();
    for _ in 0..100_000 {
        let x = (case.start)(rng);
        if case.h_min(&x) < 0.0 || filter.assemble(&x).is_err() {
            continue;
        }
        let met = grid.iter().any(|u| {
            (0..case.model.n_barrier()).all(|i| filter.margin(i, u).is_ok_and(|m| m >= 0.0))
        });
        if met {
            return x;
        }
    }
    panic!("{}: no admissible closed-loop start", case.name);
}

/// `runs` closed loops of `case` under the filter `configure` builds (see the module documentation); run k
/// uses the seed `seed + k` and the scenario kind [`Kind::of_seed`] of it.
pub fn closed_loop<M: Model + Clone>(
    case: &Case<M>,
    configure: Configure<M>,
    runs: usize,
    seed: u64,
) -> Result<LoopReport, FilterError> {
    let model = &case.model;
    let (m, nb) = (model.n_input(), model.n_barrier());
    let mut filter = configure(model.clone())?;
    let mut rep = LoopReport {
        runs,
        clean_min_h: f64::INFINITY,
        min_h: f64::INFINITY,
        ..LoopReport::default()
    };
    let ub = model.default_input_box();
    let rest: Vec<f64> = ub.iter().map(|b| 0.0f64.clamp(b.lo, b.hi)).collect();
    let cfg = SimConfig {
        control_period: case.period,
        substeps: 4,
        duration: case.duration,
    };
    for k in 0..runs {
        let s = seed.wrapping_add(k as u64);
        let mut rng = Rng::new(s);
        let x0 = loop_start(case, &mut filter, &mut rng);
        let kind = Kind::of_seed(s);
        let mut scenario = match Scenario::generate(
            kind,
            rng.next_u64(),
            model.default_param_box(),
            model.default_rate_box(),
            case.duration,
        ) {
            Ok(sc) => sc,
            Err(e) => {
                rep.errors.0 += 1;
                rep.errors.1 = e.to_string();
                continue;
            }
        };
        let probe = Probe::new(model);
        let mut nominal = vec![0.0; m];
        let mut fallbacks = 0usize;
        let result = simulate_with(
            &probe,
            &x0,
            &mut scenario,
            ParamSets::declared(model),
            |t: f64, x: &[f64], u: &mut [f64]| {
                (case.nominal)(x, &mut nominal);
                for (v, b) in nominal.iter_mut().zip(ub) {
                    *v = v.clamp(b.lo, b.hi);
                }
                let st = filter.filter(x, &nominal, u);
                if !matches!(st, Ok(ControlStatus::Solved)) {
                    probe.end_clean(t);
                }
                if matches!(st, Ok(ControlStatus::Fallback { .. })) {
                    fallbacks += 1;
                }
                st
            },
            &rest,
            &cfg,
        );
        match result {
            Ok(traj) => {
                rep.steps += traj.records.len();
                if traj.failures() > 0 && rep.errors.1.is_empty() {
                    rep.errors.1 = format!("{} failed steps", traj.failures());
                }
                rep.errors.0 += usize::from(traj.failures() > 0);
                let min_h = (0..nb).map(|i| traj.min_h(i)).fold(f64::INFINITY, f64::min);
                let min_h = min_h.min(probe.minimum().0);
                rep.min_h = rep.min_h.min(min_h);
                rep.clean_min_h = rep.clean_min_h.min(probe.clean_minimum());
                rep.violations += usize::from(min_h < 0.0);
                rep.clean_violations += usize::from(probe.clean_minimum() < 0.0);
            }
            Err(e) => {
                rep.errors.0 += 1;
                if rep.errors.1.is_empty() {
                    rep.errors.1 = e.to_string();
                }
            }
        }
        rep.fallback_steps += fallbacks;
        rep.runs_with_fallback += usize::from(fallbacks > 0);
    }
    Ok(rep)
}

/// Called by [`for_each_case`] with every case.
pub trait CaseVisitor {
    /// One case.
    fn visit<M: Model + Clone>(&mut self, case: Case<M>);
}

fn clampv(v: f64, lo: f64, hi: f64) -> f64 {
    v.clamp(lo, hi)
}

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    a - t * ((a + 0.5 * t) / t).floor()
}

/// The cases of the evaluation: the paper's models (both ACC models with rCBF-MM rows and the shoulder) and the
/// five models of [`crate::nonaffine`], in this order, the unicycle twice: over its region, and heading at the
/// obstacle (`UnicycleHeadingAt`, where the enclosure of L_g h straddles 0).
pub fn for_each_case(v: &mut impl CaseVisitor) {
    // The paper's models. ACC: speeds and distances where the barrier binds (the feasible band reaches
    // v ≈ 14.5 + γ h, models' docs), a start of the campaign's kind.
    v.visit(Case {
        name: "AccKnownMass",
        model: AccKnownMass::default(),
        sample_box: vec![(0.0, 30.0), (0.0, 60.0)],
        draw: None,
        band: 2.0,
        levels: 41,
        nominal: |x, u| u[0] = CruiseController::default().control_with(1650.0, 24.0, x),
        start: |rng| {
            let v0 = rng.uniform(10.0, 13.5);
            vec![v0, 1.8 * (v0 - 10.0) + rng.uniform(0.2, 3.0)]
        },
        period: 0.02,
        duration: 20.0,
    });
    v.visit(Case {
        name: "AccUnknownMass",
        model: AccUnknownMass::default(),
        sample_box: vec![(0.0, 30.0), (0.0, 60.0)],
        draw: None,
        band: 2.0,
        levels: 41,
        nominal: |x, u| u[0] = CruiseController::default().control_with(1650.0, 24.0, x),
        start: |rng| {
            let v0 = rng.uniform(10.0, 13.0);
            vec![v0, 1.8 * (v0 - 10.0) + rng.uniform(0.2, 3.0)]
        },
        period: 0.02,
        duration: 20.0,
    });
    v.visit(Case {
        name: "Shoulder",
        model: Shoulder::default(),
        sample_box: vec![
            (-1.1, 1.1),
            (-1.1, 1.1),
            (-1.1, 1.1),
            (-6.5, 6.5),
            (-6.5, 6.5),
            (-6.5, 6.5),
        ],
        draw: None,
        band: 0.1,
        levels: 9,
        nominal: |_, u| u.iter_mut().for_each(|v| *v = 0.0),
        start: |rng| {
            let mut x = vec![0.0; 6];
            for j in 0..3 {
                x[j] = rng.uniform(-1.0, 1.0);
                x[3 + j] = rng.uniform(-3.0, 3.0);
            }
            x
        },
        period: 0.002,
        duration: 2.0,
    });
    v.visit(Case {
        name: "UnicycleObstacle",
        model: UnicycleObstacle::default(),
        sample_box: vec![(-4.0, 4.0), (-3.0, 3.0), (-3.2, 3.2)],
        draw: None,
        band: 0.5,
        levels: 41,
        // Steer towards the goal (3.5, 0) behind the obstacle with the measured heading.
        nominal: |x, u| {
            let want = (0.0 - x[1]).atan2(3.5 - x[0]);
            u[0] = clampv(1.5 * wrap(want - x[2]), -1.0, 1.0);
        },
        start: |rng| {
            let (px, py) = (rng.uniform(-3.5, -2.5), rng.uniform(-0.4, 0.4));
            vec![px, py, (-py).atan2(3.5 - px) + rng.uniform(-0.1, 0.1)]
        },
        period: 0.01,
        duration: 8.0,
    });
    // The unicycle where the enclosure of L_g h straddles 0: heading at the obstacle (within ±0.15 rad of the
    // line to its nominal centre), from 1 to 3.5 m in front of it.
    v.visit(Case {
        name: "UnicycleHeadingAt",
        model: UnicycleObstacle::default(),
        sample_box: vec![(-4.0, 4.0), (-3.0, 3.0), (-3.2, 3.2)],
        draw: Some(|rng| {
            let (px, py) = (rng.uniform(-3.5, -1.0), rng.uniform(-0.5, 0.5));
            vec![px, py, (-py).atan2(-px) + rng.uniform(-0.15, 0.15)]
        }),
        band: 1.0,
        levels: 41,
        nominal: |x, u| {
            let want = (0.0 - x[1]).atan2(3.5 - x[0]);
            u[0] = clampv(1.5 * wrap(want - x[2]), -1.0, 1.0);
        },
        start: |rng| {
            let (px, py) = (rng.uniform(-3.5, -2.5), rng.uniform(-0.1, 0.1));
            vec![px, py, (-py).atan2(-px) + rng.uniform(-0.05, 0.05)]
        },
        period: 0.01,
        duration: 8.0,
    });
    v.visit(Case {
        name: "InvertedPendulum",
        model: InvertedPendulum::default(),
        sample_box: vec![(-0.6, 0.6), (-3.0, 3.0)],
        draw: None,
        band: 0.02,
        levels: 41,
        // PD towards 0.45 rad, outside the safe ±0.3, with nominal gravity compensation (l = ms = 1).
        nominal: |x, u| {
            u[0] = clampv(
                20.0 * (0.45 - x[0]) - 4.0 * x[1] + 9.81 * x[0].sin(),
                -6.0,
                6.0,
            )
        },
        start: |rng| vec![rng.uniform(-0.1, 0.1), rng.uniform(-0.3, 0.3)],
        period: 0.005,
        duration: 5.0,
    });
    v.visit(Case {
        name: "GradeBraking",
        model: GradeBraking::default(),
        sample_box: vec![(0.0, 25.0), (0.0, 120.0)],
        draw: None,
        band: 3.0,
        levels: 41,
        // Cruise at 15 m/s (positive u brakes).
        nominal: |x, u| u[0] = clampv(0.5 * (x[0] - 15.0), -0.3, 1.0),
        start: |rng| {
            let v0 = rng.uniform(10.0, 15.0);
            vec![v0, 2.0 + v0 * v0 / 6.0 + rng.uniform(5.0, 30.0)]
        },
        period: 0.01,
        duration: 12.0,
    });
    v.visit(Case {
        name: "Altitude",
        model: Altitude::default(),
        sample_box: vec![(0.0, 12.0), (-6.0, 6.0)],
        draw: None,
        band: 0.5,
        levels: 41,
        // Descend at 3 m/s with the nominal hover throttle (ms = 1.15 kg, kt = 21 N).
        nominal: |x, u| u[0] = clampv(1.15 * 9.81 / 21.0 + 0.3 * (-3.0 - x[1]), 0.0, 1.0),
        start: |rng| vec![rng.uniform(3.0, 8.0), rng.uniform(-1.0, 1.0)],
        period: 0.01,
        duration: 6.0,
    });
    v.visit(Case {
        name: "CompassBoat",
        model: CompassBoat::default(),
        sample_box: vec![(-4.0, 4.0), (-3.0, 3.0)],
        draw: None,
        band: 0.5,
        levels: 21,
        // 0.8 m/s towards the goal (3.5, 0) behind the rock, the current (0.35 m/s nominal) compensated.
        nominal: |x, u| {
            let (dx, dy) = (3.5 - x[0], -x[1]);
            let n = (dx * dx + dy * dy).sqrt().max(1e-9);
            u[0] = clampv(0.8 * dx / n - 0.35, -1.0, 1.0);
            u[1] = clampv(0.8 * dy / n, -1.0, 1.0);
        },
        start: |rng| vec![rng.uniform(-3.5, -2.5), rng.uniform(-0.4, 0.4)],
        period: 0.01,
        duration: 10.0,
    });
}
