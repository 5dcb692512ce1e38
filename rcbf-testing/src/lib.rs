//! Tests of a model's generated code against numbers: derivatives against finite differences, enclosures
//! against sampling (with no tolerance), the affine split against the point functions; for models declared
//! with `rcbf_model!` in the user's own crate, or written by hand. Re-exported by the facade as
//! `rcbf::testing` (feature `testing`, on by default).
//!
//! ```
//! rcbf::rcbf_model! {
//!     /// A point robot and a disc obstacle with an uncertain, drifting centre.
//!     pub model Disc {
//!         state px, py;
//!         region px in [-5, 5], py in [-3, 3];
//!         input vx in [-1.0, 1.0], vy in [-1.0, 1.0];
//!         param ox in [-0.3, 0.3], rate in [-0.06, 0.06];
//!         param oy in [-0.3, 0.3], rate in [-0.06, 0.06];
//!         f = [0, 0];
//!         g = [[1, 0], [0, 1]];
//!         barrier clearance = (px - ox)^2 + (py - oy)^2 - 1, alpha(h) = h;
//!     }
//! }
//!
//! use rcbf_testing::{check, Check, Config};
//! let report = check(&Disc::default(), &Config::default().seed(7).samples(2_000));
//! println!("{report}"); // one line per quantity and check
//! report.assert_ok(); // panics with the failing quantities, states and points
//! let lf = report.line("clearance: L_f h", Check::Derivative).unwrap();
//! assert!(lf.points >= 1_900);
//! // Another box of states than the declared region:
//! let report = check(&Disc::default(), &Config::default().states(&[(-1.0, 1.0), (0.0, 2.0)]).samples(500));
//! assert!(report.passed());
//! ```
//!
//! # What is checked
//!
//! For every barrier, the Lyapunov function and every `bound` item given with [`Config::bound`], at random
//! states of the state box (the declared `region`, or [`Config::states`]) and random θ ∈ Θ, θ̇ ∈ Θ_d:
//!
//! - **derivatives** ([`Check::Derivative`]): L_f h, L_g h and ∂h/∂θ (L_f V and L_g V) against central
//!   differences of h (V) itself, with f and g; step, tolerance and the skips near kinks, jumps and poles as
//!   in the `deriv` module: a point is skipped, and counted, where h is not smooth within 2ε of it
//!   (ε ≈ 10⁻⁶ of the coordinate's scale), detected from the differences themselves;
//! - **consistency** ([`Check::Consistency`]): what the model computes twice (h by `barrier` and
//!   `barrier_point`, the rate term, L_f h + α(h), q) agrees;
//! - **soundness at a state** ([`Check::Soundness`]): every enclosure over Θ × Θ_d at x, for every
//!   [`rcbf_runtime::Bounding`] (every form, joint and separate rates) of `barrier_enclosure`, and of
//!   `barrier_row` with the barrier's declared bounding (the row the filter uses), and of `lyapunov_enclosure` and the `bound` items by every form,
//!   contains the point values at the box's centre, vertices, edge points, random points and at the ends of a
//!   local search toward each extreme of q and L_g h, **with no tolerance**;
//! - **soundness over a state box** ([`Check::StateBox`], when the model has the state-box methods):
//!   `barrier_row_box` for every bounding, `barrier_box`, `barrier_affine_box`, `f_box`, `g_box`, the same way
//!   over X × Θ × Θ_d;
//! - **the affine split** ([`Check::Affine`], `method = affine`): reproduces ḣ + α(h) (V̇ + α_V(V)) at random
//!   θ, θ̇ and u.
//!
//! An enclosure that is inverted, or that leaves out a value seen, is a failure — with one exception that the
//! report counts: the point functions run in f64 and, along a long chain of operations, their value can be a
//! few ulps from the real value of the declared expression, which is what an enclosure must contain. Where a
//! value seen lies outside an enclosure but the natural enclosure over that single point (outward-rounded:
//! it contains the real value) contains the f64 value and meets the enclosure, the kit cannot show that the
//! enclosure misses the real value, and counts the point in [`Line::rounding`] instead of failing. So the kit
//! refutes an enclosure only where it can prove it wrong; a bound that is off by less than the point's own
//! rounding is beyond what f64 sampling can see.
//!
//! An enclosure with a NaN or infinite end is a failure unless the model says the quantity is singular there: a value seen is not finite, or the
//! natural enclosure over the single point where the quantity's smallest or largest value was seen is not
//! finite (then it is counted in [`Line::unbounded`]). A finite enclosure where a value seen is NaN is a
//! failure.
//!
//! **Tightness**: per form, the enclosure's width ÷ the sampled width (median and worst over the boxes), so a
//! form that is loose on some boxes shows. The sampled width is at most the true one, so the ratio
//! overestimates the looseness.
//!
//! # Points per quantity
//!
//! [`Config::samples`] random points per quantity (default 10 000) at [`Config::points_per_box`] per box
//! (default 16), so `samples / points_per_box` boxes at a state (and half as many state boxes with twice the
//! points), each also with its centre, vertices, edge points and
//! search points: every enclosure is compared at well over `samples` points. The derivatives and the split
//! are checked at `samples` random points. The same seed gives the same points and the same report.
//!
//! # Cost
//!
//! A check calls the model's methods some hundred thousand to a few million times: run it in an optimised
//! build or give the model's crate an `opt-level` in the test profile (`[profile.dev.package.NAME]`).
#![warn(missing_docs)]

