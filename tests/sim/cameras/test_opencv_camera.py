"""OpenCV camera, distortion and stereo rig against OpenCV itself (cv2.projectPoints, cv2.undistortPoints)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from pyrosynth.sim.cameras.distortion import check_invertible, distort_normalized, project_points, undistort_normalized
from pyrosynth.sim.cameras.stereo import RIG_PRESETS, convergent_extrinsics, rig_cameras
from pyrosynth.sim.cameras.stereo_calibration import stereo_extrinsics

RIG = {"name": "stereo", "preset": "stereo_nir_lab", "position": [-0.075, -0.55, 0.0], "look_at": [0.0, 0.0, 0.0]}
DIST = np.array([-0.18, 0.12, 4e-4, -3e-4, 0.01])
K = np.array([[533.3, 0.0, 161.2], [0.0, 533.3, 126.4], [0.0, 0.0, 1.0]])


def test_projection_matches_cv2_project_points():
    rng = np.random.default_rng(0)
    X = rng.uniform([-0.2, -0.15, 0.4], [0.2, 0.15, 1.0], size=(200, 3))
    rvec, tvec = np.array([0.1, -0.2, 0.05]), np.array([0.02, -0.01, 0.1])
    R = cv2.Rodrigues(rvec)[0]
    ours = project_points(X, K, DIST, R, tvec)
    ref = cv2.projectPoints(X, rvec, tvec, K, DIST)[0][:, 0, :]
    np.testing.assert_allclose(ours, ref, atol=1e-9)  # same closed form, float64


def test_undistortion_inverts_distortion_and_matches_cv2():
    rng = np.random.default_rng(1)
    x = rng.uniform([-0.33, -0.26], [0.33, 0.26], size=(500, 2))
    xd = distort_normalized(x, DIST)
    np.testing.assert_allclose(undistort_normalized(xd, DIST), x, atol=1e-12)  # Newton to round-off
    # OpenCV's own iterative inverse (undistortPointsIter: undistortPoints takes no criteria in OpenCV 4.14), tightened
    uv = (xd * [K[0, 0], K[1, 1]] + K[:2, 2])[:, None, :]
    ref = cv2.undistortPointsIter(
        uv, K, DIST, None, None, (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15)
    )
    np.testing.assert_allclose(ref[:, 0, :], x, atol=1e-9)


def test_drjit_undistortion_matches_numpy(mi):
    from pyrosynth.sim.mitsuba.plugins.distorted_pinhole import undistort_dr

    rng = np.random.default_rng(2)
    xd = rng.uniform([-0.33, -0.26], [0.33, 0.26], size=(1000, 2))
    x, y = undistort_dr(mi.Float(xd[:, 0]), mi.Float(xd[:, 1]), tuple(DIST))
    ref = undistort_normalized(xd, DIST)
    # float32 kernel: 1e-6 of a normalised coordinate ≈ 5e-4 px at fx = 533 px
    np.testing.assert_allclose(np.stack([np.asarray(x), np.asarray(y)], -1), ref, atol=2e-6)


def test_non_invertible_distortion_is_rejected():
    check_invertible(K, DIST, (320, 256))
    with pytest.raises(ValueError, match="not invertible"):
        check_invertible(K, [-2.5, 0.0, 0.0, 0.0, 0.0], (320, 256))


def test_rig_preset_extrinsics_and_pose():
    left, right = rig_cameras(RIG, "rig 'stereo'")
    assert (left.name, right.name) == ("stereo_left", "stereo_right")
    R, T = stereo_extrinsics(left, right)
    R0, T0 = convergent_extrinsics(0.15, 8.0)
    np.testing.assert_allclose(R, R0, atol=1e-12)
    np.testing.assert_allclose(T, T0, atol=1e-12)
    np.testing.assert_allclose(left.position, RIG["position"], atol=1e-12)
    assert np.linalg.norm(right.position - left.position) == pytest.approx(0.15, abs=1e-12)
    # the left camera looks at look_at: it projects onto the principal point
    np.testing.assert_allclose(left.project([[0.0, 0.0, 0.0]])[0], left.camera_matrix[:2, 2], atol=1e-9)
    assert left.sensor.fixed_pattern_seed != right.sensor.fixed_pattern_seed  # two different cameras
    scaled = left.scaled(0.5)
    assert scaled.resolution == (160, 128)
    # a scaled camera sees the same world point at the same relative image position
    X = np.array([[0.03, 0.02, -0.01]])
    np.testing.assert_allclose((scaled.project(X) + 0.5) * 2, left.project(X) + 0.5, atol=1e-9)


def test_rig_level_keys_override_the_preset_and_sides_override_them():
    """Keys at rig level apply to both cameras of a preset rig (a sensor table without a preset adjusts each
    camera's preset sensor); [rig.left] / [rig.right] still win."""
    t = {
        **RIG,
        "sensor": {"integration_time": 5e-3},
        "intrinsics_px": [520.0, 520.0, 160.0, 128.0],
        "right": {"intrinsics_px": [510.0, 510.0, 159.0, 127.0]},
    }
    left, right = rig_cameras(t, "rig 'stereo'")
    assert left.sensor.integration_time == right.sensor.integration_time == 5e-3
    assert (left.sensor.fixed_pattern_seed, right.sensor.fixed_pattern_seed) == (11, 12)  # the preset's, kept
    assert left.camera_matrix[0, 0] == 520.0 and right.camera_matrix[0, 0] == 510.0
    left, right = rig_cameras({**RIG, "sensor": {"preset": "ingaas_xeva_like", "fixed_pattern_seed": 99}}, "rig")
    assert left.sensor.fixed_pattern_seed == right.sensor.fixed_pattern_seed == 99


@pytest.mark.parametrize(
    "change, message",
    [
        ({"left": {"distortion": [-3.0, 0, 0, 0, 0]}}, "not invertible"),
        ({"left": {"intrinsics_px": [-5.0, 500.0, 160.0, 128.0]}}, "fx, fy > 0"),
        ({"left": {"colour": 1}}, "unknown key(s) ['colour']"),
        ({"rotation_left_to_right": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}, "proper rotation"),
        ({"preset": "nope"}, "preset must be one of"),
    ],
)
def test_bad_rig_tables(change, message):
    t = {**RIG, **change}
    with pytest.raises(ValueError) as info:
        rig_cameras(t, "rig 'stereo'")
    assert message in str(info.value)


def test_sensor_rays_reproject_onto_their_pixels_with_cv2(mi):
    """The distorted_pinhole sensor's pixel-centre rays, projected by cv2.projectPoints, land on their pixels."""
    from pyrosynth.sim.truth.surface import pixel_centre_rays

    left, _ = rig_cameras(RIG, "rig 'stereo'")
    sensor = mi.load_dict(left.mitsuba_dict())
    _, o, d = pixel_centre_rays(sensor, left.resolution)
    np.testing.assert_allclose(o, np.broadcast_to(left.position, o.shape), atol=1e-6)  # float32 centre
    uv = cv2.projectPoints(o + 0.5 * d, left.rvec, left.translation, left.camera_matrix, left.distortion)[0][:, 0, :]
    cols, rows = left.resolution
    expected = np.stack(np.meshgrid(np.arange(cols), np.arange(rows)), -1).reshape(-1, 2)
    # float32 rays: direction error ~1e-7 → 1e-4 px at fx = 533 px
    assert np.abs(uv - expected).max() < 2e-3


def _dot_plate(camera_pos, look, normal, up, size, n_dots, T_hot=1000.0, T_cold=300.0, cell=1e-3, sigma=4e-3):
    """A cold plate with hot Gaussian temperature dots on a grid; returns the plate and the dot centres [m]."""
    from pyrosynth.scenes.material_tables import material_from_dict
    from pyrosynth.scenes.objects import Plate, plate_frame

    w, h = size
    cols, rows = round(w / cell), round(h / cell)
    u = (np.arange(cols) + 0.5) / cols * w - w / 2  # texel centres, plate coordinates [m]
    v = (np.arange(rows) + 0.5) / rows * h - h / 2
    uu, vv = np.meshgrid(u, v)
    # dot centres on texel centres (symmetric bilinear blobs), away from the edges
    cu = u[np.round(np.linspace(0.1, 0.9, n_dots[0]) * (cols - 1)).astype(int)]
    cv = v[np.round(np.linspace(0.1, 0.9, n_dots[1]) * (rows - 1)).astype(int)]
    tmap = np.full((rows, cols), T_cold)
    centres = []
    frame = plate_frame(normal, up)
    for a in cu:
        for b in cv:
            r2 = (uu - a) ** 2 + (vv - b) ** 2
            tmap = np.maximum(tmap, T_cold + (T_hot - T_cold) * np.exp(-0.5 * r2 / sigma**2))
            centres.append(np.asarray(look) + a * frame[:, 0] + b * frame[:, 1])
    plate = Plate(
        name="dots",
        center=tuple(look),
        size=size,
        normal=normal,
        up=up,
        material=material_from_dict({"type": "grey", "emissivity": 0.9}, "m"),
        temperature_map=tmap,
    )
    return plate, np.array(centres)


def _centroids(img, predicted, half=12):
    out = []
    for u, v in predicted:
        c0, r0 = int(round(u)) - half, int(round(v)) - half
        win = img[r0 : r0 + 2 * half + 1, c0 : c0 + 2 * half + 1].astype(float)
        rr, cc = np.mgrid[r0 : r0 + win.shape[0], c0 : c0 + win.shape[1]]
        out.append([(win * cc).sum() / win.sum(), (win * rr).sum() / win.sum()])
    return np.array(out)


@pytest.mark.slow
def test_rendered_stereo_images_match_cv2_project_points_with_written_calibration(tmp_path):
    """Hot dots on a plate, rendered through both distorted cameras, sit where cv2.projectPoints says."""
    from pyrosynth.scenes.objects import World
    from pyrosynth.sim.mitsuba.scene import RenderSettings, Scene
    from pyrosynth.validation.jobs.render import render_scene

    left, right = rig_cameras(RIG, "rig 'stereo'")
    plate, X = _dot_plate(RIG["position"], (0.0, 0.0, 0.0), (-0.07, -1.0, 0.0), (0.0, 0.0, 1.0), (0.36, 0.28), (6, 5))
    scene = Scene(
        name="dots", world=World(plates=(plate,)), cameras=(left, right), render=RenderSettings(spp=64), seed=4
    )
    out = render_scene(scene, tmp_path / "dots")
    from pyrosynth.sim.io.exr import read_exr

    for cam in (left, right):
        fs = cv2.FileStorage(str(tmp_path / "dots" / cam.name / "calibration.yml"), cv2.FILE_STORAGE_READ)
        Kc, Dc = fs.getNode("camera_matrix").mat(), fs.getNode("distortion_coefficients").mat()
        rvec, tvec = fs.getNode("rvec").mat(), fs.getNode("t").mat()
        fs.release()
        predicted = cv2.projectPoints(X, rvec, tvec, Kc, Dc)[0][:, 0, :]
        img = read_exr(out[cam.name])[0]["NIR"]
        inside = np.all((predicted > 14) & (predicted < np.array(cam.resolution) - 15), axis=1)
        assert inside.sum() >= 15  # dots spread over the field, corners included
        predicted = predicted[inside]
        measured = _centroids(img, predicted)
        err = np.linalg.norm(measured - predicted, axis=1)
        # 0.05 px is the bound.  Centroid biases are far below it: perspective bias of a 4 mm
        # dot tilted ≤ 15° at 0.55 m ≈ f (r/Z)² tanθ < 0.005 px; distortion curvature × blob size² < 0.002 px;
        # box-filtered sampling of a σ ≈ 3 px blob is unbiased.  What remains is Monte Carlo pixel noise.
        assert err.max() < 0.05, (cam.name, err.max())
        # (measured at 64 spp: max 0.018 px, mean 0.009 px over 20-30 dots per camera)
        # and the distortion is really in the images: ignoring it would miss the corner dots by > 1 px
        no_dist = cv2.projectPoints(X[inside], rvec, tvec, Kc, np.zeros(5))[0][:, 0, :]
        assert np.linalg.norm(measured - no_dist, axis=1).max() > 1.0
    # stereo.yml: cv2 reads the rig, and it agrees with the two single-camera calibrations
    fs = cv2.FileStorage(str(tmp_path / "dots" / "stereo_right" / "stereo.yml"), cv2.FILE_STORAGE_READ)
    R, T = fs.getNode("R").mat(), fs.getNode("T").mat().ravel()
    fs.release()
    R0, T0 = stereo_extrinsics(left, right)
    np.testing.assert_allclose(R, R0, atol=1e-12)
    np.testing.assert_allclose(T, T0, atol=1e-12)
    record = json.loads((tmp_path / "dots" / "stereo_left" / "camera.json").read_text())
    assert record["model"] == "opencv" and record["rig"]["partner"] == "stereo_right"
    np.testing.assert_allclose(record["distortion_opencv"], RIG_PRESETS["stereo_nir_lab"]()["left"]["distortion"])


def test_rig_band_pass_filter_on_one_camera(tmp_path):
    """A per-camera band-pass filter multiplies that camera's InGaAs response only."""
    lam = np.arange(1400.0, 1701.0, 5.0)
    trans = np.where(np.abs(lam - 1550.0) <= 25.0, 0.9, 0.0)
    (tmp_path / "bp1550.csv").write_text(
        "# band_set: bp1550\n# provenance: test filter\nwavelength_nm,T\n"
        + "\n".join(f"{a},{b}" for a, b in zip(lam, trans))
        + "\n"
    )
    left, right = rig_cameras({**RIG, "right": {"filter": "bp1550.csv"}}, "rig 'stereo'", tmp_path)
    nir_l, nir_r = left.bands["NIR"], right.bands["NIR"]
    assert nir_r(1550e-9) == pytest.approx(0.9 * nir_l(1550e-9), rel=1e-9)
    assert nir_r(1300e-9) == 0.0 and nir_l(1300e-9) > 0.5
