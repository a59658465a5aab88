#!/usr/bin/env python3
"""Where the threads of a run wait: the idle share of each thread, and what ran alone.

Reads the output of `perf script -F tid,time,ip,sym` for a `perf record -g` of a run built with
frame pointers, for example:

    RUSTFLAGS="-C force-frame-pointers=yes" cargo build --release --bench dambreak
    perf record -F 3000 -g -o perf.data target/release/deps/dambreak-HASH \\
        --from CHECKPOINT --steps 120 --threads 2
    perf script -i perf.data -F tid,time,ip,sym > samples.txt
    scripts/idle_threads.py samples.txt

A sample is idle when its thread is waiting for work: rayon's search for jobs or its sleep, the
pool's waiting threads (`pool::awake`), the solve team's poll (`Team::help`), or the kernel's
scheduler. A thread that sleeps takes no samples (perf samples the CPU time of each thread), so
the samples it lacks against the busiest thread count as idle too. Each idle sample of a thread is matched to the other busiest thread's nearest sample
(within 1 ms) and counted by what that one ran: the work that ran alone. The matching is as fine
as the sampling period (0.33 ms at 3 kHz), coarser than the solve's loops, so inside the solve
the attribution to single loops is blurred; the idle shares are not.
"""

import bisect
import collections
import re
import sys

IDLE_LEAVES = (
    "Team::help",
    "pool::awake",
    "execute_job_closure",
    "crossbeam",
    "find_work",
    "Chain<A,B>",
    "sched_yield",
    "__schedule",
    "_raw_spin_unlock_irqrestore",
    "yield_now",
    "futex",
    "rayon_core::sleep",
    "wait_until",
    "do_syscall",
    "entry_SYSCALL",
)


def read(path):
    samples, cur = [], None
    for line in open(path):
        m = re.match(r"\s*(\d+)\s+([\d.]+):\s*$", line)
        if m:
            cur = [int(m.group(1)), float(m.group(2)), []]
            samples.append(cur)
        elif line.strip() and cur is not None:
            parts = line.strip().split(None, 1)
            cur[2].append(parts[1] if len(parts) > 1 else "?")
    return [s for s in samples if s[2]]


def idle(stack):
    leaf = stack[0]
    if any(k in leaf for k in IDLE_LEAVES):
        return True
    return "rayon_core" in leaf and "Team" not in " ".join(stack[:6])


def in_solve(stack):
    j = " ".join(stack)
    return "Team::help" in j or ("yield_now" in j and j.count("execute_job_closure") >= 2)


def label(stack):
    names = [re.sub(r"<.*?>", "", f).replace("mdbc_isph::", "")[:70] for f in stack if "mdbc_isph" in f]
    if not names:
        return stack[0][:60]
    leaf = "" if "mdbc_isph" in stack[0] else stack[0][:40] + " @ "
    return leaf + " < ".join(names[:2])


def main():
    samples = read(sys.argv[1])
    counts = collections.Counter(s[0] for s in samples)
    tids = [t for t, _ in counts.most_common(2)]
    if len(tids) < 2:
        sys.exit("fewer than two threads in the samples")
    by = {t: sorted((s for s in samples if s[0] == t), key=lambda s: s[1]) for t in tids}
    times = {t: [s[1] for s in by[t]] for t in tids}
    alone = {"outside the solve": collections.Counter(), "inside the solve": collections.Counter()}
    most = max(len(by[t]) for t in tids)
    for t in tids:
        other = tids[1] if t == tids[0] else tids[0]
        n_idle = sum(idle(s[2]) for s in by[t])
        n_solve = sum(idle(s[2]) and in_solve(s[2]) for s in by[t])
        asleep = most - len(by[t])
        print(
            f"thread {t}: {len(by[t])} samples, idle {n_idle} ({n_solve} inside the solve), "
            f"asleep {asleep}: idle for {100 * (n_idle + asleep) / most:.1f} % of the run"
        )
        for s in by[t]:
            if not idle(s[2]):
                continue
            k = bisect.bisect(times[other], s[1])
            near = [by[other][i] for i in (k - 1, k) if 0 <= i < len(by[other])]
            if not near:
                continue
            b = min(near, key=lambda x: abs(x[1] - s[1]))
            if abs(b[1] - s[1]) > 1e-3:
                continue
            where = "inside the solve" if in_solve(s[2]) else "outside the solve"
            alone[where]["(both idle)" if idle(b[2]) else label(b[2])] += 1
    for where, c in alone.items():
        print(f"\nwhat ran alone {where} ({sum(c.values())} samples):")
        for k, n in c.most_common(20):
            print(f"{n:7d}  {k}")


if __name__ == "__main__":
    main()
