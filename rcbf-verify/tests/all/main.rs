//! The verifier's tests, in one binary (one link instead of four): hand-written models with known answers
//! (`hand`), the paper's known-mass ACC against its closed-form condition (`acc`), every model of `models/`
//! (`models`), and the slice pictures (`plot`, with the feature `plot`).

mod common;

mod acc;
mod hand;
mod models;
mod plot;
