//! Very large and very deeply nested declarations: the expansion never overflows the stack.
//!
//! rustc runs a proc macro on its main thread, whose stack is 8 MiB (rustc's default; `RUST_MIN_STACK`
//! changes it), and part of that is already used by rustc when the macro runs. A stack overflow there aborts
//! the compiler ("rustc unexpectedly overflowed its stack"), which `catch_unwind` cannot turn into an error.
//! Each test expands in a thread with exactly that stack: a long sum (a left-deep tree as deep as it is long)
//! must compile, since every stage walks it without recursion; nesting deeper than
//! `rcbf_codegen::parse::MAX_NESTING` must be a compile error that names the limit; nesting up to the limit
//! must compile.
//!
//! This workspace builds rcbf-codegen and rcbf-symbolic optimised even in tests, where stack frames are smaller
//! than in a user crate's unoptimised build of the proc macro; the unoptimised measurements are in
//! `docs/compile_time.md` ("Large declarations"). Expansion times are not asserted (machines are noisy).

use rcbf_codegen::parse::MAX_NESTING;

/// rustc's main-thread stack, on which proc macros run.
const RUSTC_STACK: usize = 8 * 1024 * 1024;

fn on_rustc_stack<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(RUSTC_STACK)
        .spawn(f)
        .expect("spawn")
        .join()
        .expect("the expansion panicked")
}

fn model(f: &str) -> String {
    format!(
        "pub model Big {{ state x; input u in [-10, 10]; param a in [-1, 1]; f = [{f}]; g = [[1]]; \
         barrier b = x, alpha(h) = h; }}"
    )
}

fn expand(src: String) -> Result<String, String> {
    on_rustc_stack(move || rcbf_codegen::expand_to_string(&src))
}

/// As [`assert_compiles`] without pretty-printing: for the very large expansions (tens of megabytes of
/// generated code), where `prettyplease` would take minutes of the test suite.
fn assert_expands(what: &str, src: String) {
    let out = on_rustc_stack(move || {
        let ts: proc_macro2::TokenStream = src.parse().expect("tokens");
        rcbf_codegen::try_expand(ts).map(|ts| ts.to_string())
    });
    match out {
        Ok(out) => assert!(out.contains("pub struct Big"), "{what}: no struct"),
        Err(e) => panic!("{what}: expected an expansion, got: {e}"),
    }
}

fn assert_compiles(what: &str, src: String) {
    match expand(src) {
        Ok(out) => assert!(out.contains("pub struct Big"), "{what}: no struct"),
        Err(e) => panic!("{what}: expected an expansion, got: {e}"),
    }
}

fn assert_nesting_error(what: &str, src: String) {
    match expand(src) {
        Ok(_) => panic!("{what}: expected the nesting error"),
        Err(e) => assert!(
            e.contains(&format!("the limit is {MAX_NESTING}")) && e.contains("levels deep"),
            "{what}: unexpected error: {e}"
        ),
    }
}

fn nested(open: &str, inner: &str, close: &str, depth: usize) -> String {
    format!("{}{inner}{}", open.repeat(depth), close.repeat(depth))
}

#[test]
fn a_sum_of_100_000_terms_compiles() {
    let sum = vec!["x"; 100_000].join(" + ");
    assert_expands("100 000-term sum", model(&sum));
}

#[test]
fn a_product_and_a_difference_of_20_000_factors_compile() {
    let prod = vec!["x"; 20_000].join(" * ");
    assert_expands("20 000-factor product", model(&prod));
    let diff = vec!["x"; 20_000].join(" - ");
    assert_expands("20 000-term difference", model(&diff));
}

#[test]
fn ten_thousand_nested_parentheses_are_a_spanned_error() {
    assert_nesting_error("parentheses", model(&nested("(", "x", ")", 10_000)));
}

#[test]
fn ten_thousand_nested_sines_are_a_spanned_error() {
    assert_nesting_error("sin", model(&nested("sin(", "x", ")", 10_000)));
}

#[test]
fn ten_thousand_unary_minuses_and_a_long_power_tower_are_a_spanned_error() {
    assert_nesting_error("unary minus", model(&format!("{}x", "- ".repeat(10_000))));
    let tower = vec!["1"; 10_000].join("^");
    assert_nesting_error("power tower", model(&format!("x^{tower}")));
}

#[test]
fn nesting_up_to_the_limit_compiles() {
    // The model body and `f = [...]` take two group levels; the expression gets the rest.
    let d = MAX_NESTING - 4;
    assert_compiles("parentheses", model(&nested("(", "x", ")", d)));
    assert_compiles("sin", model(&nested("sin(", "x", ")", d)));
    assert_compiles("unary minus", model(&format!("{}x", "- ".repeat(d))));
    // One level past the limit is the error.
    assert_nesting_error(
        "parentheses",
        model(&nested("(", "x", ")", MAX_NESTING + 1)),
    );
}

#[test]
fn a_model_of_1000_states_compiles() {
    let n = 1000;
    let states: Vec<String> = (0..n).map(|i| format!("x{i}")).collect();
    let f: Vec<String> = (0..n)
        .map(|i| format!("a*x{} - x{i}", (i + 1) % n))
        .collect();
    let g: Vec<String> = (0..n).map(|_| "[1]".to_string()).collect();
    let h: Vec<String> = states.iter().map(|s| format!("{s}^2")).collect();
    let src = format!(
        "pub model Big {{ state {}; input u in [-10, 10]; param a in [-1, 1]; f = [{}]; g = [{}]; \
         barrier b = 1 - {}, alpha(h) = h; }}",
        states.join(", "),
        f.join(", "),
        g.join(", "),
        h.join(" - ")
    );
    assert_compiles("1000 states", src);
}

#[test]
fn derivation_text_summarises_expressions_too_large_to_print() {
    // The derivative of a product of n factors prints in O(n²) characters: 5000 factors would be ~10^8.
    let prod = vec!["x"; 5_000].join(" * ");
    let src = format!(
        "pub model Big {{ state x; input u in [-10, 10]; param a in [-1, 1]; f = [a*x]; g = [[1]]; \
         barrier b = 1 - {prod}, alpha(h) = h; }}"
    );
    let texts = on_rustc_stack(move || rcbf_codegen::derivations(&src)).expect("derives");
    assert!(
        texts[0].contains("not printed: an expression tree of"),
        "{}",
        &texts[0][..500.min(texts[0].len())]
    );
    assert!(texts[0].len() < 1_000_000, "{} bytes", texts[0].len());
}
