//! Bounded, nonempty convex polytopes $\{z \in \mathbb R^n : A z \le b\}$ for the parameter sets $\Theta$,
//! $\Theta_d$ of rCBF-L / rCLF-L rows (paper Definitions 6 and 9) and for polytopic input sets.
//!
//! [`Polytope::new`] validates the data and proves, with $2n$ small LPs solved by Clarabel (minimise and maximise
//! every coordinate), that the set is nonempty and bounded; the optima give the bounding box. Rows that are
//! exactly $\pm$ unit rows forming a box are recognised without any LP ([`Polytope::is_box`]).
//! [`Polytope::vertices`] enumerates the vertices by brute force (for tests and for exact verification of small
//! sets).

use std::fmt;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use rcbf_interval::Interval;

/// Relative padding of a bounding box computed by LPs: each bound found by Clarabel is moved outward by
/// `BBOX_PAD * (1 + max_j |bound_j|)`, so that the stored box contains the set although Clarabel's optimum is
/// only accurate to its tolerances (about `1e-10` relative here). Boxes recognised from their rows are exact.
pub const BBOX_PAD: f64 = 1e-7;

/// Feasibility and deduplication tolerance of [`Polytope::vertices`] (relative, see there).
pub const VERTEX_TOL: f64 = 1e-9;

/// Clarabel's duality-gap and feasibility tolerance for the bounding-box LPs (a retry uses Clarabel's defaults).
const LP_TOL: f64 = 1e-10;

/// Clarabel's default tolerance, used for one retry when [`LP_TOL`] cannot be reached.
const LP_TOL_RETRY: f64 = 1e-8;

/// Errors of [`Polytope`] construction.
#[derive(Debug, Clone, PartialEq)]
pub enum PolytopeError {
    /// A length does not match (`a.len() != rows * dim`), or `dim == 0`, or a vector has the wrong length.
    Dimension {
        /// Which argument.
        what: &'static str,
        /// The required length.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// An entry of `A` or `b` (or a box endpoint) is NaN or infinite (infinite box endpoints give
    /// [`PolytopeError::Unbounded`] instead).
    NonFinite {
        /// Which value, e.g. `a[3]`.
        what: String,
    },
    /// The set is empty.
    Empty,
    /// The set is unbounded along coordinate `coordinate` (the first coordinate found).
    Unbounded {
        /// Index of the coordinate.
        coordinate: usize,
    },
    /// Clarabel ended a bounding-box LP with a status that proves nothing (or refused the data).
    Solver {
        /// Clarabel's status (or error) name.
        status: String,
    },
}

impl fmt::Display for PolytopeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PolytopeError::Dimension {
                what,
                expected,
                found,
            } => write!(
                f,
                "wrong length of {what}: expected {expected}, found {found}"
            ),
            PolytopeError::NonFinite { what } => write!(f, "non-finite value in {what}"),
            PolytopeError::Empty => write!(f, "polytope is empty"),
            PolytopeError::Unbounded { coordinate } => {
                write!(f, "polytope is unbounded along coordinate {coordinate}")
            }
            PolytopeError::Solver { status } => {
                write!(f, "polytope bounding-box lp failed: {status}")
            }
        }
    }
}

impl std::error::Error for PolytopeError {}

/// A nonempty bounded polytope $\{z \in \mathbb R^{\mathrm{dim}} : A z \le b\}$ ($A$ row-major, `rows x dim`).
#[derive(Clone, Debug, PartialEq)]
pub struct Polytope {
    dim: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    bbox: Vec<Interval>,
    /// The set is exactly the box `bbox` (built from a box or with rows that are `+-` unit rows).
    is_box: bool,
}

fn solver_error(e: impl fmt::Display) -> PolytopeError {
    PolytopeError::Solver {
        status: e.to_string(),
    }
}

fn lp_settings(tol: f64) -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .build()
        .expect("constant Clarabel settings are valid")
}

