#!/usr/bin/env bash
# One-to-N-thread pairs of the dam-break bench, each between runs of the machine's own ceiling
# (benches/ceiling.rs), printed as one markdown table.
#
#   scripts/thread_pairs.sh [--pairs K] [--threads N] [-- DAMBREAK_BENCH_ARGS...]
#
# Each pair runs the ceiling (five repetitions of both kernels, 1 -> N threads), the dam-break
# bench on one thread, the ceiling again, the bench on N threads, and the ceiling a third time.
# The pair's ratio is the one-thread step over the N-thread step (the bench's mean ms per step);
# the ceilings are the medians of the fifteen repetitions of each kernel around it. Arguments
# after `--` go to every dam-break run (default: `--steps 200` from rest; `--from FILE` starts
# from a checkpoint of the shipped case). For a comparison that the machine's drift between
# runs does not decide, see the bench's `--interleave` (benches/dambreak.rs).
set -euo pipefail
cd "$(dirname "$0")/.."

pairs=5 threads=2 bench_args=(--steps 200)
while [ $# -gt 0 ]; do
    case "$1" in
        --pairs) pairs="$2"; shift 2 ;;
        --threads) threads="$2"; shift 2 ;;
        --) shift; bench_args=("$@"); break ;;
        *) echo "usage: $0 [--pairs K] [--threads N] [-- DAMBREAK_BENCH_ARGS...]" >&2; exit 2 ;;
    esac
done

executable() {
    cargo bench --bench "$1" --no-run --message-format=json 2>/dev/null |
        sed -n "s/.*\"executable\":\"\([^\"]*$1[^\"]*\)\".*/\1/p" | tail -n 1
}
cargo bench --bench ceiling --bench dambreak --no-run >&2
ceiling=$(executable ceiling)
dambreak=$(executable dambreak)

# The ratios of one ceiling run, one line per kernel: "compute r1 r2 ..." and "cache r1 r2 ...".
ceiling_ratios() {
    "$ceiling" --threads "$threads" --reps 5 --work 50 |
        awk -F'|' '/^\| [0-9]+ \|/ { gsub(/[ x]/, "", $3); gsub(/[ x]/, "", $4); c = c " " $3; m = m " " $4 }
                   END { print "compute" c; print "cache" m }'
}
# The mean ms per step of one dam-break run on $1 threads.
step_ms() {
    "$dambreak" --threads "$1" "${bench_args[@]}" |
        awk -F'|' '/^\| [0-9.]+ \| [0-9]+ \|/ { gsub(/ /, "", $9); print $9 }'
}
median() {
    tr ' ' '\n' | grep -v '^$' | sort -g |
        awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
}
# The median ratio of one kernel ($1) over the ceiling runs given on standard input.
kernel_median() { awk -v k="$1" '$1 == k { $1 = ""; print }' | tr '\n' ' ' | median; }

echo "| pair | 1 thread, ms/step | $threads threads, ms/step | ratio | ceiling, compute | ceiling, cache |"
echo "|---|---|---|---|---|---|"
for k in $(seq 1 "$pairs"); do
    c1=$(ceiling_ratios)
    t1=$(step_ms 1)
    c2=$(ceiling_ratios)
    tn=$(step_ms "$threads")
    c3=$(ceiling_ratios)
    all=$(printf '%s\n%s\n%s\n' "$c1" "$c2" "$c3")
    compute=$(echo "$all" | kernel_median compute)
    cache=$(echo "$all" | kernel_median cache)
    awk -v k="$k" -v t1="$t1" -v tn="$tn" -v c="$compute" -v m="$cache" 'BEGIN {
        printf "| %d | %.2f | %.2f | %.2fx | %.2fx | %.2fx |\n", k, t1, tn, t1 / tn, c, m }'
done
