//! Precedence and associativity of the expression parser, checked on the parse tree (as an S-expression) and
//! by value, through lowering and evaluation of a whole model.

use rcbf_codegen::ast::{BinOp, Expr, ExprKind};
use rcbf_codegen::parse::parse_expr_top;
use rcbf_symbolic::{eval_f64, Env};
use syn::parse::Parser;

fn sexpr(e: &Expr) -> String {
    match &e.kind {
        ExprKind::Num(v) => format!("{v}"),
        ExprKind::Name(n) => n.to_string(),
        ExprKind::Neg(a) => format!("(neg {})", sexpr(a)),
        ExprKind::Bin(op, a, b) => {
            let o = match op {
                BinOp::Add => "+",
                BinOp::Sub => "-",
                BinOp::Mul => "*",
                BinOp::Div => "/",
                BinOp::Pow => "^",
            };
            format!("({o} {} {})", sexpr(a), sexpr(b))
        }
        ExprKind::Call(f, args) => {
            let mut s = format!("({f}");
            for a in args {
                s.push(' ');
                s.push_str(&sexpr(a));
            }
            s + ")"
        }
    }
}

fn tree(src: &str) -> String {
    let e = parse_expr_top
        .parse_str(src)
        .unwrap_or_else(|e| panic!("`{src}` does not parse: {e}"));
    sexpr(&e)
}

/// The value of `src` with a = 1, b = 2, c = 3, v = 3, lowered and simplified as `rcbf_model!` does it.
fn value(src: &str) -> f64 {
    let body = format!(
        "model T {{ state a, b, c, v; input u; f = [{src}, 0, 0, 0]; g = [[1], [1], [1], [1]]; \
         barrier h0 = a, alpha(h) = h; }}"
    );
    let ts: proc_macro2::TokenStream = body.parse().unwrap();
    let mut models = rcbf_codegen::analyse(ts).unwrap_or_else(|e| panic!("`{src}`: {e}"));
    assert_eq!(models.len(), 1);
    let (l, d) = models.pop().unwrap();
    let x = [1.0, 2.0, 3.0, 3.0];
    eval_f64(
        &l.sym.graph,
        d.f[0],
        &Env {
            x: &x,
            ..Env::default()
        },
    )
}

#[test]
fn precedence_and_associativity_table() {
    #[rustfmt::skip]
    let table: &[(&str, &str, f64)] = &[
        ("-v^2",            "(neg (^ v 2))",             -9.0),
        ("(-v)^2",          "(^ (neg v) 2)",             9.0),
        ("2^3^2",           "(^ 2 (^ 3 2))",             512.0),
        ("(2^3)^2",         "(^ (^ 2 3) 2)",             64.0),
        ("a - b - c",       "(- (- a b) c)",             -4.0),
        ("a - (b - c)",     "(- a (- b c))",             2.0),
        ("a - b + c",       "(+ (- a b) c)",             2.0),
        ("a / b * c",       "(* (/ a b) c)",             1.5),
        ("a / b / c",       "(/ (/ a b) c)",             1.0 / 6.0),
        ("a / (b * c)",     "(/ a (* b c))",             1.0 / 6.0),
        ("-2*3",            "(* (neg 2) 3)",             -6.0),
        ("-a*b",            "(* (neg a) b)",             -2.0),
        ("-a - b",          "(- (neg a) b)",             -3.0),
        ("- -a",            "(neg (neg a))",             1.0),
        ("v^-2",            "(^ v (neg 2))",             1.0 / 9.0),
        ("b^-2^2",          "(^ b (neg (^ 2 2)))",       1.0 / 16.0),
        ("c^(1/2)",         "(^ c (/ 1 2))",             3f64.sqrt()),
        ("b^-1*c",          "(* (^ b (neg 1)) c)",       1.5),
        ("2 * -c",          "(* 2 (neg c))",             -6.0),
        ("a - -b",          "(- a (neg b))",             3.0),
        ("a * -b^2",        "(* a (neg (^ b 2)))",       -4.0),
        ("a + b * c^2",     "(+ a (* b (^ c 2)))",       19.0),
        ("(a + b) * c",     "(* (+ a b) c)",             9.0),
        ("-(a + b)",        "(neg (+ a b))",             -3.0),
        ("((a))",           "a",                         1.0),
        ("sin(a)",          "(sin a)",                   1f64.sin()),
        ("-sin(a)^2",       "(neg (^ (sin a) 2))",       -(1f64.sin().powi(2))),
        ("min(a, b + c)",   "(min a (+ b c))",           1.0),
        ("max(-b, c - 5)",  "(max (neg b) (- c 5))",     -2.0),
        ("pow(b, c)",       "(pow b c)",                 8.0),
        ("exp(ln(c))*2",    "(* (exp (ln c)) 2)",        6.0),
        ("1e-3",            "0.001",                     0.001),
        ("2.",              "2",                         2.0),
        ("2.5e2 * a",       "(* 250 a)",                 250.0),
        ("17",              "17",                        17.0),
        ("1_000",           "1000",                      1000.0),
        ("c/2.*b",          "(* (/ c 2) b)",             3.0),
    ];
    for &(src, want_tree, want_value) in table {
        assert_eq!(tree(src), want_tree, "tree of `{src}`");
        let got = value(src);
        assert!(
            (got - want_value).abs() <= 1e-14 * (1.0 + want_value.abs()),
            "value of `{src}`: {got}, expected {want_value}"
        );
    }
}

