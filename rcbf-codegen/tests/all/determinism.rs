//! Expansion is a pure function of the declaration: byte-identical output across repeated expansions, also
//! with other models expanded in between, and several models in one invocation expand independently.

/// The known-mass ACC declaration of the issue (the body of `rcbf_model!`), shared by the codegen tests.
const ACC: &str = include_str!("acc_decl.in");

/// An unrelated model using every function, so that the symbolic engine does a lot of other work in between.
const ZOO: &str = r#"
model Zoo {
    state x1, x2, x3;
    input u1 in [-1, 1], u2;
    param a in [0.5, 1.5];
    param b in [-1, 1], rate in [-0.1, 0.1];
    const k = 2.0;
    f = [sin(x1)*a + tanh(x2), exp(-x2^2) - atan(x3)*b, min(x1, b) + abs(x2) + max(x3, a)];
    g = [[1 + x1^2, 0], [0, sqrt(2 + cos(x2))], [ln(1 + x3^2), sign(x1)]];
    barrier b1 = 4 - x1^2 - x2^2 - x3^2, alpha(h) = k*h^3 + h;
    barrier b2 = pow(1 + x1^2, a) - tan(x3/4), alpha(h) = h;
    lyapunov w = x1^2 + x2^2, alpha(V) = V;
}
"#;

fn expand(src: &str) -> String {
    rcbf_codegen::expand_to_string(src).unwrap_or_else(|e| panic!("expansion failed: {e}"))
}

#[test]
fn repeated_expansion_is_byte_identical() {
    let first = expand(ACC);
    let second = expand(ACC);
    assert_eq!(first, second);
    let zoo = expand(ZOO);
    assert!(zoo.contains("struct Zoo"));
    let third = expand(ACC);
    assert_eq!(first, third);
    // The raw token streams agree too (not only after pretty-printing).
    let ts = |s: &str| {
        rcbf_codegen::try_expand(s.parse().unwrap())
            .unwrap()
            .to_string()
    };
    assert_eq!(ts(ACC), ts(ACC));
    // And the derivation report.
    assert_eq!(
        rcbf_codegen::derivations(ACC).unwrap(),
        rcbf_codegen::derivations(ACC).unwrap()
    );
}

#[test]
fn expansion_has_the_expected_items() {
    let out = expand(ACC);
    for needle in [
        "pub struct AccKnownMass",
        "pub m: f64",
        "impl ::core::default::Default for AccKnownMass",
        "pub const N_STATE: usize = 2;",
        "pub const N_INPUT: usize = 1;",
        "pub const N_PARAM: usize = 4;",
        "pub const N_BARRIER: usize = 1;",
        "impl ::rcbf::__private::Model for AccKnownMass",
        "fn barrier_enclosure(",
        "fn lyapunov_point(",
        "&[\"v\", \"d\"]",
        "&[\"f0\", \"f1\", \"f2\", \"vl\"]",
        "::rcbf::__private::Interval::new((-4855.95f64), 4855.95f64)",
        "::rcbf::__private::Interval::new((-0.5f64), 0.5f64)",
    ] {
        assert!(out.contains(needle), "missing `{needle}` in\n{out}");
    }
    // The constant's default and the generated code parse back as Rust (expand_to_string parses the tokens).
    assert!(
        out.contains("m: 1650f64") || out.contains("m: 1650.0f64"),
        "{out}"
    );
    // No time or randomness: identical with an unrelated model in the same invocation, for the ACC part.
    let both = expand(&format!("{ACC}\n{ZOO}"));
    assert!(
        both.starts_with(out.trim_end()),
        "ACC expands differently next to Zoo"
    );
}

#[test]
fn two_models_in_one_invocation() {
    let both = expand(&format!("{ZOO}\n{ACC}"));
    assert!(both.contains("struct Zoo"));
    assert!(both.contains("pub struct AccKnownMass"));
    assert!(both.contains("impl ::rcbf::__private::Model for Zoo"));
    assert!(both.contains("impl ::rcbf::__private::Model for AccKnownMass"));
    // Each model's part is the same as when it is expanded alone.
    let zoo = expand(ZOO);
    let acc = expand(ACC);
    assert_eq!(both, format!("{zoo}{acc}"));
    assert_eq!(
        rcbf_codegen::model_names(&format!("{ZOO}\n{ACC}").parse().unwrap()).unwrap(),
        vec!["Zoo".to_string(), "AccKnownMass".to_string()]
    );
    let ds = rcbf_codegen::derivations(&format!("{ZOO}\n{ACC}")).unwrap();
    assert_eq!(ds.len(), 2);
    assert!(ds[0].starts_with("model Zoo"));
    assert!(ds[1].starts_with("model AccKnownMass"));
}

#[test]
fn negative_integer_powers_survive_pretty_printing() {
    // `Literal::i32_unsuffixed(-2)` is a negative literal token; it must still parse back as Rust.
    let src = ACC.replace("vl - v]", "vl - v + v^-2]");
    let out = expand(&src);
    assert!(
        out.contains("::rcbf::__private::scalar::powi(v, -2)"),
        "{out}"
    );
    assert!(out.contains("v.powi(-2)"), "{out}");
}

#[test]
fn find_invocations_in_a_source_file() {
    let file = format!(
        "use rcbf::rcbf_model;\nrcbf_model! {{ {ACC} }}\nmod inner {{ rcbf::rcbf_model! {{ {ZOO} }} }}\nfn main() {{}}\n"
    );
    let inv = rcbf_codegen::find_invocations(&file).unwrap();
    assert_eq!(inv.len(), 2);
    assert_eq!(
        rcbf_codegen::model_names(&inv[0]).unwrap(),
        vec!["AccKnownMass"]
    );
    assert_eq!(rcbf_codegen::model_names(&inv[1]).unwrap(), vec!["Zoo"]);
    // Expanding the found body gives the same as expanding the text.
    let a = rcbf_codegen::try_expand(inv[0].clone())
        .unwrap()
        .to_string();
    let b = rcbf_codegen::try_expand(ACC.parse().unwrap())
        .unwrap()
        .to_string();
    assert_eq!(a, b);
}

#[test]
fn the_tests_declaration_is_the_model_in_models() {
    // The codegen tests vary `acc_decl.in`; it must stay the model that `models/src/acc.rs` declares (the
    // issue's declaration), so compare what the macro derives from both.
    let bodies =
        rcbf_codegen::find_invocations(include_str!("../../../models/src/acc.rs")).expect("parse");
    let from_models = rcbf_codegen::derivations(&bodies[0].to_string()).expect("derive");
    let from_tests = rcbf_codegen::derivations(ACC).expect("derive");
    assert_eq!(from_models, from_tests);
}
