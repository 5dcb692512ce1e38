//! The linear algebra of the runtime, on nalgebra: the Cholesky factorisation with a relative pivot test (the
//! objective of the dense solver, the cost of the robust QP), triangular solves with a factor kept in a
//! row-major buffer (the dense solver's $R$), and the LU factorisation with a pivot floor (the vertex systems
//! of a polytope).
//!
//! **No allocation.** A control step factorises the cost matrix and solves with triangular factors at every
//! period, and `tests/alloc.rs` finds no allocation in it. nalgebra's factorisations consume an owned matrix;
//! [`Cholesky`] owns one buffer, sized once by [`Cholesky::with_capacity`], and lends it to nalgebra for each
//! factorisation: the `Vec` moves into a `DMatrix` and back, neither copied nor reallocated, and a smaller
//! matrix reuses the same capacity (matrices up to `4 x 4` are factorised on the stack, see "Small sizes",
//! and only the factor is stored in the buffer). The triangular solves work in place on views of the caller's buffers.
//! The LU factorisation allocates: it serves [`crate::polytope::Polytope::vertices`], which returns a
//! freshly allocated list anyway and is never part of a control step.
//!
//! **Row-major data, column-major work.** The solvers keep their matrices row-major (row `i` at `i * ld ..`,
//! `ld` at least the number of columns). nalgebra's `axpy` on a vector view whose row stride is not 1 loops
//! over the view's memory span instead of its length and so reads and writes out of bounds (nalgebra issue
//! 1616, open; the code is the same in 0.33 and 0.35), and its column-oriented triangular solves and factorisations are built on that
//! `axpy`. So every matrix that nalgebra updates column by column here has unit row stride: [`Cholesky`]
//! copies its input into its own column-major buffer, and a row-major triangular factor reaches nalgebra
//! as the column-major view of its transpose (the same memory), solved with the variant that fits.
//!
//! **Small sizes.** nalgebra's dynamic-size routines create a view, with its checks, for every column operation;
//! on the QPs of a control step (one to three inputs and a relaxation) that overhead exceeds the arithmetic.
//! Up to `4 x 4` the Cholesky factorisation and the inverse therefore run on nalgebra's fixed-size matrices,
//! on the stack, where the sizes are constants. Measured with callgrind (instruction
//! counts, which the load of the machine does not change): on an ACC-sized QP ($n = 2$: one input and the
//! relaxation) `DenseQp::set_objective` took about 1190 instructions with the hand-written loops this module
//! replaces, 1540 on the dynamic-size path and 1120 on the fixed-size one (at $n = 3$: 2050, 2520, 1810); over
//! the control steps of `tests/alloc.rs` (ACC, rCLF/rCBF-MM and -L, and the safety filter, release build) the
//! runtime executes the same number of instructions as before, to within 0.001 %.
//!
//! **What stays outside.** The dense solver updates the factors $J$ and $R$ of its active set by Givens
//! rotations when a row enters or leaves (see [`crate::dense`]). nalgebra offers no such update of a QR
//! factorisation (its `Cholesky::insert_column` and `remove_column` return a new, freshly allocated factor), and
//! its `GivensRotation::cancel_y` forms $\sqrt{a^2 + b^2}$ without scaling, which overflows to infinity for
//! $|a| \gtrsim 10^{154}$ and underflows to a zero divisor for $|a|, |b| \lesssim 10^{-162}$ (the test
//! `nalgebra_givens_leaves_the_range_that_hypot_keeps` below pins both), while the dense solver's rotations,
//! built on `f64::hypot`, take data across the whole range of `f64`. Those two rotation loops stay
//! hand-written in `dense/active_set.rs`.

use nalgebra::{DMatrix, DMatrixView, Dyn, MatrixView, MatrixViewMut, SMatrix, VecStorage, LU};

/// A matrix view with run-time strides.
type View<'a> = MatrixView<'a, f64, Dyn, Dyn, Dyn, Dyn>;

/// A mutable matrix view with run-time strides.
type ViewMut<'a> = MatrixViewMut<'a, f64, Dyn, Dyn, Dyn, Dyn>;

