//! The robust CLF-CBF controller, the QP (17) of the paper, and the core that the safety filter (10) shares.
//!
//! At a measured state $x$ the controller forms one robust row per barrier — rCBF-MM (5) or rCBF-L (8), as
//! declared with `method = ...` — and, when the model declares a Lyapunov function, one robust CLF row —
//! rCLF-MM (14) or rCLF-L (16) — relaxed by $\delta$, and solves
//! $$(u, \delta) = \arg\min_{u \in \mathcal U,\ \delta} \tfrac12 (u - r)^\top H(x) (u - r) + p\,\delta^2$$
//! with [`crate::qp::RobustQp`] (dense active-set solver by default, Clarabel selectable:
//! [`RobustController::set_solver`]). $r$ is the reference passed to [`RobustController::control`] (zero for the
//! paper's (17a); the nominal input $k(x)$ for the safety filter), $H$ a [`Cost`], $p$ the CLF weight.
//!
//! **The CLF row.** $\alpha_V$ is the declared `alpha(V) = ...`, a function of $V$ (the paper's
//! $\alpha_3(\|x\|)$ does not fit a target other than the origin, docs/method.md, "Corrections to the paper", item 8).
//! * rCLF-MM (14): $\max_{G \in [L_g V]} G u \le -\overline{(L_f V + \alpha_V(V))} + \delta$, with the
//!   enclosures of [`Model::lyapunov_enclosure`] over the parameter box; the upper bound is the smaller of the
//!   bound of $L_f V + \alpha_V(V)$ as one expression and the sum of the two bounds.
//! * rCLF-L (16): the split (15) of [`Model::lyapunov_affine`], $\max_{\theta \in \Theta} (\phi_V + \rho_V u)^\top
//!   \theta + \sigma_V + \tau_V u \le \delta$.
//!
//! $V$ must not depend on $\theta$ (the macro rejects such a declaration): then $\dot V$ has no rate term.
//!
//! **Infeasibility.** $\delta$ relaxes only the CLF row. When no input in $\mathcal U$ satisfies every barrier
//! row, the QP is infeasible; the controller records the conflicting rows ([`RobustController::conflict`],
//! named by [`RobustController::describe_conflict`]: an infeasible subset from the dense solver's Farkas
//! certificate) and applies its [`Fallback`]:
//! * [`Fallback::MaxMargin`] (the default, the safest): the input of $\mathcal U$ that maximises the smallest
//!   normalised worst-case barrier margin, then the next smallest, lexicographically
//!   ([`RobustQp::solve_max_margin`]), reported as [`ControlStatus::Fallback`] with the smallest margin
//!   (negative);
//! * [`Fallback::Fail`]: the step is an error, [`FilterError::Infeasible`].
//!
//! Either way the answer is never an unchecked solution: a solved step is verified row by row
//! ([`RobustQp::solve`]), a fallback step's margins are recomputed in `f64`.
//!
//! **No allocation per step** with the dense solver: the rows are assembled in place into rows allocated at
//! construction, stored contiguously per kind in the QP's order, and the QP reads them where they are
//! ([`crate::qp::Rows`]).

use std::fmt;

use crate::error::{check_box, FilterError};
use crate::model::{BarrierMethod, Bounding, Model};
use crate::polytope::Polytope;
use crate::qp::{
    l_margin, zero_affine_clf_row, zero_affine_row, zero_mm_row, AffineRow, InputSet, QpSolver,
    RobustQp, RobustQpError, RobustQpLayout, RobustRow, RowKind, RowRef, RowStore,
};
use rcbf_interval::Interval;

/// A state-dependent cost matrix: writes $H(x)$ ($m \times m$, row-major) for the state.
pub type CostFn = Box<dyn FnMut(&[f64], &mut [f64]) + Send>;

/// The cost matrix $H$ of (17) (in the inputs' own units).
pub enum Cost {
    /// $H = I$.
    Identity,
    /// A constant symmetric positive definite $H$ ($m \times m$, row-major).
    Constant(Vec<f64>),
    /// $H(x)$, written by the function ($m \times m$, row-major) at every step. It must be symmetric positive
    /// definite; the QP checks it.
    State(CostFn),
    /// The $H(x)$ declared in the model (`cost = [[...], ...]`, [`Model::cost`]), evaluated at every step; the
    /// default of [`RobustController::new`] for a model that declares one.
    Declared,
}

