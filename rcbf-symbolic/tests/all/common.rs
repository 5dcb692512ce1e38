//! Shared helpers of the rcbf-symbolic integration tests: a SplitMix64 generator and a random expression
//! generator over three variables (two states and one parameter) that uses every node kind.
//!
//! A module of the `all` test binary; the other modules use it with `use crate::common;`.
#![allow(dead_code)]

use rcbf_symbolic::{Env, Func, Graph, Id, Node, Var, VarKind};

/// SplitMix64.
#[derive(Clone, Debug)]
pub(crate) struct Rng(u64);

impl Rng {
    pub(crate) fn new(seed: u64) -> Self {
        Rng(seed)
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi].
    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        (lo + (hi - lo) * self.unit()).clamp(lo, hi)
    }

    /// Uniform index below `n`.
    pub(crate) fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// The three variables of the generated expressions: x0, θ0, x1.
pub(crate) const VARS: [Var; 3] = [
    Var {
        kind: VarKind::State,
        index: 0,
    },
    Var {
        kind: VarKind::Param,
        index: 0,
    },
    Var {
        kind: VarKind::State,
        index: 1,
    },
];

/// Names for `Graph::display`.
pub(crate) fn name(v: Var) -> String {
    match (v.kind, v.index) {
        (VarKind::State, 0) => "x".into(),
        (VarKind::State, 1) => "y".into(),
        (VarKind::Param, 0) => "p".into(),
        (k, i) => format!("{k:?}{i}"),
    }
}

/// Evaluate at a point `z = [x0, θ0, x1]`.
pub(crate) fn eval_at(g: &Graph, e: Id, z: &[f64; 3]) -> f64 {
    let x = [z[0], z[2]];
    let th = [z[1]];
    rcbf_symbolic::eval_f64(
        g,
        e,
        &Env {
            x: &x,
            u: &[],
            theta: &th,
            theta_dot: &[],
            consts: &[],
        },
    )
}

/// Evaluate several roots at once.
pub(crate) fn eval_many_at(g: &Graph, roots: &[Id], z: &[f64; 3]) -> Vec<f64> {
    let x = [z[0], z[2]];
    let th = [z[1]];
    rcbf_symbolic::eval_f64_many(
        g,
        roots,
        &Env {
            x: &x,
            u: &[],
            theta: &th,
            theta_dot: &[],
            consts: &[],
        },
    )
}

/// The largest magnitude of any node reachable from `e` at `z` (a scale for rounding errors).
pub(crate) fn max_intermediate(g: &Graph, e: Id, z: &[f64; 3]) -> f64 {
    let nodes = g.reachable(&[e]);
    eval_many_at(g, &nodes, z)
        .into_iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
}

/// A random expression with the arguments of the kinks (`abs`, `sign`, `min`, `max`) it contains.
pub(crate) struct Generated {
    pub(crate) root: Id,
    /// For each kink, an expression that is zero exactly at the kink.
    pub(crate) kinks: Vec<Id>,
}

/// Node kinds the generator draws from; the counter records which were produced.
pub(crate) const KINDS: [&str; 20] = [
    "add", "sub", "mul", "div", "neg", "powi", "pow", "sin", "cos", "tan", "atan", "exp", "ln",
    "sqrt", "abs", "sign", "tanh", "min", "max", "leaf",
];

pub(crate) struct Gen<'a> {
    pub(crate) g: &'a mut Graph,
    pub(crate) rng: &'a mut Rng,
    pub(crate) kinks: Vec<Id>,
    pub(crate) used: [usize; 20],
}

const NUMS: [f64; 7] = [0.5, 2.0, 3.0, -1.5, 0.25, 1.8, -0.7];

impl<'a> Gen<'a> {
    pub(crate) fn new(g: &'a mut Graph, rng: &'a mut Rng) -> Self {
        Gen {
            g,
            rng,
            kinks: vec![],
            used: [0; 20],
        }
    }

