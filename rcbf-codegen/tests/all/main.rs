//! All integration tests of `rcbf-codegen` in one binary (one link instead of one per file); each former
//! `tests/NAME.rs` is the module `NAME`. Run one with `cargo test -p rcbf-codegen --test all NAME::`.

mod determinism;
mod diagnostics;
mod errors;
mod fallback;
mod large;
mod literals;
mod occurrences;
mod panics;
mod parse;
mod pathological;
mod region;
