//! Integration tests of the facade: generated code against finite differences, against the IR evaluator,
//! against sampling (soundness), and the closed loop.

mod common;
mod zoo {
    include!("zoo_model.rs");
}

mod affine;
mod batch;
mod claims;
mod clf_weight;
mod closed_loop;
mod controller;
mod derivatives;
mod differential;
mod errors;
mod forms;
mod joint;
mod many_barriers;
mod nalgebra_args;
mod sampled;
mod singular;
mod soundness;
mod state_box;
mod synthetic;
