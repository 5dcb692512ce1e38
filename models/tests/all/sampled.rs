//! Safe between samples: the closed loops of the adaptive cruise control with the robust rows built over the
//! whole control period ([`rcbf::ControlCore::set_sample_period`]), against the rows at the sampled state only.
//!
//! Every run of `rcbf_models::sampled` (its module documentation gives the draws): 1000 adversarial θ*(t) per
//! model and method (the lead's speed at its rate bound ±0.5 m/s² switching at random times, or a sine at the
//! rate bound, or a corner of Θ held constant; all inside Θ and Θ_d), from a start where the rows of the period
//! are met by full braking, the QP (17) with rCBF-MM + rCLF-MM and with rCBF-L + rCLF-L, the input held over the
//! period, RK4 with 4 (T = 10 ms) or 20 (T = 100 ms) steps per period. The claim tested: with the period on,
//! min over every integration point of the true h(x(t), θ*(t)) ≥ 0, with no tolerance, in every run.
//!
//! Where the rows at the sampled state dip, and where they do not. The robust row of the ACC is met for the
//! worst θ of Θ × Θ_d: v_l at 10 m/s and falling at 0.5 m/s². No admissible θ*(t) can sit there for any
//! length of time (v_l cannot fall below 10), so along every true trajectory ḣ + γh has a slack of up to
//! T_c·0.5 = 0.9 m/s, and that slack covers what the state can move in a period. Moreover on the boundary
//! h = 0 with d ≥ 0 the ego is at least as fast as the lead, and there the held braking input only gets more
//! conservative over the period (d/dt of ḣ + γh is ≈ (v − v_l)/T_c ≥ 0 with the row active). So the robust
//! rows at the samples show no dip at T = 100 ms either (the same runs in `examples/sampled.rs`, docs/sampled.md:
//! none below 0); an absence is not a claim to assert, and these campaigns assert only the guarantee. The dip
//! does exist where a controller uses a rate it cannot rely on over the period: the oracle CBF, which builds
//! its row at θ̇*(t_k), dips when the lead reverses within a period. So the oracle is the test that can fail:
//! without the period it dips below 0 (asserted), with it — the robust controller over the box Θ_k that θ*(t)
//! can reach within one period, `SampledOracle` — it does not.
//!
//! The costs of the tightening (closest approach, tracking error, fallback steps) are tabulated by
//! `examples/sampled.rs` (docs/sampled.md). The numbers are printed:
//! `cargo test -p rcbf-models --test all sampled:: -- --nocapture`.

use rcbf_models::baselines::scenario_rate;
use rcbf_models::sampled::{oracle, setup, trajectory, Family, Method, Outcome, Timing};
use rcbf_models::scenario::{Profile, Scenario};

/// Runs per model, method and period.
const RUNS: u64 = 1000;
/// Runs of the oracle campaign (its sound version rebuilds a QP at every step: see `SampledOracle`).
const ORACLE_RUNS: u64 = 200;
const FAST: Timing = Timing {
    period: 0.01,
    substeps: 4,
    duration: 5.0,
};
const SLOW: Timing = Timing {
    period: 0.1,
    substeps: 20,
    duration: 10.0,
};

/// What a set of runs showed.
#[derive(Debug)]
struct Tally {
    runs: u64,
    /// Runs whose min h over every integration point is below 0.
    below_zero: u64,
    /// The smallest min h and its seed.
    worst: (f64, u64),
    fallback_steps: usize,
    failed_steps: usize,
    /// Σ over runs of the run's mean |v − v_d| and mean h.
    tracking: f64,
    mean_h: f64,
}

impl Tally {
    fn new() -> Tally {
        Tally {
            runs: 0,
            below_zero: 0,
            worst: (f64::INFINITY, 0),
            fallback_steps: 0,
            failed_steps: 0,
            tracking: 0.0,
            mean_h: 0.0,
        }
    }

    fn add(&mut self, seed: u64, o: &Outcome) {
        self.runs += 1;
        self.below_zero += u64::from(o.min_h < 0.0);
        if o.min_h < self.worst.0 {
            self.worst = (o.min_h, seed);
        }
        self.fallback_steps += o.fallbacks;
        self.failed_steps += o.failures;
        self.tracking += o.tracking;
        self.mean_h += o.mean_h;
    }

    fn print(&self, what: &str) {
        println!(
            "{what:<44} runs {:>4}: min h < 0 in {:>4}, worst {:>10.6} m (seed {:>4}); fallback steps {:>5}, \
             failed {:>3}; mean |v - v_d| {:.4} m/s, mean h {:.4} m",
            self.runs,
            self.below_zero,
            self.worst.0,
            self.worst.1,
            self.fallback_steps,
            self.failed_steps,
            self.tracking / self.runs as f64,
            self.mean_h / self.runs as f64,
        );
    }
}

