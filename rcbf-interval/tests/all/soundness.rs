//! Property tests: for every operation, many random boxes and points, the point value (plain `f64` operation
//! or `scalar` function) lies inside the interval result, exactly.

use crate::common;

use common::{accepts, gen_box, points, Rng};
use rcbf_interval::{scalar, Interval};

const BOXES: usize = 50_000;

/// Checks a unary operation; returns the number of (box, point) violations instead of panicking when
/// `count_only`, so that the harness itself can be tested.
///
/// `undefined_ok(x)` says whether the operation may declare its result on box `x` undefined (NaN endpoints)
/// because part of `x` is outside its domain; only then is an undefined result accepted for points where the
/// point value is defined.
fn unary_violations(
    seed: u64,
    iv_op: impl Fn(Interval) -> Interval,
    pt_op: impl Fn(f64) -> f64,
    gen: impl Fn(&mut Rng) -> Interval,
    undefined_ok: impl Fn(Interval) -> bool,
    count_only: bool,
    name: &str,
) -> usize {
    let mut r = Rng(seed);
    let mut pts = Vec::new();
    let mut bad = 0;
    for _ in 0..BOXES {
        let x = gen(&mut r);
        let y = iv_op(x);
        if y.is_nan() {
            assert!(
                undefined_ok(x),
                "{name}: undefined result {y:?} for x = {x:?}"
            );
            continue;
        }
        points(&mut r, x, &mut pts);
        for &p in &pts {
            let v = pt_op(p);
            if !accepts(y, v) {
                bad += 1;
                assert!(
                    count_only,
                    "{name}: {name}({p:e}) = {v:e} not in {y:?} for x = {x:?}"
                );
            }
        }
    }
    bad
}

fn never(_: Interval) -> bool {
    false
}

fn unary(name: &str, seed: u64, iv_op: impl Fn(Interval) -> Interval, pt_op: impl Fn(f64) -> f64) {
    unary_violations(seed, iv_op, pt_op, gen_box, never, false, name);
}

fn unary_domain(
    name: &str,
    seed: u64,
    iv_op: impl Fn(Interval) -> Interval,
    pt_op: impl Fn(f64) -> f64,
    gen: impl Fn(&mut Rng) -> Interval,
    undefined_ok: impl Fn(Interval) -> bool,
) {
    unary_violations(seed, iv_op, pt_op, gen, undefined_ok, false, name);
}

fn binary(
    name: &str,
    seed: u64,
    iv_op: impl Fn(Interval, Interval) -> Interval,
    pt_op: impl Fn(f64, f64) -> f64,
    gen_x: impl Fn(&mut Rng) -> Interval,
    gen_y: impl Fn(&mut Rng) -> Interval,
    undefined_ok: impl Fn(Interval, Interval) -> bool,
) {
    let mut r = Rng(seed);
    let (mut px, mut py) = (Vec::new(), Vec::new());
    let mut defined = 0;
    for _ in 0..BOXES {
        let x = gen_x(&mut r);
        let y = gen_y(&mut r);
        let z = iv_op(x, y);
        if z.is_nan() {
            assert!(
                undefined_ok(x, y),
                "{name}: undefined result {z:?} for x = {x:?}, y = {y:?}"
            );
            continue;
        }
        defined += 1;
        points(&mut r, x, &mut px);
        points(&mut r, y, &mut py);
        for (i, &p) in px.iter().enumerate() {
            // All pairs would be 36+; take a rotating subset plus the endpoint pairs.
            for (j, &q) in py.iter().enumerate() {
                if i < 2 || j < 2 || (i + j) % 3 == 0 {
                    let v = pt_op(p, q);
                    assert!(
                        accepts(z, v),
                        "{name}: {name}({p:e}, {q:e}) = {v:e} not in {z:?} for x = {x:?}, y = {y:?}"
                    );
                }
            }
        }
    }
    assert!(
        defined > BOXES / 4,
        "{name}: too few defined results ({defined})"
    );
}

fn never2(_: Interval, _: Interval) -> bool {
    false
}

