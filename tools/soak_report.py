#!/usr/bin/python3
"""Report of a soak run (tools/soak.sh): reads RUN/frames.jsonl, RUN/trajectory_tum.txt and
RUN/summary.json; prints resident memory every 100 frames, its growth after warm-up, NaN
poses, validation messages, and per block of frames the keyframes, statuses and median time;
writes RUN/soak.png. Exit status 1 when a criterion fails (growth > 5%, a NaN pose, a
validation message, a lost frame)."""
import json
import math
import statistics
import sys

import matplotlib

matplotlib.use("Agg")  # no display on CI machines
import matplotlib.pyplot as plt  # noqa: E402

# Memory is compared from here on (pools, caches and keyframes settle in the first few hundred
# frames); a short run (the CI soak) uses its first fifth.
WARM_UP_FRAMES = 1000
MAX_GROWTH = 0.05


def main(run):
    frames = [json.loads(line) for line in open(f"{run}/frames.jsonl")]
    summary = json.load(open(f"{run}/summary.json"))
    poses = [line.split() for line in open(f"{run}/trajectory_tum.txt")
             if line.strip() and not line.startswith("#")]
    n = len(frames)
    warm_up = min(WARM_UP_FRAMES, n // 5)
    nan_poses = sum(1 for p in poses if any(not math.isfinite(float(v)) for v in p[1:]))
    rss = [(f["frame"], f["rss_mib"]) for f in frames if f["frame"] % 100 == 0]
    print("frame  rss_mib")
    for frame, mib in rss:
        print(f"{frame:6d}  {mib:8.1f}")

    block = max(100, n // 10)
    print(f"\nper {block} frames: keyframes, statuses, median / p95 ms per frame")
    for b in range(0, n, block):
        part = frames[b:b + block]
        ms = sorted(f["ms"]["total"] for f in part)
        statuses = {}
        for f in part:
            statuses[f["status"]] = statuses.get(f["status"], 0) + 1
        print(f"{b:6d}-{b + len(part) - 1:6d}  {sum(f['keyframe'] for f in part):4d} kf  "
              f"{statuses}  {statistics.median(ms):7.1f} / {ms[int(0.95 * (len(ms) - 1))]:7.1f} ms")

    after = [mib for frame, mib in rss if frame >= warm_up] or [rss[-1][1]]
    growth = max(after) / after[0] - 1
    lost = summary.get("lost", 0)
    messages = summary.get("validation_messages")
    print(f"\nframes {n}, keyframes {summary['keyframes']}, lost {lost}, weak {summary['weak']}")
    print(f"resident memory after frame {warm_up}: {after[0]:.1f} MiB, "
          f"at most {max(after):.1f} MiB (growth {100 * growth:.2f}%), "
          f"peak of the run {summary['peak_rss_mib']:.1f} MiB")
    print(f"NaN poses: {nan_poses}; validation messages: {messages}")

    fig, ax = plt.subplots(2, 1, figsize=(8, 6), dpi=110, sharex=True)
    ax[0].plot([f for f, _ in rss], [m for _, m in rss], color="tab:blue")
    ax[0].set_ylabel("resident memory (MiB)")
    ax[0].set_ylim(bottom=0)
    ax[0].set_title(f"soak: {n} frames, {summary['keyframes']} keyframes, {summary['device']}")
    ax[1].plot([f["frame"] for f in frames], [f["ms"]["total"] for f in frames], ",",
               color="tab:grey")
    ax[1].set_ylabel("ms per frame")
    ax[1].set_xlabel("frame")
    fig.tight_layout()
    fig.savefig(f"{run}/soak.png")
    print(f"plot: {run}/soak.png")

    failures = []
    if growth > MAX_GROWTH:
        failures.append(f"memory grew {100 * growth:.2f}% after warm-up")
    if nan_poses:
        failures.append(f"{nan_poses} NaN pose(s)")
    if messages:
        failures.append(f"{messages} validation message(s)")
    if lost:
        failures.append(f"{lost} frame(s) lost")
    for f in failures:
        print("soak FAILED:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: soak_report.py RUN_DIR")
    sys.exit(main(sys.argv[1]))
