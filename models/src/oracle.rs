//! An estimate of the true robust margin of a barrier, independent of every enclosure: for a state x and an
//! input u,
//!
//! m(x, u) = min over θ ∈ Θ, θ̇ ∈ Θ_d of ḣ + α(h) = min over θ of [L_f h + α(h) + L_g h u + min over θ̇ of
//! ∂h/∂θ θ̇](x, θ),
//!
//! computed from the model's point functions at fixed θ ([`Model::barrier_point`]: L_f h + α(h), L_g h and
//! ∂h/∂θ, the generated derivatives that `rcbf::testing::check` compares with finite differences). The part in
//! θ̇ is linear, so its minimum over the box is exact: Σ_j min(∂h/∂θ_j θ̇_j,lo, ∂h/∂θ_j θ̇_j,hi). The part in θ
//! is not: it is minimised by dense sampling of Θ (a grid of k points per parameter with k^p ≈
//! [`GRID_BUDGET`], ends included, plus [`RANDOM_POINTS`] seeded uniform points) and then by a projected
//! pattern search (Hooke–Jeeves: coordinate steps of 1/8 of the box's width per parameter, halved until 1e−9
//! of it, with pattern moves along each successful sweep's displacement, so that a valley across the axes is
//! followed) from the best [`STARTS`] samples.
//!
//! **What the numbers are.** Every value the oracle returns is ḣ + α(h) at an actual θ ∈ Θ (and the
//! minimising θ̇, a vertex of Θ_d), evaluated in f64. So it is an *upper* estimate of the true minimum: the
//! true m(x, u) is at most the oracle's value (up to the rounding of one point evaluation), and a negative
//! oracle value is a witness that u is not robust at x. A row that admits u soundly has true m(x, u) ≥ 0, hence
//! oracle ≥ 0: a row-admitted u with a negative oracle value refutes the row's soundness (the tests in
//! models/tests/all/joint_eval.rs check exactly this). The other way, an oracle value ≥ 0 is evidence, not
//! proof, that u is robust: the search may miss a narrow minimum.
//!
//! A barrier's state margin, max over u ∈ U of m(x, u), is estimated over a grid of U
//! ([`crate::joint_eval`]), so it is a lower estimate in u of an upper estimate in θ.
//!
//! Cost: per state and barrier one pass over the samples ([`ThetaSamples::new`], about 2 000 point evaluations);
//! per input one minimum over the stored samples (m + 1 multiply-adds each) and, where that minimum is ≥ 0,
//! one local descent (a few hundred evaluations). The descent's minimiser is added to the samples, so the next
//! inputs see it.

use rcbf::{Interval, Model};

use crate::rng::Rng;

/// About how many grid points of Θ per state and barrier.
pub const GRID_BUDGET: usize = 1500;
/// Seeded uniform points of Θ added to the grid.
pub const RANDOM_POINTS: usize = 512;
/// The local descent starts from this many of the best samples.
pub const STARTS: usize = 3;
/// A bound on the sweeps of one local descent (it normally ends when its steps reach 1e−9 of the box).
const MAX_SWEEPS: usize = 2_000;

/// One barrier's pieces at the sampled parameters of one state: for each sample θ_s, a_s = L_f h + α(h) +
/// min over Θ_d of ∂h/∂θ θ̇, and L_g h (length m), so that ḣ + α(h) at (θ_s, u) minimised over θ̇ is
/// a_s + L_g h · u.
#[derive(Clone, Debug)]
pub struct ThetaSamples {
    m: usize,
    p: usize,
    theta: Vec<f64>,
    a: Vec<f64>,
    lg: Vec<f64>,
    lg_buf: Vec<f64>,
    dh_buf: Vec<f64>,
    zero: Vec<f64>,
}

