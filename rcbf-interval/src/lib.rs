//! Outward-rounded interval arithmetic on `f64`.
//!
//! An [`Interval`] `[lo, hi]` stands for the set of reals between its endpoints (infinite endpoints mean
//! unbounded). Every operation returns an enclosure: unless the result is undefined ([`Interval::NAN`], see
//! below), it contains
//!
//! 1. the exact real result for every real point of the operand intervals where the operation is defined, and
//! 2. the `f64` result that the point versions (plain `f64` operators and methods, or the [`scalar`]
//!    functions) compute for every `f64` point of the operands, whenever that `f64` result is not NaN. This
//!    includes infinite results at poles and both signed zeros: an interval with an endpoint `0` contains the
//!    `f64` points `+0.0` and `-0.0`, so `1 / x` over `[-1, 0]` or `[0, 1]` may be `-inf` or `+inf` in `f64`,
//!    and the enclosure contains both (it is [`Interval::ENTIRE`]). A NaN `f64` result (`0 / 0`, `inf - inf`,
//!    `0 * inf`, `sqrt(-1)`) is not a number and is not claimed to be inside; such points make the enclosure
//!    non-finite or undefined wherever the crate documents it.
//!
//! Generated code relies on the second property: it evaluates the same expression in `f64` and in intervals,
//! and the interval must contain the `f64` value exactly, with no tolerance.
//!
//! Decimal numerals (constants in source code) are enclosed from their text by [`Interval::from_decimal`]
//! (module [`decimal`]): exactly when the numeral equals an `f64`, else by the two `f64`s around it.
//!
//! # Rounding policy
//!
//! * `+ - * /` and `sqrt` are computed in round-to-nearest and then rounded outward. IEEE 754 guarantees these
//!   are correctly rounded (they err by at most half an ulp), so moving one ulp outward is rigorous. That is
//!   what `+ - * /` do in their common case (finite, nonzero, normal results), with exceptions that keep
//!   results exact where that is cheap to know: a sum of two points is decided by its exact TwoSum error
//!   (so `[1, 1] + [2, 2] = [3, 3]` and `[2, 2] - [2, 2] = [0, 0]`); an endpoint sum with a zero addend, or one that rounds to zero, is exact; a product of two points with at most 26 significant bits each, and a quotient of two points by a
//!   power of two, are exact (`[0.5, 0.5] * [3, 3] = [1.5, 1.5]`). Otherwise the result is up to one ulp
//!   wider at each endpoint than the correctly directed rounding (for example `1 / 3` is the two floats
//!   either side of the nearest quotient, two ulps apart). Where the fast path does not apply (zeros,
//!   infinities, subnormal results) and for `sqrt` and the chains of `powi`, the direction is decided by the
//!   exact rounding error (TwoSum, the exact product residual: one fused multiply-add where the build enables
//!   the `fma` target feature, Dekker's product otherwise, never a call of the C library's `fma`), so those
//!   endpoints are the correctly directed roundings. Why: the exact error costs about four times the
//!   instructions of the operation it checks, and in the generated enclosures of a control step it was most
//!   of their time, for a gain of one ulp (about 1e-16 relative) per endpoint. Multiplication uses the IEEE 1788 convention `0 * inf = 0` inside products.
//! * `exp, ln, sin, cos, tan, atan, tanh` (and [`Interval::pow`], computed as `exp(y ln x)`) call the platform
//!   libm through Rust's `f64` methods, which are not correctly rounded. They are assumed accurate to 2 ulps
//!   and every computed endpoint is widened by 4 ulps outward; results are clamped to the true range of the
//!   function (`[-1, 1]` for `sin, cos, tanh`, `exp >= 0`, `|atan| <= pi/2` widened). Endpoint values fixed
//!   by C Annex F (`exp(0) = 1`, `ln(1) = 0`, `sin(0) = tan(0) = atan(0) = tanh(0) = 0`, `cos(0) = 1`) are
//!   used exactly.
//! * [`Interval::powi`] reproduces the square-and-multiply chain of [`scalar::powi`] with every product rounded
//!   down and, separately, up; since round-to-nearest is monotone the point chain lies between them.
//! * `neg, abs, sign, min, max` are exact.
//!
//! The code assumes IEEE 754 binary64 arithmetic in round-to-nearest-even (true on all tier-1 targets; not on
//! x87 without SSE2).
//!
//! # Undefined results
//!
//! An interval with a NaN endpoint means "undefined"; it is never finite ([`Interval::is_finite`] is false),
//! so callers detect it. Any NaN operand endpoint gives [`Interval::NAN`]. Operations outside their domain
//! also give [`Interval::NAN`] instead of silently dropping part of the box: `sqrt` of an interval with
//! `lo < 0`, `ln` with `lo <= 0`, `pow` with base `lo <= 0`, and division (or a negative power) by `[0, 0]`.
//! Division by any other interval containing zero gives [`Interval::ENTIRE`] (see [`Interval::div`]): the
//! `f64` quotients by `+0.0` and `-0.0` are infinities of both signs.
//!
//! Operations assume valid operands (`lo <= hi`, no NaN other than [`Interval::NAN`]); use
//! [`Interval::try_new`] to validate untrusted endpoints.

