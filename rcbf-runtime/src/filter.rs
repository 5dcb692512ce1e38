//! The robust safety filter: the QP (10) of the paper with one robust row per barrier, rCBF-MM (5) or rCBF-L (8).
//!
//! At a measured state $x$, each barrier's row is
//! $$\underline{L_g h}\,u^+ - \overline{L_g h}\,u^- \ge -\underline{(L_f h + \alpha(h))} - \underline{\tfrac{\partial h}{\partial\theta}\dot\theta},$$
//! where the bars are the generated enclosures over $\Theta \times \Theta_d$. This is (5) with the natural
//! inclusion as decomposition function, with two corrections to the paper (algorithms.md §4.6): the rate term is
//! bounded by the interval dot product (the paper's $\Delta$ is not a lower bound when $p > 1$), and $\alpha$ is
//! bounded over the enclosure of $h$ rather than composed with a lower bound of $h$ (so it need not be
//! monotone). Any input with $\min_{G \in [\underline{L_g h}, \overline{L_g h}]} G u \ge$ right-hand side
//! satisfies $\dot h + \alpha(h) \ge 0$ for every $\theta \in \Theta$, $\dot\theta \in \Theta_d$.
//!
//! A barrier declared with `method = affine` instead gives the rCBF-L row (8): the generated affine split (7) at
//! $x$, with $\Theta = \{P_\theta\theta \le q_\theta\}$ and $\Theta_d$ polytopes, by LP duality (exact: necessary
//! and sufficient). Its data are computed in `f64` (not outward-rounded), and the returned input is checked in
//! `f64` against the exact robust minimum over the vertices of the sets (tolerance 1e-9 relative). MM rows
//! use the bounding box of the polytopes (Assumption 1). With any L row the QP is solved by
//! [`crate::qp_robust::RobustQp`]; with MM rows only, by [`crate::qp::FilterQp`].

use crate::model::{BarrierMethod, Bounding, Model};
use crate::polytope::{Polytope, PolytopeError};
use crate::qp::{FilterQp, MmRow, QpError};
use crate::qp_robust::{l_margin, InputSet, LRowData, RobustQp, RobustQpError, RobustQpLayout};
use rcbf_interval::Interval;
use std::fmt;

/// Why the filter returned no input.
#[derive(Clone, Debug, PartialEq)]
pub enum FilterError {
    /// A slice had the wrong length.
    Dimension {
        /// Which argument.
        what: &'static str,
        /// The length the model needs.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A state, a nominal input or a box bound was NaN or infinite.
    NonFinite {
        /// What it was.
        what: String,
    },
    /// A box was inverted, NaN, or (for the input) unbounded.
    InvalidBox {
        /// Which box and entry.
        what: String,
    },
    /// An enclosure was unbounded or undefined (NaN), e.g. a division by an interval containing zero.
    UnboundedEnclosure {
        /// The barrier.
        barrier: &'static str,
        /// The quantity (`L_g h`, `L_f h + alpha(h)`, `dh/dtheta * rate`).
        quantity: String,
    },
    /// The QP failed: infeasible, or the solver did not report `Solved`.
    Qp(QpError),
    /// The QP with affine (rCBF-L) rows failed: infeasible, or not `Solved`, or its answer failed the check.
    RobustQp(RobustQpError),
    /// A parameter set is not a valid polytope (empty, unbounded, wrong dimension, not finite).
    Polytope(PolytopeError),
    /// The affine split of a barrier declared with `method = affine` has a non-finite entry at this state.
    NonFiniteSplit {
        /// The barrier.
        barrier: &'static str,
    },
}

impl fmt::Display for FilterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FilterError::Dimension {
                what,
                expected,
                found,
            } => write!(f, "`{what}` has length {found}, expected {expected}"),
            FilterError::NonFinite { what } => write!(f, "{what} is not finite"),
            FilterError::InvalidBox { what } => write!(f, "invalid box: {what}"),
            FilterError::UnboundedEnclosure { barrier, quantity } => write!(
                f,
                "the enclosure of {quantity} for barrier `{barrier}` over the parameter box is unbounded or undefined"
            ),
            FilterError::Qp(e) => write!(f, "safety-filter QP failed: {e}"),
            FilterError::RobustQp(e) => write!(f, "safety-filter QP (with affine rows) failed: {e}"),
            FilterError::Polytope(e) => write!(f, "invalid parameter set: {e}"),
            FilterError::NonFiniteSplit { barrier } => write!(
                f,
                "the affine split of barrier `{barrier}` is not finite at this state"
            ),
        }
    }
}

