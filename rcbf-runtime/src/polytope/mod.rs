//! Bounded, nonempty convex polytopes $\{z \in \mathbb R^n : A z \le b\}$ for the parameter sets $\Theta$,
//! $\Theta_d$ of rCBF-L / rCLF-L rows (paper Definitions 6 and 9) and for polytopic input sets.
//!
//! Rows that are exactly $\pm$ unit rows forming a box are recognised without any LP ([`Polytope::is_box`]);
//! their box is exact. Otherwise [`Polytope::new`] proves boundedness and computes the bounding box with $2n$
//! small LPs solved by Clarabel (minimise and maximise every coordinate), and it does not trust Clarabel's
//! statuses for what it accepts:
//!
//! * **Structure first.** Every row is normalised by its largest $|a_{kj}|$. A zero row is vacuous when
//!   $b_k \ge 0$ (dropped, whatever its size: `0 z <= 1e18` constrains nothing) and makes the set empty when
//!   $b_k < 0$; a row whose normalised right-hand side overflows to $+\infty$ is dropped (dropping rows only
//!   enlarges the set, so the box stays valid), to $-\infty$ is [`PolytopeError::NonFinite`]. A coordinate
//!   with no nonzero entry in the remaining rows is [`PolytopeError::Unbounded`] (whatever the scale of the
//!   other rows, e.g. next to a `1e-11` row) without an LP of its own; it is reported after the LPs of the
//!   other coordinates, which may show the set empty instead.
//! * **Box by certificate.** Each coordinate bound is taken from Clarabel's *dual* solution, not from its
//!   optimum: any $y \ge 0$ gives, for every point of the set, $t z_j = y^\top A z - r^\top z \le y^\top b +
//!   \|r\|_1 \|z\|_\infty$ with the residual $r = A^\top y - t e_j$ ($t = \pm 1$). The residuals and $y^\top b$ are
//!   evaluated on the original rows in outward-rounded interval arithmetic; with $\rho$ the largest $\|r\|_1$
//!   of the $2n$ certificates and $U$ the largest $y^\top b$, every point has $\|z\|_\infty \le U / (1 - \rho)$,
//!   which closes the argument. The box is therefore rigorous for the data as given (rounding included),
//!   and a set that is unbounded cannot pass. A certificate with a non-finite value or with
//!   $\rho >$ [`CERT_RESIDUAL_TOL`] (`1e-6`; Clarabel's dual residuals are about `1e-10`, and a larger $\rho$
//!   would loosen the box by up to $2\rho$ of its extent) is [`PolytopeError::Unverified`]; certified bounds
//!   with $lo > hi$ prove the set empty. The certified box is then widened by [`BBOX_PAD`] (relative), a margin
//!   for the points that [`Polytope::vertices`] returns, which satisfy the rows only within [`VERTEX_TOL`] and
//!   so may lie just outside the set.
//! * **Nonempty within a tolerance.** At least one of Clarabel's optimal points must satisfy every row,
//!   normalised, within [`LP_FEAS_TOL`] (`1e-6` relative, well above Clarabel's `1e-8`..`1e-10` feasibility
//!   tolerance); otherwise [`PolytopeError::Unverified`]. (A set that is empty but nonempty within that
//!   tolerance is accepted.)
//!
//! [`Polytope::vertices`] enumerates the vertices by brute force (for tests and for exact verification of small
//! sets), with iterative refinement of each candidate and an a posteriori check against the LP optima (see
//! there). [`Polytope::contains`] works on normalised rows, so no row product overflows.
//!
//! **Code.** This module holds the type, its validation, the recognition of boxes, the membership test and
//! [`Polytope::min_linear`]; `certificate` the bounding box of a general set (the coordinate LPs and their
//! dual certificates); `vertices` the vertex enumeration (LU factorisations on nalgebra, by the crate's private
//! `linalg` module).

mod certificate;
mod vertices;

use std::fmt;

use crate::dimension::DimensionError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use rcbf_interval::Interval;

