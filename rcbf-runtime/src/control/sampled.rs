//! Robust rows that hold over the whole control period: "Safe between samples" (docs/method.md).
//!
//! A controller that is sampled every $T$ and holds its input in between needs more than the rows at the
//! sampled state $x_k$: the state moves during the period. With a period set
//! ([`ControlCore::set_sample_period`]) every barrier row is formed over a box $X_T$ that contains the state
//! for the whole period, instead of at $x_k$:
//!
//! 1. **The a-priori enclosure** ([`Sampled::enclose`]). With $F(X)$, $G(X)$ the generated enclosures of
//!    $f$, $g$ over $X \times \Theta$ ([`Model::f_box`], [`Model::g_box`]) and $B$ a box of inputs, a box $X$
//!    with
//!    $$Y = x_k + [0, T]\,\bigl(F(X) + G(X)\,B\bigr) \subset \operatorname{int} X$$
//!    contains $x(t)$ for all $t \in [t_k, t_k + T]$, for every held $u \in B$ and every $\theta(t) \in
//!    \Theta$; so does $Y$ itself (the lemma in docs/method.md). $X$ is found by starting at the point $x_k$
//!    and inflating the hull of the candidate and its image by a tenth of its width (and a few ulps) at most
//!    [`MAX_INFLATIONS`] times; then $X_T = Y$, narrowed [`REFINEMENTS`] times by
//!    $Y \leftarrow Y \cap (x_k + [0, T]\,(F(Y) + G(Y)\,B))$, which keeps the inclusion (every $x(t)$ lies
//!    in $Y$, so in its image). No such $X$ within the budget, or an enclosure that is not finite:
//!    [`FilterError::SamplePeriodEnclosure`], naming the states that did not close.
//! 2. **rCBF-MM rows** from [`Model::barrier_row_box`] over $X_T \times \Theta \times \Theta_d$: the same
//!    $[q]$ and $[L_g h]$ as at a point, now valid for every $x \in X_T$; the row is built as at a point.
//! 3. **rCBF-L rows** ([`Sampled::affine_row`]) from the split over the box ([`Model::barrier_affine_box`]):
//!    each coefficient is an interval, and the row keeps the form (8) with the midpoints
//!    $\phi_c, \rho_c, \psi_c, \tau_c$ of the intervals as its coefficients (so the QP still takes the polytopes
//!    $\Theta$, $\Theta_d$ exactly) and, as its constant, a rigorous lower bound of everything else:
//!    $$\sigma' = \inf\Bigl(\textstyle\sum_i \bigl([\phi_i] - \phi_{c,i} + \sum_k ([\rho_{ik}] - \rho_{c,ik})
//!    U_k\bigr)\Theta_i + \sum_i ([\psi_i] - \psi_{c,i})\,\Theta_{d,i} + [\sigma] + \sum_k ([\tau_k] - \tau_{c,k})
//!    U_k\Bigr)$$
//!    in outward-rounded interval arithmetic over the boxes of $\Theta$, $\Theta_d$ and $\mathcal U$. For
//!    every $x \in X_T$, $\theta \in \Theta$, $\dot\theta \in \Theta_d$, $u \in \mathcal U$ the true value
//!    $(\phi(x) + \rho(x) u)^\top\theta + \psi(x)^\top\dot\theta + \sigma(x) + \tau(x) u$ is the centred row's
//!    value plus the terms in the bracket, each of which lies in its interval factor; so it is at least the
//!    centred row with $\sigma'$, and an input meeting that row meets the true one over the whole period. The
//!    row stays exact in $\theta$ (the LP duality of (8) is untouched); the price is that the spread of the
//!    coefficients over $X_T$ is paid at the worst $\theta$, $u$ of the boxes, a margin of order $T$. Using
//!    the MM box row for L barriers instead would have changed the QP's layout whenever the period is switched
//!    and lost the polytopes; the centred row keeps both.
//! 4. **The CLF row** stays at $x_k$: it is relaxed by $\delta$ and carries no guarantee between samples
//!    either way; the guarantee is about safety.
//! 5. **The input box $B$** ([`ControlCore::sampled_step`]). With $B$ the whole input box the enclosure
//!    covers the fastest motion any input allows, even one the row then forbids, and a barrier with
//!    $\alpha T > 1$ becomes infeasible at its boundary. So the step narrows $B$ to its answer: the rows at
//!    $x_k$ give a guess $g$; $B$ = $g$ padded by 0.1 % of the input box; the rows over $X_T(B)$ are solved,
//!    and an answer outside $B$ extends $B$ toward it (that side only), at most [`NARROWINGS`] times. An answer
//!    is **accepted only if it lies in the $B$ its rows were built for** (the lemma's hypothesis). Then up to
//!    [`BISECTIONS`] rounds try the box spanned by the accepted answer $a$ and $a + s(g - a)$ for smaller $s$
//!    (a $B$ grown up to $g$ keeps the enclosure wide), keeping the best accepted round (restored when the
//!    last one was not). Without an accepted $B$ the last round uses the whole input box, whose answer is
//!    always acceptable. Infeasible rows in any round are an infeasible step: the fallback and the conflict,
//!    unchanged. [`ControlCore::assemble`] alone (the public `assemble` of the controller and the filter)
//!    forms the rows for the whole input box.
//!
//! A model without state-box enclosures ([`Model::has_state_box`] false: hand-written) cannot have a period
//! ([`FilterError::NoStateBox`]): its box methods would return unbounded enclosures and every row would fail,
//! and a silent fallback to the point rows would be unsound.
//!
//! **What it guarantees** (the theorem, with its proof, in docs/method.md, "Safe between samples"): if
//! $h(x_k, \theta(t_k)) \ge 0$, the true $\theta(t)$ stays in $\Theta$ with $\dot\theta(t) \in \Theta_d$, the input
//! is held over $[t_k, t_k + T]$ and meets every tightened row (the step was solved, not a fallback), then $h(x(t), \theta(t)) \ge 0$ on the whole period; by
//! induction over periods, as long as every step is solved. Feasibility of the tightened rows is not implied
//! by `rcbf verify` proving the point rows valid: that proof is about the row at a state, this row is over a
//! box around it.
//!
//! **No allocation per step**: the work space is allocated when the period is set.

