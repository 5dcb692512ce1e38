//! Simplification with equality saturation (egg).
//!
//! The rule set holds identities that are true for every real value where both sides are defined, and none
//! that are only sometimes true (`x/x → 1`, `sqrt(x)^2 → x`, `exp(ln x) → x` are left out). Constant folding
//! happens only where the `f64` result is exact. Runs are bounded by iterations and e-graph nodes, never by
//! time, and egg is built with its `deterministic` feature, so the output depends only on the input.
//! Extraction takes the smallest term; if saturation produced nothing smaller, the input is kept.

use crate::expr::{fold_exact, fold_powi, Func, FxHashMap, Graph, Id, Node, Var, VarKind};
use egg::{rewrite as rw, Analysis, AstSize, DidMerge, Extractor, RecExpr, Rewrite, Runner};
use std::fmt;
use std::str::FromStr;

/// A number leaf for egg (the `f64` bits, so it is `Ord + Hash`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Num(u64);

impl Num {
    fn value(self) -> f64 {
        f64::from_bits(self.0)
    }
}

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // `{:?}` always has a decimal point or exponent, so it never parses as a variable leaf.
        write!(f, "{:?}", self.value())
    }
}

impl FromStr for Num {
    type Err = ();
    fn from_str(s: &str) -> Result<Self, ()> {
        s.parse::<f64>().map(|v| Num(v.to_bits())).map_err(|_| ())
    }
}

/// A variable leaf for egg: `$kind$index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VarLeaf(Var);

impl fmt::Display for VarLeaf {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let k = match self.0.kind {
            VarKind::State => 'x',
            VarKind::Input => 'u',
            VarKind::Param => 'p',
            VarKind::Rate => 'r',
            VarKind::Const => 'c',
        };
        write!(f, "${k}{}", self.0.index)
    }
}

impl FromStr for VarLeaf {
    type Err = ();
    fn from_str(s: &str) -> Result<Self, ()> {
        let rest = s.strip_prefix('$').ok_or(())?;
        let mut chars = rest.chars();
        let kind = match chars.next().ok_or(())? {
            'x' => VarKind::State,
            'u' => VarKind::Input,
            'p' => VarKind::Param,
            'r' => VarKind::Rate,
            'c' => VarKind::Const,
            _ => return Err(()),
        };
        let index = chars.as_str().parse().map_err(|_| ())?;
        Ok(VarLeaf(Var { kind, index }))
    }
}

pub use lang::Math;

mod lang {
    #![allow(missing_docs)]
    use super::{Num, VarLeaf};
    egg::define_language! {
    /// The egg mirror of [`crate::Node`].
    pub enum Math {
        "+" = Add([egg::Id; 2]),
        "-" = Sub([egg::Id; 2]),
        "*" = Mul([egg::Id; 2]),
        "/" = Div([egg::Id; 2]),
        "neg" = Neg(egg::Id),
        "powi" = Powi([egg::Id; 2]),
        "pow" = Pow([egg::Id; 2]),
        "min" = Min([egg::Id; 2]),
        "max" = Max([egg::Id; 2]),
        "sin" = Sin(egg::Id),
        "cos" = Cos(egg::Id),
        "tan" = Tan(egg::Id),
        "atan" = Atan(egg::Id),
        "exp" = Exp(egg::Id),
        "ln" = Ln(egg::Id),
        "sqrt" = Sqrt(egg::Id),
        "abs" = Abs(egg::Id),
        "sign" = Sign(egg::Id),
        "tanh" = Tanh(egg::Id),
        Num(Num),
        Var(VarLeaf),
    }
    }
}

/// Exact constant folding.
#[derive(Default)]
pub struct ConstFold;

impl Analysis<Math> for ConstFold {
    type Data = Option<u64>;

