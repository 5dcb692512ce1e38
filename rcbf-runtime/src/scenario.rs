//! Seeded true-parameter trajectories $\theta^*(t)$ for closed-loop checks, each inside the parameter box
//! $\Theta$ with its rate inside the rate box $\Theta_d$ by construction.
//!
//! A robust controller's guarantee holds for every $\theta^*(t) \in \Theta$ with $\dot\theta^*(t) \in \Theta_d$, so
//! a closed-loop test is only as good as the trajectories it tries: this module draws them from a seed
//! ([`Rng`], SplitMix64, no dependency), one [`Profile`] per parameter, of a [`Kind`]:
//!
//! - [`Kind::Constant`]: every parameter constant, uniform in its interval (an end with probability 1/8);
//! - [`Kind::Corner`]: every parameter constant at a random end of its interval (a corner of $\Theta$, where
//!   worst cases of monotone quantities sit; [`Scenario::corner`] gives the $k$-th corner for an exhaustive
//!   sweep);
//! - [`Kind::Sine`]: $c + a \sin(\omega t + \varphi)$ with a random amplitude $a \in [0.1, 1]$ half widths, centre,
//!   phase and a frequency with $a\,\omega \in [0.1, 1]$ times the rate bound (the bound itself with probability
//!   1/16);
//! - [`Kind::Triangle`]: the whole interval swept back and forth at the rate bounds;
//! - [`Kind::BangBang`]: slopes at the rate bounds, flipping at random times (intervals uniform in
//!   $[0.02, 0.25]$ horizons) and reflecting at the ends of the interval;
//! - [`Kind::Switching`]: random slopes drawn in the rate interval, switching at random times (same intervals),
//!   reflecting at the ends.
//!
//! A parameter whose rate interval does not let it move in both directions keeps a constant value in the
//! time-varying kinds (uniform in its interval), except the piecewise-linear kinds, which move in the one
//! direction allowed and then hold at the end. Every rate interval must contain 0: a trajectory whose rate
//! stays away from 0 leaves a bounded $\Theta$ in finite time ([`ScenarioError::RateExcludesZero`]).
//! The piecewise-linear kinds have knots up to `horizon` and hold their last value after it.
//!
//! # Why the trajectories stay inside, with rounding
//!
//! Write $\Theta_i = [\ell, u]$ and $\Theta_{d,i} = [r_\ell, r_u]$ ($r_\ell \le 0 \le r_u$, all `f64`), and let
//! $\mathrm{fl}$ be round-to-nearest, which is monotone: $a \le b$ implies $\mathrm{fl}(a) \le \mathrm{fl}(b)$, and
//! $\mathrm{fl}(v) = v$ for an `f64` $v$.
//!
//! - **Constant and corner.** The value is an `f64` of $[\ell, u]$; the rate is 0, inside $[r_\ell, r_u]$.
//! - **Sine.** The construction checks $c - a \ge \ell$, $c + a \le u$ and $a\,\omega \le \min(r_u, -r_\ell)$ in
//!   outward-rounded interval arithmetic ([`Interval`]), shrinking $a$ or $\omega$ by one ulp until the checks
//!   hold, so they hold for the real numbers. The real trajectory then lies in $[c - a, c + a] \subseteq
//!   [\ell, u]$ and its rate $a\,\omega\cos(\cdot)$ in $[-a\omega, a\omega] \subseteq [r_\ell, r_u]$. The value
//!   computed in `f64` may differ from it by rounding, so [`Profile::value`] clamps it to
//!   $[\mathrm{fl}(c - a), \mathrm{fl}(c + a)]$, which lies in $[\ell, u]$ by monotonicity; likewise
//!   [`Profile::rate`] clamps $a\,\omega\cos(\omega t + \varphi)$ to $\pm\mathrm{fl}(a\,\omega)$. The returned
//!   numbers are therefore inside the boxes exactly, and within rounding of the real sine.
//! - **Piecewise linear** (triangle, bang-bang, switching). The real trajectory is the linear interpolant of
//!   knots $(t_k, x_k)$, all `f64`, $x_k \in [\ell, u]$, $t_0 = 0 < t_1 < \dots$; between knots it stays between
//!   $x_k$ and $x_{k+1}$, hence in $[\ell, u]$. Each knot is accepted only when the outward-rounded enclosure of
//!   its slope $(x_{k+1} - x_k)/(t_{k+1} - t_k)$ lies in $[r_\ell, r_u]$; otherwise $x_{k+1}$ is moved one ulp
//!   towards $x_k$ and checked again (after 64 tries the segment is flat, slope 0, which is exact). So every real
//!   slope is in $\Theta_{d,i}$, and the derivative exists and lies in $\Theta_{d,i}$ everywhere except at the
//!   knots, where both one-sided derivatives do. [`Profile::value`] computes $x_k + s_k (t - t_k)$ and clamps it
//!   to $[\min(x_k, x_{k+1}), \max(x_k, x_{k+1})]$; [`Profile::rate`] returns the stored slope $s_k$, a point of
//!   that enclosure (hence of $[r_\ell, r_u]$). A profile has at most [`MAX_KNOTS`] knots (a narrow box and a
//!   fast rate reflect often); it holds its value after the last one.
//!
//! [`Scenario::check`] verifies these conditions for any scenario, including hand-made ones
//! ([`Scenario::from_profiles`]), and [`crate::sim::simulate_with`] checks the values and rates it is given at
//! every stage of the integrator.

