//! Unit tests: outward rounding matters, special cases, domain errors, tightness.

use rcbf_interval::{scalar, Interval, IntervalError};
use std::f64::consts::{E, FRAC_PI_2, PI};

fn is_nan(x: Interval) -> bool {
    x.lo.is_nan() && x.hi.is_nan()
}

#[test]
fn one_third_needs_outward_rounding() {
    let q = 1.0f64 / 3.0;
    // The nearest quotient is strictly on one side of 1/3: 3 q - 1 is exactly nonzero.
    assert_ne!(3.0f64.mul_add(q, -1.0), 0.0);
    let r = Interval::point(1.0) / Interval::point(3.0);
    // The true 1/3 lies inside: 3 hi - 1 >= 0 and 3 lo - 1 <= 0, both computed exactly with fma.
    assert!(3.0f64.mul_add(r.hi, -1.0) >= 0.0);
    assert!(3.0f64.mul_add(r.lo, -1.0) <= 0.0);
    assert!(r.lo < r.hi);
    // And the enclosure is the documented one: the floats either side of the nearest quotient q (two ulps
    // wide; the fast path of `/` does not spend the residual that would decide which one is not needed).
    assert!(r.contains(q) && r.lo == q.next_down() && r.hi == q.next_up());
    // A point enclosure [q, q] misses 1/3: q is strictly below it, so the upper endpoint had to move up.
    assert!(3.0f64.mul_add(q, -1.0) < 0.0);
    assert!(r.hi > q);
}

#[test]
fn decimal_literals_need_widening() {
    let lit = |t: &str| Interval::from_decimal(t).unwrap();
    let s = lit("0.1") + lit("0.2");
    // The real 0.3 lies in [0.3f64, 0.3f64.next_up()]: 0.3f64 = 0.299999999999999988897769753748... is the
    // nearest double, just below 0.3 (its decimal expansion is exact; checked through 10 * 0.3f64 < 3 with fma).
    assert!(10.0f64.mul_add(0.3, -3.0) < 0.0);
    assert!(s.lo <= 0.3 && s.hi >= 0.3f64.next_up());
    // The plain f64 sum is neither the real 0.3 nor its nearest double.
    let p = 0.1 + 0.2;
    assert_ne!(p, 0.3);
    assert!(!Interval::point(p).contains(0.3));
    assert!(s.contains(p));
    assert!(s.intersect(lit("0.3")).is_some());
}

#[test]
fn literals() {
    let lit = |t: &str| Interval::from_decimal(t).unwrap();
    // 0.1f64 is above one tenth: the enclosure is [0.1f64.next_down(), 0.1f64].
    let l = lit("0.1");
    assert!(l.lo < 0.1 && 0.1 == l.hi);
    assert_eq!(l.lo.next_up(), 0.1);
    assert_eq!(lit("3"), Interval::point(3.0));
    assert_eq!(lit("-1e15"), Interval::point(-1e15));
    assert_eq!(lit("0.0"), Interval::ZERO);
    // 2^53 + 1 is not an f64.
    let big = 2f64.powi(53);
    assert_eq!(lit("9007199254740993"), Interval::new(big, big + 2.0));
    assert_eq!(lit("9007199254740992"), Interval::point(big));
    // Exact binary fractions are points.
    assert!(lit("0.5").is_point());
    assert_eq!(lit("1e400"), Interval::new(f64::MAX, f64::INFINITY));
    assert!(Interval::from_decimal("NaN").is_err());
}

#[test]
fn try_new_and_errors() {
    assert_eq!(Interval::try_new(1.0, 2.0), Ok(Interval::new(1.0, 2.0)));
    assert_eq!(
        Interval::try_new(f64::NEG_INFINITY, f64::INFINITY),
        Ok(Interval::ENTIRE)
    );
    assert_eq!(
        Interval::try_new(f64::NAN, 1.0),
        Err(IntervalError::NanEndpoint)
    );
    assert_eq!(
        Interval::try_new(0.0, f64::NAN),
        Err(IntervalError::NanEndpoint)
    );
    let e = Interval::try_new(2.0, 1.0).unwrap_err();
    assert_eq!(e, IntervalError::Inverted { lo: 2.0, hi: 1.0 });
    assert!(e.to_string().contains("inverted"));
    let _: &dyn std::error::Error = &e;
    assert!(IntervalError::NanEndpoint.to_string().contains("NaN"));
}

