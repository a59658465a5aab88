//! What the machine itself gives from one thread to N on work that is perfectly parallel: the
//! ceiling against which the solver's own one-to-N-thread ratio is read.
//!
//! `cargo bench --bench ceiling -- [--threads N] [--reps R] [--work MS]` times two kernels, each
//! first on one thread and then on N threads at once, every thread doing the same work and
//! sharing nothing, R times in turn, and prints each repetition's ratio `N t_1 / t_N` (N when the
//! threads do not slow each other down) with the minimum, median and maximum:
//!
//! - `compute`: sixteen independent multiply-add chains in registers, no memory traffic (what
//!   the cores' arithmetic units give, and what a host that shares them with other work takes);
//! - `cache`: repeated passes over an array of 4 MiB per thread, larger than a core's L2 and
//!   smaller than a shared L3 (about the dam break's working set at dx = 5 mm: 20 MB in all).
//!
//! On a virtual machine whose cores the host also runs other work on, the ratio moves from run
//! to run; printed beside a pair of `dambreak` runs (one thread, then N), it tells how much of a
//! pair's ratio the machine left to the code in those minutes. `--work MS` sets the duration of
//! one kernel on one thread, in milliseconds (default 100), calibrated at the start.

use std::hint::black_box;
use std::time::Instant;

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

/// Sixteen independent chains `a = a m + c`, `n` rounds: arithmetic only.
fn compute(n: u64) -> f64 {
    let mut a = [0.0f64; 16];
    for (k, x) in a.iter_mut().enumerate() {
        *x = k as f64;
    }
    let (m, c) = (black_box(0.999_999), black_box(1e-7));
    for _ in 0..n {
        for x in a.iter_mut() {
            *x = *x * m + c;
        }
    }
    a.iter().sum()
}

/// Entries of one thread's array in the `cache` kernel: 4 MiB of f64.
const CACHE_LEN: usize = 1 << 19;

/// `n` passes of `x = x m + c` over `v`: loads and stores from the shared cache.
fn cache(v: &mut [f64], n: u64) -> f64 {
    let (m, c) = (black_box(0.999_999), black_box(1e-7));
    for _ in 0..n {
        for x in v.iter_mut() {
            *x = *x * m + c;
        }
        black_box(&mut *v);
    }
    v.iter().step_by(4096).sum()
}

/// A kernel: `rounds` of its work on a thread's own array.
type Kernel = dyn Fn(u64, &mut [f64]) -> f64 + Sync;

/// Seconds for `threads` threads to run `kernel(n)` each, at once.
fn timed(threads: usize, n: u64, kernel: &Kernel) -> f64 {
    let mut arrays: Vec<Vec<f64>> = (0..threads).map(|_| vec![1.0; CACHE_LEN]).collect();
    // The arrays are touched before the clock starts (the first pass would page them in).
    for v in &mut arrays {
        black_box(kernel(1, v));
    }
    let start = Instant::now();
    std::thread::scope(|s| {
        for v in arrays.iter_mut() {
            s.spawn(move || black_box(kernel(n, v)));
        }
    });
    start.elapsed().as_secs_f64()
}

/// Rounds of `kernel` that take about `target` seconds on one thread.
fn calibrate(target: f64, kernel: &Kernel) -> u64 {
    let mut n = 1u64;
    loop {
        let t = timed(1, n, kernel);
        if t > 0.2 * target || n > 1 << 40 {
            return ((n as f64) * target / t.max(1e-9)).ceil().max(1.0) as u64;
        }
        n *= 4;
    }
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let m = s.len() / 2;
    if s.len() % 2 == 1 {
        s[m]
    } else {
        0.5 * (s[m - 1] + s[m])
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let threads: usize = arg(&args, "--threads")
        .map(|s| s.parse().expect("--threads: a count"))
        .unwrap_or(2);
    let reps: usize = arg(&args, "--reps")
        .map(|s| s.parse().expect("--reps: a count"))
        .unwrap_or(20);
    let work_ms: f64 = arg(&args, "--work")
        .map(|s| s.parse().expect("--work: milliseconds"))
        .unwrap_or(100.0);
    assert!(threads >= 1 && reps >= 1 && work_ms > 0.0);

    let compute_kernel = |n: u64, _: &mut [f64]| compute(n);
    let cache_kernel = |n: u64, v: &mut [f64]| cache(v, n);
    let kernels: [(&str, &Kernel); 2] = [("compute", &compute_kernel), ("cache", &cache_kernel)];
    let rounds: Vec<u64> = kernels
        .iter()
        .map(|(_, k)| calibrate(work_ms * 1e-3, *k))
        .collect();

    println!("1 -> {threads} threads on perfectly parallel work, N t_1 / t_N ({reps} repetitions)");
    println!();
    println!("| repetition | compute | cache |");
    println!("|---|---|---|");
    let mut ratios = vec![Vec::new(); kernels.len()];
    for r in 0..reps {
        let mut row = format!("| {} |", r + 1);
        for (k, ((_, kernel), &n)) in kernels.iter().zip(&rounds).enumerate() {
            let t1 = timed(1, n, *kernel);
            let tn = timed(threads, n, *kernel);
            let ratio = threads as f64 * t1 / tn;
            ratios[k].push(ratio);
            row += &format!(" {ratio:.2}x |");
        }
        println!("{row}");
    }
    println!();
    println!("| kernel | min | median | max | repetitions under 0.85 N |");
    println!("|---|---|---|---|---|");
    for ((name, _), r) in kernels.iter().zip(&ratios) {
        let min = r.iter().copied().fold(f64::INFINITY, f64::min);
        let max = r.iter().copied().fold(0.0, f64::max);
        let low = r.iter().filter(|&&x| x < 0.85 * threads as f64).count();
        println!(
            "| {name} | {min:.2}x | {:.2}x | {max:.2}x | {low} of {} |",
            median(r),
            r.len()
        );
    }
}
