#!/usr/bin/env bash
# The batch estimates against the wall time (docs/results/setup_time.md, "What a run costs before its
# first step, and the batch estimates"): `reproduce --quick` twice (no history, then the
# first run's), then a batch of scenario (e) ten times, twice (the design cache cold, then
# warm). Each command prints its estimate and, at the end, its wall time against it.
#   tools/measure_estimates.sh [OUT]      (default OUT: runs/estimates)
set -u
cd "$(dirname "${BASH_SOURCE[0]}")/.."
out="${1:-runs/estimates}"
export BFC_DRAKE_CACHE_DIR="$out/cache"
rm -rf "$BFC_DRAKE_CACHE_DIR"
mkdir -p "$out"
py="${PYTHON:-python}"
# numba's kernels compiled once, outside the measurement; then no history, no designs.
"$py" -m bfc_drake.cli run scenarios/e_hand_on_table.yaml --set monitor.com_height_min=10 --no-record \
    --out "$out/warm_up" > /dev/null 2>&1
rm -f "$BFC_DRAKE_CACHE_DIR"/run_costs.jsonl "$BFC_DRAKE_CACHE_DIR"/*.pkl
for k in 1 2; do
    "$py" -m bfc_drake.cli reproduce --quick --workers 2 --out "$out/reproduce_$k" 2>&1 | tr '\r' '\n' \
        | grep -a "in all"
done
for k in 1 2; do
    "$py" -m bfc_drake.cli batch $(printf 'scenarios/e_hand_on_table.yaml %.0s' {1..10}) --workers 2 \
        --out "$out/e_ten_$k" 2>&1 | tr '\r' '\n' | grep -a "in all"
done
