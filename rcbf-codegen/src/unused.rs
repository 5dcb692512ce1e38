//! Warnings for a parameter that the model declares and never uses.
//!
//! A parameter that no expression names (not `f`, `g`, a barrier, the Lyapunov function, a `bound`) is almost
//! always a mistake: a term left out, or a name misspelt where it should appear and declared under another.
//! It does not make the model wrong, so it is not an error but a **warning**, at the parameter's name, and the
//! model expands as usual; the message names its rate when it has one. A name that starts with `_` is not
//! warned about (Rust's convention for a binding kept on purpose): `param _theta in [0, 1]` keeps a parameter
//! in the model's parameter vector without using it.
//!
//! The rate interval of a parameter that *is* used is never warned about, even when no barrier depends on the
//! parameter (its rate term ∂h/∂θ·θ̇ is then zero): Θ_d also describes how fast the true parameter may vary,
//! which the closed-loop scenarios and their checks, and the adaptive baselines, read from the model
//! (`default_rate_box`) whatever the barriers are. The paper's shoulder model is such a case.
//!
//! A procedural macro on stable Rust cannot emit a warning itself. The expansion therefore defines, per
//! warning, a `#[deprecated]` constant whose note is the message, and uses it once with the span of the
//! offending tokens; the compiler's deprecation lint prints the message there, as
//! "use of deprecated constant `_::Model::theta`: ...". It is an ordinary warning: `-D warnings` turns it into
//! an error, and `#[allow(deprecated)]` on the enclosing module silences it. The constants live in an
//! anonymous `const _: () = { ... };` block, so they add no name to the user's crate.

use crate::ast::{Expr, ExprKind, ModelDecl};
use proc_macro2::{Span, TokenStream};
use quote::{format_ident, quote};
use std::collections::HashSet;

/// One warning of a model that expands.
#[derive(Clone, Debug)]
pub struct Warning {
    /// Where the compiler points (the parameter's name).
    pub span: Span,
    /// The name of the deprecated constant (shown in the message after the model's name).
    pub item: String,
    /// The message.
    pub message: String,
}

/// Every name an expression mentions. Iterative.
fn names_in(e: &Expr, out: &mut HashSet<String>) {
    let mut stack = vec![e];
    while let Some(e) = stack.pop() {
        if let ExprKind::Name(id) = &e.kind {
            out.insert(id.to_string());
        }
        stack.extend(e.children());
    }
}

/// The names used anywhere in the model's expressions (α included: it may not name a parameter, but a use
/// there is reported as an error of its own, not as "unused").
fn used_names(decl: &ModelDecl) -> HashSet<String> {
    let mut used = HashSet::new();
    let mut exprs: Vec<&Expr> = Vec::new();
    if let Some((_, items)) = &decl.f {
        exprs.extend(items);
    }
    for (_, rows) in decl.g.iter().chain(&decl.cost) {
        exprs.extend(rows.iter().flat_map(|(_, row)| row));
    }
    for d in decl.barriers.iter().chain(&decl.lyapunov) {
        exprs.push(&d.expr);
        exprs.push(&d.alpha);
    }
    exprs.extend(decl.bounds.iter().map(|b| &b.expr));
    for e in exprs {
        names_in(e, &mut used);
    }
    used
}

/// The warnings of a lowered model: its unused parameters (see the [module documentation](self)).
pub fn warnings(decl: &ModelDecl) -> Vec<Warning> {
    let used = used_names(decl);
    let mut out = Vec::new();
    for p in &decl.params {
        let name = p.name.to_string();
        if name.starts_with('_') {
            continue;
        }
        if !used.contains(&name) {
            let rate = if p.rate.is_some() {
                " (with its rate)"
            } else {
                ""
            };
            out.push(Warning {
                span: p.name.span(),
                item: name.clone(),
                message: format!(
                    "the parameter `{name}`{rate} is declared but used nowhere (in no `f`, `g`, barrier, \
                     Lyapunov function or `bound`): use it, remove it, or name it `_{name}` to keep it \
                     unused"
                ),
            });
        }
    }
    out
}

/// The items that make the compiler print the warnings (empty when there are none).
pub fn tokens(model: &syn::Ident, warnings: &[Warning]) -> TokenStream {
    if warnings.is_empty() {
        return TokenStream::new();
    }
    let module = format_ident!("{}", model);
    let items = warnings.iter().map(|w| {
        let item = format_ident!("{}", w.item);
        let note = &w.message;
        quote! {
            #[deprecated(note = #note)]
            #[allow(non_upper_case_globals, dead_code)]
            pub const #item: () = ();
        }
    });
    let uses = warnings.iter().map(|w| {
        let item = format_ident!("{}", w.item, span = w.span);
        quote! { let _: () = #module::#item; }
    });
    quote! {
        const _: () = {
            #[allow(non_snake_case, dead_code)]
            mod #module {
                #(#items)*
            }
            #(#uses)*
        };
    }
}
