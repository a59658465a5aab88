//! Right-preconditioned BiCGStab (van der Vorst 1992), parallel: each solve of a large system
//! runs its loops on a team of spinning threads (`team`), rayon's pool otherwise.

use super::amg::{Amg, AmgWork};
use super::csr::{with_csr, CsrRef, SPMV_PAR_ROWS};
use super::precond::{BlockIlu0, Jacobi, Preconditioner};
use super::vecops::{axpy, copy, dot, for_chunks, norm2};
use super::{CsrMatrix, LinearSolver, SolveError, SolveInfo};

/// Default relative residual tolerance of [`BiCgStab`].
pub const DEFAULT_TOLERANCE: f64 = 1e-8;

/// Iterations [`BiCgStab`] gives the AMG preconditioner before it falls back to ILU(0)
/// ([`BiCgStab::fallback_to_ilu`]). On the dam break AMG needs 4-11 iterations per solve.
pub const AMG_FALLBACK_ITERATIONS: usize = 100;

/// Default iteration limit of [`BiCgStab`].
pub const DEFAULT_MAX_ITERATIONS: usize = 1000;

/// Native BiCGStab solver, right-preconditioned, warm-started from `x` on entry.
///
/// With right preconditioning, `A M^-1 y = b`, `x = M^-1 y`, the recursively updated residual is
/// the residual of the original system, so the tolerance applies to `|b - A x| / |b|` directly.
/// When the recursive residual meets the tolerance the true residual is recomputed; the solve is
/// reported converged only when the *true* relative residual satisfies the tolerance, otherwise
/// the iteration restarts from the true residual (with a fresh shadow vector). A near-breakdown
/// (vanishing `rho`, `(r0, v)` or `omega`) also triggers one restart; a breakdown right after a
/// restart, or any non-finite value, is reported as [`SolveError::Breakdown`].
///
/// One iteration is one BiCGStab step: two matrix-vector products and two preconditioner
/// applications. Matrix-vector products, dot products and vector updates run in parallel for
/// large systems (see [`spmv`](super::spmv)); dot products use a fixed blocked reduction, so the
/// result is bit-for-bit reproducible, independent of rayon's scheduling and of the thread count.
/// The ILU(0) triangular solves are sequential unless [`BiCgStab::ilu_blocks`] splits them into
/// blocks.
///
/// Scratch vectors and preconditioner storage are kept between solves and reused when the size
/// allows, so repeated solves of similar systems allocate (almost) nothing.
#[derive(Clone, Debug)]
pub struct BiCgStab {
    /// Relative residual tolerance: converged when `|b - A x| <= tolerance * |b|`. Default
    /// [`DEFAULT_TOLERANCE`] (`1e-8`). Must be finite and non-negative.
    pub tolerance: f64,
    /// Iteration limit. Default [`DEFAULT_MAX_ITERATIONS`] (`1000`).
    pub max_iterations: usize,
    /// Preconditioner, applied from the right. Default [`Preconditioner::Ilu0`].
    pub preconditioner: Preconditioner,
    /// With [`Preconditioner::Amg`]: when the AMG hierarchy cannot be built or the iteration
    /// has not converged after [`AMG_FALLBACK_ITERATIONS`], solve again with ILU(0) from the
    /// same initial guess (the iterations of both are reported). Default true. The decision
    /// depends on the system alone, so results stay reproducible.
    pub fallback_to_ilu: bool,
    /// With [`Preconditioner::Amg`]: the most systems one AMG hierarchy serves in
    /// [`LinearSolver::solve_keyed`] (the one it was built for included) before it is built anew;
    /// a kept hierarchy keeps its coarse levels, re-indexes its finest prolongator to the new
    /// system's rows by key and smooths with the new matrix (see `Amg::setup_keyed` in
    /// `src/linsolve/amg.rs` for when it is built anew sooner). A kept hierarchy that does not
    /// converge within [`AMG_FALLBACK_ITERATIONS`] is built anew for the system before ILU(0)
    /// is tried. Default 1: every solve builds its own hierarchy (the solver of
    /// [`Solver`](crate::Solver) takes `Parameters::ppe_amg_reuse`, 16 by default).
    pub amg_reuse: usize,
    /// Diagonal blocks of the ILU(0) preconditioner (also the fallback's), factorised and applied
    /// in parallel ([`BlockIlu0`]). Default 1: plain ILU(0), whose triangular solves are
    /// sequential. The blocks depend on the matrix and this number alone, so the result does
    /// not depend on the thread count.
    pub ilu_blocks: usize,
    fallbacks: u64,
    amg_builds: u64,
    jacobi: Jacobi,
    ilu: BlockIlu0,
    amg: Amg,
    work: Workspace,
}

