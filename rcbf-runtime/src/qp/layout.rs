//! The fixed part of a [`RobustQp`](super::RobustQp): its [`RobustQpLayout`] validated into a [`Structure`]
//! (the input set, the parameter sets as the solvers use them, the input scales), and the scaling of every
//! solve: the normalisation of the rows, the scale $d_s$ of $\delta$, and the scaled objective.

use crate::linalg::Cholesky;
use rcbf_interval::Interval;

use super::error::RobustQpError;
use super::error::RowKind;
use super::rows::{
    check_l_barrier, check_l_clf, check_len, check_mm, AffineClfRow, AffineRow, RobustRow, Rows,
};
use crate::dimension::DimensionError;
use crate::polytope::Polytope;

/// Largest dimension of a polytope $\Theta$ or $\Theta_d$ whose vertices are enumerated at construction.
pub const MAX_VERTEX_DIM: usize = 8;

/// Largest number of row subsets ([`Polytope::vertex_enumeration_cost`]) examined at construction.
pub const MAX_VERTEX_COST: u64 = 200_000;

/// The input set $\mathcal U$.
#[derive(Clone, Debug, PartialEq)]
pub enum InputSet {
    /// A finite box, one interval per input.
    Box(Vec<Interval>),
    /// A bounded polytope $\{A_U u \le b_U\}$ of dimension `n_input`.
    Polytope(Polytope),
}

/// Number and kind of rows and the sets of a [`RobustQp`](super::RobustQp); fixed for the life of the QP.
#[derive(Clone, Debug)]
pub struct RobustQpLayout {
    /// Number of inputs $m \ge 1$.
    pub n_input: usize,
    /// The input set $\mathcal U$.
    pub input_set: InputSet,
    /// Number of MM barrier rows.
    pub mm_barriers: usize,
    /// Number of MM CLF rows.
    pub mm_clfs: usize,
    /// One `(Theta, Theta_d)` per L barrier row (both of dimension $p$ of that row).
    pub l_barriers: Vec<(Polytope, Polytope)>,
    /// One $\Theta$ per L CLF row.
    pub l_clfs: Vec<Polytope>,
    /// `Some(p)`: the relaxation $\delta$ with weight $p > 0$ in the CLF rows; `None`: hard CLF rows.
    pub relax: Option<f64>,
}

// ----------------------------------------------------------------------------------------------------------
// Sets as the QP uses them.

#[derive(Debug)]
pub(super) enum SetForm {
    Box {
        lo: Vec<f64>,
        hi: Vec<f64>,
    },
    Poly {
        r: usize,
        /// Rows normalised to largest absolute entry 1 (row-major, `r x p`).
        an: Vec<f64>,
        qn: Vec<f64>,
        qmax: f64,
    },
}

/// $\Theta$ of an L row.
#[derive(Debug)]
pub(super) struct LSet {
    pub(super) p: usize,
    pub(super) form: SetForm,
    /// $\max(|lo_i|, |hi_i|)$ of the bounding box.
    pub(super) mag: Vec<f64>,
    /// Vertices (polytopes only, when small enough).
    pub(super) vertices: Option<Vec<Vec<f64>>>,
}

fn small_vertices(set: &Polytope) -> Option<Vec<Vec<f64>>> {
    (set.dim() <= MAX_VERTEX_DIM && set.vertex_enumeration_cost() <= MAX_VERTEX_COST)
        .then(|| set.vertices())
}

fn box_mag(set: &Polytope) -> Vec<f64> {
    set.bounding_box()
        .iter()
        .map(|iv| iv.lo.abs().max(iv.hi.abs()))
        .collect()
}

impl LSet {
    pub(super) fn new(set: &Polytope) -> LSet {
        let p = set.dim();
        let form = match set.is_box() {
            Some(bx) => SetForm::Box {
                lo: bx.iter().map(|iv| iv.lo).collect(),
                hi: bx.iter().map(|iv| iv.hi).collect(),
            },
            None => {
                let mut an = set.a().to_vec();
                let mut qn = set.b().to_vec();
                for (row, q) in an.chunks_exact_mut(p).zip(qn.iter_mut()) {
                    let m = row.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                    if m > 0.0 {
                        row.iter_mut().for_each(|v| *v /= m);
                        *q /= m;
                    }
                }
                let qmax = qn.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                SetForm::Poly {
                    r: set.rows(),
                    an,
                    qn,
                    qmax,
                }
            }
        };
        let vertices = match form {
            SetForm::Box { .. } => None,
            SetForm::Poly { .. } => small_vertices(set),
        };
        LSet {
            p,
            form,
            mag: box_mag(set),
            vertices,
        }
    }

