#!/usr/bin/env bash
# The README's test command: installs dependencies, builds, runs the whole doctest suite via CTest,
# then builds the same suite with AddressSanitizer + UndefinedBehaviorSanitizer (build-asan/, -O1, no
# benchmarks) and runs it again, fuzzers included.
# Usage: tools/run-tests.sh [--no-sanitize]   (--no-sanitize: the first pass only, for quick local runs)
set -euo pipefail
cd "$(dirname "$0")/.."
sanitize=1
for a in "$@"; do
  case "$a" in
    --no-sanitize) sanitize=0 ;;
    -h|--help) sed -n '2,5p' "$0"; exit 0 ;;
    *) echo "run-tests.sh: unknown argument '$a' (see --help)" >&2; exit 2 ;;
  esac
done
tools/setup-deps.sh
tools/build.sh
(cd build && ctest --output-on-failure -j"$(nproc)")
if ((sanitize)); then
  echo "run-tests: the suite again under -fsanitize=address,undefined"
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG" \
    -DMONDI_NATIVE="${MONDI_NATIVE:-ON}" -DMONDI_SANITIZE=ON -DMONDI_BUILD_BENCH=OFF >/dev/null
  cmake --build build-asan -j"$(nproc)"
  (cd build-asan && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --output-on-failure -j"$(nproc)")
fi