impl Polytope {
    /// The polytope $\{z : A z \le b\}$ with `a` row-major of `b.len()` rows and `dim` columns.
    ///
    /// Errors: [`PolytopeError::Dimension`] when `dim == 0`, `b` is empty or `a.len() != b.len() * dim`;
    /// [`PolytopeError::NonFinite`]; [`PolytopeError::Empty`] / [`PolytopeError::Unbounded`] when Clarabel
    /// certifies it (`PrimalInfeasible` / `DualInfeasible`, or their `Almost` forms) for a coordinate LP;
    /// [`PolytopeError::Solver`] for any other status.
    ///
    /// ```
    /// use rcbf_runtime::{Polytope, PolytopeError};
    ///
    /// // The triangle z0 >= 0, z1 >= 0, z0 + z1 <= 1.
    /// let t = Polytope::new(2, vec![-1.0, 0.0, 0.0, -1.0, 1.0, 1.0], vec![0.0, 0.0, 1.0]).unwrap();
    /// assert_eq!(t.vertices().len(), 3);
    /// assert!(t.contains(&[0.25, 0.25], 0.0) && !t.contains(&[0.75, 0.75], 0.0));
    /// // The bounding box comes from LPs: it contains [0, 1] in each coordinate and is barely wider.
    /// assert!(t.bounding_box().iter().all(|b| b.lo <= 0.0 && b.hi >= 1.0 && b.width() < 1.0 + 1e-5));
    /// // Without z0 + z1 <= 1 the set is unbounded: an error, never a silently wrong row.
    /// let open = Polytope::new(2, vec![-1.0, 0.0, 0.0, -1.0], vec![0.0, 0.0]);
    /// assert!(matches!(open, Err(PolytopeError::Unbounded { .. })));
    /// ```
    pub fn new(dim: usize, a: Vec<f64>, b: Vec<f64>) -> Result<Polytope, PolytopeError> {
        if dim == 0 {
            return Err(PolytopeError::Dimension {
                what: "dim (at least 1)",
                expected: 1,
                found: 0,
            });
        }
        if b.is_empty() {
            return Err(PolytopeError::Dimension {
                what: "b (at least 1 row)",
                expected: 1,
                found: 0,
            });
        }
        if a.len() != b.len() * dim {
            return Err(PolytopeError::Dimension {
                what: "a (rows * dim)",
                expected: b.len() * dim,
                found: a.len(),
            });
        }
        if let Some(k) = a.iter().position(|v| !v.is_finite()) {
            return Err(PolytopeError::NonFinite {
                what: format!("a[{k}]"),
            });
        }
        if let Some(k) = b.iter().position(|v| !v.is_finite()) {
            return Err(PolytopeError::NonFinite {
                what: format!("b[{k}]"),
            });
        }
        let mut p = Polytope {
            dim,
            a,
            b,
            bbox: Vec::new(),
            is_box: false,
        };
        if let Some(bbox) = p.box_from_rows()? {
            p.bbox = bbox;
            p.is_box = true;
        } else {
            p.bbox = p.lp_bounding_box()?;
        }
        Ok(p)
    }

    /// The box $\prod_j [b_j.lo, b_j.hi]$ as the polytope with rows $\{I; -I\}$, right-hand side
    /// $[\overline b; -\underline b]$. Degenerate intervals are allowed.
    ///
    /// Errors: [`PolytopeError::Dimension`] for an empty slice, [`PolytopeError::NonFinite`] for a NaN endpoint,
    /// [`PolytopeError::Unbounded`] for an infinite endpoint, [`PolytopeError::Empty`] for `lo > hi`.
    ///
    /// ```
    /// use rcbf_interval::Interval;
    /// use rcbf_runtime::Polytope;
    ///
    /// let b = [Interval::new(0.0, 1.0), Interval::new(2.0, 3.0)];
    /// let p = Polytope::from_box(&b).unwrap();
    /// assert_eq!((p.dim(), p.rows()), (2, 4));
    /// assert_eq!(p.is_box(), Some(&b[..]));
    /// // Its vertices are the four corners.
    /// let mut v = p.vertices();
    /// v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    /// assert_eq!(v, vec![vec![0.0, 2.0], vec![0.0, 3.0], vec![1.0, 2.0], vec![1.0, 3.0]]);
    /// // min of z0 - z1 over the box, in closed form: 0 - 3, as a rigorous (outward-rounded) lower bound.
    /// let m = p.min_linear(&[1.0, -1.0]).unwrap();
    /// assert!(m <= -3.0 && m > -3.0 - 1e-12);
    /// // An inverted interval is an empty set, an error.
    /// assert!(Polytope::from_box(&[Interval { lo: 1.0, hi: 0.0 }]).is_err());
    /// ```
    pub fn from_box(b: &[Interval]) -> Result<Polytope, PolytopeError> {
        let n = b.len();
        if n == 0 {
            return Err(PolytopeError::Dimension {
                what: "box (at least 1 interval)",
                expected: 1,
                found: 0,
            });
        }
        for (j, iv) in b.iter().enumerate() {
            if iv.lo.is_nan() || iv.hi.is_nan() {
                return Err(PolytopeError::NonFinite {
                    what: format!("box[{j}]"),
                });
            }
            if iv.lo.is_infinite() || iv.hi.is_infinite() {
                return Err(PolytopeError::Unbounded { coordinate: j });
            }
            if iv.lo > iv.hi {
                return Err(PolytopeError::Empty);
            }
        }
        let mut a = vec![0.0; 2 * n * n];
        let mut rhs = vec![0.0; 2 * n];
        for j in 0..n {
            a[j * n + j] = 1.0;
            a[(n + j) * n + j] = -1.0;
            rhs[j] = b[j].hi;
            rhs[n + j] = -b[j].lo;
        }
        Ok(Polytope {
            dim: n,
            a,
            b: rhs,
            bbox: b.to_vec(),
            is_box: true,
        })
    }

