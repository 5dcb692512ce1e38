//! The joint rCBF-MM row: the row bounded jointly with the input, by cutting planes, over a subdivided
//! parameter box ([`ControlCore::set_joint`], off by default).
//!
//! The bound and its proof are in [`crate::joint`]. How a step uses it:
//!
//! 1. the step solves the QP with today's rows (the separate rCBF-MM row (5) of each barrier) first. If no row
//!    of a barrier with the joint row switched on is active at the answer, that answer is optimal over any set
//!    that contains today's, so it stands (a free state costs nothing more);
//! 2. otherwise (an active row, or no feasible input), the barriers with the joint row on get their joint data
//!    at x: the cover of $Z = \Theta \times \Theta_d$ by at most `cells` boxes (bisection: the cell whose
//!    remainder terms $|[\partial_j F]|\,|Z_j - z^0_j|$, bounded over the input box, sum highest is split at
//!    the midpoint of the coordinate with the largest term; so the cover depends on x and the sets only, and
//!    [`ControlCore::row_margin`] certifies with the same cover as the step), and on each cell $q$, $L_g h$
//!    at the centre and the mixed-centred columns of their Jacobian;
//! 3. a second QP, with the same rows except that each such barrier's row is replaced by cuts, is solved for
//!    at most `rounds` rounds: at the candidate $u^*$ (the reference first, then each answer) a barrier whose
//!    certified margin $\max(\text{separate}(u^*), \min_{cells} L_c(u^*))$ is negative gets one row: today's
//!    row itself if that is the better of the two at $u^*$ (once), else the affine piece of the worst cell's
//!    joint bound that is active at $u^*$ ([`crate::joint::cut`]). Each added row is violated at $u^*$ and
//!    is satisfied by every input that its own bound admits;
//! 4. an answer is accepted only when every such barrier's certified margin at it is $\ge 0$ (to the
//!    tolerance with which every answer of the QP is checked, [`crate::qp::VERIFY_TOL`] relative to the size of
//!    the terms). Of the two answers (step 1 when it was feasible, step 3 when it was accepted) the one with the
//!    lower cost is the step's; when the rounds run out without an accepted answer, the step is step 1's (or its
//!    fallback, as without the joint row).
//!
//! So the admitted set of a barrier, $\{u : \max(\text{separate}(u), \min_c L_c(u)) \ge 0\}$, always contains
//! today's, the step never does worse than today's step (a lower or equal cost, and a fallback only where today's
//! also falls back), and the answer is certified. The answer of step 3 is optimal over the polyhedron of its cuts,
//! which is not the whole admitted set (the union of two convex sets is not convex, and cuts from different
//! bounds intersect): it may cost a little more than the best admitted input. Decisions the paper leaves open:
//! the number of rounds and cells (measured, docs/method.md, "The joint row"); the reference as the first
//! candidate (the answer of the unconstrained problem, where the cuts that matter for a binding row are).
//!
//! The joint data are formed at the sampled state only: with a sample period
//! ([`ControlCore::set_sample_period`]) the step uses today's rows over the period and no joint row.

use super::ControlCore;
use crate::dimension::DimensionError;
use crate::error::FilterError;
use crate::joint::{cut, enclosure, offset};
use crate::model::{BarrierMethod, Model, ParamBoxes};
use crate::qp::{zero_mm_row, RobustQp, RobustRow, Rows, VERIFY_TOL};
use rcbf_interval::Interval;

/// How a barrier's row is bounded jointly with the input ([`ControlCore::set_joint`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct JointRow {
    /// The most QP solves of the cutting-plane loop per step (0: the joint row is off).
    pub rounds: usize,
    /// The most cells of the cover of $\Theta \times \Theta_d$ (1: the whole box), at most
    /// [`JointRow::MAX_CELLS`].
    pub cells: usize,
}

