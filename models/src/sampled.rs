//! The closed-loop campaign of the sampled-data tightening ("safe between samples",
//! [`rcbf::ControlCore::set_sample_period`]): the adaptive cruise control with known and with unknown mass under
//! the QP (17) with rCBF-MM + rCLF-MM and with rCBF-L + rCLF-L, and the oracle CBF, at a control period T with
//! the rows at the sampled state only (continuous-time rows, the default) or over the whole period (tightened).
//! `models/tests/all/sampled.rs` asserts what these runs show and `examples/sampled.rs` tabulates their cost
//! (docs/sampled.md).
//!
//! # Draws
//!
//! Run `seed` of a family uses the scenario kinds in turn from [`KINDS`]: bang-bang (the lead's speed at its
//! rate bound ±0.5 m/s², switching at random times and at the ends of [10, 16] m/s) every other run, a constant
//! corner of Θ and a sine at the rate bound ([`ThetaPath`], `rcbf_models::campaign`). The MM and the L model of a
//! family draw from the same stream, so their θ*(t) sit at the same relative places of their boxes (for the
//! known mass the boxes are equal and so are the paths). The start is that of the reliability campaign
//! ([`acc_start`]: h0 = h_rob(x0) ∈ [0, 3] m, v0 up to the largest speed at which every robust row of both
//! models is met by full braking) with the rows of the period when the period is given ([`setup`]): a run
//! starts robustly safe for the rows it is run with. The continuous-time runs that are compared with tightened
//! ones start from the same states.
//!
//! # The oracle over a period
//!
//! [`OracleCbf`] knows θ*(t_k) and θ̇*(t_k) at the control instant and builds its row at that point. Over the
//! period that follows it knows no more than the bounds: θ*(t) for t ∈ [t_k, t_k + T] lies in
//! Θ_k = (θ*(t_k) + [0, T]·Θ_d) ∩ Θ (the rate stays in Θ_d, the value in Θ) and θ̇*(t) in Θ_d — not at
//! θ̇*(t_k): a bang-bang lead reverses within a period, a sine's rate changes continuously. The sound
//! oracle with the period is therefore [`SampledOracle`]: the robust controller over Θ_k × Θ_d (Θ_k computed in
//! outward-rounded interval arithmetic at every instant) with its rows over the period. The theorem of the
//! tightening applies to it period by period: on [t_k, t_k + T] the true θ*(t) lies in the set the rows were
//! built for, so h(x(t), θ*(t)) ≥ 0 on the period whenever it holds at t_k. Its CLF row, too, is robust over
//! Θ_k rather than at θ*(t_k); the weights are the oracle's (H = 1/m², p = 1, reference 0).

use rcbf::{
    simulate, ControlStatus, Cost, FilterError, Interval, Model, RobustController, SafetyFilter,
    SimConfig, Trajectory,
};

use crate::baselines::OracleCbf;
use crate::campaign::{acc_start, rows_met, Kind, ThetaPath};
use crate::rng::Rng;
use crate::scenario::Scenario;
use crate::{AccKnownMass, AccKnownMassAffine, AccUnknownMass, AccUnknownMassAffine};

/// The input bound of both ACC models (N); full braking is −U_MAX.
pub const U_MAX: f64 = 4855.95;
/// The mass the QP's cost is scaled with, H = 1/m² (the known mass; the nominal one for the unknown mass).
pub const M_COST: f64 = 1650.0;
/// The desired speed v_d (m/s) of the CLF of both models: the tracking error is |v − v_d|.
pub const V_DESIRED: f64 = 24.0;
/// The time (s) after which [`Outcome::settled_min_h`] counts.
pub const SETTLE: f64 = 1.0;
/// The scenario kinds, in turn with the seed.
pub const KINDS: [Kind; 4] = [Kind::BangBang, Kind::Corner, Kind::BangBang, Kind::Sine];

/// The timing of a run: the control period (which the tightened rows are built for as well), the RK4 steps per
/// period of the simulator, the duration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Control period T (s).
    pub period: f64,
    /// RK4 steps per period.
    pub substeps: usize,
    /// Simulated time (s).
    pub duration: f64,
}

