//! Directed rounding of decimal numerals to `f64`, from their text.
//!
//! A numeral such as `0.1`, `3.0000000000000001`, `1e-400` or `9007199254740993` denotes an exact rational
//! number, its mantissa digits times a power of ten. [`round_decimal`] reads that rational exactly (digits of
//! any length, exponents of any size) and returns three `f64`s: the nearest one (round-to-nearest-even, what
//! `str::parse::<f64>` and the Rust compiler give), the largest `f64` `<=` the rational and the smallest `f64`
//! `>=` it. The numeral is *exact* when it equals an `f64`; then all three coincide.
//!
//! Exactness is decided from the text, never from the `f64`: `3.0000000000000001` rounds to `3.0` but is not
//! `3`, so it is enclosed by `[3, next_up(3)]`, and `1e-400` rounds to `0.0` but is not zero, so it is
//! enclosed by `[0, 5e-324]` (the smallest positive subnormal).
//!
//! Overflow: a numeral beyond [`f64::MAX`] (for example `1e400`) has the enclosure `[f64::MAX, inf]`, and its
//! nearest `f64` is `inf` when it is at least `f64::MAX` plus half an ulp (IEEE 754 round-to-nearest).
//! Callers that need a finite value (the `rcbf_model!` macro does) reject a numeral whose nearest `f64` is
//! infinite.
//!
//! The comparison of the rational with a candidate `f64` is done in exact big-integer arithmetic on `u32`
//! limbs; no floating-point operation decides a direction.
//!
//! ```
//! use rcbf_interval::decimal::round_decimal;
//!
//! let r = round_decimal("0.1").unwrap();
//! assert_eq!(r.nearest, 0.1);
//! // 0.1f64 = 0.1000000000000000055511151231257827... lies above one tenth.
//! assert_eq!((r.down, r.up), (0.1f64.next_down(), 0.1));
//! assert!(!r.is_exact());
//! // 0.5 is an f64: a point.
//! assert!(round_decimal("0.5").unwrap().is_exact());
//! // Not 3, although its nearest f64 is 3.
//! let t = round_decimal("3.0000000000000001").unwrap();
//! assert_eq!((t.nearest, t.down, t.up), (3.0, 3.0, 3.0f64.next_up()));
//! ```

use crate::Interval;
use std::cmp::Ordering;

/// The three roundings of a decimal numeral (see the [module documentation](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rounded {
    /// The nearest `f64` (ties to even), the value `f64` code computes with.
    pub nearest: f64,
    /// The largest `f64` `<=` the numeral (`-inf` below `-f64::MAX`).
    pub down: f64,
    /// The smallest `f64` `>=` the numeral (`inf` above `f64::MAX`).
    pub up: f64,
}

impl Rounded {
    /// Whether the numeral equals an `f64` (then `down == nearest == up`).
    pub fn is_exact(&self) -> bool {
        self.down == self.up
    }

    /// The tightest interval of `f64` endpoints containing the numeral: `[down, up]`.
    pub fn enclosure(&self) -> Interval {
        Interval::new(self.down, self.up)
    }
}

/// Why a text is not a decimal numeral.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DecimalError {
    /// The text is not `[+-]digits[.digits][(e|E)[+-]digits]` with at least one mantissa digit.
    #[error("not a decimal number")]
    Malformed,
}

/// A decimal numeral read exactly: `(-1)^neg * digits * 10^exp`, `digits` without leading or trailing zeros
/// (empty for zero).
struct Parsed {
    neg: bool,
    digits: Vec<u8>,
    exp: i64,
}

/// Exponents are clamped to this magnitude while parsing: far beyond both overflow and underflow, and small
/// enough that adding a digit count cannot overflow `i64`.
const EXP_CLAMP: i64 = 1 << 52;

