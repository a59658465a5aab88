//! A team of spinning threads for the Krylov iteration's many short parallel loops.
//!
//! An iteration of the PPE solve is a chain of short parallel loops (the matrix-vector products
//! and the smoothing sweeps of every AMG cycle, some tens of microseconds each on the dam break
//! at dx = 5 mm) with sequential work between them (the coarse levels, short vector updates). A
//! rayon thread that finds no work spins for a few microseconds and then sleeps; waking it for
//! the next loop costs about as much as the loop itself on the 2-core virtual machine this
//! project is measured on (a 46 us loop on two threads took 23.5 us back to back and 43 us after
//! a 12 us pause). [`with_team`] keeps the other threads of the pool spinning for the length of
//! one solve instead: each loop is handed to them through one atomic word, and they poll it
//! between loops.
//!
//! A loop is split into numbered chunks; the calling thread and the helpers claim chunks from
//! the word until none is left, and the caller waits until every claimed chunk is done. What a
//! chunk computes depends on its number alone, never on which thread claims it, so the results
//! are bit for bit those of the rayon loops they replace, and of one thread. The caller never
//! waits for a helper to start: a helper that is late (its thread busy elsewhere) finds the
//! chunks taken, so a team degrades to the caller alone, not to a stall.

use std::cell::{Cell, UnsafeCell};
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

use rayon::prelude::*;

/// Most chunks of one loop (the chunk counter's 16 bits).
const MAX_CHUNKS: usize = 0xffff;

/// A loop's body, its lifetime erased: valid while the loop that published it runs.
type Job = *const (dyn Fn(usize, usize) + Sync);

/// The shared state of a team (see the module documentation).
struct Team {
    /// Epoch of the current loop (upper 32 bits), its number of chunks (next 16) and the next
    /// chunk to claim (lowest 16).
    word: AtomicU64,
    /// Body of the current loop; written by the caller before it publishes the loop's epoch,
    /// read by a helper after it has claimed a chunk of that epoch.
    job: UnsafeCell<Option<Job>>,
    /// Chunks of the current loop that are done.
    finished: AtomicUsize,
    /// Set when the solve is over: the helpers return.
    quit: AtomicBool,
    /// Set when a chunk panicked; the caller panics once the loop is done.
    panicked: AtomicBool,
    /// Threads of the team, the caller included: the caller is worker 0, the helpers
    /// `1..threads`.
    threads: usize,
}

// SAFETY: `job` is written only by the calling thread, while no chunk of a loop is claimed
// (before the loop's epoch is published), and read only by a thread that holds a claimed chunk
// of that loop, which the caller waits for before it writes again.
unsafe impl Sync for Team {}

fn unpack(w: u64) -> (u64, usize, usize) {
    (
        w >> 32,
        ((w >> 16) & 0xffff) as usize,
        (w & 0xffff) as usize,
    )
}

impl Team {
    fn new(threads: usize) -> Self {
        Team {
            threads,
            word: AtomicU64::new(0),
            job: UnsafeCell::new(None),
            finished: AtomicUsize::new(0),
            quit: AtomicBool::new(false),
            panicked: AtomicBool::new(false),
        }
    }

    /// Claims the next chunk of the loop whose word was `w`, `None` once none is left (or the
    /// loop is no longer current).
    fn claim(&self, mut w: u64) -> Option<usize> {
        let epoch = w >> 32;
        loop {
            let (e, n, next) = unpack(w);
            if e != epoch || next >= n {
                return None;
            }
            match self
                .word
                .compare_exchange_weak(w, w + 1, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => return Some(next),
                Err(now) => w = now,
            }
        }
    }

    /// Runs chunk `c` of the current loop, which the calling thread (worker `worker`) has
    /// claimed.
    fn execute(&self, c: usize, worker: usize) {
        // SAFETY: a claimed chunk keeps the loop, and so its body, alive (see `Sync` above).
        let job = unsafe { (*self.job.get()).expect("a published loop has a body") };
        let body = unsafe { &*job };
        if catch_unwind(AssertUnwindSafe(|| body(c, worker))).is_err() {
            self.panicked.store(true, Ordering::Relaxed);
        }
        self.finished.fetch_add(1, Ordering::Release);
    }