impl JointRow {
    /// The joint row switched off (the default): today's rCBF-MM row only.
    pub const OFF: JointRow = JointRow {
        rounds: 0,
        cells: 1,
    };
    /// The recommended setting, measured (docs/method.md, "The joint row"): 4 rounds, 16 cells.
    pub const ON: JointRow = JointRow {
        rounds: 4,
        cells: 16,
    };
    /// The most cells per barrier.
    pub const MAX_CELLS: usize = 64;

    /// Whether the joint row is used.
    pub fn is_on(self) -> bool {
        self.rounds > 0
    }
}

impl Default for JointRow {
    fn default() -> Self {
        JointRow::OFF
    }
}

/// The work space of the joint rows, allocated by [`ControlCore::set_joint`] (none while every barrier's joint
/// row is off).
pub(super) struct JointWork {
    /// The QP of step 3: the controller's layout with `cap` more MM barrier rows.
    qp: RobustQp,
    /// Its MM barrier rows: the controller's (the replaced ones disabled), then the cuts.
    mm: Vec<RobustRow>,
    /// Number of MM rows of the controller.
    n_mm: usize,
    /// Number of cut rows.
    cap: usize,
    /// Most cells per barrier (the storage's stride).
    cells_max: usize,
    /// Per barrier: cells at this state (0: no joint data), and whether today's row was added as a cut.
    n_cells: Vec<usize>,
    sep_added: Vec<bool>,
    /// Per barrier and cell: the cell's box (d), centre values (1 + m), columns (d (1 + m)), offsets (d).
    boxes: Vec<Interval>,
    center: Vec<Interval>,
    cols: Vec<Interval>,
    dz: Vec<Interval>,
    /// Scratch: a candidate input, a cut's gradient.
    u: Vec<f64>,
    a: Vec<f64>,
    /// δ of the second QP's last answer.
    last_delta: f64,
    /// max |u_k| over the input set's box, per input (the scale of the cover's terms).
    u_scale: Vec<f64>,
}

/// `dst = src` without allocating (the derived `clone_from` would).
fn copy_row(dst: &mut RobustRow, src: &RobustRow) {
    dst.g_lo.copy_from_slice(&src.g_lo);
    dst.g_hi.copy_from_slice(&src.g_hi);
    dst.rhs = src.rhs;
}

/// The row that is always satisfied (0 ≥ −1): the place of a replaced row or an unused cut.
fn disable(row: &mut RobustRow) {
    row.g_lo.fill(0.0);
    row.g_hi.fill(0.0);
    row.rhs = -1.0;
}

/// A rigorous lower bound of an MM row's margin $\min_G G u - \mathrm{rhs}$ (outward-rounded).
pub(super) fn row_lower(row: &RobustRow, u: &[f64]) -> f64 {
    let mut s = Interval::point(-row.rhs);
    for ((&lo, &hi), &uk) in row.g_lo.iter().zip(&row.g_hi).zip(u) {
        s = s + Interval::new(lo, hi) * Interval::point(uk);
    }
    s.lo
}

impl<M: Model> ControlCore<M> {
    /// How barrier `i`'s row is bounded jointly with the input ([`JointRow::OFF`] by default).
    pub fn joint(&self, i: usize) -> JointRow {
        self.joint_cfg.get(i).copied().unwrap_or_default()
    }

    /// Bound barrier `i`'s rCBF-MM row jointly with the input as well (module docs of `control/joint.rs`, and
    /// [`crate::joint`]): `rounds` QP solves at most per step, on a cover of $\Theta \times \Theta_d$ by at most
    /// `cells` boxes. [`JointRow::ON`] is the measured recommendation; [`JointRow::OFF`] (the default) keeps
    /// today's row only. Allocates the work space (here, never in a step). A barrier declared
    /// `method = affine` (already exact) or a model without the joint data ([`Model::barrier_joint`]) is left
    /// as it is. Errors: an index out of range, `cells` 0 or above [`JointRow::MAX_CELLS`].
    pub fn set_joint(&mut self, i: usize, joint: JointRow) -> Result<(), FilterError> {
        self.check_barrier(i)?;
        if joint.cells == 0 || joint.cells > JointRow::MAX_CELLS {
            return Err(FilterError::Dimension(DimensionError {
                what: "cells of a joint row (1 to JointRow::MAX_CELLS)",
                expected: JointRow::MAX_CELLS,
                found: joint.cells,
            }));
        }
        self.joint_cfg[i] = joint;
        self.rebuild_joint()
    }

