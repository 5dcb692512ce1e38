//! [`FilterError`], the error of the controller and of the safety filter, and the validation of boxes that
//! both use. Its own module so that the controller (which produces it) and the filter (which forwards it) do not
//! import each other.

use crate::dimension::DimensionError;
use crate::polytope::PolytopeError;
use crate::qp::RobustQpError;
use rcbf_interval::Interval;

/// Why the filter returned no input.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// A slice had the wrong length.
    #[error("{0}")]
    Dimension(#[from] DimensionError),
    /// A state, a nominal input or a box bound was NaN or infinite.
    #[error("{what} is not finite")]
    NonFinite {
        /// What it was.
        what: String,
    },
    /// A box was inverted, NaN, or (for the input) unbounded.
    #[error("invalid box: {what}")]
    InvalidBox {
        /// Which box and entry.
        what: String,
    },
    /// An enclosure was unbounded or undefined (NaN), e.g. a division by an interval containing zero. It is
    /// never handed to a solver.
    #[error(
        "the enclosure of {quantity} for `{barrier}` over the parameter box is unbounded or undefined{}",
        unbounded_cause(.responsible, .at_midpoint_finite)
    )]
    UnboundedEnclosure {
        /// The barrier (`lyapunov` for the Lyapunov function).
        barrier: &'static str,
        /// The quantity (`L_g h[u]`, `L_f h + alpha(h) + dh/dtheta * rate`, `L_g V[u]`, `L_f V + alpha_V(V)`).
        quantity: String,
        /// The parameters (or rates) responsible: those whose interval, collapsed to a point (its midpoint, or
        /// one of two points off the centre) with every other interval kept, makes the enclosure finite, each as ``"`m` in [-1, 1]"`` or
        /// ``"the rate of `vl` in [-0.5, 0.5]"``. Empty when no single parameter is responsible; then
        /// `at_midpoint_finite` says whether the enclosure is finite with every parameter at its midpoint.
        responsible: Vec<String>,
        /// Whether the quantity is finite at the midpoint of Θ × Θ_d (false: the state itself is outside the
        /// quantity's domain, whatever the parameters).
        at_midpoint_finite: bool,
    },
    /// The QP failed: the solver did not report an optimum, or its answer failed the check, or its data were
    /// invalid (e.g. a cost matrix that is not positive definite). Infeasibility is [`FilterError::Infeasible`]
    /// or a fallback.
    #[error("robust QP failed: {0}")]
    RobustQp(#[from] RobustQpError),
    /// A parameter set is not a valid polytope (empty, unbounded, wrong dimension, not finite).
    #[error("invalid parameter set: {0}")]
    Polytope(#[from] PolytopeError),
    /// The affine split of a barrier declared with `method = affine` has a non-finite entry at this state
    /// (with a sample period: over the enclosure of the states over the period, or the centred row's
    /// constant is not finite).
    #[error("the affine split of barrier `{barrier}` is not finite at this state")]
    NonFiniteSplit {
        /// The barrier (`lyapunov` for the split of the Lyapunov function).
        barrier: &'static str,
    },
    /// No input satisfies every robust barrier row (with
    /// [`Fallback::Fail`](crate::control::Fallback::Fail)); the conflicting rows, named.
    #[error(
        "no input satisfies the robust rows; an infeasible subset: {}",
        .conflict.join(", ")
    )]
    Infeasible {
        /// An infeasible subset of the rows, e.g. ``["barrier `ttc` (rCBF-MM)", "lower bound of input `u`"]``.
        conflict: Vec<String>,
    },
    /// [`Fallback::MaxMargin`](crate::control::Fallback::MaxMargin) was chosen (it is the default) for a
    /// layout on which it can never run
    /// ([`crate::qp::RobustQp::fallback_unavailable`]): reported when the controller is built or its sets
    /// change, not at the first infeasible step. Build it with `with_fallback(model, Fallback::Fail)` instead;
    /// an infeasible step then names its conflicting rows.
    #[error(
        "the max-margin fallback cannot run on this layout: {reason}; build the filter with \
         `with_fallback(model, Fallback::Fail)`, which reports the conflicting rows instead"
    )]
    FallbackUnavailable {
        /// Why.
        reason: &'static str,
    },
    /// A CLF setting was given for a model without a Lyapunov function.
    #[error("the model declares no Lyapunov function")]
    NoLyapunov,
    /// [`crate::control::Cost::Declared`] was chosen for a model that declares no `cost`.
    #[error("the model declares no `cost`")]
    NoCost,
    /// [`ControlCore::set_sample_period`](crate::control::ControlCore::set_sample_period) was given a period
    /// that is not finite and positive.
    #[error("the sample period {period} is not a finite positive number of seconds")]
    InvalidSamplePeriod {
        /// The period given.
        period: f64,
    },
    /// A sample period was set on a model without state-box enclosures ([`Model::has_state_box`] false: a
    /// hand-written model that keeps the trait's defaults). The rows over the period need them; without them
    /// the controller refuses rather than build a row that holds only at the sampled state.
    ///
    /// [`Model::has_state_box`]: crate::model::Model::has_state_box
    #[error(
        "model `{model}` has no state-box enclosures (f_box, g_box, barrier_row_box, barrier_affine_box), \
         which the rows over a sample period need"
    )]
    NoStateBox {
        /// The model's name.
        model: &'static str,
    },
    /// The a-priori enclosure of the states over one sample period did not converge: no box $X$ with
    /// $x_k + [0, T]\,(F(X) + G(X)\,U) \subset X$ was found in the bounded number of inflations (the period
    /// is too long for the dynamics, or an enclosure is unbounded).
    #[error(
        "no enclosure of the states over the sample period {period} s was found; it fails for {}",
        .states.join(", ")
    )]
    SamplePeriodEnclosure {
        /// The sample period.
        period: f64,
        /// The states whose component did not close (or was not finite), each as ``"`v` in [lo, hi]"``
        /// (the last candidate).
        states: Vec<String>,
    },
}

/// The end of the message of [`FilterError::UnboundedEnclosure`]: the parameters responsible, or why none is.
fn unbounded_cause(responsible: &[String], at_midpoint_finite: &bool) -> String {
    if !responsible.is_empty() {
        format!(
            ": it is finite when the interval of {} is collapsed to a point (for example, a division by an \
             interval that contains 0, or a pole of tan inside the box)",
            responsible.join(", or of ")
        )
    } else if *at_midpoint_finite {
        ": no single parameter is responsible (it is finite with every parameter at its midpoint); shrink the \
         box"
            .to_string()
    } else {
        ": it is undefined at this state even at the midpoint of the parameter box".to_string()
    }
}

pub(crate) fn check_box(
    b: &[Interval],
    what: &str,
    n: usize,
    need_finite: bool,
) -> Result<(), FilterError> {
    if b.len() != n {
        return Err(FilterError::InvalidBox {
            what: format!("{what} has {} entries, expected {n}", b.len()),
        });
    }
    for (i, iv) in b.iter().enumerate() {
        if iv.lo.is_nan() || iv.hi.is_nan() || iv.lo > iv.hi {
            return Err(FilterError::InvalidBox {
                what: format!("{what}[{i}] = [{}, {}]", iv.lo, iv.hi),
            });
        }
        if need_finite && !(iv.lo.is_finite() && iv.hi.is_finite()) {
            return Err(FilterError::InvalidBox {
                what: format!("{what}[{i}] = [{}, {}] must be finite", iv.lo, iv.hi),
            });
        }
    }
    Ok(())
}
