"""Tests of the Python module: parity of poses with `flexvo run`, options, input checks, the
keyframe callback, the dataset readers and evaluate(). Run by ctest (label python) with
PYTHONPATH at the build's module folder, FLEXVO_BIN at the built `flexvo` and FLEXVO_VALIDATION=1.
"""
import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import flexvo

HERE = Path(__file__).resolve().parent
KITTI06 = HERE.parent.parent.parent / "shared" / "data" / "kitti06_f0-50"


def flexvo_bin():
    path = os.environ.get("FLEXVO_BIN") or shutil.which("flexvo")
    if not path:
        pytest.skip("FLEXVO_BIN not set and no flexvo on PATH")
    return path


def quaternion_matrix(qx, qy, qz, qw):
    """The rotation of a unit quaternion (Hamilton, as Eigen and TUM files use)."""
    return np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
    ])


def read_tum(path):
    rows = []
    for line in Path(path).read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        rows.append([float(v) for v in line.split()])
    return np.array(rows)


@pytest.fixture(scope="module")
def synth(tmp_path_factory):
    """A 6-frame synthetic stereo sequence and `flexvo run`'s output on it."""
    root = tmp_path_factory.mktemp("synth")
    seq, out = root / "seq", root / "run"
    subprocess.run([flexvo_bin(), "synth", "--preset", "kitti-like", "--frames", "6", "--size",
                    "310x94", "--no-depth", "--quiet", "--out", str(seq)], check=True)
    subprocess.run([flexvo_bin(), "run", str(seq), "--out", str(out), "--quiet"], check=True)
    return seq, out


@pytest.fixture(scope="module")
def python_run(synth):
    """The same sequence through the Python module, with every keyframe collected."""
    seq, _ = synth
    dataset = flexvo.open_dataset(seq)
    keyframes = []
    odometry = flexvo.Odometry(dataset.rig, on_keyframe=keyframes.append)
    results = [odometry.track(dataset.timestamp(i), dataset.frame(i)) for i in range(len(dataset))]
    odometry.finish()
    return dataset, odometry, results, keyframes


def final_poses(results):
    """Each result's pose with the later results' revisions applied (what `flexvo run` writes)."""
    poses = {r.timestamp_ns: r.pose for r in results}
    for r in results:
        for v in r.revised:
            assert v.timestamp_ns in poses and v.timestamp_ns < r.timestamp_ns
            poses[v.timestamp_ns] = v.pose
    return [poses[r.timestamp_ns] for r in results]


def test_load_rig_matches_the_dataset_rig(synth):
    seq, _ = synth
    rig = flexvo.load_rig(seq / "rig.yaml")
    dataset_rig = flexvo.open_dataset(seq).rig
    assert rig.num_cameras == dataset_rig.num_cameras == 2
    for a, b in zip(rig.cameras, dataset_rig.cameras):
        assert (a.width, a.height) == (b.width, b.height) == (310, 94)
        assert (a.fx, a.fy, a.cx, a.cy, a.model) == (b.fx, b.fy, b.cx, b.cy, b.model)
        assert a.distortion == b.distortion
        np.testing.assert_array_equal(a.rig_from_cam, b.rig_from_cam)


def test_same_poses_as_flexvo_run(synth, python_run):
    _, out = synth
    dataset, _, results, _ = python_run
    tum = read_tum(out / "trajectory_tum.txt")
    assert len(tum) == len(results) == 6
    # `flexvo run` writes world_from_start * world_from_rig, the start being the first
    # ground-truth pose; translations with 9 decimals, quaternions with 12.
    world_from_start = dataset.gt_pose(0)
    for row, r, pose in zip(tum, results, final_poses(results)):
        assert row[0] == pytest.approx(r.timestamp, abs=1e-9)
        T = world_from_start @ pose
        np.testing.assert_allclose(T[:3, 3], row[1:4], rtol=0, atol=1e-9)
        np.testing.assert_allclose(T[:3, :3], quaternion_matrix(*row[4:8]), rtol=0, atol=1e-9)
    # The run moved (the preset drives forwards), so the comparison is not of identities.
    assert np.linalg.norm(results[-1].pose[:3, 3]) > 0.1
    assert results[-1].status in ("ok", "weak")


