//! The `region` item: what it emits (`default_region`, rounded outward, in state order; `None` without one),
//! what the derivation texts show, and every mistake it can hold, each reported with the others. Where the
//! errors land is checked by the ui tests (`rcbf-ui/tests/ui/fail_region.rs`).

use proc_macro2::TokenStream;

const ACC: &str = include_str!("acc_decl.in");

/// ACC with a `region` item (or several items) inserted after the states.
fn acc_with_region(region: &str) -> String {
    let at = "state v, d;";
    assert_eq!(ACC.matches(at).count(), 1);
    ACC.replacen(at, &format!("{at}\n    {region}"), 1)
}

/// The individual messages of the error of `try_expand`, or a panic if it succeeds.
fn errors(src: &str) -> Vec<String> {
    let ts: TokenStream = src.parse().expect("tokenizes");
    match rcbf_codegen::try_expand(ts) {
        Ok(_) => panic!("expected an error for:\n{src}"),
        Err(e) => e.into_iter().map(|e| e.to_string()).collect(),
    }
}

/// Exactly one error, containing every one of `needles`.
fn one_error(src: &str, needles: &[&str]) {
    let es = errors(src);
    assert_eq!(es.len(), 1, "expected one error, got {es:#?}");
    for n in needles {
        assert!(es[0].contains(n), "`{n}` not in `{}`", es[0]);
    }
}

/// The body of the generated `default_region`, from the pretty-printed expansion.
fn default_region_body(src: &str) -> String {
    let code = rcbf_codegen::expand_to_string(src).expect("expands");
    let start = code
        .find("fn default_region(")
        .expect("default_region is emitted");
    let rest = &code[start..];
    let end = rest[1..].find("    fn ").map_or(rest.len(), |e| e + 1);
    rest[..end].to_string()
}

/// The `f64` literals of a piece of generated code, in order, with their signs (`(-1.5f64)` is −1.5).
fn f64_literals(code: &str) -> Vec<f64> {
    let mut out = Vec::new();
    let bytes = code.as_bytes();
    let mut i = 0;
    while let Some(k) = code[i..].find("f64") {
        let end = i + k;
        let mut start = end;
        while start > 0 && (bytes[start - 1].is_ascii_digit() || b".eE".contains(&bytes[start - 1]))
        {
            start -= 1;
        }
        // `e-5`: the sign belongs to the exponent.
        if start > 1 && bytes[start - 1] == b'-' && b"eE".contains(&bytes[start - 2]) {
            start -= 1;
            while start > 0
                && (bytes[start - 1].is_ascii_digit() || b".eE".contains(&bytes[start - 1]))
            {
                start -= 1;
            }
        }
        if start < end {
            let v: f64 = code[start..end].parse().expect("a float literal");
            let neg = code[..start].ends_with('-');
            out.push(if neg { -v } else { v });
        }
        i = end + 3;
    }
    out
}

#[test]
fn the_region_is_emitted_in_state_order_and_rounded_outward() {
    // Declared in the other order, with bounds that are not f64s.
    let src = acc_with_region("region d in [-0.3, 100.3], v in [0.1, 35];");
    let body = default_region_body(&src);
    assert!(body.contains("Some(&B)"), "{body}");
    let lits = f64_literals(&body);
    assert_eq!(lits.len(), 4, "{body}");
    // v first: [0.1, 35] with 0.1 rounded down (the nearest f64 of 0.1 lies above one tenth).
    assert_eq!(lits[0], 0.1f64.next_down(), "{lits:?}");
    assert_eq!(lits[1], 35.0);
    // d: -0.3 rounded down (the nearest f64 of 0.3 lies below 0.3, so that of -0.3 lies above -0.3) and 100.3
    // rounded up (its nearest f64 lies below 100.3).
    assert_eq!(lits[2], (-0.3f64).next_down(), "{lits:?}");
    assert_eq!(lits[3], 100.3f64.next_up(), "{lits:?}");
    // Each bound really encloses its decimal: compare against the exact decimal expansions.
    for (f, dec, below) in [
        (lits[0], "0.1", true),
        (lits[2], "-0.3", true),
        (lits[3], "100.3", false),
    ] {
        let exact = format!("{f:.60}");
        let o = rcbf_interval::decimal::compare(&exact, dec).expect("decimals");
        let want = if below {
            std::cmp::Ordering::Less
        } else {
            std::cmp::Ordering::Greater
        };
        assert_eq!(o, want, "{exact} vs {dec}");
    }
}

#[test]
fn without_a_region_default_region_is_none() {
    let body = default_region_body(ACC);
    assert!(body.contains("None"), "{body}");
    assert!(!body.contains("Some"), "{body}");
}

