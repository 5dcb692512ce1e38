//! The linear algebra of the runtime, on nalgebra: the Cholesky factorisation with a relative pivot test (the
//! objective of the dense solver, the cost of the robust QP), triangular solves with a factor kept in a
//! row-major buffer (the dense solver's $R$), and the LU factorisation with a pivot floor (the vertex systems
//! of a polytope).
//!
//! **No allocation.** A control step factorises the cost matrix and solves with triangular factors at every
//! period, and `tests/alloc.rs` finds no allocation in it. nalgebra's factorisations consume an owned matrix;
//! [`Cholesky`] owns one buffer, sized once by [`Cholesky::with_capacity`], and lends it to nalgebra for each
//! factorisation: the `Vec` moves into a `DMatrix` and back, neither copied nor reallocated, and a smaller
//! matrix reuses the same capacity. The triangular solves work in place on views of the caller's buffers.
//! The LU factorisation allocates: it serves [`crate::polytope::Polytope::vertices`], which returns a
//! freshly allocated list anyway and is never part of a control step.
//!
//! **Row-major data, column-major work.** The solvers keep their matrices row-major (row `i` at `i * ld ..`,
//! `ld` at least the number of columns). nalgebra's `axpy` on a vector view whose row stride is not 1 loops
//! over the view's memory span instead of its length and so reads and writes out of bounds (nalgebra issue
//! 1616, open in 0.33 to 0.35), and its column-oriented triangular solves and factorisations are built on that
//! `axpy`. So every matrix that nalgebra updates column by column here has unit row stride: [`Cholesky`]
//! copies its input into its own column-major buffer, and a row-major triangular factor reaches nalgebra
//! as the column-major view of its transpose (the same memory), solved with the variant that fits.
//!
//! **What stays outside.** The dense solver updates the factors $J$ and $R$ of its active set by Givens
//! rotations when a row enters or leaves (see [`crate::dense`]). nalgebra offers no such update of a QR
//! factorisation (its `Cholesky::insert_column` and `remove_column` return a new, freshly allocated factor), and
//! its `GivensRotation::cancel_y` forms $\sqrt{a^2 + b^2}$ without scaling, which overflows to infinity for
//! $|a| \gtrsim 10^{154}$ and underflows to a zero divisor for $|a|, |b| \lesssim 10^{-162}$ (the test
//! `nalgebra_givens_leaves_the_range_that_hypot_keeps` below pins both), while the dense solver's rotations,
//! built on `f64::hypot`, take data across the whole range of `f64`. Those two rotation loops stay
//! hand-written in `dense/active_set.rs`.

use nalgebra::{DMatrix, DMatrixView, Dyn, MatrixView, MatrixViewMut, VecStorage, LU};

/// A matrix view with run-time strides.
type View<'a> = MatrixView<'a, f64, Dyn, Dyn, Dyn, Dyn>;

/// A mutable matrix view with run-time strides.
type ViewMut<'a> = MatrixViewMut<'a, f64, Dyn, Dyn, Dyn, Dyn>;

/// The transpose of the `n x n` matrix stored row-major in `data` with row stride `ld`, as a column-major view
/// (unit row stride, column stride `ld`): the same memory.
fn transposed(data: &[f64], n: usize, ld: usize) -> View<'_> {
    View::from_slice_with_strides_generic(data, Dyn(n), Dyn(n), Dyn(1), Dyn(ld))
}

/// The mutable form of [`transposed`].
fn transposed_mut(data: &mut [f64], n: usize, ld: usize) -> ViewMut<'_> {
    ViewMut::from_slice_with_strides_generic(data, Dyn(n), Dyn(n), Dyn(1), Dyn(ld))
}

/// A column vector over a slice (unit stride), for nalgebra's in-place solves.
fn column_mut(x: &mut [f64]) -> ViewMut<'_> {
    let n = x.len();
    ViewMut::from_slice_with_strides_generic(x, Dyn(n), Dyn(1), Dyn(1), Dyn(n.max(1)))
}

/// The Cholesky factorisation met a pivot that is NaN or not above its relative floor
/// ([`Cholesky::factor`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct NotPositiveDefinite {
    /// The column of the failing pivot.
    pub(crate) column: usize,
}

/// The Cholesky factor $L$ ($A = L L^\top$) of a symmetric matrix of size up to the capacity, in storage
/// allocated once (module documentation).
#[derive(Clone, Debug)]
pub(crate) struct Cholesky {
    /// $L$, column-major `n x n`; the strict upper triangle holds whatever the factorisation left there.
    buf: Vec<f64>,
    n: usize,
}

impl Cholesky {
    /// Storage for matrices up to `cap x cap`.
    pub(crate) fn with_capacity(cap: usize) -> Cholesky {
        Cholesky {
            buf: Vec::with_capacity(cap * cap),
            n: 0,
        }
    }