    /// Exact $\min_{\theta \in \Theta} c^\top \theta$ (closed form or vertices); `None` without vertices.
    pub(super) fn min_dot(&self, c: &[f64]) -> Option<f64> {
        match &self.form {
            SetForm::Box { lo, hi } => Some(
                c.iter()
                    .zip(lo.iter().zip(hi))
                    .map(|(c, (l, h))| (c * l).min(c * h))
                    .sum(),
            ),
            SetForm::Poly { .. } => self.vertices.as_ref().map(|vs| {
                vs.iter()
                    .map(|v| v.iter().zip(c).map(|(a, b)| a * b).sum::<f64>())
                    .fold(f64::INFINITY, f64::min)
            }),
        }
    }
}

/// $\Theta_d$ of an L barrier row.
#[derive(Debug)]
pub(super) struct DotSet {
    set: Polytope,
    vertices: Option<Vec<Vec<f64>>>,
    pub(super) mag: Vec<f64>,
}

impl DotSet {
    pub(super) fn new(set: &Polytope) -> DotSet {
        DotSet {
            vertices: if set.is_box().is_some() {
                None
            } else {
                small_vertices(set)
            },
            mag: box_mag(set),
            set: set.clone(),
        }
    }

    /// $\Psi_{min} = \min_{\dot\theta \in \Theta_d} \psi^\top \dot\theta$ (see the documentation of
    /// [`crate::qp`]).
    pub(super) fn psi_min(&self, psi: &[f64]) -> Result<f64, RobustQpError> {
        if self.set.is_box().is_none() {
            if let Some(vs) = &self.vertices {
                return Ok(vs
                    .iter()
                    .map(|v| v.iter().zip(psi).map(|(a, b)| a * b).sum::<f64>())
                    .fold(f64::INFINITY, f64::min));
            }
        }
        self.set
            .min_linear(psi)
            .map_err(|e| RobustQpError::SolverFailed {
                status: format!("theta_d lp: {e}"),
            })
    }
}

/// The sets of an L barrier row.
#[derive(Debug)]
pub(super) struct LBarrierSets {
    pub(super) theta: LSet,
    pub(super) theta_d: DotSet,
}

// ----------------------------------------------------------------------------------------------------------
// The structure.

/// The fixed structure of a [`RobustQp`](super::RobustQp): the validated layout.
#[derive(Debug)]
pub(super) struct Structure {
    pub(super) m: usize,
    pub(super) input: InputSet,
    /// The input box (the box input set, or the bounding box of the polytope), for clamping and scaling.
    pub(super) lo: Vec<f64>,
    pub(super) hi: Vec<f64>,
    /// The input scales $s_j = \max(|\underline u_j|, |\overline u_j|)$ (1 if 0).
    pub(super) s: Vec<f64>,
    pub(super) n_mm_barriers: usize,
    pub(super) n_mm_clfs: usize,
    pub(super) l_barriers: Vec<LBarrierSets>,
    /// $\Theta$ of every L CLF row.
    pub(super) l_clfs: Vec<LSet>,
    pub(super) relax: Option<f64>,
}

impl Structure {
    /// Checks the counts of `rows` against the layout and the lengths and values of every row.
    pub(super) fn check_rows(&self, rows: &Rows<'_>) -> Result<(), RobustQpError> {
        let m = self.m;
        let counts = [
            ("mm_barriers", rows.mm_barriers.len(), self.n_mm_barriers),
            ("mm_clfs", rows.mm_clfs.len(), self.n_mm_clfs),
            ("l_barriers", rows.l_barriers.len(), self.l_barriers.len()),
            ("l_clfs", rows.l_clfs.len(), self.l_clfs.len()),
        ];
        for (what, found, expected) in counts {
            DimensionError::check(what, expected, found)?;
        }
        check_mm(RowKind::MmBarrier, rows.mm_barriers, m)?;
        check_mm(RowKind::MmClf, rows.mm_clfs, m)?;
        for (i, (row, set)) in rows.l_barriers.iter().zip(&self.l_barriers).enumerate() {
            check_l_barrier(i, row, set.theta.p, m)?;
        }
        for (i, (row, set)) in rows.l_clfs.iter().zip(&self.l_clfs).enumerate() {
            check_l_clf(i, row, set.p, m)?;
        }
        Ok(())
    }

