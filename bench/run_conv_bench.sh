#!/bin/sh
# Conv kernel benchmark session: bench_conv (this engine) and the same shapes in PyTorch with glibc's
# default allocator and with an allocator setting that keeps memory mapped, then a ratio table.
#   bench/run_conv_bench.sh [build-dir]      (default: build; results in $OUT, default /tmp/conv_bench)
set -e
cd "$(dirname "$0")/.."
BUILD=${1:-build}
OUT=${OUT:-/tmp/conv_bench}
REPS=${REPS:-3}
mkdir -p "$OUT"
cmake --build "$BUILD" --target bench_conv -j2 >/dev/null
OMP_NUM_THREADS=2 "$BUILD/bench/bench_conv" --benchmark_min_time=0.5 --benchmark_repetitions="$REPS" \
  --benchmark_report_aggregates_only=true --benchmark_out="$OUT/mondi.json" --benchmark_out_format=json \
  | grep -E "FMA peak|OpenMP"
/usr/bin/python3 bench/torch_conv.py --min-time 1.5 > "$OUT/torch_default.csv"
GLIBC_TUNABLES=glibc.malloc.hugetlb=1:glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=68719476736 \
  /usr/bin/python3 bench/torch_conv.py --min-time 1.5 > "$OUT/torch_tuned.csv"
echo "torch = PyTorch $(/usr/bin/python3 -c 'import torch; print(torch.__version__)') channels-last, 2 threads," \
  "default glibc malloc; torchT = GLIBC_TUNABLES=glibc.malloc.hugetlb=1:mmap_max=0:trim_threshold=64G"
/usr/bin/python3 bench/torch_conv.py --table "$OUT/mondi.json" "$OUT/torch_default.csv" "$OUT/torch_tuned.csv"
