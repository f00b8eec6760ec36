"""Calibration sessions: files, headers, reproducibility, and the measurements they are recorded for."""

from __future__ import annotations

import json
from dataclasses import replace

import cv2
import numpy as np
import pytest
from _stereo_calibration import calibrate_rig, triangulate

from pyrosynth.scenes.ground_truth import read_ground_truth
from pyrosynth.scenes.resources import shipped_path
from pyrosynth.scenes.targets import Checkerboard
from pyrosynth.sim.cameras.pinhole import PinholeCamera
from pyrosynth.sim.cameras.stereo import rig_cameras
from pyrosynth.sim.io.exr import read_exr
from pyrosynth.sim.mitsuba.scene import load_scene
from pyrosynth.sim.physics.spectral import load_band_set
from pyrosynth.sim.sensor.presets import sensor_preset
from pyrosynth.validation.sessions.board_poses import random_board_poses
from pyrosynth.validation.sessions.recipes import (
    Session,
    Shot,
    blackbody_session,
    checkerboard_scene,
    checkerboard_session,
    dark_session,
    flat_blackbody_scene,
    intensity_series_session,
    record_session,
    speckle_session,
)

PRESETS = shipped_path("pyrosynth.scenes", "presets")


def camera(**sensor):
    return PinholeCamera(
        name="nir",
        bands=load_band_set("ingaas"),
        resolution=(40, 32),
        fov_deg=20.0,
        position=(0.0, -0.5, 0.0),
        look_at=(0.0, 0.0, 0.0),
        sensor=sensor_preset("ingaas_xeva_like", **sensor),
        ground_truth=False,
    )


def frames_of(out, index, shot):
    return np.stack([read_exr(out / f["file"])[0]["NIR"] for f in index["frames"] if f["shot"] == shot]).astype(float)


def test_dark_session_frames_files_and_reproducibility(tmp_path):
    scene = flat_blackbody_scene((camera(),), spp=1)
    times = (1e-3, 1e-2, 3e-2)
    index_path = record_session(dark_session(scene, times, frames=3), tmp_path / "d")
    index = json.loads(index_path.read_text())
    assert len(index["frames"]) == 9 and {f["integration_time_s"] for f in index["frames"]} == set(times)
    out = tmp_path / "d"
    assert not (out / "nir" / index["frames"][0]["shot"] / "radiance.exr").exists()  # nothing rendered
    manifest = json.loads((out / "manifest.json").read_text())
    assert "session.json" in manifest["files"] and "nir/sensor_truth.exr" in manifest["files"]
    s = scene.cameras[0].sensor
    truth = read_exr(out / "nir" / "sensor_truth.exr")[0]
    good = truth["defect"] == 0
    means = [frames_of(out, index, sh["label"]).mean(axis=0)[good].mean() for sh in index["shots"]]
    slope = np.polyfit(times, means, 1)[0]
    # dark signal K μ_D t; temporal noise averages to < 0.2 DN over the frames (1e3 good pixels × 3)
    assert slope == pytest.approx(s.gain * truth["dark_current"][good].mean(), rel=0.02)
    hdr = read_exr(out / index["frames"][4]["file"])[1]
    assert hdr["integration_time_s"] == 1e-2 and hdr["frame"] == 1 and hdr["shot"]["dark"] is True
    record_session(dark_session(scene, times, frames=3), tmp_path / "d2")
    for f in index["frames"]:
        np.testing.assert_array_equal(
            read_exr(out / f["file"])[0]["NIR"], read_exr(tmp_path / "d2" / f["file"])[0]["NIR"]
        )


def test_blackbody_session_levels_reach_the_requested_mean_dn(tmp_path):
    scene = flat_blackbody_scene((camera(),), spp=1)
    setpoints = (633.15, 773.15)
    levels = (0.25, 0.75)
    session = blackbody_session(scene, setpoints, levels=levels, frames=2)
    index = json.loads(record_session(session, tmp_path / "bb").read_text())
    s = scene.cameras[0].sensor
    out = tmp_path / "bb"
    for shot in index["shots"]:
        img = frames_of(out, index, shot["label"])
        good = read_exr(out / "nir" / "sensor_truth.exr")[0]["defect"] == 0
        level = (img.mean(axis=0)[good].mean() - s.offset) / (s.adc_max - s.offset)
        target = levels[index["shots"].index(shot) % 2]
        # striping averages over columns to ≈ 0 (±0.3 %), PRNU mean 1 ± 0.2 %: 1 % tolerance
        assert level == pytest.approx(target, abs=0.01), shot["label"]
        rad = read_exr(out / "nir" / shot["label"] / "radiance.exr")[1]
        assert rad["shot"]["plate_temperatures_K"]["blackbody"] in setpoints
    # one rendering per set-point, whatever the number of integration times
    assert len({f["plate_temperatures_K"]["blackbody"] for f in index["frames"]}) == 2


