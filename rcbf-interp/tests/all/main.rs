//! The tests of `rcbf-interp`: the interpreted models against the compiled ones, and the errors.

mod common;
mod compare;
mod errors;
mod models;
mod singular;
mod threads;