#[test]
fn queries() {
    let x = Interval::new(-1.0, 3.0);
    assert!(x.contains(-1.0) && x.contains(3.0) && !x.contains(3.0f64.next_up()));
    assert!(!x.contains(f64::NAN));
    assert!(x.is_finite() && !Interval::ENTIRE.is_finite() && !Interval::NAN.is_finite());
    assert!(Interval::point(2.0).is_point() && !x.is_point());
    assert_eq!(x.width(), 4.0);
    assert!(Interval::new(0.1, 0.3).width() >= 0.3 - 0.1);
    assert_eq!(Interval::ENTIRE.width(), f64::INFINITY);
    assert_eq!(x.mid(), 1.0);
    assert_eq!(Interval::ENTIRE.mid(), 0.0);
    assert_eq!(Interval::new(1.0, f64::INFINITY).mid(), f64::MAX);
    assert_eq!(Interval::new(-f64::MAX, f64::MAX).mid(), 0.0);
    let t = f64::from_bits(1);
    assert_eq!(Interval::point(t).mid(), t);
    assert_eq!(x.mag(), 3.0);
    assert_eq!(Interval::new(-5.0, 1.0).mag(), 5.0);
    assert_eq!(x.hull(Interval::point(7.0)), Interval::new(-1.0, 7.0));
    assert_eq!(
        x.intersect(Interval::new(2.0, 9.0)),
        Some(Interval::new(2.0, 3.0))
    );
    assert_eq!(x.intersect(Interval::new(4.0, 9.0)), None);
    assert!(x.intersect(Interval::NAN).unwrap().is_nan());
    assert!(Interval::new(0.0, 1.0).is_subset(x) && !x.is_subset(Interval::new(0.0, 1.0)));
    assert!(x.is_subset(Interval::ENTIRE) && !Interval::NAN.is_subset(Interval::ENTIRE));
    assert_eq!(Interval::ONE, Interval::point(1.0));
    assert_eq!(Interval::ZERO, Interval::point(0.0));
}

#[test]
fn exact_operations_stay_exact() {
    let p = Interval::point;
    assert_eq!(p(1.0) + p(2.0), p(3.0));
    assert_eq!(p(2.0) - p(2.0), Interval::ZERO);
    assert_eq!(p(1.5) * p(-4.0), p(-6.0));
    assert_eq!(p(1.0) / p(4.0), p(0.25));
    assert_eq!(p(9.0).sqrt(), p(3.0));
    assert_eq!(Interval::ZERO * Interval::ENTIRE, Interval::ZERO);
    assert_eq!(
        Interval::new(0.0, 1.0) * Interval::new(1.0, f64::INFINITY),
        Interval::new(0.0, f64::INFINITY)
    );
    assert_eq!(Interval::ZERO.exp(), Interval::ONE);
    assert_eq!(Interval::ONE.ln(), Interval::ZERO);
    assert_eq!(Interval::ZERO.sin(), Interval::ZERO);
    assert_eq!(Interval::ZERO.cos(), Interval::ONE);
    assert_eq!(Interval::ZERO.tan(), Interval::ZERO);
    assert_eq!(Interval::ZERO.atan(), Interval::ZERO);
    assert_eq!(Interval::ZERO.tanh(), Interval::ZERO);
    assert_eq!(p(2.0).pow(Interval::ZERO), Interval::ONE);
    assert_eq!(Interval::ONE.pow(p(0.7)), Interval::ONE);
    // Inexact results are strictly wider than a point.
    let s = p(0.1) + p(0.7);
    assert!(s.lo < s.hi && s.contains(0.1 + 0.7));
}

