//! Elementary functions: `sqrt` (correctly rounded) and the libm-based functions, widened by 4 ulps.

use crate::round::{dn4, sqrt_dn, sqrt_up, up4};
use crate::Interval;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Beyond this magnitude the trigonometric functions return their trivial bound.
const TRIG_MAX: f64 = 1.0e6;
/// Intervals at least this wide (below `2 pi`, with a margin for the rounding of `hi - lo`) get `[-1, 1]`.
const TRIG_FULL: f64 = 6.25;
/// Slack, in units of the period index `k`, of the extremum and pole tests: it exceeds the floating-point
/// error of computing `k` for `|x| <= TRIG_MAX`, so the tests can only report an extremum that is absent.
const K_SLACK: f64 = 1.0e-9;

/// Whether `[a, b]` may contain `offset + k * period` for an integer `k`. Conservative: never false when
/// such a point is in `[a, b]`, for `|a|, |b| <= TRIG_MAX`.
fn may_contain(a: f64, b: f64, offset: f64, period: f64) -> bool {
    let ka = (a - offset) / period - K_SLACK;
    let kb = (b - offset) / period + K_SLACK;
    ka.ceil() <= kb.floor()
}

/// Lower endpoint `f(x)` of a libm function, widened 4 ulps down unless `exact` says the value is exact.
fn lo_of(v: f64, exact: bool) -> f64 {
    if exact {
        v
    } else {
        dn4(v)
    }
}

/// Upper endpoint, widened 4 ulps up unless exact.
fn hi_of(v: f64, exact: bool) -> f64 {
    if exact {
        v
    } else {
        up4(v)
    }
}

/// `[lo, hi]` of a nondecreasing libm function `f` that is exact at zero (`f(0) = 0`).
fn increasing_odd(x: Interval, f: fn(f64) -> f64) -> Interval {
    Interval::new(lo_of(f(x.lo), x.lo == 0.0), hi_of(f(x.hi), x.hi == 0.0))
}

impl Interval {
    /// `sqrt(self)`, correctly rounded outward. Undefined ([`Interval::NAN`]) if `lo < 0`, even if part of the
    /// interval is in the domain: a safety filter must not silently drop part of a parameter box.
    pub fn sqrt(self) -> Interval {
        if self.is_nan() || self.lo < 0.0 {
            return Interval::NAN;
        }
        Interval::new(sqrt_dn(self.lo), sqrt_up(self.hi))
    }

    /// `exp(self)`, widened 4 ulps, with `lo >= 0`.
    pub fn exp(self) -> Interval {
        if self.is_nan() {
            return Interval::NAN;
        }
        let lo = if self.lo == 0.0 {
            1.0
        } else {
            dn4(self.lo.exp()).max(0.0)
        };
        let hi = if self.hi == 0.0 {
            1.0
        } else {
            up4(self.hi.exp())
        };
        Interval::new(lo, hi)
    }

    /// `ln(self)`, widened 4 ulps. Undefined ([`Interval::NAN`]) if `lo <= 0`.
    pub fn ln(self) -> Interval {
        if self.is_nan() || self.lo <= 0.0 {
            return Interval::NAN;
        }
        Interval::new(
            lo_of(self.lo.ln(), self.lo == 1.0),
            hi_of(self.hi.ln(), self.hi == 1.0),
        )
    }

    /// The real power `self^y = exp(y ln self)`, defined only for a base with `lo > 0` (otherwise
    /// [`Interval::NAN`]). Contains [`scalar::pow`](crate::scalar::pow).
    pub fn pow(self, y: Interval) -> Interval {
        if self.is_nan() || y.is_nan() || self.lo <= 0.0 {
            return Interval::NAN;
        }
        (y * self.ln()).exp()
    }

