//! Directed rounding of decimal numerals from their text (`rcbf_interval::decimal`): exact cases, halfway
//! cases, numerals whose nearest `f64` is an integer or zero, overflow, and very long digit strings. The
//! directions are checked against exact integer arithmetic (an FMA whose exact result is an integer has the
//! sign of that integer), never against the code under test.

use rcbf_interval::decimal::{round_decimal, Rounded};
use rcbf_interval::Interval;

fn r(s: &str) -> Rounded {
    round_decimal(s).unwrap_or_else(|e| panic!("{s}: {e}"))
}

fn triple(s: &str) -> (f64, f64, f64) {
    let x = r(s);
    (x.down, x.nearest, x.up)
}

#[test]
fn exact_numerals_are_points() {
    for (s, v) in [
        ("0", 0.0),
        ("0.0", 0.0),
        ("3", 3.0),
        ("3.0", 3.0),
        ("0.5", 0.5),
        ("-2.25", -2.25),
        ("1e22", 1e22),
        ("0.000244140625", 2f64.powi(-12)),
        ("9007199254740992", 2f64.powi(53)),
        ("1000e-3", 1.0),
        ("0e999999999999999999999", 0.0),
        ("179769313486231570814527423731704356798070567525844996598917476803157260780028538760589558632766878171540458953514382464234321326889464182768467546703537516986049910576551282076245490090389328944075868508455133942304583236903222948165808559332123348274797826204144723168738177180919299881250404026184124858368", f64::MAX),
    ] {
        assert_eq!(triple(s), (v, v, v), "{s}");
        assert!(r(s).is_exact());
        assert_eq!(Interval::from_decimal(s).unwrap(), Interval::point(v));
    }
}

#[test]
fn tenths_and_twentieths_are_enclosed() {
    // 0.1f64 > 1/10 exactly: 10 * 0.1f64 - 1 > 0 (the FMA's exact result is 10 * 0.1f64 - 1, a nonzero
    // multiple of 2^-55, and rounding keeps its sign).
    assert!(10.0f64.mul_add(0.1, -1.0) > 0.0);
    assert_eq!(triple("0.1"), (0.1f64.next_down(), 0.1, 0.1));
    for (s, num, den) in [
        ("0.1", 1.0, 10.0f64),
        ("0.05", 1.0, 20.0),
        ("0.15", 3.0, 20.0),
        ("0.3", 3.0, 10.0),
    ] {
        let x = r(s);
        assert!(!x.is_exact(), "{s}");
        assert_eq!(x.up, x.down.next_up(), "{s}: not the tightest enclosure");
        // down <= num/den <= up, decided exactly.
        assert!(
            den.mul_add(x.down, -num) < 0.0,
            "{s}: down above the decimal"
        );
        assert!(den.mul_add(x.up, -num) > 0.0, "{s}: up below the decimal");
        assert!(x.nearest == x.down || x.nearest == x.up);
        assert_eq!(x.nearest, s.parse::<f64>().unwrap());
        let n = r(&format!("-{s}"));
        assert_eq!((n.down, n.nearest, n.up), (-x.up, -x.nearest, -x.down));
    }
}

#[test]
fn numerals_next_to_an_integer_are_not_that_integer() {
    // 3.0000000000000001 rounds to 3 but exceeds it.
    assert_eq!(triple("3.0000000000000001"), (3.0, 3.0, 3.0f64.next_up()));
    // 0.99999999999999999 rounds to 1 but is below it.
    assert_eq!(
        triple("0.99999999999999999"),
        (1.0f64.next_down(), 1.0, 1.0)
    );
    // 2^53 + 1 is a tie between 2^53 and 2^53 + 2; nearest-even picks 2^53.
    let b = 2f64.powi(53);
    assert_eq!(triple("9007199254740993"), (b, b, b + 2.0));
    // 2^53 + 3 is a tie between 2^53 + 2 and 2^53 + 4; nearest-even picks 2^53 + 4.
    assert_eq!(triple("9007199254740995"), (b + 2.0, b + 4.0, b + 4.0));
    // Just above the tie 2^53 + 1: rounds up to 2^53 + 2.
    assert_eq!(
        triple("9007199254740993.0000000000000000000001"),
        (b, b + 2.0, b + 2.0)
    );
    // Just below it: rounds down.
    assert_eq!(
        triple("9007199254740992.9999999999999999999999"),
        (b, b, b + 2.0)
    );
    // 1e23 is not an f64 (1e23f64 = 99999999999999991611392).
    assert_eq!(triple("1e23"), (1e23, 1e23, 1e23f64.next_up()));
    assert_eq!(
        triple("100000000000000000000000"),
        (1e23, 1e23, 1e23f64.next_up())
    );
}

