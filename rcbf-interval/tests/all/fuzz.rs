//! Fuzz targets for the interval layer, written as proptest properties over arbitrary `f64` endpoints (NaN,
//! ±inf, subnormals, huge values, signed zeros, values near multiples of pi/2 and near the trigonometric cut-off
//! 1e6) and arbitrary `i32` exponents.
//!
//! Every public operation of [`Interval`] and every function of [`scalar`] is called; the properties are:
//! * no panic, for any input (valid or not); `mid` of an inverted interval used to panic
//!   (`regression_mid_of_inverted_interval` at the end of this file);
//! * an operand with a NaN endpoint gives an undefined (NaN) result (crate docs, "Undefined results");
//! * for valid operands (no NaN, `lo <= hi`, at least one real point), the result is undefined only where the
//!   crate documents it (`sqrt` with `lo < 0`, `ln` with `lo <= 0`, `pow` with base `lo <= 0`, division and
//!   negative powers by `[0, 0]`); otherwise it is a valid interval that contains the point value (the `f64`
//!   operator or method, or the `scalar` function the crate names as the counterpart) at every sampled finite
//!   point of the operands, both signed zeros included: a finite or infinite point value must be inside, a
//!   NaN one only with a non-finite result (the crate's own soundness tests use the same rule).
//!
//! Number of cases per property: `PROPTEST_CASES` (default [`DEFAULT_CASES`], a few seconds in all in the dev
//! profile). Long run:
//!
//! ```sh
//! PROPTEST_CASES=1000000 cargo test --release -p rcbf-interval --test all fuzz::
//! ```
//!
//! Failures are not persisted (`failure_persistence: None`); a failing case found by a long run is minimised by
//! proptest, printed, and belongs in a regression test below.

use std::f64::consts::{FRAC_PI_2, PI};

use proptest::prelude::*;
use proptest::test_runner::Config;
use rcbf_interval::{scalar, Interval, IntervalError};

/// Cases per property when `PROPTEST_CASES` is not set.
const DEFAULT_CASES: u32 = 5000;

fn config() -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_CASES);
    let mut c = Config {
        failure_persistence: None,
        ..Config::with_cases(cases)
    };
    // A fixed seed unless PROPTEST_RNG_SEED is set, so that the suite (and CI) is deterministic; a long run
    // sets its own seed.
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        c.rng_seed = proptest::test_runner::RngSeed::Fixed(0x5EED_F022);
    }
    c
}

// ---------------------------------------------------------------------------------------------------------
// Strategies.

const SPECIAL: [f64; 40] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    -0.5,
    2.0,
    3.0,
    -3.0,
    f64::MIN_POSITIVE,
    -f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    1e-310,
    -1e-310,
    f64::EPSILON,
    f64::MAX,
    f64::MIN,
    1e300,
    -1e300,
    1e270,
    1e-270,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
    1e6,
    -1e6,
    1000000.0000000001,
    -1000000.0000000001,
    FRAC_PI_2,
    -FRAC_PI_2,
    PI,
    -PI,
    709.782712893384,
    710.0,
    -745.1332191019411,
    -746.0,
    9007199254740992.0,
    9007199254740993.0,
    4503599627370496.5,
];

/// One `f64ulp` step `k` times (down for negative `k`).
fn steps(mut x: f64, k: i32) -> f64 {
    for _ in 0..k.unsigned_abs() {
        x = if k > 0 { x.next_up() } else { x.next_down() };
    }
    x
}

/// Arbitrary `f64`s, weighted towards the values where interval code breaks.
fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -10.0..10.0f64,
        2 => (any::<bool>(), -320i32..309, 1.0..10.0f64)
            .prop_map(|(neg, e, m)| {
                let v = m * 10f64.powi(e);
                if neg { -v } else { v }
            }),
        2 => prop::sample::select(&SPECIAL[..]),
        1 => any::<f64>(),
        1 => any::<u64>().prop_map(f64::from_bits),
        2 => (-700_000i64..700_000, prop_oneof![Just(0i32), -3i32..4], prop_oneof![
                Just(0.0f64),
                -1e-6..1e-6f64,
            ])
            .prop_map(|(k, s, d)| steps(k as f64 * FRAC_PI_2 + d, s)),
        1 => (prop::sample::select(&SPECIAL[..]), -3i32..4).prop_map(|(v, s)| steps(v, s)),
    ]
}

