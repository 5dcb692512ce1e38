//! Building blocks of the reliability campaign (`examples/campaign.rs`): adversarial true-parameter
//! trajectories θ*(t), initial states inside the robust safe set where the robust rows can be met, the
//! sampled-data tolerance ε of the adaptive-cruise-control models, and a model wrapper that records where
//! min over t of h(x(t), θ*(t)) is attained.
//!
//! # Trajectories
//!
//! A [`ThetaPath`] holds one [`Path`] per parameter. Every path stays inside its interval of Θ and its slope
//! inside its interval of Θ_d, by construction, and [`ThetaPath::check`] verifies this structurally (every
//! knot value, every slope, every sine's range and a·ω). Parameters whose rate interval is [0, 0] are
//! constant. The kinds ([`Kind`]) are
//!
//! - `constant`: every parameter constant, uniform in its interval;
//! - `corner`: every parameter constant at a random end of its interval (a corner of Θ);
//! - `sine`: c + a sin(ω t + φ) with a·ω equal to the rate bound (up to one part in 10⁹), a random amplitude
//!   a ∈ [0.1, 1]·(half width), centred so that the range stays inside Θ;
//! - `bang-bang`: slope at the rate bound (rate.hi rising, rate.lo falling), flipping at random times
//!   (intervals uniform in [0.02, 0.25]·horizon) and reflecting at the ends of the interval;
//! - `piecewise`: piecewise-constant slopes drawn in the rate interval (an end with probability 1/8),
//!   changing at random times (same intervals), reflecting at the ends.
//!
//! In the time-varying kinds the constant parameters sit at a random corner with probability 1/2 and are
//! uniform otherwise. The time-varying paths are piecewise linear with exact, stored slopes, so
//! [`ThetaPath::rate`] (the right derivative) is what the oracle baseline is given.
//!
//! # Initial states
//!
//! - ACC (both masses): v0 ∈ [10, v_max(h0)] and d0 = T_c (v0 − 10) + h0, so that the robust margin
//!   h_rob(x0) = min over Θ of h(x0, θ) = h0 (the minimum is at v_l = 10), h0 ∈ [0, 3] m (each end with
//!   probability 1/16: starts on the robust boundary are included). v_max(h0) is the largest speed at which the
//!   robust row of every given model (MM and L) is met by full braking at x0 — the bound the models' docs
//!   derive (known mass ≈ 14.5 + γ h0, unknown mass ≈ 13.79 + γ h0), computed here by bisection on the rows
//!   themselves ([`acc_start`]). The bound h0 ≤ 3 keeps the start where the rows stay satisfiable under full
//!   braking: on the edge of the feasible region, d/dt of the feasibility margin is at least
//!   ≈ 3.75 − γ h_rob m/s (the braking authority plus the 0.9 m/s of the rate term minus the decay of h_rob),
//!   positive for h_rob ≤ 3.
//! - Shoulder: per joint, with probability 1/4 at rest (w = 0) at φ ∈ [−φ_max, φ_max], otherwise
//!   φ ∈ [−φ_max, φ_max], w ∈ [−3, 3] rad/s; the state is redrawn until every h_i(x0) ≥
//!   [`SHOULDER_START_MARGIN`] = 0.02 and every robust row of every given model is met by full damping br = 20
//!   ([`shoulder_start`]). Starts at rest rely on sign(0) = 0 (h_i = φ_max there, see the model's docs). The
//!   margin keeps the starts out of the band near φ_max where the robust row cannot be met at all (h_i ≲
//!   (1.022 w − 4.4 w²)/γ ≤ 0.006 for small w > 0, `shoulder.rs`); with h_i(x0) ≥ 0 one start (seed 744)
//!   began inside it. Many runs still reach states where a row cannot be met: the spring accelerates a joint
//!   at up to about 190 rad/s², far beyond the φ̈_max = 10 rad/s² that the stopping term of (22) assumes
//!   (docs/method.md, "Corrections to the paper", item 12), so h_i is a robust CBF only on part of the safe set. The
//!   summary therefore
//!   separates violations before the first step that could not be solved (a failure of the guarantee) from
//!   those after it (outside the region where the guarantee applies). On such steps the controllers use the
//!   max-margin fallback, which holds the joints whose rows cannot be met at their best margin and keeps the
//!   others' rows met; with it no run of the variant τ_e = −0.11 leaves the safe set (docs/campaign.md). An
//!   earlier fallback held every joint at the worst one's level, and 10 of the 1000 runs did.

