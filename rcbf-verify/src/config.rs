//! [`Config`]: what a verification runs over and how far it goes, with documented defaults, and its
//! resolution against a model into the checked [`Setup`] the search reads (with [`relevant`], the state
//! coordinates each barrier depends on); and [`Progress`], what the progress callback receives.

use std::fmt;
use std::time::Duration;

use rcbf_interval::Interval;
use rcbf_runtime::{BarrierMethod, Bounding, DimensionError, Model, ParamBoxes, Polytope};

use crate::error::VerifyError;
use crate::sample::{lerp, SplitMix};

/// Default depth limit per state: a cell at depth `d` has been bisected `d` times, so `10 n` allows
/// $2^{10} = 1024$ cells per coordinate when every coordinate matters. On the ACC models (n = 2) that resolves
/// the band to about 0.03 m/s by 0.1 m, fine enough that under 1 % of it stays undecided.
pub const DEPTH_PER_STATE: u32 = 10;

/// Upper end of the default depth limit, whatever the number of states.
pub const MAX_DEFAULT_DEPTH: u32 = 60;

/// Default budget of evaluated cells. Every evaluated cell is kept until the end (as a leaf or as the parent of
/// the next level), so the budget bounds the memory as well as the time: two million cells of a 6-state model
/// take a few hundred megabytes.
pub const DEFAULT_MAX_CELLS: u64 = 2_000_000;

/// The default band thickness as a share of the spread of $h$ over the region (see [`Config::band`]).
pub const DEFAULT_BAND_SHARE: f64 = 0.01;

/// Default number of pseudo-random points per cell tried as counterexamples, besides the centre.
pub const DEFAULT_SAMPLES: usize = 2;

/// Default number of counterexamples kept per barrier (and for the joint property): the most negative ones.
pub const DEFAULT_WORST: usize = 10;

/// The band thickness ε of one barrier.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Band {
    /// [`DEFAULT_BAND_SHARE`] of the spread of $h$ over the region.
    Auto,
    /// A given thickness.
    Value(f64),
}

/// The progress callback: called by the thread that drives the search, one call at a time, between chunks of
/// cells.
type ProgressFn<'a> = dyn Fn(&Progress) + Sync + 'a;

/// What [`verify`](crate::verify) checks, and how far it goes. Builder style: every setting has a default,
/// taken from the model where the model declares one.
///
/// | setting | default | why |
/// |---|---|---|
/// | [`region`](Config::region) | the model's `region` declaration ([`Model::default_region`]) | the region is part of the claim; without one, an error names the remedy |
/// | [`param_box`](Config::param_box), [`rate_box`](Config::rate_box) | the declared $\Theta$, $\Theta_d$ | the sets the filter is robust to |
/// | [`input_box`](Config::input_box) | the declared $\mathcal U$ | an unbounded input is an error: "some $u \in \mathcal U$" needs a bounded $\mathcal U$ |
/// | [`band`](Config::band) | 1 % of the spread of $h$ over the region, per barrier | see below |
/// | [`safe_set`](Config::safe_set) | `false` (the band) | the band suffices for invariance and is much cheaper |
/// | [`max_depth`](Config::max_depth) | [`DEPTH_PER_STATE`] per state, at most [`MAX_DEFAULT_DEPTH`] | resolution of the boundary between proven and refuted parts |
/// | [`max_cells`](Config::max_cells) | [`DEFAULT_MAX_CELLS`] | bounds time and memory |
/// | [`time_limit`](Config::time_limit) | none | a time limit makes the result depend on the machine |
/// | [`threads`](Config::threads) | rayon's default (the number of CPUs) | |
/// | [`bounding`](Config::bounding) | the declared [`Model::barrier_bounding`] | the filter's own enclosures |
/// | [`samples`](Config::samples) | [`DEFAULT_SAMPLES`] points per cell besides the centre | counterexamples off the cell's centre |
/// | [`worst`](Config::worst) | [`DEFAULT_WORST`] | the counterexamples reported |
///
/// **The band.** Invariance of the safe set needs the robust condition only on the band
/// $B = \{x : 0 \le h(x, \theta) \le \varepsilon \text{ for some } \theta \in \Theta\}$, for any $\varepsilon > 0$
/// (see the crate documentation), so a thin band is the cheapest property that still means something. It
/// should not be thinner than what $h$ can change by between two samples of a digital controller, or the
/// continuous-time guarantee says little about the sampled loop. The default is therefore relative to the
/// scale of $h$: 1 % of the spread of the point values of $h$ (at the centre of $\Theta$) over a fixed grid of
/// the region (its corners, centre and the midpoints of its edges, or 1024 fixed pseudo-random points when that
/// grid has more than 4096 points); for the ACC models that is about 1.6 m of the time-to-collision margin,
/// for the shoulder 0.02 rad. A barrier whose $h$ is constant there gets $\varepsilon = 1$.
pub struct Config<'a> {
    pub(crate) region: Option<Vec<Interval>>,
    pub(crate) theta: Option<Vec<Interval>>,
    pub(crate) theta_dot: Option<Vec<Interval>>,
    pub(crate) input: Option<Vec<Interval>>,
    band_all: Band,
    band_each: Vec<(usize, f64)>,
    pub(crate) safe_set: bool,
    pub(crate) max_depth: Option<u32>,
    pub(crate) max_cells: u64,
    pub(crate) time_limit: Option<Duration>,
    pub(crate) threads: Option<usize>,
    bounding: Vec<(usize, Bounding)>,
    pub(crate) samples: usize,
    pub(crate) worst: usize,
    pub(crate) progress: Option<Box<ProgressFn<'a>>>,
}

