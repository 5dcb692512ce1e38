//! `simplify` never changes a value, never grows an expression, is deterministic, applies the intended
//! rewrites and none of the unsound ones.
//!
//! Value tolerance: the rewrites (factoring, moving a division, commuting) change the rounding of the
//! computation, not its real value. The rounding error of an `f64` evaluation is bounded by a small multiple of
//! u·M, with u = 2^-53 and M the largest intermediate magnitude, times the error growth through the operations
//! above it; we accept |before − after| ≤ 1e-9·(1 + |before| + M), which is 1e7·u·M. A wrong rewrite (a lost
//! sign, a dropped term) changes the value by O(1) relative to the terms involved. Non-finite values on
//! either side are skipped (the rules hold "where both sides are defined") and counted.

use crate::common;

use common::*;
use rcbf_symbolic::{eval_f64, simplify, Env, Func, Graph, Id, Limits, Node, Var};

#[derive(Default, Debug)]
struct Stats {
    expressions: usize,
    compared: usize,
    skipped: usize,
    changed: usize,
}

fn check_same_values(
    g: &Graph,
    before: Id,
    after: Id,
    rng: &mut Rng,
    points: usize,
    stats: &mut Stats,
) {
    for _ in 0..points {
        let z = point(rng);
        let a = eval_at(g, before, &z);
        let b = eval_at(g, after, &z);
        if !a.is_finite() || !b.is_finite() {
            stats.skipped += 1;
            continue;
        }
        stats.compared += 1;
        let m = max_intermediate(g, before, &z).max(max_intermediate(g, after, &z));
        assert!(
            (a - b).abs() <= 1e-9 * (1.0 + a.abs() + m),
            "value changed at {z:?}: {a} -> {b} (M = {m})\n  before: {}\n  after:  {}",
            g.display(before, &name),
            g.display(after, &name)
        );
    }
}

fn raw(g: &mut Graph, n: Node) -> Id {
    g.intern(n)
}

/// Expressions built to trigger each rule, around random subexpressions; the smart constructors are bypassed
/// (`Graph::intern`) where they would already do the rewrite.
fn rule_triggers(g: &mut Graph, rng: &mut Rng) -> Vec<Id> {
    let mut gen = Gen::new(g, rng);
    let depth = 1 + gen.rng.below(3) as u32;
    let (s, t, r) = (gen.expr(depth), gen.expr(depth), gen.expr(depth));
    let g = gen.g;
    let zero = g.num(0.0);
    let one = g.num(1.0);
    let m1 = g.num(-1.0);
    let st = raw(g, Node::Mul(s, t));
    let ts = raw(g, Node::Mul(t, s));
    let sr = raw(g, Node::Mul(s, r));
    let s_r = raw(g, Node::Div(s, r));
    let t_r = raw(g, Node::Div(t, r));
    let t_over_r = raw(g, Node::Div(t, r));
    let neg_s = raw(g, Node::Neg(s));
    let s_t = raw(g, Node::Sub(s, t));
    let s1 = raw(g, Node::Mul(s, one));
    vec![
        raw(g, Node::Sub(s, s)),
        raw(g, Node::Sub(st, ts)),
        s1,
        raw(g, Node::Add(s1, zero)),
        raw(g, Node::Add(s, zero)),
        raw(g, Node::Sub(s, zero)),
        raw(g, Node::Sub(zero, s)),
        raw(g, Node::Mul(s, zero)),
        raw(g, Node::Mul(s, m1)),
        raw(g, Node::Div(s, one)),
        raw(g, Node::Add(st, sr)),
        raw(g, Node::Sub(st, sr)),
        raw(g, Node::Add(s_r, t_r)),
        raw(g, Node::Sub(s_r, t_r)),
        raw(g, Node::Neg(neg_s)),
        raw(g, Node::Mul(s, s)),
        raw(g, Node::Mul(s, t_over_r)),
        raw(g, Node::Div(neg_s, t)),
        raw(g, Node::Neg(s_t)),
        raw(g, Node::Add(s, neg_s)),
        raw(g, Node::Sub(s, neg_s)),
        raw(g, Node::Mul(s, neg_s)),
        raw(g, Node::Powi(s, 1)),
    ]
}