use std::cell::Cell;

use crate::rng::Rng;
use rcbf::{
    BarrierEnclosure, BarrierMethod, BarrierPoint, Bounding, Interval, LyapunovEnclosure,
    LyapunovPoint, Model, ParamBoxes, SafetyFilter,
};

/// The kind of a campaign scenario (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// Every parameter constant, uniform in Θ.
    Constant,
    /// Every parameter constant at a corner of Θ.
    Corner,
    /// Sines at the rate bound.
    Sine,
    /// Slopes at the rate bound, switching at random times.
    BangBang,
    /// Piecewise-constant slopes inside Θ_d.
    Piecewise,
}

impl Kind {
    /// Every kind, in the order [`Kind::of_seed`] cycles through.
    pub const ALL: [Kind; 5] = [
        Kind::Constant,
        Kind::Corner,
        Kind::Sine,
        Kind::BangBang,
        Kind::Piecewise,
    ];

    /// The kind of run `seed`: the kinds in turn.
    pub fn of_seed(seed: u64) -> Kind {
        Kind::ALL[(seed % Kind::ALL.len() as u64) as usize]
    }

    /// A short name (CSV and tables).
    pub fn name(self) -> &'static str {
        match self {
            Kind::Constant => "constant",
            Kind::Corner => "corner",
            Kind::Sine => "sine",
            Kind::BangBang => "bang-bang",
            Kind::Piecewise => "piecewise",
        }
    }
}

/// One parameter's trajectory.
#[derive(Clone, Debug, PartialEq)]
pub enum Path {
    /// Constant.
    Constant(f64),
    /// c + a sin(ω t + φ).
    Sine {
        /// Centre.
        c: f64,
        /// Amplitude.
        a: f64,
        /// Angular frequency.
        w: f64,
        /// Phase.
        phase: f64,
    },
    /// Piecewise linear: value `x[k] + slope[k] (t − t[k])` on `[t[k], t[k+1])` (clamped to [lo, hi] against
    /// rounding), `t[0] = 0`; the last segment extends to infinity.
    Linear {
        /// Knot times, increasing.
        t: Vec<f64>,
        /// Values at the knots.
        x: Vec<f64>,
        /// Slopes after the knots.
        slope: Vec<f64>,
        /// Lower end of the interval.
        lo: f64,
        /// Upper end of the interval.
        hi: f64,
    },
}

impl Path {
    fn segment(t: &[f64], at: f64) -> usize {
        t.partition_point(|&k| k <= at).saturating_sub(1)
    }

    /// The value at time `t`.
    pub fn at(&self, t: f64) -> f64 {
        match self {
            Path::Constant(c) => *c,
            Path::Sine { c, a, w, phase } => c + a * (w * t + phase).sin(),
            Path::Linear {
                t: knots,
                x,
                slope,
                lo,
                hi,
            } => {
                let k = Self::segment(knots, t);
                (x[k] + slope[k] * (t - knots[k])).clamp(*lo, *hi)
            }
        }
    }

    /// The right derivative at time `t`.
    pub fn rate(&self, t: f64) -> f64 {
        match self {
            Path::Constant(_) => 0.0,
            Path::Sine { a, w, phase, .. } => a * w * (w * t + phase).cos(),
            Path::Linear {
                t: knots, slope, ..
            } => slope[Self::segment(knots, t)],
        }
    }