impl fmt::Debug for Config<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Config")
            .field("region", &self.region)
            .field("theta", &self.theta)
            .field("theta_dot", &self.theta_dot)
            .field("input", &self.input)
            .field("band_all", &self.band_all)
            .field("band_each", &self.band_each)
            .field("safe_set", &self.safe_set)
            .field("max_depth", &self.max_depth)
            .field("max_cells", &self.max_cells)
            .field("time_limit", &self.time_limit)
            .field("threads", &self.threads)
            .field("bounding", &self.bounding)
            .field("samples", &self.samples)
            .field("worst", &self.worst)
            .field("progress", &self.progress.is_some())
            .finish()
    }
}

impl Default for Config<'_> {
    fn default() -> Self {
        Config {
            region: None,
            theta: None,
            theta_dot: None,
            input: None,
            band_all: Band::Auto,
            band_each: Vec::new(),
            safe_set: false,
            max_depth: None,
            max_cells: DEFAULT_MAX_CELLS,
            time_limit: None,
            threads: None,
            bounding: Vec::new(),
            samples: DEFAULT_SAMPLES,
            worst: DEFAULT_WORST,
            progress: None,
        }
    }
}

impl<'a> Config<'a> {
    /// Every setting at its default (see the type's documentation).
    pub fn new() -> Self {
        Config::default()
    }

    /// The region: one interval per state. A coordinate of zero width is allowed (it is never split: the
    /// verification is then over a slice).
    pub fn region(mut self, region: &[Interval]) -> Self {
        self.region = Some(region.to_vec());
        self
    }

    /// The parameter box $\Theta$. A filter built with a polytope $\Theta$ is verified over the polytope's
    /// bounding box: sound for the proofs (the box contains the polytope), but a counterexample over the box
    /// need not be one over the polytope.
    pub fn param_box(mut self, theta: &[Interval]) -> Self {
        self.theta = Some(theta.to_vec());
        self
    }

    /// The rate box $\Theta_d$ (same remark about polytopes as [`Config::param_box`]).
    pub fn rate_box(mut self, theta_dot: &[Interval]) -> Self {
        self.theta_dot = Some(theta_dot.to_vec());
        self
    }

    /// The input box $\mathcal U$ (finite).
    pub fn input_box(mut self, input: &[Interval]) -> Self {
        self.input = Some(input.to_vec());
        self
    }

    /// The band thickness ε of every barrier (finite, positive). Overrides the default; [`Config::band_for`]
    /// overrides this for one barrier.
    pub fn band(mut self, eps: f64) -> Self {
        self.band_all = Band::Value(eps);
        self
    }

    /// The band thickness of barrier `i`.
    pub fn band_for(mut self, i: usize, eps: f64) -> Self {
        self.band_each.retain(|(j, _)| *j != i);
        self.band_each.push((i, eps));
        self
    }

    /// Verify the whole safe set $\{x : h(x, \theta) \ge 0 \text{ for some } \theta\}$ instead of the band. With
    /// several barriers this is also the property under which the filter's QP (which imposes every barrier's
    /// row everywhere) is feasible wherever all safe sets meet.
    pub fn safe_set(mut self, on: bool) -> Self {
        self.safe_set = on;
        self
    }

