//! Parser and code generator behind `rcbf_model!`.
//!
//! This crate is an implementation detail of `rcbf` and is exempt from semantic versioning. It is a normal
//! library (not a proc-macro crate) so that it can be unit-tested and reused by the `rcbf` command-line tool.
//! Pipeline: tokens → [`parse`] (spanned [`ast`]) → [`lower`] (validation, symbolic model) →
//! [`mod@analyse`] (`rcbf_symbolic::derive`, the checks and affine splits that can still reject the model → a
//! [`analyse::Plan`]) → [`emit`] (Rust tokens); [`report`] writes the derivation texts, and [`fallback`] the
//! stub of a rejected model.

pub mod analyse;
pub mod ast;
pub mod emit;
pub mod fallback;
pub mod lower;
pub mod parse;
pub mod report;
pub mod suggest;
pub mod unused;

use proc_macro2::TokenStream;
use std::fmt;

/// Expand the body of one `rcbf_model!` invocation. Never fails: errors become `compile_error!` tokens,
/// spanned at the offending part of the declaration, and a panic becomes an "internal error" message.
///
/// Next to the errors, each rejected model whose name could be read gets a stub ([`fallback`]), so that user
/// code naming it reports nothing but the declaration's own errors; the models of the invocation that were
/// not rejected are expanded as usual.
pub fn expand(input: TokenStream) -> TokenStream {
    guarded(|| {
        let mut out = TokenStream::new();
        match expand_models(input.clone()) {
            Ok(x) => {
                out.extend(x.code);
                if let Some(e) = x.errors {
                    out.extend(e.to_compile_error());
                }
                out.extend(x.rejected.iter().map(fallback::stub));
            }
            Err(e) => {
                out.extend(e.to_compile_error());
                out.extend(fallback::scan(&input).iter().map(fallback::stub));
            }
        }
        Ok(out)
    })
}

