//! The symbolic engine of rcbf.
//!
//! It knows nothing of Rust syntax (no `syn`, `quote` or `proc_macro2`): models arrive as expression graphs,
//! and leave as derived expression graphs. The pipeline for one model:
//!
//! 1. [`expr`]: the IR, a hash-consed DAG with smart constructors;
//! 2. [`diff`]: structural differentiation;
//! 3. [`derive()`]: the Lie derivatives $L_f h$, $L_g h$, $\partial h / \partial\theta$, $L_f V$, $L_g V$ and the
//!    pieces of $\dot h + \alpha(h)$ (paper, (3));
//! 4. [`mod@simplify`]: equality saturation with egg, bounded by iterations and nodes;
//! 5. [`eval`]: `f64` and interval evaluators, the oracle for the generated code.
#![warn(missing_docs)]

pub mod affine;
pub mod diff;
pub mod eval;
pub mod expr;
pub mod simplify;

pub use affine::{affine_split, uncertain_vars_in, AffineSplit, NotAffine, NotAffineReason};
pub use diff::Differentiator;
pub use eval::{eval_f64, eval_f64_many, eval_interval, eval_interval_many, Env};
pub use expr::{Func, Graph, Id, Node, Var, VarKind};
pub use simplify::{simplify, simplify_occurrences, Limits, SimplifyReport};

/// A barrier function as declared: $h$ and $\alpha(h)$ with the argument already replaced by $h$.
#[derive(Clone, Debug)]
pub struct BarrierDecl {
    /// Name as declared.
    pub name: String,
    /// $h(x, \theta)$.
    pub h: Id,
    /// $\alpha$ as an expression of its argument, which is the variable `arg`.
    pub alpha: Id,
    /// The variable that stands for the argument of $\alpha$ in `alpha` (a `Const` slot past the model's
    /// constants, so that it never clashes with a declared name).
    pub arg: Var,
}

/// A Lyapunov function as declared.
#[derive(Clone, Debug)]
pub struct LyapunovDecl {
    /// Name as declared.
    pub name: String,
    /// $V(x, \theta)$.
    pub v: Id,
    /// $\alpha_V$ as an expression of `arg`.
    pub alpha: Id,
    /// The argument variable of `alpha`.
    pub arg: Var,
}

/// A model in symbolic form: everything `rcbf_model!` declared, as expressions of one graph.
#[derive(Clone, Debug, Default)]
pub struct SymModel {
    /// The expression graph.
    pub graph: Graph,
    /// Number of states $n$.
    pub n_state: usize,
    /// Number of inputs $m$.
    pub n_input: usize,
    /// Number of uncertain parameters $p$.
    pub n_param: usize,
    /// Number of constants.
    pub n_const: usize,
    /// The drift $f$, length $n$.
    pub f: Vec<Id>,
    /// The input matrix $g$, row-major $n \times m$.
    pub g: Vec<Id>,
    /// Barrier functions.
    pub barriers: Vec<BarrierDecl>,
    /// The optional Lyapunov function.
    pub lyapunov: Option<LyapunovDecl>,
}

/// The derived quantities of one barrier (all in the model's graph, simplified).
#[derive(Clone, Debug)]
pub struct DerivedBarrier {
    /// $h$.
    pub h: Id,
    /// $\alpha(h)$.
    pub alpha_h: Id,
    /// $L_f h = \sum_j \frac{\partial h}{\partial x_j} f_j$.
    pub lf_h: Id,
    /// $L_g h$, length $m$.
    pub lg_h: Vec<Id>,
    /// $\partial h / \partial\theta$, length $p$.
    pub dh_dtheta: Vec<Id>,
    /// $L_f h + \alpha(h)$ as one expression.
    pub lf_h_alpha: Id,
    /// $\frac{\partial h}{\partial\theta}\dot\theta$ as an expression of $\theta$ and the rate variables.
    pub rate_term: Id,
}

/// The derived quantities of the Lyapunov function.
#[derive(Clone, Debug)]
pub struct DerivedLyapunov {
    /// $V$.
    pub v: Id,
    /// $\alpha_V(V)$.
    pub alpha_v: Id,
    /// $L_f V$.
    pub lf_v: Id,
    /// $L_g V$, length $m$.
    pub lg_v: Vec<Id>,
    /// $L_f V + \alpha_V(V)$ as one expression.
    pub lf_v_alpha: Id,
}

/// Everything derived from a model.
#[derive(Clone, Debug)]
pub struct Derived {
    /// $f$, simplified.
    pub f: Vec<Id>,
    /// $g$, simplified, row-major.
    pub g: Vec<Id>,
    /// Per barrier.
    pub barriers: Vec<DerivedBarrier>,
    /// For the Lyapunov function.
    pub lyapunov: Option<DerivedLyapunov>,
    /// Whether any simplification stopped at a limit rather than saturating.
    pub any_limit_hit: bool,
}

struct Simp {
    limits: Limits,
    any_limit_hit: bool,
}

