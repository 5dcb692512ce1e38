//! A panic inside the macro becomes one `compile_error!` saying "internal error in rcbf_model! (please
//! report)", never a crashed compiler or a silent success. The mechanism is tested through `guarded`, which
//! `expand` runs every expansion in, with a closure that panics; and the one real panic path found so far (a raw
//! identifier naming a `bound`, which made code generation build the identifier `R#FOO_FORM`) is now a
//! spanned error.

use proc_macro2::TokenStream;

#[test]
fn a_panic_becomes_one_internal_error_compile_error() {
    let out = rcbf_codegen::guarded(|| panic!("boom in a test")).to_string();
    assert!(out.contains("compile_error"), "{out}");
    assert!(
        out.contains("internal error in rcbf_model! (please report)"),
        "{out}"
    );
    assert!(
        out.contains("boom in a test"),
        "the payload is kept for the report: {out}"
    );
    assert_eq!(out.matches("compile_error").count(), 1, "{out}");
    let out = rcbf_codegen::guarded(|| panic!("{}", String::from("formatted"))).to_string();
    assert!(out.contains("formatted"), "{out}");
}

const RAW: &str = "model T { state v; input u; f = [0]; g = [[1]]; barrier b = v, alpha(h) = h; bound r#foo = v; }";

#[test]
fn a_raw_identifier_is_a_spanned_error_not_a_panic() {
    let ts: TokenStream = RAW.parse().unwrap();
    let caught = std::panic::catch_unwind(|| rcbf_codegen::try_expand(ts.clone()));
    let err = caught.expect("no panic").expect_err("rejected");
    assert!(
        err.to_string().contains("raw identifiers such as `r#foo`"),
        "{err}"
    );
    let out = rcbf_codegen::expand(ts).to_string();
    assert!(!out.contains("internal error"), "{out}");
}

#[test]
fn without_a_mistake_there_is_no_compile_error() {
    let ts: TokenStream = RAW.replace("r#foo", "foo").parse().unwrap();
    let out = rcbf_codegen::expand(ts).to_string();
    assert!(!out.contains("compile_error"), "{out}");
}
