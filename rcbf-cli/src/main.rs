//! `rcbf`: show what `rcbf_model!` generates, without installing anything.
//!
//! ```text
//! rcbf expand FILE [--model NAME]   the generated Rust, pretty-printed
//! rcbf derive FILE [--model NAME]   what was derived (L_f h, L_g h, dh/dtheta, L_f V, L_g V), readable
//! ```

use std::process::ExitCode;

fn usage() -> ExitCode {
    eprintln!("usage: rcbf expand FILE [--model NAME]\n       rcbf derive FILE [--model NAME]");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (cmd, file) = match (args.first(), args.get(1)) {
        (Some(c), Some(f)) => (c.as_str(), f.as_str()),
        _ => return usage(),
    };
    let model = match args.get(2).map(String::as_str) {
        Some("--model") => match args.get(3) {
            Some(m) => Some(m.clone()),
            None => return usage(),
        },
        Some(_) => return usage(),
        None => None,
    };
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
            "derive" => rcbf_codegen::derivations(&text).map(|v| v.join("\n")),
            _ => return usage(),
        };
        match result {
            Ok(s) => println!("{s}"),
            Err(e) => {
                eprintln!("error: {e}");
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