    /// If every row is exactly $\pm e_j$ and every coordinate has both an upper and a lower row, the box they
    /// form (tightest bounds); `Err(Empty)` if that box is empty; `Ok(None)` if the rows are not of that form.
    fn box_from_rows(&self) -> Result<Option<Vec<Interval>>, PolytopeError> {
        let n = self.dim;
        let mut lo = vec![f64::NEG_INFINITY; n];
        let mut hi = vec![f64::INFINITY; n];
        for (row, &bk) in self.a.chunks_exact(n).zip(&self.b) {
            let mut nz = row.iter().enumerate().filter(|(_, v)| **v != 0.0);
            let (Some((j, &v)), None) = (nz.next(), nz.next()) else {
                return Ok(None);
            };
            if v == 1.0 {
                hi[j] = hi[j].min(bk);
            } else if v == -1.0 {
                lo[j] = lo[j].max(-bk);
            } else {
                return Ok(None);
            }
        }
        if lo.iter().chain(&hi).any(|v| v.is_infinite()) {
            return Ok(None);
        }
        if lo.iter().zip(&hi).any(|(l, h)| l > h) {
            return Err(PolytopeError::Empty);
        }
        Ok(Some(
            lo.iter()
                .zip(&hi)
                .map(|(&l, &h)| Interval::new(l, h))
                .collect(),
        ))
    }

