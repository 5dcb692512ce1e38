//! Typed errors with the compiler's messages and their positions: a file that is not Rust, an unknown model,
//! an invocation that does not parse, a declaration the macro rejects, an unknown constant.

use crate::models::interp;
use rcbf_codegen::SourceError;
use rcbf_interp::{InterpError, InterpretedModel};

/// The 1-based line and column of the first occurrence of `needle` in `src`.
fn position(src: &str, needle: &str) -> (usize, usize) {
    let at = src.find(needle).expect("the needle is in the text");
    let before = &src[..at];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().expect("a line").chars().count() + 1;
    (line, column)
}

fn source_error(src: &str, name: &str) -> SourceError {
    match InterpretedModel::from_source(src, name) {
        Ok(_) => panic!("`{name}` should be rejected"),
        Err(InterpError::Source(e)) => e,
        Err(e) => panic!("unexpected error {e}"),
    }
}

const GOOD: &str = "\
//! Two models.

rcbf::rcbf_model! {
    model Alpha {
        state x;
        input u in [-1, 1];
        param a in [0, 1];
        f = [a*x];
        g = [[1]];
        barrier h = 1 - x, alpha(h) = h;
    }
    model Beta {
        state x;
        input u;
        f = [-x];
        g = [[1]];
        barrier h = 1 - x^2, alpha(h) = h;
    }
}
";

#[test]
fn not_rust() {
    let src = "fn main() {\n    let x = ;\n}\n";
    match source_error(src, "Alpha") {
        SourceError::File(d) => {
            assert_eq!((d.line, d.column), position(src, ";\n}"), "{d}");
            assert!(!d.message.is_empty());
        }
        e => panic!("unexpected {e:?}"),
    }
}

#[test]
fn unknown_model() {
    match source_error(GOOD, "Gamma") {
        SourceError::UnknownModel {
            name,
            declared,
            unreadable,
        } => {
            assert_eq!(name, "Gamma");
            assert_eq!(declared, ["Alpha", "Beta"]);
            assert!(unreadable.is_empty());
        }
        e => panic!("unexpected {e:?}"),
    }
    let e = InterpretedModel::from_source(GOOD, "Gamma").unwrap_err();
    assert_eq!(
        e.to_string(),
        "no model `Gamma` in the file (declared: Alpha, Beta)"
    );
    // Both models of one invocation are found.
    let b = interp(GOOD, "Beta");
    assert_eq!(rcbf::Model::name(&b), "Beta");
    let e = source_error("fn main() {}\n", "Alpha").to_string();
    assert_eq!(e, "no model `Alpha` in the file (declared: none)");
}

#[test]
fn invocation_that_does_not_parse() {
    let src = format!("{GOOD}\nrcbf::rcbf_model! {{\n    model Gamma {{\n        state x\n        input u;\n    }}\n}}\n");
    match source_error(&src, "Gamma") {
        SourceError::UnknownModel {
            declared,
            unreadable,
            ..
        } => {
            assert_eq!(declared, ["Alpha", "Beta"]);
            assert_eq!(unreadable.len(), 1);
            // The missing `;` is reported at the end of the item that lacks it, `state x`.
            let at = src.rfind("state x\n").expect("the second model");
            let line = src[..at].matches('\n').count() + 1;
            assert_eq!(unreadable[0].line, line, "{}", unreadable[0]);
        }
        e => panic!("unexpected {e:?}"),
    }
}

#[test]
fn rejected_declaration_has_the_compilers_messages() {
    let src = GOOD
        .replace("f = [a*x];", "f = [a*zz];")
        .replace("param a in [0, 1];", "param a in [1, 0];");
    let SourceError::Rejected { name, diagnostics } = source_error(&src, "Alpha") else {
        panic!("not rejected");
    };
    assert_eq!(name, "Alpha");
    // The same messages as the macro's, in the same order, each at its token.
    let body = &rcbf_codegen::find_invocations(&src).expect("a file")[0];
    let expected = rcbf_codegen::expand_to_string(&body.to_string()).unwrap_err();
    let messages: Vec<&str> = diagnostics.iter().map(|d| d.message.as_str()).collect();
    assert_eq!(messages.join("\n"), expected);
    assert!(messages.len() >= 2, "{messages:?}");
    let unknown = diagnostics
        .iter()
        .find(|d| d.message.contains("unknown name `zz`"))
        .expect("the unknown name");
    assert_eq!((unknown.line, unknown.column), position(&src, "zz"));
    let shown = source_error(&src, "Alpha").to_string();
    assert!(
        shown.starts_with("`Alpha` is rejected by rcbf_model!:\n  "),
        "{shown}"
    );
    assert!(
        shown.contains(&format!(
            "{}:{}: unknown name `zz`",
            unknown.line, unknown.column
        )),
        "{shown}"
    );
    // The other model of the invocation is unaffected.
    interp(&src, "Beta");
}

#[test]
fn rejected_by_the_analysis() {
    // L_g h ≡ 0: found after derivation, spanned at the barrier.
    let src = GOOD.replace(
        "barrier h = 1 - x, alpha(h) = h;",
        "barrier h = 1 - a, alpha(h) = h;",
    );
    let SourceError::Rejected { diagnostics, .. } = source_error(&src, "Alpha") else {
        panic!("not rejected");
    };
    assert_eq!(diagnostics.len(), 1);
    assert!(
        diagnostics[0].message.contains("L_g h is identically zero"),
        "{}",
        diagnostics[0]
    );
    assert_eq!(diagnostics[0].line, position(&src, "1 - a").0);
}

#[test]
fn unknown_constant() {
    let mut m = interp(GOOD, "Alpha");
    let e = m.set_constant("k", 1.0).unwrap_err();
    assert!(matches!(e, InterpError::UnknownConstant { .. }));
    assert_eq!(
        e.to_string(),
        "model `Alpha` has no constant `k` (declared: none)"
    );
}