    /// The joint work space for the current settings (none when every joint row is off).
    pub(super) fn rebuild_joint(&mut self) -> Result<(), FilterError> {
        let on: Vec<usize> = (0..self.methods.len())
            .filter(|&i| {
                self.joint_cfg[i].is_on() && self.methods[i] == BarrierMethod::MixedMonotone
            })
            .collect();
        if on.is_empty() {
            self.joint_work = None;
            return Ok(());
        }
        let (m, p, nb) = (
            self.model.n_input(),
            self.model.n_param(),
            self.methods.len(),
        );
        let d = 2 * p;
        let cap: usize = on.iter().map(|&i| self.joint_cfg[i].rounds).sum();
        let cells_max = on
            .iter()
            .map(|&i| self.joint_cfg[i].cells)
            .max()
            .unwrap_or(1);
        let n_mm = self.mm_index.len();
        let qp = Self::make_qp_with(&self.methods, self.clf, m, &self.sets, self.solver, cap)?;
        let mut row = zero_mm_row(m);
        disable(&mut row);
        let per = nb * cells_max;
        self.joint_work = Some(JointWork {
            qp,
            mm: vec![row; n_mm + cap],
            n_mm,
            cap,
            cells_max,
            n_cells: vec![0; nb],
            sep_added: vec![false; nb],
            boxes: vec![Interval::ZERO; per * d],
            center: vec![Interval::ZERO; per * (1 + m)],
            cols: vec![Interval::ZERO; per * d * (1 + m)],
            dz: vec![Interval::ZERO; per * d],
            u: vec![0.0; m],
            a: vec![0.0; m],
            last_delta: 0.0,
            u_scale: self.sets.input_box().iter().map(|iv| iv.mag()).collect(),
        });
        Ok(())
    }

    /// The joint data of barrier `i` at `x` on a cover by at most `cells` cells; the number of cells (0: no
    /// joint data). The cover depends on `x` and the input set only. No allocation.
    fn joint_cells(&mut self, i: usize, x: &[f64], cells: usize) -> usize {
        let p = self.model.n_param();
        let (d, w) = (2 * p, 1 + self.model.n_input());
        let Some(jw) = self.joint_work.as_mut() else {
            return 0;
        };
        let cells = cells.min(jw.cells_max);
        let base = i * jw.cells_max;
        let model = &self.model;
        let eval = |jw: &mut JointWork, c: usize| -> bool {
            let k = base + c;
            let bx = &jw.boxes[k * d..(k + 1) * d];
            let boxes = ParamBoxes::new(&bx[..p], &bx[p..]);
            let ok = model.barrier_joint(
                i,
                x,
                boxes,
                &mut jw.center[k * w..(k + 1) * w],
                &mut jw.cols[k * d * w..(k + 1) * d * w],
            );
            for j in 0..d {
                jw.dz[k * d + j] = offset(jw.boxes[k * d + j]);
            }
            ok
        };
        {
            let b0 = &mut jw.boxes[base * d..(base + 1) * d];
            b0[..p].copy_from_slice(self.sets.param_box());
            b0[p..].copy_from_slice(self.sets.rate_box());
        }
        if !eval(jw, 0) {
            jw.n_cells[i] = 0;
            return 0;
        }
        // Each cell's terms |[∂_j F]| |Z_j − z⁰_j| bounded over the whole input box (so the cover depends on x
        // only, not on the input at which it is read): the cell with the largest sum is split along its
        // largest term.
        let mut n = 1;
        while n < cells {
            let term = |jw: &JointWork, k: usize, j: usize| {
                let col = &jw.cols[(k * d + j) * w..(k * d + j + 1) * w];
                let mut t = col[0].mag();
                for (cv, s) in col[1..].iter().zip(&jw.u_scale) {
                    t += cv.mag() * s;
                }
                t * jw.dz[k * d + j].mag()
            };
            let mut c = 0;
            let mut wc = f64::NEG_INFINITY;
            for cc in 0..n {
                let wcc: f64 = (0..d).map(|j| term(jw, base + cc, j)).sum();
                if wcc > wc {
                    (c, wc) = (cc, wcc);
                }
            }
            let k = base + c;
            let mut best = (0.0, usize::MAX);
            for j in 0..d {
                let t = term(jw, k, j);
                if t > best.0 {
                    best = (t, j);
                }
            }
            let j = best.1;
            if j == usize::MAX {
                break;
            }
            let cell = jw.boxes[k * d + j];
            let mid = cell.mid();
            if !(mid > cell.lo && mid < cell.hi) {
                break;
            }
            let kn = base + n;
            jw.boxes.copy_within(k * d..(k + 1) * d, kn * d);
            jw.boxes[k * d + j] = Interval::new(cell.lo, mid);
            jw.boxes[kn * d + j] = Interval::new(mid, cell.hi);
            if !(eval(jw, c) && eval(jw, n)) {
                // A child without joint data (not expected: a sub-box passes every test its parent passed):
                // back to the parent, and no further split.
                jw.boxes[k * d + j] = cell;
                if !eval(jw, c) {
                    jw.n_cells[i] = 0;
                    return 0;
                }
                break;
            }
            n += 1;
        }
        jw.n_cells[i] = n;
        n
    }