    fn make(egraph: &mut egg::EGraph<Math, Self>, enode: &Math, _id: egg::Id) -> Self::Data {
        let c = |i: &egg::Id| egraph[*i].data.map(f64::from_bits);
        let r = match enode {
            Math::Num(n) => Some(n.value()),
            Math::Add([a, b]) => fold_exact('+', c(a)?, c(b)?),
            Math::Sub([a, b]) => fold_exact('-', c(a)?, c(b)?),
            Math::Mul([a, b]) => fold_exact('*', c(a)?, c(b)?),
            Math::Div([a, b]) => fold_exact('/', c(a)?, c(b)?),
            Math::Neg(a) => Some(-c(a)?),
            Math::Powi([a, n]) => {
                let n = c(n)?;
                if n.fract() != 0.0 || n.abs() > 64.0 {
                    return None;
                }
                fold_powi(c(a)?, n as i32)
            }
            _ => None,
        };
        r.map(|v| {
            if v == 0.0 {
                0.0f64.to_bits()
            } else {
                v.to_bits()
            }
        })
    }

    fn merge(&mut self, to: &mut Self::Data, from: Self::Data) -> DidMerge {
        egg::merge_option(to, from, |_, _| DidMerge(false, false))
    }

    fn modify(egraph: &mut egg::EGraph<Math, Self>, id: egg::Id) {
        if let Some(bits) = egraph[id].data {
            let added = egraph.add(Math::Num(Num(bits)));
            egraph.union(id, added);
        }
    }
}

#[rustfmt::skip]
fn rules() -> Vec<Rewrite<Math, ConstFold>> {
    vec![
        rw!("comm-add"; "(+ ?a ?b)" => "(+ ?b ?a)"),
        rw!("comm-mul"; "(* ?a ?b)" => "(* ?b ?a)"),
        rw!("add-0"; "(+ ?a 0.0)" => "?a"),
        rw!("sub-0"; "(- ?a 0.0)" => "?a"),
        rw!("0-sub"; "(- 0.0 ?a)" => "(neg ?a)"),
        rw!("sub-self"; "(- ?a ?a)" => "0.0"),
        rw!("mul-0"; "(* ?a 0.0)" => "0.0"),
        rw!("mul-1"; "(* ?a 1.0)" => "?a"),
        rw!("mul-m1"; "(* ?a -1.0)" => "(neg ?a)"),
        rw!("div-1"; "(/ ?a 1.0)" => "?a"),
        rw!("neg-neg"; "(neg (neg ?a))" => "?a"),
        rw!("add-neg"; "(+ ?a (neg ?b))" => "(- ?a ?b)"),
        rw!("sub-neg"; "(- ?a (neg ?b))" => "(+ ?a ?b)"),
        rw!("mul-neg"; "(* ?a (neg ?b))" => "(neg (* ?a ?b))"),
        rw!("div-neg"; "(/ (neg ?a) ?b)" => "(neg (/ ?a ?b))"),
        rw!("neg-sub"; "(neg (- ?a ?b))" => "(- ?b ?a)"),
        rw!("sq"; "(* ?a ?a)" => "(powi ?a 2.0)"),
        rw!("pow-1"; "(powi ?a 1.0)" => "?a"),
        rw!("factor"; "(+ (* ?a ?b) (* ?a ?c))" => "(* ?a (+ ?b ?c))"),
        rw!("factor-sub"; "(- (* ?a ?b) (* ?a ?c))" => "(* ?a (- ?b ?c))"),
        rw!("div-factor"; "(+ (/ ?a ?c) (/ ?b ?c))" => "(/ (+ ?a ?b) ?c)"),
        rw!("div-factor-sub"; "(- (/ ?a ?c) (/ ?b ?c))" => "(/ (- ?a ?b) ?c)"),
        rw!("mul-div"; "(* ?a (/ ?b ?c))" => "(/ (* ?a ?b) ?c)"),
    ]
}

/// Limits of one simplification run.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Maximum saturation iterations.
    pub iterations: usize,
    /// Maximum e-graph nodes (egg may overshoot within the iteration that crosses it).
    pub nodes: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            iterations: 12,
            nodes: 4_000,
        }
    }
}