#[derive(Clone, Debug, Default)]
struct Workspace {
    r: Vec<f64>,
    r_hat: Vec<f64>,
    p: Vec<f64>,
    v: Vec<f64>,
    p_hat: Vec<f64>,
    s_hat: Vec<f64>,
    t: Vec<f64>,
    amg: AmgWork,
}

impl Workspace {
    fn resize(&mut self, n: usize) {
        for v in [
            &mut self.r,
            &mut self.r_hat,
            &mut self.p,
            &mut self.v,
            &mut self.p_hat,
            &mut self.s_hat,
            &mut self.t,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
    }
}

impl Default for BiCgStab {
    /// Tolerance `1e-8`, 1000 iterations, ILU(0).
    fn default() -> Self {
        BiCgStab::new(Preconditioner::default())
    }
}

impl BiCgStab {
    /// A solver with the given preconditioner and the default tolerance and iteration limit.
    pub fn new(preconditioner: Preconditioner) -> Self {
        BiCgStab {
            tolerance: DEFAULT_TOLERANCE,
            max_iterations: DEFAULT_MAX_ITERATIONS,
            preconditioner,
            jacobi: Jacobi::default(),
            ilu: BlockIlu0::default(),
            amg: Amg::default(),
            fallback_to_ilu: true,
            amg_reuse: 1,
            ilu_blocks: 1,
            fallbacks: 0,
            amg_builds: 0,
            work: Workspace::default(),
        }
    }

    /// Sets the tolerance (builder style).
    pub fn with_tolerance(mut self, tolerance: f64) -> Self {
        self.tolerance = tolerance;
        self
    }

    /// Sets the iteration limit (builder style).
    pub fn with_max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    fn check_inputs(&self, a: &CsrMatrix, b: &[f64], x: &[f64]) -> Result<(), SolveError> {
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(SolveError::InvalidInput(format!(
                "tolerance must be finite and non-negative, got {}",
                self.tolerance
            )));
        }
        super::check_system(a, b, x)
    }

    /// AMG set-up for the system `a`: keyed (possibly served by the kept hierarchy) when `keys`
    /// are given. Returns whether the hierarchy was built for `a`.
    fn setup_amg(&mut self, a: &CsrRef<'_>, keys: Option<&[u32]>) -> Result<bool, SolveError> {
        self.amg.reuse_limit = self.amg_reuse.max(1);
        let built = match keys {
            Some(k) => self.amg.setup_keyed(a, k),
            None => self.amg.setup_csr(a).map(|()| true),
        };
        if let Ok(true) = built {
            self.amg_builds += 1;
        }
        built
    }

    /// [`BiCgStab::solve_csr`] with the loops of the set-up and the iteration on a team of
    /// spinning threads (`team`), for systems large enough to have parallel loops, unless
    /// ILU(0) is split into blocks: those are rayon tasks, which a spinning team would leave to
    /// this thread alone.
    fn solve_on_team(
        &mut self,
        a: &CsrRef<'_>,
        b: &[f64],
        x: &mut [f64],
        keys: Option<&[u32]>,
    ) -> Result<SolveInfo, SolveError> {
        if a.nrows >= SPMV_PAR_ROWS && self.ilu_blocks <= 1 {
            super::team::with_team(|| self.solve_csr(a, b, x, keys))
        } else {
            self.solve_csr(a, b, x, keys)
        }
    }

