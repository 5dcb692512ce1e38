//! Validation of a parsed declaration and lowering into the symbolic engine.
//!
//! Every mistake found here is a `syn::Error` spanned at the offending tokens; all of them are collected and
//! reported together. The `region` item is checked here too (`check_region`), though nothing of it is lowered.
//!
//! # The exponent of `^`
//!
//! The exponent of `^` must be a number: a literal (`v^2`, `v^-1`, `v^1.5`) or an expression of literals alone
//! (`v^(1/2)`, `2^3^2`). An integer exponent is an integer power (defined for every base); any other number is
//! the real power exp(b ln a), defined for a > 0. An exponent that mentions a name or calls a function
//! (`v^n`, `v^f0`, `v^sin(d)`) is an error at the exponent: a real power of a variable exponent is written
//! `pow(a, b)`, which accepts any b and is also defined for a > 0 only (see [`exponent_is_a_number`]).

use crate::ast::*;
use crate::suggest::{self, Kind, FUNCTIONS};
use rcbf_symbolic::{Func, Graph, Id, SymModel, Var};
use std::collections::HashMap;
use syn::Ident;

/// How a quantity is bounded, from the declaration's options.
#[derive(Clone, Copy, Debug)]
pub struct BoundOpts {
    /// The form's name: one of [`FORMS`].
    pub form: &'static str,
    /// Bound the rate term jointly with L_f h + α(h).
    pub joint: bool,
    /// `method = affine`: the rCBF-L / rCLF-L condition instead of rCBF-MM / rCLF-MM.
    pub affine: bool,
    /// Where `method = affine` was written (for errors).
    pub method_span: Option<proc_macro2::Span>,
}

/// The enclosure forms a declaration may name (`bound = ...`).
pub const FORMS: [&str; 6] = [
    "natural",
    "remainder",
    "centered",
    "mixed",
    "default",
    "tightest",
];

/// A model after validation: the symbolic model plus what code generation needs from the declaration.
pub struct Lowered {
    /// The declaration.
    pub decl: ModelDecl,
    /// The symbolic model.
    pub sym: SymModel,
    /// Per barrier.
    pub barrier_opts: Vec<BoundOpts>,
    /// The `bound` quantities (unsimplified) with their options.
    pub bounds: Vec<(Id, BoundOpts)>,
    /// The Lyapunov function's options.
    pub lyapunov_opts: Option<BoundOpts>,
    /// The declared cost matrix H(x), row-major `m x m` (states and constants only), if any.
    pub cost: Option<Vec<Id>>,
    /// The warnings of the model (unused parameters, [`crate::unused`]), emitted next to its items.
    pub warnings: Vec<crate::unused::Warning>,
}

fn lower_options(
    opts: &[OptionDecl],
    allow_rate: bool,
    allow_method: bool,
    errs: &mut Errors,
) -> BoundOpts {
    let mut out = BoundOpts {
        form: "default",
        joint: true,
        affine: false,
        method_span: None,
    };
    for o in opts {
        let (k, v) = (o.key.to_string(), o.value.to_string());
        match k.as_str() {
            "bound" => match FORMS.iter().find(|f| **f == v) {
                Some(f) => out.form = f,
                None => errs.push(syn::Error::new(
                    o.value.span(),
                    format!(
                        "unknown enclosure form `{v}`: expected one of {}",
                        FORMS.join(", ")
                    ),
                )),
            },
            "method" if allow_method => match v.as_str() {
                "affine" => {
                    out.affine = true;
                    out.method_span = Some(o.value.span());
                }
                "mm" => out.affine = false,
                _ => errs.push(syn::Error::new(
                    o.value.span(),
                    format!("expected `method = mm` (mixed-monotone bounds) or `method = affine` (robust LP), found `{v}`"),
                )),
            },
            "rate" if allow_rate => match v.as_str() {
                "joint" => out.joint = true,
                "separate" => out.joint = false,
                _ => errs.push(syn::Error::new(
                    o.value.span(),
                    format!("expected `rate = joint` or `rate = separate`, found `{v}`"),
                )),
            },
            _ => errs.push(syn::Error::new(
                o.key.span(),
                format!(
                    "unknown option `{k}`: expected `bound = ...`{}{}",
                    if allow_method {
                        ", `method = mm | affine`"
                    } else {
                        ""
                    },
                    if allow_rate {
                        " or `rate = joint | separate`"
                    } else {
                        ""
                    }
                ),
            )),
        }
    }
    out
}