    /// The certified joint margin of barrier `i` at `u` over its cells (−∞ without joint data), its worst cell,
    /// and the scale of its terms (for the tolerance).
    fn joint_lower(&self, i: usize, u: &[f64]) -> (f64, usize, f64) {
        let (d, w) = (2 * self.model.n_param(), 1 + self.model.n_input());
        let Some(jw) = self.joint_work.as_ref() else {
            return (f64::NEG_INFINITY, 0, 0.0);
        };
        let base = i * jw.cells_max;
        let (mut v, mut worst, mut mag) = (f64::INFINITY, 0, 0.0f64);
        for c in 0..jw.n_cells[i] {
            let k = base + c;
            let ctr = &jw.center[k * w..(k + 1) * w];
            let e = enclosure(
                ctr,
                &jw.cols[k * d * w..(k + 1) * d * w],
                &jw.dz[k * d..(k + 1) * d],
                u,
            );
            let mut s = ctr[0].mag();
            for (cv, &uk) in ctr[1..].iter().zip(u) {
                s += cv.mag() * uk.abs();
            }
            mag = mag.max(s);
            if e.lo < v {
                (v, worst) = (e.lo, c);
            }
        }
        if jw.n_cells[i] == 0 {
            v = f64::NEG_INFINITY;
        }
        (v, worst, mag)
    }

    /// Rigorous: barrier `i`'s margin at `u` certified by today's row at the assembled state and by its joint
    /// data (if any): the larger of the two.
    fn certified(&self, i: usize, u: &[f64]) -> (f64, f64, f64, usize) {
        let row = &self.rows.mm_barriers[self.slot[i]];
        let sep = row_lower(row, u);
        let (j, worst, mag) = self.joint_lower(i, u);
        let scale = 1.0 + mag.max(row.rhs.abs() + row.term_magnitude(u));
        (sep, j, scale, worst)
    }