impl std::error::Error for FilterError {}

impl From<QpError> for FilterError {
    fn from(e: QpError) -> Self {
        FilterError::Qp(e)
    }
}

impl From<RobustQpError> for FilterError {
    fn from(e: RobustQpError) -> Self {
        FilterError::RobustQp(e)
    }
}

impl From<PolytopeError> for FilterError {
    fn from(e: PolytopeError) -> Self {
        FilterError::Polytope(e)
    }
}

fn check_box(b: &[Interval], what: &str, n: usize, need_finite: bool) -> Result<(), FilterError> {
    if b.len() != n {
        return Err(FilterError::InvalidBox {
            what: format!("{what} has {} entries, expected {n}", b.len()),
        });
    }
    for (i, iv) in b.iter().enumerate() {
        if iv.lo.is_nan() || iv.hi.is_nan() || iv.lo > iv.hi {
            return Err(FilterError::InvalidBox {
                what: format!("{what}[{i}] = [{}, {}]", iv.lo, iv.hi),
            });
        }
        if need_finite && !(iv.lo.is_finite() && iv.hi.is_finite()) {
            return Err(FilterError::InvalidBox {
                what: format!("{what}[{i}] = [{}, {}] must be finite", iv.lo, iv.hi),
            });
        }
    }
    Ok(())
}

/// One robust row as assembled at the last call, for inspection.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobustRow {
    /// Lower bounds of $L_g h$ (length $m$).
    pub g_lo: Vec<f64>,
    /// Upper bounds of $L_g h$.
    pub g_hi: Vec<f64>,
    /// Right-hand side: $-\underline{(L_f h + \alpha(h) + \partial h/\partial\theta\,\dot\theta)}$.
    pub rhs: f64,
}

/// The affine split (7) of a barrier at the last assembled state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AffineRow {
    /// φ (length $p$).
    pub phi: Vec<f64>,
    /// ρ ($p \times m$, row-major).
    pub rho: Vec<f64>,
    /// ψ (length $p$).
    pub psi: Vec<f64>,
    /// σ.
    pub sigma: f64,
    /// τ (length $m$).
    pub tau: Vec<f64>,
}

impl AffineRow {
    fn data(&self) -> LRowData<'_> {
        LRowData {
            phi: &self.phi,
            rho: &self.rho,
            psi: &self.psi,
            sigma: self.sigma,
            tau: &self.tau,
        }
    }
}

enum Backend {
    Mm(Box<FilterQp>),
    Mixed(Box<RobustQp>),
}

/// A robust safety filter for a model: (10) with rCBF-MM and rCBF-L rows.
pub struct SafetyFilter<M: Model> {
    model: M,
    theta_box: Vec<Interval>,
    rate_box: Vec<Interval>,
    theta_set: Polytope,
    rate_set: Polytope,
    input_box: Vec<Interval>,
    methods: Vec<BarrierMethod>,
    backend: Backend,
    bounding: Vec<Bounding>,
    lg: Vec<Interval>,
    rows: Vec<RobustRow>,
    lrows: Vec<AffineRow>,
    identity: Vec<f64>,
}

