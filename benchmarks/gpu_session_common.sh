# The shared start of the benchmarks/gpu_session_*.sh scripts (sourced, not run): results under $OUT,
# a wall-clock DEADLINE [s] (default 570; left() gives the seconds left, at least 5), Warp unpacked
# from the staged wheel if this warm machine does not have it yet (../shared/device/README.md, call 2;
# call 1 copied .gpu-warp/a), unbuffered Python, and the card and core count in $OUT/card.txt.
set -u
OUT=${OUT:-./gpu_out}
DEADLINE=${DEADLINE:-570}
mkdir -p "$OUT"
left() { echo $(( DEADLINE - SECONDS > 5 ? DEADLINE - SECONDS : 5 )); }
[ -d "$HOME/gpu-site/warp" ] || bash .gpu-warp/b/unpack.sh > /dev/null
SITE=$HOME/gpu-site
export PYTHONUNBUFFERED=1
{ nvidia-smi --query-gpu=name,driver_version --format=csv,noheader; nproc; } | tee "$OUT/card.txt"
