//! The expression IR: a hash-consed arena of nodes (a DAG), built through smart constructors.
//!
//! Children are always created before their parents, so node ids are a topological order. Smart
//! constructors drop additions of zero and multiplications by one or zero, and fold constants only where the
//! `f64` result is exact (integers below 2^53), so folding never changes what a bound encloses.

use std::collections::{HashMap, HashSet};
use std::fmt;
use std::hash::{BuildHasherDefault, Hasher};

/// The multiply-rotate hash of rustc's `FxHasher`, for the maps keyed by ids, variables and nodes (the
/// derivation hashes millions of such small keys; the standard SipHash dominated its time). Deterministic and
/// not DoS-resistant, which does not matter for keys made by the engine itself. No iteration order of these
/// maps is observable in the output.
#[derive(Clone, Copy, Default)]
pub struct FxHasher {
    hash: u64,
}

impl FxHasher {
    #[inline]
    fn add(&mut self, w: u64) {
        self.hash = (self.hash.rotate_left(5) ^ w).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

impl Hasher for FxHasher {
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut b = [0u8; 8];
            b[..chunk.len()].copy_from_slice(chunk);
            self.add(u64::from_le_bytes(b));
        }
    }
    #[inline]
    fn write_u8(&mut self, i: u8) {
        self.add(u64::from(i));
    }
    #[inline]
    fn write_u16(&mut self, i: u16) {
        self.add(u64::from(i));
    }
    #[inline]
    fn write_u32(&mut self, i: u32) {
        self.add(u64::from(i));
    }
    #[inline]
    fn write_u64(&mut self, i: u64) {
        self.add(i);
    }
    #[inline]
    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }
    #[inline]
    fn finish(&self) -> u64 {
        self.hash
    }
}

/// A `HashMap` with [`FxHasher`].
pub type FxHashMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;
/// A `HashSet` with [`FxHasher`].
pub type FxHashSet<K> = HashSet<K, BuildHasherDefault<FxHasher>>;

/// Index of a node in a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id(pub u32);

impl Id {
    /// The index as `usize`.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// What a variable stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum VarKind {
    /// A state $x_i$.
    State,
    /// An input $u_i$.
    Input,
    /// An uncertain parameter $\theta_i$.
    Param,
    /// A parameter rate $\dot\theta_i$.
    Rate,
    /// A known constant (a run-time adjustable field of the generated struct).
    Const,
}

/// A variable: its kind and its index among the variables of that kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Var {
    /// The kind.
    pub kind: VarKind,
    /// Index among the variables of the same kind, in declaration order.
    pub index: u32,
}

impl Var {
    /// A state variable.
    pub fn state(i: usize) -> Var {
        Var {
            kind: VarKind::State,
            index: i as u32,
        }
    }
    /// An input variable.
    pub fn input(i: usize) -> Var {
        Var {
            kind: VarKind::Input,
            index: i as u32,
        }
    }
    /// A parameter variable.
    pub fn param(i: usize) -> Var {
        Var {
            kind: VarKind::Param,
            index: i as u32,
        }
    }
    /// A parameter-rate variable.
    pub fn rate(i: usize) -> Var {
        Var {
            kind: VarKind::Rate,
            index: i as u32,
        }
    }
    /// A constant.
    pub fn constant(i: usize) -> Var {
        Var {
            kind: VarKind::Const,
            index: i as u32,
        }
    }
}

/// Elementary functions of one argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Func {
    /// sine
    Sin,
    /// cosine
    Cos,
    /// tangent
    Tan,
    /// arc tangent
    Atan,
    /// exponential
    Exp,
    /// natural logarithm
    Ln,
    /// square root
    Sqrt,
    /// absolute value
    Abs,
    /// sign (−1, 0, 1)
    Sign,
    /// hyperbolic tangent
    Tanh,
}

impl Func {
    /// All functions, for tests and parsers.
    pub const ALL: [Func; 10] = [
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Atan,
        Func::Exp,
        Func::Ln,
        Func::Sqrt,
        Func::Abs,
        Func::Sign,
        Func::Tanh,
    ];

