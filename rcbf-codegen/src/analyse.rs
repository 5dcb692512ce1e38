//! Analysis: everything that can reject a lowered model or decides what is generated for it.
//!
//! [`plan`] derives the model (`rcbf_symbolic::derive`), rejects barriers on which no input acts (L_g h ≡ 0),
//! computes the affine splits that `method = affine` asks for (with a diagnostic that names the sub-expression
//! of the declaration that breaks affinity), and prepares the quantities each enclosure tightens. The result is
//! a [`Plan`]: plain data that [`crate::emit`] turns into tokens without failing and without changing the
//! expression graph.
//!
//! Every node that emission reads is created here, in a fixed order, so the node numbers (and with them the
//! names of the generated temporaries) are the same on every run.

use crate::ast::{Expr, ExprKind, FnDecl, SpanRange};
use crate::lower::Lowered;
use rcbf_symbolic::{
    derive, AffineSplit, Derived, Graph, Id, Kink, Limits, NotAffineReason, Var, VarKind,
};

/// What the generated code needs to tighten K quantities over the box z (d coordinates): the quantities, their
/// Jacobian with respect to z, and their kinks.
pub struct FormSet {
    /// The quantities, rewritten into single-use form where possible.
    pub qs: Vec<Id>,
    /// The coordinates of z.
    pub zvars: Vec<Var>,
    /// ∂q_k/∂z_j, row-major by quantity (empty when every quantity is exact).
    pub jac: Vec<Id>,
    /// Per quantity, the singular places that the generated code tests against the box.
    pub kinks: Vec<Vec<Kink>>,
    /// The natural extension of the quantity is its exact range: no form can tighten it.
    pub exact: Vec<bool>,
}

impl FormSet {
    /// No quantity can be tightened.
    pub fn all_exact(&self) -> bool {
        self.exact.iter().all(|&e| e)
    }
}

/// Quantities are first rewritten into single-use form where possible (`single_use_form`); those whose natural
/// extension is then exact get no Jacobian.
fn form_set(g: &mut Graph, qs: Vec<Id>, zvars: Vec<Var>, n_param: usize) -> FormSet {
    let (qs, exact): (Vec<Id>, Vec<bool>) = qs
        .into_iter()
        .map(|q| rcbf_symbolic::single_use_form(g, q, n_param))
        .unzip();
    let jac = if exact.iter().all(|&e| e) {
        Vec::new()
    } else {
        rcbf_symbolic::jacobian(g, &qs, &zvars, Limits::default())
    };
    let uncertain = |v: Var| matches!(v.kind, VarKind::Param | VarKind::Rate);
    let kinks = qs
        .iter()
        .map(|&q| rcbf_symbolic::kinks(g, q, &uncertain))
        .collect();
    FormSet {
        qs,
        zvars,
        jac,
        kinks,
        exact,
    }
}

/// The form set of the joint bound for a barrier whose quantities are all exact: [q, L_g h...] (the barrier's
/// rewritten nodes) with their Jacobian over z and their singular places.
fn joint_set(g: &mut Graph, qs: &[Id], zvars: Vec<Var>) -> FormSet {
    let qs: Vec<Id> = std::iter::once(qs[0])
        .chain(qs[3..].iter().copied())
        .collect();
    let jac = rcbf_symbolic::jacobian(g, &qs, &zvars, Limits::default());
    let uncertain = |v: Var| matches!(v.kind, VarKind::Param | VarKind::Rate);
    let kinks = qs
        .iter()
        .map(|&q| rcbf_symbolic::kinks(g, q, &uncertain))
        .collect();
    let exact = vec![false; qs.len()];
    FormSet {
        qs,
        zvars,
        jac,
        kinks,
        exact,
    }
}

/// What is generated for one barrier, besides its derived quantities.
pub struct BarrierPlan {
    /// Over z = (θ, θ̇): q = L_f h + α(h) + ∂h/∂θ·θ̇ (joint), L_f h + α(h) and the rate term (separate), and
    /// each L_g h entry, in this order.
    pub forms: FormSet,
    /// The split (7), for `method = affine`.
    pub affine: Option<AffineSplit>,
    /// The joint bound of the row in u (`Model::barrier_joint`), when an uncertain variable is shared by two of
    /// q and the L_g h entries (else it cannot beat the separate row) and the barrier is not `method = affine`:
    /// where its quantities are read.
    pub joint: Option<JointPlan>,
}