#[test]
fn the_derive_report_shows_the_region_and_derivation_does_not() {
    let src = acc_with_region("region v in [0, 35], d in [0, 100];");
    let report = rcbf_codegen::derivation_reports(&src, false)
        .expect("derives")
        .join("");
    let mut lines = report.lines();
    assert_eq!(lines.next(), Some("model AccKnownMass"));
    assert_eq!(lines.next(), Some("region v in [0, 35], d in [0, 100]"));
    let tex = rcbf_codegen::derivation_reports(&src, true)
        .expect("derives")
        .join("");
    assert!(
        tex.lines()
            .any(|l| l == "% region v \\in [0, 35], d \\in [0, 100]"),
        "{tex}"
    );
    // Without a region, no such line; `DERIVATION` never has one.
    let plain = rcbf_codegen::derivation_reports(ACC, false)
        .expect("derives")
        .join("");
    assert!(!plain.contains("region"), "{plain}");
    assert_eq!(
        rcbf_codegen::derivations(&src).expect("derives"),
        rcbf_codegen::derivations(ACC).expect("derives")
    );
}

#[test]
fn bounds_that_share_their_f64_but_differ_as_decimals_have_volume() {
    let src = acc_with_region("region v in [0.1, 0.10000000000000001], d in [0, 100];");
    let lits = f64_literals(&default_region_body(&src));
    assert_eq!(lits[0], 0.1f64.next_down(), "{lits:?}");
    assert_eq!(lits[1], 0.1f64.next_up(), "{lits:?}");
}

#[test]
fn a_region_must_bound_every_state_once() {
    one_error(
        &acc_with_region("region v in [0, 35];"),
        &["the region does not bound the state d:"],
    );
    one_error(
        &acc_with_region("region v in [0, 35], x in [0, 1], d in [0, 100];"),
        &["`x` is not a state; the states are v, d"],
    );
    // A parameter is not a state either.
    one_error(
        &acc_with_region("region v in [0, 35], d in [0, 100], vl in [10, 16];"),
        &["`vl` is not a state; the states are v, d"],
    );
    one_error(
        &acc_with_region("region v in [0, 35], v in [1, 2], d in [0, 100];"),
        &["the state `v` is bounded twice in the region"],
    );
}

#[test]
fn a_region_interval_must_be_finite_with_lo_below_hi() {
    one_error(
        &acc_with_region("region v in [35, 0], d in [0, 100];"),
        &["lo <= hi", "interval of state `v` in the region"],
    );
    for point in ["[1, 1.0]", "[0.1, 0.1]", "[-0, 0]"] {
        one_error(
            &acc_with_region(&format!("region v in {point}, d in [0, 100];")),
            &[
                "the interval of state `v` in the region is a single point",
                "lo < hi",
            ],
        );
    }
    // Beyond f64: the number's own error, as for any interval.
    one_error(
        &acc_with_region("region v in [0, 1e400], d in [0, 100];"),
        &["`1e400` is too large for an f64"],
    );
    // Decimals that share their nearest f64 but are inverted: the parser's interval error.
    one_error(
        &acc_with_region("region v in [0.10000000000000001, 0.1], d in [0, 100];"),
        &["lo <= hi"],
    );
    one_error(
        &acc_with_region("region v [0, 35], d in [0, 100];"),
        &["expected `in [lo, hi]`: a region gives every state its interval"],
    );
}

#[test]
fn at_most_one_region() {
    one_error(
        &acc_with_region("region v in [0, 35], d in [0, 100]; region v in [0, 1], d in [0, 1];"),
        &["a model has at most one `region`"],
    );
}

#[test]
fn region_mistakes_are_reported_with_the_others() {
    let src = acc_with_region("region v in [35, 0], x in [0, 1], v in [1, 1]; region d in [0, 1];")
        .replace("alpha(h) = gamma*h", "alpha(h) = gamma");
    let es = errors(&src);
    for needle in [
        "at most one `region`",
        "`x` is not a state",
        "bounded twice",
        "lo <= hi",
        "is a single point",
        "does not bound the state d",
        "must be written in terms of its argument `h`",
    ] {
        assert!(es.iter().any(|e| e.contains(needle)), "{needle}: {es:#?}");
    }
    assert_eq!(es.len(), 7, "{es:#?}");
}

#[test]
fn a_state_named_region_is_still_a_state() {
    let src = ACC
        .replace(
            "state v, d;",
            "state v, region;\n    region v in [0, 35], region in [0, 100];",
        )
        .replace("d - tc*(v - vl)", "region - tc*(v - vl)");
    let body = default_region_body(&src);
    assert_eq!(f64_literals(&body), [0.0, 35.0, 0.0, 100.0], "{body}");
}
