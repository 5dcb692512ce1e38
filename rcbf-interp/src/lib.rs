//! A [`Model`](rcbf_runtime::Model) interpreted from an `rcbf_model!` declaration, for tools that must evaluate
//! a model that was never compiled: `rcbf verify FILE --model NAME` reads a file at run time, and an installed
//! binary cannot build Rust.
//!
//! This crate is an implementation detail of `rcbf` and is exempt from semantic versioning.
//!
//! [`InterpretedModel::from_source`] runs the code generator's own analysis
//! ([`rcbf_codegen::plan_named`]: parsing, validation, derivation, simplification, single-use rewrites,
//! Jacobians, singular places and affine splits, exactly as the macro runs them) and compiles each block that
//! `rcbf_codegen::emit` would write into a straight-line program over the same DAG: the same nodes, each
//! computed once with the same `f64` or outward-rounded interval operation. Every method of the trait is then
//! the generated method's computation, interpreted:
//!
//! - point values (`f`, `g`, `barrier`, `barrier_point`, the affine splits, the Lyapunov values, `cost`) and
//!   natural enclosures are those of the compiled model to the bit;
//! - `barrier_enclosure` and `barrier_row` run the generated natural pass, the singular-place (kink) flags as
//!   `emit/forms.rs` writes them, and [`rcbf_runtime::bounds::enclose`] with evaluators that run the form set's
//!   programs (the quantities, the Jacobian, its columns), so the tightened enclosures are the compiled ones to
//!   the bit too; quantities that are exact in single-use form keep their natural enclosure, as generated;
//! - the state-box methods are the same computations with x an interval box (the trait's docs give the
//!   semantics: the forms in (θ, θ̇) with x an interval throughout, the kinks tested over X × Θ).
//!
//! The tests of this crate compare every method with the compiled models of `rcbf-models`, bit for bit.
//!
//! # Lifetime of the names and boxes
//!
//! The trait returns names and declared boxes as `&'static` slices. An interpreted model allocates them once,
//! at construction, and leaks them (a few hundred bytes per model): the command-line tool builds one model per
//! process and keeps it to the end. No method allocates or leaks per call.
//!
//! # Threads
//!
//! The model is `Send + Sync` (the verifier evaluates one model from many threads). The programs' value
//! buffers are thread-local, grown once per thread; a warm call allocates nothing.

mod barrier;
mod forms;
mod model;
mod program;
mod workspace;

use barrier::{form_named, BarrierProg, BoundProg, LyapunovProg, SplitProg};
use program::{Block, PointEnv};
use rcbf_codegen::analyse::Plan;
use rcbf_codegen::SourceError;
use rcbf_interval::Interval;
use rcbf_runtime::bounds::{BoundForm, EnclosureError};
use rcbf_runtime::Bounding;

/// Why an interpreted model could not be built or changed.
#[derive(Debug, thiserror::Error)]
pub enum InterpError {
    /// The file or the declaration is rejected (the compiler's messages, with line and column).
    #[error(transparent)]
    Source(#[from] SourceError),
    /// [`InterpretedModel::set_constant`] with a name the model does not declare.
    #[error(
        "model `{model}` has no constant `{name}` (declared: {})",
        list(declared)
    )]
    UnknownConstant {
        /// The model's name.
        model: String,
        /// The name asked for.
        name: String,
        /// The declared constants, in declaration order.
        declared: Vec<String>,
    },
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    }
}

/// A model interpreted from its declaration; implements [`rcbf_runtime::Model`] with the values of the model
/// that `rcbf_model!` generates from the same declaration (see the crate docs).
///
/// Constants start at their declared defaults, like the generated struct's `Default`; set them by name with
/// [`InterpretedModel::set_constant`].
#[derive(Clone, Debug)]
pub struct InterpretedModel {
    name: &'static str,
    state_names: &'static [&'static str],
    input_names: &'static [&'static str],
    param_names: &'static [&'static str],
    barrier_names: &'static [&'static str],
    const_names: &'static [&'static str],
    bound_names: &'static [&'static str],
    input_box: &'static [Interval],
    param_box: &'static [Interval],
    rate_box: &'static [Interval],
    region: Option<&'static [Interval]>,
    const_defaults: Vec<f64>,
    consts: Vec<f64>,
    derivation: String,
    f: Block,
    g: Block,
    cost: Option<Block>,
    barriers: Vec<BarrierProg>,
    lyapunov: Option<LyapunovProg>,
    lyapunov_affine: Option<SplitProg>,
    bounds: Vec<BoundProg>,
}

/// Leak a list of names (once per model, see the crate docs).
fn leak_names(names: impl Iterator<Item = String>) -> &'static [&'static str] {
    let v: Vec<&'static str> = names.map(|s| &*Box::leak(s.into_boxed_str())).collect();
    Box::leak(v.into_boxed_slice())
}

/// Leak a box (once per model, see the crate docs).
fn leak_box(b: impl Iterator<Item = (f64, f64)>) -> &'static [Interval] {
    let v: Vec<Interval> = b.map(|(lo, hi)| Interval::new(lo, hi)).collect();
    Box::leak(v.into_boxed_slice())
}

impl InterpretedModel {
    /// The model `name` declared in the Rust source text `file_src` (in an `rcbf_model!` invocation at item
    /// level, in any module), or the compiler's errors with their line and column.
    pub fn from_source(file_src: &str, name: &str) -> Result<InterpretedModel, InterpError> {
        let plan = rcbf_codegen::plan_named(file_src, name)?;
        Ok(InterpretedModel::from_plan(&plan))
    }