    /// A piecewise-linear path from `start` through segments of the given durations and slopes, reflecting
    /// (negating the slope for the rest of the segment) at the ends of [lo, hi]. With `bang_bang` the slope of
    /// each new segment is the flipped current one (reflections included) instead of the given one.
    fn piecewise(start: f64, lo: f64, hi: f64, segments: &[(f64, f64)], bang_bang: bool) -> Path {
        let (mut t, mut x) = (0.0, start);
        let (mut ts, mut xs, mut ss) = (Vec::new(), Vec::new(), Vec::new());
        let mut current = segments.first().map_or(0.0, |s| s.1);
        for (i, &(duration, slope)) in segments.iter().enumerate() {
            let mut s = if bang_bang && i > 0 { -current } else { slope };
            let mut left = duration;
            loop {
                ts.push(t);
                xs.push(x);
                ss.push(s);
                if s == 0.0 {
                    t += left;
                    break;
                }
                let room = if s > 0.0 { hi - x } else { x - lo };
                let t_hit = room / s.abs();
                if t_hit >= left {
                    x = (x + s * left).clamp(lo, hi);
                    t += left;
                    break;
                }
                x = if s > 0.0 { hi } else { lo };
                t += t_hit;
                left -= t_hit;
                s = -s;
            }
            current = s;
        }
        // Knots of zero length (a reflection exactly at a segment's end) are harmless for `segment`, which
        // picks the last knot at or before t.
        Path::Linear {
            t: ts,
            x: xs,
            slope: ss,
            lo,
            hi,
        }
    }
}

/// θ*(t): one [`Path`] per parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct ThetaPath {
    /// Per parameter.
    pub paths: Vec<Path>,
    /// The kind it was drawn as.
    pub kind: Kind,
}

impl ThetaPath {
    /// θ*(t).
    pub fn theta(&self, t: f64, out: &mut [f64]) {
        for (o, p) in out.iter_mut().zip(&self.paths) {
            *o = p.at(t);
        }
    }

    /// θ̇*(t) (right derivative).
    pub fn rate(&self, t: f64, out: &mut [f64]) {
        for (o, p) in out.iter_mut().zip(&self.paths) {
            *o = p.rate(t);
        }
    }

    /// A random trajectory of the given kind inside Θ (`theta`) with rates inside Θ_d (`rate`), with switching
    /// times drawn up to `horizon` (later, the last segment continues).
    pub fn random(
        rng: &mut Rng,
        theta: &[Interval],
        rate: &[Interval],
        kind: Kind,
        horizon: f64,
    ) -> ThetaPath {
        let paths = theta
            .iter()
            .zip(rate)
            .map(|(&b, &r)| Self::random_path(rng, b, r, kind, horizon))
            .collect();
        ThetaPath { paths, kind }
    }

    fn corner(rng: &mut Rng, b: Interval) -> f64 {
        if rng.unit() < 0.5 {
            b.lo
        } else {
            b.hi
        }
    }

    fn random_path(rng: &mut Rng, b: Interval, r: Interval, kind: Kind, horizon: f64) -> Path {
        let varying = r.lo < 0.0 || r.hi > 0.0;
        match kind {
            Kind::Constant => return Path::Constant(rng.uniform(b.lo, b.hi)),
            Kind::Corner => return Path::Constant(Self::corner(rng, b)),
            _ if !varying => {
                return Path::Constant(if rng.unit() < 0.5 {
                    Self::corner(rng, b)
                } else {
                    rng.uniform(b.lo, b.hi)
                })
            }
            _ => {}
        }
        let segments = |rng: &mut Rng, slope: &mut dyn FnMut(&mut Rng) -> f64| {
            let mut out = Vec::new();
            let mut t = 0.0;
            while t < horizon + 1.0 {
                let d = rng.uniform(0.02, 0.25) * horizon;
                out.push((d, slope(rng)));
                t += d;
            }
            out
        };
        match kind {
            Kind::Sine => {
                // a·ω at the larger rate bound that still fits both sides of the rate interval.
                let rmax = r.hi.min(-r.lo);
                let half = 0.5 * (b.hi - b.lo);
                if rmax <= 0.0 || half <= 0.0 {
                    return Path::Constant(rng.uniform(b.lo, b.hi));
                }
                let a = half * rng.uniform(0.1, 1.0);
                let c = rng.uniform(b.lo + a, b.hi - a);
                // Against rounding: c − a ≥ lo and c + a ≤ hi in floating point (c − lo and hi − c are exact
                // for the campaign's boxes, by Sterbenz's lemma).
                let a = a.min(c - b.lo).min(b.hi - c);
                Path::Sine {
                    c,
                    a,
                    w: rmax / a * (1.0 - 1e-9),
                    phase: rng.uniform(0.0, std::f64::consts::TAU),
                }
            }
            Kind::BangBang => {
                let start = rng.uniform(b.lo, b.hi);
                let first = if rng.unit() < 0.5 { r.hi } else { r.lo };
                let segs = segments(rng, &mut |_| first);
                Path::piecewise(start, b.lo, b.hi, &segs, true)
            }
            _ => {
                let start = rng.uniform(b.lo, b.hi);
                let segs = segments(rng, &mut |rng| rng.uniform(r.lo, r.hi));
                Path::piecewise(start, b.lo, b.hi, &segs, false)
            }
        }
    }

