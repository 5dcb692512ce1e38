//! The affine split of $\dot h + \alpha(h)$ (paper, Definition 6, (7)) and of $\dot V + \alpha_V(V)$ ((15)):
//! an expression of the states, the uncertain parameters $\theta$, their rates $\dot\theta$ and the inputs
//! $u$ written as
//!
//! $$(\phi(x) + \rho(x)u)^\top\theta + \psi(x)^\top\dot\theta + \sigma(x) + \tau(x)u,$$
//!
//! with every coefficient a function of the states and constants only.
//!
//! The split is exact and structural. Bottom-up over the DAG, every node gets a *polynomial form*: a map
//! from monomials of degree at most two in the uncertain variables $\{\theta_i, \dot\theta_i, u_k\}$ to
//! coefficient expressions (ids in the same graph that mention only states, constants and numbers).
//! Sums, differences and negations combine forms coefficientwise through the smart constructors; products
//! multiply forms (a degree-three term is an error at once); a quotient needs a constant denominator;
//! `powi` of a non-constant form is allowed for exponents 0, 1 and 2 (the square is a product of the form
//! with itself); every other function needs constant arguments. A coefficient that the smart constructors
//! fold to the number zero is dropped. At the root, a degree-two monomial other than $\theta_i u_k$ that is
//! still present is an error: nothing is simplified in the hope that it reaches zero, so for instance
//! $\theta_1\theta_2 - \theta_2\theta_1$ cancels (monomials are canonically ordered and the graph is
//! hash-consed) but $(x + 1)\theta_1^2 - (1 + x)\theta_1^2$ does not.
//!
//! Coefficients of subexpressions free of uncertain variables are those subexpressions themselves, so the
//! split shares the graph's nodes rather than rebuilding them.

use std::collections::BTreeMap;

use crate::expr::{Graph, Id, Node, Var, VarKind};

/// The affine split of an expression (see the [module documentation](self)).
///
/// Every id is an expression of the states, constants and numbers only; a missing term is the number zero.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AffineSplit {
    /// $\phi$, length $p$: `phi[i]` is the coefficient of $\theta_i$.
    pub phi: Vec<Id>,
    /// $\rho$, row-major $p \times m$: `rho[i * m + k]` is the coefficient of $\theta_i u_k$.
    pub rho: Vec<Id>,
    /// $\psi$, length $p$: `psi[i]` is the coefficient of $\dot\theta_i$.
    pub psi: Vec<Id>,
    /// $\sigma$, the term free of $\theta$, $\dot\theta$ and $u$.
    pub sigma: Id,
    /// $\tau$, length $m$: `tau[k]` is the coefficient of $u_k$.
    pub tau: Vec<Id>,
}

impl AffineSplit {
    /// Number of uncertain parameters $p$.
    pub fn n_param(&self) -> usize {
        self.phi.len()
    }

    /// Number of inputs $m$.
    pub fn n_input(&self) -> usize {
        self.tau.len()
    }

    /// Whether $\psi$ is structurally zero, i.e. the expression has no $\dot\theta$ terms (the form (15) of
    /// $\dot V + \alpha_V(V)$).
    pub fn is_rate_free(&self, g: &Graph) -> bool {
        self.psi.iter().all(|&c| g.num_value(c) == Some(0.0))
    }

    /// Rebuild $(\phi + \rho u)^\top\theta + \psi^\top\dot\theta + \sigma + \tau u$ as one expression of `g`.
    pub fn to_expr(&self, g: &mut Graph) -> Id {
        let (p, m) = (self.n_param(), self.n_input());
        let mut acc = self.sigma;
        for i in 0..p {
            let mut c = self.phi[i];
            for k in 0..m {
                let u = g.var(Var::input(k));
                let t = g.mul(self.rho[i * m + k], u);
                c = g.add(c, t);
            }
            let th = g.var(Var::param(i));
            let t = g.mul(c, th);
            acc = g.add(acc, t);
            let r = g.var(Var::rate(i));
            let t = g.mul(self.psi[i], r);
            acc = g.add(acc, t);
        }
        for k in 0..m {
            let u = g.var(Var::input(k));
            let t = g.mul(self.tau[k], u);
            acc = g.add(acc, t);
        }
        acc
    }
}