fn sorted(a: f64, b: f64) -> Interval {
    if a.is_nan() || b.is_nan() {
        Interval::new(a, b)
    } else {
        Interval::new(a.min(b), a.max(b))
    }
}

/// Arbitrary intervals: mostly sorted pairs, points, near-points and one-sided boxes; some raw pairs (inverted
/// or with a NaN endpoint).
fn interval() -> impl Strategy<Value = Interval> {
    prop_oneof![
        4 => (float(), float()).prop_map(|(a, b)| sorted(a, b)),
        1 => (float(), float()).prop_map(|(a, b)| Interval::new(a, b)),
        2 => float().prop_map(Interval::point),
        2 => (float(), 0i32..6, 0i32..6).prop_map(|(c, d, u)| sorted(steps(c, -d), steps(c, u))),
        1 => (float(), 0.0..1e-3f64).prop_map(|(c, w)| sorted(c, c + w * c.abs().max(1.0))),
        1 => (float(), 0u8..5).prop_map(|(c, k)| match k {
            0 => sorted(0.0, c),
            1 => sorted(-0.0, c),
            2 => Interval::new(c, f64::INFINITY),
            3 => Interval::new(f64::NEG_INFINITY, c),
            _ => Interval::ENTIRE,
        }),
    ]
}

/// How to pick one sample point of an interval.
#[derive(Clone, Copy, Debug)]
struct Sample {
    mode: u8,
    frac: f64,
    ulps: i32,
    exp: i32,
}

fn samples() -> impl Strategy<Value = Vec<Sample>> {
    prop::collection::vec(
        (0u8..4, 0.0..=1.0f64, 0i32..4, -3i32..300).prop_map(|(mode, frac, ulps, exp)| Sample {
            mode,
            frac,
            ulps,
            exp,
        }),
        1..5,
    )
}

/// Whether an interval is a valid operand: no NaN, `lo <= hi`, and at least one real point (`[inf, inf]` and
/// `[-inf, -inf]` contain none).
fn valid(x: Interval) -> bool {
    !x.is_nan() && x.lo <= x.hi && x.lo < f64::INFINITY && x.hi > f64::NEG_INFINITY
}

/// Finite `f64` points of a valid `x`: its finite endpoints, `0` and `-0` if inside, and the sampled points.
fn points(x: Interval, s: &[Sample]) -> Vec<f64> {
    let mut out = Vec::new();
    for e in [x.lo, x.hi] {
        if e.is_finite() {
            out.push(e);
        }
    }
    if x.contains(0.0) {
        out.push(0.0);
        out.push(-0.0);
    }
    for smp in s {
        let p = if x.is_finite() {
            match smp.mode {
                0 => steps(x.lo, smp.ulps),
                1 => steps(x.hi, -smp.ulps),
                _ => x.lo * (1.0 - smp.frac) + x.hi * smp.frac,
            }
        } else {
            let base = if x.lo.is_finite() {
                x.lo
            } else if x.hi.is_finite() {
                x.hi
            } else {
                0.0
            };
            let d = (1.0 + 9.0 * smp.frac) * 10f64.powi(smp.exp);
            if smp.mode & 1 == 0 {
                base + d
            } else {
                base - d
            }
        };
        if p.is_finite() {
            out.push(p.clamp(x.lo, x.hi));
        }
    }
    out
}

/// The crate's rule for a point value against a defined enclosure: every non-NaN `f64` result, finite or
/// infinite (poles, overflow), is inside; a NaN one only with a non-finite result. Infinite point values used
/// to be accepted by any non-finite enclosure, which hid `[1, 1] / [-1, 0] = [-inf, -1]` missing
/// `1 / -0.0 = -inf`... and `1 / +0.0 = +inf` (`regression_poles_and_signed_zeros`).
fn accepts(iv: Interval, v: f64) -> bool {
    if v.is_nan() {
        !iv.is_finite()
    } else {
        iv.contains(v)
    }
}

