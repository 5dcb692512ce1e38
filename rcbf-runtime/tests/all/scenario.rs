//! The seeded scenarios of `rcbf_runtime::scenario` stay inside Θ and Θ_d (dense sampling, many seeds, exact
//! comparisons), and the simulator reports a θ*(t) that leaves them.

use rcbf_runtime::scenario::{Kind, Profile, Rng, Scenario, ScenarioError};
use rcbf_runtime::{
    simulate, simulate_with, BarrierEnclosure, BarrierPoint, Interval, LyapunovEnclosure,
    LyapunovPoint, Model, ParamSets, RateEvidence, SimConfig, SimError,
};

/// ẋ = Σ θ_i − x + u with a constant barrier, over the given boxes: the dynamics are irrelevant, the model
/// carries Θ and Θ_d into the simulator.
struct Drift {
    theta: &'static [Interval],
    rate: &'static [Interval],
    names: &'static [&'static str],
}

impl Drift {
    fn new(theta: &[Interval], rate: &[Interval]) -> Drift {
        let names: Vec<String> = (0..theta.len()).map(|i| format!("p{i}")).collect();
        Drift::named(theta, rate, &names)
    }

    fn named(theta: &[Interval], rate: &[Interval], names: &[String]) -> Drift {
        let names: Vec<&'static str> = names
            .iter()
            .map(|n| &*Box::leak(n.clone().into_boxed_str()))
            .collect();
        Drift {
            theta: Box::leak(theta.to_vec().into_boxed_slice()),
            rate: Box::leak(rate.to_vec().into_boxed_slice()),
            names: Box::leak(names.into_boxed_slice()),
        }
    }
}

const U: [Interval; 1] = [Interval::new(-1.0, 1.0)];

impl Model for Drift {
    fn name(&self) -> &'static str {
        "drift"
    }
    fn state_names(&self) -> &'static [&'static str] {
        &["x"]
    }
    fn input_names(&self) -> &'static [&'static str] {
        &["u"]
    }
    fn param_names(&self) -> &'static [&'static str] {
        self.names
    }
    fn barrier_names(&self) -> &'static [&'static str] {
        &["always"]
    }
    fn has_lyapunov(&self) -> bool {
        false
    }
    fn default_input_box(&self) -> &'static [Interval] {
        &U
    }
    fn default_param_box(&self) -> &'static [Interval] {
        self.theta
    }
    fn default_rate_box(&self) -> &'static [Interval] {
        self.rate
    }
    fn f(&self, x: &[f64], theta: &[f64], out: &mut [f64]) {
        out[0] = theta.iter().sum::<f64>() - x[0];
    }
    fn g(&self, _x: &[f64], _theta: &[f64], out: &mut [f64]) {
        out[0] = 1.0;
    }
    fn barrier(&self, _i: usize, _x: &[f64], _theta: &[f64]) -> f64 {
        1.0
    }
    fn barrier_point(
        &self,
        i: usize,
        x: &[f64],
        theta: &[f64],
        _theta_dot: &[f64],
        _lg_h: &mut [f64],
        _dh_dtheta: &mut [f64],
    ) -> BarrierPoint {
        BarrierPoint {
            h: self.barrier(i, x, theta),
            ..Default::default()
        }
    }
    fn barrier_method(&self, _i: usize) -> rcbf_runtime::BarrierMethod {
        rcbf_runtime::BarrierMethod::MixedMonotone
    }
    fn barrier_affine(
        &self,
        _i: usize,
        _x: &[f64],
        _phi: &mut [f64],
        _rho: &mut [f64],
        _psi: &mut [f64],
        _tau: &mut [f64],
    ) -> Option<f64> {
        None
    }
    fn lyapunov_affine(
        &self,
        _x: &[f64],
        _phi: &mut [f64],
        _rho: &mut [f64],
        _tau: &mut [f64],
    ) -> Option<f64> {
        None
    }
    fn barrier_bounding(&self, _i: usize) -> rcbf_runtime::Bounding {
        rcbf_runtime::Bounding::default()
    }
    fn barrier_enclosure(
        &self,
        _i: usize,
        _x: &[f64],
        _boxes: rcbf_runtime::ParamBoxes<'_>,
        _bounding: rcbf_runtime::Bounding,
        _lg_h: &mut [Interval],
        _dh_dtheta: &mut [Interval],
    ) -> BarrierEnclosure {
        let z = Interval::point(0.0);
        BarrierEnclosure {
            h: z,
            alpha_h: z,
            lf_h: z,
            lf_h_alpha: z,
            rate_term: z,
            q: z,
        }
    }
    fn barrier_row(
        &self,
        _i: usize,
        _x: &[f64],
        _boxes: rcbf_runtime::ParamBoxes<'_>,
        _bounding: rcbf_runtime::Bounding,
        _lg_h: &mut [Interval],
    ) -> Interval {
        Interval::point(0.0)
    }
    fn lyapunov(&self, _x: &[f64], _theta: &[f64]) -> Option<f64> {
        None
    }
    fn lyapunov_point(
        &self,
        _x: &[f64],
        _theta: &[f64],
        _lg_v: &mut [f64],
    ) -> Option<LyapunovPoint> {
        None
    }
    fn lyapunov_enclosure(
        &self,
        _x: &[f64],
        _theta: &[Interval],
        _lg_v: &mut [Interval],
    ) -> Option<LyapunovEnclosure> {
        None
    }
}

