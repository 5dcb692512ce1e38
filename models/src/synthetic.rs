//! The synthetic family for the benchmark of the control step against the number of uncertain parameters:
//! `SyntheticP1`, `SyntheticP4`, `SyntheticP16`, `SyntheticP64`, written by `models/build.rs` (which gives the
//! model) and included here.

include!(concat!(env!("OUT_DIR"), "/synthetic.rs"));
