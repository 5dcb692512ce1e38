//! The diagnostics that suggest the fix (issue 18): the missing separator at the end of the entry that lacks
//! it, `**` for a power, "did you mean", one message per mistake in α, and the warning for a parameter used
//! nowhere. The compiler's view of the same messages is in `rcbf-ui/tests/ui/fail_diagnostics*.rs`.

use proc_macro2::TokenStream;

const ACC: &str = include_str!("acc_decl.in");

fn acc_with(from: &str, to: &str) -> String {
    assert_eq!(ACC.matches(from).count(), 1, "`{from}` must occur once");
    ACC.replacen(from, to, 1)
}

/// Each error of `try_expand` with the line and column (1-based) of its first token.
fn errors(src: &str) -> Vec<(String, usize, usize)> {
    let ts: TokenStream = src.parse().expect("tokenizes");
    match rcbf_codegen::try_expand(ts) {
        Ok(_) => panic!("expected an error for:\n{src}"),
        Err(e) => e
            .into_iter()
            .map(|e| {
                let at = e.span().start();
                (e.to_string(), at.line, at.column + 1)
            })
            .collect(),
    }
}

/// The line and column of the first occurrence of `needle` in `src` (1-based), plus `offset` characters.
fn position(src: &str, needle: &str, offset: usize) -> (usize, usize) {
    let at = src
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` not in the source"));
    let line = src[..at].matches('\n').count() + 1;
    let column = at - src[..at].rfind('\n').map_or(0, |i| i + 1) + 1 + offset;
    (line, column)
}

#[test]
fn a_missing_semicolon_is_reported_at_the_end_of_its_line() {
    // Every kind of item, each with its `;` removed: the error is at the item's last token, not at the next
    // line's keyword.
    for (item, last, expected) in [
        ("state v, d;", "d", "`,` or `;` after `d`"),
        (
            "input u in [-4855.95, 4855.95];",
            "]",
            "`,` or `;` after this",
        ),
        ("param f0 in [0.05, 0.15];", "]", "`,` or `;` after this"),
        (
            "param vl in [10.0, 16.0], rate in [-0.5, 0.5];",
            "]",
            "`,` or `;` after this",
        ),
        ("const m = 1650.0;", "1650.0", "`,` or `;` after `1650.0`"),
        (
            "f = [-(f0 + f1*v + f2*v^2)/m, vl - v];",
            "]",
            "`;` after this",
        ),
        ("g = [[1/m], [0]];", "]", "`;` after this"),
        ("alpha(h) = gamma*h;", "h", "`,` or `;` after `h`"),
        ("alpha(V) = 5*V;", "V", "`,` or `;` after `V`"),
    ] {
        let src = acc_with(item, item.trim_end_matches(';'));
        let es = errors(&src);
        assert_eq!(es.len(), 1, "{item}: {es:#?}");
        let (message, line, column) = &es[0];
        assert!(
            message.contains(&format!("expected {expected}")),
            "{item}: {message}"
        );
        let end = item.trim_end_matches(';');
        let (l, c) = position(&src, end, end.len() - last.len());
        assert_eq!((*line, *column), (l, c), "{item}: {message}");
    }
    // A missing `,` between two entries is the same mistake, at the first entry.
    let es = errors(&acc_with("state v, d;", "state v d;"));
    assert!(es[0].0.contains("expected `,` or `;` after `v`"), "{es:#?}");
    let es = errors(&acc_with(
        "state v, d;",
        "state v, d;\n    region v in [0, 1] d in [0, 1];",
    ));
    assert!(
        es[0]
            .0
            .contains("expected `,` or `;` after this: a `region` item"),
        "{es:#?}"
    );
}

#[test]
fn a_double_star_says_that_powers_are_written_with_a_caret() {
    let es = errors(&acc_with("f2*v^2", "f2*v**2"));
    assert_eq!(es.len(), 1, "{es:#?}");
    assert!(
        es[0].0.contains("powers are written `^`, as in `v^2`"),
        "{es:#?}"
    );
    let src = acc_with("f2*v^2", "f2*v**2");
    assert_eq!((es[0].1, es[0].2), position(&src, "**", 0));
    // An operand that is not a name or a number: the hint is generic.
    let es = errors(&acc_with("f2*v^2", "f2*(v + 1)**2"));
    assert!(es[0].0.contains("as in `a^b`"), "{es:#?}");
}

#[test]
fn an_unknown_name_near_a_declared_one_gets_a_suggestion() {
    let es = errors(&acc_with("vl - v]", "vll - v]"));
    assert_eq!(es.len(), 1, "{es:#?}");
    assert!(es[0].0.contains("unknown name `vll`"), "{es:#?}");
    assert!(
        es[0].0.contains("did you mean the parameter `vl`?"),
        "{es:#?}"
    );
    let es = errors(&acc_with("alpha(h) = gamma*h", "alpha(h) = gama*h"));
    assert!(
        es[0].0.contains("did you mean the constant `gamma`?"),
        "{es:#?}"
    );
    let es = errors(&acc_with("(v - vd)^2", "(V - vd)^2"));
    assert!(es[0].0.contains("did you mean the state `v`?"), "{es:#?}");
    let es = errors(&acc_with("f2*v^2", "f2*sqr(v)"));
    assert!(
        es[0]
            .0
            .contains("unknown function `sqr`: did you mean `sqrt`?"),
        "{es:#?}"
    );
    // Nothing near: no suggestion.
    for (from, to) in [("vl - v]", "vl - w]"), ("vl - v]", "vl - zeta]")] {
        let es = errors(&acc_with(from, to));
        assert!(!es[0].0.contains("did you mean"), "{es:#?}");
    }
    let es = errors(&acc_with("f2*v^2", "f2*foo(v)"));
    assert!(!es[0].0.contains("did you mean"), "{es:#?}");
}

#[test]
fn an_alpha_that_uses_a_state_is_one_error_at_the_state() {
    let src = acc_with("alpha(h) = gamma*h", "alpha(h) = gamma*d");
    let es = errors(&src);
    assert_eq!(es.len(), 1, "{es:#?}");
    assert!(es[0].0.contains("`d` is a state"), "{es:#?}");
    assert_eq!((es[0].1, es[0].2), position(&src, "gamma*d", 6));
    // An unknown name in α is one error too (it does not also make α miss its argument).
    let es = errors(&acc_with("alpha(h) = gamma*h", "alpha(h) = k*h"));
    assert_eq!(es.len(), 1, "{es:#?}");
    let es = errors(&acc_with("alpha(h) = gamma*h", "alpha(h) = k"));
    assert_eq!(es.len(), 1, "{es:#?}");
    // Two names α may not use: one error each, once.
    let es = errors(&acc_with("alpha(h) = gamma*h", "alpha(h) = v*d*v"));
    assert_eq!(es.len(), 2, "{es:#?}");
}

/// The expansion of `src` (which must succeed) as text.
fn expansion(src: &str) -> String {
    let ts: TokenStream = src.parse().expect("tokenizes");
    rcbf_codegen::try_expand(ts).expect("expands").to_string()
}

#[test]
fn unused_parameters_are_warned_about() {
    // The ACC declaration uses every parameter: no warning.
    assert!(!expansion(ACC).contains("deprecated"));
    let out = expansion(&acc_with(
        "param f2 in [0.2, 0.3];",
        "param f2 in [0.2, 0.3];\n    param theta in [0, 1], rate in [-1, 1];",
    ));
    assert!(
        out.contains("the parameter `theta` (with its rate) is declared but used nowhere"),
        "{out}"
    );
    // A parameter used in f alone, with a rate: the rate describes θ*(t), no warning.
    let out = expansion(&acc_with(
        "param f0 in [0.05, 0.15];",
        "param f0 in [0.05, 0.15], rate in [-1, 1];",
    ));
    assert!(!out.contains("deprecated"), "{out}");
    // A name starting with `_` is not warned about.
    let out = expansion(&acc_with(
        "param f2 in [0.2, 0.3];",
        "param f2 in [0.2, 0.3];\n    param _theta in [0, 1], rate in [-1, 1];",
    ));
    assert!(!out.contains("deprecated"), "{out}");
}

#[test]
fn the_function_list_is_the_languages() {
    let mut listed: Vec<&str> = rcbf_codegen::suggest::FUNCTIONS.to_vec();
    listed.sort_unstable();
    let mut known: Vec<String> = rcbf_symbolic::Func::ALL
        .iter()
        .map(|f| f.name().to_string())
        .collect();
    known.extend(["min", "max", "pow"].map(String::from));
    known.sort_unstable();
    assert_eq!(listed, known);
}
