//! All integration tests of `rcbf-interval` in one binary (one link instead of one per file); each former
//! `tests/NAME.rs` is the module `NAME`. Run one with `cargo test -p rcbf-interval --test all NAME::`.
//! `common` holds the shared helpers.

mod common;
mod decimal;
mod fuzz;
mod soundness;
mod units;
