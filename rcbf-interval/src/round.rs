//! Directed rounding of the basic operations, built on round-to-nearest.
//!
//! Two ways are used. The fast one, for the common cases of `Interval`'s `+ − × ÷` (finite, nonzero,
//! normal results): the round-to-nearest result moved one ulp outward by one integer step on its bits
//! ([`ulp_dn`], [`ulp_up`]), rigorous because IEEE 754 round-to-nearest errs by at most half an ulp. The
//! correctly directed one, below, for what the fast path leaves (zeros, infinities, subnormal results), for the
//! sum of two points, for `sqrt` and for the endpoint chains of `powi`:
//!
//! Each function returns a float that is `<=` (`_dn`) or `>=` (`_up`) the exact real result. When the
//! operands lie in a range where the rounding error of the round-to-nearest result is itself an exactly
//! computable float (TwoSum for `+`, the exact product residual for `*`, `/` and `sqrt`), the sign of that
//! error decides whether the nearest result already is the correctly directed one; otherwise the nearest
//! result is moved one ulp outward, which is rigorous because round-to-nearest errs by at most half an ulp.
//!
//! **The product residual without a fused multiply-add.** `a * b - RN(a * b)` is one `mul_add` where the
//! target has FMA enabled at compile time (`-C target-feature=+fma`, `-C target-cpu=native`). Without that
//! feature (the default x86-64 target, which is how CI and most users build) `f64::mul_add` is a call of the C
//! library's `fma`: an out-of-line call (through the PLT and glibc's CPU dispatch) per residual, which also
//! makes the caller spill every live float register around it (they are all caller-saved in the System V
//! ABI). The residual is then computed inline by Dekker's product with Veltkamp's splitting, 17 plain
//! floating-point operations and no branch, which is exact in binary64 with round-to-nearest as long as
//! nothing overflows or underflows, which is what the range checks (`TINY`, `HUGE`) of the callers ensure
//! (the splitting multiplies by `2^27 + 1`, and the smallest partial product is about `2^-54 |a b|`). Both
//! ways give the same residual bit for bit, so the results do not depend on the build.

/// Lower bound of the range in which the error terms are used: keeps every residual far from underflow.
const TINY: f64 = 1.0e-270; // about 2^-897
/// Upper bound of that range: keeps every intermediate far from overflow.
const HUGE: f64 = 1.0e270; // about 2^897

#[inline]
fn in_range(x: f64) -> bool {
    let a = x.abs();
    (TINY..=HUGE).contains(&a)
}

/// Whether `s = a + b` can be rounded with its TwoSum error (nothing overflows).
#[inline(always)]
pub(crate) fn add_ok(a: f64, b: f64, s: f64) -> bool {
    // Addition is exact in the subnormal range, so only overflow needs excluding.
    s.is_finite() && a.abs().max(b.abs()) <= HUGE
}

/// `r` moved one ulp down if `e < 0`, else `r`: the rounding toward `-inf` of a real `r + e` when `e` is
/// the exact rounding error of the round-to-nearest result `r`. Branch-free on the bits, without the special
/// cases of `f64::next_down` (infinities, NaN, zeros): `r` must be finite, and nonzero when `e` is nonzero
/// (true for a finite round-to-nearest result whose error is not zero, and for every result in
/// `[TINY, HUGE]`).
#[inline(always)]
pub(crate) fn dn_from(r: f64, e: f64) -> f64 {
    let b = r.to_bits() as i64;
    // One ulp toward -inf is -1 on the bits of a positive float and +1 on those of a negative one.
    let toward_minus = -((b >> 63) | 1);
    f64::from_bits((b + toward_minus * i64::from(e < 0.0)) as u64)
}

/// `r` moved one ulp up if `e > 0`, else `r` (see [`dn_from`]).
#[inline(always)]
pub(crate) fn up_from(r: f64, e: f64) -> f64 {
    let b = r.to_bits() as i64;
    let toward_plus = (b >> 63) | 1;
    f64::from_bits((b + toward_plus * i64::from(e > 0.0)) as u64)
}

/// One ulp below a finite nonzero `r` (one integer step on the bits, toward `-inf`). The caller ensures `r` is
/// finite and nonzero (at `0` or an infinity or NaN the result is meaningless).
#[inline(always)]
pub(crate) fn ulp_dn(r: f64) -> f64 {
    let b = r.to_bits() as i64;
    f64::from_bits(b.wrapping_sub((b >> 63) | 1) as u64)
}

/// One ulp above a finite nonzero `r` (see [`ulp_dn`]).
#[inline(always)]
pub(crate) fn ulp_up(r: f64) -> f64 {
    let b = r.to_bits() as i64;
    f64::from_bits(b.wrapping_add((b >> 63) | 1) as u64)
}

/// A lower bound of the exact sum `x + y` whose round-to-nearest result is the finite `s`: `s` itself if
/// an addend is zero or `s` is (a sum of floats rounds to zero only when it is exactly zero), else one ulp
/// below.
#[inline(always)]
pub(crate) fn sum_dn(x: f64, y: f64, s: f64) -> f64 {
    let l = ulp_dn(s);
    if s == 0.0 || x == 0.0 || y == 0.0 {
        s
    } else {
        l
    }
}

