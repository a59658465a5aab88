//! Time per PPE solve and iterations, native BiCGStab against the PETSc backend (feature
//! `petsc`), on the Lobovsky et al. (2014) dam break.
//!
//! `cargo bench --features petsc --bench ppe_backends -- [--dx 0.005] [--t-end 0.1]
//! [--steps N] [--threads 2]` runs the dam break with the native solver driving the flow; every
//! PPE of the run is also solved, from the same initial guess, by each other backend (the
//! native solver on one thread, PETSc BCGS + ILU(0), PETSc BCGS + GAMG, PETSc GMRES + GAMG),
//! and one markdown table row per backend is printed: solves, mean and largest iterations,
//! mean milliseconds per solve (set-up included) and, for PETSc, the part of it spent building
//! the matrix and the preconditioner, and the largest relative residual. `--steps` stops after
//! that many steps (before `--t-end`).

use std::sync::{Arc, Mutex};
use std::time::Instant;

use mdbc_isph::geometry::presets;
use mdbc_isph::linsolve::petsc::PetscKsp;
use mdbc_isph::linsolve::{
    BiCgStab, CsrMatrix, LinearSolver, Preconditioner, SolveError, SolveInfo,
};
use mdbc_isph::{Parameters, Solver};

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

/// One backend's tally.
struct Tally {
    label: String,
    threads: String,
    solves: usize,
    failures: usize,
    iterations: Vec<usize>,
    seconds: f64,
    max_residual: f64,
    first_error: Option<String>,
}

impl Tally {
    fn new(label: &str, threads: &str) -> Self {
        Tally {
            label: label.to_string(),
            threads: threads.to_string(),
            solves: 0,
            failures: 0,
            iterations: Vec::new(),
            seconds: 0.0,
            max_residual: 0.0,
            first_error: None,
        }
    }

    fn add(&mut self, result: &Result<SolveInfo, SolveError>, seconds: f64) {
        self.solves += 1;
        self.seconds += seconds;
        match result {
            Ok(info) => {
                self.iterations.push(info.iterations);
                self.max_residual = self.max_residual.max(info.residual);
            }
            Err(e) => {
                self.failures += 1;
                self.first_error.get_or_insert_with(|| e.to_string());
            }
        }
    }
}

/// What the wrapper keeps between solves.
struct State {
    native: BiCgStab,
    native_tally: Tally,
    serial: BiCgStab,
    serial_tally: Tally,
    serial_pool: rayon::ThreadPool,
    petsc: Vec<(PetscKsp, Tally)>,
    unknowns: Vec<usize>,
    nnz: Vec<usize>,
}

/// The solver given to `Solver`: the native result drives the flow; every other backend solves
/// the same system from the same initial guess on a copy.
struct Compare(Arc<Mutex<State>>);

impl LinearSolver for Compare {
    fn solve(&mut self, a: &CsrMatrix, b: &[f64], x: &mut [f64]) -> Result<SolveInfo, SolveError> {
        let mut st = self.0.lock().unwrap();
        let st = &mut *st;
        st.unknowns.push(b.len());
        st.nnz.push(a.nnz());
        let x0 = x.to_vec();
        for (ksp, tally) in &mut st.petsc {
            let mut y = x0.clone();
            let t = Instant::now();
            let r = ksp.solve(a, b, &mut y);
            tally.add(&r, t.elapsed().as_secs_f64());
        }
        {
            let mut y = x0.clone();
            let serial = &mut st.serial;
            let t = Instant::now();
            let r = st.serial_pool.install(|| serial.solve(a, b, &mut y));
            st.serial_tally.add(&r, t.elapsed().as_secs_f64());
        }
        let t = Instant::now();
        let r = st.native.solve(a, b, x);
        st.native_tally.add(&r, t.elapsed().as_secs_f64());
        r
    }