    /// The model of an analysed declaration.
    pub fn from_plan(plan: &Plan) -> InterpretedModel {
        let decl = &plan.l.decl;
        let g = &plan.l.sym.graph;
        let (m, p) = (decl.inputs.len(), decl.params.len());
        let barriers = plan
            .d
            .barriers
            .iter()
            .zip(&plan.barriers)
            .zip(&plan.l.barrier_opts)
            .map(|((bd, bp), o)| {
                let bounding = Bounding {
                    form: form_named(o.form),
                    joint: o.joint,
                };
                BarrierProg::compile(g, bd, bp, (m, p), bounding)
            })
            .collect();
        let bound_names = leak_names(decl.bounds.iter().map(|b| b.name.to_string()));
        let bounds = bound_names
            .iter()
            .zip(&plan.bounds)
            .zip(&plan.l.bounds)
            .map(|((&name, fs), (_, o))| BoundProg::compile(g, name, form_named(o.form), fs, p))
            .collect();
        let const_defaults: Vec<f64> = decl.consts.iter().map(|c| c.value).collect();
        InterpretedModel {
            name: Box::leak(decl.name.to_string().into_boxed_str()),
            state_names: leak_names(decl.states.iter().map(|s| s.to_string())),
            input_names: leak_names(decl.inputs.iter().map(|u| u.name.to_string())),
            param_names: leak_names(decl.params.iter().map(|q| q.name.to_string())),
            barrier_names: leak_names(decl.barriers.iter().map(|b| b.name.to_string())),
            const_names: leak_names(decl.consts.iter().map(|c| c.name.to_string())),
            bound_names,
            // As generated: parameter and rate boxes rounded outward from their text, input boxes inward.
            input_box: leak_box(decl.inputs.iter().map(|u| {
                u.bounds
                    .map(|b| b.inner())
                    .unwrap_or((f64::NEG_INFINITY, f64::INFINITY))
            })),
            param_box: leak_box(decl.params.iter().map(|q| q.bounds.outer())),
            rate_box: leak_box(
                decl.params
                    .iter()
                    .map(|q| q.rate.map(|b| b.outer()).unwrap_or((0.0, 0.0))),
            ),
            // As generated: the declared region in state order, rounded outward (lowering checked one finite
            // interval per state).
            region: decl.regions.first().map(|r| {
                leak_box(decl.states.iter().map(|s| {
                    r.entries
                        .iter()
                        .find(|e| e.name == *s)
                        .map_or((f64::NEG_INFINITY, f64::INFINITY), |e| e.bounds.outer())
                }))
            }),
            consts: const_defaults.clone(),
            const_defaults,
            derivation: rcbf_codegen::report::derivation_text(&plan.l, &plan.d),
            f: Block::compile(g, &plan.d.f),
            g: Block::compile(g, &plan.d.g),
            cost: plan.l.cost.as_ref().map(|ids| Block::compile(g, ids)),
            barriers,
            lyapunov: plan
                .d
                .lyapunov
                .as_ref()
                .map(|ld| LyapunovProg::compile(g, ld)),
            lyapunov_affine: plan
                .lyapunov_affine
                .as_ref()
                .map(|sp| SplitProg::compile(g, sp, false)),
            bounds,
        }
    }

    /// What the code generator derived for this model, in readable form (the generated `DERIVATION`).
    pub fn derivation(&self) -> &str {
        &self.derivation
    }

    /// The names of the declared constants, in declaration order.
    pub fn constant_names(&self) -> &'static [&'static str] {
        self.const_names
    }

    /// The current values of the constants, in declaration order.
    pub fn constants(&self) -> &[f64] {
        &self.consts
    }

    /// The current value of the constant `name`.
    pub fn constant(&self, name: &str) -> Option<f64> {
        let i = self.const_names.iter().position(|&c| c == name)?;
        self.consts.get(i).copied()
    }

    /// Set the constant `name` (the generated struct's public field of that name); any `f64`, as there.
    pub fn set_constant(&mut self, name: &str, value: f64) -> Result<(), InterpError> {
        match self.const_names.iter().position(|&c| c == name) {
            Some(i) => {
                self.consts[i] = value;
                Ok(())
            }
            None => Err(InterpError::UnknownConstant {
                model: self.name.to_string(),
                name: name.to_string(),
                declared: self.const_names.iter().map(|s| s.to_string()).collect(),
            }),
        }
    }

    /// Every constant back at its declared default.
    pub fn reset_constants(&mut self) {
        self.consts.clone_from(&self.const_defaults);
    }

    /// The names of the `bound` items, in declaration order.
    pub fn bound_names(&self) -> &'static [&'static str] {
        self.bound_names
    }

    /// The enclosure form declared for `bound` item `i` (the generated `NAME_FORM`).
    pub fn bound_form(&self, i: usize) -> Option<BoundForm> {
        self.bounds.get(i).map(|b| b.form)
    }

    /// `bound` item `i` at (x, θ) (the generated `NAME(x, θ)`).
    pub fn bound(&self, i: usize, x: &[f64], theta: &[f64]) -> Option<f64> {
        Some(self.bounds.get(i)?.value(x, theta, &self.consts))
    }

    /// An enclosure of `bound` item `i` over the parameter box `theta` at the state `x` by `form` (the
    /// generated `NAME_enclosure`: never inverted or NaN, an undefined quantity or forms that disagree are an
    /// error).
    pub fn bound_enclosure(
        &self,
        i: usize,
        x: &[f64],
        theta: &[Interval],
        form: BoundForm,
    ) -> Option<Result<Interval, EnclosureError>> {
        Some(self.bounds.get(i)?.enclosure(x, theta, form, &self.consts))
    }

    fn point_env<'a>(&'a self, x: &'a [f64], theta: &'a [f64]) -> PointEnv<'a> {
        PointEnv {
            x,
            theta,
            theta_dot: &[],
            consts: &self.consts,
        }
    }
}
