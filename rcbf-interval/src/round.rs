//! Directed rounding of the basic operations, built on round-to-nearest.
//!
//! Each function returns a float that is `<=` (`_dn`) or `>=` (`_up`) the exact real result. When the
//! operands lie in a range where the rounding error of the round-to-nearest result is itself an exactly
//! computable float (TwoSum for `+`, an FMA residual for `*`, `/` and `sqrt`), the sign of that error decides
//! whether the nearest result already is the correctly directed one; otherwise the nearest result is moved one
//! ulp outward, which is rigorous because round-to-nearest errs by at most half an ulp.

/// Lower bound of the range in which the error terms are used: keeps every residual far from underflow.
const TINY: f64 = 1.0e-270; // about 2^-897
/// Upper bound of that range: keeps every intermediate far from overflow.
const HUGE: f64 = 1.0e270; // about 2^897

#[inline]
fn in_range(x: f64) -> bool {
    let a = x.abs();
    (TINY..=HUGE).contains(&a)
}

/// Exact error `a + b - s` of `s = a + b` (Knuth's TwoSum), for operands that cannot overflow.
#[inline]
fn two_sum_err(a: f64, b: f64, s: f64) -> f64 {
    let bb = s - a;
    (a - (s - bb)) + (b - bb)
}

#[inline]
fn add_ok(a: f64, b: f64, s: f64) -> bool {
    // Addition is exact in the subnormal range, so only overflow needs excluding.
    s.is_finite() && a.abs() <= HUGE && b.abs() <= HUGE
}

/// `a + b` rounded toward `-inf`.
#[inline]
pub(crate) fn add_dn(a: f64, b: f64) -> f64 {
    let s = a + b;
    if add_ok(a, b, s) {
        if two_sum_err(a, b, s) < 0.0 {
            s.next_down()
        } else {
            s
        }
    } else {
        s.next_down()
    }
}

/// `a + b` rounded toward `+inf`.
#[inline]
pub(crate) fn add_up(a: f64, b: f64) -> f64 {
    let s = a + b;
    if add_ok(a, b, s) {
        if two_sum_err(a, b, s) > 0.0 {
            s.next_up()
        } else {
            s
        }
    } else {
        s.next_up()
    }
}

/// `a - b` rounded toward `-inf`.
#[inline]
pub(crate) fn sub_dn(a: f64, b: f64) -> f64 {
    add_dn(a, -b)
}

/// `a - b` rounded toward `+inf`.
#[inline]
pub(crate) fn sub_up(a: f64, b: f64) -> f64 {
    add_up(a, -b)
}

/// Sign of `a * b - p` where `p = a * b` rounded to nearest: `Some(err)` with the sign of the exact error, or
/// `None` if the error cannot be computed exactly.
#[inline]
fn mul_err(a: f64, b: f64, p: f64) -> Option<f64> {
    if in_range(a) && in_range(b) && in_range(p) {
        Some(a.mul_add(b, -p))
    } else {
        None
    }
}

/// `a * b` rounded toward `-inf`, with the IEEE 1788 convention `0 * inf = 0`.
#[inline]
pub(crate) fn mul_dn(a: f64, b: f64) -> f64 {
    if a == 0.0 || b == 0.0 {
        if a.is_nan() || b.is_nan() {
            return f64::NAN;
        }
        return 0.0;
    }
    let p = a * b;
    match mul_err(a, b, p) {
        Some(e) if e < 0.0 => p.next_down(),
        Some(_) => p,
        // Underflow to zero: the exact product is nonzero with the sign of the operands.
        None if p == 0.0 => {
            if (a > 0.0) == (b > 0.0) {
                0.0
            } else {
                -f64::from_bits(1)
            }
        }
        None => p.next_down(),
    }
}

/// `a * b` rounded toward `+inf`, with the IEEE 1788 convention `0 * inf = 0`.
#[inline]
pub(crate) fn mul_up(a: f64, b: f64) -> f64 {
    -mul_dn(a, -b)
}

/// Sign of `a / b - q` for `q = a / b` rounded to nearest, as a float of that sign, if computable exactly.
#[inline]
fn div_err(a: f64, b: f64, q: f64) -> Option<f64> {
    if in_range(a) && in_range(b) && in_range(q) {
        // The residual a - q b of a correctly rounded quotient is exactly representable.
        let r = (-q).mul_add(b, a);
        Some(if b > 0.0 { r } else { -r })
    } else {
        None
    }
}

