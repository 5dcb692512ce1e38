//! Code generation: from a lowered, derived model to Rust tokens.
//!
//! Each generated function is straight-line code over the nodes of the shared expression DAG that its outputs
//! reach, in node order (a topological order), so every common subexpression is computed once and the output
//! is deterministic. Point functions use `f64`; enclosures use `Interval` with outward rounding. Generated
//! code names runtime items only through `::rcbf::__private`.

use crate::ast::ModelDecl;
use crate::lower::Lowered;
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use rcbf_symbolic::{derive, Derived, Func, Graph, Id, Limits, Node, Var, VarKind};

/// Whether a block evaluates in `f64` or in intervals.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    Point,
    Interval,
}

struct Emitter<'a> {
    g: &'a Graph,
    decl: &'a ModelDecl,
}

fn f64_lit(v: f64) -> TokenStream {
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

fn usize_lit(i: usize) -> Literal {
    Literal::usize_unsuffixed(i)
}

impl Emitter<'_> {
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
        let interval_src = matches!(v.kind, VarKind::Param | VarKind::Rate);
        match mode {
            Mode::Point => quote!(let #name: f64 = #src;),
            Mode::Interval if interval_src => {
                quote!(let #name: ::rcbf::__private::Interval = #src;)
            }
            Mode::Interval => {
                quote!(let #name: ::rcbf::__private::Interval = ::rcbf::__private::Interval::point(#src);)
            }
        }
    }

    /// The expression for a node whose children are already bound.
    fn operand(&self, id: Id, mode: Mode) -> TokenStream {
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
    fn block(&self, roots: &[Id], mode: Mode) -> (TokenStream, Vec<TokenStream>) {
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

/// Tokens for a `BoundForm` value named in a declaration.
fn form_tokens(name: &str) -> TokenStream {
    let v = match name {
        "natural" => quote!(Natural),
        "remainder" => quote!(Remainder),
        "centered" => quote!(Centered),
        "mixed" => quote!(Mixed),
        "tightest" => quote!(Tightest),
        _ => quote!(Default),
    };
    quote!(::rcbf::__private::BoundForm::#v)
}

/// What the generated code needs to tighten K quantities over the box z (d coordinates): the quantities, their
/// Jacobian with respect to z, and their kinks.
struct FormSet {
    qs: Vec<Id>,
    zvars: Vec<Var>,
    jac: Vec<Id>,
    kinks: Vec<Vec<rcbf_symbolic::Kink>>,
    /// The natural extension of the quantity is its exact range: no form can tighten it.
    exact: Vec<bool>,
}

impl FormSet {
    fn all_exact(&self) -> bool {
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

impl Emitter<'_> {
    /// `let __rcbf_theta = &__rcbf_z[..p]; let __rcbf_theta_dot = &__rcbf_z[p..];` for helpers over z.
    fn z_prelude(&self, fs: &FormSet) -> TokenStream {
        let p = usize_lit(self.decl.params.len());
        if fs.zvars.iter().any(|v| v.kind == VarKind::Rate) {
            quote!(let __rcbf_theta = &__rcbf_z[..#p]; let __rcbf_theta_dot = &__rcbf_z[#p..];)
        } else {
            quote!(let __rcbf_theta = __rcbf_z; let __rcbf_theta_dot: &[::rcbf::__private::Interval] = &[];)
        }
    }

    /// Inherent helper methods `{prefix}_q`, `{prefix}_jac`, `{prefix}_jcol` over a box z.
    fn form_helpers(&self, prefix: &str, fs: &FormSet) -> TokenStream {
        if fs.all_exact() || fs.zvars.is_empty() {
            return TokenStream::new();
        }
        let (qn, jn, cn) = (
            format_ident!("{}_q", prefix),
            format_ident!("{}_jac", prefix),
            format_ident!("{}_jcol", prefix),
        );
        let pre = self.z_prelude(fs);
        let (st, outs) = self.block(&fs.qs, Mode::Interval);
        let w_q = outs.iter().enumerate().map(|(i, o)| {
            let i = usize_lit(i);
            quote!(__rcbf_out[#i] = #o;)
        });
        let (st_j, outs_j) = self.block(&fs.jac, Mode::Interval);
        let w_j = outs_j.iter().enumerate().map(|(i, o)| {
            let i = usize_lit(i);
            quote!(__rcbf_out[#i] = #o;)
        });
        let d = fs.zvars.len();
        let k = fs.qs.len();
        let arms = (0..d).map(|j| {
            let col: Vec<Id> = (0..k).map(|q| fs.jac[q * d + j]).collect();
            let (st, outs) = self.block(&col, Mode::Interval);
            let ws = outs.iter().enumerate().map(|(i, o)| {
                let i = usize_lit(i);
                quote!(__rcbf_out[#i] = #o;)
            });
            let jl = usize_lit(j);
            quote!(#jl => { #st #(#ws)* })
        });
        quote! {
            #[doc(hidden)]
            #[inline]
            fn #qn(&self, __rcbf_x: &[f64], __rcbf_z: &[::rcbf::__private::Interval], __rcbf_out: &mut [::rcbf::__private::Interval]) {
                #pre #st #(#w_q)*
            }
            #[doc(hidden)]
            #[inline]
            fn #jn(&self, __rcbf_x: &[f64], __rcbf_z: &[::rcbf::__private::Interval], __rcbf_out: &mut [::rcbf::__private::Interval]) {
                #pre #st_j #(#w_j)*
            }
            #[doc(hidden)]
            #[inline]
            fn #cn(&self, __rcbf_x: &[f64], __rcbf_z: &[::rcbf::__private::Interval], __rcbf_j: usize, __rcbf_out: &mut [::rcbf::__private::Interval]) {
                #pre
                match __rcbf_j {
                    #(#arms)*
                    _ => {}
                }
            }
        }
    }

    /// Boolean expressions (over the natural pass's temporaries), one per quantity: may a singular place of the
    /// quantity (a jump, pole, kink or domain edge, [`rcbf_symbolic::Kink`]) lie in the box? Every test is
    /// written so that a NaN enclosure counts as "yes".
    fn kink_flags(&self, fs: &FormSet) -> Vec<TokenStream> {
        fs.kinks
            .iter()
            .map(|ks| {
                let conds: Vec<TokenStream> = ks
                    .iter()
                    .map(|k| match *k {
                        rcbf_symbolic::Kink::Zero(a) => {
                            let a = self.operand(a, Mode::Interval);
                            quote!(!(#a.lo > 0.0 || #a.hi < 0.0))
                        }
                        rcbf_symbolic::Kink::Equal(a, b) => {
                            let (a, b) = (
                                self.operand(a, Mode::Interval),
                                self.operand(b, Mode::Interval),
                            );
                            quote!(!(#a.lo > #b.hi || #b.lo > #a.hi))
                        }
                        rcbf_symbolic::Kink::Positive(a) => {
                            let a = self.operand(a, Mode::Interval);
                            quote!(!(#a.lo > 0.0))
                        }
                        rcbf_symbolic::Kink::Bounded(t) => {
                            let t = self.operand(t, Mode::Interval);
                            quote!(!(#t.lo > f64::NEG_INFINITY && #t.hi < f64::INFINITY))
                        }
                    })
                    .collect();
                if conds.is_empty() {
                    quote!(false)
                } else {
                    quote!(#(#conds)||*)
                }
            })
            .collect()
    }

    /// The statements that run [`bounds::enclose`] on a form set, given the natural values `nat`, the z box
    /// expression `z`, the form and the extra natural-only flags; leaves the result in `__rcbf_tight`.
    fn enclose_call(
        &self,
        prefix: &str,
        fs: &FormSet,
        z: TokenStream,
        form: TokenStream,
        only: Vec<TokenStream>,
        nat: Vec<TokenStream>,
    ) -> TokenStream {
        let (qn, jn, cn) = (
            format_ident!("{}_q", prefix),
            format_ident!("{}_jac", prefix),
            format_ident!("{}_jcol", prefix),
        );
        let k = fs.qs.len();
        let d = fs.zvars.len();
        let (kl, dl, kdl) = (usize_lit(k), usize_lit(d), usize_lit(k * d));
        let iv = quote!(::rcbf::__private::Interval);
        if d == 0 || fs.all_exact() {
            return quote!(let __rcbf_tight: [#iv; #kl] = [#(#nat),*];);
        }
        let only: Vec<TokenStream> = only
            .into_iter()
            .zip(&fs.exact)
            .map(|(o, &e)| if e { quote!(true) } else { o })
            .collect();
        quote! {
            let __rcbf_nat: [#iv; #kl] = [#(#nat),*];
            let mut __rcbf_tight: [#iv; #kl] = __rcbf_nat;
            let __rcbf_form = #form;
            if __rcbf_form != ::rcbf::__private::BoundForm::Natural {
                let __rcbf_zb: [#iv; #dl] = #z;
                let __rcbf_only: [bool; #kl] = [#(#only),*];
                let mut __rcbf_jacv = [#iv::ZERO; #kdl];
                self.#jn(__rcbf_x, &__rcbf_zb, &mut __rcbf_jacv);
                let (mut __rcbf_s1, mut __rcbf_s2) = ([#iv::ZERO; #dl], [#iv::ZERO; #dl]);
                let (mut __rcbf_s3, mut __rcbf_s4, mut __rcbf_s5, mut __rcbf_s6, mut __rcbf_s7) =
                    ([#iv::ZERO; #kl], [#iv::ZERO; #kl], [#iv::ZERO; #kl], [#iv::ZERO; #kl], [#iv::ZERO; #kl]);
                // `false` (forms that disagree, a bug) leaves the quantities concerned undefined (NaN), which
                // every caller reports as an error.
                let _ = ::rcbf::__private::bounds::enclose(
                    __rcbf_form,
                    &__rcbf_zb,
                    &__rcbf_nat,
                    &__rcbf_only,
                    &__rcbf_jacv,
                    |__rcbf_b: &[#iv], __rcbf_o: &mut [#iv]| self.#qn(__rcbf_x, __rcbf_b, __rcbf_o),
                    |__rcbf_b: &[#iv], __rcbf_j: usize, __rcbf_o: &mut [#iv]| self.#cn(__rcbf_x, __rcbf_b, __rcbf_j, __rcbf_o),
                    ::rcbf::__private::bounds::Scratch {
                        corner: &mut __rcbf_s1,
                        center: &mut __rcbf_s2,
                        vals: &mut __rcbf_s3,
                        vals_lo: &mut __rcbf_s4,
                        col: &mut __rcbf_s5,
                        acc: &mut __rcbf_s6,
                        at_center: &mut __rcbf_s7,
                    },
                    &mut __rcbf_tight,
                );
            }
        }
    }
}

fn names_array(names: impl Iterator<Item = String>) -> TokenStream {
    let v: Vec<String> = names.collect();
    quote!(&[#(#v),*])
}

fn box_array(bounds: impl Iterator<Item = (f64, f64)>) -> TokenStream {
    let items: Vec<TokenStream> = bounds
        .map(|(lo, hi)| {
            let (lo, hi) = (f64_lit(lo), f64_lit(hi));
            quote!(::rcbf::__private::Interval::new(#lo, #hi))
        })
        .collect();
    quote!([#(#items),*])
}

/// The largest expression tree (in nodes, a shared subexpression counted per use) that the derivation texts
/// print. A DAG's tree can be quadratically or exponentially larger than the DAG (the derivative of a product of
/// n factors prints in O(n²)); larger expressions are summarised by their size.
pub const MAX_PRINTED_TREE: u64 = 20_000;

/// `print(id)`, or a one-line summary when the expression's tree exceeds [`MAX_PRINTED_TREE`] nodes.
fn printable(g: &Graph, id: Id, print: impl FnOnce(Id) -> String) -> String {
    let size = g.tree_size(id);
    if size > MAX_PRINTED_TREE {
        format!(
            "(not printed: an expression tree of {size} nodes, {} distinct)",
            g.dag_size(id)
        )
    } else {
        print(id)
    }
}

/// A human-readable account of what was derived, kept on the generated type as `DERIVATION`.
fn derivation_text(l: &Lowered, d: &Derived) -> String {
    let decl = &l.decl;
    let g = &l.sym.graph;
    let names = |v: Var| -> String {
        let i = v.index as usize;
        match v.kind {
            VarKind::State => decl.states[i].to_string(),
            VarKind::Input => decl.inputs[i].name.to_string(),
            VarKind::Param => decl.params[i].name.to_string(),
            VarKind::Rate => format!("d{}/dt", decl.params[i].name),
            VarKind::Const => decl.consts[i].name.to_string(),
        }
    };
    let show = |id: Id| printable(g, id, |id| g.display(id, &names).to_string());
    let mut s = String::new();
    use std::fmt::Write;
    let _ = writeln!(s, "model {}", decl.name);
    for (j, &e) in d.f.iter().enumerate() {
        let _ = writeln!(s, "f[{}] = {}", decl.states[j], show(e));
    }
    let m = decl.inputs.len();
    for (k, &e) in d.g.iter().enumerate() {
        let _ = writeln!(
            s,
            "g[{}, {}] = {}",
            decl.states[k / m],
            decl.inputs[k % m].name,
            show(e)
        );
    }
    for (b, bd) in decl.barriers.iter().zip(&d.barriers) {
        let n = &b.name;
        let _ = writeln!(s, "barrier {n}:");
        let _ = writeln!(s, "  h = {}", show(bd.h));
        let _ = writeln!(s, "  alpha(h) = {}", show(bd.alpha_h));
        let _ = writeln!(s, "  L_f h = {}", show(bd.lf_h));
        for (k, &e) in bd.lg_h.iter().enumerate() {
            let _ = writeln!(s, "  L_g h[{}] = {}", decl.inputs[k].name, show(e));
        }
        for (i, &e) in bd.dh_dtheta.iter().enumerate() {
            let _ = writeln!(s, "  dh/d{} = {}", decl.params[i].name, show(e));
        }
        let _ = writeln!(s, "  L_f h + alpha(h) = {}", show(bd.lf_h_alpha));
    }
    if let (Some(ld), Some(l)) = (&d.lyapunov, decl.lyapunov.first()) {
        let _ = writeln!(s, "lyapunov {}:", l.name);
        let _ = writeln!(s, "  V = {}", show(ld.v));
        let _ = writeln!(s, "  alpha(V) = {}", show(ld.alpha_v));
        let _ = writeln!(s, "  L_f V = {}", show(ld.lf_v));
        for (k, &e) in ld.lg_v.iter().enumerate() {
            let _ = writeln!(s, "  L_g V[{}] = {}", decl.inputs[k].name, show(e));
        }
    }
    s
}

/// `s` as a raw string literal (`r"..."`, `r#"..."#`, ... with enough `#` that no `"` of `s` closes it), so that
/// the pretty-printed expansion shows a multi-line text such as `DERIVATION` on its own lines instead of one
/// escaped line. The literal's value is `s`, byte for byte. A text with a carriage return, which a raw string
/// cannot hold verbatim, is emitted as an ordinary escaped literal.
fn multiline_str_lit(s: &str) -> Literal {
    if s.contains('\r') {
        return Literal::string(s);
    }
    let mut hashes = String::new();
    while s.contains(&format!("\"{hashes}")) {
        hashes.push('#');
    }
    format!("r{hashes}\"{s}\"{hashes}")
        .parse()
        .expect("a raw string literal without a carriage return always lexes")
}

/// The literal's value is the text, and it is raw (multi-line when printed) unless the text has a `\r`.
#[cfg(test)]
#[test]
fn multiline_str_lit_keeps_the_value_and_picks_enough_hashes() {
    use quote::ToTokens;
    let value = |lit: Literal| {
        syn::parse2::<syn::LitStr>(lit.into_token_stream())
            .unwrap()
            .value()
    };
    for s in [
        "",
        "a\nb\n",
        "say \"hi\"\n",
        "\"#\n\"##",
        "tab\tand \\ back\\slash\n",
        "cr\r\n",
    ] {
        let lit = multiline_str_lit(s);
        assert_eq!(value(lit.clone()), s, "{lit}");
        assert_eq!(lit.to_string().starts_with('r'), !s.contains('\r'), "{lit}");
    }
    assert_eq!(multiline_str_lit("\"#x").to_string(), "r##\"\"#x\"##");
    assert_eq!(multiline_str_lit("a\nb").to_string(), "r\"a\nb\"");
}

/// Does the AST mention a name? Iterative.
fn mentions(e: &crate::ast::Expr, name: &str) -> bool {
    let mut stack = vec![e];
    while let Some(e) = stack.pop() {
        match &e.kind {
            crate::ast::ExprKind::Name(n) if *n == name => return true,
            _ => stack.extend(e.children()),
        }
    }
    false
}

/// The first sub-expression (outermost first, then left to right) that breaks affinity in the way `reason`
/// says. Iterative (a pre-order walk with an explicit stack).
fn find_culprit(
    e: &crate::ast::Expr,
    reason: &rcbf_symbolic::NotAffineReason,
    name: &dyn Fn(Var) -> String,
) -> Option<crate::ast::SpanRange> {
    use crate::ast::{BinOp, ExprKind::*};
    use rcbf_symbolic::NotAffineReason as R;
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

/// The affine split (7) of ḣ + α(h) (barrier) or (15) of V̇ + α_V(V) (Lyapunov), or a spanned error that names
/// the sub-expression of the declaration that breaks it.
#[allow(clippy::too_many_arguments)]
fn affine_for(
    l: &mut Lowered,
    what: &str,
    expr: &crate::ast::Expr,
    alpha: &crate::ast::Expr,
    alpha_id: Id,
    arg: Var,
    qu: Id,
    at: proc_macro2::Span,
) -> Result<rcbf_symbolic::AffineSplit, syn::Error> {
    let (p, m) = (l.decl.params.len(), l.decl.inputs.len());
    // α must be linear: α(a) = c·a with c free of everything but constants.
    let g = &mut l.sym.graph;
    let stand_in = Var::param(p);
    let sv = g.var(stand_in);
    let a_sub = g.substitute(alpha_id, &|v| (v == arg).then_some(sv));
    let linear = match rcbf_symbolic::affine_split(g, a_sub, p + 1, 0) {
        Ok(sp) => g.num_value(sp.sigma) == Some(0.0),
        Err(_) => false,
    };
    if !linear {
        return Err(alpha.span.error(format!(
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
                rcbf_symbolic::NotAffineReason::Nonlinear { var, func } => {
                    let f = func.split(' ').next().unwrap_or(func);
                    let f = if f == "powi" { "^" } else { f };
                    if f == "/" || f == "^" {
                        format!("it depends on `{}` through `{f}`", name(*var))
                    } else {
                        format!("it depends on `{}` through `{f}(...)`", name(*var))
                    }
                }
                rcbf_symbolic::NotAffineReason::Product { a, b } => {
                    format!(
                        "it contains the product of `{}` and `{}`",
                        name(*a),
                        name(*b)
                    )
                }
            };
            let mut candidates: Vec<&crate::ast::Expr> = vec![expr, alpha];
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
                .unwrap_or_else(|| crate::ast::SpanRange::single(at));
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
) -> Result<rcbf_symbolic::AffineSplit, syn::Error> {
    let g = &mut l.sym.graph;
    let mut qu = g.add(bd.lf_h_alpha, bd.rate_term);
    for (k, &lg) in bd.lg_h.iter().enumerate() {
        let u = g.var(Var::input(k));
        let t = g.mul(lg, u);
        qu = g.add(qu, t);
    }
    let b = l.decl.barriers[i].clone();
    let at = l.barrier_opts[i].method_span.unwrap_or(b.name.span());
    let arg = l.sym.barriers[i].arg;
    let alpha_id = l.sym.barriers[i].alpha;
    affine_for(
        l,
        &b.name.to_string(),
        &b.expr,
        &b.alpha,
        alpha_id,
        arg,
        qu,
        at,
    )
}

/// The affine split (15) of V̇ + α_V(V) = L_f V + α_V(V) + L_g V·u (`method = affine`; V must not depend on
/// θ), or the spanned error.
pub fn lyapunov_affine_split(
    l: &mut Lowered,
    ld: &rcbf_symbolic::DerivedLyapunov,
) -> Result<rcbf_symbolic::AffineSplit, syn::Error> {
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
    affine_for(
        l,
        &decl_l.name.to_string(),
        &decl_l.expr,
        &decl_l.alpha,
        ls.alpha,
        ls.arg,
        qu,
        at,
    )
}

/// Generate the struct and trait impl for one model.
pub fn generate(mut l: Lowered) -> Result<TokenStream, syn::Error> {
    let d = derive(&mut l.sym, Limits::default());
    // A barrier with L_g h ≡ 0 gives a robust row without the input: relative degree above one.
    let mut errs: Option<syn::Error> = None;
    for (b, bd) in l.decl.barriers.iter().zip(&d.barriers) {
        if bd
            .lg_h
            .iter()
            .all(|&e| l.sym.graph.num_value(e) == Some(0.0))
        {
            let e = b.expr.span.error(format!(
                "`{}`: L_g h is identically zero, so no input acts on this barrier (relative degree above one); \
                 rewrite the barrier so that its gradient meets the input directions, e.g. add a velocity term",
                b.name
            ));
            match &mut errs {
                Some(x) => x.combine(e),
                None => errs = Some(e),
            }
        }
    }
    if let Some(e) = errs {
        return Err(e);
    }
    // The affine method: the split (7) of ḣ + α(h) = L_f h + α(h) + ∂h/∂θ·θ̇ + L_g h·u for each barrier that
    // asks for it, and (15) of V̇ + α_V(V) for the Lyapunov function.
    let mut affine: Vec<Option<rcbf_symbolic::AffineSplit>> = Vec::new();
    let mut errs: Option<syn::Error> = None;
    let push_err = |e: syn::Error, errs: &mut Option<syn::Error>| match errs {
        Some(x) => x.combine(e),
        None => *errs = Some(e),
    };
    for (i, bd) in d.barriers.iter().enumerate() {
        if !l.barrier_opts[i].affine {
            affine.push(None);
            continue;
        }
        match barrier_affine_split(&mut l, i, bd) {
            Ok(sp) => affine.push(Some(sp)),
            Err(e) => {
                push_err(e, &mut errs);
                affine.push(None);
            }
        }
    }
    let mut lyap_affine: Option<rcbf_symbolic::AffineSplit> = None;
    if let (Some(ld), Some(opts)) = (&d.lyapunov, l.lyapunov_opts) {
        if opts.affine {
            match lyapunov_affine_split(&mut l, ld) {
                Ok(sp) => lyap_affine = Some(sp),
                Err(e) => push_err(e, &mut errs),
            }
        }
    }
    if let Some(e) = errs {
        return Err(e);
    }
    // Quantities to tighten per barrier, over z = (θ, θ̇): q = L_f h + α(h) + ∂h/∂θ·θ̇ (joint), L_f h + α(h)
    // and the rate term (separate), and each L_g h entry.
    let p = l.decl.params.len();
    let zvars_b: Vec<Var> = (0..p)
        .map(Var::param)
        .chain((0..p).map(Var::rate))
        .collect();
    let zvars_q: Vec<Var> = (0..p).map(Var::param).collect();
    let mut q_nodes = Vec::new();
    let mut barrier_sets = Vec::new();
    for bd in &d.barriers {
        let q = l.sym.graph.add(bd.lf_h_alpha, bd.rate_term);
        let mut qs = vec![q, bd.lf_h_alpha, bd.rate_term];
        qs.extend(&bd.lg_h);
        let fs = form_set(&mut l.sym.graph, qs, zvars_b.clone(), p);
        q_nodes.push(fs.qs[0]);
        barrier_sets.push(fs);
    }
    let mut bound_sets = Vec::new();
    for &(e, _) in &l.bounds {
        let e = rcbf_symbolic::simplify(&mut l.sym.graph, e, Limits::default()).0;
        bound_sets.push(form_set(&mut l.sym.graph, vec![e], zvars_q.clone(), p));
    }
    let decl = &l.decl;
    let em = Emitter {
        g: &l.sym.graph,
        decl,
    };
    let name = &decl.name;
    let vis = &decl.vis;
    let attrs = &decl.attrs;
    let (n, m, p) = (decl.states.len(), decl.inputs.len(), decl.params.len());
    let (n_lit, m_lit, p_lit) = (usize_lit(n), usize_lit(m), usize_lit(p));
    let nb_lit = usize_lit(decl.barriers.len());

    let const_fields = decl.consts.iter().map(|c| {
        let cn = &c.name;
        let doc = format!("Constant `{}` (declared default {:?}).", cn, c.value);
        quote!(#[doc = #doc] pub #cn: f64,)
    });
    let const_defaults = decl.consts.iter().map(|c| {
        let cn = &c.name;
        let v = f64_lit(c.value);
        quote!(#cn: #v,)
    });

    let state_names = names_array(decl.states.iter().map(|s| s.to_string()));
    let input_names = names_array(decl.inputs.iter().map(|s| s.name.to_string()));
    let param_names = names_array(decl.params.iter().map(|s| s.name.to_string()));
    let barrier_names = names_array(decl.barriers.iter().map(|s| s.name.to_string()));
    // Declared decimal boxes, rounded from their text: parameter and rate boxes outward (they must contain
    // the declared uncertainty), input boxes inward (a limit the controller must respect).
    let input_box = box_array(decl.inputs.iter().map(|u| {
        u.bounds
            .map(|b| b.inner())
            .unwrap_or((f64::NEG_INFINITY, f64::INFINITY))
    }));
    let param_box = box_array(decl.params.iter().map(|q| q.bounds.outer()));
    let rate_box = box_array(
        decl.params
            .iter()
            .map(|q| q.rate.map(|b| b.outer()).unwrap_or((0.0, 0.0))),
    );

    let writes = |outs: &[TokenStream], target: TokenStream| -> TokenStream {
        let ws = outs.iter().enumerate().map(|(i, o)| {
            let i = usize_lit(i);
            quote!(#target[#i] = #o;)
        });
        quote!(#(#ws)*)
    };

    // f and g
    let (f_stmts, f_outs) = em.block(&d.f, Mode::Point);
    let f_writes = writes(&f_outs, quote!(__rcbf_out));
    let (g_stmts, g_outs) = em.block(&d.g, Mode::Point);
    let g_writes = writes(&g_outs, quote!(__rcbf_out));
    // The declared cost H(x), if any (the trait's default says "not declared").
    let cost_fn = match &l.cost {
        Some(ids) => {
            let (st, outs) = em.block(ids, Mode::Point);
            let w = writes(&outs, quote!(__rcbf_out));
            quote! {
                fn cost(&self, __rcbf_x: &[f64], __rcbf_out: &mut [f64]) -> bool {
                    #st #w
                    true
                }
            }
        }
        None => TokenStream::new(),
    };

    // barriers
    let mut helpers = Vec::new();
    let mut row_arms = Vec::new();
    let mut h_arms = Vec::new();
    let mut point_arms = Vec::new();
    let mut encl_arms = Vec::new();
    for (i, bd) in d.barriers.iter().enumerate() {
        let il = usize_lit(i);
        let (st, outs) = em.block(&[bd.h], Mode::Point);
        let h = &outs[0];
        h_arms.push(quote!(#il => { #st #h }));

        let mut roots = vec![
            bd.h,
            bd.alpha_h,
            bd.lf_h,
            bd.lf_h_alpha,
            bd.rate_term,
            q_nodes[i],
        ];
        roots.extend(&bd.lg_h);
        roots.extend(&bd.dh_dtheta);
        let (st, outs) = em.block(&roots, Mode::Point);
        let (h, a, lf, joint, rt, q) = (&outs[0], &outs[1], &outs[2], &outs[3], &outs[4], &outs[5]);
        let lg_w = writes(&outs[6..6 + m], quote!(__rcbf_lg_h));
        let dh_w = writes(&outs[6 + m..], quote!(__rcbf_dh_dtheta));
        point_arms.push(quote!(#il => {
            #st #lg_w #dh_w
            ::rcbf::__private::BarrierPoint { h: #h, alpha_h: #a, lf_h: #lf, lf_h_alpha: #joint, rate_term: #rt, q: #q }
        }));

        let fs = &barrier_sets[i];
        let mut roots = vec![
            bd.h,
            bd.alpha_h,
            bd.lf_h,
            bd.lf_h_alpha,
            bd.rate_term,
            q_nodes[i],
        ];
        roots.extend(&bd.lg_h);
        roots.extend(&bd.dh_dtheta);
        // The (possibly rewritten) quantities to tighten, and the nodes their kink tests read.
        roots.extend(&fs.qs);
        let (st, outs) = em.block(&roots, Mode::Interval);
        let (h, a, lf, joint, rt) = (&outs[0], &outs[1], &outs[2], &outs[3], &outs[4]);
        let dh_w = writes(&outs[6 + m..6 + m + p], quote!(__rcbf_dh_dtheta));
        let nat: Vec<TokenStream> = fs
            .qs
            .iter()
            .map(|&q| em.operand(q, Mode::Interval))
            .collect();
        let kinks = em.kink_flags(fs);
        // Joint: tighten q and L_g h; separate: the two parts of q and L_g h.
        let only: Vec<TokenStream> = kinks
            .iter()
            .enumerate()
            .map(|(k, kf)| match k {
                0 => quote!(!__rcbf_bounding.joint || #kf),
                1 | 2 => quote!(__rcbf_bounding.joint || #kf),
                _ => kf.clone(),
            })
            .collect();
        let z = {
            let th = (0..p).map(|j| {
                let j = usize_lit(j);
                quote!(__rcbf_theta[#j])
            });
            let rt = (0..p).map(|j| {
                let j = usize_lit(j);
                quote!(__rcbf_theta_dot[#j])
            });
            quote!([#(#th,)* #(#rt),*])
        };
        let prefix = format!("__rcbf_b{i}");
        helpers.push(em.form_helpers(&prefix, fs));
        let call = em.enclose_call(&prefix, fs, z, quote!(__rcbf_bounding.form), only, nat);
        let lg_w = (0..m).map(|k| {
            let (kk, src) = (usize_lit(k), usize_lit(3 + k));
            quote!(__rcbf_lg_h[#kk] = __rcbf_tight[#src];)
        });
        encl_arms.push(quote!(#il => {
            #st #dh_w
            #call
            #(#lg_w)*
            let __rcbf_q = if __rcbf_bounding.joint {
                __rcbf_tight[0]
            } else {
                ::rcbf::__private::Interval::new(
                    (__rcbf_tight[1].lo + __rcbf_tight[2].lo).next_down(),
                    (__rcbf_tight[1].hi + __rcbf_tight[2].hi).next_up(),
                )
            };
            ::rcbf::__private::BarrierEnclosure {
                h: #h,
                alpha_h: #a,
                lf_h: #lf,
                lf_h_alpha: #joint,
                rate_term: #rt,
                q: __rcbf_q,
            }
        }));

        // The lean row: only the tightened quantities. Where no form can tighten them (all exact), only the
        // joint or only the separate quantities are computed.
        if fs.all_exact() {
            let lgq = &fs.qs[3..];
            let joint_roots: Vec<Id> = std::iter::once(fs.qs[0])
                .chain(lgq.iter().copied())
                .collect();
            let sep_roots: Vec<Id> = [fs.qs[1], fs.qs[2]]
                .into_iter()
                .chain(lgq.iter().copied())
                .collect();
            let (st_j, o_j) = em.block(&joint_roots, Mode::Interval);
            let (st_s, o_s) = em.block(&sep_roots, Mode::Interval);
            let w_j = writes(&o_j[1..], quote!(__rcbf_lg_h));
            let w_s = writes(&o_s[2..], quote!(__rcbf_lg_h));
            let (qj, a_s, b_s) = (&o_j[0], &o_s[0], &o_s[1]);
            row_arms.push(quote!(#il => {
                if __rcbf_bounding.joint {
                    #st_j #w_j
                    #qj
                } else {
                    #st_s #w_s
                    ::rcbf::__private::Interval::new(
                        (#a_s.lo + #b_s.lo).next_down(),
                        (#a_s.hi + #b_s.hi).next_up(),
                    )
                }
            }));
            continue;
        }
        let (st_r, _) = em.block(&fs.qs, Mode::Interval);
        let lg_w2 = (0..m).map(|k| {
            let (kk, src) = (usize_lit(k), usize_lit(3 + k));
            quote!(__rcbf_lg_h[#kk] = __rcbf_tight[#src];)
        });
        row_arms.push(quote!(#il => {
            #st_r
            #call
            #(#lg_w2)*
            if __rcbf_bounding.joint {
                __rcbf_tight[0]
            } else {
                ::rcbf::__private::Interval::new(
                    (__rcbf_tight[1].lo + __rcbf_tight[2].lo).next_down(),
                    (__rcbf_tight[1].hi + __rcbf_tight[2].hi).next_up(),
                )
            }
        }));
    }

    let method_arms = l.barrier_opts.iter().enumerate().map(|(i, o)| {
        let il = usize_lit(i);
        if o.affine {
            quote!(#il => ::rcbf::__private::BarrierMethod::Affine,)
        } else {
            quote!(#il => ::rcbf::__private::BarrierMethod::MixedMonotone,)
        }
    });
    let split_code = |sp: &rcbf_symbolic::AffineSplit, with_psi: bool| -> TokenStream {
        let mut roots = vec![sp.sigma];
        roots.extend(&sp.phi);
        roots.extend(&sp.rho);
        roots.extend(&sp.tau);
        if with_psi {
            roots.extend(&sp.psi);
        }
        let (st, outs) = em.block(&roots, Mode::Point);
        let (pp, mm) = (sp.phi.len(), sp.tau.len());
        let sigma = &outs[0];
        let w_phi = writes(&outs[1..1 + pp], quote!(__rcbf_phi));
        let w_rho = writes(&outs[1 + pp..1 + pp + pp * mm], quote!(__rcbf_rho));
        let w_tau = writes(
            &outs[1 + pp + pp * mm..1 + pp + pp * mm + mm],
            quote!(__rcbf_tau),
        );
        let w_psi = if with_psi {
            writes(&outs[1 + pp + pp * mm + mm..], quote!(__rcbf_psi))
        } else {
            TokenStream::new()
        };
        quote!({ #st #w_phi #w_rho #w_tau #w_psi Some(#sigma) })
    };
    let affine_arms: Vec<TokenStream> = affine
        .iter()
        .enumerate()
        .filter_map(|(i, sp)| {
            let sp = sp.as_ref()?;
            let il = usize_lit(i);
            let body = split_code(sp, true);
            Some(quote!(#il => #body,))
        })
        .collect();
    let lyap_affine_body = match &lyap_affine {
        Some(sp) => split_code(sp, false),
        None => quote!(None),
    };
    let bounding_arms = l.barrier_opts.iter().enumerate().map(|(i, o)| {
        let il = usize_lit(i);
        let form = form_tokens(o.form);
        let joint = o.joint;
        quote!(#il => ::rcbf::__private::Bounding { form: #form, joint: #joint },)
    });

    // `bound` quantities: inherent methods NAME (point) and NAME_enclosure.
    let mut bound_methods = Vec::new();
    for (bi, (b, fs)) in decl.bounds.iter().zip(&bound_sets).enumerate() {
        let name = &b.name;
        let enc = format_ident!("{}_enclosure", name);
        let q = fs.qs[0];
        let (st, outs) = em.block(&[q], Mode::Point);
        let v = &outs[0];
        let (st_i, outs_i) = em.block(&[q], Mode::Interval);
        let nat = vec![outs_i[0].clone()];
        let nat0 = outs_i[0].clone();
        let name_str = name.to_string();
        let only = em.kink_flags(fs);
        let prefix = format!("__rcbf_q{bi}");
        helpers.push(em.form_helpers(&prefix, fs));
        let th = (0..p).map(|j| {
            let j = usize_lit(j);
            quote!(__rcbf_theta[#j])
        });
        let z = quote!([#(#th),*]);
        let call = em.enclose_call(&prefix, fs, z, quote!(__rcbf_form), only, nat);
        let doc1 = format!("The declared quantity `{name}` at (x, θ).");
        let doc2 = format!(
            "An enclosure of `{name}` over the parameter box `theta` at the state `x`, by the given form (declared default: `{}`; see [`Self::{}_FORM`]). Never inverted or NaN: an undefined quantity (outside the domain of ln, sqrt or a real power) or forms that disagree (a bug) are an error. An unbounded enclosure (a pole in the box) is a valid answer.",
            l.bounds[bi].1.form, name
        );
        let form_const = format_ident!("{}_FORM", name.to_string().to_uppercase());
        let doc3 = format!("The enclosure form declared for `{name}`.");
        let declared_form = form_tokens(l.bounds[bi].1.form);
        bound_methods.push(quote! {
            #[doc = #doc3]
            #[allow(non_upper_case_globals)]
            pub const #form_const: ::rcbf::__private::BoundForm = #declared_form;
            #[doc = #doc1]
            pub fn #name(&self, __rcbf_x: &[f64], __rcbf_theta: &[f64]) -> f64 {
                let __rcbf_theta_dot: &[f64] = &[];
                #st #v
            }
            #[doc = #doc2]
            pub fn #enc(&self, __rcbf_x: &[f64], __rcbf_theta: &[::rcbf::__private::Interval], __rcbf_form: ::rcbf::__private::BoundForm) -> ::core::result::Result<::rcbf::__private::Interval, ::rcbf::__private::EnclosureError> {
                let __rcbf_theta_dot: &[::rcbf::__private::Interval] = &[];
                #st_i
                #call
                ::rcbf::__private::bounds::checked(#name_str, #nat0, __rcbf_tight[0])
            }
        });
    }

    // Lyapunov
    let has_lyap = d.lyapunov.is_some();
    let (lyap_v, lyap_point, lyap_encl) = match &d.lyapunov {
        None => (quote!(None), quote!(None), quote!(None)),
        Some(ld) => {
            let (st, outs) = em.block(&[ld.v], Mode::Point);
            let v = &outs[0];
            let lv = quote!({ #st Some(#v) });
            let mut roots = vec![ld.v, ld.alpha_v, ld.lf_v, ld.lf_v_alpha];
            roots.extend(&ld.lg_v);
            let (st, outs) = em.block(&roots, Mode::Point);
            let (v, a, lf, joint) = (&outs[0], &outs[1], &outs[2], &outs[3]);
            let lg_w = writes(&outs[4..], quote!(__rcbf_lg_v));
            let lp = quote!({ #st #lg_w Some(::rcbf::__private::LyapunovPoint { v: #v, alpha_v: #a, lf_v: #lf, lf_v_alpha: #joint }) });
            let mut roots = vec![ld.v, ld.alpha_v, ld.lf_v, ld.lf_v_alpha];
            roots.extend(&ld.lg_v);
            let (st, outs) = em.block(&roots, Mode::Interval);
            let (v, a, lf, joint) = (&outs[0], &outs[1], &outs[2], &outs[3]);
            let lg_w = writes(&outs[4..], quote!(__rcbf_lg_v));
            let le = quote!({ #st #lg_w Some(::rcbf::__private::LyapunovEnclosure {
                v: #v, alpha_v: #a, lf_v: #lf, lf_v_alpha: #joint,
            }) });
            (lv, lp, le)
        }
    };

    let name_str = name.to_string();
    let derivation = multiline_str_lit(&derivation_text(&l, &d));
    let deriv_doc = "What `rcbf_model!` derived for this model, in readable form.".to_string();

    Ok(quote! {
        #(#attrs)*
        #[derive(Clone, Debug, PartialEq)]
        #vis struct #name {
            #(#const_fields)*
        }

        #[automatically_derived]
        impl ::core::default::Default for #name {
            fn default() -> Self {
                Self { #(#const_defaults)* }
            }
        }

        #[automatically_derived]
        #[allow(dead_code)]
        impl #name {
            /// Number of states.
            pub const N_STATE: usize = #n_lit;
            /// Number of inputs.
            pub const N_INPUT: usize = #m_lit;
            /// Number of uncertain parameters.
            pub const N_PARAM: usize = #p_lit;
            /// Number of barrier functions.
            pub const N_BARRIER: usize = #nb_lit;
            #[doc = #deriv_doc]
            pub const DERIVATION: &'static str = #derivation;
            #(#bound_methods)*
        }

        #[automatically_derived]
        #[allow(unused_variables, unused_parens, unused_mut, clippy::all, clippy::pedantic, clippy::nursery)]
        impl #name {
            #(#helpers)*
        }

        #[automatically_derived]
        #[allow(unused_variables, unused_parens, clippy::all, clippy::pedantic, clippy::nursery)]
        impl ::rcbf::__private::Model for #name {
            fn name(&self) -> &'static str { #name_str }
            fn state_names(&self) -> &'static [&'static str] { #state_names }
            fn input_names(&self) -> &'static [&'static str] { #input_names }
            fn param_names(&self) -> &'static [&'static str] { #param_names }
            fn barrier_names(&self) -> &'static [&'static str] { #barrier_names }
            fn has_lyapunov(&self) -> bool { #has_lyap }
            fn default_input_box(&self) -> &'static [::rcbf::__private::Interval] {
                const B: [::rcbf::__private::Interval; #m_lit] = #input_box;
                &B
            }
            fn default_param_box(&self) -> &'static [::rcbf::__private::Interval] {
                const B: [::rcbf::__private::Interval; #p_lit] = #param_box;
                &B
            }
            fn default_rate_box(&self) -> &'static [::rcbf::__private::Interval] {
                const B: [::rcbf::__private::Interval; #p_lit] = #rate_box;
                &B
            }
            fn f(&self, __rcbf_x: &[f64], __rcbf_theta: &[f64], __rcbf_out: &mut [f64]) {
                #f_stmts #f_writes
            }
            fn g(&self, __rcbf_x: &[f64], __rcbf_theta: &[f64], __rcbf_out: &mut [f64]) {
                #g_stmts #g_writes
            }
            #cost_fn
            fn barrier(&self, __rcbf_i: usize, __rcbf_x: &[f64], __rcbf_theta: &[f64]) -> f64 {
                match __rcbf_i {
                    #(#h_arms)*
                    _ => f64::NAN,
                }
            }
            fn barrier_point(
                &self,
                __rcbf_i: usize,
                __rcbf_x: &[f64],
                __rcbf_theta: &[f64],
                __rcbf_theta_dot: &[f64],
                __rcbf_lg_h: &mut [f64],
                __rcbf_dh_dtheta: &mut [f64],
            ) -> ::rcbf::__private::BarrierPoint {
                match __rcbf_i {
                    #(#point_arms)*
                    _ => ::rcbf::__private::BarrierPoint {
                        h: f64::NAN, alpha_h: f64::NAN, lf_h: f64::NAN, lf_h_alpha: f64::NAN, rate_term: f64::NAN, q: f64::NAN,
                    },
                }
            }
            fn barrier_method(&self, __rcbf_i: usize) -> ::rcbf::__private::BarrierMethod {
                match __rcbf_i {
                    #(#method_arms)*
                    _ => ::rcbf::__private::BarrierMethod::MixedMonotone,
                }
            }
            fn barrier_affine(
                &self,
                __rcbf_i: usize,
                __rcbf_x: &[f64],
                __rcbf_phi: &mut [f64],
                __rcbf_rho: &mut [f64],
                __rcbf_psi: &mut [f64],
                __rcbf_tau: &mut [f64],
            ) -> Option<f64> {
                match __rcbf_i {
                    #(#affine_arms)*
                    _ => None,
                }
            }
            fn lyapunov_affine(
                &self,
                __rcbf_x: &[f64],
                __rcbf_phi: &mut [f64],
                __rcbf_rho: &mut [f64],
                __rcbf_tau: &mut [f64],
            ) -> Option<f64> {
                #lyap_affine_body
            }
            fn barrier_bounding(&self, __rcbf_i: usize) -> ::rcbf::__private::Bounding {
                match __rcbf_i {
                    #(#bounding_arms)*
                    _ => ::rcbf::__private::Bounding::default(),
                }
            }
            fn barrier_enclosure(
                &self,
                __rcbf_i: usize,
                __rcbf_x: &[f64],
                __rcbf_theta: &[::rcbf::__private::Interval],
                __rcbf_theta_dot: &[::rcbf::__private::Interval],
                __rcbf_bounding: ::rcbf::__private::Bounding,
                __rcbf_lg_h: &mut [::rcbf::__private::Interval],
                __rcbf_dh_dtheta: &mut [::rcbf::__private::Interval],
            ) -> ::rcbf::__private::BarrierEnclosure {
                match __rcbf_i {
                    #(#encl_arms)*
                    _ => ::rcbf::__private::BarrierEnclosure {
                        h: ::rcbf::__private::Interval::ENTIRE,
                        alpha_h: ::rcbf::__private::Interval::ENTIRE,
                        lf_h: ::rcbf::__private::Interval::ENTIRE,
                        lf_h_alpha: ::rcbf::__private::Interval::ENTIRE,
                        rate_term: ::rcbf::__private::Interval::ENTIRE,
                        q: ::rcbf::__private::Interval::ENTIRE,
                    },
                }
            }
            fn barrier_row(
                &self,
                __rcbf_i: usize,
                __rcbf_x: &[f64],
                __rcbf_theta: &[::rcbf::__private::Interval],
                __rcbf_theta_dot: &[::rcbf::__private::Interval],
                __rcbf_bounding: ::rcbf::__private::Bounding,
                __rcbf_lg_h: &mut [::rcbf::__private::Interval],
            ) -> ::rcbf::__private::Interval {
                match __rcbf_i {
                    #(#row_arms)*
                    _ => ::rcbf::__private::Interval::ENTIRE,
                }
            }
            fn lyapunov(&self, __rcbf_x: &[f64], __rcbf_theta: &[f64]) -> Option<f64> {
                #lyap_v
            }
            fn lyapunov_point(
                &self,
                __rcbf_x: &[f64],
                __rcbf_theta: &[f64],
                __rcbf_lg_v: &mut [f64],
            ) -> Option<::rcbf::__private::LyapunovPoint> {
                #lyap_point
            }
            fn lyapunov_enclosure(
                &self,
                __rcbf_x: &[f64],
                __rcbf_theta: &[::rcbf::__private::Interval],
                __rcbf_lg_v: &mut [::rcbf::__private::Interval],
            ) -> Option<::rcbf::__private::LyapunovEnclosure> {
                #lyap_encl
            }
        }
    })
}

/// The derivation report of a lowered model (for the command-line tool).
pub fn derivation_text_pub(l: &Lowered, d: &Derived) -> String {
    derivation_text(l, d)
}

/// How [`derivation_report`] writes names and expressions.
struct ReportStyle<'a> {
    g: &'a Graph,
    decl: &'a ModelDecl,
    latex: bool,
}

impl ReportStyle<'_> {
    /// A declared name: as declared in text; in LaTeX, one letter as is and longer names in `\mathit{}`.
    fn name(&self, s: &str) -> String {
        if !self.latex || s.chars().count() == 1 {
            s.to_string()
        } else {
            format!("\\mathit{{{s}}}")
        }
    }

    fn var(&self, v: Var) -> String {
        let i = v.index as usize;
        let decl = self.decl;
        match v.kind {
            VarKind::State => self.name(&decl.states[i].to_string()),
            VarKind::Input => self.name(&decl.inputs[i].name.to_string()),
            VarKind::Param => self.name(&decl.params[i].name.to_string()),
            VarKind::Const => self.name(&decl.consts[i].name.to_string()),
            VarKind::Rate if self.latex => {
                format!("\\dot{{{}}}", self.name(&decl.params[i].name.to_string()))
            }
            VarKind::Rate => format!("d{}/dt", decl.params[i].name),
        }
    }

    fn expr(&self, id: Id) -> String {
        let names = |v: Var| self.var(v);
        printable(self.g, id, |id| {
            if self.latex {
                self.g.latex(id, &names).to_string()
            } else {
                self.g.display(id, &names).to_string()
            }
        })
    }

    /// `label = expr` (text, indented) or `label &= expr \\` (a line of an `align*`).
    fn line(&self, s: &mut String, indent: &str, label: &str, id: Id) {
        use std::fmt::Write;
        if self.latex {
            let _ = writeln!(s, "{label} &= {} \\\\", self.expr(id));
        } else {
            let _ = writeln!(s, "{indent}{label} = {}", self.expr(id));
        }
    }

    /// A heading: `barrier ttc:` (text) or a LaTeX comment.
    fn heading(&self, s: &mut String, text: &str) {
        use std::fmt::Write;
        if self.latex {
            let _ = writeln!(s, "% {text}");
        } else {
            let _ = writeln!(s, "{text}:");
        }
    }

    fn param(&self, i: usize) -> String {
        self.name(&self.decl.params[i].name.to_string())
    }

    fn input(&self, k: usize) -> String {
        self.name(&self.decl.inputs[k].name.to_string())
    }

    /// The lines of an affine split: φ, ρ, ψ (if `with_psi`), σ, τ.
    fn split(&self, s: &mut String, sp: &rcbf_symbolic::AffineSplit, with_psi: bool, eq: &str) {
        let (p, m) = (sp.phi.len(), sp.tau.len());
        if self.latex {
            self.heading(s, &format!("affine split {eq}"));
        } else {
            self.heading(s, &format!("  affine split {eq}"));
        }
        let ind = "    ";
        for i in 0..p {
            let lab = if self.latex {
                format!("\\phi_{{{}}}", self.param(i))
            } else {
                format!("phi[{}]", self.param(i))
            };
            self.line(s, ind, &lab, sp.phi[i]);
        }
        for i in 0..p {
            for k in 0..m {
                let lab = if self.latex {
                    format!("\\rho_{{{}, {}}}", self.param(i), self.input(k))
                } else {
                    format!("rho[{}, {}]", self.param(i), self.input(k))
                };
                self.line(s, ind, &lab, sp.rho[i * m + k]);
            }
        }
        if with_psi {
            for i in 0..p {
                let lab = if self.latex {
                    format!("\\psi_{{{}}}", self.param(i))
                } else {
                    format!("psi[{}]", self.param(i))
                };
                self.line(s, ind, &lab, sp.psi[i]);
            }
        }
        let lab = if self.latex { "\\sigma" } else { "sigma" };
        self.line(s, ind, lab, sp.sigma);
        for k in 0..m {
            let lab = if self.latex {
                format!("\\tau_{{{}}}", self.input(k))
            } else {
                format!("tau[{}]", self.input(k))
            };
            self.line(s, ind, &lab, sp.tau[k]);
        }
    }
}

/// The full account of what the macro derives for one model (the `rcbf derive` command): f and g; per barrier
/// h, α(h), L_f h, L_g h, ∂h/∂θ, L_f h + α(h), q = L_f h + α(h) + ∂h/∂θ·θ̇ with its Jacobian with respect to θ
/// and θ̇ (what the remainder, centered and mixed forms use), and for `method = affine` the split (7)
/// φ, ρ, ψ, σ, τ; the same for the Lyapunov function (L_f V, L_g V, ∂V/∂θ, L_f V + α_V(V) and its Jacobian
/// with respect to θ, the split (15)). In readable text, or with `latex` as the lines of a LaTeX `align*`
/// environment. The generated `DERIVATION` constant is the shorter readable part of this.
///
/// # Errors
///
/// The macro's error if `method = affine` is declared for a quantity that is not affine.
pub fn derivation_report(l: &mut Lowered, d: &Derived, latex: bool) -> Result<String, syn::Error> {
    use std::fmt::Write;
    let p = l.decl.params.len();
    let zvars: Vec<Var> = (0..p)
        .map(Var::param)
        .chain((0..p).map(Var::rate))
        .collect();
    let params: Vec<Var> = (0..p).map(Var::param).collect();
    // Every node the report shows is built first (the graph is then only read).
    let mut affine = Vec::new();
    let mut qs = Vec::new();
    for (i, bd) in d.barriers.iter().enumerate() {
        affine.push(if l.barrier_opts[i].affine {
            Some(barrier_affine_split(l, i, bd)?)
        } else {
            None
        });
        let g = &mut l.sym.graph;
        let q = g.add(bd.lf_h_alpha, bd.rate_term);
        let q = rcbf_symbolic::simplify(g, q, Limits::default()).0;
        let jac = rcbf_symbolic::jacobian(g, &[q], &zvars, Limits::default());
        qs.push((q, jac));
    }
    let mut lyap = None;
    if let Some(ld) = &d.lyapunov {
        let split = match l.lyapunov_opts {
            Some(o) if o.affine => Some(lyapunov_affine_split(l, ld)?),
            _ => None,
        };
        let g = &mut l.sym.graph;
        let dv = rcbf_symbolic::jacobian(g, &[ld.v], &params, Limits::default());
        let jac = rcbf_symbolic::jacobian(g, &[ld.lf_v_alpha], &params, Limits::default());
        lyap = Some((split, dv, jac));
    }
    let st = ReportStyle {
        g: &l.sym.graph,
        decl: &l.decl,
        latex,
    };
    let decl = &l.decl;
    let (n, m) = (decl.states.len(), decl.inputs.len());
    let state = |j: usize| st.name(&decl.states[j].to_string());
    let mut s = String::new();
    if latex {
        let _ = writeln!(s, "% model {}", decl.name);
        let _ = writeln!(s, "\\begin{{align*}}");
    } else {
        let _ = writeln!(s, "model {}", decl.name);
    }
    for (j, &e) in d.f.iter().enumerate() {
        let lab = if latex {
            format!("f_{{{}}}", state(j))
        } else {
            format!("f[{}]", state(j))
        };
        st.line(&mut s, "", &lab, e);
    }
    for (k, &e) in d.g.iter().enumerate().take(n * m) {
        let lab = if latex {
            format!("g_{{{}, {}}}", state(k / m), st.input(k % m))
        } else {
            format!("g[{}, {}]", state(k / m), st.input(k % m))
        };
        st.line(&mut s, "", &lab, e);
    }
    let ind = "  ";
    for (i, (b, bd)) in decl.barriers.iter().zip(&d.barriers).enumerate() {
        let bn = b.name.to_string();
        st.heading(&mut s, &format!("barrier {bn}"));
        // In LaTeX, h carries the barrier's name as a subscript: h_{\mathrm{ttc}}.
        let h = if latex {
            format!("h_{{\\mathrm{{{}}}}}", bn.replace('_', "\\_"))
        } else {
            "h".to_string()
        };
        let lab = |text: &str, tex: String| if latex { tex } else { text.to_string() };
        st.line(&mut s, ind, &h, bd.h);
        st.line(
            &mut s,
            ind,
            &lab("alpha(h)", format!("\\alpha({h})")),
            bd.alpha_h,
        );
        st.line(&mut s, ind, &lab("L_f h", format!("L_f {h}")), bd.lf_h);
        for (k, &e) in bd.lg_h.iter().enumerate() {
            let t = format!("L_g h[{}]", st.input(k));
            st.line(
                &mut s,
                ind,
                &lab(&t, format!("L_{{g_{{{}}}}} {h}", st.input(k))),
                e,
            );
        }
        for (j, &e) in bd.dh_dtheta.iter().enumerate() {
            let t = format!("dh/d{}", st.param(j));
            let tex = format!("\\frac{{\\partial {h}}}{{\\partial {}}}", st.param(j));
            st.line(&mut s, ind, &lab(&t, tex), e);
        }
        st.line(
            &mut s,
            ind,
            &lab("L_f h + alpha(h)", format!("L_f {h} + \\alpha({h})")),
            bd.lf_h_alpha,
        );
        let (q, jac) = &qs[i];
        st.line(
            &mut s,
            ind,
            &lab(
                "q = L_f h + alpha(h) + dh/dtheta . dtheta/dt",
                format!(
                    "q_{{\\mathrm{{{}}}}} = L_f {h} + \\alpha({h}) + \\frac{{\\partial {h}}}{{\\partial \\theta}} \\dot\\theta",
                    bn.replace('_', "\\_")
                ),
            ),
            *q,
        );
        let qn = if latex {
            format!("q_{{\\mathrm{{{}}}}}", bn.replace('_', "\\_"))
        } else {
            "q".to_string()
        };
        for (z, &e) in zvars.iter().zip(jac) {
            let t = format!(
                "dq/d{}",
                if z.kind == VarKind::Rate {
                    format!("({})", st.var(*z))
                } else {
                    st.var(*z)
                }
            );
            let tex = format!("\\frac{{\\partial {qn}}}{{\\partial {}}}", st.var(*z));
            st.line(&mut s, ind, &lab(&t, tex), e);
        }
        if let Some(sp) = &affine[i] {
            st.split(
                &mut s,
                sp,
                true,
                "(7) of hdot + alpha(h) = phi.theta + (rho u).theta + psi.thetadot + sigma + tau.u",
            );
        }
    }
    if let (Some(ld), Some(lv), Some((split, dv, jac))) =
        (&d.lyapunov, decl.lyapunov.first(), &lyap)
    {
        st.heading(&mut s, &format!("lyapunov {}", lv.name));
        let v = if latex {
            format!(
                "V_{{\\mathrm{{{}}}}}",
                lv.name.to_string().replace('_', "\\_")
            )
        } else {
            "V".to_string()
        };
        let lab = |text: &str, tex: String| if latex { tex } else { text.to_string() };
        st.line(&mut s, ind, &v, ld.v);
        st.line(
            &mut s,
            ind,
            &lab("alpha(V)", format!("\\alpha({v})")),
            ld.alpha_v,
        );
        st.line(&mut s, ind, &lab("L_f V", format!("L_f {v}")), ld.lf_v);
        for (k, &e) in ld.lg_v.iter().enumerate() {
            let t = format!("L_g V[{}]", st.input(k));
            st.line(
                &mut s,
                ind,
                &lab(&t, format!("L_{{g_{{{}}}}} {v}", st.input(k))),
                e,
            );
        }
        for (j, &e) in dv.iter().enumerate() {
            let t = format!("dV/d{}", st.param(j));
            let tex = format!("\\frac{{\\partial {v}}}{{\\partial {}}}", st.param(j));
            st.line(&mut s, ind, &lab(&t, tex), e);
        }
        st.line(
            &mut s,
            ind,
            &lab("L_f V + alpha(V)", format!("L_f {v} + \\alpha({v})")),
            ld.lf_v_alpha,
        );
        for (j, &e) in jac.iter().enumerate() {
            let t = format!("d(L_f V + alpha(V))/d{}", st.param(j));
            let tex = format!(
                "\\frac{{\\partial (L_f {v} + \\alpha({v}))}}{{\\partial {}}}",
                st.param(j)
            );
            st.line(&mut s, ind, &lab(&t, tex), e);
        }
        if let Some(sp) = split {
            st.split(
                &mut s,
                sp,
                false,
                "(15) of Vdot + alpha(V) = phi.theta + (rho u).theta + sigma + tau.u",
            );
        }
    }
    if latex {
        // No line break after the last line of the environment.
        if let Some(t) = s.strip_suffix(" \\\\\n") {
            s = format!("{t}\n");
        }
        let _ = writeln!(s, "\\end{{align*}}");
    }
    Ok(s)
}