use super::{ControlCore, ControlStatus};
use crate::error::FilterError;
use crate::model::Model;
use crate::qp::AffineRow;
use rcbf_interval::Interval;

/// The number of inflations of the candidate box before the enclosure over the period is declared not found.
pub(super) const MAX_INFLATIONS: usize = 30;
/// The number of narrowing passes once an enclosure is found.
pub(super) const REFINEMENTS: usize = 2;
/// The number of rounds with a narrowed input box before the whole input box is used.
pub(super) const NARROWINGS: usize = 4;
/// The number of bisection rounds that try to make an accepted answer less conservative.
pub(super) const BISECTIONS: usize = 3;
/// The relative inflation of the candidate box per pass.
const INFLATE: f64 = 0.1;

/// The sample period and the work space of the rows over it, allocated when the period is set.
#[derive(Clone, Debug)]
pub(super) struct Sampled {
    /// The period $T$ (finite, positive).
    pub(super) period: f64,
    /// The enclosure $X_T$ of the states over the period (length $n$), valid after [`Sampled::enclose`].
    pub(super) x_box: Vec<Interval>,
    /// Whether `x_box` is the enclosure of the last assembled state.
    valid: bool,
    /// The box $B$ of inputs the enclosure is for (length $m$): the input set's box, or a sub-box that the
    /// step's answer must lie in (the control step's narrowing).
    pub(super) ubox: Vec<Interval>,
    /// The guess of the step (the answer of the rows at the sampled state), the best accepted answer and its
    /// input box (length $m$ each).
    guess: Vec<f64>,
    ok_u: Vec<f64>,
    ok_box: Vec<Interval>,
    /// The candidate box of the inflation.
    cand: Vec<Interval>,
    /// $F(X)$ ($n$) and $G(X)$ ($n \times m$).
    fx: Vec<Interval>,
    gx: Vec<Interval>,
    /// The split over $X_T$: φ ($p$), ρ ($p \times m$), ψ ($p$), τ ($m$).
    phi: Vec<Interval>,
    rho: Vec<Interval>,
    psi: Vec<Interval>,
    tau: Vec<Interval>,
}