impl<M: Model> SafetyFilter<M> {
    /// A filter with the model's declared boxes. The input box must be finite.
    pub fn new(model: M) -> Result<Self, FilterError> {
        let (m, p, nb) = (model.n_input(), model.n_param(), model.n_barrier());
        let input_box = model.default_input_box().to_vec();
        check_box(&input_box, "input box", m, true)?;
        let theta_box = model.default_param_box().to_vec();
        let rate_box = model.default_rate_box().to_vec();
        check_box(&theta_box, "parameter box", p, true)?;
        check_box(&rate_box, "rate box", p, true)?;
        let theta_set = Polytope::from_box(&theta_box)?;
        let rate_set = Polytope::from_box(&rate_box)?;
        let bounding = (0..nb).map(|i| model.barrier_bounding(i)).collect();
        let methods: Vec<BarrierMethod> = (0..nb).map(|i| model.barrier_method(i)).collect();
        let mut identity = vec![0.0; m * m];
        for k in 0..m {
            identity[k * m + k] = 1.0;
        }
        let backend = Self::backend(&methods, m, &input_box, &theta_set, &rate_set)?;
        Ok(SafetyFilter {
            bounding,
            methods,
            backend,
            model,
            theta_box,
            rate_box,
            theta_set,
            rate_set,
            input_box,
            lg: vec![Interval::ZERO; m],
            rows: vec![
                RobustRow {
                    g_lo: vec![0.0; m],
                    g_hi: vec![0.0; m],
                    rhs: 0.0
                };
                nb
            ],
            lrows: vec![
                AffineRow {
                    phi: vec![0.0; p],
                    rho: vec![0.0; p * m],
                    psi: vec![0.0; p],
                    sigma: 0.0,
                    tau: vec![0.0; m],
                };
                nb
            ],
            identity,
        })
    }

    fn backend(
        methods: &[BarrierMethod],
        m: usize,
        input_box: &[Interval],
        theta: &Polytope,
        rate: &Polytope,
    ) -> Result<Backend, FilterError> {
        let n_l = methods
            .iter()
            .filter(|&&k| k == BarrierMethod::Affine)
            .count();
        if n_l == 0 {
            return Ok(Backend::Mm(Box::new(FilterQp::new(
                m,
                methods.len(),
                input_box,
            )?)));
        }
        let layout = RobustQpLayout {
            n_input: m,
            input_set: InputSet::Box(input_box.to_vec()),
            mm_barriers: methods.len() - n_l,
            mm_clfs: 0,
            l_barriers: vec![(theta.clone(), rate.clone()); n_l],
            l_clfs: vec![],
            relax: None,
        };
        Ok(Backend::Mixed(Box::new(RobustQp::new(layout)?)))
    }

    fn rebuild(&mut self) -> Result<(), FilterError> {
        if let Backend::Mixed(_) = self.backend {
            self.backend = Self::backend(
                &self.methods,
                self.model.n_input(),
                &self.input_box,
                &self.theta_set,
                &self.rate_set,
            )?;
        }
        Ok(())
    }