#[test]
fn powi_cases() {
    let x = Interval::new(-2.0, 3.0);
    assert_eq!(x.powi(2), Interval::new(0.0, 9.0));
    assert_eq!(x.powi(3), Interval::new(-8.0, 27.0));
    assert_eq!(x.powi(4), Interval::new(0.0, 81.0));
    assert_eq!(x.powi(0), Interval::ONE);
    assert_eq!(x.powi(1), x);
    assert_eq!(Interval::new(-3.0, -2.0).powi(2), Interval::new(4.0, 9.0));
    assert_eq!(
        Interval::new(-3.0, -2.0).powi(3),
        Interval::new(-27.0, -8.0)
    );
    // Negative powers.
    assert_eq!(Interval::new(2.0, 4.0).powi(-1), Interval::new(0.25, 0.5));
    assert_eq!(
        Interval::new(-4.0, -2.0).powi(-2),
        Interval::new(1.0 / 16.0, 0.25)
    );
    assert_eq!(
        Interval::new(-4.0, -2.0).powi(-1),
        Interval::new(-0.5, -0.25)
    );
    // Straddling zero with a negative power: even -> [1/h, inf]; odd -> ENTIRE.
    assert_eq!(x.powi(-2), Interval::new(1.0 / 9.0, f64::INFINITY));
    assert_eq!(x.powi(-3), Interval::ENTIRE);
    assert!(is_nan(Interval::ZERO.powi(-2)));
    // Inexact chains are enclosed: 1.1^10.
    let y = Interval::point(1.1).powi(10);
    assert!(y.contains(scalar::powi(1.1, 10)) && y.lo < y.hi);
    // Overflow.
    let z = Interval::new(1e200, 1e201).powi(2);
    assert_eq!(z.hi, f64::INFINITY);
    assert!(z.lo.is_finite() && z.lo >= 1e300);
    // scalar::powi.
    assert_eq!(scalar::powi(-2.0, 3), -8.0);
    assert_eq!(scalar::powi(-2.0, 4), 16.0);
    assert_eq!(scalar::powi(-2.0, -1), -0.5);
    assert_eq!(scalar::powi(5.0, 0), 1.0);
    assert_eq!(scalar::powi(0.0, -1), f64::INFINITY);
    assert!(scalar::powi(f64::NAN, 0).is_nan());
}

#[test]
fn scalar_functions() {
    assert_eq!(scalar::sign(-3.0), -1.0);
    assert_eq!(scalar::sign(0.0), 0.0);
    assert_eq!(scalar::sign(-0.0), 0.0);
    assert_eq!(scalar::sign(2.0), 1.0);
    assert!(scalar::sign(f64::NAN).is_nan());
    assert_eq!(scalar::min(1.0, 2.0), 1.0);
    assert_eq!(scalar::max(1.0, 2.0), 2.0);
    assert!(scalar::min(1.0, f64::NAN).is_nan() && scalar::max(f64::NAN, 1.0).is_nan());
    assert_eq!(scalar::pow(4.0, 0.5), 2.0);
    assert!(scalar::pow(0.0, 2.0).is_nan() && scalar::pow(-8.0, 1.0 / 3.0).is_nan());
    assert!(scalar::pow(1.0, f64::NAN).is_nan());
    assert_eq!(scalar::sqr(-3.0), 9.0);
    assert_eq!(scalar::recip(4.0), 0.25);
}