impl fmt::Debug for Cost {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Cost::Identity => f.write_str("Identity"),
            Cost::Constant(h) => f.debug_tuple("Constant").field(h).finish(),
            Cost::State(_) => f.write_str("State(..)"),
            Cost::Declared => f.write_str("Declared"),
        }
    }
}

/// What the controller does when no input satisfies every robust barrier row.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Fallback {
    /// Apply the input that maximises the smallest normalised worst-case barrier margin over $\mathcal U$.
    #[default]
    MaxMargin,
    /// Return [`FilterError::Infeasible`].
    Fail,
}

/// How a control step ended (the errors are in [`FilterError`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControlStatus {
    /// The QP was solved and its answer verified.
    Solved,
    /// The robust barrier rows had no common point in $\mathcal U$; the [`Fallback::MaxMargin`] input was
    /// applied. `worst_margin` is the smallest normalised margin it achieves (negative).
    Fallback {
        /// The smallest normalised barrier margin at the applied input.
        worst_margin: f64,
    },
}

#[derive(Clone, Copy, Debug)]
struct Clf {
    method: BarrierMethod,
    weight: f64,
}

/// The robust controller: the QP (17) with every barrier of the model and, if declared, its Lyapunov function
/// (see the module documentation). The safety filter [`crate::SafetyFilter`] is this controller without the
/// CLF row and with $H = I$.
pub struct RobustController<M: Model> {
    model: M,
    theta_box: Vec<Interval>,
    rate_box: Vec<Interval>,
    theta_set: Polytope,
    rate_set: Polytope,
    input: InputSet,
    input_box: Vec<Interval>,
    methods: Vec<BarrierMethod>,
    /// Barrier indices of the MM rows and of the L rows, in QP order.
    mm_index: Vec<usize>,
    l_index: Vec<usize>,
    bounding: Vec<Bounding>,
    clf: Option<Clf>,
    cost: Cost,
    h: Vec<f64>,
    fallback: Fallback,
    solver: QpSolver,
    qp: RobustQp,
    lg: Vec<Interval>,
    /// The rows at the last assembled state, contiguous per kind in the QP's order (MM barriers in the order of
    /// `mm_index`, L barriers in that of `l_index`, the CLF row in `mm_clfs` or `l_clfs`).
    rows: RowStore,
    /// The index of barrier `i` among the rows of its kind.
    slot: Vec<usize>,
    /// What [`RobustController::mm_row`] and [`RobustController::affine_row`] return for a barrier of the
    /// other kind: zero rows.
    zero_mm: RobustRow,
    zero_affine: AffineRow,
    delta: f64,
    status: Option<ControlStatus>,
}

impl<M: Model> fmt::Debug for RobustController<M> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RobustController")
            .field("model", &self.model.name())
            .field("methods", &self.methods)
            .field("clf", &self.clf)
            .field("cost", &self.cost)
            .field("fallback", &self.fallback)
            .field("solver", &self.solver)
            .finish_non_exhaustive()
    }
}

impl<M: Model> RobustController<M> {
    /// The controller (17) for `model` with its declared boxes, its barriers and, if declared, its Lyapunov
    /// function (CLF weight $p = 1$), the declared cost ([`Cost::Declared`]) or else $H = I$,
    /// [`Fallback::MaxMargin`] and [`QpSolver::Auto`]. The input box must be finite.
    ///
    /// Errors: [`FilterError::FallbackUnavailable`] for a layout on which the max-margin fallback can never run
    /// (use [`RobustController::with_fallback`] with [`Fallback::Fail`]), and bad declared boxes.
    pub fn new(model: M) -> Result<Self, FilterError> {
        let with_clf = model.has_lyapunov();
        Self::build(model, with_clf, Fallback::default())
    }

    /// As [`RobustController::new`], with the given fallback for infeasible steps.
    pub fn with_fallback(model: M, fallback: Fallback) -> Result<Self, FilterError> {
        let with_clf = model.has_lyapunov();
        Self::build(model, with_clf, fallback)
    }

    /// The controller without the CLF row: the safety filter (10) when the reference is the nominal input.
    pub fn without_clf(model: M) -> Result<Self, FilterError> {
        Self::build(model, false, Fallback::default())
    }