/// Collects errors.
#[derive(Default)]
pub struct Errors(Vec<syn::Error>);

impl Errors {
    /// Record an error.
    pub fn push(&mut self, e: syn::Error) {
        self.0.push(e);
    }
    /// Whether none were recorded.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    /// How many were recorded.
    pub fn len(&self) -> usize {
        self.0.len()
    }
    /// All errors as one.
    pub fn combine(self) -> Option<syn::Error> {
        let mut it = self.0.into_iter();
        let mut first = it.next()?;
        for e in it {
            first.combine(e);
        }
        Some(first)
    }
}

const FUNCS2: [&str; 3] = ["min", "max", "pow"];

fn is_function_name(s: &str) -> bool {
    Func::from_name(s).is_some() || FUNCS2.contains(&s)
}

/// Whether `e` may stand as the exponent of `^`: a number, or an expression built of numbers alone (unary
/// minus, `+ - * / ^` and parentheses; no name, no function call). See the [module documentation](self).
/// Iterative.
pub fn exponent_is_a_number(e: &Expr) -> bool {
    let mut stack = vec![e];
    while let Some(e) = stack.pop() {
        match &e.kind {
            ExprKind::Name(_) | ExprKind::Call(..) => return false,
            _ => stack.extend(e.children()),
        }
    }
    true
}

struct Scope {
    names: HashMap<String, Var>,
    /// The declared names in declaration order, for "did you mean" ([`crate::suggest`]).
    declared: Vec<(String, Kind)>,
}