#[test]
fn simplification_preserves_values_and_never_grows() {
    let mut stats = Stats::default();
    let mut rng = Rng::new(42);
    let mut prng = Rng::new(4242);
    let mut hit_limit = 0;
    let points = 50;
    // 300 random expressions.
    for _ in 0..300 {
        let mut g = Graph::new();
        let e = Gen::new(&mut g, &mut rng).generate().root;
        let (s, rep) = simplify(&mut g, e, Limits::default());
        stats.expressions += 1;
        hit_limit += rep.hit_limit as usize;
        stats.changed += (s != e) as usize;
        assert!(rep.size_after <= rep.size_before, "{rep:?}");
        assert!(
            g.dag_size(s) <= rep.size_after.max(g.dag_size(e)),
            "{rep:?}"
        );
        check_same_values(&g, e, s, &mut prng, points, &mut stats);
    }
    // 20 rounds of rule triggers (23 expressions each).
    for _ in 0..20 {
        let mut g = Graph::new();
        for e in rule_triggers(&mut g, &mut rng) {
            let (s, rep) = simplify(&mut g, e, Limits::default());
            stats.expressions += 1;
            hit_limit += rep.hit_limit as usize;
            stats.changed += (s != e) as usize;
            assert!(rep.size_after <= rep.size_before, "{rep:?}");
            check_same_values(&g, e, s, &mut prng, points, &mut stats);
        }
    }
    eprintln!(
        "simplify: {} expressions ({} changed, {hit_limit} stopped at a limit), {} values compared, {} skipped (non-finite)",
        stats.expressions, stats.changed, stats.compared, stats.skipped
    );
    assert!(stats.expressions >= 300 + 20 * 23);
    assert!(stats.skipped * 5 < stats.compared, "{stats:?}");
    // The rule-trigger expressions alone guarantee that a good share of the inputs is actually rewritten.
    assert!(stats.changed >= 20 * 15, "{stats:?}");
}

#[test]
fn simplification_is_deterministic_across_fresh_graphs() {
    for seed in 0..40u64 {
        let mut shown = Vec::new();
        for _ in 0..2 {
            let mut rng = Rng::new(9000 + seed);
            let mut g = Graph::new();
            let e = Gen::new(&mut g, &mut rng).generate().root;
            let (s, rep) = simplify(&mut g, e, Limits::default());
            // Simplifying again in the same graph gives the same node.
            let (s2, _) = simplify(&mut g, e, Limits::default());
            assert_eq!(s, s2);
            shown.push((g.display(s, &name).to_string(), rep));
        }
        assert_eq!(shown[0], shown[1], "seed {seed}");
    }
}

fn names() -> impl Fn(Var) -> String {
    |v: Var| match v.index {
        0 => "a".to_string(),
        1 => "b".to_string(),
        2 => "c".to_string(),
        i => format!("v{i}"),
    }
}

/// Parse a tiny prefix syntax into raw (un-simplified) nodes: `(+ a b)`, `(neg a)`, `(powi a 2)`, `(sqrt a)`,
/// numbers, and the names a b c (states 0, 1, 2). Raw nodes make sure that egg, not a smart constructor, does
/// the rewrite.
fn build(g: &mut Graph, src: &str) -> Id {
    let toks: Vec<String> = src
        .replace('(', " ( ")
        .replace(')', " ) ")
        .split_whitespace()
        .map(str::to_string)
        .collect();
    let mut pos = 0;
    let id = build_rec(g, &toks, &mut pos);
    assert_eq!(pos, toks.len(), "trailing tokens in {src}");
    id
}

fn build_rec(g: &mut Graph, toks: &[String], pos: &mut usize) -> Id {
    let t = toks[*pos].clone();
    *pos += 1;
    if t != "(" {
        return match t.as_str() {
            "a" => g.var(Var::state(0)),
            "b" => g.var(Var::state(1)),
            "c" => g.var(Var::state(2)),
            num => g.num(num.parse().unwrap_or_else(|_| panic!("bad token {num}"))),
        };
    }
    let op = toks[*pos].clone();
    *pos += 1;
    let mut kids = Vec::new();
    let mut n = None;
    while toks[*pos] != ")" {
        if op == "powi" && kids.len() == 1 {
            n = Some(toks[*pos].parse::<i32>().unwrap());
            *pos += 1;
        } else {
            kids.push(build_rec(g, toks, pos));
        }
    }
    *pos += 1;
    let node = match (op.as_str(), kids.as_slice()) {
        ("+", &[a, b]) => Node::Add(a, b),
        ("-", &[a, b]) => Node::Sub(a, b),
        ("*", &[a, b]) => Node::Mul(a, b),
        ("/", &[a, b]) => Node::Div(a, b),
        ("neg", &[a]) => Node::Neg(a),
        ("powi", &[a]) => Node::Powi(a, n.unwrap()),
        ("pow", &[a, b]) => Node::Pow(a, b),
        ("min", &[a, b]) => Node::Min(a, b),
        ("max", &[a, b]) => Node::Max(a, b),
        (f, &[a]) => Node::Func(
            Func::from_name(f).unwrap_or_else(|| panic!("unknown {f}")),
            a,
        ),
        _ => panic!("bad node {op}"),
    };
    g.intern(node)
}

