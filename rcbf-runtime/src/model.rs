//! The traits that `rcbf_model!` implements for each declared model.
//!
//! A model is the control-affine system (1) of the paper,
//! $\dot x = f(x, \theta) + g(x, \theta) u$, with barrier functions $h_i(x, \theta)$ and an optional Lyapunov
//! function $V(x, \theta)$. All vectors are passed as slices of the declared lengths (`n_state`, `n_input`,
//! `n_param`); matrices are row-major. The generated methods index these slices directly and panic on a
//! slice that is too short: the runtime's public entry points (the safety filter, the simulator) check every
//! length once and return a typed error instead.

use crate::bounds::BoundForm;
use rcbf_interval::Interval;

/// How the robust row of a barrier is bounded: the enclosure form, and whether
/// $L_f h + \alpha(h) + \frac{\partial h}{\partial\theta}\dot\theta$ is bounded as one function of
/// $(\theta, \dot\theta)$ (`joint`, docs/method.md, "Corrections to the paper", item 4) or as the paper's separate
/// bounds of
/// $L_f h + \alpha(h)$ and of the rate term.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Bounding {
    /// The enclosure form.
    pub form: BoundForm,
    /// Bound the rate term jointly with $L_f h + \alpha(h)$.
    pub joint: bool,
}

impl Default for Bounding {
    fn default() -> Self {
        Bounding {
            form: BoundForm::Default,
            joint: true,
        }
    }
}

/// The parameter box $\Theta$ and the rate box $\Theta_d$ over which a barrier's pieces are enclosed (one
/// interval per parameter each), passed together to [`Model::barrier_enclosure`] and [`Model::barrier_row`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamBoxes<'a> {
    /// $\Theta$, length $p$.
    pub theta: &'a [Interval],
    /// $\Theta_d$, length $p$ (`[0, 0]` entries for constant parameters).
    pub theta_dot: &'a [Interval],
}

impl<'a> ParamBoxes<'a> {
    /// The boxes $\Theta$ (`theta`) and $\Theta_d$ (`theta_dot`).
    pub const fn new(theta: &'a [Interval], theta_dot: &'a [Interval]) -> Self {
        ParamBoxes { theta, theta_dot }
    }
}

/// How a barrier's robust condition is formed (declared with `method = mm | affine`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum BarrierMethod {
    /// rCBF-MM, paper (5): enclosures of the pieces over the parameter box.
    #[default]
    MixedMonotone,
    /// rCBF-L, paper (8): the affine split (7) and LP duality over polytopes Θ, Θ_d.
    Affine,
}

/// Point values of the pieces of $\dot h + \alpha(h)$ for one barrier at $(x, \theta, \dot\theta)$.
///
/// $\dot h + \alpha(h) = L_f h + L_g h\,u + \frac{\partial h}{\partial\theta}\dot\theta + \alpha(h)$ (paper, (3)).
/// $L_g h$ and $\partial h/\partial\theta$ are written to the caller's slices.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BarrierPoint {
    /// $h(x, \theta)$.
    pub h: f64,
    /// $\alpha(h(x, \theta))$.
    pub alpha_h: f64,
    /// $L_f h = \frac{\partial h}{\partial x} f(x, \theta)$.
    pub lf_h: f64,
    /// $L_f h + \alpha(h)$ evaluated as one expression (the point value of
    /// [`BarrierEnclosure::lf_h_alpha`]).
    pub lf_h_alpha: f64,
    /// $\frac{\partial h}{\partial \theta}(x, \theta)\,\dot\theta$.
    pub rate_term: f64,
    /// $q = L_f h + \alpha(h) + \frac{\partial h}{\partial\theta}\dot\theta$, so that
    /// $\dot h + \alpha(h) = q + L_g h\,u$.
    pub q: f64,
}

