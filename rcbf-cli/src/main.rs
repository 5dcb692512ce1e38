//! `rcbf`: show what `rcbf_model!` generates, without installing anything; `rcbf --help` for the commands.
//!
//! ```text
//! rcbf expand FILE [--model NAME]            the generated Rust, pretty-printed
//! rcbf derive FILE [--model NAME] [--latex]  what was derived, readable (or LaTeX): per barrier h, alpha(h),
//!                                            L_f h, L_g h, dh/dtheta, q = L_f h + alpha(h) + dh/dtheta.thetadot
//!                                            and its Jacobian in (theta, thetadot), the affine split for
//!                                            `method = affine`; the same for the Lyapunov function
//! rcbf verify FILE --model NAME [...]        where the model's barriers are robust CBFs under its input bounds:
//!                                            proven, refuted (counterexamples) or undecided cells of its region
//! rcbf check FILE --model NAME [...]         the derivatives and enclosures tested against sampling: one line
//!                                            per quantity, the failures with their states and points
//! rcbf help [COMMAND], --help, --version
//! ```
//!
//! `args` reads the command line into plain values, `help` holds the texts, and each subcommand is one
//! function here (`verify` and `check` in their own modules). Exit status: `expand` and `derive` 0 done, 1 the
//! command failed; `verify` 0 every band proven, 1 a counterexample found, 2 cells left undecided (the
//! statuses a script or CI job tests), 3 it could not run; `check` 0 every check passed, 1 a check failed, 3 it
//! could not run; every command 64 (`EX_USAGE` of the BSD `sysexits` convention) for a wrong command line,
//! with the message and the usage on stderr. The usage status is not 2 because `verify` needs 2 for
//! "undecided".

mod args;
mod check;
mod help;
mod verify;

use args::{Command, ShowArgs, Sub};
use std::process::ExitCode;

/// The exit status of a command line that cannot be run (`EX_USAGE`).
const EXIT_USAGE: u8 = 64;

fn main() -> ExitCode {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    match args::parse(&argv) {
        Ok(Command::Help(sub)) => {
            print!("{}", help::text(sub));
            ExitCode::SUCCESS
        }
        Ok(Command::Version) => {
            println!("rcbf {}", env!("CARGO_PKG_VERSION"));
            ExitCode::SUCCESS
        }
        Ok(Command::Expand(a)) => show(Sub::Expand, &a),
        Ok(Command::Derive(a)) => show(Sub::Derive, &a),
        Ok(Command::Verify(a)) => verify::run(&a),
        Ok(Command::Check(a)) => check::run(&a),
        Err(e) => {
            eprintln!(
                "error: {e}\n{}\n(`rcbf help COMMAND` describes one command)",
                help::USAGE
            );
            ExitCode::from(EXIT_USAGE)
        }
    }
}

/// A failed command: the message on stderr, exit status 1.
fn failure(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::FAILURE
}

/// `expand` and `derive`: each invocation of the file that declares the model asked for (or every one), its
/// expansion or its derivation report on stdout.
fn show(sub: Sub, a: &ShowArgs) -> ExitCode {
    let file = a.file.display();
    let src = match std::fs::read_to_string(&a.file) {
        Ok(s) => s,
        Err(e) => return failure(format!("cannot read {file}: {e}")),
    };
    let bodies = match rcbf_codegen::find_invocations(&src) {
        Ok(b) => b,
        Err(e) => return failure(format!("{file}: {e}")),
    };
    let mut found = false;
    for body in bodies {
        let names = rcbf_codegen::model_names(&body).unwrap_or_default();
        if let Some(m) = &a.model {
            if !names.contains(m) {
                continue;
            }
        }
        found = true;
        let text = body.to_string();
        let result = match sub {
            Sub::Expand => rcbf_codegen::expand_to_string(&text),
            _ => rcbf_codegen::derivation_reports(&text, a.latex).map(|v| {
                // With --model, only that model of the invocation.
                v.into_iter()
                    .zip(&names)
                    .filter(|(_, n)| a.model.as_ref().is_none_or(|m| m == *n))
                    .map(|(r, _)| r)
                    .collect::<Vec<_>>()
                    .join("\n")
            }),
        };
        match result {
            Ok(s) => print!("{s}"),
            Err(e) => return failure(format!("{file}: {e}")),
        }
    }
    if !found {
        let of = a
            .model
            .as_ref()
            .map(|m| format!(" of `{m}`"))
            .unwrap_or_default();
        return failure(format!("no rcbf_model! declaration{of} in {file}"));
    }
    ExitCode::SUCCESS
}