    fn name(&self) -> String {
        "compare".to_string()
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dx: f64 = arg(&args, "--dx")
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.005);
    let t_end: f64 = arg(&args, "--t-end")
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.1);
    let max_steps: u64 = arg(&args, "--steps")
        .and_then(|s| s.parse().ok())
        .unwrap_or(u64::MAX);
    if let Some(n) = arg(&args, "--threads").and_then(|s| s.parse::<usize>().ok()) {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .expect("thread pool");
    }
    let threads = rayon::current_num_threads();
    let params = Parameters {
        dx,
        ..Parameters::default()
    };
    let native = || {
        BiCgStab::new(Preconditioner::Ilu0)
            .with_tolerance(params.ppe_tolerance)
            .with_max_iterations(params.ppe_max_iterations)
    };
    let petsc = [
        ("PETSc BCGS + ILU(0)", ""),
        ("PETSc BCGS + GAMG", "-pc_type gamg"),
        ("PETSc GMRES + GAMG", "-ksp_type gmres -pc_type gamg"),
    ]
    .iter()
    .map(|(label, options)| {
        let ksp = PetscKsp::from_parameters(options, &params).expect("PETSc backend");
        (ksp, Tally::new(&format!("{label} `{options}`"), "1"))
    })
    .collect();
    let state = Arc::new(Mutex::new(State {
        native: native(),
        native_tally: Tally::new("native BiCGStab + ILU(0)", &threads.to_string()),
        serial: native(),
        serial_tally: Tally::new("native BiCGStab + ILU(0)", "1"),
        serial_pool: rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("thread pool"),
        petsc,
        unknowns: Vec::new(),
        nnz: Vec::new(),
    }));
    let mut solver = Solver::new(params.clone(), &presets::lobovsky_tank()).expect("valid case");
    solver.set_linear_solver(Box::new(Compare(state.clone())));
    let (nf, nd) = (solver.particles().n_fluid, solver.particles().n_dummy());
    let start = Instant::now();
    while solver.time() < t_end && solver.steps() < max_steps {
        if let Err(e) = solver.step() {
            println!("stopped early: {e}");
            break;
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let st = state.lock().unwrap();
    let mean = |v: &[usize]| v.iter().sum::<usize>() as f64 / v.len().max(1) as f64;
    println!(
        "Lobovsky dam break, dx = {dx} m: {nf} fluid particles, {nd} dummies; {} steps to \
         t = {:.4} s; PPE {:.0} unknowns and {:.0} stored entries on average; tolerance {:e}; \
         {wall:.0} s in all",
        solver.steps(),
        solver.time(),
        mean(&st.unknowns),
        mean(&st.nnz),
        params.ppe_tolerance
    );
    println!();
    println!("| backend | threads | solves | failed | iterations mean / max | ms per solve | of which set-up ms | largest residual |");
    println!("|---|---|---|---|---|---|---|---|");
    let row = |t: &Tally, setup: Option<f64>| {
        println!(
            "| {} | {} | {} | {} | {:.1} / {} | {:.2} | {} | {:.1e} |",
            t.label,
            t.threads,
            t.solves,
            t.failures,
            mean(&t.iterations),
            t.iterations.iter().max().copied().unwrap_or(0),
            1e3 * t.seconds / t.solves.max(1) as f64,
            setup.map_or("-".to_string(), |s| format!("{:.2}", 1e3 * s)),
            t.max_residual
        );
    };
    row(&st.native_tally, None);
    row(&st.serial_tally, None);
    for (ksp, tally) in &st.petsc {
        let s = ksp.stats();
        row(
            tally,
            Some(s.setup_time.as_secs_f64() / s.solves.max(1) as f64),
        );
    }
    for t in std::iter::once(&st.native_tally)
        .chain(std::iter::once(&st.serial_tally))
        .chain(st.petsc.iter().map(|(_, t)| t))
    {
        if let Some(e) = &t.first_error {
            println!("{}: first failure: {e}", t.label);
        }
    }
    for (ksp, _) in &st.petsc {
        let s = ksp.stats();
        println!(
            "{}: {} matrices built, {} value updates, {} KSPSolve calls for {} solves",
            ksp.name(),
            s.matrix_builds,
            s.value_updates,
            s.ksp_solves,
            s.solves
        );
    }
}
