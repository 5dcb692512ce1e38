//! Empty: this crate only holds the trybuild suite of `rcbf_model!` (`tests/ui.rs`, `tests/ui/`); run it with
//! `cargo test -p rcbf-ui`.
