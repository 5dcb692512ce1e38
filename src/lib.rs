#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub use rcbf_macros::rcbf_model;
pub use rcbf_runtime::*;

/// Items that generated code names by absolute path (`::rcbf::__private::...`). Not a public API.
#[doc(hidden)]
pub mod __private {
    pub use rcbf_runtime::{
        bounds, scalar, BarrierEnclosure, BarrierMethod, BarrierPoint, BoundForm, Bounding,
        EnclosureError, Interval, LyapunovEnclosure, LyapunovPoint, Model,
    };
}