fn show(x: Interval) -> String {
    format!("[{:e}, {:e}]", x.lo, x.hi)
}

/// Checks one unary operation on `x` (see the module documentation).
fn check_unary(
    name: &str,
    x: Interval,
    s: &[Sample],
    iv: impl Fn(Interval) -> Interval,
    pt: impl Fn(f64) -> f64,
    undefined_ok: impl Fn(Interval) -> bool,
) -> Result<(), TestCaseError> {
    let y = iv(x);
    if x.is_nan() {
        prop_assert!(
            y.is_nan(),
            "{name}: NaN operand {} gave {}",
            show(x),
            show(y)
        );
        return Ok(());
    }
    if !valid(x) {
        return Ok(());
    }
    if y.is_nan() {
        prop_assert!(
            undefined_ok(x),
            "{name}: undefined result {} for the valid operand {}",
            show(y),
            show(x)
        );
        return Ok(());
    }
    prop_assert!(
        y.lo <= y.hi,
        "{name}: inverted result {} for {}",
        show(y),
        show(x)
    );
    for p in points(x, s) {
        let v = pt(p);
        prop_assert!(
            accepts(y, v),
            "{name}: {name}({p:e}) = {v:e} not in {} for x = {}",
            show(y),
            show(x)
        );
    }
    Ok(())
}

/// The operands of a binary check: the intervals and the samples drawn in each.
#[derive(Clone, Copy)]
struct Operands<'a> {
    x: Interval,
    y: Interval,
    sx: &'a [Sample],
    sy: &'a [Sample],
}

/// Checks one binary operation on `(x, y)`; every endpoint pair and the sampled pairs.
fn check_binary(
    name: &str,
    Operands { x, y, sx, sy }: Operands<'_>,
    iv: impl Fn(Interval, Interval) -> Interval,
    pt: impl Fn(f64, f64) -> f64,
    undefined_ok: impl Fn(Interval, Interval) -> bool,
) -> Result<(), TestCaseError> {
    let z = iv(x, y);
    if x.is_nan() || y.is_nan() {
        prop_assert!(
            z.is_nan(),
            "{name}: NaN operand {} / {} gave {}",
            show(x),
            show(y),
            show(z)
        );
        return Ok(());
    }
    if !valid(x) || !valid(y) {
        return Ok(());
    }
    if z.is_nan() {
        prop_assert!(
            undefined_ok(x, y),
            "{name}: undefined result {} for the valid operands x = {}, y = {}",
            show(z),
            show(x),
            show(y)
        );
        return Ok(());
    }
    prop_assert!(
        z.lo <= z.hi,
        "{name}: inverted result {} for x = {}, y = {}",
        show(z),
        show(x),
        show(y)
    );
    let (px, py) = (points(x, sx), points(y, sy));
    for &p in &px {
        for &q in &py {
            let v = pt(p, q);
            prop_assert!(
                accepts(z, v),
                "{name}: {name}({p:e}, {q:e}) = {v:e} not in {} for x = {}, y = {}",
                show(z),
                show(x),
                show(y)
            );
        }
    }
    Ok(())
}

fn never(_: Interval) -> bool {
    false
}

fn never2(_: Interval, _: Interval) -> bool {
    false
}

fn is_zero(x: Interval) -> bool {
    x == Interval::ZERO
}

