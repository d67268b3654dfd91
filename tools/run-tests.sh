#!/usr/bin/env bash
# The README's test command: installs dependencies, builds, runs the whole doctest suite via CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup-deps.sh
tools/build.sh
cd build && ctest --output-on-failure -j"$(nproc)"
