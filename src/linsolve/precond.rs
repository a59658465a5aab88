//! Preconditioners of the native BiCGStab: Jacobi (inverse diagonal) and ILU(0).

use super::csr::{with_csr, CsrRef};
use super::vecops::for_chunks;
use super::{CsrMatrix, SolveError};

/// Which preconditioner [`BiCgStab`](super::BiCgStab) applies (from the right).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Preconditioner {
    /// No preconditioning.
    None,
    /// Jacobi: multiplication by the inverse diagonal. Cheap, parallel, and enough to undo a
    /// bad row scaling.
    Jacobi,
    /// Incomplete LU factorisation with zero fill-in on the matrix's own sparsity pattern
    /// (the default). Much stronger than Jacobi; its triangular solves are sequential.
    #[default]
    Ilu0,
    /// Smoothed-aggregation algebraic multigrid, one V-cycle per application
    /// ([`Amg`](super::Amg)): iterations nearly independent of the problem size, every stage
    /// parallel.
    Amg,
}

impl Preconditioner {
    /// Short name: `"none"`, `"jacobi"`, `"ilu0"` or `"amg"`.
    pub fn name(&self) -> &'static str {
        match self {
            Preconditioner::None => "none",
            Preconditioner::Jacobi => "jacobi",
            Preconditioner::Ilu0 => "ilu0",
            Preconditioner::Amg => "amg",
        }
    }
}

fn square_check(what: &str, a: &CsrMatrix) -> Result<(), SolveError> {
    if a.rows() != a.cols() {
        return Err(SolveError::Dimension(format!(
            "{what}: matrix is {}x{}, not square",
            a.rows(),
            a.cols()
        )));
    }
    Ok(())
}

fn apply_check(what: &str, n: usize, r: &[f64], z: &[f64]) -> Result<(), SolveError> {
    if r.len() != n || z.len() != n {
        return Err(SolveError::Dimension(format!(
            "{what}: preconditioner of size {n} applied to vectors of length {} and {}",
            r.len(),
            z.len()
        )));
    }
    Ok(())
}

/// Jacobi preconditioner: `z = D^-1 r` with `D` the diagonal of the matrix.
#[derive(Clone, Debug, Default)]
pub struct Jacobi {
    inv_diag: Vec<f64>,
}

impl Jacobi {
    /// Builds the preconditioner of `a`.
    ///
    /// # Errors
    ///
    /// [`SolveError::Dimension`] for a non-square matrix, [`SolveError::Preconditioner`] for a
    /// zero, missing or non-finite diagonal entry (the message names the row).
    pub fn new(a: &CsrMatrix) -> Result<Self, SolveError> {
        let mut j = Jacobi::default();
        j.update(a)?;
        Ok(j)
    }

    /// Rebuilds the preconditioner for `a`, reusing the allocation.
    ///
    /// # Errors
    ///
    /// As [`Jacobi::new`].
    pub fn update(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
        square_check("Jacobi", a)?;
        with_csr(a, |m| self.update_csr(m))
    }

    pub(crate) fn update_csr(&mut self, a: &CsrRef<'_>) -> Result<(), SolveError> {
        self.inv_diag.clear();
        self.inv_diag.reserve(a.nrows);
        for i in 0..a.nrows {
            let (cols, vals) = a.row(i);
            let d = match cols.binary_search(&i) {
                Ok(p) => vals[p],
                Err(_) => {
                    return Err(SolveError::Preconditioner(format!(
                        "Jacobi: row {i} has no diagonal entry"
                    )))
                }
            };
            let inv = 1.0 / d;
            if d == 0.0 || !d.is_finite() || !inv.is_finite() {
                return Err(SolveError::Preconditioner(format!(
                    "Jacobi: diagonal entry of row {i} is {d:e}"
                )));
            }
            self.inv_diag.push(inv);
        }
        Ok(())
    }

    /// Size of the preconditioned system.
    pub fn len(&self) -> usize {
        self.inv_diag.len()
    }

    /// Whether the preconditioner is empty (built for a 0x0 matrix or not built).
    pub fn is_empty(&self) -> bool {
        self.inv_diag.is_empty()
    }

    /// `z = D^-1 r` (parallel for long vectors).
    ///
    /// # Errors
    ///
    /// [`SolveError::Dimension`] when `r` or `z` does not have [`Jacobi::len`] entries.
    pub fn apply(&self, r: &[f64], z: &mut [f64]) -> Result<(), SolveError> {
        apply_check("Jacobi", self.len(), r, z)?;
        self.apply_unchecked(r, z);
        Ok(())
    }

    pub(crate) fn apply_unchecked(&self, r: &[f64], z: &mut [f64]) {
        let d = &self.inv_diag;
        for_chunks(z, |o, zc| {
            let n = zc.len();
            for ((zi, ri), di) in zc.iter_mut().zip(&r[o..o + n]).zip(&d[o..o + n]) {
                *zi = ri * di;
            }
        });
    }
}

