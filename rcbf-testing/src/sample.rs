//! The points of a box and the comparison of an enclosure with the values seen there.
//!
//! The points of one box: its centre, its vertices (all of them up to 2^6 free coordinates, otherwise 64
//! random ones), one point on an edge along each free coordinate (the others at a random vertex), the random
//! points asked for (each coordinate at an end with probability 1/8), and for the outputs named, a coordinate
//! search from the best point seen toward the minimum and toward the maximum (steps from a quarter of the
//! width, halved when no step improves, at most [`CLIMB_ROUNDS`] rounds, each over every free coordinate or
//! [`CLIMB_COORDS`] random ones where there are more).

use crate::report::{Line, Tightness};
use crate::rng::Rng;
use rcbf_runtime::Interval;

/// The rounds of one local search.
pub(crate) const CLIMB_ROUNDS: usize = 10;
/// Up to this many free coordinates every vertex is visited.
const ALL_VERTICES: usize = 6;
/// The coordinates one round of a local search tries (a random choice of them where there are more).
const CLIMB_COORDS: usize = 8;

/// The extremes of one output's point values, with the points where they were seen.
#[derive(Clone, Debug)]
pub(crate) struct Seen {
    pub(crate) min: f64,
    pub(crate) max: f64,
    pub(crate) min_at: Vec<f64>,
    pub(crate) max_at: Vec<f64>,
    /// A point where the value was NaN, if any.
    pub(crate) nan_at: Option<Vec<f64>>,
}

impl Seen {
    fn new(d: usize) -> Seen {
        Seen {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            min_at: vec![0.0; d],
            max_at: vec![0.0; d],
            nan_at: None,
        }
    }

    fn add(&mut self, v: f64, p: &[f64]) {
        if v.is_nan() {
            if self.nan_at.is_none() {
                self.nan_at = Some(p.to_vec());
            }
            return;
        }
        if v < self.min {
            self.min = v;
            self.min_at.copy_from_slice(p);
        }
        if v > self.max {
            self.max = v;
            self.max_at.copy_from_slice(p);
        }
    }

    /// The sampled spread, when at least one finite value was seen.
    pub(crate) fn width(&self) -> Option<f64> {
        (self.min.is_finite() && self.max.is_finite()).then_some(self.max - self.min)
    }

    /// Some value seen was not finite: the model says the quantity is singular in the box.
    pub(crate) fn singular(&self) -> bool {
        self.nan_at.is_some() || self.min.is_infinite() || self.max.is_infinite()
    }
}

/// A point function with several outputs over a box.
pub(crate) type Eval<'a> = &'a mut dyn FnMut(&[f64], &mut [f64]);

/// The values of the `k` outputs of `eval` over `bx`: `random` random points and the fixed ones (module
/// docs), and a search toward both extremes of each output in `climb`. Returns what was seen and the number of
/// points evaluated.
pub(crate) fn explore(
    bx: &[Interval],
    k: usize,
    eval: Eval<'_>,
    random: usize,
    climb: &[usize],
    rng: &mut Rng,
) -> (Vec<Seen>, usize) {
    let d = bx.len();
    let free: Vec<usize> = (0..d).filter(|&j| bx[j].lo < bx[j].hi).collect();
    let mut seen = vec![Seen::new(d); k];
    let mut out = vec![0.0; k];
    let mut count = 0usize;
    let mut probe = |p: &[f64], out: &mut [f64], seen: &mut [Seen]| {
        eval(p, out);
        for (s, &v) in seen.iter_mut().zip(out.iter()) {
            s.add(v, p);
        }
    };
    let mut p: Vec<f64> = bx.iter().map(|b| b.mid().clamp(b.lo, b.hi)).collect();
    probe(&p, &mut out, &mut seen);
    count += 1;
    let all = free.len() <= ALL_VERTICES;
    let n_vertices = if all { 1usize << free.len() } else { 64 };
    let vertex = |mask: u64, p: &mut [f64]| {
        for (bit, &j) in free.iter().enumerate() {
            p[j] = if bit < 64 && mask >> bit & 1 == 1 {
                bx[j].hi
            } else {
                bx[j].lo
            };
        }
    };
    for c in 0..n_vertices {
        let mask = if all { c as u64 } else { rng.next_u64() };
        vertex(mask, &mut p);
        probe(&p, &mut out, &mut seen);
        count += 1;
    }
    for &j in &free {
        vertex(rng.next_u64(), &mut p);
        p[j] = (bx[j].lo + (bx[j].hi - bx[j].lo) * rng.unit()).clamp(bx[j].lo, bx[j].hi);
        probe(&p, &mut out, &mut seen);
        count += 1;
    }
    for _ in 0..random {
        for (pj, b) in p.iter_mut().zip(bx) {
            *pj = match rng.below(16) {
                0 => b.lo,
                1 => b.hi,
                _ => (b.lo + (b.hi - b.lo) * rng.unit()).clamp(b.lo, b.hi),
            };
        }
        probe(&p, &mut out, &mut seen);
        count += 1;
    }
    for &j in climb {
        for dir in 0..2 {
            let (start, mut cur) = if dir == 0 {
                (seen[j].min_at.clone(), seen[j].min)
            } else {
                (seen[j].max_at.clone(), seen[j].max)
            };
            if !cur.is_finite() {
                continue;
            }
            let mut p = start;
            let mut step: Vec<f64> = bx.iter().map(|b| (b.hi - b.lo) / 4.0).collect();
            for _ in 0..CLIMB_ROUNDS {
                let mut improved = false;
                let coords: Vec<usize> = if free.len() <= CLIMB_COORDS {
                    free.clone()
                } else {
                    (0..CLIMB_COORDS)
                        .map(|_| free[rng.below(free.len())])
                        .collect()
                };
                for &c in &coords {
                    for s in [step[c], -step[c]] {
                        let old = p[c];
                        p[c] = (old + s).clamp(bx[c].lo, bx[c].hi);
                        probe(&p, &mut out, &mut seen);
                        count += 1;
                        let v = out[j];
                        if v.is_finite() && if dir == 0 { v < cur } else { v > cur } {
                            cur = v;
                            improved = true;
                        } else {
                            p[c] = old;
                        }
                    }
                }
                if !improved {
                    step.iter_mut().for_each(|s| *s /= 2.0);
                }
            }
        }
    }
    (seen, count)
}