    /// The life of helper `worker`: claim and run chunks until the team quits.
    fn help(&self, worker: usize) {
        let mut idle = 0u32;
        loop {
            let w = self.word.load(Ordering::Acquire);
            if let Some(c) = self.claim(w) {
                self.execute(c, worker);
                idle = 0;
                continue;
            }
            if self.quit.load(Ordering::Acquire) {
                return;
            }
            crate::pool::wait_idle(&mut idle);
        }
    }

    /// Runs `body(c, worker)` for every chunk `c < n` (`n <= MAX_CHUNKS`) on the team, `worker`
    /// the thread's number in the team; returns when all are done.
    fn run(&self, n: usize, body: &(dyn Fn(usize, usize) + Sync)) {
        debug_assert!(n <= MAX_CHUNKS);
        // SAFETY: only the lifetime is erased; the pointer is not used after this function
        // returns, which it does only once every chunk is done.
        let job: Job = unsafe {
            std::mem::transmute::<
                &(dyn Fn(usize, usize) + Sync),
                &'static (dyn Fn(usize, usize) + Sync),
            >(body)
        };
        unsafe { *self.job.get() = Some(job) };
        self.finished.store(0, Ordering::Relaxed);
        let epoch = (self.word.load(Ordering::Relaxed) >> 32).wrapping_add(1) & 0xffff_ffff;
        let w = (epoch << 32) | ((n as u64) << 16);
        self.word.store(w, Ordering::Release);
        while let Some(c) = self.claim(self.word.load(Ordering::Acquire)) {
            self.execute(c, 0);
        }
        while self.finished.load(Ordering::Acquire) < n {
            std::hint::spin_loop();
        }
        unsafe { *self.job.get() = None };
        if self.panicked.swap(false, Ordering::Relaxed) {
            panic!("a parallel task of the linear solver panicked");
        }
    }
}

thread_local! {
    /// The team of the solve running on this thread, null outside [`with_team`].
    static CURRENT: Cell<*const Team> = const { Cell::new(std::ptr::null()) };
}

/// Restores the thread's previous team on drop (also when the solve panics).
struct Current(*const Team);

impl Drop for Current {
    fn drop(&mut self) {
        CURRENT.with(|c| c.set(self.0));
    }
}

/// Runs `body` with the other threads of rayon's current pool spinning as its team: the loops
/// of [`chunks_mut`] that `body` runs on this thread are shared
/// with them. With one thread, or inside another team, `body` simply runs.
pub(crate) fn with_team<R: Send>(body: impl FnOnce() -> R + Send) -> R {
    let threads = rayon::current_num_threads();
    if threads < 2 || CURRENT.with(|c| !c.get().is_null()) {
        return body();
    }
    let team = Team::new(threads);
    rayon::scope(|s| {
        let team = &team;
        for worker in 1..threads {
            s.spawn(move |_| team.help(worker));
        }
        let result = {
            let _restore = Current(CURRENT.with(|c| c.replace(team as *const Team)));
            catch_unwind(AssertUnwindSafe(body))
        };
        team.quit.store(true, Ordering::Release);
        match result {
            Ok(r) => r,
            Err(p) => resume_unwind(p),
        }
    })
}

/// A pointer to a slice's data that the chunks of one loop share, each taking its own range.
struct Shared<T>(*mut T);

// SAFETY: every chunk of `chunks_mut_init` forms a slice of its own, disjoint range, and
// `T: Send` lets that slice be used on another thread.
unsafe impl<T: Send> Sync for Shared<T> {}
unsafe impl<T: Send> Send for Shared<T> {}

/// Per-worker state of one loop of [`chunks_mut_init`]: slot `w` is used by worker `w` alone.
struct States<S>(Vec<UnsafeCell<Option<S>>>);

// SAFETY: each slot is touched only by the one thread that is its worker in the loop.
unsafe impl<S: Send> Sync for States<S> {}

