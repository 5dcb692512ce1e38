//! Evaluators of the IR in `f64` and in intervals: the oracle that generated code is tested against.
//!
//! Both use exactly the operations that generated code uses (`rcbf_interval::scalar` for sign, powi, pow,
//! min and max; for numbers, the exact point of a [`Node::Num`] and the nearest `f64` or the text-derived
//! enclosure of a [`Node::Lit`]), so a generated function and the evaluator agree bit for bit
//! up to the evaluation order that common-subexpression elimination leaves unchanged.

use crate::expr::{Func, Graph, Id, Node, Var, VarKind};
use rcbf_interval::{scalar, Interval};

/// Values of the variables, by kind.
#[derive(Clone, Copy, Debug, Default)]
pub struct Env<'a, T> {
    /// States.
    pub x: &'a [T],
    /// Inputs.
    pub u: &'a [T],
    /// Parameters.
    pub theta: &'a [T],
    /// Parameter rates.
    pub theta_dot: &'a [T],
    /// Constants.
    pub consts: &'a [T],
}

impl<T: Copy> Env<'_, T> {
    /// The value of a variable.
    pub fn get(&self, v: Var) -> T {
        let i = v.index as usize;
        match v.kind {
            VarKind::State => self.x[i],
            VarKind::Input => self.u[i],
            VarKind::Param => self.theta[i],
            VarKind::Rate => self.theta_dot[i],
            VarKind::Const => self.consts[i],
        }
    }
}

/// Apply a one-argument function to an `f64`, as generated code does.
pub fn apply_f64(f: Func, a: f64) -> f64 {
    match f {
        Func::Sin => a.sin(),
        Func::Cos => a.cos(),
        Func::Tan => a.tan(),
        Func::Atan => a.atan(),
        Func::Exp => a.exp(),
        Func::Ln => a.ln(),
        Func::Sqrt => a.sqrt(),
        Func::Abs => a.abs(),
        Func::Sign => scalar::sign(a),
        Func::Tanh => a.tanh(),
    }
}

/// Apply a one-argument function to an interval, as generated code does.
pub fn apply_interval(f: Func, a: Interval) -> Interval {
    match f {
        Func::Sin => a.sin(),
        Func::Cos => a.cos(),
        Func::Tan => a.tan(),
        Func::Atan => a.atan(),
        Func::Exp => a.exp(),
        Func::Ln => a.ln(),
        Func::Sqrt => a.sqrt(),
        Func::Abs => a.abs(),
        Func::Sign => a.sign(),
        Func::Tanh => a.tanh(),
    }
}

/// Evaluate many roots in `f64` over one pass of the shared DAG.
pub fn eval_f64_many(g: &Graph, roots: &[Id], env: &Env<'_, f64>) -> Vec<f64> {
    let order = g.reachable(roots);
    let mut val = vec![0.0f64; g.len()];
    for id in order {
        let v = |i: Id| val[i.index()];
        let r = match g.node(id) {
            Node::Num(b) => f64::from_bits(b),
            Node::Lit(k) => g.lit(k).nearest,
            Node::Var(var) => env.get(var),
            Node::Neg(a) => -v(a),
            Node::Add(a, b) => v(a) + v(b),
            Node::Sub(a, b) => v(a) - v(b),
            Node::Mul(a, b) => v(a) * v(b),
            Node::Div(a, b) => v(a) / v(b),
            Node::Powi(a, n) => scalar::powi(v(a), n),
            Node::Pow(a, b) => scalar::pow(v(a), v(b)),
            Node::Func(f, a) => apply_f64(f, v(a)),
            Node::Min(a, b) => scalar::min(v(a), v(b)),
            Node::Max(a, b) => scalar::max(v(a), v(b)),
        };
        val[id.index()] = r;
    }
    roots.iter().map(|r| val[r.index()]).collect()
}

/// Evaluate one root in `f64`.
pub fn eval_f64(g: &Graph, root: Id, env: &Env<'_, f64>) -> f64 {
    eval_f64_many(g, &[root], env)[0]
}

/// Evaluate many roots in interval arithmetic over one pass of the shared DAG (the natural inclusion).
pub fn eval_interval_many(g: &Graph, roots: &[Id], env: &Env<'_, Interval>) -> Vec<Interval> {
    let order = g.reachable(roots);
    let mut val = vec![Interval::ZERO; g.len()];
    for id in order {
        let v = |i: Id| val[i.index()];
        let r = match g.node(id) {
            Node::Num(b) => Interval::point(f64::from_bits(b)),
            Node::Lit(k) => g.lit(k).enclosure,
            Node::Var(var) => env.get(var),
            Node::Neg(a) => -v(a),
            Node::Add(a, b) => v(a) + v(b),
            Node::Sub(a, b) => v(a) - v(b),
            Node::Mul(a, b) => v(a) * v(b),
            Node::Div(a, b) => v(a) / v(b),
            Node::Powi(a, n) => v(a).powi(n),
            Node::Pow(a, b) => v(a).pow(v(b)),
            Node::Func(f, a) => apply_interval(f, v(a)),
            Node::Min(a, b) => v(a).min(v(b)),
            Node::Max(a, b) => v(a).max(v(b)),
        };
        val[id.index()] = r;
    }
    roots.iter().map(|r| val[r.index()]).collect()
}

/// Evaluate one root in interval arithmetic.
pub fn eval_interval(g: &Graph, root: Id, env: &Env<'_, Interval>) -> Interval {
    eval_interval_many(g, &[root], env)[0]
}
