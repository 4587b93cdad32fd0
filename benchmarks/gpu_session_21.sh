#!/usr/bin/env bash
# Issue 21's full-size numbers in one call (Warp staged as in ../shared/device/README.md, call 1 done),
# within DEADLINE seconds (default 580): the 256-sample uncertainty bands of en50318-2002 and wuguang
# (warpcat validate CASE --uncertainty --device cuda:0 --json), then the Sobol' sweep
# sweeps/speed_tension_sobol.toml (512 variants of benchmark-55m) and its report's sobol.csv.
# Results under $OUT: card.txt, <case>_uncertainty.json/.txt, sobol.csv, sobol_sweep.txt, manifest.json.
# JOBS="en wg sobol" (default) chooses which to run, in that order.
DEADLINE=${DEADLINE:-580}
. "$(dirname "$0")/gpu_session_common.sh"
export PYTHONPATH=$SITE:$PWD
for job in ${JOBS:-en wg sobol}; do
  start=$SECONDS
  case $job in
    en|wg)
      c=$([ "$job" = en ] && echo en50318-2002 || echo wuguang)
      timeout "$(left)" python -m warpcat validate "$c" --uncertainty --samples 256 --device cuda:0 \
          --json "$OUT/${c}_uncertainty.json" 2>&1 | grep -v "^Module\|^Warp" | tail -60 | tee "$OUT/${c}_uncertainty.txt"
      echo "$c --uncertainty wall $((SECONDS - start)) s" | tee -a "$OUT/${c}_uncertainty.txt" ;;
    sobol)
      timeout "$(left)" python -m warpcat sweep sweeps/speed_tension_sobol.toml --out "$OUT/sobol" --device cuda:0 \
          --overwrite 2>&1 | grep -v "^Module\|^Warp" | tail -8 | tee "$OUT/sobol_sweep.txt"
      echo "speed_tension_sobol wall $((SECONDS - start)) s" | tee -a "$OUT/sobol_sweep.txt"
      cp "$OUT/sobol/manifest.json" "$OUT/" 2>/dev/null
      timeout "$(left)" python -m warpcat report "$OUT/sobol" --out "$OUT/sobol-report" 2>&1 | tail -3 \
          | tee -a "$OUT/sobol_sweep.txt"
      cp "$OUT/sobol-report/sobol.csv" "$OUT/sobol-report/sobol.png" "$OUT/" 2>/dev/null
      python -c "import warpcat, sys; warpcat.read_results(sys.argv[1]).to_parquet(sys.argv[2])" "$OUT/sobol" \
          "$OUT/sobol_summary.parquet" 2>&1 | tail -1
      rm -rf "$OUT/sobol" "$OUT/sobol-report" ;;
  esac
done
echo "elapsed ${SECONDS} s"
