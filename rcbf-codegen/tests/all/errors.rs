//! `try_expand` rejects bad declarations with a message that names the problem, and reports every problem of
//! a declaration at once. Each case starts from the ACC declaration (which expands) and changes one thing.

use proc_macro2::TokenStream;

/// The known-mass ACC declaration of the issue (the body of `rcbf_model!`), shared by the codegen tests.
const ACC: &str = include_str!("acc_decl.in");

/// ACC with `from` replaced by `to` (which must occur exactly once).
fn acc_with(from: &str, to: &str) -> String {
    assert_eq!(ACC.matches(from).count(), 1, "`{from}` must occur once");
    ACC.replacen(from, to, 1)
}

/// The individual messages of the error of `try_expand`, or a panic if it succeeds.
fn errors(src: &str) -> Vec<String> {
    let ts: TokenStream = src.parse().expect("tokenizes");
    match rcbf_codegen::try_expand(ts) {
        Ok(_) => panic!("expected an error for:\n{src}"),
        Err(e) => e.into_iter().map(|e| e.to_string()).collect(),
    }
}

/// Exactly one error, containing every one of `needles`.
fn one_error(src: &str, needles: &[&str]) {
    let es = errors(src);
    assert_eq!(es.len(), 1, "expected one error, got {es:#?}");
    for n in needles {
        assert!(es[0].contains(n), "`{n}` not in `{}`", es[0]);
    }
}

fn has(es: &[String], needle: &str) -> bool {
    es.iter().any(|e| e.contains(needle))
}

#[test]
fn the_base_declaration_expands() {
    let ts: TokenStream = ACC.parse().unwrap();
    let out = rcbf_codegen::try_expand(ts)
        .expect("ACC expands")
        .to_string();
    assert!(out.contains("AccKnownMass"));
    assert!(!out.contains("compile_error"));
}

#[test]
fn two_unknown_names_are_both_reported() {
    let src = acc_with("vl - v]", "vl - w + z]");
    let es = errors(&src);
    assert_eq!(es.len(), 2, "{es:#?}");
    assert!(es[0].contains("unknown name `w`"), "{es:#?}");
    assert!(es[1].contains("unknown name `z`"), "{es:#?}");
    assert!(es[0].contains("declare it as a `state`, `input`, `param` or `const`"));
}

#[test]
fn errors_of_different_kinds_are_reported_together() {
    let src = acc_with("vl - v]", "vl - w]")
        .replace("param f0 in [0.05, 0.15]", "param f0 in [0.15, 0.05]")
        .replace("alpha(h) = gamma*h", "alpha(h) = gamma")
        .replace("g = [[1/m], [0]]", "g = [[1/m], [0, 1]]");
    let es = errors(&src);
    assert_eq!(es.len(), 4, "{es:#?}");
    assert!(has(&es, "unknown name `w`"));
    assert!(has(&es, "lo <= hi"));
    assert!(has(&es, "must be written in terms of its argument `h`"));
    assert!(has(
        &es,
        "this row of `g` has 2 entries but the model has 1 input"
    ));
}

#[test]
fn a_function_name_used_as_a_variable_gets_a_hint() {
    one_error(
        &acc_with("vl - v]", "vl - sin]"),
        &[
            "unknown name `sin`",
            "`sin` is a function, call it as `sin(...)`",
        ],
    );
}

#[test]
fn unknown_function() {
    one_error(
        &acc_with("vl - v]", "vl - foo(v)]"),
        &["unknown function `foo`", "sin, cos, tan"],
    );
}

#[test]
fn wrong_arity() {
    one_error(
        &acc_with("vl - v]", "vl - sin(v, d)]"),
        &["`sin` takes 1 argument, found 2"],
    );
    one_error(
        &acc_with("vl - v]", "vl - min(v)]"),
        &["`min` takes 2 arguments, found 1"],
    );
    one_error(
        &acc_with("vl - v]", "vl - pow(v, d, 2)]"),
        &["`pow` takes 2 arguments, found 3"],
    );
}

#[test]
fn duplicate_name() {
    one_error(
        &acc_with("const vd = 24.0;", "const vd = 24.0;\n    const d = 2.0;"),
        &["`d` is declared twice"],
    );
    one_error(
        &acc_with(
            "param f2 in [0.2, 0.3];",
            "param f2 in [0.2, 0.3];\n    param f1 in [0.0, 1.0];",
        ),
        &["`f1` is declared twice"],
    );
}

