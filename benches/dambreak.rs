//! Cost of the time step on the Lobovsky et al. (2014) dam break.
//!
//! `cargo bench --bench dambreak -- [--dx 0.005] [--t-end 0.2] [--threads N]
//! [--precond ilu0|amg|jacobi] [--amg-reuse N] [--ilu-blocks N] [--steps N]` prints one table
//! row: particles, steps, the median and mean wall-clock time per step, PPE iterations per step,
//! and the wall-clock per simulated second next to the paper's (6 h for 3 s on 8 cores); then a
//! table of the time per stage of the step (`Solver::stage_times`), and the peak resident set
//! (VmHWM of /proc/self/status, Linux) per particle, with every block of 1 MiB or more mapped
//! as in the command-line tool (`mdbc_isph::memory`; `--default-malloc` keeps glibc's
//! defaults). `--steps N` stops after N steps (for the
//! finest resolutions of a scaling study); `--amg-reuse N` sets `Parameters::ppe_amg_reuse`,
//! `--ilu-blocks N` `Parameters::ppe_ilu_blocks`; `--from FILE` starts from a checkpoint of the
//! shipped case file instead of rest (the checkpoint's parameters, its preconditioner among
//! them, with `--precond`, `--amg-reuse` and `--ilu-blocks` applied where given; `--t-end` is
//! the end of the window, 0.2 s after the checkpoint by default, `--dx` is ignored).
//! `--case FILE` runs a case file (docs/case-format.md) from rest instead of the dam break: its
//! geometry and parameters, with `--dx`, `--precond`, `--amg-reuse` and
//! `--ilu-blocks` applied where given; a case with moving walls is refused, because this bench
//! does not drive them.

