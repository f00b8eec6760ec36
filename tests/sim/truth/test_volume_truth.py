"""Emission-weighted line-of-sight temperature against closed forms and an independent ray integration."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.scenes.fields import gaussian_flame
from pyrosynth.sim.physics import radiometry as rad
from pyrosynth.sim.physics.spectral import SpectralQuadrature, load_band_set


def ortho(mi, res=(4, 4), half=1e-3, origin=(0, -1, 0), target=(0, 0, 0)):
    return {
        "type": "orthographic",
        "film": {"type": "hdrfilm", "width": res[0], "height": res[1]},
        "to_world": mi.ScalarTransform4f()
        .look_at(origin=list(origin), target=list(target), up=[0, 0, 1])
        .scale([half, half, 1.0]),
    }


def slab(mi, y0, y1, T, kappa):
    return {
        "type": "emissive_grid",
        "temperature": T,
        "absorption": kappa,
        "to_world": mi.ScalarTransform4f().translate([-0.05, y0, -0.05]).scale([0.1, y1 - y0, 0.1]),
    }


def test_uniform_volume_gives_its_temperature(mi):
    from pyrosynth.sim.truth.volume import render_los_temperature

    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "thermal_transfer", "gas": slab(mi, -0.01, 0.01, 1450.0, 30.0)},
            "sensor": ortho(mi),
        }
    )
    q = SpectralQuadrature(bands=load_band_set("rgb_raytrix"))
    T, L = render_los_temperature(scene, q)
    np.testing.assert_allclose(T, 1450.0, rtol=1e-6)  # float32 ratio of identical sums
    expected = load_band_set("rgb_raytrix").band_radiance(1450.0) * -np.expm1(-30.0 * 0.02)
    np.testing.assert_allclose(L, np.broadcast_to(expected, L.shape), rtol=1e-5)


def test_two_slabs_weight_by_what_reaches_the_camera(mi):
    """Front slab (camera side) T1, κ1; back slab T2, κ2: closed-form weights per wavelength."""
    from pyrosynth.sim.truth.volume import render_los_temperature

    T1, k1, T2, k2, d = 1200.0, 40.0, 1900.0, 25.0, 0.01
    # camera at y = −1 looks along +y: the slab at y ∈ [−0.02, −0.01] is in front
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {
                "type": "thermal_transfer",
                "back": slab(mi, 0.0, d, T2, k2),
                "front": slab(mi, -0.02, -0.02 + d, T1, k1),
            },
            "sensor": ortho(mi),
        }
    )
    bands = load_band_set("ingaas")
    q = SpectralQuadrature(bands=bands)
    T, _ = render_los_temperature(scene, q)
    lam = q.wavelengths
    Lf = rad.planck_radiance(lam, T1) * -np.expm1(-k1 * d)
    Lb = np.exp(-k1 * d) * rad.planck_radiance(lam, T2) * -np.expm1(-k2 * d)
    w = q.weights[0]
    expected = np.sum(w * (Lf * T1 + Lb * T2)) / np.sum(w * (Lf + Lb))
    np.testing.assert_allclose(T, expected, rtol=1e-5)


def test_gridded_flame_matches_independent_ray_integration(mi):
    """One ray through a soot plume: our kernel vs a NumPy midpoint integration with 20× finer steps."""
    from pyrosynth.sim.truth.volume import los_temperature

    f = gaussian_flame(shape=(24, 16, 16), peak_soot_volume_fraction=5e-6)
    lo, hi = np.array(f.bounds_min), np.array(f.bounds_max)
    M = np.eye(4)
    M[:3, :3] = np.diag(hi - lo)
    M[:3, 3] = lo
    grid = {
        "type": "emissive_grid",
        "absorption_model": "soot",
        "step_voxels": 0.25,
        "temperature": mi.TensorXf(f.temperature.astype(np.float32)[..., None]),
        "absorption": mi.TensorXf(f.absorption.astype(np.float32)[..., None]),
        "to_world": mi.ScalarTransform4f(M.tolist()),
    }
    scene = mi.load_dict(
        {"type": "scene", "integrator": {"type": "thermal_transfer", "flame": grid}, "sensor": ortho(mi)}
    )
    bands = load_band_set("rgb_raytrix")
    q = SpectralQuadrature(bands=bands)
    z = lo[2] + 0.4 * (hi[2] - lo[2])
    o, dvec = np.array([0.0005, lo[1] - 0.01, z]), np.array([0.0, 1.0, 0.0])
    T_ours, L_ours = los_temperature(scene, q, mi.Ray3f(mi.Point3f(*map(float, o)), mi.Vector3f(*map(float, dvec))))
    # NumPy reference: fine midpoint steps along the same ray, exact exponentials per step
    s = np.linspace(0, hi[1] - lo[1] + 0.02, 20001)
    mid = 0.5 * (s[1:] + s[:-1])
    ds = np.diff(s)
    T_s, fv = f.sample(o[None, :] + mid[:, None] * dvec[None, :])
    kappa = f.soot.absorption_coefficient(q.wavelengths[None, :], fv[:, None])
    tau_before = np.vstack([np.zeros((1, q.n_nodes)), np.cumsum(kappa * ds[:, None], axis=0)[:-1]])
    dL = (
        np.exp(-tau_before)
        * -np.expm1(-kappa * ds[:, None])
        * rad.planck_radiance(q.wavelengths[None, :], T_s[:, None])
    )
    for k in range(len(bands)):
        num = np.sum(q.weights[k] * np.sum(dL * T_s[:, None], axis=0))
        den = np.sum(q.weights[k] * np.sum(dL, axis=0))
        # our step is 0.25 voxel (O(h²) midpoint error ~1e-4 here) and float32
        assert float(np.array(T_ours[k])[0]) == pytest.approx(num / den, rel=2e-4)
        assert float(np.array(L_ours[k])[0]) == pytest.approx(den, rel=3e-3)


def test_plenoptic_sensor_uses_principal_rays(mi):
    """Through the plenoptic camera: a uniform slab's emission-weighted temperature is the slab's on pixels whose
    principal ray passes the stop, NaN where it does not; the radiance follows Beer–Lambert along that ray's chord."""
    from pyrosynth.sim.plenoptic.camera import PlenopticCamera
    from pyrosynth.sim.plenoptic.optics import PlenopticOptics, preset_parameters
    from pyrosynth.sim.truth.volume import render_los_temperature

    bands = load_band_set("rgb_raytrix")
    # the light-field paper's camera near its axis (pentagonal stop: gaps between micro-images, invalid rays there)
    o = PlenopticOptics(**preset_parameters("raytrix_r8_like")).cropped((96, 64))
    cam = PlenopticCamera(name="lf", bands=bands, optics=o, position=(0.0, -0.3, 0.0), look_at=(0.0, 0.0, 0.0))
    T, kappa, y0, y1 = 1450.0, 30.0, -0.01, 0.01
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "thermal_transfer", "gas": slab(mi, y0, y1, T, kappa)},
            "sensor": cam.mitsuba_dict(),
        }
    )
    q = SpectralQuadrature(bands=bands)
    temps, L = render_los_temperature(scene, q)
    rays = cam.principal_rays()  # NumPy, float64: the rays principal_rays.exr holds
    valid = rays["valid"]
    assert 0.3 < valid.mean() < 0.95  # both kinds of pixel are present
    np.testing.assert_allclose(temps[valid], T, rtol=1e-6)  # float32 ratio of identical sums
    assert np.all(np.isnan(temps[~valid])) and np.all(L[~valid] == 0.0)
    chord = (y1 - y0) / rays["direction"][..., 1]  # the slab is normal to world y
    expected = bands.band_radiance(T)[None, None, :] * -np.expm1(-kappa * chord)[..., None]
    np.testing.assert_allclose(L[valid], expected[valid], rtol=2e-5)  # float32 march of a uniform box


