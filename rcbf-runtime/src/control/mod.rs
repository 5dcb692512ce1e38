//! The robust CLF-CBF controller, the QP (17) of the paper, and the safety filter (10) that shares its core.
//!
//! At a measured state $x$ the controller forms one robust row per barrier — rCBF-MM (5) or rCBF-L (8), as
//! declared with `method = ...` — and, when the model declares a Lyapunov function, one robust CLF row —
//! rCLF-MM (14) or rCLF-L (16) — relaxed by $\delta$, and solves
//! $$(u, \delta) = \arg\min_{u \in \mathcal U,\ \delta} \tfrac12 (u - r)^\top H(x) (u - r) + p\,\delta^2$$
//! with [`crate::qp::RobustQp`] (dense active-set solver by default, Clarabel selectable:
//! [`ControlCore::set_solver`]). $r$ is the reference passed to [`RobustController::control`] (zero for the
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
//! row, the QP is infeasible; the controller records the conflicting rows ([`ControlCore::conflict`],
//! named by [`ControlCore::describe_conflict`]: an infeasible subset from the dense solver's Farkas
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
//! # Safe between samples
//! Off by default, [`ControlCore::set_sample_period`] makes every barrier row hold over the whole period $T$
//! for which the input is held, not only at the sampled state $x_k$: an a-priori (Picard) enclosure $X_T$ of
//! the states over the period is computed from the generated state-box enclosures of $f$, $g$ (for every
//! $\theta(t) \in \Theta$ and the inputs of a box $B$ that the answer must lie in), and each row is formed
//! over $X_T$ instead of at $x_k$: rCBF-MM from [`Model::barrier_row_box`], rCBF-L as a centred row (8) whose
//! constant is a rigorous lower bound of the coefficients' spread over $X_T$. The CLF row stays at $x_k$.
//! **The guarantee** (proved in docs/method.md, "Safe between samples"): if $h(x_k, \theta^*(t_k)) \ge 0$,
//! $\theta^*(t) \in \Theta$ with $\dot\theta^*(t) \in \Theta_d$ on the period, the step was solved (not a
//! fallback) and its input is held for exactly $T$, then $h(x(t), \theta^*(t)) \ge 0$ for every $t$ of the
//! period, and by induction for as long as every step is solved. It needs the tightened rows to be feasible,
//! which `rcbf verify`'s validity (about the rows at a state) does not cover. A non-converging enclosure is
//! [`FilterError::SamplePeriodEnclosure`]; a model without state-box enclosures cannot have a period
//! ([`FilterError::NoStateBox`]). How the rows are built and how $B$ is chosen: `sampled.rs`.
//!
//! **No allocation per step** with the dense solver: the rows are assembled in place into rows allocated at
//! construction, stored contiguously per kind in the QP's order, and the QP reads them where they are
//! ([`crate::qp::Rows`]). The state, the reference and the answer are borrowed where the caller keeps them,
//! slices or nalgebra vectors alike ([`AsSlice`], [`AsSliceMut`]).
//!
//! # The three types
//! [`ControlCore`] is everything the controller and the filter share: the model, its barrier rows, the sets
//! $\Theta$, $\Theta_d$, $\mathcal U$ (held once each, in the crate's `sets.rs`), the QP with its solver and
//! fallback, and what the last step left to inspect (its rows, status, conflict, margins).
//! [`RobustController`] and [`SafetyFilter`] both dereference to it, so its settings and accessors are called
//! on either directly (`filter.set_param_box(..)`, `controller.conflict()`). What only the controller may
//! change is on [`RobustController`] itself: the cost $H$ ([`RobustController::set_cost`]) and the CLF weight
//! ([`RobustController::set_clf_weight`]); the filter has no CLF row and keeps $H = I$.
//!
//! # Where things are
//! * `mod.rs` (here): [`Cost`], [`Fallback`], [`ControlStatus`], [`ControlCore`] (construction, settings,
//!   accessors) and [`RobustController`].
//! * `assemble.rs`: a state $x$ to the robust rows — where every row is built, with the finiteness checks that
//!   name the barrier, the quantity and the parameters responsible for an unbounded enclosure.
//! * `step.rs`: the rows to an input — the control step, its fallback, the conflict report
//!   ([`ControlCore::describe_conflict`]) and the margins ([`ControlCore::margin`]).
//! * `filter.rs`: [`SafetyFilter`].
//! * `batch.rs`: many states at once ([`batch`]), the rows and the answers of single steps in arrays, on
//!   one thread or several.
//! * `sampled.rs`: the sample period ([`ControlCore::set_sample_period`]), the enclosure over the period, the
//!   rows over it and the step that chooses the input box of the enclosure.
//!
//! The rows are solved in [`crate::qp`] ([`RobustQp::solve`]) and checked in its `verify.rs`; the sets live in
//! the crate's `sets.rs`; the error, [`FilterError`], is in the crate's `error.rs`.

