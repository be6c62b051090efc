#!/usr/bin/env bash
# The whole test suite on a fresh Debian 12 machine: set-up, Release build, every test with the
# Vulkan validation layer on (any validation message fails), then the runtime, kernel, rigs and
# host tests (dataset readers, trajectory I/O, eval, options, run outputs: no long GPU runs)
# again in an AddressSanitizer + UndefinedBehaviorSanitizer build.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
start=$(date +%s)
export FLEXVO_VALIDATION=${FLEXVO_VALIDATION:-1}
jobs=$(nproc)

echo "== Release build"
FLEXVO_BUILD_DIR="$here/build" bash "$here/tools/setup.sh" -DFLEXVO_WERROR=ON
echo "== Release tests (validation ${FLEXVO_VALIDATION}) at $(( $(date +%s) - start )) s"
ctest --test-dir "$here/build" --output-on-failure -j"$jobs"

echo "== Sanitizer build (ASan + UBSan) at $(( $(date +%s) - start )) s"
cmake -S "$here" -B "$here/build-asan" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DFLEXVO_SANITIZE=ON -DFLEXVO_WERROR=ON >/dev/null
cmake --build "$here/build-asan" -j"$jobs" --target flexvo_test_runtime flexvo_test_rigs \
  flexvo_test_host
echo "== Sanitizer tests: runtime, kernels, rigs, host at $(( $(date +%s) - start )) s"
# The CPU Vulkan driver (LLVM JIT) keeps allocations alive until exit; leaks inside it are not
# ours, so leak checking uses a suppression file for the driver and loader only.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0"
export LSAN_OPTIONS="suppressions=$here/tests/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
ctest --test-dir "$here/build-asan" --output-on-failure -j"$jobs" -L 'runtime|kernels|rigs|host'
echo "== all tests done in $(( $(date +%s) - start )) s"