    /// Checks that every path stays in its interval of Θ with its slope in its interval of Θ_d (structurally:
    /// constants, sine ranges and a·ω, knot values and stored slopes; a bang-bang slope equal to a rate bound
    /// passes).
    pub fn check(&self, theta: &[Interval], rate: &[Interval]) -> Result<(), String> {
        for (i, ((p, b), r)) in self.paths.iter().zip(theta).zip(rate).enumerate() {
            let ok = match p {
                Path::Constant(c) => b.contains(*c),
                Path::Sine { c, a, w, .. } => {
                    let peak = (a * w).abs();
                    b.lo <= c - a && c + a <= b.hi && peak <= r.hi && -peak >= r.lo
                }
                Path::Linear { x, slope, .. } => {
                    x.iter().all(|&v| b.contains(v)) && slope.iter().all(|&s| r.contains(s))
                }
            };
            if !ok {
                return Err(format!("parameter {i}: {p:?} leaves {b:?} or rate {r:?}"));
            }
        }
        Ok(())
    }
}

/// Whether every robust barrier row of `filter`'s model is met at state `x` by the input `u`: the rows are
/// assembled at `x` and each margin ([`margin`](rcbf::ControlCore::margin): min over Θ × Θ_d of ḣ_i + α(h_i)
/// at u, a rigorous lower bound for MM rows, exact for L rows) must be ≥ 0.
pub fn rows_met<M: Model>(filter: &mut SafetyFilter<M>, x: &[f64], u: &[f64]) -> bool {
    if filter.assemble(x).is_err() {
        return false;
    }
    (0..filter.model().n_barrier()).all(|i| filter.margin(i, u).is_ok_and(|m| m >= 0.0))
}

