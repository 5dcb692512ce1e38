//! Straight-line programs over the expression DAG: what one generated block computes, as data.
//!
//! A [`Block`] is compiled once from a set of roots, exactly as `rcbf_codegen::emit` writes a block: every node
//! that the roots reach, in node order (a topological order), each computed once into its own slot. Running it
//! applies to each slot the operation that generated code writes for that node: the plain `f64` operators and
//! methods and `rcbf_interval::scalar` in point mode, the outward-rounded `Interval` operations in interval mode
//! (the operations of `rcbf_symbolic::eval`, the oracle that generated code is tested against). Each slot is a
//! function of its children's slots only, so the values are those of the generated code to the bit.
//!
//! Reads of the caller's slices go through [`at`]: a slice shorter than the declaration says reads as NaN (an
//! undefined value, which every caller of a `Model` reports) where generated code would panic on the index.

use rcbf_interval::{scalar, Interval};
use rcbf_symbolic::eval::{apply_f64, apply_interval};
use rcbf_symbolic::{Func, Graph, Id, Kink, Node, VarKind};

/// The operation that computes one slot; children are slots of the same block, always earlier ones.
#[derive(Clone, Copy, Debug)]
enum Op {
    /// An exact number.
    Num(f64),
    /// An inexact decimal literal: its nearest `f64` (point mode) and its enclosure (interval mode).
    Lit {
        nearest: f64,
        enclosure: Interval,
    },
    State(usize),
    Param(usize),
    Rate(usize),
    Const(usize),
    /// A variable that no generated block can read (an input u): undefined.
    Undefined,
    Neg(u32),
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    Powi(u32, i32),
    Pow(u32, u32),
    Func(Func, u32),
    Min(u32, u32),
    Max(u32, u32),
}

/// `s[i]`, or `nan` past the end of `s`.
#[inline]
pub(crate) fn at<T: Copy>(s: &[T], i: usize, nan: T) -> T {
    s.get(i).copied().unwrap_or(nan)
}

/// The variables of a point-mode run.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PointEnv<'a> {
    pub(crate) x: &'a [f64],
    pub(crate) theta: &'a [f64],
    pub(crate) theta_dot: &'a [f64],
    pub(crate) consts: &'a [f64],
}

/// The state of an interval-mode run: the measured state (each coordinate read as its point interval, as the
/// generated point-state enclosures read it) or a state box (read as it is, as the `*_box` methods read it).
#[derive(Clone, Copy, Debug)]
pub(crate) enum StateArg<'a> {
    Point(&'a [f64]),
    Box(&'a [Interval]),
}

/// The variables of an interval-mode run. Constants are `f64` fields of the model, read as point intervals.
#[derive(Clone, Copy, Debug)]
pub(crate) struct IntervalEnv<'a> {
    pub(crate) x: StateArg<'a>,
    pub(crate) theta: &'a [Interval],
    pub(crate) theta_dot: &'a [Interval],
    pub(crate) consts: &'a [f64],
}

/// The straight-line program of one set of roots.
#[derive(Clone, Debug, Default)]
pub(crate) struct Block {
    /// The reachable nodes in node order: slot i computes `ids[i]` (used at compile time only).
    ids: Vec<Id>,
    ops: Vec<Op>,
    /// The slot of each root.
    outs: Vec<u32>,
}