    /// Factorises the symmetric `n x n` matrix stored row-major in `a` with row stride `ld` (its lower triangle
    /// is read) as $L L^\top$ with nalgebra, and tests
    /// every pivot: column $j$ fails when its pivot $d_j = a_{jj} - \sum_{k<j} l_{jk}^2$ is NaN or
    /// $d_j \le$ `rel_pivot` $\cdot\, a_{jj}$ (relative to the column's own diagonal entry: a variable on a much
    /// smaller scale than the others is no sign of near-singularity; a pivot lost to cancellation is). The first
    /// failing column is reported. No allocation when `a` fits the capacity.
    ///
    /// nalgebra's checked `Cholesky::new` only refuses a pivot that is not positive, and does not say which;
    /// so the factor is computed by `Cholesky::new_unchecked` (a non-positive pivot leaves NaN or infinity in
    /// the factor, never a panic) and each $d_j$ is recomputed from the factor with the operations and the order
    /// nalgebra uses (its column update subtracts $l_{jk}^2$ for $k = 0, 1, \dots$), so the test sees the
    /// pivot nalgebra took, to the bit.
    pub(crate) fn factor(
        &mut self,
        a: &[f64],
        n: usize,
        ld: usize,
        rel_pivot: f64,
    ) -> Result<(), NotPositiveDefinite> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        // Column-major: entry (i, k) at k * n + i.
        buf.extend((0..n * n).map(|e| a[(e % n) * ld + e / n]));
        let m = DMatrix::from_data(VecStorage::new(Dyn(n), Dyn(n), buf));
        let l = nalgebra::Cholesky::new_unchecked(m).unpack_dirty();
        self.buf = l.data.into();
        self.n = n;
        let l = self.l();
        for j in 0..n {
            let ajj = a[j * ld + j];
            let mut d = ajj;
            for k in 0..j {
                d -= l[(j, k)] * l[(j, k)];
            }
            // Not `d <= ...`: a NaN pivot must fail too.
            if d.partial_cmp(&(rel_pivot * ajj)) != Some(std::cmp::Ordering::Greater) {
                return Err(NotPositiveDefinite { column: j });
            }
        }
        Ok(())
    }

    /// The factor $L$ of the last [`Cholesky::factor`] (`n x n`; only its lower triangle is meaningful).
    pub(crate) fn l(&self) -> DMatrixView<'_, f64> {
        DMatrixView::from_slice(&self.buf, self.n, self.n)
    }

    /// Writes $L^{-\top}$ (upper triangular) row-major into `out` with row stride `ld`: column-major, the same
    /// memory holds $L^{-1}$, the solve $L X = I$.
    pub(crate) fn inverse_transpose_into(&self, out: &mut [f64], ld: usize) {
        let mut x = transposed_mut(out, self.n, ld);
        x.fill_with_identity();
        self.l().solve_lower_triangular_unchecked_mut(&mut x);
    }

    /// Solves $L L^\top x = b$ in place (`x` holds $b$ on entry).
    pub(crate) fn solve_in_place(&self, x: &mut [f64]) {
        let mut x = column_mut(x);
        let l = self.l();
        l.solve_lower_triangular_unchecked_mut(&mut x);
        l.tr_solve_lower_triangular_unchecked_mut(&mut x);
    }
}

/// Solves $U x = b$ in place for the upper triangular `q x q` matrix $U$ stored row-major in `u` with row
/// stride `ld` (its strict lower triangle is not read); `x` holds $b$ on entry. A zero pivot gives infinities
/// or NaN, never a panic.
pub(crate) fn solve_upper(u: &[f64], q: usize, ld: usize, x: &mut [f64]) {
    // U = (U^T)^T with U^T lower triangular and column-major in the same memory.
    transposed(u, q, ld).tr_solve_lower_triangular_unchecked_mut(&mut column_mut(x));
}

/// Solves $U^\top x = b$ in place, $U$ as for [`solve_upper`].
pub(crate) fn solve_upper_transposed(u: &[f64], q: usize, ld: usize, x: &mut [f64]) {
    transposed(u, q, ld).solve_lower_triangular_unchecked_mut(&mut column_mut(x));
}

/// The LU factorisation with partial pivoting of a square matrix (nalgebra's), accepted only when every pivot
/// is at least a given floor in magnitude.
pub(crate) struct Lu(LU<f64, Dyn, Dyn>);

impl Lu {
    /// Factorises the `n x n` matrix stored row-major in `a` (row stride `n`); `None` when a pivot, $|u_{jj}|$,
    /// is below `min_pivot` (or NaN). nalgebra picks as pivot the first entry of largest magnitude in the column
    /// and does not stop at a small one; the pivots are tested afterwards.
    pub(crate) fn factor(a: &[f64], n: usize, min_pivot: f64) -> Option<Lu> {
        let lu = LU::new(DMatrix::from_fn(n, n, |i, k| a[i * n + k]));
        let u = lu.u();
        u.diagonal()
            .iter()
            .all(|p| p.abs() >= min_pivot)
            .then_some(Lu(lu))
    }