/// Why an expression is not affine: the node where affinity breaks, and a reason.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("not affine in the uncertain variables: {reason} (node {})", .node.0)]
pub struct NotAffine {
    /// The sub-expression where affinity breaks: the function node for
    /// [`NotAffineReason::Nonlinear`], the product (or square) that created the offending monomial for
    /// [`NotAffineReason::Product`].
    pub node: Id,
    /// What went wrong.
    pub reason: NotAffineReason,
}

/// The reason of a [`NotAffine`]; its message is the middle of the [`NotAffine`]'s.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum NotAffineReason {
    /// An uncertain variable (θ_i, θ̇_i or u_k) reaches a function that is not affine: `func` is its name
    /// (`"sin"`, `"powi 3"`, `"pow"`, `"min"`, `"max"`, `"/"` for an uncertain denominator, ...). `var` is
    /// the first uncertain variable (in the order of [`Var`]) of the offending argument's polynomial form.
    #[error("{} reaches the non-affine function `{func}`", var_name(*.var))]
    Nonlinear {
        /// The uncertain variable that reaches the function.
        var: Var,
        /// The function's name.
        func: String,
    },
    /// A product of two uncertain quantities other than θ_i·u_k (e.g. θ_i θ_j, θ̇_i θ_j, u_k u_l, θ̇_i u_k),
    /// or a product of three or more (then `a`, `b` are two of its factors whose product is not allowed).
    /// `a <= b` in the order of [`Var`] (inputs before parameters before rates).
    #[error("product {}·{}", var_name(*.a), var_name(*.b))]
    Product {
        /// The first factor.
        a: Var,
        /// The second factor.
        b: Var,
    },
}

fn var_name(v: Var) -> String {
    let base = match v.kind {
        VarKind::State => "x",
        VarKind::Input => "u",
        VarKind::Param => "theta",
        VarKind::Rate => "theta_dot",
        VarKind::Const => "c",
    };
    format!("{base}[{}]", v.index)
}

/// Whether a variable is one of the uncertain quantities θ, θ̇, u.
fn is_uncertain(v: Var) -> bool {
    matches!(v.kind, VarKind::Param | VarKind::Rate | VarKind::Input)
}

/// The uncertain variables (parameters, rates, inputs) that `e` mentions, sorted in the order of [`Var`]
/// (inputs, then parameters, then rates, each by index), without repetitions.
pub fn uncertain_vars_in(g: &Graph, e: Id) -> Vec<Var> {
    let mut vars: Vec<Var> = g
        .reachable(&[e])
        .into_iter()
        .filter_map(|id| match g.node(id) {
            Node::Var(v) if is_uncertain(v) => Some(v),
            _ => None,
        })
        .collect();
    vars.sort();
    vars.dedup();
    vars
}

/// A monomial of degree at most two in the uncertain variables; `Quad(a, b)` has `a <= b`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Mono {
    One,
    Lin(Var),
    Quad(Var, Var),
}

impl Mono {
    fn vars(self) -> Vec<Var> {
        match self {
            Mono::One => vec![],
            Mono::Lin(v) => vec![v],
            Mono::Quad(a, b) => vec![a, b],
        }
    }
}

/// Whether the degree-two monomial `a·b` (`a <= b`) may appear in the split: only θ_i u_k.
fn allowed_pair(a: Var, b: Var) -> bool {
    a.kind == VarKind::Input && b.kind == VarKind::Param
}

/// The product of two monomials, or, for degree three or more, two factors whose product is not allowed.
fn mono_product(x: Mono, y: Mono) -> Result<Mono, (Var, Var)> {
    let mut vars = x.vars();
    vars.extend(y.vars());
    vars.sort();
    match vars.len() {
        0 => Ok(Mono::One),
        1 => Ok(Mono::Lin(vars[0])),
        2 => Ok(Mono::Quad(vars[0], vars[1])),
        _ => {
            // Among three or more factors of the kinds input/param/rate, two are of the same kind or one
            // is a rate, so a disallowed pair always exists.
            for i in 0..vars.len() {
                for j in i + 1..vars.len() {
                    if !allowed_pair(vars[i], vars[j]) {
                        return Err((vars[i], vars[j]));
                    }
                }
            }
            Err((vars[0], vars[1]))
        }
    }
}

