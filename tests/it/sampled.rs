//! Rows that hold over the whole control period (`set_sample_period`): the a-priori enclosure of the states
//! over a period against simulated trajectories, the single integrator whose continuous-time rows overshoot
//! between samples, and the typed errors of the period.
//!
//! * The enclosure `period_state_box` after `assemble` (every input of the input box, every θ(t) in Θ with
//!   θ̇ in Θ_d) must contain, with no tolerance, every RK4 point (100 sub-steps per period) of trajectories
//!   from the sampled state under inputs at the corners and inside the input box and adversarial θ(t):
//!   parameters at corners of Θ, rates at their bounds switching at random times and turning at the edges of
//!   Θ. Models: the ACC with known and with unknown mass, the shoulder exoskeleton (nonlinear, g depends on
//!   the state) and the single integrator below.
//! * The single integrator `ẋ = a + 0.2 sin(3x) + u`, `h = 1 − x`, `α(h) = 15h` (α·T = 1.5 at T = 100 ms),
//!   the drift at its worst corner a = 1 and a nominal input that pushes into the wall: with the rows at the
//!   samples the true h dips to −0.169 (MM) and −0.146 (L) (asserted below −0.1, so that the test can fail); with the period
//!   set, h ≥ 0 at every integration point and every step is solved (no fallback), for MM and L rows.

use rcbf::{
    simulate, BarrierEnclosure, BarrierMethod, BarrierPoint, Bounding, ControlStatus, FilterError,
    Interval, LyapunovEnclosure, LyapunovPoint, Model, ParamBoxes, RobustController, SafetyFilter,
    SimConfig,
};
use rcbf_models::rng::Rng;
use rcbf_models::scenario::Scenario;
use rcbf_models::{AccKnownMass, AccKnownMassAffine, AccUnknownMass, CruiseController, Shoulder};

rcbf::rcbf_model! {
    /// A single integrator with a nonlinear drift and an aggressive class-K function: α·T > 1 at 10 Hz.
    pub model Drift {
        state x;
        input u in [-10.0, 10.0];
        param a in [0.5, 1.0];
        f = [a + 0.2*sin(3*x)];
        g = [[1]];
        barrier wall = 1 - x, alpha(h) = 15*h;
    }
}

rcbf::rcbf_model! {
    /// [`Drift`] with the rCBF-L row, and a slowly moving drift.
    pub model DriftAffine {
        state x;
        input u in [-10.0, 10.0];
        param a in [0.5, 1.0], rate in [-0.5, 0.5];
        f = [a + 0.2*sin(3*x)];
        g = [[1]];
        barrier wall = 1 - x, alpha(h) = 15*h, method = affine;
    }
}

/// [`Drift`] as a hand-written model would be: every required method, none of the state-box ones.
struct HandWritten(Drift);