impl Simp {
    fn run(&mut self, g: &mut Graph, e: Id) -> Id {
        let (r, rep) = simplify(g, e, self.limits);
        self.any_limit_hit |= rep.hit_limit;
        r
    }
}

/// Lie derivatives of `e` along $f$ and the columns of $g$.
fn lie(model: &mut SymModel, d: &mut Differentiator, e: Id) -> (Id, Vec<Id>) {
    let (n, m) = (model.n_state, model.n_input);
    let grads: Vec<Id> = (0..n)
        .map(|j| d.diff(&mut model.graph, e, Var::state(j)))
        .collect();
    let g = &mut model.graph;
    let mut lf = g.num(0.0);
    for (j, &dj) in grads.iter().enumerate() {
        let t = g.mul(dj, model.f[j]);
        lf = g.add(lf, t);
    }
    let mut lg = Vec::with_capacity(m);
    for k in 0..m {
        let mut s = g.num(0.0);
        for (j, &dj) in grads.iter().enumerate() {
            let t = g.mul(dj, model.g[j * m + k]);
            s = g.add(s, t);
        }
        lg.push(s);
    }
    (lf, lg)
}

/// Derive and simplify every quantity that the generated code evaluates.
pub fn derive(model: &mut SymModel, limits: Limits) -> Derived {
    let mut simp = Simp {
        limits,
        any_limit_hit: false,
    };
    let mut d = Differentiator::new();
    let f: Vec<Id> = model.f.clone();
    let f: Vec<Id> = f.iter().map(|&e| simp.run(&mut model.graph, e)).collect();
    let gm: Vec<Id> = model.g.clone();
    let gm: Vec<Id> = gm.iter().map(|&e| simp.run(&mut model.graph, e)).collect();
    model.f = f.clone();
    model.g = gm.clone();

    let mut barriers = Vec::new();
    for b in model.barriers.clone() {
        let h = simp.run(&mut model.graph, b.h);
        let arg = b.arg;
        let alpha_h = model
            .graph
            .substitute(b.alpha, &|v| (v == arg).then_some(h));
        let (lf, lg) = lie(model, &mut d, h);
        let lf_h = simp.run(&mut model.graph, lf);
        let lg_h: Vec<Id> = lg.iter().map(|&e| simp.run(&mut model.graph, e)).collect();
        let dh_dtheta: Vec<Id> = (0..model.n_param)
            .map(|i| {
                let e = d.diff(&mut model.graph, h, Var::param(i));
                simp.run(&mut model.graph, e)
            })
            .collect();
        let joint = model.graph.add(lf_h, alpha_h);
        let lf_h_alpha = simp.run(&mut model.graph, joint);
        let g = &mut model.graph;
        let mut rate = g.num(0.0);
        for (i, &di) in dh_dtheta.iter().enumerate() {
            let r = g.var(Var::rate(i));
            let t = g.mul(di, r);
            rate = g.add(rate, t);
        }
        barriers.push(DerivedBarrier {
            h,
            alpha_h,
            lf_h,
            lg_h,
            dh_dtheta,
            lf_h_alpha,
            rate_term: rate,
        });
    }

    let lyapunov = model.lyapunov.clone().map(|l| {
        let v = simp.run(&mut model.graph, l.v);
        let arg = l.arg;
        let alpha_v = model
            .graph
            .substitute(l.alpha, &|w| (w == arg).then_some(v));
        let (lf, lg) = lie(model, &mut d, v);
        let lf_v = simp.run(&mut model.graph, lf);
        let lg_v: Vec<Id> = lg.iter().map(|&e| simp.run(&mut model.graph, e)).collect();
        let joint = model.graph.add(lf_v, alpha_v);
        let lf_v_alpha = simp.run(&mut model.graph, joint);
        DerivedLyapunov {
            v,
            alpha_v,
            lf_v,
            lg_v,
            lf_v_alpha,
        }
    });

    Derived {
        f,
        g: gm,
        barriers,
        lyapunov,
        any_limit_hit: simp.any_limit_hit,
    }
}

/// The Jacobian of `qs` with respect to `vars`, simplified: row-major `qs.len() × vars.len()`.
pub fn jacobian(g: &mut Graph, qs: &[Id], vars: &[Var], limits: Limits) -> Vec<Id> {
    let mut d = Differentiator::new();
    let mut out = Vec::with_capacity(qs.len() * vars.len());
    for &q in qs {
        for &v in vars {
            let e = d.diff(g, q, v);
            out.push(simplify(g, e, limits).0);
        }
    }
    out
}

