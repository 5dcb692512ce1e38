//! Soundness of the generated enclosures: for random states x, parameters θ ∈ Θ and rates θ̇ ∈ Θ_d, every
//! generated point value lies inside the generated enclosure over Θ × Θ_d at x — exactly, with no tolerance.
//! Half of the draws use the declared boxes, half a random sub-box around the sampled point (tight boxes are
//! where missing outward rounding shows). The sampling is the test kit's (`rcbf::testing`), which users run on
//! their own models.

use crate::zoo::Zoo;
use rcbf::testing::{Check, Config};
use rcbf::{Interval, Model, ParamBoxes};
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

/// Every enclosure of `model` at `draws` random states, through the test kit (`rcbf::testing::check`): one
/// random point per box as before, so `draws` boxes (alternately the declared Θ × Θ_d and a random sub-box),
/// each also with its vertices, edge points and a local search toward the extremes of q and L_g h; every
/// `Bounding` of `barrier_enclosure` (q and L_g h) and its natural fields, the filter's `barrier_row`, the
/// Lyapunov enclosure, and the state-box methods. Containment with no tolerance; and every enclosure finite
/// (a non-finite one would pass a containment test vacuously).
fn check(model: &dyn Model, draws: usize, seed: u64) {
    let states: Vec<(f64, f64)> = state_box(model).iter().map(|iv| (iv.lo, iv.hi)).collect();
    let config = Config::default()
        .states(&states)
        .samples(draws)
        .points_per_box(1)
        .seed(seed);
    let report = rcbf::testing::check(model, &config);
    report.assert_ok();
    let mut soundness = 0;
    for l in report.lines() {
        assert_eq!(
            l.unbounded,
            0,
            "{}: non-finite enclosures: {l}",
            model.name()
        );
        // Misses by the point function's own rounding only (the kit's documentation): shown, not failed.
        if l.rounding > 0 {
            println!("{}: {l}", model.name());
        }
        if l.check == Check::Soundness {
            assert!(l.boxes >= draws && l.points >= draws, "{l}");
            soundness += 1;
        }
    }
    // Per barrier q, L_g h per input, h, α(h), L_f h, L_f h + α(h), the rate term and ∂h/∂θ per parameter;
    // V, α(V), L_f V, L_f V + α(V) and L_g V per input.
    let (m, p) = (model.n_input(), model.n_param());
    let expected = model.n_barrier() * (6 + m + p) + usize::from(model.has_lyapunov()) * (4 + m);
    assert_eq!(soundness, expected, "{report}");
}

#[test]
fn acc_enclosures_contain_every_sample() {
    check(&AccKnownMass::default(), 20_000, 21);
}

#[test]
fn acc_unknown_mass_enclosures_contain_every_sample() {
    check(&AccUnknownMass::default(), 20_000, 23);
    check(&AccUnknownMassPacejka::default(), 20_000, 24);
    check(&AccUnknownMassAffine::default(), 20_000, 25);
}

#[test]
fn shoulder_enclosures_contain_every_sample() {
    check(&Shoulder::default(), 20_000, 26);
    check(&ShoulderAffine::default(), 20_000, 27);
}

#[test]
fn zoo_enclosures_contain_every_sample() {
    check(&Zoo::default(), 20_000, 22);
}

#[test]
fn acc_enclosure_is_exact_where_it_should_be() {
    // h = d − T_c (v − v_l) is affine with each θ once: its natural enclosure is the exact range (up to
    // rounding), so the enclosure is tight and not merely sound.
    let acc = AccKnownMass::default();
    let (mut lgi, mut dhi) = ([Interval::ZERO], [Interval::ZERO; 4]);
    let x = [20.0, 30.0];
    let en = acc.barrier_enclosure(
        0,
        &x,
        ParamBoxes::new(acc.default_param_box(), acc.default_rate_box()),
        rcbf::Bounding::default(),
        &mut lgi,
        &mut dhi,
    );
    let lo = 30.0 - 1.8 * (20.0 - 10.0);
    let hi = 30.0 - 1.8 * (20.0 - 16.0);
    assert!(en.h.lo <= lo && en.h.lo > lo - 1e-12, "{:?}", en.h);
    assert!(en.h.hi >= hi && en.h.hi < hi + 1e-12, "{:?}", en.h);
    // The rate term is T_c · [−0.5, 0.5].
    assert!(
        en.rate_term.contains(-0.9)
            && en.rate_term.contains(0.9)
            && en.rate_term.width() < 1.8 + 1e-12
    );
}