/// One term of a form: the coefficient and the first (lowest-id) node that produced the monomial.
#[derive(Clone, Copy, Debug)]
struct Term {
    coeff: Id,
    origin: Id,
}

/// A polynomial form: monomial → term. Terms whose coefficient is the number zero are never stored.
#[derive(Clone, Debug, Default)]
struct Form {
    terms: BTreeMap<Mono, Term>,
}

impl Form {
    fn constant(g: &Graph, c: Id, node: Id) -> Form {
        let mut f = Form::default();
        if g.num_value(c) != Some(0.0) {
            f.terms.insert(
                Mono::One,
                Term {
                    coeff: c,
                    origin: node,
                },
            );
        }
        f
    }

    fn is_constant(&self) -> bool {
        self.terms.keys().all(|&m| m == Mono::One)
    }

    fn const_coeff(&self, g: &mut Graph) -> Id {
        match self.terms.get(&Mono::One) {
            Some(t) => t.coeff,
            None => g.num(0.0),
        }
    }

    /// The first uncertain variable of the form (linear monomials come before quadratic ones).
    fn first_var(&self) -> Option<Var> {
        self.terms.keys().find_map(|m| match *m {
            Mono::One => None,
            Mono::Lin(v) | Mono::Quad(v, _) => Some(v),
        })
    }

    /// Add `coeff · m` to the form.
    fn add_term(&mut self, g: &mut Graph, m: Mono, coeff: Id, origin: Id) {
        match self.terms.get_mut(&m) {
            Some(t) => {
                t.coeff = add_coeff(g, t.coeff, coeff);
                t.origin = t.origin.min(origin);
            }
            None => {
                self.terms.insert(m, Term { coeff, origin });
            }
        }
    }

    fn prune(&mut self, g: &Graph) {
        self.terms.retain(|_, t| g.num_value(t.coeff) != Some(0.0));
    }
}

/// `a + b` for coefficients: the smart constructor, with a leading negation moved out of the way so that
/// `−c + c` folds to zero as `c − c` does (products push negations to the top of coefficients).
fn add_coeff(g: &mut Graph, a: Id, b: Id) -> Id {
    match (g.node(a), g.node(b)) {
        (Node::Neg(x), Node::Neg(y)) => {
            let s = g.add(x, y);
            g.neg(s)
        }
        (Node::Neg(x), _) => g.sub(b, x),
        _ => g.add(a, b),
    }
}

/// `a − b` for coefficients, with the same treatment of a leading negation as [`add_coeff`].
fn sub_coeff(g: &mut Graph, a: Id, b: Id) -> Id {
    match g.node(a) {
        Node::Neg(x) => {
            let s = add_coeff(g, x, b);
            g.neg(s)
        }
        _ => g.sub(a, b),
    }
}

/// `a + b` or `a − b`, coefficientwise.
fn add_forms(g: &mut Graph, a: &Form, b: &Form, subtract: bool) -> Form {
    let mut out = a.clone();
    for (&m, t) in &b.terms {
        match out.terms.get_mut(&m) {
            Some(o) => {
                o.coeff = if subtract {
                    sub_coeff(g, o.coeff, t.coeff)
                } else {
                    add_coeff(g, o.coeff, t.coeff)
                };
                o.origin = o.origin.min(t.origin);
            }
            None => {
                let coeff = if subtract { g.neg(t.coeff) } else { t.coeff };
                out.terms.insert(
                    m,
                    Term {
                        coeff,
                        origin: t.origin,
                    },
                );
            }
        }
    }
    out.prune(g);
    out
}