use rcbf_interval::Interval;

use crate::dimension::DimensionError;

/// Largest number of knots of one piecewise-linear profile.
pub const MAX_KNOTS: usize = 100_000;

/// SplitMix64: a small, fast generator whose every run is reproducible from its seed.
///
/// Not cryptographic. The same sequence on every platform (integer arithmetic only).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in $[0, 1)$, a multiple of $2^{-53}$.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi]` with both ends reachable: a draw returns `lo` or `hi` with probability 1/16 each,
    /// because the ends of a box are where enclosures and controllers are most often wrong. The result is in
    /// `[lo, hi]` exactly (clamped against rounding) when `lo <= hi`; otherwise (an inverted or NaN range) it
    /// is `lo`, `hi` or a value between them, never a panic.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        match self.next_u64() % 16 {
            0 => lo,
            1 => hi,
            _ => {
                let v = lo + (hi - lo) * self.unit();
                if lo <= hi {
                    v.clamp(lo, hi)
                } else {
                    v
                }
            }
        }
    }

    /// A uniform index below `n` (`n > 0`; 0 for `n = 0`).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            return 0;
        }
        (self.next_u64() % n as u64) as usize
    }
}

/// The kind of a generated scenario (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// Every parameter constant, uniform in $\Theta$.
    Constant,
    /// Every parameter constant at a random corner of $\Theta$.
    Corner,
    /// Sines with $a\,\omega$ up to the rate bound.
    Sine,
    /// The whole interval swept back and forth at the rate bounds.
    Triangle,
    /// Slopes at the rate bounds, flipping at random times.
    BangBang,
    /// Random slopes inside $\Theta_d$, switching at random times.
    Switching,
}

impl Kind {
    /// Every kind, in the order [`Kind::of_seed`] cycles through.
    pub const ALL: [Kind; 6] = [
        Kind::Constant,
        Kind::Corner,
        Kind::Sine,
        Kind::Triangle,
        Kind::BangBang,
        Kind::Switching,
    ];

    /// The kinds in turn: seed $s$ has kind `ALL[s mod 6]`.
    pub fn of_seed(seed: u64) -> Kind {
        Kind::ALL[(seed % Kind::ALL.len() as u64) as usize]
    }

    /// A short name (for CSV files and tables).
    pub fn name(self) -> &'static str {
        match self {
            Kind::Constant => "constant",
            Kind::Corner => "corner",
            Kind::Sine => "sine",
            Kind::Triangle => "triangle",
            Kind::BangBang => "bang-bang",
            Kind::Switching => "switching",
        }
    }
}

/// One parameter's trajectory.
#[derive(Clone, Debug, PartialEq)]
pub enum Profile {
    /// Constant.
    Constant(f64),
    /// $c + a \sin(\omega t + \varphi)$.
    Sine {
        /// Centre $c$.
        c: f64,
        /// Amplitude $a \ge 0$.
        a: f64,
        /// Angular frequency $\omega$ (rad/s).
        w: f64,
        /// Phase $\varphi$ (rad).
        phase: f64,
    },
    /// The linear interpolant of the knots `(t[k], x[k])`, with the slope `slope[k]` of the segment from knot
    /// `k` to `k + 1` (one fewer than the knots); the first value before `t[0]` and the last after the last
    /// knot.
    Linear {
        /// Knot times, increasing.
        t: Vec<f64>,
        /// Knot values.
        x: Vec<f64>,
        /// Segment slopes.
        slope: Vec<f64>,
    },
}