    fn solve_csr(
        &mut self,
        a: &CsrRef<'_>,
        b: &[f64],
        x: &mut [f64],
        keys: Option<&[u32]>,
    ) -> Result<SolveInfo, SolveError> {
        let n = a.nrows;
        let b_norm = norm2(b);
        if b_norm == 0.0 {
            x.fill(0.0);
            return Ok(SolveInfo {
                iterations: 0,
                residual: 0.0,
            });
        }
        self.work.resize(n);
        let tol_abs = self.tolerance * b_norm;
        let pc = self.preconditioner;
        if pc == Preconditioner::Amg && self.fallback_to_ilu {
            // AMG first, within AMG_FALLBACK_ITERATIONS; a kept hierarchy that does not converge
            // is built anew for this system and tried once more; if the hierarchy cannot be built
            // or the iteration does not converge, ILU(0) from the same initial guess with the rest
            // of the budget.
            let x0 = x.to_vec();
            let budget = self.max_iterations.min(AMG_FALLBACK_ITERATIONS);
            let mut used = 0;
            let mut fresh_tried = false;
            let last_error = loop {
                let result = self.setup_amg(a, if fresh_tried { None } else { keys });
                let built = matches!(result, Ok(true));
                let first = result.and_then(|_| {
                    self.run(
                        a,
                        b,
                        x,
                        pc,
                        budget.min(self.max_iterations - used),
                        b_norm,
                        tol_abs,
                    )
                });
                let error = match first {
                    Ok(info) => {
                        self.amg.record_iterations(info.iterations);
                        return Ok(SolveInfo {
                            iterations: info.iterations + used,
                            ..info
                        });
                    }
                    Err(e) => e,
                };
                match &error {
                    SolveError::NotConverged { iterations, .. }
                    | SolveError::Breakdown { iterations, .. } => used += *iterations,
                    SolveError::Preconditioner(_) => {}
                    _ => return Err(error),
                }
                self.amg.forget();
                if built || fresh_tried || used >= self.max_iterations {
                    break error;
                }
                x.copy_from_slice(&x0);
                fresh_tried = true;
            };
            let rest = self.max_iterations.saturating_sub(used);
            if rest == 0 {
                // The whole budget went to AMG.
                return Err(last_error);
            }
            x.copy_from_slice(&x0);
            self.fallbacks += 1;
            self.ilu.factor_csr(a, self.ilu_blocks)?;
            return self
                .run(a, b, x, Preconditioner::Ilu0, rest, b_norm, tol_abs)
                .map(|info| SolveInfo {
                    iterations: info.iterations + used,
                    ..info
                })
                .map_err(|e| match e {
                    SolveError::NotConverged {
                        iterations,
                        residual,
                    } => SolveError::NotConverged {
                        iterations: iterations + used,
                        residual,
                    },
                    other => other,
                });
        }
        match pc {
            Preconditioner::None => {}
            Preconditioner::Jacobi => self.jacobi.update_csr(a)?,
            Preconditioner::Ilu0 => self.ilu.factor_csr(a, self.ilu_blocks)?,
            Preconditioner::Amg => {
                self.setup_amg(a, keys)?;
            }
        }
        let result = self.run(a, b, x, pc, self.max_iterations, b_norm, tol_abs);
        if pc == Preconditioner::Amg {
            match &result {
                Ok(info) => self.amg.record_iterations(info.iterations),
                Err(_) => self.amg.forget(),
            }
        }
        result
    }

