//! The LaTeX printer of the IR (`Graph::latex`), next to the readable `Display`.

use rcbf_symbolic::{Func, Graph, Var, VarKind};

fn name(v: Var) -> String {
    match v.kind {
        VarKind::State => ["x", "vl"][v.index as usize].to_string(),
        VarKind::Rate => "\\dot{p}".to_string(),
        _ => "p".to_string(),
    }
}

#[test]
fn every_node_kind() {
    let mut g = Graph::new();
    let x = g.var(Var::state(0));
    let vl = g.var(Var::state(1));
    let p = g.var(Var::param(0));
    let pd = g.var(Var::rate(0));
    let show = |g: &Graph, id| g.latex(id, &name).to_string();

    let s = g.add(x, vl);
    let q = g.div(s, p);
    assert_eq!(show(&g, q), "\\frac{x + vl}{p}");
    let n = g.neg(q);
    let sq = g.powi(s, 2);
    let m = g.mul(n, sq);
    // (−a)·b is built as −(a·b).
    assert_eq!(
        show(&g, m),
        "-\\left(\\frac{x + vl}{p} \\cdot \\left(x + vl\\right)^{2}\\right)"
    );
    let r = g.pow(x, p);
    assert_eq!(show(&g, r), "x^{p}");
    let inv = g.powi(x, -1);
    assert_eq!(show(&g, inv), "x^{-1}");
    let sin = g.func(Func::Sin, s);
    let sqrt = g.func(Func::Sqrt, x);
    let abs = g.func(Func::Abs, vl);
    let sign = g.func(Func::Sign, x);
    let atan = g.func(Func::Atan, x);
    let t1 = g.sub(sin, sqrt);
    let t2 = g.mul(abs, sign);
    let t3 = g.min(t1, t2);
    let t4 = g.max(t3, atan);
    assert_eq!(
        show(&g, t4),
        "\\max\\left(\\min\\left(\\sin\\left(x + vl\\right) - \\sqrt{x}, \\left|vl\\right| \\cdot \\operatorname{sign}\\left(x\\right)\\right), \\arctan\\left(x\\right)\\right)"
    );
    let k = g.num(1.5);
    let rate = g.mul(k, pd);
    let d = g.sub(x, s);
    let e = g.sub(rate, d);
    assert_eq!(
        show(&g, e),
        "1.5 \\cdot \\dot{p} - \\left(x - \\left(x + vl\\right)\\right)"
    );
}
