//! Linear solvers for the pressure Poisson equation, behind the [`LinearSolver`] trait.
//!
//! The native backend is a parallel BiCGStab with Jacobi, ILU(0) or smoothed-aggregation
//! algebraic multigrid preconditioning. A PETSc
//! backend implements the same trait behind the `petsc` Cargo feature.

use crate::math::Real;

mod amg;
mod bicgstab;
mod csr;
mod precond;
mod team;
pub mod vecops;

#[cfg(feature = "petsc")]
pub mod petsc;

pub use amg::{
    Amg, MAX_LEVELS as AMG_MAX_LEVELS, REUSE_EXTRA_ITERATIONS as AMG_REUSE_EXTRA_ITERATIONS,
    REUSE_MIN_KNOWN as AMG_REUSE_MIN_KNOWN,
};
pub use bicgstab::{BiCgStab, AMG_FALLBACK_ITERATIONS, DEFAULT_MAX_ITERATIONS, DEFAULT_TOLERANCE};
pub use csr::{spmv, try_spmv, SPMV_CHUNK_ROWS, SPMV_PAR_ROWS};
pub use precond::{BlockIlu0, Ilu0, Jacobi, Preconditioner};

/// A square sparse matrix in compressed sparse row form (`sprs`), with 32-bit column indices
/// (12 bytes an entry instead of 16) and a 64-bit row pointer. Build one from triplets with
/// `sprs::TriMatI::<f64, u32>::new((n, n))`, `add_triplet`, and `to_csr::<usize>()`.
pub type CsrMatrix = sprs::CsMatI<Real, u32, usize>;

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
    /// An external solver library (the PETSc backend) reported an error; the message is its own.
    #[error("linear solver backend failed: {0}")]
    Backend(String),
}

/// Checks a system before a solve: `a` square, `b` and `x` of its size, every value of `b`, the
/// initial guess `x` and the matrix finite. Every backend calls it first, so they reject bad
/// input with the same errors.
pub fn check_system(a: &CsrMatrix, b: &[Real], x: &[Real]) -> Result<(), SolveError> {
    use vecops::first_non_finite;
    let n = a.rows();
    if a.cols() != n {
        return Err(SolveError::Dimension(format!(
            "matrix is {}x{}, not square",
            a.rows(),
            a.cols()
        )));
    }
    if b.len() != n || x.len() != n {
        return Err(SolveError::Dimension(format!(
            "matrix is {n}x{n}, b has {} entries, x has {}",
            b.len(),
            x.len()
        )));
    }
    if let Some((i, v)) = first_non_finite(b) {
        return Err(SolveError::InvalidInput(format!("b[{i}] is {v}")));
    }
    if let Some((i, v)) = first_non_finite(x) {
        return Err(SolveError::InvalidInput(format!(
            "initial guess x[{i}] is {v}"
        )));
    }
    if let Some((p, v)) = first_non_finite(a.data()) {
        return Err(SolveError::InvalidInput(format!(
            "matrix has a non-finite entry ({v}) at storage position {p}"
        )));
    }
    Ok(())
}

/// A solver for `A x = b`.
pub trait LinearSolver: Send {
    /// Solves `A x = b`. On entry `x` holds the initial guess (warm start); on success it holds the
    /// solution. On error the content of `x` is unspecified.
    fn solve(&mut self, a: &CsrMatrix, b: &[Real], x: &mut [Real])
        -> Result<SolveInfo, SolveError>;

    /// Solves `A x = b` like [`LinearSolver::solve`], row `i` of `a` named by `keys[i]`: the same
    /// key for the same unknown from one system to the next (the PPE passes particle ids). A
    /// solver may keep work from one keyed solve to serve the next, matching rows by key (the
    /// native solver keeps its AMG hierarchy, [`BiCgStab::amg_reuse`]); what it keeps depends on
    /// the systems since the last [`LinearSolver::forget`] alone. The default ignores the keys.
    ///
    /// # Errors
    ///
    /// As [`LinearSolver::solve`]; an implementation that uses the keys may also reject a
    /// `keys` whose length is not the number of rows ([`SolveError::Dimension`]).
    fn solve_keyed(
        &mut self,
        a: &CsrMatrix,
        b: &[Real],
        x: &mut [Real],
        keys: &[u32],
    ) -> Result<SolveInfo, SolveError> {
        let _ = keys;
        self.solve(a, b, x)
    }