fn iv(lo: f64, hi: f64) -> Interval {
    Interval::new(lo, hi)
}

/// Boxes that stress the constructions: asymmetric and one-sided rates, a zero rate, a point box, a narrow box
/// at a large magnitude, tiny magnitudes, the ACC's lead speed and the shoulder's damping.
fn boxes() -> (Vec<Interval>, Vec<Interval>) {
    (
        vec![
            iv(10.0, 16.0),
            iv(2.0, 4.0),
            iv(-1.0, 1.0),
            iv(0.05, 0.15),
            iv(-3.1416e-6, 3.1416e-6),
            iv(1e6, 1e6 + 1e-3),
            iv(0.1, 0.7),
            iv(5.0, 5.0),
            iv(-0.3, 0.2),
        ],
        vec![
            iv(-0.5, 0.5),
            iv(-1.0, 1.0),
            iv(-3.0, 0.25),
            iv(0.0, 0.0),
            iv(-1e-5, 1e-5),
            iv(-2.0, 2.0),
            iv(0.0, 0.4),
            iv(-1.0, 1.0),
            iv(-0.1, 7.0),
        ],
    )
}

const HORIZON: f64 = 20.0;

/// Sample times of a profile: a dense grid past the horizon, a time before the start, and every knot of a
/// piecewise-linear profile with its neighbours.
fn times(p: &Profile) -> Vec<f64> {
    let mut ts: Vec<f64> = (0..=4000)
        .map(|k| k as f64 * (1.2 * HORIZON / 4000.0))
        .collect();
    ts.push(-1.0);
    if let Profile::Linear { t, .. } = p {
        for &tk in t {
            ts.extend([tk.next_down(), tk, tk.next_up()]);
        }
    }
    ts
}

#[test]
fn every_generator_stays_inside_the_boxes() {
    let (theta, rate) = boxes();
    let mut moved = [0usize; Kind::ALL.len()];
    for (k, &kind) in Kind::ALL.iter().enumerate() {
        for seed in 0..100 {
            let s = Scenario::generate(kind, seed, &theta, &rate, HORIZON).unwrap();
            assert_eq!(s.kind(), Some(kind));
            s.check(&theta, &rate)
                .unwrap_or_else(|e| panic!("{kind:?} seed {seed}: {e}"));
            for (i, ((p, b), r)) in s.profiles().iter().zip(&theta).zip(&rate).enumerate() {
                let first = p.value(0.0);
                for t in times(p) {
                    let v = p.value(t);
                    assert!(
                        b.contains(v),
                        "{kind:?} seed {seed} p{i} t={t}: {v:e} not in {b}"
                    );
                    if v != first {
                        moved[k] += 1;
                    }
                    let d = p.rate(t);
                    assert!(
                        r.contains(d),
                        "{kind:?} seed {seed} p{i} t={t}: rate {d:e} not in {r}"
                    );
                }
            }
        }
    }
    // The time-varying kinds do vary, the constant ones do not.
    for (k, kind) in Kind::ALL.iter().enumerate() {
        let varying = !matches!(kind, Kind::Constant | Kind::Corner);
        assert_eq!(
            moved[k] > 0,
            varying,
            "{kind:?}: {} moving samples",
            moved[k]
        );
    }
}

