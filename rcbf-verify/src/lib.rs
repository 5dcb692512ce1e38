//! Verification before deployment: where a declared barrier is a robust control barrier function under the
//! input bounds, and where it is not.
//!
//! A filter built from a barrier $h$ imposes, at every state $x$, the robust row of $h$ (rCBF-MM (5) or
//! rCBF-L (8) of the paper) and needs some $u \in \mathcal U$ that meets it. Whether one exists is a property of
//! the model, $\mathcal U$, $\Theta$ and $\Theta_d$, not of a run: [`verify`] decides it by branch and bound over
//! a region of the state space, cell by cell, with the outward-rounded enclosures over state boxes that
//! `rcbf_model!` generates ([`Model::barrier_box`], [`Model::barrier_row_box`], [`Model::barrier_affine_box`]).
//!
//! ```no_run
//! use rcbf_interval::Interval;
//! use rcbf_models::AccKnownMass;
//! use rcbf_verify::{verify, Config};
//!
//! let region = [Interval::new(0.0, 35.0), Interval::new(0.0, 100.0)];
//! let report = verify(&AccKnownMass::default(), &Config::new().region(&region).max_depth(18))?;
//! println!("{report}");
//! assert_eq!(report.exit_code(), 1, "the known-mass ACC fails at high speed close to the lead");
//! # Ok::<(), rcbf_verify::VerifyError>(())
//! ```
//!
//! # The method
//!
//! The region is cut into boxes (cells), each bisected at its midpoint along its widest coordinate relative
//! to the region's width (among the coordinates that an open barrier depends on, see below). The halves of a
//! cell cover it exactly, and a cell at depth $d$ has volume $2^{-d}$ of the region's. For each cell $X$ and
//! each barrier $i$:
//!
//! 1. **Band test.** With $\[H\] \ni h_i(x, \theta)$ over $X \times \Theta$ ([`Model::barrier_box`]): if
//!    $\underline H > \varepsilon_i$ (not for the safe set) or $\overline H < 0$, no state of $X$ is in the band
//!    $B_i = \{x : 0 \le h_i(x, \theta) \le \varepsilon_i \text{ for some } \theta \in \Theta\}$, and the cell is
//!    *excluded* for barrier $i$.
//! 2. **Proof.** Some fixed $u \in \mathcal U$ such that a rigorous lower bound of $\dot h_i + \alpha(h_i) = q +
//!    L_g h\,u$ over $X \times \Theta \times \Theta_d$ at $u$ is $\ge 0$. For **MM** barriers, with $\[q\]$, $\[G\]$
//!    from [`Model::barrier_row_box`] (the barrier's [`Bounding`](rcbf_runtime::Bounding)), the bound is
//!    $\underline q + \sum_k \min(\underline{G_k} u_k, \overline{G_k} u_k)$ evaluated in lower-rounded
//!    arithmetic, and the best $u$ over a box $\mathcal U$ is found in closed form: the maximum separates per
//!    input, and each summand is concave and piecewise linear in $u_k$, so it is largest at $\underline u_k$,
//!    $\overline u_k$ or $0$ (when $0 \in \mathcal U_k$). For **L** barriers, with the split's pieces over $X$
//!    ([`Model::barrier_affine_box`]), the bound is the lower end of the interval value of
//!    $\sum_i ([\phi_i] + \sum_k [\rho_{ik}] u_k)\,\Theta_i + \sum_i [\psi_i]\,\Theta_{d,i} + [\sigma] + [\tau] u$
//!    over the **boxes** $\Theta$, $\Theta_d$; the candidates are the best input of the row's MM relaxation, the
//!    corners of $\mathcal U$ and the best input at the cell's centre. A filter that uses polytopes
//!    $\Theta$, $\Theta_d$ is verified over their boxes ([`Config::param_box`]): sound, because the polytopes
//!    lie in the boxes, but possibly more conservative. An enclosure that is not finite on the cell (a pole, an
//!    undefined operation) proves nothing there: the cell is split, and stays undecided at the depth limit.
//! 3. **Joint proof**, where two bands or more meet the cell: one $u \in \mathcal U$ that meets every such
//!    barrier's row on the whole cell. The candidates are the inputs that proved single barriers, the answer of
//!    the runtime's max-margin LP ([`rcbf_runtime::RobustQp::solve_max_margin`]) over the cell's rows (MM
//!    forms, `RobustRow { g_lo, g_hi, rhs: -q.lo }`), and the max-margin input at the cell's centre. The
//!    candidates' arithmetic is plain `f64`; each is checked rigorously as in 2, for every barrier.
//! 4. **Refutation**, at the centre and [`Config::samples`] deterministic pseudo-random points of the cell (not
//!    its corners, which neighbouring cells share): a state $x$ of the band (decided from point values of $h$
//!    at the vertices and the centre of $\Theta$, see `refute.rs` in the source) where the robust
//!    margin as the filter computes it is negative. MM: the row of [`Model::barrier_row`] at $x$, margin
//!    $\underline q + \max_{u} \min_G G u$, counted when an upward-rounded upper bound of it is below 0 (no
//!    tolerance). L: the maximum over $u \in \mathcal U$ of the exact minimum of the L row over the boxes,
//!    counted below $-10^{-9}$ times the magnitude of its terms. Jointly: the max-margin LP over the rows of every
//!    band that contains $x$ gives a normalised margin $t$ below $10^{-6}(4m+1) + 10^{-9}$ (the LP's
//!    regularisation moves $t$ by up to half of that) and, re-checked, some row's value at its input below 0.
//!    The worst parameter of each reported counterexample is the point of $\Theta \times \Theta_d$, among its
//!    vertices, its centre and 16 fixed interior points, with the smallest true point value $q + L_g h\,u^*$ at
//!    the best input.
//! 5. **Classification.** A cell proven for every barrier whose band it meets, and jointly, is done. A cell with
//!    a counterexample is *refuted* and, like an undecided one, split again up to the depth limit, so that the
//!    refuted volume converges to the part of the band where the condition fails while the rest of it gets
//!    proven. At the depth limit (or when the cell budget or the time limit runs out) the open cells are
//!    *undecided*. A proof or exclusion is inherited by the halves of a cell; a counterexample is not.
//!
//! **Splitting.** A coordinate that no open barrier's enclosures depend on is never split (the dependence is
//! found once at the start by collapsing each coordinate to a point, see `cell.rs`): the shoulder's joints each
//! depend on two of its six states. This orders the splits only; no proof depends on it.
//!
//! **Determinism.** The classification of a cell depends only on the cell, the model and the configuration;
//! the cells of each depth are evaluated in parallel (rayon) and collected in their fixed order, so for a given
//! configuration the leaves, classes and counterexamples are the same whatever the thread count. A time limit,
//! when reached, is the exception.
//!
//! **The report** ([`Report`]) gives per barrier and jointly the proven, refuted and undecided fractions of
//! the volume of the leaf cells that meet the band ([`Fractions`] says exactly what the denominator is), the
//! worst counterexamples, the cell counts and the time; [`Report::exit_code`] (0 every band proven, 1 a
//! counterexample, 2 undecided cells and no counterexample), [`Report::to_json`], and with the feature `plot`
//! a picture of a 2-D slice (`Report::plot_slice`).
//!
//! # What "proven" means
//!
//! **Claim.** If every cell of the band $B_i$ within the region is proven, then at every $x \in B_i$ some
//! $u \in \mathcal U$ meets barrier $i$'s robust row, for every $\theta \in \Theta$, $\dot\theta \in \Theta_d$.
//!
//! *Proof.* Let $x \in B_i$ lie in the proven cell $X$ with input $u$. The enclosures over $X$ contain the true
//! values at $x$ for every $\theta, \dot\theta$, and the bound of step 2 is a lower bound of $q(x, \theta,
//! \dot\theta) + L_g h(x, \theta)\,u$ computed with outward rounding, so $\dot h + \alpha(h) \ge 0$ at $x$ under
//! $u$ for every $\theta, \dot\theta$. The filter's own row at $x$ uses enclosures over the single state $x$;
//! the state-box enclosures extend them (the same expressions with $x$ an interval, and interval arithmetic is
//! inclusion-monotone), so they contain the point ones and $u$ meets the filter's row too: its QP is feasible
//! at $x$. (The soundness tests check this at $10^5$ random states per model.) $\square$
//!
//! **Invariance.** Suppose moreover that
//! * the input is applied continuously, $u(t)$ meeting the robust row at $x(t)$ (not held over a sampling
//!   period: the sampled-data gap is a separate question);
//! * the true parameter satisfies $\theta^*(t) \in \Theta$ and $\dot\theta^*(t) \in \Theta_d$ at all times;
//! * $h$ is continuously differentiable, the closed loop has unique solutions (locally Lipschitz) and $\alpha$
//!   is a locally Lipschitz extended class-$\mathcal K$ function;
//! * the trajectory stays in the region;
//! * with several barriers, the joint property is proven wherever the bands meet, and at each state the
//!   controller meets the rows of the barriers whose bands contain it.
//!
//! Then a trajectory that starts with $h(x(0), \theta^*(0)) > 0$ keeps $h(x(t), \theta^*(t)) > 0$.
//!
//! *Proof.* $\eta(t) = h(x(t), \theta^*(t))$ is continuously differentiable. Suppose $\eta(t_1) \le 0$ for some
//! $t_1 > 0$, and let $\tau$ be the first time with $\eta(\tau) = 0$, so $\eta > 0$ on $[0, \tau)$. Let $s$ be
//! the last time in $[0, \tau]$ with $\eta(s) \ge \varepsilon$, or $s = 0$ if there is none; then
//! $\eta(s) = \min(\varepsilon, \eta(0)) > 0$ and $0 \le \eta \le \varepsilon$ on $[s, \tau]$. There
//! $x(t) \in B_i$ (with $\theta = \theta^*(t) \in \Theta$), the applied input meets the robust row, and so
//! $\dot\eta \ge -\alpha(\eta)$. By the comparison lemma $\eta \ge y$ on $[s, \tau]$, where
//! $\dot y = -\alpha(y)$, $y(s) = \eta(s) > 0$; since $\alpha$ is locally Lipschitz with $\alpha(0) = 0$, $y$
//! never reaches 0 in finite time, so $\eta(\tau) \ge y(\tau) > 0$, a contradiction. $\square$
//!
//! Any $\varepsilon > 0$ does: the band is the cheapest property that keeps the safe set invariant, and its
//! thickness matters only for the sampled loop. [`Config::safe_set`] verifies the whole safe set instead; with
//! several barriers that is also what makes the filter's QP (which imposes every barrier's row everywhere)
//! feasible wherever all the safe sets meet.
//!
//! **What it does not imply.** Nothing about the CLF row (convergence, the relaxation $\delta$); nothing about
//! a digital loop that holds the input over a sampling period (the continuous-time property is necessary, not
//! sufficient); nothing outside the region (a trajectory may leave it); nothing about a model that is wrong
//! (the true $\theta^*$ or $\dot\theta^*$ outside $\Theta$, $\Theta_d$, unmodelled dynamics); nothing, with
//! several barriers verified on their bands only, about states where a barrier far from its boundary
//! ($h > \varepsilon$) has an infeasible row that the filter still imposes. A barrier with a discontinuous $h$
//! (the shoulder's `sign(w)`) breaks the invariance argument even where every cell is proven.
#![warn(missing_docs)]

mod cell;
mod config;
mod error;
#[cfg(feature = "plot")]
mod plot;
mod prove;
mod refute;
mod report;
mod sample;
mod search;
mod workspace;

pub use cell::{JointStatus, Leaf, Status};
pub use config::{
    Config, Progress, DEFAULT_BAND_SHARE, DEFAULT_MAX_CELLS, DEFAULT_SAMPLES, DEFAULT_WORST,
    DEPTH_PER_STATE, MAX_DEFAULT_DEPTH,
};
pub use error::VerifyError;
#[cfg(feature = "plot")]
pub use plot::{PlotError, SliceOptions};
pub use report::{BarrierReport, Counterexample, Fractions, JointReport, Report, Stop};
pub use search::verify;

#[cfg(doc)]
use rcbf_runtime::Model;