/// The runs of `method` at `timing`, with the rows over the period (`tightened`) or at the sampled state, all
/// from starts where the rows of the period can be met.
fn campaign(family: Family, method: Method, timing: &Timing, tightened: bool, runs: u64) -> Tally {
    let mut t = Tally::new();
    for seed in 0..runs {
        let s = setup(family, seed, timing.duration, Some(timing.period));
        t.add(
            seed,
            &Outcome::of(&trajectory(family, method, &s, timing, tightened)),
        );
    }
    t.print(&format!(
        "{} {} T = {} s {}",
        family.name(),
        method.name(),
        timing.period,
        if tightened {
            "rows over the period"
        } else {
            "rows at the samples"
        }
    ));
    t
}

/// The claim: no run below 0 at any integration point, and no controller error.
fn assert_safe(t: &Tally, what: &str) {
    assert_eq!(
        t.below_zero, 0,
        "{what}: {} runs dip below 0, the worst to {} (seed {})",
        t.below_zero, t.worst.0, t.worst.1
    );
    assert!(t.worst.0 >= 0.0);
    assert_eq!(t.failed_steps, 0, "{what}: the controller failed");
}

fn robust(family: Family, timing: &Timing) {
    for method in [Method::Mm, Method::L] {
        let on = campaign(family, method, timing, true, RUNS);
        assert_eq!(on.runs, RUNS);
        assert_safe(&on, &format!("{} {}", family.name(), method.name()));
    }
}

#[test]
fn known_mass_stays_safe_between_samples_at_10_ms() {
    robust(Family::Known, &FAST);
}

#[test]
fn known_mass_stays_safe_between_samples_at_100_ms() {
    robust(Family::Known, &SLOW);
}

#[test]
fn unknown_mass_stays_safe_between_samples_at_10_ms() {
    robust(Family::Unknown, &FAST);
}

#[test]
fn unknown_mass_stays_safe_between_samples_at_100_ms() {
    robust(Family::Unknown, &SLOW);
}

/// The oracle campaign at T = 100 ms: its row at θ̇*(t_k) dips below 0 in many runs, the sound oracle with the
/// period in none.
#[test]
fn the_oracle_dips_between_samples_unless_its_rows_cover_the_period() {
    let off = campaign(Family::Known, Method::Oracle, &SLOW, false, ORACLE_RUNS);
    assert!(
        off.below_zero >= ORACLE_RUNS / 10 && off.worst.0 < -0.05,
        "the oracle at 100 ms was expected to dip: {off:?}"
    );
    let on = campaign(Family::Known, Method::Oracle, &SLOW, true, ORACLE_RUNS);
    assert_safe(&on, "oracle with the period");
}

/// The two runs of `models/tests/baselines.rs` ((c) a lead at 13 m/s, (d) a lead braking at the rate bound
/// from 13 m/s, reflecting at 10; least friction; x0 = (14 m/s, 2.1 m)), where the oracle dips by 7.4e-4 m at
/// T = 10 ms in (d): at 10 ms and at 100 ms, the oracle with the period stays at h ≥ 0 in both, and in (d)
/// the oracle without it dips (asserted; in (c), a lead at constant speed, its rate is right over every
/// period and it does not).
#[test]
fn the_oracle_of_figure_1_stays_safe_with_the_period() {
    let lead = |vl: Profile| Scenario {
        profiles: vec![
            Profile::Constant(0.05),
            Profile::Constant(4.0),
            Profile::Constant(0.2),
            vl,
        ],
    };
    let braking = Profile::BangBang {
        start: 13.0,
        sign: -1.0,
        switches: vec![],
        lo: 10.0,
        hi: 16.0,
        up: 0.5,
        down: -0.5,
    };
    let x0 = [14.0, 2.1];
    for (name, sc, dips) in [
        ("(c) constant lead", lead(Profile::Constant(13.0)), false),
        ("(d) braking lead", lead(braking), true),
    ] {
        for period in [0.01, 0.1] {
            let timing = Timing {
                period,
                substeps: (period / 0.001).round() as usize,
                duration: 20.0,
            };
            let run = |tightened| {
                oracle(
                    |t, th| sc.theta(t, th),
                    |t, r| scenario_rate(&sc, t, r),
                    &x0,
                    &timing,
                    tightened,
                )
            };
            let (off, on) = (run(false), run(true));
            println!(
                "{name}, T = {period} s: oracle min h {:.6} m, with the period {:.6} m ({} fallback steps)",
                off.min_h(0),
                on.min_h(0),
                on.fallbacks()
            );
            if dips {
                assert!(off.min_h(0) < 0.0, "{name}, T = {period}: no dip to show");
            }
            assert!(
                on.min_h(0) >= 0.0,
                "{name}, T = {period}: the oracle with the period dips to {}",
                on.min_h(0)
            );
            assert_eq!(on.failures(), 0);
        }
    }
}
