//! Straight-line code over the shared expression DAG, in `f64` (point) or in `Interval` (enclosure) mode.
//!
//! A block computes every internal node that its roots reach, in node order (a topological order), into a
//! temporary `__rcbf_t{id}`, so every common subexpression is computed once and the output is deterministic.
//!
//! In interval mode the state x is read as the emitter's [`StateKind`] says: the measured state as point
//! intervals (the enclosures over Θ × Θ_d at x), the state box X as it is (the `*_box` methods, enclosures over
//! X × Θ × Θ_d), or through the hidden `StateValue` trait (the enclosure-form helpers, which serve both).

use crate::ast::ModelDecl;
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use rcbf_symbolic::{Func, Graph, Id, Node, Var, VarKind};

/// Whether a block evaluates in `f64` or in intervals.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Mode {
    Point,
    Interval,
}

/// How interval code reads the state `__rcbf_x`. Point code always reads `f64`s.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum StateKind {
    /// `&[f64]`, the measured state: each coordinate becomes the point interval.
    Point,
    /// `&[Interval]`, the state box X: read as it is, so that every enclosure holds for every x ∈ X.
    Box,
    /// `&[S]` with `S: bounds::StateValue` (`f64` or `Interval`): the enclosure-form helpers, which the point
    /// methods and the state-box methods share (monomorphised for each).
    Generic,
}

/// Emits code over one model's graph, naming variables as the declaration does.
#[derive(Clone, Copy)]
pub(super) struct Emitter<'a> {
    pub(super) g: &'a Graph,
    pub(super) decl: &'a ModelDecl,
    /// How interval code reads the state.
    pub(super) state: StateKind,
}