impl Sampled {
    fn new(period: f64, n: usize, m: usize, p: usize) -> Sampled {
        Sampled {
            period,
            x_box: vec![Interval::ZERO; n],
            valid: false,
            ubox: vec![Interval::ZERO; m],
            guess: vec![0.0; m],
            ok_u: vec![0.0; m],
            ok_box: vec![Interval::ZERO; m],
            cand: vec![Interval::ZERO; n],
            fx: vec![Interval::ZERO; n],
            gx: vec![Interval::ZERO; n * m],
            phi: vec![Interval::ZERO; p],
            rho: vec![Interval::ZERO; p * m],
            psi: vec![Interval::ZERO; p],
            tau: vec![Interval::ZERO; m],
        }
    }

    /// `ubox` = the input `u` padded by 0.1 % of the width of `whole` each side, within `whole`.
    fn around(&mut self, u: &[f64], whole: &[Interval]) {
        for ((b, w), &uk) in self.ubox.iter_mut().zip(whole).zip(u) {
            let pad = 1e-3 * w.width();
            *b = Interval::new((uk - pad).max(w.lo).min(uk), (uk + pad).min(w.hi).max(uk));
        }
    }

    /// `ubox` = the hull of the accepted answer `ok_u` and `ok_u + s (guess - ok_u)`, padded as in
    /// [`Sampled::around`], within `whole`.
    fn spanned(&mut self, s: f64, whole: &[Interval]) {
        for (k, (b, w)) in self.ubox.iter_mut().zip(whole).enumerate() {
            let (a, g) = (self.ok_u[k], self.guess[k]);
            let e = (a + s * (g - a)).clamp(w.lo, w.hi);
            let pad = 1e-3 * w.width();
            let (lo, hi) = (a.min(e), a.max(e));
            *b = Interval::new((lo - pad).max(w.lo).min(lo), (hi + pad).min(w.hi).max(hi));
        }
    }

    /// The input box of the next round: `ubox` extended toward the answer `u` that fell outside it, past `u`
    /// by 2 % of the distance and 0.1 % of the width of the input set's box `whole`, within `whole`. Only the
    /// side where `u` fell moves: widening the other side would enlarge the enclosure where the answer does not
    /// need it, and tighten the rows for nothing.
    fn extend(&mut self, u: &[f64], whole: &[Interval]) {
        for ((b, w), &uk) in self.ubox.iter_mut().zip(whole).zip(u) {
            let pad = |d: f64| 0.02 * d + 1e-3 * w.width();
            if uk < b.lo {
                b.lo = (uk - pad(b.lo - uk)).max(w.lo).min(uk);
            }
            if uk > b.hi {
                b.hi = (uk + pad(uk - b.hi)).min(w.hi).max(uk);
            }
        }
    }

    /// `out` = $x + [0, T]\,(F(X) + G(X)\,U)$ for the box `xb` (`fx`, `gx` are work space); whether every
    /// component is finite.
    fn image<M: Model>(
        model: &M,
        x: &[f64],
        xb: &[Interval],
        period: Interval,
        sets: (&[Interval], &[Interval]),
        work: (&mut [Interval], &mut [Interval]),
        out: &mut [Interval],
    ) -> bool {
        let (theta, ubox) = sets;
        let (fx, gx) = work;
        let m = ubox.len();
        model.f_box(xb, theta, fx);
        model.g_box(xb, theta, gx);
        let mut finite = true;
        for (i, o) in out.iter_mut().enumerate() {
            let mut d = fx[i];
            for (g, u) in gx[i * m..(i + 1) * m].iter().zip(ubox) {
                d = d + *g * *u;
            }
            *o = Interval::point(x[i]) + period * d;
            finite &= o.is_finite();
        }
        finite
    }