/// The transpose of the `n x n` matrix stored row-major in `data` with row stride `ld`, as a column-major view
/// (unit row stride, column stride `ld`): the same memory.
fn transposed(data: &[f64], n: usize, ld: usize) -> View<'_> {
    View::from_slice_with_strides_generic(data, Dyn(n), Dyn(n), Dyn(1), Dyn(ld))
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
    /// Work space of [`Cholesky::inverse_transpose_into`].
    work: Vec<f64>,
    n: usize,
}

impl Cholesky {
    /// Storage for matrices up to `cap x cap`.
    pub(crate) fn with_capacity(cap: usize) -> Cholesky {
        Cholesky {
            buf: Vec::with_capacity(cap * cap),
            work: Vec::with_capacity(cap * cap),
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
        // Fixed sizes up to 4 (module documentation, "Small sizes").
        match n {
            1 => factor_fixed::<1>(a, ld, &mut self.buf),
            2 => factor_fixed::<2>(a, ld, &mut self.buf),
            3 => factor_fixed::<3>(a, ld, &mut self.buf),
            4 => factor_fixed::<4>(a, ld, &mut self.buf),
            _ => {
                let mut buf = std::mem::take(&mut self.buf);
                buf.clear();
                // Column-major, entry (i, k) at k * n + i.
                for k in 0..n {
                    buf.extend((0..n).map(|i| a[i * ld + k]));
                }
                let m = DMatrix::from_data(VecStorage::new(Dyn(n), Dyn(n), buf));
                let l = nalgebra::Cholesky::new_unchecked(m).unpack_dirty();
                self.buf = l.data.into();
            }
        }
        self.n = n;
        let l = self.l();
        for j in 0..n {
            let ajj = a[j * ld + j];
            let mut d = ajj;
            for k in 0..j {
                d -= l[(j, k)] * l[(j, k)];
            }
            if d.is_nan() || d <= rel_pivot * ajj {
                return Err(NotPositiveDefinite { column: j });
            }
        }
        Ok(())
    }

    /// The factor $L$ of the last [`Cholesky::factor`] (`n x n`; only its lower triangle is meaningful).
    pub(crate) fn l(&self) -> DMatrixView<'_, f64> {
        DMatrixView::from_slice(&self.buf, self.n, self.n)
    }

    /// Writes $L^{-\top}$ (upper triangular) row-major into `out` with row stride `ld`: $X = L^{-1}$ from the
    /// solve $L X = I$ in the work space, column-major, so that column $i$ of $X$ is row $i$ of $L^{-\top}$ and
    /// is copied as a block. (Solving into a strided view of `out` instead gave the same instruction count at
    /// `n = 2` and about 400 more at `n = 5`, under callgrind.)
    pub(crate) fn inverse_transpose_into(&mut self, out: &mut [f64], ld: usize) {
        let n = self.n;
        match n {
            1 => return inverse_transpose_fixed::<1>(&self.buf, out, ld),
            2 => return inverse_transpose_fixed::<2>(&self.buf, out, ld),
            3 => return inverse_transpose_fixed::<3>(&self.buf, out, ld),
            4 => return inverse_transpose_fixed::<4>(&self.buf, out, ld),
            _ => {}
        }
        let mut work = std::mem::take(&mut self.work);
        work.clear();
        work.resize(n * n, 0.0);
        let mut x = DMatrix::from_data(VecStorage::new(Dyn(n), Dyn(n), work));
        x.fill_diagonal(1.0);
        self.l().solve_lower_triangular_unchecked_mut(&mut x);
        let work: Vec<f64> = x.data.into();
        for (i, col) in work.chunks_exact(n.max(1)).enumerate() {
            out[i * ld..i * ld + n].copy_from_slice(col);
        }
        self.work = work;
    }
}

/// [`Cholesky::factor`] for `N x N` on nalgebra's fixed-size matrices (module documentation, "Small sizes"): the
/// factor, column-major, into `buf`.
fn factor_fixed<const N: usize>(a: &[f64], ld: usize, buf: &mut Vec<f64>) {
    let m = SMatrix::<f64, N, N>::from_fn(|i, k| a[i * ld + k]);
    let l = nalgebra::Cholesky::new_unchecked(m).unpack_dirty();
    buf.clear();
    buf.extend_from_slice(l.as_slice());
}

