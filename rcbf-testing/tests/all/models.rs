//! Every model of `rcbf-models` and the tutorial's model pass the kit at 10⁴ random points per quantity (more
//! with the fixed and search points), and a check is deterministic for its seed.

use rcbf::{BoundForm, EnclosureError, Interval, Model};
use rcbf_models::synthetic::{SyntheticP1, SyntheticP16, SyntheticP4, SyntheticP64};
use rcbf_models::zoo::BoundZoo;
use rcbf_models::{
    AccKnownMass, AccKnownMassAffine, AccUnknownMass, AccUnknownMassAffine, AccUnknownMassPacejka,
    Funnel, Shoulder, ShoulderAffine,
};
use rcbf_testing::{check, Check, Config, Report};

rcbf::rcbf_model! {
    /// The tutorial's model (examples/tutorial.rs), copied: the example is a binary, not a library.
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

const SAMPLES: usize = 10_000;

/// Checks `model` (over `states` where it declares no region) and requires: every check passed, every
/// enclosure line compared at ≥ 10⁴ points, every derivative at 10⁴ points with fewer than 10 % skipped, and
/// every enclosure finite (the models are regular on their boxes).
fn passes(model: &dyn Model, states: Option<&[(f64, f64)]>, seed: u64) -> Report {
    let mut config = Config::default().samples(SAMPLES).seed(seed);
    if let Some(s) = states {
        config = config.states(s);
    }
    let report = check(model, &config);
    println!("{report}");
    report.assert_ok();
    assert!(!report.lines().is_empty());
    for l in report.lines() {
        assert!(l.points >= SAMPLES, "{}: {l}", model.name());
        assert_eq!(l.unbounded, 0, "{}: {l}", model.name());
        if l.check == Check::Derivative {
            assert_eq!(l.points + l.skipped_total(), SAMPLES, "{l}");
            assert!(l.skipped_total() * 10 < SAMPLES, "{}: {l}", model.name());
        }
    }
    report
}

#[test]
fn acc_models_pass() {
    passes(&AccKnownMass::default(), None, 1);
    passes(&AccKnownMassAffine::default(), None, 2);
    passes(&AccUnknownMass::default(), None, 3);
    passes(&AccUnknownMassPacejka::default(), None, 4);
    passes(&AccUnknownMassAffine::default(), None, 5);
}

#[test]
fn shoulder_models_pass() {
    let r = passes(&Shoulder::default(), None, 6);
    assert!(r.line("V: L_f V", Check::Derivative).is_some());
    let r = passes(&ShoulderAffine::default(), None, 7);
    assert!(r.line("joint1: affine split", Check::Affine).is_some());
}

#[test]
fn funnel_zoo_synthetic_and_tutorial_pass() {
    passes(&Funnel::default(), None, 8);
    let zoo = BoundZoo::default();
    let config_zoo = [(0.0, 30.0), (-5.0, 5.0)];
    passes(&zoo, Some(&config_zoo), 9);
    let square = [(-3.0, 3.0); 2];
    passes(&SyntheticP1::default(), Some(&square), 10);
    passes(&SyntheticP4::default(), Some(&square), 11);
    passes(&SyntheticP16::default(), Some(&square), 12);
    passes(&SyntheticP64::default(), Some(&square), 13);
    passes(&Tutorial::default(), None, 14);
}

#[test]
fn bound_items_pass() {
    let z = BoundZoo::default();
    let mut config = Config::default()
        .states(&[(0.0, 30.0), (-5.0, 5.0)])
        .samples(SAMPLES);
    type Value = fn(&BoundZoo, &[f64], &[f64]) -> f64;
    type Enclosure =
        fn(&BoundZoo, &[f64], &[Interval], BoundForm) -> Result<Interval, EnclosureError>;
    let items: [(&str, Value, Enclosure); 4] = [
        ("friction", BoundZoo::friction, BoundZoo::friction_enclosure),
        ("kinks", BoundZoo::kinks, BoundZoo::kinks_enclosure),
        ("rational", BoundZoo::rational, BoundZoo::rational_enclosure),
        (
            "acc_accel",
            BoundZoo::acc_accel,
            BoundZoo::acc_accel_enclosure,
        ),
    ];
    for (name, value, enclosure) in items {
        let (a, b) = (z.clone(), z.clone());
        config = config.bound(
            name,
            move |x, t| value(&a, x, t),
            move |x, t, f| enclosure(&b, x, t, f),
        );
    }
    let report = check(&z, &config);
    println!("{report}");
    report.assert_ok();
    for name in ["friction", "kinks", "rational", "acc_accel"] {
        let l = report
            .line(&format!("bound: {name}"), Check::Soundness)
            .expect("checked");
        assert!(l.points >= SAMPLES && l.tightness.len() == 6, "{l}");
    }
}

#[test]
fn a_check_is_deterministic_for_its_seed() {
    let run = |seed| {
        check(
            &Shoulder::default(),
            &Config::default().samples(1_000).seed(seed),
        )
        .to_string()
    };
    let a = run(21);
    assert_eq!(a, run(21));
    assert_ne!(a, run(22), "another seed, other points");
}

/// The kit's tightness agrees with the project's own measurement (tests/it/forms.rs): the friction term on
/// ξ ∈ ±π·10⁻⁶, where it is monotone, so that its true range is the values at the two ends. With a single box
/// (as many samples as points per box, the first box being the declared one) the kit's ratio per form must be
/// each form's width divided by that range, computed here directly; and the figures are those forms.rs
/// asserts: the natural extension about twice the range, the remainder and tightest forms within 1 %.
#[test]
fn the_tightness_of_a_form_agrees_with_a_direct_computation() {
    let z = BoundZoo::default();
    let mut theta: Vec<(f64, f64)> = z
        .default_param_box()
        .iter()
        .map(|iv| (iv.lo, iv.hi))
        .collect();
    let xi = std::f64::consts::PI * 1e-6;
    theta[0] = (-xi, xi);
    let (a, b) = (z.clone(), z.clone());
    let config = Config::default()
        .states(&[(0.0, 30.0), (-5.0, 5.0)])
        .params(&theta)
        .samples(64)
        .points_per_box(64)
        .bound(
            "friction",
            move |x, t| a.friction(x, t),
            move |x, t, f| b.friction_enclosure(x, t, f),
        );
    let report = check(&z, &config);
    report.assert_ok();
    let line = report
        .line("bound: friction", Check::Soundness)
        .expect("checked");
    assert_eq!(line.boxes, 1, "{line}");
    // friction does not depend on the state; the ends of ξ with the other parameters at any value of their
    // boxes (it depends on ξ alone).
    let x = [0.0, 0.0];
    let mut lo: Vec<f64> = theta.iter().map(|&(l, _)| l).collect();
    let mut hi = lo.clone();
    lo[0] = -xi;
    hi[0] = xi;
    let range = (z.friction(&x, &hi) - z.friction(&x, &lo)).abs();
    let bx: Vec<Interval> = theta.iter().map(|&(l, h)| Interval::new(l, h)).collect();
    assert_eq!(line.tightness.len(), BoundForm::ALL.len(), "{line}");
    for (t, form) in line.tightness.iter().zip(BoundForm::ALL) {
        assert_eq!(t.form, format!("{form:?}"));
        let direct = z.friction_enclosure(&x, &bx, form).expect("finite").width() / range;
        println!("{form:?}: kit {:.6}, direct {direct:.6}", t.median);
        assert_eq!(t.boxes, 1);
        assert!(
            (t.median - direct).abs() <= 1e-9 * direct && t.worst == t.median,
            "{form:?}: kit {} against {direct}",
            t.median
        );
        match form {
            BoundForm::Natural => assert!((1.9..=2.1).contains(&direct), "{direct}"),
            BoundForm::Remainder | BoundForm::Tightest => assert!(direct <= 1.01, "{direct}"),
            _ => {}
        }
    }
}
