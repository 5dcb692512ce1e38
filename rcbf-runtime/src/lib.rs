//! Runtime of rcbf: the traits that generated models implement, the robust safety filter and CLF-CBF
//! controller with a dense QP solver (and Clarabel), and a closed-loop simulator.
//!
//! This crate compiles no symbolic machinery (no egg): a control loop that uses rcbf links only this, the
//! interval crate, Clarabel and nalgebra (and thiserror, whose derive writes the error messages).
//!
//! # The robust conditions, as the runtime forms them
//!
//! The model is the control-affine system (1) of the paper, $\dot x = f(x, \theta) + g(x, \theta)\,u$, with
//! $u \in \mathcal U$ (a finite box, or a polytope in [`qp`]), the unknown parameter
//! $\theta^*(t) \in \Theta$ and its rate $\dot\theta^*(t) \in \Theta_d$. For a barrier $h(x, \theta)$ with
//! extended class-$\mathcal K$ function $\alpha$,
//! $$\dot h + \alpha(h) = L_f h + L_g h\,u + \tfrac{\partial h}{\partial\theta}\dot\theta + \alpha(h),
//! \qquad L_f h = \tfrac{\partial h}{\partial x} f,\quad L_g h = \tfrac{\partial h}{\partial x} g \in
//! \mathbb R^{1 \times m},$$
//! and robust safety asks $\dot h + \alpha(h) \ge 0$ for every $\theta \in \Theta$, $\dot\theta \in \Theta_d$ (paper
//! (2)–(4)). Every condition below is formed at the measured state $x$, so each is linear in $u$. Notation:
//! $\[a\] = [\underline a, \overline a]$ is an outward-rounded enclosure over $\Theta \times \Theta_d$ computed by the
//! generated code ([`Model::barrier_row`], [`Model::barrier_enclosure`]) and tightened by the forms of
//! [`bounds`] (natural ∩ remainder ∩ centered ∩ mixed, [`BoundForm`]).
//!
//! **rCBF-MM (5)**, implemented by [`control`] (rows, built in its `assemble.rs`) and [`qp`] (solvers; [`qp::FilterQp`] keeps the
//! shared-split form of the paper as a standalone Clarabel QP). With the split
//! $u = u^+ - u^-$, $u^\pm \ge 0$, $u^+ - u^- \in \mathcal U$,
//! $$\underline{L_g h}\,u^+ - \overline{L_g h}\,u^- \;\ge\; -\underline{q}, \qquad
//! q = L_f h + \alpha(h) + \tfrac{\partial h}{\partial\theta}\dot\theta,$$
//! where $\underline q$ is a lower bound of $q$ over $\Theta \times \Theta_d$: by default $q$ is bounded as one
//! function of $(\theta, \dot\theta)$ (`rate = joint`); with `rate = separate`,
//! $\underline q = \underline{(L_f h + \alpha(h))} + \underline{r}$ with the rate term
//! $\[r\] = \sum_{i=1}^p \big[\tfrac{\partial h}{\partial\theta_i}\big]\,[\dot\theta_i]$, the interval dot product.
//! Two corrections to the paper (docs/method.md, "Corrections to the paper", items 2–3): the paper's
//! $\Delta = \min\{\tilde h_d \underline\theta_d, \tilde h_d \overline\theta_d, \dots\}$ is replaced by the
//! interval dot product above (the minimum of four vector products is not a lower bound when $p > 1$), and
//! instead of $\alpha(h_d(\underline\theta, \overline\theta))$, $\alpha$ is bounded over the enclosure $\[h\]$ of
//! $h$ (so $\alpha$ need not be monotone, and $h$'s enclosure may reach below 0). At the minimal split the
//! left-hand side is $\min_{G \in [L_g h]} G u$ (docs/method.md, "rCBF-MM"), so the row holds iff
//! $$\min_{G \in [\underline{L_g h}, \overline{L_g h}]} G\,u \;\ge\; -\underline q \quad\Longrightarrow\quad
//! \dot h + \alpha(h) \ge 0 \ \ \forall \theta \in \Theta,\ \dot\theta \in \Theta_d .$$
//! [`ControlCore::margin`] (on the filter and the controller) returns $\min_G G u + \underline q$ for a given $u$.
//!
//! **rCBF-L (8)**, for barriers declared with `method = affine`: the macro derives the split (7),
//! $\dot h + \alpha(h) = (\phi + \rho u)^\top\theta + \psi^\top\dot\theta + \sigma + \tau u$
//! ([`Model::barrier_affine`]), and with polytopes $\Theta = \{P_\theta\theta \le q_\theta\}$,
//! $\Theta_d = \{P_{\theta_d}\dot\theta \le q_{\theta_d}\}$ ([`polytope`], validated nonempty and bounded) the robust
//! condition is, by LP duality (exact),
//! $$\exists\, \mu_1, \mu_2 \ge 0:\quad P_\theta^\top\mu_1 = -(\phi + \rho u),\quad
//! P_{\theta_d}^\top\mu_2 = -\psi,\quad -q_\theta^\top\mu_1 - q_{\theta_d}^\top\mu_2 + \sigma + \tau u \ge 0 .$$
//! In [`qp`] every L row has a dual block $\mu$ of its own; the $\mu_2$ block does not involve $u$ and is
//! replaced by $\Psi_{\min} = \min_{\dot\theta \in \Theta_d}\psi^\top\dot\theta$, and a box $\Theta$ uses the
//! reduction $t_i \le \underline\theta_i c_i$, $t_i \le \overline\theta_i c_i$, $\sum_i t_i + \sigma +
//! \Psi_{\min} + \tau u \ge 0$ with $c = \phi + \rho u$ instead of $\mu$.
//!
//! **rCLF-MM (14)**, for a Lyapunov function $V$ with decay $\alpha_V$ (the paper's $\alpha_3(\|x\|)$, written as a
//! function of $V$, docs/method.md, "Corrections to the paper", item 8), relaxed by $\delta$ as in (17b):
//! $$\overline{L_g V}\,u^+ - \underline{L_g V}\,u^- \;\le\; -\overline{(L_f V + \alpha_V(V))} + \delta
//! \quad\Longleftrightarrow\quad \max_{G \in [L_g V]} G\,u \le -\overline{(L_f V + \alpha_V(V))} + \delta,$$
//! from [`Model::lyapunov_enclosure`] over $\Theta$.
//!
//! **rCLF-L (16)**, for `method = affine`: with the split (15)
//! $\dot V + \alpha_V(V) = (\phi_V + \rho_V u)^\top\theta + \sigma_V + \tau_V u$ ([`Model::lyapunov_affine`]),
//! $$\exists\, \mu_V \ge 0:\quad P_\theta^\top\mu_V = \phi_V + \rho_V u,\quad
//! q_\theta^\top\mu_V + \sigma_V + \tau_V u \le \delta$$
//! (the opposite signs of (8): a maximum over $\Theta$ instead of a minimum), with $\mu_V$ distinct from every
//! barrier's $\mu$.
//!
//! **The safety filter (10)**, [`SafetyFilter`] (module [`control`]), for a nominal input $k(x)$ and one row per
//! barrier:
//! $$u(x) = \arg\min_{u \in \mathcal U} \tfrac12\|u - k(x)\|^2 \quad\text{s.t. an rCBF-MM (5) or rCBF-L (8) row
//! per barrier}$$
//! (the squared norm: the paper's (10a) has none, same section, item 7).
//!
//! **The CLF-CBF QP (17)**, [`RobustController`] (module [`control`]): the rows of every barrier and, when
//! the model declares a Lyapunov function, its rCLF-MM (14) or rCLF-L (16) row relaxed by $\delta$:
//! $$(u, \delta) = \arg\min_{u \in \mathcal U,\ \delta \in \mathbb R} \tfrac12 (u - r)^\top H(x) (u - r) + p\,\delta^2
//! \quad\text{s.t. (14) or (16) relaxed by } \delta, \text{ and (5) or (8) for every barrier,}$$
//! with $H \succ 0$ a [`Cost`] (constant or a function of $x$), weight $p > 0$ and a reference $r$ ($r = 0$ for the
//! paper's (17a)); $\delta$ relaxes the CLF row only, never a barrier row. The safety filter is this controller
//! without the CLF row, with $H = I$ and $r = k(x)$.
//!
//! **Solvers** ([`qp::RobustQp`]). Every robust row is the minimum of finitely many linear functions of
//! $u$ (over the vertices of the box $[L_g h]$, or of $\Theta$ for the parameters that multiply $u$), so the QP is
//! written exactly as a small dense QP in $(u, \delta)$ and solved by the Goldfarb–Idnani dual active-set method
//! of [`dense`] (no allocation, warm-started); Clarabel, with auxiliary variables per row and dual blocks
//! $\mu$ for polytopic sets, is used where the dense form does not apply and can be selected
//! ([`QpSolver`]). When no input satisfies the barrier rows, the controller reports the conflicting rows (a
//! Farkas certificate from the dense solver) and applies its [`Fallback`]: by default the input that maximises
//! the smallest worst-case barrier margin.
//!
//! Both solvers scale the problem to order 1, check their status (anything but an optimum is an error, never an
//! answer) and re-check every row of the returned $u$ in plain `f64`; [`sim`] runs the closed loop, checking the
//! true parameter against $\Theta$ and $\Theta_d$, and [`scenario`] draws true parameters that stay inside them.
#![warn(missing_docs)]

