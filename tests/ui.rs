//! Compile-fail tests of `rcbf_model!` (trybuild): each `tests/ui/*.rs` with its expected `.stderr`, which
//! shows the message and where the caret lands. Regenerate with `TRYBUILD=overwrite cargo test --test ui` and
//! review the diff. The `.stderr` files depend on the rustc version (recorded with 1.95).

#[test]
fn ui() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/non_affine_barrier.rs");
    t.compile_fail("tests/ui/nonlinear_alpha_affine.rs");
    t.compile_fail("tests/ui/unknown_names.rs");
    t.compile_fail("tests/ui/relative_degree_two.rs");
    t.pass("tests/ui/pass_affine.rs");
}
