//! Every generated derivative against a central finite difference of the generated functions, through the
//! test kit (`rcbf::testing::check`, which users run on their own models; its `deriv` module documents the
//! step, the tolerance and the skips).
//!
//! For each model, at 400 random points: L_f h, L_g h and ∂h/∂θ against differences of the generated `h`
//! (with the generated f and g), L_f V and L_g V likewise, tolerance 10⁻⁶·(1 + |d| + scale); a wrong
//! derivative (a sign, a missing term, a factor) is off by O(1). A point is skipped where the function is not
//! smooth within 2ε of it (the kit detects the kinks of `abs`, `min`, `max` and the jumps of `sign` from the
//! differences themselves, instead of the list of kinks per model that this test kept before); the test
//! requires that every derivative is checked at ≥ 200 of the 400 points and that fewer than a tenth are
//! skipped. The kit also requires h from `barrier` and `barrier_point` to be the same number and
//! L_f h + α(h) to be its parts' sum within 10⁻⁹·(1 + |L_f h| + |α(h)|); the rate term's check, at the
//! tolerance this test always had, is kept here.

use crate::common::*;
use crate::zoo::Zoo;
use rcbf::testing::{check, Check, Config};
use rcbf::{Interval, Model};
use rcbf_models::rng::Rng;
use rcbf_models::{
    AccKnownMass, AccUnknownMass, AccUnknownMassAffine, AccUnknownMassPacejka, Shoulder,
    ShoulderAffine,
};

/// States at which the models are sampled: those of `common::state_box`, and the shoulder and unknown-mass
/// ACC models (the ACC box of the known-mass model; joint angles ±1.5 rad, speeds ±5 rad/s).
fn state_box(model: &dyn Model) -> Vec<Interval> {
    match model.name() {
        "Shoulder" | "ShoulderAffine" => [
            vec![Interval::new(-1.5, 1.5); 3],
            vec![Interval::new(-5.0, 5.0); 3],
        ]
        .concat(),
        "AccKnownMassAffine"
        | "AccUnknownMass"
        | "AccUnknownMassPacejka"
        | "AccUnknownMassAffine" => crate::common::state_box(&AccKnownMass::default()),
        _ => crate::common::state_box(model),
    }
}

const POINTS: usize = 400;

fn check_model(model: &dyn Model, seed: u64) {
    let sbox = state_box(model);
    let states: Vec<(f64, f64)> = sbox.iter().map(|iv| (iv.lo, iv.hi)).collect();
    let report = check(
        model,
        &Config::default().states(&states).samples(POINTS).seed(seed),
    );
    report.assert_ok();
    let derivatives: Vec<_> = report
        .lines()
        .iter()
        .filter(|l| l.check == Check::Derivative)
        .collect();
    // L_f h, L_g h per input, ∂h/∂θ per parameter for each barrier; L_f V and L_g V per input.
    let (m, p) = (model.n_input(), model.n_param());
    let expected = model.n_barrier() * (1 + m + p) + usize::from(model.has_lyapunov()) * (1 + m);
    assert_eq!(derivatives.len(), expected, "{report}");
    for l in derivatives {
        eprintln!("{}: {l}", model.name());
        assert!(
            l.points >= 200,
            "{}: only {} points checked ({} skipped)",
            l.quantity,
            l.points,
            l.skipped_total()
        );
        assert!(
            l.skipped_total() * 10 < POINTS,
            "{}: {} of {POINTS} points were skipped",
            l.quantity,
            l.skipped_total()
        );
    }
    // The rate term is ∂h/∂θ·θ̇ within 10⁻¹²·(1 + |∂h/∂θ·θ̇|).
    let mut rng = Rng::new(seed);
    let (n, mut x, mut th, mut thd) = (model.n_state(), vec![], vec![0.0; p], vec![0.0; p]);
    x.resize(n, 0.0);
    let (mut lg, mut dh) = (vec![0.0; m], vec![0.0; p]);
    for _ in 0..POINTS {
        draw(&mut rng, &sbox, &mut x);
        draw(&mut rng, model.default_param_box(), &mut th);
        draw(&mut rng, model.default_rate_box(), &mut thd);
        for i in 0..model.n_barrier() {
            let pt = model.barrier_point(i, &x, &th, &thd, &mut lg, &mut dh);
            let rate: f64 = dh.iter().zip(&thd).map(|(a, b)| a * b).sum();
            assert!(
                (pt.rate_term - rate).abs() <= 1e-12 * (1.0 + rate.abs()),
                "{}: rate term {} vs {rate} at x={x:?}",
                model.barrier_names()[i],
                pt.rate_term
            );
        }
    }
}

#[test]
fn acc_derivatives_match_finite_differences() {
    check_model(&AccKnownMass::default(), 1);
}

#[test]
fn acc_unknown_mass_derivatives_match_finite_differences() {
    check_model(&AccUnknownMass::default(), 3);
    check_model(&AccUnknownMassPacejka::default(), 4);
    check_model(&AccUnknownMassAffine::default(), 5);
}

#[test]
fn shoulder_derivatives_match_finite_differences() {
    check_model(&Shoulder::default(), 6);
    check_model(&ShoulderAffine::default(), 7);
}

#[test]
fn zoo_derivatives_match_finite_differences() {
    check_model(&Zoo::default(), 2);
}

#[test]
fn constants_are_runtime_fields() {
    // A constant is a field, not a folded literal: changing it changes the derivatives.
    let mut acc = AccKnownMass::default();
    let x = [20.0, 30.0];
    let th = [0.1, 5.0, 0.25, 13.0];
    let (mut lg, mut dh) = ([0.0], [0.0; 4]);
    acc.barrier_point(0, &x, &th, &[0.0; 4], &mut lg, &mut dh);
    assert_eq!(lg[0], -1.8 / 1650.0);
    acc.m = 2000.0;
    acc.tc = 2.5;
    acc.barrier_point(0, &x, &th, &[0.0; 4], &mut lg, &mut dh);
    assert_eq!(lg[0], -2.5 / 2000.0);
    assert_eq!(dh[3], 2.5);
}
