#!/usr/bin/env bash
# The whole test suite on a fresh Debian 12 machine: set-up, Release build, every test with the
# Vulkan validation layer on (any validation message fails), then the runtime, kernel, rigs and
# host tests (dataset readers, trajectory I/O, eval, options, run outputs: no long GPU runs)
# again in a clang AddressSanitizer + UndefinedBehaviorSanitizer build, which also runs the
# parsers' libFuzzer targets for a bounded time.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
start=$(date +%s)
export FLEXVO_VALIDATION=${FLEXVO_VALIDATION:-1}
jobs=$(nproc)

echo "== Release build"
FLEXVO_EXTRA_PACKAGES="clang libclang-rt-14-dev" FLEXVO_BUILD_DIR="$here/build" \
  bash "$here/tools/setup.sh" -DFLEXVO_WERROR=ON
echo "== Release tests (validation ${FLEXVO_VALIDATION}) at $(( $(date +%s) - start )) s"
ctest --test-dir "$here/build" --output-on-failure -j"$jobs"

# The sanitizer half is one clang build: AddressSanitizer + UndefinedBehaviorSanitizer over the
# runtime, kernel, rigs and host tests, and the libFuzzer targets of every parser (tests/fuzz)
# in the same objects.
echo "== Sanitizer and fuzzer build (clang: ASan + UBSan + libFuzzer) at $(( $(date +%s) - start )) s"
CXX=clang++ cmake -S "$here" -B "$here/build-fuzz" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DFLEXVO_FUZZ=ON -DFLEXVO_WERROR=ON >/dev/null
cmake --build "$here/build-fuzz" -j"$jobs" --target flexvo_test_runtime flexvo_test_rigs \
  flexvo_test_host fuzz_all
echo "== Sanitizer tests: runtime, kernels, rigs, host at $(( $(date +%s) - start )) s"
# The CPU Vulkan driver (LLVM JIT) keeps allocations alive until exit; leaks inside it are not
# ours, so leak checking uses a suppression file for the driver and loader only. The loader
# unloads the driver and the layer when an instance is destroyed, which leaves their frames
# nameless in a leak report; preloading both keeps them mapped, so the suppressions match.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0"
export LSAN_OPTIONS="suppressions=$here/tests/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# Only the multiarch folder's copies: chromium (the viewer's browser test) ships its own
# validation layer, built with libc++, under /usr/lib/chromium; preloading that one makes every
# exception of ours foreign to it.
keep_loaded=$(ls /usr/lib/*-linux-gnu*/libvulkan_lvp.so /usr/lib/*-linux-gnu*/libVkLayer_khronos_validation.so | tr '\n' ' ')
LD_PRELOAD="$keep_loaded" ctest --test-dir "$here/build-fuzz" --output-on-failure -j"$jobs" \
  -L 'runtime|kernels|rigs|host'
# Each fuzzer for FLEXVO_FUZZ_RUNS inputs (10000) from the seed corpus (tests/fuzz/corpus/<target>,
# which also keeps every input a fuzzer once failed on), with the random seed FLEXVO_FUZZ_SEED
# (1): a count rather than a time limit, so a slow machine does the same work. The inputs still
# differ a little from run to run (coverage feedback also sees the scratch file names the
# targets write), so another seed or more runs explores further. New inputs go to a scratch
# copy of the corpus, findings to build-fuzz/findings/.
runs=${FLEXVO_FUZZ_RUNS:-10000}
seed=${FLEXVO_FUZZ_SEED:-1}
echo "== Fuzzers (${runs} inputs each, seed ${seed}) at $(( $(date +%s) - start )) s"
mkdir -p "$here/build-fuzz/findings"
for f in "$here"/build-fuzz/tests/fuzz/fuzz_*; do
  [ -x "$f" ] || continue
  name=$(basename "$f")
  corpus=$(mktemp -d)
  cp -r "$here/tests/fuzz/corpus/$name/." "$corpus/"
  log="$here/build-fuzz/findings/$name.log"
  if ! "$f" -runs="$runs" -seed="$seed" -max_len=8192 -rss_limit_mb=2048 \
      -artifact_prefix="$here/build-fuzz/findings/$name-" "$corpus" >"$log" 2>&1; then
    tail -n 40 "$log"
    echo "fuzzer $name found a problem (input in build-fuzz/findings/)" >&2
    exit 1
  fi
  echo "$name: $(grep -o 'Done [0-9]* runs in [0-9]* second(s)' "$log" | tail -n 1)"
  rm -rf "$corpus"
done
echo "== all tests done in $(( $(date +%s) - start )) s"
