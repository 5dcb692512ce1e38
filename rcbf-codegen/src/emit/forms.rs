//! The code that tightens enclosures: the per-quantity helper methods over a box z and the call of
//! `bounds::enclose` that combines them with the natural enclosures.

use super::dag::{usize_lit, Emitter, Mode, StateKind};
use crate::analyse::FormSet;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use rcbf_symbolic::{Id, VarKind};

/// Tokens for a `BoundForm` value named in a declaration.
pub(crate) fn form_tokens(name: &str) -> TokenStream {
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

    /// Inherent helper methods `{prefix}_q`, `{prefix}_jac`, `{prefix}_jcol` over a box z. With
    /// [`StateKind::Generic`] they are generic over the state's type (`f64` for the enclosures at a measured
    /// state, `Interval` for those over a state box), otherwise they take `&[f64]`.
    pub(super) fn form_helpers(&self, prefix: &str, fs: &FormSet) -> TokenStream {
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
        let (generics, x_ty) = if self.state == StateKind::Generic {
            (
                quote!(<S: ::rcbf::__private::bounds::StateValue>),
                quote!(S),
            )
        } else {
            (TokenStream::new(), quote!(f64))
        };
        quote! {
            #[doc(hidden)]
            #[inline]
            fn #qn #generics(&self, __rcbf_x: &[#x_ty], __rcbf_z: &[::rcbf::__private::Interval], __rcbf_out: &mut [::rcbf::__private::Interval]) {
                #pre #st #(#w_q)*
            }
            #[doc(hidden)]
            #[inline]
            fn #jn #generics(&self, __rcbf_x: &[#x_ty], __rcbf_z: &[::rcbf::__private::Interval], __rcbf_out: &mut [::rcbf::__private::Interval]) {
                #pre #st_j #(#w_j)*
            }
            #[doc(hidden)]
            #[inline]
            fn #cn #generics(&self, __rcbf_x: &[#x_ty], __rcbf_z: &[::rcbf::__private::Interval], __rcbf_j: usize, __rcbf_out: &mut [::rcbf::__private::Interval]) {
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
    pub(super) fn kink_flags(&self, fs: &FormSet) -> Vec<TokenStream> {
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

    /// The statements that run `bounds::enclose` (in rcbf-runtime) on a form set, given the natural values `nat`, the z box
    /// expression `z`, the form and the extra natural-only flags; leaves the result in `__rcbf_tight`.
    pub(super) fn enclose_call(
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
                    ::rcbf::__private::bounds::NaturalPass {
                        natural: &__rcbf_nat,
                        natural_only: &__rcbf_only,
                        jac: &__rcbf_jacv,
                    },
                    ::rcbf::__private::bounds::Evaluators {
                        eval: |__rcbf_b: &[#iv], __rcbf_o: &mut [#iv]| self.#qn(__rcbf_x, __rcbf_b, __rcbf_o),
                        jcol: |__rcbf_b: &[#iv], __rcbf_j: usize, __rcbf_o: &mut [#iv]| self.#cn(__rcbf_x, __rcbf_b, __rcbf_j, __rcbf_o),
                    },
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