/// Run an expansion, turning its error into `compile_error!` tokens and a panic into one
/// "internal error in rcbf_model! (please report)" error. (Public so that the panic handling can be tested
/// without a panicking input.)
#[doc(hidden)]
pub fn guarded(f: impl FnOnce() -> syn::Result<TokenStream>) -> TokenStream {
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    match result {
        Ok(Ok(ts)) => ts,
        Ok(Err(e)) => e.to_compile_error(),
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            let msg = format!("internal error in rcbf_model! (please report): {msg}");
            quote::quote!(::core::compile_error!(#msg);)
        }
    }
}

/// Expand, returning the error instead of `compile_error!` tokens (and no stub).
pub fn try_expand(input: TokenStream) -> syn::Result<TokenStream> {
    let x = expand_models(input)?;
    match x.errors {
        Some(e) => Err(e),
        None => Ok(x.code),
    }
}

/// The models of a parsed invocation, each expanded or rejected.
struct Expansion {
    /// The items of the models that expanded.
    code: TokenStream,
    /// The errors of the others, combined in declaration order.
    errors: Option<syn::Error>,
    /// What the stubs of the rejected models are built from.
    rejected: Vec<fallback::Skeleton>,
}

/// Parse an invocation body (the parse error, if any, is the only error), then lower and generate each model.
fn expand_models(input: TokenStream) -> syn::Result<Expansion> {
    let models = parse_models(input)?;
    let mut x = Expansion {
        code: TokenStream::new(),
        errors: None,
        rejected: Vec::new(),
    };
    for decl in models.0 {
        let skeleton = fallback::Skeleton::of(&decl);
        match lower::lower(decl).and_then(generate) {
            Ok(ts) => x.code.extend(ts),
            Err(e) => {
                match &mut x.errors {
                    Some(x) => x.combine(e),
                    None => x.errors = Some(e),
                }
                x.rejected.push(skeleton);
            }
        }
    }
    Ok(x)
}

/// Generate the items of one lowered model: analyse it, then emit the plan.
pub fn generate(l: lower::Lowered) -> syn::Result<TokenStream> {
    let warnings = unused::tokens(&l.decl.name, &l.warnings);
    let mut out = emit::model(&analyse::plan(l)?);
    out.extend(warnings);
    Ok(out)
}

/// Parse an invocation body, first rejecting nesting deeper than [`parse::MAX_NESTING`] (`syn` recurses on the
/// nesting of groups).
fn parse_models(input: TokenStream) -> syn::Result<parse::Models> {
    parse::check_nesting(&input)?;
    syn::parse2(input)
}

/// Every message of a (combined) error, one per line (`syn::Error`'s `Display` shows only the first).
fn messages(e: syn::Error) -> String {
    e.into_iter()
        .map(|e| e.to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

/// Expand the body of an `rcbf_model!` invocation given as source text, and pretty-print the result.
pub fn expand_to_string(src: &str) -> Result<String, String> {
    let ts: TokenStream = src.parse().map_err(|e| format!("{e}"))?;
    let out = try_expand(ts).map_err(messages)?;
    let file: syn::File = syn::parse2(out).map_err(|e| format!("internal error: {e}"))?;
    Ok(prettyplease::unparse(&file))
}

/// The derivation report (`DERIVATION`) of each model in the source text of an `rcbf_model!` body.
pub fn derivations(src: &str) -> Result<Vec<String>, String> {
    let ts: TokenStream = src.parse().map_err(|e| format!("{e}"))?;
    Ok(analyse(ts)?
        .iter()
        .map(|(l, d)| report::derivation_text(l, d))
        .collect())
}

/// The full derivation report of each model in the source text of an `rcbf_model!` body (what `rcbf derive`
/// prints; see [`report::derivation_report`]): readable text, or LaTeX with `latex`.
pub fn derivation_reports(src: &str, latex: bool) -> Result<Vec<String>, String> {
    let ts: TokenStream = src.parse().map_err(|e| format!("{e}"))?;
    let mut out = Vec::new();
    for (mut l, d) in analyse(ts)? {
        out.push(report::derivation_report(&mut l, &d, latex).map_err(messages)?);
    }
    Ok(out)
}

/// The bodies of the `rcbf_model!` invocations at item level in a Rust source file (in any module).
pub fn find_invocations(file_src: &str) -> Result<Vec<TokenStream>, String> {
    let file = syn::parse_file(file_src).map_err(|e| format!("cannot parse the file: {e}"))?;
    let mut out = Vec::new();
    collect_invocations(&file.items, &mut out);
    Ok(out)
}

/// The bodies of the `rcbf_model!` invocations among `items` and in their inline modules, in file order.
fn collect_invocations(items: &[syn::Item], out: &mut Vec<TokenStream>) {
    for item in items {
        match item {
            syn::Item::Macro(m)
                if m.mac
                    .path
                    .segments
                    .last()
                    .is_some_and(|s| s.ident == "rcbf_model") =>
            {
                out.push(m.mac.tokens.clone());
            }
            syn::Item::Mod(m) => {
                if let Some((_, items)) = &m.content {
                    collect_invocations(items, out);
                }
            }
            _ => {}
        }
    }
}

/// Names of the models declared in an invocation body.
pub fn model_names(body: &TokenStream) -> Result<Vec<String>, String> {
    let models = parse_models(body.clone()).map_err(|e| e.to_string())?;
    Ok(models.0.iter().map(|m| m.name.to_string()).collect())
}

/// Lower and derive every model of an invocation body: the symbolic model and its derived quantities, exactly
/// as code generation sees them (used by the differential tests and by tools).
pub fn analyse(body: TokenStream) -> Result<Vec<(lower::Lowered, rcbf_symbolic::Derived)>, String> {
    let models = parse_models(body).map_err(messages)?;
    let mut out = Vec::new();
    for decl in models.0 {
        let mut l = lower::lower(decl).map_err(messages)?;
        let d = rcbf_symbolic::derive(&mut l.sym, rcbf_symbolic::Limits::default());
        out.push((l, d));
    }
    Ok(out)
}

/// One message of the code generator or of the Rust parser, with where it points in the source text.
///
/// `line` is 1-based and `column` is 1-based in characters (as compilers print them), both counted in the text
/// that was given to [`plan_named`]; `0:0` where the message has no position (an internal error).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    /// The message, as the compiler would print it for `rcbf_model!`.
    pub message: String,
    /// Line of the first token the message points at.
    pub line: usize,
    /// Column of that token.
    pub column: usize,
}

impl Diagnostic {
    fn of(e: &syn::Error) -> Diagnostic {
        let at = e.span().start();
        Diagnostic {
            message: e.to_string(),
            line: at.line,
            column: at.column + 1,
        }
    }

    /// Every message of a (combined) error, in order.
    fn all(e: syn::Error) -> Vec<Diagnostic> {
        e.into_iter().map(|e| Diagnostic::of(&e)).collect()
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.line, self.column, self.message)
    }
}

/// The diagnostics one per line.
struct Lines<'a>(&'a [Diagnostic]);