fn parse(text: &str) -> Result<Parsed, DecimalError> {
    let mut s = text.as_bytes();
    let mut neg = false;
    if let Some((&c, rest)) = s.split_first() {
        if c == b'-' || c == b'+' {
            neg = c == b'-';
            s = rest;
        }
    }
    let mut digits: Vec<u8> = Vec::new();
    let mut frac_len: i64 = 0;
    let mut seen_digit = false;
    let mut seen_point = false;
    let mut i = 0;
    while i < s.len() {
        let c = s[i];
        match c {
            b'0'..=b'9' => {
                seen_digit = true;
                if !(digits.is_empty() && c == b'0') {
                    digits.push(c - b'0');
                }
                if seen_point {
                    frac_len = frac_len.saturating_add(1);
                }
            }
            b'_' if seen_digit => {}
            b'.' if !seen_point => seen_point = true,
            b'e' | b'E' => break,
            _ => return Err(DecimalError::Malformed),
        }
        i += 1;
    }
    if !seen_digit {
        return Err(DecimalError::Malformed);
    }
    let mut exp: i64 = 0;
    if i < s.len() {
        // An exponent.
        i += 1;
        let mut eneg = false;
        if i < s.len() && (s[i] == b'-' || s[i] == b'+') {
            eneg = s[i] == b'-';
            i += 1;
        }
        let mut any = false;
        while i < s.len() {
            match s[i] {
                c @ b'0'..=b'9' => {
                    any = true;
                    exp = (exp * 10 + i64::from(c - b'0')).min(EXP_CLAMP);
                }
                b'_' => {}
                _ => return Err(DecimalError::Malformed),
            }
            i += 1;
        }
        if !any {
            return Err(DecimalError::Malformed);
        }
        if eneg {
            exp = -exp;
        }
    }
    // Leading zeros after the point were skipped but still counted in frac_len: the value is
    // digits * 10^(exp - frac_len) either way.
    let frac_len = frac_len.min(EXP_CLAMP);
    let mut exp = exp - frac_len;
    while digits.last() == Some(&0) {
        digits.pop();
        exp += 1;
    }
    if digits.is_empty() {
        exp = 0;
    }
    Ok(Parsed { neg, digits, exp })
}

/// A non-negative big integer, little-endian `u32` limbs.
#[derive(Clone, Debug)]
struct Big(Vec<u32>);

impl Big {
    fn from_u64(v: u64) -> Big {
        let mut b = Big(vec![v as u32, (v >> 32) as u32]);
        b.trim();
        b
    }

    fn from_digits(d: &[u8]) -> Big {
        let mut b = Big(Vec::new());
        let head = d.len() % 9;
        let (first, rest) = d.split_at(head);
        let chunk = |c: &[u8]| c.iter().fold(0u32, |a, &x| a * 10 + u32::from(x));
        if !first.is_empty() {
            b.mul_add_small(1, chunk(first));
        }
        for c in rest.chunks(9) {
            b.mul_add_small(1_000_000_000, chunk(c));
        }
        b
    }

    fn trim(&mut self) {
        while self.0.last() == Some(&0) {
            self.0.pop();
        }
    }

    /// `self = self * m + a`.
    fn mul_add_small(&mut self, m: u32, a: u32) {
        let mut carry = u64::from(a);
        for limb in &mut self.0 {
            let t = u64::from(*limb) * u64::from(m) + carry;
            *limb = t as u32;
            carry = t >> 32;
        }
        if carry != 0 {
            self.0.push(carry as u32);
        }
        self.trim();
    }

    fn mul_pow10(&mut self, mut k: u64) {
        while k >= 9 {
            self.mul_add_small(1_000_000_000, 0);
            k -= 9;
        }
        if k > 0 {
            self.mul_add_small(10u32.pow(k as u32), 0);
        }
    }

    fn shl(&mut self, bits: u64) {
        if self.0.is_empty() {
            return;
        }
        let limbs = (bits / 32) as usize;
        let r = (bits % 32) as u32;
        if r > 0 {
            let mut carry = 0u32;
            for limb in &mut self.0 {
                let t = (u64::from(*limb) << r) | u64::from(carry);
                *limb = t as u32;
                carry = (t >> 32) as u32;
            }
            if carry != 0 {
                self.0.push(carry);
            }
        }
        let mut v = vec![0u32; limbs];
        v.append(&mut self.0);
        self.0 = v;
    }

    fn cmp(&self, o: &Big) -> Ordering {
        self.0
            .len()
            .cmp(&o.0.len())
            .then_with(|| self.0.iter().rev().cmp(o.0.iter().rev()))
    }
}

/// `digits * 10^exp` (non-empty digits) against the finite positive `f64` `c`, exactly.
fn cmp_exact(digits: &[u8], exp: i64, c: f64) -> Ordering {
    let bits = c.to_bits();
    let eb = ((bits >> 52) & 0x7ff) as i64;
    let frac = bits & ((1u64 << 52) - 1);
    let (m, e) = if eb == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), eb - 1075)
    };
    let mut l = Big::from_digits(digits);
    let mut r = Big::from_u64(m);
    if exp >= 0 {
        l.mul_pow10(exp as u64);
    } else {
        r.mul_pow10(exp.unsigned_abs());
    }
    if e >= 0 {
        r.shl(e as u64);
    } else {
        l.shl(e.unsigned_abs());
    }
    l.cmp(&r)
}

