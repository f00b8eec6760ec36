"""Targets and plate temperature maps as rendered: the texture convention and the cavity disc."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.scenes.material_presets import material_preset
from pyrosynth.scenes.objects import Plate
from pyrosynth.scenes.targets import BlackbodyCavity, celsius_to_kelvin
from pyrosynth.scenes.temperature_maps import hot_spot_temperature_map, map_temperature_at
from pyrosynth.sim.physics import radiometry as rad
from pyrosynth.sim.physics.spectral import SpectralQuadrature, load_band_set


def test_plate_temperature_map_renders_as_the_ground_truth_reads_it(mi):
    """Pixel radiance inverts to the temperature that pyrosynth.scenes.temperature_maps.map_temperature_at gives there."""
    from pyrosynth.sim.mitsuba.render import render_bands
    from pyrosynth.sim.mitsuba.scene import _plate_dict

    size = (0.2, 0.1)
    tmap = hot_spot_temperature_map(700.0, 1100.0, center_uv=(0.3, 0.6), sigma=0.02, size=size, resolution=(40, 20))
    p = Plate(
        name="p",
        center=(0, 0, 0),
        size=size,
        material=material_preset("black_coating"),
        temperature_map=tmap,
        temperature=float(tmap.mean()),
        normal=(0, -1, 0),
    )
    res = (80, 40)  # pixels of 2.5 mm; the camera looks along +y, image columns along +x (u), rows down -z (v)
    scene = {
        "type": "scene",
        "integrator": {"type": "thermal_transfer", "max_depth": 1},
        "p": _plate_dict(mi, p),
        "sensor": {
            "type": "orthographic",
            "to_world": mi.ScalarTransform4f()
            .look_at(origin=[0, -1, 0], target=[0, 0, 0], up=[0, 0, 1])
            .scale([0.1, 0.1, 1.0]),
            "film": {"type": "hdrfilm", "width": res[0], "height": res[1]},
        },
    }
    bands = load_band_set("ingaas")
    ch = bands["NIR"]
    img = render_bands(mi.load_dict(scene), SpectralQuadrature(bands=bands, nodes_per_band=8), spp=256, seed=2)[..., 0]
    inv = rad.BandInverter(wavelength=ch.wavelength, response=ch.response)
    TR = inv(img / 0.95)  # black_coating: grey ε = 0.95
    # expected: the map read at 8 × 8 sub-samples per pixel, averaged in radiance (L(T) tabulated every 0.05 K)
    sub = (np.arange(8) + 0.5) / 8
    u = ((np.arange(res[0])[:, None] + sub) / res[0]).ravel()
    v = 1.0 - ((np.arange(res[1])[:, None] + sub) / res[1]).ravel()  # row 0 at the top: v = 1
    U, V = np.meshgrid(u, v)
    T_grid = np.arange(690.0, 1110.0, 0.05)
    L_grid = rad.band_radiance(T_grid, ch.wavelength, ch.response)
    L = np.interp(map_temperature_at(tmap, U, V), T_grid, L_grid)
    expected = inv(L.reshape(res[1], 8, res[0], 8).mean(axis=(1, 3)))
    # 256 jittered rays per 2.5 mm pixel, within which T varies by up to ~30 K: σ ≈ 0.6 K, 5σ = 3 K
    np.testing.assert_allclose(TR, expected, atol=3.0)
    assert np.sqrt(np.mean((TR - expected) ** 2)) < 0.5  # and unbiased on average
    r, c = np.unravel_index(np.argmax(TR), TR.shape)
    assert (c + 0.5) / res[0] == pytest.approx(0.3, abs=1.5 / res[0]) and 1 - (r + 0.5) / res[1] == pytest.approx(
        0.6, abs=1.5 / res[1]
    )


def test_cavity_aperture_is_a_disc_of_the_effective_emissivity(mi):
    from pyrosynth.sim.mitsuba.render import render_bands
    from pyrosynth.sim.mitsuba.scene import _cavity_dict

    cav = BlackbodyCavity(
        name="bb", center=(0, 0, 0), temperature=celsius_to_kelvin(1000.0), setpoint_degC=1000.0, facing=(0, -1, 0)
    )
    res = 50  # 1 mm pixels over 50 mm: the 25 mm aperture covers π 12.5² ≈ 491 pixels
    scene = {
        "type": "scene",
        "integrator": {"type": "thermal_transfer", "max_depth": 1},
        "bb": _cavity_dict(mi, cav),
        "sensor": {
            "type": "orthographic",
            "to_world": mi.ScalarTransform4f()
            .look_at(origin=[0, -1, 0], target=[0, 0, 0], up=[0, 0, 1])
            .scale([0.025, 0.025, 1.0]),
            "film": {"type": "hdrfilm", "width": res, "height": res},
        },
    }
    bands = load_band_set("rgb_raytrix")
    img = render_bands(mi.load_dict(scene), SpectralQuadrature(bands=bands, nodes_per_band=8), spp=16, seed=1)
    for k, ch in enumerate(bands.channels):
        full = cav.emissivity * float(ch.band_radiance(cav.temperature))
        inside = img[..., k] > 0.999 * full
        assert img[..., k].max() == pytest.approx(full, rel=1e-4)
        # area: the disc's area in pixels (edge pixels partial): total signal / full = π r² / pixel area
        assert img[..., k].sum() / full == pytest.approx(np.pi * 12.5**2, rel=0.01)  # 16 spp on ~80 edge pixels
        assert inside.sum() < np.pi * 12.5**2
