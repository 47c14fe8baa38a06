#!/usr/bin/env bash
# Build ddfsam (Release) and run the host simulation. Arguments go to the simulator:
#   scripts/quickstart.sh [ddfsam_sim options...]
# Installs what is missing first (Debian/Ubuntu: cmake g++ make libeigen3-dev catch2).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

scripts/ensure-packages.sh cmake g++ make libeigen3-dev catch2

# The test suite is scripts/test.sh's job; skip compiling it here.
cmake -S . -B build/release -DCMAKE_BUILD_TYPE=Release -DDDFSAM_BUILD_TESTS=OFF
cmake --build build/release -j2

sim=build/release/sim_host/ddfsam_sim
if [ ! -x "$sim" ]; then
  echo "quickstart: built, but $sim is missing (is sim_host/ in this checkout?)" >&2
  exit 1
fi
exec "$sim" "$@"