#[test]
fn division_by_zero_containing_intervals() {
    let pos = Interval::new(1.0, 2.0);
    let neg = Interval::new(-2.0, -1.0);
    let inf = f64::INFINITY;
    assert!(is_nan(pos / Interval::ZERO));
    assert!(is_nan(Interval::ZERO / Interval::ZERO));
    // A divisor with an endpoint 0 has both f64 zeros as points, so both infinities are f64 quotients
    // (`1 / -0.0 = -inf`, `1 / 0.0 = inf`): the result is ENTIRE, not the IEEE 1788 half-line
    // (`[1, 2] / [0, 4]` used to be `[0.25, inf]`, which misses `1 / -0.0`).
    assert_eq!(pos / Interval::new(0.0, 4.0), Interval::ENTIRE);
    assert_eq!(neg / Interval::new(0.0, 4.0), Interval::ENTIRE);
    assert_eq!(pos / Interval::new(-4.0, 0.0), Interval::ENTIRE);
    assert_eq!(neg / Interval::new(-4.0, 0.0), Interval::ENTIRE);
    assert!((pos / Interval::new(0.0, 4.0)).contains(1.0 / -0.0));
    assert!((pos / Interval::new(-4.0, 0.0)).contains(1.0 / 0.0));
    assert_eq!(pos / Interval::new(-1.0, 1.0), Interval::ENTIRE);
    assert_eq!(
        Interval::new(-1.0, 1.0) / Interval::new(0.0, 1.0),
        Interval::ENTIRE
    );
    assert_eq!(
        Interval::new(0.0, 1.0) / Interval::new(2.0, 4.0),
        Interval::new(0.0, 0.5)
    );
    assert_eq!(pos / Interval::new(2.0, inf), Interval::new(0.0, 1.0));
    assert_eq!(
        Interval::new(1.0, 2.0).recip(),
        Interval::new(0.5f64.next_down(), 1.0f64.next_up())
    );
    // The reciprocal of a point that is a power of two is exact.
    assert_eq!(Interval::point(4.0).recip(), Interval::point(0.25));
}

#[test]
fn domain_errors() {
    assert!(is_nan(Interval::new(-2.0, -1.0).sqrt()));
    assert!(is_nan(Interval::new(-1e-300, 4.0).sqrt()));
    assert_eq!(Interval::new(0.0, 4.0).sqrt(), Interval::new(0.0, 2.0));
    assert!(is_nan(Interval::new(0.0, 1.0).ln()));
    assert!(is_nan(Interval::new(-1.0, 1.0).ln()));
    assert!(is_nan(Interval::new(0.0, 1.0).pow(Interval::point(2.0))));
    assert!(is_nan(Interval::new(-1.0, 1.0).pow(Interval::point(2.0))));
    assert!(Interval::new(0.5, 2.0)
        .pow(Interval::new(-1.0, 1.0))
        .is_finite());
}

#[test]
fn sin_cos_tan() {
    let s = Interval::new(0.0, PI).sin();
    assert!(s.contains(1.0) && s.hi == 1.0);
    assert!(s.lo >= -1e-15 && s.lo <= 0.0);
    let s = Interval::new(-FRAC_PI_2 - 0.1, 0.0).sin();
    assert_eq!(s.lo, -1.0);
    assert!(s.hi == 0.0);
    let s = Interval::new(0.1, 0.2).sin();
    let (t0, t1) = (0.1f64.sin(), 0.2f64.sin());
    assert!(s.lo <= t0 && s.hi >= t1 && t0 - s.lo < 1e-16 && s.hi - t1 < 1e-15);
    assert_eq!(Interval::new(-10.0, 10.0).sin(), Interval::new(-1.0, 1.0));
    assert_eq!(
        Interval::new(1e7, 1e7 + 1.0).sin(),
        Interval::new(-1.0, 1.0)
    );
    assert_eq!(Interval::ENTIRE.sin(), Interval::new(-1.0, 1.0));
    // cos near 2 k pi reaches 1; near (2k + 1) pi reaches -1.
    for k in [-50.0, -1.0, 1.0, 3.0, 1000.0] {
        let c = 2.0 * k * PI;
        let x = Interval::new(c - 1e-6, c + 1e-6).cos();
        assert_eq!(x.hi, 1.0);
        assert!(x.lo > 0.999_999 && x.lo < 1.0);
        let y = Interval::new(c + PI - 1e-6, c + PI + 1e-6).cos();
        assert_eq!(y.lo, -1.0);
        assert!(y.hi < -0.999_999);
        // Away from extrema: a monotone piece.
        let z = Interval::new(c + 1.0, c + 2.0).cos();
        assert!(z.lo > -0.42 && z.hi < 0.55 && z.contains((c + 1.5).cos()));
    }
    assert_eq!(Interval::new(1.5, 1.6).tan(), Interval::ENTIRE);
    assert_eq!(Interval::new(-1.6, -1.5).tan(), Interval::ENTIRE);
    assert_eq!(
        Interval::new(3.0 * FRAC_PI_2 - 1e-3, 3.0 * FRAC_PI_2 + 1e-3).tan(),
        Interval::ENTIRE
    );
    let t = Interval::new(-1.0, 1.0).tan();
    assert!(t.is_finite() && t.contains(1.0f64.tan()) && t.hi - 1.0f64.tan() < 1e-14);
    let t = Interval::new(PI - 0.5, PI + 0.5).tan();
    assert!(t.is_finite() && t.contains(0.0) && t.lo < -0.54);
}

