//! Native PPE preconditioners side by side on the Lobovsky et al. (2014) dam break.
//!
//! `cargo bench --bench ppe_precond -- [--dx 0.005] [--t-end 0.1] [--steps N] [--threads 2]
//! [--drive ilu0|amg|jacobi] [--ilu-blocks 2,4]` runs the dam break with the `--drive`
//! preconditioner (default ILU(0)) driving the flow; every PPE of the run is also solved, from
//! the same initial guess, by BiCGStab with each native preconditioner (Jacobi, ILU(0), block
//! ILU(0) with each block count of `--ilu-blocks`, default 2, AMG), one after the other, so that
//! they share whatever else loads the machine. One markdown row per preconditioner: solves, iterations mean / max, milliseconds per solve (set-up included), the
//! milliseconds of the preconditioner's set-up alone, and for AMG the level sizes and operator
//! complexity of the last system. Halving `--dx` multiplies the particle count by four.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use mdbc_isph::geometry::presets;
use mdbc_isph::linsolve::{
    Amg, BiCgStab, BlockIlu0, CsrMatrix, Jacobi, LinearSolver, Preconditioner, SolveError,
    SolveInfo,
};
use mdbc_isph::params::PpePreconditioner;
use mdbc_isph::{Parameters, Solver};

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

struct Entry {
    pc: Preconditioner,
    blocks: usize,
    solver: BiCgStab,
    iterations: Vec<usize>,
    seconds: f64,
    setup_seconds: f64,
    failures: usize,
    first_error: Option<String>,
}

struct Compare {
    entries: Arc<Mutex<Vec<Entry>>>,
    drive: BiCgStab,
    unknowns: Arc<Mutex<Vec<usize>>>,
    amg_shape: Arc<Mutex<(Vec<usize>, f64)>>,
}

impl LinearSolver for Compare {
    fn solve(&mut self, a: &CsrMatrix, b: &[f64], x: &mut [f64]) -> Result<SolveInfo, SolveError> {
        self.unknowns.lock().unwrap().push(b.len());
        let x0 = x.to_vec();
        for e in self.entries.lock().unwrap().iter_mut() {
            let t = Instant::now();
            match e.pc {
                Preconditioner::Jacobi => drop(Jacobi::new(a)),
                Preconditioner::Ilu0 => drop(BlockIlu0::new(a, e.blocks)),
                Preconditioner::Amg => {
                    if let Ok(m) = Amg::new(a) {
                        *self.amg_shape.lock().unwrap() =
                            (m.level_sizes(), m.operator_complexity());
                    }
                }
                _ => {}
            }
            e.setup_seconds += t.elapsed().as_secs_f64();
            let mut y = x0.clone();
            let t = Instant::now();
            let r = e.solver.solve(a, b, &mut y);
            e.seconds += t.elapsed().as_secs_f64();
            match r {
                Ok(info) => e.iterations.push(info.iterations),
                Err(err) => {
                    e.failures += 1;
                    e.first_error.get_or_insert(err.to_string());
                }
            }
        }
        self.drive.solve(a, b, x)
    }