impl Profile {
    /// The value at time `t` (see the module documentation for the rounding).
    pub fn value(&self, t: f64) -> f64 {
        match self {
            Profile::Constant(c) => *c,
            Profile::Sine { c, a, w, phase } => {
                let v = c + a * (w * t + phase).sin();
                clamp(v, c - a, c + a)
            }
            Profile::Linear { t: ts, x, slope } => match segment(ts, t) {
                Segment::Before => x[0],
                Segment::After => x[x.len() - 1],
                Segment::In(k) => {
                    let (a, b) = (x[k], x[k + 1]);
                    let v = a + slope[k] * (t - ts[k]);
                    clamp(v, a, b)
                }
            },
        }
    }

    /// The rate $\dot\theta(t)$ (the right derivative at a knot).
    pub fn rate(&self, t: f64) -> f64 {
        match self {
            Profile::Constant(_) => 0.0,
            Profile::Sine { a, w, phase, .. } => {
                let peak = (a * w).abs();
                clamp(a * w * (w * t + phase).cos(), -peak, peak)
            }
            Profile::Linear { t: ts, slope, .. } => match segment(ts, t) {
                Segment::In(k) => slope[k],
                _ => 0.0,
            },
        }
    }

    /// Whether the profile stays in `bounds` with its rate in `rate` (module documentation: every condition
    /// checked in outward-rounded arithmetic, so `true` holds for the real trajectory too).
    pub fn stays_inside(&self, bounds: Interval, rate: Interval) -> bool {
        let p = Interval::point;
        match self {
            Profile::Constant(c) => bounds.contains(*c) && rate.contains(0.0),
            Profile::Sine { c, a, w, .. } => {
                let range = (p(*c) - p(*a)).hull(p(*c) + p(*a));
                let peak = (p(*a) * p(*w)).mag();
                *a >= 0.0 && range.is_subset(bounds) && Interval::new(-peak, peak).is_subset(rate)
            }
            Profile::Linear { t, x, slope } => {
                let shape = !t.is_empty() && x.len() == t.len() && slope.len() + 1 == t.len();
                shape
                    && rate.contains(0.0)
                    && x.iter().all(|&v| bounds.contains(v))
                    && t.windows(2).all(|w| w[0] < w[1])
                    && (0..slope.len()).all(|k| {
                        let q = slope_enclosure(t[k], x[k], t[k + 1], x[k + 1]);
                        q.is_subset(rate) && q.contains(slope[k])
                    })
            }
        }
    }
}

/// `v` limited to the range between `a` and `b` (in either order), without the panics of `f64::clamp` on a NaN
/// or inverted range: a NaN bound limits nothing.
fn clamp(v: f64, a: f64, b: f64) -> f64 {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    v.max(lo).min(hi)
}

enum Segment {
    Before,
    In(usize),
    After,
}

fn segment(ts: &[f64], t: f64) -> Segment {
    // Not `t < ts[0]`: a NaN time reads as before the start (the first value, finite).
    if t.is_nan() || t < ts[0] {
        return Segment::Before;
    }
    // The last knot at or before t.
    let k = ts.partition_point(|&tk| tk <= t) - 1;
    if k + 1 >= ts.len() {
        Segment::After
    } else {
        Segment::In(k)
    }
}

/// The outward-rounded enclosure of the real slope between two knots.
fn slope_enclosure(t0: f64, x0: f64, t1: f64, x1: f64) -> Interval {
    let p = Interval::point;
    (p(x1) - p(x0)) / (p(t1) - p(t0))
}