    /// `sin(self)`: `[-1, 1]` if the interval is wider than about `2 pi`, unbounded, or beyond `1e6` in
    /// magnitude; otherwise the widened endpoint values, replaced by `1` (`-1`) if a maximum `pi/2 + 2 k pi`
    /// (minimum `-pi/2 + 2 k pi`) may lie inside, decided conservatively.
    ///
    /// ```
    /// use rcbf_interval::Interval;
    ///
    /// // [1, 2] contains pi/2: the maximum 1 is attained inside, the minimum at an endpoint (widened outward).
    /// let s = Interval::new(1.0, 2.0).sin();
    /// assert_eq!(s.hi, 1.0);
    /// assert!(s.lo < 1.0f64.sin() && 1.0f64.sin() - s.lo < 1e-15);
    /// // Every sampled point value lies inside, to the bit.
    /// assert!((0..=100).all(|k| s.contains((1.0 + k as f64 / 100.0).sin())));
    /// // A box wider than a period gives [-1, 1].
    /// assert_eq!(Interval::new(0.0, 7.0).sin(), Interval::new(-1.0, 1.0));
    /// ```
    pub fn sin(self) -> Interval {
        let (a, b) = (self.lo, self.hi);
        if self.is_nan() {
            return Interval::NAN;
        }
        if !(a.abs() <= TRIG_MAX && b.abs() <= TRIG_MAX) || b - a >= TRIG_FULL {
            return Interval::new(-1.0, 1.0);
        }
        let (sa, sb) = (a.sin(), b.sin());
        let hi = if may_contain(a, b, FRAC_PI_2, TAU) {
            1.0
        } else {
            hi_of(sa, a == 0.0).max(hi_of(sb, b == 0.0)).min(1.0)
        };
        let lo = if may_contain(a, b, -FRAC_PI_2, TAU) {
            -1.0
        } else {
            lo_of(sa, a == 0.0).min(lo_of(sb, b == 0.0)).max(-1.0)
        };
        Interval::new(lo, hi)
    }

    /// `cos(self)`: as [`Interval::sin`], with maxima at `2 k pi` and minima at `pi + 2 k pi`.
    pub fn cos(self) -> Interval {
        let (a, b) = (self.lo, self.hi);
        if self.is_nan() {
            return Interval::NAN;
        }
        if !(a.abs() <= TRIG_MAX && b.abs() <= TRIG_MAX) || b - a >= TRIG_FULL {
            return Interval::new(-1.0, 1.0);
        }
        let (ca, cb) = (a.cos(), b.cos());
        let hi = if may_contain(a, b, 0.0, TAU) {
            1.0
        } else {
            up4(ca).max(up4(cb)).min(1.0)
        };
        let lo = if may_contain(a, b, PI, TAU) {
            -1.0
        } else {
            lo_of(ca, a == 0.0).min(lo_of(cb, b == 0.0)).max(-1.0)
        };
        Interval::new(lo, hi)
    }

    /// `tan(self)`: [`Interval::ENTIRE`] if a pole `pi/2 + k pi` may lie inside (decided conservatively), the
    /// interval is unbounded or beyond `1e6` in magnitude; otherwise the widened endpoint values.
    pub fn tan(self) -> Interval {
        let (a, b) = (self.lo, self.hi);
        if self.is_nan() {
            return Interval::NAN;
        }
        if !(a.abs() <= TRIG_MAX && b.abs() <= TRIG_MAX) || may_contain(a, b, FRAC_PI_2, PI) {
            return Interval::ENTIRE;
        }
        increasing_odd(self, f64::tan)
    }

    /// `atan(self)`, widened 4 ulps and clamped to `pi/2` widened 4 ulps.
    pub fn atan(self) -> Interval {
        if self.is_nan() {
            return Interval::NAN;
        }
        let half_pi = up4(FRAC_PI_2);
        let r = increasing_odd(self, f64::atan);
        Interval::new(r.lo.max(-half_pi), r.hi.min(half_pi))
    }

    /// `tanh(self)`, widened 4 ulps and clamped to `[-1, 1]`.
    pub fn tanh(self) -> Interval {
        if self.is_nan() {
            return Interval::NAN;
        }
        let r = increasing_odd(self, f64::tanh);
        Interval::new(r.lo.max(-1.0), r.hi.min(1.0))
    }
}
