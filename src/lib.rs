#![doc = include_str!("../README.md")]
//! # Crate layout
//!
//! The crate root holds what a user of a model needs: the [`rcbf_model!`] macro, the [`Model`] trait and the
//! values it returns, the [`SafetyFilter`] and [`RobustController`] with the [`ControlCore`] they share (their
//! common settings and accessors), errors and the row and conflict types they report, [`Polytope`],
//! [`Interval`], the closed-loop [`simulate`] and the seeded true-parameter trajectories of [`scenario`]. Each item has exactly one path. The QP layer underneath ([`solver::RobustQp`], the dense active-set solver
//! [`solver::DenseQp`], the standalone Clarabel QP [`solver::FilterQp`], their limits and tolerances) is in
//! [`solver`], for code that builds robust QPs without a model. [`bounds`] (the enclosure forms behind
//! [`BoundForm`]) and [`scalar`] (the `f64` point functions whose values the intervals enclose) are there for
//! hand-written [`Model`] implementations.
#![warn(missing_docs)]

pub use rcbf_macros::rcbf_model;

// The model: the trait, the values its methods return and the per-barrier settings.
pub use rcbf_runtime::{
    BarrierEnclosure, BarrierMethod, BarrierPoint, BoundForm, Bounding, EnclosureError,
    LyapunovEnclosure, LyapunovPoint, Model, ParamBoxes,
};

// The filter and the controller, the core both dereference to (their shared settings and accessors), their
// settings, and the types their methods and errors expose (rows from `mm_row`/`affine_row`, `conflict()`'s
// `RowRef`, `input_set()`'s `InputSet`, `FilterError::RobustQp`).
pub use rcbf_runtime::{
    AffineRow, ControlCore, ControlStatus, Cost, CostFn, DimensionError, Fallback, FilterError,
    InputSet, JointRow, QpSolver, RobustController, RobustQpError, RobustRow, RowKind, RowRef,
    SafetyFilter,
};

// Sets and intervals.
pub use rcbf_runtime::{Interval, IntervalError, Polytope, PolytopeError};

// The vectors the filter and the controller accept (slices, arrays, `Vec`, nalgebra vectors), and the nalgebra
// they accept them from.
pub use rcbf_runtime::{nalgebra, AsSlice, AsSliceMut};

// The closed-loop simulator, and the true-parameter trajectories it checks against Θ and Θ_d.
pub use rcbf_runtime::scenario;
pub use rcbf_runtime::{
    simulate, simulate_with, ParamSets, ParamTrajectory, RateEvidence, Record, SimConfig, SimError,
    StepStatus, Trajectory,
};

pub use rcbf_runtime::{bounds, joint, scalar};

/// Many states at once, for a verifier, a campaign or a sweep: the robust rows of every barrier
/// ([`RowBatch`](batch::RowBatch)) and the controller's answer ([`StepBatch`](batch::StepBatch)) at $N$ states,
/// structure of arrays, a status per state, bit for bit those of single calls, on one thread or several.
pub use rcbf_runtime::batch;

/// The QP layer under [`SafetyFilter`] and [`RobustController`]: the robust QP in $(u, \delta)$
/// ([`RobustQp`](solver::RobustQp)), the dense Goldfarb–Idnani solver ([`DenseQp`](solver::DenseQp)), the
/// paper's shared-split Clarabel QP ([`FilterQp`](solver::FilterQp)), the rows they take ([`Rows`](solver::Rows)
/// of [`RobustRow`], [`AffineRow`] and [`AffineClfRow`](solver::AffineClfRow)), the worst-case values of
/// rCBF-L/rCLF-L rows, and their size limits and tolerances. A controller chooses and checks all of
/// this itself; use it to build or test QPs directly.
pub mod solver {
    pub use rcbf_runtime::dense::{DenseError, DenseQp, DenseStatus};
    pub use rcbf_runtime::qp::{
        l_clf_max, l_margin, robust_l_value, AffineClfRow, FilterQp, MaxMarginSolution, QpError,
        RobustQp, RobustQpLayout, RobustSolution, Rows, DENSE_MAX_ROWS, DENSE_MAX_VARS,
        DENSE_MAX_WIDE_ROWS, MAX_VERTEX_COST, MAX_VERTEX_DIM, ROW_MARGIN, VERIFY_TOL,
    };
}

/// Verification before deployment (the crate `rcbf-verify`, behind the default feature `verify`): where a
/// declared barrier is a robust CBF under the input bounds, by branch and bound over a region, with
/// counterexamples where it is not. See [`verify::verify`] and the module's documentation for what a proof
/// implies. A controller-only user can drop it (and rayon) with `default-features = false`.
#[cfg(feature = "verify")]
pub use rcbf_verify as verify;

/// Pictures of closed-loop runs and the line charts they are drawn with (feature `plot`):
/// [`Trajectory::plot`] and [`plot::stacked`].
#[cfg(feature = "plot")]
pub use rcbf_runtime::plot;
/// Tests of a model's generated code against numbers (the crate `rcbf-testing`, behind the default feature
/// `testing`): derivatives against finite differences, every enclosure against sampling with no tolerance, the
/// affine split against the point functions, in one call, [`testing::check`], for a user's `#[test]`. A
/// controller-only user can drop it with `default-features = false`.
#[cfg(feature = "testing")]
pub use rcbf_testing as testing;

/// Items that generated code names by absolute path (`::rcbf::__private::...`). Not a public API.
#[doc(hidden)]
pub mod __private {
    pub use rcbf_runtime::{
        bounds, joint, scalar, BarrierEnclosure, BarrierMethod, BarrierPoint, BoundForm, Bounding,
        EnclosureError, Interval, LyapunovEnclosure, LyapunovPoint, Model, ParamBoxes,
    };
}