    /// Minimises and maximises every coordinate with Clarabel (one solver, `q` updated in place); rows are
    /// normalised by their largest absolute entry.
    // Column-major assembly indexes `a` and `norms` by the same row index.
    #[allow(clippy::needless_range_loop)]
    fn lp_bounding_box(&self) -> Result<Vec<Interval>, PolytopeError> {
        let (n, r) = (self.dim, self.rows());
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::with_capacity(n * r);
        let mut nzval = Vec::with_capacity(n * r);
        let norms: Vec<f64> = self
            .a
            .chunks_exact(n)
            .map(|row| {
                let m = row.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                if m > 0.0 {
                    m
                } else {
                    1.0
                }
            })
            .collect();
        colptr.push(0);
        for j in 0..n {
            for k in 0..r {
                rowval.push(k);
                nzval.push(self.a[k * n + j] / norms[k]);
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(r, n, colptr, rowval, nzval);
        let b: Vec<f64> = self.b.iter().zip(&norms).map(|(b, s)| b / s).collect();
        let p = CscMatrix::zeros((n, n));
        let mut q = vec![0.0; n];
        let cones = [SupportedConeT::NonnegativeConeT(r)];
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, lp_settings(LP_TOL))
            .map_err(solver_error)?;
        let mut bounds = vec![Interval::ZERO; n];
        for j in 0..n {
            let mut ends = [0.0; 2];
            for (e, sign) in [(0usize, 1.0f64), (1, -1.0)] {
                q.iter_mut().for_each(|v| *v = 0.0);
                q[j] = sign;
                solver.update_q(&q).map_err(solver_error)?;
                solver.solve();
                if !matches!(
                    solver.solution.status,
                    SolverStatus::Solved
                        | SolverStatus::PrimalInfeasible
                        | SolverStatus::AlmostPrimalInfeasible
                        | SolverStatus::DualInfeasible
                        | SolverStatus::AlmostDualInfeasible
                ) {
                    solver
                        .update_settings(lp_settings(LP_TOL_RETRY))
                        .map_err(solver_error)?;
                    solver.solve();
                    solver
                        .update_settings(lp_settings(LP_TOL))
                        .map_err(solver_error)?;
                }
                match solver.solution.status {
                    SolverStatus::Solved => ends[e] = solver.solution.x[j],
                    SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                        return Err(PolytopeError::Empty)
                    }
                    SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                        return Err(PolytopeError::Unbounded { coordinate: j })
                    }
                    other => {
                        return Err(PolytopeError::Solver {
                            status: format!("{other:?}"),
                        })
                    }
                }
            }
            if !(ends[0].is_finite() && ends[1].is_finite()) {
                return Err(PolytopeError::Solver {
                    status: "Solved with a non-finite solution".to_string(),
                });
            }
            bounds[j] = Interval::new(ends[0].min(ends[1]), ends[0].max(ends[1]));
        }
        let scale = bounds
            .iter()
            .fold(0.0f64, |a, iv| a.max(iv.lo.abs()).max(iv.hi.abs()));
        let pad = BBOX_PAD * (1.0 + scale);
        for iv in &mut bounds {
            *iv = Interval::new(iv.lo - pad, iv.hi + pad);
        }
        Ok(bounds)
    }

    /// Dimension of the space.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of rows of $A$.
    pub fn rows(&self) -> usize {
        self.b.len()
    }

    /// $A$, row-major (`rows * dim` entries).
    pub fn a(&self) -> &[f64] {
        &self.a
    }

    /// $b$ (`rows` entries).
    pub fn b(&self) -> &[f64] {
        &self.b
    }

    /// A box containing the set: exact for boxes ([`Polytope::is_box`]); otherwise Clarabel's coordinate
    /// minima and maxima padded outward by [`BBOX_PAD`] (relative).
    pub fn bounding_box(&self) -> &[Interval] {
        &self.bbox
    }

    /// `Some(box)` when the set is exactly a box: built by [`Polytope::from_box`], or every row is exactly
    /// $\pm e_j$ with both signs present for every coordinate (redundant rows allowed: the tightest bounds).
    pub fn is_box(&self) -> Option<&[Interval]> {
        self.is_box.then_some(&self.bbox[..])
    }

    /// Whether $z$ satisfies every row within `tol * (1 + |b_k| + sum_j |A_kj z_j|)`.
    pub fn contains(&self, z: &[f64], tol: f64) -> bool {
        z.len() == self.dim
            && self
                .a
                .chunks_exact(self.dim)
                .zip(&self.b)
                .all(|(row, &bk)| {
                    let (mut s, mut mag) = (0.0, 0.0);
                    for (a, z) in row.iter().zip(z) {
                        s += a * z;
                        mag += (a * z).abs();
                    }
                    s - bk <= tol * (1.0 + bk.abs() + mag)
                })
    }

    /// Number of row subsets that [`Polytope::vertices`] examines ($\binom{\mathrm{rows}}{\mathrm{dim}}$,
    /// saturating; $2^{\mathrm{dim}}$ corners for a box).
    pub fn vertex_enumeration_cost(&self) -> u64 {
        if self.is_box {
            return 1u64.checked_shl(self.dim as u32).unwrap_or(u64::MAX);
        }
        let (n, k) = (self.rows() as u64, self.dim as u64);
        if k > n {
            return 0;
        }
        let k = k.min(n - k);
        let mut c: u64 = 1;
        for i in 0..k {
            // c * (n - i) / (i + 1) stays an integer at every step.
            c = match c.checked_mul(n - i) {
                Some(v) => v / (i + 1),
                None => return u64::MAX,
            };
        }
        c
    }

    /// The vertices, by brute force: for a box its (deduplicated) corners; otherwise every subset of `dim` rows
    /// whose square system is nonsingular (Gaussian elimination with partial pivoting, pivots below `1e-12` of
    /// the normalised rows count as singular) gives a candidate, kept when it satisfies every row within
    /// [`VERTEX_TOL`] (relative, as in [`Polytope::contains`]); candidates closer than
    /// `VERTEX_TOL * (1 + max |z|)` in max-norm are merged. Cost: [`Polytope::vertex_enumeration_cost`]
    /// systems — fine for `dim <= 6` and a few dozen rows.
    pub fn vertices(&self) -> Vec<Vec<f64>> {
        let n = self.dim;
        let mut out: Vec<Vec<f64>> = Vec::new();
        let push = |z: Vec<f64>, out: &mut Vec<Vec<f64>>| {
            let scale = 1.0 + z.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let dup = out.iter().any(|w| {
                w.iter()
                    .zip(&z)
                    .all(|(a, b)| (a - b).abs() <= VERTEX_TOL * scale)
            });
            if !dup {
                out.push(z);
            }
        };
        if self.is_box {
            for mask in 0u64..(1u64 << n) {
                let z = (0..n)
                    .map(|j| {
                        if mask >> j & 1 == 1 {
                            self.bbox[j].hi
                        } else {
                            self.bbox[j].lo
                        }
                    })
                    .collect();
                push(z, &mut out);
            }
            return out;
        }
        let r = self.rows();
        if n > r {
            return out;
        }
        // Normalised copies of the rows.
        let mut an = self.a.clone();
        let mut bn = self.b.clone();
        for (row, bk) in an.chunks_exact_mut(n).zip(bn.iter_mut()) {
            let m = row.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if m > 0.0 {
                row.iter_mut().for_each(|v| *v /= m);
                *bk /= m;
            }
        }
        let mut idx: Vec<usize> = (0..n).collect();
        let mut mat = vec![0.0; n * n];
        let mut rhs = vec![0.0; n];
        loop {
            for (i, &k) in idx.iter().enumerate() {
                mat[i * n..(i + 1) * n].copy_from_slice(&an[k * n..(k + 1) * n]);
                rhs[i] = bn[k];
            }
            if solve_square(n, &mut mat, &mut rhs) && self.contains(&rhs, VERTEX_TOL) {
                push(rhs.clone(), &mut out);
            }
            // Next combination in lexicographic order.
            let mut i = n;
            loop {
                if i == 0 {
                    return out;
                }
                i -= 1;
                if idx[i] < r - n + i {
                    break;
                }
            }
            idx[i] += 1;
            for l in i + 1..n {
                idx[l] = idx[l - 1] + 1;
            }
        }
    }

    /// $\min_{z} c^\top z$ over the set: for a box the closed form $\sum_j \min(c_j \underline z_j, c_j
    /// \overline z_j)$ with outward rounding (a rigorous lower bound); otherwise an LP solved by Clarabel (accurate
    /// to Clarabel's tolerance, about `1e-10` relative; not rigorous).
    ///
    /// Errors: [`PolytopeError::Dimension`] when `c.len() != dim`, [`PolytopeError::NonFinite`],
    /// [`PolytopeError::Solver`] when Clarabel does not report `Solved`.
    pub fn min_linear(&self, c: &[f64]) -> Result<f64, PolytopeError> {
        let n = self.dim;
        if c.len() != n {
            return Err(PolytopeError::Dimension {
                what: "c",
                expected: n,
                found: c.len(),
            });
        }
        if let Some(k) = c.iter().position(|v| !v.is_finite()) {
            return Err(PolytopeError::NonFinite {
                what: format!("c[{k}]"),
            });
        }
        if self.is_box {
            let mut acc = Interval::ZERO;
            for (&cj, iv) in c.iter().zip(&self.bbox) {
                acc = acc + Interval::point(cj) * *iv;
            }
            return Ok(acc.lo);
        }
        let r = self.rows();
        let mut colptr = vec![0];
        let mut rowval = Vec::with_capacity(n * r);
        let mut nzval = Vec::with_capacity(n * r);
        for j in 0..n {
            for k in 0..r {
                rowval.push(k);
                nzval.push(self.a[k * n + j]);
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(r, n, colptr, rowval, nzval);
        let p = CscMatrix::zeros((n, n));
        let cones = [SupportedConeT::NonnegativeConeT(r)];
        let mut solver = DefaultSolver::new(&p, c, &a, &self.b, &cones, lp_settings(LP_TOL))
            .map_err(solver_error)?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved => Ok(c.iter().zip(&solver.solution.x).map(|(c, x)| c * x).sum()),
            other => Err(PolytopeError::Solver {
                status: format!("{other:?}"),
            }),
        }
    }
}