#![warn(missing_docs)]

mod arith;
pub mod decimal;
mod elementary;
mod round;
pub mod scalar;

use std::fmt;

/// A closed interval `[lo, hi]` of reals with `f64` endpoints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower endpoint.
    pub lo: f64,
    /// Upper endpoint.
    pub hi: f64,
}

/// Why [`Interval::try_new`] rejected a pair of endpoints.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum IntervalError {
    /// An endpoint is NaN.
    #[error("interval endpoint is NaN")]
    NanEndpoint,
    /// The endpoints are inverted: `lo > hi`.
    #[error("inverted interval: lower endpoint {lo} exceeds upper endpoint {hi}")]
    Inverted {
        /// The lower endpoint given.
        lo: f64,
        /// The upper endpoint given.
        hi: f64,
    },
}

impl Interval {
    /// The whole real line `[-inf, inf]`.
    pub const ENTIRE: Interval = Interval::new(f64::NEG_INFINITY, f64::INFINITY);
    /// The point `[0, 0]`.
    pub const ZERO: Interval = Interval::point(0.0);
    /// The point `[1, 1]`.
    pub const ONE: Interval = Interval::point(1.0);
    /// The undefined interval `[NaN, NaN]`, returned outside an operation's domain.
    pub const NAN: Interval = Interval::point(f64::NAN);

    /// The interval `[lo, hi]`, unchecked.
    pub const fn new(lo: f64, hi: f64) -> Self {
        Interval { lo, hi }
    }
    /// The degenerate interval `[v, v]`.
    pub const fn point(v: f64) -> Self {
        Interval { lo: v, hi: v }
    }

    /// The interval `[lo, hi]`, or an error if an endpoint is NaN or `lo > hi`. Infinite endpoints are allowed.
    pub fn try_new(lo: f64, hi: f64) -> Result<Interval, IntervalError> {
        if lo.is_nan() || hi.is_nan() {
            Err(IntervalError::NanEndpoint)
        } else if lo > hi {
            Err(IntervalError::Inverted { lo, hi })
        } else {
            Ok(Interval { lo, hi })
        }
    }

    /// Whether either endpoint is NaN (the interval is undefined).
    pub fn is_nan(self) -> bool {
        self.lo.is_nan() || self.hi.is_nan()
    }

    /// Whether `lo <= v <= hi` (false if anything is NaN).
    pub fn contains(self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }

    /// Whether both endpoints are finite (false for undefined intervals).
    pub fn is_finite(self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }

    /// Whether `lo == hi` (false for undefined intervals).
    pub fn is_point(self) -> bool {
        self.lo == self.hi
    }

    /// The width `hi - lo`, rounded up (infinite for unbounded intervals, NaN if undefined).
    pub fn width(self) -> f64 {
        if self.is_nan() {
            return f64::NAN;
        }
        round::sub_up(self.hi, self.lo)
    }

    /// A midpoint, always inside the interval: `0` for [`Interval::ENTIRE`], `f64::MIN` / `f64::MAX` for
    /// half-unbounded intervals, NaN if undefined or inverted (`lo > hi`).
    pub fn mid(self) -> f64 {
        let (lo, hi) = (self.lo, self.hi);
        if self.is_nan() || lo > hi {
            f64::NAN
        } else if lo == f64::NEG_INFINITY && hi == f64::INFINITY {
            0.0
        } else if lo == f64::NEG_INFINITY {
            f64::MIN
        } else if hi == f64::INFINITY {
            f64::MAX
        } else {
            let s = lo + hi;
            let m = if s.is_finite() {
                s * 0.5
            } else {
                lo * 0.5 + hi * 0.5
            };
            m.clamp(lo, hi)
        }
    }

    /// The magnitude `max(|lo|, |hi|)`, the largest absolute value in the interval (NaN if undefined).
    pub fn mag(self) -> f64 {
        if self.is_nan() {
            return f64::NAN;
        }
        self.lo.abs().max(self.hi.abs())
    }

    /// The smallest interval containing both (undefined if either is).
    pub fn hull(self, o: Interval) -> Interval {
        if self.is_nan() || o.is_nan() {
            return Interval::NAN;
        }
        Interval::new(self.lo.min(o.lo), self.hi.max(o.hi))
    }

    /// The intersection, or `None` if it is empty. If either interval is undefined the result is
    /// `Some(Interval::NAN)`: undefinedness propagates rather than being mistaken for emptiness.
    pub fn intersect(self, o: Interval) -> Option<Interval> {
        if self.is_nan() || o.is_nan() {
            return Some(Interval::NAN);
        }
        let lo = self.lo.max(o.lo);
        let hi = self.hi.min(o.hi);
        if lo <= hi {
            Some(Interval::new(lo, hi))
        } else {
            None
        }
    }

    /// Whether `self` is contained in `o` (false if either is undefined).
    pub fn is_subset(self, o: Interval) -> bool {
        o.lo <= self.lo && self.hi <= o.hi
    }
}

impl fmt::Display for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{:e}, {:e}]", self.lo, self.hi)
    }
}