/// A step of [`Scope::lower`]'s walk.
enum Task<'a> {
    /// Check the node, then lower its children.
    Enter(&'a Expr),
    /// Combine the children's ids (the top of the value stack) into the node's.
    Exit(&'a Expr),
}

impl Scope {
    fn name(
        &self,
        g: &mut Graph,
        id: &Ident,
        errs: &mut Errors,
        extra: Option<(&Ident, Var)>,
    ) -> Id {
        let s = id.to_string();
        if let Some((a, v)) = extra {
            if *a == s {
                return g.var(v);
            }
        }
        match self.names.get(&s) {
            Some(&v) => g.var(v),
            None => {
                let hint = if is_function_name(&s) {
                    format!("; `{s}` is a function, call it as `{s}(...)`")
                } else {
                    let alpha = extra.map(|(a, _)| (a.to_string(), Kind::AlphaArg));
                    let candidates = self
                        .declared
                        .iter()
                        .chain(alpha.as_ref())
                        .map(|(n, k)| (n.as_str(), *k))
                        .chain(FUNCTIONS.iter().map(|f| (*f, Kind::Function)));
                    match suggest::nearest(&s, candidates) {
                        Some(near) => {
                            errs.push(syn::Error::new(
                                id.span(),
                                format!(
                                    "unknown name `{s}`: {} (or declare `{s}` as a `state`, `input`, \
                                     `param` or `const`)",
                                    suggest::hint(near)
                                ),
                            ));
                            return g.num(0.0);
                        }
                        None => String::new(),
                    }
                };
                errs.push(syn::Error::new(
                    id.span(),
                    format!("unknown name `{s}`: declare it as a `state`, `input`, `param` or `const`{hint}"),
                ));
                g.num(0.0)
            }
        }
    }

    /// The names in α's expression that it may not use (declared, neither its argument nor a constant), each
    /// once at its first occurrence, with what it is ("a state"). Iterative, in source order.
    fn foreign_in_alpha<'e>(&self, alpha: &'e Expr, arg: &Ident) -> Vec<(&'e Ident, &'static str)> {
        use rcbf_symbolic::VarKind;
        let mut found: Vec<(&'e Ident, &'static str)> = Vec::new();
        let mut stack = vec![alpha];
        while let Some(e) = stack.pop() {
            if let ExprKind::Name(id) = &e.kind {
                let what = match self.names.get(&id.to_string()) {
                    _ if id == arg => None,
                    Some(v) if v.kind == VarKind::State => Some("a state"),
                    Some(v) if v.kind == VarKind::Input => Some("an input"),
                    Some(v) if v.kind == VarKind::Param => Some("a parameter"),
                    Some(v) if v.kind == VarKind::Rate => Some("a rate"),
                    _ => None,
                };
                if let Some(what) = what {
                    if !found.iter().any(|(f, _)| *f == id) {
                        found.push((id, what));
                    }
                }
            }
            stack.extend(e.children().into_iter().rev());
        }
        found
    }

    /// Lower an expression into the graph. Iterative (an explicit stack in place of recursion, children
    /// left to right, so nodes are created in the order of a recursive post-order walk): a sum of many terms is
    /// a tree as deep as it is long.
    fn lower(
        &self,
        g: &mut Graph,
        e: &Expr,
        errs: &mut Errors,
        extra: Option<(&Ident, Var)>,
    ) -> Id {
        let mut tasks = vec![Task::Enter(e)];
        let mut vals: Vec<Id> = Vec::new();
        while let Some(task) = tasks.pop() {
            match task {
                Task::Enter(e) => match &e.kind {
                    ExprKind::Num(v) => vals.push(match g.literal(&v.text) {
                        Ok(id) => id,
                        Err(err) => {
                            errs.push(e.span.error(format!("`{}` is not a number: {err}", v.text)));
                            g.num(0.0)
                        }
                    }),
                    ExprKind::Name(id) => vals.push(self.name(g, id, errs, extra)),
                    ExprKind::Neg(a) => {
                        tasks.push(Task::Exit(e));
                        tasks.push(Task::Enter(a));
                    }
                    ExprKind::Bin(op, a, b) => {
                        if *op == BinOp::Pow && !exponent_is_a_number(b) {
                            errs.push(b.span.error(
                                "the exponent of `^` must be a number: write `pow(a, b)` for a real power (defined for a > 0)",
                            ));
                        }
                        tasks.push(Task::Exit(e));
                        tasks.push(Task::Enter(b));
                        tasks.push(Task::Enter(a));
                    }
                    ExprKind::Call(f, args) => {
                        let name = f.to_string();
                        let arity = if FUNCS2.contains(&name.as_str()) {
                            2
                        } else if Func::from_name(&name).is_some() {
                            1
                        } else {
                            let functions = FUNCTIONS.iter().map(|f| (*f, Kind::Function));
                            let hint = match suggest::nearest(&name, functions) {
                                Some((near, _)) => format!("did you mean `{near}`? "),
                                None => String::new(),
                            };
                            errs.push(syn::Error::new(
                                f.span(),
                                format!(
                                    "unknown function `{name}`: {hint}the functions are {}",
                                    FUNCTIONS.join(", ")
                                ),
                            ));
                            vals.push(g.num(0.0));
                            continue;
                        };
                        if args.len() != arity {
                            errs.push(e.span.error(format!(
                                "`{name}` takes {arity} argument{}, found {}",
                                if arity == 1 { "" } else { "s" },
                                args.len()
                            )));
                            vals.push(g.num(0.0));
                            continue;
                        }
                        tasks.push(Task::Exit(e));
                        tasks.extend(args.iter().rev().map(Task::Enter));
                    }
                },
                Task::Exit(e) => {
                    let id = match &e.kind {
                        ExprKind::Num(_) | ExprKind::Name(_) => unreachable!("leaves have no exit"),
                        ExprKind::Neg(_) => {
                            let a = vals.pop().expect("operand lowered");
                            g.neg(a)
                        }
                        ExprKind::Bin(op, ..) => {
                            let y = vals.pop().expect("right operand lowered");
                            let x = vals.pop().expect("left operand lowered");
                            match op {
                                BinOp::Add => g.add(x, y),
                                BinOp::Sub => g.sub(x, y),
                                BinOp::Mul => g.mul(x, y),
                                BinOp::Div => g.div(x, y),
                                BinOp::Pow => g.pow(x, y),
                            }
                        }
                        ExprKind::Call(f, args) => {
                            let a = vals.split_off(vals.len() - args.len());
                            match f.to_string().as_str() {
                                "min" => g.min(a[0], a[1]),
                                "max" => g.max(a[0], a[1]),
                                "pow" => g.pow(a[0], a[1]),
                                other => {
                                    g.func(Func::from_name(other).expect("checked on entry"), a[0])
                                }
                            }
                        }
                    };
                    vals.push(id);
                }
            }
        }
        vals.pop().expect("the root is lowered last")
    }
}