impl Timing {
    fn sim(&self) -> SimConfig {
        SimConfig {
            control_period: self.period,
            substeps: self.substeps,
            duration: self.duration,
        }
    }
}

/// Which ACC.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Family {
    /// [`AccKnownMass`] (MM) and [`AccKnownMassAffine`] (L).
    Known,
    /// [`AccUnknownMass`] (MM) and [`AccUnknownMassAffine`] (L).
    Unknown,
}

impl Family {
    /// A short name.
    pub fn name(self) -> &'static str {
        match self {
            Family::Known => "known mass",
            Family::Unknown => "unknown mass",
        }
    }

    fn tag(self) -> u64 {
        match self {
            Family::Known => 1,
            Family::Unknown => 2,
        }
    }

    fn tc(self) -> f64 {
        match self {
            Family::Known => AccKnownMass::default().tc,
            Family::Unknown => AccUnknownMass::default().tc,
        }
    }
}

/// Which controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// The QP (17) with rCLF-MM + rCBF-MM (the family's MM model).
    Mm,
    /// The QP (17) with rCLF-L + rCBF-L (the family's affine model).
    L,
    /// The oracle CBF: [`OracleCbf`] with continuous-time rows, [`SampledOracle`] with the period (known mass
    /// only).
    Oracle,
}

impl Method {
    /// A short name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Mm => "MM",
            Method::L => "L",
            Method::Oracle => "oracle",
        }
    }
}

/// What a run starts from.
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    /// θ*(t) for the MM model (and the oracle).
    pub path_mm: ThetaPath,
    /// θ*(t) for the affine model (its parameter boxes differ for the unknown mass).
    pub path_l: ThetaPath,
    /// x0 = (v0, d0).
    pub x0: [f64; 2],
    /// h_rob(x0) = min over Θ of h(x0, θ).
    pub h0: f64,
}

/// The draws of run `seed` (see the module documentation); `period` = the rows the start must meet (`None`:
/// the continuous-time rows).
pub fn setup(family: Family, seed: u64, horizon: f64, period: Option<f64>) -> Setup {
    let rng = Rng::new(seed.wrapping_mul(0x1000_0000_01B3) ^ (family.tag() << 56) ^ 0x16);
    let kind = KINDS[(seed % KINDS.len() as u64) as usize];
    let rng_l = rng.clone();
    match family {
        Family::Known => draws(
            (rng, rng_l),
            kind,
            horizon,
            family.tc(),
            (AccKnownMass::default(), AccKnownMassAffine::default()),
            period,
        ),
        Family::Unknown => draws(
            (rng, rng_l),
            kind,
            horizon,
            family.tc(),
            (AccUnknownMass::default(), AccUnknownMassAffine::default()),
            period,
        ),
    }
}

/// The θ*(t) of both models (each from its own copy of the run's generator, so that they are the same path
/// when the boxes are) and the start, for one family's pair of models.
fn draws<A: Model, B: Model>(
    (mut rng, mut rng_l): (Rng, Rng),
    kind: Kind,
    horizon: f64,
    tc: f64,
    (mm, l): (A, B),
    period: Option<f64>,
) -> Setup {
    let path_mm = ThetaPath::random(
        &mut rng,
        mm.default_param_box(),
        mm.default_rate_box(),
        kind,
        horizon,
    );
    let path_l = ThetaPath::random(
        &mut rng_l,
        l.default_param_box(),
        l.default_rate_box(),
        kind,
        horizon,
    );
    let (x0, h0) = start(&mut rng, tc, (mm, l), period);
    Setup {
        path_mm,
        path_l,
        x0,
        h0,
    }
}

fn start<A: Model, B: Model>(
    rng: &mut Rng,
    tc: f64,
    (mm, l): (A, B),
    period: Option<f64>,
) -> ([f64; 2], f64) {
    let mut fm = SafetyFilter::new(mm).expect("the declared boxes are valid");
    let mut fl = SafetyFilter::new(l).expect("the declared boxes are valid");
    for period_set in [fm.set_sample_period(period), fl.set_sample_period(period)] {
        period_set.expect("the ACC models have state-box enclosures");
    }
    acc_start(rng, tc, |x| {
        rows_met(&mut fm, x, &[-U_MAX]) && rows_met(&mut fl, x, &[-U_MAX])
    })
}