#[test]
fn name_clashing_with_a_function() {
    one_error(
        &acc_with("const vd = 24.0;", "const vd = 24.0;\n    const sin = 1.0;"),
        &["`sin` is the name of a function and cannot name a variable"],
    );
    // As a state (the third state needs its own drift and input rows).
    let src = acc_with("state v, d;", "state v, d, max;")
        .replace("vl - v]", "vl - v, 0]")
        .replace("[[1/m], [0]]", "[[1/m], [0], [0]]");
    one_error(&src, &["`max` is the name of a function"]);
}

#[test]
fn reserved_prefix() {
    one_error(
        &acc_with(
            "const vd = 24.0;",
            "const vd = 24.0;\n    const __rcbf_x = 1.0;",
        ),
        &["names starting with `__rcbf` are reserved"],
    );
}

#[test]
fn f_of_wrong_length() {
    one_error(
        &acc_with("f = [-(f0 + f1*v + f2*v^2)/m, vl - v];", "f = [vl - v];"),
        &["`f` has 1 entry but the model has 2 states"],
    );
    one_error(
        &acc_with("vl - v]", "vl - v, v, d]"),
        &["`f` has 4 entries but the model has 2 states"],
    );
}

#[test]
fn g_with_wrong_row_count_or_length() {
    one_error(
        &acc_with("g = [[1/m], [0]];", "g = [[1/m]];"),
        &["`g` has 1 row but the model has 2 states"],
    );
    one_error(
        &acc_with("g = [[1/m], [0]];", "g = [[1/m], [0], [1]];"),
        &["`g` has 3 rows but the model has 2 states"],
    );
    one_error(
        &acc_with("g = [[1/m], [0]];", "g = [[1/m, 0], [0]];"),
        &["this row of `g` has 2 entries but the model has 1 input"],
    );
    let es = errors(&acc_with("g = [[1/m], [0]];", "g = [[], []];"));
    assert_eq!(es.len(), 2, "{es:#?}");
    assert!(es.iter().all(|e| e.contains("has 0 entries")));
    // Rows must be bracketed.
    let es = errors(&acc_with("g = [[1/m], [0]];", "g = [1/m, 0];"));
    assert!(has(&es, "expected a row `[g_i1, ..., g_im]`"), "{es:#?}");
}

#[test]
fn inverted_or_infinite_intervals() {
    one_error(
        &acc_with("param f0 in [0.05, 0.15]", "param f0 in [0.15, 0.05]"),
        &["lo <= hi", "`[0.15, 0.05]`", "interval of parameter `f0`"],
    );
    one_error(
        &acc_with(
            "input u in [-4855.95, 4855.95]",
            "input u in [4855.95, -4855.95]",
        ),
        &["lo <= hi", "box of input `u`"],
    );
    one_error(
        &acc_with("rate in [-0.5, 0.5]", "rate in [0.5, -0.5]"),
        &["lo <= hi", "rate interval of parameter `vl`"],
    );
    one_error(
        &acc_with("param f1 in [4.0, 6.0]", "param f1 in [4.0, 1e400]"),
        &["`1e400` is too large for an f64"],
    );
    // A point interval is fine.
    let ts: TokenStream = acc_with("param f1 in [4.0, 6.0]", "param f1 in [5.0, 5.0]")
        .parse()
        .unwrap();
    assert!(rcbf_codegen::try_expand(ts).is_ok());
}

#[test]
fn alpha_must_use_its_argument_and_only_constants() {
    one_error(
        &acc_with("alpha(h) = gamma*h", "alpha(h) = gamma"),
        &["`alpha(h)` must be written in terms of its argument `h`"],
    );
    // h - h folds to 0: it does not use the argument either.
    one_error(
        &acc_with("alpha(V) = 5*V", "alpha(V) = V - V"),
        &["`alpha(V)` must be written in terms of its argument `V`"],
    );
    one_error(
        &acc_with("alpha(h) = gamma*h", "alpha(h) = gamma*h + v"),
        &["`alpha` may use only its argument and constants"],
    );
    one_error(
        &acc_with("alpha(h) = gamma*h", "alpha(h) = f0*h"),
        &["`alpha` may use only its argument and constants"],
    );
    // The argument may shadow a declared name.
    let ts: TokenStream = acc_with("alpha(h) = gamma*h", "alpha(v) = gamma*v")
        .parse()
        .unwrap();
    assert!(rcbf_codegen::try_expand(ts).is_ok());
}