fn simplified(src: &str) -> String {
    let mut g = Graph::new();
    let e = build(&mut g, src);
    let (s, _) = simplify(&mut g, e, Limits::default());
    g.display(s, &names()).to_string()
}

#[test]
fn rewrite_table() {
    // (input in prefix form, expected display of the simplified form)
    #[rustfmt::skip]
    let table: &[(&str, &str)] = &[
        ("(+ (* a 1) 0)",                  "a"),
        ("(- a a)",                        "0"),
        ("(- (* a b) (* b a))",            "0"),
        ("(* a 0)",                        "0"),
        ("(/ a 1)",                        "a"),
        ("(- a 0)",                        "a"),
        ("(- 0 a)",                        "-a"),
        ("(* a -1)",                       "-a"),
        ("(neg (neg a))",                  "a"),
        ("(+ a (neg b))",                  "a - b"),
        ("(- a (neg b))",                  "a + b"),
        ("(neg (- a b))",                  "b - a"),
        // `sq` (a*a => a^2) does not make the term smaller under AstSize, so the input is kept.
        ("(* a a)",                        "a*a"),
        ("(* (* a a) b)",                  "a*a*b"),
        ("(powi a 1)",                     "a"),
        ("(+ (* 2 3) a)",                  "6 + a"),
        ("(* (+ 1 1) (powi 3 2))",         "18"),
        ("(sin (- (+ a 0) a))",            "sin(0)"),
        ("(- (sin (* a 1)) (sin a))",      "0"),
    ];
    for (src, want) in table {
        assert_eq!(&simplified(src), want, "simplify {src}");
    }
}

/// Whether `e` is `a*(b ± c)` up to commutation, with a, b, c the states 0, 1, 2.
fn is_factored(g: &Graph, e: Id, sub: bool) -> bool {
    let [a, b, c] = [0, 1, 2].map(|i| Node::Var(Var::state(i)));
    let Node::Mul(l, r) = g.node(e) else {
        return false;
    };
    let (outer, inner) = if g.node(l) == a { (l, r) } else { (r, l) };
    if g.node(outer) != a {
        return false;
    }
    match (g.node(inner), sub) {
        (Node::Add(x, y), false) => {
            let (x, y) = (g.node(x), g.node(y));
            (x == b && y == c) || (x == c && y == b)
        }
        (Node::Sub(x, y), true) => g.node(x) == b && g.node(y) == c,
        _ => false,
    }
}

#[test]
fn factoring_rules() {
    let mut g = Graph::new();
    let e = build(&mut g, "(+ (* a b) (* a c))");
    let (s, rep) = simplify(&mut g, e, Limits::default());
    assert!(is_factored(&g, s, false), "{}", g.display(s, &names()));
    assert_eq!((rep.size_before, rep.size_after), (7, 5));

    let e = build(&mut g, "(- (* b a) (* a c))");
    let (s, _) = simplify(&mut g, e, Limits::default());
    assert!(is_factored(&g, s, true), "{}", g.display(s, &names()));

    // a/c + b/c => (a + b)/c
    let e = build(&mut g, "(+ (/ a c) (/ b c))");
    let (s, _) = simplify(&mut g, e, Limits::default());
    let Node::Div(num, den) = g.node(s) else {
        panic!("not a division: {}", g.display(s, &names()));
    };
    assert_eq!(g.node(den), Node::Var(Var::state(2)));
    assert!(
        matches!(g.node(num), Node::Add(..)),
        "{}",
        g.display(s, &names())
    );
    let x = [1.0, 2.0, 4.0];
    let env = Env {
        x: &x,
        ..Env::default()
    };
    assert_eq!(eval_f64(&g, s, &env), 0.75);
}

