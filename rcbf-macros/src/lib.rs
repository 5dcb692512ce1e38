//! The `rcbf_model!` procedural macro. All logic lives in `rcbf-codegen`; see the `rcbf` crate for docs.

/// Declare an uncertain control-affine model; see the `rcbf` crate documentation for the language.
#[proc_macro]
pub fn rcbf_model(input: proc_macro::TokenStream) -> proc_macro::TokenStream {
    rcbf_codegen::expand(input.into()).into()
}