/// Relative widening of a bounding box computed by LPs: each certified bound (already rigorous, see the module
/// docs) is moved outward by `BBOX_PAD * (1 + max_j |bound_j|)`, a margin for the vertices returned by
/// [`Polytope::vertices`], which satisfy the rows only within [`VERTEX_TOL`] and so may lie just outside the set
/// (and for the LP's own optima, which satisfy them within Clarabel's tolerance). Boxes recognised from their
/// rows are exact.
pub const BBOX_PAD: f64 = 1e-7;

/// Feasibility and deduplication tolerance of [`Polytope::vertices`] (relative, see there).
pub const VERTEX_TOL: f64 = 1e-9;

/// Largest accepted $\ell_1$ norm of the residual $A^\top y \mp e_j$ of a dual certificate of a bounding-box LP
/// (the rows and the target $\pm e_j$ have largest entry 1 after normalisation). Above it [`Polytope::new`]
/// returns [`PolytopeError::Unverified`]: the bound would still be valid, but up to `2 * rho` of the set's
/// extent too wide.
pub const CERT_RESIDUAL_TOL: f64 = 1e-6;

/// Relative tolerance (on the normalised rows, as in [`Polytope::contains`]) within which one of Clarabel's
/// optimal points must satisfy every row for [`Polytope::new`] to accept the set as nonempty.
pub const LP_FEAS_TOL: f64 = 1e-6;

/// Relative tolerance of the a posteriori check of [`Polytope::vertices`]: the vertices must reach each
/// coordinate minimum and maximum found by the LPs within `VERTEX_REACH_TOL * (1 + max_j |bbox_j|)`.
pub const VERTEX_REACH_TOL: f64 = 1e-6;

/// Clarabel's duality-gap and feasibility tolerance for the bounding-box LPs (a retry uses Clarabel's defaults).
const LP_TOL: f64 = 1e-10;

/// Clarabel's default tolerance, used for one retry when [`LP_TOL`] cannot be reached.
const LP_TOL_RETRY: f64 = 1e-8;

/// Errors of [`Polytope`] construction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolytopeError {
    /// A length does not match (`a.len() != rows * dim`), or `dim == 0`, or a vector has the wrong length.
    #[error("{0}")]
    Dimension(#[from] DimensionError),
    /// An entry of `A` or `b` (or a box endpoint) is NaN or infinite (infinite box endpoints give
    /// [`PolytopeError::Unbounded`] instead).
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Which value, e.g. `a[3]`.
        what: String,
    },
    /// The set is empty.
    #[error("polytope is empty")]
    Empty,
    /// The set is unbounded along coordinate `coordinate` (the first coordinate found).
    #[error("polytope is unbounded along coordinate {coordinate}")]
    Unbounded {
        /// Index of the coordinate.
        coordinate: usize,
    },
    /// Clarabel ended a bounding-box LP with a status that proves nothing (or refused the data).
    #[error("polytope bounding-box lp failed: {status}")]
    Solver {
        /// Clarabel's status (or error) name.
        status: String,
    },
    /// Clarabel reported an optimum, but its answer fails the a posteriori check in `f64` (see the module
    /// docs): the dual certificate of a coordinate bound has a non-finite value or a residual above
    /// [`CERT_RESIDUAL_TOL`] (so neither boundedness nor the bounding box is proven: the set may be unbounded
    /// or too badly scaled), or no optimal point satisfies the rows within [`LP_FEAS_TOL`] (nonemptiness is not
    /// shown).
    #[error(
        "polytope bounding box along coordinate {coordinate} could not be verified (boundedness and bounds \
         not proven): {reason}"
    )]
    Unverified {
        /// The coordinate whose LP failed the check.
        coordinate: usize,
        /// What failed, e.g. `"dual certificate residual 3.1e-2 above 1e-6"`.
        reason: String,
    },
}