#[test]
fn atan_tanh_exp_ln_tightness() {
    let e = Interval::new(0.0, 1.0).exp();
    assert_eq!(e.lo, 1.0);
    assert!(e.contains(E) && (e.width() - (E - 1.0)).abs() < 1e-14);
    let l = Interval::new(1.0, E).ln();
    assert_eq!(l.lo, 0.0);
    assert!(l.contains(1.0) && (l.hi - 1.0).abs() < 1e-14);
    let a = Interval::ENTIRE.atan();
    assert!(a.lo <= -FRAC_PI_2 && a.hi >= FRAC_PI_2 && a.hi - FRAC_PI_2 < 1e-15);
    let t = Interval::ENTIRE.tanh();
    assert_eq!(t, Interval::new(-1.0, 1.0));
    let t = Interval::new(-0.5, 0.5).tanh();
    assert!(t.contains(0.5f64.tanh()) && t.hi - 0.5f64.tanh() < 1e-15);
    let x = Interval::new(-1000.0, 1000.0).exp();
    assert_eq!(x.lo, 0.0);
    assert_eq!(x.hi, f64::INFINITY);
    let p = Interval::point(2.0).pow(Interval::point(10.0));
    assert!(p.contains(1024.0) && p.width() < 1e-10);
}

#[test]
fn abs_sign_min_max() {
    assert_eq!(Interval::new(-3.0, 2.0).abs(), Interval::new(0.0, 3.0));
    assert_eq!(Interval::new(-3.0, -2.0).abs(), Interval::new(2.0, 3.0));
    assert_eq!(Interval::new(1.0, 2.0).abs(), Interval::new(1.0, 2.0));
    assert_eq!(Interval::new(-3.0, 2.0).sign(), Interval::new(-1.0, 1.0));
    assert_eq!(Interval::new(0.0, 2.0).sign(), Interval::new(0.0, 1.0));
    let (a, b) = (Interval::new(0.0, 5.0), Interval::new(1.0, 2.0));
    assert_eq!(a.min(b), Interval::new(0.0, 2.0));
    assert_eq!(a.max(b), Interval::new(1.0, 5.0));
    assert_eq!(-Interval::new(1.0, 2.0), Interval::new(-2.0, -1.0));
    assert_eq!(Interval::new(0.0, 1.0).sqr(), Interval::new(0.0, 1.0));
    assert_eq!(Interval::new(-1.0, 1.0).sqr(), Interval::new(0.0, 1.0));
    // Non-point products are widened by one ulp (exactness is checked only for points, where it is cheap).
    assert_eq!(
        Interval::new(-1.0, 1.0) * Interval::new(-1.0, 1.0),
        Interval::new((-1.0f64).next_down(), 1.0f64.next_up())
    );
    assert_eq!(
        Interval::point(2.0) * Interval::point(3.0),
        Interval::point(6.0)
    );
    assert_eq!(
        Interval::point(0.1) * Interval::new(0.0, 0.0),
        Interval::point(0.0)
    );
    assert_eq!(Interval::new(-3.0, -2.0).sqr(), Interval::new(4.0, 9.0));
}