/// Why a scenario could not be generated, or does not stay inside its boxes.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// The parameter and rate boxes (or the profiles) differ in length.
    #[error("{0}")]
    Dimension(#[from] DimensionError),
    /// An interval with a NaN or infinite end, or with `lo > hi`.
    #[error("parameter {param}: the {which} interval {interval} is not a finite interval")]
    InvalidBox {
        /// Index of the parameter.
        param: usize,
        /// `"parameter"` or `"rate"`.
        which: &'static str,
        /// The interval.
        interval: Interval,
    },
    /// A rate interval without 0: no trajectory with such rates stays in a bounded box for ever.
    #[error("parameter {param}: the rate interval {rate} does not contain 0")]
    RateExcludesZero {
        /// Index of the parameter.
        param: usize,
        /// Its rate interval.
        rate: Interval,
    },
    /// A horizon that is negative or not finite.
    #[error("the horizon must be finite and >= 0, got {0}")]
    Horizon(f64),
    /// A profile that leaves its box or its rate box ([`Scenario::check`]).
    #[error("parameter {param}: {profile} leaves {bounds} or its rate leaves {rate}")]
    Outside {
        /// Index of the parameter.
        param: usize,
        /// The profile, printed.
        profile: String,
        /// Its parameter interval.
        bounds: Interval,
        /// Its rate interval.
        rate: Interval,
    },
}

/// $\theta^*(t)$: one [`Profile`] per parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    profiles: Vec<Profile>,
    kind: Option<Kind>,
}

fn validate(theta: &[Interval], rate: &[Interval]) -> Result<(), ScenarioError> {
    DimensionError::check("rate box", theta.len(), rate.len())?;
    for (param, (&b, &r)) in theta.iter().zip(rate).enumerate() {
        for (which, interval) in [("parameter", b), ("rate", r)] {
            if !(interval.is_finite() && interval.lo <= interval.hi) {
                return Err(ScenarioError::InvalidBox {
                    param,
                    which,
                    interval,
                });
            }
        }
        if !r.contains(0.0) {
            return Err(ScenarioError::RateExcludesZero { param, rate: r });
        }
    }
    Ok(())
}

impl Scenario {
    /// A scenario of the given kind from a seed, inside `theta` (Θ) with rates inside `rate` (Θ_d), with
    /// switching times drawn up to `horizon` seconds. The same arguments give the same scenario.
    pub fn generate(
        kind: Kind,
        seed: u64,
        theta: &[Interval],
        rate: &[Interval],
        horizon: f64,
    ) -> Result<Scenario, ScenarioError> {
        Scenario::generate_with(kind, &mut Rng::new(seed), theta, rate, horizon)
    }

    /// [`Scenario::generate`] drawing from a generator the caller holds (for several scenarios from one seed).
    pub fn generate_with(
        kind: Kind,
        rng: &mut Rng,
        theta: &[Interval],
        rate: &[Interval],
        horizon: f64,
    ) -> Result<Scenario, ScenarioError> {
        validate(theta, rate)?;
        if !(horizon.is_finite() && horizon >= 0.0) {
            return Err(ScenarioError::Horizon(horizon));
        }
        let profiles = theta
            .iter()
            .zip(rate)
            .map(|(&b, &r)| random_profile(rng, kind, b, r, horizon))
            .collect();
        Ok(Scenario {
            profiles,
            kind: Some(kind),
        })
    }

    /// The `index`-th corner of Θ, constant: parameter $i$ at its upper end when bit $i$ of `index` is set
    /// (indices of parameters beyond 63 read bit 63), so `0..2^p` sweeps every corner.
    pub fn corner(theta: &[Interval], index: u64) -> Result<Scenario, ScenarioError> {
        let zero = vec![Interval::point(0.0); theta.len()];
        validate(theta, &zero)?;
        let profiles = theta
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let bit = (index >> i.min(63)) & 1;
                Profile::Constant(if bit == 1 { b.hi } else { b.lo })
            })
            .collect();
        Ok(Scenario {
            profiles,
            kind: Some(Kind::Corner),
        })
    }

    /// A hand-made scenario. Nothing is checked here: [`Scenario::check`] does, and
    /// [`crate::sim::simulate_with`] checks what the simulation samples.
    pub fn from_profiles(profiles: Vec<Profile>) -> Scenario {
        Scenario {
            profiles,
            kind: None,
        }
    }

    /// The profiles, one per parameter.
    pub fn profiles(&self) -> &[Profile] {
        &self.profiles
    }

    /// The kind it was generated as (`None` for [`Scenario::from_profiles`]).
    pub fn kind(&self) -> Option<Kind> {
        self.kind
    }

    /// Writes $\theta^*(t)$ into `out` (one value per profile; extra entries of `out` are left alone).
    pub fn theta(&self, t: f64, out: &mut [f64]) {
        for (o, p) in out.iter_mut().zip(&self.profiles) {
            *o = p.value(t);
        }
    }

    /// Writes $\dot\theta^*(t)$ into `out` (the right derivative at a knot).
    pub fn rate(&self, t: f64, out: &mut [f64]) {
        for (o, p) in out.iter_mut().zip(&self.profiles) {
            *o = p.rate(t);
        }
    }

    /// Checks that every profile stays in its interval of `theta` with its rate in `rate`
    /// ([`Profile::stays_inside`]), rigorously.
    pub fn check(&self, theta: &[Interval], rate: &[Interval]) -> Result<(), ScenarioError> {
        DimensionError::check("parameter box", self.profiles.len(), theta.len())?;
        DimensionError::check("rate box", self.profiles.len(), rate.len())?;
        for (param, ((p, &b), &r)) in self.profiles.iter().zip(theta).zip(rate).enumerate() {
            if !p.stays_inside(b, r) {
                return Err(ScenarioError::Outside {
                    param,
                    profile: format!("{p:?}"),
                    bounds: b,
                    rate: r,
                });
            }
        }
        Ok(())
    }
}