/// An `f64` literal (infinities and NaN by name, a negative value in parentheses).
pub(super) fn f64_lit(v: f64) -> TokenStream {
    if v == f64::INFINITY {
        return quote!(f64::INFINITY);
    } else if v == f64::NEG_INFINITY {
        return quote!(f64::NEG_INFINITY);
    } else if v.is_nan() {
        return quote!(f64::NAN);
    }
    let lit = Literal::f64_suffixed(v.abs());
    if v.is_sign_negative() {
        quote!((-#lit))
    } else {
        quote!(#lit)
    }
}

/// An unsuffixed `usize` literal.
pub(super) fn usize_lit(i: usize) -> Literal {
    Literal::usize_unsuffixed(i)
}

impl Emitter<'_> {
    /// The same emitter with the state read as `state` says.
    pub(super) fn with_state(&self, state: StateKind) -> Self {
        Emitter { state, ..*self }
    }

    fn var_name(&self, v: Var) -> syn::Ident {
        let i = v.index as usize;
        match v.kind {
            VarKind::State => self.decl.states[i].clone(),
            VarKind::Input => self.decl.inputs[i].name.clone(),
            VarKind::Param => self.decl.params[i].name.clone(),
            VarKind::Const => self.decl.consts[i].name.clone(),
            VarKind::Rate => format_ident!("__rcbf_rate_{}", self.decl.params[i].name),
        }
    }

    fn load(&self, v: Var, mode: Mode) -> TokenStream {
        let name = self.var_name(v);
        let i = usize_lit(v.index as usize);
        let src = match v.kind {
            VarKind::State => quote!(__rcbf_x[#i]),
            VarKind::Input => quote!(__rcbf_u[#i]),
            VarKind::Param => quote!(__rcbf_theta[#i]),
            VarKind::Rate => quote!(__rcbf_theta_dot[#i]),
            VarKind::Const => {
                let c = &self.decl.consts[v.index as usize].name;
                quote!(self.#c)
            }
        };
        let interval_src = match v.kind {
            VarKind::Param | VarKind::Rate => true,
            VarKind::State => self.state == StateKind::Box,
            VarKind::Input | VarKind::Const => false,
        };
        match mode {
            Mode::Point => quote!(let #name: f64 = #src;),
            Mode::Interval if interval_src => {
                quote!(let #name: ::rcbf::__private::Interval = #src;)
            }
            Mode::Interval if v.kind == VarKind::State && self.state == StateKind::Generic => {
                quote!(let #name: ::rcbf::__private::Interval = ::rcbf::__private::bounds::StateValue::interval(#src);)
            }
            Mode::Interval => {
                quote!(let #name: ::rcbf::__private::Interval = ::rcbf::__private::Interval::point(#src);)
            }
        }
    }

    /// The expression for a node whose children are already bound.
    pub(super) fn operand(&self, id: Id, mode: Mode) -> TokenStream {
        match self.g.node(id) {
            Node::Var(v) => {
                let n = self.var_name(v);
                quote!(#n)
            }
            Node::Num(b) => {
                // An exact number: the f64 is the value.
                let lit = f64_lit(f64::from_bits(b));
                match mode {
                    Mode::Point => lit,
                    Mode::Interval => quote!(::rcbf::__private::Interval::point(#lit)),
                }
            }
            Node::Lit(k) => {
                // An inexact decimal literal: the nearest f64 in point code, the enclosure computed from
                // its text at expansion time in interval code.
                let l = self.g.lit(k);
                match mode {
                    Mode::Point => f64_lit(l.nearest),
                    Mode::Interval => {
                        let (lo, hi) = (f64_lit(l.enclosure.lo), f64_lit(l.enclosure.hi));
                        quote!(::rcbf::__private::Interval::new(#lo, #hi))
                    }
                }
            }
            _ => {
                let t = format_ident!("__rcbf_t{}", id.0);
                quote!(#t)
            }
        }
    }

    fn node_expr(&self, id: Id, mode: Mode) -> TokenStream {
        let o = |i: Id| self.operand(i, mode);
        let p = quote!(::rcbf::__private::scalar);
        match (self.g.node(id), mode) {
            (Node::Neg(a), _) => {
                let a = o(a);
                quote!(-#a)
            }
            (Node::Add(a, b), _) => {
                let (a, b) = (o(a), o(b));
                quote!(#a + #b)
            }
            (Node::Sub(a, b), _) => {
                let (a, b) = (o(a), o(b));
                quote!(#a - #b)
            }
            (Node::Mul(a, b), _) => {
                let (a, b) = (o(a), o(b));
                quote!(#a * #b)
            }
            (Node::Div(a, b), _) => {
                let (a, b) = (o(a), o(b));
                quote!(#a / #b)
            }
            (Node::Powi(a, n), Mode::Point) => {
                let a = o(a);
                let n = Literal::i32_unsuffixed(n);
                quote!(#p::powi(#a, #n))
            }
            (Node::Powi(a, n), Mode::Interval) => {
                let a = o(a);
                let n = Literal::i32_unsuffixed(n);
                quote!(#a.powi(#n))
            }
            (Node::Pow(a, b), Mode::Point) => {
                let (a, b) = (o(a), o(b));
                quote!(#p::pow(#a, #b))
            }
            (Node::Pow(a, b), Mode::Interval) => {
                let (a, b) = (o(a), o(b));
                quote!(#a.pow(#b))
            }
            (Node::Min(a, b), Mode::Point) => {
                let (a, b) = (o(a), o(b));
                quote!(#p::min(#a, #b))
            }
            (Node::Max(a, b), Mode::Point) => {
                let (a, b) = (o(a), o(b));
                quote!(#p::max(#a, #b))
            }
            (Node::Min(a, b), Mode::Interval) => {
                let (a, b) = (o(a), o(b));
                quote!(#a.min(#b))
            }
            (Node::Max(a, b), Mode::Interval) => {
                let (a, b) = (o(a), o(b));
                quote!(#a.max(#b))
            }
            (Node::Func(f, a), Mode::Point) => {
                let a = o(a);
                match f {
                    Func::Sign => quote!(#p::sign(#a)),
                    _ => {
                        let name = format_ident!("{}", f.name());
                        quote!(f64::#name(#a))
                    }
                }
            }
            (Node::Func(f, a), Mode::Interval) => {
                let a = o(a);
                let name = format_ident!("{}", f.name());
                quote!(#a.#name())
            }
            (Node::Num(_) | Node::Lit(_) | Node::Var(_), _) => self.operand(id, mode),
        }
    }

    /// Statements computing every internal node reachable from `roots`, and the root expressions.
    pub(super) fn block(&self, roots: &[Id], mode: Mode) -> (TokenStream, Vec<TokenStream>) {
        let order = self.g.reachable(roots);
        let mut loads = Vec::new();
        let mut stmts = Vec::new();
        for &id in &order {
            match self.g.node(id) {
                Node::Var(v) => loads.push(self.load(v, mode)),
                Node::Num(_) | Node::Lit(_) => {}
                _ => {
                    let t = format_ident!("__rcbf_t{}", id.0);
                    let e = self.node_expr(id, mode);
                    let ty = match mode {
                        Mode::Point => quote!(f64),
                        Mode::Interval => quote!(::rcbf::__private::Interval),
                    };
                    stmts.push(quote!(let #t: #ty = #e;));
                }
            }
        }
        let outs = roots.iter().map(|&r| self.operand(r, mode)).collect();
        (quote!(#(#loads)* #(#stmts)*), outs)
    }
}