mod assemble;
pub mod batch;
mod clf_weight;
mod filter;
mod joint;
mod sampled;
mod step;

pub use filter::SafetyFilter;
pub use joint::JointRow;

use std::fmt;
use std::ops::{Deref, DerefMut};

use nalgebra::{Dim, Matrix, RawStorage};

use crate::args::{row_major, AsSlice, AsSliceMut};
use crate::dimension::DimensionError;
use crate::error::FilterError;
use crate::model::{BarrierMethod, Bounding, Model};
use crate::polytope::Polytope;
use crate::qp::{
    zero_affine_clf_row, zero_affine_row, zero_mm_row, AffineRow, InputSet, QpSolver, RobustQp,
    RobustQpError, RobustQpLayout, RobustRow, RowStore,
};
use crate::sets::Sets;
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

impl Cost {
    /// [`Cost::Constant`] from a nalgebra matrix ($m \times m$, any storage: read by index and stored
    /// row-major, the layout of [`Cost::Constant`]). Errors: a matrix that is not square (its size against
    /// $m$ is checked by [`RobustController::set_cost`]).
    ///
    /// ```
    /// use rcbf_runtime::nalgebra::Matrix2;
    /// use rcbf_runtime::Cost;
    ///
    /// let h = Cost::from_matrix(&Matrix2::new(2.0, 1.0, 1.0, 3.0)).unwrap();
    /// assert!(matches!(h, Cost::Constant(v) if v == [2.0, 1.0, 1.0, 3.0]));
    /// ```
    pub fn from_matrix<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
        h: &Matrix<f64, R, C, S>,
    ) -> Result<Cost, DimensionError> {
        DimensionError::check(
            "cost matrix columns (a square matrix)",
            h.nrows(),
            h.ncols(),
        )?;
        Ok(Cost::Constant(row_major(h)))
    }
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
    /// The weight is still the unscaled default: the first control step scales it (`clf_weight.rs`).
    unscaled: bool,
}

/// What [`RobustController`] and [`SafetyFilter`] share (both dereference to it): the model, the rows of its
/// barriers (and of its Lyapunov function, for a controller that has one), the sets $\Theta$, $\Theta_d$,
/// $\mathcal U$, the QP with its solver and fallback, and the results of the last step. Not built on its own:
/// it is the part of a controller or a filter that both may read and change.
pub struct ControlCore<M: Model> {
    model: M,
    sets: Sets,
    methods: Vec<BarrierMethod>,
    /// Barrier indices of the MM rows and of the L rows, in QP order.
    mm_index: Vec<usize>,
    l_index: Vec<usize>,
    bounding: Vec<Bounding>,
    clf: Option<Clf>,
    /// The cost; only [`RobustController::set_cost`] changes it, so a filter keeps $H = I$.
    cost: Cost,
    h: Vec<f64>,
    fallback: Fallback,
    solver: QpSolver,
    qp: RobustQp,
    /// Work space of the MM rows: $[L_g h]$ (or $[L_g V]$) at the current state.
    lg: Vec<Interval>,
    /// The rows at the last assembled state, contiguous per kind in the QP's order (MM barriers in the order of
    /// `mm_index`, L barriers in that of `l_index`, the CLF row in `mm_clfs` or `l_clfs`).
    rows: RowStore,
    /// The index of barrier `i` among the rows of its kind.
    slot: Vec<usize>,
    /// What [`ControlCore::mm_row`] and [`ControlCore::affine_row`] return for a barrier of the other kind:
    /// zero rows.
    zero_mm: RobustRow,
    zero_affine: AffineRow,
    delta: f64,
    status: Option<ControlStatus>,
    /// The sample period and the work space of the rows over it (`None`: rows at the sampled state).
    sampled: Option<sampled::Sampled>,
    /// Per barrier, how its row is bounded jointly with the input (`joint.rs`), and the work space (`None`
    /// while every joint row is off).
    joint_cfg: Vec<joint::JointRow>,
    joint_work: Option<joint::JointWork>,
}

impl<M: Model> fmt::Debug for ControlCore<M> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.debug_fields(&mut f.debug_struct("ControlCore"))
    }
}