/// Every unary operation (and `powi` with exponent `n`) on `x`.
fn unary_ops(x: Interval, s: &[Sample], n: i32) -> Result<(), TestCaseError> {
    check_unary("neg", x, s, |v| -v, |p| -p, never)?;
    check_unary("neg method", x, s, Interval::neg, |p| -p, never)?;
    check_unary("recip", x, s, Interval::recip, scalar::recip, is_zero)?;
    check_unary("sqr", x, s, Interval::sqr, scalar::sqr, never)?;
    check_unary("abs", x, s, Interval::abs, f64::abs, never)?;
    check_unary("sign", x, s, Interval::sign, scalar::sign, never)?;
    check_unary(
        "powi",
        x,
        s,
        |v| v.powi(n),
        |p| scalar::powi(p, n),
        |v| n < 0 && is_zero(v),
    )?;
    check_unary("sqrt", x, s, Interval::sqrt, f64::sqrt, |v| v.lo < 0.0)?;
    check_unary("exp", x, s, Interval::exp, f64::exp, never)?;
    check_unary("ln", x, s, Interval::ln, f64::ln, |v| v.lo <= 0.0)?;
    check_unary("sin", x, s, Interval::sin, f64::sin, never)?;
    check_unary("cos", x, s, Interval::cos, f64::cos, never)?;
    check_unary("tan", x, s, Interval::tan, f64::tan, never)?;
    check_unary("atan", x, s, Interval::atan, f64::atan, never)?;
    check_unary("tanh", x, s, Interval::tanh, f64::tanh, never)?;
    Ok(())
}

/// The accessors and constructors on `x` (no panic for any input; their documented meaning for valid input).
fn accessors(x: Interval, s: &[Sample]) -> Result<(), TestCaseError> {
    let _ = (
        x.is_nan(),
        x.is_finite(),
        x.is_point(),
        x.mag(),
        x.width(),
        x.to_string(),
        format!("{x:?}"),
    );
    let t = Interval::try_new(x.lo, x.hi);
    match t {
        Ok(iv) => prop_assert!(!x.is_nan() && x.lo <= x.hi && iv == x),
        Err(IntervalError::NanEndpoint) => prop_assert!(x.is_nan()),
        Err(e @ IntervalError::Inverted { .. }) => {
            prop_assert!(!x.is_nan() && x.lo > x.hi);
            let _ = e.to_string();
        }
    }
    for e in [x.lo, x.hi] {
        // The exact decimal expansion of a finite f64 is exact; one more digit moves it off the f64.
        if e.is_finite() {
            let t = format!("{e:.1100e}");
            let r = rcbf_interval::decimal::round_decimal(&t).unwrap();
            prop_assert!(r.is_exact() && r.nearest == e, "{t} is not exact");
            let (mant, ex) = t.split_once('e').unwrap();
            let off = format!("{mant}1e{ex}");
            let r = rcbf_interval::decimal::round_decimal(&off).unwrap();
            prop_assert!(!r.is_exact() && r.nearest == e, "{off}");
            if e > 0.0 || (e == 0.0 && e.is_sign_positive()) {
                prop_assert!(r.down == e && r.up == e.next_up(), "{off}");
            } else {
                prop_assert!(r.up == e && r.down == e.next_down(), "{off}");
            }
        }
    }
    // `mid` of an inverted interval is NaN (`regression_mid_of_inverted_interval`).
    let _ = x.mid();
    if x.is_nan() {
        prop_assert!(x.mid().is_nan() && x.width().is_nan() && x.mag().is_nan());
        prop_assert!(!x.is_finite() && !x.is_point());
    }
    if !valid(x) {
        return Ok(());
    }
    let m = x.mid();
    prop_assert!(x.contains(m), "mid {m:e} not in {}", show(x));
    let w = x.width();
    prop_assert!(
        w >= 0.0 && w >= x.hi - x.lo,
        "width {w:e} of {} below hi - lo",
        show(x)
    );
    let mag = x.mag();
    prop_assert!(mag >= x.lo.abs() && mag >= x.hi.abs());
    for p in points(x, s) {
        prop_assert!(x.contains(p));
        prop_assert!(p.abs() <= mag);
    }
    Ok(())
}

/// The set operations on `(x, y)`.
fn set_ops(x: Interval, y: Interval, sx: &[Sample], sy: &[Sample]) -> Result<(), TestCaseError> {
    let h = x.hull(y);
    let i = x.intersect(y);
    let sub = x.is_subset(y);
    if x.is_nan() || y.is_nan() {
        prop_assert!(h.is_nan());
        prop_assert!(matches!(i, Some(v) if v.is_nan()));
        return Ok(());
    }
    if !valid(x) || !valid(y) {
        return Ok(());
    }
    prop_assert!(x.is_subset(h) && y.is_subset(h));
    let (px, py) = (points(x, sx), points(y, sy));
    for &p in px.iter().chain(&py) {
        prop_assert!(h.contains(p));
        let both = x.contains(p) && y.contains(p);
        match i {
            Some(v) => {
                prop_assert!(v.lo <= v.hi && v.is_subset(x) && v.is_subset(y));
                prop_assert_eq!(v.contains(p), both);
            }
            None => prop_assert!(!both, "intersect None but {p:e} is in both"),
        }
    }
    if sub {
        for &p in &px {
            prop_assert!(y.contains(p), "is_subset but {p:e} is not in y");
        }
    }
    Ok(())
}