/// A nonempty bounded polytope $\{z \in \mathbb R^{\mathrm{dim}} : A z \le b\}$ ($A$ row-major, `rows x dim`).
#[derive(Clone, Debug, PartialEq)]
pub struct Polytope {
    dim: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    bbox: Vec<Interval>,
    /// The set is exactly the box `bbox` (built from a box or with rows that are `+-` unit rows).
    is_box: bool,
    /// For an LP box: the hull of Clarabel's optimal values of each coordinate (how far the set certainly
    /// reaches, up to Clarabel's feasibility tolerance), for the a posteriori check of the vertices. Empty for a
    /// box.
    reach: Vec<Interval>,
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
    /// [`PolytopeError::NonFinite`] (also for a row whose normalised right-hand side overflows to $-\infty$);
    /// [`PolytopeError::Empty`] for a zero row with $b_k < 0$, a certified box with $lo > hi$, or when Clarabel
    /// reports `PrimalInfeasible` (or `AlmostPrimalInfeasible`) for a coordinate LP;
    /// [`PolytopeError::Unbounded`] for a coordinate that no nonzero row involves, or when Clarabel reports
    /// `DualInfeasible` (or its `Almost` form); [`PolytopeError::Unverified`] when Clarabel reports an optimum
    /// that fails the a posteriori check (module docs); [`PolytopeError::Solver`] for any other status.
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
            return Err(DimensionError {
                what: "dim (at least 1)",
                expected: 1,
                found: 0,
            }
            .into());
        }
        if b.is_empty() {
            return Err(DimensionError {
                what: "b (at least 1 row)",
                expected: 1,
                found: 0,
            }
            .into());
        }
        DimensionError::check("a (rows * dim)", b.len() * dim, a.len())?;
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
            reach: Vec::new(),
        };
        if let Some(bbox) = p.box_from_rows()? {
            p.bbox = bbox;
            p.is_box = true;
        } else {
            (p.bbox, p.reach) = p.lp_bounding_box()?;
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
            return Err(DimensionError {
                what: "box (at least 1 interval)",
                expected: 1,
                found: 0,
            }
            .into());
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
            reach: Vec::new(),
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

    /// A box containing the set: exact for boxes ([`Polytope::is_box`]); otherwise the bounds certified by the
    /// dual solutions of the coordinate LPs (rigorous, see the module docs), widened by [`BBOX_PAD`] (relative).
    pub fn bounding_box(&self) -> &[Interval] {
        &self.bbox
    }

    /// `Some(box)` when the set is exactly a box: built by [`Polytope::from_box`], or every row is exactly
    /// $\pm e_j$ with both signs present for every coordinate (redundant rows allowed: the tightest bounds).
    pub fn is_box(&self) -> Option<&[Interval]> {
        self.is_box.then_some(&self.bbox[..])
    }

    /// Whether $z$ satisfies every row within `tol * (1 + |b_k| + sum_j |A_kj z_j|)`.
    ///
    /// The test is evaluated on the row divided by its largest $|A_{kj}|$ (the same inequality in exact
    /// arithmetic, with every term divided by that number), so no row product overflows: `false` when `z` has
    /// the wrong length or a non-finite entry, or when a normalised product or sum is not finite. A zero row
    /// holds iff $-b_k \le$ `tol * (1 + |b_k|)`.
    ///
    /// ```
    /// use rcbf_runtime::Polytope;
    ///
    /// // [-1, 0] written with a huge first row: 2 * f64::MAX overflows, but 2 is still outside.
    /// let p = Polytope::new(1, vec![f64::MAX, -1.0], vec![0.0, 1.0]).unwrap();
    /// assert!(p.contains(&[-0.5], 0.0) && !p.contains(&[2.0], 1e-9));
    /// assert!(!p.contains(&[f64::NEG_INFINITY], 1e-9) && !p.contains(&[f64::NAN], 1e-9));
    /// ```
    pub fn contains(&self, z: &[f64], tol: f64) -> bool {
        self.rows_hold(z, tol, RowScale::Original)
    }

    /// Whether every row holds at `z` within `tol` relative (see [`Polytope::contains`]; `Normalised`: the
    /// absolute term `1` is taken in the units of the normalised row).
    fn rows_hold(&self, z: &[f64], tol: f64, scale: RowScale) -> bool {
        z.len() == self.dim
            && z.iter().all(|v| v.is_finite())
            && self
                .a
                .chunks_exact(self.dim)
                .zip(&self.b)
                .all(|(row, &bk)| row_holds(row, bk, z, tol, scale))
    }

    /// $\min_{z} c^\top z$ over the set: for a box the closed form $\sum_j \min(c_j \underline z_j, c_j
    /// \overline z_j)$ with outward rounding (a rigorous lower bound); otherwise an LP solved by Clarabel (accurate
    /// to Clarabel's tolerance, about `1e-10` relative; not rigorous). Computed with `c` scaled to largest
    /// entry 1 and multiplied back, so that a minimum beyond the range of `f64` is `-inf` or `inf`, not NaN.
    ///
    /// Errors: [`PolytopeError::Dimension`] when `c.len() != dim`, [`PolytopeError::NonFinite`],
    /// [`PolytopeError::Solver`] when Clarabel does not report `Solved`.
    pub fn min_linear(&self, c: &[f64]) -> Result<f64, PolytopeError> {
        let n = self.dim;
        DimensionError::check("c", n, c.len())?;
        if let Some(k) = c.iter().position(|v| !v.is_finite()) {
            return Err(PolytopeError::NonFinite {
                what: format!("c[{k}]"),
            });
        }
        // c is scaled to largest entry 1 and the sum multiplied back at the end: with entries near f64::MAX
        // the terms would overflow to +inf and -inf, and their sum be NaN.
        let cmax = c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if cmax == 0.0 {
            return Ok(0.0);
        }
        if self.is_box {
            let scale = Interval::point(cmax);
            let mut acc = Interval::ZERO;
            for (&cj, iv) in c.iter().zip(&self.bbox) {
                acc = acc + Interval::point(cj) / scale * *iv;
            }
            return Ok((acc * scale).lo);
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
        // Clarabel's tolerances are partly absolute: a tiny c (1e-8, say) left its optimum off by a third. The
        // LP is solved with the scaled c (same minimiser).
        let cn: Vec<f64> = c.iter().map(|v| v / cmax).collect();
        let mut solver = DefaultSolver::new(&p, &cn, &a, &self.b, &cones, lp_settings(LP_TOL))
            .map_err(solver_error)?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved => Ok(cmax
                * cn.iter()
                    .zip(&solver.solution.x)
                    .map(|(c, x)| c * x)
                    .sum::<f64>()),
            other => Err(PolytopeError::Solver {
                status: format!("{other:?}"),
            }),
        }
    }
}

