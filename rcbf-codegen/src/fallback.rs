//! The stub emitted for a rejected model, next to its `compile_error!`s.
//!
//! Without it, a declaration error would leave the model undefined, and every line of user code that names it
//! (`SafetyFilter::new(MyModel::default())`, `MyModel::DERIVATION`, a `bound` item's method) would add an
//! error of its own that hides the real one. The stub defines what the real expansion defines, as far as the
//! declaration could be read:
//!
//! - the struct with the declared attributes, visibility and name, its derives (`Clone`, `Debug`,
//!   `PartialEq`), one `f64` field per constant, and `Default`;
//! - the inherent items: `N_STATE`, `N_INPUT`, `N_PARAM`, `N_BARRIER` (the numbers declared), `DERIVATION`
//!   (a text saying that the declaration was rejected), and for each `bound` item its `NAME_FORM` constant,
//!   `NAME` and `NAME_enclosure` with the real signatures;
//! - an `impl Model` with every required method.
//!
//! Every method of the stub panics with a message naming the model, and none of them can run: the stub is only
//! ever emitted together with a `compile_error!`, so a crate that contains it does not compile.
//!
//! The stub is read from the parsed declaration when the model was rejected by lowering or analysis. When the
//! declaration did not parse, a lenient scan of the tokens ([`scan`]) finds each `model Name { ... }` and,
//! in its body, the names and numbers of the items (it reads every item, not only those before the parse
//! error). A model whose name could not be read gets no stub. Names that would collide in the stub (a
//! constant declared twice, two `bound` items with the same generated names) are emitted once, so the stub
//! itself adds no error.

use crate::ast::{ConstDecl, ModelDecl, SpanRange};
use crate::emit::{self, Outline};
use crate::lower::FORMS;
use proc_macro2::{Delimiter, TokenStream, TokenTree};
use quote::{format_ident, quote};
use std::collections::BTreeSet;
use syn::{Attribute, Ident, Visibility};

/// What a stub is built from: the parts of one declaration that could be read.
pub struct Skeleton {
    /// Outer attributes.
    pub attrs: Vec<Attribute>,
    /// Visibility of the struct.
    pub vis: Visibility,
    /// The model's name.
    pub name: Ident,
    /// The constants, each name once.
    pub consts: Vec<ConstDecl>,
    /// Numbers of states, inputs, parameters and barriers.
    pub dims: [usize; 4],
    /// The `bound` items: name and declared form (one of [`FORMS`]), each name once.
    pub bounds: Vec<(Ident, &'static str)>,
}

/// The declared form of a `bound` item's options (`default` when absent or unknown).
fn declared_form<'a>(options: impl Iterator<Item = (&'a Ident, &'a Ident)>) -> &'static str {
    let mut form = "default";
    for (key, value) in options {
        if key == "bound" {
            if let Some(f) = FORMS.iter().find(|f| value == *f) {
                form = f;
            }
        }
    }
    form
}

impl Skeleton {
    /// The skeleton of a parsed declaration (which lowering or analysis rejected).
    pub fn of(decl: &ModelDecl) -> Skeleton {
        let mut s = Skeleton {
            attrs: decl.attrs.clone(),
            vis: decl.vis.clone(),
            name: decl.name.clone(),
            consts: Vec::new(),
            dims: Outline::of(decl).dims,
            bounds: Vec::new(),
        };
        for c in &decl.consts {
            s.push_const(c.clone());
        }
        for b in &decl.bounds {
            let form = declared_form(b.options.iter().map(|o| (&o.key, &o.value)));
            s.push_bound(b.name.clone(), form);
        }
        s
    }

    fn push_const(&mut self, c: ConstDecl) {
        if !self.consts.iter().any(|d| d.name == c.name) {
            self.consts.push(c);
        }
    }

