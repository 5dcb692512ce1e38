//! Compile-fail tests of `rcbf_model!` (trybuild): each `tests/ui/fail_*.rs` with its expected `.stderr`,
//! which shows the message and where the caret lands (one case per distinct message, plus one with several
//! errors at once), and the `tests/ui/pass_*.rs` cases, which must compile and run. Regenerate with
//! `TRYBUILD=overwrite cargo test -p rcbf-ui` and review the diff. The `.stderr` files depend on the rustc
//! version (recorded with 1.95). They live in this small crate, not in the facade, because trybuild
//! compiles its project with the dev-dependencies of the crate under test, and the facade's are heavy.

#[test]
fn ui() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/fail_*.rs");
    t.pass("tests/ui/pass_*.rs");
}