    /// The name used in declarations.
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Atan => "atan",
            Func::Exp => "exp",
            Func::Ln => "ln",
            Func::Sqrt => "sqrt",
            Func::Abs => "abs",
            Func::Sign => "sign",
            Func::Tanh => "tanh",
        }
    }

    /// Look a function up by its declaration name.
    pub fn from_name(s: &str) -> Option<Func> {
        Func::ALL.iter().copied().find(|f| f.name() == s)
    }
}

/// One node of the IR. Numbers are stored as `f64` bits so that nodes can be hashed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A number as written in the declaration. A non-integer literal such as `1.8` denotes the decimal value,
    /// which its `f64` may not represent exactly: interval evaluation encloses it (see `Interval::literal`).
    Num(u64),
    /// A variable.
    Var(Var),
    /// −a
    Neg(Id),
    /// a + b
    Add(Id, Id),
    /// a − b
    Sub(Id, Id),
    /// a · b
    Mul(Id, Id),
    /// a / b
    Div(Id, Id),
    /// a^n for an integer n
    Powi(Id, i32),
    /// a^b = exp(b ln a), a > 0
    Pow(Id, Id),
    /// f(a)
    Func(Func, Id),
    /// min(a, b)
    Min(Id, Id),
    /// max(a, b)
    Max(Id, Id),
}

impl Node {
    /// The children of the node.
    pub fn children(&self) -> Vec<Id> {
        match *self {
            Node::Num(_) | Node::Var(_) => vec![],
            Node::Neg(a) | Node::Powi(a, _) | Node::Func(_, a) => vec![a],
            Node::Add(a, b)
            | Node::Sub(a, b)
            | Node::Mul(a, b)
            | Node::Div(a, b)
            | Node::Pow(a, b)
            | Node::Min(a, b)
            | Node::Max(a, b) => vec![a, b],
        }
    }
}

/// Largest integer below which every integer is an `f64`.
const EXACT_INT: f64 = 9_007_199_254_740_992.0;

/// Whether `v` is an integer that `f64` arithmetic handles exactly.
pub fn is_exact_int(v: f64) -> bool {
    v.is_finite() && v.fract() == 0.0 && v.abs() <= EXACT_INT
}

/// Fold a binary operation on two numbers when the result is an exactly representable integer.
pub(crate) fn fold_exact(op: char, a: f64, b: f64) -> Option<f64> {
    if !is_exact_int(a) || !is_exact_int(b) {
        return None;
    }
    let r = match op {
        '+' => a + b,
        '-' => a - b,
        '*' => {
            let r = a * b;
            if a.mul_add(b, -r) != 0.0 {
                return None;
            }
            r
        }
        '/' => {
            if b == 0.0 {
                return None;
            }
            let r = a / b;
            if !is_exact_int(r) || r.mul_add(b, -a) != 0.0 {
                return None;
            }
            r
        }
        _ => return None,
    };
    is_exact_int(r).then_some(r)
}

/// Fold an integer power of an integer when exact.
pub(crate) fn fold_powi(a: f64, n: i32) -> Option<f64> {
    if !is_exact_int(a) || !(0..=64).contains(&n) {
        return None;
    }
    let mut r = 1.0f64;
    for _ in 0..n {
        r = fold_exact('*', r, a)?;
    }
    Some(r)
}

/// A hash-consed expression arena.
#[derive(Clone, Default, Debug)]
pub struct Graph {
    nodes: Vec<Node>,
    memo: FxHashMap<Node, Id>,
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Graph {
        Graph::default()
    }

    /// The node behind an id.
    pub fn node(&self, id: Id) -> Node {
        self.nodes[id.index()]
    }

    /// Number of distinct nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the graph is empty.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Insert a node as it is (no simplification), returning the existing id for an equal node.
    pub fn intern(&mut self, node: Node) -> Id {
        if let Some(&id) = self.memo.get(&node) {
            return id;
        }
        let id = Id(self.nodes.len() as u32);
        self.nodes.push(node);
        self.memo.insert(node, id);
        id
    }