def _slab_depth(kappa: float, chord: float) -> float:
    """Emission-weighted distance from the entry into a uniform slab along a chord [m]: ∫ s e^(−κs) ds / ∫ e^(−κs) ds."""
    return 1.0 / kappa - chord * np.exp(-kappa * chord) / -np.expm1(-kappa * chord)


def test_emission_weighted_depth_of_a_uniform_slab(mi):
    """Closed form: the camera at y = −1 looks along +y at a slab y ∈ [−0.01, 0.01] of κ = 30 m⁻¹."""
    from pyrosynth.sim.truth.volume import render_los_truth

    y0, y1, kappa = -0.01, 0.01, 30.0
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "thermal_transfer", "gas": slab(mi, y0, y1, 1450.0, kappa)},
            "sensor": ortho(mi),
        }
    )
    truth = render_los_truth(scene, SpectralQuadrature(bands=load_band_set("rgb_raytrix")))
    expected = (y0 + 1.0) + _slab_depth(kappa, y1 - y0)
    # the uniform slab's closed-form moment; float32 distances and sums: 2e-6 relative
    np.testing.assert_allclose(truth["depth"], expected, rtol=2e-6)
    np.testing.assert_allclose(truth["temperature"], 1450.0, rtol=1e-6)


@pytest.mark.parametrize("kappa", [0.5, 3000.0], ids=["thin-series", "opaque"])
def test_emission_weighted_depth_of_thin_and_opaque_slabs(mi, kappa):
    """κℓ = 0.01 (the moment's series branch: the depth is the slab's middle less κℓ²/12) and 60 (the emission
    comes from within 1/κ of the entry): the closed form of a uniform slab."""
    from pyrosynth.sim.truth.volume import render_los_truth

    y0, y1 = -0.01, 0.01
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "thermal_transfer", "gas": slab(mi, y0, y1, 1450.0, kappa)},
            "sensor": ortho(mi),
        }
    )
    truth = render_los_truth(scene, SpectralQuadrature(bands=load_band_set("rgb_raytrix")))
    np.testing.assert_allclose(truth["depth"], (y0 + 1.0) + _slab_depth(kappa, y1 - y0), rtol=2e-6)


