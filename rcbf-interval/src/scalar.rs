//! Point (`f64`) versions of the operations that have no plain `f64` equivalent with the right semantics.
//!
//! Generated code evaluates expressions in `f64` with the plain operators and `f64` methods (`abs`, `sqrt`,
//! `exp`, `ln`, `sin`, `cos`, `tan`, `atan`, `tanh`) and with the functions of this module for the rest. The
//! interval operations of [`Interval`](crate::Interval) are built so that, for every `f64` point of a box,
//! these point values lie inside the interval result (see the crate documentation).
//!
//! All functions propagate NaN.

/// `base^m` by square-and-multiply with `mul` as the product. [`Interval::powi`](crate::Interval::powi) runs
/// this same chain with directed products that [`powi`] runs in round-to-nearest.
#[inline]
pub(crate) fn pow_chain(base: f64, m: u32, mul: impl Fn(f64, f64) -> f64) -> f64 {
    let mut result = 1.0;
    let mut b = base;
    let mut e = m;
    loop {
        if e & 1 == 1 {
            result = mul(result, b);
        }
        e >>= 1;
        if e == 0 {
            return result;
        }
        b = mul(b, b);
    }
}

/// The sign of `x`: `-1`, `0` (for `+0` and `-0`) or `1`; NaN for NaN.
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else if x == 0.0 {
        0.0
    } else {
        f64::NAN
    }
}

/// `x^n` for an integer `n`: `|x|^|n|` by square-and-multiply in round-to-nearest, negated for odd `n` and
/// `x < 0`, and inverted (`1 / r`) for `n < 0`. `powi(x, 0) = 1` for every non-NaN `x`; NaN gives NaN.
///
/// Use this rather than `f64::powi`, whose result may depend on compiler constant folding; this function is
/// the one [`Interval::powi`](crate::Interval::powi) is proven consistent with.
pub fn powi(x: f64, n: i32) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let m = n.unsigned_abs();
    let r = pow_chain(x.abs(), m, |a, b| a * b);
    let r = if m & 1 == 1 && x < 0.0 { -r } else { r };
    if n < 0 {
        1.0 / r
    } else {
        r
    }
}

/// The real power `x^y = exp(y ln x)`, defined for `x > 0` only: NaN if `x <= 0` or either argument is NaN
/// (matching [`Interval::pow`](crate::Interval::pow), which is undefined when the base reaches `0`). For
/// `x > 0` this is `x.powf(y)`.
pub fn pow(x: f64, y: f64) -> f64 {
    if x > 0.0 && !y.is_nan() {
        x.powf(y)
    } else {
        f64::NAN
    }
}

/// `x * x`, the point version of [`Interval::sqr`](crate::Interval::sqr).
pub fn sqr(x: f64) -> f64 {
    x * x
}

/// `1 / x`, the point version of [`Interval::recip`](crate::Interval::recip).
pub fn recip(x: f64) -> f64 {
    1.0 / x
}

/// The smaller of `a` and `b`, NaN if either is NaN (unlike `f64::min`, which ignores NaN).
pub fn min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.min(b)
    }
}

/// The larger of `a` and `b`, NaN if either is NaN (unlike `f64::max`, which ignores NaN).
pub fn max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}