/// The nearest, downward and upward `f64` roundings of a decimal numeral, read exactly from its text.
///
/// Accepts `[+-]digits[.digits][(e|E)[+-]digits]` (the mantissa may start or end with the point, `_` may
/// separate digits, as in Rust literals without a suffix); anything else is [`DecimalError::Malformed`].
/// See the [module documentation](self) for overflow and underflow.
pub fn round_decimal(text: &str) -> Result<Rounded, DecimalError> {
    let p = parse(text)?;
    let r = round_magnitude(&p.digits, p.exp);
    Ok(if p.neg {
        Rounded {
            nearest: -r.nearest,
            down: -r.up,
            up: -r.down,
        }
    } else {
        r
    })
}

/// Compares the exact values of two decimal numerals (see [`round_decimal`] for the accepted forms), for
/// example `"0.10000000000000001"` > `"0.1"`, although both round to the same `f64`.
pub fn compare(a: &str, b: &str) -> Result<Ordering, DecimalError> {
    let (a, b) = (parse(a)?, parse(b)?);
    let sign = |p: &Parsed| -> i8 {
        if p.digits.is_empty() {
            0
        } else if p.neg {
            -1
        } else {
            1
        }
    };
    let (sa, sb) = (sign(&a), sign(&b));
    if sa != sb || sa == 0 {
        return Ok(sa.cmp(&sb));
    }
    let mag = cmp_magnitudes(&a, &b);
    Ok(if sa < 0 { mag.reverse() } else { mag })
}

/// `|a|` against `|b|`, both nonzero.
fn cmp_magnitudes(a: &Parsed, b: &Parsed) -> Ordering {
    // |x| lies in [10^(k-1), 10^k) with k = exp + number of digits.
    let ka = a.exp + a.digits.len() as i64;
    let kb = b.exp + b.digits.len() as i64;
    if ka != kb {
        return ka.cmp(&kb);
    }
    // Equal k: the exponents differ by at most the digit counts, so scaling to a common exponent is cheap.
    let mut x = Big::from_digits(&a.digits);
    let mut y = Big::from_digits(&b.digits);
    if a.exp > b.exp {
        x.mul_pow10((a.exp - b.exp) as u64);
    } else {
        y.mul_pow10((b.exp - a.exp) as u64);
    }
    x.cmp(&y)
}

fn round_magnitude(digits: &[u8], exp: i64) -> Rounded {
    if digits.is_empty() {
        return Rounded {
            nearest: 0.0,
            down: 0.0,
            up: 0.0,
        };
    }
    let tiny = f64::from_bits(1);
    // The value lies in [10^(k-1), 10^k).
    let k = exp + digits.len() as i64;
    if k > 310 {
        // Above 10^309 > f64::MAX + ulp/2: overflows.
        return Rounded {
            nearest: f64::INFINITY,
            down: f64::MAX,
            up: f64::INFINITY,
        };
    }
    if k < -324 {
        // Below 10^-325 < 2^-1075 (half the smallest subnormal): rounds to zero, but is not zero.
        return Rounded {
            nearest: 0.0,
            down: 0.0,
            up: tiny,
        };
    }
    let text: String = digits
        .iter()
        .map(|&d| char::from(b'0' + d))
        .chain(format!("e{exp}").chars())
        .collect();
    // Rust's float parsing is correctly rounded (round-to-nearest-even) for any number of digits; the exact
    // comparison below decides the directed roundings, so this only has to give a neighbour of the value.
    let c: f64 = text.parse().unwrap_or(f64::NAN);
    if c.is_nan() {
        // Unreachable for the text built above; stay sound regardless.
        return Rounded {
            nearest: f64::NAN,
            down: f64::NEG_INFINITY,
            up: f64::INFINITY,
        };
    }
    if c == f64::INFINITY {
        return Rounded {
            nearest: c,
            down: f64::MAX,
            up: c,
        };
    }
    if c == 0.0 {
        return Rounded {
            nearest: 0.0,
            down: 0.0,
            up: tiny,
        };
    }
    match cmp_exact(digits, exp, c) {
        Ordering::Equal => Rounded {
            nearest: c,
            down: c,
            up: c,
        },
        Ordering::Less => {
            // c is the nearest, so the value lies in [c.next_down(), c); check the neighbour for robustness.
            let d = c.next_down();
            let down = if cmp_exact(digits, exp, d) == Ordering::Less {
                step_down_until_below(digits, exp, d)
            } else {
                d
            };
            Rounded {
                nearest: c,
                down,
                up: c,
            }
        }
        Ordering::Greater => {
            let u = c.next_up();
            let up = if u.is_finite() && cmp_exact(digits, exp, u) == Ordering::Greater {
                step_up_until_above(digits, exp, u)
            } else {
                u
            };
            Rounded {
                nearest: c,
                down: c,
                up,
            }
        }
    }
}

