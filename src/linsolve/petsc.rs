//! The PETSc backend of [`LinearSolver`]: a KSP over a sequential AIJ matrix (feature `petsc`).
//!
//! [`PetscKsp`] solves the pressure Poisson equation with PETSc's KSP, by default as the paper
//! does: BiCGStab (`KSPBCGS`) with an ILU(0) preconditioner (`PCILU`), preconditioned from the
//! right so that PETSc's convergence test is on the true residual `|b - A x| / |b|`, the
//! definition of the native [`BiCgStab`](super::BiCgStab). Whatever PETSc reports, the backend
//! recomputes that residual itself after the solve and calls the solve converged only when it
//! meets the tolerance (otherwise it solves again from where it stopped with a tighter PETSc
//! tolerance, at most [`MAX_PASSES`] times), so [`SolveInfo::residual`] means the same for both
//! backends. `docs/PETSC.md` has the whole story; in short:
//!
//! - **Options.** Any KSP or PC choice comes as a PETSc options string such as
//!   `"-ksp_type gmres -pc_type gamg"`, written as on a PETSc command line without a prefix. Each
//!   backend keeps the string in a private options database (`PetscOptionsCreate`), which is
//!   PETSc's default database only while a call of this backend runs (`PetscOptionsPush` and
//!   `PetscOptionsPop`), so sub-solvers that PETSc creates inside (multigrid levels) see the
//!   options too, while the host's own PETSc options are neither read nor changed, and two
//!   backends with different options do not mix. The tolerance and the iteration limit always
//!   come from the constructor (`-ksp_rtol` and `-ksp_max_it` are overridden).
//! - **Initialisation.** The first backend initialises PETSc (`PetscInitializeNoArguments`,
//!   without PETSc's signal handler) unless the host already has (`PetscInitialized`). PETSc is
//!   finalised at process exit, and only when this library initialised it: PETSc cannot be
//!   initialised again after `PetscFinalize`, so finalising with the last backend would leave a
//!   later backend without PETSc. A host that initialised PETSc itself finalises it, after it has
//!   dropped its backends; a backend used after that gives [`SolveError::Backend`].
//! - **Threads.** PETSc is not thread-safe: every PETSc call of this module runs under one
//!   process-wide mutex. A host that calls PETSc itself from other threads at the same time must
//!   not use this backend meanwhile.
//! - **Reuse.** The KSP and the matrix live as long as the backend. When a new system has the
//!   sparsity pattern (row pointers and column indices) of the previous one, only the values are
//!   copied into the matrix and PETSc redoes the numeric part of its preconditioner; otherwise the
//!   matrix is created anew (`MatCreateSeqAIJWithArrays`, on arrays this backend owns and keeps
//!   alive as long as the matrix) and the KSP reset. [`PetscKsp::stats`] counts both and times
//!   the set-up (conversion, matrix, preconditioner) apart from the solves.
//! - **Types.** The C shim (`src/linsolve/petsc_shim.c`, compiled by `build.rs`) holds every
//!   PETSc call and checks at compile time that `PetscInt` is 32 bits (PETSc built without
//!   `--with-64-bit-indices`, as Debian's is) and `PetscScalar` is `f64` (a real, double
//!   precision build); [`PetscKsp::new`] checks the same at run time against the library it
//!   runs with. Systems with more than `i32::MAX` rows or stored entries are refused.
//! - **Errors.** Every PETSc error code becomes a [`SolveError`] holding PETSc's own message;
//!   nothing here panics on a PETSc failure.

use std::ffi::{c_char, c_int, CStr, CString};
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

use super::csr::{with_csr, CsrRef};
use super::vecops::norm2;
use super::{CsrMatrix, LinearSolver, SolveError, SolveInfo};

/// Most PETSc solves per [`LinearSolver::solve`]: the first, and up to four more with a tighter
/// PETSc tolerance when the true residual missed the tolerance although PETSc's test passed
/// (possible with a preconditioned residual norm, or a recursive residual that drifted).
pub const MAX_PASSES: usize = 5;