impl Model for HandWritten {
    fn name(&self) -> &'static str {
        "HandWritten"
    }
    fn state_names(&self) -> &'static [&'static str] {
        self.0.state_names()
    }
    fn input_names(&self) -> &'static [&'static str] {
        self.0.input_names()
    }
    fn param_names(&self) -> &'static [&'static str] {
        self.0.param_names()
    }
    fn barrier_names(&self) -> &'static [&'static str] {
        self.0.barrier_names()
    }
    fn has_lyapunov(&self) -> bool {
        false
    }
    fn default_input_box(&self) -> &'static [Interval] {
        self.0.default_input_box()
    }
    fn default_param_box(&self) -> &'static [Interval] {
        self.0.default_param_box()
    }
    fn default_rate_box(&self) -> &'static [Interval] {
        self.0.default_rate_box()
    }
    fn f(&self, x: &[f64], theta: &[f64], out: &mut [f64]) {
        self.0.f(x, theta, out)
    }
    fn g(&self, x: &[f64], theta: &[f64], out: &mut [f64]) {
        self.0.g(x, theta, out)
    }
    fn barrier(&self, i: usize, x: &[f64], theta: &[f64]) -> f64 {
        self.0.barrier(i, x, theta)
    }
    fn barrier_point(
        &self,
        i: usize,
        x: &[f64],
        theta: &[f64],
        theta_dot: &[f64],
        lg_h: &mut [f64],
        dh_dtheta: &mut [f64],
    ) -> BarrierPoint {
        self.0
            .barrier_point(i, x, theta, theta_dot, lg_h, dh_dtheta)
    }
    fn barrier_method(&self, i: usize) -> BarrierMethod {
        self.0.barrier_method(i)
    }
    fn barrier_affine(
        &self,
        i: usize,
        x: &[f64],
        phi: &mut [f64],
        rho: &mut [f64],
        psi: &mut [f64],
        tau: &mut [f64],
    ) -> Option<f64> {
        self.0.barrier_affine(i, x, phi, rho, psi, tau)
    }
    fn lyapunov_affine(
        &self,
        x: &[f64],
        phi: &mut [f64],
        rho: &mut [f64],
        tau: &mut [f64],
    ) -> Option<f64> {
        self.0.lyapunov_affine(x, phi, rho, tau)
    }
    fn barrier_bounding(&self, i: usize) -> Bounding {
        self.0.barrier_bounding(i)
    }
    fn barrier_enclosure(
        &self,
        i: usize,
        x: &[f64],
        boxes: ParamBoxes<'_>,
        bounding: Bounding,
        lg_h: &mut [Interval],
        dh_dtheta: &mut [Interval],
    ) -> BarrierEnclosure {
        self.0
            .barrier_enclosure(i, x, boxes, bounding, lg_h, dh_dtheta)
    }
    fn barrier_row(
        &self,
        i: usize,
        x: &[f64],
        boxes: ParamBoxes<'_>,
        bounding: Bounding,
        lg_h: &mut [Interval],
    ) -> Interval {
        self.0.barrier_row(i, x, boxes, bounding, lg_h)
    }
    fn lyapunov(&self, x: &[f64], theta: &[f64]) -> Option<f64> {
        self.0.lyapunov(x, theta)
    }
    fn lyapunov_point(&self, x: &[f64], theta: &[f64], lg_v: &mut [f64]) -> Option<LyapunovPoint> {
        self.0.lyapunov_point(x, theta, lg_v)
    }
    fn lyapunov_enclosure(
        &self,
        x: &[f64],
        theta: &[Interval],
        lg_v: &mut [Interval],
    ) -> Option<LyapunovEnclosure> {
        self.0.lyapunov_enclosure(x, theta, lg_v)
    }
}

/// An adversarial θ(t): each parameter with a zero rate box sits at a random corner of its interval; one
/// with a rate box moves at a rate bound, switching sign at random times and turning at the edges of Θ.
struct Adversary {
    start: Vec<f64>,
    rate: Vec<f64>,
    /// Switching times (per parameter, sorted) of the rate's sign.
    switches: Vec<Vec<f64>>,
    theta: Vec<Interval>,
}

impl Adversary {
    fn new(rng: &mut Rng, theta: &[Interval], rate: &[Interval], horizon: f64) -> Adversary {
        let mut start = Vec::new();
        let mut r = Vec::new();
        let mut switches = Vec::new();
        for (t, d) in theta.iter().zip(rate) {
            let corner = if rng.unit() < 0.5 { t.lo } else { t.hi };
            if d.lo == 0.0 && d.hi == 0.0 {
                start.push(corner);
                r.push(0.0);
                switches.push(vec![]);
            } else {
                start.push(rng.uniform(t.lo, t.hi));
                r.push(if rng.unit() < 0.5 { d.lo } else { d.hi });
                let mut s: Vec<f64> = (0..3).map(|_| rng.uniform(0.0, horizon)).collect();
                s.sort_by(f64::total_cmp);
                switches.push(s);
            }
        }
        Adversary {
            start,
            rate: r,
            switches,
            theta: theta.to_vec(),
        }
    }

    /// θ(t), integrated exactly in small steps of the piecewise-constant rate (turning at the edges).
    fn at(&self, t: f64, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            let (mut v, mut r) = (self.start[i], self.rate[i]);
            let (lo, hi) = (self.theta[i].lo, self.theta[i].hi);
            let dt: f64 = 1e-3;
            let mut s = 0.0;
            while s < t {
                let h = dt.min(t - s);
                if self.switches[i].iter().any(|&w| s < w && w <= s + h) {
                    r = -r;
                }
                v += r * h;
                if v > hi {
                    v = 2.0 * hi - v;
                    r = -r;
                }
                if v < lo {
                    v = 2.0 * lo - v;
                    r = -r;
                }
                s += h;
            }
            *o = v.clamp(lo, hi);
        }
    }
}

