//! Shared test helpers: a splitmix64 generator and random boxes of many shapes.

#![allow(dead_code)]

use rcbf_interval::Interval;
use std::f64::consts::FRAC_PI_2;

/// Splitmix64.
pub(crate) struct Rng(pub(crate) u64);

impl Rng {
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)`.
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform integer in `[lo, hi]`.
    pub(crate) fn int(&mut self, lo: i64, hi: i64) -> i64 {
        lo + (self.next_u64() % (hi - lo + 1) as u64) as i64
    }
    pub(crate) fn sign(&mut self) -> f64 {
        if self.next_u64() & 1 == 0 {
            1.0
        } else {
            -1.0
        }
    }
    /// A positive number with a log-uniform magnitude `10^[e0, e1]`.
    pub(crate) fn mag(&mut self, e0: i64, e1: i64) -> f64 {
        let e = self.int(e0, e1);
        (1.0 + 9.0 * self.unit()) * 10f64.powi(e as i32)
    }
}

fn steps(mut x: f64, k: i64) -> f64 {
    for _ in 0..k.abs() {
        x = if k > 0 { x.next_up() } else { x.next_down() };
    }
    x
}

fn sorted(a: f64, b: f64) -> Interval {
    Interval::new(a.min(b), a.max(b))
}

/// A random box: tiny, point, moderate, straddling zero, negative, positive, huge (up to 1e10), near
/// multiples of pi/2, with zero endpoints, wide, near underflow, or unbounded.
pub(crate) fn gen_box(r: &mut Rng) -> Interval {
    match r.int(0, 12) {
        0 => {
            let c = r.sign() * r.mag(-8, 8);
            Interval::new(steps(c, -r.int(0, 4)), steps(c, r.int(0, 4)))
        }
        1 => Interval::point(r.sign() * r.mag(-6, 6)),
        2 => sorted(20.0 * r.unit() - 10.0, 20.0 * r.unit() - 10.0),
        3 => Interval::new(-r.mag(-4, 3), r.mag(-4, 3)),
        4 => sorted(-r.mag(-6, 6), -r.mag(-6, 6)),
        5 => sorted(r.mag(-6, 6), r.mag(-6, 6)),
        6 => sorted(r.sign() * r.mag(0, 10), r.sign() * r.mag(0, 10)),
        7 | 8 => {
            // Near a multiple of pi/2, sometimes far out.
            let k = if r.int(0, 3) == 0 {
                r.int(-600_000, 600_000)
            } else {
                r.int(-40, 40)
            } as f64;
            let c = k * FRAC_PI_2 + r.sign() * r.mag(-16, -2) * (r.int(0, 1) as f64);
            match r.int(0, 3) {
                0 => Interval::new(c, steps(c, r.int(0, 3))),
                1 => Interval::new(c - r.mag(-15, 0), c),
                2 => Interval::new(c, c + r.mag(-15, 0)),
                _ => Interval::new(c - r.mag(-15, -1), c + r.mag(-15, -1)),
            }
        }
        9 => match r.int(0, 3) {
            0 => Interval::new(0.0, r.mag(-6, 6)),
            1 => Interval::new(-r.mag(-6, 6), 0.0),
            2 => Interval::ZERO,
            _ => Interval::new(
                -f64::from_bits(r.int(1, 1000) as u64),
                f64::from_bits(r.int(1, 9) as u64),
            ),
        },
        10 => Interval::new(-1e3 * r.unit(), 1e3 * r.unit()),
        11 => sorted(r.sign() * r.mag(-300, -150), r.sign() * r.mag(-300, -150)),
        _ => match r.int(0, 2) {
            0 => Interval::ENTIRE,
            1 => Interval::new(r.sign() * r.mag(-3, 3), f64::INFINITY),
            _ => Interval::new(f64::NEG_INFINITY, r.sign() * r.mag(-3, 3)),
        },
    }
}

/// Finite `f64` points of `x`: its finite endpoints, 0 if inside, and random points.
pub(crate) fn points(r: &mut Rng, x: Interval, out: &mut Vec<f64>) {
    out.clear();
    for e in [x.lo, x.hi] {
        if e.is_finite() {
            out.push(e);
        }
    }
    if x.contains(0.0) {
        // Both zeros: they differ at poles (`1 / -0.0 = -inf`).
        out.push(0.0);
        out.push(-0.0);
    }
    for _ in 0..4 {
        let p = if x.is_finite() {
            let u = r.unit();
            let p = if r.int(0, 7) == 0 {
                // A few ulps from an endpoint.
                if r.int(0, 1) == 0 {
                    steps(x.lo, r.int(0, 3))
                } else {
                    steps(x.hi, -r.int(0, 3))
                }
            } else {
                x.lo * (1.0 - u) + x.hi * u
            };
            p.clamp(x.lo, x.hi)
        } else {
            let base = if x.lo.is_finite() {
                x.lo
            } else if x.hi.is_finite() {
                x.hi
            } else {
                0.0
            };
            (base + r.sign() * r.mag(-3, 12)).clamp(x.lo, x.hi)
        };
        out.push(p);
    }
}

/// Whether an enclosure is acceptable for a point value: a finite or infinite value (pole, overflow) must be
/// contained; a NaN (outside the domain) needs the enclosure to be non-finite.
pub(crate) fn accepts(iv: Interval, v: f64) -> bool {
    if v.is_nan() {
        !iv.is_finite()
    } else {
        iv.contains(v)
    }
}
