//! Arithmetic operations: `+ - * /`, negation, reciprocal, squares, integer powers, and the exact piecewise
//! operations `abs`, `sign`, `min`, `max`.

use crate::round::{
    add_both, add_dn, add_ok, add_up, div_both, div_dn, div_up, dn_from, finite_nonzero, mul_both,
    mul_dn, mul_up, sum_dn, sum_up, two_sum_err, ulp_dn, ulp_up, up_from,
};
use crate::scalar::{self, pow_chain};
use crate::Interval;

/// The low 27 bits of a binary64 significand: zero in both factors means at most 26 significant bits each.
const SHORT_PRODUCT_MASK: u64 = (1 << 27) - 1;
/// The 52 stored bits of a binary64 significand.
const SIGNIFICAND_MASK: u64 = (1 << 52) - 1;

#[allow(clippy::should_implement_trait)] // the traits are implemented too, by forwarding to these methods
impl Interval {
    /// `self + o`, rounded outward.
    ///
    /// Two points: the sum correctly rounded both ways (the sign of its exact TwoSum error decides, module
    /// `round`), so an exact sum stays a point. Otherwise each endpoint is the round-to-nearest sum moved one
    /// ulp outward, which is rigorous because it errs by at most half an ulp (an endpoint sum with a zero
    /// addend, or one that rounds to zero, is exact and stays); this is at most one ulp wider per endpoint
    /// than the correctly rounded sum and saves the error computation, which is most of the cost of an
    /// addition.
    ///
    /// ```
    /// use rcbf_interval::Interval;
    ///
    /// assert_eq!(Interval::point(1.0) + Interval::point(2.0), Interval::point(3.0));
    /// let s = Interval::new(1.0, 2.0) + Interval::new(3.0, 4.0);
    /// assert_eq!(s, Interval::new(4.0f64.next_down(), 6.0f64.next_up()));
    /// assert_eq!(Interval::new(-1.0, 2.0) + Interval::new(1.0, 3.0), Interval::new(0.0, 5.0f64.next_up()));
    /// ```
    #[inline(always)]
    pub fn add(self, o: Interval) -> Interval {
        let (a, b, c, d) = (self.lo, self.hi, o.lo, o.hi);
        let (lo, hi) = (a + c, b + d);
        if a == b && c == d {
            // Two points, away from overflow (which `add_ok` also rejects for NaN): what `add_both` computes.
            if add_ok(a, c, lo) {
                let e = two_sum_err(a, c, lo);
                return Interval::new(dn_from(lo, e), up_from(lo, e));
            }
        } else if lo.abs() < f64::INFINITY && hi.abs() < f64::INFINITY {
            // Finite round-to-nearest sums (so no operand is infinite and nothing overflowed).
            return Interval::new(sum_dn(a, c, lo), sum_up(b, d, hi));
        }
        self.add_general(o)
    }

    /// [`Interval::add`] beyond the inline case.
    fn add_general(self, o: Interval) -> Interval {
        if self.is_nan() || o.is_nan() {
            return Interval::NAN;
        }
        if self.lo == self.hi && o.lo == o.hi {
            let (lo, hi) = add_both(self.lo, o.lo);
            return Interval::new(lo, hi);
        }
        Interval::new(add_dn(self.lo, o.lo), add_up(self.hi, o.hi))
    }

    /// `self - o`, rounded outward: [`Interval::add`] on `self + (-o)` (negation is exact, so this is the same
    /// as rounding each endpoint difference).
    #[inline(always)]
    pub fn sub(self, o: Interval) -> Interval {
        self.add(o.neg())
    }

    /// `-self` (exact).
    #[inline]
    pub fn neg(self) -> Interval {
        Interval::new(-self.hi, -self.lo)
    }

