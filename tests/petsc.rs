//! The PETSc backend of the PPE solver (feature `petsc`) against the native BiCGStab: the same
//! systems (model Poisson problems and PPEs recorded from solver steps) give the same solutions,
//! coarse still-water and dam-break runs give the same flow, options strings are honoured and
//! bad ones refused with an error, and a changed sparsity pattern rebuilds the matrix.
#![cfg(feature = "petsc")]

use std::sync::{Arc, Mutex};

use mdbc_isph::geometry::{presets, Geometry};
use mdbc_isph::linsolve::petsc::{self, PetscKsp};
use mdbc_isph::linsolve::{
    backend_by_name, spmv, BiCgStab, CsrMatrix, LinearSolver, SolveError, SolveInfo,
};
use mdbc_isph::{Parameters, Solver, Vector};

/// `|b - A x| / |b|`, computed here, independently of either solver.
fn true_residual(a: &CsrMatrix, b: &[f64], x: &[f64]) -> f64 {
    let mut ax = vec![0.0; b.len()];
    spmv(a, x, &mut ax);
    let r: f64 = ax.iter().zip(b).map(|(p, q)| (q - p).powi(2)).sum();
    let bn: f64 = b.iter().map(|v| v * v).sum();
    (r / bn).sqrt()
}

fn rel_diff(x: &[f64], y: &[f64]) -> f64 {
    let d: f64 = x.iter().zip(y).map(|(p, q)| (p - q).powi(2)).sum();
    let n: f64 = x.iter().map(|v| v * v).sum();
    (d / n).sqrt()
}

/// A 5-point Laplacian on an `m x m` grid with Dirichlet rows at the boundary, plus a first-order
/// convection term of strength `c` (which makes it non-symmetric, like the PPE), and with the
/// off-diagonal entries where `drop(i, j)` holds left out (to change the pattern).
fn model_matrix(m: usize, c: f64, drop: impl Fn(usize, usize) -> bool) -> CsrMatrix {
    let n = m * m;
    let mut tri = sprs::TriMatI::<f64, u32>::new((n, n));
    for i in 0..m {
        for j in 0..m {
            let k = i * m + j;
            tri.add_triplet(k, k, 4.0 + c);
            let mut off = |kk: usize, v: f64| {
                if !drop(k, kk) {
                    tri.add_triplet(k, kk, v);
                }
            };
            if i > 0 {
                off(k - m, -1.0 - c);
            }
            if i + 1 < m {
                off(k + m, -1.0);
            }
            if j > 0 {
                off(k - 1, -1.0);
            }
            if j + 1 < m {
                off(k + 1, -1.0);
            }
        }
    }
    tri.to_csr::<usize>()
}

fn rhs(n: usize) -> Vec<f64> {
    (0..n).map(|i| (0.37 * i as f64).sin() + 0.5).collect()
}

const TOL: f64 = 1e-8;

/// Solves with `s` from a zero guess and checks the reported residual against one computed
/// here: both at most the tolerance.
fn solve_checked(s: &mut dyn LinearSolver, a: &CsrMatrix, b: &[f64]) -> (Vec<f64>, SolveInfo) {
    let mut x = vec![0.0; b.len()];
    let info = s
        .solve(a, b, &mut x)
        .unwrap_or_else(|e| panic!("{}: {e}", s.name()));
    let r = true_residual(a, b, &x);
    // The backend's own residual and this one are the same quantity summed in different order:
    // they agree to rounding, a few ulps of |b| relative to |b - A x|.
    assert!(
        (r - info.residual).abs() <= 1e-6 * r.max(1e-300) + 1e-15,
        "{}: reported residual {} but |b - A x| / |b| = {r}",
        s.name(),
        info.residual
    );
    assert!(r <= TOL, "{}: residual {r} above the tolerance", s.name());
    (x, info)
}