    /// The enclosure $X_T$ of the states over the period from the measured `x` (into `self.x_box`), for every
    /// input in the box `self.ubox` and every parameter in the box `theta` (module documentation, step 1).
    pub(super) fn enclose<M: Model>(
        &mut self,
        model: &M,
        x: &[f64],
        theta: &[Interval],
    ) -> Result<(), FilterError> {
        let ubox = self.ubox.as_slice();
        self.valid = false;
        let period = Interval::new(0.0, self.period);
        for (c, &xi) in self.cand.iter_mut().zip(x) {
            *c = Interval::point(xi);
        }
        let mut closed = false;
        for _ in 0..=MAX_INFLATIONS {
            let finite = Self::image(
                model,
                x,
                &self.cand,
                period,
                (theta, ubox),
                (&mut self.fx, &mut self.gx),
                &mut self.x_box,
            );
            if !finite {
                break;
            }
            if self
                .x_box
                .iter()
                .zip(&self.cand)
                .all(|(y, c)| c.lo < y.lo && y.hi < c.hi)
            {
                closed = true;
                break;
            }
            // The next candidate: the hull of the candidate and its image, inflated by a tenth of its width
            // and by a few ulps of its magnitude (so that a component whose derivative encloses 0 only, or a
            // point, still gets an interior).
            for (c, y) in self.cand.iter_mut().zip(&self.x_box) {
                let hull = c.hull(*y);
                let r =
                    INFLATE * hull.width() + 4.0 * f64::EPSILON * hull.mag() + f64::MIN_POSITIVE;
                *c = hull + Interval::new(-r, r);
            }
        }
        if !closed {
            return Err(self.not_closed(model));
        }
        // X_T = Y contains every x(t); narrowing keeps that (each x(t) is in the image of Y too).
        for _ in 0..REFINEMENTS {
            self.cand.copy_from_slice(&self.x_box);
            let finite = Self::image(
                model,
                x,
                &self.cand,
                period,
                (theta, ubox),
                (&mut self.fx, &mut self.gx),
                &mut self.x_box,
            );
            for (y, c) in self.x_box.iter_mut().zip(&self.cand) {
                // An empty or undefined intersection cannot happen for a sound enclosure; keep the previous
                // box then, which is still valid.
                *y = match y.intersect(*c) {
                    Some(v) if finite && !v.is_nan() => v,
                    _ => *c,
                };
            }
        }
        self.valid = true;
        Ok(())
    }

    /// The error of an enclosure that did not close: the states whose image left the candidate or was not
    /// finite, with the last image (error path only: it allocates).
    fn not_closed<M: Model>(&self, model: &M) -> FilterError {
        let names = model.state_names();
        let states = self
            .x_box
            .iter()
            .zip(&self.cand)
            .enumerate()
            .filter(|(_, (y, c))| !(y.is_finite() && c.lo < y.lo && y.hi < c.hi))
            .map(|(i, (y, _))| format!("`{}` in [{}, {}]", names[i], y.lo, y.hi))
            .collect();
        FilterError::SamplePeriodEnclosure {
            period: self.period,
            states,
        }
    }