    /// `self * o`, rounded outward: the hull of the four endpoint products, with `0 * inf = 0` (IEEE 1788), so
    /// that for example `[0, 0] * ENTIRE = [0, 0]`.
    ///
    /// Every product is computed in round-to-nearest and moved one ulp outward, which is rigorous because it
    /// errs by at most half an ulp and rounding is monotone: for boxes the hull of the extreme products, for two
    /// points the pair of floats either side of their product. Two points whose significands have at most 26
    /// significant bits each (small integers, binary fractions such as `0.5` or `1.5`) have an exact product
    /// in the normal range, which stays a point. A product with an exactly zero factor is exactly zero.
    /// (Deciding the direction of every product from its exact residual would give one ulp less at each
    /// endpoint and cost about four times the instructions; module `round` keeps it for the cases this fast
    /// path leaves: zeros, infinities, subnormal results.)
    ///
    /// ```
    /// use rcbf_interval::Interval;
    ///
    /// // 0.1 * 3 is not representable: the product of the two points is the pair of floats either side of
    /// // the round-to-nearest product, and contains it.
    /// let p = Interval::point(0.1) * Interval::point(3.0);
    /// assert_eq!((p.lo, p.hi), ((0.1f64 * 3.0).next_down(), (0.1f64 * 3.0).next_up()));
    /// // An exact product of short significands stays a point.
    /// assert_eq!(Interval::point(0.5) * Interval::point(3.0), Interval::point(1.5));
    /// // A product of boxes: the hull of the endpoint products, moved outward by an ulp.
    /// let q = Interval::new(-1.0, 2.0) * Interval::new(3.0, 4.0);
    /// assert_eq!(q, Interval::new((-4.0f64).next_down(), 8.0f64.next_up()));
    /// // A zero factor is exact, even against an unbounded interval (IEEE 1788).
    /// assert_eq!(Interval::ZERO * Interval::ENTIRE, Interval::ZERO);
    /// ```
    #[inline(always)]
    pub fn mul(self, o: Interval) -> Interval {
        let (a, b, c, d) = (self.lo, self.hi, o.lo, o.hi);
        if a == b && c == d {
            // Two points with a normal product (subnormal, zero, infinite and NaN products take the general
            // path). The low 27 bits of both significands zero: at most 26 significant bits each, at most 52
            // in the product, which is then exact.
            let p = a * c;
            if p.is_normal() {
                if (a.to_bits() | c.to_bits()) & SHORT_PRODUCT_MASK == 0 {
                    return Interval::point(p);
                }
                return Interval::new(ulp_dn(p), ulp_up(p));
            }
        } else if a == b || c == d {
            // A point times an interval (a coefficient times a parameter box, the common case in generated
            // code): two products, monotone in the interval's endpoints. Both finite and nonzero means the
            // factors are finite and nonzero; zeros, infinities and NaN take the general path.
            let (k, x, y) = if a == b { (a, c, d) } else { (c, a, b) };
            let (p, q) = (k * x, k * y);
            if finite_nonzero(p) && finite_nonzero(q) {
                return if k > 0.0 {
                    Interval::new(ulp_dn(p), ulp_up(q))
                } else {
                    Interval::new(ulp_dn(q), ulp_up(p))
                };
            }
        } else {
            // Both factors of one sign (strictly): the extreme products are known. Mixed signs, zeros,
            // infinities and NaN take the general path.
            let (lo, hi) = if a > 0.0 && c > 0.0 {
                (a * c, b * d)
            } else if b < 0.0 && d < 0.0 {
                (b * d, a * c)
            } else if a > 0.0 && d < 0.0 {
                (b * c, a * d)
            } else if b < 0.0 && c > 0.0 {
                (a * d, b * c)
            } else {
                (0.0, 0.0)
            };
            if finite_nonzero(lo) && finite_nonzero(hi) {
                return Interval::new(ulp_dn(lo), ulp_up(hi));
            }
        }
        self.mul_general(o)
    }