/// The functions of the C shim (`src/linsolve/petsc_shim.c`); not part of the C interface.
///
/// cbindgen:ignore
mod sys {
    use std::ffi::{c_char, c_int};

    /// The KSP of the shim (opaque).
    #[repr(C)]
    pub(super) struct RawKsp {
        _private: [u8; 0],
    }

    extern "C" {
        pub(super) fn mdbc_petsc_sizeof_int() -> c_int;
        pub(super) fn mdbc_petsc_sizeof_scalar() -> c_int;
        pub(super) fn mdbc_petsc_last_error() -> *const c_char;
        pub(super) fn mdbc_petsc_state(
            initialized: *mut c_int,
            finalized: *mut c_int,
            by_library: *mut c_int,
        );
        pub(super) fn mdbc_petsc_initialize() -> c_int;
        pub(super) fn mdbc_ksp_create(
            options: *const c_char,
            rtol: f64,
            maxit: c_int,
            out: *mut *mut RawKsp,
        ) -> c_int;
        pub(super) fn mdbc_ksp_destroy(h: *mut RawKsp) -> c_int;
        pub(super) fn mdbc_ksp_set_matrix(
            h: *mut RawKsp,
            n: c_int,
            ia: *mut c_int,
            ja: *mut c_int,
            va: *mut f64,
        ) -> c_int;
        pub(super) fn mdbc_ksp_update_values(h: *mut RawKsp, va: *const f64, nnz: c_int) -> c_int;
        pub(super) fn mdbc_ksp_setup(h: *mut RawKsp) -> c_int;
        pub(super) fn mdbc_ksp_solve(
            h: *mut RawKsp,
            rtol: f64,
            maxit: c_int,
            b: *const f64,
            x: *mut f64,
            its: *mut c_int,
            reason: *mut c_int,
        ) -> c_int;
        pub(super) fn mdbc_ksp_types(
            h: *mut RawKsp,
            ksp_type: *mut *const c_char,
            pc_type: *mut *const c_char,
        ) -> c_int;
        pub(super) fn mdbc_ksp_pc_failed_reason(h: *mut RawKsp) -> *const c_char;
        pub(super) fn mdbc_ksp_unused_options(
            h: *mut RawKsp,
            count: *mut c_int,
            names: *mut c_char,
            cap: c_int,
        ) -> c_int;
    }
}

use sys::*;

/// Serialises every PETSc call of the process that goes through this module.
static PETSC: Mutex<()> = Mutex::new(());

fn lock() -> MutexGuard<'static, ()> {
    PETSC.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The message of the shim's last failed call. Call with the lock held.
fn last_error() -> String {
    // SAFETY: the shim returns a pointer to its static, NUL-terminated buffer.
    let msg = unsafe { CStr::from_ptr(mdbc_petsc_last_error()) };
    let msg = msg.to_string_lossy().trim().to_string();
    if msg.is_empty() {
        "PETSc reported an error without a message".to_string()
    } else {
        msg
    }
}

/// A static C string from PETSc as an owned string.
///
/// # Safety
/// `p` must be NULL or a NUL-terminated string.
unsafe fn owned(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        CStr::from_ptr(p).to_string_lossy().into_owned()
    }
}

/// Where PETSc stands in this process.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PetscState {
    /// `PetscInitialized`: PETSc is initialised (by the host or by this library).
    pub initialized: bool,
    /// `PetscFinalized`: PETSc has been finalised and cannot be used again.
    pub finalized: bool,
    /// This library called `PetscInitialize` (and so will call `PetscFinalize` at exit).
    pub initialized_by_library: bool,
}

fn state_locked() -> PetscState {
    let (mut i, mut f, mut b) = (0, 0, 0);
    // SAFETY: three valid out-pointers; the function only reads PETSc's flags.
    unsafe { mdbc_petsc_state(&mut i, &mut f, &mut b) };
    PetscState {
        initialized: i != 0,
        finalized: f != 0,
        initialized_by_library: b != 0,
    }
}