    /// The rCBF-L row of barrier `i` over $X_T$ (after [`Sampled::enclose`]) written to `row`: the midpoints of
    /// the split's intervals as coefficients and the rigorous lower bound $\sigma'$ of the rest as its constant
    /// (module documentation, step 3). `None` when the split over the box is not finite.
    pub(super) fn affine_row<M: Model>(
        &mut self,
        model: &M,
        i: usize,
        boxes: (&[Interval], &[Interval]),
        row: &mut AffineRow,
    ) -> Option<()> {
        let (theta, rate) = boxes;
        let ubox = self.ubox.as_slice();
        let m = ubox.len();
        let sigma = model.barrier_affine_box(
            i,
            &self.x_box,
            &mut self.phi,
            &mut self.rho,
            &mut self.psi,
            &mut self.tau,
        )?;
        let all = [&self.phi, &self.rho, &self.psi, &self.tau];
        if !(sigma.is_finite() && all.iter().all(|v| v.iter().all(|c| c.is_finite()))) {
            return None;
        }
        // Each coefficient becomes its midpoint c, and the rest, [a] - c, goes into the constant.
        let centre = |a: Interval, c: &mut f64| {
            *c = a.mid();
            a - Interval::point(*c)
        };
        let mut rest = sigma;
        for (k, (&t, u)) in self.tau.iter().zip(ubox).enumerate() {
            rest = rest + centre(t, &mut row.tau[k]) * *u;
        }
        for ip in 0..theta.len() {
            let mut c = centre(self.phi[ip], &mut row.phi[ip]);
            for (k, u) in ubox.iter().enumerate() {
                c = c + centre(self.rho[ip * m + k], &mut row.rho[ip * m + k]) * *u;
            }
            rest = rest + c * theta[ip] + centre(self.psi[ip], &mut row.psi[ip]) * rate[ip];
        }
        row.sigma = rest.lo;
        row.sigma.is_finite().then_some(())
    }
}

