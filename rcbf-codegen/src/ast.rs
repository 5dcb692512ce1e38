//! The spanned parse tree of an `rcbf_model!` declaration.

use proc_macro2::Span;
use syn::{Attribute, Ident, Visibility};

/// A span range: first and last token of a construct, so that errors underline all of it.
#[derive(Clone, Copy, Debug)]
pub struct SpanRange {
    /// First token.
    pub start: Span,
    /// Last token.
    pub end: Span,
}

impl SpanRange {
    /// A range of one token.
    pub fn single(s: Span) -> Self {
        SpanRange { start: s, end: s }
    }
    /// From the start of `self` to the end of `o`.
    pub fn to(self, o: SpanRange) -> Self {
        SpanRange {
            start: self.start,
            end: o.end,
        }
    }
    /// A `syn::Error` covering the range.
    pub fn error(self, msg: impl std::fmt::Display) -> syn::Error {
        let mut a = proc_macro2::Ident::new("a", self.start);
        a.set_span(self.start);
        let b = proc_macro2::Ident::new("b", self.end);
        let ts: proc_macro2::TokenStream = quote::quote!(#a #b);
        syn::Error::new_spanned(ts, msg)
    }
}

/// A binary operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `^`
    Pow,
}

/// An expression as written.
///
/// A chain of left-associative operators (`a + b + c + ...`) is a left-deep tree as deep as the chain is long,
/// and the declaration language cannot name intermediate parts, so nothing that walks an expression may recurse
/// on its depth: [`Expr`]'s `Clone` and `Drop` are iterative, and so are lowering and every other walk in this
/// crate. (Nesting that the parser itself recurses on is bounded by [`crate::parse::MAX_NESTING`].) The derived
/// `Debug` is recursive: it is for tests and small expressions only.
#[derive(Debug)]
pub enum ExprKind {
    /// A number.
    Num(f64),
    /// A name.
    Name(Ident),
    /// Unary minus.
    Neg(Box<Expr>),
    /// A binary operation.
    Bin(BinOp, Box<Expr>, Box<Expr>),
    /// A function call.
    Call(Ident, Vec<Expr>),
}

/// A spanned expression.
#[derive(Debug)]
pub struct Expr {
    /// What it is.
    pub kind: ExprKind,
    /// Where it was written.
    pub span: SpanRange,
}

impl Expr {
    /// The direct subexpressions, in source order.
    pub fn children(&self) -> Vec<&Expr> {
        match &self.kind {
            ExprKind::Num(_) | ExprKind::Name(_) => Vec::new(),
            ExprKind::Neg(a) => vec![a],
            ExprKind::Bin(_, a, b) => vec![a, b],
            ExprKind::Call(_, args) => args.iter().collect(),
        }
    }
}

/// Move the children of `kind` out (leaving number leaves behind) onto `stack`.
fn take_children(kind: &mut ExprKind, stack: &mut Vec<ExprKind>) {
    let mut take = |e: &mut Expr| {
        if matches!(
            e.kind,
            ExprKind::Neg(_) | ExprKind::Bin(..) | ExprKind::Call(..)
        ) {
            stack.push(std::mem::replace(&mut e.kind, ExprKind::Num(0.0)));
        }
    };
    match kind {
        ExprKind::Num(_) | ExprKind::Name(_) => {}
        ExprKind::Neg(a) => take(a),
        ExprKind::Bin(_, a, b) => {
            take(a);
            take(b);
        }
        ExprKind::Call(_, args) => args.iter_mut().for_each(take),
    }
}

/// Iterative, so that dropping a 100 000-term sum does not overflow the stack.
impl Drop for Expr {
    fn drop(&mut self) {
        let mut stack = Vec::new();
        take_children(&mut self.kind, &mut stack);
        while let Some(mut kind) = stack.pop() {
            take_children(&mut kind, &mut stack);
        }
    }
}