    /// The value of a number node.
    pub fn num_value(&self, id: Id) -> Option<f64> {
        match self.node(id) {
            Node::Num(b) => Some(f64::from_bits(b)),
            _ => None,
        }
    }

    fn is_num(&self, id: Id, v: f64) -> bool {
        self.num_value(id) == Some(v)
    }

    /// A number. `-0.0` is stored as `0.0`.
    pub fn num(&mut self, v: f64) -> Id {
        let v = if v == 0.0 { 0.0 } else { v };
        self.intern(Node::Num(v.to_bits()))
    }

    /// A variable.
    pub fn var(&mut self, v: Var) -> Id {
        self.intern(Node::Var(v))
    }

    /// −a
    pub fn neg(&mut self, a: Id) -> Id {
        match self.node(a) {
            Node::Num(b) => self.num(-f64::from_bits(b)),
            Node::Neg(inner) => inner,
            _ => self.intern(Node::Neg(a)),
        }
    }

    /// a + b
    pub fn add(&mut self, a: Id, b: Id) -> Id {
        if self.is_num(a, 0.0) {
            return b;
        }
        if self.is_num(b, 0.0) {
            return a;
        }
        if let (Some(x), Some(y)) = (self.num_value(a), self.num_value(b)) {
            if let Some(r) = fold_exact('+', x, y) {
                return self.num(r);
            }
        }
        if let Node::Neg(bb) = self.node(b) {
            return self.sub(a, bb);
        }
        self.intern(Node::Add(a, b))
    }