/// ILU(0): incomplete LU factorisation `A ~ L U` restricted to the sparsity pattern of `A`.
///
/// The factors are stored together in CSR form on the pattern of `A`: the strictly lower part
/// holds `L` (unit diagonal, not stored), the diagonal and upper part hold `U`. The
/// factorisation is the row-wise IKJ variant and requires every row to have its column indices
/// strictly increasing (which `sprs` guarantees for every checked `CsMat`) and a diagonal entry.
/// Factorisation and the forward/back substitutions of [`Ilu0::apply`] are sequential: they
/// carry a dependency from row to row. Buffers are reused by [`Ilu0::factor`], so refactoring a
/// matrix whose number of non-zeros does not grow allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct Ilu0 {
    n: usize,
    indptr: Vec<usize>,
    indices: Vec<usize>,
    values: Vec<f64>,
    diag: Vec<usize>,
    inv_pivot: Vec<f64>,
    work: Vec<usize>,
}

const NONE: usize = usize::MAX;

impl Ilu0 {
    /// Factorises `a`.
    ///
    /// # Errors
    ///
    /// [`SolveError::Dimension`] for a non-square matrix; [`SolveError::Preconditioner`] for a
    /// missing diagonal entry, unsorted or duplicate column indices, or a zero (or non-finite)
    /// pivot, naming the row. A pivot counts as zero when its magnitude is at most machine
    /// epsilon times the largest magnitude in the original row.
    pub fn new(a: &CsrMatrix) -> Result<Self, SolveError> {
        let mut f = Ilu0::default();
        f.factor(a)?;
        Ok(f)
    }

    /// Refactorises for `a` (any pattern), reusing the allocations.
    ///
    /// # Errors
    ///
    /// As [`Ilu0::new`]. After an error the preconditioner is empty.
    pub fn factor(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
        square_check("ILU(0)", a)?;
        with_csr(a, |m| self.factor_csr(m))
    }

    pub(crate) fn factor_csr(&mut self, a: &CsrRef<'_>) -> Result<(), SolveError> {
        let r = self.factor_inner(a);
        if r.is_err() {
            self.n = 0;
            self.indptr.clear();
            self.indices.clear();
            self.values.clear();
            self.diag.clear();
            self.inv_pivot.clear();
        }
        r
    }

    fn factor_inner(&mut self, a: &CsrRef<'_>) -> Result<(), SolveError> {
        let n = a.nrows;
        self.n = n;
        self.indptr.clear();
        self.indptr.extend_from_slice(&a.indptr);
        self.indices.clear();
        self.indices.extend_from_slice(a.indices);
        self.values.clear();
        self.values.extend_from_slice(a.data);
        self.diag.clear();
        self.inv_pivot.clear();
        self.work.clear();
        self.work.resize(n, NONE);

        // Pattern checks and diagonal positions.
        for i in 0..n {
            let cols = &self.indices[self.indptr[i]..self.indptr[i + 1]];
            if cols.windows(2).any(|w| w[0] >= w[1]) {
                return Err(SolveError::Preconditioner(format!(
                    "ILU(0): column indices of row {i} are not strictly increasing"
                )));
            }
            match cols.binary_search(&i) {
                Ok(p) => self.diag.push(self.indptr[i] + p),
                Err(_) => {
                    return Err(SolveError::Preconditioner(format!(
                        "ILU(0): row {i} has no diagonal entry"
                    )))
                }
            }
        }

        for i in 0..n {
            let (rs, re) = (self.indptr[i], self.indptr[i + 1]);
            let scale = self.values[rs..re]
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            for p in rs..re {
                self.work[self.indices[p]] = p;
            }
            for p in rs..self.diag[i] {
                let k = self.indices[p];
                let lik = self.values[p] * self.inv_pivot[k];
                self.values[p] = lik;
                for q in self.diag[k] + 1..self.indptr[k + 1] {
                    let w = self.work[self.indices[q]];
                    if w != NONE {
                        self.values[w] -= lik * self.values[q];
                    }
                }
            }
            for p in rs..re {
                self.work[self.indices[p]] = NONE;
            }
            let d = self.values[self.diag[i]];
            let inv = 1.0 / d;
            if !d.is_finite() || d.abs() <= f64::EPSILON * scale || !inv.is_finite() {
                return Err(SolveError::Preconditioner(format!(
                    "ILU(0): zero pivot in row {i} (pivot {d:e}, largest entry of the row {scale:e})"
                )));
            }
            self.inv_pivot.push(inv);
        }
        Ok(())
    }

    /// Size of the factorised system.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the factorisation is empty (of a 0x0 matrix, not built, or failed).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// `z = U^-1 L^-1 r` by a forward then a back substitution (sequential).
    ///
    /// # Errors
    ///
    /// [`SolveError::Dimension`] when `r` or `z` does not have [`Ilu0::len`] entries.
    pub fn apply(&self, r: &[f64], z: &mut [f64]) -> Result<(), SolveError> {
        apply_check("ILU(0)", self.n, r, z)?;
        self.apply_unchecked(r, z);
        Ok(())
    }

    pub(crate) fn apply_unchecked(&self, r: &[f64], z: &mut [f64]) {
        let (ip, ix, v) = (&self.indptr, &self.indices, &self.values);
        for i in 0..self.n {
            let mut s = r[i];
            for p in ip[i]..self.diag[i] {
                s -= v[p] * z[ix[p]];
            }
            z[i] = s;
        }
        for i in (0..self.n).rev() {
            let mut s = z[i];
            for p in self.diag[i] + 1..ip[i + 1] {
                s -= v[p] * z[ix[p]];
            }
            z[i] = s * self.inv_pivot[i];
        }
    }
}