/// The product of two forms; `node` is the product node (the origin of monomials created here).
fn mul_forms(g: &mut Graph, a: &Form, b: &Form, node: Id) -> Result<Form, NotAffine> {
    let mut out = Form::default();
    for (&ma, ta) in &a.terms {
        for (&mb, tb) in &b.terms {
            let m = mono_product(ma, mb).map_err(|(x, y)| NotAffine {
                node,
                reason: NotAffineReason::Product { a: x, b: y },
            })?;
            // The coefficient of a degree-two monomial made of two linear ones is multiplied in the
            // monomial's order, so that θ_i·θ_j and θ_j·θ_i give the same coefficient node.
            let (c1, c2) = match (ma, mb) {
                (Mono::Lin(x), Mono::Lin(y)) if (y, tb.coeff) < (x, ta.coeff) => {
                    (tb.coeff, ta.coeff)
                }
                _ => (ta.coeff, tb.coeff),
            };
            let coeff = g.mul(c1, c2);
            let origin = match (ma, mb) {
                (Mono::Quad(..), _) => ta.origin,
                (_, Mono::Quad(..)) => tb.origin,
                _ => node,
            };
            out.add_term(g, m, coeff, origin);
        }
    }
    out.prune(g);
    Ok(out)
}

fn nonlinear(node: Id, var: Var, func: impl Into<String>) -> NotAffine {
    NotAffine {
        node,
        reason: NotAffineReason::Nonlinear {
            var,
            func: func.into(),
        },
    }
}

/// The form of a node whose children all have constant forms: the node itself when the children's
/// coefficients are the children, else the node rebuilt on the coefficients.
fn constant_node(g: &mut Graph, id: Id, node: Node, kids: &[&Form]) -> Form {
    let coeffs: Vec<Id> = kids.iter().map(|k| k.const_coeff(g)).collect();
    let c = if coeffs == node.children() {
        id
    } else {
        g.rebuild(node, &coeffs)
    };
    Form::constant(g, c, id)
}

/// The polynomial form of `id`, from the forms of its children.
fn form_of(g: &mut Graph, id: Id, forms: &[Option<Form>]) -> Result<Form, NotAffine> {
    let node = g.node(id);
    let kid = |k: Id| -> &Form { forms[k.index()].as_ref().expect("children come first") };
    match node {
        Node::Num(_) | Node::Lit(_) => Ok(Form::constant(g, id, id)),
        Node::Var(v) if !is_uncertain(v) => Ok(Form::constant(g, id, id)),
        Node::Var(v) => {
            let one = g.num(1.0);
            let mut f = Form::default();
            f.terms.insert(
                Mono::Lin(v),
                Term {
                    coeff: one,
                    origin: id,
                },
            );
            Ok(f)
        }
        Node::Neg(a) => {
            let fa = kid(a);
            if fa.is_constant() {
                return Ok(constant_node(g, id, node, &[fa]));
            }
            let mut out = fa.clone();
            for t in out.terms.values_mut() {
                t.coeff = g.neg(t.coeff);
            }
            Ok(out)
        }
        Node::Add(a, b) | Node::Sub(a, b) | Node::Mul(a, b) => {
            let (fa, fb) = (kid(a), kid(b));
            if fa.is_constant() && fb.is_constant() {
                return Ok(constant_node(g, id, node, &[fa, fb]));
            }
            match node {
                Node::Add(..) => Ok(add_forms(g, fa, fb, false)),
                Node::Sub(..) => Ok(add_forms(g, fa, fb, true)),
                _ => mul_forms(g, fa, fb, id),
            }
        }
        Node::Div(a, b) => {
            let (fa, fb) = (kid(a), kid(b));
            if let Some(v) = fb.first_var() {
                return Err(nonlinear(id, v, "/"));
            }
            if fa.is_constant() {
                return Ok(constant_node(g, id, node, &[fa, fb]));
            }
            let d = fb.const_coeff(g);
            let mut out = fa.clone();
            for t in out.terms.values_mut() {
                t.coeff = g.div(t.coeff, d);
            }
            out.prune(g);
            Ok(out)
        }
        Node::Powi(a, n) => {
            let fa = kid(a);
            if fa.is_constant() {
                return Ok(constant_node(g, id, node, &[fa]));
            }
            match n {
                0 => {
                    let one = g.num(1.0);
                    Ok(Form::constant(g, one, id))
                }
                1 => Ok(fa.clone()),
                2 => mul_forms(g, fa, fa, id),
                _ => Err(nonlinear(
                    id,
                    fa.first_var().expect("non-constant form"),
                    format!("powi {n}"),
                )),
            }
        }
        Node::Pow(a, b) | Node::Min(a, b) | Node::Max(a, b) => {
            let (fa, fb) = (kid(a), kid(b));
            if let Some(v) = fa.first_var().or_else(|| fb.first_var()) {
                let name = match node {
                    Node::Pow(..) => "pow",
                    Node::Min(..) => "min",
                    _ => "max",
                };
                return Err(nonlinear(id, v, name));
            }
            Ok(constant_node(g, id, node, &[fa, fb]))
        }
        Node::Func(f, a) => {
            let fa = kid(a);
            if let Some(v) = fa.first_var() {
                return Err(nonlinear(id, v, f.name()));
            }
            Ok(constant_node(g, id, node, &[fa]))
        }
    }
}