    /// a − b
    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        if self.is_num(b, 0.0) {
            return a;
        }
        if self.is_num(a, 0.0) {
            return self.neg(b);
        }
        if a == b {
            return self.num(0.0);
        }
        if let (Some(x), Some(y)) = (self.num_value(a), self.num_value(b)) {
            if let Some(r) = fold_exact('-', x, y) {
                return self.num(r);
            }
        }
        if let Node::Neg(bb) = self.node(b) {
            return self.add(a, bb);
        }
        self.intern(Node::Sub(a, b))
    }

    /// a · b
    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        if self.is_num(a, 0.0) || self.is_num(b, 0.0) {
            return self.num(0.0);
        }
        if self.is_num(a, 1.0) {
            return b;
        }
        if self.is_num(b, 1.0) {
            return a;
        }
        if self.is_num(a, -1.0) {
            return self.neg(b);
        }
        if self.is_num(b, -1.0) {
            return self.neg(a);
        }
        if let (Some(x), Some(y)) = (self.num_value(a), self.num_value(b)) {
            if let Some(r) = fold_exact('*', x, y) {
                return self.num(r);
            }
        }
        if let Node::Neg(aa) = self.node(a) {
            let m = self.mul(aa, b);
            return self.neg(m);
        }
        if let Node::Neg(bb) = self.node(b) {
            let m = self.mul(a, bb);
            return self.neg(m);
        }
        self.intern(Node::Mul(a, b))
    }

    /// a / b
    pub fn div(&mut self, a: Id, b: Id) -> Id {
        if self.is_num(b, 1.0) {
            return a;
        }
        if self.is_num(a, 0.0) && !self.is_num(b, 0.0) {
            return self.num(0.0);
        }
        if let (Some(x), Some(y)) = (self.num_value(a), self.num_value(b)) {
            if let Some(r) = fold_exact('/', x, y) {
                return self.num(r);
            }
        }
        self.intern(Node::Div(a, b))
    }

    /// a^n
    pub fn powi(&mut self, a: Id, n: i32) -> Id {
        match n {
            0 => return self.num(1.0),
            1 => return a,
            _ => {}
        }
        if let Some(x) = self.num_value(a) {
            if let Some(r) = fold_powi(x, n) {
                return self.num(r);
            }
        }
        self.intern(Node::Powi(a, n))
    }

    /// a^b, with integer exponents turned into [`Graph::powi`].
    pub fn pow(&mut self, a: Id, b: Id) -> Id {
        if let Some(y) = self.num_value(b) {
            if y.fract() == 0.0 && y.abs() <= 1024.0 {
                return self.powi(a, y as i32);
            }
        }
        self.intern(Node::Pow(a, b))
    }

    /// f(a)
    pub fn func(&mut self, f: Func, a: Id) -> Id {
        if f == Func::Sign {
            if let Some(x) = self.num_value(a) {
                return self.num(if x > 0.0 {
                    1.0
                } else if x < 0.0 {
                    -1.0
                } else {
                    0.0
                });
            }
        }
        self.intern(Node::Func(f, a))
    }

    /// min(a, b)
    pub fn min(&mut self, a: Id, b: Id) -> Id {
        if a == b {
            return a;
        }
        self.intern(Node::Min(a, b))
    }

    /// max(a, b)
    pub fn max(&mut self, a: Id, b: Id) -> Id {
        if a == b {
            return a;
        }
        self.intern(Node::Max(a, b))
    }

    /// Rebuild a node of this graph with new children through the smart constructors.
    pub fn rebuild(&mut self, node: Node, kids: &[Id]) -> Id {
        match node {
            Node::Num(_) | Node::Var(_) => self.intern(node),
            Node::Neg(_) => self.neg(kids[0]),
            Node::Add(..) => self.add(kids[0], kids[1]),
            Node::Sub(..) => self.sub(kids[0], kids[1]),
            Node::Mul(..) => self.mul(kids[0], kids[1]),
            Node::Div(..) => self.div(kids[0], kids[1]),
            Node::Powi(_, n) => self.powi(kids[0], n),
            Node::Pow(..) => self.pow(kids[0], kids[1]),
            Node::Func(f, _) => self.func(f, kids[0]),
            Node::Min(..) => self.min(kids[0], kids[1]),
            Node::Max(..) => self.max(kids[0], kids[1]),
        }
    }

    /// Replace variables by expressions (`subst` returns `Some` for the variables to replace). Iterative
    /// (post-order with an explicit stack, children first and left to right, so nodes are created in the order
    /// of the recursive walk): expressions may be far deeper than the stack allows.
    pub fn substitute(&mut self, root: Id, subst: &dyn Fn(Var) -> Option<Id>) -> Id {
        let mut memo: FxHashMap<Id, Id> = FxHashMap::default();
        let mut stack = vec![(root, false)];
        while let Some((id, expanded)) = stack.pop() {
            if memo.contains_key(&id) {
                continue;
            }
            let node = self.node(id);
            let r = match node {
                Node::Var(v) => subst(v).unwrap_or(id),
                Node::Num(_) => id,
                _ if !expanded => {
                    stack.push((id, true));
                    let kids = node.children();
                    stack.extend(
                        kids.into_iter()
                            .rev()
                            .filter(|k| !memo.contains_key(k))
                            .map(|k| (k, false)),
                    );
                    continue;
                }
                _ => {
                    let kids: Vec<Id> = node.children().iter().map(|k| memo[k]).collect();
                    self.rebuild(node, &kids)
                }
            };
            memo.insert(id, r);
        }
        memo[&root]
    }

    /// Whether the expression mentions a variable for which `pred` holds. The cost is linear in the part of
    /// the graph reachable from `root`, not in the whole graph.
    pub fn depends_on(&self, root: Id, pred: &dyn Fn(Var) -> bool) -> bool {
        let mut seen = FxHashSet::default();
        let mut stack = vec![root];
        while let Some(id) = stack.pop() {
            if !seen.insert(id) {
                continue;
            }
            match self.node(id) {
                Node::Var(v) if pred(v) => return true,
                n => stack.extend(n.children()),
            }
        }
        false
    }

    /// All nodes reachable from `roots`, in topological (id) order. The cost is O(k log k) for k reachable
    /// nodes, independent of the size of the graph (the derivation calls this once per quantity).
    pub fn reachable(&self, roots: &[Id]) -> Vec<Id> {
        let mut seen = FxHashSet::default();
        let mut out = Vec::new();
        let mut stack: Vec<Id> = roots.to_vec();
        while let Some(id) = stack.pop() {
            if !seen.insert(id) {
                continue;
            }
            out.push(id);
            stack.extend(self.node(id).children());
        }
        out.sort_unstable();
        out
    }

    /// Number of nodes of the expression *tree* of `root` (a shared subexpression counts once per use), the
    /// size of its printed form; saturates at `u64::MAX`. Linear in the reachable part of the DAG.
    pub fn tree_size(&self, root: Id) -> u64 {
        let mut size: FxHashMap<Id, u64> = FxHashMap::default();
        for id in self.reachable(&[root]) {
            let s = self
                .node(id)
                .children()
                .iter()
                .fold(1u64, |acc, c| acc.saturating_add(size[c]));
            size.insert(id, s);
        }
        size[&root]
    }

    /// Number of distinct nodes reachable from `root`.
    pub fn dag_size(&self, root: Id) -> usize {
        self.reachable(&[root]).len()
    }

    /// Display an expression with the given variable names.
    pub fn display<'a>(&'a self, root: Id, names: &'a dyn Fn(Var) -> String) -> Display<'a> {
        Display {
            graph: self,
            root,
            names,
        }
    }
}