/// Where `Model::barrier_joint` reads q and the L_g h entries.
pub enum JointPlan {
    /// From the barrier's own form set (`forms`), whose helpers already exist: q is quantity 0, L_g h the
    /// quantities 3.. .
    Forms,
    /// From a form set of its own over z = (θ, θ̇), [q, L_g h...], with the Jacobian always derived (the
    /// barrier's quantities are all exact, so its form set has no Jacobian).
    Own(FormSet),
}

impl BarrierPlan {
    /// The node of q (after its single-use rewrite).
    pub fn q(&self) -> Id {
        self.forms.qs[0]
    }
}

/// A model ready for emission: the lowered declaration with its expression graph, the derived quantities, and
/// the decisions of the analysis.
pub struct Plan {
    /// The validated declaration and the symbolic model; its graph holds every node that emission reads.
    pub l: Lowered,
    /// What was derived.
    pub d: Derived,
    /// Per barrier, in declaration order.
    pub barriers: Vec<BarrierPlan>,
    /// Per `bound` item, its (simplified) quantity over z = θ.
    pub bounds: Vec<FormSet>,
    /// The split (15) of the Lyapunov function, for `method = affine`.
    pub lyapunov_affine: Option<AffineSplit>,
}

/// Combine `e` into the collected errors.
fn push_err(errs: &mut Option<syn::Error>, e: syn::Error) {
    match errs {
        Some(x) => x.combine(e),
        None => *errs = Some(e),
    }
}

/// Derive and analyse a lowered model: the [`Plan`] to emit, or every error found (spanned).
pub fn plan(mut l: Lowered) -> Result<Plan, syn::Error> {
    let d = derive(&mut l.sym, Limits::default());
    // A barrier with L_g h ≡ 0 gives a robust row without the input: relative degree above one.
    let mut errs: Option<syn::Error> = None;
    for (b, bd) in l.decl.barriers.iter().zip(&d.barriers) {
        if bd
            .lg_h
            .iter()
            .all(|&e| l.sym.graph.num_value(e) == Some(0.0))
        {
            push_err(
                &mut errs,
                b.expr.span.error(format!(
                    "`{}`: L_g h is identically zero, so no input acts on this barrier (relative degree above one); \
                     rewrite the barrier so that its gradient meets the input directions, e.g. add a velocity term",
                    b.name
                )),
            );
        }
    }
    if let Some(e) = errs {
        return Err(e);
    }
    // The affine method: the split (7) of ḣ + α(h) = L_f h + α(h) + ∂h/∂θ·θ̇ + L_g h·u for each barrier that
    // asks for it, and (15) of V̇ + α_V(V) for the Lyapunov function.
    let mut affine: Vec<Option<AffineSplit>> = Vec::new();
    for (i, bd) in d.barriers.iter().enumerate() {
        if !l.barrier_opts[i].affine {
            affine.push(None);
            continue;
        }
        match barrier_affine_split(&mut l, i, bd) {
            Ok(sp) => affine.push(Some(sp)),
            Err(e) => {
                push_err(&mut errs, e);
                affine.push(None);
            }
        }
    }
    let mut lyapunov_affine: Option<AffineSplit> = None;
    if let (Some(ld), Some(opts)) = (&d.lyapunov, l.lyapunov_opts) {
        if opts.affine {
            match lyapunov_affine_split(&mut l, ld) {
                Ok(sp) => lyapunov_affine = Some(sp),
                Err(e) => push_err(&mut errs, e),
            }
        }
    }
    if let Some(e) = errs {
        return Err(e);
    }
    // Quantities to tighten per barrier, over z = (θ, θ̇): q (joint), L_f h + α(h) and the rate term
    // (separate), and each L_g h entry.
    let p = l.decl.params.len();
    let zvars_b: Vec<Var> = (0..p)
        .map(Var::param)
        .chain((0..p).map(Var::rate))
        .collect();
    let zvars_q: Vec<Var> = (0..p).map(Var::param).collect();
    let mut barriers = Vec::new();
    for (bd, affine) in d.barriers.iter().zip(affine) {
        let q = l.sym.graph.add(bd.lf_h_alpha, bd.rate_term);
        let mut qs = vec![q, bd.lf_h_alpha, bd.rate_term];
        qs.extend(&bd.lg_h);
        let forms = form_set(&mut l.sym.graph, qs, zvars_b.clone(), p);
        // The joint bound can beat the separate row only where an uncertain variable is shared by two of q,
        // L_g h_1, ..., L_g h_m (the separate row bounds each of them on its own, by every form; with no
        // shared variable the minimum of their sum is the sum of their minima).
        let joint_qs: Vec<Id> = std::iter::once(forms.qs[0])
            .chain(forms.qs[3..].iter().copied())
            .collect();
        let shared = zvars_b.iter().any(|&v| {
            joint_qs
                .iter()
                .filter(|&&e| l.sym.graph.depends_on(e, &|w| w == v))
                .count()
                >= 2
        });
        let joint = if affine.is_some() || !shared {
            None
        } else if !forms.all_exact() && !forms.zvars.is_empty() {
            Some(JointPlan::Forms)
        } else {
            Some(JointPlan::Own(joint_set(
                &mut l.sym.graph,
                &forms.qs,
                zvars_b.clone(),
            )))
        };
        barriers.push(BarrierPlan {
            forms,
            affine,
            joint,
        });
    }
    let mut bounds = Vec::new();
    for &(e, _) in &l.bounds {
        let e = rcbf_symbolic::simplify(&mut l.sym.graph, e, Limits::default()).0;
        bounds.push(form_set(&mut l.sym.graph, vec![e], zvars_q.clone(), p));
    }
    Ok(Plan {
        l,
        d,
        barriers,
        bounds,
        lyapunov_affine,
    })
}