fn check_bounds(b: &Bounds, what: &str, errs: &mut Errors) {
    let (lo, hi) = (b.lo.nearest, b.hi.nearest);
    if !lo.is_finite() || !hi.is_finite() {
        errs.push(b.span.error(format!("the {what} must have finite bounds")));
    } else if lo > hi {
        errs.push(b.span.error(format!(
            "expected an interval `[lo, hi]` with lo <= hi, found `[{lo}, {hi}]` for the {what}"
        )));
    }
}

/// An input box is rounded inward (it is a limit the controller must respect): it must keep an `f64`.
fn check_input_box(b: &Bounds, what: &str, errs: &mut Errors) {
    let (lo, hi) = b.inner();
    if lo.is_finite() && hi.is_finite() && b.lo.nearest <= b.hi.nearest && lo > hi {
        errs.push(b.span.error(format!(
            "the {what} contains no f64: it is rounded inward, to the f64s inside the declared decimal interval"
        )));
    }
}

/// The `region` item: at most one, naming every state exactly once, each with a finite interval of positive
/// width (the verifier bisects the region's box, and a box without volume has no band to measure). Nothing of
/// it enters the symbolic model: emission reads the declaration, in state order, once this has passed.
fn check_region(decl: &ModelDecl, errs: &mut Errors) {
    for extra in decl.regions.iter().skip(1) {
        errs.push(
            extra.keyword.error(
                "a model has at most one `region`: give every state its interval in one item",
            ),
        );
    }
    let Some(region) = decl.regions.first() else {
        return;
    };
    let states: Vec<String> = decl.states.iter().map(|s| s.to_string()).collect();
    let listed = if states.is_empty() {
        "the model declares none".to_string()
    } else {
        format!("the states are {}", states.join(", "))
    };
    let mut seen = vec![false; states.len()];
    for e in &region.entries {
        let s = e.name.to_string();
        match states.iter().position(|t| *t == s) {
            None => errs.push(syn::Error::new(
                e.name.span(),
                format!("`{s}` is not a state; {listed}"),
            )),
            Some(i) if seen[i] => errs.push(syn::Error::new(
                e.name.span(),
                format!("the state `{s}` is bounded twice in the region"),
            )),
            Some(i) => seen[i] = true,
        }
        let what = format!("interval of state `{s}` in the region");
        check_bounds(&e.bounds, &what, errs);
        if e.degenerate {
            errs.push(e.bounds.span.error(format!(
                "the {what} is a single point: a region must have volume, write it with lo < hi"
            )));
        }
    }
    let missing: Vec<&str> = states
        .iter()
        .zip(&seen)
        .filter(|(_, &seen)| !seen)
        .map(|(s, _)| s.as_str())
        .collect();
    if !missing.is_empty() {
        errs.push(region.keyword.error(format!(
            "the region does not bound the state{} {}: a region gives every state its interval",
            if missing.len() == 1 { "" } else { "s" },
            missing.join(", ")
        )));
    }
}