    /// [`Interval::mul`] beyond the inline case.
    fn mul_general(self, o: Interval) -> Interval {
        if self.is_nan() || o.is_nan() {
            return Interval::NAN;
        }
        let (a, b, c, d) = (self.lo, self.hi, o.lo, o.hi);
        if a == b && c == d {
            let (lo, hi) = mul_both(a, c);
            return Interval::new(lo, hi);
        }
        // A point times an interval (a coefficient times a parameter box, the common case in generated code):
        // two products, monotone in the interval's endpoints.
        if a == b || c == d {
            let (k, lo_i, hi_i) = if a == b { (a, c, d) } else { (c, a, b) };
            if k.is_finite() && lo_i.is_finite() && hi_i.is_finite() {
                if k == 0.0 {
                    return Interval::ZERO;
                }
                let (x, y) = if k > 0.0 { (lo_i, hi_i) } else { (hi_i, lo_i) };
                let lo = if x == 0.0 { 0.0 } else { (k * x).next_down() };
                let hi = if y == 0.0 { 0.0 } else { (k * y).next_up() };
                return Interval::new(lo, hi);
            }
        }
        // Both factors of one sign: the extreme products are known, two products instead of four. Each is
        // the round-to-nearest product moved one ulp outward (an exactly zero factor gives an exact zero), as
        // in the hull below, of which this is the same result or (where a product underflows to zero) a
        // tighter one.
        let dn = |x: f64, y: f64| {
            if x == 0.0 || y == 0.0 {
                0.0
            } else {
                (x * y).next_down()
            }
        };
        let up = |x: f64, y: f64| {
            if x == 0.0 || y == 0.0 {
                0.0
            } else {
                (x * y).next_up()
            }
        };
        if a >= 0.0 && c >= 0.0 {
            return Interval::new(dn(a, c), up(b, d));
        }
        if b <= 0.0 && d <= 0.0 {
            return Interval::new(dn(b, d), up(a, c));
        }
        if a >= 0.0 && d <= 0.0 {
            return Interval::new(dn(b, c), up(a, d));
        }
        if b <= 0.0 && c >= 0.0 {
            return Interval::new(dn(a, d), up(b, c));
        }
        // Products with an exactly zero factor are exact zeros; the others are widened below.
        let p = |x: f64, y: f64| -> (f64, bool) {
            if x == 0.0 || y == 0.0 {
                (0.0, true)
            } else {
                (x * y, false)
            }
        };
        let ps = [p(a, c), p(a, d), p(b, c), p(b, d)];
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for (v, exact) in ps {
            let (l, h) = if exact {
                (v, v)
            } else {
                (v.next_down(), v.next_up())
            };
            lo = lo.min(l);
            hi = hi.max(h);
        }
        Interval::new(lo, hi)
    }

    /// `self / o`, rounded outward.
    ///
    /// If `0` is not in `o`, the extreme endpoint quotients are computed in round-to-nearest and moved one
    /// ulp outward (as in [`Interval::mul`]); the quotient of two points by a power of two is exact in the
    /// normal range and stays a point. Otherwise:
    ///
    /// * `o = [0, 0]`: undefined, [`Interval::NAN`];
    /// * any other `o` containing `0`, including `o = [0, d]` and `o = [c, 0]`: [`Interval::ENTIRE`].
    ///
    /// The second rule is wider than the IEEE 1788 hull of the real quotients (which is `[a/d, inf]` for
    /// `self = [a, b] > 0` and `o = [0, d]`) because it must also contain the `f64` quotients: `0` is an
    /// endpoint, so both `+0.0` and `-0.0` are `f64` points of `o`, and `a / -0.0 = -inf` while
    /// `a / +0.0 = +inf`. Such results are never finite, so they are rejected by callers either way.
    ///
    /// ```
    /// use rcbf_interval::Interval;
    ///
    /// let q = Interval::ONE / Interval::new(-1.0, 0.0);
    /// assert!(q.contains(1.0 / 0.0) && q.contains(1.0 / -0.0) && q.contains(-1.0));
    /// // 1/3 is not a float: the floats either side of the nearest quotient.
    /// let t = Interval::ONE / Interval::point(3.0);
    /// assert_eq!((t.lo, t.hi), ((1.0f64 / 3.0).next_down(), (1.0f64 / 3.0).next_up()));
    /// assert_eq!(Interval::point(3.0) / Interval::point(4.0), Interval::point(0.75));
    /// ```
    #[inline(always)]
    pub fn div(self, o: Interval) -> Interval {
        let (a, b, c, d) = (self.lo, self.hi, o.lo, o.hi);
        if a == b && c == d {
            // Two points with a normal quotient (others take the general path). A divisor whose significand
            // bits are all zero is a power of two (a zero or infinite divisor gives no normal quotient), and
            // the quotient by it is exact.
            let q = a / c;
            if q.is_normal() {
                if c.to_bits() & SIGNIFICAND_MASK == 0 {
                    return Interval::point(q);
                }
                return Interval::new(ulp_dn(q), ulp_up(q));
            }
        } else if (c > 0.0 && d > 0.0) || (c < 0.0 && d < 0.0) {
            // A divisor of one sign: the extreme quotients are known; each round-to-nearest quotient moved
            // one ulp outward. Zero or infinite quotients (a zero endpoint, an infinite divisor endpoint,
            // underflow) and NaN take the general path.
            let (lo, hi) = if c > 0.0 {
                (
                    if a >= 0.0 { a / d } else { a / c },
                    if b >= 0.0 { b / c } else { b / d },
                )
            } else {
                (
                    if b >= 0.0 { b / d } else { b / c },
                    if a >= 0.0 { a / c } else { a / d },
                )
            };
            if finite_nonzero(lo) && finite_nonzero(hi) {
                return Interval::new(ulp_dn(lo), ulp_up(hi));
            }
        }
        self.div_general(o)
    }

