//! The state-box methods of `impl Model`: `f`, `g`, h, the robust row and the affine split with the state an
//! interval box X (`has_state_box`, `f_box`, `g_box`, `barrier_box`, `barrier_row_box`,
//! `barrier_affine_box`), for the verifier and for the sampled-data rows.
//!
//! Each is the point-state method's interval code with the emitter's state read as a box
//! ([`StateKind::Box`]): the natural enclosures are then over X × Θ (× Θ_d), and `barrier_row_box` runs the
//! same natural pass, kink tests and `bounds::enclose` call as `barrier_row`, with the same generic helpers
//! monomorphised for `Interval`. Why the Jacobian-based forms in (θ, θ̇) stay valid with x an interval is in
//! the runtime's `bounds` module docs ("Over a state box").

use super::dag::{usize_lit, Emitter, Mode, StateKind};
use super::{barrier_row_arm, split_code, writes};
use crate::analyse::Plan;
use proc_macro2::TokenStream;
use quote::quote;

/// The six state-box methods; `em` reads the state as a box.
pub(super) fn methods(plan: &Plan, em: &Emitter<'_>) -> TokenStream {
    debug_assert!(em.state == StateKind::Box);
    let iv = quote!(::rcbf::__private::Interval);
    let (f_st, f_outs) = em.block(&plan.d.f, Mode::Interval);
    let f_w = writes(&f_outs, quote!(__rcbf_out));
    let (g_st, g_outs) = em.block(&plan.d.g, Mode::Interval);
    let g_w = writes(&g_outs, quote!(__rcbf_out));
    let h_arms = plan.d.barriers.iter().enumerate().map(|(i, bd)| {
        let il = usize_lit(i);
        let (st, outs) = em.block(&[bd.h], Mode::Interval);
        let h = &outs[0];
        quote!(#il => { #st #h })
    });
    let row_arms = plan
        .barriers
        .iter()
        .enumerate()
        .map(|(i, bp)| barrier_row_arm(em, i, &bp.forms));
    let affine_arms: Vec<TokenStream> = plan
        .barriers
        .iter()
        .enumerate()
        .filter_map(|(i, bp)| {
            let sp = bp.affine.as_ref()?;
            let il = usize_lit(i);
            let body = split_code(em, sp, true, Mode::Interval);
            Some(quote!(#il => #body,))
        })
        .collect();
    quote! {
        fn has_state_box(&self) -> bool { true }
        fn f_box(&self, __rcbf_x: &[#iv], __rcbf_theta: &[#iv], __rcbf_out: &mut [#iv]) {
            #f_st #f_w
        }
        fn g_box(&self, __rcbf_x: &[#iv], __rcbf_theta: &[#iv], __rcbf_out: &mut [#iv]) {
            #g_st #g_w
        }
        fn barrier_box(&self, __rcbf_i: usize, __rcbf_x: &[#iv], __rcbf_theta: &[#iv]) -> #iv {
            match __rcbf_i {
                #(#h_arms)*
                _ => #iv::ENTIRE,
            }
        }
        fn barrier_row_box(
            &self,
            __rcbf_i: usize,
            __rcbf_x: &[#iv],
            ::rcbf::__private::ParamBoxes { theta: __rcbf_theta, theta_dot: __rcbf_theta_dot }: ::rcbf::__private::ParamBoxes<'_>,
            __rcbf_bounding: ::rcbf::__private::Bounding,
            __rcbf_lg_h: &mut [#iv],
        ) -> #iv {
            match __rcbf_i {
                #(#row_arms)*
                _ => #iv::ENTIRE,
            }
        }
        fn barrier_affine_box(
            &self,
            __rcbf_i: usize,
            __rcbf_x: &[#iv],
            __rcbf_phi: &mut [#iv],
            __rcbf_rho: &mut [#iv],
            __rcbf_psi: &mut [#iv],
            __rcbf_tau: &mut [#iv],
        ) -> Option<#iv> {
            match __rcbf_i {
                #(#affine_arms)*
                _ => None,
            }
        }
    }
}