fn binary_ops(x: Interval, y: Interval, sx: &[Sample], sy: &[Sample]) -> Result<(), TestCaseError> {
    let div0 = |_: Interval, d: Interval| is_zero(d);
    let o = Operands { x, y, sx, sy };
    check_binary("add", o, |a, b| a + b, |p, q| p + q, never2)?;
    check_binary("sub", o, |a, b| a - b, |p, q| p - q, never2)?;
    check_binary("mul", o, |a, b| a * b, |p, q| p * q, never2)?;
    check_binary("div", o, |a, b| a / b, |p, q| p / q, div0)?;
    check_binary("add method", o, Interval::add, |p, q| p + q, never2)?;
    check_binary("sub method", o, Interval::sub, |p, q| p - q, never2)?;
    check_binary("mul method", o, Interval::mul, |p, q| p * q, never2)?;
    check_binary("div method", o, Interval::div, |p, q| p / q, div0)?;
    check_binary("min", o, Interval::min, scalar::min, never2)?;
    check_binary("max", o, Interval::max, scalar::max, never2)?;
    check_binary("pow", o, Interval::pow, scalar::pow, |b, _| b.lo <= 0.0)?;
    set_ops(x, y, sx, sy)
}

/// Positive bases and moderate exponents: the part of `pow` where the result is neither NaN nor trivial.
fn pos_base() -> impl Strategy<Value = Interval> {
    prop_oneof![
        interval().prop_map(|x| {
            let (a, b) = (x.lo.abs(), x.hi.abs());
            if a > 0.0 && b > 0.0 {
                sorted(a, b)
            } else {
                Interval::new(0.5, 3.0)
            }
        }),
        (1e-3..1e3f64, 1.0..4.0f64).prop_map(|(a, r)| Interval::new(a, a * r)),
    ]
}

fn exponent() -> impl Strategy<Value = Interval> {
    prop_oneof![
        (-40.0..40.0f64, 0.0..2.0f64).prop_map(|(a, w)| Interval::new(a, a + w)),
        (-5i32..6).prop_map(|k| Interval::point(k as f64)),
        interval(),
    ]
}

/// The `scalar` functions on arbitrary `f64`s: their documented values.
fn scalar_fns(a: f64, b: f64, n: i32) -> Result<(), TestCaseError> {
    let sg = scalar::sign(a);
    if a.is_nan() {
        prop_assert!(sg.is_nan());
    } else {
        prop_assert!(sg == 0.0 || sg == 1.0 || sg == -1.0);
        prop_assert_eq!(sg == 0.0, a == 0.0);
    }
    let pw = scalar::powi(a, n);
    if a.is_nan() {
        prop_assert!(pw.is_nan());
    } else if n == 0 {
        prop_assert_eq!(pw, 1.0);
    }
    let pf = scalar::pow(a, b);
    if a > 0.0 && !b.is_nan() {
        prop_assert!(pf.to_bits() == a.powf(b).to_bits() || (pf.is_nan() && a.powf(b).is_nan()));
    } else {
        prop_assert!(pf.is_nan());
    }
    prop_assert!(scalar::sqr(a).to_bits() == (a * a).to_bits() || a.is_nan());
    prop_assert!(scalar::recip(a).to_bits() == (1.0 / a).to_bits() || a.is_nan());
    let (mn, mx) = (scalar::min(a, b), scalar::max(a, b));
    if a.is_nan() || b.is_nan() {
        prop_assert!(mn.is_nan() && mx.is_nan());
    } else {
        prop_assert!(mn <= mx && (mn == a || mn == b) && (mx == a || mx == b));
    }
    Ok(())
}