def test_result_fields(python_run):
    _, odometry, results, _ = python_run
    r = results[-1]
    assert r.pose.shape == (4, 4) and r.pose.dtype == np.float64
    np.testing.assert_allclose(r.pose[:3, :3] @ r.pose[:3, :3].T, np.eye(3), atol=1e-9)
    assert odometry.rig_model == "stereo3"
    assert r.rig_params.shape == r.rig_params_sigma.shape == (len(odometry.param_names),)
    assert np.all(np.isfinite(r.rig_params_sigma)) and np.all(r.rig_params_sigma > 0)
    assert r.residual_rms > 0
    assert results[0].is_keyframe and results[0].status == "initialising"
    # Every provisional frame is listed once, later, in time order (the odometry's contract).
    listed = [v.timestamp_ns for x in results for v in x.revised]
    held = [x.timestamp_ns for x in results if x.provisional]
    assert listed == held[:len(listed)] and len(held) - len(listed) <= 8
    for v in (v for x in results for v in x.revised):
        assert v.pose.shape == (4, 4) and v.rig_params.shape == r.rig_params.shape


def test_keyframe_callback_gets_depth(python_run):
    dataset, odometry, results, keyframes = python_run
    assert len(keyframes) == odometry.keyframe_count >= 1
    rig = odometry.rig
    for k in keyframes:
        assert k.pose.shape == (4, 4)
        assert k.rig_params.shape == results[0].rig_params.shape
        assert len(k.inverse_depth) == len(k.variance) == len(k.images) == rig.num_cameras
        for cam, depth, variance in zip(rig.cameras, k.inverse_depth, k.variance):
            assert depth.shape == variance.shape == (cam.height, cam.width)
            assert depth.dtype == variance.dtype == np.float32
            valid = np.isfinite(depth)
            assert valid.mean() > 0.05  # static stereo gives depth on the textured scene
            assert np.all(depth[valid] > 0)
    assert keyframes[0].frame_index == 0


def test_options_are_applied(synth):
    seq, _ = synth
    rig = flexvo.load_rig(seq / "rig.yaml")
    odometry = flexvo.Odometry(rig, {"pairs": "L2L", "rig_model": "rigid", "keyframe.max_frames": 7,
                                     "calibrate_first_frame": False, "pan_lambda": 0.25})
    used = odometry.options.splitlines()
    for line in ('pairs: "L2L"', 'rig_model: "rigid"', "keyframe.max_frames: 7",
                 "calibrate_first_frame: false", "pan_lambda: 0.25"):
        assert line in used
    assert odometry.rig_model == "rigid" and odometry.param_names == []


def test_option_errors(synth):
    seq, _ = synth
    rig = flexvo.load_rig(seq / "rig.yaml")
    with pytest.raises(flexvo.Error, match=r"^options: unknown option 'no_such'$"):
        flexvo.Odometry(rig, {"no_such": 1})
    with pytest.raises(RuntimeError, match=r"^options: pyramid_levels: expected an integer, "
                                           r"found 'x'$"):
        flexvo.Odometry(rig, {"pyramid_levels": "x"})
    with pytest.raises(ValueError, match=r"^options: expected option names \(strings\) as keys, "
                                         r"found 3$"):
        flexvo.Odometry(rig, {3: 1})