/// Validate and lower one model.
pub fn lower(decl: ModelDecl) -> Result<Lowered, syn::Error> {
    let mut errs = Errors::default();
    let mut names: HashMap<String, Var> = HashMap::new();
    let mut first_decl: HashMap<String, proc_macro2::Span> = HashMap::new();
    // Raw identifiers (`r#type`) would need care everywhere a name is turned into generated identifiers
    // (`{name}_enclosure`, `{NAME}_FORM`); they are rejected instead.
    let raw = |id: &Ident, errs: &mut Errors| {
        if id.to_string().starts_with("r#") {
            errs.push(syn::Error::new(
                id.span(),
                format!("raw identifiers such as `{id}` cannot name a model's items: choose another name"),
            ));
        }
    };
    for id in decl
        .barriers
        .iter()
        .chain(&decl.lyapunov)
        .flat_map(|b| [&b.name, &b.alpha_arg])
        .chain(decl.bounds.iter().map(|b| &b.name))
        .chain(std::iter::once(&decl.name))
    {
        raw(id, &mut errs);
    }
    let mut declare = |id: &Ident, v: Var, errs: &mut Errors| {
        raw(id, errs);
        let s = id.to_string();
        if is_function_name(&s) {
            errs.push(syn::Error::new(
                id.span(),
                format!("`{s}` is the name of a function and cannot name a variable"),
            ));
        }
        if s.starts_with("__rcbf") {
            errs.push(syn::Error::new(
                id.span(),
                "names starting with `__rcbf` are reserved for generated code",
            ));
        }
        if first_decl.contains_key(&s) {
            errs.push(syn::Error::new(
                id.span(),
                format!("`{s}` is declared twice"),
            ));
        } else {
            first_decl.insert(s.clone(), id.span());
            names.insert(s, v);
        }
    };
    for (i, s) in decl.states.iter().enumerate() {
        declare(s, Var::state(i), &mut errs);
    }
    for (i, u) in decl.inputs.iter().enumerate() {
        declare(&u.name, Var::input(i), &mut errs);
        if let Some(b) = &u.bounds {
            check_bounds(b, &format!("box of input `{}`", u.name), &mut errs);
            check_input_box(b, &format!("box of input `{}`", u.name), &mut errs);
        }
    }
    for (i, p) in decl.params.iter().enumerate() {
        declare(&p.name, Var::param(i), &mut errs);
        check_bounds(
            &p.bounds,
            &format!("interval of parameter `{}`", p.name),
            &mut errs,
        );
        if let Some(r) = &p.rate {
            check_bounds(
                r,
                &format!("rate interval of parameter `{}`", p.name),
                &mut errs,
            );
        }
    }
    for (i, c) in decl.consts.iter().enumerate() {
        declare(&c.name, Var::constant(i), &mut errs);
        if !c.value.is_finite() {
            errs.push(c.span.error("a constant must be finite"));
        }
    }
    check_region(&decl, &mut errs);
    let model_span = SpanRange::single(decl.name.span());
    if decl.states.is_empty() {
        errs.push(model_span.error("the model declares no state: add `state x1, x2;`"));
    }
    if decl.inputs.is_empty() {
        errs.push(model_span.error("the model declares no input: add `input u in [lo, hi];`"));
    }
    let (n, m) = (decl.states.len(), decl.inputs.len());
    let declared = (decl.states.iter().map(|s| (s, Kind::State)))
        .chain(decl.inputs.iter().map(|u| (&u.name, Kind::Input)))
        .chain(decl.params.iter().map(|p| (&p.name, Kind::Param)))
        .chain(decl.consts.iter().map(|c| (&c.name, Kind::Const)))
        .map(|(id, k)| (id.to_string(), k))
        .collect();
    let scope = Scope { names, declared };
    let mut sym = SymModel {
        n_state: n,
        n_input: m,
        n_param: decl.params.len(),
        n_const: decl.consts.len(),
        ..SymModel::default()
    };
    let g = &mut sym.graph;
    let is_input = |v: Var| v.kind == rcbf_symbolic::VarKind::Input;

    // f
    match &decl.f {
        None => errs.push(
            model_span.error("the model has no drift: add `f = [...];` with one entry per state"),
        ),
        Some((span, items)) => {
            if items.len() != n {
                errs.push(span.error(format!(
                    "`f` has {} entr{} but the model has {n} state{}",
                    items.len(),
                    if items.len() == 1 { "y" } else { "ies" },
                    if n == 1 { "" } else { "s" }
                )));
            }
            for e in items {
                let id = scope.lower(g, e, &mut errs, None);
                if g.depends_on(id, &is_input) {
                    errs.push(e.span.error(
                        "`f` must not depend on an input: the system is ẋ = f(x, θ) + g(x, θ)u",
                    ));
                }
                sym.f.push(id);
            }
        }
    }
    // g
    match &decl.g {
        None => errs.push(model_span.error(
            "the model has no input matrix: add `g = [[...], ...];` with one row per state",
        )),
        Some((span, rows)) => {
            if rows.len() != n {
                errs.push(span.error(format!(
                    "`g` has {} row{} but the model has {n} state{}: write one row `[g_i1, ..., g_im]` per state",
                    rows.len(),
                    if rows.len() == 1 { "" } else { "s" },
                    if n == 1 { "" } else { "s" }
                )));
            }
            for (rs, row) in rows {
                if row.len() != m {
                    errs.push(rs.error(format!(
                        "this row of `g` has {} entr{} but the model has {m} input{}",
                        row.len(),
                        if row.len() == 1 { "y" } else { "ies" },
                        if m == 1 { "" } else { "s" }
                    )));
                }
                for e in row {
                    let id = scope.lower(g, e, &mut errs, None);
                    if g.depends_on(id, &is_input) {
                        errs.push(e.span.error("`g` must not depend on an input"));
                    }
                    sym.g.push(id);
                }
            }
        }
    }
    let alpha_arg = Var::constant(decl.consts.len());
    let lower_fn = |d: &FnDecl, errs: &mut Errors, g: &mut Graph| -> (Id, Id) {
        let h = scope.lower(g, &d.expr, errs, None);
        if g.depends_on(h, &is_input) {
            errs.push(
                d.expr
                    .span
                    .error(format!("`{}` must not depend on an input", d.name)),
            );
        }
        let before = errs.len();
        let a = scope.lower(g, &d.alpha, errs, Some((&d.alpha_arg, alpha_arg)));
        // One message per mistake: a name α may not use is reported at that name, once, and then α is not
        // also said to miss its argument (`alpha(h) = gamma*z`, where `z` stands for `h`); an unknown name
        // (reported by `lower`, and lowered as 0) does not make α miss its argument either.
        let foreign = g.depends_on(a, &|v| v.kind != rcbf_symbolic::VarKind::Const);
        if foreign {
            let found = scope.foreign_in_alpha(&d.alpha, &d.alpha_arg);
            if found.is_empty() {
                errs.push(d.alpha.span.error(
                    "`alpha` may use only its argument and constants: it is a function of the barrier's value",
                ));
            }
            for (id, what) in found {
                errs.push(syn::Error::new(
                    id.span(),
                    format!(
                        "`alpha` may use only its argument and constants: `{id}` is {what}, and alpha is a \
                         function of the value `{0}` alone (e.g. `alpha({0}) = 1.0*{0}`)",
                        d.alpha_arg
                    ),
                ));
            }
        } else if errs.len() == before && !g.depends_on(a, &|v| v == alpha_arg) {
            errs.push(d.alpha.span.error(format!(
                "`alpha({0})` must be written in terms of its argument `{0}`, e.g. `alpha({0}) = 1.0*{0}`",
                d.alpha_arg
            )));
        }
        (h, a)
    };
    let mut barrier_opts = Vec::new();
    for b in &decl.barriers {
        barrier_opts.push(lower_options(&b.options, true, true, &mut errs));
        let (h, a) = lower_fn(b, &mut errs, &mut sym.graph);
        sym.barriers.push(rcbf_symbolic::BarrierDecl {
            name: b.name.to_string(),
            h,
            alpha: a,
            arg: alpha_arg,
        });
    }
    if decl.barriers.is_empty() && decl.bounds.is_empty() {
        errs.push(
            model_span.error(
                "the model declares no barrier: add `barrier name = h(x, θ), alpha(h) = ...;`",
            ),
        );
    }
    let mut bounds = Vec::new();
    for b in &decl.bounds {
        let opts = lower_options(&b.options, false, false, &mut errs);
        let e = scope.lower(&mut sym.graph, &b.expr, &mut errs, None);
        if sym.graph.depends_on(e, &is_input) {
            errs.push(
                b.expr
                    .span
                    .error(format!("`{}` must not depend on an input", b.name)),
            );
        }
        bounds.push((e, opts));
    }
    let mut lyapunov_opts = None;
    for (k, l) in decl.lyapunov.iter().enumerate() {
        let o = lower_options(&l.options, false, true, &mut errs);
        if k == 0 {
            lyapunov_opts = Some(o);
        }
        let (v, a) = lower_fn(l, &mut errs, &mut sym.graph);
        let is_param = |v: Var| v.kind == rcbf_symbolic::VarKind::Param;
        if sym.graph.depends_on(v, &is_param) {
            // V̇ would have a rate term ∂V/∂θ·θ̇, which the CLF rows (14), (16) do not contain.
            errs.push(l.expr.span.error(format!(
                "the Lyapunov function `{}` must not depend on a parameter: V(x) only (the robust CLF rows \
                 have no rate term ∂V/∂θ·θ̇)",
                l.name
            )));
        }
        if k > 0 {
            errs.push(syn::Error::new(
                l.name.span(),
                "a model has at most one `lyapunov` function",
            ));
        } else {
            sym.lyapunov = Some(rcbf_symbolic::LyapunovDecl {
                name: l.name.to_string(),
                v,
                alpha: a,
                arg: alpha_arg,
            });
        }
    }
    let mut cost = None;
    if let Some((span, rows)) = &decl.cost {
        if rows.len() != m {
            errs.push(span.error(format!(
                "`cost` has {} row{} but the model has {m} input{}: H is m x m",
                rows.len(),
                if rows.len() == 1 { "" } else { "s" },
                if m == 1 { "" } else { "s" }
            )));
        }
        let not_x = |v: Var| {
            matches!(
                v.kind,
                rcbf_symbolic::VarKind::Input
                    | rcbf_symbolic::VarKind::Param
                    | rcbf_symbolic::VarKind::Rate
            )
        };
        let mut ids = Vec::new();
        for (rs, row) in rows {
            if row.len() != m {
                errs.push(rs.error(format!(
                    "this row of `cost` has {} entr{} but the model has {m} input{}",
                    row.len(),
                    if row.len() == 1 { "y" } else { "ies" },
                    if m == 1 { "" } else { "s" }
                )));
            }
            for e in row {
                let id = scope.lower(&mut sym.graph, e, &mut errs, None);
                if sym.graph.depends_on(id, &not_x) {
                    errs.push(e.span.error(
                        "`cost` may depend on the states and constants only: H(x) must be known at each step",
                    ));
                }
                ids.push(id);
            }
        }
        cost = Some(ids);
    }
    if let Some(e) = errs.combine() {
        return Err(e);
    }
    let warnings = crate::unused::warnings(&decl);
    Ok(Lowered {
        warnings,
        cost,
        decl,
        sym,
        barrier_opts,
        bounds,
        lyapunov_opts,
    })
}
