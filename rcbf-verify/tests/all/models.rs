//! The verifier on every generated model with a barrier (the known-mass ACC has its own test, `acc.rs`), the
//! tutorial's model and the funnel: 10^5 random states (with random θ, θ̇) in the proven cells of each have a
//! robust input, and every reported counterexample is re-checked at its state and is below 0.
//!
//! The budgets are smaller than those of the table in docs/verify.md (examples/verify_models.rs): the checks do
//! not need the finest cells, only cells of every class.

use crate::common;

use rcbf_interval::Interval;
use rcbf_models::synthetic::{SyntheticP1, SyntheticP16, SyntheticP4, SyntheticP64};
use rcbf_models::{
    AccUnknownMass, AccUnknownMassAffine, AccUnknownMassPacejka, Funnel, Shoulder, ShoulderAffine,
};
use rcbf_runtime::Model;
use rcbf_verify::{verify, Config, JointStatus, Report};

// The tutorial's model (examples/tutorial.rs), declared again: tests cannot import an example.
rcbf::rcbf_model! {
    /// A point robot in the plane avoiding a disc whose centre is uncertain and drifting.
    pub model Tutorial {
        state px, py;
        region px in [-5, 5], py in [-3, 3];
        input vx in [-1.0, 1.0], vy in [-1.0, 1.0];
        param ox in [-0.3, 0.3], rate in [-0.06, 0.06];
        param oy in [-0.3, 0.3], rate in [-0.06, 0.06];
        const r = 1.0;
        const gamma = 1.0;

        f = [0, 0];
        g = [[1, 0], [0, 1]];

        barrier clearance = (px - ox)^2 + (py - oy)^2 - r^2, alpha(h) = gamma*h;
    }
}

const SAMPLES: usize = 100_000;

fn iv(lo: f64, hi: f64) -> Interval {
    Interval::new(lo, hi)
}

fn check(model: &(dyn Model + Sync), config: Config<'_>, seed: u64) -> Report {
    let report = verify(model, &config).expect("verify runs");
    println!("{report}");
    let proven = common::check_proven(model, &report, SAMPLES, seed);
    assert_eq!(proven, SAMPLES, "{}: no proven cell", model.name());
    let n = common::check_counterexamples(model, &report);
    println!(
        "{}: {proven} states checked, {n} counterexamples re-checked",
        model.name()
    );
    report
}

/// The ACC models declare v ∈ [0, 35], d ∈ [0, 100]: the default region.
fn acc() -> Config<'static> {
    Config::new().max_depth(14)
}

#[test]
fn unknown_mass_acc() {
    let models: [&(dyn Model + Sync); 3] = [
        &AccUnknownMass::default(),
        &AccUnknownMassPacejka::default(),
        &AccUnknownMassAffine::default(),
    ];
    for (k, model) in models.into_iter().enumerate() {
        let report = check(model, acc(), 20 + k as u64);
        assert_eq!(
            report.exit_code(),
            1,
            "the ACC fails at high speed close to the lead"
        );
        assert!(report.barriers[0].counterexamples > 0);
    }
}

#[test]
fn shoulder() {
    let models: [&(dyn Model + Sync); 2] = [&Shoulder::default(), &ShoulderAffine::default()];
    for (k, model) in models.into_iter().enumerate() {
        // The declared region: |φ_i| ≤ 1.1, |w_i| ≤ 6.5.
        let config = Config::new().max_cells(60_000);
        let report = check(model, config, 30 + k as u64);
        // The documented failure near φ = φ_max at small positive w (or its mirror).
        assert_eq!(report.exit_code(), 1);
        for b in &report.barriers {
            assert!(b.counterexamples > 0, "{}: {}", model.name(), b.name);
        }
    }
}

#[test]
fn synthetic_family() {
    let models: [&(dyn Model + Sync); 4] = [
        &SyntheticP1::default(),
        &SyntheticP4::default(),
        &SyntheticP16::default(),
        &SyntheticP64::default(),
    ];
    for (k, model) in models.into_iter().enumerate() {
        let config = Config::new()
            .region(&[iv(-3.0, 3.0), iv(-3.0, 3.0)])
            .max_depth(16);
        let report = check(model, config, 40 + k as u64);
        assert_eq!(report.exit_code(), 0, "{}", model.name());
    }
}

#[test]
fn tutorial() {
    let report = check(&Tutorial::default(), Config::new().max_depth(16), 50);
    // Where px or py lies in the obstacle's interval, L_g h's enclosure contains 0 in that input and the band
    // reaches into the nominal obstacle: the robust row cannot always be met there.
    assert_eq!(report.exit_code(), 1);
}

#[test]
fn funnel_joint() {
    let config = Config::new().band(0.3).max_depth(16);
    let model = Funnel::default();
    let report = check(&model, config, 60);
    for b in &report.barriers {
        assert_eq!(b.counterexamples, 0, "each wall alone is a robust CBF");
    }
    let j = report.joint.as_ref().unwrap();
    assert!(j.counterexamples > 0 && j.fractions.proven > 0.0);
    // Joint counterexamples only below y = (c_max − 1)/γ = 0.3; jointly proven cells only above it.
    for c in &j.worst {
        assert!(c.x[1] < 0.3, "{c:?}");
    }
    for leaf in &report.leaves {
        if leaf.joint == JointStatus::Proven {
            assert!(leaf.cell[1].lo >= 0.3, "{:?}", leaf.cell);
        }
    }
}
