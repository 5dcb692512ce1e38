//! Runtime of rcbf: the traits that generated models implement, the robust safety filter over Clarabel, and
//! a closed-loop simulator.
//!
//! This crate compiles no symbolic machinery (no egg, no syn): a control loop that uses rcbf links only this,
//! the interval crate and Clarabel.
#![warn(missing_docs)]

pub mod bounds;
pub mod filter;
pub mod model;
pub mod polytope;
pub mod qp;
pub mod qp_robust;
pub mod sim;
pub use bounds::BoundForm;
pub use filter::{AffineRow, FilterError, RobustRow, SafetyFilter};
pub use model::*;
pub use polytope::{Polytope, PolytopeError};
pub use qp::{FilterQp, MmRow, QpError};
pub use qp_robust::{
    l_clf_max, l_margin, robust_l_value, InputSet, LClfData, LRowData, RobustQp, RobustQpError,
    RobustQpLayout, RobustSolution, RowKind,
};
pub use rcbf_interval::{scalar, Interval, IntervalError};
pub use sim::{simulate, Record, SimConfig, SimError, StepStatus, Trajectory};