/// Where PETSc stands in this process (whether it is initialised, finalised, and by whom).
pub fn state() -> PetscState {
    let _guard = lock();
    state_locked()
}

/// Initialises PETSc unless it is already initialised (by the host or by an earlier backend);
/// [`PetscKsp::new`] calls it. PETSc initialised here is finalised at process exit.
///
/// # Errors
///
/// [`SolveError::Backend`] when PETSc has already been finalised in this process, when
/// `PetscInitialize` fails, or when the library's `PetscInt` or `PetscScalar` is not the size
/// this crate was built for.
pub fn initialize() -> Result<(), SolveError> {
    let _guard = lock();
    initialize_locked()
}

fn initialize_locked() -> Result<(), SolveError> {
    // SAFETY: plain functions of the shim without arguments.
    let (int_size, scalar_size) = unsafe { (mdbc_petsc_sizeof_int(), mdbc_petsc_sizeof_scalar()) };
    if int_size != 4 || scalar_size != 8 {
        return Err(SolveError::Backend(format!(
            "PETSc has {int_size}-byte PetscInt and {scalar_size}-byte PetscScalar; this build \
             needs 4 and 8 (a real, double-precision PETSc with 32-bit indices)"
        )));
    }
    // SAFETY: the shim checks PETSc's state and initialises it at most once; the lock is held.
    if unsafe { mdbc_petsc_initialize() } != 0 {
        return Err(SolveError::Backend(last_error()));
    }
    Ok(())
}

/// Fails when PETSc has been finalised (by the host) since the backend was made.
fn check_alive() -> Result<(), SolveError> {
    let s = state_locked();
    if s.finalized || !s.initialized {
        return Err(SolveError::Backend(
            "PETSc has been finalised in this process; drop PETSc backends before PetscFinalize"
                .to_string(),
        ));
    }
    Ok(())
}

/// Counters and timings of a [`PetscKsp`] since it was made (or since [`PetscKsp::reset_stats`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PetscStats {
    /// Calls of [`LinearSolver::solve`] that reached PETSc (a zero right-hand side does not).
    pub solves: u64,
    /// Matrices created anew: the first, and each sparsity-pattern change.
    pub matrix_builds: u64,
    /// Systems whose pattern was the previous one's: values copied only.
    pub value_updates: u64,
    /// `KSPSolve` calls (one per solve, more when the true residual needed another pass).
    pub ksp_solves: u64,
    /// Krylov iterations, summed over the solves.
    pub iterations: u64,
    /// Time spent converting the matrix to PETSc's form, creating or updating it, and building
    /// the preconditioner (`KSPSetUp`).
    pub setup_time: Duration,
    /// Time spent in `KSPSolve` and in checking the true residual.
    pub solve_time: Duration,
}

/// The CSR arrays a PETSc matrix borrows; they must outlive it.
#[derive(Default)]
struct Arrays {
    ia: Vec<c_int>,
    ja: Vec<c_int>,
    va: Vec<f64>,
}

/// PETSc KSP backend of the PPE (see the [module documentation](self)).
///
/// ```no_run
/// use mdbc_isph::linsolve::petsc::PetscKsp;
/// use mdbc_isph::linsolve::LinearSolver;
/// // BiCGStab + ILU(0), relative tolerance 1e-8, at most 2000 iterations:
/// let paper = PetscKsp::new("", 1e-8, 2000).unwrap();
/// assert_eq!(paper.name(), "petsc-bcgs+ilu");
/// // Algebraic multigrid under GMRES:
/// let gamg = PetscKsp::new("-ksp_type gmres -pc_type gamg", 1e-8, 2000).unwrap();
/// ```
pub struct PetscKsp {
    raw: *mut RawKsp,
    options: String,
    tolerance: f64,
    max_iterations: usize,
    ksp_type: String,
    pc_type: String,
    /// The arrays of the current matrix.
    arrays: Arrays,
    /// Arrays of a matrix whose replacement failed half-way: kept alive, as PETSc may still
    /// refer to them, until the next matrix is in place.
    stale: Option<Arrays>,
    /// Whether the current matrix can take new values (false before the first matrix and after a
    /// failed replacement).
    has_matrix: bool,
    residual: Vec<f64>,
    stats: PetscStats,
}