    /// The depth limit: a cell that has been bisected this many times is not split again.
    pub fn max_depth(mut self, depth: u32) -> Self {
        self.max_depth = Some(depth);
        self
    }

    /// The budget of evaluated cells. When it is used up, the search stops: the cells evaluated at the last
    /// depth stay leaves with their classification, and the halves not evaluated are replaced by the cell
    /// they were split from (so a refuted cell stays refuted). The cut is made in the fixed order of the cells
    /// and never between two halves of a cell (the budget may be exceeded by one cell), so the result does not
    /// depend on the thread count.
    pub fn max_cells(mut self, cells: u64) -> Self {
        self.max_cells = cells;
        self
    }

    /// A time limit: when it passes, the search stops as at the cell budget ([`Config::max_cells`]). Unlike the
    /// depth and cell limits it makes the result depend on the machine.
    pub fn time_limit(mut self, limit: Duration) -> Self {
        self.time_limit = Some(limit);
        self
    }

    /// The number of worker threads (0: rayon's default).
    pub fn threads(mut self, threads: usize) -> Self {
        self.threads = (threads > 0).then_some(threads);
        self
    }

    /// The enclosure form of barrier `i`'s row (default: the declared one, which the filter uses).
    pub fn bounding(mut self, i: usize, bounding: Bounding) -> Self {
        self.bounding.retain(|(j, _)| *j != i);
        self.bounding.push((i, bounding));
        self
    }

    /// The number of pseudo-random points per cell tried as counterexamples, besides the centre.
    pub fn samples(mut self, samples: usize) -> Self {
        self.samples = samples;
        self
    }

    /// How many counterexamples to keep per barrier and for the joint property (the most negative margins).
    pub fn worst(mut self, k: usize) -> Self {
        self.worst = k;
        self
    }

    /// A progress callback, called after every chunk of cells by the thread that drives the search (one call at
    /// a time; for a progress bar).
    pub fn progress(mut self, f: impl Fn(&Progress) + Sync + 'a) -> Self {
        self.progress = Some(Box::new(f));
        self
    }
}

// ----------------------------------------------------------------------------------------------------------
// Resolution.

/// The checked configuration for one model: every box, ε and bounding fixed.
#[derive(Debug)]
pub(crate) struct Setup {
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) p: usize,
    pub(crate) nb: usize,
    pub(crate) region: Vec<Interval>,
    pub(crate) theta: Vec<Interval>,
    pub(crate) theta_dot: Vec<Interval>,
    pub(crate) input: Vec<Interval>,
    /// $\Theta$ and $\Theta_d$ as polytopes (the QPs of the L rows take them).
    pub(crate) theta_set: Polytope,
    pub(crate) theta_dot_set: Polytope,
    pub(crate) eps: Vec<f64>,
    pub(crate) safe_set: bool,
    pub(crate) max_depth: u32,
    pub(crate) max_cells: u64,
    pub(crate) time_limit: Option<Duration>,
    pub(crate) bounding: Vec<Bounding>,
    pub(crate) methods: Vec<BarrierMethod>,
    pub(crate) samples: usize,
    pub(crate) worst: usize,
    /// Per barrier, the state coordinates its enclosures depend on (`relevant` below).
    pub(crate) relevant: Vec<Vec<bool>>,
}

fn check_box(
    what: &'static str,
    b: &[Interval],
    len: usize,
    finite: bool,
) -> Result<(), VerifyError> {
    DimensionError::check(what, len, b.len())?;
    for (index, iv) in b.iter().enumerate() {
        let ok = iv.lo <= iv.hi && (!finite || (iv.lo.is_finite() && iv.hi.is_finite()));
        if !ok {
            return Err(VerifyError::InvalidInterval {
                what,
                index,
                lo: iv.lo,
                hi: iv.hi,
            });
        }
    }
    Ok(())
}