/// Enclosures of the pieces of $\dot h + \alpha(h)$ for one barrier over a parameter box $\Theta$ and a rate box
/// $\Theta_d$ at a measured state $x$.
///
/// Every field contains the corresponding point value for every $\theta \in \Theta$, $\dot\theta \in \Theta_d$
/// (outward rounding: the enclosure is rigorous). The enclosures of $L_g h$ and $\partial h/\partial\theta$
/// are written to the caller's slices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BarrierEnclosure {
    /// Enclosure of $h(x, \theta)$.
    pub h: Interval,
    /// Enclosure of $\alpha(h(x, \theta))$ (the natural extension of $\alpha$ over the enclosure of $h$).
    pub alpha_h: Interval,
    /// Enclosure of $L_f h$.
    pub lf_h: Interval,
    /// Enclosure of $L_f h + \alpha(h)$ bounded as one expression in $\theta$ (often narrower than
    /// `lf_h + alpha_h`, because occurrences of the same $\theta_i$ are not decoupled; the safety filter uses
    /// the better of the two lower bounds).
    pub lf_h_alpha: Interval,
    /// Enclosure of $\frac{\partial h}{\partial\theta}\dot\theta$, natural: the interval dot product
    /// $\sum_i [\partial h/\partial\theta_i]\,[\dot\theta_i]$. (The paper's $\Delta$ below (5), a minimum of four
    /// products, is not a lower bound when $p > 1$: docs/method.md, "Corrections to the paper", item 2.)
    pub rate_term: Interval,
    /// Enclosure of $q = L_f h + \alpha(h) + \frac{\partial h}{\partial\theta}\dot\theta$ by the requested
    /// [`Bounding`]: the form, applied either to $q$ as one function of $(\theta, \dot\theta)$ (joint) or to
    /// its two parts separately (then summed). The fields above are natural enclosures; this one and the
    /// $L_g h$ slice carry the requested form.
    pub q: Interval,
}

/// Point values for the Lyapunov function at $(x, \theta)$; $L_g V$ is written to the caller's slice.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LyapunovPoint {
    /// $V(x, \theta)$.
    pub v: f64,
    /// $\alpha_V(V)$, the declared decay rate.
    pub alpha_v: f64,
    /// $L_f V$.
    pub lf_v: f64,
    /// $L_f V + \alpha_V(V)$ evaluated as one expression.
    pub lf_v_alpha: f64,
}

/// Enclosures for the Lyapunov function over a parameter box; the enclosure of $L_g V$ is written to the
/// caller's slice.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LyapunovEnclosure {
    /// Enclosure of $V$.
    pub v: Interval,
    /// Enclosure of $\alpha_V(V)$.
    pub alpha_v: Interval,
    /// Enclosure of $L_f V$.
    pub lf_v: Interval,
    /// Enclosure of $L_f V + \alpha_V(V)$ bounded as one expression.
    pub lf_v_alpha: Interval,
}