impl fmt::Display for Lines<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for d in self.0 {
            write!(f, "\n  {d}")?;
        }
        Ok(())
    }
}

/// Why [`plan_named`] could not give the plan of a model.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// The text is not a Rust source file.
    #[error("the file is not valid Rust: {0}")]
    File(Diagnostic),
    /// The file has no `rcbf_model!` invocation that declares the model. `unreadable` holds the parse errors
    /// of the invocations whose models could not be read (the model may be declared in one of them).
    #[error(
        "no model `{name}` in the file (declared: {}){}",
        if declared.is_empty() { "none".to_string() } else { declared.join(", ") },
        Lines(unreadable)
    )]
    UnknownModel {
        /// The name asked for.
        name: String,
        /// The models the readable invocations declare, in file order.
        declared: Vec<String>,
        /// The first error of each invocation that does not parse.
        unreadable: Vec<Diagnostic>,
    },
    /// `rcbf_model!` rejects the declaration: every message the compiler would print, in order.
    #[error("`{name}` is rejected by rcbf_model!:{}", Lines(diagnostics))]
    Rejected {
        /// The model's name.
        name: String,
        /// The compiler's messages.
        diagnostics: Vec<Diagnostic>,
    },
    /// The code generator panicked (a bug: the macro reports it as "internal error in rcbf_model!").
    #[error("internal error in rcbf_model! (please report) while analysing `{name}`: {message}")]
    Internal {
        /// The model's name.
        name: String,
        /// The panic's message.
        message: String,
    },
}

/// The [`analyse::Plan`] of the model `name` declared in the Rust source text `file_src` (in any
/// `rcbf_model!` invocation at item level, in any module), exactly as `rcbf_model!` would plan it: what a
/// tool needs to evaluate a model that was never compiled.
///
/// Only the invocation that declares `name` is parsed in full, and only that model is lowered and analysed.
/// Errors carry the compiler's messages with their line and column in `file_src`.
pub fn plan_named(file_src: &str, name: &str) -> Result<analyse::Plan, SourceError> {
    let file = syn::parse_file(file_src).map_err(|e| SourceError::File(Diagnostic::of(&e)))?;
    let mut bodies = Vec::new();
    collect_invocations(&file.items, &mut bodies);
    let (mut declared, mut unreadable) = (Vec::new(), Vec::new());
    for body in bodies {
        let models = match parse_models(body) {
            Ok(m) => m,
            Err(e) => {
                unreadable.push(Diagnostic::of(&e));
                continue;
            }
        };
        for decl in models.0 {
            if decl.name != name {
                declared.push(decl.name.to_string());
                continue;
            }
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                lower::lower(decl).and_then(analyse::plan)
            }));
            return match result {
                Ok(Ok(plan)) => Ok(plan),
                Ok(Err(e)) => Err(SourceError::Rejected {
                    name: name.to_string(),
                    diagnostics: Diagnostic::all(e),
                }),
                Err(payload) => Err(SourceError::Internal {
                    name: name.to_string(),
                    message: payload
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| payload.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "unknown panic".to_string()),
                }),
            };
        }
    }
    Err(SourceError::UnknownModel {
        name: name.to_string(),
        declared,
        unreadable,
    })
}
