//! Structural differentiation on the IR.
//!
//! Non-smooth functions get their almost-everywhere derivatives: `d|a| = sign(a) da`, `d sign(a) = 0`, and
//! `min`/`max` select the derivative of the active argument through `sign`. These are point derivatives;
//! they are not Jacobian bounds across a kink.

use crate::expr::FxHashMap;
use crate::expr::{Func, Graph, Id, Node, Var};

/// Differentiates expressions of one graph, memoising per (node, variable).
#[derive(Default)]
pub struct Differentiator {
    memo: FxHashMap<(Id, Var), Id>,
}

impl Differentiator {
    /// A fresh differentiator.
    pub fn new() -> Self {
        Self::default()
    }

    /// ∂e/∂v.
    ///
    /// Iterative: the derivatives of the children are computed first with an explicit stack (children left
    /// to right, so nodes are created in the order of a recursive walk), then each node's rule reads them from
    /// the memo. Expressions may be far deeper than the stack allows (a sum of many terms is as deep as it is
    /// long).
    pub fn diff(&mut self, g: &mut Graph, e: Id, v: Var) -> Id {
        if let Some(&d) = self.memo.get(&(e, v)) {
            return d;
        }
        let mut stack = vec![(e, false)];
        while let Some((id, expanded)) = stack.pop() {
            if self.memo.contains_key(&(id, v)) {
                continue;
            }
            if !expanded {
                let kids = g.node(id).children();
                if !kids.is_empty() {
                    stack.push((id, true));
                    stack.extend(
                        kids.into_iter()
                            .rev()
                            .filter(|&k| !self.memo.contains_key(&(k, v)))
                            .map(|k| (k, false)),
                    );
                    continue;
                }
            }
            let d = self.diff_node(g, id, v);
            self.memo.insert((id, v), d);
        }
        self.memo[&(e, v)]
    }

    /// The derivative of a child, already in the memo.
    fn child(&self, a: Id, v: Var) -> Id {
        self.memo[&(a, v)]
    }

    fn diff_node(&mut self, g: &mut Graph, e: Id, v: Var) -> Id {
        let node = g.node(e);
        match node {
            Node::Num(_) => g.num(0.0),
            Node::Var(w) => g.num(if w == v { 1.0 } else { 0.0 }),
            Node::Neg(a) => {
                let da = self.child(a, v);
                g.neg(da)
            }
            Node::Add(a, b) => {
                let (da, db) = (self.child(a, v), self.child(b, v));
                g.add(da, db)
            }
            Node::Sub(a, b) => {
                let (da, db) = (self.child(a, v), self.child(b, v));
                g.sub(da, db)
            }
            Node::Mul(a, b) => {
                let (da, db) = (self.child(a, v), self.child(b, v));
                let l = g.mul(da, b);
                let r = g.mul(a, db);
                g.add(l, r)
            }
            Node::Div(a, b) => {
                // (a/b)' = a'/b − a b'/b²
                let (da, db) = (self.child(a, v), self.child(b, v));
                let l = g.div(da, b);
                let ab = g.mul(a, db);
                let b2 = g.powi(b, 2);
                let r = g.div(ab, b2);
                g.sub(l, r)
            }
            Node::Powi(a, n) => {
                let da = self.child(a, v);
                let nn = g.num(f64::from(n));
                let p = g.powi(a, n - 1);
                let np = g.mul(nn, p);
                g.mul(np, da)
            }
            Node::Pow(a, b) => {
                // (a^b)' = a^b (b' ln a + b a'/a)
                let (da, db) = (self.child(a, v), self.child(b, v));
                let ln_a = g.func(Func::Ln, a);
                let t1 = g.mul(db, ln_a);
                let ba = g.mul(b, da);
                let t2 = g.div(ba, a);
                let s = g.add(t1, t2);
                g.mul(e, s)
            }
            Node::Func(f, a) => {
                let da = self.child(a, v);
                if g.num_value(da) == Some(0.0) {
                    return da;
                }
                let outer = match f {
                    Func::Sin => g.func(Func::Cos, a),
                    Func::Cos => {
                        let s = g.func(Func::Sin, a);
                        g.neg(s)
                    }
                    Func::Tan => {
                        let one = g.num(1.0);
                        let t2 = g.powi(e, 2);
                        g.add(one, t2)
                    }
                    Func::Atan => {
                        let one = g.num(1.0);
                        let a2 = g.powi(a, 2);
                        let den = g.add(one, a2);
                        g.div(one, den)
                    }
                    Func::Exp => e,
                    Func::Ln => {
                        let one = g.num(1.0);
                        g.div(one, a)
                    }
                    Func::Sqrt => {
                        let one = g.num(1.0);
                        let two = g.num(2.0);
                        let den = g.mul(two, e);
                        g.div(one, den)
                    }
                    Func::Abs => g.func(Func::Sign, a),
                    Func::Sign => return g.num(0.0),
                    Func::Tanh => {
                        let one = g.num(1.0);
                        let t2 = g.powi(e, 2);
                        g.sub(one, t2)
                    }
                };
                g.mul(outer, da)
            }
            Node::Min(a, b) | Node::Max(a, b) => {
                // min: a' where a < b, b' where b < a, the mean at a tie:
                // a'·step(b − a) + b'·step(a − b) with step(t) = (1 + sign t)/2. max: the same with the
                // arguments of step swapped. Each branch's slope is multiplied by exactly 1 or 0 away from a tie,
                // so a huge slope of the inactive branch cannot round the active one away.
                let (da, db) = (self.child(a, v), self.child(b, v));
                if da == db {
                    return da;
                }
                let (ta, tb) = if matches!(node, Node::Min(..)) {
                    (g.sub(b, a), g.sub(a, b))
                } else {
                    (g.sub(a, b), g.sub(b, a))
                };
                let step = |g: &mut Graph, t: Id| {
                    let one = g.num(1.0);
                    let two = g.num(2.0);
                    let s = g.func(Func::Sign, t);
                    let n = g.add(one, s);
                    g.div(n, two)
                };
                let sa = step(g, ta);
                let sb = step(g, tb);
                let l = g.mul(da, sa);
                let r = g.mul(db, sb);
                g.add(l, r)
            }
        }
    }
}
