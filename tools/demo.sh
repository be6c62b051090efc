#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: set-up and build, then the bundled default — a
# synthetic flexible stereo rig (the paper-720p preset: 0.56 degree symmetric flex) rendered,
# run with the flexible stereo3 rig model and with the rigid model, both evaluated against the
# exact ground truth, a side-by-side table and plots.
# Usage: tools/demo.sh [OUT] (default demo/). FLEXVO_DEMO_FRAMES / FLEXVO_DEMO_SIZE scale it;
# the defaults (100 frames at 640x360) keep it within 10 minutes on a 2-core machine with
# lavapipe; on a GPU use FLEXVO_DEMO_SIZE=1280x720 FLEXVO_DEMO_FRAMES=200 for the paper's setup.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
FLEXVO_BUILD_DIR="$here/build" bash "$here/tools/setup.sh"
flexvo="$here/build/tools/flexvo"
out="${1:-$here/demo}"
frames="${FLEXVO_DEMO_FRAMES:-100}"
size="${FLEXVO_DEMO_SIZE:-640x360}"
mkdir -p "$out"
start=$(date +%s)

"$flexvo" devices
echo "== 1/4 render paper-720p ($frames frames at $size) -> $out/data"
"$flexvo" synth --preset paper-720p --frames "$frames" --size "$size" --out "$out/data"
for model in stereo3 rigid; do
  echo "== run with the $model rig model (pairs all+S) -> $out/run_$model"
  "$flexvo" run "$out/data" --out "$out/run_$model" --rig-model "$model" --pairs all+S
  echo "== evaluate $model"
  "$flexvo" eval --run "$out/run_$model" --dataset "$out/data" --plots
done

/usr/bin/python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
rows = []
for model in ("stereo3", "rigid"):
    with open(f"{out}/run_{model}/eval.json") as f:
        e = json.load(f)
    rig = e.get("rig_param_rmse_deg") or {}
    # A rigid model has no parameters: its rig error is the truth's own RMS (estimate = rest).
    rows.append((model, e.get("ate_rmse_m"), e.get("path_length_m"), e.get("drift_percent"),
                 max(rig.values()) if rig else None, e.get("depth_recall_3pct")))
f = lambda v, s: "-" if v is None else format(v, s)
lines = ["", "flexvo demo: paper-720p flexible stereo rig, flexible vs rigid rig model", "",
         f"{'model':<9} {'ATE [m]':>9} {'ATE [% path]':>12} {'drift [%]':>10} {'rig err max [deg]':>18} {'depth recall@3%':>16}"]
for m, ate, path, drift, rig, rec in rows:
    pct = None if ate is None or not path else 100 * ate / path
    lines.append(f"{m:<9} {f(ate, '.4f'):>9} {f(pct, '.3f'):>12} {f(drift, '.3f'):>10} {f(rig, '.4f'):>18} {f(rec, '.3f'):>16}")
text = "\n".join(lines) + "\n"
print(text)
with open(f"{out}/demo_table.txt", "w") as fh:
    fh.write(text)
PY
echo "plots: $out/run_stereo3/plots/ and $out/run_rigid/plots/; table: $out/demo_table.txt"
echo "demo done in $(( $(date +%s) - start )) s"