impl crate::sim::ParamTrajectory for Scenario {
    fn theta(&mut self, t: f64, out: &mut [f64]) {
        Scenario::theta(self, t, out);
    }
    fn rate(&mut self, t: f64, out: &mut [f64]) -> bool {
        Scenario::rate(self, t, out);
        true
    }
}

fn random_profile(rng: &mut Rng, kind: Kind, b: Interval, r: Interval, horizon: f64) -> Profile {
    let both_ways = r.lo < 0.0 && r.hi > 0.0;
    let moves = r.lo < 0.0 || r.hi > 0.0;
    let corner = |rng: &mut Rng| if rng.unit() < 0.5 { b.lo } else { b.hi };
    match kind {
        Kind::Constant => Profile::Constant(rng.uniform(b.lo, b.hi)),
        Kind::Corner => Profile::Constant(corner(rng)),
        _ if !moves || b.lo == b.hi => Profile::Constant(rng.uniform(b.lo, b.hi)),
        Kind::Sine if both_ways => sine(rng, b, r),
        Kind::Sine => Profile::Constant(rng.uniform(b.lo, b.hi)),
        Kind::Triangle => {
            let start = rng.uniform(b.lo, b.hi);
            let up = rng.unit() < 0.5;
            let mut path = Linear::new(start, b, r);
            path.advance(horizon, if up { r.hi } else { r.lo });
            path.finish()
        }
        Kind::BangBang | Kind::Switching => {
            let start = rng.uniform(b.lo, b.hi);
            let mut path = Linear::new(start, b, r);
            let mut s = if rng.unit() < 0.5 { r.hi } else { r.lo };
            let mut t = 0.0;
            while t < horizon && !path.full() {
                let d = (rng.uniform(0.02, 0.25) * horizon).min(horizon - t);
                if kind == Kind::Switching {
                    s = rng.uniform(r.lo, r.hi);
                }
                // The path may have reflected: continue from its current direction.
                s = path.advance(d, s);
                if kind == Kind::BangBang {
                    s = if s > 0.0 { r.lo } else { r.hi };
                }
                t += d;
            }
            path.finish()
        }
    }
}

/// A random sine inside `b` with rate inside `r` (`r.lo < 0 < r.hi`, `b.lo < b.hi`).
fn sine(rng: &mut Rng, b: Interval, r: Interval) -> Profile {
    let p = Interval::point;
    let rmax = r.hi.min(-r.lo);
    let half = 0.5 * (b.hi - b.lo);
    let a = half * rng.uniform(0.1, 1.0);
    let c = clamp(rng.uniform(b.lo + a, b.hi - a), b.lo, b.hi);
    // a ≤ c − lo and a ≤ hi − c with the differences rounded down, so that [c − a, c + a] ⊆ b for the reals.
    let a = a.min((p(c) - p(b.lo)).lo).min((p(b.hi) - p(c)).lo).max(0.0);
    let fits = |a: f64| (p(c) - p(a)).hull(p(c) + p(a)).is_subset(b);
    if !(a > 0.0 && fits(a)) {
        return Profile::Constant(c);
    }
    // ω ≤ rmax/a rounded down, then one ulp lower at a time until the enclosure of a·ω is ≤ rmax (each step
    // lowers a·ω by about an ulp of it, so a few suffice).
    let mut w = (rmax / a * rng.uniform(0.1, 1.0)).min((p(rmax) / p(a)).lo);
    for _ in 0..16 {
        if (p(a) * p(w)).hi <= rmax {
            return Profile::Sine {
                c,
                a,
                w,
                phase: rng.uniform(0.0, std::f64::consts::TAU),
            };
        }
        w = w.next_down();
    }
    Profile::Constant(c)
}