// SAFETY: the PETSc objects behind `raw` belong to no thread in particular; every use of them
// goes through the process-wide lock of this module, so moving the backend to another thread
// is sound. (`PetscKsp` is not `Sync`.)
unsafe impl Send for PetscKsp {}

impl std::fmt::Debug for PetscKsp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PetscKsp")
            .field("ksp_type", &self.ksp_type)
            .field("pc_type", &self.pc_type)
            .field("options", &self.options)
            .field("tolerance", &self.tolerance)
            .field("max_iterations", &self.max_iterations)
            .field("stats", &self.stats)
            .finish()
    }
}

impl PetscKsp {
    /// A KSP with relative tolerance `tolerance` on `|b - A x| / |b|` and at most
    /// `max_iterations` Krylov iterations per solve: BiCGStab with ILU(0), then the PETSc
    /// options in `options` (may be empty), e.g. `"-ksp_type gmres -pc_type gamg"`.
    /// Initialises PETSc when nobody has.
    ///
    /// # Errors
    ///
    /// [`SolveError::InvalidInput`] for a tolerance outside `[0, 1)` or not finite, a zero
    /// iteration limit, an options string holding a NUL, or options PETSc rejects (an unknown
    /// KSP or PC type, a malformed value: the message is PETSc's); [`SolveError::Backend`] when
    /// PETSc cannot be initialised (see [`initialize`]).
    pub fn new(options: &str, tolerance: f64, max_iterations: usize) -> Result<Self, SolveError> {
        if !(tolerance.is_finite() && (0.0..1.0).contains(&tolerance)) {
            return Err(SolveError::InvalidInput(format!(
                "tolerance must lie in [0, 1), got {tolerance}"
            )));
        }
        if max_iterations == 0 {
            return Err(SolveError::InvalidInput(
                "max_iterations must be at least 1".to_string(),
            ));
        }
        let c_options = CString::new(options).map_err(|_| {
            SolveError::InvalidInput("the PETSc options string holds a NUL byte".to_string())
        })?;
        let maxit = c_int::try_from(max_iterations).unwrap_or(c_int::MAX);
        let _guard = lock();
        initialize_locked()?;
        let mut raw = std::ptr::null_mut();
        // SAFETY: a NUL-terminated string and a valid out-pointer; the lock is held.
        if unsafe { mdbc_ksp_create(c_options.as_ptr(), tolerance, maxit, &mut raw) } != 0 {
            return Err(SolveError::InvalidInput(format!(
                "PETSc options {options:?}: {}",
                last_error()
            )));
        }
        let (mut kt, mut pt) = (std::ptr::null(), std::ptr::null());
        // SAFETY: `raw` is a live KSP; the type names are static strings of PETSc.
        let (ksp_type, pc_type) = unsafe {
            mdbc_ksp_types(raw, &mut kt, &mut pt);
            (owned(kt), owned(pt))
        };
        Ok(PetscKsp {
            raw,
            options: options.to_string(),
            tolerance,
            max_iterations,
            ksp_type,
            pc_type,
            arrays: Arrays::default(),
            stale: None,
            has_matrix: false,
            residual: Vec::new(),
            stats: PetscStats::default(),
        })
    }

    /// [`PetscKsp::new`] with the tolerance and iteration limit of `params`
    /// (`ppe_tolerance`, `ppe_max_iterations`).
    ///
    /// # Errors
    ///
    /// As [`PetscKsp::new`].
    pub fn from_parameters(options: &str, params: &crate::Parameters) -> Result<Self, SolveError> {
        Self::new(options, params.ppe_tolerance, params.ppe_max_iterations)
    }