/// One period of the true system from `x0` under the held `u` and θ(t) = `theta(t)`, RK4 with `steps`
/// sub-steps; calls `visit` at every integration point (the start included).
fn integrate<M: Model>(
    model: &M,
    x0: &[f64],
    u: &[f64],
    theta: &dyn Fn(f64, &mut [f64]),
    (period, steps): (f64, usize),
    visit: &mut dyn FnMut(&[f64]),
) {
    let (n, m, p) = (model.n_state(), model.n_input(), model.n_param());
    let rhs = |t: f64, x: &[f64], out: &mut [f64]| {
        let mut th = vec![0.0; p];
        theta(t, &mut th);
        let (mut f, mut g) = (vec![0.0; n], vec![0.0; n * m]);
        model.f(x, &th, &mut f);
        model.g(x, &th, &mut g);
        for i in 0..n {
            out[i] = f[i] + (0..m).map(|k| g[i * m + k] * u[k]).sum::<f64>();
        }
    };
    let h = period / steps as f64;
    let mut x = x0.to_vec();
    visit(&x);
    let mut k = vec![vec![0.0; n]; 4];
    let mut xs = vec![0.0; n];
    for s in 0..steps {
        let t = s as f64 * h;
        rhs(t, &x, &mut k[0]);
        for i in 0..n {
            xs[i] = x[i] + 0.5 * h * k[0][i];
        }
        rhs(t + 0.5 * h, &xs, &mut k[1]);
        for i in 0..n {
            xs[i] = x[i] + 0.5 * h * k[1][i];
        }
        rhs(t + 0.5 * h, &xs, &mut k[2]);
        for i in 0..n {
            xs[i] = x[i] + h * k[2][i];
        }
        rhs(t + h, &xs, &mut k[3]);
        for i in 0..n {
            x[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        }
        visit(&x);
    }
}

/// The enclosure over `period` at each of `states` contains every RK4 point of trajectories under inputs at
/// the corners of the input box and at random points inside it, for adversarial θ(t). Returns the number of
/// points checked.
fn check_enclosure<M: Model + Clone>(
    model: M,
    states: &[Vec<f64>],
    period: f64,
    seed: u64,
) -> usize {
    let mut f = SafetyFilter::new(model.clone()).expect("filter");
    f.set_sample_period(Some(period)).expect("period");
    let mut rng = Rng::new(seed);
    let (m, ubox) = (model.n_input(), f.input_box().to_vec());
    let mut checked = 0;
    for x in states {
        f.assemble(x).expect("rows over the period");
        let xb = f.period_state_box().expect("an enclosure").to_vec();
        for j in 0..(1usize << m).min(8) + 4 {
            let u: Vec<f64> = (0..m)
                .map(|k| {
                    if j < (1usize << m).min(8) {
                        if (j >> k) & 1 == 0 {
                            ubox[k].lo
                        } else {
                            ubox[k].hi
                        }
                    } else {
                        rng.uniform(ubox[k].lo, ubox[k].hi)
                    }
                })
                .collect();
            let adv = Adversary::new(
                &mut rng,
                model.default_param_box(),
                model.default_rate_box(),
                period,
            );
            integrate(
                &model,
                x,
                &u,
                &|t, th| adv.at(t, th),
                (period, 100),
                &mut |p| {
                    for (i, (v, b)) in p.iter().zip(&xb).enumerate() {
                        assert!(
                        b.contains(*v),
                        "{}: state {i} = {v} outside {b} from {x:?} with u = {u:?} (T = {period})",
                        model.name()
                    );
                    }
                    checked += 1;
                },
            );
        }
    }
    checked
}

#[test]
fn the_enclosure_over_the_period_contains_simulated_trajectories() {
    let mut rng = Rng::new(7);
    let acc_states: Vec<Vec<f64>> = (0..40)
        .map(|_| vec![rng.uniform(0.0, 35.0), rng.uniform(0.0, 100.0)])
        .collect();
    let shoulder_states: Vec<Vec<f64>> = (0..40)
        .map(|_| {
            (0..6)
                .map(|i| {
                    if i < 3 {
                        rng.uniform(-1.0, 1.0)
                    } else {
                        rng.uniform(-5.0, 5.0)
                    }
                })
                .collect()
        })
        .collect();
    let drift_states: Vec<Vec<f64>> = (0..40).map(|_| vec![rng.uniform(-1.0, 1.0)]).collect();
    for period in [0.01, 0.1] {
        let mut total = 0;
        total += check_enclosure(AccKnownMass::default(), &acc_states, period, 1);
        total += check_enclosure(AccUnknownMass::default(), &acc_states, period, 2);
        total += check_enclosure(
            Shoulder::default(),
            &shoulder_states[..20],
            period / 10.0,
            3,
        );
        total += check_enclosure(Drift::default(), &drift_states, period, 4);
        total += check_enclosure(DriftAffine::default(), &drift_states, period, 5);
        assert!(total > 10_000, "{total} points checked");
    }
}

const T: f64 = 0.1;

/// The closed loop of the single integrator at 10 Hz, the drift at its worst corner (a = 1, or a moving
/// adversarially for the affine model), the nominal input 10 (into the wall) and, if `period`, the rows over
/// the period. Returns min h over every integration point and the number of steps not solved.
fn drift_loop<M: Model + Clone>(model: M, period: bool, x0: f64) -> (f64, usize) {
    let mut f = SafetyFilter::new(model.clone()).expect("filter");
    if period {
        f.set_sample_period(Some(T)).expect("period");
    }
    let cfg = SimConfig {
        control_period: T,
        substeps: 200,
        duration: 3.0,
    };
    assert_eq!(f.sample_period().is_some(), period);
    let moving = model.default_rate_box()[0].hi > 0.0;
    let traj = simulate(
        &model,
        &[x0],
        |t, th: &mut [f64]| {
            th[0] = if moving {
                1.0 - 0.25 * (t % 2.0 - 1.0).abs()
            } else {
                1.0
            }
        },
        |_t, x: &[f64], u: &mut [f64]| f.filter(x, &[10.0], u),
        &[-10.0],
        &cfg,
    )
    .expect("simulation");
    (traj.min_h(0), traj.failures() + traj.fallbacks())
}

#[test]
fn the_single_integrator_dips_between_samples_without_the_period_and_not_with_it() {
    // h(x0) = 0.36: the row at the sample allows ẋ ≈ 15 h, so h ends the period at about h (1 − 1.5).
    for (name, model_dip, model_safe) in [
        (
            "MM",
            drift_loop(Drift::default(), false, 0.64),
            drift_loop(Drift::default(), true, 0.64),
        ),
        (
            "L",
            drift_loop(DriftAffine::default(), false, 0.64),
            drift_loop(DriftAffine::default(), true, 0.64),
        ),
    ] {
        let (dip, _) = model_dip;
        assert!(
            dip < -0.1,
            "{name}: without the period the true h must dip (min h = {dip})"
        );
        let (min_h, bad) = model_safe;
        assert_eq!(bad, 0, "{name}: every step with the period is solved");
        assert!(min_h >= 0.0, "{name}: with the period min h = {min_h}");
        println!("{name}: min h {dip:.4} without the period, {min_h:.4} with it");
    }
    // From many starts inside the safe set.
    for k in 0..20 {
        let x0 = -1.0 + 1.95 * k as f64 / 19.0;
        let (min_h, bad) = drift_loop(Drift::default(), true, x0);
        assert!(
            min_h >= 0.0 && bad == 0,
            "x0 = {x0}: min h {min_h}, {bad} bad steps"
        );
    }
}

#[test]
fn bad_periods_are_typed_errors() {
    let mut f = SafetyFilter::new(AccKnownMass::default()).unwrap();
    for bad in [0.0, -0.01, f64::NAN, f64::INFINITY] {
        let e = f.set_sample_period(Some(bad)).unwrap_err();
        assert!(
            matches!(e, FilterError::InvalidSamplePeriod { .. }),
            "{bad}: {e}"
        );
        assert_eq!(f.sample_period(), None);
    }
    f.set_sample_period(Some(0.01)).unwrap();
    assert_eq!(f.sample_period(), Some(0.01));
    assert!(f.set_sample_period(Some(-1.0)).is_err());
    assert_eq!(
        f.sample_period(),
        Some(0.01),
        "a rejected period leaves the old one"
    );
    f.set_sample_period(None).unwrap();
    assert_eq!(f.sample_period(), None);
    assert!(f.period_state_box().is_none());

    // A period far too long for the dynamics: the enclosure does not close (the ACC's distance grows with
    // the speed difference, the speed with the force; at 1000 s nothing fits).
    let mut c = RobustController::new(AccKnownMassAffine::default()).unwrap();
    c.set_sample_period(Some(1e3)).unwrap();
    let e = c.control(&[20.0, 50.0], &[0.0], &mut [0.0]).unwrap_err();
    match &e {
        FilterError::SamplePeriodEnclosure { period, states } => {
            assert_eq!(*period, 1e3);
            assert!(!states.is_empty(), "{e}");
        }
        other => panic!("expected SamplePeriodEnclosure, got {other}"),
    }
    assert!(c.last_status().is_none());
}

#[test]
fn a_model_without_state_box_enclosures_cannot_have_a_period() {
    let mut f = SafetyFilter::new(HandWritten(Drift::default())).unwrap();
    let e = f.set_sample_period(Some(0.01)).unwrap_err();
    assert!(matches!(e, FilterError::NoStateBox { .. }), "{e}");
    assert_eq!(f.sample_period(), None);
}

#[test]
fn the_rows_over_the_period_are_never_looser_than_at_the_sample() {
    // MM: the lower bound of q over X_T ∋ x is at most the one at x, and [L_g h] over X_T covers the point
    // one; the solved input satisfies the point row too.
    let mut rng = Rng::new(11);
    let mut point = SafetyFilter::new(AccKnownMass::default()).unwrap();
    let mut period = SafetyFilter::new(AccKnownMass::default()).unwrap();
    period.set_sample_period(Some(0.1)).unwrap();
    let mut solved = 0;
    for _ in 0..200 {
        let x = [rng.uniform(5.0, 25.0), rng.uniform(10.0, 80.0)];
        let (mut u, mut v) = ([0.0], [0.0]);
        point.filter(&x, &[2000.0], &mut u).unwrap();
        let st = period.filter(&x, &[2000.0], &mut v).unwrap();
        if st == ControlStatus::Solved {
            solved += 1;
            // The answer over the period, checked against the point rows.
            point.assemble(&x).unwrap();
            assert!(
                point.margin(0, &v).unwrap() >= -1e-9 * 4855.95,
                "{x:?}: {v:?}"
            );
            assert!(
                v[0] <= u[0] + 1e-6 * 4855.95,
                "{x:?}: {v:?} looser than {u:?}"
            );
        }
    }
    assert!(solved > 100, "{solved}");
}

/// The known-mass ACC under the filter with the period set to the simulator's, from a start of robust margin
/// `h0`: (min h over every integration point, steps not solved).
fn acc_loop(seed: u64, affine: bool, period: f64) -> (f64, usize) {
    let acc = AccKnownMass::default();
    let mut rng = Rng::new(500 + seed);
    let duration = 20.0;
    let scenario = Scenario::random(
        &mut rng,
        acc.default_param_box(),
        acc.default_rate_box(),
        (seed % 3) as usize,
        duration,
    );
    let v0 = rng.uniform(10.0, 14.0);
    let h0 = rng.uniform(0.01, 2.0);
    let x0 = [v0, acc.tc * (v0 - 10.0) + h0];
    let nominal = CruiseController::default();
    let mut mm = SafetyFilter::new(acc.clone()).unwrap();
    let mut l = SafetyFilter::new(AccKnownMassAffine::default()).unwrap();
    mm.set_sample_period(Some(period)).unwrap();
    l.set_sample_period(Some(period)).unwrap();
    let cfg = SimConfig {
        control_period: period,
        substeps: 20,
        duration,
    };
    let traj = simulate(
        &acc,
        &x0,
        |t, th: &mut [f64]| scenario.theta(t, th),
        |_t, x: &[f64], u: &mut [f64]| {
            let k = [nominal.control(&acc, x)];
            if affine {
                l.filter(x, &k, u)
            } else {
                mm.filter(x, &k, u)
            }
        },
        &[-4855.95],
        &cfg,
    )
    .expect("simulation");
    (traj.min_h(0), traj.failures() + traj.fallbacks())
}

#[test]
fn the_acc_with_the_period_stays_safe_at_every_integration_point() {
    // A few runs here (the campaign of 1000 per configuration is elsewhere): every run starts robustly safe,
    // and every run whose steps were all solved keeps h ≥ 0 at every integration point, with no ε.
    for period in [0.01, 0.1] {
        for affine in [false, true] {
            let mut solved_runs = 0;
            let mut worst = f64::INFINITY;
            for seed in 0..12 {
                let (min_h, bad) = acc_loop(seed, affine, period);
                if bad == 0 {
                    solved_runs += 1;
                    worst = worst.min(min_h);
                    assert!(
                        min_h >= 0.0,
                        "T = {period}, L = {affine}, seed {seed}: min h {min_h}"
                    );
                }
            }
            println!("T = {period}, L = {affine}: {solved_runs}/12 runs solved throughout, min h {worst:.5}");
            assert!(
                solved_runs >= 9,
                "T = {period}, L = {affine}: {solved_runs}/12 solved runs"
            );
        }
    }
}