impl Graph {
    /// The expression as LaTeX (math mode, without delimiters), with the given variable names, which are
    /// written as they are returned (so `names` may return `\dot{vl}` for a rate): `\frac{a}{b}` for a
    /// quotient, `a^{b}` for a power, `a \cdot b` for a product, `\sin`, `\arctan`, `\sqrt{a}`, `|a|`,
    /// `\operatorname{sign}`, `\min`, `\max`.
    pub fn latex<'a>(&'a self, root: Id, names: &'a dyn Fn(Var) -> String) -> Latex<'a> {
        Latex {
            graph: self,
            root,
            names,
        }
    }
}

/// LaTeX rendering of an expression (see [`Graph::latex`]).
pub struct Latex<'a> {
    graph: &'a Graph,
    root: Id,
    names: &'a dyn Fn(Var) -> String,
}

/// Precedence in LaTeX: as in [`prec`], except that a fraction is an atom.
fn latex_prec(node: &Node) -> u8 {
    match node {
        Node::Div(..) => 5,
        _ => prec(node),
    }
}

/// A piece of printed output: text, or a subexpression to print at a minimum precedence. The printers
/// expand a node into its pieces and keep the pieces still to print on an explicit stack, so that printing
/// does not recurse on the depth of the expression.
enum Piece {
    Str(&'static str),
    Text(String),
    Node(Id, u8),
}

/// Print `root`: `expand` turns a node and its minimum precedence into its pieces, in order.
fn print_pieces(
    f: &mut fmt::Formatter<'_>,
    root: Id,
    mut expand: impl FnMut(Id, u8) -> Vec<Piece>,
) -> fmt::Result {
    let mut stack = vec![Piece::Node(root, 0)];
    while let Some(p) = stack.pop() {
        match p {
            Piece::Str(s) => f.write_str(s)?,
            Piece::Text(s) => f.write_str(&s)?,
            Piece::Node(id, min_prec) => stack.extend(expand(id, min_prec).into_iter().rev()),
        }
    }
    Ok(())
}

impl Latex<'_> {
    fn pieces(&self, id: Id, min_prec: u8) -> Vec<Piece> {
        use Piece::{Node as N, Str as S};
        let node = self.graph.node(id);
        let paren = latex_prec(&node) < min_prec;
        let mut out = Vec::new();
        if paren {
            out.push(S("\\left("));
        }
        match node {
            Node::Num(b) => out.push(Piece::Text(format!("{}", f64::from_bits(b)))),
            Node::Var(v) => out.push(Piece::Text((self.names)(v))),
            Node::Neg(a) => out.extend([S("-"), N(a, 4)]),
            Node::Add(a, b) => out.extend([N(a, 1), S(" + "), N(b, 2)]),
            Node::Sub(a, b) => out.extend([N(a, 1), S(" - "), N(b, 2)]),
            Node::Mul(a, b) => out.extend([N(a, 2), S(" \\cdot "), N(b, 3)]),
            Node::Div(a, b) => {
                out.extend([S("\\frac{"), N(a, 0), S("}{"), N(b, 0), S("}")]);
            }
            Node::Powi(a, n) => out.extend([N(a, 5), Piece::Text(format!("^{{{n}}}"))]),
            Node::Pow(a, b) => out.extend([N(a, 5), S("^{"), N(b, 0), S("}")]),
            Node::Func(Func::Sqrt, a) => out.extend([S("\\sqrt{"), N(a, 0), S("}")]),
            Node::Func(Func::Abs, a) => out.extend([S("\\left|"), N(a, 0), S("\\right|")]),
            Node::Func(func, a) => {
                out.push(S(match func {
                    Func::Sin => "\\sin",
                    Func::Cos => "\\cos",
                    Func::Tan => "\\tan",
                    Func::Atan => "\\arctan",
                    Func::Exp => "\\exp",
                    Func::Ln => "\\ln",
                    Func::Sign => "\\operatorname{sign}",
                    Func::Tanh => "\\tanh",
                    Func::Sqrt | Func::Abs => unreachable!("written above"),
                }));
                out.extend([S("\\left("), N(a, 0), S("\\right)")]);
            }
            Node::Min(a, b) | Node::Max(a, b) => {
                out.push(S(if matches!(node, Node::Min(..)) {
                    "\\min\\left("
                } else {
                    "\\max\\left("
                }));
                out.extend([N(a, 0), S(", "), N(b, 0), S("\\right)")]);
            }
        }
        if paren {
            out.push(S("\\right)"));
        }
        out
    }
}

