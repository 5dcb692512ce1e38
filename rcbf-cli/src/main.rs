//! `rcbf`: show what `rcbf_model!` generates, without installing anything.
//!
//! ```text
//! rcbf expand FILE [--model NAME]            the generated Rust, pretty-printed
//! rcbf derive FILE [--model NAME] [--latex]  what was derived, readable (or LaTeX): per barrier h, alpha(h),
//!                                            L_f h, L_g h, dh/dtheta, q = L_f h + alpha(h) + dh/dtheta.thetadot
//!                                            and its Jacobian in (theta, thetadot), the affine split for
//!                                            `method = affine`; the same for the Lyapunov function
//! ```

use std::process::ExitCode;

const USAGE: &str =
    "usage: rcbf expand FILE [--model NAME]\n       rcbf derive FILE [--model NAME] [--latex]";

fn usage(why: &str) -> ExitCode {
    eprintln!("error: {why}\n{USAGE}");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (cmd, file) = match (args.first(), args.get(1)) {
        (Some(c), Some(f)) if c == "expand" || c == "derive" => (c.as_str(), f.as_str()),
        (Some(c), _) if c != "expand" && c != "derive" => {
            return usage(&format!("unknown command `{c}`"))
        }
        _ => return usage("expected a command and a file"),
    };
    let mut model = None;
    let mut latex = false;
    let mut rest = args[2..].iter();
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--model" => match rest.next() {
                Some(m) => model = Some(m.clone()),
                None => return usage("`--model` needs a name"),
            },
            "--latex" if cmd == "derive" => latex = true,
            other => return usage(&format!("unexpected argument `{other}`")),
        }
    }
    let src = match std::fs::read_to_string(file) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: cannot read {file}: {e}");
            return ExitCode::FAILURE;
        }
    };
    let bodies = match rcbf_codegen::find_invocations(&src) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: {file}: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut found = false;
    for body in bodies {
        let names = rcbf_codegen::model_names(&body).unwrap_or_default();
        if let Some(m) = &model {
            if !names.contains(m) {
                continue;
            }
        }
        found = true;
        let text = body.to_string();
        let result = match cmd {
            "expand" => rcbf_codegen::expand_to_string(&text),
            _ => rcbf_codegen::derivation_reports(&text, latex).map(|v| {
                // With --model, only that model of the invocation.
                v.into_iter()
                    .zip(&names)
                    .filter(|(_, n)| model.as_ref().is_none_or(|m| m == *n))
                    .map(|(r, _)| r)
                    .collect::<Vec<_>>()
                    .join("\n")
            }),
        };
        match result {
            Ok(s) => print!("{s}"),
            Err(e) => {
                eprintln!("error: {file}: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    if !found {
        eprintln!(
            "error: no rcbf_model! declaration{} in {file}",
            model.map(|m| format!(" of `{m}`")).unwrap_or_default()
        );
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