    /// Validates `layout` (`n_input >= 1`, a finite box with `lo <= hi` or a polytope of dimension `n_input`,
    /// matching dimensions of every `(Theta, Theta_d)`, a finite positive relaxation weight) and enumerates
    /// the vertices of small polytopic $\Theta$ / $\Theta_d$.
    pub(super) fn new(layout: RobustQpLayout) -> Result<Structure, RobustQpError> {
        let m = layout.n_input;
        if m == 0 {
            return Err(DimensionError {
                what: "n_input (at least 1)",
                expected: 1,
                found: 0,
            }
            .into());
        }
        if let Some(p) = layout.relax {
            if !(p.is_finite() && p > 0.0) {
                return Err(RobustQpError::InvalidRelax { p });
            }
        }
        let (lo, hi): (Vec<f64>, Vec<f64>) = match &layout.input_set {
            InputSet::Box(bx) => {
                DimensionError::check("input box", m, bx.len())?;
                for (j, iv) in bx.iter().enumerate() {
                    if !(iv.lo.is_finite() && iv.hi.is_finite() && iv.lo <= iv.hi) {
                        return Err(RobustQpError::InvalidBox {
                            input: j,
                            lo: iv.lo,
                            hi: iv.hi,
                        });
                    }
                }
                bx.iter().map(|iv| (iv.lo, iv.hi)).unzip()
            }
            InputSet::Polytope(poly) => {
                DimensionError::check("dimension of the input polytope", m, poly.dim())?;
                poly.bounding_box().iter().map(|iv| (iv.lo, iv.hi)).unzip()
            }
        };
        let s: Vec<f64> = lo
            .iter()
            .zip(&hi)
            .map(|(l, h)| {
                let s = l.abs().max(h.abs());
                if s > 0.0 {
                    s
                } else {
                    1.0
                }
            })
            .collect();
        for (theta, theta_d) in &layout.l_barriers {
            DimensionError::check(
                "dimension of theta_d (= dimension of theta)",
                theta.dim(),
                theta_d.dim(),
            )?;
        }
        let l_barriers = layout
            .l_barriers
            .iter()
            .map(|(theta, theta_d)| LBarrierSets {
                theta: LSet::new(theta),
                theta_d: DotSet::new(theta_d),
            })
            .collect();
        Ok(Structure {
            m,
            input: layout.input_set,
            lo,
            hi,
            s,
            n_mm_barriers: layout.mm_barriers,
            n_mm_clfs: layout.mm_clfs,
            l_barriers,
            l_clfs: layout.l_clfs.iter().map(LSet::new).collect(),
            relax: layout.relax,
        })
    }

    /// $\Theta$ of every L row: the barriers', then the CLFs'.
    pub(super) fn l_sets(&self) -> impl Iterator<Item = &LSet> {
        self.l_barriers.iter().map(|b| &b.theta).chain(&self.l_clfs)
    }

    /// The number of rows of every kind together.
    pub(super) fn n_rows(&self) -> usize {
        self.n_mm_barriers + self.n_mm_clfs + self.l_barriers.len() + self.l_clfs.len()
    }

    /// The largest $p$ of the L rows (0 without L rows).
    pub(super) fn p_max(&self) -> usize {
        self.l_sets().map(|l| l.p).max().unwrap_or(0)
    }

    /// The input clamped to the box input set (a polytope's input is left alone: it is checked instead).
    pub(super) fn clamp_input(&self, j: usize, u: f64) -> f64 {
        match self.input {
            InputSet::Box(_) => u.clamp(self.lo[j], self.hi[j]),
            InputSet::Polytope(_) => u,
        }
    }

    /// The largest $\delta$ the CLF rows can ask for over the bounding box of $\mathcal U$ (and $\Theta$): for
    /// each row the largest value of its left-hand side there less its right-hand side (0 or more).
    pub(super) fn delta_bound(&self, rows: Rows<'_>) -> f64 {
        let (m, s) = (self.m, &self.s);
        let mut bound = 0.0f64;
        for row in rows.mm_clfs {
            let lhs: f64 = (0..m)
                .map(|j| row.g_lo[j].abs().max(row.g_hi[j].abs()) * s[j])
                .sum();
            bound = bound.max(lhs - row.rhs);
        }
        for (row, set) in rows.l_clfs.iter().zip(&self.l_clfs) {
            let mut lhs = row.sigma;
            for ip in 0..set.p {
                let c = row.phi[ip].abs()
                    + (0..m)
                        .map(|j| row.rho[ip * m + j].abs() * s[j])
                        .sum::<f64>();
                lhs += set.mag[ip] * c;
            }
            lhs += (0..m).map(|j| row.tau[j].abs() * s[j]).sum::<f64>();
            bound = bound.max(lhs - row.rhs);
        }
        bound
    }