/// The expression as an egg `RecExpr`, built as a `Vec` of nodes: `RecExpr::add` returns `RecExpr::root()`,
/// which walks the whole expression (`ids().last()`), so building by `add` is quadratic in an unoptimised
/// build, that is inside a user crate's compiler (minutes for a sum of 100 000 terms).
fn to_rec(g: &Graph, root: Id) -> RecExpr<Math> {
    /// A `Vec` standing in for `RecExpr` during the build: `add` returns the new node's index.
    struct Nodes(Vec<Math>);
    impl Nodes {
        fn add(&mut self, node: Math) -> egg::Id {
            self.0.push(node);
            egg::Id::from(self.0.len() - 1)
        }
    }
    let order = g.reachable(&[root]);
    let mut map: FxHashMap<Id, egg::Id> = FxHashMap::default();
    let mut rec = Nodes(Vec::with_capacity(order.len()));
    for id in order {
        let m = |i: Id| map[&i];
        let node = match g.node(id) {
            Node::Num(b) => Math::Num(Num(b)),
            Node::Var(v) => Math::Var(VarLeaf(v)),
            Node::Neg(a) => Math::Neg(m(a)),
            Node::Add(a, b) => Math::Add([m(a), m(b)]),
            Node::Sub(a, b) => Math::Sub([m(a), m(b)]),
            Node::Mul(a, b) => Math::Mul([m(a), m(b)]),
            Node::Div(a, b) => Math::Div([m(a), m(b)]),
            Node::Powi(a, n) => {
                let e = rec.add(Math::Num(Num(f64::from(n).to_bits())));
                Math::Powi([m(a), e])
            }
            Node::Pow(a, b) => Math::Pow([m(a), m(b)]),
            Node::Min(a, b) => Math::Min([m(a), m(b)]),
            Node::Max(a, b) => Math::Max([m(a), m(b)]),
            Node::Func(f, a) => {
                let a = m(a);
                match f {
                    Func::Sin => Math::Sin(a),
                    Func::Cos => Math::Cos(a),
                    Func::Tan => Math::Tan(a),
                    Func::Atan => Math::Atan(a),
                    Func::Exp => Math::Exp(a),
                    Func::Ln => Math::Ln(a),
                    Func::Sqrt => Math::Sqrt(a),
                    Func::Abs => Math::Abs(a),
                    Func::Sign => Math::Sign(a),
                    Func::Tanh => Math::Tanh(a),
                }
            }
        };
        let e = rec.add(node);
        map.insert(id, e);
    }
    RecExpr::from(rec.0)
}

fn from_rec(g: &mut Graph, rec: &RecExpr<Math>) -> Option<Id> {
    let mut map: Vec<Id> = Vec::with_capacity(rec.as_ref().len());
    for node in rec.as_ref() {
        let m = |i: &egg::Id| map[usize::from(*i)];
        let id = match node {
            Math::Num(n) => g.num(n.value()),
            Math::Var(v) => g.var(v.0),
            Math::Neg(a) => g.neg(m(a)),
            Math::Add([a, b]) => g.add(m(a), m(b)),
            Math::Sub([a, b]) => g.sub(m(a), m(b)),
            Math::Mul([a, b]) => g.mul(m(a), m(b)),
            Math::Div([a, b]) => g.div(m(a), m(b)),
            Math::Powi([a, n]) => {
                let n = g.num_value(m(n))?;
                if n.fract() != 0.0 || n.abs() > 1024.0 {
                    return None;
                }
                g.powi(m(a), n as i32)
            }
            Math::Pow([a, b]) => g.pow(m(a), m(b)),
            Math::Min([a, b]) => g.min(m(a), m(b)),
            Math::Max([a, b]) => g.max(m(a), m(b)),
            Math::Sin(a) => g.func(Func::Sin, m(a)),
            Math::Cos(a) => g.func(Func::Cos, m(a)),
            Math::Tan(a) => g.func(Func::Tan, m(a)),
            Math::Atan(a) => g.func(Func::Atan, m(a)),
            Math::Exp(a) => g.func(Func::Exp, m(a)),
            Math::Ln(a) => g.func(Func::Ln, m(a)),
            Math::Sqrt(a) => g.func(Func::Sqrt, m(a)),
            Math::Abs(a) => g.func(Func::Abs, m(a)),
            Math::Sign(a) => g.func(Func::Sign, m(a)),
            Math::Tanh(a) => g.func(Func::Tanh, m(a)),
        };
        map.push(id);
    }
    map.last().copied()
}