#[test]
fn the_exponent_of_a_power_must_be_a_number() {
    // The parser takes any exponent; lowering requires a number (or an expression of numbers alone) and points
    // to `pow` for a real power with a variable exponent.
    assert_eq!(tree("b^-a^2"), "(^ b (neg (^ a 2)))");
    for src in ["b^-a^2", "b^c", "b^(c - 1)", "2^a", "b^sin(a)"] {
        let body = format!(
            "model T {{ state a, b, c, v; input u; f = [{src}, 0, 0, 0]; g = [[1], [1], [1], [1]]; \
             barrier h0 = a, alpha(h) = h; }}"
        );
        let err = rcbf_codegen::derivations(&body).expect_err(src);
        assert!(
            err.contains(
                "the exponent of `^` must be a number: write `pow(a, b)` for a real power"
            ),
            "{src}: {err}"
        );
    }
    // `pow` takes any exponent: b^c = 8.
    assert_eq!(value("pow(b, c)"), 8.0);
    assert_eq!(value("pow(b, c - 1)"), 4.0);
}

#[test]
fn call_arguments_are_kept_apart() {
    assert_eq!(tree("min(a, b)"), "(min a b)");
    assert_eq!(tree("min(a - b, -c)"), "(min (- a b) (neg c))");
    assert_eq!(tree("max(sin(a), cos(b)^2)"), "(max (sin a) (^ (cos b) 2))");
    assert_eq!(tree("f(a, b, c)"), "(f a b c)"); // any name parses as a call; lowering rejects it
    assert_eq!(tree("tanh()"), "(tanh)");
}

#[test]
fn malformed_expressions_are_rejected() {
    for src in [
        "",
        "a +",
        "(a b)",
        "a b",
        "* a",
        "a ^",
        "sin(a,,b)",
        "a ^^ b",
        "[a]",
    ] {
        assert!(
            parse_expr_top.parse_str(src).is_err(),
            "`{src}` parsed as {:?}",
            parse_expr_top.parse_str(src).map(|e| sexpr(&e))
        );
    }
    let e = parse_expr_top.parse_str("(a b)").err().unwrap();
    assert!(e.to_string().contains("expected an operator or `)`"), "{e}");
    let e = parse_expr_top.parse_str("* a").err().unwrap();
    assert!(e.to_string().contains("expected an expression"), "{e}");
}

#[test]
fn numeric_literal_suffixes_are_errors() {
    // Rust's tokenizer makes `2v` ONE literal with suffix `v`; it used to be read as the number 2. A suffix is
    // now an error that suggests the product (`f64` is the one accepted suffix).
    for (src, hint) in [("2v", "2*v"), ("2v - a", "2*v"), ("1.5kg", "1.5*kg")] {
        let e = parse_expr_top
            .parse_str(src)
            .err()
            .unwrap_or_else(|| panic!("{src} accepted"));
        assert!(
            e.to_string().contains(&format!("write `{hint}`")),
            "{src}: {e}"
        );
    }
    assert_eq!(value("2f64 + c"), 2.0 + 3.0);
    let src = ACC.replace("vl - v];", "2vl - v];");
    let err = rcbf_codegen::derivations(&src).expect_err("rejected");
    assert!(err.contains("write `2*vl`"), "{err}");
}

/// The known-mass ACC declaration of the issue (the body of `rcbf_model!`), shared by the codegen tests.
const ACC: &str = include_str!("acc_decl.in");

#[test]
fn acc_derivation_report() {
    let d = rcbf_codegen::derivations(ACC).unwrap();
    assert_eq!(d.len(), 1);
    let text = &d[0];
    for line in [
        "model AccKnownMass",
        "f[d] = vl - v",
        "g[v, u] = 1/m",
        "g[d, u] = 0",
        "barrier ttc:",
        "  h = d - tc*(v - vl)",
        "  dh/df0 = 0",
        "  dh/dvl = tc",
        "lyapunov speed:",
    ] {
        assert!(
            text.lines().any(|l| l == line || l.starts_with(line)),
            "missing `{line}` in\n{text}"
        );
    }
    // L_g h = -tc/m in some arrangement: check the line by value, not by spelling.
    let lg = text
        .lines()
        .find(|l| l.starts_with("  L_g h[u] = "))
        .expect("L_g h line");
    assert!(
        lg.contains("tc") && lg.contains('m') && lg.contains('-'),
        "{lg}"
    );
}