/// An initial state (v0, d0) of the adaptive cruise control (see the module documentation): h0 ∈ [0, 3],
/// v0 ∈ [10, v_max(h0)], d0 = T_c (v0 − 10) + h0, with v_max the largest speed in [10, 40] at which `met(x)`
/// holds (bisection to 1e-9 m/s; `met` must be monotone in v along the line). Returns (x0, h0).
pub fn acc_start(rng: &mut Rng, tc: f64, mut met: impl FnMut(&[f64]) -> bool) -> ([f64; 2], f64) {
    let h0 = rng.uniform(0.0, 3.0);
    let at = |v: f64| [v, tc * (v - 10.0) + h0];
    assert!(met(&at(10.0)), "the rows fail at v = 10, h0 = {h0}");
    let (mut lo, mut hi) = (10.0, 40.0);
    assert!(!met(&at(hi)), "the rows hold at v = 40");
    while hi - lo > 1e-9 {
        let mid = 0.5 * (lo + hi);
        if met(&at(mid)) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let v0 = rng.uniform(10.0, lo);
    let x0 = at(v0);
    assert!(met(&x0), "start {x0:?} outside the feasible region");
    (x0, h0)
}

/// How far inside every barrier a shoulder start must be (see the module documentation).
pub const SHOULDER_START_MARGIN: f64 = 0.02;

/// An initial state of the shoulder (see the module documentation), redrawn until
/// `h_i(x0) ≥ SHOULDER_START_MARGIN` for every barrier of `model` and `met(x0)`. Returns x0 and the number of
/// draws.
pub fn shoulder_start<M: Model>(
    rng: &mut Rng,
    model: &M,
    phi_max: f64,
    mut met: impl FnMut(&[f64]) -> bool,
) -> ([f64; 6], usize) {
    for draws in 1..=100_000 {
        let mut x = [0.0; 6];
        for j in 0..3 {
            let rest = rng.unit() < 0.25;
            x[j] = rng.uniform(-phi_max, phi_max);
            x[3 + j] = if rest { 0.0 } else { rng.uniform(-3.0, 3.0) };
        }
        let theta = vec![0.0; model.n_param()];
        let inside =
            (0..model.n_barrier()).all(|i| model.barrier(i, &x, &theta) >= SHOULDER_START_MARGIN);
        if inside && met(&x) {
            return (x, draws);
        }
    }
    panic!("no admissible shoulder start in 100000 draws");
}

/// ε = L T / γ for the known-mass ACC (tests/it/closed_loop.rs): h(x(t), θ*(t)) ≥ −ε between samples when the
/// robust row holds at every sampling instant, for speeds in [0, `v_max`] (then |v_l − v| ≤ v_max − 10 for
/// v_max ≥ 26), with L = sup |∂Q/∂v| |v̇| + |∂Q/∂d| |ḋ|, Q = ḣ + γ h.
pub fn acc_known_epsilon(m: f64, tc: f64, gamma: f64, period: f64, v_max: f64) -> f64 {
    let (f0, f1, f2) = (0.15, 6.0, 0.3); // upper ends of Θ
    let u_max = 4855.95;
    let fr_max = f0 + f1 * v_max + f2 * v_max * v_max;
    let dq_dv = 1.0 + gamma * tc + tc * (f1 + 2.0 * f2 * v_max) / m;
    let vdot = (u_max + fr_max) / m;
    let l = dq_dv * vdot + gamma * (v_max - 10.0).max(16.0);
    l * period / gamma
}

/// ε = L T / γ for the unknown-mass ACC, both models ([`crate::AccUnknownMass`], f0/m ≤ 6.16e−4, and
/// [`crate::AccUnknownMassAffine`], f0m ≤ 7.15e−4): v̇ = −f0/m − θ2 v − θ3 v² + θ5 u, so
/// |∂Q/∂v| ≤ 1 + γ T_c + T_c (θ2 + 2 θ3 v) and |v̇| ≤ u_max θ5 + f0m + θ2 v + θ3 v², at the upper ends of Θ.
pub fn acc_unknown_epsilon(tc: f64, gamma: f64, period: f64, v_max: f64) -> f64 {
    let (f0m, f1m, f2m, minv) = (7.15e-4, 0.0043, 0.000215, 0.0007143);
    let u_max = 4855.95;
    let dq_dv = 1.0 + gamma * tc + tc * (f1m + 2.0 * f2m * v_max);
    let vdot = u_max * minv + f0m + f1m * v_max + f2m * v_max * v_max;
    let l = dq_dv * vdot + gamma * (v_max - 10.0).max(16.0);
    l * period / gamma
}

/// A model that delegates everything to `inner` and records the smallest barrier value it is asked for, with
/// the time last given to [`Probe::set_time`] and the barrier's index. [`rcbf::simulate`] evaluates θ*(t) at
/// the time of each barrier evaluation last before it (the control instant; the end of each RK4 sub-step), so
/// setting the time in the θ* closure attributes each value of h to its time: the minimum equals the smallest
/// [`rcbf::Trajectory::min_h`] and its time is the argmin. After [`Probe::end_clean`] (called by the campaign
/// at the first control step whose robust rows were not met: a fallback or a failure), values still count for
/// [`Probe::minimum`] but no longer for [`Probe::clean_minimum`], the minimum over the part of the run that the
/// guarantee covers. Meant for the simulator only: of the trait's provided methods only the state-box ones
/// are forwarded (so that a probed model keeps its enclosures over state boxes).
#[derive(Debug)]
pub struct Probe<'a, M: Model + ?Sized> {
    inner: &'a M,
    now: Cell<f64>,
    best: Cell<(f64, f64, usize)>,
    clean_until: Cell<f64>,
    best_clean: Cell<f64>,
}

impl<'a, M: Model + ?Sized> Probe<'a, M> {
    /// A probe around `inner`.
    pub fn new(inner: &'a M) -> Self {
        Probe {
            inner,
            now: Cell::new(0.0),
            best: Cell::new((f64::INFINITY, f64::NAN, 0)),
            clean_until: Cell::new(f64::INFINITY),
            best_clean: Cell::new(f64::INFINITY),
        }
    }

    /// Ends the clean part of the run at time `t` (the first call counts).
    pub fn end_clean(&self, t: f64) {
        if self.clean_until.get().is_infinite() {
            self.clean_until.set(t);
        }
    }