/// Builder of a piecewise-linear profile with checked knots (module documentation).
struct Linear {
    t: Vec<f64>,
    x: Vec<f64>,
    slope: Vec<f64>,
    b: Interval,
    r: Interval,
}

impl Linear {
    fn new(start: f64, b: Interval, r: Interval) -> Linear {
        Linear {
            t: vec![0.0],
            x: vec![start.clamp(b.lo, b.hi)],
            slope: Vec::new(),
            b,
            r,
        }
    }

    fn full(&self) -> bool {
        self.t.len() >= MAX_KNOTS
    }

    fn last(&self) -> (f64, f64) {
        (self.t[self.t.len() - 1], self.x[self.x.len() - 1])
    }

    /// Adds the knot (t1, x1) after the last one if t1 is later, moving x1 towards the last value until the
    /// slope's enclosure lies in the rate interval (flat after 64 tries).
    fn push(&mut self, t1: f64, x1: f64) {
        let (t0, x0) = self.last();
        if t1.is_nan() || t1 <= t0 || self.full() {
            return;
        }
        let mut x1 = x1.clamp(self.b.lo, self.b.hi);
        for _ in 0..64 {
            let q = slope_enclosure(t0, x0, t1, x1);
            if q.is_subset(self.r) {
                self.t.push(t1);
                self.x.push(x1);
                self.slope.push(q.mid());
                return;
            }
            x1 = if x1 > x0 {
                x1.next_down()
            } else {
                x1.next_up()
            };
        }
        self.t.push(t1);
        self.x.push(x0);
        self.slope.push(0.0);
    }

    /// The slope that mirrors `s` at an end of the interval: a rising slope becomes the falling one of the same
    /// fraction of its bound and vice versa (bang-bang slopes stay at the bounds).
    fn mirror(&self, s: f64) -> f64 {
        if s > 0.0 {
            s / self.r.hi * self.r.lo
        } else if s < 0.0 {
            s / self.r.lo * self.r.hi
        } else {
            0.0
        }
        .clamp(self.r.lo, self.r.hi)
    }

    /// Moves with slope `s` for `duration` seconds, reflecting at the ends; returns the slope it ends with.
    fn advance(&mut self, duration: f64, s: f64) -> f64 {
        let mut s = s.clamp(self.r.lo, self.r.hi);
        let (t_start, _) = self.last();
        let t_end = t_start + duration;
        // Each pass adds a knot or flips the slope at an end; the knot budget bounds the loop.
        for _ in 0..2 * MAX_KNOTS {
            let (t, x) = self.last();
            // The loop is bounded either way: a NaN end (not reachable from the validated horizon) stops it.
            if t_end.is_nan() || t >= t_end || self.full() {
                break;
            }
            if s == 0.0 {
                self.push(t_end, x);
                break;
            }
            let (room, bound) = if s > 0.0 {
                (self.b.hi - x, self.b.hi)
            } else {
                (x - self.b.lo, self.b.lo)
            };
            if room <= 0.0 {
                s = self.mirror(s);
                continue;
            }
            let t_hit = t + room / s.abs();
            if t_hit >= t_end {
                self.push(t_end, x + s * (t_end - t));
                break;
            }
            let before = self.t.len();
            self.push(t_hit, bound);
            if self.t.len() == before {
                // The hit time rounded onto the last knot: step over it.
                self.push(t_hit.next_up(), bound);
            }
            s = self.mirror(s);
        }
        s
    }

    fn finish(self) -> Profile {
        if self.t.len() == 1 {
            return Profile::Constant(self.x[0]);
        }
        Profile::Linear {
            t: self.t,
            x: self.x,
            slope: self.slope,
        }
    }
}