#[test]
fn every_generator_passes_the_simulators_checks() {
    let (theta, rate) = boxes();
    let model = Drift::new(&theta, &rate);
    let cfg = SimConfig {
        control_period: 0.05,
        substeps: 4,
        duration: HORIZON + 2.0,
    };
    for &kind in &Kind::ALL {
        for seed in 0..40 {
            let mut s = Scenario::generate(kind, 1000 + seed, &theta, &rate, HORIZON).unwrap();
            let traj = simulate_with(
                &model,
                &[0.0],
                &mut s,
                ParamSets::declared(&model),
                |_t, _x: &[f64], u: &mut [f64]| {
                    u[0] = 0.0;
                    Ok::<(), String>(())
                },
                &[0.0],
                &cfg,
            )
            .unwrap_or_else(|e| panic!("{kind:?} seed {seed}: {e}"));
            assert_eq!(traj.records.len(), 440);
            // The closure path (values only, rates by difference quotients) accepts it as well.
            simulate(
                &model,
                &[0.0],
                |t, th| s.theta(t, th),
                |_t, _x: &[f64], u: &mut [f64]| {
                    u[0] = 0.0;
                    Ok::<(), String>(())
                },
                &[0.0],
                &cfg,
            )
            .unwrap_or_else(|e| panic!("{kind:?} seed {seed}, as a closure: {e}"));
        }
    }
}

#[test]
fn generators_are_deterministic_and_the_rates_reach_their_bounds() {
    let (theta, rate) = boxes();
    for &kind in &Kind::ALL {
        let a = Scenario::generate(kind, 7, &theta, &rate, HORIZON).unwrap();
        let b = Scenario::generate(kind, 7, &theta, &rate, HORIZON).unwrap();
        let c = Scenario::generate(kind, 8, &theta, &rate, HORIZON).unwrap();
        assert_eq!(a, b, "{kind:?}");
        assert_ne!(a, c, "{kind:?}");
    }
    // Bang-bang and triangle slopes sit at the rate bounds (up to the rounding of the knots).
    for kind in [Kind::BangBang, Kind::Triangle] {
        let s = Scenario::generate(kind, 3, &theta[..1], &rate[..1], HORIZON).unwrap();
        let Profile::Linear { slope, .. } = &s.profiles()[0] else {
            panic!("{kind:?}: {:?}", s.profiles()[0]);
        };
        for &v in slope {
            let gap = (v.abs() - 0.5).abs();
            assert!(gap < 1e-9, "{kind:?}: slope {v} is not at the bound 0.5");
        }
    }
    // Corners: 2^p distinct, every value an end of its interval.
    let small = &theta[..3];
    let mut seen = Vec::new();
    let mut out = [0.0; 3];
    for k in 0..8 {
        let s = Scenario::corner(small, k).unwrap();
        s.theta(1.0, &mut out);
        for (v, b) in out.iter().zip(small) {
            assert!(*v == b.lo || *v == b.hi);
        }
        assert!(!seen.contains(&out));
        seen.push(out);
    }
}

#[test]
fn generators_reject_bad_boxes() {
    let ok = [iv(0.0, 1.0)];
    let zero = [iv(0.0, 0.0)];
    let e = |theta: &[Interval], rate: &[Interval], h: f64| {
        Scenario::generate(Kind::Sine, 1, theta, rate, h).unwrap_err()
    };
    assert!(matches!(
        e(&ok, &[iv(0.1, 0.2)], 1.0),
        ScenarioError::RateExcludesZero { param: 0, .. }
    ));
    assert!(matches!(
        e(&[iv(1.0, 0.0)], &zero, 1.0),
        ScenarioError::InvalidBox {
            which: "parameter",
            ..
        }
    ));
    assert!(matches!(
        e(&ok, &[iv(f64::NAN, 1.0)], 1.0),
        ScenarioError::InvalidBox { which: "rate", .. }
    ));
    assert!(matches!(
        e(&ok, &zero, f64::INFINITY),
        ScenarioError::Horizon(_)
    ));
    assert!(matches!(e(&ok, &[], 1.0), ScenarioError::Dimension(_)));
    // A hand-made sine too fast for its rate box fails the check.
    let fast = Scenario::from_profiles(vec![Profile::Sine {
        c: 0.5,
        a: 0.5,
        w: 3.0,
        phase: 0.0,
    }]);
    assert!(matches!(
        fast.check(&ok, &[iv(-1.0, 1.0)]),
        Err(ScenarioError::Outside { param: 0, .. })
    ));
    assert!(fast.check(&ok, &[iv(-1.5, 1.5)]).is_ok());
}

