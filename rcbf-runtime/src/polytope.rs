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

use std::fmt;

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

/// Pivots of the normalised square systems of [`Polytope::vertices`] below this count as singular (`64 eps`:
/// with iterative refinement, systems up to a condition number of about `1e14` are still solved accurately).
const PIVOT_TOL: f64 = 64.0 * f64::EPSILON;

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
    /// Clarabel reported an optimum, but its answer fails the a posteriori check in `f64` (see the module
    /// docs): the dual certificate of a coordinate bound has a non-finite value or a residual above
    /// [`CERT_RESIDUAL_TOL`] (so neither boundedness nor the bounding box is proven: the set may be unbounded
    /// or too badly scaled), or no optimal point satisfies the rows within [`LP_FEAS_TOL`] (nonemptiness is not
    /// shown).
    Unverified {
        /// The coordinate whose LP failed the check.
        coordinate: usize,
        /// What failed, e.g. `"dual certificate residual 3.1e-2 above 1e-6"`.
        reason: String,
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
            PolytopeError::Unverified { coordinate, reason } => write!(
                f,
                "polytope bounding box along coordinate {coordinate} could not be verified \
                 (boundedness and bounds not proven): {reason}"
            ),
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

    /// The certified, padded bounding box and the hull of the LP optima (module docs): structural checks of
    /// zero rows and columns, then for every coordinate two Clarabel LPs on the normalised rows (one solver,
    /// `q` updated in place), each checked a posteriori through its dual solution.
    // Column-major assembly indexes `a` and the kept rows by the same row index.
    #[allow(clippy::needless_range_loop)]
    fn lp_bounding_box(&self) -> Result<(Vec<Interval>, Vec<Interval>), PolytopeError> {
        let n = self.dim;
        // Rows kept for the LP, with their normalisation (largest |entry|).
        let mut keep: Vec<(usize, f64)> = Vec::new();
        for (k, (row, &bk)) in self.a.chunks_exact(n).zip(&self.b).enumerate() {
            let m = max_abs(row);
            if m == 0.0 {
                if bk < 0.0 {
                    return Err(PolytopeError::Empty);
                }
                continue; // 0 z <= b_k with b_k >= 0: vacuous.
            }
            let bn = bk / m;
            if bn == f64::INFINITY {
                continue; // constrains z only beyond the range of f64: dropping it enlarges the set.
            }
            if !bn.is_finite() {
                return Err(PolytopeError::NonFinite {
                    what: format!("b[{k}] / max_j |a[{k}][j]| (overflow)"),
                });
            }
            keep.push((k, m));
        }
        let cols: Vec<usize> = (0..n)
            .filter(|&j| keep.iter().any(|&(k, _)| self.a[k * n + j] != 0.0))
            .collect();
        // A coordinate that no kept row involves: unbounded (once the LPs of the others show nonemptiness).
        let free = (0..n).find(|j| !cols.contains(j));
        if cols.is_empty() {
            return Err(PolytopeError::Unbounded { coordinate: 0 });
        }
        let (r, nc) = (keep.len(), cols.len());
        let mut colptr = Vec::with_capacity(nc + 1);
        let mut rowval = Vec::with_capacity(nc * r);
        let mut nzval = Vec::with_capacity(nc * r);
        colptr.push(0);
        for &j in &cols {
            for (i, &(k, m)) in keep.iter().enumerate() {
                rowval.push(i);
                nzval.push(self.a[k * n + j] / m);
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(r, nc, colptr, rowval, nzval);
        let b: Vec<f64> = keep.iter().map(|&(k, m)| self.b[k] / m).collect();
        let p = CscMatrix::zeros((nc, nc));
        let mut q = vec![0.0; nc];
        let cones = [SupportedConeT::NonnegativeConeT(r)];
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, lp_settings(LP_TOL))
            .map_err(solver_error)?;
        // For coordinate j: the duals and optimal points of min z_j (side 0) and max z_j (side 1).
        let mut duals: Vec<[Vec<f64>; 2]> = Vec::with_capacity(nc);
        let mut points: Vec<Vec<f64>> = Vec::with_capacity(2 * nc);
        let mut reach = vec![Interval::ZERO; n];
        for (jj, &j) in cols.iter().enumerate() {
            let mut ends = [0.0; 2];
            let mut zs: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
            for (e, sign) in [(0usize, 1.0f64), (1, -1.0)] {
                q.iter_mut().for_each(|v| *v = 0.0);
                q[jj] = sign;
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
                    SolverStatus::Solved => {
                        ends[e] = solver.solution.x[jj];
                        zs[e] = solver.solution.z.clone();
                        let mut x = vec![0.0; n];
                        for (c, &jc) in cols.iter().enumerate() {
                            x[jc] = solver.solution.x[c];
                        }
                        points.push(x);
                    }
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
            reach[j] = Interval::new(ends[0].min(ends[1]), ends[0].max(ends[1]));
            duals.push(zs);
        }
        if let Some(j) = free {
            return Err(PolytopeError::Unbounded { coordinate: j });
        }
        // Nonempty within LP_FEAS_TOL: some optimal point satisfies every (normalised) row.
        if !points
            .iter()
            .any(|x| self.rows_hold(x, LP_FEAS_TOL, RowScale::Normalised))
        {
            return Err(PolytopeError::Unverified {
                coordinate: 0,
                reason: format!(
                    "no lp optimum satisfies the normalised rows within {LP_FEAS_TOL:e} \
                     (nonemptiness not shown)"
                ),
            });
        }
        // Dual certificates (module docs): side 0 (min z_j) has A^T z = -e_j, bounding -z_j; side 1 (max z_j)
        // has A^T z = e_j, bounding z_j. `u[j][e]` encloses y^T b above, `res[j][e]` the l1 norm of r above.
        let mut u = vec![[0.0f64; 2]; n];
        let mut res = vec![[0.0f64; 2]; n];
        let (mut rho, mut umax) = (0.0f64, 0.0f64);
        for (jj, &j) in cols.iter().enumerate() {
            for e in 0..2 {
                let t = if e == 0 { -1.0 } else { 1.0 };
                // Multipliers of the original rows; any y >= 0 is a valid certificate, so rounding here is free.
                let y: Vec<(usize, f64)> = keep
                    .iter()
                    .zip(&duals[jj][e])
                    .map(|(&(k, m), &zk)| (k, zk.max(0.0) / m))
                    .filter(|&(_, yk)| yk != 0.0)
                    .collect();
                let mut l1 = Interval::ZERO;
                for i in 0..n {
                    let mut ri = Interval::point(if i == j { -t } else { 0.0 });
                    for &(k, yk) in &y {
                        ri = ri + Interval::point(yk) * Interval::point(self.a[k * n + i]);
                    }
                    l1 = l1 + Interval::point(ri.mag());
                }
                let mut yb = Interval::ZERO;
                for &(k, yk) in &y {
                    yb = yb + Interval::point(yk) * Interval::point(self.b[k]);
                }
                let (uj, rj) = (yb.hi, l1.hi);
                if !(uj.is_finite() && rj.is_finite()) {
                    return Err(PolytopeError::Unverified {
                        coordinate: j,
                        reason: "non-finite dual certificate (overflow or NaN)".to_string(),
                    });
                }
                if rj > CERT_RESIDUAL_TOL {
                    return Err(PolytopeError::Unverified {
                        coordinate: j,
                        reason: format!(
                            "dual certificate residual {rj:.1e} above {CERT_RESIDUAL_TOL:e}"
                        ),
                    });
                }
                u[j][e] = uj;
                res[j][e] = rj;
                rho = rho.max(rj);
                umax = umax.max(uj);
            }
        }
        // |z|_inf <= U + rho |z|_inf for every point, hence |z|_inf <= U / (1 - rho) (rounded up).
        let zmax = (Interval::point(umax) / (Interval::ONE - Interval::point(rho))).hi;
        let mut bounds = vec![Interval::ZERO; n];
        for j in 0..n {
            let side = |e: usize| {
                (Interval::point(u[j][e]) + Interval::point(res[j][e]) * Interval::point(zmax)).hi
            };
            let (lo, hi) = (-side(0), side(1));
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(PolytopeError::Unverified {
                    coordinate: j,
                    reason: "non-finite certified bound".to_string(),
                });
            }
            if lo > hi {
                // Rigorous: no point satisfies both certified inequalities.
                return Err(PolytopeError::Empty);
            }
            bounds[j] = Interval::new(lo, hi);
        }
        let scale = bounds
            .iter()
            .fold(0.0f64, |a, iv| a.max(iv.lo.abs()).max(iv.hi.abs()));
        let pad = (Interval::point(BBOX_PAD) * (Interval::ONE + Interval::point(scale))).hi;
        for iv in &mut bounds {
            *iv = Interval::new(
                (Interval::point(iv.lo) - Interval::point(pad)).lo,
                (Interval::point(iv.hi) + Interval::point(pad)).hi,
            );
        }
        if bounds.iter().any(|iv| !iv.is_finite()) {
            return Err(PolytopeError::Unverified {
                coordinate: 0,
                reason: "non-finite padded bound".to_string(),
            });
        }
        Ok((bounds, reach))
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
    /// whose square system, normalised to largest entry 1 per row, is nonsingular (Gaussian elimination with
    /// partial pivoting; pivots below `64 eps` count as singular) gives a candidate. Each candidate is refined
    /// by two steps of iterative refinement with residuals computed in twice the working precision (FMA), so
    /// that it is accurate even next to rows of very different scales, and kept when it satisfies every row
    /// within [`VERTEX_TOL`] ([`Polytope::contains`]); candidates closer than `VERTEX_TOL * (1 + max |z|)` in
    /// max-norm are merged. Cost: [`Polytope::vertex_enumeration_cost`] systems — fine for `dim <= 6` and a few
    /// dozen rows.
    ///
    /// A posteriori check: every coordinate minimum and maximum of a polytope is attained at a vertex, so the
    /// list must reach Clarabel's coordinate optima from [`Polytope::new`] within
    /// `VERTEX_REACH_TOL * (1 + max_j |bbox_j|)` ([`VERTEX_REACH_TOL`]). If it does not (a vertex was lost, e.g.
    /// to a system too ill-conditioned for `f64`), the corners of [`Polytope::bounding_box`] are returned
    /// instead: points outside the set, but their hull contains it, so minima over them are conservative. The
    /// check is necessary, not sufficient: a lost vertex that is not extreme in any coordinate direction is
    /// not detected.
    pub fn vertices(&self) -> Vec<Vec<f64>> {
        if self.is_box {
            return self.bbox_corners();
        }
        let found = self.candidate_vertices();
        if self.vertices_reach(&found) {
            found
        } else {
            self.bbox_corners()
        }
    }

    /// The deduplicated corners of the bounding box.
    fn bbox_corners(&self) -> Vec<Vec<f64>> {
        let n = self.dim;
        let mut out: Vec<Vec<f64>> = Vec::new();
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
            push_vertex(z, &mut out);
        }
        out
    }

    /// Whether `v` reaches every coordinate optimum of the LPs (see [`Polytope::vertices`]).
    fn vertices_reach(&self, v: &[Vec<f64>]) -> bool {
        if v.is_empty() {
            return false;
        }
        let scale = 1.0 + self.bbox.iter().fold(0.0f64, |a, iv| a.max(iv.mag()));
        let tol = VERTEX_REACH_TOL * scale;
        self.reach.iter().enumerate().all(|(j, r)| {
            let lo = v.iter().map(|z| z[j]).fold(f64::INFINITY, f64::min);
            let hi = v.iter().map(|z| z[j]).fold(f64::NEG_INFINITY, f64::max);
            lo <= r.lo + tol && hi >= r.hi - tol
        })
    }

    /// The feasible basic solutions (see [`Polytope::vertices`]), before the a posteriori check.
    fn candidate_vertices(&self) -> Vec<Vec<f64>> {
        let n = self.dim;
        let mut out: Vec<Vec<f64>> = Vec::new();
        let r = self.rows();
        if n > r {
            return out;
        }
        // Normalised copies of the rows.
        let mut an = self.a.clone();
        let mut bn = self.b.clone();
        for (row, bk) in an.chunks_exact_mut(n).zip(bn.iter_mut()) {
            let m = max_abs(row);
            if m > 0.0 {
                row.iter_mut().for_each(|v| *v /= m);
                *bk /= m;
            }
        }
        let mut idx: Vec<usize> = (0..n).collect();
        let mut sys = vec![0.0; n * n];
        let mut lu = vec![0.0; n * n];
        let mut perm = vec![0usize; n];
        let mut rhs = vec![0.0; n];
        let mut z = vec![0.0; n];
        let mut d = vec![0.0; n];
        loop {
            for (i, &k) in idx.iter().enumerate() {
                sys[i * n..(i + 1) * n].copy_from_slice(&an[k * n..(k + 1) * n]);
                rhs[i] = bn[k];
            }
            lu.copy_from_slice(&sys);
            if lu_factor(n, &mut lu, &mut perm) {
                lu_solve(n, &lu, &perm, &rhs, &mut z);
                for _ in 0..2 {
                    if !z.iter().all(|v| v.is_finite()) {
                        break;
                    }
                    let res: Vec<f64> = (0..n)
                        .map(|i| residual(&sys[i * n..(i + 1) * n], rhs[i], &z))
                        .collect();
                    lu_solve(n, &lu, &perm, &res, &mut d);
                    if d.iter().all(|v| *v == 0.0) {
                        break;
                    }
                    z.iter_mut().zip(&d).for_each(|(z, d)| *z += d);
                }
                if self.contains(&z, VERTEX_TOL) {
                    push_vertex(z.clone(), &mut out);
                }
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
    /// to Clarabel's tolerance, about `1e-10` relative; not rigorous). Computed with `c` scaled to largest
    /// entry 1 and multiplied back, so that a minimum beyond the range of `f64` is `-inf` or `inf`, not NaN.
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

/// Appends `z` unless a vertex closer than `VERTEX_TOL * (1 + max |z|)` in max-norm is already there.
fn push_vertex(z: Vec<f64>, out: &mut Vec<Vec<f64>>) {
    let scale = 1.0 + max_abs(&z);
    let dup = out.iter().any(|w| {
        w.iter()
            .zip(&z)
            .all(|(a, b)| (a - b).abs() <= VERTEX_TOL * scale)
    });
    if !dup {
        out.push(z);
    }
}

/// `b - row . z`, with the products (FMA) and the sums compensated: as if computed in twice the working
/// precision, for iterative refinement.
fn residual(row: &[f64], b: f64, z: &[f64]) -> f64 {
    let (mut s, mut c) = (b, 0.0f64);
    for (&a, &x) in row.iter().zip(z) {
        let p = -a * x;
        let pe = (-a).mul_add(x, -p);
        let t = s + p;
        let bb = t - s;
        let se = (s - (t - bb)) + (p - bb);
        s = t;
        c += pe + se;
    }
    s + c
}

/// LU factorisation with partial pivoting of the `n x n` row-major `mat` (overwritten by the unit lower factor's
/// multipliers and the upper factor); `perm[i]` is the original row in position `i`. Returns `false` when a
/// pivot is below [`PIVOT_TOL`] (the rows are normalised to largest entry 1; NaN entries are never chosen as
/// pivots and give a non-finite solution, which the caller rejects).
fn lu_factor(n: usize, mat: &mut [f64], perm: &mut [usize]) -> bool {
    for (i, p) in perm.iter_mut().enumerate() {
        *p = i;
    }
    for col in 0..n {
        let (piv, pval) = (col..n)
            .map(|i| (i, mat[i * n + col].abs()))
            .fold((col, -1.0), |a, b| if b.1 > a.1 { b } else { a });
        if pval < PIVOT_TOL {
            return false;
        }
        if piv != col {
            for j in 0..n {
                mat.swap(col * n + j, piv * n + j);
            }
            perm.swap(col, piv);
        }
        let d = mat[col * n + col];
        for i in col + 1..n {
            let f = mat[i * n + col] / d;
            mat[i * n + col] = f;
            if f != 0.0 {
                for j in col + 1..n {
                    mat[i * n + j] -= f * mat[col * n + j];
                }
            }
        }
    }
    true
}

/// Solves `mat * x = rhs` with the factors of [`lu_factor`].
fn lu_solve(n: usize, lu: &[f64], perm: &[usize], rhs: &[f64], x: &mut [f64]) {
    for i in 0..n {
        let mut s = rhs[perm[i]];
        for j in 0..i {
            s -= lu[i * n + j] * x[j];
        }
        x[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for j in i + 1..n {
            s -= lu[i * n + j] * x[j];
        }
        x[i] = s / lu[i * n + i];
    }
}
