#!/usr/bin/env bash
# Build everything in Debug with ASan+UBSan and run the whole test suite (Catch2 cases and the
# library's no-heap/no-throw check). Extra arguments go to ctest, e.g. scripts/test.sh -R pose2
# Installs what is missing first (Debian/Ubuntu: cmake g++ make libeigen3-dev catch2).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

scripts/ensure-packages.sh cmake g++ make libeigen3-dev catch2

cmake -S . -B build/test -DCMAKE_BUILD_TYPE=Debug -DDDFSAM_SANITIZE=ON -DDDFSAM_BUILD_TESTS=ON
cmake --build build/test -j2
ctest --test-dir build/test --output-on-failure --no-tests=error -j2 "$@"
