//! The spanned parse tree of an `rcbf_model!` declaration.

use proc_macro2::Span;
pub use rcbf_interval::decimal::Rounded;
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

/// A number as written: its decimal text and the roundings of its exact decimal value.
///
/// A number stands for its decimal value, not for the nearest `f64`: `0.1` is one tenth, enclosed by the two
/// `f64`s around it; `3.0000000000000001` is not `3`; `1e-400` is not `0`. The rounding is computed from the
/// text ([`rcbf_interval::decimal`]); point code uses [`Rounded::nearest`].
#[derive(Clone, Debug)]
pub struct Number {
    /// The decimal digits as written (`base10_digits` of the literal, with a leading `-` for a signed bound
    /// or constant).
    pub text: String,
    /// Nearest, downward and upward `f64` roundings of the decimal value.
    pub value: Rounded,
}

impl Number {
    /// An empty leaf left behind where a subtree was moved out (the iterative `Drop`): allocates nothing.
    fn placeholder() -> Number {
        Number {
            text: String::new(),
            value: Rounded {
                nearest: 0.0,
                down: 0.0,
                up: 0.0,
            },
        }
    }
}

impl std::fmt::Display for Number {
    /// The nearest `f64`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.value.nearest)
    }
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
    /// A number (unsigned: a minus sign is [`ExprKind::Neg`]).
    Num(Number),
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
            stack.push(std::mem::replace(
                &mut e.kind,
                ExprKind::Num(Number::placeholder()),
            ));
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
                        ExprKind::Num(v) => ExprKind::Num(v.clone()),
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

/// `[lo, hi]` as written, with the decimal bounds rounded from their text.
///
/// A parameter or rate box becomes the outward-rounded box `[lo.down, hi.up]`, which contains the declared
/// decimal interval ([`Bounds::outer`]); an input box, a limit the controller must respect, becomes the
/// inward-rounded box `[lo.up, hi.down]`, contained in it ([`Bounds::inner`]).
#[derive(Clone, Copy, Debug)]
pub struct Bounds {
    /// Lower bound.
    pub lo: Rounded,
    /// Upper bound.
    pub hi: Rounded,
    /// Where.
    pub span: SpanRange,
}

impl Bounds {
    /// The smallest `f64` box containing the decimal interval.
    pub fn outer(&self) -> (f64, f64) {
        (self.lo.down, self.hi.up)
    }
    /// The largest `f64` box inside the decimal interval (empty, `lo > hi`, if no `f64` lies in it).
    pub fn inner(&self) -> (f64, f64) {
        (self.lo.up, self.hi.down)
    }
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
    /// Default value: the `f64` nearest the declared decimal (a constant is a run-time `f64` field, so its
    /// value is that `f64`, not the decimal).
    pub value: f64,
    /// Where the value was written.
    pub span: SpanRange,
}

/// One state's interval in a `region` item: `v in [0, 35]`.
#[derive(Clone, Debug)]
pub struct RegionEntry {
    /// The state it bounds (checked in lowering: it must be a state).
    pub name: Ident,
    /// The interval, rounded outward into the region's box like a parameter box ([`Bounds::outer`]).
    pub bounds: Bounds,
    /// Whether lo and hi are the same decimal (`[1, 1.0]`): an interval of zero width, which lowering rejects
    /// (a region must have volume). Decided on the decimals, since distinct decimals may share their `f64`s.
    pub degenerate: bool,
}

/// `region v in [lo, hi], d in [lo, hi];`: the box of the state space over which a barrier is verified.
#[derive(Clone, Debug)]
pub struct RegionDecl {
    /// The `region` keyword (where errors about the item as a whole are reported).
    pub keyword: SpanRange,
    /// The intervals, as written.
    pub entries: Vec<RegionEntry>,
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
    /// `region ...;` items (at most one is allowed; more are reported by lowering, which then guarantees one
    /// entry per state).
    pub regions: Vec<RegionDecl>,
}
