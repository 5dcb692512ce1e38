//! [`DimensionError`], the one length error of the runtime. A module of its own, with no imports from the
//! crate, so that every module can use it without importing the modules whose errors wrap it.

/// A slice, a count or a set of the wrong length or dimension: the one dimension error of the runtime. Every
/// error enum of the crate that can report a length has a `Dimension(DimensionError)` variant, so that the
/// message reads the same wherever it comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("`{what}` has length {found}, expected {expected}")]
pub struct DimensionError {
    /// Which argument (or which part of it).
    pub what: &'static str,
    /// The length (or dimension, or capacity) required.
    pub expected: usize,
    /// The length given.
    pub found: usize,
}

impl DimensionError {
    /// `Ok(())` when `found == expected`, else the error for `what`.
    pub fn check(what: &'static str, expected: usize, found: usize) -> Result<(), DimensionError> {
        if found == expected {
            Ok(())
        } else {
            Err(DimensionError {
                what,
                expected,
                found,
            })
        }
    }
}