/// Iterative (post-order with an explicit stack), for the same reason as `Drop`.
impl Clone for Expr {
    fn clone(&self) -> Self {
        enum Task<'a> {
            Visit(&'a Expr),
            Build(&'a Expr),
        }
        let mut tasks = vec![Task::Visit(self)];
        let mut done: Vec<Expr> = Vec::new();
        while let Some(task) = tasks.pop() {
            match task {
                Task::Visit(e) => {
                    tasks.push(Task::Build(e));
                    tasks.extend(e.children().into_iter().rev().map(Task::Visit));
                }
                Task::Build(e) => {
                    let mut pop = || Box::new(done.pop().expect("children are built first"));
                    let kind = match &e.kind {
                        ExprKind::Num(v) => ExprKind::Num(*v),
                        ExprKind::Name(n) => ExprKind::Name(n.clone()),
                        ExprKind::Neg(_) => ExprKind::Neg(pop()),
                        ExprKind::Bin(op, ..) => {
                            let b = pop();
                            let a = pop();
                            ExprKind::Bin(*op, a, b)
                        }
                        ExprKind::Call(f, args) => {
                            let k = done.len() - args.len();
                            ExprKind::Call(f.clone(), done.drain(k..).collect())
                        }
                    };
                    done.push(Expr { kind, span: e.span });
                }
            }
        }
        done.pop().expect("the root is built last")
    }
}

/// `[lo, hi]` as written.
#[derive(Clone, Copy, Debug)]
pub struct Bounds {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Where.
    pub span: SpanRange,
}

/// `input u in [lo, hi]`.
#[derive(Clone, Debug)]
pub struct InputDecl {
    /// Name.
    pub name: Ident,
    /// Optional default box.
    pub bounds: Option<Bounds>,
}

/// `param p in [lo, hi], rate in [lo, hi]`.
#[derive(Clone, Debug)]
pub struct ParamDecl {
    /// Name.
    pub name: Ident,
    /// Default interval Θ_i.
    pub bounds: Bounds,
    /// Optional interval of the rate (default `[0, 0]`).
    pub rate: Option<Bounds>,
}

/// `const c = value`.
#[derive(Clone, Debug)]
pub struct ConstDecl {
    /// Name.
    pub name: Ident,
    /// Default value.
    pub value: f64,
    /// Where the value was written.
    pub span: SpanRange,
}

/// An option after a barrier: `bound = tightest`, `rate = separate`.
#[derive(Clone, Debug)]
pub struct OptionDecl {
    /// The key.
    pub key: Ident,
    /// The value.
    pub value: Ident,
}

/// `bound name = expr`: a quantity of x and θ to be bounded over the parameter box.
#[derive(Clone, Debug)]
pub struct BoundDecl {
    /// Name.
    pub name: Ident,
    /// The quantity.
    pub expr: Expr,
    /// Options (`bound = ...`).
    pub options: Vec<OptionDecl>,
}

/// `barrier name = h, alpha(arg) = expr` or `lyapunov name = V, alpha(arg) = expr`.
#[derive(Clone, Debug)]
pub struct FnDecl {
    /// Name.
    pub name: Ident,
    /// h or V.
    pub expr: Expr,
    /// The argument name of α.
    pub alpha_arg: Ident,
    /// α as an expression of its argument.
    pub alpha: Expr,
    /// Options after α.
    pub options: Vec<OptionDecl>,
}

/// One row of `g`: its span and entries.
pub type Row = (SpanRange, Vec<Expr>);

/// One model declaration.
#[derive(Clone)]
pub struct ModelDecl {
    /// Outer attributes (doc comments).
    pub attrs: Vec<Attribute>,
    /// Visibility of the generated struct.
    pub vis: Visibility,
    /// Name.
    pub name: Ident,
    /// States.
    pub states: Vec<Ident>,
    /// Inputs.
    pub inputs: Vec<InputDecl>,
    /// Parameters.
    pub params: Vec<ParamDecl>,
    /// Constants.
    pub consts: Vec<ConstDecl>,
    /// `f = [...]`: the span of the bracketed list and the entries.
    pub f: Option<(SpanRange, Vec<Expr>)>,
    /// `g = [[...], ...]`: the span of the outer brackets and the rows.
    pub g: Option<(SpanRange, Vec<Row>)>,
    /// Barrier functions.
    pub barriers: Vec<FnDecl>,
    /// Lyapunov functions (at most one is allowed; more are reported).
    pub lyapunov: Vec<FnDecl>,
    /// Bounded quantities.
    pub bounds: Vec<BoundDecl>,
    /// `cost = [[...], ...]`: the cost matrix H(x) of the CLF-CBF QP (17), m rows of m entries.
    pub cost: Option<(SpanRange, Vec<Row>)>,
}