/// An upper bound of the exact sum `x + y` whose round-to-nearest result is the finite `s` (see
/// [`sum_dn`]).
#[inline(always)]
pub(crate) fn sum_up(x: f64, y: f64, s: f64) -> f64 {
    let u = ulp_up(s);
    if s == 0.0 || x == 0.0 || y == 0.0 {
        s
    } else {
        u
    }
}

/// Whether `x` is finite and nonzero (false for NaN).
#[inline(always)]
pub(crate) fn finite_nonzero(x: f64) -> bool {
    let a = x.abs();
    a > 0.0 && a < f64::INFINITY
}

/// Exact error `a + b - s` of `s = a + b` (Knuth's TwoSum), for operands that cannot overflow.
#[inline]
pub(crate) fn two_sum_err(a: f64, b: f64, s: f64) -> f64 {
    let bb = s - a;
    (a - (s - bb)) + (b - bb)
}

/// `a + b` rounded toward `-inf`.
#[inline]
pub(crate) fn add_dn(a: f64, b: f64) -> f64 {
    let s = a + b;
    if add_ok(a, b, s) {
        dn_from(s, two_sum_err(a, b, s))
    } else {
        s.next_down()
    }
}

/// `a + b` rounded toward `+inf`.
#[inline]
pub(crate) fn add_up(a: f64, b: f64) -> f64 {
    let s = a + b;
    if add_ok(a, b, s) {
        up_from(s, two_sum_err(a, b, s))
    } else {
        s.next_up()
    }
}

/// `a - b` rounded toward `+inf`.
#[inline]
pub(crate) fn sub_up(a: f64, b: f64) -> f64 {
    add_up(a, -b)
}

/// Veltkamp's splitting of `x` (`|x| <= HUGE`) into `hi + lo` with `hi` of at most 26 significant bits and
/// `lo` of at most 26 bits (and a sign).
#[cfg(not(target_feature = "fma"))]
#[inline(always)]
fn split(x: f64) -> (f64, f64) {
    let c = 134_217_729.0 * x; // 2^27 + 1
    let h = c - (c - x);
    (h, x - h)
}

/// The exact residual `a * b - p` of `p = a * b` rounded to nearest, for `a`, `b` and `p` in
/// `[TINY, HUGE]` in magnitude (module documentation: one fused multiply-add with the `fma` target feature,
/// Dekker's product without it).
#[inline(always)]
pub(crate) fn prod_residual(a: f64, b: f64, p: f64) -> f64 {
    #[cfg(target_feature = "fma")]
    {
        a.mul_add(b, -p)
    }
    #[cfg(not(target_feature = "fma"))]
    {
        let (ah, al) = split(a);
        let (bh, bl) = split(b);
        ((ah * bh - p) + ah * bl + al * bh) + al * bl
    }
}

/// The exact residual `z - a * b` where it is a float and `z` is within a factor 2 of `a * b` (the residual
/// of a correctly rounded quotient `z / b = a` or square root `z = a * a`), for operands in `[TINY, HUGE]`.
#[inline(always)]
pub(crate) fn residual_from(z: f64, a: f64, b: f64) -> f64 {
    #[cfg(target_feature = "fma")]
    {
        (-a).mul_add(b, z)
    }
    #[cfg(not(target_feature = "fma"))]
    {
        // z - p is exact (Sterbenz: p = RN(a b) lies within a factor 2 of z), and so is the last subtraction,
        // whose exact result z - a b is a float.
        let p = a * b;
        (z - p) - prod_residual(a, b, p)
    }
}

/// Sign of `a * b - p` where `p = a * b` rounded to nearest: `Some(err)` with the sign of the exact error, or
/// `None` if the error cannot be computed exactly.
#[inline]
fn mul_err(a: f64, b: f64, p: f64) -> Option<f64> {
    if in_range(a) && in_range(b) && in_range(p) {
        Some(prod_residual(a, b, p))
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
        Some(e) => dn_from(p, e),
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
        let r = residual_from(a, q, b);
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
        Some(e) => dn_from(q, e),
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
        dn_from(s, residual_from(x, s, s))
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
        up_from(s, residual_from(x, s, s))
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
        (dn_from(s, e), up_from(s, e))
    } else {
        (s.next_down(), s.next_up())
    }
}

/// `a * b` rounded both ways with one product residual (for point intervals).
#[inline]
pub(crate) fn mul_both(a: f64, b: f64) -> (f64, f64) {
    if a == 0.0 || b == 0.0 || !in_range(a) || !in_range(b) {
        return (mul_dn(a, b), mul_up(a, b));
    }
    let p = a * b;
    match mul_err(a, b, p) {
        Some(e) => (dn_from(p, e), up_from(p, e)),
        None => (mul_dn(a, b), mul_up(a, b)),
    }
}

/// `a / b` rounded both ways with one product residual (for point intervals, `b` nonzero).
#[inline]
pub(crate) fn div_both(a: f64, b: f64) -> (f64, f64) {
    if a == 0.0 || !in_range(a) || !in_range(b) {
        return (div_dn(a, b), div_up(a, b));
    }
    let q = a / b;
    match div_err(a, b, q) {
        Some(e) => (dn_from(q, e), up_from(q, e)),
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
