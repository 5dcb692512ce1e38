//! Emission: from a [`Plan`] to the Rust items of one model, one function per generated item.
//!
//! Nothing here fails or changes the expression graph: every decision and every node was made by
//! [`mod@crate::analyse`]. Each generated function is straight-line code over the nodes of the shared DAG
//! that its outputs reach (the private module `dag`); point functions use `f64`, enclosures use `Interval`
//! with outward rounding, at a measured state x (read as point intervals) or, in the state-box methods of the
//! private module `state_box`, over an interval box X of states. Generated code names runtime items only
//! through `::rcbf::__private`.
//!
//! The items, in the order they are emitted: the struct ([`struct_item`]) with its `Default` impl
//! ([`default_impl`]), the inherent impl with the dimensions, `DERIVATION` and the `bound` items
//! ([`inherent_impl`]), the hidden helper methods of the enclosure forms (a barrier's are generic over the
//! state's type, so that its rows at x and over X share them), and the `impl Model`. The first
//! three read only an [`Outline`] of the declaration, so that [`crate::fallback`] can emit them for a model
//! that was rejected.

mod dag;
mod forms;
mod state_box;

use crate::analyse::{BarrierPlan, FormSet, JointPlan, Plan};
use crate::ast::{ConstDecl, ModelDecl};
use dag::{f64_lit, usize_lit, Emitter, Mode, StateKind};
pub(crate) use forms::form_tokens;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use rcbf_symbolic::{AffineSplit, Id};

/// Every item generated for one model.
pub fn model(plan: &Plan) -> TokenStream {
    let decl = &plan.l.decl;
    let em = Emitter {
        g: &plan.l.sym.graph,
        decl,
        state: StateKind::Point,
    };
    let (bound_methods, bound_helpers) = bound_items(plan, &em);
    let derivation = crate::report::derivation_text(&plan.l, &plan.d);
    let outline = Outline::of(decl);
    let struct_item = struct_item(&outline);
    let default_impl = default_impl(&outline);
    let inherent_impl = inherent_impl(&outline, &derivation, bound_methods);
    let helpers_impl = helpers_impl(plan, &em, bound_helpers);
    let model_impl = model_impl(plan, &em);
    quote! {
        #struct_item
        #default_impl
        #inherent_impl
        #helpers_impl
        #model_impl
    }
}

