//! All integration tests of `rcbf-symbolic` in one binary (one link instead of one per file); each former
//! `tests/NAME.rs` is the module `NAME`. Run one with `cargo test -p rcbf-symbolic --test all NAME::`.
//! `common` holds the shared helpers.

mod affine;
mod common;
mod derivatives;
mod derive;
mod intervals;
mod latex;
mod literals;
mod simplify;
