#!/usr/bin/env python3
"""Makes a harder copy of a KITTI odometry folder from its own frames: stops, standstill at the
start, frames played backwards, dropped frames (README, "Status and measured accuracy").

Usage: tools/kitti_variant.py SRC DST ORDER [--noise SIGMA] [--source-times]

ORDER lists the source frames in the new order, comma-separated: "A-B" is A to B inclusive
(descending when B < A: the drive backwards), "AxN" is frame A N times (a stop). Every repeat
of a frame after its first use gets its own Gaussian sensor noise (SIGMA intensity units, 1.5 by
default; 0 makes exact copies, which a camera never delivers). Frames are 0.1 s apart unless
--source-times keeps each source frame's own timestamp (dropped frames leave a gap in time).
The first use of a frame is a symbolic link to the source image; poses.txt follows the order
(a stop stands at its frame's pose). Needs Python 3 with numpy and Pillow (Debian:
python3-numpy python3-pil) for the noisy copies.

Examples (the README's rows):
  tools/kitti_variant.py ../shared/data/kitti06_f0-50 k06_stop 0-25,25x8,26-50
  tools/kitti_variant.py ../shared/data/kitti06_f0-50 k06_stand 0x10,1-50
  tools/kitti_variant.py ../shared/data/kitti06_f0-50 k06_back 50-0
"""
import argparse
import os
import sys


def parse_order(spec, n):
    order = []
    for item in spec.split(","):
        item = item.strip()
        try:
            if "x" in item:
                a, k = item.split("x")
                order += [int(a)] * int(k)
            elif "-" in item:
                a, b = (int(v) for v in item.split("-"))
                order += list(range(a, b + 1)) if b >= a else list(range(a, b - 1, -1))
            else:
                order.append(int(item))
        except ValueError:
            sys.exit(f"kitti_variant: ORDER item '{item}': expected A, A-B or AxN")
    bad = [k for k in order if k < 0 or k >= n]
    if bad:
        sys.exit(f"kitti_variant: ORDER names frame {bad[0]}, the source has frames 0-{n - 1}")
    if not order:
        sys.exit("kitti_variant: ORDER lists no frame")
    return order


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("order")
    ap.add_argument("--noise", type=float, default=1.5)
    ap.add_argument("--source-times", action="store_true")
    a = ap.parse_args()
    src = os.path.abspath(a.src)
    for f in ("calib.txt", "times.txt", "poses.txt", "image_0", "image_1"):
        if not os.path.exists(os.path.join(src, f)):
            sys.exit(f"kitti_variant: {os.path.join(src, f)}: not found (a KITTI odometry folder "
                     "with poses.txt is needed)")
    if a.noise < 0:
        sys.exit("kitti_variant: --noise: expected a sigma >= 0")
    poses = [l for l in open(os.path.join(src, "poses.txt")).read().split("\n") if l.strip()]
    times = [float(l) for l in open(os.path.join(src, "times.txt")).read().split()]
    order = parse_order(a.order, min(len(poses), len(times)))
    if a.source_times and any(times[q] <= times[p] for p, q in zip(order, order[1:])):
        sys.exit("kitti_variant: --source-times: ORDER must move forwards in time (it repeats or "
                 "reverses frames)")
    if os.path.exists(a.dst) and os.listdir(a.dst):
        sys.exit(f"kitti_variant: {a.dst}: exists and is not empty")
    rng = None
    used = set()
    for c in (0, 1):
        os.makedirs(os.path.join(a.dst, f"image_{c}"), exist_ok=True)
    with open(os.path.join(src, "calib.txt")) as f_in, \
            open(os.path.join(a.dst, "calib.txt"), "w") as f_out:
        f_out.write(f_in.read())
    with open(os.path.join(a.dst, "poses.txt"), "w") as fp, \
            open(os.path.join(a.dst, "times.txt"), "w") as ft:
        for i, k in enumerate(order):
            for c in (0, 1):
                s = os.path.join(src, f"image_{c}", f"{k:06d}.png")
                d = os.path.join(a.dst, f"image_{c}", f"{i:06d}.png")
                if (k, c) not in used or a.noise == 0:
                    os.symlink(s, d)
                else:
                    import numpy as np
                    from PIL import Image
                    if rng is None:
                        rng = np.random.default_rng(7)
                    im = np.asarray(Image.open(s)).astype(np.float64)
                    im = np.clip(np.round(im + rng.normal(0.0, a.noise, im.shape)), 0, 255)
                    Image.fromarray(im.astype(np.uint8)).save(d)
                used.add((k, c))
            fp.write(poses[k] + "\n")
            ft.write("%e\n" % (times[k] if a.source_times else 0.1 * i))
    print(f"kitti_variant: {a.dst}: {len(order)} frames")


if __name__ == "__main__":
    main()