use mdbc_isph::case::Case;
use mdbc_isph::geometry::presets;
use mdbc_isph::params::PpePreconditioner;
use mdbc_isph::{Parameters, Solver};
use std::time::Instant;

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    // As the command-line tool: large arrays mapped (src/memory.rs), unless the environment
    // sets glibc's threshold or `--default-malloc` asks for glibc's defaults.
    let mapped =
        !args.iter().any(|a| a == "--default-malloc") && mdbc_isph::memory::map_large_allocations();
    let dx_arg: Option<f64> = arg(&args, "--dx").map(|s| {
        s.parse()
            .unwrap_or_else(|_| panic!("--dx {s:?}: expected a length in m"))
    });
    let t_end_arg: Option<f64> = arg(&args, "--t-end").map(|s| {
        s.parse()
            .unwrap_or_else(|_| panic!("--t-end {s:?}: expected a time in s"))
    });
    let max_steps: usize = arg(&args, "--steps")
        .and_then(|s| s.parse().ok())
        .unwrap_or(usize::MAX);
    if let Some(n) = arg(&args, "--threads").and_then(|s| s.parse::<usize>().ok()) {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .expect("thread pool");
    }
    // `--case FILE`: a case file's geometry and parameters instead of the dam break's.
    let case = arg(&args, "--case").map(|f| {
        let (case, _) =
            Case::load(std::path::Path::new(&f), &[]).unwrap_or_else(|e| panic!("--case {f}: {e}"));
        assert!(
            case.motions.is_empty(),
            "--case {f}: the case moves walls, which this bench does not drive"
        );
        case
    });
    // `--from FILE`: the state of a checkpoint of the shipped case (`mdbc-isph run
    // cases/dambreak_lobovsky.toml --checkpoint-every ...`); its parameters are the base, with
    // the preconditioner, reuse and blocks chosen here; `--t-end` is then the end time of the
    // window.
    let from = arg(&args, "--from").map(|f| {
        mdbc_isph::checkpoint::read(std::path::Path::new(&f))
            .unwrap_or_else(|e| panic!("--from {f}: {e}"))
            .state
    });
    let base = match (&from, &case) {
        (Some(state), _) => state.parameters.clone(),
        (None, Some(c)) => c.parameters().unwrap_or_else(|e| panic!("--case: {e}")),
        (None, None) => Parameters::default(),
    };
    let ppe_preconditioner = match arg(&args, "--precond").as_deref() {
        None => base.ppe_preconditioner,
        Some("ilu0") => PpePreconditioner::Ilu0,
        Some("amg") => PpePreconditioner::Amg,
        Some("jacobi") => PpePreconditioner::Jacobi,
        Some(other) => panic!("unknown --precond {other:?}: expected ilu0, amg or jacobi"),
    };
    let ppe_amg_reuse: usize = arg(&args, "--amg-reuse")
        .and_then(|s| s.parse().ok())
        .unwrap_or(base.ppe_amg_reuse);
    let ppe_ilu_blocks: usize = arg(&args, "--ilu-blocks")
        .and_then(|s| s.parse().ok())
        .unwrap_or(base.ppe_ilu_blocks);
    let params = match &from {
        Some(_) => Parameters {
            ppe_preconditioner,
            ppe_amg_reuse,
            ppe_ilu_blocks,
            ..base.clone()
        },
        None => Parameters {
            dx: dx_arg.unwrap_or(if case.is_some() { base.dx } else { 0.005 }),
            ppe_preconditioner,
            ppe_amg_reuse,
            ppe_ilu_blocks,
            ..base
        },
    };
    let dx = params.dx;
    let precond_name = match ppe_preconditioner {
        PpePreconditioner::Amg if ppe_amg_reuse > 1 => format!("amg (reuse {ppe_amg_reuse})"),
        PpePreconditioner::Ilu0 if ppe_ilu_blocks > 1 => format!("ilu0 ({ppe_ilu_blocks} blocks)"),
        p => format!("{p:?}").to_lowercase(),
    };
    let geometry = match &case {
        Some(c) => c.geometry(),
        None => presets::lobovsky_tank(),
    };
    let mut solver = Solver::new(params.clone(), &geometry).expect("valid case");
    if let Some(mut state) = from {
        state.parameters = params;
        solver
            .restore_state(state)
            .unwrap_or_else(|e| panic!("--from: {e}"));
    }
    let t_start = solver.time();
    // From rest the window ends at 0.2 s; from a checkpoint it is 0.2 s long unless `--t-end`
    // says where it ends, which must then be later than the checkpoint.
    let t_end = t_end_arg.unwrap_or(t_start + 0.2);
    assert!(
        t_end > t_start,
        "--t-end {t_end}: the window must end after its start, t = {t_start} s"
    );
    let (nf, nd) = (solver.particles().n_fluid, solver.particles().n_dummy());
    let mut times = Vec::new();
    let mut iterations = Vec::new();
    let start = Instant::now();
    let mut failure = None;
    while solver.time() < t_end && times.len() < max_steps {
        let t0 = Instant::now();
        match solver.step() {
            Ok(r) => {
                times.push(t0.elapsed().as_secs_f64());
                iterations.push(r.ppe_iterations as f64);
            }
            Err(e) => {
                failure = Some(e.to_string());
                break;
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    if times.is_empty() {
        eprintln!(
            "no step completed{}",
            failure.map(|e| format!(": {e}")).unwrap_or_default()
        );
        std::process::exit(1);
    }
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN);
    let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
    let it_mean = iterations.iter().sum::<f64>() / iterations.len().max(1) as f64;
    let it_max = iterations.iter().copied().fold(0.0, f64::max);
    let per_sim_second = wall / (solver.time() - t_start).max(1e-12);
    println!("PPE: BiCGStab + {precond_name}");
    println!();
    println!("| dx (m) | fluid | dummies | threads | simulated (s) | steps | median ms/step | mean ms/step | PPE it. mean | PPE it. max | wall s per simulated s | paper s per simulated s |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    println!(
        "| {dx} | {nf} | {nd} | {} | {:.3} | {} | {:.2} | {:.2} | {:.1} | {} | {:.1} | 7200 (8 cores) |",
        rayon::current_num_threads(),
        solver.time() - t_start,
        times.len(),
        1e3 * median,
        1e3 * mean,
        it_mean,
        it_max,
        per_sim_second
    );
    // Where the time goes: each stage's mean per step and share of the step, and per
    // particle-step (fluid and dummies).
    let stages = solver.stage_times();
    let steps = stages.steps.max(1) as f64;
    let total = stages.total().as_secs_f64();
    let particles = (nf + nd) as f64;
    println!();
    println!("| stage | ms/step | share | ns per particle-step |");
    println!("|---|---|---|---|");
    for (name, d) in stages.stages() {
        let s = d.as_secs_f64();
        println!(
            "| {name} | {:.2} | {:.1} % | {:.0} |",
            1e3 * s / steps,
            100.0 * s / total.max(1e-300),
            1e9 * s / steps / particles
        );
    }
    println!(
        "| total | {:.2} | 100 % | {:.0} |",
        1e3 * total / steps,
        1e9 * total / steps / particles
    );
    if let Some(kib) = peak_rss_kib() {
        println!();
        println!(
            "peak resident set {:.1} MiB: {:.0} bytes per particle (fluid and dummies); {}",
            kib as f64 / 1024.0,
            1024.0 * kib as f64 / particles,
            if mapped {
                "blocks of 1 MiB or more mapped"
            } else {
                "the allocator's own settings"
            }
        );
    }
    if let Some(e) = failure {
        println!("stopped early: {e}");
    }
}

/// Peak resident set size of this process in KiB (`VmHWM`), where /proc is available.
fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}