    /// Replace the parameter box $\Theta$.
    pub fn set_param_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        check_box(b, "parameter box", self.model.n_param(), true)?;
        self.theta_set = Polytope::from_box(b)?;
        self.theta_box.copy_from_slice(b);
        self.rebuild()
    }

    /// Replace the rate box $\Theta_d$.
    pub fn set_rate_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        check_box(b, "rate box", self.model.n_param(), true)?;
        self.rate_set = Polytope::from_box(b)?;
        self.rate_box.copy_from_slice(b);
        self.rebuild()
    }

    /// Replace $\Theta$ by a polytope $\{P_\theta \theta \le q_\theta\}$. Affine rows use it exactly; MM rows use its
    /// bounding box (Assumption 1 of the paper).
    pub fn set_param_polytope(&mut self, set: Polytope) -> Result<(), FilterError> {
        if set.dim() != self.model.n_param() {
            return Err(FilterError::Dimension {
                what: "parameter polytope",
                expected: self.model.n_param(),
                found: set.dim(),
            });
        }
        self.theta_box.copy_from_slice(set.bounding_box());
        self.theta_set = set;
        self.rebuild()
    }

    /// Replace $\Theta_d$ by a polytope; MM rows use its bounding box.
    pub fn set_rate_polytope(&mut self, set: Polytope) -> Result<(), FilterError> {
        if set.dim() != self.model.n_param() {
            return Err(FilterError::Dimension {
                what: "rate polytope",
                expected: self.model.n_param(),
                found: set.dim(),
            });
        }
        self.rate_box.copy_from_slice(set.bounding_box());
        self.rate_set = set;
        self.rebuild()
    }

    /// Replace the input box $\mathcal U$.
    pub fn set_input_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        check_box(b, "input box", self.model.n_input(), true)?;
        self.input_box.copy_from_slice(b);
        match &mut self.backend {
            Backend::Mm(qp) => qp.set_input_box(b)?,
            Backend::Mixed(_) => self.rebuild()?,
        }
        Ok(())
    }

    /// How barrier `i`'s row is bounded (the declared `bound = ...` and `rate = ...` by default).
    pub fn bounding(&self, i: usize) -> Bounding {
        self.bounding[i]
    }

    /// Change how barrier `i`'s row is bounded.
    pub fn set_bounding(&mut self, i: usize, b: Bounding) {
        self.bounding[i] = b;
    }

    /// The method of barrier `i`'s row (declared with `method = ...`).
    pub fn method(&self, i: usize) -> BarrierMethod {
        self.methods[i]
    }

    /// The model (its constants can be changed through [`SafetyFilter::model_mut`]).
    pub fn model(&self) -> &M {
        &self.model
    }

    /// Mutable access to the model's constants.
    pub fn model_mut(&mut self) -> &mut M {
        &mut self.model
    }

    /// The parameter box in use (for MM rows).
    pub fn param_box(&self) -> &[Interval] {
        &self.theta_box
    }

    /// The rate box in use (for MM rows).
    pub fn rate_box(&self) -> &[Interval] {
        &self.rate_box
    }

    /// The parameter polytope in use (for affine rows).
    pub fn param_set(&self) -> &Polytope {
        &self.theta_set
    }

    /// The rate polytope in use (for affine rows).
    pub fn rate_set(&self) -> &Polytope {
        &self.rate_set
    }

    /// The input box in use.
    pub fn input_box(&self) -> &[Interval] {
        &self.input_box
    }

    /// The affine split of barrier `i` at the last assembled state (meaningful for affine barriers).
    pub fn affine_row(&self, i: usize) -> &AffineRow {
        &self.lrows[i]
    }

    /// Assemble the robust rows at state `x` (also done by [`SafetyFilter::filter`]): the MM rows (returned)
    /// and the affine splits of the affine barriers ([`SafetyFilter::affine_row`]).
    pub fn assemble(&mut self, x: &[f64]) -> Result<&[RobustRow], FilterError> {
        let n = self.model.n_state();
        if x.len() != n {
            return Err(FilterError::Dimension {
                what: "x",
                expected: n,
                found: x.len(),
            });
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(FilterError::NonFinite {
                what: format!("state `{}` = {}", self.model.state_names()[i], x[i]),
            });
        }
        for (i, row) in self.rows.iter_mut().enumerate() {
            let name = self.model.barrier_names()[i];
            if self.methods[i] == BarrierMethod::Affine {
                let lr = &mut self.lrows[i];
                let sigma = self
                    .model
                    .barrier_affine(i, x, &mut lr.phi, &mut lr.rho, &mut lr.psi, &mut lr.tau)
                    .ok_or(FilterError::NonFiniteSplit { barrier: name })?;
                lr.sigma = sigma;
                let finite = sigma.is_finite()
                    && [&lr.phi, &lr.rho, &lr.psi, &lr.tau]
                        .iter()
                        .all(|v| v.iter().all(|x| x.is_finite()));
                if !finite {
                    return Err(FilterError::NonFiniteSplit { barrier: name });
                }
                continue;
            }
            let q = self.model.barrier_row(
                i,
                x,
                &self.theta_box,
                &self.rate_box,
                self.bounding[i],
                &mut self.lg,
            );
            for (k, g) in self.lg.iter().enumerate() {
                if !g.lo.is_finite() || !g.hi.is_finite() {
                    return Err(FilterError::UnboundedEnclosure {
                        barrier: name,
                        quantity: format!("L_g h[{}]", self.model.input_names()[k]),
                    });
                }
                row.g_lo[k] = g.lo;
                row.g_hi[k] = g.hi;
            }
            // An undefined or unbounded bound must not reach the solver: check NaN and infinity explicitly.
            if q.lo.is_nan() || !q.lo.is_finite() {
                return Err(FilterError::UnboundedEnclosure {
                    barrier: name,
                    quantity: "L_f h + alpha(h) + dh/dtheta * rate".into(),
                });
            }
            // The row asks L_g h·u ≥ −q.lo, with q.lo a rigorous lower bound of
            // L_f h + α(h) + ∂h/∂θ·θ̇ over Θ × Θ_d.
            row.rhs = -q.lo;
        }
        Ok(&self.rows)
    }

    /// The filtered input: the input closest to `u_nominal` (in the Euclidean norm) that satisfies every robust
    /// row and the input box. Anything but a solved and checked QP is an error.
    pub fn filter(
        &mut self,
        x: &[f64],
        u_nominal: &[f64],
        u_out: &mut [f64],
    ) -> Result<(), FilterError> {
        let m = self.model.n_input();
        for (what, len) in [("u_nominal", u_nominal.len()), ("u_out", u_out.len())] {
            if len != m {
                return Err(FilterError::Dimension {
                    what,
                    expected: m,
                    found: len,
                });
            }
        }
        if let Some(k) = u_nominal.iter().position(|v| !v.is_finite()) {
            return Err(FilterError::NonFinite {
                what: format!(
                    "nominal input `{}` = {}",
                    self.model.input_names()[k],
                    u_nominal[k]
                ),
            });
        }
        self.assemble(x)?;
        let methods = &self.methods;
        let mm: Vec<MmRow<'_>> = self
            .rows
            .iter()
            .zip(methods)
            .filter(|(_, &k)| k == BarrierMethod::MixedMonotone)
            .map(|(r, _)| MmRow {
                g_lo: &r.g_lo,
                g_hi: &r.g_hi,
                rhs: r.rhs,
            })
            .collect();
        match &mut self.backend {
            Backend::Mm(qp) => {
                let u = qp.solve(u_nominal, &mm)?;
                u_out.copy_from_slice(u);
            }
            Backend::Mixed(qp) => {
                let l: Vec<LRowData<'_>> = self
                    .lrows
                    .iter()
                    .zip(methods)
                    .filter(|(_, &k)| k == BarrierMethod::Affine)
                    .map(|(r, _)| r.data())
                    .collect();
                let sol = qp.solve(&self.identity, u_nominal, &mm, &[], &l, &[])?;
                u_out.copy_from_slice(sol.u);
            }
        }
        Ok(())
    }

    /// A lower bound of $\min_{\theta, \dot\theta} \dot h_i + \alpha(h_i)$ at `(x, u)` from the rows of the last
    /// [`SafetyFilter::assemble`] or [`SafetyFilter::filter`] call: for an MM row $\min_G G u - \text{rhs}$
    /// (rigorous); for an affine row the exact minimum over the vertices of $\Theta \times \Theta_d$ (in `f64`).
    pub fn margin(&self, barrier: usize, u: &[f64]) -> f64 {
        if self.methods[barrier] == BarrierMethod::Affine {
            return l_margin(
                &self.theta_set,
                &self.rate_set,
                &self.lrows[barrier].data(),
                u,
            );
        }
        let r = &self.rows[barrier];
        let mut s = 0.0;
        for (k, &uk) in u.iter().enumerate() {
            s += (r.g_lo[k] * uk).min(r.g_hi[k] * uk);
        }
        s - r.rhs
    }
}