    /// $d_s$: the largest normalisation of the CLF rows (1 without CLF rows), clamped so that the weight
    /// $2 p d_s^2 / c$ of $\tilde\delta^2$ stays within `1e-8..1e8`.
    pub(super) fn delta_scale(&self, rows: Rows<'_>, c_obj: f64) -> f64 {
        // Each CLF row's own scale: its largest coefficient in scaled inputs, or its right-hand side when L_g V
        // (nearly) vanishes, where the row reads δ ≥ −rhs.
        let mut ds = 0.0f64;
        for row in rows.mm_clfs {
            ds = ds.max(mm_norm(&self.s, row)).max(row.rhs.abs());
        }
        for (row, set) in rows.l_clfs.iter().zip(&self.l_clfs) {
            let (_, ns) = l_norms(set, &self.s, &LForm::clf(row));
            ds = ds.max(ns).max((row.rhs - row.sigma).abs());
        }
        if !(ds.is_finite() && ds > 0.0) {
            ds = 1.0;
        }
        // Keep the weight of δ̃² within 1e-8..1e8 of the (normalised, order-one) input block, so that the
        // objective stays well conditioned whatever the size of the CLF data.
        if let Some(p) = self.relax {
            let w = 2.0 * p * ds * ds / c_obj;
            if w < 1e-8 {
                ds = (1e-8 * c_obj / (2.0 * p)).sqrt();
            } else if w > 1e8 {
                ds = (1e8 * c_obj / (2.0 * p)).sqrt();
            }
        }
        ds
    }
}

// ----------------------------------------------------------------------------------------------------------
// Row normalisation.

/// The normalisation of an MM row: its largest coefficient $\max_j \max(|g_{lo,j}|, |g_{hi,j}|)\, s_j$ in
/// scaled inputs (1 if 0).
pub(super) fn mm_norm(s: &[f64], row: &RobustRow) -> f64 {
    let n = (0..s.len()).fold(0.0f64, |a, j| {
        a.max(row.g_lo[j].abs().max(row.g_hi[j].abs()) * s[j])
    });
    if n > 0.0 {
        n
    } else {
        1.0
    }
}

/// An L row in barrier form: $\min_{\theta \in \Theta} c'^\top\theta + \tau' u + k \ge 0$ with
/// $c' = \mathrm{sign}\,(\phi + \rho u)$, $\tau' = \mathrm{sign}\,\tau$. A CLF row is the barrier row of the
/// negated data (`sign = -1`, see the documentation of [`crate::qp`]).
#[derive(Clone, Copy)]
pub(super) struct LForm<'a> {
    pub(super) phi: &'a [f64],
    pub(super) rho: &'a [f64],
    pub(super) tau: &'a [f64],
    pub(super) sign: f64,
    pub(super) k: f64,
}

impl<'a> LForm<'a> {
    /// A barrier row with the constant 0 (for its normalisation); set `k` for its rows.
    pub(super) fn barrier(row: &'a AffineRow) -> LForm<'a> {
        LForm {
            phi: &row.phi,
            rho: &row.rho,
            tau: &row.tau,
            sign: 1.0,
            k: 0.0,
        }
    }

    /// A CLF row with the constant 0 (for its normalisation); set `k` for its rows.
    pub(super) fn clf(row: &'a AffineClfRow) -> LForm<'a> {
        LForm {
            phi: &row.phi,
            rho: &row.rho,
            tau: &row.tau,
            sign: -1.0,
            k: 0.0,
        }
    }

    pub(super) fn with_k(self, k: f64) -> LForm<'a> {
        LForm { k, ..self }
    }
}

/// The normalisations of an L row: `(n_c, n_s)`; `n_c` = largest $|\phi_i| + \sum_j |\rho_{ij}| s_j$ (scale of
/// $c$; box form: times the largest $|\theta_i|$ of that component), `n_s` of the sum row.
pub(super) fn l_norms(set: &LSet, s: &[f64], d: &LForm<'_>) -> (f64, f64) {
    let m = s.len();
    let cm = |i: usize| d.phi[i].abs() + (0..m).map(|j| d.rho[i * m + j].abs() * s[j]).sum::<f64>();
    let tmax = (0..m).fold(0.0f64, |a, j| a.max(d.tau[j].abs() * s[j]));
    let nz = |v: f64| if v > 0.0 { v } else { 1.0 };
    match &set.form {
        SetForm::Box { .. } => {
            let n = (0..set.p).fold(tmax, |a, i| a.max(set.mag[i] * cm(i)));
            let n = nz(n);
            (n, n)
        }
        SetForm::Poly { qmax, .. } => {
            let nc = nz((0..set.p).fold(0.0f64, |a, i| a.max(cm(i))));
            (nc, nz((nc * qmax).max(tmax)))
        }
    }
}

// ----------------------------------------------------------------------------------------------------------
// The objective.

/// The objective of a solve in scaled units: $\tilde H = S H S / c$ with $c = \max_j (SHS)_{jj}$, and
/// $q_u = -\tilde H S^{-1} k$ (the linear term of $\tfrac12 (\tilde u - \tilde k)^\top \tilde H (\tilde u -
/// \tilde k)$).
#[derive(Debug)]
pub(super) struct Objective {
    m: usize,
    /// $\tilde H$ (`m x m`, row-major).
    pub(super) hs: Vec<f64>,
    /// The factor of the definiteness check (storage allocated once).
    chol: Cholesky,
    /// $q_u$ (length $m$).
    pub(super) q: Vec<f64>,
    /// The $H$ and $S$ of the last successful [`Objective::load_h`] (bitwise) with its $c$, or `None`: a
    /// constant cost passes the same $H$ at every step, and the checks, $\tilde H$ and $c$ are functions of
    /// $(H, S)$ alone, so they are kept instead of recomputed.
    loaded: Option<f64>,
    last_h: Vec<f64>,
    last_s: Vec<f64>,
}

/// Whether two slices hold bitwise the same floats.
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

impl Objective {
    pub(super) fn new(m: usize) -> Objective {
        Objective {
            m,
            hs: vec![0.0; m * m],
            chol: Cholesky::with_capacity(m),
            q: vec![0.0; m],
            loaded: None,
            last_h: vec![0.0; m * m],
            last_s: vec![0.0; m],
        }
    }