/// The summary of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// min over every integration point (control instants and RK4 sub-steps) of the true h(x(t), θ*(t)).
    pub min_h: f64,
    /// min of h over the control instants from [`SETTLE`] on: the closest approach once the start (which may
    /// lie on the boundary) is past.
    pub settled_min_h: f64,
    /// The mean of h over the control instants.
    pub mean_h: f64,
    /// The mean of |v − v_d| over the control instants.
    pub tracking: f64,
    /// Control steps whose rows could not be met (the controller's max-margin fallback).
    pub fallbacks: usize,
    /// Control steps on which the controller returned an error (the simulator's full braking applied).
    pub failures: usize,
    /// Control steps.
    pub steps: usize,
}

impl Outcome {
    /// The summary of a trajectory.
    pub fn of(tr: &Trajectory) -> Outcome {
        let n = tr.records.len() as f64;
        Outcome {
            min_h: tr.min_h(0),
            settled_min_h: tr
                .records
                .iter()
                .filter(|r| r.t >= SETTLE)
                .map(|r| r.h[0])
                .fold(f64::INFINITY, f64::min),
            mean_h: tr.records.iter().map(|r| r.h[0]).sum::<f64>() / n,
            tracking: tr
                .records
                .iter()
                .map(|r| (r.x[0] - V_DESIRED).abs())
                .sum::<f64>()
                / n,
            fallbacks: tr.fallbacks(),
            failures: tr.failures(),
            steps: tr.records.len(),
        }
    }
}

/// The robust controller of the campaign for `model`: QP (17), H = 1/m², p = 1, reference 0, with the rows over
/// the period `period` if given.
pub fn qp17<M: Model>(model: M, period: Option<f64>) -> RobustController<M> {
    let mut c = RobustController::new(model).expect("the declared boxes are valid");
    c.set_cost(Cost::Constant(vec![1.0 / (M_COST * M_COST)]))
        .expect("a positive cost");
    c.set_clf_weight(1.0).expect("a positive weight");
    c.set_sample_period(period)
        .expect("the ACC models have state-box enclosures");
    c
}

fn simulate_qp17<M: Model + Clone>(
    model: &M,
    path: &ThetaPath,
    x0: &[f64],
    timing: &Timing,
    tightened: bool,
) -> Trajectory {
    let mut c = qp17(model.clone(), tightened.then_some(timing.period));
    simulate(
        model,
        x0,
        |t, th: &mut [f64]| path.theta(t, th),
        |_t, x: &[f64], u: &mut [f64]| c.control(x, &[0.0], u),
        &[-U_MAX],
        &timing.sim(),
    )
    .expect("the simulation runs")
}

/// The trajectory of one run: `method` of `family` from `s`, with the rows over the period (`tightened`) or at
/// the sampled state. The oracle exists for the known mass only (panics otherwise).
pub fn trajectory(
    family: Family,
    method: Method,
    s: &Setup,
    timing: &Timing,
    tightened: bool,
) -> Trajectory {
    match (family, method) {
        (Family::Known, Method::Mm) => simulate_qp17(
            &AccKnownMass::default(),
            &s.path_mm,
            &s.x0,
            timing,
            tightened,
        ),
        (Family::Known, Method::L) => simulate_qp17(
            &AccKnownMassAffine::default(),
            &s.path_l,
            &s.x0,
            timing,
            tightened,
        ),
        (Family::Unknown, Method::Mm) => simulate_qp17(
            &AccUnknownMass::default(),
            &s.path_mm,
            &s.x0,
            timing,
            tightened,
        ),
        (Family::Unknown, Method::L) => simulate_qp17(
            &AccUnknownMassAffine::default(),
            &s.path_l,
            &s.x0,
            timing,
            tightened,
        ),
        (Family::Known, Method::Oracle) => oracle(
            |t, th| s.path_mm.theta(t, th),
            |t, r| s.path_mm.rate(t, r),
            &s.x0,
            timing,
            tightened,
        ),
        (Family::Unknown, Method::Oracle) => panic!("the oracle CBF is defined for the known mass"),
    }
}