def test_intensity_series_finds_the_defects_by_variance(tmp_path):
    cam = camera(dead_pixel_fraction=0.02, stuck_pixel_fraction=0.01)
    scene = flat_blackbody_scene((cam,), spp=1)
    temps = tuple(np.linspace(560.0, 640.0, 6))
    index = json.loads(
        record_session(intensity_series_session(scene, temps, 2e-5, frames_per_level=2), tmp_path / "s").read_text()
    )
    out = tmp_path / "s"
    stack = np.stack([read_exr(out / f["file"])[0]["NIR"] for f in index["frames"]]).astype(float)
    frozen = stack.var(axis=0) == 0
    truth = read_exr(out / "nir" / "sensor_truth.exr")[0]["defect"]
    np.testing.assert_array_equal(frozen, truth != 0)
    assert frozen.sum() == round(0.02 * 40 * 32) + round(0.01 * 40 * 32)


def test_session_validation():
    scene = flat_blackbody_scene((camera(),), spp=1)
    with pytest.raises(ValueError, match="no plate"):
        Session(
            name="x",
            scene=scene,
            shots=(Shot(label="a", integration_time=1e-3, plate_temperatures=(("nope", 500.0),)),),
        )
    with pytest.raises(ValueError, match="has no sensor"):
        Session(
            name="x",
            scene=replace(scene, cameras=(replace(scene.cameras[0], sensor=None),)),
            shots=(Shot(label="a", integration_time=1e-3),),
        )
    with pytest.raises(ValueError, match="integration_time must be within"):
        Shot(label="a", integration_time=20.0)
    board = Checkerboard(name="board", center=(0.0, 0.0, 0.0), square_size=0.01)
    with pytest.raises(ValueError, match="replaces no target of that name"):
        Session(name="x", scene=scene, shots=(Shot(label="a", integration_time=1e-3, targets=(board,)),))
    with pytest.raises(ValueError, match=r"no light\(s\) \['lamp'\] to switch off"):
        Session(name="x", scene=scene, shots=(Shot(label="a", integration_time=1e-3, lights_off=("lamp",)),))
    with pytest.raises(ValueError, match="must hold one checkerboard"):
        checkerboard_session(scene, 2)
    cb = checkerboard_scene(rig_cameras(RIG, "rig 'nir'"))
    off = replace(cb.world.targets[0], center=(0.4, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"\['nir_left', 'nir_right'\] do not see the whole board in pose 0"):
        checkerboard_session(cb, (off,))
    with pytest.raises(ValueError, match="must hold one projector"):
        speckle_session(scene)


# ------------------------------------------------------------------ geometric sessions: checkerboard, speckle

RIG = {"name": "nir", "preset": "stereo_nir_lab", "position": [-0.075, -0.55, 0.0], "look_at": [0.0, 0.0, 0.0]}


def read_yml(path, keys):
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        return {k: fs.getNode(k).mat() for k in keys}
    finally:
        fs.release()


def record_stereo_checkerboard(out, poses, spp, frames=1):
    left, right = rig_cameras(RIG, "rig 'nir'")
    scene = checkerboard_scene((left, right), spp=spp, seed=3)
    return scene, record_session(checkerboard_session(scene, poses, frames=frames, rng=0), out).parent


def check_stereo_calibration(out, n_poses):
    """Calibrate the rig from the session as a lab would (``_stereo_calibration``) and compare with the truth.

    Tolerances (the measured values are in the tests that call this):

    * corners vs their true image positions: RMS < 0.25 px.  The corners are recon's
      (:func:`pyrosynth.recon.stereo_calibration.detect_board_corners`): cornerSubPix on ~9 px squares
      leaves a bias of ~0.09 px on exact renders, the saddle-point fit after it ~0.04 px
      (tests/recon/test_stereo_calibration.py); Monte Carlo noise of the box-filtered edge pixels
      adds some at 16 spp (an edge pixel's coverage is estimated from 16 samples); sensor noise little
      (SNR ≈ 100 on the white squares).  Measured 0.075 px (10 poses, 16 spp), 0.062 px (20, 64 spp).
    * reprojection RMS of calibrateCamera and stereoCalibrate < 0.3 px: the corner noise above.
    * fx, fy within 1 % (the issue's figure), and fx, fy, cx, cy, k1, k2 within 4 σ of OpenCV's own
      standard deviations (calibrateCameraExtended): unbiased corners leave the truth within a few σ.
      (A pixel-convention slip of 0.5 px would fail the corner check above — σ_cx ≈ 1.5 px would hide
      it here; a distortion of the wrong sign or size fails this one and the next.)
    * the calibrated model of every view (K, D, rvec, tvec) reprojects onto the *true* corner image
      positions with RMS < 0.05 px: the corner noise averaged over ~2000 observations of ~70 parameters
      (0.15 px × √(70/2200) ≈ 0.03 px).  This is the distortion check: k1, k2 and K trade off, the image
      geometry they describe over the observed field does not.
    * baseline within 1 % (the issue's figure); rotation right ← left within 3σ_R, σ_R the view-direction
      uncertainty that the two principal points' σ (OpenCV's) imply, √(Σ σ_c²)/f [rad] (≈ 0.27° for 10
      views at 16 spp, 0.12° for 20 at 64 spp): with the intrinsics fixed, an error in cx or cy is an error
      in where the camera looks, and stereoCalibrate absorbs it into R.
    """
    cal = calibrate_rig(out, "nir_left", "nir_right")
    shots = json.loads((out / "ground_truth" / "shots.json").read_text())["shots"]
    obj = cal["object_points"]
    figures = {}
    for cam in ("nir_left", "nir_right"):
        c = cal["cameras"][cam]
        assert len(c["views"]) >= 0.8 * n_poses, (cam, c["views"])  # a lab drops views the detector misses
        truth = {v: np.array(shots[v]["corner_image_points_px"][cam]["board"]) for v in c["views"]}
        d = np.concatenate(
            [np.linalg.norm(cal["corners"][cam][v].reshape(-1, 2) - truth[v], axis=1) for v in c["views"]]
        )
        gt = read_yml(
            out / "ground_truth" / "cameras" / cam / "calibration.yml", ["camera_matrix", "distortion_coefficients"]
        )
        K0, D0 = gt["camera_matrix"], gt["distortion_coefficients"].ravel()
        K, D = c["K"], c["D"]
        est = np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2], D[0], D[1]])
        true = np.array([K0[0, 0], K0[1, 1], K0[0, 2], K0[1, 2], D0[0], D0[1]])
        sigma = c["std"][:6]
        model = np.concatenate(
            [
                np.linalg.norm(cv2.projectPoints(obj, r, t, K, D)[0].reshape(-1, 2) - truth[v], axis=1)
                for v, r, t in zip(c["views"], c["rvecs"], c["tvecs"])
            ]
        )
        f = figures[cam] = {
            "views": len(c["views"]),
            "corner_rms_px": float(np.sqrt(np.mean(d**2))),
            "reprojection_rms_px": c["rms"],
            "model_vs_truth_rms_px": float(np.sqrt(np.mean(model**2))),
            "f_rel_err": (est[:2] / true[:2] - 1).tolist(),
            "err_over_sigma": ((est - true) / sigma).tolist(),
        }
        assert f["corner_rms_px"] < 0.25, f
        assert f["reprojection_rms_px"] < 0.3, f
        assert np.all(np.abs(f["f_rel_err"]) < 0.01), f
        assert np.all(np.abs(f["err_over_sigma"]) < 4.0), f
        assert f["model_vs_truth_rms_px"] < 0.05, f
    st = cal["stereo"]
    gt = read_yml(out / "ground_truth" / "cameras" / "nir_left" / "stereo.yml", ["R", "T"])
    R0, T0 = gt["R"], gt["T"].ravel()
    sigma_pp = [cal["cameras"][c]["std"][k] for c in ("nir_left", "nir_right") for k in (2, 3)]  # cx, cy [px]
    sigma_R = float(np.linalg.norm(sigma_pp) / cal["cameras"]["nir_left"]["K"][0, 0])  # [rad]
    f = figures["stereo"] = {
        "views": len(st["views"]),
        "rms_px": st["rms"],
        "baseline_rel_err": float(np.linalg.norm(st["T"]) / np.linalg.norm(T0) - 1),
        "rotation_err_deg": float(np.degrees(np.linalg.norm(cv2.Rodrigues(st["R"] @ R0.T)[0]))),
        "rotation_tol_deg": float(np.degrees(3 * sigma_R)),
    }
    assert f["views"] >= 0.6 * n_poses and f["rms_px"] < 0.3, f
    assert abs(f["baseline_rel_err"]) < 0.01 and f["rotation_err_deg"] < min(1.0, f["rotation_tol_deg"]), f
    return cal, figures