/// What an enclosure is, compared with the values seen.
pub(crate) enum Verdict {
    /// Not inverted, finite and containing every value.
    Ok,
    /// Not finite (an infinite or NaN end), containing every value: accepted where the model says the
    /// quantity is singular, a failure otherwise (decided by the caller).
    NonFinite,
    /// A value outside: the value and its point.
    Outside(f64, Vec<f64>),
    /// lo > hi.
    Inverted,
    /// A NaN value at a point, with a finite enclosure (which claims a bound where the quantity is
    /// undefined).
    NanInside(Vec<f64>),
}

/// The comparison, with no tolerance. An extreme value seen outside `e` is passed to `rounding` (the value and
/// its point), which says whether the miss is one of the point value's own rounding (see
/// `compare::Sink::enclosure`); such misses are counted in `rounded` and are not a verdict.
pub(crate) fn judge(
    e: Interval,
    s: &Seen,
    rounding: &mut dyn FnMut(f64, &[f64]) -> bool,
    rounded: &mut usize,
) -> Verdict {
    if e.lo > e.hi {
        return Verdict::Inverted;
    }
    if e.lo.is_nan() || e.hi.is_nan() {
        return Verdict::NonFinite;
    }
    if s.min < e.lo {
        if !rounding(s.min, &s.min_at) {
            return Verdict::Outside(s.min, s.min_at.clone());
        }
        *rounded += 1;
    }
    if s.max > e.hi {
        if !rounding(s.max, &s.max_at) {
            return Verdict::Outside(s.max, s.max_at.clone());
        }
        *rounded += 1;
    }
    if !e.is_finite() {
        return Verdict::NonFinite;
    }
    if let Some(at) = &s.nan_at {
        return Verdict::NanInside(at.clone());
    }
    Verdict::Ok
}

/// The width ratios of one form of one quantity.
#[derive(Clone, Debug, Default)]
pub(crate) struct Ratios {
    pub(crate) form: String,
    pub(crate) ratios: Vec<f64>,
}

impl Ratios {
    pub(crate) fn new(form: String) -> Ratios {
        Ratios {
            form,
            ratios: Vec::new(),
        }
    }

    /// Adds the box's ratio where the sampled spread is positive and the enclosure finite.
    pub(crate) fn add(&mut self, e: Interval, s: &Seen) {
        if let Some(w) = s.width() {
            if w > 0.0 && e.is_finite() && e.lo <= e.hi {
                self.ratios.push(e.width() / w);
            }
        }
    }

    pub(crate) fn summary(mut self) -> Option<Tightness> {
        if self.ratios.is_empty() {
            return None;
        }
        self.ratios.sort_by(f64::total_cmp);
        let n = self.ratios.len();
        Some(Tightness {
            form: self.form,
            median: self.ratios[n / 2],
            worst: self.ratios[n - 1],
            boxes: n,
        })
    }
}

/// A line with its tightness ratios per form, as it is being filled.
pub(crate) struct Acc {
    pub(crate) line: Line,
    pub(crate) ratios: Vec<Ratios>,
}

impl Acc {
    pub(crate) fn new(line: Line, forms: &[String]) -> Acc {
        Acc {
            line,
            ratios: forms.iter().cloned().map(Ratios::new).collect(),
        }
    }

    pub(crate) fn finish(mut self) -> Line {
        self.line.tightness = self
            .ratios
            .into_iter()
            .filter_map(Ratios::summary)
            .collect();
        self.line
    }
}