    /// Steps 2 to 4 of the module docs at the assembled state `x`: `solved` says whether step 1 found an answer
    /// (in `u_out`). Returns whether `u_out` holds a solved step's answer.
    pub(super) fn joint_step(
        &mut self,
        x: &[f64],
        reference: &[f64],
        u_out: &mut [f64],
        solved: bool,
    ) -> Result<bool, FilterError> {
        if self.joint_work.is_none() || self.sampled.is_some() {
            return Ok(solved);
        }
        let nb = self.methods.len();
        // Step 1's answer stands when no row of a joint barrier is active at it.
        let active = |core: &Self, i: usize| {
            let row = &core.rows.mm_barriers[core.slot[i]];
            let margin = row.min_gu(u_out) - row.rhs;
            let scale = 1.0 + row.rhs.abs() + row.term_magnitude(u_out);
            margin <= 1e-7 * scale
        };
        let on = |core: &Self, i: usize| {
            core.joint_cfg[i].is_on() && core.methods[i] == BarrierMethod::MixedMonotone
        };
        if solved && !(0..nb).any(|i| on(self, i) && active(self, i)) {
            return Ok(true);
        }
        // Step 2: the joint data.
        let mut any = false;
        for i in 0..nb {
            let cells = if on(self, i) {
                self.joint_cells(i, x, self.joint_cfg[i].cells)
            } else {
                0
            };
            if cells == 0 {
                if let Some(jw) = self.joint_work.as_mut() {
                    jw.n_cells[i] = 0;
                }
            }
            any |= cells > 0;
        }
        if !any {
            return Ok(solved);
        }
        // Step 3: the rows of the second QP.
        {
            let jw = self.joint_work.as_mut().expect("on");
            for (k, &bi) in self.mm_index.iter().enumerate() {
                if jw.n_cells[bi] > 0 {
                    disable(&mut jw.mm[k]);
                } else {
                    copy_row(&mut jw.mm[k], &self.rows.mm_barriers[k]);
                }
            }
            for r in &mut jw.mm[jw.n_mm..] {
                disable(r);
            }
            jw.sep_added.fill(false);
        }
        let mut cand = std::mem::take(&mut self.joint_work.as_mut().expect("on").u);
        cand.copy_from_slice(reference);
        let mut used = 0;
        let rounds = (0..nb)
            .filter(|&i| self.joint_work.as_ref().is_some_and(|jw| jw.n_cells[i] > 0))
            .map(|i| self.joint_cfg[i].rounds)
            .max()
            .unwrap_or(0);
        let mut accepted: Option<f64> = None;
        for round in 0..=rounds {
            // Certify the candidate (a QP answer after round 0), or cut it off.
            let mut all_ok = true;
            for i in 0..nb {
                if self.joint_work.as_ref().is_none_or(|jw| jw.n_cells[i] == 0) {
                    continue;
                }
                let (sep, j, scale, worst) = self.certified(i, &cand);
                if sep.max(j) >= -VERIFY_TOL * scale {
                    continue;
                }
                all_ok = false;
                if round == rounds {
                    continue;
                }
                let (d, w) = (2 * self.model.n_param(), 1 + self.model.n_input());
                let slot = self.slot[i];
                let jw = self.joint_work.as_mut().expect("on");
                if used >= jw.cap {
                    continue;
                }
                let r = jw.n_mm + used;
                if sep >= j && !jw.sep_added[i] {
                    copy_row(&mut jw.mm[r], &self.rows.mm_barriers[slot]);
                    jw.sep_added[i] = true;
                } else {
                    let k = i * jw.cells_max + worst;
                    let mut a = std::mem::take(&mut jw.a);
                    let c0 = cut(
                        &jw.center[k * w..(k + 1) * w],
                        &jw.cols[k * d * w..(k + 1) * d * w],
                        &jw.dz[k * d..(k + 1) * d],
                        &cand,
                        &mut a,
                    );
                    let row = &mut jw.mm[r];
                    row.g_lo.copy_from_slice(&a);
                    row.g_hi.copy_from_slice(&a);
                    row.rhs = -c0;
                    jw.a = a;
                    if !(c0.is_finite() && row.g_lo.iter().all(|v| v.is_finite())) {
                        disable(&mut jw.mm[r]);
                        continue;
                    }
                }
                used += 1;
            }
            if all_ok && round > 0 {
                accepted = Some(self.joint_qp_delta());
                break;
            }
            if round == rounds {
                break;
            }
            // Solve the second QP on its rows.
            let jw = self.joint_work.as_mut().expect("on");
            let rows = Rows::new(
                &jw.mm,
                &self.rows.mm_clfs,
                &self.rows.l_barriers,
                &self.rows.l_clfs,
            );
            match jw.qp.solve(&self.h, reference, rows) {
                Ok(sol) => {
                    cand.copy_from_slice(sol.u);
                    jw.last_delta = sol.delta;
                }
                // Infeasible cuts, or any other failure of the second QP: no joint answer; step 1's answer
                // (already verified) or its fallback stands, as without the joint row.
                Err(_) => break,
            }
        }
        self.joint_work.as_mut().expect("on").u = cand;
        let Some(delta) = accepted else {
            return Ok(solved);
        };
        let jw = self.joint_work.as_ref().expect("on");
        let better = !solved
            || self.step_cost(&jw.u, delta, reference)
                < self.step_cost(u_out, self.delta, reference);
        if better {
            u_out.copy_from_slice(&jw.u);
            self.delta = delta;
            self.status = Some(super::ControlStatus::Solved);
        }
        Ok(true)
    }