#[test]
fn add_sub_mul_div() {
    let g = gen_box;
    binary("add", 1, |x, y| x + y, |p, q| p + q, g, g, never2);
    binary("sub", 2, |x, y| x - y, |p, q| p - q, g, g, never2);
    binary("mul", 3, |x, y| x * y, |p, q| p * q, g, g, never2);
    let zero_divisor = |_: Interval, y: Interval| y == Interval::ZERO;
    binary("div", 4, |x, y| x / y, |p, q| p / q, g, g, zero_divisor);
    // The methods agree with the operators.
    binary("add method", 1, Interval::add, |p, q| p + q, g, g, never2);
    binary(
        "div method",
        4,
        Interval::div,
        |p, q| p / q,
        g,
        g,
        zero_divisor,
    );
}

#[test]
fn neg_recip_sqr_abs_sign() {
    unary("neg", 5, |x| -x, |p| -p);
    unary("neg method", 5, Interval::neg, |p| -p);
    let zero = |x: Interval| x == Interval::ZERO;
    unary_domain("recip", 6, Interval::recip, scalar::recip, gen_box, zero);
    unary("sqr", 7, Interval::sqr, scalar::sqr);
    unary("abs", 8, Interval::abs, f64::abs);
    unary("sign", 9, Interval::sign, scalar::sign);
}

#[test]
fn powi() {
    for n in [
        -9, -7, -4, -3, -2, -1, 0, 1, 2, 3, 4, 5, 6, 7, 8, 13, 16, 31, -20,
    ] {
        let zero = |x: Interval| n < 0 && x == Interval::ZERO;
        let iv = |x: Interval| x.powi(n);
        unary_domain(
            "powi",
            (100 + n) as u64,
            iv,
            |p| scalar::powi(p, n),
            gen_box,
            zero,
        );
    }
}

#[test]
fn pow() {
    // Positive bases with moderate exponents (the interesting case), and arbitrary boxes.
    let pos = |r: &mut Rng| {
        let x = gen_box(r);
        let a = x.lo.abs().min(x.hi.abs());
        let b = x.lo.abs().max(x.hi.abs());
        if a > 0.0 {
            Interval::new(a, b)
        } else {
            Interval::new(r.mag(-3, -1), 1.0 + r.unit() * 10.0)
        }
    };
    let expo = |r: &mut Rng| {
        let a = r.unit() * 8.0 - 4.0;
        let b = a + r.unit() * r.mag(-12, 0);
        if r.int(0, 4) == 0 {
            Interval::point(r.int(-3, 3) as f64)
        } else {
            Interval::new(a, b)
        }
    };
    let base_out = |x: Interval, _: Interval| x.lo <= 0.0;
    binary("pow", 10, Interval::pow, scalar::pow, pos, expo, never2);
    binary(
        "pow any",
        11,
        Interval::pow,
        scalar::pow,
        pos,
        gen_box,
        never2,
    );
    binary(
        "pow any base",
        12,
        Interval::pow,
        scalar::pow,
        gen_box,
        expo,
        base_out,
    );
}

#[test]
fn sqrt_exp_ln() {
    let neg = |x: Interval| x.lo < 0.0;
    let nonpos = |x: Interval| x.lo <= 0.0;
    unary_domain("sqrt", 12, Interval::sqrt, f64::sqrt, gen_box, neg);
    unary("exp", 13, Interval::exp, f64::exp);
    unary_domain("ln", 14, Interval::ln, f64::ln, gen_box, nonpos);
    // Nonnegative boxes, so that sqrt is always and ln mostly defined.
    let abs_box = |r: &mut Rng| gen_box(r).abs();
    unary_domain("sqrt abs", 15, Interval::sqrt, f64::sqrt, abs_box, never);
    unary_domain("ln abs", 16, Interval::ln, f64::ln, abs_box, nonpos);
}