/// How [`row_holds`] scales the absolute term of its tolerance.
#[derive(Clone, Copy)]
enum RowScale {
    /// `tol * (1 + |b_k| + mag)` in the units of the row as given ([`Polytope::contains`]).
    Original,
    /// The same with the row divided by its largest `|entry|` first (scale-invariant).
    Normalised,
}

/// The largest absolute entry.
fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// Whether `row . z <= bk` within the tolerance of [`Polytope::contains`] (`scale` chooses the units of its
/// absolute term), evaluated on the row divided by its largest `|entry|`; `false` on a non-finite
/// intermediate. A normalised right-hand side of `+inf` holds (the row bounds `z` beyond the range of `f64`).
fn row_holds(row: &[f64], bk: f64, z: &[f64], tol: f64, scale: RowScale) -> bool {
    let m = max_abs(row);
    if m == 0.0 {
        return -bk <= tol * (1.0 + bk.abs());
    }
    let (mut s, mut mag) = (0.0f64, 0.0f64);
    for (a, x) in row.iter().zip(z) {
        let p = (a / m) * x;
        s += p;
        mag += p.abs();
    }
    if !(s.is_finite() && mag.is_finite()) {
        return false;
    }
    let bn = bk / m;
    if bn == f64::INFINITY {
        return true;
    }
    if !bn.is_finite() {
        return false;
    }
    let one = match scale {
        RowScale::Original => 1.0 / m,
        RowScale::Normalised => 1.0,
    };
    let slack = if tol == 0.0 {
        0.0
    } else {
        tol * one + tol * (bn.abs() + mag)
    };
    s - bn <= slack
}