#[test]
fn unsound_rewrites_are_not_applied() {
    let at = |g: &Graph, e: Id, a: f64| {
        let x = [a];
        eval_f64(
            g,
            e,
            &Env {
                x: &x,
                ..Env::default()
            },
        )
    };
    // x/x stays a division: NaN at x = 0 must stay NaN.
    let mut g = Graph::new();
    let e = build(&mut g, "(/ a a)");
    let (s, _) = simplify(&mut g, e, Limits::default());
    assert!(
        matches!(g.node(s), Node::Div(..)),
        "{}",
        g.display(s, &names())
    );
    assert!(at(&g, s, 0.0).is_nan());
    assert_eq!(at(&g, s, 3.0), 1.0);

    // sqrt(x)^2 is not x: NaN for x < 0.
    let e = build(&mut g, "(powi (sqrt a) 2)");
    let (s, _) = simplify(&mut g, e, Limits::default());
    assert_eq!(g.display(s, &names()).to_string(), "sqrt(a)^2");
    assert!(at(&g, s, -1.0).is_nan());

    // sqrt(x)*sqrt(x) becomes sqrt(x)^2 at most, never x.
    let e = build(&mut g, "(* (sqrt a) (sqrt a))");
    let (s, _) = simplify(&mut g, e, Limits::default());
    assert!(at(&g, s, -1.0).is_nan(), "{}", g.display(s, &names()));

    // exp(ln(x)) is not x.
    let e = build(&mut g, "(exp (ln a))");
    let (s, _) = simplify(&mut g, e, Limits::default());
    assert_eq!(g.display(s, &names()).to_string(), "exp(ln(a))");
    assert!(at(&g, s, -2.0).is_nan());

    // ln(exp(x)) stays too (it is x everywhere, but there is no such rule and extraction must keep it).
    let e = build(&mut g, "(ln (exp a))");
    let (s, _) = simplify(&mut g, e, Limits::default());
    assert_eq!(g.display(s, &names()).to_string(), "ln(exp(a))");

    // (x*y)/y is not x.
    let e = build(&mut g, "(/ (* a b) b)");
    let (s, _) = simplify(&mut g, e, Limits::default());
    assert!(
        matches!(g.node(s), Node::Div(..)),
        "{}",
        g.display(s, &names())
    );

    // Inexact constants are not folded: 0.1 + 0.2 is not 0.30000000000000004 or 0.3.
    let e = build(&mut g, "(+ 0.1 0.2)");
    let (s, _) = simplify(&mut g, e, Limits::default());
    assert!(
        matches!(g.node(s), Node::Add(..)),
        "{}",
        g.display(s, &names())
    );
    // ... but exact integer arithmetic is.
    let e = build(&mut g, "(/ 12 4)");
    let (s, _) = simplify(&mut g, e, Limits::default());
    assert_eq!(g.num_value(s), Some(3.0));
    let e = build(&mut g, "(/ 1 3)");
    let (s, _) = simplify(&mut g, e, Limits::default());
    assert!(g.num_value(s).is_none());
}

#[test]
fn limits_are_reported() {
    // A sum of many products gives egg plenty to do: with one iteration it cannot saturate.
    let mut g = Graph::new();
    let e = build(
        &mut g,
        "(+ (+ (* a b) (* a c)) (+ (* b c) (+ (* (* a b) c) (* c (* b a)))))",
    );
    let (_, rep) = simplify(
        &mut g,
        e,
        Limits {
            iterations: 1,
            nodes: 10_000,
        },
    );
    assert!(rep.hit_limit);
    let (s, rep) = simplify(&mut g, e, Limits::default());
    assert!(rep.size_after < rep.size_before);
    let x = [1.5, -2.0, 0.75];
    let env = Env {
        x: &x,
        ..Env::default()
    };
    let (a, b) = (eval_f64(&g, e, &env), eval_f64(&g, s, &env));
    assert!((a - b).abs() <= 1e-12 * (1.0 + a.abs()), "{a} vs {b}");
}

#[test]
fn simplification_does_not_depend_on_unrelated_nodes_of_the_graph() {
    // The same expression, once in a fresh graph and once in a graph that already holds other expressions
    // (so its nodes get other ids, in another relative order), simplifies to the same displayed term.
    let mut differ = 0;
    for seed in 0..40u64 {
        let mut g1 = Graph::new();
        let e1 = Gen::new(&mut g1, &mut Rng::new(7000 + seed))
            .generate()
            .root;
        let (s1, _) = simplify(&mut g1, e1, Limits::default());

        let mut g2 = Graph::new();
        let mut other = Rng::new(123 + seed);
        for _ in 0..3 {
            Gen::new(&mut g2, &mut other).generate();
        }
        let e2 = Gen::new(&mut g2, &mut Rng::new(7000 + seed))
            .generate()
            .root;
        assert_eq!(
            g1.display(e1, &name).to_string(),
            g2.display(e2, &name).to_string()
        );
        let (s2, _) = simplify(&mut g2, e2, Limits::default());
        let (d1, d2) = (
            g1.display(s1, &name).to_string(),
            g2.display(s2, &name).to_string(),
        );
        if d1 != d2 {
            differ += 1;
            eprintln!("seed {seed}:\n  {d1}\n  {d2}");
        }
    }
    assert_eq!(differ, 0);
}