/// Solves the `n x n` system `mat * x = rhs` (row-major, overwritten) by Gaussian elimination with partial
/// pivoting; the solution is left in `rhs`. Returns `false` when a pivot is below `1e-12` (the rows are
/// normalised to largest entry 1).
fn solve_square(n: usize, mat: &mut [f64], rhs: &mut [f64]) -> bool {
    for col in 0..n {
        let (piv, pval) = (col..n)
            .map(|i| (i, mat[i * n + col].abs()))
            .fold((col, -1.0), |a, b| if b.1 > a.1 { b } else { a });
        if pval < 1e-12 {
            return false;
        }
        if piv != col {
            for j in 0..n {
                mat.swap(col * n + j, piv * n + j);
            }
            rhs.swap(col, piv);
        }
        let d = mat[col * n + col];
        for i in col + 1..n {
            let f = mat[i * n + col] / d;
            if f != 0.0 {
                for j in col..n {
                    mat[i * n + j] -= f * mat[col * n + j];
                }
                rhs[i] -= f * rhs[col];
            }
        }
    }
    for col in (0..n).rev() {
        let mut s = rhs[col];
        for j in col + 1..n {
            s -= mat[col * n + j] * rhs[j];
        }
        rhs[col] = s / mat[col * n + col];
    }
    true
}