/// A control-affine model with uncertain parameters, as generated by `rcbf_model!`.
///
/// The trait is object safe so that tools can handle models dynamically (`&dyn Model`).
///
/// The enclosure methods are the raw layer under the safety filter and return plain intervals, which are never
/// inverted but may be *undefined* (NaN endpoints: an argument outside the domain of `ln`, `sqrt` or a real
/// power somewhere on the box, a division by exactly zero, a NaN input) or *unbounded* (a pole in the box).
/// [`crate::SafetyFilter`] and [`crate::RobustController`] check every interval they read and turn both into
/// a typed error naming the barrier, the quantity and the parameter responsible; code that calls these
/// methods directly must check [`Interval::is_finite`] itself. The generated `NAME_enclosure` methods of
/// `bound` items do that check and return a `Result`.
pub trait Model {
    /// The model's name as declared.
    fn name(&self) -> &'static str;
    /// Names of the states $x$, in declaration order.
    fn state_names(&self) -> &'static [&'static str];
    /// Names of the inputs $u$.
    fn input_names(&self) -> &'static [&'static str];
    /// Names of the uncertain parameters $\theta$.
    fn param_names(&self) -> &'static [&'static str];
    /// Names of the barrier functions.
    fn barrier_names(&self) -> &'static [&'static str];
    /// Whether a Lyapunov function was declared.
    fn has_lyapunov(&self) -> bool;

    /// Number of states $n$.
    fn n_state(&self) -> usize {
        self.state_names().len()
    }
    /// Number of inputs $m$.
    fn n_input(&self) -> usize {
        self.input_names().len()
    }
    /// Number of uncertain parameters $p$.
    fn n_param(&self) -> usize {
        self.param_names().len()
    }
    /// Number of barriers.
    fn n_barrier(&self) -> usize {
        self.barrier_names().len()
    }

    /// The declared input box; an input declared without a box gets $(-\infty, \infty)$.
    fn default_input_box(&self) -> &'static [Interval];
    /// The declared parameter box $\Theta$.
    fn default_param_box(&self) -> &'static [Interval];
    /// The declared rate box $\Theta_d$ (default $[0, 0]$: constant parameters).
    fn default_rate_box(&self) -> &'static [Interval];

    /// The drift $f(x, \theta)$, written to `out` (length $n$).
    fn f(&self, x: &[f64], theta: &[f64], out: &mut [f64]);
    /// The input matrix $g(x, \theta)$, row-major $n \times m$, written to `out`.
    fn g(&self, x: &[f64], theta: &[f64], out: &mut [f64]);

    /// The declared cost matrix $H(x)$ of the CLF-CBF QP (17) (`cost = [[...], ...]` in the declaration),
    /// written to `out` ($m \times m$, row-major); returns whether a cost was declared (the default: none, and
    /// `out` is left untouched).
    fn cost(&self, x: &[f64], out: &mut [f64]) -> bool {
        let _ = (x, out);
        false
    }

    /// $h_i(x, \theta)$.
    fn barrier(&self, i: usize, x: &[f64], theta: &[f64]) -> f64;
    /// Point values of the pieces of $\dot h_i + \alpha(h_i)$; `lg_h` has length $m$, `dh_dtheta` length $p$.
    fn barrier_point(
        &self,
        i: usize,
        x: &[f64],
        theta: &[f64],
        theta_dot: &[f64],
        lg_h: &mut [f64],
        dh_dtheta: &mut [f64],
    ) -> BarrierPoint;
    /// The method declared for barrier `i`.
    fn barrier_method(&self, i: usize) -> BarrierMethod;
    /// For a barrier declared with `method = affine`, the split (7) at `x`:
    /// $\dot h + \alpha(h) = (\phi + \rho u)^\top\theta + \psi^\top\dot\theta + \sigma + \tau u$. Writes φ (length
    /// $p$), ρ ($p \times m$, row-major: `rho[i*m + k]` multiplies $\theta_i u_k$), ψ ($p$), τ ($m$) and returns σ;
    /// `None` for other barriers.
    fn barrier_affine(
        &self,
        i: usize,
        x: &[f64],
        phi: &mut [f64],
        rho: &mut [f64],
        psi: &mut [f64],
        tau: &mut [f64],
    ) -> Option<f64>;
    /// For a Lyapunov function declared with `method = affine`, the split (15) of $\dot V + \alpha_V(V)$ at `x`:
    /// $(\phi_V + \rho_V u)^\top\theta + \sigma_V + \tau_V u$. Writes φ_V, ρ_V, τ_V and returns σ_V.
    fn lyapunov_affine(
        &self,
        x: &[f64],
        phi: &mut [f64],
        rho: &mut [f64],
        tau: &mut [f64],
    ) -> Option<f64>;
    /// The bounding declared for barrier `i` (`bound = ...`, `rate = joint | separate`).
    fn barrier_bounding(&self, i: usize) -> Bounding;
    /// Enclosures of the pieces of $\dot h_i + \alpha(h_i)$ over $\Theta \times \Theta_d$ (`boxes`) at the
    /// state `x`; `lg_h` and [`BarrierEnclosure::q`] use `bounding`, the other fields are natural enclosures.
    fn barrier_enclosure(
        &self,
        i: usize,
        x: &[f64],
        boxes: ParamBoxes<'_>,
        bounding: Bounding,
        lg_h: &mut [Interval],
        dh_dtheta: &mut [Interval],
    ) -> BarrierEnclosure;

    /// Only what the robust row (5) needs, at the lowest cost: the enclosure of
    /// $q = L_f h + \alpha(h) + \frac{\partial h}{\partial\theta}\dot\theta$ by `bounding` (returned) and of $L_g h$
    /// (written to `lg_h`) over $\Theta \times \Theta_d$ (`boxes`). Equal to the `q` and `lg_h` of
    /// [`Model::barrier_enclosure`].
    fn barrier_row(
        &self,
        i: usize,
        x: &[f64],
        boxes: ParamBoxes<'_>,
        bounding: Bounding,
        lg_h: &mut [Interval],
    ) -> Interval;

    /// The data of the joint bound of barrier `i`'s row in $u$ over $Z = \Theta \times \Theta_d$ (`boxes`) at
    /// the state `x` ([`crate::joint`]): writes `center` (length $1 + m$: the enclosures of $q$ and of each
    /// $L_g h$ entry at the centre $z^0$ of $Z$, [`crate::joint::centre`]) and `cols` (length $2p(1 + m)$,
    /// row-major by coordinate $j$ of $z = (\theta, \dot\theta)$: the enclosures of $\partial q/\partial z_j$
    /// and $\partial L_g h/\partial z_j$ over the mixed-centred box $B_j$, zero for a coordinate of zero
    /// width), and returns `true`. Returns `false` (and the slices are meaningless) when no joint bound is
    /// available: the default (a hand-written model), a barrier in which no uncertain variable is shared by two
    /// of $q, (L_g h)_1, \dots, (L_g h)_m$ (then the minimum of $q + L_g h\,u$ is the sum of the minima, and the
    /// joint bound cannot beat the row of [`Model::barrier_row`]), a barrier declared `method = affine`,
    /// a singular place of $q$ or of an $L_g h$ entry that may lie in $Z$ (the mean-value theorem needs them
    /// continuous with bounded derivatives), or a value that is not finite.
    fn barrier_joint(
        &self,
        i: usize,
        x: &[f64],
        boxes: ParamBoxes<'_>,
        center: &mut [Interval],
        cols: &mut [Interval],
    ) -> bool {
        let _ = (i, x, boxes, center, cols);
        false
    }

    /// Whether this model implements the state-box methods below ([`Model::f_box`], [`Model::g_box`],
    /// [`Model::barrier_box`], [`Model::barrier_row_box`], [`Model::barrier_affine_box`]). Every model that
    /// `rcbf_model!` generates does; a hand-written model that keeps the defaults does not, and then those
    /// methods return unbounded enclosures (valid, but they prove nothing).
    fn has_state_box(&self) -> bool {
        false
    }
    /// The region of the state space declared with `region x in [lo, hi], ...;` (one interval per state, in
    /// declaration order; the declaration must bound every state), or `None` when no region was declared. The verifier (`rcbf::verify`) works over it unless it is given another.
    fn default_region(&self) -> Option<&'static [Interval]> {
        None
    }
    /// Enclosure of the drift $f$ over the state box `x` (length $n$) and the parameter box `theta`, written to
    /// `out` (length $n$). Rigorous for every $x \in X$, $\theta \in \Theta$; the same conventions for undefined
    /// and unbounded results as the other enclosure methods.
    fn f_box(&self, x: &[Interval], theta: &[Interval], out: &mut [Interval]) {
        let _ = (x, theta);
        out.fill(Interval::ENTIRE);
    }
    /// Enclosure of the input matrix $g$ over $X \times \Theta$, row-major $n \times m$, written to `out`.
    fn g_box(&self, x: &[Interval], theta: &[Interval], out: &mut [Interval]) {
        let _ = (x, theta);
        out.fill(Interval::ENTIRE);
    }
    /// Enclosure of $h_i$ over the state box `x` and the parameter box `theta` (the natural interval extension).
    fn barrier_box(&self, i: usize, x: &[Interval], theta: &[Interval]) -> Interval {
        let _ = (i, x, theta);
        Interval::ENTIRE
    }
    /// [`Model::barrier_row`] over a state box: the enclosure of $q$ (returned) and of $L_g h$ (written to
    /// `lg_h`) for every $x \in X$, $\theta \in \Theta$, $\dot\theta \in \Theta_d$. The Jacobian-based forms are
    /// applied in $(\theta, \dot\theta)$ with $x$ an interval throughout: for each fixed $x \in X$ they are the
    /// point-state forms, and the corner, centre and Jacobian evaluations are enclosures over all $x \in X$ at
    /// once, so each bound holds for every $x$; every singular place is tested over
    /// $X \times \Theta \times \Theta_d$, so every form stays valid (the argument in full:
    /// [`crate::bounds`], "Over a state box").
    ///
    /// At a degenerate box $X = [x, x]$ the result equals [`Model::barrier_row`] at $x$ bit for bit. The natural
    /// form is monotone in $X$; the others need not be (the remainder form's least-penalty sign pattern may
    /// change on a sub-box), so a caller that subdivides $X$ may intersect a cell's enclosure with its
    /// parent's.
    fn barrier_row_box(
        &self,
        i: usize,
        x: &[Interval],
        boxes: ParamBoxes<'_>,
        bounding: Bounding,
        lg_h: &mut [Interval],
    ) -> Interval {
        let _ = (i, x, boxes, bounding);
        lg_h.fill(Interval::ENTIRE);
        Interval::ENTIRE
    }
    /// [`Model::barrier_affine`] over a state box: enclosures of φ, ρ, ψ, τ (written) and σ (returned) for every
    /// $x \in X$; `None` for a barrier not declared with `method = affine`.
    fn barrier_affine_box(
        &self,
        i: usize,
        x: &[Interval],
        phi: &mut [Interval],
        rho: &mut [Interval],
        psi: &mut [Interval],
        tau: &mut [Interval],
    ) -> Option<Interval> {
        let _ = x;
        if self.barrier_method(i) != BarrierMethod::Affine {
            return None;
        }
        for s in [phi, rho, psi, tau] {
            s.fill(Interval::ENTIRE);
        }
        Some(Interval::ENTIRE)
    }

    /// $V(x, \theta)$, if a Lyapunov function was declared.
    fn lyapunov(&self, x: &[f64], theta: &[f64]) -> Option<f64>;
    /// Point values for $V$; `lg_v` has length $m$.
    fn lyapunov_point(&self, x: &[f64], theta: &[f64], lg_v: &mut [f64]) -> Option<LyapunovPoint>;
    /// Enclosures for $V$ over $\Theta$ at the state `x`.
    fn lyapunov_enclosure(
        &self,
        x: &[f64],
        theta: &[Interval],
        lg_v: &mut [Interval],
    ) -> Option<LyapunovEnclosure>;
}