impl<M: Model> ControlCore<M> {
    /// The fields that `Debug` shows, under the name of the type that prints them.
    fn debug_fields(&self, d: &mut fmt::DebugStruct<'_, '_>) -> fmt::Result {
        d.field("model", &self.model.name())
            .field("methods", &self.methods)
            .field("clf", &self.clf)
            .field("cost", &self.cost)
            .field("fallback", &self.fallback)
            .field("solver", &self.solver)
            .field("sample_period", &self.sample_period())
            .finish_non_exhaustive()
    }

    /// The core for `model` with its declared boxes, with or without the CLF row: the declared cost for a
    /// controller with a CLF row and a model that declares one, else $H = I$; [`QpSolver::Auto`].
    fn build(model: M, with_clf: bool, fallback: Fallback) -> Result<Self, FilterError> {
        let (n, m, p, nb) = (
            model.n_state(),
            model.n_input(),
            model.n_param(),
            model.n_barrier(),
        );
        let sets = Sets::declared(&model)?;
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
                weight: clf_weight::UNSCALED,
                unscaled: true,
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
        let qp = Self::make_qp(&methods, clf, m, &sets, QpSolver::Auto)?;
        let core = ControlCore {
            lg: vec![Interval::ZERO; m],
            rows,
            slot,
            zero_mm: zero_mm_row(m),
            zero_affine: zero_affine_row(p, m),
            model,
            sets,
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
            sampled: None,
            joint_cfg: vec![joint::JointRow::OFF; nb],
            joint_work: None,
        };
        core.check_fallback()?;
        Ok(core)
    }

    /// The premise of the chosen fallback, checked whenever the core is built or its layout changes:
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
        sets: &Sets,
        solver: QpSolver,
    ) -> Result<RobustQp, FilterError> {
        Self::make_qp_with(methods, clf, m, sets, solver, 0)
    }

    /// [`ControlCore::make_qp`] with `extra` more MM barrier rows (the joint row's cuts, `joint.rs`).
    fn make_qp_with(
        methods: &[BarrierMethod],
        clf: Option<Clf>,
        m: usize,
        sets: &Sets,
        solver: QpSolver,
        extra: usize,
    ) -> Result<RobustQp, FilterError> {
        let (theta, rate) = (sets.param_set(), sets.rate_set());
        let n_l = methods
            .iter()
            .filter(|&&k| k == BarrierMethod::Affine)
            .count();
        let layout = RobustQpLayout {
            n_input: m,
            input_set: sets.input_set().clone(),
            mm_barriers: methods.len() - n_l + extra,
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

    /// The QP rebuilt for the current sets, CLF weight and solver (after any of them changed).
    fn rebuild(&mut self) -> Result<(), FilterError> {
        self.qp = Self::make_qp(
            &self.methods,
            self.clf,
            self.model.n_input(),
            &self.sets,
            self.solver,
        )?;
        self.rebuild_joint()?;
        self.check_fallback()
    }

    /// Replace the parameter box $\Theta$.
    pub fn set_param_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        self.sets.set_param_box(b)?;
        self.rebuild()
    }

    /// Replace the rate box $\Theta_d$.
    pub fn set_rate_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        self.sets.set_rate_box(b)?;
        self.rebuild()
    }

    /// Replace $\Theta$ by a polytope $\{P_\theta \theta \le q_\theta\}$. Affine rows use it exactly; MM rows use
    /// its bounding box (Assumption 1 of the paper).
    pub fn set_param_polytope(&mut self, set: Polytope) -> Result<(), FilterError> {
        self.sets.set_param_polytope(set)?;
        self.rebuild()
    }

    /// Replace $\Theta_d$ by a polytope; MM rows use its bounding box.
    pub fn set_rate_polytope(&mut self, set: Polytope) -> Result<(), FilterError> {
        self.sets.set_rate_polytope(set)?;
        self.rebuild()
    }

    /// Replace the input set by a finite box.
    pub fn set_input_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        self.sets.set_input_box(b)?;
        self.rebuild()
    }

    /// Replace the input set by a bounded polytope $\{A_U u \le b_U\}$ of dimension `n_input`.
    pub fn set_input_polytope(&mut self, set: Polytope) -> Result<(), FilterError> {
        self.sets.set_input_polytope(set)?;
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

    /// Choose the fallback for infeasible steps ([`Fallback::MaxMargin`] by default). Errors:
    /// [`FilterError::FallbackUnavailable`] for [`Fallback::MaxMargin`] on a layout where it can never run (the
    /// fallback is then left unchanged).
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

    /// The method of the CLF row, `None` without one (always `None` for a [`SafetyFilter`]).
    pub fn clf_method(&self) -> Option<BarrierMethod> {
        self.clf.map(|c| c.method)
    }

    /// The model (its constants can be changed through [`ControlCore::model_mut`]).
    pub fn model(&self) -> &M {
        &self.model
    }

    /// Mutable access to the model's constants.
    pub fn model_mut(&mut self) -> &mut M {
        &mut self.model
    }

    /// The parameter box in use (for MM rows): $\Theta$ itself or its certified bounding box.
    pub fn param_box(&self) -> &[Interval] {
        self.sets.param_box()
    }

    /// The rate box in use (for MM rows): $\Theta_d$ itself or its certified bounding box.
    pub fn rate_box(&self) -> &[Interval] {
        self.sets.rate_box()
    }

    /// The parameter polytope in use (for affine rows).
    pub fn param_set(&self) -> &Polytope {
        self.sets.param_set()
    }

    /// The rate polytope in use (for affine rows).
    pub fn rate_set(&self) -> &Polytope {
        self.sets.rate_set()
    }

    /// The bounding box of the input set.
    pub fn input_box(&self) -> &[Interval] {
        self.sets.input_box()
    }

    /// The input set.
    pub fn input_set(&self) -> &InputSet {
        self.sets.input_set()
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

    fn check_barrier(&self, i: usize) -> Result<(), FilterError> {
        let nb = self.methods.len();
        if i < nb {
            Ok(())
        } else {
            Err(FilterError::Dimension(DimensionError {
                what: "barrier index (number of barriers)",
                expected: nb,
                found: i,
            }))
        }
    }
}

/// The robust controller: the QP (17) with every barrier of the model and, if declared, its Lyapunov function
/// (see the module documentation). The safety filter [`SafetyFilter`] is this controller without the CLF row
/// and with $H = I$.
///
/// The settings and accessors it shares with the filter (the sets, the solver, the fallback, the bounding of
/// each barrier, the rows, the conflict and the margins of the last step) are those of [`ControlCore`], which
/// it dereferences to; the cost and the CLF weight are set here.
pub struct RobustController<M: Model> {
    core: ControlCore<M>,
}

impl<M: Model> fmt::Debug for RobustController<M> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.core
            .debug_fields(&mut f.debug_struct("RobustController"))
    }
}

