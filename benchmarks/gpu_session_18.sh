#!/usr/bin/env bash
# Issue 18's GPU measurement in one call (Warp staged as in ../shared/device/README.md, call 1 done):
# tests/test_cuda.py (CPU against CUDA, the small line of tension sections and the twin line among
# them), then benchmarks/sections_study.py on cuda:0 (benchmark-55m-sections at 250, 300, 350 km/h:
# wall time, the statistics over the overlaps and over ordinary spans), then the cost of the longer
# line beside the one-section benchmark: a batch of 64 variants of each (the case's own line and speed),
# float32 (the one-section line in the block layout, the three-section line in the gather layout it
# falls back to). Results under $OUT: card.txt, test_cuda.txt, sections_study.txt (+ .csv, _handover.png),
# line_cost.txt.
. "$(dirname "$0")/gpu_session_common.sh"
export PYTHONPATH=$SITE:$PWD
timeout "$(( $(left) - 300 ))" python -m pytest -q -p no:cacheprovider tests/test_cuda.py 2>&1 | tail -4 \
    | tee "$OUT/test_cuda.txt"
timeout "$(( $(left) - 150 ))" python benchmarks/sections_study.py --device cuda:0 --out "$OUT/sections_study" 2>&1 \
    | grep -v "^Module\|^Warp" | tee "$OUT/sections_study.txt"
timeout "$(( $(left) - 5 ))" python - <<'PY' 2>&1 | grep -v "^Module\|^Warp" | tee "$OUT/line_cost.txt"
import time, warpcat
for name in ("benchmark-55m", "benchmark-55m-sections"):
    case = warpcat.load_case(name)
    cases = [case] * 64  # one line, one speed: every variant runs the batch's every step
    warpcat.simulate(cases[:2], device="cuda:0")  # compile and load the kernels first
    t0 = time.perf_counter()
    r = warpcat.simulate(cases, device="cuda:0")
    wall = time.perf_counter() - t0
    dyn = r.timings["dynamics_s"]
    n = r.statics[0].mesh.n_nodes
    steps = r.time_s[-1] / r.dt_s  # the batch's steps (its slowest variant's run)
    print(f"{name}: {n} nodes, {len(cases)} variants, layout {r.layout} {r.layout_note!r}, wall {wall:.1f} s, "
          f"dynamics {dyn:.1f} s, {n * len(cases) * steps / dyn:.3g} node-steps/s")
PY
echo "elapsed ${SECONDS} s"
