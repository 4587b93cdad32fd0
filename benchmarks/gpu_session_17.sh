#!/usr/bin/env bash
# Issue 17's whole GPU session in one call, within DEADLINE seconds (default 570; REPEATS A/B rounds, default 2): Warp unpacked
# (../shared/device/README.md, call 2), the A/B of benchmarks/gpu_rate.py (the block layout,
# BASE against this package, alternating; then tests/test_cuda.py), then as much of
# benchmarks/gpu_layout_workloads.py as the time allows. Results under $OUT.
. "$(dirname "$0")/gpu_session_common.sh"
for i in $(seq "${REPEATS:-2}"); do
  for v in base new; do
    path=$PWD; [ $v = base ] && path=${BASE:-.baseline}
    PYTHONPATH=$SITE:$path timeout "$(left)" python benchmarks/gpu_rate.py --tag $v 2>&1 | grep -v "^Module\|^Warp"
  done
done | tee "$OUT/gpu_rate_ab.jsonl"
t=$(left); [ "$t" -gt 150 ] && t=150
PYTHONPATH=$SITE:$PWD timeout "$t" python -m pytest -q -p no:cacheprovider tests/test_cuda.py 2>&1 | tail -4 \
    | tee "$OUT/test_cuda.txt"
PYTHONPATH=$SITE:$PWD timeout "$(left)" python benchmarks/gpu_layout_workloads.py --variants 528 --steps 200 \
    --workloads "stiff stitch,benchmark-55m,30 spans,benchmark-55m float64" 2>&1 | grep -v "^Module\|^Warp" \
    | tee "$OUT/workloads.txt"
echo "elapsed ${SECONDS} s"