    /// The options string the backend was made with.
    pub fn options(&self) -> &str {
        &self.options
    }

    /// PETSc's name of the Krylov method, e.g. `"bcgs"`.
    pub fn ksp_type(&self) -> &str {
        &self.ksp_type
    }

    /// PETSc's name of the preconditioner, e.g. `"ilu"`.
    pub fn pc_type(&self) -> &str {
        &self.pc_type
    }

    /// Relative tolerance on `|b - A x| / |b|`.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// Krylov iterations allowed per solve, summed over its passes.
    pub fn max_iterations(&self) -> usize {
        self.max_iterations
    }

    /// Counters and timings since the backend was made or [`reset_stats`](Self::reset_stats).
    pub fn stats(&self) -> PetscStats {
        self.stats
    }

    /// Sets the counters and timings back to zero.
    pub fn reset_stats(&mut self) {
        self.stats = PetscStats::default();
    }

    /// The options of the options string that no PETSc object has read so far (misspelt
    /// names, or options of a type not in use). Options of the preconditioner's inner solvers
    /// are read when it is first built, so ask after a solve.
    ///
    /// # Errors
    ///
    /// [`SolveError::Backend`] when PETSc fails or has been finalised.
    pub fn unused_options(&self) -> Result<Vec<String>, SolveError> {
        let _guard = lock();
        check_alive()?;
        let mut count: c_int = 0;
        let mut buf = vec![0u8; 4096];
        let cap = c_int::try_from(buf.len()).unwrap_or(c_int::MAX);
        // SAFETY: `raw` is live, `buf` holds `cap` bytes; the lock is held.
        let rc =
            unsafe { mdbc_ksp_unused_options(self.raw, &mut count, buf.as_mut_ptr().cast(), cap) };
        if rc != 0 {
            return Err(SolveError::Backend(last_error()));
        }
        let text = CStr::from_bytes_until_nul(&buf)
            .map(|c| c.to_string_lossy().into_owned())
            .unwrap_or_default();
        Ok(text.split_whitespace().map(str::to_string).collect())
    }

    /// Gives PETSc the matrix `a`: values only when its pattern is the current one, otherwise a
    /// new matrix. Call with the lock held.
    fn load_matrix(&mut self, a: &CsrRef<'_>) -> Result<(), SolveError> {
        let n = a.nrows;
        let nnz = a.indices.len();
        let too_big = |what: &str, v: usize| {
            SolveError::Dimension(format!(
                "{what} = {v} exceeds PETSc's 32-bit PetscInt (i32::MAX)"
            ))
        };
        let n_c = c_int::try_from(n).map_err(|_| too_big("rows", n))?;
        let nnz_c = c_int::try_from(nnz).map_err(|_| too_big("stored entries", nnz))?;
        let indptr = &a.indptr[..];
        let same = self.has_matrix
            && self.arrays.ia.len() == n + 1
            && self.arrays.ja.len() == nnz
            && self
                .arrays
                .ia
                .iter()
                .zip(indptr)
                .all(|(&p, &q)| p as usize == q)
            && self
                .arrays
                .ja
                .iter()
                .zip(a.indices)
                .all(|(&p, &q)| p as u32 == q);
        if same {
            // SAFETY: `raw` is live and its matrix has `nnz` entries; the lock is held.
            if unsafe { mdbc_ksp_update_values(self.raw, a.data.as_ptr(), nnz_c) } != 0 {
                return Err(SolveError::Backend(last_error()));
            }
            self.stats.value_updates += 1;
            return Ok(());
        }
        // A new pattern: owned 32-bit copies, checked as PETSc expects them (sorted, distinct
        // column indices within each row, all in range).
        let mut ia = Vec::with_capacity(n + 1);
        for &p in indptr {
            ia.push(c_int::try_from(p).map_err(|_| too_big("row pointer", p))?);
        }
        let mut ja = Vec::with_capacity(nnz);
        for i in 0..n {
            let (cols, _) = a.row(i);
            for (k, &c) in cols.iter().enumerate() {
                if c as usize >= a.ncols || (k > 0 && cols[k - 1] >= c) {
                    return Err(SolveError::InvalidInput(format!(
                        "row {i} of the matrix has unsorted, repeated or out-of-range column \
                         indices"
                    )));
                }
                // In range of c_int: c < ncols = nrows <= i32::MAX.
                ja.push(c as c_int);
            }
        }
        let mut new = Arrays {
            ia,
            ja,
            va: a.data.to_vec(),
        };
        // SAFETY: `raw` is live; the three arrays have n + 1, nnz and nnz entries and are kept
        // alive (in `self.arrays`) as long as the matrix that borrows them. The lock is held.
        let rc = unsafe {
            mdbc_ksp_set_matrix(
                self.raw,
                n_c,
                new.ia.as_mut_ptr(),
                new.ja.as_mut_ptr(),
                new.va.as_mut_ptr(),
            )
        };
        // Moving the vectors keeps their heap buffers where PETSc sees them.
        let old = std::mem::replace(&mut self.arrays, new);
        if rc != 0 {
            // PETSc may refer to the old or the new arrays: keep both until a matrix is in
            // place again.
            if self.stale.is_none() {
                self.stale = Some(old);
            }
            self.has_matrix = false;
            return Err(SolveError::Backend(last_error()));
        }
        drop(old);
        self.stale = None;
        self.has_matrix = true;
        self.stats.matrix_builds += 1;
        Ok(())
    }