    /// The controller without the CLF row, with the given fallback.
    pub fn without_clf_with_fallback(model: M, fallback: Fallback) -> Result<Self, FilterError> {
        Self::build(model, false, fallback)
    }

    fn build(model: M, with_clf: bool, fallback: Fallback) -> Result<Self, FilterError> {
        let (n, m, p, nb) = (
            model.n_state(),
            model.n_input(),
            model.n_param(),
            model.n_barrier(),
        );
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
        let clf = with_clf.then(|| {
            // The split is generated only for `method = affine`; its presence is structural.
            let (mut phi, mut rho, mut tau) = (vec![0.0; p], vec![0.0; p * m], vec![0.0; m]);
            let affine = model
                .lyapunov_affine(&vec![0.0; n], &mut phi, &mut rho, &mut tau)
                .is_some();
            Clf {
                method: if affine {
                    BarrierMethod::Affine
                } else {
                    BarrierMethod::MixedMonotone
                },
                weight: 1.0,
            }
        });
        let mut h = vec![0.0; m * m];
        for j in 0..m {
            h[j * m + j] = 1.0;
        }
        let declared = model.cost(&vec![0.0; n], &mut vec![0.0; m * m]);
        let mm_index: Vec<usize> = (0..nb)
            .filter(|&i| methods[i] == BarrierMethod::MixedMonotone)
            .collect();
        let l_index: Vec<usize> = (0..nb)
            .filter(|&i| methods[i] == BarrierMethod::Affine)
            .collect();
        let mut slot = vec![0; nb];
        for index in [&mm_index, &l_index] {
            for (k, &i) in index.iter().enumerate() {
                slot[i] = k;
            }
        }
        let clf_method = clf.map(|c| c.method);
        let rows = RowStore {
            mm_barriers: vec![zero_mm_row(m); mm_index.len()],
            mm_clfs: match clf_method {
                Some(BarrierMethod::MixedMonotone) => vec![zero_mm_row(m)],
                _ => vec![],
            },
            l_barriers: vec![zero_affine_row(p, m); l_index.len()],
            l_clfs: match clf_method {
                Some(BarrierMethod::Affine) => vec![zero_affine_clf_row(p, m)],
                _ => vec![],
            },
        };
        let input = InputSet::Box(input_box.clone());
        let qp = Self::make_qp(
            &methods,
            clf,
            m,
            &input,
            &theta_set,
            &rate_set,
            QpSolver::Auto,
        )?;
        Ok(RobustController {
            lg: vec![Interval::ZERO; m],
            rows,
            slot,
            zero_mm: zero_mm_row(m),
            zero_affine: zero_affine_row(p, m),
            model,
            theta_box,
            rate_box,
            theta_set,
            rate_set,
            input,
            input_box,
            methods,
            mm_index,
            l_index,
            bounding,
            clf,
            cost: if declared && with_clf {
                Cost::Declared
            } else {
                Cost::Identity
            },
            h,
            fallback,
            solver: QpSolver::Auto,
            qp,
            delta: 0.0,
            status: None,
        })
        .and_then(|c: Self| c.check_fallback().map(|()| c))
    }

    /// The premise of the chosen fallback, checked whenever the controller is built or its layout changes:
    /// [`Fallback::MaxMargin`] needs a layout the dense solver handles.
    fn check_fallback(&self) -> Result<(), FilterError> {
        match (self.fallback, self.qp.fallback_unavailable()) {
            (Fallback::MaxMargin, Some(reason)) => Err(FilterError::FallbackUnavailable { reason }),
            _ => Ok(()),
        }
    }

    fn make_qp(
        methods: &[BarrierMethod],
        clf: Option<Clf>,
        m: usize,
        input: &InputSet,
        theta: &Polytope,
        rate: &Polytope,
        solver: QpSolver,
    ) -> Result<RobustQp, FilterError> {
        let n_l = methods
            .iter()
            .filter(|&&k| k == BarrierMethod::Affine)
            .count();
        let layout = RobustQpLayout {
            n_input: m,
            input_set: input.clone(),
            mm_barriers: methods.len() - n_l,
            mm_clfs: usize::from(
                matches!(clf, Some(c) if c.method == BarrierMethod::MixedMonotone),
            ),
            l_barriers: vec![(theta.clone(), rate.clone()); n_l],
            l_clfs: match clf {
                Some(c) if c.method == BarrierMethod::Affine => vec![theta.clone()],
                _ => vec![],
            },
            relax: clf.map(|c| c.weight),
        };
        Ok(RobustQp::with_solver(layout, solver)?)
    }

