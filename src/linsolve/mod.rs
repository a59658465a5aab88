//! Linear solvers for the pressure Poisson equation, behind the [`LinearSolver`] trait.
//!
//! The native backend is a parallel BiCGStab with Jacobi or ILU(0) preconditioning. A PETSc
//! backend implements the same trait behind the `petsc` Cargo feature.

use crate::math::Real;

mod bicgstab;
mod csr;
mod precond;
pub mod vecops;

pub use bicgstab::{BiCgStab, DEFAULT_MAX_ITERATIONS, DEFAULT_TOLERANCE};
pub use csr::{spmv, try_spmv, SPMV_CHUNK_ROWS, SPMV_PAR_ROWS};
pub use precond::{Ilu0, Jacobi, Preconditioner};

/// A square sparse matrix in compressed sparse row form (`sprs`).
pub type CsrMatrix = sprs::CsMat<Real>;

/// Statistics of one solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveInfo {
    /// Krylov iterations taken.
    pub iterations: usize,
    /// Final relative residual `|b - A x| / |b|` (or `|b - A x|` when `b = 0`).
    pub residual: Real,
}

/// Why a solve failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SolveError {
    /// The iteration limit was reached before the tolerance.
    #[error(
        "linear solver did not converge: residual {residual:.3e} after {iterations} iterations"
    )]
    NotConverged {
        /// Iterations taken.
        iterations: usize,
        /// Relative residual reached.
        residual: Real,
    },
    /// The method broke down (a zero inner product) or produced a non-finite value.
    #[error("linear solver broke down after {iterations} iterations: {reason}")]
    Breakdown {
        /// Iterations taken.
        iterations: usize,
        /// What went wrong.
        reason: &'static str,
    },
    /// Sizes of the matrix and vectors do not agree, or the matrix is not square.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// The preconditioner could not be built (a zero pivot).
    #[error("preconditioner setup failed: {0}")]
    Preconditioner(String),
    /// An input holds a non-finite value (NaN or infinity in `b`, `x` or the matrix), or a
    /// solver parameter is invalid.
    #[error("invalid input: {0}")]
    InvalidInput(String),
}

/// A solver for `A x = b`.
pub trait LinearSolver: Send {
    /// Solves `A x = b`. On entry `x` holds the initial guess (warm start); on success it holds the
    /// solution. On error the content of `x` is unspecified.
    fn solve(&mut self, a: &CsrMatrix, b: &[Real], x: &mut [Real])
        -> Result<SolveInfo, SolveError>;

    /// Short human-readable name, e.g. `"bicgstab+ilu0"`.
    fn name(&self) -> String;
}