    /// The error for a PETSc solve that stopped with the negative converged reason `reason`.
    fn diverged(&self, reason: c_int, iterations: usize, residual: f64) -> SolveError {
        let breakdown = |reason: &'static str| SolveError::Breakdown { iterations, reason };
        match reason {
            -3 => SolveError::NotConverged {
                iterations,
                residual,
            },
            -11 => {
                // SAFETY: `raw` is live; PETSc returns a static string. The lock is held.
                let why = unsafe { owned(mdbc_ksp_pc_failed_reason(self.raw)) };
                SolveError::Preconditioner(format!("PETSc PC {} failed: {why}", self.pc_type))
            }
            -2 => breakdown("PETSc: KSP_DIVERGED_NULL"),
            -4 => breakdown("PETSc: the residual grew past the divergence tolerance"),
            -5 => breakdown("PETSc: KSP_DIVERGED_BREAKDOWN"),
            -6 => breakdown("PETSc: KSP_DIVERGED_BREAKDOWN_BICG"),
            -7 => breakdown("PETSc: the operator or preconditioner looks non-symmetric"),
            -8 => breakdown("PETSc: the preconditioner looks indefinite"),
            -9 => breakdown("PETSc: a NaN or infinity appeared"),
            -10 => breakdown("PETSc: the matrix looks indefinite"),
            _ => breakdown("PETSc: the solve diverged for an unknown reason"),
        }
    }

    fn solve_csr(
        &mut self,
        a: &CsrRef<'_>,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveInfo, SolveError> {
        let b_norm = norm2(b);
        if b_norm == 0.0 {
            x.fill(0.0);
            return Ok(SolveInfo {
                iterations: 0,
                residual: 0.0,
            });
        }
        let _guard = lock();
        check_alive()?;
        self.stats.solves += 1;
        let t0 = Instant::now();
        self.load_matrix(a)?;
        // SAFETY: `raw` is live and holds a matrix; the lock is held.
        if unsafe { mdbc_ksp_setup(self.raw) } != 0 {
            // KSPSetUp builds the preconditioner: a failure there is the preconditioner's (a
            // missing diagonal entry for ILU, say).
            return Err(SolveError::Preconditioner(format!(
                "PETSc PC {}: {}",
                self.pc_type,
                last_error()
            )));
        }
        let t1 = Instant::now();
        self.stats.setup_time += t1 - t0;
        let result = self.iterate(a, b, x, b_norm);
        self.stats.solve_time += t1.elapsed();
        result
    }

