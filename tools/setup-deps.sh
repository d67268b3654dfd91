#!/usr/bin/env bash
# Installs the Debian packages this project builds against, only those that are missing.
# Usage: tools/setup-deps.sh [--torch]   (--torch also installs python3-torch for the oracle scripts)
set -euo pipefail
pkgs=(build-essential cmake pkg-config libeigen3-dev libxsimd-dev libstb-dev doctest-dev
      libbenchmark-dev python3-numpy openmpi-bin libopenmpi-dev)
[[ "${1:-}" == "--torch" ]] && pkgs+=(python3-torch)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# GCC's OpenMP runtime ships with g++ (libgomp); nothing else is needed for OpenMP. Open MPI is for
# training on several processes or machines (mpirun); a build without it runs single-process.
if ((${#missing[@]})); then
  echo "setup-deps: installing ${missing[*]}"
  SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