impl fmt::Display for Latex<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        print_pieces(f, self.root, |id, p| self.pieces(id, p))
    }
}

/// Infix display of an expression (see [`Graph::display`]).
pub struct Display<'a> {
    graph: &'a Graph,
    root: Id,
    names: &'a dyn Fn(Var) -> String,
}

fn prec(node: &Node) -> u8 {
    match node {
        Node::Add(..) | Node::Sub(..) => 1,
        Node::Mul(..) | Node::Div(..) => 2,
        Node::Neg(_) => 3,
        Node::Powi(..) | Node::Pow(..) => 4,
        Node::Num(b) if f64::from_bits(*b) < 0.0 => 3,
        _ => 5,
    }
}

impl Display<'_> {
    fn pieces(&self, id: Id, min_prec: u8) -> Vec<Piece> {
        use Piece::{Node as N, Str as S};
        let node = self.graph.node(id);
        let paren = prec(&node) < min_prec;
        let mut out = Vec::new();
        if paren {
            out.push(S("("));
        }
        match node {
            Node::Num(b) => out.push(Piece::Text(format!("{}", f64::from_bits(b)))),
            Node::Var(v) => out.push(Piece::Text((self.names)(v))),
            Node::Neg(a) => out.extend([S("-"), N(a, 4)]),
            Node::Add(a, b) => out.extend([N(a, 1), S(" + "), N(b, 2)]),
            Node::Sub(a, b) => out.extend([N(a, 1), S(" - "), N(b, 2)]),
            Node::Mul(a, b) => out.extend([N(a, 2), S("*"), N(b, 3)]),
            Node::Div(a, b) => out.extend([N(a, 2), S("/"), N(b, 3)]),
            Node::Powi(a, n) => out.extend([
                N(a, 5),
                Piece::Text(if n < 0 {
                    format!("^({n})")
                } else {
                    format!("^{n}")
                }),
            ]),
            Node::Pow(a, b) => out.extend([N(a, 5), S("^"), N(b, 4)]),
            Node::Func(func, a) => {
                out.extend([Piece::Text(format!("{}(", func.name())), N(a, 0), S(")")]);
            }
            Node::Min(a, b) | Node::Max(a, b) => {
                out.push(S(if matches!(node, Node::Min(..)) {
                    "min("
                } else {
                    "max("
                }));
                out.extend([N(a, 0), S(", "), N(b, 0), S(")")]);
            }
        }
        if paren {
            out.push(S(")"));
        }
        out
    }
}

impl fmt::Display for Display<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        print_pieces(f, self.root, |id, p| self.pieces(id, p))
    }
}