    fn rebuild(&mut self) -> Result<(), FilterError> {
        self.qp = Self::make_qp(
            &self.methods,
            self.clf,
            self.model.n_input(),
            &self.input,
            &self.theta_set,
            &self.rate_set,
            self.solver,
        )?;
        self.check_fallback()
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

    /// Replace $\Theta$ by a polytope $\{P_\theta \theta \le q_\theta\}$. Affine rows use it exactly; MM rows use
    /// its bounding box (Assumption 1 of the paper).
    pub fn set_param_polytope(&mut self, set: Polytope) -> Result<(), FilterError> {
        if set.dim() != self.model.n_param() {
            return Err(FilterError::Dimension(crate::DimensionError {
                what: "parameter polytope",
                expected: self.model.n_param(),
                found: set.dim(),
            }));
        }
        self.theta_box.copy_from_slice(set.bounding_box());
        self.theta_set = set;
        self.rebuild()
    }

    /// Replace $\Theta_d$ by a polytope; MM rows use its bounding box.
    pub fn set_rate_polytope(&mut self, set: Polytope) -> Result<(), FilterError> {
        if set.dim() != self.model.n_param() {
            return Err(FilterError::Dimension(crate::DimensionError {
                what: "rate polytope",
                expected: self.model.n_param(),
                found: set.dim(),
            }));
        }
        self.rate_box.copy_from_slice(set.bounding_box());
        self.rate_set = set;
        self.rebuild()
    }

    /// Replace the input set by a finite box.
    pub fn set_input_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        check_box(b, "input box", self.model.n_input(), true)?;
        self.input_box.copy_from_slice(b);
        self.input = InputSet::Box(b.to_vec());
        self.rebuild()
    }

    /// Replace the input set by a bounded polytope $\{A_U u \le b_U\}$ of dimension `n_input`.
    pub fn set_input_polytope(&mut self, set: Polytope) -> Result<(), FilterError> {
        if set.dim() != self.model.n_input() {
            return Err(FilterError::Dimension(crate::DimensionError {
                what: "input polytope",
                expected: self.model.n_input(),
                found: set.dim(),
            }));
        }
        self.input_box.copy_from_slice(set.bounding_box());
        self.input = InputSet::Polytope(set);
        self.rebuild()
    }

    /// Choose the QP solver ([`QpSolver::Auto`] by default: the dense solver where it applies).
    pub fn set_solver(&mut self, solver: QpSolver) -> Result<(), FilterError> {
        self.solver = solver;
        self.rebuild()
    }

    /// The solver choice.
    pub fn solver(&self) -> QpSolver {
        self.solver
    }

    /// The solver that answered the last step.
    pub fn last_solver(&self) -> QpSolver {
        self.qp.last_solver()
    }

    /// Set the cost matrix $H$. A constant matrix is checked here (length, finite; symmetry and definiteness
    /// are checked by the QP at the next step).
    pub fn set_cost(&mut self, cost: Cost) -> Result<(), FilterError> {
        let m = self.model.n_input();
        if let Cost::Constant(h) = &cost {
            if h.len() != m * m {
                return Err(FilterError::Dimension(crate::DimensionError {
                    what: "cost matrix (m * m)",
                    expected: m * m,
                    found: h.len(),
                }));
            }
            if let Some(i) = h.iter().position(|v| !v.is_finite()) {
                return Err(FilterError::NonFinite {
                    what: format!("cost matrix entry {i} = {}", h[i]),
                });
            }
            self.h.copy_from_slice(h);
        }
        if let Cost::Declared = cost {
            if !self
                .model
                .cost(&vec![0.0; self.model.n_state()], &mut self.h)
            {
                return Err(FilterError::NoCost);
            }
        }
        if let Cost::Identity = cost {
            self.h.iter_mut().for_each(|v| *v = 0.0);
            for j in 0..m {
                self.h[j * m + j] = 1.0;
            }
        }
        self.cost = cost;
        Ok(())
    }