def test_marched_slab_places_each_steps_emission_at_its_attenuated_mean(mi):
    """A gridded (marched, not closed-form) uniform slab with steps of optical depth ξ = 0.1 (κ = 100 m⁻¹, 1 mm
    voxels, one voxel a step): each step's emission sits ds·ξ/12 = 8.3 µm before its midpoint, so the midpoint
    alone would be 8.3 µm off the closed form; with the term, within 1 µm (the next term is ds·ξ³/720 ≈ 1.4e-3 µm
    a step; float32 distances 2 cm from the origin)."""
    from pyrosynth.sim.truth.volume import render_los_truth

    y0, y1, kappa, shape = -0.01, 0.01, 100.0, (4, 20, 4)
    grid = {
        "type": "emissive_grid",
        "step_voxels": 1.0,
        "temperature": mi.TensorXf(np.full((*shape, 1), 1450.0, np.float32)),
        "absorption": mi.TensorXf(np.full((*shape, 1), kappa, np.float32)),
        "to_world": mi.ScalarTransform4f().translate([-0.05, y0, -0.05]).scale([0.1, y1 - y0, 0.1]),
    }
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "thermal_transfer", "gas": grid},
            "sensor": ortho(mi, origin=(0, -0.03, 0)),
        }
    )
    truth = render_los_truth(scene, SpectralQuadrature(bands=load_band_set("rgb_raytrix")))
    np.testing.assert_allclose(truth["depth"], (y0 + 0.03) + _slab_depth(kappa, y1 - y0), rtol=0, atol=1e-6)


def test_emission_weighted_depth_of_two_slabs(mi):
    """Front slab 1, back slab 2: each slab's own depth, weighted per wavelength by what reaches the camera."""
    from pyrosynth.sim.truth.volume import render_los_truth

    T1, k1, T2, k2, d = 1200.0, 40.0, 1900.0, 25.0, 0.01
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {
                "type": "thermal_transfer",
                "back": slab(mi, 0.0, d, T2, k2),
                "front": slab(mi, -0.02, -0.02 + d, T1, k1),
            },
            "sensor": ortho(mi),
        }
    )
    q = SpectralQuadrature(bands=load_band_set("ingaas"))
    truth = render_los_truth(scene, q)
    lam = q.wavelengths
    Lf = rad.planck_radiance(lam, T1) * -np.expm1(-k1 * d)
    Lb = np.exp(-k1 * d) * rad.planck_radiance(lam, T2) * -np.expm1(-k2 * d)
    zf, zb = (-0.02 + 1.0) + _slab_depth(k1, d), (0.0 + 1.0) + _slab_depth(k2, d)
    w = q.weights[0]
    expected = np.sum(w * (Lf * zf + Lb * zb)) / np.sum(w * (Lf + Lb))
    # volume by volume, closed-form moments: float32 sums, 2e-6 relative
    np.testing.assert_allclose(truth["depth"], expected, rtol=2e-6)