def test_bad_images_raise_value_error(synth):
    seq, _ = synth
    dataset = flexvo.open_dataset(seq)
    failing = []

    def on_keyframe(_):
        failing.append(1)
        raise KeyError("from the callback")

    odometry = flexvo.Odometry(dataset.rig, on_keyframe=on_keyframe)
    left, right = dataset.frame(0)
    cases = [
        ([left], "frame 0: 1 image(s) for a rig of 2 camera(s)"),
        ([left.astype(np.float32), right],
         "camera 0: expected an 8-bit grey image (numpy uint8), found dtype float32"),
        ([left, np.stack([right, right], axis=2)],
         "camera 1: expected a 2-D array (height x width), found 3 dimension(s)"),
        ([left[:, :300], right], "camera 0: image is 300x94, expected 310x94 as in the calibration"),
        ([np.asfortranarray(left), right],
         "camera 0: expected a C-contiguous array (numpy.ascontiguousarray(image))"),
        ([left.tolist(), right], "camera 0: expected a numpy array, found list"),
    ]
    for images, message in cases:
        with pytest.raises(ValueError) as info:
            odometry.track(1.0, images)
        assert str(info.value) == message
    with pytest.raises(ValueError, match=r"^frame 0: timestamp must be a finite number of seconds$"):
        odometry.track(math.nan, [left, right])
    # The checks left the odometry untouched: a good frame still tracks as the first.
    assert odometry.track(1.0, [left, right]).status == "initialising"
    with pytest.raises(flexvo.Error, match=r"^frame 1: timestamp 1000000000 ns is not after the "
                                           r"previous frame's 1000000000 ns"):
        odometry.track(1.0, [left, right])
    # An exception raised by the callback comes out of the call that delivered the keyframe.
    with pytest.raises(KeyError, match="from the callback"):
        odometry.finish()
    assert failing == [1]


def test_evaluate_known_trajectories():
    gt = []
    for i in range(20):
        T = np.eye(4)
        T[:3, 3] = [0.0, 0.0, 0.5 * i]
        gt.append(T)
    same = flexvo.evaluate(gt, gt, [0.1 * i for i in range(20)])
    assert same["frames"] == 20
    assert same["path_length_m"] == pytest.approx(9.5)
    assert same["ate_rmse_m"] == pytest.approx(0, abs=1e-12)
    assert same["drift_percent"] == pytest.approx(0, abs=1e-12)
    # The estimate ends 0.19 m short: end-point drift 2% of the 9.5 m path.
    short = []
    for i, T in enumerate(gt):
        E = T.copy()
        E[2, 3] *= 0.98
        short.append(E)
    assert flexvo.eval.evaluate(gt, short)["drift_percent"] == pytest.approx(2.0, rel=1e-9)
    with pytest.raises(flexvo.Error, match=r"^est_poses: 19 poses, but gt_poses has 20 "):
        flexvo.evaluate(gt, short[:19])


@pytest.mark.skipif(not KITTI06.is_dir(), reason=f"{KITTI06} not present")
def test_kitti06_sample_drift():
    dataset = flexvo.open_dataset(KITTI06)
    assert dataset.format == "kitti" and dataset.has_gt_poses and len(dataset) == 51
    assert dataset.rig.num_cameras == 2
    # Five frames keep the test short on two cores (about 2 s a frame with validation); the
    # README example runs all 51.
    frames = range(5)
    odometry = flexvo.Odometry(dataset.rig)
    world_from_start = dataset.gt_pose(0)
    results = [odometry.track(dataset.timestamp(i), dataset.frame(i)) for i in frames]
    est = [world_from_start @ pose for pose in final_poses(results)]
    gt = [dataset.gt_pose(i) for i in frames]
    ev = flexvo.evaluate(gt, est, [dataset.timestamp(i) for i in frames])
    assert ev["frames"] == 5
    assert ev["path_length_m"] > 4  # KITTI 06 drives about 1.2 m a frame here
    # Measured: 1.4 % drift, 0.021 m ATE; the bounds leave room for other devices.
    assert math.isfinite(ev["drift_percent"]) and ev["drift_percent"] < 5
    assert ev["ate_rmse_m"] < 0.1


def test_index_errors(synth):
    seq, _ = synth
    dataset = flexvo.open_dataset(seq)
    with pytest.raises(IndexError, match=r"^frame 6: out of range \(the dataset has 6 frames\)$"):
        dataset.frame(6)
    with pytest.raises(flexvo.Error, match="dataset folder not found"):
        flexvo.open_dataset(seq / "missing")


def test_no_validation_messages():
    """Runs last: with FLEXVO_VALIDATION=1 every Vulkan call above was checked."""
    info = flexvo.context_info()
    if os.environ.get("FLEXVO_VALIDATION", "0") != "0":
        assert info["validation"]
    assert info["validation_message_count"] == 0, info["validation_messages"]
