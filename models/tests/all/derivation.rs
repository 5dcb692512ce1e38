//! The `DERIVATION` constant of every model in `models/src`, as compiled, equals what the code generator
//! derives for it (`rcbf_codegen::derivations`), and the pretty-printed expansion writes it as a raw,
//! multi-line string literal. The code generator emits the constant as a raw string so that the snapshots in
//! `models/expanded` show it line by line; this checks that the layout changed and the value did not.

use std::collections::BTreeMap;
use std::fs;
use std::path::PathBuf;

use rcbf_models::zoo::{BoundZoo, ObstacleUnicycle, SharedGain};
use rcbf_models::{
    AccKnownMass, AccKnownMassAffine, AccUnknownMass, AccUnknownMassAffine, AccUnknownMassPacejka,
    Altitude, CompassBoat, Funnel, GradeBraking, InvertedPendulum, Shoulder, ShoulderAffine,
    UnicycleObstacle,
};

/// The compiled constant of each model of `models/src` (a new model must be added here).
fn compiled() -> BTreeMap<&'static str, &'static str> {
    BTreeMap::from([
        ("AccKnownMass", AccKnownMass::DERIVATION),
        ("AccKnownMassAffine", AccKnownMassAffine::DERIVATION),
        ("AccUnknownMass", AccUnknownMass::DERIVATION),
        ("AccUnknownMassAffine", AccUnknownMassAffine::DERIVATION),
        ("AccUnknownMassPacejka", AccUnknownMassPacejka::DERIVATION),
        ("Altitude", Altitude::DERIVATION),
        ("BoundZoo", BoundZoo::DERIVATION),
        ("CompassBoat", CompassBoat::DERIVATION),
        ("Funnel", Funnel::DERIVATION),
        ("GradeBraking", GradeBraking::DERIVATION),
        ("InvertedPendulum", InvertedPendulum::DERIVATION),
        ("ObstacleUnicycle", ObstacleUnicycle::DERIVATION),
        ("SharedGain", SharedGain::DERIVATION),
        ("Shoulder", Shoulder::DERIVATION),
        ("ShoulderAffine", ShoulderAffine::DERIVATION),
        ("UnicycleObstacle", UnicycleObstacle::DERIVATION),
    ])
}

#[test]
fn derivation_constants_equal_the_generator_output_and_print_as_raw_strings() {
    let src_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files: Vec<PathBuf> = fs::read_dir(&src_dir)
        .expect("read models/src")
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "rs"))
        .collect();
    files.sort();
    let compiled = compiled();
    let mut seen = Vec::new();
    for file in files {
        let text = fs::read_to_string(&file).expect("read a model source");
        for body in rcbf_codegen::find_invocations(&text).expect("find the invocations") {
            let names = rcbf_codegen::model_names(&body).expect("model names");
            let src = body.to_string();
            let derived = rcbf_codegen::derivations(&src).expect("derive");
            let expanded = rcbf_codegen::expand_to_string(&src).expect("expand");
            assert_eq!(names.len(), derived.len());
            for (name, text) in names.iter().zip(&derived) {
                let constant = compiled
                    .get(name.as_str())
                    .unwrap_or_else(|| panic!("model {name} is missing from compiled()"));
                assert_eq!(*constant, text.as_str(), "DERIVATION of {name}");
                assert!(text.contains('\n'), "{name}: a one-line derivation");
                seen.push(name.clone());
            }
            assert_eq!(
                expanded
                    .matches("pub const DERIVATION: &'static str = r")
                    .count(),
                names.len(),
                "{names:?}: DERIVATION is not printed as a raw string literal"
            );
        }
    }
    seen.sort();
    let all: Vec<String> = compiled.keys().map(|s| s.to_string()).collect();
    assert_eq!(
        seen, all,
        "compiled() lists a model that models/src does not declare"
    );
}
