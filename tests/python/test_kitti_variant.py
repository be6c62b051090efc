"""tools/kitti_variant.py: the harder copies of real KITTI the README's status rows come from."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

HERE = Path(__file__).resolve().parent
SCRIPT = HERE.parent.parent / "tools" / "kitti_variant.py"
KITTI06 = HERE.parent.parent.parent / "shared" / "data" / "kitti06_f0-50"


def require_kitti06():
    if not KITTI06.is_dir():
        if os.environ.get("CI") == "true":
            pytest.fail(f"{KITTI06} is needed under CI (the shared real data)")
        pytest.skip(f"{KITTI06} not present")


def variant(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True,
                          text=True)


def test_a_stop_repeats_its_frame_with_fresh_noise_and_stands_at_its_pose(tmp_path):
    require_kitti06()
    dst = tmp_path / "stop"
    r = variant(KITTI06, dst, "0-2,2x3,3-4")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == f"kitti_variant: {dst}: 8 frames"
    src_poses = (KITTI06 / "poses.txt").read_text().split("\n")
    poses = (dst / "poses.txt").read_text().split("\n")[:-1]
    assert poses == [src_poses[k] for k in (0, 1, 2, 2, 2, 2, 3, 4)]
    times = [float(t) for t in (dst / "times.txt").read_text().split()]
    assert times == pytest.approx([0.1 * i for i in range(8)])
    assert (dst / "calib.txt").read_text() == (KITTI06 / "calib.txt").read_text()
    for c in (0, 1):
        # First uses are the source files; each repeat has noise of its own.
        for i, k in ((0, 0), (2, 2), (6, 3), (7, 4)):
            p = dst / f"image_{c}" / f"{i:06d}.png"
            assert p.is_symlink() and p.resolve() == (KITTI06 / f"image_{c}" / f"{k:06d}.png")
        src = np.asarray(Image.open(KITTI06 / f"image_{c}" / "000002.png")).astype(float)
        diffs = []
        for i in (3, 4, 5):
            im = np.asarray(Image.open(dst / f"image_{c}" / f"{i:06d}.png")).astype(float)
            assert im.shape == src.shape
            inner = (src > 8) & (src < 247)  # away from the clamping at 0 and 255
            d = (im - src)[inner]
            assert abs(d.mean()) < 0.05 and 1.4 < d.std() < 1.6
            diffs.append(im)
        assert not np.array_equal(diffs[0], diffs[1])


def test_backwards_and_source_times(tmp_path):
    require_kitti06()
    r = variant(KITTI06, tmp_path / "back", "4-2")
    assert r.returncode == 0, r.stderr
    src_poses = (KITTI06 / "poses.txt").read_text().split("\n")
    assert (tmp_path / "back" / "poses.txt").read_text().split("\n")[:-1] == [
        src_poses[k] for k in (4, 3, 2)]
    r = variant(KITTI06, tmp_path / "drop", "0-1,4-5", "--source-times")
    assert r.returncode == 0, r.stderr
    src_t = [float(t) for t in (KITTI06 / "times.txt").read_text().split()]
    assert [float(t) for t in (tmp_path / "drop" / "times.txt").read_text().split()] == \
        pytest.approx([src_t[k] for k in (0, 1, 4, 5)])


def test_bad_input_is_named(tmp_path):
    require_kitti06()
    cases = [
        ((KITTI06, tmp_path / "a", "0-3,a"),
         "kitti_variant: ORDER item 'a': expected A, A-B or AxN"),
        ((KITTI06, tmp_path / "b", "0-3,51"),
         "kitti_variant: ORDER names frame 51, the source has frames 0-50"),
        ((KITTI06, tmp_path / "c", "3-0", "--source-times"),
         "kitti_variant: --source-times: ORDER must move forwards in time (it repeats or "
         "reverses frames)"),
        ((KITTI06, tmp_path / "d", "0-1", "--noise", "-1"),
         "kitti_variant: --noise: expected a sigma >= 0"),
        ((tmp_path / "none", tmp_path / "e", "0-1"),
         f"kitti_variant: {tmp_path / 'none' / 'calib.txt'}: not found (a KITTI odometry folder "
         "with poses.txt is needed)"),
    ]
    for args, message in cases:
        r = variant(*args)
        assert r.returncode != 0 and r.stderr.strip() == message, (args, r.stderr)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    r = variant(KITTI06, tmp_path / "full", "0-1")
    assert r.returncode != 0
    assert r.stderr.strip() == f"kitti_variant: {tmp_path / 'full'}: exists and is not empty"