#[test]
fn a_model_problem_gives_the_native_solution() {
    let a = model_matrix(40, 0.5, |_, _| false);
    let b = rhs(a.rows());
    let (xn, native) = solve_checked(&mut BiCgStab::default().with_tolerance(TOL), &a, &b);
    let mut p = PetscKsp::new("", TOL, 1000).unwrap();
    assert_eq!(p.name(), "petsc-bcgs+ilu");
    let (xp, info) = solve_checked(&mut p, &a, &b);
    // Both residuals are below 1e-8, so each solution is within cond(A) * 1e-8 of the exact one;
    // the condition number of this 1600-unknown operator is about 1e3 (smallest eigenvalue
    // ~ 2 pi^2 / 41^2 of a diagonal ~ 4.5), so 1e-8 * 1e3 * 2 = 2e-5 bounds the difference.
    let d = rel_diff(&xn, &xp);
    assert!(d <= 2e-5, "solutions differ by {d}");
    // The same method with the same preconditioner from the same side: the iteration counts
    // are close (PETSc's BiCGStab differs from the native one in its restart and breakdown
    // handling only, and ILU(0) is the same factorisation).
    assert!(
        info.iterations.abs_diff(native.iterations) <= native.iterations / 4 + 2,
        "PETSc {} iterations, native {}",
        info.iterations,
        native.iterations
    );
    let st = p.stats();
    assert_eq!((st.solves, st.matrix_builds, st.value_updates), (1, 1, 0));
    assert_eq!(st.iterations, info.iterations as u64);
    assert!(st.setup_time.as_secs_f64() > 0.0 && st.solve_time.as_secs_f64() > 0.0);
}

/// Wraps the native solver and keeps every system it solves: matrix, right-hand side, initial
/// guess and solution.
struct Recorder {
    inner: BiCgStab,
    systems: Arc<Mutex<Vec<Recorded>>>,
}

struct Recorded {
    a: CsrMatrix,
    b: Vec<f64>,
    x0: Vec<f64>,
    x: Vec<f64>,
}

impl LinearSolver for Recorder {
    fn solve(&mut self, a: &CsrMatrix, b: &[f64], x: &mut [f64]) -> Result<SolveInfo, SolveError> {
        let x0 = x.to_vec();
        let info = self.inner.solve(a, b, x)?;
        self.systems.lock().unwrap().push(Recorded {
            a: a.clone(),
            b: b.to_vec(),
            x0,
            x: x.to_vec(),
        });
        Ok(info)
    }

    fn name(&self) -> String {
        "recorder".to_string()
    }
}

fn params(dx: f64) -> Parameters {
    Parameters {
        dx,
        ..Parameters::default()
    }
}

fn record(geometry: &Geometry, steps: usize) -> Vec<Recorded> {
    let p = params(0.02);
    let systems = Arc::new(Mutex::new(Vec::new()));
    let mut s = Solver::new(p.clone(), geometry).unwrap();
    // The solver's own native configuration (src/linsolve/mod.rs, `backend_by_name`).
    let native = BiCgStab::default()
        .with_tolerance(p.ppe_tolerance)
        .with_max_iterations(p.ppe_max_iterations);
    s.set_linear_solver(Box::new(Recorder {
        inner: native,
        systems: systems.clone(),
    }));
    for _ in 0..steps {
        s.step().unwrap();
    }
    drop(s);
    Arc::try_unwrap(systems).ok().unwrap().into_inner().unwrap()
}

#[test]
fn recorded_ppes_give_the_native_solution() {
    let mut systems = record(&presets::still_tank(1.0, 0.5, 0.7), 4);
    systems.extend(record(&presets::lobovsky_tank(), 4));
    let p = params(0.02);
    let mut ksp = PetscKsp::from_parameters("", &p).unwrap();
    for (k, s) in systems.iter().enumerate() {
        let mut x = s.x0.clone();
        let info = ksp.solve(&s.a, &s.b, &mut x).unwrap();
        let r = true_residual(&s.a, &s.b, &x);
        assert!(r <= p.ppe_tolerance, "system {k}: residual {r}");
        assert!((r - info.residual).abs() <= 1e-6 * r + 1e-15, "system {k}");
        let d = rel_diff(&s.x, &x);
        println!(
            "system {k}: {} unknowns, {} iterations, residual {r:.2e}, differs from native by {d:.2e}",
            s.b.len(),
            info.iterations
        );
        assert!(
            d <= 1e-6,
            "system {k}: PETSc and native pressures differ by {d}"
        );
    }
    let st = ksp.stats();
    println!("{st:?}");
    assert_eq!(st.solves as usize, systems.len());
    assert_eq!(
        (st.matrix_builds + st.value_updates) as usize,
        systems.len()
    );
}

struct Outcome {
    steps: u64,
    positions: Vec<Vector>,
    pressures: Vec<f64>,
    probe: f64,
}

