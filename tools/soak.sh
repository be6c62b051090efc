#!/usr/bin/env bash
# Soak benchmark (not a test): a long run of a low-resolution synthetic stereo loop with the
# default options and the validation layer on, then tools/soak_report.py: resident memory every
# 100 frames (flat after warm-up: growth <= 5%), NaN poses, validation messages, keyframes and
# time per frame per block of frames, and a plot (OUT/run/soak.png).
# Usage: tools/soak.sh [FRAMES=10000] [OUT=/tmp/flexvo_soak] [SIZE=128x128]
# The scene is flex-3deg's figure-eight, which closes exactly every 300 frames, so the run goes
# round the same room again and again with the rig flexing.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
frames=${1:-10000}
out=${2:-/tmp/flexvo_soak}
size=${3:-128x128}
bin=${FLEXVO_BIN:-$here/build/tools/flexvo}
[ -x "$bin" ] || { echo "soak: $bin not built (bash tools/setup.sh)" >&2; exit 1; }
mkdir -p "$out"
marker="$out/data_${frames}_${size}.rendered"
if [ ! -f "$marker" ]; then
  rm -rf "$out/data" "$out"/data_*.rendered
  "$bin" synth --preset flex-3deg --frames "$frames" --size "$size" --no-depth --quiet \
    --out "$out/data"
  touch "$marker"
fi
start=$(date +%s)
FLEXVO_VALIDATION=${FLEXVO_VALIDATION:-1} "$bin" run "$out/data" --out "$out/run" --quiet
echo "soak: $frames frames at $size in $(( $(date +%s) - start )) s"
/usr/bin/python3 "$here/tools/soak_report.py" "$out/run"
