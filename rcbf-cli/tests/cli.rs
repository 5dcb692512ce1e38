//! The `rcbf` command on the paper's ACC models (`models/src/acc.rs`): `expand` and `derive` (text and LaTeX)
//! succeed and print what is expected; a missing file, a file without a declaration and bad arguments are
//! errors with a message and a failing exit code; help, version and the command line of `verify` (which is not
//! built yet); and the binary on a copy of a model outside the repository.

use std::process::{Command, Output};

const ACC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/src/acc.rs");

fn rcbf(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rcbf"))
        .args(args)
        .output()
        .expect("runs")
}

/// Stdout of a successful run.
fn ok(args: &[&str]) -> String {
    let out = rcbf(args);
    assert!(
        out.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8")
}

/// Stderr of a failing run, with its exit code.
fn fails(args: &[&str]) -> (i32, String) {
    let out = rcbf(args);
    assert!(!out.status.success(), "{args:?} succeeded");
    assert!(out.stdout.is_empty(), "{args:?} printed to stdout");
    (
        out.status.code().expect("exit code"),
        String::from_utf8(out.stderr).expect("utf-8"),
    )
}

fn assert_lines(text: &str, lines: &[&str]) {
    for l in lines {
        assert!(
            text.lines().any(|t| t == *l),
            "missing line `{l}` in\n{text}"
        );
    }
}

#[test]
fn derive_text_of_the_known_mass_acc() {
    let text = ok(&["derive", ACC, "--model", "AccKnownMass"]);
    assert!(text.starts_with("model AccKnownMass\n"), "{text}");
    assert!(!text.contains("AccKnownMassAffine"), "{text}");
    assert_lines(
        &text,
        &[
            "f[d] = vl - v",
            "g[v, u] = 1/m",
            "barrier ttc:",
            "  h = d - tc*(v - vl)",
            "  alpha(h) = gamma*(d - tc*(v - vl))",
            "  L_f h = vl - v + tc*((f0 + f1*v + f2*v^2)/m)",
            "  L_g h[u] = -(tc/m)",
            "  dh/df0 = 0",
            "  dh/dvl = tc",
            "  dq/df0 = tc/m",
            "  dq/df2 = tc*(v^2/m)",
            "  dq/dvl = 1 + gamma*tc",
            "  dq/d(df0/dt) = 0",
            "  dq/d(dvl/dt) = tc",
            "lyapunov speed:",
            "  V = (v - vd)^2",
            "  L_g V[u] = 2*(v - vd)/m",
            "  dV/dvl = 0",
            "  d(L_f V + alpha(V))/dvl = 0",
        ],
    );
    // No affine split for the MM model.
    assert!(!text.contains("affine split"), "{text}");
    let q = text
        .lines()
        .find(|l| l.starts_with("  q = L_f h + alpha(h) + dh/dtheta . dtheta/dt = "))
        .expect("q line");
    assert!(q.ends_with("+ tc*dvl/dt"), "{q}");
}

#[test]
fn derive_text_of_the_affine_acc_shows_the_split() {
    let text = ok(&["derive", ACC, "--model", "AccKnownMassAffine"]);
    assert!(text.starts_with("model AccKnownMassAffine\n"), "{text}");
    assert_lines(
        &text,
        &[
            "  affine split (7) of hdot + alpha(h) = phi.theta + (rho u).theta + psi.thetadot + sigma + tau.u:",
            "    phi[f1] = tc*(v/m)",
            "    phi[vl] = 1 + gamma*tc",
            "    rho[vl, u] = 0",
            "    psi[f0] = 0",
            "    psi[vl] = tc",
            "    sigma = gamma*(d - tc*v) - v",
            "    tau[u] = -(tc/m)",
            "  affine split (15) of Vdot + alpha(V) = phi.theta + (rho u).theta + sigma + tau.u:",
            "    tau[u] = 2*(v - vd)/m",
        ],
    );
    // ψ belongs to (7) only: one ψ block, for the barrier.
    assert_eq!(text.matches("    psi[vl]").count(), 1, "{text}");
}

#[test]
fn derive_latex_of_the_known_mass_acc() {
    let tex = ok(&["derive", ACC, "--model", "AccKnownMass", "--latex"]);
    assert!(
        tex.starts_with("% model AccKnownMass\n\\begin{align*}\n"),
        "{tex}"
    );
    assert!(tex.ends_with("= 0\n\\end{align*}\n"), "{tex}");
    assert_lines(
        &tex,
        &[
            "f_{d} &= \\mathit{vl} - v \\\\",
            "g_{v, u} &= \\frac{1}{m} \\\\",
            "% barrier ttc",
            "h_{\\mathrm{ttc}} &= d - \\mathit{tc} \\cdot \\left(v - \\mathit{vl}\\right) \\\\",
            "L_{g_{u}} h_{\\mathrm{ttc}} &= -\\frac{\\mathit{tc}}{m} \\\\",
            "\\frac{\\partial h_{\\mathrm{ttc}}}{\\partial \\mathit{vl}} &= \\mathit{tc} \\\\",
            "\\frac{\\partial q_{\\mathrm{ttc}}}{\\partial \\mathit{f2}} &= \\mathit{tc} \\cdot \\frac{v^{2}}{m} \\\\",
            "\\frac{\\partial q_{\\mathrm{ttc}}}{\\partial \\dot{\\mathit{vl}}} &= \\mathit{tc} \\\\",
            "% lyapunov speed",
            "V_{\\mathrm{speed}} &= \\left(v - \\mathit{vd}\\right)^{2} \\\\",
        ],
    );
    // Every line of the environment is an equation or a comment; braces balance.
    for l in tex.lines().skip(2) {
        assert!(
            l.starts_with('%') || l.contains(" &= ") || l == "\\end{align*}",
            "{l}"
        );
        assert_eq!(l.matches('{').count(), l.matches('}').count(), "{l}");
    }
    // The same quantities as the text: one equation per text line with `=` (f, g and the model's items).
    let text = ok(&["derive", ACC, "--model", "AccKnownMass"]);
    let eqs = |s: &str| {
        s.lines()
            .filter(|l| l.contains(" = ") || l.contains(" &= "))
            .count()
    };
    assert_eq!(eqs(&text), eqs(&tex));
}

#[test]
fn derive_and_expand_every_model_of_the_file() {
    let text = ok(&["derive", ACC]);
    assert!(text.contains("model AccKnownMass\n") && text.contains("model AccKnownMassAffine\n"));
    let rust = ok(&["expand", ACC, "--model", "AccKnownMass"]);
    assert!(rust.contains("pub struct AccKnownMass"), "{rust}");
    assert!(
        rust.contains("impl ::rcbf::__private::Model for AccKnownMass"),
        "{rust}"
    );
    assert!(
        rust.contains("pub const DERIVATION: &'static str"),
        "{rust}"
    );
    // LaTeX never reaches generated code.
    assert!(!rust.contains("frac{"), "{rust}");
}

#[test]
fn errors_have_a_message_and_a_failing_exit_code() {
    let (code, err) = fails(&["derive", "/nonexistent/model.rs"]);
    assert_eq!(code, 1);
    assert!(
        err.starts_with("error: cannot read /nonexistent/model.rs"),
        "{err}"
    );

    let no_decl = concat!(env!("CARGO_MANIFEST_DIR"), "/src/main.rs");
    let (code, err) = fails(&["derive", no_decl]);
    assert_eq!(code, 1);
    assert!(
        err.contains("error: no rcbf_model! declaration in"),
        "{err}"
    );

    let (code, err) = fails(&["derive", ACC, "--model", "Nope"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("no rcbf_model! declaration of `Nope`"),
        "{err}"
    );

    for args in [
        &[][..],
        &["derive"][..],
        &["explain", ACC][..],
        &["derive", ACC, "--model"][..],
        &["expand", ACC, "--latex"][..],
        &["derive", ACC, "--bogus"][..],
    ] {
        let (code, err) = fails(args);
        assert_eq!(code, 2, "{args:?}");
        assert!(err.contains("usage: rcbf expand FILE"), "{args:?}: {err}");
    }
}

#[test]
fn a_declaration_with_a_mistake_reports_the_macro_error() {
    let dir = std::env::temp_dir().join(format!("rcbf-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.rs");
    std::fs::write(
        &file,
        "rcbf::rcbf_model! { model Bad { state v; input u; f = [-v^w]; g = [[1]]; barrier b = 1 - v, alpha(h) = h; } }",
    )
    .unwrap();
    let (code, err) = fails(&["derive", file.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("unknown name `w`"), "{err}");
    assert!(
        err.contains("the exponent of `^` must be a number"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run's exit code, stdout and stderr.
fn run(args: &[&str]) -> (i32, String, String) {
    let out = rcbf(args);
    (
        out.status.code().expect("exit code"),
        String::from_utf8(out.stdout).expect("utf-8"),
        String::from_utf8(out.stderr).expect("utf-8"),
    )
}

#[test]
fn help_in_every_spelling_prints_the_commands_and_succeeds() {
    for args in [&["--help"][..], &["-h"][..], &["help"][..]] {
        let (code, out, err) = run(args);
        assert_eq!(code, 0, "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: {err}");
        assert!(out.contains("usage: rcbf expand FILE"), "{args:?}: {out}");
        for cmd in ["expand", "derive", "verify", "help"] {
            assert!(out.contains(&format!("\n  {cmd} ")), "{cmd} in {out}");
        }
    }
}

#[test]
fn version_is_the_crate_version() {
    for flag in ["--version", "-V"] {
        let (code, out, _) = run(&[flag]);
        assert_eq!(code, 0);
        assert_eq!(out, format!("rcbf {}\n", env!("CARGO_PKG_VERSION")));
    }
}

#[test]
fn help_of_one_command() {
    for args in [
        &["help", "verify"][..],
        &["verify", "--help"][..],
        &["verify", ACC, "-h"][..],
    ] {
        let (code, out, err) = run(args);
        assert_eq!(code, 0, "{args:?}: {err}");
        assert!(
            out.contains("usage: rcbf verify FILE --model NAME"),
            "{out}"
        );
        for opt in [
            "--region NAME=LO:HI",
            "--band EPS",
            "--safe-set",
            "--depth N",
            "--time-limit S",
            "--json PATH",
            "--png DIR",
            "--quiet",
        ] {
            assert!(out.contains(opt), "{opt} in {out}");
        }
        assert!(!out.contains("rcbf expand FILE"), "{out}");
    }
    let (code, out, _) = run(&["derive", "--help"]);
    assert_eq!(code, 0);
    assert!(
        out.contains("usage: rcbf derive FILE [--model NAME] [--latex]"),
        "{out}"
    );
    let (code, out, _) = run(&["help", "expand"]);
    assert_eq!(code, 0);
    assert!(
        out.contains("usage: rcbf expand FILE [--model NAME]"),
        "{out}"
    );
}

#[test]
fn a_bad_command_line_prints_the_message_and_the_usage_and_exits_with_2() {
    for (args, message) in [
        (
            &["verify", ACC, "--model", "AccKnownMass", "--bogus"][..],
            "unexpected argument `--bogus` for `verify`",
        ),
        (&["verify", ACC][..], "`verify` needs `--model NAME`"),
        (
            &[
                "verify",
                ACC,
                "--model",
                "AccKnownMass",
                "--region",
                "v=35:0",
            ][..],
            "LO < HI",
        ),
        (
            &["verify", ACC, "--model", "AccKnownMass", "--band", "0"][..],
            "above 0",
        ),
        (&["help", "nope"][..], "no help for `nope`"),
        (&["--bogus"][..], "unknown command `--bogus`"),
    ] {
        let (code, err) = fails(args);
        assert_eq!(code, 2, "{args:?}");
        assert!(
            err.lines()
                .next()
                .is_some_and(|l| l.starts_with("error: ") && l.contains(message)),
            "{args:?}: {err}"
        );
        assert!(err.contains("usage: rcbf expand FILE"), "{args:?}: {err}");
        assert!(
            err.contains("rcbf verify FILE --model NAME"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn verify_reads_its_arguments_and_says_it_is_not_built_yet() {
    let (code, err) = fails(&[
        "verify",
        ACC,
        "--model",
        "AccKnownMass",
        "--region",
        "v=0:35",
        "d=0:100",
        "--band",
        "0.5",
        "--depth",
        "20",
        "--time-limit",
        "60",
        "--quiet",
    ]);
    assert_eq!(code, 3);
    assert!(err.contains("not built yet"), "{err}");
}

#[test]
fn the_binary_works_on_a_file_outside_the_repository() {
    let dir = std::env::temp_dir().join(format!("rcbf-cli-outside-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("model.rs");
    std::fs::copy(ACC, &file).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_rcbf"))
        .args(["derive", "model.rs", "--model", "AccKnownMass"])
        .current_dir(&dir)
        .output()
        .expect("runs");
    let text = String::from_utf8(out.stdout).expect("utf-8");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.starts_with("model AccKnownMass\n"), "{text}");
    // The declared region of the ACC model, and the derivation.
    assert_lines(
        &text,
        &["region v in [0, 35], d in [0, 100]", "  L_g h[u] = -(tc/m)"],
    );
    let rust = ok(&["expand", file.to_str().unwrap()]);
    assert!(rust.contains("fn default_region("), "{rust}");
    std::fs::remove_dir_all(&dir).unwrap();
}