    fn joint_qp_delta(&self) -> f64 {
        self.joint_work.as_ref().map_or(0.0, |jw| jw.last_delta)
    }

    /// The QP's objective ½ (u − r)ᵀ H (u − r) + p δ² of an answer.
    fn step_cost(&self, u: &[f64], delta: f64, reference: &[f64]) -> f64 {
        let m = u.len();
        let mut c = 0.0;
        for a in 0..m {
            for b in 0..m {
                c += 0.5 * (u[a] - reference[a]) * self.h[a * m + b] * (u[b] - reference[b]);
            }
        }
        if let Some(clf) = self.clf {
            c += clf.weight * delta * delta;
        }
        c
    }

    /// A rigorous lower bound of $\min_{\theta \in \Theta, \dot\theta \in \Theta_d} \dot h_i + \alpha(h_i)$ at
    /// `(x, u)` certified by the rows as currently configured: for an rCBF-MM barrier the larger of today's row
    /// (outward-rounded) and, where the joint row is on ([`ControlCore::set_joint`]), the joint bound over its
    /// cells (the same cover as a step at `x` uses); `u` is admitted iff the result is $\ge 0$. For
    /// a barrier declared `method = affine` the exact minimum of its rCBF-L row over the vertices (in `f64`, as
    /// [`ControlCore::margin`]). Assembles the rows at `x` (it becomes the last assembled state); with a sample
    /// period the rows over the period and no joint bound. Errors: a barrier index out of range, `x` or `u` of
    /// the wrong length or not finite, and every error of the assembly.
    pub fn row_margin(&mut self, barrier: usize, x: &[f64], u: &[f64]) -> Result<f64, FilterError> {
        self.check_barrier(barrier)?;
        let m = self.model.n_input();
        DimensionError::check("u", m, u.len())?;
        if let Some(k) = u.iter().position(|v| !v.is_finite()) {
            return Err(FilterError::NonFinite {
                what: format!("input `{}` = {}", self.model.input_names()[k], u[k]),
            });
        }
        self.assemble_rows_whole(x)?;
        if self.methods[barrier] == BarrierMethod::Affine {
            return self.margin(barrier, u);
        }
        let sep = row_lower(&self.rows.mm_barriers[self.slot[barrier]], u);
        if self.sampled.is_some() || !self.joint_cfg[barrier].is_on() {
            return Ok(sep);
        }
        let cells = self.joint_cfg[barrier].cells;
        if self.joint_cells(barrier, x, cells) == 0 {
            return Ok(sep);
        }
        let (j, _, _) = self.joint_lower(barrier, u);
        Ok(sep.max(j))
    }
}