/// Runs `geometry` at dx = 0.02 m with the PPE solver `backend` for whole steps until `t_end`
/// (not `advance_to`, whose shortened last step would make the compared state depend on how a
/// step of a few microseconds ends).
fn run(geometry: &Geometry, t_end: f64, backend: &str) -> Outcome {
    let p = params(0.02);
    let mut s = Solver::new(p.clone(), geometry).unwrap();
    s.set_linear_solver(backend_by_name(backend, "", &p).unwrap());
    while s.time() < t_end {
        s.step().unwrap();
    }
    let f = s.fields();
    let n = s.particles().n_fluid;
    Outcome {
        steps: s.steps(),
        positions: f.position[..n].to_vec(),
        pressures: f.pressure[..n].to_vec(),
        probe: s.pressure_at(Vector::new(0.01, 0.01)).unwrap(),
    }
}

/// Runs both backends and checks that they agree.
///
/// Each PPE is solved to a relative residual of 1e-8 by both, so each step's pressures differ
/// by about cond(A) * 1e-8 relative (1e-8 measured on the recorded systems above); the
/// differences then travel with the flow. Measured at dx = 0.02 m: still water to 0.5 s moves
/// the particles apart by 2e-11 m with pressures at most 1.6e-4 Pa apart, the dam break to 0.3 s
/// (before the impact on the far wall, while the flow is smooth) by 1.3e-9 m with pressures at
/// most 2.3e-4 Pa apart; the floor probes agree to 1e-4 Pa. The bounds leave a margin of 75 or
/// more over those: positions within 1e-7 m (dx / 200000), fluid pressures and the probe within
/// 1e-5 rho g H (0.03 Pa for the dam break), `H` the initial depth. A wrong solve (a tolerance
/// ignored, a stale matrix) moves them by orders of magnitude more.
fn compare(geometry: &Geometry, t_end: f64, depth: f64, what: &str) {
    let native = run(geometry, t_end, "native");
    let petsc = run(geometry, t_end, "petsc");
    assert_eq!(
        native.steps, petsc.steps,
        "{what}: the same number of steps"
    );
    assert_eq!(native.positions.len(), petsc.positions.len());
    let dpos = native
        .positions
        .iter()
        .zip(&petsc.positions)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    let dp = native
        .pressures
        .iter()
        .zip(&petsc.pressures)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let dprobe = (native.probe - petsc.probe).abs();
    println!(
        "{what}: {} steps; largest position difference {dpos:.3e} m, largest pressure \
         difference {dp:.3e} Pa, floor probe {:.6} against {:.6} Pa",
        native.steps, native.probe, petsc.probe
    );
    let rho_g_h = 1000.0 * 9.81 * depth;
    assert!(native.probe > 0.3 * rho_g_h, "{what}: the probe is wet");
    assert!(dpos <= 1e-7, "{what}: positions differ by {dpos} m");
    assert!(dp <= 1e-5 * rho_g_h, "{what}: pressures differ by {dp} Pa");
    assert!(
        dprobe <= 1e-5 * rho_g_h,
        "{what}: probes differ by {dprobe} Pa"
    );
}

#[test]
fn coarse_still_water_runs_agree() {
    compare(&presets::still_tank(1.0, 0.5, 0.7), 0.5, 0.5, "still water");
}

#[test]
fn coarse_dam_breaks_agree() {
    compare(&presets::lobovsky_tank(), 0.3, 0.3, "dam break");
}