    /// Validates $H$ (finite, symmetric to `1e-12` relative), stores $\tilde H$ and checks it positive definite.
    /// Returns $c$.
    pub(super) fn load_h(&mut self, h: &[f64], s: &[f64]) -> Result<f64, RobustQpError> {
        let m = self.m;
        check_len("h (m * m)", h, m * m)?;
        if let Some(c) = self.loaded {
            if same_bits(h, &self.last_h) && same_bits(s, &self.last_s) {
                return Ok(c);
            }
        }
        self.loaded = None;
        if let Some(k) = h.iter().position(|v| !v.is_finite()) {
            return Err(RobustQpError::NonFinite {
                what: format!("h[{k}]"),
            });
        }
        let hmax = h.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for i in 0..m {
            for j in 0..i {
                if (h[i * m + j] - h[j * m + i]).abs() > 1e-12 * hmax {
                    return Err(RobustQpError::NotSymmetric { row: i, col: j });
                }
            }
        }
        let mut c = 0.0f64;
        for i in 0..m {
            c = c.max(h[i * m + i] * s[i] * s[i]);
        }
        if c.is_nan() || c <= 0.0 || c.is_infinite() {
            return Err(RobustQpError::NotPositiveDefinite);
        }
        for i in 0..m {
            for j in 0..m {
                self.hs[i * m + j] = 0.5 * (h[i * m + j] + h[j * m + i]) * s[i] * s[j] / c;
            }
        }
        // A pivot must be above 1e-14 of its own diagonal entry (relative to the entry: an input with a narrow
        // interval has a tiny scaled diagonal entry, which is no sign of near-singularity).
        self.chol
            .factor(&self.hs, m, m, 1e-14)
            .map_err(|_| RobustQpError::NotPositiveDefinite)?;
        if s.len() == m {
            self.last_h.copy_from_slice(h);
            self.last_s.copy_from_slice(s);
            self.loaded = Some(c);
        }
        Ok(c)
    }

    /// $q_u = -\tilde H S^{-1} k$ for the reference `k`.
    pub(super) fn set_reference(&mut self, k: &[f64], s: &[f64]) {
        let m = self.m;
        for i in 0..m {
            let mut v = 0.0;
            for j in 0..m {
                v += self.hs[i * m + j] * k[j] / s[j];
            }
            self.q[i] = -v;
        }
    }

    /// $\tfrac12 (u - k)^\top \tilde H (u - k)$ in the inputs' own units, scaled by $1/c$.
    pub(super) fn cost(&self, u: &[f64], k: &[f64], s: &[f64]) -> f64 {
        let m = self.m;
        let mut cost = 0.0;
        for i in 0..m {
            for j in 0..m {
                cost += 0.5 * (u[i] - k[i]) * self.hs[i * m + j] * (u[j] - k[j]) / (s[i] * s[j]);
            }
        }
        cost
    }
}