def test_checkerboard_session_records_poses_for_the_lab_only_as_labels(tmp_path):
    scene, out = record_stereo_checkerboard(tmp_path / "cb", 3, spp=1)
    index = json.loads((out / "session.json").read_text())
    assert [s["label"] for s in index["shots"]] == ["pose_000", "pose_001", "pose_002"]
    assert index["checkerboards"] == [
        {
            "name": "board",
            "type": "checkerboard",
            "inner_corners_cols_rows": [22, 10],
            "square_size_m": 0.009,
            "corner_order": "row by row from the top-left inner corner",
        }
    ]
    assert [c["rig"]["role"] for c in index["cameras"]] == ["left", "right"]
    lab_text = (out / "session.json").read_text() + json.dumps(read_exr(out / index["frames"][0]["file"])[1])
    for secret in ("corners_world_m", "center_m", "normal", "camera_matrix", "distortion", "rotation", "translation"):
        assert secret not in lab_text  # poses and calibration are what the lab must find, not read
    # the ground truth: every pose rendered once, the board where random_board_poses put it, its corners'
    # world positions and their image positions in both cameras
    truth = json.loads((out / "ground_truth" / "shots.json").read_text())["shots"]
    boards = random_board_poses(scene.world.targets[0], scene.cameras, 3, rng=0)
    for k, board in enumerate(boards):
        t = truth[f"pose_{k:03d}"]
        assert t["state"] == f"state_{k:03d}"
        np.testing.assert_array_equal(t["targets"][0]["corners_world_m"], board.corner_positions())
        np.testing.assert_array_equal(
            read_ground_truth(out / "ground_truth" / t["state"])["corners"]["board"], board.corner_positions()
        )
        for cam in scene.cameras:
            np.testing.assert_allclose(
                t["corner_image_points_px"][cam.name]["board"], cam.project(board.corner_positions()), rtol=0, atol=1e-9
            )
            assert (out / "ground_truth" / t["state"] / cam.name / "ground_truth.exr").exists()
    for cam in scene.cameras:
        K = read_yml(out / "ground_truth" / "cameras" / cam.name / "calibration.yml", ["camera_matrix"])
        np.testing.assert_array_equal(K["camera_matrix"], cam.camera_matrix)
    assert (out / "ground_truth" / "cameras" / "nir_right" / "stereo.yml").exists()
    manifest = json.loads((out / "manifest.json").read_text())
    assert "ground_truth/shots.json" in manifest["files"] and manifest["scene"]["cameras"][0]["name"] == "nir_left"