    /// Set the weight $p > 0$ of $\delta^2$ (an error without a CLF row, or for a weight that is not finite and
    /// positive).
    pub fn set_clf_weight(&mut self, p: f64) -> Result<(), FilterError> {
        let Some(clf) = self.clf.as_mut() else {
            return Err(FilterError::NoLyapunov);
        };
        if !(p.is_finite() && p > 0.0) {
            return Err(FilterError::RobustQp(RobustQpError::InvalidRelax { p }));
        }
        clf.weight = p;
        self.rebuild()
    }

    /// Choose the fallback for infeasible steps. Errors: [`FilterError::FallbackUnavailable`] for
    /// [`Fallback::MaxMargin`] on a layout where it can never run (the fallback is then left unchanged).
    pub fn set_fallback(&mut self, fallback: Fallback) -> Result<(), FilterError> {
        let old = std::mem::replace(&mut self.fallback, fallback);
        self.check_fallback().inspect_err(|_| self.fallback = old)
    }

    /// The fallback for infeasible steps.
    pub fn fallback(&self) -> Fallback {
        self.fallback
    }

    /// How barrier `i`'s row is bounded (the declared `bound = ...` and `rate = ...` by default).
    pub fn bounding(&self, i: usize) -> Bounding {
        self.bounding[i]
    }

    /// Change how barrier `i`'s row is bounded (an error for an index out of range).
    pub fn set_bounding(&mut self, i: usize, b: Bounding) -> Result<(), FilterError> {
        self.check_barrier(i)?;
        self.bounding[i] = b;
        Ok(())
    }

    /// The method of barrier `i`'s row (declared with `method = ...`).
    pub fn method(&self, i: usize) -> BarrierMethod {
        self.methods[i]
    }

    /// The method of the CLF row, `None` without one.
    pub fn clf_method(&self) -> Option<BarrierMethod> {
        self.clf.map(|c| c.method)
    }

    /// The model.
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

    /// The bounding box of the input set.
    pub fn input_box(&self) -> &[Interval] {
        &self.input_box
    }

    /// The input set.
    pub fn input_set(&self) -> &InputSet {
        &self.input
    }

    /// The affine split of barrier `i` at the last assembled state (meaningful for affine barriers).
    pub fn affine_row(&self, i: usize) -> &AffineRow {
        match self.methods[i] {
            BarrierMethod::Affine => &self.rows.l_barriers[self.slot[i]],
            BarrierMethod::MixedMonotone => &self.zero_affine,
        }
    }

    /// The MM row of barrier `i` at the last assembled state (meaningful for MM barriers).
    pub fn mm_row(&self, i: usize) -> &RobustRow {
        match self.methods[i] {
            BarrierMethod::MixedMonotone => &self.rows.mm_barriers[self.slot[i]],
            BarrierMethod::Affine => &self.zero_mm,
        }
    }

    /// The relaxation $\delta$ of the last solved step (0 without a CLF).
    pub fn delta(&self) -> f64 {
        self.delta
    }

    /// The status of the last step (`None` before the first and after a failed one).
    pub fn last_status(&self) -> Option<ControlStatus> {
        self.status
    }

    /// The conflicting rows of the last infeasible step (empty otherwise).
    pub fn conflict(&self) -> &[RowRef] {
        self.qp.conflict()
    }

    /// The conflicting rows of the last infeasible step, named: "barrier `ttc`", "upper bound of input `u`",
    /// "row 2 of the input polytope", "the CLF row".
    pub fn describe_conflict(&self) -> Vec<String> {
        let names = self.model.barrier_names();
        let inputs = self.model.input_names();
        self.qp
            .conflict()
            .iter()
            .map(|r| match r.kind {
                RowKind::MmBarrier => {
                    format!("barrier `{}` (rCBF-MM)", names[self.mm_index[r.index]])
                }
                RowKind::LBarrier => format!("barrier `{}` (rCBF-L)", names[self.l_index[r.index]]),
                RowKind::MmClf | RowKind::LClf => "the CLF row".to_string(),
                RowKind::InputSet => match self.input {
                    InputSet::Box(_) => format!(
                        "{} bound of input `{}`",
                        if r.index % 2 == 0 { "lower" } else { "upper" },
                        inputs[r.index / 2]
                    ),
                    InputSet::Polytope(_) => format!("row {} of the input polytope", r.index),
                },
            })
            .collect()
    }

