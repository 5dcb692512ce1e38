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
pub use expr::{Func, Graph, Id, Literal, Node, Var, VarKind};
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

/// A node where a quantity is not differentiable: `sign(a)`, `abs(a)` (kink at a = 0), `min(a, b)`, `max(a, b)`
/// (kink at a = b).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kink {
    /// `sign(a)` or `abs(a)`: the argument's node.
    Zero(Id),
    /// `min(a, b)` or `max(a, b)`: the two arguments.
    Equal(Id, Id),
}

/// The kinks reachable from `root` whose arguments depend on a variable for which `uncertain` holds, in node
/// order. Jacobian-based enclosures are not valid across them (a jump for `sign`).
pub fn kinks(g: &Graph, root: Id, uncertain: &dyn Fn(Var) -> bool) -> Vec<Kink> {
    let mut out = Vec::new();
    for id in g.reachable(&[root]) {
        match g.node(id) {
            Node::Func(Func::Sign | Func::Abs, a) if g.depends_on(a, uncertain) => {
                out.push(Kink::Zero(a));
            }
            Node::Min(a, b) | Node::Max(a, b)
                if g.depends_on(a, uncertain) || g.depends_on(b, uncertain) =>
            {
                out.push(Kink::Equal(a, b));
            }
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
    let mut per: std::collections::HashMap<Id, std::collections::BTreeMap<Var, u64>> =
        std::collections::HashMap::new();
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
