//! The process's allocator and the solver's peak memory.
//!
//! A step allocates and frees arrays of a few to some tens of bytes per particle: at a million
//! particles, blocks of 4 to 300 MB. glibc's `malloc` maps a block of 128 KiB or more on its own
//! at first, but each time a mapped block is freed it raises that threshold to the block's size
//! (up to 32 MiB). From then on the arrays of up to that size come from the heap, and their
//! pages stay with the process when they are freed, in holes that later arrays of other sizes
//! fit only in part. On the dam break at 993k particles the peak resident set was 1,060 bytes per
//! particle against a peak of 784 in use (docs/PERFORMANCE.md); with every block of 1 MiB or
//! more mapped, 807.

/// The mapping threshold [`map_large_allocations`] sets: 1 MiB.
pub const LARGE_ALLOCATION: usize = 1 << 20;

/// Asks the C library's allocator to give every block of [`LARGE_ALLOCATION`] bytes or more a
/// mapping of its own, returned to the system when it is freed (glibc's
/// `mallopt(M_MMAP_THRESHOLD, ...)`, which also keeps the threshold from rising). It acts on
/// the whole process, so the library never calls it: the command-line tool and the benchmarks
/// do at start, and a host program decides for itself (or sets `MALLOC_MMAP_THRESHOLD_=1048576`
/// in its environment). When the environment sets `MALLOC_MMAP_THRESHOLD_`, glibc has applied
/// that choice and nothing is done. Returns whether the setting was made; with other C
/// libraries nothing is done.
pub fn map_large_allocations() -> bool {
    if std::env::var_os("MALLOC_MMAP_THRESHOLD_").is_some() {
        return false;
    }
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only sets a parameter of the allocator; any value is accepted or
        // refused (a return of 0).
        unsafe { libc::mallopt(libc::M_MMAP_THRESHOLD, LARGE_ALLOCATION as libc::c_int) == 1 }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}