    /// Runs [`BiCgStab::iterate`] with the workspace taken out of `self` for the duration.
    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        a: &CsrRef<'_>,
        b: &[f64],
        x: &mut [f64],
        pc: Preconditioner,
        max_iterations: usize,
        b_norm: f64,
        tol_abs: f64,
    ) -> Result<SolveInfo, SolveError> {
        let mut w = std::mem::take(&mut self.work);
        let result = self.iterate(a, b, x, &mut w, pc, max_iterations, b_norm, tol_abs);
        self.work = w;
        result
    }

    /// Solves that fell back from AMG to ILU(0) since the solver was made.
    pub fn amg_fallbacks(&self) -> u64 {
        self.fallbacks
    }

    /// AMG hierarchies built since the solver was made (with [`BiCgStab::amg_reuse`] above 1,
    /// fewer than the AMG solves).
    pub fn amg_builds(&self) -> u64 {
        self.amg_builds
    }

    fn precondition(
        &self,
        a: &CsrRef<'_>,
        pc: Preconditioner,
        r: &[f64],
        z: &mut [f64],
        amg: &mut AmgWork,
    ) {
        match pc {
            Preconditioner::None => copy(r, z),
            Preconditioner::Jacobi => self.jacobi.apply_unchecked(r, z),
            Preconditioner::Ilu0 => self.ilu.apply_unchecked(r, z),
            Preconditioner::Amg => self.amg.apply_with(a, r, z, amg),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn iterate(
        &self,
        a: &CsrRef<'_>,
        b: &[f64],
        x: &mut [f64],
        w: &mut Workspace,
        pc: Preconditioner,
        max_iterations: usize,
        b_norm: f64,
        tol_abs: f64,
    ) -> Result<SolveInfo, SolveError> {
        let mut it = 0usize;
        a.residual(x, b, &mut w.r);
        let mut r_norm = norm2(&w.r);
        let breakdown = |it: usize, reason: &'static str| SolveError::Breakdown {
            iterations: it,
            reason,
        };
        if !r_norm.is_finite() {
            return Err(breakdown(0, "non-finite initial residual"));
        }
        if r_norm <= tol_abs {
            return Ok(SolveInfo {
                iterations: 0,
                residual: r_norm / b_norm,
            });
        }
        let eps = f64::EPSILON;
        loop {
            // (Re)start: w.r holds the true residual b - A x, with norm r_norm.
            copy(&w.r, &mut w.r_hat);
            let r_hat_norm = r_norm;
            let (mut rho_prev, mut alpha, mut omega) = (1.0f64, 1.0f64, 1.0f64);
            let mut fresh = true;
            loop {
                if it >= max_iterations {
                    a.residual(x, b, &mut w.r);
                    return Err(SolveError::NotConverged {
                        iterations: it,
                        residual: norm2(&w.r) / b_norm,
                    });
                }
                let rho = dot(&w.r_hat, &w.r);
                if !rho.is_finite() {
                    return Err(breakdown(it, "non-finite rho"));
                }
                if rho.abs() <= eps * eps * r_hat_norm * r_norm {
                    if fresh {
                        return Err(breakdown(it, "rho = (r0, r) vanished"));
                    }
                    break;
                }
                if fresh {
                    copy(&w.r, &mut w.p);
                } else {
                    let beta = (rho / rho_prev) * (alpha / omega);
                    let (r, v) = (&w.r, &w.v);
                    for_chunks(&mut w.p, |o, pc| {
                        let m = pc.len();
                        for ((pi, ri), vi) in pc.iter_mut().zip(&r[o..o + m]).zip(&v[o..o + m]) {
                            *pi = ri + beta * (*pi - omega * vi);
                        }
                    });
                }
                self.precondition(a, pc, &w.p, &mut w.p_hat, &mut w.amg);
                a.mul_vec(&w.p_hat, &mut w.v);
                let rv = dot(&w.r_hat, &w.v);
                let v_norm = norm2(&w.v);
                if !(rv.is_finite() && v_norm.is_finite()) {
                    return Err(breakdown(it, "non-finite value in A M^-1 p"));
                }
                if rv.abs() <= eps * r_hat_norm * v_norm {
                    if fresh {
                        return Err(breakdown(it, "(r0, A M^-1 p) vanished"));
                    }
                    break;
                }
                alpha = rho / rv;
                it += 1;
                // s = r - alpha v, stored in r.
                axpy(-alpha, &w.v, &mut w.r);
                let s_norm = norm2(&w.r);
                if !(alpha.is_finite() && s_norm.is_finite()) {
                    return Err(breakdown(it, "non-finite alpha or s"));
                }
                if s_norm <= tol_abs {
                    // Converged at the half step; confirmed on the true residual below.
                    axpy(alpha, &w.p_hat, x);
                    break;
                }
                self.precondition(a, pc, &w.r, &mut w.s_hat, &mut w.amg);
                a.mul_vec(&w.s_hat, &mut w.t);
                let tt = dot(&w.t, &w.t);
                let ts = dot(&w.t, &w.r);
                if !(tt.is_finite() && ts.is_finite()) {
                    return Err(breakdown(it, "non-finite value in A M^-1 s"));
                }
                if tt == 0.0 || ts.abs() <= eps * tt.sqrt() * s_norm {
                    // omega ~ 0: keep the half step, then restart from the true residual.
                    axpy(alpha, &w.p_hat, x);
                    if fresh {
                        return Err(breakdown(it, "omega vanished"));
                    }
                    break;
                }
                omega = ts / tt;
                {
                    let (ph, sh) = (&w.p_hat, &w.s_hat);
                    for_chunks(x, |o, xc| {
                        let m = xc.len();
                        for ((xi, pi), si) in xc.iter_mut().zip(&ph[o..o + m]).zip(&sh[o..o + m]) {
                            *xi += alpha * pi + omega * si;
                        }
                    });
                }
                axpy(-omega, &w.t, &mut w.r);
                r_norm = norm2(&w.r);
                if !(omega.is_finite() && r_norm.is_finite()) {
                    return Err(breakdown(it, "non-finite omega or residual"));
                }
                if r_norm <= tol_abs {
                    // Confirmed on the true residual below.
                    break;
                }
                rho_prev = rho;
                fresh = false;
            }
            // The recursive residual met the tolerance, or a near-breakdown: recompute the true
            // residual; converged if it meets the tolerance, otherwise restart from it.
            a.residual(x, b, &mut w.r);
            r_norm = norm2(&w.r);
            if !r_norm.is_finite() {
                return Err(breakdown(it, "non-finite residual"));
            }
            if r_norm <= tol_abs {
                return Ok(SolveInfo {
                    iterations: it,
                    residual: r_norm / b_norm,
                });
            }
        }
    }
}