    /// Drops whatever the solver keeps from one keyed solve to the next, so that the next solve is
    /// the one a newly made solver would do. The default keeps nothing.
    fn forget(&mut self) {}

    /// Short human-readable name, e.g. `"bicgstab+ilu0"`.
    fn name(&self) -> String;
}

/// Builds the PPE solver named `name` for the parameters `params`.
///
/// - `"native"`: the [`BiCgStab`] that [`Solver`](crate::Solver) builds by default, with
///   `params.ppe_tolerance`, `params.ppe_max_iterations` and `params.ppe_preconditioner`.
///   `options` must be empty (or blank): the native solver takes no options string.
/// - `"petsc"`: the PETSc KSP backend (`petsc::PetscKsp`, BCGS with ILU by default) with the
///   same tolerance and iteration limit, and `options` as PETSc command-line options (for
///   example `"-ksp_type gmres -pc_type gamg"`), applied under a private prefix so the host's
///   own PETSc options are untouched. Available only in builds with the `petsc` Cargo feature.
///
/// Names are matched exactly (lower case).
///
/// # Errors
///
/// A message for an unknown name, options given to the native solver, invalid parameters
/// (`ppe_tolerance`, `ppe_max_iterations`), a PETSc failure (for example an unknown KSP or PC
/// type), or `"petsc"` in a build without the `petsc` feature.
pub fn backend_by_name(
    name: &str,
    options: &str,
    params: &crate::Parameters,
) -> Result<Box<dyn LinearSolver>, String> {
    match name {
        "native" => {
            if !options.trim().is_empty() {
                return Err(format!(
                    "the native linear solver takes no options, got {options:?}"
                ));
            }
            Ok(Box::new(native_from_params(params)?))
        }
        "petsc" => petsc_backend(options, params),
        other => Err(format!(
            "unknown linear solver {other:?}: expected \"native\" or \"petsc\""
        )),
    }
}

/// The native BiCGStab configured from `params`, as [`Solver`](crate::Solver) builds it.
fn native_from_params(params: &crate::Parameters) -> Result<BiCgStab, String> {
    check_ppe_params(params)?;
    Ok(native_solver(params))
}

/// The native BiCGStab with the PPE settings of `params`, unchecked.
pub(crate) fn native_solver(params: &crate::Parameters) -> BiCgStab {
    let mut linear = BiCgStab::default();
    linear.tolerance = params.ppe_tolerance;
    linear.max_iterations = params.ppe_max_iterations;
    linear.preconditioner = match params.ppe_preconditioner {
        crate::params::PpePreconditioner::Jacobi => Preconditioner::Jacobi,
        crate::params::PpePreconditioner::Ilu0 => Preconditioner::Ilu0,
        crate::params::PpePreconditioner::Amg => Preconditioner::Amg,
    };
    linear.amg_reuse = params.ppe_amg_reuse;
    linear.ilu_blocks = params.ppe_ilu_blocks;
    linear
}

/// The checks [`Parameters::validate`](crate::Parameters::validate) makes on the PPE settings.
fn check_ppe_params(params: &crate::Parameters) -> Result<(), String> {
    let tol = params.ppe_tolerance;
    if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
        return Err(format!("ppe_tolerance must lie in (0, 1), got {tol}"));
    }
    if params.ppe_max_iterations == 0 {
        return Err("ppe_max_iterations must be at least 1".to_string());
    }
    Ok(())
}

#[cfg(feature = "petsc")]
fn petsc_backend(
    options: &str,
    params: &crate::Parameters,
) -> Result<Box<dyn LinearSolver>, String> {
    check_ppe_params(params)?;
    let ksp = petsc::PetscKsp::new(options, params.ppe_tolerance, params.ppe_max_iterations)
        .map_err(|e| e.to_string())?;
    Ok(Box::new(ksp))
}

#[cfg(not(feature = "petsc"))]
fn petsc_backend(
    _options: &str,
    _params: &crate::Parameters,
) -> Result<Box<dyn LinearSolver>, String> {
    Err(NO_PETSC.to_string())
}

/// The message of [`backend_by_name`] for `"petsc"` in a build without the `petsc` feature.
pub const NO_PETSC: &str =
    "this build of mdbc_isph has no PETSc support: rebuild with --features petsc";