    fn name(&self) -> String {
        "compare".to_string()
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |name: &str, default: f64| -> f64 {
        arg(&args, name)
            .and_then(|s| s.parse().ok())
            .unwrap_or(default)
    };
    let dx = get("--dx", 0.005);
    let t_end = get("--t-end", 0.1);
    let max_steps: u64 = arg(&args, "--steps")
        .and_then(|s| s.parse().ok())
        .unwrap_or(u64::MAX);
    if let Some(n) = arg(&args, "--threads").and_then(|s| s.parse::<usize>().ok()) {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .expect("thread pool");
    }
    let drive = match arg(&args, "--drive").as_deref() {
        None | Some("ilu0") => PpePreconditioner::Ilu0,
        Some("amg") => PpePreconditioner::Amg,
        Some("jacobi") => PpePreconditioner::Jacobi,
        Some(other) => panic!("unknown --drive {other:?}: expected ilu0, amg or jacobi"),
    };
    let params = Parameters {
        dx,
        ppe_preconditioner: drive,
        ..Parameters::default()
    };
    let make = |pc| {
        BiCgStab::new(pc)
            .with_tolerance(params.ppe_tolerance)
            .with_max_iterations(params.ppe_max_iterations)
    };
    let blocks: Vec<usize> = arg(&args, "--ilu-blocks")
        .unwrap_or_else(|| "2".to_string())
        .split(',')
        .map(|b| {
            b.parse()
                .expect("--ilu-blocks: block counts separated by commas")
        })
        .collect();
    let mut configurations = vec![(Preconditioner::Jacobi, 1), (Preconditioner::Ilu0, 1)];
    configurations.extend(blocks.iter().map(|&b| (Preconditioner::Ilu0, b)));
    configurations.push((Preconditioner::Amg, 1));
    let entries: Vec<Entry> = configurations
        .into_iter()
        .map(|(pc, blocks)| {
            let mut solver = make(pc);
            solver.ilu_blocks = blocks;
            Entry {
                pc,
                blocks,
                solver,
                iterations: Vec::new(),
                seconds: 0.0,
                setup_seconds: 0.0,
                failures: 0,
                first_error: None,
            }
        })
        .collect();
    let entries = Arc::new(Mutex::new(entries));
    let unknowns = Arc::new(Mutex::new(Vec::new()));
    let amg_shape = Arc::new(Mutex::new((Vec::new(), 0.0)));
    let mut solver = Solver::new(params.clone(), &presets::lobovsky_tank()).expect("valid case");
    let drive_pc = match drive {
        PpePreconditioner::Jacobi => Preconditioner::Jacobi,
        PpePreconditioner::Ilu0 => Preconditioner::Ilu0,
        PpePreconditioner::Amg => Preconditioner::Amg,
    };
    solver.set_linear_solver(Box::new(Compare {
        entries: entries.clone(),
        drive: make(drive_pc),
        unknowns: unknowns.clone(),
        amg_shape: amg_shape.clone(),
    }));
    let (nf, nd) = (solver.particles().n_fluid, solver.particles().n_dummy());
    let start = Instant::now();
    while solver.time() < t_end && solver.steps() < max_steps {
        if let Err(e) = solver.step() {
            println!("stopped early: {e}");
            break;
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let unknowns = unknowns.lock().unwrap();
    let mean_unknowns = unknowns.iter().sum::<usize>() as f64 / unknowns.len().max(1) as f64;
    println!(
        "Lobovsky dam break, dx = {dx} m: {nf} fluid particles, {nd} dummies; {} steps \
         to t = {:.4} s driven by {:?}; {mean_unknowns:.0} PPE unknowns on average; {} threads; \
         {wall:.0} s in all",
        solver.steps(),
        solver.time(),
        drive,
        rayon::current_num_threads()
    );
    println!();
    println!(
        "| preconditioner | solves | failed | iterations mean / max | ms per solve | set-up ms |"
    );
    println!("|---|---|---|---|---|---|");
    for e in entries.lock().unwrap().iter() {
        let n = e.iterations.len() + e.failures;
        let name = if e.pc == Preconditioner::Ilu0 && e.blocks > 1 {
            format!("ilu0, {} blocks", e.blocks)
        } else {
            e.pc.name().to_string()
        };
        println!(
            "| {name} | {} | {} | {:.1} / {} | {:.2} | {:.2} |",
            n,
            e.failures,
            e.iterations.iter().sum::<usize>() as f64 / e.iterations.len().max(1) as f64,
            e.iterations.iter().max().copied().unwrap_or(0),
            1e3 * e.seconds / n.max(1) as f64,
            1e3 * e.setup_seconds / n.max(1) as f64,
        );
        if let Some(err) = &e.first_error {
            println!("{}: first failure: {err}", e.pc.name());
        }
    }
    let shape = amg_shape.lock().unwrap();
    println!();
    println!(
        "AMG levels of the last system: {:?}, operator complexity {:.2}",
        shape.0, shape.1
    );
}