/// `a / b` rounded toward `-inf` (`b` nonzero; `inf / inf` gives NaN).
#[inline]
pub(crate) fn div_dn(a: f64, b: f64) -> f64 {
    let q = a / b;
    if a == 0.0 && b != 0.0 && !b.is_nan() {
        return 0.0;
    }
    if a.is_finite() && b.is_infinite() {
        // An endpoint quotient by an infinite endpoint is the limit, exactly zero.
        return 0.0;
    }
    match div_err(a, b, q) {
        Some(e) if e < 0.0 => q.next_down(),
        Some(_) => q,
        None if q == 0.0 => {
            if (a > 0.0) == (b > 0.0) {
                0.0
            } else {
                -f64::from_bits(1)
            }
        }
        None => q.next_down(),
    }
}

/// `a / b` rounded toward `+inf` (`b` nonzero; `inf / inf` gives NaN).
#[inline]
pub(crate) fn div_up(a: f64, b: f64) -> f64 {
    -div_dn(-a, b)
}

/// `sqrt(x)` rounded toward `-inf`, for `x >= 0`.
#[inline]
pub(crate) fn sqrt_dn(x: f64) -> f64 {
    let s = x.sqrt();
    if x == 0.0 {
        return 0.0;
    }
    if in_range(x) {
        // The residual x - s^2 of a correctly rounded square root is exactly representable.
        if (-s).mul_add(s, x) < 0.0 {
            s.next_down()
        } else {
            s
        }
    } else if x == f64::INFINITY {
        f64::MAX
    } else {
        s.next_down()
    }
}

/// `sqrt(x)` rounded toward `+inf`, for `x >= 0`.
#[inline]
pub(crate) fn sqrt_up(x: f64) -> f64 {
    let s = x.sqrt();
    if x == 0.0 || x == f64::INFINITY {
        return s;
    }
    if in_range(x) {
        if (-s).mul_add(s, x) > 0.0 {
            s.next_up()
        } else {
            s
        }
    } else {
        s.next_up()
    }
}

/// Moves `v` four ulps down: the widening applied to libm results (assumed accurate to 2 ulps).
#[inline]
pub(crate) fn dn4(v: f64) -> f64 {
    v.next_down().next_down().next_down().next_down()
}

/// Moves `v` four ulps up.
#[inline]
pub(crate) fn up4(v: f64) -> f64 {
    v.next_up().next_up().next_up().next_up()
}

/// `a + b` rounded both ways with one error computation (for point intervals).
#[inline]
pub(crate) fn add_both(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    if add_ok(a, b, s) {
        let e = two_sum_err(a, b, s);
        (
            if e < 0.0 { s.next_down() } else { s },
            if e > 0.0 { s.next_up() } else { s },
        )
    } else {
        (s.next_down(), s.next_up())
    }
}

/// `a * b` rounded both ways with one FMA residual (for point intervals).
#[inline]
pub(crate) fn mul_both(a: f64, b: f64) -> (f64, f64) {
    if a == 0.0 || b == 0.0 || !in_range(a) || !in_range(b) {
        return (mul_dn(a, b), mul_up(a, b));
    }
    let p = a * b;
    match mul_err(a, b, p) {
        Some(e) => (
            if e < 0.0 { p.next_down() } else { p },
            if e > 0.0 { p.next_up() } else { p },
        ),
        None => (mul_dn(a, b), mul_up(a, b)),
    }
}