    /// The named conflict of the last infeasible step, or, where the dense solver's certificate is not
    /// available (a layout or a step beyond it), every barrier row and the input set: the whole problem is an
    /// infeasible subset too, if not a small one. Never empty after an infeasible step.
    fn conflict_or_everything(&self) -> Vec<String> {
        let named = self.describe_conflict();
        if !named.is_empty() {
            return named;
        }
        let names = self.model.barrier_names();
        let mut all: Vec<String> = self
            .methods
            .iter()
            .enumerate()
            .map(|(i, m)| match m {
                BarrierMethod::MixedMonotone => format!("barrier `{}` (rCBF-MM)", names[i]),
                BarrierMethod::Affine => format!("barrier `{}` (rCBF-L)", names[i]),
            })
            .collect();
        all.push("the input set".to_string());
        all
    }

    /// Assemble the robust rows at state `x` (also done by [`RobustController::control`]): the MM rows
    /// ([`RobustController::mm_row`]), the affine splits ([`RobustController::affine_row`]) and the CLF row.
    pub fn assemble(&mut self, x: &[f64]) -> Result<(), FilterError> {
        let n = self.model.n_state();
        if x.len() != n {
            return Err(FilterError::Dimension(crate::DimensionError {
                what: "x",
                expected: n,
                found: x.len(),
            }));
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(FilterError::NonFinite {
                what: format!("state `{}` = {}", self.model.state_names()[i], x[i]),
            });
        }
        for i in 0..self.methods.len() {
            let name = self.model.barrier_names()[i];
            if self.methods[i] == BarrierMethod::Affine {
                let lr = &mut self.rows.l_barriers[self.slot[i]];
                let sigma = self
                    .model
                    .barrier_affine(i, x, &mut lr.phi, &mut lr.rho, &mut lr.psi, &mut lr.tau)
                    .ok_or(FilterError::NonFiniteSplit { barrier: name })?;
                lr.sigma = sigma;
                if !lr.is_finite() {
                    return Err(FilterError::NonFiniteSplit { barrier: name });
                }
                continue;
            }
            let q = self.model.barrier_row(
                i,
                x,
                crate::model::ParamBoxes::new(&self.theta_box, &self.rate_box),
                self.bounding[i],
                &mut self.lg,
            );
            // An undefined or unbounded bound must not reach the solver: check NaN and infinity explicitly.
            if let Some(k) = self
                .lg
                .iter()
                .position(|g| !(g.lo.is_finite() && g.hi.is_finite()))
            {
                let b = self.bounding[i];
                return Err(self.unbounded(
                    name,
                    format!("L_g h[{}]", self.model.input_names()[k]),
                    |m, t, r, lg| {
                        m.barrier_row(i, x, crate::model::ParamBoxes::new(t, r), b, lg);
                        lg[k].lo.is_finite() && lg[k].hi.is_finite()
                    },
                ));
            }
            if !q.lo.is_finite() {
                let b = self.bounding[i];
                return Err(self.unbounded(
                    name,
                    "L_f h + alpha(h) + dh/dtheta * rate".into(),
                    |m, t, r, lg| {
                        m.barrier_row(i, x, crate::model::ParamBoxes::new(t, r), b, lg)
                            .lo
                            .is_finite()
                    },
                ));
            }
            let row = &mut self.rows.mm_barriers[self.slot[i]];
            for (k, g) in self.lg.iter().enumerate() {
                row.g_lo[k] = g.lo;
                row.g_hi[k] = g.hi;
            }
            // The row asks L_g h·u ≥ −q.lo, with q.lo a rigorous lower bound of
            // L_f h + α(h) + ∂h/∂θ·θ̇ over Θ × Θ_d.
            row.rhs = -q.lo;
        }
        match self.clf.map(|c| c.method) {
            None => {}
            Some(BarrierMethod::MixedMonotone) => {
                let e = self
                    .model
                    .lyapunov_enclosure(x, &self.theta_box, &mut self.lg)
                    .ok_or(FilterError::NoLyapunov)?;
                if let Some(k) = self
                    .lg
                    .iter()
                    .position(|g| !(g.lo.is_finite() && g.hi.is_finite()))
                {
                    return Err(self.unbounded(
                        "lyapunov",
                        format!("L_g V[{}]", self.model.input_names()[k]),
                        |m, t, _, lg| {
                            m.lyapunov_enclosure(x, t, lg).is_some()
                                && lg[k].lo.is_finite()
                                && lg[k].hi.is_finite()
                        },
                    ));
                }
                let row = &mut self.rows.mm_clfs[0];
                for (k, g) in self.lg.iter().enumerate() {
                    row.g_lo[k] = g.lo;
                    row.g_hi[k] = g.hi;
                }
                let upper = e.lf_v_alpha.hi.min((e.lf_v + e.alpha_v).hi);
                if !upper.is_finite() {
                    return Err(self.unbounded(
                        "lyapunov",
                        "L_f V + alpha_V(V)".into(),
                        |m, t, _, lg| {
                            m.lyapunov_enclosure(x, t, lg).is_some_and(|e| {
                                e.lf_v_alpha.hi.min((e.lf_v + e.alpha_v).hi).is_finite()
                            })
                        },
                    ));
                }
                // max_G G u <= -upper + delta.
                self.rows.mm_clfs[0].rhs = -upper;
            }
            Some(BarrierMethod::Affine) => {
                let lr = &mut self.rows.l_clfs[0];
                let sigma = self
                    .model
                    .lyapunov_affine(x, &mut lr.phi, &mut lr.rho, &mut lr.tau)
                    .ok_or(FilterError::NoLyapunov)?;
                lr.sigma = sigma;
                if !lr.is_finite() {
                    return Err(FilterError::NonFiniteSplit {
                        barrier: "lyapunov",
                    });
                }
            }
        }
        Ok(())
    }