#[test]
fn barrier_with_identically_zero_lg_h() {
    // ḋ = vl − v does not involve u, so h = d − 5 has L_g h ≡ 0.
    one_error(
        &acc_with("barrier ttc = d - tc*(v - vl)", "barrier ttc = d - 5"),
        &[
            "`ttc`: L_g h is identically zero",
            "relative degree above one",
        ],
    );
    // Two such barriers: both reported.
    let src = acc_with(
        "barrier ttc = d - tc*(v - vl), alpha(h) = gamma*h;",
        "barrier a1 = d - 5, alpha(h) = h;\n    barrier a2 = vl*d, alpha(h) = h;\n    barrier ok = v, alpha(h) = h;",
    );
    let es = errors(&src);
    assert_eq!(es.len(), 2, "{es:#?}");
    assert!(es[0].contains("`a1`") && es[1].contains("`a2`"), "{es:#?}");
}

#[test]
fn lg_h_check_runs_only_after_lowering_succeeds() {
    // NOTE (limitation, not asserted as a bug): the L_g h ≡ 0 check runs in `analyse::plan`, after `lower`
    // succeeded, so a model with a lowering error AND a barrier without input action reports only the
    // lowering error; the second appears once the first is fixed.
    let src = acc_with("barrier ttc = d - tc*(v - vl)", "barrier ttc = d - 5")
        .replace("vl - v]", "vl - w]");
    let es = errors(&src);
    assert_eq!(es.len(), 1, "{es:#?}");
    assert!(es[0].contains("unknown name `w`"));
}

#[test]
fn missing_parts() {
    let es = errors(&acc_with("input u in [-4855.95, 4855.95];", ""));
    assert!(has(&es, "the model declares no input"), "{es:#?}");
    let es = errors(&acc_with("state v, d;", ""));
    assert!(has(&es, "the model declares no state"), "{es:#?}");
    assert!(has(&es, "unknown name `v`"), "{es:#?}");
    one_error(
        &acc_with("barrier ttc = d - tc*(v - vl), alpha(h) = gamma*h;", ""),
        &["the model declares no barrier"],
    );
    one_error(
        &acc_with("f = [-(f0 + f1*v + f2*v^2)/m, vl - v];", ""),
        &["the model has no drift"],
    );
    one_error(
        &acc_with("g = [[1/m], [0]];", ""),
        &["the model has no input matrix"],
    );
    // The Lyapunov function is optional.
    let ts: TokenStream = acc_with("lyapunov speed = (v - vd)^2, alpha(V) = 5*V;", "")
        .parse()
        .unwrap();
    assert!(rcbf_codegen::try_expand(ts).is_ok());
}

#[test]
fn inputs_where_they_do_not_belong() {
    one_error(
        &acc_with("vl - v]", "vl - v + u]"),
        &["`f` must not depend on an input"],
    );
    one_error(
        &acc_with("g = [[1/m], [0]];", "g = [[1/m], [u]];"),
        &["`g` must not depend on an input"],
    );
    one_error(
        &acc_with(
            "barrier ttc = d - tc*(v - vl)",
            "barrier ttc = d - tc*(v - vl) + u",
        ),
        &["`ttc` must not depend on an input"],
    );
    one_error(
        &acc_with(
            "lyapunov speed = (v - vd)^2",
            "lyapunov speed = (v - vd)^2*u",
        ),
        &["`speed` must not depend on an input"],
    );
    // u*0 folds to 0 in the smart constructors, so it is not a dependency.
    let ts: TokenStream = acc_with("vl - v]", "vl - v + 0*u]").parse().unwrap();
    assert!(rcbf_codegen::try_expand(ts).is_ok());
}