/// ḣ + α(h) at θ minimised over θ̇ ∈ Θ_d (exactly, by signs), with L_g h written to `lg`; NaN if the point
/// functions are not finite there.
fn point_margin<M: Model + ?Sized>(
    model: &M,
    barrier: usize,
    x: &[f64],
    theta: &[f64],
    zero: &[f64],
    lg: &mut [f64],
    dh: &mut [f64],
) -> f64 {
    let pt = model.barrier_point(barrier, x, theta, zero, lg, dh);
    let rate = model.default_rate_box();
    let mut a = pt.lf_h_alpha;
    for (d, r) in dh.iter().zip(rate) {
        a += (d * r.lo).min(d * r.hi);
    }
    a
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl ThetaSamples {
    /// The samples of barrier `barrier` at state `x` (grid plus seeded random points of the model's Θ).
    pub fn new<M: Model + ?Sized>(model: &M, barrier: usize, x: &[f64], seed: u64) -> ThetaSamples {
        let (m, p) = (model.n_input(), model.n_param());
        let theta_box = model.default_param_box();
        let mut s = ThetaSamples {
            m,
            p,
            theta: Vec::new(),
            a: Vec::new(),
            lg: Vec::new(),
            lg_buf: vec![0.0; m],
            dh_buf: vec![0.0; p],
            zero: vec![0.0; p],
        };
        let k = grid_side(p);
        let total = k.pow(p as u32);
        let mut th = vec![0.0; p];
        for idx in 0..total {
            let mut r = idx;
            for (j, b) in theta_box.iter().enumerate() {
                let i = r % k;
                r /= k;
                th[j] = level(*b, i, k);
            }
            s.push(model, barrier, x, &th);
        }
        let mut rng = Rng::new(seed);
        for _ in 0..RANDOM_POINTS {
            for (j, b) in theta_box.iter().enumerate() {
                th[j] = rng.uniform(b.lo, b.hi);
            }
            s.push(model, barrier, x, &th);
        }
        s
    }

    /// Evaluates the model at θ and stores the sample (a non-finite value is stored as −∞: the oracle then
    /// reports the input as not robust, the honest reading of a quantity that is undefined somewhere in Θ).
    fn push<M: Model + ?Sized>(&mut self, model: &M, barrier: usize, x: &[f64], theta: &[f64]) {
        let a = point_margin(
            model,
            barrier,
            x,
            theta,
            &self.zero,
            &mut self.lg_buf,
            &mut self.dh_buf,
        );
        let finite = a.is_finite() && self.lg_buf.iter().all(|v| v.is_finite());
        self.theta.extend_from_slice(theta);
        self.a.push(if finite { a } else { f64::NEG_INFINITY });
        if finite {
            self.lg.extend_from_slice(&self.lg_buf);
        } else {
            self.lg.extend(std::iter::repeat_n(0.0, self.m));
        }
    }

    /// The parameter θ of the stored sample `s`.
    pub fn theta(&self, s: usize) -> &[f64] {
        &self.theta[s * self.p..(s + 1) * self.p]
    }

    /// Number of stored samples.
    pub fn len(&self) -> usize {
        self.a.len()
    }

    /// Whether no sample is stored.
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    /// min over the stored samples of ḣ + α(h) at u (θ̇ minimised exactly), and the sample's index.
    pub fn sampled_min(&self, u: &[f64]) -> (f64, usize) {
        let mut best = (f64::INFINITY, 0);
        for s in 0..self.a.len() {
            let v = self.a[s] + dot(&self.lg[s * self.m..(s + 1) * self.m], u);
            if v < best.0 {
                best = (v, s);
            }
        }
        best
    }

    /// The oracle's m(x, u): the sampled minimum, refined by the projected pattern search in θ from the best
    /// [`STARTS`] samples when it is ≥ 0 (a negative sampled minimum is already a witness); the minimisers the
    /// descent finds are stored as samples. `model`, `barrier` and `x` must be those of [`ThetaSamples::new`].
    pub fn margin<M: Model + ?Sized>(
        &mut self,
        model: &M,
        barrier: usize,
        x: &[f64],
        u: &[f64],
    ) -> f64 {
        let (best, _) = self.sampled_min(u);
        if best < 0.0 || !best.is_finite() {
            return best;
        }
        self.refined_min(model, barrier, x, u)
    }

    /// The sampled minimum refined by the pattern search from the best [`STARTS`] samples, whatever its sign
    /// (what [`ThetaSamples::margin`] does when the sampled minimum is ≥ 0); the minimisers are stored.
    pub fn refined_min<M: Model + ?Sized>(
        &mut self,
        model: &M,
        barrier: usize,
        x: &[f64],
        u: &[f64],
    ) -> f64 {
        let (best, _) = self.sampled_min(u);
        if !best.is_finite() {
            return best;
        }
        // The best few samples as starts.
        let mut order: Vec<(f64, usize)> = (0..self.a.len())
            .map(|s| {
                (
                    self.a[s] + dot(&self.lg[s * self.m..(s + 1) * self.m], u),
                    s,
                )
            })
            .collect();
        let n = STARTS.min(order.len());
        order.select_nth_unstable_by(n.saturating_sub(1), |a, b| a.0.total_cmp(&b.0));
        let starts: Vec<Vec<f64>> = order[..n]
            .iter()
            .map(|&(_, s)| self.theta[s * self.p..(s + 1) * self.p].to_vec())
            .collect();
        let mut result = best;
        for start in starts {
            let (v, th) = self.descend(model, barrier, x, u, start);
            if v < result {
                result = v;
            }
            self.push(model, barrier, x, &th);
        }
        result
    }

    /// Projected pattern search (Hooke–Jeeves) of ḣ + α(h) at u over Θ from `theta`.
    fn descend<M: Model + ?Sized>(
        &mut self,
        model: &M,
        barrier: usize,
        x: &[f64],
        u: &[f64],
        mut theta: Vec<f64>,
    ) -> (f64, Vec<f64>) {
        let theta_box = model.default_param_box();
        let eval = |s: &mut ThetaSamples, th: &[f64]| {
            let a = point_margin(model, barrier, x, th, &s.zero, &mut s.lg_buf, &mut s.dh_buf);
            let v = a + dot(&s.lg_buf, u);
            if v.is_finite() {
                v
            } else {
                f64::NEG_INFINITY
            }
        };
        let clamp = |th: &mut [f64]| {
            for (t, b) in th.iter_mut().zip(theta_box) {
                *t = t.clamp(b.lo, b.hi);
            }
        };
        // One exploratory sweep (Hooke–Jeeves): per coordinate, a step either way if it lowers the value.
        let explore = |s: &mut ThetaSamples, th: &mut Vec<f64>, mut v: f64, step: &[f64]| {
            for j in 0..th.len() {
                if step[j] == 0.0 {
                    continue;
                }
                for dir in [-1.0, 1.0] {
                    let old = th[j];
                    th[j] = (old + dir * step[j]).clamp(theta_box[j].lo, theta_box[j].hi);
                    let w = eval(s, th);
                    if w < v {
                        v = w;
                        break;
                    }
                    th[j] = old;
                }
            }
            v
        };
        let mut value = eval(self, &theta);
        let mut step: Vec<f64> = theta_box.iter().map(|b| b.width() / 8.0).collect();
        let floor: Vec<f64> = theta_box.iter().map(|b| b.width() * 1e-9).collect();
        let mut evals = 0usize;
        while step.iter().zip(&floor).any(|(s, f)| s > f) && evals < MAX_SWEEPS {
            evals += 1;
            let mut next = theta.clone();
            let v = explore(self, &mut next, value, &step);
            if v < value {
                // Pattern moves along the sweep's displacement while they keep helping: a narrow valley
                // that is not aligned with the axes is followed instead of stalling the step sizes.
                let mut base = theta;
                theta = next;
                value = v;
                loop {
                    evals += 1;
                    let mut trial: Vec<f64> =
                        theta.iter().zip(&base).map(|(t, b)| 2.0 * t - b).collect();
                    clamp(&mut trial);
                    let w0 = eval(self, &trial);
                    let w = explore(self, &mut trial, w0, &step);
                    if w < value && evals < MAX_SWEEPS {
                        base = std::mem::replace(&mut theta, trial);
                        value = w;
                    } else {
                        break;
                    }
                }
            } else {
                for (s, f) in step.iter_mut().zip(&floor) {
                    *s = if *s * 0.5 > *f { *s * 0.5 } else { 0.0 };
                }
            }
            if value == f64::NEG_INFINITY {
                break;
            }
        }
        (value, theta)
    }
}

/// Grid points per parameter: the largest k ≥ 2 with k^p ≤ [`GRID_BUDGET`].
fn grid_side(p: usize) -> usize {
    if p == 0 {
        return 1;
    }
    let mut k = 2usize;
    while (k + 1)
        .checked_pow(p as u32)
        .is_some_and(|t| t <= GRID_BUDGET)
    {
        k += 1;
    }
    k
}

/// The i-th of k equally spaced points of the interval, ends exact.
pub(crate) fn level(b: Interval, i: usize, k: usize) -> f64 {
    if k <= 1 {
        return 0.5 * (b.lo + b.hi);
    }
    if i == 0 {
        b.lo
    } else if i == k - 1 {
        b.hi
    } else {
        b.lo + (b.hi - b.lo) * i as f64 / (k - 1) as f64
    }
}