    /// The error for a non-finite enclosure, with the parameters responsible: each parameter's interval (then
    /// each rate's) is collapsed in turn to a point, the others kept, and `finite` re-evaluates the quantity
    /// (error path only: it allocates). The midpoint is tried first; since a pole may sit exactly there
    /// (`1/a` on [−1, 1]), two points off the centre are tried next, and a parameter is responsible if any of
    /// the three makes the enclosure finite.
    fn unbounded(
        &self,
        barrier: &'static str,
        quantity: String,
        finite: impl Fn(&M, &[Interval], &[Interval], &mut [Interval]) -> bool,
    ) -> FilterError {
        // Fractions of the width at which an interval is collapsed; the off-centre ones are irrational-looking
        // so that a pole at a "round" value (0, the midpoint, a quarter) is unlikely to be hit.
        const PROBES: [f64; 3] = [0.5, 0.309_016_994, 0.690_983_006];
        let at = |iv: Interval, f: f64| {
            if f == 0.5 {
                iv.mid()
            } else {
                (iv.lo + f * (iv.hi - iv.lo)).clamp(iv.lo, iv.hi)
            }
        };
        let names = self.model.param_names();
        let mut lg = vec![Interval::ZERO; self.model.n_input()];
        let (mut t, mut r) = (self.theta_box.clone(), self.rate_box.clone());
        let mut responsible = Vec::new();
        for i in 0..t.len() {
            if !t[i].is_point() {
                let keep = t[i];
                let hit = PROBES.iter().any(|&f| {
                    t[i] = Interval::point(at(keep, f));
                    finite(&self.model, &t, &r, &mut lg)
                });
                if hit {
                    responsible.push(format!("`{}` in [{}, {}]", names[i], keep.lo, keep.hi));
                }
                t[i] = keep;
            }
        }
        for i in 0..r.len() {
            if !r[i].is_point() {
                let keep = r[i];
                let hit = PROBES.iter().any(|&f| {
                    r[i] = Interval::point(at(keep, f));
                    finite(&self.model, &t, &r, &mut lg)
                });
                if hit {
                    responsible.push(format!(
                        "the rate of `{}` in [{}, {}]",
                        names[i], keep.lo, keep.hi
                    ));
                }
                r[i] = keep;
            }
        }
        let tm: Vec<Interval> = t.iter().map(|iv| Interval::point(iv.mid())).collect();
        let rm: Vec<Interval> = r.iter().map(|iv| Interval::point(iv.mid())).collect();
        let at_midpoint_finite = finite(&self.model, &tm, &rm, &mut lg);
        FilterError::UnboundedEnclosure {
            barrier,
            quantity,
            responsible,
            at_midpoint_finite,
        }
    }