    /// [`Interval::div`] beyond the inline case.
    fn div_general(self, o: Interval) -> Interval {
        if self.is_nan() || o.is_nan() {
            return Interval::NAN;
        }
        let (a, b, c, d) = (self.lo, self.hi, o.lo, o.hi);
        if a == b && c == d && c != 0.0 && c.is_finite() && a.is_finite() {
            let (lo, hi) = div_both(a, c);
            return Interval::new(lo, hi);
        }
        if c > 0.0 {
            let lo = if a >= 0.0 { div_dn(a, d) } else { div_dn(a, c) };
            let hi = if b >= 0.0 { div_up(b, c) } else { div_up(b, d) };
            return Interval::new(lo, hi);
        }
        if d < 0.0 {
            return self.div(o.neg()).neg();
        }
        // 0 is in the divisor.
        if c == 0.0 && d == 0.0 {
            return Interval::NAN;
        }
        Interval::ENTIRE
    }

    /// `1 / self`, rounded outward (division rules for divisors containing zero).
    #[inline]
    pub fn recip(self) -> Interval {
        Interval::ONE.div(self)
    }

    /// `self^2`, rounded outward; tighter than `self * self` when `self` contains zero. Contains
    /// [`scalar::sqr`] and [`scalar::powi`]`(x, 2)`, which are both `x * x`.
    #[inline]
    pub fn sqr(self) -> Interval {
        if self.is_nan() {
            return Interval::NAN;
        }
        let (a, b) = (self.lo, self.hi);
        if a >= 0.0 {
            Interval::new(mul_dn(a, a), mul_up(b, b))
        } else if b <= 0.0 {
            Interval::new(mul_dn(b, b), mul_up(a, a))
        } else {
            Interval::new(0.0, mul_up(a, a).max(mul_up(b, b)))
        }
    }

    /// `self^n` for an integer `n`, consistent with [`scalar::powi`]: for every `f64` `x` in `self`,
    /// `scalar::powi(x, n)` lies in the result.
    ///
    /// The square-and-multiply chain of [`scalar::powi`] is evaluated on endpoint magnitudes once with every
    /// product rounded down and once rounded up. `n = 0` gives `[1, 1]`; negative `n` gives the reciprocal of
    /// the positive power `r`. If `r` reaches `0` (the base reaches `0`, or the chain underflows), the `f64`
    /// result `1 / r` is an infinity whose sign is that of the zero `r`: [`scalar::powi`] computes
    /// `r = +|x|^m`, negated only for odd `m` and `x < 0`, so for even `m` or a base `>= 0` every zero `r` is
    /// `+0.0` and the result is `[1 / r.hi, inf]`; for odd `m` and a base `< 0` it is `-0.0` and the result
    /// is `[-inf, 1 / r.lo]`; otherwise both signs occur and the result is [`Interval::ENTIRE`]. The power
    /// `[0, 0]` (base `[0, 0]`) is undefined, as is division by `[0, 0]`.
    #[inline]
    pub fn powi(self, n: i32) -> Interval {
        if self.is_nan() {
            return Interval::NAN;
        }
        if n == 0 {
            return Interval::ONE;
        }
        let m = n.unsigned_abs();
        let (a, b) = (self.lo, self.hi);
        if m == 2 && a == b && a.is_finite() {
            // The square of a point (`v^2` of a state in generated code): one product rounded both ways,
            // without the chain's multiplication by 1 (`scalar::powi` computes `1 * (x * x)`, which is
            // `x * x`). Correctly directed like the chain, not `*`'s one-ulp fast path: the square of a point
            // must lie inside the square of every interval containing it (inclusion monotonicity).
            let (lo, hi) = mul_both(a, a);
            let p = Interval::new(lo, hi);
            return if n < 0 { powi_recip(p, m, a, b) } else { p };
        }
        let dn = |x: f64| pow_chain(x, m, mul_dn);
        let up = |x: f64| pow_chain(x, m, mul_up);
        let p = if m & 1 == 0 {
            if a >= 0.0 {
                Interval::new(dn(a), up(b))
            } else if b <= 0.0 {
                Interval::new(dn(-b), up(-a))
            } else {
                Interval::new(0.0, up((-a).max(b)))
            }
        } else {
            let lo = if a >= 0.0 { dn(a) } else { -up(-a) };
            let hi = if b >= 0.0 { up(b) } else { -dn(-b) };
            Interval::new(lo, hi)
        };
        if n < 0 {
            powi_recip(p, m, a, b)
        } else {
            p
        }
    }