    pub(crate) fn leaf(&mut self) -> Id {
        self.used[19] += 1;
        if self.rng.below(10) < 7 {
            let v = VARS[self.rng.below(3)];
            self.g.var(v)
        } else {
            let c = NUMS[self.rng.below(NUMS.len())];
            self.g.num(c)
        }
    }

    /// `1 + a^2` or `2 + sin a`: a positive expression built from `a`.
    fn positive(&mut self, a: Id) -> Id {
        if self.rng.below(2) == 0 {
            let one = self.g.num(1.0);
            let a2 = self.g.powi(a, 2);
            self.g.add(one, a2)
        } else {
            let two = self.g.num(2.0);
            let s = self.g.func(Func::Sin, a);
            self.g.add(two, s)
        }
    }

    /// An expression of depth at most `depth`.
    pub(crate) fn expr(&mut self, depth: u32) -> Id {
        if depth == 0 {
            return self.leaf();
        }
        let k = self.rng.below(19);
        self.used[k] += 1;
        let d = depth - 1;
        match k {
            0 => {
                let (a, b) = (self.expr(d), self.expr(d));
                self.g.add(a, b)
            }
            1 => {
                let (a, b) = (self.expr(d), self.expr(d));
                self.g.sub(a, b)
            }
            2 => {
                let (a, b) = (self.expr(d), self.expr(d));
                self.g.mul(a, b)
            }
            3 => {
                let (a, b) = (self.expr(d), self.expr(d));
                self.g.div(a, b)
            }
            4 => {
                let a = self.expr(d);
                self.g.neg(a)
            }
            5 => {
                let a = self.expr(d);
                let n = self.rng.below(8) as i32 - 3; // -3..=4
                self.g.powi(a, n)
            }
            6 => {
                let (a, b) = (self.expr(d), self.expr(d));
                let base = if self.rng.below(2) == 0 {
                    self.g.func(Func::Exp, a)
                } else {
                    let one = self.g.num(1.0);
                    let a2 = self.g.powi(a, 2);
                    self.g.add(one, a2)
                };
                self.g.pow(base, b)
            }
            7..=11 | 16 => {
                let f = match k {
                    7 => Func::Sin,
                    8 => Func::Cos,
                    9 => Func::Tan,
                    10 => Func::Atan,
                    11 => Func::Exp,
                    _ => Func::Tanh,
                };
                let a = self.expr(d);
                self.g.func(f, a)
            }
            12 | 13 => {
                let a = self.expr(d);
                let p = self.positive(a);
                self.g.func(if k == 12 { Func::Ln } else { Func::Sqrt }, p)
            }
            14 | 15 => {
                let a = self.expr(d);
                self.kinks.push(a);
                self.g.func(if k == 14 { Func::Abs } else { Func::Sign }, a)
            }
            _ => {
                let (a, b) = (self.expr(d), self.expr(d));
                let diff = self.g.sub(a, b);
                self.kinks.push(diff);
                if k == 17 {
                    self.g.min(a, b)
                } else {
                    self.g.max(a, b)
                }
            }
        }
    }

    /// A random expression of depth 3 to 5 whose root is not a leaf.
    pub(crate) fn generate(&mut self) -> Generated {
        self.kinks.clear();
        loop {
            let depth = 3 + self.rng.below(3) as u32;
            let root = self.expr(depth);
            if !matches!(self.g.node(root), Node::Num(_) | Node::Var(_)) {
                return Generated {
                    root,
                    kinks: std::mem::take(&mut self.kinks),
                };
            }
            self.kinks.clear();
        }
    }
}

/// A random point with every coordinate in [-2, 2].
pub(crate) fn point(rng: &mut Rng) -> [f64; 3] {
    [
        rng.range(-2.0, 2.0),
        rng.range(-2.0, 2.0),
        rng.range(-2.0, 2.0),
    ]
}
