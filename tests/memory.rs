//! `memory::map_large_allocations`, in a process of its own (the setting is process-wide, and
//! the resident set is read from /proc: Linux with glibc only).

/// Resident set of this process in KiB.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn rss_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

/// A block of 16 MiB, every page touched, then freed: the resident set before the free and after.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn hold_and_free() -> (u64, u64) {
    let mut v = vec![0u8; 16 << 20];
    v.iter_mut().step_by(4096).for_each(|b| *b = 1);
    let held = rss_kib();
    drop(std::hint::black_box(v));
    (held, rss_kib())
}

/// The first 16 MiB block is mapped and, freed, raises glibc's mapping threshold to its size
/// (its documented dynamic threshold): without the setting the next one would come from the
/// heap and its pages would stay with the process when freed. With it, they go back.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[test]
fn a_freed_large_block_leaves_the_resident_set() {
    let _ = hold_and_free();
    assert!(mdbc_isph::memory::map_large_allocations());
    let (held, after) = hold_and_free();
    // The block is 16,384 KiB; the margin of 1 MiB is for the test harness's own allocations.
    assert!(after + 15 * 1024 <= held, "{held} -> {after} KiB");
}