#[test]
fn options_choose_the_method_and_bad_ones_are_errors() {
    let a = model_matrix(30, 0.5, |_, _| false);
    let b = rhs(a.rows());
    let (_, bcgs) = solve_checked(&mut PetscKsp::new("", TOL, 5000).unwrap(), &a, &b);
    let mut jac = PetscKsp::new("-ksp_type gmres -pc_type jacobi", TOL, 5000).unwrap();
    assert_eq!((jac.ksp_type(), jac.pc_type()), ("gmres", "jacobi"));
    assert_eq!(jac.name(), "petsc-gmres+jacobi");
    let (_, gmres) = solve_checked(&mut jac, &a, &b);
    // GMRES is preconditioned from the right too: PETSc's test is on the true residual, and one
    // KSPSolve does.
    assert_eq!(jac.stats().ksp_solves, 1);
    // CG keeps PETSc's default (left, preconditioned norm); the true residual is checked all the
    // same (`solve_checked`), with more KSPSolve passes when PETSc's test stopped too early.
    let mut cg = PetscKsp::new("-ksp_type cg -pc_type jacobi", TOL, 5000).unwrap();
    solve_checked(&mut cg, &model_matrix(30, 0.0, |_, _| false), &b);
    println!(
        "bcgs+ilu {} its, gmres+jacobi {} its",
        bcgs.iterations, gmres.iterations
    );
    assert_ne!(bcgs.iterations, gmres.iterations);
    // Every option was read.
    assert_eq!(jac.unused_options().unwrap(), Vec::<String>::new());

    // Multigrid, with an option of its level smoothers: read inside PETSc's set-up, from the
    // backend's private database.
    let mut gamg = PetscKsp::new(
        "-ksp_type gmres -pc_type gamg -mg_levels_ksp_type richardson -mdbc_typo 1",
        TOL,
        5000,
    )
    .unwrap();
    solve_checked(&mut gamg, &a, &b);
    assert_eq!(
        gamg.unused_options().unwrap(),
        vec!["mdbc_typo".to_string()]
    );

    // A direct solve: one iteration.
    let (_, lu) = solve_checked(
        &mut PetscKsp::new("-ksp_type preonly -pc_type lu", TOL, 10).unwrap(),
        &a,
        &b,
    );
    assert_eq!(lu.iterations, 1);

    for bad in [
        "-pc_type nonsense",
        "-ksp_type nonsense",
        "-ksp_type gmres -ksp_gmres_restart notanumber",
    ] {
        match PetscKsp::new(bad, TOL, 100) {
            Err(SolveError::InvalidInput(m)) => {
                assert!(m.contains(bad), "{bad}: {m}");
                println!("{bad}: {m}");
            }
            other => panic!("{bad}: expected InvalidInput, got {other:?}"),
        }
        let p = params(0.02);
        let e = backend_by_name("petsc", bad, &p).err().expect("an error");
        assert!(e.contains("PETSc"), "{e}");
    }
    assert!(PetscKsp::new("-ksp_type gmres\0", TOL, 10).is_err());
    assert!(PetscKsp::new("", f64::NAN, 10).is_err());
    assert!(PetscKsp::new("", TOL, 0).is_err());
}

#[test]
fn the_host_options_database_is_untouched() {
    // Options given to one backend do not leak into another one made afterwards.
    let _gmres = PetscKsp::new("-ksp_type gmres -pc_type jacobi", TOL, 100).unwrap();
    let plain = PetscKsp::new("", TOL, 100).unwrap();
    assert_eq!(plain.name(), "petsc-bcgs+ilu");
    let s = petsc::state();
    assert!(s.initialized && !s.finalized && s.initialized_by_library);
}

#[test]
fn a_changed_pattern_rebuilds_the_matrix_and_values_are_updated_in_place() {
    let mut ksp = PetscKsp::new("", TOL, 1000).unwrap();
    let a1 = model_matrix(20, 0.5, |_, _| false);
    let b1 = rhs(a1.rows());
    solve_checked(&mut ksp, &a1, &b1);
    // Same pattern, other values.
    let a2 = model_matrix(20, 1.5, |_, _| false);
    let (x2, reused) = solve_checked(&mut ksp, &a2, &b1);
    assert_eq!(
        (ksp.stats().matrix_builds, ksp.stats().value_updates),
        (1, 1)
    );
    // The preconditioner was rebuilt for the new values: the same iterations as a fresh
    // backend's (a stale ILU(0) of a1 would take others).
    let (_, fresh) = solve_checked(&mut PetscKsp::new("", TOL, 1000).unwrap(), &a2, &b1);
    assert_eq!(reused.iterations, fresh.iterations);
    // Which a preconditioner kept on purpose for a1 (-ksp_reuse_preconditioner) does not.
    let mut stale = PetscKsp::new("-ksp_reuse_preconditioner", TOL, 1000).unwrap();
    solve_checked(&mut stale, &a1, &b1);
    let (_, kept) = solve_checked(&mut stale, &a2, &b1);
    assert_ne!(kept.iterations, fresh.iterations);
    // The values really changed: the solution is a2's, not a1's.
    let (x2n, _) = solve_checked(&mut BiCgStab::default(), &a2, &b1);
    assert!(rel_diff(&x2, &x2n) <= 1e-5);
    // Same size, fewer entries.
    let a3 = model_matrix(20, 0.5, |k, kk| (k + kk) % 7 == 0);
    assert_ne!(a3.nnz(), a1.nnz());
    solve_checked(&mut ksp, &a3, &b1);
    // Same size and entry count, other columns.
    let a4 = model_matrix(20, 0.5, |k, kk| (k + kk) % 7 == 1);
    solve_checked(&mut ksp, &a4, &b1);
    // Another size.
    let a5 = model_matrix(27, 0.5, |_, _| false);
    let b5 = rhs(a5.rows());
    solve_checked(&mut ksp, &a5, &b5);
    // Back to the first matrix.
    solve_checked(&mut ksp, &a1, &b1);
    let st = ksp.stats();
    assert_eq!((st.solves, st.matrix_builds, st.value_updates), (6, 5, 1));
    // b = 0 gives x = 0 without PETSc.
    let mut x = vec![1.0; b1.len()];
    let info = ksp.solve(&a1, &vec![0.0; b1.len()], &mut x).unwrap();
    assert_eq!(info.iterations, 0);
    assert!(x.iter().all(|v| *v == 0.0));
    assert_eq!(ksp.stats().solves, 6);
}

