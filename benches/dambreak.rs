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
//! does not drive them. `--interleave K` runs the window on one thread and on `--threads N`
//! (default 2) in turns of K steps, two solvers from the same state, and prints the ratio of
//! the two with the spread of single turns and a table per stage: a one-to-N-thread comparison
//! that a machine's drift between runs does not decide; `--repeat R` runs that window R times
//! from the same state and adds the comparison of each turn's fastest time (`--print-turns`
//! prints them turn by turn). `benches/ceiling.rs` measures what the machine itself gives from
//! one thread to N on perfectly parallel work.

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
    let interleave = args.iter().any(|a| a == "--interleave");
    if let Some(n) = arg(&args, "--threads")
        .and_then(|s| s.parse::<usize>().ok())
        .filter(|_| !interleave)
    {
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
    if let Some(block) = arg(&args, "--interleave") {
        let block: usize = block
            .parse()
            .ok()
            .filter(|&b| b > 0)
            .unwrap_or_else(|| panic!("--interleave {block:?}: expected a count of steps"));
        let threads: usize = arg(&args, "--threads")
            .and_then(|s| s.parse().ok())
            .unwrap_or(2);
        // The second solver: the first's state restored into one made like it.
        let mut many = Solver::new(solver.parameters().clone(), &geometry).expect("valid case");
        many.restore_state(solver.checkpoint_state())
            .unwrap_or_else(|e| panic!("--interleave: {e}"));
        let repeat: usize = arg(&args, "--repeat")
            .map(|s| {
                s.parse()
                    .ok()
                    .filter(|&r| r > 0)
                    .unwrap_or_else(|| panic!("--repeat {s:?}: expected a count"))
            })
            .unwrap_or(1);
        let turns = Turns {
            block,
            threads,
            repeat,
            print_turns: args.iter().any(|a| a == "--print-turns"),
        };
        interleaved(solver, many, turns, t_end, max_steps);
        return;
    }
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

/// The options of `--interleave`.
struct Turns {
    /// Steps per turn.
    block: usize,
    /// Threads of the second solver's pool.
    threads: usize,
    /// Repetitions of the window.
    repeat: usize,
    /// Whether each turn's fastest times are printed.
    print_turns: bool,
}

/// `--interleave K [--repeat R]`: the same window on one thread and on `threads`, two solvers
/// from the same state, each on a pool of its own, in turns of `block` steps (the order of the
/// two swapped from turn to turn), so that a machine whose speed drifts from minute to minute
/// slows both alike. The two runs take the same steps bit for bit (no result depends on the
/// thread count), checked after every turn. With `repeat` above 1 the window is run that many
/// times from the same state, and each turn's fastest time over the repetitions is kept for
/// each thread count: a machine's interference only ever slows a turn, so the sums of the
/// fastest turns compare the two as a quiet machine would. Prints a row per repetition (each
/// one's mean step, the ratio of the two, the spread of the ratios of single turns), the row
/// of the fastest turns, and a table per stage over all repetitions; with `print_turns` also
/// each turn's fastest times.
fn interleaved(mut one: Solver, mut many: Solver, turns: Turns, t_end: f64, max_steps: usize) {
    let Turns {
        block,
        threads,
        repeat,
        print_turns,
    } = turns;
    let pool = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("thread pool")
    };
    let (pool_one, pool_many) = (pool(1), pool(threads));
    // A turn: `steps` steps of `solver` on `pool`; its seconds.
    let turn = |solver: &mut Solver, pool: &rayon::ThreadPool, steps: usize| -> f64 {
        let t0 = Instant::now();
        pool.install(|| {
            for _ in 0..steps {
                solver.step().unwrap_or_else(|e| panic!("step failed: {e}"));
            }
        });
        t0.elapsed().as_secs_f64()
    };
    let start = one.checkpoint_state();
    // Each turn's fastest seconds over the repetitions, one thread and `threads`.
    let (mut best_one, mut best_many): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
    let mut steps = 0usize;
    println!(
        "1 and {threads} threads in turns of {block} steps, {repeat} repetition(s) of the window"
    );
    println!();
    println!("| repetition | steps | 1 thread ms/step | {threads} threads ms/step | ratio of the totals | median turn ratio | turn ratios min-max |");
    println!("|---|---|---|---|---|---|---|");
    for r in 0..repeat {
        if r > 0 {
            for s in [&mut one, &mut many] {
                s.restore_state(start.clone())
                    .unwrap_or_else(|e| panic!("--repeat: {e}"));
            }
        }
        let (mut t_one, mut t_many, mut ratios) = (0.0, 0.0, Vec::new());
        steps = 0;
        let mut k = 0usize;
        while one.time() < t_end && steps < max_steps {
            // `block` steps, or fewer to `--steps`; the last turn may pass `t_end`.
            let n = block.min(max_steps - steps);
            let (a, b) = if k % 2 == 0 {
                let a = turn(&mut one, &pool_one, n);
                (a, turn(&mut many, &pool_many, n))
            } else {
                let b = turn(&mut many, &pool_many, n);
                (turn(&mut one, &pool_one, n), b)
            };
            assert_eq!(
                one.time().to_bits(),
                many.time().to_bits(),
                "the one-thread and {threads}-thread runs parted"
            );
            if k < best_one.len() {
                best_one[k] = best_one[k].min(a);
                best_many[k] = best_many[k].min(b);
            } else {
                best_one.push(a);
                best_many.push(b);
            }
            t_one += a;
            t_many += b;
            ratios.push(a / b);
            steps += n;
            k += 1;
        }
        ratios.sort_by(f64::total_cmp);
        println!(
            "| {} | {steps} | {:.2} | {:.2} | {:.2}x | {:.2}x | {:.2}-{:.2}x |",
            r + 1,
            1e3 * t_one / steps as f64,
            1e3 * t_many / steps as f64,
            t_one / t_many,
            ratios[ratios.len() / 2],
            ratios[0],
            ratios[ratios.len() - 1]
        );
    }
    let (b1, bn): (f64, f64) = (best_one.iter().sum(), best_many.iter().sum());
    println!(
        "| fastest turns | {steps} | {:.2} | {:.2} | {:.2}x | | |",
        1e3 * b1 / steps as f64,
        1e3 * bn / steps as f64,
        b1 / bn
    );
    if print_turns {
        println!();
        println!("| turn | fastest 1 thread ms | fastest {threads} threads ms | ratio |");
        println!("|---|---|---|---|");
        for (k, (a, b)) in best_one.iter().zip(&best_many).enumerate() {
            println!(
                "| {} | {:.2} | {:.2} | {:.2}x |",
                k + 1,
                1e3 * a,
                1e3 * b,
                a / b
            );
        }
    }
    let (s1, sn) = (one.stage_times(), many.stage_times());
    let all_steps = s1.steps.max(1) as f64;
    println!();
    println!("| stage (all repetitions) | 1 thread ms/step | {threads} threads ms/step | ratio |");
    println!("|---|---|---|---|");
    let per = |d: std::time::Duration| 1e3 * d.as_secs_f64() / all_steps;
    for ((name, a), (_, b)) in s1.stages().into_iter().zip(sn.stages()) {
        let (a, b) = (per(a), per(b));
        println!("| {name} | {a:.2} | {b:.2} | {:.2}x |", a / b.max(1e-12));
    }
    let (a, b) = (per(s1.total()), per(sn.total()));
    println!("| total | {a:.2} | {b:.2} | {:.2}x |", a / b.max(1e-12));
}

/// Peak resident set size of this process in KiB (`VmHWM`), where /proc is available.
fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}