/// Runs `f(offset, chunk)` over `v` split into chunks of `chunk` entries (the last shorter), in
/// parallel, like `par_chunks_mut(chunk).enumerate()`: on the thread's team inside
/// [`with_team`], otherwise on rayon's pool.
pub(crate) fn chunks_mut<T: Send>(v: &mut [T], chunk: usize, f: impl Fn(usize, &mut [T]) + Sync) {
    chunks_mut_init(v, chunk, || (), |_, o, c| f(o, c));
}

/// [`chunks_mut`] with a state for each thread, like rayon's `map_init`: `init()` makes it the
/// first time a thread takes a chunk of this loop, and `f(state, offset, chunk)` may reuse it
/// from chunk to chunk (scratch space); it is dropped when the loop ends. What a chunk computes
/// must not depend on which state it is given.
pub(crate) fn chunks_mut_init<T: Send, S: Send>(
    v: &mut [T],
    chunk: usize,
    init: impl Fn() -> S + Sync,
    f: impl Fn(&mut S, usize, &mut [T]) + Sync,
) {
    let chunk = chunk.max(1);
    let len = v.len();
    let n = len.div_ceil(chunk);
    let team = CURRENT.with(|c| c.get());
    if team.is_null() || n > MAX_CHUNKS {
        v.par_chunks_mut(chunk)
            .enumerate()
            .for_each_init(&init, |s, (c, part)| f(s, c * chunk, part));
        return;
    }
    // SAFETY: the pointer is set only for the extent of `with_team`'s body, on this thread.
    let team = unsafe { &*team };
    let states = States((0..team.threads).map(|_| UnsafeCell::new(None)).collect());
    let data = Shared(v.as_mut_ptr());
    let body = |c: usize, worker: usize| {
        let start = c * chunk;
        let end = (start + chunk).min(len);
        let (data, states) = (&data, &states);
        // SAFETY: chunk c covers start..end of `v`, disjoint from every other chunk's range,
        // and `v` is borrowed mutably for the whole loop.
        let part = unsafe { std::slice::from_raw_parts_mut(data.0.add(start), end - start) };
        // SAFETY: slot `worker` is this thread's alone (`States`).
        let state = unsafe { &mut *states.0[worker].get() }.get_or_insert_with(&init);
        f(state, start, part);
    };
    team.run(n, &body);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn team_loops_match_the_sequential_result() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let n = 100_003;
        let expected: Vec<f64> = (0..n)
            .map(|i| {
                let s = (i as f64).sqrt();
                1.0 + s + s + s
            })
            .collect();
        pool.install(|| {
            with_team(|| {
                let mut v = vec![1.0; n];
                // Many loops back to back, as in a solve: each must see the last one's result.
                for _ in 0..3 {
                    chunks_mut(&mut v, 1000, |o, c| {
                        for (k, x) in c.iter_mut().enumerate() {
                            *x += ((o + k) as f64).sqrt();
                        }
                    });
                }
                assert_eq!(v, expected);
                // Many short loops: every chunk runs once per loop.
                let counts: Vec<AtomicUsize> = (0..517).map(|_| AtomicUsize::new(0)).collect();
                let mut scratch = vec![0.0; counts.len()];
                for _ in 0..200 {
                    chunks_mut(&mut scratch, 1, |c, _| {
                        counts[c].fetch_add(1, Ordering::Relaxed);
                    });
                }
                assert!(counts.iter().all(|c| c.load(Ordering::Relaxed) == 200));
            });
        });
    }

    #[test]
    fn a_panicking_chunk_panics_the_caller_and_frees_the_team() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let r = pool.install(|| {
            catch_unwind(|| {
                with_team(|| {
                    let mut v = vec![0.0; 64];
                    chunks_mut(&mut v, 1, |c, _| assert!(c != 37, "chunk 37"));
                })
            })
        });
        assert!(r.is_err());
        // The pool is usable afterwards: the helper returned.
        let s: usize = pool.install(|| (0..1000usize).into_par_iter().sum());
        assert_eq!(s, 499_500);
    }
}