/// Defensive fallbacks, used only if the parsed neighbour were not adjacent to the value (never with a
/// correctly rounding parser): walk until the value is bracketed.
fn step_down_until_below(digits: &[u8], exp: i64, mut d: f64) -> f64 {
    while d > 0.0 && cmp_exact(digits, exp, d) == Ordering::Less {
        d = d.next_down();
    }
    d.max(0.0)
}

fn step_up_until_above(digits: &[u8], exp: i64, mut u: f64) -> f64 {
    while u.is_finite() && cmp_exact(digits, exp, u) == Ordering::Greater {
        u = u.next_up();
    }
    u
}

impl Interval {
    /// The tightest interval containing the real number a decimal numeral denotes, read exactly from its
    /// text (see [`decimal`](crate::decimal)): a point when the numeral equals an `f64`, else the two
    /// adjacent `f64`s around it. `"1e400"` gives `[f64::MAX, inf]`, `"1e-400"` gives `[0, 5e-324]`.
    ///
    /// ```
    /// use rcbf_interval::Interval;
    ///
    /// assert_eq!(Interval::from_decimal("0.25").unwrap(), Interval::point(0.25));
    /// let t = Interval::from_decimal("0.1").unwrap();
    /// assert!(t.lo < t.hi && t.contains(0.1));
    /// ```
    pub fn from_decimal(text: &str) -> Result<Interval, DecimalError> {
        round_decimal(text).map(|r| r.enclosure())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(s: &str) -> Rounded {
        round_decimal(s).unwrap()
    }

    #[test]
    fn big_integer_basics() {
        let mut b = Big::from_digits(&[1, 2, 3, 4, 5, 6, 7, 8, 9, 0, 1]);
        assert_eq!(b.0, vec![(12_345_678_901u64 & 0xffff_ffff) as u32, 2]);
        b.shl(33);
        let mut c = Big::from_u64(12_345_678_901);
        c.mul_add_small(2, 0);
        c.shl(32);
        assert_eq!(b.cmp(&c), Ordering::Equal);
        let mut t = Big::from_u64(1);
        t.mul_pow10(20);
        assert_eq!(t.cmp(&Big::from_digits(&[1; 1])), Ordering::Greater);
        let mut u = Big::from_digits(&[
            1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
        ]);
        u.trim();
        assert_eq!(t.cmp(&u), Ordering::Equal);
    }

    #[test]
    fn exact_comparison() {
        use Ordering::*;
        for (a, b, o) in [
            ("0.10000000000000001", "0.1", Greater),
            ("0.1", "0.10", Equal),
            ("-0.1", "-0.10000000000000001", Greater),
            ("1e-400", "0", Greater),
            ("-0.0", "0", Equal),
            ("-1", "1e-400", Less),
            ("100", "1e2", Equal),
            ("99.999", "1e2", Less),
            ("1e400", "1e399", Greater),
            ("123.456", "123.4560001", Less),
        ] {
            assert_eq!(compare(a, b), Ok(o), "{a} vs {b}");
            assert_eq!(compare(b, a), Ok(o.reverse()), "{b} vs {a}");
        }
        assert!(compare("x", "1").is_err());
    }

    #[test]
    fn parse_forms() {
        for s in [
            "1", "1.", ".5", "1e3", "1E+3", "2.5e-3", "-0.0", "+7", "1_000.5",
        ] {
            assert!(round_decimal(s).is_ok(), "{s}");
        }
        for s in [
            "", "-", ".", "e5", "1e", "1e+", "1.2.3", "0x10", "1f64", "inf", "NaN", "1 ",
        ] {
            assert_eq!(round_decimal(s), Err(DecimalError::Malformed), "{s}");
        }
        assert_eq!(r("1_000.5").nearest, 1000.5);
        assert_eq!(r(".5").nearest, 0.5);
        assert_eq!(r("1.").nearest, 1.0);
    }
}