/// `a / b` rounded both ways with one FMA residual (for point intervals, `b` nonzero).
#[inline]
pub(crate) fn div_both(a: f64, b: f64) -> (f64, f64) {
    if a == 0.0 || !in_range(a) || !in_range(b) {
        return (div_dn(a, b), div_up(a, b));
    }
    let q = a / b;
    match div_err(a, b, q) {
        Some(e) => (
            if e < 0.0 { q.next_down() } else { q },
            if e > 0.0 { q.next_up() } else { q },
        ),
        None => (div_dn(a, b), div_up(a, b)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Splitmix64, for the tests.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        }
        /// A float with random sign, mantissa and an exponent in `[-e, e]` (decimal-ish magnitude 2^e).
        fn float(&mut self, e: i32) -> f64 {
            let m = 1.0 + (self.next() >> 11) as f64 / (1u64 << 53) as f64;
            let ex = (self.next() % (2 * e as u64 + 1)) as i32 - e;
            let s = if self.next() & 1 == 0 { 1.0 } else { -1.0 };
            // Sometimes a short mantissa so that exact cases occur.
            let m = if self.next() % 4 == 0 {
                (m * 16.0).floor() / 16.0
            } else {
                m
            };
            s * m * 2f64.powi(ex)
        }
    }

    /// Veltkamp split and Dekker product, independent of FMA: `a * b = hi + lo` exactly.
    fn dekker(a: f64, b: f64) -> (f64, f64) {
        fn split(x: f64) -> (f64, f64) {
            let c = 134_217_729.0 * x; // 2^27 + 1
            let h = c - (c - x);
            (h, x - h)
        }
        let p = a * b;
        let (ah, al) = split(a);
        let (bh, bl) = split(b);
        let e = ((ah * bh - p) + ah * bl + al * bh) + al * bl;
        (p, e)
    }

    /// Sign of `x - (hi + lo)` where `hi` is within a factor 2 of `x` (Sterbenz makes `x - hi` exact).
    fn sign_of_diff(x: f64, hi: f64, lo: f64) -> f64 {
        (x - hi) - lo
    }

    fn check_dir(name: &str, dn: f64, up: f64, rn: f64, err_sign: f64) {
        // err_sign: sign of (exact - rn).
        if err_sign == 0.0 {
            assert!(dn == rn && up == rn, "{name}: exact case not tight");
        } else if err_sign < 0.0 {
            assert!(dn == rn.next_down() && up == rn, "{name}: exact < rn");
        } else {
            assert!(dn == rn && up == rn.next_up(), "{name}: exact > rn");
        }
    }

    #[test]
    fn directed_rounding_matches_independent_error_terms() {
        let mut r = Rng(1);
        for _ in 0..200_000 {
            let a = r.float(100);
            let b = r.float(100);
            // Addition: Fast2Sum on magnitude-ordered operands.
            let (x, y) = if a.abs() >= b.abs() { (a, b) } else { (b, a) };
            let s = x + y;
            let e = y - (s - x);
            check_dir("add", add_dn(a, b), add_up(a, b), s, e);
            // Multiplication: Dekker product.
            let (p, pe) = dekker(a, b);
            check_dir("mul", mul_dn(a, b), mul_up(a, b), p, pe);
            // Division: a - q b via Dekker, sign relative to b.
            let q = a / b;
            let (h, l) = dekker(q, b);
            let res = sign_of_diff(a, h, l);
            let sgn = if b > 0.0 { res } else { -res };
            check_dir("div", div_dn(a, b), div_up(a, b), q, sgn);
            // Square root.
            let xa = a.abs();
            let s = xa.sqrt();
            let (h, l) = dekker(s, s);
            check_dir("sqrt", sqrt_dn(xa), sqrt_up(xa), s, sign_of_diff(xa, h, l));
        }
    }

    #[test]
    fn directed_rounding_is_sound_outside_the_exact_range() {
        let tiny = f64::from_bits(1);
        assert_eq!(mul_dn(tiny, tiny), 0.0);
        assert!(mul_up(tiny, tiny) > 0.0);
        assert!(mul_dn(tiny, -tiny) < 0.0);
        assert_eq!(mul_up(tiny, -tiny), 0.0);
        assert_eq!(mul_dn(f64::MAX, 2.0), f64::MAX);
        assert_eq!(mul_up(f64::MAX, 2.0), f64::INFINITY);
        assert_eq!(mul_up(-f64::MAX, 2.0), -f64::MAX);
        assert_eq!(mul_dn(0.0, f64::INFINITY), 0.0);
        assert_eq!(add_dn(f64::MAX, f64::MAX), f64::MAX);
        assert_eq!(add_up(f64::MAX, f64::MAX), f64::INFINITY);
        assert_eq!(div_dn(1.0, f64::INFINITY), 0.0);
        assert_eq!(div_up(-1.0, f64::INFINITY), 0.0);
        assert!(div_up(tiny, 3.0) >= tiny / 3.0);
        assert!(div_dn(tiny, 3.0) <= 0.0);
        assert_eq!(sqrt_dn(4.0), 2.0);
        assert_eq!(sqrt_up(4.0), 2.0);
        assert!(sqrt_dn(2.0) < sqrt_up(2.0));
        assert_eq!(sqrt_up(f64::INFINITY), f64::INFINITY);
    }
}
