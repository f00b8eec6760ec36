"""The stereo-NIR paper's angle experiment, rendered: the silver-painted copper plate's apparent
(band brightness) temperature rises with the observation angle, the flat blackbody's does not.

Nine plates of each material, turned 0–80° in 10° steps, are rendered in one scene by an
orthographic InGaAs camera (one kernel for all angles).  Oracles: the Fresnel closed form
∫ S ε(λ, θ) B(T) dλ for every plate, and the paper's trends (its Figs. 5 and 7).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate

from pyrosynth.scenes.material_presets import material_preset
from pyrosynth.scenes.objects import Plate
from pyrosynth.sim.physics import radiometry as rad
from pyrosynth.sim.physics.emissivity import directional_emissivity
from pyrosynth.sim.physics.spectral import SpectralQuadrature, load_band_set

ANGLES = np.arange(0.0, 81.0, 10.0)
T = 633.15  # 360 °C, the paper's blackbody set-point


def test_silver_painted_plate_brightness_temperature_rises_with_angle(mi):
    from pyrosynth.sim.mitsuba.render import render_bands
    from pyrosynth.sim.mitsuba.scene import _plate_dict

    plates = []
    for row, preset in ((0.05, "flat_blackbody"), (-0.05, "silver_painted_copper")):
        for k, a in enumerate(ANGLES):
            c = (-0.4 + 0.1 * k, 0.0, row)
            plates.append(
                Plate(
                    name=f"{preset}_{k}",
                    center=c,
                    size=(0.06, 0.06),
                    material=material_preset(preset),
                    temperature=T,
                    facing=(c[0], -1.0, c[2]),
                    angle_deg=float(a),
                )
            )
    scene = {
        "type": "scene",
        "integrator": {"type": "thermal_transfer", "max_depth": 1},
        "sensor": {
            "type": "orthographic",
            # orthographic: film x spans ±0.5 m, y ±0.5/aspect = ±0.1 m; 2.5 mm pixels
            "to_world": mi.ScalarTransform4f()
            .look_at(origin=[0, -1, 0], target=[0, 0, 0], up=[0, 0, 1])
            .scale([0.5, 0.5, 1.0]),
            "film": {"type": "hdrfilm", "width": 400, "height": 80, "rfilter": {"type": "box"}},
        },
    }
    for i, p in enumerate(plates):
        scene[f"p{i:02d}"] = _plate_dict(mi, p)
    bands = load_band_set("ingaas")
    ch = bands["NIR"]
    img = render_bands(mi.load_dict(scene), SpectralQuadrature(bands=bands, nodes_per_band=8), spp=1)[..., 0]
    # the pixel holding each plate centre (a plate at 80° still covers > 4 pixels across): looking along +y
    # with +z up, image columns run along +x and rows down -z
    cols = np.floor((np.array([p.center[0] for p in plates]) + 0.5) / 0.0025).astype(int)
    rows = np.floor((0.1 - np.array([p.center[2] for p in plates])) / 0.0025).astype(int)
    L = img[rows, cols]
    inverter = rad.BandInverter(wavelength=ch.wavelength, response=ch.response)
    TR = inverter(L)
    bb, silver = TR[:9], TR[9:]
    x, w = rad.band_nodes(ch.wavelength, ch.response)  # 4-point Gauss–Legendre per table interval
    for i, (p, Lp) in enumerate(zip(plates, L)):
        mu = np.cos(np.radians(p.angle_deg))
        exact = w @ (directional_emissivity(p.material, x, mu) * rad.planck_radiance(x, T))
        assert Lp == pytest.approx(exact, rel=2e-4)  # float32 Fresnel kernel, 8 Gauss–Christoffel nodes
        if i in (9, 17):  # anchor the Gauss–Legendre oracle on scipy's adaptive quadrature (0° and 80°)
            g = lambda lam: (
                directional_emissivity(p.material, lam, mu)
                * rad.planck_radiance(lam, T)
                * np.interp(lam, ch.wavelength, ch.response)
            )
            ref = sum(integrate.quad(g, a, b, epsrel=1e-11)[0] for a, b in zip(ch.wavelength[:-1], ch.wavelength[1:]))
            assert exact == pytest.approx(ref, rel=1e-9)
    # flat blackbody: isotropic, T_R = inverse of 0.97 B(633.15 K), the same at every angle
    np.testing.assert_allclose(bb, inverter(0.97 * float(ch.band_radiance(T))), atol=0.01)  # 1e-5 relative radiance
    # silver paint: T_R rises monotonically with angle, by > 5 K from 0 to 80°, and stays below T
    assert np.all(np.diff(silver) > 0) and silver[-1] - silver[0] > 5.0 and silver.max() < T
