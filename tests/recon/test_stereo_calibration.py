"""Stereo calibration: corners on exactly rendered boards, the fit on exactly projected corners, the YAML file."""

from __future__ import annotations

from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from _stereo_scene import lab_rig, render_board

from pyrosynth.recon.stereo_calibration import (
    STEREO_YAML_KEYS,
    StereoCalibration,
    board_object_points,
    calibrate_stereo_Zhang2000,
    detect_board_corners,
    read_stereo_calibration,
    write_stereo_calibration,
)

BOARD = (22, 10)
SQUARE = 0.009


def _poses(n: int, rng: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Board poses in the left camera: about 0.5 m away, tilted up to ~30°, both cameras see the whole board."""
    gen = np.random.default_rng(rng)
    rig = lab_rig()
    obj = board_object_points(BOARD, SQUARE).astype(float)
    out = []
    while len(out) < n:
        rv = gen.uniform(-0.5, 0.5, 3) * np.array([1.0, 1.0, 0.4])
        R, _ = cv2.Rodrigues(rv)
        centre = obj.mean(axis=0)
        tv = np.array([gen.uniform(0.0, 0.06), gen.uniform(-0.02, 0.02), gen.uniform(0.45, 0.55)]) - R @ centre
        ok = True
        for K, D, Rc, Tc in ((rig.K1, rig.D1, np.eye(3), np.zeros(3)), (rig.K2, rig.D2, rig.R, rig.T)):
            rvc, _ = cv2.Rodrigues(Rc @ R)
            uv, _ = cv2.projectPoints(obj, rvc, Rc @ tv + Tc, K, D)
            uv = uv.reshape(-1, 2)
            ok &= bool(np.all((uv > 12) & (uv < np.array(rig.image_size) - 12)))
        if ok:
            out.append((rv, tv))
    return out


def _project(rig: StereoCalibration, poses, side: str) -> dict[str, np.ndarray]:
    obj = board_object_points(BOARD, SQUARE).astype(float)
    out = {}
    for k, (rv, tv) in enumerate(poses):
        R, _ = cv2.Rodrigues(rv)
        if side == "left":
            uv, _ = cv2.projectPoints(obj, rv, tv, rig.K1, rig.D1)
        else:
            uv, _ = cv2.projectPoints(obj, cv2.Rodrigues(rig.R @ R)[0], rig.R @ tv + rig.T, rig.K2, rig.D2)
        out[f"pose_{k:03d}"] = uv.astype(np.float32).reshape(-1, 1, 2)
    return out


def test_board_object_points_run_row_by_row_from_the_top_left():
    obj = board_object_points((3, 2), 0.01)
    np.testing.assert_allclose(
        obj, [[0, 0, 0], [0.01, 0, 0], [0.02, 0, 0], [0, 0.01, 0], [0.01, 0.01, 0], [0.02, 0.01, 0]], atol=1e-9
    )  # float32 storage
    with pytest.raises(ValueError, match="millimetres passed"):
        board_object_points((3, 2), 9.0)
    with pytest.raises(ValueError, match="inner_corners"):
        board_object_points((1, 2), 0.01)


def test_calibration_on_exactly_projected_corners_recovers_the_rig():
    """Corners projected with cv2.projectPoints through the preset's rig (k3 = 0, as the fit assumes): the fit
    returns the rig to the precision of float32 corners (~1e-5 px) — the reprojection RMS is ~0."""
    rig = lab_rig()
    poses = _poses(12)
    left, right = _project(rig, poses, "left"), _project(rig, poses, "right")
    cal = calibrate_stereo_Zhang2000(left, right, board_object_points(BOARD, SQUARE), rig.image_size)
    assert cal.rms_px < 1e-3 and cal.details["left"]["rms_px"] < 1e-3
    # float32 corners (~1e-5 px) over 12 views: intrinsics to ~1e-3 px, distortion to ~1e-5, R and T to ~1e-6
    np.testing.assert_allclose(cal.K1, rig.K1, atol=5e-3)
    np.testing.assert_allclose(cal.K2, rig.K2, atol=5e-3)
    np.testing.assert_allclose(cal.D1, rig.D1, atol=5e-5)
    np.testing.assert_allclose(cal.D2, rig.D2, atol=5e-5)
    np.testing.assert_allclose(cal.R, rig.R, atol=1e-6)
    np.testing.assert_allclose(cal.T, rig.T, atol=1e-6)
    assert abs(cal.baseline_m / rig.baseline_m - 1) < 1e-5
    assert cal.details["stereo_views"] == tuple(sorted(left))
    joint = calibrate_stereo_Zhang2000(
        left, right, board_object_points(BOARD, SQUARE), rig.image_size, refine_intrinsics=True
    )
    np.testing.assert_allclose(joint.T, rig.T, atol=1e-6)


def test_calibration_refuses_too_few_views_and_wrong_corner_counts():
    rig = lab_rig()
    poses = _poses(4, rng=1)
    left, right = _project(rig, poses, "left"), _project(rig, poses, "right")
    obj = board_object_points(BOARD, SQUARE)
    only_two = {k: left[k] for k in ("pose_000", "pose_001")}
    with pytest.raises(ValueError, match="found in 2 view.s. of the left camera"):
        calibrate_stereo_Zhang2000(only_two, right, obj, rig.image_size)
    disjoint = {k: right[k] for k in ("pose_002", "pose_003")} | {"other": right["pose_001"]}
    with pytest.raises(ValueError, match="both cameras found the board in only 0 view"):
        calibrate_stereo_Zhang2000(
            {k: left[k] for k in ("pose_000", "pose_001")} | {"x": left["pose_002"]},
            {"a": disjoint["pose_002"], "b": disjoint["pose_003"], "c": disjoint["other"]},
            obj,
            rig.image_size,
        )
    with pytest.raises(ValueError, match="corners; the board has 220"):
        calibrate_stereo_Zhang2000({"p": left["pose_000"][:10]}, right, obj, rig.image_size)


def _noisy_corners(rig: StereoCalibration, n: int, *, poses_rng: int, noise_seed: int) -> tuple[dict, dict]:
    """Both cameras' exactly projected corners of ``n`` poses plus 0.05 px of independent noise per coordinate."""
    poses = _poses(n, rng=poses_rng)
    gen = np.random.default_rng(noise_seed)
    left, right = (
        {k: v + gen.normal(0, 0.05, v.shape).astype(np.float32) for k, v in _project(rig, poses, side).items()}
        for side in ("left", "right")
    )
    return left, right


def test_a_view_with_a_mislinked_corner_is_left_out_and_the_camera_refitted():
    """Corners projected exactly plus 0.05 px of independent noise per coordinate (the detector's ~0.046 px), 20
    poses; one right-camera view has one corner 3 px off, the smallest of findChessboardCorners' mis-links on the
    rendered sessions (3–8 px): ~40x the fit's RMS, where a good view's worst corner stays within ~3x (a Rayleigh
    distance's maximum over 4400 corners).  The fit leaves that view out of the right camera and of the pair and
    gives what the same corners without that view give; the noise alone leaves out nothing."""
    rig = lab_rig()
    left, right = _noisy_corners(rig, 20, poses_rng=2, noise_seed=5)
    obj = board_object_points(BOARD, SQUARE)
    clean = calibrate_stereo_Zhang2000(left, right, obj, rig.image_size)
    assert clean.details["left"]["rejected"] == {} and clean.details["right"]["rejected"] == {}
    assert len(clean.details["stereo_views"]) == 20
    rms = clean.details["right"]["rms_px"]
    assert 0.06 < rms < 0.08  # 0.05 √2
    assert max(clean.details["right"]["worst_corner_px"].values()) < 4.0 * rms
    bad = dict(right)
    bad["pose_007"] = right["pose_007"].copy()
    bad["pose_007"][57, 0] += np.float32([3.0, 0.0])
    cal = calibrate_stereo_Zhang2000(left, bad, obj, rig.image_size)
    rejected = cal.details["right"]["rejected"]
    assert list(rejected) == ["pose_007"] and rejected["pose_007"]["worst_corner_px"] > 30.0 * rms
    assert rejected["pose_007"]["fit_rms_px"] > rms  # the fit that left it out still held the mis-link
    assert "pose_007" not in cal.details["right"]["views"] and "pose_007" not in cal.details["stereo_views"]
    assert "pose_007" in cal.details["left"]["views"] and cal.details["left"]["rejected"] == {}
    without = calibrate_stereo_Zhang2000(left, {k: v for k, v in right.items() if k != "pose_007"}, obj, rig.image_size)
    for name in ("K1", "D1", "K2", "D2", "R", "T"):
        np.testing.assert_allclose(
            getattr(cal, name), getattr(without, name), rtol=1e-6, atol=1e-7
        )  # LM's stopping point varies by ~1e-6 px from run to run
    kept = calibrate_stereo_Zhang2000(left, bad, obj, rig.image_size, max_corner_error_ratio=None)
    assert "pose_007" in kept.details["stereo_views"] and kept.details["right"]["rejected"] == {}
    as_inf = calibrate_stereo_Zhang2000(left, bad, obj, rig.image_size, max_corner_error_ratio=float("inf"))
    assert as_inf.details["stereo_views"] == kept.details["stereo_views"]
    assert np.abs(kept.K2[:2, 2] - without.K2[:2, 2]).max() > 0.1  # the kept mis-link moves the principal point
    for value in (1.0, 0.5, float("nan")):
        with pytest.raises(ValueError, match="max_corner_error_ratio must be a number > 1"):
            calibrate_stereo_Zhang2000(left, right, obj, rig.image_size, max_corner_error_ratio=value)
    for value in ("3", True):
        with pytest.raises(TypeError, match="max_corner_error_ratio must be a number > 1"):
            calibrate_stereo_Zhang2000(left, right, obj, rig.image_size, max_corner_error_ratio=value)
    np.testing.assert_allclose(
        calibrate_stereo_Zhang2000(left, bad, obj, rig.image_size, max_corner_error_ratio=np.float32(10)).K2,
        cal.K2,
        rtol=1e-6,
    )


def test_leaving_out_views_refuses_to_go_below_min_views():
    """Two of six right-camera views spoilt, min_views = 5: leaving them out would leave four."""
    rig = lab_rig()
    left, right = _noisy_corners(rig, 6, poses_rng=3, noise_seed=1)
    for n, k in enumerate(("pose_001", "pose_004")):
        right[k] = right[k].copy()
        right[k][11 + 90 * n, 0] += np.float32([0.0, 9.0])
    obj = board_object_points(BOARD, SQUARE)
    with pytest.raises(ValueError, match="2 of the right camera's 6 views hold a corner further than"):
        calibrate_stereo_Zhang2000(left, right, obj, rig.image_size, min_views=5)
    cal = calibrate_stereo_Zhang2000(left, right, obj, rig.image_size, min_views=3)
    assert sorted(cal.details["right"]["rejected"]) == ["pose_001", "pose_004"]
    # each camera keeps >= min_views but fewer in common: the message names the views left out
    left["pose_000"] = left["pose_000"].copy()
    left["pose_000"][40, 0] += np.float32([7.0, 0.0])
    with pytest.raises(
        ValueError, match=r"only 3 view\(s\) \(6 found by both, pose_000, pose_001, pose_004 left out for a corner"
    ):
        calibrate_stereo_Zhang2000(left, right, obj, rig.image_size, min_views=4)


@pytest.mark.parametrize(
    "rv, tv",
    [
        ((0.3, -0.2, 0.05), (-0.09, -0.04, 0.5)),
        ((-0.45, 0.3, 0.1), (-0.1, -0.05, 0.55)),
        ((0.0, 0.0, 0.0), (-0.1, -0.045, 0.5)),
    ],
)
def test_detected_corners_lie_where_the_board_projects(rv, tv):
    """An exactly rendered board (area-integrated pixels, the preset's distorted lens, ~9.6 px squares): the
    saddle-point corners are within 0.08 px RMS of cv2.projectPoints (measured 0.03-0.05 px), cornerSubPix's
    alone within 0.15 px (measured 0.08-0.10 px: its bias on squares this small), and in the board's order."""
    rig = lab_rig()
    img = render_board(rig.K1, rig.D1, rig.image_size, np.array(rv), np.array(tv), BOARD, SQUARE, supersample=8)
    uv, _ = cv2.projectPoints(
        board_object_points(BOARD, SQUARE).astype(float), np.array(rv), np.array(tv), rig.K1, rig.D1
    )
    uv = uv.reshape(-1, 2)
    for refine, tol in (("saddle", 0.08), ("cornerSubPix", 0.15)):
        c = detect_board_corners(1e4 * img, BOARD, refine=refine)
        assert c is not None and c.shape == (220, 1, 2)
        rms = float(np.sqrt(np.mean(np.sum((c.reshape(-1, 2) - uv) ** 2, axis=1))))
        assert rms < tol, (refine, rms)


def test_no_board_gives_none():
    assert detect_board_corners(np.random.default_rng(0).random((256, 320)), BOARD) is None
    assert detect_board_corners(np.ones((256, 320)), BOARD) is None
    with pytest.raises(ValueError, match="refine"):
        detect_board_corners(np.ones((256, 320)), BOARD, refine="harris")


def test_yaml_round_trip_and_the_simulators_keys(tmp_path):
    """Written with the simulator's stereo.yml keys, read back equal; and the simulator's own file reads."""
    rig = lab_rig()
    cal = StereoCalibration(
        K1=rig.K1, D1=rig.D1, K2=rig.K2, D2=rig.D2, R=rig.R, T=rig.T, image_size=rig.image_size, rms_px=0.07
    )
    path = write_stereo_calibration(tmp_path / "stereo.yml", cal)
    back = read_stereo_calibration(path)
    for k in ("K1", "D1", "K2", "D2", "R", "T"):
        np.testing.assert_array_equal(getattr(back, k), getattr(cal, k))
    assert back.image_size == (320, 256) and back.rms_px == 0.07
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    assert all(not fs.getNode(k).empty() for k in STEREO_YAML_KEYS)
    np.testing.assert_allclose(fs.getNode("F").mat(), cal.F)
    fs.release()
    # the simulator's file for the same rig (sim/cameras/stereo_calibration.py) has the same keys and values
    from pyrosynth.sim.cameras.stereo import rig_cameras
    from pyrosynth.sim.cameras.stereo_calibration import write_stereo_calibration as sim_write

    left, right = rig_cameras(
        {"name": "nir", "preset": "stereo_nir_lab", "position": [0, -0.5, 0], "look_at": [0, 0, 0]}, "rig"
    )
    (tmp_path / "sim").mkdir()
    sim_write(SimpleNamespace(folder=tmp_path / "sim", scene=SimpleNamespace(cameras=(left, right))), left)
    sim = read_stereo_calibration(tmp_path / "sim" / "stereo.yml")
    np.testing.assert_allclose(sim.K1, rig.K1)
    np.testing.assert_allclose(sim.R, rig.R, atol=1e-12)
    np.testing.assert_allclose(sim.T, rig.T, atol=1e-12)
    fs = cv2.FileStorage(str(tmp_path / "sim" / "stereo.yml"), cv2.FILE_STORAGE_READ)
    sim_keys = {k for k in fs.root().keys()}
    fs.release()
    assert set(STEREO_YAML_KEYS) <= sim_keys
    with pytest.raises(ValueError, match="not a stereo calibration"):
        (tmp_path / "x.yml").write_text("%YAML:1.0\n---\na: 1\n")
        read_stereo_calibration(tmp_path / "x.yml")
    with pytest.raises(FileNotFoundError):
        read_stereo_calibration(tmp_path / "missing.yml")


def test_calibration_record_checks_units():
    rig = lab_rig()
    with pytest.raises(ValueError, match="millimetres passed"):
        StereoCalibration(K1=rig.K1, D1=rig.D1, K2=rig.K2, D2=rig.D2, R=rig.R, T=rig.T * 1000, image_size=(320, 256))
    with pytest.raises(ValueError, match="rotation matrix"):
        StereoCalibration(K1=rig.K1, D1=rig.D1, K2=rig.K2, D2=rig.D2, R=2 * rig.R, T=rig.T, image_size=(320, 256))