impl LinearSolver for BiCgStab {
    /// Solves `A x = b` from the initial guess in `x`.
    ///
    /// `b = 0` gives `x = 0` after 0 iterations. A matrix in CSC storage is converted to CSR
    /// first (one copy per solve).
    ///
    /// # Errors
    ///
    /// [`SolveError::Dimension`] for a non-square matrix or mismatched vector lengths;
    /// [`SolveError::InvalidInput`] for a NaN or infinity in `b`, `x` or the matrix, or an
    /// invalid tolerance; [`SolveError::Preconditioner`] when the preconditioner cannot be built
    /// (zero diagonal or pivot, naming the row); [`SolveError::Breakdown`] on a breakdown of the
    /// method; [`SolveError::NotConverged`] with the true relative residual when
    /// `max_iterations` is reached.
    fn solve(&mut self, a: &CsrMatrix, b: &[f64], x: &mut [f64]) -> Result<SolveInfo, SolveError> {
        self.check_inputs(a, b, x)?;
        with_csr(a, |m| self.solve_on_team(m, b, x, None))
    }

    /// As [`BiCgStab::solve`]; with [`Preconditioner::Amg`] and [`BiCgStab::amg_reuse`] above 1,
    /// the AMG hierarchy of an earlier keyed system may serve this one (see
    /// [`BiCgStab::amg_reuse`]).
    ///
    /// # Errors
    ///
    /// As [`BiCgStab::solve`], and [`SolveError::Dimension`] when `keys` does not have one key
    /// per row.
    fn solve_keyed(
        &mut self,
        a: &CsrMatrix,
        b: &[f64],
        x: &mut [f64],
        keys: &[u32],
    ) -> Result<SolveInfo, SolveError> {
        self.check_inputs(a, b, x)?;
        if keys.len() != a.rows() {
            return Err(SolveError::Dimension(format!(
                "{} row keys for a matrix of {} rows",
                keys.len(),
                a.rows()
            )));
        }
        with_csr(a, |m| self.solve_on_team(m, b, x, Some(keys)))
    }

    /// Drops the kept AMG hierarchy.
    fn forget(&mut self) {
        self.amg.forget();
    }

    fn name(&self) -> String {
        match self.preconditioner {
            Preconditioner::None => "bicgstab".to_string(),
            p => format!("bicgstab+{}", p.name()),
        }
    }
}
