//! What the controller and the filter accept as a vector or a matrix: slices, arrays, `Vec<f64>` and nalgebra's
//! types, with no allocation per step.
//!
//! **Vectors** — the state $x$, the reference or nominal input, the input written back, the input whose
//! margins are asked for — are taken as any [`AsSlice`] (read) or [`AsSliceMut`] (written): `[f64]`,
//! `[f64; N]`, `Vec<f64>`, and every nalgebra column vector whose entries are contiguous in memory —
//! `DVector`, `SVector` (`Vector2`, `Vector3`, ...), and their views with unit stride (`rows(..)`, `fixed_rows`,
//! a matrix's `column(j)`). A method borrows the entries where they are, so a control step with nalgebra
//! vectors allocates exactly as little as one with slices (nothing, with the dense solver). A view whose
//! entries are not one slice (a row of a matrix, `rows_with_step`) does not implement the traits: copying it
//! would be an allocation the caller should see; nor do row vectors, which nalgebra's vectors are not.
//!
//! **Matrices** — the data $A$ of a polytope $\{z : A z \le b\}$ ([`Polytope::from_matrix`]) and a constant
//! cost $H$ ([`Cost::from_matrix`](crate::Cost::from_matrix)) — are taken as nalgebra matrices of any storage
//! (owned, static, views with any strides) and read by index `(row, column)`, so their layout does not
//! matter. The runtime stores its matrices row-major (row `i` at `i * columns ..`), as [`Polytope::new`] and
//! [`Cost::Constant`](crate::Cost::Constant) take them; nalgebra stores column-major. The conversion copies
//! once, when the set or the cost is built, never in a step.
//!
//! The nalgebra types must come from the nalgebra the runtime is built with; it is re-exported as
//! `rcbf_runtime::nalgebra` (and `rcbf::nalgebra`) so that a user can name exactly that version.

use nalgebra::{Dim, IsContiguous, Matrix, RawStorage, RawStorageMut, U1};

use crate::polytope::{Polytope, PolytopeError};

/// A vector of `f64` whose entries are one contiguous slice, read in place (see the module documentation for
/// the types that implement it).
pub trait AsSlice {
    /// The entries, in order.
    fn as_f64_slice(&self) -> &[f64];
}

/// A vector of `f64` whose entries are one contiguous slice, written in place (see the module documentation
/// for the types that implement it).
pub trait AsSliceMut {
    /// The entries, in order, for writing.
    fn as_f64_slice_mut(&mut self) -> &mut [f64];
}

impl AsSlice for [f64] {
    fn as_f64_slice(&self) -> &[f64] {
        self
    }
}

impl AsSliceMut for [f64] {
    fn as_f64_slice_mut(&mut self) -> &mut [f64] {
        self
    }
}

impl<const N: usize> AsSlice for [f64; N] {
    fn as_f64_slice(&self) -> &[f64] {
        self
    }
}

impl<const N: usize> AsSliceMut for [f64; N] {
    fn as_f64_slice_mut(&mut self) -> &mut [f64] {
        self
    }
}

impl AsSlice for Vec<f64> {
    fn as_f64_slice(&self) -> &[f64] {
        self
    }
}

impl AsSliceMut for Vec<f64> {
    fn as_f64_slice_mut(&mut self) -> &mut [f64] {
        self
    }
}

impl<T: AsSlice + ?Sized> AsSlice for &T {
    fn as_f64_slice(&self) -> &[f64] {
        (**self).as_f64_slice()
    }
}

impl<T: AsSlice + ?Sized> AsSlice for &mut T {
    fn as_f64_slice(&self) -> &[f64] {
        (**self).as_f64_slice()
    }
}

impl<T: AsSliceMut + ?Sized> AsSliceMut for &mut T {
    fn as_f64_slice_mut(&mut self) -> &mut [f64] {
        (**self).as_f64_slice_mut()
    }
}

/// nalgebra column vectors with contiguous entries: owned (`DVector`, `SVector`) and unit-stride views.
impl<D: Dim, S: RawStorage<f64, D, U1> + IsContiguous> AsSlice for Matrix<f64, D, U1, S> {
    fn as_f64_slice(&self) -> &[f64] {
        self.as_slice()
    }
}

/// nalgebra column vectors with contiguous, writable entries: owned (`DVector`, `SVector`) and unit-stride
/// mutable views.
impl<D: Dim, S: RawStorageMut<f64, D, U1> + IsContiguous> AsSliceMut for Matrix<f64, D, U1, S> {
    fn as_f64_slice_mut(&mut self) -> &mut [f64] {
        self.as_mut_slice()
    }
}

/// The entries of `a`, row-major: row `i` at `i * a.ncols() ..` (the layout of the runtime's matrices), read
/// by index whatever the storage of `a`.
pub(crate) fn row_major<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    a: &Matrix<f64, R, C, S>,
) -> Vec<f64> {
    let (rows, cols) = a.shape();
    let mut out = Vec::with_capacity(rows * cols);
    for i in 0..rows {
        for j in 0..cols {
            out.push(a[(i, j)]);
        }
    }
    out
}

impl Polytope {
    /// The polytope $\{z : A z \le b\}$ from a nalgebra matrix $A$ (`rows x dim`, any storage: the entries are
    /// read by index and converted to the row-major layout of [`Polytope::new`]) and a right-hand side `b` of
    /// `rows` entries (a slice, an array, a `Vec` or a nalgebra vector). Exactly
    /// `Polytope::new(a.ncols(), A row-major, b)`, with its validation and errors.
    ///
    /// ```
    /// use rcbf_runtime::nalgebra::{Matrix3x2, Vector3};
    /// use rcbf_runtime::Polytope;
    ///
    /// // The triangle z0 >= 0, z1 >= 0, z0 + z1 <= 1.
    /// let a = Matrix3x2::new(-1.0, 0.0, 0.0, -1.0, 1.0, 1.0);
    /// let t = Polytope::from_matrix(&a, &Vector3::new(0.0, 0.0, 1.0)).unwrap();
    /// assert_eq!(t.a(), &[-1.0, 0.0, 0.0, -1.0, 1.0, 1.0]);
    /// assert_eq!(t, Polytope::new(2, t.a().to_vec(), vec![0.0, 0.0, 1.0]).unwrap());
    /// ```
    pub fn from_matrix<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
        a: &Matrix<f64, R, C, S>,
        b: &(impl AsSlice + ?Sized),
    ) -> Result<Polytope, PolytopeError> {
        Polytope::new(a.ncols(), row_major(a), b.as_f64_slice().to_vec())
    }
}