/// What one simplification did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SimplifyReport {
    /// Tree size of the input (egg's `AstSize`).
    pub size_before: usize,
    /// Tree size of the output.
    pub size_after: usize,
    /// Whether a limit (iterations or nodes) stopped saturation.
    pub hit_limit: bool,
}

/// Simplify one expression; the result is in the same graph.
pub fn simplify(g: &mut Graph, root: Id, limits: Limits) -> (Id, SimplifyReport) {
    let rec = to_rec(g, root);
    let runner = Runner::<Math, ConstFold>::default()
        .with_iter_limit(limits.iterations)
        .with_node_limit(limits.nodes)
        // egg's default 5 s time limit would make the output depend on machine load: disable it in effect.
        .with_time_limit(std::time::Duration::from_secs(24 * 3600))
        .with_expr(&rec)
        .run(&rules());
    let hit_limit = !matches!(runner.stop_reason, Some(egg::StopReason::Saturated));
    let extractor = Extractor::new(&runner.egraph, AstSize);
    let (cost, best) = extractor.find_best(runner.roots[0]);
    let orig_cost = egg::CostFunction::cost_rec(&mut AstSize, &rec);
    if cost < orig_cost {
        if let Some(id) = from_rec(g, &best) {
            return (
                id,
                SimplifyReport {
                    size_before: orig_cost,
                    size_after: cost,
                    hit_limit,
                },
            );
        }
    }
    (
        root,
        SimplifyReport {
            size_before: orig_cost,
            size_after: orig_cost,
            hit_limit,
        },
    )
}

/// An extraction cost that prefers fewer occurrences of the uncertain variables (parameters and rates) in the
/// expression tree, then fewer nodes: the dependency problem of interval arithmetic makes every extra
/// occurrence of a parameter a potential loss of tightness.
pub struct OccurrenceCost;

impl egg::CostFunction<Math> for OccurrenceCost {
    type Cost = (u64, usize);
    fn cost<C>(&mut self, enode: &Math, mut costs: C) -> Self::Cost
    where
        C: FnMut(egg::Id) -> Self::Cost,
    {
        let own = match enode {
            Math::Var(VarLeaf(v)) if matches!(v.kind, VarKind::Param | VarKind::Rate) => 1,
            _ => 0,
        };
        egg::Language::fold(enode, (own, 1), |(o, s), id| {
            let (co, cs) = costs(id);
            (o.saturating_add(co), s.saturating_add(cs))
        })
    }
}

/// Simplify with the [`OccurrenceCost`] extraction instead of the smallest term. Returns the input when no
/// equivalent term found within the limits has fewer occurrences (or, at equal occurrences, fewer nodes).
pub fn simplify_occurrences(g: &mut Graph, root: Id, limits: Limits) -> Id {
    let rec = to_rec(g, root);
    let runner = Runner::<Math, ConstFold>::default()
        .with_iter_limit(limits.iterations)
        .with_node_limit(limits.nodes)
        .with_time_limit(std::time::Duration::from_secs(24 * 3600))
        .with_expr(&rec)
        .run(&rules());
    let extractor = Extractor::new(&runner.egraph, OccurrenceCost);
    let (cost, best) = extractor.find_best(runner.roots[0]);
    let orig = egg::CostFunction::cost_rec(&mut OccurrenceCost, &rec);
    if cost < orig {
        if let Some(id) = from_rec(g, &best) {
            return id;
        }
    }
    root
}