#[test]
fn trig() {
    unary("sin", 17, Interval::sin, f64::sin);
    unary("cos", 18, Interval::cos, f64::cos);
    unary("tan", 19, Interval::tan, f64::tan);
    unary("atan", 20, Interval::atan, f64::atan);
    unary("tanh", 21, Interval::tanh, f64::tanh);
    // The boxes exercise the non-trivial paths, not only the trivial bounds.
    let mut r = Rng(99);
    let (mut tan_finite, mut sin_tight, mut cos_tight) = (0, 0, 0);
    for _ in 0..BOXES {
        let x = gen_box(&mut r);
        tan_finite += x.tan().is_finite() as usize;
        sin_tight += (x.sin() != Interval::new(-1.0, 1.0)) as usize;
        cos_tight += (x.cos() != Interval::new(-1.0, 1.0)) as usize;
    }
    assert!(tan_finite > BOXES / 3 && sin_tight > BOXES / 2 && cos_tight > BOXES / 2);
}

#[test]
fn min_max() {
    binary(
        "min",
        22,
        Interval::min,
        scalar::min,
        gen_box,
        gen_box,
        never2,
    );
    binary(
        "max",
        23,
        Interval::max,
        scalar::max,
        gen_box,
        gen_box,
        never2,
    );
}

#[test]
fn nan_operands_give_nan() {
    let n = Interval::NAN;
    let x = Interval::new(1.0, 2.0);
    let un: [fn(Interval) -> Interval; 14] = [
        Interval::neg,
        Interval::recip,
        Interval::sqr,
        |v| v.powi(3),
        Interval::sqrt,
        Interval::exp,
        Interval::ln,
        Interval::sin,
        Interval::cos,
        Interval::tan,
        Interval::atan,
        Interval::tanh,
        Interval::abs,
        Interval::sign,
    ];
    for f in un {
        assert!(f(n).lo.is_nan() && f(n).hi.is_nan(), "{:?}", f(n));
    }
    let bin: [fn(Interval, Interval) -> Interval; 7] = [
        Interval::add,
        Interval::sub,
        Interval::mul,
        Interval::div,
        Interval::pow,
        Interval::min,
        Interval::max,
    ];
    for f in bin {
        for (a, b) in [(n, x), (x, n), (n, n)] {
            let z = f(a, b);
            assert!(z.lo.is_nan() && z.hi.is_nan(), "{z:?}");
        }
    }
    assert!(Interval::new(f64::NAN, 1.0).exp().is_nan());
    assert!(!Interval::new(1.0, f64::NAN).is_finite());
}

/// The harness detects unsound enclosures: naive versions that ignore interior extrema are caught.
#[test]
fn harness_catches_unsound_operations() {
    let naive_sin = |x: Interval| {
        let (a, b) = (x.lo.sin(), x.hi.sin());
        Interval::new(a.min(b), a.max(b))
    };
    let finite = |r: &mut Rng| {
        let x = gen_box(r);
        if x.is_finite() && x.width() < 6.0 {
            x
        } else {
            Interval::new(1.0, 2.0)
        }
    };
    assert!(unary_violations(30, naive_sin, f64::sin, finite, never, true, "naive sin") > 0);
    let naive_sqr = |x: Interval| Interval::new(x.lo * x.lo, x.hi * x.hi);
    assert!(
        unary_violations(
            31,
            naive_sqr,
            scalar::sqr,
            gen_box,
            never,
            true,
            "naive sqr"
        ) > 0
    );
    let naive_recip = |x: Interval| Interval::new(1.0 / x.hi, 1.0 / x.lo);
    assert!(
        unary_violations(
            32,
            naive_recip,
            scalar::recip,
            gen_box,
            never,
            true,
            "naive recip"
        ) > 0
    );
}

/// Error-free transforms, independent of the crate's: `a + b = s + e` (TwoSum) and `a * b = p + e` (Dekker with
/// Veltkamp's splitting), exact for operands and results away from overflow and underflow.
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let split = |x: f64| {
        let c = 134_217_729.0 * x;
        let h = c - (c - x);
        (h, x - h)
    };
    let p = a * b;
    let ((ah, al), (bh, bl)) = (split(a), split(b));
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