#[test]
fn the_rng_is_splitmix64() {
    // The first outputs of SplitMix64 from seed 0 (the reference sequence of its published definition).
    let mut r = Rng::new(0);
    assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
    assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    let mut r = Rng::new(5);
    for _ in 0..10_000 {
        let v = r.uniform(-2.0, 3.0);
        assert!((-2.0..=3.0).contains(&v));
        assert!((0.0..1.0).contains(&r.unit()));
        assert!(r.below(7) < 7);
    }
}

fn hold(_t: f64, _x: &[f64], u: &mut [f64]) -> Result<(), String> {
    u[0] = 0.0;
    Ok(())
}

const CFG: SimConfig = SimConfig {
    control_period: 0.1,
    substeps: 5,
    duration: 2.0,
};

#[test]
fn a_parameter_leaving_its_box_is_reported() {
    let model = Drift::new(&[iv(-1.0, 1.0)], &[iv(-10.0, 10.0)]);
    // Leaves at t = 1.25 by the smallest step: 1 to the next float above it.
    let e = simulate(
        &model,
        &[0.0],
        |t, th| th[0] = if t < 1.25 { 1.0 } else { 1.0f64.next_up() },
        hold,
        &[0.0],
        &CFG,
    )
    .unwrap_err();
    match e {
        SimError::ParamOutside {
            param,
            t,
            value,
            bound,
        } => {
            assert_eq!(param, "p0 (theta[0])");
            // The first sample at or after 1.25 (the stage times are 0.01 apart).
            assert!((1.25..1.26).contains(&t), "{t}");
            assert_eq!(value, 1.0f64.next_up());
            assert_eq!(bound, iv(-1.0, 1.0));
        }
        e => panic!("{e}"),
    }
    // Inside a wider box given to simulate_with, the same trajectory runs.
    let wide = [iv(-2.0, 2.0)];
    let r = simulate_with(
        &model,
        &[0.0],
        &mut |t: f64, th: &mut [f64]| th[0] = if t < 1.25 { 1.0 } else { 1.0f64.next_up() },
        ParamSets {
            theta: &wide,
            rate: model.default_rate_box(),
        },
        hold,
        &[0.0],
        &CFG,
    );
    assert!(r.is_ok(), "{r:?}");
}

#[test]
fn a_rate_leaving_its_box_is_reported() {
    let model = Drift::new(&[iv(-1.0, 1.0)], &[iv(-1.0, 1.0)]);
    // 0.9 sin(5t): inside Θ, rate up to 4.5 > 1, seen by the difference quotients of a closure.
    let e = simulate(
        &model,
        &[0.0],
        |t, th| th[0] = 0.9 * (5.0 * t).sin(),
        hold,
        &[0.0],
        &CFG,
    )
    .unwrap_err();
    match e {
        SimError::RateOutside {
            param,
            t,
            rate,
            bound,
            evidence: RateEvidence::Quotient { since },
        } => {
            assert_eq!(param, "p0 (theta[0])");
            // The first quotient, over the first half sub-step [0, 0.01].
            assert_eq!((since, t), (0.0, 0.01));
            assert!(rate.lo > 1.0, "{rate}");
            assert_eq!(bound, iv(-1.0, 1.0));
        }
        e => panic!("{e}"),
    }
    // A jump inside Θ is an unbounded rate.
    let e = simulate(
        &model,
        &[0.0],
        |t, th| th[0] = if t < 0.5 { 0.0 } else { 0.5 },
        hold,
        &[0.0],
        &CFG,
    )
    .unwrap_err();
    assert!(
        matches!(e, SimError::RateOutside { t, evidence: RateEvidence::Quotient { .. }, .. } if (0.5..0.51).contains(&t)),
        "{e}"
    );
    // The same sine as a scenario reports its own rate, checked exactly at the first sample beyond 1.
    let mut fast = Scenario::from_profiles(vec![Profile::Sine {
        c: 0.0,
        a: 0.9,
        w: 5.0,
        phase: 0.0,
    }]);
    let e = simulate_with(
        &model,
        &[0.0],
        &mut fast,
        ParamSets::declared(&model),
        hold,
        &[0.0],
        &CFG,
    )
    .unwrap_err();
    assert!(
        matches!(e, SimError::RateOutside { t, rate, evidence: RateEvidence::Reported, .. } if t == 0.0 && rate.lo == 4.5),
        "{e}"
    );
    // At the rate bound exactly (a·ω = 1), the quotients are inside: no report.
    let r = simulate(
        &model,
        &[0.0],
        |t, th| th[0] = 0.5 * (2.0 * t).sin(),
        hold,
        &[0.0],
        &CFG,
    );
    assert!(r.is_ok(), "{r:?}");
    // A rate box that excludes 0 makes a constant parameter a violation.
    let model = Drift::new(&[iv(-1.0, 1.0)], &[iv(0.5, 1.0)]);
    let e = simulate(&model, &[0.0], |_t, th| th[0] = 0.0, hold, &[0.0], &CFG).unwrap_err();
    assert!(matches!(e, SimError::RateOutside { .. }), "{e}");
}