impl Block {
    /// The program of `roots` over `g`: the nodes they reach, in node order, as generated code computes them.
    pub(crate) fn compile(g: &Graph, roots: &[Id]) -> Block {
        let ids = g.reachable(roots);
        let slot = |id: Id| -> u32 {
            // Every child of a reachable node is reachable and has a smaller id.
            ids.binary_search(&id).expect("a child is reachable") as u32
        };
        let ops = ids
            .iter()
            .map(|&id| match g.node(id) {
                Node::Num(b) => Op::Num(f64::from_bits(b)),
                Node::Lit(k) => {
                    let l = g.lit(k);
                    Op::Lit {
                        nearest: l.nearest,
                        enclosure: l.enclosure,
                    }
                }
                Node::Var(v) => {
                    let i = v.index as usize;
                    match v.kind {
                        VarKind::State => Op::State(i),
                        VarKind::Param => Op::Param(i),
                        VarKind::Rate => Op::Rate(i),
                        VarKind::Const => Op::Const(i),
                        VarKind::Input => Op::Undefined,
                    }
                }
                Node::Neg(a) => Op::Neg(slot(a)),
                Node::Add(a, b) => Op::Add(slot(a), slot(b)),
                Node::Sub(a, b) => Op::Sub(slot(a), slot(b)),
                Node::Mul(a, b) => Op::Mul(slot(a), slot(b)),
                Node::Div(a, b) => Op::Div(slot(a), slot(b)),
                Node::Powi(a, n) => Op::Powi(slot(a), n),
                Node::Pow(a, b) => Op::Pow(slot(a), slot(b)),
                Node::Func(f, a) => Op::Func(f, slot(a)),
                Node::Min(a, b) => Op::Min(slot(a), slot(b)),
                Node::Max(a, b) => Op::Max(slot(a), slot(b)),
            })
            .collect();
        let outs = roots.iter().map(|&r| slot(r)).collect();
        Block { ids, ops, outs }
    }

    /// The slot of a node the block computes.
    fn slot_of(&self, id: Id) -> Option<u32> {
        self.ids.binary_search(&id).ok().map(|s| s as u32)
    }

    /// Number of roots.
    pub(crate) fn n_out(&self) -> usize {
        self.outs.len()
    }

    /// Run in `f64`; returns the slot values, whose first `self.ops.len()` entries are this run's.
    pub(crate) fn run_point<'b>(
        &'b self,
        env: &PointEnv<'_>,
        buf: &'b mut Vec<f64>,
    ) -> Values<'b, f64> {
        let v = sized(buf, self.ops.len(), 0.0);
        for (s, op) in self.ops.iter().enumerate() {
            let r = match *op {
                Op::Num(c) => c,
                Op::Lit { nearest, .. } => nearest,
                Op::State(i) => at(env.x, i, f64::NAN),
                Op::Param(i) => at(env.theta, i, f64::NAN),
                Op::Rate(i) => at(env.theta_dot, i, f64::NAN),
                Op::Const(i) => at(env.consts, i, f64::NAN),
                Op::Undefined => f64::NAN,
                Op::Neg(a) => -v[a as usize],
                Op::Add(a, b) => v[a as usize] + v[b as usize],
                Op::Sub(a, b) => v[a as usize] - v[b as usize],
                Op::Mul(a, b) => v[a as usize] * v[b as usize],
                Op::Div(a, b) => v[a as usize] / v[b as usize],
                Op::Powi(a, n) => scalar::powi(v[a as usize], n),
                Op::Pow(a, b) => scalar::pow(v[a as usize], v[b as usize]),
                Op::Func(f, a) => apply_f64(f, v[a as usize]),
                Op::Min(a, b) => scalar::min(v[a as usize], v[b as usize]),
                Op::Max(a, b) => scalar::max(v[a as usize], v[b as usize]),
            };
            v[s] = r;
        }
        Values {
            vals: v,
            outs: &self.outs,
        }
    }

    /// Run in intervals (the natural inclusion); returns the slot values.
    pub(crate) fn run_interval<'b>(
        &'b self,
        env: &IntervalEnv<'_>,
        buf: &'b mut Vec<Interval>,
    ) -> Values<'b, Interval> {
        let v = sized(buf, self.ops.len(), Interval::ZERO);
        for (s, op) in self.ops.iter().enumerate() {
            let r = match *op {
                Op::Num(c) => Interval::point(c),
                Op::Lit { enclosure, .. } => enclosure,
                Op::State(i) => match env.x {
                    StateArg::Point(x) => Interval::point(at(x, i, f64::NAN)),
                    StateArg::Box(x) => at(x, i, Interval::NAN),
                },
                Op::Param(i) => at(env.theta, i, Interval::NAN),
                Op::Rate(i) => at(env.theta_dot, i, Interval::NAN),
                Op::Const(i) => Interval::point(at(env.consts, i, f64::NAN)),
                Op::Undefined => Interval::NAN,
                Op::Neg(a) => -v[a as usize],
                Op::Add(a, b) => v[a as usize] + v[b as usize],
                Op::Sub(a, b) => v[a as usize] - v[b as usize],
                Op::Mul(a, b) => v[a as usize] * v[b as usize],
                Op::Div(a, b) => v[a as usize] / v[b as usize],
                Op::Powi(a, n) => v[a as usize].powi(n),
                Op::Pow(a, b) => v[a as usize].pow(v[b as usize]),
                Op::Func(f, a) => apply_interval(f, v[a as usize]),
                Op::Min(a, b) => v[a as usize].min(v[b as usize]),
                Op::Max(a, b) => v[a as usize].max(v[b as usize]),
            };
            v[s] = r;
        }
        Values {
            vals: v,
            outs: &self.outs,
        }
    }

    /// The kink tests of `kinks` (per quantity) against this block's slots: every node a test reads lies below
    /// a quantity, so a block that computes the quantities computes it.
    pub(crate) fn kink_tests(&self, kinks: &[Vec<Kink>]) -> Vec<Vec<KinkTest>> {
        let s = |id: Id| {
            self.slot_of(id)
                .expect("a singular place lies below its quantity")
        };
        kinks
            .iter()
            .map(|ks| {
                ks.iter()
                    .map(|k| match *k {
                        Kink::Zero(a) => KinkTest::Zero(s(a)),
                        Kink::Equal(a, b) => KinkTest::Equal(s(a), s(b)),
                        Kink::Positive(a) => KinkTest::Positive(s(a)),
                        Kink::Bounded(a) => KinkTest::Bounded(s(a)),
                    })
                    .collect()
            })
            .collect()
    }
}

