//! Every model of `models/src` that the macro expands, interpreted from its source text and compared with the
//! compiled one (`compare::compare`).

use crate::common::*;
use crate::compare::{compare, Counts};
use rcbf::{BoundForm, Interval, Model};
use rcbf_interp::InterpretedModel;
use rcbf_models::rng::Rng;
use rcbf_models::synthetic::{SyntheticP1, SyntheticP4};
use rcbf_models::zoo::BoundZoo;
use rcbf_models::{
    AccKnownMass, AccKnownMassAffine, AccUnknownMass, AccUnknownMassAffine, AccUnknownMassPacejka,
    Shoulder, ShoulderAffine,
};

const ACC: &str = include_str!("../../../models/src/acc.rs");
const ACC_UNKNOWN: &str = include_str!("../../../models/src/acc_unknown.rs");
const SHOULDER: &str = include_str!("../../../models/src/shoulder.rs");
const ZOO: &str = include_str!("../../../models/src/zoo.rs");

pub(crate) fn interp(src: &str, name: &str) -> InterpretedModel {
    InterpretedModel::from_source(src, name).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The ACC models' states: speed 0 to 35 m/s, distance 0 to 100 m (the region of issue 15).
fn acc_box() -> Vec<Interval> {
    vec![Interval::new(0.0, 35.0), Interval::new(0.0, 100.0)]
}

/// The shoulder's: joint angles ±1.5 rad, speeds ±5 rad/s (the speeds' sign is the barriers' jump).
fn shoulder_box() -> Vec<Interval> {
    [
        vec![Interval::new(-1.5, 1.5); 3],
        vec![Interval::new(-5.0, 5.0); 3],
    ]
    .concat()
}

fn report(name: &str, c: &Counts) {
    println!(
        "{name}: {} enclosures compared ({} tightened by a form), {} point values in state-box enclosures, \
         {} state-box calls compared with compiled ones",
        c.enclosures, c.tightened, c.contained, c.compiled_box
    );
}

#[test]
fn acc_known_mass() {
    assert_eq!(
        interp(ACC, "AccKnownMass").derivation(),
        AccKnownMass::DERIVATION
    );
    assert_eq!(
        interp(SHOULDER, "Shoulder").derivation(),
        Shoulder::DERIVATION
    );
    // The declared regions (compared with the compiled ones to the bit in `compare`).
    for (src, name) in [(ACC, "AccKnownMass"), (SHOULDER, "Shoulder")] {
        assert!(interp(src, name).default_region().is_some(), "{name}");
    }
    assert!(interp(ZOO, "BoundZoo").default_region().is_none());
    let c = compare(
        &interp(ACC, "AccKnownMass"),
        &AccKnownMass::default(),
        &acc_box(),
        1000,
        1,
    );
    report("AccKnownMass", &c);
}

#[test]
fn acc_known_mass_affine() {
    let c = compare(
        &interp(ACC, "AccKnownMassAffine"),
        &AccKnownMassAffine::default(),
        &acc_box(),
        1000,
        2,
    );
    report("AccKnownMassAffine", &c);
}

#[test]
fn acc_unknown_mass() {
    let c = compare(
        &interp(ACC_UNKNOWN, "AccUnknownMass"),
        &AccUnknownMass::default(),
        &acc_box(),
        1000,
        3,
    );
    report("AccUnknownMass", &c);
    assert!(
        c.tightened > 0,
        "the magic-formula friction is tightened by the forms"
    );
}

#[test]
fn acc_unknown_mass_pacejka() {
    let c = compare(
        &interp(ACC_UNKNOWN, "AccUnknownMassPacejka"),
        &AccUnknownMassPacejka::default(),
        &acc_box(),
        1000,
        4,
    );
    report("AccUnknownMassPacejka", &c);
    assert!(c.tightened > 0);
}

#[test]
fn acc_unknown_mass_affine() {
    let c = compare(
        &interp(ACC_UNKNOWN, "AccUnknownMassAffine"),
        &AccUnknownMassAffine::default(),
        &acc_box(),
        1000,
        5,
    );
    report("AccUnknownMassAffine", &c);
}

#[test]
fn shoulder() {
    let c = compare(
        &interp(SHOULDER, "Shoulder"),
        &Shoulder::default(),
        &shoulder_box(),
        600,
        6,
    );
    report("Shoulder", &c);
}

#[test]
fn shoulder_affine() {
    let c = compare(
        &interp(SHOULDER, "ShoulderAffine"),
        &ShoulderAffine::default(),
        &shoulder_box(),
        600,
        7,
    );
    report("ShoulderAffine", &c);
}

/// The source of `SyntheticP{p}` as `models/build.rs` writes it. A copy: if the two drift apart, the models
/// differ and the comparison fails.
fn synthetic_source(p: usize) -> String {
    let sum = |term: &dyn Fn(usize) -> String| (0..p).map(term).collect::<Vec<_>>().join(" + ");
    let params: String = (0..p)
        .map(|i| format!("        param t{i} in [0.9, 1.1], rate in [-0.1, 0.1];\n"))
        .collect();
    let drift = sum(&|i| format!("t{i}*sin(x1 + t{i}/2 + {i}/{p})"));
    let ts = sum(&|i| format!("t{i}"));
    format!(
        "rcbf::rcbf_model! {{\n    /// The synthetic benchmark model with p = {p} uncertain parameters (see `build.rs`).\n    \
         pub model SyntheticP{p} {{\n        state x1, x2;\n        input u in [-10.0, 10.0];\n{params}        \
         f = [x2, -({drift})/{p} - x2/2];\n        g = [[0], [1 + ({ts})/(10*{p})]];\n        \
         barrier safe = 2 - x1 - x2/2 - ({ts})/(5*{p}), alpha(h) = h;\n        \
         lyapunov energy = x1^2 + x2^2, alpha(V) = V;\n    }}\n}}\n"
    )
}

#[test]
fn synthetic() {
    let sbox = vec![Interval::new(-3.0, 3.0); 2];
    let c = compare(
        &interp(&synthetic_source(1), "SyntheticP1"),
        &SyntheticP1::default(),
        &sbox,
        200,
        8,
    );
    report("SyntheticP1", &c);
    let c = compare(
        &interp(&synthetic_source(4), "SyntheticP4"),
        &SyntheticP4::default(),
        &sbox,
        100,
        9,
    );
    report("SyntheticP4", &c);
    assert!(
        c.tightened > 0,
        "the synthetic drift is tightened by the forms"
    );
}

/// Constants set by name act as the generated struct's fields.
#[test]
fn constants_by_name() {
    let mut a = interp(ACC, "AccKnownMass");
    assert_eq!(a.constant_names(), ["m", "tc", "vd", "gamma"]);
    assert_eq!(a.constants(), [1650.0, 1.8, 24.0, 1.0]);
    a.set_constant("m", 2000.0).expect("declared");
    a.set_constant("gamma", 0.37).expect("declared");
    assert_eq!(a.constant("m"), Some(2000.0));
    let b = AccKnownMass {
        m: 2000.0,
        gamma: 0.37,
        ..AccKnownMass::default()
    };
    compare(&a, &b, &acc_box(), 100, 10);
    a.reset_constants();
    compare(&a, &AccKnownMass::default(), &acc_box(), 20, 11);
}

/// The `bound` items (not part of the `Model` trait): the generated `NAME`, `NAME_FORM` and `NAME_enclosure`.
#[test]
fn bound_zoo() {
    let a = interp(ZOO, "BoundZoo");
    let b = BoundZoo::default();
    let sbox = vec![Interval::new(0.0, 30.0), Interval::new(-5000.0, 5000.0)];
    compare(&a, &b, &sbox, 50, 12);
    type Point = fn(&BoundZoo, &[f64], &[f64]) -> f64;
    type Enclosure =
        fn(&BoundZoo, &[f64], &[Interval], BoundForm) -> Result<Interval, rcbf::EnclosureError>;
    let compiled: [(&str, BoundForm, Point, Enclosure); 8] = [
        (
            "friction",
            BoundZoo::FRICTION_FORM,
            BoundZoo::friction,
            BoundZoo::friction_enclosure,
        ),
        (
            "bilinear_sin",
            BoundZoo::BILINEAR_SIN_FORM,
            BoundZoo::bilinear_sin,
            BoundZoo::bilinear_sin_enclosure,
        ),
        (
            "acc_accel",
            BoundZoo::ACC_ACCEL_FORM,
            BoundZoo::acc_accel,
            BoundZoo::acc_accel_enclosure,
        ),
        (
            "dependency",
            BoundZoo::DEPENDENCY_FORM,
            BoundZoo::dependency,
            BoundZoo::dependency_enclosure,
        ),
        (
            "exp_minus",
            BoundZoo::EXP_MINUS_FORM,
            BoundZoo::exp_minus,
            BoundZoo::exp_minus_enclosure,
        ),
        (
            "wide_sin",
            BoundZoo::WIDE_SIN_FORM,
            BoundZoo::wide_sin,
            BoundZoo::wide_sin_enclosure,
        ),
        (
            "kinks",
            BoundZoo::KINKS_FORM,
            BoundZoo::kinks,
            BoundZoo::kinks_enclosure,
        ),
        (
            "rational",
            BoundZoo::RATIONAL_FORM,
            BoundZoo::rational,
            BoundZoo::rational_enclosure,
        ),
    ];
    assert_eq!(a.bound_names(), compiled.map(|c| c.0));
    let mut rng = Rng::new(13);
    let p = b.n_param();
    let (mut x, mut th) = (vec![0.0; 2], vec![0.0; p]);
    let mut tightened = 0;
    for _ in 0..300 {
        draw(&mut rng, &sbox, &mut x);
        draw(&mut rng, b.default_param_box(), &mut th);
        let tb = sub_box(&mut rng, b.default_param_box(), &th);
        for (i, (name, form, point, enclosure)) in compiled.iter().enumerate() {
            assert_eq!(a.bound_form(i), Some(*form), "{name}");
            let (va, vb) = (a.bound(i, &x, &th).expect("declared"), point(&b, &x, &th));
            assert!(same(va, vb), "{name}: {va:e} vs {vb:e}");
            let natural = a.bound_enclosure(i, &x, &tb, BoundForm::Natural);
            for f in BoundForm::ALL {
                let ea = a.bound_enclosure(i, &x, &tb, f).expect("declared");
                let eb = enclosure(&b, &x, &tb, f);
                match (ea, eb) {
                    (Ok(u), Ok(v)) => {
                        assert!(same_iv(u, v), "{name} {f:?}: {u:?} vs {v:?} over {tb:?}");
                        if natural
                            .as_ref()
                            .is_some_and(|n| n.as_ref().is_ok_and(|n| !same_iv(*n, u)))
                        {
                            tightened += 1;
                        }
                    }
                    (Err(u), Err(v)) => assert_eq!(u, v, "{name} {f:?}"),
                    (u, v) => panic!("{name} {f:?}: {u:?} vs {v:?}"),
                }
            }
        }
    }
    assert!(a.bound(8, &x, &th).is_none() && a.bound_form(8).is_none());
    assert!(tightened > 0, "the zoo's forms tighten some enclosures");
}