def test_plenoptic_depth_along_the_optical_axis(mi):
    """Principal rays of the plenoptic camera: depth = (o − C)·a + s̄ (d·a), the convention of depth.exr."""
    from pyrosynth.sim.plenoptic.camera import PlenopticCamera
    from pyrosynth.sim.plenoptic.optics import PlenopticOptics, preset_parameters
    from pyrosynth.sim.truth.volume import render_los_truth

    bands = load_band_set("rgb_raytrix")
    o = PlenopticOptics(**preset_parameters("raytrix_r8_like")).cropped((96, 64))
    cam = PlenopticCamera(name="lf", bands=bands, optics=o, position=(0.0, -0.3, 0.0), look_at=(0.0, 0.0, 0.0))
    kappa, y0, y1 = 30.0, -0.01, 0.01
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "thermal_transfer", "gas": slab(mi, y0, y1, 1450.0, kappa)},
            "sensor": cam.mitsuba_dict(),
        }
    )
    truth = render_los_truth(scene, SpectralQuadrature(bands=bands))
    rays = cam.principal_rays()
    valid = rays["valid"].astype(bool)
    dy = rays["direction"][..., 1]
    entry = (y0 - rays["origin"][..., 1]) / dy  # distance along the ray to the slab
    s_bar = entry + _slab_depth(kappa, (y1 - y0) / dy)
    expected = (rays["origin"][..., 1] + 0.3) + s_bar * dy  # camera centre at y = -0.3, axis +y
    for k in range(len(bands)):
        np.testing.assert_allclose(truth["depth"][..., k][valid], expected[valid], rtol=2e-5)
    assert np.all(np.isnan(truth["depth"][~valid]))


def test_gridded_flame_depth_matches_independent_ray_integration(mi):
    """One ray through a soot plume: los_depth (the first moment accumulated in the march) vs a NumPy midpoint
    integration of ∫ s dL / ∫ dL with 20001 steps."""
    from pyrosynth.sim.truth.volume import los_depth

    f = gaussian_flame(shape=(24, 16, 16), peak_soot_volume_fraction=5e-6)
    lo, hi = np.array(f.bounds_min), np.array(f.bounds_max)
    M = np.eye(4)
    M[:3, :3] = np.diag(hi - lo)
    M[:3, 3] = lo
    grid = {
        "type": "emissive_grid",
        "absorption_model": "soot",
        "step_voxels": 0.25,
        "temperature": mi.TensorXf(f.temperature.astype(np.float32)[..., None]),
        "absorption": mi.TensorXf(f.absorption.astype(np.float32)[..., None]),
        "to_world": mi.ScalarTransform4f(M.tolist()),
    }
    scene = mi.load_dict(
        {"type": "scene", "integrator": {"type": "thermal_transfer", "flame": grid}, "sensor": ortho(mi)}
    )
    bands = load_band_set("rgb_raytrix")
    q = SpectralQuadrature(bands=bands)
    z = lo[2] + 0.4 * (hi[2] - lo[2])
    o, dvec = np.array([0.0005, lo[1] - 0.01, z]), np.array([0.0, 1.0, 0.0])
    s_ours = los_depth(scene, q, mi.Ray3f(mi.Point3f(*map(float, o)), mi.Vector3f(*map(float, dvec))))
    s = np.linspace(0, hi[1] - lo[1] + 0.02, 20001)
    mid = 0.5 * (s[1:] + s[:-1])
    ds = np.diff(s)
    T_s, fv = f.sample(o[None, :] + mid[:, None] * dvec[None, :])
    kappa = f.soot.absorption_coefficient(q.wavelengths[None, :], fv[:, None])
    tau_before = np.vstack([np.zeros((1, q.n_nodes)), np.cumsum(kappa * ds[:, None], axis=0)[:-1]])
    dL = (
        np.exp(-tau_before)
        * -np.expm1(-kappa * ds[:, None])
        * rad.planck_radiance(q.wavelengths[None, :], T_s[:, None])
    )
    for k in range(len(bands)):
        expected = np.sum(q.weights[k] * np.sum(dL * mid[:, None], axis=0)) / np.sum(q.weights[k] * np.sum(dL, axis=0))
        # the kernel's 0.25-voxel (0.25 mm) midpoint steps, O(h^2): 0.05-0.15 um measured at three heights on this
        # 16 mm plume (0.2-0.6 um at 0.5 voxel, 0.6-3 um at 1 voxel); 1 um bounds it with the float32 sums
        assert float(np.array(s_ours[k])[0]) == pytest.approx(expected, abs=1e-6)