def test_checkerboard_session_calibrates_the_stereo_rig(tmp_path):
    """10 poses at 16 spp, one frame each: OpenCV recovers the rig's written calibration.

    Measured (scene seed 3, poses rng 0; saddle-point corners): corners 0.075 px RMS from the truth;
    calibrateCamera RMS 0.071 px; fx, fy within 0.05 %, fx fy cx cy k1 k2 within 1.4 σ; model vs truth
    0.024 px; stereo RMS 0.072 px, baseline −0.04 %, rotation 0.10° (tolerance 3σ_R = 0.39°).  (With
    cornerSubPix alone: corners 0.15 px, baseline +0.26 %, rotation 0.28°.)
    """
    _, out = record_stereo_checkerboard(tmp_path / "cb", 10, spp=16)
    check_stereo_calibration(out, 10)


@pytest.mark.slow
def test_checkerboard_session_calibrates_the_stereo_rig_and_triangulates_the_board(tmp_path):
    """20 poses at 64 spp, two frames each, and the end use: the board's shape and tilt from the triangulated
    corners.

    Measured (saddle-point corners): corners 0.062 px RMS; calibrateCamera RMS 0.057 px; fx, fy within
    0.05 %, fx fy cx cy k1 k2 within 1.4 σ; model vs truth 0.025 px; baseline −0.05 %, rotation 0.025°
    (tolerance 0.20°); triangulated corners 0.44 mm RMS from the truth, board normals within 0.08°
    (cornerSubPix alone: 1.0 mm and 0.14°; other pose draws then 2–4 mm, 0.4–0.6°).  Tolerances as in :func:`check_stereo_calibration`, and for the 3D check: corners within
    1 % of the 0.55 m distance RMS and normals within 1°.  Depth is the weak direction: δZ = Z² δd / (f b)
    ≈ 3.8 mm per pixel of disparity error at 0.55 m, and a convergence error of 0.05° is ≈ 0.5 px of disparity.
    """
    _, out = record_stereo_checkerboard(tmp_path / "cb", 20, spp=64, frames=2)
    cal, _ = check_stereo_calibration(out, 20)
    shots = json.loads((out / "ground_truth" / "shots.json").read_text())["shots"]
    gt = read_yml(out / "ground_truth" / "cameras" / "nir_left" / "calibration.yml", ["R", "t"])
    R, t = gt["R"], gt["t"].ravel()

    def normal(P):
        return np.linalg.svd(P - P.mean(axis=0))[2][2]

    errors, angles = [], []
    for view in cal["stereo"]["views"]:
        X = triangulate(cal, "nir_left", "nir_right", view)
        X0 = np.array(shots[view]["targets"][0]["corners_world_m"]) @ R.T + t  # true corners, left camera frame
        errors.append(np.linalg.norm(X - X0, axis=1))
        angles.append(np.degrees(np.arccos(min(1.0, abs(float(normal(X) @ normal(X0)))))))
    rms = float(np.sqrt(np.mean(np.concatenate(errors) ** 2)))
    assert rms < 0.01 * 0.55 and max(angles) < 1.0, (rms, max(angles))