/// `out[0] = o0; out[1] = o1; ...` for the given target slice.
fn writes(outs: &[TokenStream], target: TokenStream) -> TokenStream {
    let ws = outs.iter().enumerate().map(|(i, o)| {
        let i = usize_lit(i);
        quote!(#target[#i] = #o;)
    });
    quote!(#(#ws)*)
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

/// What the struct, its `Default` impl and the inherent impl are built from: the declaration's attributes,
/// visibility, name and constants, and its dimensions.
pub struct Outline<'a> {
    /// Outer attributes (doc comments).
    pub attrs: &'a [syn::Attribute],
    /// Visibility of the struct.
    pub vis: &'a syn::Visibility,
    /// The model's name.
    pub name: &'a syn::Ident,
    /// The constants: one field each.
    pub consts: &'a [ConstDecl],
    /// Numbers of states, inputs, parameters and barriers.
    pub dims: [usize; 4],
}

impl<'a> Outline<'a> {
    /// The outline of a parsed declaration.
    pub fn of(decl: &'a ModelDecl) -> Self {
        Outline {
            attrs: &decl.attrs,
            vis: &decl.vis,
            name: &decl.name,
            consts: &decl.consts,
            dims: [
                decl.states.len(),
                decl.inputs.len(),
                decl.params.len(),
                decl.barriers.len(),
            ],
        }
    }
}

/// The model's struct: the declared attributes and visibility, one public `f64` field per constant.
pub fn struct_item(o: &Outline<'_>) -> TokenStream {
    let (name, vis, attrs) = (o.name, o.vis, o.attrs);
    let const_fields = o.consts.iter().map(|c| {
        let cn = &c.name;
        let doc = format!("Constant `{}` (declared default {:?}).", cn, c.value);
        quote!(#[doc = #doc] pub #cn: f64,)
    });
    quote! {
        #(#attrs)*
        #[derive(Clone, Debug, PartialEq)]
        #vis struct #name {
            #(#const_fields)*
        }
    }
}

/// `Default`: every constant at its declared value.
pub fn default_impl(o: &Outline<'_>) -> TokenStream {
    let name = o.name;
    let const_defaults = o.consts.iter().map(|c| {
        let cn = &c.name;
        let v = f64_lit(c.value);
        quote!(#cn: #v,)
    });
    quote! {
        #[automatically_derived]
        impl ::core::default::Default for #name {
            fn default() -> Self {
                Self { #(#const_defaults)* }
            }
        }
    }
}

/// The inherent impl users see: the dimensions, `DERIVATION` (the text `derivation`) and the items of the
/// `bound` quantities.
pub fn inherent_impl(
    o: &Outline<'_>,
    derivation: &str,
    bound_methods: Vec<TokenStream>,
) -> TokenStream {
    let name = o.name;
    let [n_lit, m_lit, p_lit, nb_lit] = o.dims.map(usize_lit);
    let derivation = crate::report::multiline_str_lit(derivation);
    let deriv_doc = "What `rcbf_model!` derived for this model, in readable form.".to_string();
    // No `#[automatically_derived]` on inherent impls: rustc 1.95 accepts it there only with a warning that it
    // will become a hard error (it applies to trait impls).
    quote! {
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
    }
}

/// The documentation of a `bound` item's three items: the form constant, the point function and the
/// enclosure method.
pub(crate) fn bound_docs(name: &syn::Ident, form: &str) -> [String; 3] {
    let upper = name.to_string().to_uppercase();
    [
        format!("The enclosure form declared for `{name}`."),
        format!("The declared quantity `{name}` at (x, θ)."),
        format!(
            "An enclosure of `{name}` over the parameter box `theta` at the state `x`, by the given form (declared default: `{form}`; see [`Self::{upper}_FORM`]). Never inverted or NaN: an undefined quantity (outside the domain of ln, sqrt or a real power) or forms that disagree (a bug) are an error. An unbounded enclosure (a pole in the box) is a valid answer."
        ),
    ]
}

/// The items of the `bound` quantities (`NAME_FORM`, `NAME`, `NAME_enclosure` each), and the hidden helper
/// methods their enclosures use.
fn bound_items(plan: &Plan, em: &Emitter<'_>) -> (Vec<TokenStream>, Vec<TokenStream>) {
    let p = plan.l.decl.params.len();
    let mut methods = Vec::new();
    let mut helpers = Vec::new();
    for (bi, (b, fs)) in plan.l.decl.bounds.iter().zip(&plan.bounds).enumerate() {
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
        let form = plan.l.bounds[bi].1.form;
        let [doc3, doc1, doc2] = bound_docs(name, form);
        let form_const = format_ident!("{}_FORM", name.to_string().to_uppercase());
        let declared_form = form_tokens(form);
        methods.push(quote! {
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
    (methods, helpers)
}

/// The hidden helper methods of the enclosure forms: the barriers' (`__rcbf_b{i}_*`), then the `bound`
/// items' (`__rcbf_q{i}_*`).
fn helpers_impl(plan: &Plan, em: &Emitter<'_>, bound_helpers: Vec<TokenStream>) -> TokenStream {
    let name = &plan.l.decl.name;
    // A barrier's helpers serve `barrier_enclosure` and `barrier_row` (x: &[f64]) and `barrier_row_box`
    // (x: &[Interval]), so they are generic over the state's type; the `bound` items' take `&[f64]`.
    let generic = em.with_state(StateKind::Generic);
    let helpers = plan
        .barriers
        .iter()
        .enumerate()
        .map(|(i, bp)| generic.form_helpers(&format!("__rcbf_b{i}"), &bp.forms))
        .chain(
            plan.barriers
                .iter()
                .enumerate()
                .filter_map(|(i, bp)| match &bp.joint {
                    Some(JointPlan::Own(fs)) => {
                        Some(generic.form_helpers(&format!("__rcbf_j{i}"), fs))
                    }
                    _ => None,
                }),
        )
        .chain(bound_helpers);
    quote! {
        #[allow(unused_variables, unused_parens, unused_mut, clippy::all, clippy::pedantic, clippy::nursery)]
        impl #name {
            #(#helpers)*
        }
    }
}

/// `impl Model`.
fn model_impl(plan: &Plan, em: &Emitter<'_>) -> TokenStream {
    let name = &plan.l.decl.name;
    let describe = describe_methods(plan);
    let dynamics = dynamics_methods(plan, em);
    let barrier = barrier_fn(plan, em);
    let barrier_point = barrier_point_fn(plan, em);
    let barrier_method = barrier_method_fn(plan);
    let affine = affine_fns(plan, em);
    let barrier_bounding = barrier_bounding_fn(plan);
    let barrier_enclosure = barrier_enclosure_fn(plan, em);
    let barrier_row = barrier_row_fn(plan, em);
    let barrier_joint = barrier_joint_fn(plan, em);
    let lyapunov = lyapunov_fns(plan, em);
    let state_box = state_box::methods(plan, &em.with_state(StateKind::Box));
    quote! {
        #[automatically_derived]
        #[allow(unused_variables, unused_parens, clippy::all, clippy::pedantic, clippy::nursery)]
        impl ::rcbf::__private::Model for #name {
            #describe
            #dynamics
            #barrier
            #barrier_point
            #barrier_method
            #affine
            #barrier_bounding
            #barrier_enclosure
            #barrier_row
            #barrier_joint
            #state_box
            #lyapunov
        }
    }
}

/// The names, whether a Lyapunov function was declared, and the declared boxes.
fn describe_methods(plan: &Plan) -> TokenStream {
    let decl = &plan.l.decl;
    let name_str = decl.name.to_string();
    let (m_lit, p_lit) = (usize_lit(decl.inputs.len()), usize_lit(decl.params.len()));
    let state_names = names_array(decl.states.iter().map(|s| s.to_string()));
    let input_names = names_array(decl.inputs.iter().map(|s| s.name.to_string()));
    let param_names = names_array(decl.params.iter().map(|s| s.name.to_string()));
    let barrier_names = names_array(decl.barriers.iter().map(|s| s.name.to_string()));
    let has_lyap = plan.d.lyapunov.is_some();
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
    // The declared region, in state order (lowering checked one finite interval per state), rounded outward.
    let region = decl.regions.first().map(|r| {
        let n_lit = usize_lit(decl.states.len());
        let b = box_array(decl.states.iter().map(|s| {
            let e = r.entries.iter().find(|e| e.name == *s);
            e.map_or((f64::NEG_INFINITY, f64::INFINITY), |e| e.bounds.outer())
        }));
        quote!(const B: [::rcbf::__private::Interval; #n_lit] = #b; ::core::option::Option::Some(&B))
    });
    let region = region.unwrap_or_else(|| quote!(::core::option::Option::None));
    quote! {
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
        fn default_region(&self) -> ::core::option::Option<&'static [::rcbf::__private::Interval]> {
            #region
        }
    }
}

/// `f`, `g` and, if declared, the cost H(x) (the trait's default says "not declared").
fn dynamics_methods(plan: &Plan, em: &Emitter<'_>) -> TokenStream {
    let (f_stmts, f_outs) = em.block(&plan.d.f, Mode::Point);
    let f_writes = writes(&f_outs, quote!(__rcbf_out));
    let (g_stmts, g_outs) = em.block(&plan.d.g, Mode::Point);
    let g_writes = writes(&g_outs, quote!(__rcbf_out));
    let cost_fn = match &plan.l.cost {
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
    quote! {
        fn f(&self, __rcbf_x: &[f64], __rcbf_theta: &[f64], __rcbf_out: &mut [f64]) {
            #f_stmts #f_writes
        }
        fn g(&self, __rcbf_x: &[f64], __rcbf_theta: &[f64], __rcbf_out: &mut [f64]) {
            #g_stmts #g_writes
        }
        #cost_fn
    }
}

/// `barrier`: h_i(x, θ).
fn barrier_fn(plan: &Plan, em: &Emitter<'_>) -> TokenStream {
    let arms = plan.d.barriers.iter().enumerate().map(|(i, bd)| {
        let il = usize_lit(i);
        let (st, outs) = em.block(&[bd.h], Mode::Point);
        let h = &outs[0];
        quote!(#il => { #st #h })
    });
    quote! {
        fn barrier(&self, __rcbf_i: usize, __rcbf_x: &[f64], __rcbf_theta: &[f64]) -> f64 {
            match __rcbf_i {
                #(#arms)*
                _ => f64::NAN,
            }
        }
    }
}

/// The roots shared by a barrier's point values and natural enclosures: h, α(h), L_f h, L_f h + α(h), the rate
/// term, q, then L_g h (m) and ∂h/∂θ (p).
fn barrier_roots(bd: &rcbf_symbolic::DerivedBarrier, bp: &BarrierPlan) -> Vec<Id> {
    let mut roots = vec![
        bd.h,
        bd.alpha_h,
        bd.lf_h,
        bd.lf_h_alpha,
        bd.rate_term,
        bp.q(),
    ];
    roots.extend(&bd.lg_h);
    roots.extend(&bd.dh_dtheta);
    roots
}

/// `barrier_point`: the point values of the pieces of ḣ_i + α(h_i).
fn barrier_point_fn(plan: &Plan, em: &Emitter<'_>) -> TokenStream {
    let m = plan.l.decl.inputs.len();
    let arms = plan
        .d
        .barriers
        .iter()
        .zip(&plan.barriers)
        .enumerate()
        .map(|(i, (bd, bp))| {
            let il = usize_lit(i);
            let (st, outs) = em.block(&barrier_roots(bd, bp), Mode::Point);
            let (h, a, lf, joint, rt, q) =
                (&outs[0], &outs[1], &outs[2], &outs[3], &outs[4], &outs[5]);
            let lg_w = writes(&outs[6..6 + m], quote!(__rcbf_lg_h));
            let dh_w = writes(&outs[6 + m..], quote!(__rcbf_dh_dtheta));
            quote!(#il => {
                #st #lg_w #dh_w
                ::rcbf::__private::BarrierPoint { h: #h, alpha_h: #a, lf_h: #lf, lf_h_alpha: #joint, rate_term: #rt, q: #q }
            })
        });
    quote! {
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
                #(#arms)*
                _ => ::rcbf::__private::BarrierPoint {
                    h: f64::NAN, alpha_h: f64::NAN, lf_h: f64::NAN, lf_h_alpha: f64::NAN, rate_term: f64::NAN, q: f64::NAN,
                },
            }
        }
    }
}

/// `barrier_method`: as declared.
fn barrier_method_fn(plan: &Plan) -> TokenStream {
    let arms = plan.l.barrier_opts.iter().enumerate().map(|(i, o)| {
        let il = usize_lit(i);
        if o.affine {
            quote!(#il => ::rcbf::__private::BarrierMethod::Affine,)
        } else {
            quote!(#il => ::rcbf::__private::BarrierMethod::MixedMonotone,)
        }
    });
    quote! {
        fn barrier_method(&self, __rcbf_i: usize) -> ::rcbf::__private::BarrierMethod {
            match __rcbf_i {
                #(#arms)*
                _ => ::rcbf::__private::BarrierMethod::MixedMonotone,
            }
        }
    }
}

/// The body that writes an affine split's φ, ρ, τ (and ψ for a barrier) and returns `Some(σ)`, in `f64` or (for
/// the state-box method) in intervals.
fn split_code(em: &Emitter<'_>, sp: &AffineSplit, with_psi: bool, mode: Mode) -> TokenStream {
    let mut roots = vec![sp.sigma];
    roots.extend(&sp.phi);
    roots.extend(&sp.rho);
    roots.extend(&sp.tau);
    if with_psi {
        roots.extend(&sp.psi);
    }
    let (st, outs) = em.block(&roots, mode);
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
}

/// `barrier_affine` and `lyapunov_affine`: the splits (7) and (15) where `method = affine` asks for them.
fn affine_fns(plan: &Plan, em: &Emitter<'_>) -> TokenStream {
    let arms: Vec<TokenStream> = plan
        .barriers
        .iter()
        .enumerate()
        .filter_map(|(i, bp)| {
            let sp = bp.affine.as_ref()?;
            let il = usize_lit(i);
            let body = split_code(em, sp, true, Mode::Point);
            Some(quote!(#il => #body,))
        })
        .collect();
    let lyap_body = match &plan.lyapunov_affine {
        Some(sp) => split_code(em, sp, false, Mode::Point),
        None => quote!(None),
    };
    quote! {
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
                #(#arms)*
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
            #lyap_body
        }
    }
}

/// `barrier_bounding`: as declared.
fn barrier_bounding_fn(plan: &Plan) -> TokenStream {
    let arms = plan.l.barrier_opts.iter().enumerate().map(|(i, o)| {
        let il = usize_lit(i);
        let form = form_tokens(o.form);
        let joint = o.joint;
        quote!(#il => ::rcbf::__private::Bounding { form: #form, joint: #joint },)
    });
    quote! {
        fn barrier_bounding(&self, __rcbf_i: usize) -> ::rcbf::__private::Bounding {
            match __rcbf_i {
                #(#arms)*
                _ => ::rcbf::__private::Bounding::default(),
            }
        }
    }
}

/// The statements that tighten barrier `i`'s quantities over z = (θ, θ̇) by the requested bounding, leaving
/// them in `__rcbf_tight` (the natural enclosures of `forms.qs` must be bound already). Joint: q and L_g h
/// are tightened; separate: the two parts of q and L_g h.
fn barrier_enclose_call(em: &Emitter<'_>, i: usize, forms: &FormSet) -> TokenStream {
    let p = em.decl.params.len();
    let nat: Vec<TokenStream> = forms
        .qs
        .iter()
        .map(|&q| em.operand(q, Mode::Interval))
        .collect();
    let kinks = em.kink_flags(forms);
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
    em.enclose_call(&prefix, forms, z, quote!(__rcbf_bounding.form), only, nat)
}

/// `__rcbf_lg_h[k] = __rcbf_tight[3 + k];` for every input.
fn tight_lg_h(m: usize) -> TokenStream {
    let ws = (0..m).map(|k| {
        let (kk, src) = (usize_lit(k), usize_lit(3 + k));
        quote!(__rcbf_lg_h[#kk] = __rcbf_tight[#src];)
    });
    quote!(#(#ws)*)
}

/// `barrier_enclosure`: natural enclosures of the pieces, and q and L_g h by the requested bounding.
fn barrier_enclosure_fn(plan: &Plan, em: &Emitter<'_>) -> TokenStream {
    let (m, p) = (plan.l.decl.inputs.len(), plan.l.decl.params.len());
    let arms = plan
        .d
        .barriers
        .iter()
        .zip(&plan.barriers)
        .enumerate()
        .map(|(i, (bd, bp))| {
            let il = usize_lit(i);
            let fs = &bp.forms;
            let mut roots = barrier_roots(bd, bp);
            // The (possibly rewritten) quantities to tighten, and the nodes their kink tests read.
            roots.extend(&fs.qs);
            let (st, outs) = em.block(&roots, Mode::Interval);
            let (h, a, lf, joint, rt) = (&outs[0], &outs[1], &outs[2], &outs[3], &outs[4]);
            let dh_w = writes(&outs[6 + m..6 + m + p], quote!(__rcbf_dh_dtheta));
            let call = barrier_enclose_call(em, i, fs);
            let lg_w = tight_lg_h(m);
            quote!(#il => {
                #st #dh_w
                #call
                #lg_w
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
            })
        });
    quote! {
        fn barrier_enclosure(
            &self,
            __rcbf_i: usize,
            __rcbf_x: &[f64],
            ::rcbf::__private::ParamBoxes { theta: __rcbf_theta, theta_dot: __rcbf_theta_dot }: ::rcbf::__private::ParamBoxes<'_>,
            __rcbf_bounding: ::rcbf::__private::Bounding,
            __rcbf_lg_h: &mut [::rcbf::__private::Interval],
            __rcbf_dh_dtheta: &mut [::rcbf::__private::Interval],
        ) -> ::rcbf::__private::BarrierEnclosure {
            match __rcbf_i {
                #(#arms)*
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
    }
}

/// One arm of `barrier_row`: only the tightened quantities. Where no form can tighten them (all exact), only
/// the joint or only the separate quantities are computed.
fn barrier_row_arm(em: &Emitter<'_>, i: usize, fs: &FormSet) -> TokenStream {
    let il = usize_lit(i);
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
        return quote!(#il => {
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
        });
    }
    let (st_r, _) = em.block(&fs.qs, Mode::Interval);
    let call = barrier_enclose_call(em, i, fs);
    let lg_w = tight_lg_h(em.decl.inputs.len());
    quote!(#il => {
        #st_r
        #call
        #lg_w
        if __rcbf_bounding.joint {
            __rcbf_tight[0]
        } else {
            ::rcbf::__private::Interval::new(
                (__rcbf_tight[1].lo + __rcbf_tight[2].lo).next_down(),
                (__rcbf_tight[1].hi + __rcbf_tight[2].hi).next_up(),
            )
        }
    })
}

/// `barrier_row`: what the robust row (5) needs, q and L_g h by the requested bounding.
fn barrier_row_fn(plan: &Plan, em: &Emitter<'_>) -> TokenStream {
    let arms = plan
        .barriers
        .iter()
        .enumerate()
        .map(|(i, bp)| barrier_row_arm(em, i, &bp.forms));
    quote! {
        fn barrier_row(
            &self,
            __rcbf_i: usize,
            __rcbf_x: &[f64],
            ::rcbf::__private::ParamBoxes { theta: __rcbf_theta, theta_dot: __rcbf_theta_dot }: ::rcbf::__private::ParamBoxes<'_>,
            __rcbf_bounding: ::rcbf::__private::Bounding,
            __rcbf_lg_h: &mut [::rcbf::__private::Interval],
        ) -> ::rcbf::__private::Interval {
            match __rcbf_i {
                #(#arms)*
                _ => ::rcbf::__private::Interval::ENTIRE,
            }
        }
    }
}

/// One arm of `barrier_joint`: the singular places of q and of each L_g h entry tested over Z (on the natural
/// pass of the form set, skipped when there are none), then `joint::joint_columns` over the form set's
/// helpers.
fn barrier_joint_arm(em: &Emitter<'_>, i: usize, bp: &BarrierPlan) -> Option<TokenStream> {
    let m = em.decl.inputs.len();
    let (prefix, fs, idx): (String, &FormSet, Vec<usize>) = match bp.joint.as_ref()? {
        JointPlan::Forms => (
            format!("__rcbf_b{i}"),
            &bp.forms,
            std::iter::once(0).chain(3..3 + m).collect(),
        ),
        JointPlan::Own(fs) => (format!("__rcbf_j{i}"), fs, (0..=m).collect()),
    };
    let il = usize_lit(i);
    let p = em.decl.params.len();
    let kinks = em.kink_flags(fs);
    let used: Vec<TokenStream> = idx.iter().map(|&k| kinks[k].clone()).collect();
    let any_kink = idx.iter().any(|&k| !fs.kinks[k].is_empty());
    let (st_r, test) = if any_kink {
        let (st, _) = em.block(&fs.qs, Mode::Interval);
        (st, quote!(if #(#used)||* { return false; }))
    } else {
        (TokenStream::new(), TokenStream::new())
    };
    let (qn, cn) = (
        format_ident!("{}_q", prefix),
        format_ident!("{}_jcol", prefix),
    );
    let th = (0..p).map(|j| {
        let j = usize_lit(j);
        quote!(__rcbf_theta[#j])
    });
    let rt = (0..p).map(|j| {
        let j = usize_lit(j);
        quote!(__rcbf_theta_dot[#j])
    });
    let (dl, kl) = (usize_lit(fs.zvars.len()), usize_lit(fs.qs.len()));
    let idx_l = idx.iter().map(|&k| usize_lit(k));
    let iv = quote!(::rcbf::__private::Interval);
    Some(quote!(#il => {
        #st_r
        #test
        let __rcbf_zb: [#iv; #dl] = [#(#th,)* #(#rt),*];
        let (mut __rcbf_c, mut __rcbf_v) = ([#iv::ZERO; #dl], [#iv::ZERO; #kl]);
        ::rcbf::__private::joint::joint_columns(
            &__rcbf_zb,
            &[#(#idx_l),*],
            &mut __rcbf_c,
            &mut __rcbf_v,
            |__rcbf_b: &[#iv], __rcbf_o: &mut [#iv]| self.#qn(__rcbf_x, __rcbf_b, __rcbf_o),
            |__rcbf_b: &[#iv], __rcbf_j: usize, __rcbf_o: &mut [#iv]| self.#cn(__rcbf_x, __rcbf_b, __rcbf_j, __rcbf_o),
            __rcbf_center,
            __rcbf_cols,
        )
    }))
}

/// `barrier_joint`: the data of the joint bound for the barriers that have one (`false` for the others).
fn barrier_joint_fn(plan: &Plan, em: &Emitter<'_>) -> TokenStream {
    let arms: Vec<TokenStream> = plan
        .barriers
        .iter()
        .enumerate()
        .filter_map(|(i, bp)| barrier_joint_arm(em, i, bp))
        .collect();
    if arms.is_empty() {
        return TokenStream::new();
    }
    quote! {
        fn barrier_joint(
            &self,
            __rcbf_i: usize,
            __rcbf_x: &[f64],
            ::rcbf::__private::ParamBoxes { theta: __rcbf_theta, theta_dot: __rcbf_theta_dot }: ::rcbf::__private::ParamBoxes<'_>,
            __rcbf_center: &mut [::rcbf::__private::Interval],
            __rcbf_cols: &mut [::rcbf::__private::Interval],
        ) -> bool {
            match __rcbf_i {
                #(#arms)*
                _ => false,
            }
        }
    }
}

/// `lyapunov`, `lyapunov_point` and `lyapunov_enclosure` (`None` without a Lyapunov function).
fn lyapunov_fns(plan: &Plan, em: &Emitter<'_>) -> TokenStream {
    let (lyap_v, lyap_point, lyap_encl) = match &plan.d.lyapunov {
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
            let (st, outs) = em.block(&roots, Mode::Interval);
            let (v, a, lf, joint) = (&outs[0], &outs[1], &outs[2], &outs[3]);
            let lg_w = writes(&outs[4..], quote!(__rcbf_lg_v));
            let le = quote!({ #st #lg_w Some(::rcbf::__private::LyapunovEnclosure {
                v: #v, alpha_v: #a, lf_v: #lf, lf_v_alpha: #joint,
            }) });
            (lv, lp, le)
        }
    };
    quote! {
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
}
