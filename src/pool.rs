//! Running a time step on rayon's pool with its threads kept awake.
//!
//! A step is a chain of some hundred parallel loops (neighbour search, operators, PPE assembly,
//! the corrector and shifting) with sequential work between them. A rayon thread that finds no
//! work spins for a few microseconds and then sleeps, and waking it for the next loop costs
//! about as much as a short loop: on the 2-core virtual machine this project is measured on, a
//! 46 us loop took 23.5 us on two threads back to back and 43 us after a 12 us pause, and a
//! `perf` profile of the dam break at dx = 5 mm put the second thread to sleep between most of
//! the step's loops. [`on_pool_awake`] runs the step on a pool thread and keeps every other
//! thread of the pool busy-waiting for work until the step returns: each waits in
//! [`rayon::yield_now`], which runs any job of the pool that is pending (the step's loops, and
//! the jobs of a host program that shares the pool), so no job waits for a sleeping thread. The
//! PPE solve's team (`linsolve::team`) starts its helpers the same way, as jobs those threads
//! pick up.
//!
//! Waiting threads poll and, after [`SPINS_BEFORE_YIELD`] polls without work, give up their
//! time slice between polls, so a pool with more threads than free cores degrades to the
//! scheduler's pace rather than starving the step's thread. What the step computes does not
//! depend on which thread runs which part of it (every loop of the step gives the same result
//! on any number of threads), so keeping threads awake changes only the time.

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};

/// The most items one task of a parallel loop of the step takes ([`par_range`], and
/// `with_max_len` where a loop runs over a slice). The work per particle is uneven: a particle
/// next to a wall does more in the wall stages than one in the bulk, and the particles are
/// ordered by cell, so the heavy ones sit together. Split as rayon splits by default (about
/// four pieces on two threads), the last heavy piece ran on one thread while the other waited.
/// Which task computes an item changes no result: the loops map or write each item alone.
pub(crate) const GRAIN: usize = 256;

/// `0..n` as a parallel iterator of tasks of at most [`GRAIN`] items.
pub(crate) fn par_range(n: usize) -> rayon::iter::MaxLen<rayon::range::Iter<usize>> {
    use rayon::prelude::*;
    (0..n).into_par_iter().with_max_len(GRAIN)
}

/// Polls of a waiting thread without work before it starts yielding its time slice between
/// polls.
const SPINS_BEFORE_YIELD: u32 = 1 << 14;

/// One wait of a thread that polls for work and found none, `idle` the polls since it last had
/// some: a `pause` for the first [`SPINS_BEFORE_YIELD`], then its time slice given up. The
/// waiting threads of [`on_pool_awake`] and the solve's team (`linsolve::team`) wait so.
pub(crate) fn wait_idle(idle: &mut u32) {
    if *idle < SPINS_BEFORE_YIELD {
        *idle += 1;
        std::hint::spin_loop();
    } else {
        std::thread::yield_now();
    }
}

/// Runs `f` on a thread of rayon's current pool: at once on a pool thread, else handed to the
/// pool with the caller blocking until it returns. Called from a thread outside the pool (a
/// host program's main thread), each parallel loop of `f` would be handed to the pool and
/// waited for on its own, every hand-over waking a sleeping thread (on the dam break at
/// dx = 5 mm, a fifth of a one-thread step went to the kernel's wake-ups). With two or more
/// threads in the pool the others wait for work awake while `f` runs (see the module
/// documentation).
pub(crate) fn on_pool_awake<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() {
        awake(f)
    } else {
        rayon::scope(|_| awake(f))
    }
}

thread_local! {
    /// Whether this thread is running the body of [`on_pool_awake`] (of any step).
    static IN_BODY: Cell<bool> = const { Cell::new(false) };
}

/// Restores the thread's previous [`IN_BODY`] on drop (also when the body panics).
struct InBody(bool);

impl Drop for InBody {
    fn drop(&mut self) {
        IN_BODY.with(|b| b.set(self.0));
    }
}

/// Sets a flag on drop (also when the body panics, so that the waiters return and the panic
/// goes on).
struct SetOnDrop<'a>(&'a AtomicBool);

impl Drop for SetOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

/// Runs `f` on this pool thread with the pool's other threads waiting for work awake.
fn awake<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let threads = rayon::current_num_threads();
    if threads < 2 {
        return f();
    }
    let done = AtomicBool::new(false);
    rayon::scope(|s| {
        for _ in 1..threads {
            let done = &done;
            s.spawn(move |_| {
                // A thread inside a body (this one's, while it waits for one of its own loops,
                // or another step's, run beside it from the same pool) must go back to that
                // body, not wait here: two bodies each waiting for the other's end would never
                // end.
                if IN_BODY.with(|b| b.get()) {
                    return;
                }
                let mut idle = 0u32;
                while !done.load(Ordering::Acquire) {
                    if let Some(rayon::Yield::Executed) = rayon::yield_now() {
                        idle = 0;
                    } else {
                        wait_idle(&mut idle);
                    }
                }
            });
        }
        let _done = SetOnDrop(&done);
        let _restore = InBody(IN_BODY.with(|b| b.replace(true)));
        f()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    /// Fifty parallel sums, as a step's chain of loops.
    fn chain() -> Vec<u64> {
        (0..50)
            .map(|k| (0..10_000u64).into_par_iter().map(|i| i * k).sum())
            .collect()
    }

    #[test]
    fn loops_inside_run_and_the_pool_is_free_afterwards() {
        let expected: Vec<u64> = (0..50).map(|k| k * 49_995_000).collect();
        // From a thread outside any pool, as a host calls a step: rayon's global pool.
        assert_eq!(on_pool_awake(chain), expected);
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            assert_eq!(pool.install(|| on_pool_awake(chain)), expected);
            // Bodies run side by side from one pool (a host stepping several solvers in a
            // parallel loop), each waiting on its own loops.
            let sums: Vec<Vec<u64>> = pool.install(|| {
                (0..6)
                    .into_par_iter()
                    .map(|_| on_pool_awake(chain))
                    .collect()
            });
            assert!(sums.iter().all(|s| *s == expected), "{threads} threads");
            // The waiters have returned: the pool runs plain work.
            let s: u64 = pool.install(|| (0..1000u64).into_par_iter().sum());
            assert_eq!(s, 499_500);
        }
    }

    #[test]
    fn a_panic_inside_reaches_the_caller_and_frees_the_pool() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let r = pool.install(|| {
            std::panic::catch_unwind(|| {
                on_pool_awake(|| {
                    (0..1000u32)
                        .into_par_iter()
                        .for_each(|i| assert!(i != 777, "i = 777"));
                })
            })
        });
        assert!(r.is_err());
        let s: u64 = pool.install(|| (0..1000u64).into_par_iter().sum());
        assert_eq!(s, 499_500);
    }
}