impl<M: Model> Deref for RobustController<M> {
    type Target = ControlCore<M>;

    fn deref(&self) -> &ControlCore<M> {
        &self.core
    }
}

impl<M: Model> DerefMut for RobustController<M> {
    fn deref_mut(&mut self) -> &mut ControlCore<M> {
        &mut self.core
    }
}

impl<M: Model> RobustController<M> {
    /// The controller (17) for `model` with its declared boxes, its barriers and, if declared, its Lyapunov
    /// function (with the CLF weight $p$ scaled at the first step, see [`RobustController::set_clf_weight`]),
    /// the declared cost ([`Cost::Declared`]) or else $H = I$,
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
        Ok(RobustController {
            core: ControlCore::build(model, with_clf, fallback)?,
        })
    }

    /// Set the cost matrix $H$. A constant matrix is checked here (length, finite; symmetry and definiteness
    /// are checked by the QP at the next step).
    pub fn set_cost(&mut self, cost: Cost) -> Result<(), FilterError> {
        let core = &mut self.core;
        let m = core.model.n_input();
        if let Cost::Constant(h) = &cost {
            DimensionError::check("cost matrix (m * m)", m * m, h.len())?;
            if let Some(i) = h.iter().position(|v| !v.is_finite()) {
                return Err(FilterError::NonFinite {
                    what: format!("cost matrix entry {i} = {}", h[i]),
                });
            }
            core.h.copy_from_slice(h);
        }
        if let Cost::Declared = cost {
            if !core
                .model
                .cost(&vec![0.0; core.model.n_state()], &mut core.h)
            {
                return Err(FilterError::NoCost);
            }
        }
        if let Cost::Identity = cost {
            core.h.iter_mut().for_each(|v| *v = 0.0);
            for j in 0..m {
                core.h[j * m + j] = 1.0;
            }
        }
        core.cost = cost;
        Ok(())
    }

    /// Set the weight $p > 0$ of $\delta^2$ (an error without a CLF row, or for a weight that is not finite and
    /// positive).
    ///
    /// **The default** ([`RobustController::new`]) is scaled from the model at the first control step, so
    /// that relaxing the CLF row costs more than the input it replaces: $p = 100\,c / (2 G^2)$, where
    /// $c = \max_j H_{jj} s_j^2$ is the cost of the full input range ($s_j = \max(|\underline u_j|,
    /// |\overline u_j|)$ of the input box, $H$ the cost at that state) and $G = \max_j |(L_g V)_j|\, s_j$ the
    /// largest change of $\dot V$ that range can make at the first state $x_0$ (at the centre of the parameter
    /// box). At $x_0$ the QP meets $100/101 \approx 99\,\%$ of what the CLF row asks; where $|L_g V|\,s$ is
    /// the fraction $r$ of $G$ it meets $100 r^2 / (1 + 100 r^2)$, half at $r = 0.1$. The scale does not
    /// depend on the units of the input or of $V$. A first state where $L_g V$ is zero or not finite (the
    /// target itself) keeps $p = 1$; once scaled (or set here) the weight stays, whatever the cost or boxes
    /// become. Near a target where
    /// $L_g V$ vanishes any fixed $p$ gives way to the relaxation: an unstable equilibrium is approached to
    /// within a ball whose size scales as $1/p$.
    ///
    /// **Scaling it by hand.** $p$ is in units of $H u^2 / \dot V^2$: a weight comparable to the input's cost
    /// is $p \approx H s^2 / (2 (|L_g V| s)^2)$ at the states that matter; multiply it for a CLF row that
    /// should hold closer to the target, divide it for one that may give way to the input's cost. A weight far
    /// below that scale lets $\delta$ absorb the row: the controller then keeps the barriers but does not
    /// stabilise.
    pub fn set_clf_weight(&mut self, p: f64) -> Result<(), FilterError> {
        let Some(clf) = self.core.clf.as_mut() else {
            return Err(FilterError::NoLyapunov);
        };
        if !(p.is_finite() && p > 0.0) {
            return Err(FilterError::RobustQp(RobustQpError::InvalidRelax { p }));
        }
        clf.weight = p;
        clf.unscaled = false;
        self.core.rebuild()
    }

    /// The default CLF weight scaled at the state `x` (see `set_clf_weight`), at the first step only: a no-op
    /// afterwards, and once the weight was set.
    fn scale_clf_weight(&mut self, x: &[f64]) -> Result<(), FilterError> {
        let core = &mut self.core;
        if !core.clf.is_some_and(|c| c.unscaled) || x.len() != core.model.n_state() {
            return Ok(());
        }
        match &mut core.cost {
            Cost::State(f) => f(x, &mut core.h),
            Cost::Declared => {
                core.model.cost(x, &mut core.h);
            }
            Cost::Identity | Cost::Constant(_) => {}
        }
        let p = clf_weight::scaled_weight(
            &core.model,
            x,
            core.sets.input_box(),
            core.sets.param_box(),
            &core.h,
        );
        let Some(clf) = core.clf.as_mut() else {
            return Ok(());
        };
        // Tried once: a first state that gives no scale keeps p = 1 (later steps allocate nothing).
        clf.unscaled = false;
        match p {
            Some(p) => {
                clf.weight = p;
                core.rebuild()
            }
            None => Ok(()),
        }
    }

    /// Assemble the robust rows at state `x` (also done by [`RobustController::control`]): the MM rows
    /// ([`ControlCore::mm_row`]), the affine splits ([`ControlCore::affine_row`]) and the CLF row. `x` is any
    /// [`AsSlice`] vector.
    pub fn assemble(&mut self, x: &(impl AsSlice + ?Sized)) -> Result<(), FilterError> {
        self.core.assemble(x.as_f64_slice())
    }

    /// One control step at state `x` with reference `reference` (length $m$): assembles the rows, solves the
    /// QP and writes the input to `u_out`. See the module documentation for the fallback.
    ///
    /// The vectors are slices, arrays, `Vec`s or nalgebra vectors ([`AsSlice`], [`AsSliceMut`]), borrowed in
    /// place: `controller.control(&Vector2::new(v, d), &[0.0], &mut u)` allocates nothing.
    pub fn control(
        &mut self,
        x: &(impl AsSlice + ?Sized),
        reference: &(impl AsSlice + ?Sized),
        u_out: &mut (impl AsSliceMut + ?Sized),
    ) -> Result<ControlStatus, FilterError> {
        self.scale_clf_weight(x.as_f64_slice())?;
        self.core.step(
            x.as_f64_slice(),
            reference.as_f64_slice(),
            u_out.as_f64_slice_mut(),
        )
    }
}