fn any_exponent() -> impl Strategy<Value = i32> {
    prop_oneof![
        4 => -8i32..9,
        1 => -64i32..65,
        1 => any::<i32>(),
        1 => prop::sample::select(vec![i32::MIN, i32::MAX, i32::MIN + 1, 1 << 30, -(1 << 30)]),
    ]
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn fuzz_unary(x in interval(), s in samples(), n in any_exponent()) {
        unary_ops(x, &s, n)?;
        accessors(x, &s)?;
    }

    #[test]
    fn fuzz_binary(x in interval(), y in interval(), sx in samples(), sy in samples()) {
        binary_ops(x, y, &sx, &sy)?;
    }

    #[test]
    fn fuzz_pow(x in pos_base(), y in exponent(), sx in samples(), sy in samples()) {
        check_binary("pow", Operands { x, y, sx: &sx, sy: &sy }, Interval::pow, scalar::pow, |b, _| b.lo <= 0.0)?;
    }

    #[test]
    fn fuzz_scalar(a in float(), b in float(), n in any_exponent()) {
        scalar_fns(a, b, n)?;
    }
}

/// `Interval::mid` panicked on an inverted interval: `m.clamp(lo, hi)` panicked when `lo > hi`
/// ("min > max, or either was NaN"). Every other operation returns some value for an inverted interval (the
/// crate documents that operations assume valid operands; `try_new` rejects these endpoints). Found by
/// `fuzz_unary` with `x = [5.04, 0.1]`.
#[test]
// Fixed: `mid` of an inverted interval is NaN; kept as a regression test.
fn regression_mid_of_inverted_interval() {
    assert!(Interval::new(1.0, 0.0).mid().is_nan());
}

/// Poles and signed zeros: the `f64` quotient by `-0.0` or `+0.0` is an infinity of either sign, and every
/// divisor with an endpoint `0` has both zeros as `f64` points. Before the fix, `[1, 1] / [-1, 0]` was
/// `[-inf, -1]`, which misses `1 / +0.0 = +inf` (and `[1, 1] / [0, 1] = [1, inf]` missed `1 / -0.0`).
#[test]
fn regression_poles_and_signed_zeros() {
    let one = Interval::ONE;
    for d in [
        Interval::new(-1.0, 0.0),
        Interval::new(-1.0, -0.0),
        Interval::new(0.0, 1.0),
        Interval::new(-0.0, 1.0),
        Interval::new(-1.0, 1.0),
    ] {
        for z in [0.0, -0.0] {
            let q = one / d;
            assert!(
                q.contains(1.0 / z),
                "1 / {z:?} = {} not in {q} for {d}",
                1.0 / z
            );
            assert!(d.recip().contains(scalar::recip(z)));
        }
    }
    // Negative powers at zero: scalar::powi(±0, -n) = +inf; a negative base whose odd power underflows to
    // -0.0 gives -inf.
    for n in [-1, -2, -3] {
        for x in [
            Interval::new(-1.0, 0.0),
            Interval::new(0.0, 1.0),
            Interval::new(-1.0, 1.0),
        ] {
            for z in [0.0, -0.0] {
                let v = scalar::powi(z, n);
                assert!(
                    x.powi(n).contains(v),
                    "powi({z:?}, {n}) = {v} not in {}",
                    x.powi(n)
                );
            }
        }
    }
    let t = Interval::new(-1e-200, -1e-300);
    assert_eq!(scalar::powi(-1e-200, -3), f64::NEG_INFINITY);
    assert!(t.powi(-3).contains(f64::NEG_INFINITY) && t.powi(-3).hi < 0.0);
    // Even powers stay one-sided: every f64 result is positive.
    assert_eq!(Interval::new(-1.0, 2.0).powi(-2).hi, f64::INFINITY);
    assert_eq!(Interval::new(-1.0, 2.0).powi(-2).lo, 0.25);
    // 0 / 0 is NaN in f64: no claim, and the enclosure is not finite.
    assert!(!(Interval::new(0.0, 1.0) / Interval::new(0.0, 1.0)).is_finite());
}