def test_speckle_session_projector_on_off_and_the_truth_for_stereo_matching(tmp_path):
    """speckle_plates (half resolution): the speckle is in both views where the ground truth says the same
    surface point is, and it is gone with the projector off."""
    scene = load_scene(PRESETS / "speckle_plates.toml").with_overrides(spp=4, resolution_scale=0.5)
    out = record_session(speckle_session(scene, frames=2), tmp_path / "sp").parent
    index = json.loads((out / "session.json").read_text())
    assert [(s["label"], s["lights_off"]) for s in index["shots"]] == [
        ("projector_on", []),
        ("projector_off", ["speckle_projector"]),
    ]
    left, right = scene.cameras
    img = {
        (c.name, s): frames_of(out, {"frames": [f for f in index["frames"] if f["camera"] == c.name]}, s).mean(axis=0)
        for c in (left, right)
        for s in ("projector_on", "projector_off")
    }
    states = json.loads((out / "ground_truth" / "shots.json").read_text())["shots"]
    truth = read_exr(out / "ground_truth" / states["projector_on"]["state"] / left.name / "ground_truth.exr")[0]
    on_plane = truth["object_id"] > 0
    # projector off: the room-temperature planes send nothing measurable; what is left is the dark signal
    s = left.sensor
    dark = s.offset + s.gain * s.dark_current * s.integration_time
    off = img[(left.name, "projector_off")][on_plane]
    # median over ~10k plate pixels: temporal noise (16 DN rms per pixel) and striping average out to < 1 DN;
    # the skewed Gamma DSNU puts the median ~0.6 DN below the mean (measured -0.5 DN)
    assert abs(np.median(off) - dark) < 5
    # projector on: the left image, and the right image sampled where the ground-truth 3D point of each
    # left pixel projects, are the same speckle (Lambertian paper: same radiance from both sides)
    sig_l = img[(left.name, "projector_on")] - img[(left.name, "projector_off")]
    sig_r = img[(right.name, "projector_on")] - img[(right.name, "projector_off")]
    rows, cols = np.nonzero(on_plane)
    X = np.stack([truth[f"point_{a}"][rows, cols] for a in "xyz"], axis=1)
    uv = right.project(X).astype(np.float32)
    inside = np.all((uv > 2) & (uv < np.array(right.resolution) - 3), axis=1)
    assert inside.mean() > 0.8

    def sample(dx):
        m = uv[inside] + np.float32([dx, 0.0])
        return cv2.remap(sig_r.astype(np.float32), m[:, 0:1], m[:, 1:2], cv2.INTER_LINEAR)[:, 0]

    a = sig_l[rows[inside], cols[inside]]
    match = np.corrcoef(a, sample(0.0))[0, 1]
    wrong = np.corrcoef(a, sample(6.0))[0, 1]  # ~3.5 speckle features off (3 mask px ≈ 1.7 px at 160 x 128)
    # the pixel footprints differ (other distance and angle, distortion), so not 1: measured 0.93 (0.98 at
    # full resolution); six pixels off the correspondence the speckle is uncorrelated (measured -0.02)
    assert match > 0.85 and abs(wrong) < 0.3, (match, wrong)
    assert sig_l[on_plane].mean() > 50 * s.gain * s.read_noise  # the speckle far above the noise (measured 2900 DN)