    /// The PETSc passes of one solve, each checked on the true residual.
    fn iterate(
        &mut self,
        a: &CsrRef<'_>,
        b: &[f64],
        x: &mut [f64],
        b_norm: f64,
    ) -> Result<SolveInfo, SolveError> {
        let tol_abs = self.tolerance * b_norm;
        let mut rtol = self.tolerance;
        let mut iterations = 0usize;
        self.residual.resize(a.nrows, 0.0);
        let mut rel = f64::INFINITY;
        for _ in 0..MAX_PASSES {
            let left = self.max_iterations.saturating_sub(iterations);
            if left == 0 {
                break;
            }
            let (mut its, mut reason): (c_int, c_int) = (0, 0);
            // SAFETY: `raw` is live with an n x n matrix; `b` and `x` hold n values. The lock is
            // held.
            let rc = unsafe {
                mdbc_ksp_solve(
                    self.raw,
                    rtol,
                    c_int::try_from(left).unwrap_or(c_int::MAX),
                    b.as_ptr(),
                    x.as_mut_ptr(),
                    &mut its,
                    &mut reason,
                )
            };
            self.stats.ksp_solves += 1;
            if rc != 0 {
                return Err(SolveError::Backend(last_error()));
            }
            let its = usize::try_from(its).unwrap_or(0);
            iterations += its;
            self.stats.iterations += its as u64;
            a.residual(x, b, &mut self.residual);
            let r_norm = norm2(&self.residual);
            rel = r_norm / b_norm;
            if r_norm <= tol_abs {
                return Ok(SolveInfo {
                    iterations,
                    residual: rel,
                });
            }
            // PETSc's reason first: after a failed preconditioner it fills x with infinities.
            if reason < 0 {
                return Err(self.diverged(reason, iterations, rel));
            }
            if !r_norm.is_finite() {
                return Err(SolveError::Breakdown {
                    iterations,
                    reason: "PETSc: non-finite residual",
                });
            }
            // PETSc's test passed but the true residual did not: tighten PETSc's tolerance by
            // the missing factor (and a margin of 2) and go on from here.
            rtol = (rtol * 0.5 * tol_abs / r_norm).max(1e-300);
        }
        Err(SolveError::NotConverged {
            iterations,
            residual: rel,
        })
    }
}

impl LinearSolver for PetscKsp {
    /// Solves `A x = b` with PETSc from the initial guess in `x`.
    ///
    /// `b = 0` gives `x = 0` after 0 iterations without calling PETSc. A matrix in CSC storage
    /// is converted to CSR first.
    ///
    /// # Errors
    ///
    /// As the native solver: [`SolveError::Dimension`] (also for a system beyond 32-bit
    /// indices), [`SolveError::InvalidInput`] for non-finite input, [`SolveError::NotConverged`]
    /// with the true relative residual, [`SolveError::Breakdown`] with PETSc's converged reason,
    /// [`SolveError::Preconditioner`] when PETSc's preconditioner could not be built or failed
    /// (a zero pivot, a missing diagonal entry), and
    /// [`SolveError::Backend`] with PETSc's message for any PETSc error code.
    fn solve(&mut self, a: &CsrMatrix, b: &[f64], x: &mut [f64]) -> Result<SolveInfo, SolveError> {
        super::check_system(a, b, x)?;
        with_csr(a, |m| self.solve_csr(m, b, x))
    }

    /// `"petsc-<ksp>+<pc>"`, e.g. `"petsc-bcgs+ilu"`.
    fn name(&self) -> String {
        format!("petsc-{}+{}", self.ksp_type, self.pc_type)
    }
}

impl Drop for PetscKsp {
    fn drop(&mut self) {
        let _guard = lock();
        // After PetscFinalize the objects are gone with PETSc: nothing to destroy.
        if check_alive().is_ok() {
            // SAFETY: `raw` is live and dropped once; the lock is held. The arrays the matrix
            // borrows are freed after this, with the fields.
            unsafe { mdbc_ksp_destroy(self.raw) };
        }
    }
}