/// A run of the oracle CBF on the known-mass ACC from `x0` under θ*(t) = `theta(t)` with θ̇*(t) = `rate(t)`:
/// [`OracleCbf`] (its row at θ*(t_k), θ̇*(t_k): continuous-time) or, `tightened`, [`SampledOracle`] (θ*(t_k)
/// only, the rows over the period).
pub fn oracle(
    theta: impl Fn(f64, &mut [f64]),
    rate: impl Fn(f64, &mut [f64]),
    x0: &[f64],
    timing: &Timing,
    tightened: bool,
) -> Trajectory {
    let model = AccKnownMass::default();
    let (mut th, mut thd) = ([0.0; 4], [0.0; 4]);
    if tightened {
        let mut c = SampledOracle::new(model.clone(), timing.period).expect("valid boxes");
        simulate(
            &model,
            x0,
            &theta,
            |t, x: &[f64], u: &mut [f64]| {
                theta(t, &mut th);
                c.control(&th, x, u)
            },
            &[-U_MAX],
            &timing.sim(),
        )
    } else {
        let mut c = OracleCbf::new(model.clone(), Scenario { profiles: vec![] });
        simulate(
            &model,
            x0,
            &theta,
            |t, x: &[f64], u: &mut [f64]| {
                theta(t, &mut th);
                rate(t, &mut thd);
                c.control_with(x, &th, &thd, u)
            },
            &[-U_MAX],
            &timing.sim(),
        )
    }
    .expect("the simulation runs")
}

/// The oracle CBF with its rows over the control period (see the module documentation): the robust QP (17) over
/// Θ_k = (θ*(t_k) + [0, T]·Θ_d) ∩ Θ and Θ_d, with the rows over the period T.
///
/// The parameter box is set at every step, which rebuilds the controller's QP (about 0.15 ms in the test
/// profile, a hundred times a step): a reference for what the knowledge of θ*(t_k) is worth over a period,
/// not a controller to deploy.
#[derive(Debug)]
pub struct SampledOracle {
    controller: RobustController<AccKnownMass>,
    theta: Vec<Interval>,
    rate: Vec<Interval>,
    period: Interval,
    reachable: Vec<Interval>,
}

impl SampledOracle {
    /// The oracle for `model` (its declared Θ and Θ_d) at the period `period`. Errors: those of
    /// [`rcbf::ControlCore::set_sample_period`].
    pub fn new(model: AccKnownMass, period: f64) -> Result<SampledOracle, FilterError> {
        let theta = model.default_param_box().to_vec();
        let rate = model.default_rate_box().to_vec();
        let mut controller = RobustController::new(model)?;
        controller.set_cost(Cost::Constant(vec![1.0 / (M_COST * M_COST)]))?;
        controller.set_clf_weight(1.0)?;
        controller.set_sample_period(Some(period))?;
        Ok(SampledOracle {
            controller,
            reachable: theta.clone(),
            theta,
            rate,
            period: Interval::point(period),
        })
    }

    /// Θ_k for θ*(t_k) = `theta_k`, outward: θ*(t_k) + [0, T]·Θ_d in interval arithmetic, intersected with Θ
    /// (a `theta_k` outside Θ gives an undefined interval, which the controller rejects as an invalid box).
    pub fn reachable(&mut self, theta_k: &[f64]) -> &[Interval] {
        for (((out, &c), r), b) in self
            .reachable
            .iter_mut()
            .zip(theta_k)
            .zip(&self.rate)
            .zip(&self.theta)
        {
            let moved = Interval::point(c) + self.period * r.hull(Interval::ZERO);
            *out = moved.intersect(*b).unwrap_or(Interval::NAN);
        }
        &self.reachable
    }

    /// The input at the state `x` with θ*(t_k) = `theta_k`.
    pub fn control(
        &mut self,
        theta_k: &[f64],
        x: &[f64],
        u: &mut [f64],
    ) -> Result<ControlStatus, FilterError> {
        self.reachable(theta_k);
        self.controller.set_param_box(&self.reachable)?;
        self.controller.control(x, &[0.0], u)
    }

    /// The robust controller inside.
    pub fn controller(&self) -> &RobustController<AccKnownMass> {
        &self.controller
    }
}