pub mod args;
pub mod bounds;
pub mod control;
pub mod dense;
mod dimension;
mod error;
pub mod joint;
mod linalg;
pub mod model;
#[cfg(feature = "plot")]
pub mod plot;
pub mod polytope;
pub mod qp;
pub mod scenario;
mod sets;
pub mod sim;
pub use args::{AsSlice, AsSliceMut};
pub use bounds::{BoundForm, EnclosureError};
/// Many states at once: the rows and the controller's answers for $N$ states, on one thread or several
/// (the module [`control::batch`]).
pub use control::batch;
pub use control::{
    ControlCore, ControlStatus, Cost, CostFn, Fallback, JointRow, RobustController, SafetyFilter,
};
pub use dense::{DenseError, DenseQp, DenseStatus};
pub use dimension::DimensionError;
pub use error::FilterError;
pub use model::*;
/// The nalgebra this crate is built with: its vectors and matrices are accepted by the filter, the controller and
/// [`Polytope::from_matrix`] (module [`args`]); name them through this path to get exactly this version.
pub use nalgebra;
pub use polytope::{Polytope, PolytopeError};
pub use qp::{
    l_clf_max, l_margin, robust_l_value, AffineClfRow, AffineRow, FilterQp, InputSet,
    MaxMarginSolution, QpError, QpSolver, RobustQp, RobustQpError, RobustQpLayout, RobustRow,
    RobustSolution, RowKind, RowRef, Rows, DENSE_MAX_ROWS, DENSE_MAX_VARS, DENSE_MAX_WIDE_ROWS,
};
pub use rcbf_interval::{scalar, Interval, IntervalError};
pub use sim::{
    simulate, simulate_with, ParamSets, ParamTrajectory, RateEvidence, Record, SimConfig, SimError,
    StepStatus, Trajectory,
};
