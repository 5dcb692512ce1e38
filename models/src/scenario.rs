//! True-parameter trajectories θ*(t) for closed-loop tests and examples.
//!
//! Each scenario keeps θ*(t) inside the parameter box Θ and its derivative inside the rate box Θ_d (almost
//! everywhere: piecewise-linear profiles have corners). Parameters whose rate box is [0, 0] are constant.
//!
//! The library's seeded generators are [`rcbf::scenario`] (the same SplitMix64, [`crate::rng::Rng`] is a
//! re-export of it). These profiles stay because the paper's runs, the baselines' tests and the examples are
//! pinned to their values: this `BangBang` reflects on the fly and [`Profile::random`] draws in its own order,
//! so replacing them by the library's knot-based profiles would change those figures.

use crate::rng::Rng;
use rcbf::Interval;

/// How a time-varying parameter moves.
#[derive(Clone, Debug, PartialEq)]
pub enum Profile {
    /// Constant at a value.
    Constant(f64),
    /// c + a·sin(ω t + φ), with a·ω inside the rate box and the range inside Θ.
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
    /// Piecewise linear with slopes at the rate bounds, switching at given times and reflecting at the box
    /// bounds: the most adversarial profile for a rate bound (bang-bang in θ̇).
    BangBang {
        /// Initial value.
        start: f64,
        /// Initial slope sign (+1 or −1).
        sign: f64,
        /// Times at which the slope flips.
        switches: Vec<f64>,
        /// Box.
        lo: f64,
        /// Box.
        hi: f64,
        /// Slope when rising.
        up: f64,
        /// Slope (negative) when falling.
        down: f64,
    },
}

impl Profile {
    /// The value at time t.
    pub fn at(&self, t: f64) -> f64 {
        match self {
            Profile::Constant(c) => *c,
            Profile::Sine { c, a, w, phase } => c + a * (w * t + phase).sin(),
            Profile::BangBang {
                start,
                sign,
                switches,
                lo,
                hi,
                up,
                down,
            } => {
                // Integrate the piecewise-constant slope exactly, segment by segment, reflecting at the bounds.
                let (mut x, mut s, mut t0) = (*start, *sign, 0.0);
                let mut events: Vec<f64> = switches.iter().copied().filter(|&e| e < t).collect();
                events.push(t);
                for e in events {
                    let mut dt = e - t0;
                    while dt > 0.0 {
                        let slope = if s > 0.0 { *up } else { *down };
                        if slope == 0.0 {
                            break;
                        }
                        let room = if slope > 0.0 { hi - x } else { x - lo };
                        let t_hit = room / slope.abs();
                        if t_hit >= dt {
                            x += slope * dt;
                            dt = 0.0;
                        } else {
                            x = if slope > 0.0 { *hi } else { *lo };
                            dt -= t_hit;
                            s = -s;
                        }
                    }
                    t0 = e;
                    if e < t {
                        s = -s;
                    }
                }
                x.clamp(*lo, *hi)
            }
        }
    }

    /// A random profile inside `bounds` with rate inside `rate`; `kind` 0 constant, 1 sine, 2 bang-bang.
    pub fn random(
        rng: &mut Rng,
        bounds: Interval,
        rate: Interval,
        kind: usize,
        horizon: f64,
    ) -> Profile {
        let (lo, hi) = (bounds.lo, bounds.hi);
        let rmax = rate.hi.min(-rate.lo).max(0.0);
        if rmax == 0.0 || kind == 0 {
            return Profile::Constant(rng.uniform(lo, hi));
        }
        match kind {
            1 => {
                let a = rng.uniform(0.0, (hi - lo) / 2.0);
                let c = rng.uniform(lo + a, hi - a);
                // a·ω ≤ rmax, leaving a margin of one part in 10^9 for rounding.
                let w = if a > 0.0 {
                    rng.uniform(0.05, 1.0) * rmax / a * (1.0 - 1e-9)
                } else {
                    0.0
                };
                Profile::Sine {
                    c,
                    a,
                    w,
                    phase: rng.uniform(0.0, std::f64::consts::TAU),
                }
            }
            _ => {
                let mut switches = Vec::new();
                let mut t = 0.0;
                loop {
                    t += rng.uniform(0.5, 6.0);
                    if t >= horizon {
                        break;
                    }
                    switches.push(t);
                }
                Profile::BangBang {
                    start: rng.uniform(lo, hi),
                    sign: if rng.unit() < 0.5 { 1.0 } else { -1.0 },
                    switches,
                    lo,
                    hi,
                    up: rate.hi,
                    down: rate.lo,
                }
            }
        }
    }
}

/// A θ*(t): one profile per parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Per parameter.
    pub profiles: Vec<Profile>,
}

impl Scenario {
    /// θ*(t).
    pub fn theta(&self, t: f64, out: &mut [f64]) {
        for (o, p) in out.iter_mut().zip(&self.profiles) {
            *o = p.at(t);
        }
    }

    /// A random scenario: constant parameters where the rate box is [0, 0], and for the others a profile of
    /// the given kind (0 constant, 1 sine, 2 bang-bang).
    pub fn random(
        rng: &mut Rng,
        theta: &[Interval],
        rate: &[Interval],
        kind: usize,
        horizon: f64,
    ) -> Scenario {
        Scenario {
            profiles: theta
                .iter()
                .zip(rate)
                .map(|(&b, &r)| Profile::random(rng, b, r, kind, horizon))
                .collect(),
        }
    }
}