    /// `|self|` (exact).
    pub fn abs(self) -> Interval {
        let (a, b) = (self.lo, self.hi);
        if self.is_nan() {
            Interval::NAN
        } else if a >= 0.0 {
            self
        } else if b <= 0.0 {
            Interval::new(-b, -a)
        } else {
            Interval::new(0.0, (-a).max(b))
        }
    }

    /// `[sign(lo), sign(hi)]` (exact; [`scalar::sign`] is nondecreasing).
    pub fn sign(self) -> Interval {
        Interval::new(scalar::sign(self.lo), scalar::sign(self.hi))
    }

    /// The pointwise minimum `{min(x, y)}` (exact), containing [`scalar::min`].
    pub fn min(self, o: Interval) -> Interval {
        if self.is_nan() || o.is_nan() {
            return Interval::NAN;
        }
        Interval::new(self.lo.min(o.lo), self.hi.min(o.hi))
    }

    /// The pointwise maximum `{max(x, y)}` (exact), containing [`scalar::max`].
    pub fn max(self, o: Interval) -> Interval {
        if self.is_nan() || o.is_nan() {
            return Interval::NAN;
        }
        Interval::new(self.lo.max(o.lo), self.hi.max(o.hi))
    }
}

/// `1 / p` for the positive power `p = |x|^m` (signed) of the base `[a, b]` in [`Interval::powi`].
fn powi_recip(p: Interval, m: u32, a: f64, b: f64) -> Interval {
    if !p.is_nan() && (p.lo > 0.0 || p.hi < 0.0) && p.lo.is_finite() && p.hi.is_finite() {
        // One sign: the reciprocals of the endpoints, correctly directed (as the chain's products are; this
        // is not a hot path, so it keeps the tighter rounding rather than `/`'s one-ulp fast path).
        return Interval::new(div_dn(1.0, p.hi), div_up(1.0, p.lo));
    }
    if p.is_nan() || !(p.lo <= 0.0 && p.hi >= 0.0) || (p.lo == 0.0 && p.hi == 0.0) {
        return p.recip();
    }
    if m & 1 == 0 || a >= 0.0 {
        // Every f64 power is >= +0.0 (never -0.0): the reciprocals lie in (0, inf].
        Interval::new(
            if p.hi == f64::INFINITY {
                0.0
            } else {
                div_dn(1.0, p.hi)
            },
            f64::INFINITY,
        )
    } else if b < 0.0 {
        // Odd power of a negative base: every f64 power is <= -0.0, the reciprocals lie in [-inf, 0).
        Interval::new(
            f64::NEG_INFINITY,
            if p.lo == f64::NEG_INFINITY {
                0.0
            } else {
                div_up(1.0, p.lo)
            },
        )
    } else {
        Interval::ENTIRE
    }
}

impl std::ops::Add for Interval {
    type Output = Interval;
    /// See [`Interval::add`].
    #[inline(always)]
    fn add(self, o: Interval) -> Interval {
        Interval::add(self, o)
    }
}

impl std::ops::Sub for Interval {
    type Output = Interval;
    /// See [`Interval::sub`].
    #[inline(always)]
    fn sub(self, o: Interval) -> Interval {
        Interval::sub(self, o)
    }
}

impl std::ops::Mul for Interval {
    type Output = Interval;
    /// See [`Interval::mul`].
    #[inline(always)]
    fn mul(self, o: Interval) -> Interval {
        Interval::mul(self, o)
    }
}

impl std::ops::Div for Interval {
    type Output = Interval;
    /// See [`Interval::div`].
    #[inline(always)]
    fn div(self, o: Interval) -> Interval {
        Interval::div(self, o)
    }
}

impl std::ops::Neg for Interval {
    type Output = Interval;
    /// See [`Interval::neg`].
    #[inline(always)]
    fn neg(self) -> Interval {
        Interval::neg(self)
    }
}
