#!/usr/bin/env bash
# Cost per particle-step and peak memory of the Lobovsky dam break at 1x, 4x, 16x and 64x the
# particle count of the shipped case (dx = 5, 2.5, 1.25 and 0.625 mm), one process per
# resolution, printed as one markdown table.
#
#   scripts/scaling.sh [--threads N] [--steps N] [--precond amg|ilu0|jacobi] [--amg-reuse N]
#                      [--dx "LIST"]
#
# Each run is `cargo bench --bench dambreak -- --dx DX --steps STEPS` (default 20 steps from
# rest, 2 threads, AMG, each solve building its own hierarchy: --amg-reuse 1). The cost per
# particle-step is the mean step time over fluid and dummy particles (the mean, not the median:
# with --amg-reuse above 1 the steps that build a hierarchy cost more than the others, and the
# median would leave them out); the ratio is to the first resolution. Peak memory is the
# process's VmHWM (geometry generation and the solver together) per particle. The 64x run needs about 1.5 GiB
# and a few minutes.
set -euo pipefail
cd "$(dirname "$0")/.."

threads=2 steps=20 precond=amg reuse=1 dxs="0.005 0.0025 0.00125 0.000625"
while [ $# -gt 0 ]; do
    case "$1" in
        --threads) threads="$2"; shift 2 ;;
        --steps) steps="$2"; shift 2 ;;
        --precond) precond="$2"; shift 2 ;;
        --amg-reuse) reuse="$2"; shift 2 ;;
        --dx) dxs="$2"; shift 2 ;;
        *) echo "usage: $0 [--threads N] [--steps N] [--precond amg|ilu0|jacobi] [--amg-reuse N] [--dx \"LIST\"]" >&2; exit 2 ;;
    esac
done

cargo bench --bench dambreak --no-run >/dev/null 2>&1

echo "Lobovsky dam break, first $steps steps from rest, $threads threads, BiCGStab + $precond" \
    "(AMG reuse $reuse);" \
    "$(date -u +%Y-%m-%d), commit $(git rev-parse --short HEAD 2>/dev/null || echo unknown)," \
    "$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"
echo
echo "| dx (m) | particles | median ms/step | mean ms/step | PPE iterations mean / max | us per particle-step | ratio | neighbours / assembly / solve us | peak MiB | bytes per particle |"
echo "|---|---|---|---|---|---|---|---|---|---|"
base=""
for dx in $dxs; do
    out="$(cargo bench --bench dambreak -- --dx "$dx" --steps "$steps" --threads "$threads" \
        --precond "$precond" --amg-reuse "$reuse" 2>/dev/null)"
    row="$(echo "$out" | grep -E "^\| $dx \|")"
    nf=$(echo "$row" | cut -d'|' -f3 | tr -d ' ')
    nd=$(echo "$row" | cut -d'|' -f4 | tr -d ' ')
    median=$(echo "$row" | cut -d'|' -f8 | tr -d ' ')
    mean=$(echo "$row" | cut -d'|' -f9 | tr -d ' ')
    itm=$(echo "$row" | cut -d'|' -f10 | tr -d ' ')
    itx=$(echo "$row" | cut -d'|' -f11 | tr -d ' ')
    n=$((nf + nd))
    us=$(awk -v m="$mean" -v n="$n" 'BEGIN { printf "%.2f", 1000 * m / n }')
    [ -z "$base" ] && base="$us"
    ratio=$(awk -v a="$us" -v b="$base" 'BEGIN { printf "%.2f", a / b }')
    stage() { echo "$out" | grep -E "^\| $1 \|" | cut -d'|' -f5 | tr -d ' '; }
    stages=$(awk -v a="$(stage neighbours)" -v b="$(stage assembly)" -v c="$(stage solve)" \
        'BEGIN { printf "%.2f / %.2f / %.2f", a / 1000, b / 1000, c / 1000 }')
    peak=$(echo "$out" | sed -n 's/^peak resident set \([0-9.]*\) MiB: \([0-9]*\) bytes.*/\1 | \2/p')
    echo "| $dx | $n | $median | $mean | $itm / $itx | $us | $ratio | $stages | $peak |"
done