#[test]
fn at_most_one_lyapunov_function() {
    one_error(
        &acc_with(
            "lyapunov speed = (v - vd)^2, alpha(V) = 5*V;",
            "lyapunov speed = (v - vd)^2, alpha(V) = 5*V;\n    lyapunov other = v^2, alpha(V) = V;",
        ),
        &["at most one `lyapunov`"],
    );
}

#[test]
fn syntax_errors() {
    let es = errors(&acc_with(", alpha(h) = gamma*h", ""));
    assert!(
        has(&es, "expected `, alpha(h) = ...` after `ttc`"),
        "{es:#?}"
    );
    let es = errors(&acc_with("param f0 in [0.05, 0.15];", "param f0;"));
    assert!(has(&es, "every parameter needs its interval"), "{es:#?}");
    let es = errors(&acc_with(
        "g = [[1/m], [0]];",
        "g = [[1/m], [0]];\n    g = [[1/m], [0]];",
    ));
    assert!(has(&es, "`g` is declared twice"), "{es:#?}");
    let es = errors(&acc_with("f = [", "f = [1, 2];\n    f = ["));
    assert!(has(&es, "`f` is declared twice"), "{es:#?}");
    let es = errors(&acc_with("pub model", "pub modle"));
    assert!(has(&es, "expected `model Name { ... }`"), "{es:#?}");
    let es = errors("");
    assert!(has(&es, "expected a model declaration"), "{es:#?}");
    let es = errors(&acc_with(
        "param f0 in [0.05, 0.15]",
        "param f0 in [0.05, 0.15, 0.2]",
    ));
    assert!(has(&es, "an interval is `[lo, hi]`"), "{es:#?}");
}

#[test]
fn errors_of_several_models_are_combined() {
    let bad1 = acc_with("vl - v]", "vl - w]");
    let bad2 = acc_with("AccKnownMass", "Other").replace("g = [[1/m], [0]];", "g = [[1/m]];");
    let es = errors(&format!("{bad1}\n{bad2}\n{ACC}"));
    assert_eq!(es.len(), 2, "{es:#?}");
    assert!(es[0].contains("unknown name `w`"));
    assert!(es[1].contains("`g` has 1 row"));
}

#[test]
fn non_finite_literal_in_an_expression_is_a_spanned_error() {
    // Regression: `1e400` parsed to +inf and code generation panicked ("internal error"). It is now an error at
    // the literal.
    let src = acc_with("vl - v]", "vl - v + 1e400]");
    let ts: TokenStream = src.parse().unwrap();
    let caught = std::panic::catch_unwind(|| rcbf_codegen::try_expand(ts));
    let err = caught.expect("no panic").expect_err("rejected");
    assert!(err.to_string().contains("too large for an f64"), "{err}");
    let out = rcbf_codegen::expand(src.parse().unwrap()).to_string();
    assert!(!out.contains("internal error"), "{out}");
    // Constants and bounds are checked by the same rule.
    one_error(
        &acc_with("const vd = 24.0;", "const vd = 1e400;"),
        &["`1e400` is too large for an f64"],
    );
}

#[test]
fn the_exponent_of_a_power_must_be_a_number() {
    let msg = "the exponent of `^` must be a number: write `pow(a, b)` for a real power (defined for a > 0)";
    one_error(&acc_with("f2*v^2", "f2*v^f0"), &[msg]);
    one_error(&acc_with("f2*v^2", "f2*v^(1 + f0)"), &[msg]);
    one_error(&acc_with("(v - vd)^2", "(v - vd)^tc"), &[msg]); // a constant is not a number: it may change
                                                               // Numbers, and expressions of numbers alone, are accepted; `pow` takes any exponent.
    for (from, to) in [
        ("f2*v^2", "f2*v^-2"),
        ("f2*v^2", "f2*v^1.5"),
        ("f2*v^2", "f2*v^(1/2)"),
        ("f2*v^2", "f2*v^2^1"),
        ("f2*v^2", "f2*pow(v, f0)"),
    ] {
        let ts: TokenStream = acc_with(from, to).parse().unwrap();
        assert!(rcbf_codegen::try_expand(ts).is_ok(), "`{to}` rejected");
    }
    // Every bad exponent is reported.
    let es = errors(&acc_with("f2*v^2", "f2*v^f1 + d^f2"));
    assert_eq!(es.len(), 2, "{es:#?}");
}
