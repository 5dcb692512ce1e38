//! Benchmarks of the test kit (`rcbf::testing::check`): the time of one whole check of a model at the kit's
//! default 10 000 points per quantity, on one thread.
//!
//! Run: `cargo bench --bench testing`. One sample is one whole check (hundreds of thousands to millions of
//! model calls), so the sample count is small. The target (every model of `models/` and the
//! tutorial's within 10 s on two cores) is the sum of these figures divided by two, the kit being run on one
//! model per core (`cargo run --release -p rcbf-testing --example check_models` does exactly that).

use divan::black_box;
use rcbf::testing::{check, Config};
use rcbf::Model;
use rcbf_models::synthetic::SyntheticP16;
use rcbf_models::zoo::BoundZoo;
use rcbf_models::{
    AccKnownMass, AccKnownMassAffine, AccUnknownMass, AccUnknownMassAffine, AccUnknownMassPacejka,
    Funnel, Shoulder, ShoulderAffine,
};

fn main() {
    divan::main();
}

/// One check at the default number of points, seed 1, on the declared region or on `states`.
fn run(model: &dyn Model, states: Option<&[(f64, f64)]>) {
    let mut config = Config::default().seed(1);
    if let Some(s) = states {
        config = config.states(s);
    }
    let report = check(black_box(model), &config);
    assert!(report.passed(), "{report}");
}

#[divan::bench(sample_count = 3, sample_size = 1)]
fn acc_known_mass() {
    run(&AccKnownMass::default(), None);
}

#[divan::bench(sample_count = 3, sample_size = 1)]
fn acc_known_mass_affine() {
    run(&AccKnownMassAffine::default(), None);
}

#[divan::bench(sample_count = 3, sample_size = 1)]
fn acc_unknown_mass() {
    run(&AccUnknownMass::default(), None);
}

#[divan::bench(sample_count = 3, sample_size = 1)]
fn acc_unknown_mass_affine() {
    run(&AccUnknownMassAffine::default(), None);
}

#[divan::bench(sample_count = 3, sample_size = 1)]
fn acc_unknown_mass_pacejka() {
    run(&AccUnknownMassPacejka::default(), None);
}

#[divan::bench(sample_count = 3, sample_size = 1)]
fn shoulder() {
    run(&Shoulder::default(), None);
}

#[divan::bench(sample_count = 3, sample_size = 1)]
fn shoulder_affine() {
    run(&ShoulderAffine::default(), None);
}

#[divan::bench(sample_count = 3, sample_size = 1)]
fn funnel() {
    run(&Funnel::default(), None);
}

#[divan::bench(sample_count = 3, sample_size = 1)]
fn bound_zoo() {
    run(&BoundZoo::default(), Some(&[(0.0, 30.0), (-5.0, 5.0)]));
}

/// The synthetic family at p = 16 parameters, on [-3, 3]².
#[divan::bench(sample_count = 3, sample_size = 1)]
fn synthetic_p16() {
    run(&SyntheticP16::default(), Some(&[(-3.0, 3.0); 2]));
}