    /// One control step at state `x` with reference `reference` (length $m$): assembles the rows, solves the
    /// QP and writes the input to `u_out`. See the module documentation for the fallback.
    pub fn control(
        &mut self,
        x: &[f64],
        reference: &[f64],
        u_out: &mut [f64],
    ) -> Result<ControlStatus, FilterError> {
        self.status = None;
        let m = self.model.n_input();
        for (what, len) in [("reference", reference.len()), ("u_out", u_out.len())] {
            if len != m {
                return Err(FilterError::Dimension(crate::DimensionError {
                    what,
                    expected: m,
                    found: len,
                }));
            }
        }
        if let Some(k) = reference.iter().position(|v| !v.is_finite()) {
            return Err(FilterError::NonFinite {
                what: format!(
                    "reference input `{}` = {}",
                    self.model.input_names()[k],
                    reference[k]
                ),
            });
        }
        self.assemble(x)?;
        match &mut self.cost {
            Cost::State(f) => f(x, &mut self.h),
            Cost::Declared => {
                self.model.cost(x, &mut self.h);
            }
            Cost::Identity | Cost::Constant(_) => {}
        }
        if matches!(self.cost, Cost::State(_) | Cost::Declared) {
            if let Some(i) = self.h.iter().position(|v| !v.is_finite()) {
                return Err(FilterError::NonFinite {
                    what: format!("cost matrix H(x) entry {i} = {}", self.h[i]),
                });
            }
        }
        match self.qp.solve(&self.h, reference, self.rows.rows()) {
            Ok(sol) => {
                u_out.copy_from_slice(sol.u);
                self.delta = sol.delta;
                self.status = Some(ControlStatus::Solved);
                Ok(ControlStatus::Solved)
            }
            Err(RobustQpError::Infeasible) => match self.fallback {
                Fallback::Fail => Err(FilterError::Infeasible {
                    conflict: self.conflict_or_everything(),
                }),
                Fallback::MaxMargin => {
                    let sol = self.qp.solve_max_margin(reference, self.rows.rows())?;
                    u_out.copy_from_slice(sol.u);
                    self.delta = 0.0;
                    let st = ControlStatus::Fallback {
                        worst_margin: sol.t,
                    };
                    self.status = Some(st);
                    Ok(st)
                }
            },
            Err(e) => Err(e.into()),
        }
    }

    /// A lower bound of $\min_{\theta, \dot\theta} \dot h_i + \alpha(h_i)$ at `(x, u)` from the rows of the last
    /// assembled state: for an MM row $\min_G G u - \text{rhs}$ (rigorous); for an affine row the exact minimum
    /// over the vertices of $\Theta \times \Theta_d$ (in `f64`). Errors: a barrier index out of range or a `u` of
    /// the wrong length or not finite.
    pub fn margin(&self, barrier: usize, u: &[f64]) -> Result<f64, FilterError> {
        self.check_barrier(barrier)?;
        let m = self.model.n_input();
        if u.len() != m {
            return Err(FilterError::Dimension(crate::DimensionError {
                what: "u",
                expected: m,
                found: u.len(),
            }));
        }
        if let Some(k) = u.iter().position(|v| !v.is_finite()) {
            return Err(FilterError::NonFinite {
                what: format!("input `{}` = {}", self.model.input_names()[k], u[k]),
            });
        }
        if self.methods[barrier] == BarrierMethod::Affine {
            return Ok(l_margin(
                &self.theta_set,
                &self.rate_set,
                self.affine_row(barrier),
                u,
            ));
        }
        let r = self.mm_row(barrier);
        let mut s = 0.0;
        for (k, &uk) in u.iter().enumerate() {
            s += (r.g_lo[k] * uk).min(r.g_hi[k] * uk);
        }
        Ok(s - r.rhs)
    }

    fn check_barrier(&self, i: usize) -> Result<(), FilterError> {
        let nb = self.methods.len();
        if i < nb {
            Ok(())
        } else {
            Err(FilterError::Dimension(crate::DimensionError {
                what: "barrier index (number of barriers)",
                expected: nb,
                found: i,
            }))
        }
    }
}
