#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: set-up and build, then the bundled default.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
FLEXVO_BUILD_DIR="$here/build" bash "$here/tools/setup.sh"
flexvo="$here/build/tools/flexvo"
out="${1:-$here/demo}"
mkdir -p "$out"
"$flexvo" devices
"$flexvo" bench kernels --repeats 10 --json "$out/bench_kernels.json"
echo "demo outputs in $out"
