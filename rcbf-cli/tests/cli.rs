//! The `rcbf` command on the paper's ACC models (`models/src/acc.rs`): `expand` and `derive` (text and LaTeX)
//! succeed and print what is expected; a missing file, a file without a declaration and bad arguments are
//! errors with a message and a failing exit code; help, version, the command lines of `verify` and `check` and
//! their exit statuses; and the binary on a copy of a model outside the repository.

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
        assert_eq!(code, 64, "{args:?}");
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
    for args in [&["help", "check"][..], &["check", "--help"][..]] {
        let (code, out, err) = run(args);
        assert_eq!(code, 0, "{args:?}: {err}");
        for opt in [
            "usage: rcbf check FILE --model NAME",
            "--states NAME=LO:HI",
            "--samples N",
            "--seed S",
            "exit status: 0 every check passed; 1 a check failed",
        ] {
            assert!(out.contains(opt), "{opt} in {out}");
        }
    }
}

#[test]
fn a_bad_command_line_prints_the_message_and_the_usage_and_exits_with_64() {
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
        assert_eq!(code, 64, "{args:?}");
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

/// A one-state model in a file of its own outside the repository: ẋ = a + u with u ∈ [−1, 1], the drift
/// a ∈ [−A, A] drifting at up to 0.1 per second, and the barrier h = 1 − x² on x ∈ [−2, 2]. At the band's edge
/// x = ±1 the best input gives ḣ + α(h) ≥ 2(1 − A) − (terms that vanish as h → 0), so the barrier is valid
/// for A < 1 and not for A > 1.
fn scalar_model(dir: &std::path::Path, name: &str, a: &str, region: bool) -> std::path::PathBuf {
    let file = dir.join(format!("{name}.rs"));
    let region = if region { "region x in [-2, 2];" } else { "" };
    std::fs::write(
        &file,
        format!(
            "rcbf::rcbf_model! {{ model {name} {{ state x; input u in [-1, 1]; param a in [-{a}, {a}], \
             rate in [-0.1, 0.1]; {region} f = [a]; g = [[1]]; barrier wall = 1 - x^2, alpha(h) = h; }} }}"
        ),
    )
    .unwrap();
    file
}

#[test]
fn verify_exits_0_when_proven_1_on_a_counterexample_2_when_undecided_3_when_it_cannot_run() {
    let dir = std::env::temp_dir().join(format!("rcbf-cli-verify-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let valid = scalar_model(&dir, "Valid", "0.5", true);
    let invalid = scalar_model(&dir, "Invalid", "1.5", true);
    let no_region = scalar_model(&dir, "NoRegion", "0.5", false);
    let (valid, invalid, no_region) = (
        valid.to_str().unwrap(),
        invalid.to_str().unwrap(),
        no_region.to_str().unwrap(),
    );
    let json = dir.join("valid.json");
    let png = dir.join("pictures");

    let (code, out, err) = run(&[
        "verify",
        valid,
        "--model",
        "Valid",
        "--json",
        json.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("proven 100.00 %"), "{out}");
    let report = std::fs::read_to_string(&json).unwrap();
    assert!(report.contains("\"exit_code\": 0"), "{report}");
    // One state: no 2-D slice to draw.
    assert_eq!(std::fs::read_dir(&png).unwrap().count(), 0);

    let (code, out, err) = run(&["verify", invalid, "--model", "Invalid", "--quiet"]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(out.contains("counterexample"), "{out}");

    // Two bisections cannot prove the cells at x = ±1 (the natural enclosure of L_f h = −2 x a over a cell a
    // quarter of the region wide is too loose), and no sampled state refutes them.
    let (code, out, err) = run(&["verify", valid, "--model", "Valid", "--depth", "2"]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(out.contains("undecided"), "{out}");

    // A model without a region needs --region for every state; with it, it runs.
    let (code, _, err) = run(&["verify", no_region, "--model", "NoRegion"]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("--region must bound every state (missing: x)"),
        "{err}"
    );
    let (code, out, err) = run(&[
        "verify", no_region, "--model", "NoRegion", "--region", "x=-2:2",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let (code, _, err) = run(&["verify", valid, "--model", "Valid", "--region", "y=0:1"]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("`y`, which is not a state of `Valid`"),
        "{err}"
    );
    let (code, _, err) = run(&["verify", valid, "--model", "Nope"]);
    assert_eq!(code, 3, "{err}");

    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn verify_draws_a_slice_of_a_two_state_model() {
    let dir = std::env::temp_dir().join(format!("rcbf-cli-slice-{}", std::process::id()));
    let (code, out, err) = run(&[
        "verify",
        ACC,
        "--model",
        "AccKnownMass",
        "--depth",
        "10",
        "--quiet",
        "--png",
        dir.to_str().unwrap(),
        "--svg",
        dir.to_str().unwrap(),
    ]);
    // The known-mass ACC's barrier fails where the lead is too close at high speed (docs/verify.md).
    assert_eq!(code, 1, "{out}{err}");
    let picture = dir.join("AccKnownMass_v_d.png");
    let bytes = std::fs::read(&picture).unwrap();
    assert!(bytes.starts_with(b"\x89PNG"), "not a PNG");
    let svg = std::fs::read_to_string(dir.join("AccKnownMass_v_d.svg")).unwrap();
    assert!(svg.contains("<svg"), "not an SVG");
    std::fs::remove_dir_all(&dir).unwrap();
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

#[test]
fn check_exits_0_when_every_check_passes_3_when_it_cannot_run() {
    let dir = std::env::temp_dir().join(format!("rcbf-cli-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let valid = scalar_model(&dir, "Valid", "0.5", true);
    let no_region = scalar_model(&dir, "NoRegion", "0.5", false);
    let (valid, no_region) = (valid.to_str().unwrap(), no_region.to_str().unwrap());

    let (code, out, err) = run(&["check", valid, "--model", "Valid", "--samples", "300"]);
    assert_eq!(code, 0, "{out}{err}");
    // One line per quantity, the barrier's derivatives among them, and no failure.
    assert!(out.contains("wall: L_f h"), "{out}");
    assert!(out.contains("wall: L_g h"), "{out}");
    assert!(!out.contains("FAIL"), "{out}");
    // The same seed gives the same report; the report names the seed.
    let seeded = [
        "check",
        valid,
        "--model",
        "Valid",
        "--samples",
        "300",
        "--seed",
        "11",
    ];
    let (code, first, _) = run(&seeded);
    assert_eq!(code, 0, "{first}");
    let (_, second, _) = run(&seeded);
    assert_eq!(first, second);
    assert!(first.contains("11"), "{first}");

    // A model without a region needs --states for every state; with it, it runs.
    let (code, _, err) = run(&["check", no_region, "--model", "NoRegion"]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("--states must bound every state (missing: x)"),
        "{err}"
    );
    let (code, out, err) = run(&[
        "check",
        no_region,
        "--model",
        "NoRegion",
        "--states",
        "x=-2:2",
        "--samples",
        "200",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let (code, _, err) = run(&["check", valid, "--model", "Valid", "--states", "y=0:1"]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("`y`, which is not a state of `Valid`"),
        "{err}"
    );
    let (code, _, err) = run(&["check", valid, "--model", "Nope"]);
    assert_eq!(code, 3, "{err}");
    let (code, _, err) = run(&["check", valid]);
    assert_eq!(code, 64, "{err}");
    assert!(err.contains("`check` needs `--model NAME`"), "{err}");
    let (code, _, err) = run(&["check", valid, "--model", "Valid", "--samples", "0"]);
    assert_eq!(code, 64, "{err}");

    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn check_passes_on_the_paper_models() {
    for model in ["AccKnownMass", "AccKnownMassAffine"] {
        let (code, out, err) = run(&["check", ACC, "--model", model, "--samples", "500"]);
        assert_eq!(code, 0, "{model}: {out}{err}");
        assert!(out.contains("ttc: L_f h"), "{out}");
    }
}
