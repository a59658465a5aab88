//! Compressed-sparse-row access and the parallel sparse matrix-vector product.

use std::borrow::Cow;

use super::{CsrMatrix, SolveError};

/// Number of rows from which [`spmv`] runs in parallel.
pub const SPMV_PAR_ROWS: usize = 4096;

/// Rows per parallel task of [`spmv`] (the minimum chunk length). Small, so that the threads
/// finish a product together: each row is summed alone, so the split changes no result.
pub const SPMV_CHUNK_ROWS: usize = 256;

/// A borrowed CSR view with a zero-based row pointer.
///
/// Every entry of `indices` is less than `ncols` (what a `sprs` matrix guarantees; a view
/// built by hand must keep it): the products read the vector at these indices unchecked.
#[derive(Debug)]
pub(crate) struct CsrRef<'a> {
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// Row pointer, `nrows + 1` entries starting at 0.
    pub indptr: Cow<'a, [usize]>,
    /// Column index of every stored entry.
    pub indices: &'a [u32],
    /// Value of every stored entry.
    pub data: &'a [f64],
}

impl<'a> CsrRef<'a> {
    /// View of a matrix in CSR storage, `None` for CSC storage.
    pub fn new(a: &'a CsrMatrix) -> Option<Self> {
        if !a.is_csr() {
            return None;
        }
        Some(CsrRef::raw(a))
    }

    /// Raw compressed view regardless of the storage order (rows of a CSC matrix are columns).
    fn raw(a: &'a CsrMatrix) -> Self {
        CsrRef {
            nrows: a.rows(),
            ncols: a.cols(),
            indptr: a.proper_indptr(),
            indices: a.indices(),
            data: a.data(),
        }
    }

    /// Entries of row `i` as (column indices, values).
    #[inline]
    pub fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let (s, e) = (self.indptr[i], self.indptr[i + 1]);
        (&self.indices[s..e], &self.data[s..e])
    }

    /// `y = A x`, rows split across threads for large matrices. Sizes must agree.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        assert_eq!(x.len(), self.ncols);
        assert_eq!(y.len(), self.nrows);
        let rows = |first: usize, out: &mut [f64]| {
            for (k, yi) in out.iter_mut().enumerate() {
                let (cols, vals) = self.row(first + k);
                // SAFETY: every column index is below `ncols`, which `x` has (checked above).
                *yi = unsafe { super::vecops::sparse_dot(cols, vals, x) };
            }
        };
        if self.nrows < SPMV_PAR_ROWS {
            rows(0, y);
        } else {
            super::team::chunks_mut(y, SPMV_CHUNK_ROWS, rows);
        }
    }

    /// `r = b - A x`. Sizes must agree.
    pub fn residual(&self, x: &[f64], b: &[f64], r: &mut [f64]) {
        self.mul_vec(x, r);
        super::vecops::for_chunks(r, |o, rc| {
            let m = rc.len();
            for (ri, bi) in rc.iter_mut().zip(&b[o..o + m]) {
                *ri = bi - *ri;
            }
        });
    }
}

/// Runs `f` on a CSR view of `a`, converting a CSC matrix to CSR first (one copy).
pub(crate) fn with_csr<R>(a: &CsrMatrix, f: impl FnOnce(&CsrRef<'_>) -> R) -> R {
    if a.is_csr() {
        f(&CsrRef::raw(a))
    } else {
        let c = a.to_csr();
        f(&CsrRef::raw(&c))
    }
}

/// Sparse matrix-vector product `y = A x`, checking sizes.
///
/// For CSR storage the rows are split into chunks of [`SPMV_CHUNK_ROWS`] processed in parallel
/// by rayon once the matrix has at least [`SPMV_PAR_ROWS`] rows (smaller matrices are done
/// sequentially to avoid the scheduling overhead). Every row is summed sequentially in storage
/// order, so the result is bit-for-bit independent of the thread count. A matrix in CSC storage
/// is multiplied sequentially, column by column.
///
/// # Errors
///
/// [`SolveError::Dimension`] when `x.len() != a.cols()` or `y.len() != a.rows()`.
pub fn try_spmv(a: &CsrMatrix, x: &[f64], y: &mut [f64]) -> Result<(), SolveError> {
    if x.len() != a.cols() || y.len() != a.rows() {
        return Err(SolveError::Dimension(format!(
            "spmv: matrix is {}x{}, x has {} entries, y has {}",
            a.rows(),
            a.cols(),
            x.len(),
            y.len()
        )));
    }
    match CsrRef::new(a) {
        Some(m) => m.mul_vec(x, y),
        None => {
            // CSC: scatter column by column.
            y.fill(0.0);
            let indptr = a.proper_indptr();
            let (indices, data) = (a.indices(), a.data());
            for (j, xj) in x.iter().enumerate() {
                for p in indptr[j]..indptr[j + 1] {
                    y[indices[p] as usize] += data[p] * xj;
                }
            }
        }
    }
    Ok(())
}

/// Sparse matrix-vector product `y = A x` (parallel; see [`try_spmv`] for the details).
///
/// # Panics
///
/// When `x.len() != a.cols()` or `y.len() != a.rows()`. Use [`try_spmv`] to get an error
/// instead.
pub fn spmv(a: &CsrMatrix, x: &[f64], y: &mut [f64]) {
    if let Err(e) = try_spmv(a, x, y) {
        panic!("{e}");
    }
}
