//! All integration tests of `rcbf-runtime` in one binary (one link instead of one per file); each former
//! `tests/NAME.rs` is the module `NAME`. Run one with `cargo test -p rcbf-runtime --test all NAME::`.

mod dense;
mod fuzz;
mod polytope;
mod qp;
mod qp_robust;
mod scenario;
mod sim;