impl<M: Model> ControlCore<M> {
    /// One control step with a sample period (after the cost): the rows over the period for a box $B$ of
    /// inputs that the answer must lie in (module documentation, "The input box of the enclosure").
    pub(super) fn sampled_step(
        &mut self,
        x: &[f64],
        reference: &[f64],
        u_out: &mut [f64],
    ) -> Result<ControlStatus, FilterError> {
        // The guess: the answer of the rows at x (no guarantee of its own; only where to look).
        self.assemble_rows(x, false)?;
        let guessed = self.solve_rows(reference, u_out)?;
        self.status = None;
        let Some(s) = self.sampled.as_mut() else {
            // Not reached (the step calls this only with a period); the rows at x are then the step's.
            return self.finish_point_step(x, reference, u_out);
        };
        if !guessed {
            return self.whole_round(x, reference, u_out);
        }
        s.guess.copy_from_slice(u_out);
        s.around(u_out, self.sets.input_box());
        // Grow B toward the answer until the answer lies in it.
        let mut accepted = false;
        for _ in 0..NARROWINGS {
            match self.round(x, reference, u_out)? {
                None => return self.infeasible_step(reference, u_out),
                Some(true) => {
                    accepted = true;
                    break;
                }
                Some(false) => {
                    if let Some(s) = self.sampled.as_mut() {
                        s.extend(u_out, self.sets.input_box());
                    }
                }
            }
        }
        if !accepted {
            return self.whole_round(x, reference, u_out);
        }
        // An accepted answer a is sound but may be conservative: B reached up to the guess g, whose enclosure
        // is wide. Bisect on the box spanned by a and a + s (g - a): the smallest s whose answer lies in its box.
        let Some(s) = self.sampled.as_mut() else {
            return Ok(ControlStatus::Solved);
        };
        s.ok_u.copy_from_slice(u_out);
        s.ok_box.copy_from_slice(&s.ubox);
        let whole = self.sets.input_box();
        let moved = s
            .guess
            .iter()
            .zip(u_out.iter())
            .zip(whole)
            .any(|((g, a), w)| (g - a).abs() > 1e-3 * w.width());
        if !moved {
            self.status = Some(ControlStatus::Solved);
            return Ok(ControlStatus::Solved);
        }
        let (mut lo, mut hi, mut last_ok) = (0.0, 1.0, true);
        for _ in 0..BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if let Some(s) = self.sampled.as_mut() {
                s.spanned(mid, self.sets.input_box());
            }
            last_ok = self.round(x, reference, u_out)? == Some(true);
            if last_ok {
                hi = mid;
                if let Some(s) = self.sampled.as_mut() {
                    s.ok_u.copy_from_slice(u_out);
                    s.ok_box.copy_from_slice(&s.ubox);
                }
            } else {
                lo = mid;
            }
        }
        if last_ok {
            return Ok(ControlStatus::Solved);
        }
        // Back to the best accepted box (the same rows, the same answer).
        if let Some(s) = self.sampled.as_mut() {
            s.ubox.copy_from_slice(&s.ok_box);
        }
        match self.round(x, reference, u_out)? {
            Some(true) => Ok(ControlStatus::Solved),
            _ => self.whole_round(x, reference, u_out),
        }
    }

    /// One round: the rows over the enclosure for the input box `sampled.ubox`, solved. `None` when they are
    /// infeasible, else whether the answer lies in the box (only then is it sound). The status is recorded
    /// only for an answer in the box.
    fn round(
        &mut self,
        x: &[f64],
        reference: &[f64],
        u_out: &mut [f64],
    ) -> Result<Option<bool>, FilterError> {
        self.assemble_rows(x, true)?;
        if !self.solve_rows(reference, u_out)? {
            return Ok(None);
        }
        let inside = self
            .sampled
            .as_ref()
            .is_some_and(|s| s.ubox.iter().zip(u_out.iter()).all(|(b, &u)| b.contains(u)));
        if !inside {
            self.status = None;
        }
        Ok(Some(inside))
    }

    /// The round with the whole input box: its answer is always in it, or the rows are infeasible.
    fn whole_round(
        &mut self,
        x: &[f64],
        reference: &[f64],
        u_out: &mut [f64],
    ) -> Result<ControlStatus, FilterError> {
        self.assemble_rows_whole(x)?;
        if self.solve_rows(reference, u_out)? {
            Ok(ControlStatus::Solved)
        } else {
            self.infeasible_step(reference, u_out)
        }
    }

    /// The step on the rows at `x` (without a period).
    fn finish_point_step(
        &mut self,
        x: &[f64],
        reference: &[f64],
        u_out: &mut [f64],
    ) -> Result<ControlStatus, FilterError> {
        self.assemble_rows(x, false)?;
        if self.solve_rows(reference, u_out)? {
            Ok(ControlStatus::Solved)
        } else {
            self.infeasible_step(reference, u_out)
        }
    }

    /// Make every barrier row hold over the whole period $T$ during which the input is held (`Some(T)`, in the
    /// time unit of the model), or only at the sampled state (`None`, the default). See "Safe between samples"
    /// in the documentation of [`crate::control`]: the rows are formed over an a-priori enclosure of the
    /// states over the period, for every input of the input set's box and every parameter of $\Theta$.
    ///
    /// The period must match the period at which the controller is really called and its input held (for the
    /// simulator, [`SimConfig::control_period`](crate::sim::SimConfig::control_period)); a longer real period
    /// voids the guarantee.
    ///
    /// Errors: [`FilterError::InvalidSamplePeriod`] for a period that is not finite and positive,
    /// [`FilterError::NoStateBox`] for a model without state-box enclosures. On an error the period is left
    /// unchanged.
    pub fn set_sample_period(&mut self, period: Option<f64>) -> Result<(), FilterError> {
        let Some(t) = period else {
            self.sampled = None;
            return Ok(());
        };
        if !(t.is_finite() && t > 0.0) {
            return Err(FilterError::InvalidSamplePeriod { period: t });
        }
        if !self.model.has_state_box() {
            return Err(FilterError::NoStateBox {
                model: self.model.name(),
            });
        }
        let (n, m, p) = (
            self.model.n_state(),
            self.model.n_input(),
            self.model.n_param(),
        );
        self.sampled = Some(Sampled::new(t, n, m, p));
        Ok(())
    }

    /// The sample period over which the rows hold (`None`: at the sampled state only, the default).
    pub fn sample_period(&self) -> Option<f64> {
        self.sampled.as_ref().map(|s| s.period)
    }

    /// The enclosure $X_T$ of the states over the period, from the last assembled state (`None` without a
    /// period, or before the first step with one).
    pub fn period_state_box(&self) -> Option<&[Interval]> {
        self.sampled
            .as_ref()
            .filter(|s| s.valid)
            .map(|s| s.x_box.as_slice())
    }
}