/// Whether the float `v` is `<=` the real `s + e` (`s` a float, `e` its exact error term, `|e| <= ulp(s)/2`).
fn below(v: f64, s: f64, e: f64) -> bool {
    v < s || (v == s && e >= 0.0)
}

/// Whether the float `v` is `>=` the real `s + e`.
fn above(v: f64, s: f64, e: f64) -> bool {
    v > s || (v == s && e <= 0.0)
}

/// The endpoint rules of `+ − × ÷` decided against the exact real result of the endpoint operation, not
/// against `f64` samples: for random boxes and points of magnitudes 1e-150..1e151 (where the transforms above
/// are exact), every bounding endpoint product, quotient and sum of the result lies on the right side of the
/// exact real value. This is the fast path's soundness (round to nearest, then one ulp outward; exact cases
/// kept) checked exactly; the quotient's exact value `a / c = q + r / c` with `r = a − q c` exact.
#[test]
fn basic_operations_bound_the_exact_real_endpoint_results() {
    let mut r = Rng(0x0F17_5A1E);
    let operand = |r: &mut Rng| -> Interval {
        let a = r.sign() * r.mag(-150, 150);
        match r.int(0, 3) {
            0 => Interval::point(a),
            // Short significands, so that exact products occur.
            1 => Interval::point((a * 64.0).round() / 64.0 + 1.0),
            _ => {
                let b = a + r.unit() * a.abs() * 2.0;
                Interval::new(a.min(b), a.max(b))
            }
        }
    };
    let mut checked = 0usize;
    for _ in 0..200_000 {
        let (x, y) = (operand(&mut r), operand(&mut r));
        let ends = |i: Interval| [i.lo, i.hi];
        // Sums: the extreme sums are lo + lo and hi + hi.
        let s = x + y;
        let (s0, e0) = two_sum(x.lo, y.lo);
        let (s1, e1) = two_sum(x.hi, y.hi);
        assert!(
            below(s.lo, s0, e0) && above(s.hi, s1, e1),
            "{x:?} + {y:?} = {s:?}"
        );
        let d = x - y;
        let (d0, f0) = two_sum(x.lo, -y.hi);
        let (d1, f1) = two_sum(x.hi, -y.lo);
        assert!(
            below(d.lo, d0, f0) && above(d.hi, d1, f1),
            "{x:?} - {y:?} = {d:?}"
        );
        // Products: every endpoint product lies inside.
        let p = x * y;
        for a in ends(x) {
            for b in ends(y) {
                let (q, e) = two_prod(a, b);
                assert!(
                    below(p.lo, q, e) && above(p.hi, q, e),
                    "{x:?} * {y:?} = {p:?} at {a} * {b}"
                );
            }
        }
        // Quotients (a divisor of one sign): a / b lies inside; with q = RN(a / b), a / b = q + r / b where
        // r = a - q b is exact, so the sign of (a / b - q) is the sign of r / b.
        if y.lo > 0.0 || y.hi < 0.0 {
            let qi = x / y;
            for a in ends(x) {
                for b in ends(y) {
                    let q = a / b;
                    let (h, l) = two_prod(q, b);
                    let rem = (a - h) - l;
                    let e = if b > 0.0 { rem } else { -rem };
                    assert!(
                        below(qi.lo, q, e) && above(qi.hi, q, e),
                        "{x:?} / {y:?} = {qi:?} at {a} / {b}"
                    );
                }
            }
        }
        // Exact cases stay exact: the sum of two points with no rounding error, the product of two points
        // with short significands.
        if x.is_point() && y.is_point() {
            if e0 == 0.0 {
                assert!(s.is_point(), "{x:?} + {y:?} = {s:?}");
            }
            let short = |v: f64| v.to_bits() & ((1 << 27) - 1) == 0;
            if short(x.lo) && short(y.lo) {
                assert!(p.is_point(), "{x:?} * {y:?} = {p:?}");
            }
        }
        checked += 1;
    }
    assert_eq!(checked, 200_000);
}