/// `buf` as a slice of length at least `n` (grown once; never shrunk, so a warm buffer allocates nothing).
pub(crate) fn sized<T: Copy>(buf: &mut Vec<T>, n: usize, fill: T) -> &mut [T] {
    if buf.len() < n {
        buf.resize(n, fill);
    }
    &mut buf[..]
}

/// The slot values of one run of a block.
pub(crate) struct Values<'b, T> {
    vals: &'b [T],
    outs: &'b [u32],
}

impl<T: Copy> Values<'_, T> {
    /// The value of root `k`.
    #[inline]
    pub(crate) fn out(&self, k: usize) -> T {
        self.vals[self.outs[k] as usize]
    }

    /// Roots `from..from + n` written to the start of `out`, as many as fit (generated code writes exactly
    /// the declared number; a longer slice keeps its other entries).
    pub(crate) fn write(&self, from: usize, n: usize, out: &mut [T]) {
        let roots = self.outs.get(from..).unwrap_or(&[]);
        for (o, &s) in out.iter_mut().zip(roots).take(n) {
            *o = self.vals[s as usize];
        }
    }
}

/// One singular-place test of a quantity, over slots of the natural pass that computed it.
#[derive(Clone, Copy, Debug)]
pub(crate) enum KinkTest {
    Zero(u32),
    Equal(u32, u32),
    Positive(u32),
    Bounded(u32),
}

/// May a singular place of the quantity lie in the box? Written as `emit/forms.rs` writes the flags, so that a
/// NaN enclosure counts as "yes" (hence the negated comparisons).
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub(crate) fn kink_flag(tests: &[KinkTest], v: &Values<'_, Interval>) -> bool {
    let val = |s: u32| v.vals[s as usize];
    tests.iter().any(|t| match *t {
        KinkTest::Zero(a) => {
            let a = val(a);
            !(a.lo > 0.0 || a.hi < 0.0)
        }
        KinkTest::Equal(a, b) => {
            let (a, b) = (val(a), val(b));
            !(a.lo > b.hi || b.lo > a.hi)
        }
        KinkTest::Positive(a) => !(val(a).lo > 0.0),
        KinkTest::Bounded(t) => {
            let t = val(t);
            !(t.lo > f64::NEG_INFINITY && t.hi < f64::INFINITY)
        }
    })
}
