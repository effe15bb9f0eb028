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
# The real-time multicast daemons' scenarios (SensordMulticast.*) run one at a time after the
# rest: sanitized processes are 2-3x slower. The whole-system demos (MocapDemo.*: 50 real-time
# processes, their pass marks figures of a system keeping up with the wall clock) are left out
# here: sanitized on a 2-core CI machine the processes fall behind real time (CI: delivery 0.89
# against the 0.9 bound, wearers 11-32 deg off). They run in both plain suites and as
# scripts/setup.sh's main job; every daemon they start is sanitized by its own tests here.
SERIAL='SensordMulticast\.'
ctest --test-dir build-asan --output-on-failure -j"$(nproc)" --no-tests=error --timeout 900 -E "$SERIAL|MocapDemo\."
ctest --test-dir build-asan --output-on-failure -j1 --no-tests=error --timeout 900 -R "$SERIAL"
