#!/usr/bin/env bash
# Builds and runs every fuzz target for SECONDS_PER_TARGET seconds (default 30) on a copy of its
# committed corpus (fuzz/corpus/<target>/ is left as it is), one job per target, and prints the
# executions and executions per second of each. Exits non-zero if a target finds a crash, a
# timeout, a memory limit or a sanitizer report (the input is kept in fuzz/artifacts/<target>/).
#
# Usage: fuzz/run.sh [SECONDS_PER_TARGET]
# Needs a nightly toolchain (rustup toolchain install nightly); installs cargo-fuzz if missing.
set -euo pipefail
cd "$(dirname "$0")"

seconds="${1:-30}"
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
    echo "usage: $0 [SECONDS_PER_TARGET]" >&2
    exit 2
fi

if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
    cargo install --locked cargo-fuzz
fi

# Per target: extra libFuzzer options.
targets=(case_parser c_api)
declare -A extra=(
    [case_parser]="-max_len=1024"
    [c_api]="-max_len=256"
)

cargo +nightly fuzz build

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# The targets run side by side (one process each), then each is reported in turn.
for t in "${targets[@]}"; do
    mkdir -p "$work/$t" "artifacts/$t"
    cp corpus/"$t"/* "$work/$t"/ 2>/dev/null || true
    (
        set +e
        # shellcheck disable=SC2086
        cargo +nightly fuzz run "$t" "$work/$t" -- \
            -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
            -print_final_stats=1 ${extra[$t]} >"$work/$t.log" 2>&1
        echo $? >"$work/$t.rc"
    ) &
done
wait
status=0
for t in "${targets[@]}"; do
    log="$work/$t.log"
    rc=$(cat "$work/$t.rc" 2>/dev/null || echo 1)
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)
    cov=$(grep -Eo 'cov: [0-9]+ ft: [0-9]+' "$log" | tail -n 1 || true)
    if [ "$rc" -eq 0 ]; then
        echo "$t: ${runs:-?} executions in ${seconds} s, ${rate:-?} exec/s, ${cov:-no coverage line}"
    else
        status=1
        echo "$t: FAILED (exit $rc) after ${runs:-?} executions; last lines of its log:"
        tail -n 60 "$log"
        ls -1 "artifacts/$t" 2>/dev/null | sed "s|^|  artifact: fuzz/artifacts/$t/|"
    fi
done
exit "$status"
