#!/usr/bin/env bash
# Runs every test (GoogleTest via ctest). Builds first if needed (after scripts/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -f build/CMakeCache.txt ]; then
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
fi
cmake --build build -j"$(nproc)"
ctest --test-dir build --output-on-failure -j"$(nproc)" --no-tests=error --timeout 600