mod boxes;
mod compare;
mod config;
mod deriv;
mod report;
mod rng;
mod sample;
mod sound;

pub use config::{BoundEnclosure, BoundValue, Config};
pub use report::{Check, CheckError, Failure, Line, Report, Tightness};

use compare::Sink;
use config::Setup;
use rcbf_runtime::{BarrierMethod, Model};
use rng::Rng;

/// Checks `model` as [`Config`] says (see the crate documentation for what is checked). A setup error (no
/// state box, a box of the wrong length) is in the report ([`Report::setup_error`]) and makes it fail.
pub fn check<M: Model + ?Sized>(model: &M, config: &Config) -> Report {
    let mut report = Report {
        model: model.name().to_string(),
        seed: config.seed,
        error: None,
        lines: Vec::new(),
        failures: Vec::new(),
    };
    let setup = match Setup::new(model, config) {
        Ok(s) => s,
        Err(e) => {
            report.error = Some(e);
            return report;
        }
    };
    let mut sink = Sink::default();
    let samples = config.samples.max(1);
    let plan = (sound::n_boxes(samples, config.per_box), config.per_box);
    // Over state boxes, half as many boxes with twice the random points each: the state-box enclosures are
    // the costlier ones (every bounding over X × Θ × Θ_d), and the points per quantity stay the same.
    let box_plan = (
        sound::n_boxes(samples, 2 * config.per_box),
        2 * config.per_box,
    );
    // One generator per part, each from the seed: a part's points do not depend on the parts before it.
    let part = |k: u64| Rng::new(config.seed ^ k.wrapping_mul(0xA076_1D64_78BD_642F));
    let mut lines = Vec::new();
    for i in 0..model.n_barrier() {
        let k = 16 * i as u64;
        lines.extend(deriv::barrier(
            model,
            i,
            &setup,
            samples,
            &mut part(k + 1),
            &mut sink,
        ));
        lines.extend(sound::barrier(
            model,
            i,
            &setup,
            plan,
            &mut part(k + 2),
            &mut sink,
        ));
        if model.has_state_box() {
            lines.extend(boxes::barrier(
                model,
                i,
                &setup,
                box_plan,
                &mut part(k + 3),
                &mut sink,
            ));
        }
        if model.barrier_method(i) == BarrierMethod::Affine {
            lines.extend(boxes::split(
                model,
                Some(i),
                &setup,
                samples,
                &mut part(k + 4),
                &mut sink,
            ));
        }
    }
    let k = 16 * model.n_barrier() as u64;
    if model.has_lyapunov() {
        lines.extend(deriv::lyapunov(
            model,
            &setup,
            samples,
            &mut part(k + 1),
            &mut sink,
        ));
        lines.extend(sound::lyapunov(
            model,
            &setup,
            plan,
            &mut part(k + 2),
            &mut sink,
        ));
        lines.extend(boxes::split(
            model,
            None,
            &setup,
            samples,
            &mut part(k + 3),
            &mut sink,
        ));
    }
    if model.has_state_box() {
        lines.extend(boxes::dynamics(
            model,
            &setup,
            box_plan,
            &mut part(k + 4),
            &mut sink,
        ));
    }
    for (j, item) in config.bounds.iter().enumerate() {
        let r = &mut part(k + 5 + j as u64);
        lines.push(sound::bound_item(item, &setup, plan, r, &mut sink));
    }
    report.lines = lines;
    report.failures = sink.failures;
    report
}
