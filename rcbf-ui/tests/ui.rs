//! Compile-fail tests of `rcbf_model!` (trybuild): each `tests/ui/fail_*.rs` with its expected `.stderr`,
//! which shows the message and where the caret lands (one case per distinct message, plus one with several
//! errors at once), and the `tests/ui/pass_*.rs` cases, which must compile and run. Regenerate with
//! `TRYBUILD=overwrite cargo test -p rcbf-ui` and review the diff. The `.stderr` files depend on the rustc
//! version (recorded with 1.95). They live in this small crate, not in the facade, because trybuild
//! compiles its project with the dev-dependencies of the crate under test, and the facade's are heavy.
//!
//! trybuild builds its project in a target directory of its own (`target/tests/trybuild`, with its own
//! rustflags, so nothing of the workspace's build is reused), with the profiles of the workspace's root
//! manifest. Those optimise egg, the code generator and the numeric crates for the test binaries that sample
//! and simulate; the cases here only expand the macro on small models and run a few lines, so optimising
//! their dependencies costs more than it saves. [`build_unoptimised`] writes a Cargo config next to the
//! project (Cargo's config overrides a manifest's profiles) that turns those overrides off and drops
//! debuginfo. Diagnostics do not depend on the optimisation level: every `.stderr` is compared as before.

use std::path::Path;

/// The profile of trybuild's project: every package the root manifest optimises in the dev profile is built
/// at opt-level 0, nothing with debuginfo.
fn build_unoptimised() {
    let mut config = String::from(
        "# Written by rcbf-ui/tests/ui.rs: trybuild's project is built unoptimised, without debuginfo.\n\
         [profile.dev]\ndebug = false\n[profile.dev.build-override]\ndebug = false\n",
    );
    let manifest = include_str!("../../Cargo.toml");
    for line in manifest.lines() {
        if let Some(name) = line
            .trim()
            .strip_prefix("[profile.dev.package.")
            .and_then(|rest| rest.strip_suffix(']'))
        {
            config.push_str(&format!(
                "[profile.dev.package.{name}]\nopt-level = 0\ndebug = false\n"
            ));
        }
    }
    // Cargo looks for `.cargo/config.toml` in the directory it runs in and its ancestors; trybuild runs it in
    // `target/tests/trybuild/<crate>`. CARGO_TARGET_TMPDIR is `<target>/tmp`.
    let target = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .expect("the target directory");
    let dir = target.join("tests").join("trybuild").join(".cargo");
    std::fs::create_dir_all(&dir).expect("create the config directory");
    std::fs::write(dir.join("config.toml"), config).expect("write the config");
}

#[test]
fn ui() {
    build_unoptimised();
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/fail_*.rs");
    t.pass("tests/ui/pass_*.rs");
}
