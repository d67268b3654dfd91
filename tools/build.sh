#!/usr/bin/env bash
# Configures and builds the project in build/ (Release, -march=native unless MONDI_NATIVE=OFF).
# Usage: tools/build.sh [extra cmake args...]
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DMONDI_NATIVE="${MONDI_NATIVE:-ON}" "$@" >/dev/null
cmake --build build -j"$(nproc)"