#[test]
fn underflow_is_not_zero() {
    let tiny = f64::from_bits(1);
    assert_eq!(triple("1e-400"), (0.0, 0.0, tiny));
    assert_eq!(
        Interval::from_decimal("1e-400").unwrap(),
        Interval::new(0.0, tiny)
    );
    let n = r("-1e-400");
    assert_eq!((n.down, n.up), (-tiny, 0.0));
    assert!(n.nearest == 0.0 && !n.is_exact());
    assert_eq!(triple("1e-99999999999999999999999"), (0.0, 0.0, tiny));
    // Between 0 and the smallest subnormal, above half of it: rounds to it.
    assert_eq!(triple("3e-324"), (0.0, tiny, tiny));
    assert_eq!(triple("2e-324"), (0.0, 0.0, tiny));
}

#[test]
fn overflow_encloses_as_max_to_infinity() {
    let inf = f64::INFINITY;
    assert_eq!(triple("1e400"), (f64::MAX, inf, inf));
    assert_eq!(triple("1e99999999999999999999"), (f64::MAX, inf, inf));
    let n = r("-1e400");
    assert_eq!((n.down, n.nearest, n.up), (-inf, -inf, -f64::MAX));
    // Above MAX but below MAX + ulp/2: the nearest is MAX, the enclosure reaches infinity.
    assert_eq!(triple("1.7976931348623158e308"), (f64::MAX, f64::MAX, inf));
    // Below MAX.
    assert_eq!(
        triple("1.7976931348623157e308"),
        (f64::MAX.next_down(), f64::MAX, f64::MAX)
    );
}

/// The decimal digits of 5^k, most significant first (schoolbook, independent of the code under test).
fn pow5_digits(k: u32) -> String {
    let mut d = vec![1u8]; // little-endian digits
    for _ in 0..k {
        let mut carry = 0;
        for x in d.iter_mut() {
            let t = *x * 5 + carry;
            *x = t % 10;
            carry = t / 10;
        }
        while carry > 0 {
            d.push(carry % 10);
            carry /= 10;
        }
    }
    d.iter().rev().map(|&x| char::from(b'0' + x)).collect()
}

#[test]
fn very_long_digit_strings() {
    // 2^-1074 = 5^1074 * 10^-1074 exactly: 751 significant digits.
    let tiny = f64::from_bits(1);
    let digits = pow5_digits(1074);
    assert_eq!(digits.len(), 751);
    let exact = format!("{digits}e-1074");
    assert_eq!(triple(&exact), (tiny, tiny, tiny));
    // The same with a 1 appended far beyond: just above 2^-1074.
    let above = format!("{digits}000000000000000000001e-1095");
    assert_eq!(triple(&above), (tiny, tiny, 2.0 * tiny));
    // 2^-1075 exactly (half the smallest subnormal): a tie, rounds to even (zero), enclosure [0, tiny].
    let half = format!("{}e-1075", pow5_digits(1075));
    assert_eq!(triple(&half), (0.0, 0.0, tiny));
    // 1 followed by 5000 zeros after the point and then a 1: just above 1.
    let long = format!("1.{}1", "0".repeat(5000));
    assert_eq!(triple(&long), (1.0, 1.0, 1.0f64.next_up()));
    let long = format!("0.{}", "9".repeat(5000));
    assert_eq!(triple(&long), (1.0f64.next_down(), 1.0, 1.0));
    // Leading zeros do not matter.
    let lead = format!("{}0.5", "0".repeat(3000));
    assert_eq!(triple(&lead), (0.5, 0.5, 0.5));
}

#[test]
fn exact_expansions_of_random_floats_round_trip() {
    // Splitmix64.
    let mut s = 0x1234_5678u64;
    let mut next = || {
        s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    for _ in 0..300 {
        let x = f64::from_bits(next() >> 1);
        if !x.is_finite() || x == 0.0 {
            continue;
        }
        // Rust prints the exact binary value when given enough digits (at most 767 significant ones).
        let t = format!("{x:.800e}");
        assert_eq!(triple(&t), (x, x, x), "{t}");
        let (m, e) = t.split_once('e').unwrap();
        let above = format!("{m}1e{e}");
        assert_eq!(triple(&above), (x, x, x.next_up()), "{above}");
        // The negation of a numeral just above x.
        let below = format!("-{m}1e{e}");
        assert_eq!(triple(&below), (-x.next_up(), -x, -x));
    }
}
