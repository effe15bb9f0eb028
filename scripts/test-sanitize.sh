#!/usr/bin/env bash
# Every test again, built with -DMOCAP_SANITIZE=address,undefined (build-asan/): any ASan or UBSan
# report fails the test that caused it (UBSan aborts: -fno-sanitize-recover=all). Needs what
# scripts/setup.sh installed.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -f build-asan/CMakeCache.txt ]; then
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMOCAP_SANITIZE=address,undefined \
    -DMOCAP_BUILD_BENCHMARKS=OFF
fi
cmake --build build-asan -j"$(nproc)"
ctest --test-dir build-asan --output-on-failure -j"$(nproc)" --no-tests=error --timeout 900