    /// The time the clean part ended (infinite if it did not).
    pub fn clean_until(&self) -> f64 {
        self.clean_until.get()
    }

    /// min h over the evaluations before [`Probe::end_clean`].
    pub fn clean_minimum(&self) -> f64 {
        self.best_clean.get()
    }

    /// The time of the next barrier evaluations.
    pub fn set_time(&self, t: f64) {
        self.now.set(t);
    }

    /// (min h, its time, its barrier) over every evaluation so far.
    pub fn minimum(&self) -> (f64, f64, usize) {
        self.best.get()
    }
}

impl<M: Model + ?Sized> Model for Probe<'_, M> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn state_names(&self) -> &'static [&'static str] {
        self.inner.state_names()
    }
    fn input_names(&self) -> &'static [&'static str] {
        self.inner.input_names()
    }
    fn param_names(&self) -> &'static [&'static str] {
        self.inner.param_names()
    }
    fn barrier_names(&self) -> &'static [&'static str] {
        self.inner.barrier_names()
    }
    fn has_lyapunov(&self) -> bool {
        self.inner.has_lyapunov()
    }
    fn default_input_box(&self) -> &'static [Interval] {
        self.inner.default_input_box()
    }
    fn default_param_box(&self) -> &'static [Interval] {
        self.inner.default_param_box()
    }
    fn default_rate_box(&self) -> &'static [Interval] {
        self.inner.default_rate_box()
    }
    fn f(&self, x: &[f64], theta: &[f64], out: &mut [f64]) {
        self.inner.f(x, theta, out)
    }
    fn g(&self, x: &[f64], theta: &[f64], out: &mut [f64]) {
        self.inner.g(x, theta, out)
    }
    fn barrier(&self, i: usize, x: &[f64], theta: &[f64]) -> f64 {
        let h = self.inner.barrier(i, x, theta);
        if h < self.best.get().0 {
            self.best.set((h, self.now.get(), i));
        }
        if self.clean_until.get().is_infinite() && h < self.best_clean.get() {
            self.best_clean.set(h);
        }
        h
    }
    fn barrier_point(
        &self,
        i: usize,
        x: &[f64],
        theta: &[f64],
        theta_dot: &[f64],
        lg_h: &mut [f64],
        dh_dtheta: &mut [f64],
    ) -> BarrierPoint {
        self.inner
            .barrier_point(i, x, theta, theta_dot, lg_h, dh_dtheta)
    }
    fn barrier_method(&self, i: usize) -> BarrierMethod {
        self.inner.barrier_method(i)
    }
    fn barrier_affine(
        &self,
        i: usize,
        x: &[f64],
        phi: &mut [f64],
        rho: &mut [f64],
        psi: &mut [f64],
        tau: &mut [f64],
    ) -> Option<f64> {
        self.inner.barrier_affine(i, x, phi, rho, psi, tau)
    }
    fn lyapunov_affine(
        &self,
        x: &[f64],
        phi: &mut [f64],
        rho: &mut [f64],
        tau: &mut [f64],
    ) -> Option<f64> {
        self.inner.lyapunov_affine(x, phi, rho, tau)
    }
    fn barrier_bounding(&self, i: usize) -> Bounding {
        self.inner.barrier_bounding(i)
    }
    fn barrier_enclosure(
        &self,
        i: usize,
        x: &[f64],
        boxes: ParamBoxes<'_>,
        bounding: Bounding,
        lg_h: &mut [Interval],
        dh_dtheta: &mut [Interval],
    ) -> BarrierEnclosure {
        self.inner
            .barrier_enclosure(i, x, boxes, bounding, lg_h, dh_dtheta)
    }
    fn barrier_row(
        &self,
        i: usize,
        x: &[f64],
        boxes: ParamBoxes<'_>,
        bounding: Bounding,
        lg_h: &mut [Interval],
    ) -> Interval {
        self.inner.barrier_row(i, x, boxes, bounding, lg_h)
    }
    fn has_state_box(&self) -> bool {
        self.inner.has_state_box()
    }
    fn f_box(&self, x: &[Interval], theta: &[Interval], out: &mut [Interval]) {
        self.inner.f_box(x, theta, out)
    }
    fn g_box(&self, x: &[Interval], theta: &[Interval], out: &mut [Interval]) {
        self.inner.g_box(x, theta, out)
    }
    /// Forwarded without being recorded: the minima are over the point values of h along the run.
    fn barrier_box(&self, i: usize, x: &[Interval], theta: &[Interval]) -> Interval {
        self.inner.barrier_box(i, x, theta)
    }
    fn barrier_row_box(
        &self,
        i: usize,
        x: &[Interval],
        boxes: ParamBoxes<'_>,
        bounding: Bounding,
        lg_h: &mut [Interval],
    ) -> Interval {
        self.inner.barrier_row_box(i, x, boxes, bounding, lg_h)
    }
    fn barrier_affine_box(
        &self,
        i: usize,
        x: &[Interval],
        phi: &mut [Interval],
        rho: &mut [Interval],
        psi: &mut [Interval],
        tau: &mut [Interval],
    ) -> Option<Interval> {
        self.inner.barrier_affine_box(i, x, phi, rho, psi, tau)
    }
    fn lyapunov(&self, x: &[f64], theta: &[f64]) -> Option<f64> {
        self.inner.lyapunov(x, theta)
    }
    fn lyapunov_point(&self, x: &[f64], theta: &[f64], lg_v: &mut [f64]) -> Option<LyapunovPoint> {
        self.inner.lyapunov_point(x, theta, lg_v)
    }
    fn lyapunov_enclosure(
        &self,
        x: &[f64],
        theta: &[Interval],
        lg_v: &mut [Interval],
    ) -> Option<LyapunovEnclosure> {
        self.inner.lyapunov_enclosure(x, theta, lg_v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{AccKnownMass, Shoulder};

    #[test]
    fn paths_stay_in_their_boxes() {
        for (theta, rate) in [
            (
                AccKnownMass::default().default_param_box(),
                AccKnownMass::default().default_rate_box(),
            ),
            (
                Shoulder::default().default_param_box(),
                Shoulder::default().default_rate_box(),
            ),
        ] {
            for seed in 0..500 {
                let mut rng = Rng::new(seed);
                let p = ThetaPath::random(&mut rng, theta, rate, Kind::of_seed(seed), 25.0);
                p.check(theta, rate).unwrap();
                // Sampled: values inside Θ, finite differences inside Θ_d (corners excepted: a tolerance of
                // the step's rounding only, and segments shorter than the step are skipped).
                let (mut a, mut b) = (vec![0.0; theta.len()], vec![0.0; theta.len()]);
                let dt = 1e-3;
                for k in 0..2600 {
                    let t = k as f64 * 0.01;
                    p.theta(t, &mut a);
                    p.theta(t + dt, &mut b);
                    for j in 0..theta.len() {
                        assert!(theta[j].contains(a[j]), "seed {seed} t {t}: {p:?}");
                        let r = (b[j] - a[j]) / dt;
                        assert!(
                            r >= rate[j].lo - 1e-6 && r <= rate[j].hi + 1e-6,
                            "seed {seed} t {t} param {j}: rate {r}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn rates_are_the_right_derivatives() {
        let acc = AccKnownMass::default();
        for seed in 0..100 {
            let mut rng = Rng::new(seed);
            let p = ThetaPath::random(
                &mut rng,
                acc.default_param_box(),
                acc.default_rate_box(),
                Kind::of_seed(seed),
                25.0,
            );
            let (mut a, mut b, mut r) = ([0.0; 4], [0.0; 4], [0.0; 4]);
            for k in 0..250 {
                let t = k as f64 * 0.1 + 0.0123;
                p.theta(t, &mut a);
                p.theta(t + 1e-6, &mut b);
                p.rate(t, &mut r);
                for j in 0..4 {
                    // Skip the rare step that contains a corner.
                    if let Path::Linear { t: knots, .. } = &p.paths[j] {
                        if knots.iter().any(|&k| k > t && k <= t + 1e-6) {
                            continue;
                        }
                    }
                    let fd = (b[j] - a[j]) / 1e-6;
                    assert!(
                        (fd - r[j]).abs() < 1e-5,
                        "seed {seed} t {t}: fd {fd} vs rate {r:?}"
                    );
                }
            }
        }
    }
}