    /// Add a `bound` item unless one of its three generated names is taken (or it cannot form them).
    fn push_bound(&mut self, name: Ident, form: &'static str) {
        let s = name.to_string();
        if s.starts_with("r#") {
            return;
        }
        let mut taken: BTreeSet<String> =
            ["N_STATE", "N_INPUT", "N_PARAM", "N_BARRIER", "DERIVATION"]
                .map(String::from)
                .into();
        for (b, _) in &self.bounds {
            taken.extend(generated_names(&b.to_string()));
        }
        if generated_names(&s).iter().all(|n| !taken.contains(n)) {
            self.bounds.push((name, form));
        }
    }
}

/// The names a `bound` item `s` defines: `s`, `s_enclosure`, `S_FORM`.
fn generated_names(s: &str) -> [String; 3] {
    [
        s.to_string(),
        format!("{s}_enclosure"),
        format!("{}_FORM", s.to_uppercase()),
    ]
}

/// The stub of a rejected model (see the [module documentation](self)).
pub fn stub(s: &Skeleton) -> TokenStream {
    let outline = Outline {
        attrs: &s.attrs,
        vis: &s.vis,
        name: &s.name,
        consts: &s.consts,
        dims: s.dims,
    };
    let msg = format!(
        "rcbf_model! rejected the declaration of `{}`: this stub stands in for it only so that its error is \
         reported alone, and never runs",
        s.name
    );
    let never = quote!(::core::panic!("{}", #msg));
    let bound_methods = s
        .bounds
        .iter()
        .map(|(name, form)| {
            let enc = format_ident!("{}_enclosure", name);
            let form_const = format_ident!("{}_FORM", name.to_string().to_uppercase());
            let [doc3, doc1, doc2] = emit::bound_docs(name, form);
            let declared_form = emit::form_tokens(form);
            quote! {
                #[doc = #doc3]
                #[allow(non_upper_case_globals)]
                pub const #form_const: ::rcbf::__private::BoundForm = #declared_form;
                #[doc = #doc1]
                pub fn #name(&self, _: &[f64], _: &[f64]) -> f64 {
                    #never
                }
                #[doc = #doc2]
                pub fn #enc(&self, _: &[f64], _: &[::rcbf::__private::Interval], _: ::rcbf::__private::BoundForm) -> ::core::result::Result<::rcbf::__private::Interval, ::rcbf::__private::EnclosureError> {
                    #never
                }
            }
        })
        .collect();
    let derivation = format!(
        "model {}: not derived, the declaration was rejected (see the compile error)\n",
        s.name
    );
    let struct_item = emit::struct_item(&outline);
    let default_impl = emit::default_impl(&outline);
    let inherent_impl = emit::inherent_impl(&outline, &derivation, bound_methods);
    let name = &s.name;
    let iv = quote!(::rcbf::__private::Interval);
    quote! {
        #struct_item
        #default_impl
        #inherent_impl

        #[automatically_derived]
        impl ::rcbf::__private::Model for #name {
            fn name(&self) -> &'static str { #never }
            fn state_names(&self) -> &'static [&'static str] { #never }
            fn input_names(&self) -> &'static [&'static str] { #never }
            fn param_names(&self) -> &'static [&'static str] { #never }
            fn barrier_names(&self) -> &'static [&'static str] { #never }
            fn has_lyapunov(&self) -> bool { #never }
            fn default_input_box(&self) -> &'static [#iv] { #never }
            fn default_param_box(&self) -> &'static [#iv] { #never }
            fn default_rate_box(&self) -> &'static [#iv] { #never }
            fn f(&self, _: &[f64], _: &[f64], _: &mut [f64]) { #never }
            fn g(&self, _: &[f64], _: &[f64], _: &mut [f64]) { #never }
            fn barrier(&self, _: usize, _: &[f64], _: &[f64]) -> f64 { #never }
            fn barrier_point(
                &self, _: usize, _: &[f64], _: &[f64], _: &[f64], _: &mut [f64], _: &mut [f64],
            ) -> ::rcbf::__private::BarrierPoint { #never }
            fn barrier_method(&self, _: usize) -> ::rcbf::__private::BarrierMethod { #never }
            fn barrier_affine(
                &self, _: usize, _: &[f64], _: &mut [f64], _: &mut [f64], _: &mut [f64], _: &mut [f64],
            ) -> Option<f64> { #never }
            fn lyapunov_affine(
                &self, _: &[f64], _: &mut [f64], _: &mut [f64], _: &mut [f64],
            ) -> Option<f64> { #never }
            fn barrier_bounding(&self, _: usize) -> ::rcbf::__private::Bounding { #never }
            fn barrier_enclosure(
                &self, _: usize, _: &[f64], _: ::rcbf::__private::ParamBoxes<'_>, _: ::rcbf::__private::Bounding,
                _: &mut [#iv], _: &mut [#iv],
            ) -> ::rcbf::__private::BarrierEnclosure { #never }
            fn barrier_row(
                &self, _: usize, _: &[f64], _: ::rcbf::__private::ParamBoxes<'_>, _: ::rcbf::__private::Bounding,
                _: &mut [#iv],
            ) -> #iv { #never }
            fn lyapunov(&self, _: &[f64], _: &[f64]) -> Option<f64> { #never }
            fn lyapunov_point(
                &self, _: &[f64], _: &[f64], _: &mut [f64],
            ) -> Option<::rcbf::__private::LyapunovPoint> { #never }
            fn lyapunov_enclosure(
                &self, _: &[f64], _: &[#iv], _: &mut [#iv],
            ) -> Option<::rcbf::__private::LyapunovEnclosure> { #never }
        }
    }
}

/// The skeletons of the models in an invocation body that did not parse: each `model Name { ... }` at the top
/// level whose name is an identifier, with the attributes and visibility before it (`pub` if they cannot be
/// read) and what its body declares. Lenient: it reads what it can and ignores the rest.
pub fn scan(input: &TokenStream) -> Vec<Skeleton> {
    let tokens: Vec<TokenTree> = input.clone().into_iter().collect();
    let mut out = Vec::new();
    let mut start = 0;
    let mut i = 0;
    while i + 2 < tokens.len() {
        let (TokenTree::Ident(kw), TokenTree::Ident(name), TokenTree::Group(body)) =
            (&tokens[i], &tokens[i + 1], &tokens[i + 2])
        else {
            i += 1;
            continue;
        };
        if kw != "model" || body.delimiter() != Delimiter::Brace {
            i += 1;
            continue;
        }
        if let Some(name) = ident(&TokenTree::Ident(name.clone())) {
            let prefix: TokenStream = tokens[start..i].iter().cloned().collect();
            let (attrs, vis) = syn::parse::Parser::parse2(
                |input: syn::parse::ParseStream<'_>| {
                    let attrs = input.call(Attribute::parse_outer)?;
                    let vis: Visibility = input.parse()?;
                    Ok((attrs, vis))
                },
                prefix,
            )
            .unwrap_or_else(|_| (Vec::new(), syn::parse_quote!(pub)));
            let mut s = Skeleton {
                attrs,
                vis,
                name,
                consts: Vec::new(),
                dims: [0; 4],
                bounds: Vec::new(),
            };
            scan_body(body.stream(), &mut s);
            out.push(s);
        }
        i += 3;
        start = i;
    }
    out
}

/// A token that is an identifier that can name an item (not a keyword).
fn ident(t: &TokenTree) -> Option<Ident> {
    match t {
        TokenTree::Ident(_) => syn::parse2::<Ident>(t.clone().into()).ok(),
        _ => None,
    }
}

fn is_punct(t: &TokenTree, c: char) -> bool {
    matches!(t, TokenTree::Punct(p) if p.as_char() == c)
}

/// Split at the top-level `c` punctuation tokens (groups are single tokens, so their contents stay whole).
fn split(tokens: &[TokenTree], c: char) -> Vec<&[TokenTree]> {
    tokens.split(|t| is_punct(t, c)).collect()
}

/// Record what the items of a model's body declare.
fn scan_body(body: TokenStream, s: &mut Skeleton) {
    let tokens: Vec<TokenTree> = body.into_iter().collect();
    for item in split(&tokens, ';') {
        let Some((TokenTree::Ident(kw), rest)) = item.split_first() else {
            continue;
        };
        let entries = split(rest, ',');
        let named = |e: &[TokenTree]| e.first().and_then(ident).is_some();
        // `, rate in [lo, hi]` belongs to the parameter before it.
        let rate = |e: &[TokenTree]| matches!(e, [TokenTree::Ident(r), TokenTree::Ident(i), ..] if r == "rate" && i == "in");
        match kw.to_string().as_str() {
            "state" => s.dims[0] += entries.iter().filter(|e| named(e)).count(),
            "input" => s.dims[1] += entries.iter().filter(|e| named(e)).count(),
            "param" => s.dims[2] += entries.iter().filter(|e| named(e) && !rate(e)).count(),
            "barrier" => s.dims[3] += 1,
            "const" => {
                for e in entries {
                    if let Some(name) = e.first().and_then(ident) {
                        let value = e.get(1..).map_or(0.0, const_value);
                        s.push_const(ConstDecl {
                            span: SpanRange::single(name.span()),
                            name,
                            value,
                        });
                    }
                }
            }
            "bound" => {
                if let Some(name) = rest.first().and_then(ident) {
                    let options = entries.iter().skip(1).filter_map(|e| match e {
                        [TokenTree::Ident(k), eq, TokenTree::Ident(v)] if is_punct(eq, '=') => {
                            Some((k, v))
                        }
                        _ => None,
                    });
                    let form = declared_form(options);
                    s.push_bound(name, form);
                }
            }
            _ => {}
        }
    }
}

/// The value after a constant's name: `= 1.5` or `= -2` (0 if it cannot be read; the stub never runs).
fn const_value(tokens: &[TokenTree]) -> f64 {
    let (neg, lit) = match tokens {
        [eq, TokenTree::Literal(l)] if is_punct(eq, '=') => (false, l),
        [eq, minus, TokenTree::Literal(l)] if is_punct(eq, '=') && is_punct(minus, '-') => {
            (true, l)
        }
        _ => return 0.0,
    };
    let digits = match syn::Lit::new(lit.clone()) {
        syn::Lit::Float(f) => f.base10_digits().to_string(),
        syn::Lit::Int(i) => i.base10_digits().to_string(),
        _ => return 0.0,
    };
    let v: f64 = digits.parse().unwrap_or(0.0);
    if neg {
        -v
    } else {
        v
    }
}