    /// Solves $A x = b$: `x` receives the solution of `rhs` (both of length `n`).
    pub(crate) fn solve(&self, rhs: &[f64], x: &mut [f64]) {
        x.copy_from_slice(rhs);
        // Every pivot passed the floor, so the factor is invertible and the solve cannot refuse.
        let solved = self.0.solve_mut(&mut column_mut(x));
        debug_assert!(solved);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::linalg::givens::GivensRotation;
    use nalgebra::Vector2;

    #[test]
    fn cholesky_solves_and_reports_the_failing_column() {
        // A = [4 2 0; 2 5 1; 0 1 3], row-major with stride 4.
        let a = [4.0, 2.0, 0.0, 9.9, 2.0, 5.0, 1.0, 9.9, 0.0, 1.0, 3.0, 9.9];
        let mut c = Cholesky::with_capacity(4);
        c.factor(&a, 3, 4, 1e-15).unwrap();
        let l = c.l();
        assert_eq!((l[(0, 0)], l[(1, 0)], l[(1, 1)]), (2.0, 1.0, 2.0));
        let mut x = [2.0, 8.0, 4.0];
        c.solve_in_place(&mut x);
        // A (0, 1, 1) = (2, 6, 4): check A x = b to rounding.
        let ax = [
            4.0 * x[0] + 2.0 * x[1],
            2.0 * x[0] + 5.0 * x[1] + x[2],
            x[1] + 3.0 * x[2],
        ];
        for (v, b) in ax.iter().zip([2.0, 8.0, 4.0]) {
            assert!((v - b).abs() < 1e-14, "{ax:?}");
        }
        let mut jt = [0.0; 9];
        c.inverse_transpose_into(&mut jt, 3);
        // L^{-T} is upper triangular, with 1 / l_jj on its diagonal.
        assert_eq!((jt[3], jt[6], jt[7]), (0.0, 0.0, 0.0));
        assert_eq!((jt[0], jt[4]), (0.5, 0.5));
        // Indefinite in its second column; then a pivot that is positive but below the relative floor.
        let bad = [1.0, 2.0, 2.0, 1.0];
        assert_eq!(
            c.factor(&bad, 2, 2, 1e-15),
            Err(NotPositiveDefinite { column: 1 })
        );
        let thin = [1.0, 1.0, 1.0, 1.0 + 1e-15];
        assert!(c.factor(&thin, 2, 2, 0.0).is_ok());
        assert_eq!(
            c.factor(&thin, 2, 2, 1e-14),
            Err(NotPositiveDefinite { column: 1 })
        );
        let nan = [f64::NAN];
        assert_eq!(
            c.factor(&nan, 1, 1, 0.0),
            Err(NotPositiveDefinite { column: 0 })
        );
    }

    #[test]
    fn triangular_solves_on_row_major_storage() {
        // U = [2 1; 0 4] in a buffer of stride 3.
        let u = [2.0, 1.0, 7.0, 5.0, 4.0, 7.0];
        let mut x = [4.0, 8.0];
        solve_upper(&u, 2, 3, &mut x);
        assert_eq!(x, [1.0, 2.0]);
        let mut y = [2.0, 9.0];
        solve_upper_transposed(&u, 2, 3, &mut y);
        // U^T y = (2, 9): y0 = 1, y1 = (9 - 1) / 4.
        assert_eq!(y, [1.0, 2.0]);
    }

    #[test]
    fn lu_pivots_and_refuses_small_pivots() {
        let a = [0.0, 1.0, 1.0, 1.0];
        let lu = Lu::factor(&a, 2, 1e-14).unwrap();
        let mut x = [0.0; 2];
        lu.solve(&[2.0, 3.0], &mut x);
        assert_eq!(x, [1.0, 2.0]);
        let singular = [1.0, 1.0, 1.0, 1.0 + 1e-15];
        assert!(Lu::factor(&singular, 2, 64.0 * f64::EPSILON).is_none());
    }

    /// Why the dense solver keeps its own rotations (module documentation): nalgebra's leave the range of
    /// `f64` at both ends, `hypot` does not.
    #[test]
    fn nalgebra_givens_leaves_the_range_that_hypot_keeps() {
        for (a, b) in [(1e160f64, 1e160f64), (1e-170, 1e-170)] {
            let (rot, r) = GivensRotation::cancel_y(&Vector2::new(a, b)).unwrap();
            assert!(
                !(r.is_finite() && r != 0.0 && rot.c().is_finite()),
                "{a:e}: r = {r:e}, c = {:e}",
                rot.c()
            );
            let h = f64::hypot(a, b);
            assert!(h.is_finite() && h > 0.0 && (a / h).is_finite());
        }
    }
}