fn slot(v: Var, n: usize, what: &str) -> usize {
    let i = v.index as usize;
    assert!(
        i < n,
        "affine_split: {} has index {i} but there are only {n} {what}",
        var_name(v)
    );
    i
}

/// Split `e` into $(\phi + \rho u)^\top\theta + \psi^\top\dot\theta + \sigma + \tau u$ with coefficients
/// free of θ, θ̇ and u, for `n_param` parameters (and rates) and `n_input` inputs.
///
/// The split is structural (see the [module documentation](self)): new coefficient nodes are added to `g`
/// through its smart constructors, and an expression that is affine only after simplification that the
/// smart constructors do not perform is reported as not affine. On error, `g` may hold a few unused nodes.
///
/// # Errors
///
/// [`NotAffine`] at the first (lowest-id) node where an uncertain variable reaches a non-affine function or
/// where a product of three uncertain variables arises, or else at the node that created a surviving
/// degree-two monomial other than θ_i·u_k (the lowest such node if there are several).
///
/// # Panics
///
/// If `e` mentions a parameter or rate of index `>= n_param`, or an input of index `>= n_input`, in a term
/// of the split.
pub fn affine_split(
    g: &mut Graph,
    e: Id,
    n_param: usize,
    n_input: usize,
) -> Result<AffineSplit, NotAffine> {
    let order = g.reachable(&[e]);
    let mut forms: Vec<Option<Form>> = vec![None; g.len()];
    for id in order {
        let f = form_of(g, id, &forms)?;
        forms[id.index()] = Some(f);
    }
    let root = forms[e.index()].take().expect("root visited");
    drop(forms);

    let bad = root
        .terms
        .iter()
        .filter_map(|(m, t)| match *m {
            Mono::Quad(a, b) if !allowed_pair(a, b) => Some((t.origin, a, b)),
            _ => None,
        })
        .min();
    if let Some((node, a, b)) = bad {
        return Err(NotAffine {
            node,
            reason: NotAffineReason::Product { a, b },
        });
    }

    let (p, m) = (n_param, n_input);
    let zero = g.num(0.0);
    let mut split = AffineSplit {
        phi: vec![zero; p],
        rho: vec![zero; p * m],
        psi: vec![zero; p],
        sigma: zero,
        tau: vec![zero; m],
    };
    for (mono, t) in root.terms {
        match mono {
            Mono::One => split.sigma = t.coeff,
            Mono::Lin(v) => match v.kind {
                VarKind::Param => split.phi[slot(v, p, "parameters")] = t.coeff,
                VarKind::Rate => split.psi[slot(v, p, "parameters")] = t.coeff,
                VarKind::Input => split.tau[slot(v, m, "inputs")] = t.coeff,
                VarKind::State | VarKind::Const => unreachable!("not an uncertain variable"),
            },
            Mono::Quad(u, th) => {
                let (k, i) = (slot(u, m, "inputs"), slot(th, p, "parameters"));
                split.rho[i * m + k] = t.coeff;
            }
        }
    }
    Ok(split)
}