/// Does the AST mention a name? Iterative.
fn mentions(e: &Expr, name: &str) -> bool {
    let mut stack = vec![e];
    while let Some(e) = stack.pop() {
        match &e.kind {
            ExprKind::Name(n) if *n == name => return true,
            _ => stack.extend(e.children()),
        }
    }
    false
}

/// The first sub-expression (outermost first, then left to right) that breaks affinity in the way `reason`
/// says. Iterative (a pre-order walk with an explicit stack).
fn find_culprit(
    e: &Expr,
    reason: &NotAffineReason,
    name: &dyn Fn(Var) -> String,
) -> Option<SpanRange> {
    use crate::ast::{BinOp, ExprKind::*};
    use NotAffineReason as R;
    let mut stack = vec![e];
    while let Some(e) = stack.pop() {
        let hit = match (reason, &e.kind) {
            (R::Nonlinear { var, func }, Call(f, args)) => {
                (*f == func.as_str() || func.starts_with(&f.to_string()))
                    && args.iter().any(|a| mentions(a, &name(*var)))
            }
            (R::Nonlinear { var, func }, Bin(BinOp::Div, _, b)) => {
                func == "/" && mentions(b, &name(*var))
            }
            (R::Nonlinear { var, func }, Bin(BinOp::Pow, a, _)) => {
                (func.starts_with("powi") || func == "pow") && mentions(a, &name(*var))
            }
            (R::Product { a, b }, Bin(BinOp::Mul | BinOp::Pow, x, y)) => {
                let (na, nb) = (name(*a), name(*b));
                (mentions(x, &na) && mentions(y, &nb)) || (mentions(x, &nb) && mentions(y, &na))
            }
            _ => false,
        };
        if hit {
            return Some(e.span);
        }
        stack.extend(e.children().into_iter().rev());
    }
    None
}

