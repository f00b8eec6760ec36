"""Per-pixel surface ground truth against independent geometry (cv2.undistortPoints + ray–plane
intersection), inverse Planck (BandInverter) and scipy band integrals."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from scipy import integrate

from pyrosynth.scenes.material_tables import material_from_dict
from pyrosynth.scenes.objects import Plate, World
from pyrosynth.sim.cameras.pinhole import PinholeCamera
from pyrosynth.sim.cameras.stereo import rig_cameras
from pyrosynth.sim.io.exr import read_exr
from pyrosynth.sim.mitsuba.scene import RenderSettings, Scene
from pyrosynth.sim.physics import radiometry as rad
from pyrosynth.sim.physics.emissivity import directional_emissivity
from pyrosynth.sim.physics.spectral import load_band_set
from pyrosynth.validation.jobs.render import render_scene

RIG = {"name": "stereo", "preset": "stereo_nir_lab", "position": [-0.075, -0.55, 0.0], "look_at": [0.0, 0.0, 0.0]}


def _render(tmp_path, plates, cameras, spp=1):
    scene = Scene(name="gt", world=World(plates=tuple(plates)), cameras=tuple(cameras), render=RenderSettings(spp=spp))
    out = render_scene(scene, tmp_path / "gt")
    return {c.name: (read_exr(tmp_path / "gt" / c.name / "ground_truth.exr"), read_exr(out[c.name])) for c in cameras}


def _rot_z(deg):
    a = np.radians(deg)
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def test_plate_at_60_degrees_geometry_matches_cv2_back_projection(tmp_path):
    left, _ = rig_cameras(RIG, "rig 'stereo'")
    left = replace(left, sensor=None).scaled(0.5)
    axis = left.rotation[2]  # optical axis, world frame
    normal = _rot_z(60.0) @ -axis
    plate = Plate(
        name="tilted",
        center=(0.0, 0.0, 0.0),
        size=(0.5, 0.4),
        normal=tuple(normal),
        material=material_from_dict({"type": "grey", "emissivity": 0.8}, "m"),
        temperature=800.0,
    )
    (gt, meta), _ = _render(tmp_path, [plate], [left])["stereo_left"]
    assert meta["units"]["observation_angle_deg"] == "deg" and meta["object_ids"] == {"1": "tilted"}
    # oracle: OpenCV's undistortion of every pixel centre, then the ray–plane intersection
    cols, rows = left.resolution
    uv = np.stack(np.meshgrid(np.arange(cols), np.arange(rows)), -1).reshape(-1, 1, 2).astype(np.float64)
    xy = cv2.undistortPointsIter(
        uv,
        left.camera_matrix,
        left.distortion,
        None,
        None,
        (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15),
    )[:, 0, :]
    d = np.concatenate([xy, np.ones((xy.shape[0], 1))], 1) @ left.rotation  # Rᵀ (x, y, 1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    C = left.position
    s = ((np.zeros(3) - C) @ normal) / (d @ normal)
    p = C + s[:, None] * d
    theta = np.degrees(np.arccos(np.abs(d @ normal)))
    frame = np.stack([np.cross((0, 0, 1), normal) / np.linalg.norm(np.cross((0, 0, 1), normal)), (0, 0, 1)], 1)
    local = p @ frame
    inside = (np.abs(local[:, 0]) < 0.25 - 2e-3) & (np.abs(local[:, 1]) < 0.2 - 2e-3)  # 2 mm ≈ 2 px from the edge
    hit = gt["object_id"].ravel() == 1
    assert inside.sum() > 0.5 * inside.size and np.all(hit[inside])
    got = gt["observation_angle_deg"].ravel()
    # the bound is 0.1°; float32 rays and storage give ~1e-4°
    np.testing.assert_allclose(got[inside], theta[inside], atol=1e-3)
    # the pixel nearest the principal point looks along the optical axis: 60° within 0.1°
    # (the nearest pixel is 0.35 px from the principal point of this half-resolution camera: 0.08° at fx = 267 px)
    c0, r0 = (int(round(v)) for v in left.camera_matrix[:2, 2])
    assert gt["observation_angle_deg"][r0, c0] == pytest.approx(60.0, abs=0.1)
    np.testing.assert_allclose(gt["depth"].ravel()[inside], ((p - C) @ axis)[inside], rtol=2e-6)  # float32
    for k, a in enumerate("xyz"):
        np.testing.assert_allclose(gt[f"point_{a}"].ravel()[inside], p[inside, k], atol=2e-6)
        np.testing.assert_allclose(gt[f"normal_{a}"].ravel()[inside], normal[k], atol=1e-6)  # faces the camera
    assert np.all(gt["temperature"].ravel()[inside] == np.float32(800.0))
    miss = ~hit
    assert miss.any() and np.all(np.isnan(gt["depth"].ravel()[miss])) and np.all(gt["object_id"].ravel()[miss] == 0)


def test_grey_plate_radiance_temperature_is_the_inverse_planck_band_value(tmp_path):
    eps, T = 0.6, 900.0
    plate = Plate(
        name="grey",
        center=(0.0, 0.0, 0.0),
        size=(0.3, 0.3),
        normal=(0.0, -1.0, 0.0),
        material=material_from_dict({"type": "grey", "emissivity": eps}, "m"),
        temperature=T,
    )
    cams = [
        PinholeCamera(
            name=n,
            bands=load_band_set(b),
            resolution=(24, 18),
            fov_deg=20.0,
            position=(0.0, -0.5, 0.0),
            look_at=(0.0, 0.0, 0.0),
        )
        for n, b in (("nir", "ingaas"), ("rgb", "rgb_raytrix"))
    ]
    results = _render(tmp_path, [plate], cams)
    for cam in cams:
        (gt, _), (radiance, _) = results[cam.name]
        # fronto-parallel plate at 0.5 m: axis depth 0.5 m for every pixel (float32)
        np.testing.assert_allclose(gt["depth"], 0.5, rtol=1e-6)
        for ch in cam.bands.channels:
            inv = rad.BandInverter(wavelength=ch.wavelength, response=ch.response)
            expected = float(inv(eps * ch.band_radiance(T)))
            # float32 storage of ~850 K: 6e-5 K; the band rule is exact to < 1e-9
            np.testing.assert_allclose(gt[f"radiance_temperature_{ch.name}"], expected, atol=2e-4)
            np.testing.assert_allclose(gt[f"emissivity_{ch.name}"], eps, atol=1e-6)
            # the rendered radiance, inverted, gives the same value (no reflections, black surroundings)
            np.testing.assert_allclose(inv(radiance[ch.name].astype(float)), expected, atol=2e-3)


def test_metal_band_emissivity_matches_scipy_band_integral(tmp_path):
    left, _ = rig_cameras(RIG, "rig 'stereo'")
    left = replace(left, sensor=None, ground_truth=True).scaled(0.25)
    normal = _rot_z(70.0) @ -left.rotation[2]
    T = 700.0
    plate = Plate(
        name="ag",
        center=(0.0, 0.0, 0.0),
        size=(0.5, 0.4),
        normal=tuple(normal),
        material=material_from_dict({"type": "conductor", "nk": "Ag"}, "m"),
        temperature=T,
    )
    (gt, _), _ = _render(tmp_path, [plate], [left])["stereo_left"]
    ch = left.bands["NIR"]
    w = ch.wavelength
    rng = np.random.default_rng(0)
    rows, cols = np.nonzero(gt["object_id"] == 1)
    for i in rng.choice(rows.size, 3, replace=False):
        th = np.radians(float(gt["observation_angle_deg"][rows[i], cols[i]]))
        num = sum(
            integrate.quad(
                lambda lam: (
                    float(directional_emissivity(plate.material, lam, np.cos(th)))
                    * rad.planck_radiance(lam, T)
                    * ch(lam)
                ),
                a,
                b,
                epsrel=1e-10,
            )[0]
            for a, b in zip(w[:-1], w[1:])
        )
        den = float(ch.band_radiance(T))
        # composite Gauss–Legendre + splines against adaptive quadrature; float32 storage (1e-7 relative)
        assert gt["emissivity_NIR"][rows[i], cols[i]] == pytest.approx(num / den, rel=2e-6)
        inv = rad.BandInverter(wavelength=ch.wavelength, response=ch.response)
        assert gt["radiance_temperature_NIR"][rows[i], cols[i]] == pytest.approx(float(inv(num)), abs=2e-3)


def test_temperature_map_plate_true_and_radiance_temperature(tmp_path):
    """A plate with a temperature gradient: GT T is the bilinear map at the hit point, T_R its grey inverse."""
    from scipy.interpolate import RegularGridInterpolator

    eps, size = 0.7, (0.2, 0.16)
    tmap = np.linspace(600.0, 1100.0, 40)[None, :] + np.linspace(0.0, 50.0, 30)[:, None]  # rows v, cols u
    plate = Plate(
        name="grad",
        center=(0.0, 0.0, 0.0),
        size=size,
        normal=(0.0, -1.0, 0.0),
        material=material_from_dict({"type": "grey", "emissivity": eps}, "m"),
        temperature_map=tmap,
    )
    cam = PinholeCamera(
        name="nir",
        bands=load_band_set("ingaas"),
        resolution=(40, 32),
        fov_deg=18.0,
        position=(0.0, -0.5, 0.0),
        look_at=(0.0, 0.0, 0.0),
    )
    (gt, _), _ = _render(tmp_path, [plate], [cam])["nir"]
    hit = gt["object_id"] == 1
    # plate frame: u along right = up × normal = +x, v along up = +z; texel centres at (i + ½)/n
    u = gt["point_x"][hit] / size[0] + 0.5
    v = gt["point_z"][hit] / size[1] + 0.5
    rows, cols = tmap.shape
    interp = RegularGridInterpolator(((np.arange(rows) + 0.5) / rows, (np.arange(cols) + 0.5) / cols), tmap)
    expected_T = interp(np.stack([np.clip(v, 0.5 / rows, 1 - 0.5 / rows), np.clip(u, 0.5 / cols, 1 - 0.5 / cols)], -1))
    # Mitsuba's bilinear texture runs in float32: ~1e-4 K at 1000 K
    np.testing.assert_allclose(gt["temperature"][hit], expected_T, atol=0.02)
    ch = cam.bands["NIR"]
    inv = rad.BandInverter(wavelength=ch.wavelength, response=ch.response)
    T = gt["temperature"][hit].astype(float)
    # the 1/T spline of the band radiance is exact to < 1e-9; float32 storage ~6e-5 K
    np.testing.assert_allclose(gt["radiance_temperature_NIR"][hit], inv(eps * ch.band_radiance(T)), atol=2e-4)
    np.testing.assert_allclose(gt["emissivity_NIR"][hit], eps, atol=1e-6)
