"""The stereo pipeline's steps by name, end to end on exact synthetic views, and its temperature step."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from _lab import NIR_CAMERA, SET_POINTS_K, nir_camera
from _stereo_scene import lab_rig, render_board, render_plane

from pyrosynth.recon.lab_data import Frame
from pyrosynth.recon.methods import MethodInputs
from pyrosynth.recon.registry import calibrate_camera, run_method
from pyrosynth.recon.stereo_calibration import board_object_points
from pyrosynth.recon.stereo_pipeline import (
    FRAME_CLEANUPS,
    NORMAL_ESTIMATORS,
    STEREO_CALIBRATIONS,
    STEREO_MATCHERS,
    StereoPipeline,
    calibrate_rig,
    reconstruct_surface,
    surface_temperature,
)
from pyrosynth.recon.surface_map import SurfaceMap
from pyrosynth.recon.true_temperature import EmissivityTable

RIG = lab_rig()


def test_every_step_is_registered_and_the_pipeline_checks_its_choices():
    assert set(STEREO_MATCHERS) == {"sgbm_refined", "sift_epipolar"}
    assert set(NORMAL_ESTIMATORS) == {"pca_radius", "pca_open3d"}
    assert set(STEREO_CALIBRATIONS) == {"opencv_Zhang2000"}
    assert set(FRAME_CLEANUPS) == {"variance_dark_polynomial"}
    p = StereoPipeline(matcher="sift_epipolar", matcher_options={"ratio": 0.7})
    assert p.matcher_options["ratio"] == 0.7 and p.matcher_options["max_epipolar_px"] == 1.0  # defaults filled
    assert p.record()["matcher"] == "sift_epipolar"
    with pytest.raises(ValueError, match="unknown stereo matcher 'bm'; available: sgbm_refined, sift_epipolar"):
        StereoPipeline(matcher="bm")
    with pytest.raises(ValueError, match="has no option"):
        StereoPipeline(matcher_options={"window": 3})
    with pytest.raises(ValueError, match="temperature_method must be a method that takes"):
        StereoPipeline(temperature_method="radiance_temperature")
    with pytest.raises(ValueError, match="millimetres passed"):
        StereoPipeline(normal_radius_m=8.0)


@pytest.mark.parametrize("tilt_deg", [0.0, 50.0])
def test_surface_of_an_exact_plane(tilt_deg):
    """Points on the plane, normals its normal, θ its angle to each view ray.  Noise-free views leave the
    matcher's own error (test_stereo_matching: ~0.04 px at 50°, more within a window of the edges, where the
    windows are half off the plane and the PCA neighbourhoods one-sided): points within 0.5 mm of the plane
    p95 (measured 0.28 mm at 0° and 50°), normals within 0.6° median and 2.5° p95 (measured 0.25° / 0.45° and
    1.0° / 2.0° at 0° / 50°), θ as the normals."""
    t = np.radians(tilt_deg)
    centre, n = np.array([0.02, 0.0, 0.5]), np.array([np.sin(t), 0.0, -np.cos(t)])
    L, R = render_plane(RIG, centre, n, half_size_m=0.04, supersample=3)
    surface, corr = reconstruct_surface(L, R, RIG, left_noise=1e-3, right_noise=1e-3)
    v = surface.valid
    assert v.sum() >= 0.95 * np.count_nonzero(L > 0) and len(corr) >= v.sum()
    P = surface.points_camera_m[v]
    dist = np.abs((P - centre) @ n)
    assert np.percentile(dist, 95) < 5e-4
    err = np.degrees(np.arccos(np.clip(surface.normals_camera[v] @ n, -1, 1)))  # both toward the camera
    assert np.median(err) < 0.6 and np.percentile(err, 95) < 2.5, (np.median(err), np.percentile(err, 95))
    view = -P / np.linalg.norm(P, axis=1, keepdims=True)
    theta = np.degrees(np.arccos(np.abs(view @ n)))
    assert np.percentile(np.abs(surface.theta_deg[v] - theta), 95) < 2.5


def test_calibrate_rig_on_rendered_boards_and_refuses_views_without_a_board():
    """Eight exactly rendered board poses per camera: the rig's baseline within 0.2 % and its rotation within
    0.3° (measured 0.14°: the corners' ~0.04 px bias over only 8 views moves the principal points by a few
    tenths of a pixel, and R follows them); a board found in too few views names the count."""
    obj = board_object_points((22, 10), 0.009).astype(float)
    gen = np.random.default_rng(3)
    left, right = {}, {}
    while len(left) < 8:
        rv = gen.uniform(-0.4, 0.4, 3) * [1.0, 1.0, 0.3]
        Rb, _ = cv2.Rodrigues(rv)
        tv = np.array([gen.uniform(0.0, 0.05), gen.uniform(-0.02, 0.02), gen.uniform(0.47, 0.53)]) - Rb @ obj.mean(
            axis=0
        )
        rvr, _ = cv2.Rodrigues(RIG.R @ Rb)
        uv_l, _ = cv2.projectPoints(obj, rv, tv, RIG.K1, RIG.D1)
        uv_r, _ = cv2.projectPoints(obj, rvr, RIG.R @ tv + RIG.T, RIG.K2, RIG.D2)
        if not all(np.all((u.reshape(-1, 2) > 12) & (u.reshape(-1, 2) < [308, 244])) for u in (uv_l, uv_r)):
            continue
        k = f"pose_{len(left):03d}"
        left[k] = 1e4 * render_board(RIG.K1, RIG.D1, RIG.image_size, rv, tv, (22, 10), 0.009, supersample=4)
        right[k] = 1e4 * render_board(
            RIG.K2, RIG.D2, RIG.image_size, rvr, RIG.R @ tv + RIG.T, (22, 10), 0.009, supersample=4
        )
    cal = calibrate_rig(left, right, (22, 10), 0.009, RIG.image_size)
    assert abs(cal.baseline_m / RIG.baseline_m - 1) < 2e-3
    assert np.degrees(np.linalg.norm(cv2.Rodrigues(cal.R @ RIG.R.T)[0])) < 0.3
    assert cal.details["detected"]["left"] == sorted(left)
    blank = {k: np.ones((256, 320)) for k in left}
    with pytest.raises(ValueError, match="found in only 0 of 8 left-camera views"):
        calibrate_rig(blank, right, (22, 10), 0.009, RIG.image_size)


def test_surface_temperature_uses_each_region_its_table_and_skips_unmeasured_pixels():
    """A uniform frame of a grey ε = 0.5 body at 1000 K: with the ε = 0.5 table the true temperature is 1000 K
    (as run_method with the same angle gives), with ε = 1 it is T_R; label 0 and unmeasured pixels get NaN."""
    cam = nir_camera()
    series = cam.series(SET_POINTS_K, 1e-4)
    models = calibrate_camera("band_response", series, NIR_CAMERA)
    rows, cols = 4, 6
    sig = cam.body("NIR", np.full((rows, cols), 1000.0), 1e-4, lambda lam: 0.5 * np.ones_like(lam))
    frame = Frame(signals={"NIR": sig}, integration_time=1e-4)
    lam = np.linspace(0.8e-6, 1.8e-6, 11)
    grey = lambda e: EmissivityTable(wavelength=lam, angle=np.deg2rad([0.0, 89.0]), emissivity=np.full((11, 2), e))
    surface = SurfaceMap(
        points_camera_m=np.zeros((rows, cols, 3)),
        normals_camera=np.zeros((rows, cols, 3)),
        theta_deg=np.full((rows, cols), 30.0),
    )
    regions = np.zeros((rows, cols), int)
    regions[:, :3], regions[:, 3:5] = 1, 2
    bad = np.zeros((rows, cols), bool)
    bad[0, 0] = True
    out = surface_temperature(
        surface, frame, NIR_CAMERA, models, {1: grey(0.5), 2: grey(1.0)}, regions=regions, unmeasured=bad
    )
    ref = run_method(
        "true_band",
        MethodInputs(
            frame=frame, camera=NIR_CAMERA, calibration=models, emissivity=grey(0.5), observation_angle=np.deg2rad(30.0)
        ),
    ).temperature
    np.testing.assert_allclose(out.temperature_K[1:, :3], ref[1:, :3], rtol=1e-12)
    np.testing.assert_allclose(out.temperature_K[1:, :3], 1000.0, rtol=1e-4)  # calibration fit to 1e-4
    np.testing.assert_allclose(out.temperature_K[:, 3:5], out.radiance_temperature_K[:, 3:5], rtol=1e-9)
    assert np.all(np.isnan(out.temperature_K[:, 5])) and np.isnan(out.temperature_K[0, 0])
    assert np.isnan(out.radiance_temperature_K[0, 0])
    with pytest.raises(ValueError, match="needs regions"):
        surface_temperature(surface, frame, NIR_CAMERA, models, {1: grey(0.5)})
