//! What a check samples: the state box, the parameter boxes, the number of points, the seed, and the `bound`
//! items to check with the model.

use crate::report::CheckError;
use rcbf_runtime::{BoundForm, EnclosureError, Interval, Model};
use std::fmt;
use std::sync::Arc;

/// The point function of a `bound` item: its value at (x, θ).
pub type BoundValue = Arc<dyn Fn(&[f64], &[f64]) -> f64 + Send + Sync>;
/// The enclosure function of a `bound` item over the parameter box Θ at the state x by a form (the generated
/// `NAME_enclosure`).
pub type BoundEnclosure =
    Arc<dyn Fn(&[f64], &[Interval], BoundForm) -> Result<Interval, EnclosureError> + Send + Sync>;

/// A `bound` item to check with the model (see [`Config::bound`]).
#[derive(Clone)]
pub(crate) struct BoundItem {
    pub(crate) name: String,
    pub(crate) value: BoundValue,
    pub(crate) enclosure: BoundEnclosure,
}

impl fmt::Debug for BoundItem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("BoundItem")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

/// How a model is checked. Every setting has a documented default; the builder methods replace one each.
///
/// - states: the box given with [`Config::states`], or the model's declared `region` (required: a model
///   without a region needs [`Config::states`], otherwise the report holds [`CheckError::NoStateBox`]);
/// - parameters and rates: the declared boxes Θ and Θ_d, replaced with [`Config::params`] and
///   [`Config::rates`];
/// - samples: 10 000 random points per quantity ([`Config::samples`]);
/// - points per box: 16 random points per parameter box ([`Config::points_per_box`]), so 625 boxes by
///   default, each also with its vertices, edge points and a local search;
/// - seed: 0 ([`Config::seed`]).
#[derive(Clone, Debug)]
pub struct Config {
    pub(crate) states: Option<Vec<(f64, f64)>>,
    pub(crate) params: Option<Vec<(f64, f64)>>,
    pub(crate) rates: Option<Vec<(f64, f64)>>,
    pub(crate) seed: u64,
    pub(crate) samples: usize,
    pub(crate) per_box: usize,
    pub(crate) bounds: Vec<BoundItem>,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            states: None,
            params: None,
            rates: None,
            seed: 0,
            samples: 10_000,
            per_box: 16,
            bounds: Vec::new(),
        }
    }
}

impl Config {
    /// The state box to sample, one `(lo, hi)` per state in declaration order (instead of the declared region).
    pub fn states(mut self, boxes: &[(f64, f64)]) -> Self {
        self.states = Some(boxes.to_vec());
        self
    }

    /// The parameter box Θ, one `(lo, hi)` per parameter (instead of the declared one).
    pub fn params(mut self, boxes: &[(f64, f64)]) -> Self {
        self.params = Some(boxes.to_vec());
        self
    }

    /// The rate box Θ_d, one `(lo, hi)` per parameter (instead of the declared one).
    pub fn rates(mut self, boxes: &[(f64, f64)]) -> Self {
        self.rates = Some(boxes.to_vec());
        self
    }

    /// The seed of the random points: the same seed gives the same points and the same report.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// The number of random points per quantity: every quantity is compared at least this often (more, with
    /// the vertices, edge points and search points of each box); the derivatives at this many random points.
    pub fn samples(mut self, n: usize) -> Self {
        self.samples = n;
        self
    }

    /// The number of random points per parameter box (at least 1): fewer points per box means more boxes (more
    /// enclosure evaluations, at more states) for the same number of samples.
    pub fn points_per_box(mut self, k: usize) -> Self {
        self.per_box = k.max(1);
        self
    }

    /// A `bound` item of the model to check as well: its name, its point function and its enclosure function
    /// (the generated `NAME` and `NAME_enclosure`, which are inherent methods and so not reachable through the
    /// [`Model`] trait). For example, with a model `m` that is `Clone`:
    /// `config.bound("friction", { let m = m.clone(); move |x, t| m.friction(x, t) }, move |x, t, f| m.friction_enclosure(x, t, f))`.
    pub fn bound<V, E>(mut self, name: &str, value: V, enclosure: E) -> Self
    where
        V: Fn(&[f64], &[f64]) -> f64 + Send + Sync + 'static,
        E: Fn(&[f64], &[Interval], BoundForm) -> Result<Interval, EnclosureError>
            + Send
            + Sync
            + 'static,
    {
        self.bounds.push(BoundItem {
            name: name.to_string(),
            value: Arc::new(value),
            enclosure: Arc::new(enclosure),
        });
        self
    }
}

/// The checked setup of one run: the boxes as intervals.
pub(crate) struct Setup {
    pub(crate) states: Vec<Interval>,
    pub(crate) theta: Vec<Interval>,
    pub(crate) theta_dot: Vec<Interval>,
    /// The input box, with unbounded sides replaced by ±1 (the affine split is checked at inputs of it).
    pub(crate) inputs: Vec<Interval>,
}

fn boxes(
    what: &'static str,
    given: Option<&[(f64, f64)]>,
    declared: Option<&[Interval]>,
    n: usize,
) -> Result<Vec<Interval>, CheckError> {
    let b: Vec<Interval> = match (given, declared) {
        (Some(g), _) => g.iter().map(|&(lo, hi)| Interval::new(lo, hi)).collect(),
        (None, Some(d)) => d.to_vec(),
        (None, None) => return Err(CheckError::NoStateBox),
    };
    if b.len() != n {
        return Err(CheckError::Length {
            what,
            expected: n,
            got: b.len(),
        });
    }
    if let Some(k) = b
        .iter()
        .position(|iv| !(iv.lo.is_finite() && iv.hi.is_finite() && iv.lo <= iv.hi))
    {
        return Err(CheckError::BadBox {
            what,
            index: k,
            lo: b[k].lo,
            hi: b[k].hi,
        });
    }
    Ok(b)
}

impl Setup {
    pub(crate) fn new<M: Model + ?Sized>(model: &M, c: &Config) -> Result<Setup, CheckError> {
        let (n, p) = (model.n_state(), model.n_param());
        let states = boxes("state", c.states.as_deref(), model.default_region(), n)?;
        let theta = boxes(
            "parameter",
            c.params.as_deref(),
            Some(model.default_param_box()),
            p,
        )?;
        let theta_dot = boxes(
            "rate",
            c.rates.as_deref(),
            Some(model.default_rate_box()),
            p,
        )?;
        let inputs = model
            .default_input_box()
            .iter()
            .map(|iv| {
                let lo = if iv.lo.is_finite() { iv.lo } else { -1.0 };
                let hi = if iv.hi.is_finite() { iv.hi } else { 1.0 };
                Interval::new(lo.min(hi), hi.max(lo))
            })
            .collect();
        Ok(Setup {
            states,
            theta,
            theta_dot,
            inputs,
        })
    }
}