#[test]
fn failures_are_errors() {
    let a = model_matrix(10, 0.5, |_, _| false);
    let b = rhs(a.rows());
    let n = b.len();
    // Too few iterations.
    let mut one = PetscKsp::new("", 1e-12, 1).unwrap();
    match one.solve(&a, &b, &mut vec![0.0; n]) {
        Err(SolveError::NotConverged {
            iterations,
            residual,
        }) => assert!(iterations == 1 && residual > 1e-12),
        other => panic!("expected NotConverged, got {other:?}"),
    }
    // ILU(0) of a matrix with a stored zero on the diagonal (a zero pivot), and of one whose
    // diagonal entry is not stored at all (PETSc's ILU refuses to build).
    let mut ksp = PetscKsp::new("", TOL, 100).unwrap();
    for store_zero in [true, false] {
        let mut tri = sprs::TriMatI::<f64, u32>::new((2, 2));
        if store_zero {
            tri.add_triplet(0, 0, 0.0);
        }
        tri.add_triplet(0, 1, 1.0);
        tri.add_triplet(1, 0, 1.0);
        tri.add_triplet(1, 1, 1.0);
        let z: CsrMatrix = tri.to_csr::<usize>();
        match ksp.solve(&z, &[1.0, 2.0], &mut [0.0, 0.0]) {
            Err(SolveError::Preconditioner(m)) => println!("zero pivot: {m}"),
            other => panic!("expected a preconditioner failure, got {other:?}"),
        }
    }
    // The backend still works afterwards.
    solve_checked(&mut ksp, &a, &b);
    // Bad input.
    let mut bad_b = b.clone();
    bad_b[3] = f64::NAN;
    assert!(matches!(
        ksp.solve(&a, &bad_b, &mut vec![0.0; n]),
        Err(SolveError::InvalidInput(_))
    ));
    assert!(matches!(
        ksp.solve(&a, &b[1..], &mut vec![0.0; n]),
        Err(SolveError::Dimension(_))
    ));
}

#[test]
fn backends_on_several_threads_at_once() {
    let handles: Vec<_> = (0..3)
        .map(|t| {
            std::thread::spawn(move || {
                let a = model_matrix(25 + t, 0.5, |_, _| false);
                let b = rhs(a.rows());
                let mut ksp = PetscKsp::new("", TOL, 1000).unwrap();
                for _ in 0..5 {
                    solve_checked(&mut ksp, &a, &b);
                }
            })
        })
        .collect();
    for h in handles {
        h.join().unwrap();
    }
}

#[test]
fn backend_by_name_builds_both() {
    let p = params(0.02);
    assert_eq!(
        backend_by_name("native", "", &p).unwrap().name(),
        "bicgstab+ilu0"
    );
    assert_eq!(
        backend_by_name("petsc", "", &p).unwrap().name(),
        "petsc-bcgs+ilu"
    );
    assert_eq!(
        backend_by_name("petsc", "-pc_type jacobi", &p)
            .unwrap()
            .name(),
        "petsc-bcgs+jacobi"
    );
    assert!(backend_by_name("native", "-ksp_type gmres", &p).is_err());
    assert!(backend_by_name("PETSc", "", &p).is_err());
    let bad = Parameters {
        ppe_tolerance: 2.0,
        ..p
    };
    assert!(backend_by_name("petsc", "", &bad).is_err());
}

#[test]
fn multigrid_survives_pattern_and_size_changes() {
    // GAMG keeps the sizes of its levels: a new pattern needs a new KSP, not a reset one.
    for options in ["-pc_type gamg", "-ksp_type gmres -pc_type gamg"] {
        let mut ksp = PetscKsp::new(options, TOL, 1000).unwrap();
        for (m, every) in [(20, 0), (20, 7), (27, 0), (15, 5), (15, 5)] {
            let a = model_matrix(m, 0.5, |k, kk| every > 0 && (k + kk) % every == 0);
            solve_checked(&mut ksp, &a, &rhs(a.rows()));
        }
        let st = ksp.stats();
        assert_eq!((st.matrix_builds, st.value_updates), (4, 1), "{options}");
    }
}