/// [`Cholesky::inverse_transpose_into`] for the `N x N` factor `l` (column-major) on fixed-size matrices.
fn inverse_transpose_fixed<const N: usize>(l: &[f64], out: &mut [f64], ld: usize) {
    let l = SMatrix::<f64, N, N>::from_column_slice(l);
    let mut x = SMatrix::<f64, N, N>::identity();
    l.solve_lower_triangular_unchecked_mut(&mut x);
    for (i, col) in x.as_slice().chunks_exact(N).enumerate() {
        out[i * ld..i * ld + N].copy_from_slice(col);
    }
}

/// Solves $U x = b$ in place for the upper triangular `q x q` matrix $U$ stored row-major in `u` with row
/// stride `ld` (its strict lower triangle is not read); `x` holds $b$ on entry. A zero pivot gives infinities
/// or NaN, never a panic.
pub(crate) fn solve_upper(u: &[f64], q: usize, ld: usize, x: &mut [f64]) {
    if q == 0 {
        return;
    }
    // U = (U^T)^T with U^T lower triangular and column-major in the same memory.
    transposed(u, q, ld).tr_solve_lower_triangular_unchecked_mut(&mut column_mut(x));
}

/// Solves $U^\top x = b$ in place, $U$ as for [`solve_upper`].
pub(crate) fn solve_upper_transposed(u: &[f64], q: usize, ld: usize, x: &mut [f64]) {
    if q == 0 {
        return;
    }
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
    fn cholesky_factor_and_the_failing_column() {
        // A = [4 2 0; 2 5 1; 0 1 3], row-major with stride 4.
        let a = [4.0, 2.0, 0.0, 9.9, 2.0, 5.0, 1.0, 9.9, 0.0, 1.0, 3.0, 9.9];
        let mut c = Cholesky::with_capacity(4);
        c.factor(&a, 3, 4, 1e-15).unwrap();
        let l = c.l();
        assert_eq!((l[(0, 0)], l[(1, 0)], l[(1, 1)]), (2.0, 1.0, 2.0));
        // L L^T = A, to rounding.
        for i in 0..3 {
            for k in 0..=i {
                let v: f64 = (0..=k).map(|j| l[(i, j)] * l[(k, j)]).sum();
                assert!((v - a[i * 4 + k]).abs() < 1e-14, "{i} {k} {v}");
            }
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

    /// Both paths, fixed-size (up to 4) and dynamic: L L^T = A and L^T J0 = I, with J0 row-major in a wider buffer.
    #[test]
    fn factor_and_inverse_at_every_size() {
        let mut c = Cholesky::with_capacity(7);
        for n in 1..=7 {
            // A = B B^T + I with B_ik = sin(1 + i + 2k).
            let b = |i: usize, k: usize| ((1 + i + 2 * k) as f64).sin();
            let ld = 8;
            let mut a = vec![0.0; n * ld];
            for i in 0..n {
                for k in 0..n {
                    a[i * ld + k] =
                        (0..n).map(|j| b(i, j) * b(k, j)).sum::<f64>() + f64::from(i == k);
                }
            }
            c.factor(&a, n, ld, 1e-15).unwrap();
            let mut j0 = vec![f64::NAN; n * ld];
            c.inverse_transpose_into(&mut j0, ld);
            let l = c.l();
            for i in 0..n {
                for k in 0..=i {
                    let v: f64 = (0..=k).map(|j| l[(i, j)] * l[(k, j)]).sum();
                    assert!((v - a[i * ld + k]).abs() < 1e-12, "n = {n}: {i} {k} {v}");
                }
            }
            for i in 0..n {
                for k in 0..n {
                    // (L^T J0)_ik = sum_j L_ji J0_jk.
                    let v: f64 = (i..n).map(|j| l[(j, i)] * j0[j * ld + k]).sum();
                    let want = f64::from(i == k);
                    assert!((v - want).abs() < 1e-12, "n = {n}: {i} {k} {v}");
                    if i > k {
                        assert_eq!(j0[i * ld + k], 0.0, "n = {n}");
                    }
                }
            }
        }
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