/// A place where a quantity may fail to be continuously differentiable in the uncertain variables, so that
/// the Jacobian-based enclosure forms (mean-value, remainder, mixed) are not valid over a box that meets it.
///
/// Those forms rest on the mean-value theorem, which needs the function to be continuous on the box and its
/// derivative enclosure to hold along every segment. Each variant is a test on the natural enclosure of one
/// node over the box; generated code runs it at every evaluation and keeps only the natural extension where it
/// holds. The list is complete for the operations of the IR: `+ − ×` and `exp, sin, cos, atan, tanh` are
/// continuous everywhere (an overflow to infinity is not a singularity: it makes the enclosure unbounded,
/// which the caller sees), and every other operation has a variant here.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kink {
    /// The node's enclosure must exclude 0: the argument of `sign` (a jump) or `abs` (a kink), a divisor
    /// (`a / b`: a pole at b = 0), the base of a negative integer power (`a^-n`: a pole at a = 0).
    Zero(Id),
    /// `min(a, b)` or `max(a, b)`: a kink at a = b; the two enclosures must not overlap.
    Equal(Id, Id),
    /// The node's enclosure must lie above 0: the argument of `ln` and `sqrt` and the base of a real power
    /// `a^b = exp(b ln a)`, whose domain ends at 0 (an unbounded derivative there, NaN beyond).
    Positive(Id),
    /// The node's own enclosure must be bounded: `tan(a)`, whose poles at π/2 + kπ lie in the box exactly
    /// when the interval tangent is unbounded (it returns ENTIRE for any box that may contain one).
    Bounded(Id),
}

/// The singular places of `root` (see [`Kink`]) whose nodes depend on a variable for which `uncertain` holds,
/// in node order. Jacobian-based enclosures are valid only over boxes where none of them is met; a singular
/// place anywhere below `root` counts, since a jump or a pole of a sub-expression survives any function
/// applied to it (`atan(1/(a - 0.3))` jumps by π at a = 0.3).
pub fn kinks(g: &Graph, root: Id, uncertain: &dyn Fn(Var) -> bool) -> Vec<Kink> {
    // Dependence on the uncertain variables, in one pass over the reachable nodes in topological order (a
    // `depends_on` per node would be quadratic in the size of the quantity).
    let mut dep: expr::FxHashMap<Id, bool> = expr::FxHashMap::default();
    let mut out = Vec::new();
    for id in g.reachable(&[root]) {
        let node = g.node(id);
        let d = match node {
            Node::Var(v) => uncertain(v),
            n => n.children().iter().any(|c| dep[c]),
        };
        dep.insert(id, d);
        if !d {
            continue;
        }
        match node {
            Node::Func(Func::Sign | Func::Abs, a) => out.push(Kink::Zero(a)),
            Node::Func(Func::Ln | Func::Sqrt, a) => out.push(Kink::Positive(a)),
            Node::Func(Func::Tan, _) => out.push(Kink::Bounded(id)),
            Node::Div(_, b) if dep[&b] => out.push(Kink::Zero(b)),
            Node::Powi(a, n) if n < 0 => out.push(Kink::Zero(a)),
            Node::Pow(a, _) if dep[&a] => out.push(Kink::Positive(a)),
            Node::Min(a, b) | Node::Max(a, b) => out.push(Kink::Equal(a, b)),
            _ => {}
        }
    }
    out
}

/// How many times each variable for which `pred` holds occurs in the expression *tree* of `root` (a shared
/// subexpression counts once per use).
pub fn occurrences(
    g: &Graph,
    root: Id,
    pred: &dyn Fn(Var) -> bool,
) -> std::collections::BTreeMap<Var, u64> {
    let order = g.reachable(&[root]);
    let mut per: expr::FxHashMap<Id, std::collections::BTreeMap<Var, u64>> =
        expr::FxHashMap::default();
    for id in order {
        let mut m = std::collections::BTreeMap::new();
        match g.node(id) {
            Node::Var(v) if pred(v) => {
                m.insert(v, 1u64);
            }
            n => {
                for c in n.children() {
                    for (v, k) in &per[&c] {
                        *m.entry(*v).or_insert(0) =
                            m.get(v).copied().unwrap_or(0).saturating_add(*k);
                    }
                }
            }
        }
        per.insert(id, m);
    }
    per.remove(&root).unwrap_or_default()
}

/// Rewrite a quantity so that its natural interval extension is as tight as the structure allows, and say
/// whether that extension is then the exact range (up to rounding).
///
/// A quantity that is affine in the uncertain variables (parameters and rates) is rebuilt from its affine split
/// σ + Σ φ_i θ_i + Σ ψ_i θ̇_i, in which each uncertain variable occurs once; an expression in which every
/// uncertain variable occurs at most once has an exact natural extension (Moore's single-use theorem: every
/// elementary operation's interval extension is the exact range). Such quantities need no Jacobian-based form.
pub fn single_use_form(g: &mut Graph, q: Id, n_param: usize) -> (Id, bool) {
    let uncertain = |v: Var| matches!(v.kind, VarKind::Param | VarKind::Rate);
    let is_sue = |g: &Graph, e: Id| occurrences(g, e, &uncertain).values().all(|&k| k <= 1);
    if is_sue(g, q) {
        return (q, true);
    }
    let has_input = g.depends_on(q, &|v| v.kind == VarKind::Input);
    if !has_input {
        if let Ok(split) = affine::affine_split(g, q, n_param, 0) {
            let e = split.to_expr(g);
            if is_sue(g, e) {
                return (e, true);
            }
        }
    }
    (q, false)
}