impl Config<'_> {
    /// Checks the configuration against `model` and fills in every default.
    pub(crate) fn resolve<M: Model + ?Sized>(&self, model: &M) -> Result<Setup, VerifyError> {
        let (n, m, p, nb) = (
            model.n_state(),
            model.n_input(),
            model.n_param(),
            model.n_barrier(),
        );
        if nb == 0 {
            return Err(VerifyError::NoBarrier {
                model: model.name(),
            });
        }
        if !model.has_state_box() {
            return Err(VerifyError::NoStateBox {
                model: model.name(),
            });
        }
        let region = match &self.region {
            Some(r) => r.clone(),
            None => model
                .default_region()
                .ok_or(VerifyError::NoRegion)?
                .to_vec(),
        };
        check_box("region", &region, n, true)?;
        let theta = self
            .theta
            .clone()
            .unwrap_or_else(|| model.default_param_box().to_vec());
        check_box("parameter box", &theta, p, true)?;
        let theta_dot = self
            .theta_dot
            .clone()
            .unwrap_or_else(|| model.default_rate_box().to_vec());
        check_box("rate box", &theta_dot, p, true)?;
        let input = self
            .input
            .clone()
            .unwrap_or_else(|| model.default_input_box().to_vec());
        check_box("input box", &input, m, false)?;
        if let Some(k) = input
            .iter()
            .position(|iv| !(iv.lo.is_finite() && iv.hi.is_finite()))
        {
            return Err(VerifyError::UnboundedInput {
                name: model.input_names()[k],
                lo: input[k].lo,
                hi: input[k].hi,
            });
        }
        let indices = self.band_each.iter().map(|(i, _)| *i);
        for index in indices.chain(self.bounding.iter().map(|(i, _)| *i)) {
            if index >= nb {
                return Err(VerifyError::BarrierIndex { index, count: nb });
            }
        }
        let eps: Vec<f64> = (0..nb)
            .map(|i| {
                let given = self
                    .band_each
                    .iter()
                    .find(|(j, _)| *j == i)
                    .map(|(_, e)| Band::Value(*e))
                    .unwrap_or(self.band_all);
                match given {
                    Band::Value(e) => e,
                    Band::Auto => default_band(model, i, &region, &theta),
                }
            })
            .collect();
        for (i, &e) in eps.iter().enumerate() {
            if !(e.is_finite() && e > 0.0) {
                return Err(VerifyError::InvalidBand {
                    barrier: model.barrier_names()[i],
                    eps: e,
                });
            }
        }
        let bounding = (0..nb)
            .map(|i| {
                self.bounding
                    .iter()
                    .find(|(j, _)| *j == i)
                    .map(|(_, b)| *b)
                    .unwrap_or_else(|| model.barrier_bounding(i))
            })
            .collect();
        // A model without parameters still gets one-dimensional sets of a single point for the L rows' QPs;
        // they are only built when p > 0.
        let poly = |b: &[Interval]| {
            let b = if b.is_empty() {
                vec![Interval::ZERO]
            } else {
                b.to_vec()
            };
            Polytope::from_box(&b).expect("a finite box with lo <= hi is a valid polytope")
        };
        let methods: Vec<BarrierMethod> = (0..nb).map(|i| model.barrier_method(i)).collect();
        let max_depth = self
            .max_depth
            .unwrap_or_else(|| (DEPTH_PER_STATE * n as u32).min(MAX_DEFAULT_DEPTH));
        let mut setup = Setup {
            n,
            m,
            p,
            nb,
            theta_set: poly(&theta),
            theta_dot_set: poly(&theta_dot),
            region,
            theta,
            theta_dot,
            input,
            eps,
            safe_set: self.safe_set,
            max_depth,
            max_cells: self.max_cells,
            time_limit: self.time_limit,
            bounding,
            methods,
            samples: self.samples,
            worst: self.worst,
            relevant: Vec::new(),
        };
        setup.relevant = (0..nb).map(|i| relevant(model, &setup, i)).collect();
        Ok(setup)
    }
}

/// The default ε of barrier `i`: [`DEFAULT_BAND_SHARE`] of the spread of $h$'s point values at the centre of
/// $\Theta$ over a fixed set of points of the region (see [`Config`]); 1 when that spread is zero or not finite.
fn default_band<M: Model + ?Sized>(
    model: &M,
    i: usize,
    region: &[Interval],
    theta: &[Interval],
) -> f64 {
    let n = region.len();
    let th: Vec<f64> = theta.iter().map(|iv| iv.mid()).collect();
    let mut x = vec![0.0; n];
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut visit = |x: &[f64]| {
        let h = model.barrier(i, x, &th);
        if h.is_finite() {
            lo = lo.min(h);
            hi = hi.max(h);
        }
    };
    let grid = 3usize.checked_pow(n as u32).filter(|&g| g <= 4096);
    match grid {
        Some(count) => {
            // Every point of the 3^n grid {lo, mid, hi}^n.
            for mut k in 0..count {
                for (j, iv) in region.iter().enumerate() {
                    x[j] = match k % 3 {
                        0 => iv.lo,
                        1 => iv.mid(),
                        _ => iv.hi,
                    };
                    k /= 3;
                }
                visit(&x);
            }
        }
        None => {
            let mut rng = SplitMix(0x005e_ed0f_ba4d);
            for _ in 0..1024 {
                for (j, iv) in region.iter().enumerate() {
                    x[j] = lerp(*iv, rng.unit());
                }
                visit(&x);
            }
        }
    }
    let spread = hi - lo;
    if spread.is_finite() && spread > 0.0 {
        DEFAULT_BAND_SHARE * spread
    } else {
        1.0
    }
}