#[test]
fn empty_boxes_are_a_configuration_error() {
    let model = Drift::new(&[iv(-1.0, 1.0)], &[iv(-1.0, 1.0)]);
    let bad = [iv(1.0, -1.0)];
    let e = simulate_with(
        &model,
        &[0.0],
        &mut |_t: f64, th: &mut [f64]| th[0] = 0.0,
        ParamSets {
            theta: &bad,
            rate: model.default_rate_box(),
        },
        hold,
        &[0.0],
        &CFG,
    )
    .unwrap_err();
    assert!(matches!(e, SimError::InvalidConfig { .. }), "{e}");
    let e = simulate_with(
        &model,
        &[0.0],
        &mut |_t: f64, th: &mut [f64]| th[0] = 0.0,
        ParamSets {
            theta: &[],
            rate: model.default_rate_box(),
        },
        hold,
        &[0.0],
        &CFG,
    )
    .unwrap_err();
    assert!(matches!(e, SimError::Dimension(_)), "{e}");
}

/// `Trajectory::plot` (feature `plot`; `cargo test -p rcbf-runtime --features plot`, and on in a workspace run
/// through the facade's dev-dependency): both formats written, of a plausible size, with the model's names
/// drawn in Greek where they spell it.
#[cfg(feature = "plot")]
#[test]
fn a_trajectory_plots_to_png_and_svg() {
    let theta = [iv(-1.0, 1.0), iv(2.0, 4.0)];
    let rate = [iv(-1.0, 1.0), iv(-0.5, 0.5)];
    let model = Drift::named(&theta, &rate, &["theta".to_string(), "phi1".to_string()]);
    let mut s = Scenario::generate(Kind::Sine, 4, &theta, &rate, 5.0).unwrap();
    let traj = simulate_with(
        &model,
        &[0.0],
        &mut s,
        ParamSets::declared(&model),
        |t: f64, x: &[f64], u: &mut [f64]| {
            u[0] = (t - x[0]).clamp(-1.0, 1.0);
            Ok::<(), String>(())
        },
        &[0.0],
        &SimConfig {
            control_period: 0.02,
            substeps: 2,
            duration: 5.0,
        },
    )
    .unwrap();
    let dir = std::env::temp_dir().join(format!("rcbf-plot-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let stem = dir.join("run");
    traj.plot(&stem).unwrap();
    let png = std::fs::metadata(dir.join("run.png")).unwrap().len();
    let svg = std::fs::read_to_string(dir.join("run.svg")).unwrap();
    assert!(png > 20_000, "run.png has {png} bytes");
    assert!(svg.len() > 20_000, "run.svg has {} bytes", svg.len());
    for name in [
        "θ*",
        "φ₁*",
        "h always",
        "states x(t)",
        "inputs u(t)",
        "true parameters θ*(t)",
    ] {
        assert!(svg.contains(name), "run.svg does not name {name}");
    }
    // The series: one polyline per state, input, barrier and parameter, at least.
    assert!(svg.matches("<polyline").count() >= 5);
    // A panel per state on request, and an error for a stem in a missing directory.
    let options = rcbf_runtime::plot::PlotOptions {
        panel_per_state: true,
        title: "per state".to_string(),
        ..Default::default()
    };
    traj.plot_with(dir.join("per_state"), &options).unwrap();
    assert!(std::fs::read_to_string(dir.join("per_state.svg"))
        .unwrap()
        .contains("per state"));
    let e = traj.plot(dir.join("missing").join("run")).unwrap_err();
    assert!(
        matches!(e, rcbf_runtime::plot::PlotError::Draw { .. }),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