/// The affine split (7) of ḣ + α(h) (barrier) or (15) of V̇ + α_V(V) (Lyapunov) of the function `f`, given as
/// the node `qu` of the whole expression, or a spanned error that names the sub-expression of the declaration
/// that breaks it. `alpha` is α's node and `arg` its argument; `at` is where to point when no sub-expression
/// can be named (where `method = affine` was written).
fn affine_for(
    l: &mut Lowered,
    f: &FnDecl,
    alpha: Id,
    arg: Var,
    qu: Id,
    at: proc_macro2::Span,
) -> Result<AffineSplit, syn::Error> {
    let what = f.name.to_string();
    let (p, m) = (l.decl.params.len(), l.decl.inputs.len());
    // α must be linear: α(a) = c·a with c free of everything but constants.
    let g = &mut l.sym.graph;
    let stand_in = Var::param(p);
    let sv = g.var(stand_in);
    let a_sub = g.substitute(alpha, &|v| (v == arg).then_some(sv));
    let linear = match rcbf_symbolic::affine_split(g, a_sub, p + 1, 0) {
        Ok(sp) => g.num_value(sp.sigma) == Some(0.0),
        Err(_) => false,
    };
    if !linear {
        return Err(f.alpha.span.error(format!(
            "`method = affine` needs a linear `alpha`, `alpha(h) = c*h` with a constant c: `{what}`'s alpha is not linear in its argument"
        )));
    }
    match rcbf_symbolic::affine_split(&mut l.sym.graph, qu, p, m) {
        Ok(sp) => Ok(sp),
        Err(na) => {
            let decl = &l.decl;
            let name = |v: Var| -> String {
                let i = v.index as usize;
                match v.kind {
                    VarKind::State => decl.states[i].to_string(),
                    VarKind::Input => decl.inputs[i].name.to_string(),
                    VarKind::Param | VarKind::Rate => decl.params[i].name.to_string(),
                    VarKind::Const => decl.consts[i].name.to_string(),
                }
            };
            let how = match &na.reason {
                NotAffineReason::Nonlinear { var, func } => {
                    let f = func.split(' ').next().unwrap_or(func);
                    let f = if f == "powi" { "^" } else { f };
                    if f == "/" || f == "^" {
                        format!("it depends on `{}` through `{f}`", name(*var))
                    } else {
                        format!("it depends on `{}` through `{f}(...)`", name(*var))
                    }
                }
                NotAffineReason::Product { a, b } => {
                    format!(
                        "it contains the product of `{}` and `{}`",
                        name(*a),
                        name(*b)
                    )
                }
            };
            let mut candidates: Vec<&Expr> = vec![&f.expr, &f.alpha];
            if let Some((_, f)) = &decl.f {
                candidates.extend(f.iter());
            }
            if let Some((_, rows)) = &decl.g {
                for (_, r) in rows {
                    candidates.extend(r.iter());
                }
            }
            let span = candidates
                .iter()
                .find_map(|e| find_culprit(e, &na.reason, &name))
                .unwrap_or_else(|| SpanRange::single(at));
            Err(span.error(format!(
                "`{what}` cannot use `method = affine`: its time derivative plus alpha is not affine in the uncertain parameters; {how}"
            )))
        }
    }
}

/// The affine split (7) of ḣ + α(h) = L_f h + α(h) + ∂h/∂θ·θ̇ + L_g h·u for barrier `i` (`method = affine`),
/// or the spanned error that names the sub-expression that breaks it.
pub fn barrier_affine_split(
    l: &mut Lowered,
    i: usize,
    bd: &rcbf_symbolic::DerivedBarrier,
) -> Result<AffineSplit, syn::Error> {
    let g = &mut l.sym.graph;
    let mut qu = g.add(bd.lf_h_alpha, bd.rate_term);
    for (k, &lg) in bd.lg_h.iter().enumerate() {
        let u = g.var(Var::input(k));
        let t = g.mul(lg, u);
        qu = g.add(qu, t);
    }
    let b = l.decl.barriers[i].clone();
    let at = l.barrier_opts[i].method_span.unwrap_or(b.name.span());
    let (alpha, arg) = (l.sym.barriers[i].alpha, l.sym.barriers[i].arg);
    affine_for(l, &b, alpha, arg, qu, at)
}

/// The affine split (15) of V̇ + α_V(V) = L_f V + α_V(V) + L_g V·u (`method = affine`; V must not depend on
/// θ), or the spanned error.
pub fn lyapunov_affine_split(
    l: &mut Lowered,
    ld: &rcbf_symbolic::DerivedLyapunov,
) -> Result<AffineSplit, syn::Error> {
    let decl_l = l.decl.lyapunov[0].clone();
    let uncertain = |v: Var| v.kind == VarKind::Param;
    if l.sym.graph.depends_on(ld.v, &uncertain) {
        return Err(decl_l.expr.span.error(format!(
            "`{}` depends on a parameter: `method = affine` (rCLF-L, paper (15)) needs V(x) without θ",
            decl_l.name
        )));
    }
    let g = &mut l.sym.graph;
    let mut qu = ld.lf_v_alpha;
    for (k, &lg) in ld.lg_v.iter().enumerate() {
        let u = g.var(Var::input(k));
        let t = g.mul(lg, u);
        qu = g.add(qu, t);
    }
    let at = l
        .lyapunov_opts
        .and_then(|o| o.method_span)
        .unwrap_or(decl_l.name.span());
    let ls = l.sym.lyapunov.clone().expect("declared");
    affine_for(l, &decl_l, ls.alpha, ls.arg, qu, at)
}