/// What the progress callback receives, after every chunk of cells.
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    /// The depth of the cells being evaluated.
    pub depth: u32,
    /// The depth limit.
    pub max_depth: u32,
    /// Cells evaluated so far.
    pub cells_evaluated: u64,
    /// The cell budget.
    pub max_cells: u64,
    /// Cells of the current depth evaluated so far, and how many that depth has.
    pub level_done: usize,
    /// See `level_done`.
    pub level_len: usize,
    /// Counterexamples found so far (every barrier and the joint property).
    pub counterexamples: u64,
    /// Time since the start.
    pub elapsed: Duration,
}

/// The bits of every enclosure the verifier reads for barrier `i` over `x`.
fn fingerprint<M: Model + ?Sized>(model: &M, setup: &Setup, i: usize, x: &[Interval]) -> Vec<u64> {
    let (m, p) = (setup.m, setup.p);
    let mut out = Vec::new();
    let mut push = |iv: Interval| {
        out.push(iv.lo.to_bits());
        out.push(iv.hi.to_bits());
    };
    push(model.barrier_box(i, x, &setup.theta));
    match setup.methods[i] {
        BarrierMethod::MixedMonotone => {
            let mut lg = vec![Interval::ZERO; m];
            let boxes = ParamBoxes::new(&setup.theta, &setup.theta_dot);
            push(model.barrier_row_box(i, x, boxes, setup.bounding[i], &mut lg));
            lg.iter().for_each(|&g| push(g));
        }
        BarrierMethod::Affine => {
            let (mut phi, mut rho, mut psi, mut tau) = (
                vec![Interval::ZERO; p],
                vec![Interval::ZERO; p * m],
                vec![Interval::ZERO; p],
                vec![Interval::ZERO; m],
            );
            let sigma = model.barrier_affine_box(i, x, &mut phi, &mut rho, &mut psi, &mut tau);
            push(sigma.unwrap_or(Interval::NAN));
            for v in [phi, rho, psi, tau] {
                v.iter().for_each(|&g| push(g));
            }
        }
    }
    out
}

/// The state coordinates that barrier `i`'s enclosures depend on.
///
/// A coordinate counts when collapsing it to its midpoint changes any enclosure the verifier reads (of $h$,
/// of the row's $q$ and $L_g h$, or of the affine split), over the region and over four small boxes at fixed
/// pseudo-random places in it. Bisecting a coordinate that no open barrier depends on would only multiply the
/// cells (the three joints of the shoulder each depend on two of its six states), so the search splits only
/// the coordinates that count. This is a choice of the order of the splits, not part of any proof: a
/// coordinate wrongly left out only makes a barrier harder to prove, never a proof wrong. When no coordinate
/// counts (a barrier whose enclosures do not depend on the state), every coordinate does.
pub(crate) fn relevant<M: Model + ?Sized>(model: &M, setup: &Setup, i: usize) -> Vec<bool> {
    let n = setup.n;
    let mut boxes = vec![setup.region.clone()];
    let mut rng = SplitMix(0x0bad_5eed ^ i as u64);
    for _ in 0..4 {
        boxes.push(
            setup
                .region
                .iter()
                .map(|&iv| {
                    let w = (iv.hi - iv.lo) / 8.0;
                    let lo = lerp(Interval::new(iv.lo, iv.hi - w), rng.unit());
                    Interval::new(lo, (lo + w).min(iv.hi))
                })
                .collect(),
        );
    }
    let mut out = vec![false; n];
    for bx in &boxes {
        let base = fingerprint(model, setup, i, bx);
        for k in 0..n {
            if out[k] || bx[k].is_point() {
                continue;
            }
            let mut b = bx.clone();
            b[k] = Interval::point(bx[k].mid());
            if fingerprint(model, setup, i, &b) != base {
                out[k] = true;
            }
        }
    }
    if !out.iter().any(|&r| r) {
        out = setup.region.iter().map(|iv| !iv.is_point()).collect();
    }
    out
}
