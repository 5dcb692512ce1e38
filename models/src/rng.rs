//! The deterministic random number generator of tests, examples and scenarios: the public SplitMix64 of
//! [`rcbf::scenario::Rng`], re-exported under its old path so that every seeded run draws the same numbers
//! as before it moved into the library.

pub use rcbf::scenario::Rng;
