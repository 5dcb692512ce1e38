//! Decimal literals are exact or not from their text, never from their `f64`: an inexact literal is a
//! `Node::Lit` that no smart constructor or rewrite folds, with its nearest `f64` for point evaluation and its
//! text-derived enclosure for interval evaluation.

use rcbf_interval::Interval;
use rcbf_symbolic::{eval_f64, eval_interval, simplify, Env, Graph, Limits, Node, Var};

fn env_iv(x: &[Interval]) -> Env<'_, Interval> {
    Env {
        x,
        u: &[],
        theta: &[],
        theta_dot: &[],
        consts: &[],
    }
}

fn env_pt(x: &[f64]) -> Env<'_, f64> {
    Env {
        x,
        ..Env::default()
    }
}

#[test]
fn exact_literals_are_numbers_inexact_ones_are_not() {
    let mut g = Graph::new();
    for t in ["2", "0.5", "1e22", "9007199254740992", "0.000244140625"] {
        let id = g.literal(t).unwrap();
        assert!(matches!(g.node(id), Node::Num(_)), "{t}");
    }
    for t in [
        "0.1",
        "3.0000000000000001",
        "0.99999999999999999",
        "1e-400",
        "9007199254740993",
    ] {
        let id = g.literal(t).unwrap();
        assert!(matches!(g.node(id), Node::Lit(_)), "{t}");
        assert_eq!(g.num_value(id), None, "{t}");
        // Equal texts share the node.
        assert_eq!(g.literal(t).unwrap(), id);
    }
    let n = g.literal("-0.1").unwrap();
    assert!(matches!(g.node(n), Node::Neg(_)));
    assert!(g.literal("1.2.3").is_err());
}

/// `lit * a` at `a = 1`: the point value is the nearest f64, the enclosure is the literal's.
fn product_at_one(text: &str, simplified: bool) -> (f64, Interval) {
    let mut g = Graph::new();
    let c = g.literal(text).unwrap();
    let a = g.var(Var::state(0));
    let mut e = g.mul(c, a);
    if simplified {
        e = simplify(&mut g, e, Limits::default()).0;
    }
    let one = [1.0];
    let one_iv = [Interval::ONE];
    (
        eval_f64(&g, e, &env_pt(&one)),
        eval_interval(&g, e, &env_iv(&one_iv)),
    )
}

/// Whether `iv` contains `[lo, hi]` (the literal's enclosure; the product with `[1, 1]` may widen it).
fn covers(iv: Interval, lo: f64, hi: f64) -> bool {
    iv.lo <= lo && hi <= iv.hi
}

#[test]
fn literal_enclosures_are_the_tightest() {
    let mut g = Graph::new();
    for (t, lo, hi) in [
        ("3.0000000000000001", 3.0, 3.0f64.next_up()),
        ("0.99999999999999999", 1.0f64.next_down(), 1.0),
        ("1e-400", 0.0, f64::from_bits(1)),
        ("0.1", 0.1f64.next_down(), 0.1),
    ] {
        let id = g.literal(t).unwrap();
        assert_eq!(
            eval_interval(&g, id, &env_iv(&[])),
            Interval::new(lo, hi),
            "{t}"
        );
    }
}

#[test]
fn inexact_literals_do_not_fold() {
    for simplified in [false, true] {
        // 3.0000000000000001 * a is not 3 * a.
        let (p, iv) = product_at_one("3.0000000000000001", simplified);
        assert_eq!(p, 3.0);
        assert!(
            covers(iv, 3.0, 3.0f64.next_up()),
            "{iv}, simplified: {simplified}"
        );
        // 0.99999999999999999 * a is not a.
        let (p, iv) = product_at_one("0.99999999999999999", simplified);
        assert_eq!(p, 1.0);
        assert!(
            covers(iv, 1.0f64.next_down(), 1.0),
            "{iv}, simplified: {simplified}"
        );
        // 1e-400 * a is not 0.
        let (p, iv) = product_at_one("1e-400", simplified);
        assert_eq!(p, 0.0);
        assert!(
            covers(iv, 0.0, f64::from_bits(1)),
            "{iv}, simplified: {simplified}"
        );
        // 2^53 + 1 is not 2^53.
        let (p, iv) = product_at_one("9007199254740993", simplified);
        let b = 2f64.powi(53);
        assert_eq!(p, b);
        assert!(covers(iv, b, b + 2.0), "{iv}, simplified: {simplified}");
        // 0.5 is exact: a point.
        let (_, iv) = product_at_one("0.5", simplified);
        assert_eq!(iv, Interval::point(0.5));
    }
}

#[test]
fn folding_and_rewrites_skip_inexact_literals() {
    let mut g = Graph::new();
    let a = g.var(Var::state(0));
    let tiny = g.literal("1e-400").unwrap();
    let one = g.literal("0.99999999999999999").unwrap();
    let two = g.literal("2").unwrap();
    // Smart constructors: 1e-400 * a is a product, 0.99999999999999999 * a is a product, 2 - 1e-400 is not 2.
    let m1 = g.mul(tiny, a);
    let m2 = g.mul(one, a);
    assert!(matches!(g.node(m1), Node::Mul(..)));
    assert!(matches!(g.node(m2), Node::Mul(..)));
    let d = g.sub(two, tiny);
    assert!(matches!(g.node(d), Node::Sub(..)));
    // Through egg: (a + 1e-400) - a and a * 0.99999999999999999 + 0 keep the literal.
    let s = g.add(a, tiny);
    let e = g.sub(s, a);
    let (r, _) = simplify(&mut g, e, Limits::default());
    let v = eval_interval(&g, r, &env_iv(&[Interval::point(5.0)]));
    assert!(v.hi > 0.0, "(a + 1e-400) - a folded to {v}");
    // Two different texts with the same f64 are different nodes: 0.1 - 0.10000000000000000001 is not 0.
    let p = g.literal("0.1").unwrap();
    let q = g.literal("0.10000000000000000001").unwrap();
    assert_ne!(p, q);
    let e = g.sub(p, q);
    let (r, _) = simplify(&mut g, e, Limits::default());
    let v = eval_interval(&g, r, &env_iv(&[]));
    assert!(v.lo < 0.0, "0.1 - 0.10000000000000000001 enclosed as {v}");
    // The display shows the text.
    let names = |_: Var| "a".to_string();
    let m = g.mul(one, a);
    assert_eq!(g.display(m, &names).to_string(), "0.99999999999999999*a");
}
