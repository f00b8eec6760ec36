"""The Dr.Jit twins against their NumPy versions (float32 kernels: ~1e-6 relative)."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.scenes.fields import SootOptics
from pyrosynth.scenes.material_tables import material_from_dict
from pyrosynth.sim.physics import fresnel, radiometry
from pyrosynth.sim.physics.emissivity import directional_emissivity


def test_planck(mi):
    from pyrosynth.sim.mitsuba import drjit_physics as drp

    lam = np.repeat([450e-9, 650e-9, 1.1e-6, 1.6e-6], 50)
    T = np.tile(np.geomspace(500, 4000, 50), 4)
    got = np.array(drp.planck_radiance(mi.Float(lam), mi.Float(T)))
    np.testing.assert_allclose(got, radiometry.planck_radiance(lam, T), rtol=2e-5)  # float32 exp of x ≤ 64
    # float node, array temperature (the renderer's band mode)
    got = np.array(drp.planck_radiance(650e-9, mi.Float(T[:50])))
    np.testing.assert_allclose(got, radiometry.planck_radiance(650e-9, T[:50]), rtol=2e-5)
    assert drp.planck_radiance(650e-9, 1500.0) == pytest.approx(
        float(radiometry.planck_radiance(650e-9, 1500.0)), rel=1e-14
    )
    assert float(np.array(drp.planck_radiance(650e-9, mi.Float([0.0])))[0]) == 0.0


def test_one_minus_exp_neg(mi):
    from pyrosynth.sim.mitsuba import drjit_physics as drp

    x = np.concatenate([np.geomspace(1e-9, 1e-3, 40), np.geomspace(1e-3, 30, 40)])
    got = np.array(drp.one_minus_exp_neg(mi.Float(x)))
    np.testing.assert_allclose(got, -np.expm1(-x), rtol=1e-6)  # float32: < 1e-6 relative everywhere


def test_slab_moment_fraction_against_quadrature(mi):
    """h(x) = x ∫₀¹ v e^(−xv) dv (the first moment of a uniform slab's emission over its thickness) by scipy's
    adaptive quadrature, on both sides of the series/closed-form switch at x = 0.5."""
    from scipy import integrate

    from pyrosynth.sim.mitsuba import drjit_physics as drp

    x = np.concatenate([np.geomspace(1e-7, 0.5, 40), [0.4999, 0.5, 0.5001], np.geomspace(0.5, 80.0, 40)])
    expected = np.array([xi * integrate.quad(lambda v, a=xi: v * np.exp(-a * v), 0.0, 1.0)[0] for xi in x])
    got = np.array(drp.slab_moment_fraction(mi.Float(x)))
    np.testing.assert_allclose(got, expected, rtol=2e-6)  # float32 closed form above 0.5: < 2e-6 relative
    assert float(np.array(drp.slab_moment_fraction(mi.Float([0.0])))[0]) == 0.0


def test_fresnel(mi):
    from pyrosynth.sim.mitsuba import drjit_physics as drp

    c = np.linspace(0.0, 1.0, 101)
    for n, k in [(0.05, 7.0), (1.5, 0.0), (2.9, 3.0), (0.3, 9.0)]:
        got = np.array(drp.fresnel_reflectance(mi.Float(c), n, k))
        np.testing.assert_allclose(got, fresnel.fresnel_reflectance(c, n, k), rtol=1e-5, atol=2e-6)


MATERIALS = [
    {"type": "grey", "emissivity": 0.37},
    {"type": "diffuse", "wavelength_nm": [400, 900, 1700], "emissivity": [0.2, 0.5, 0.9]},
    {"type": "conductor", "nk": "Cu"},
    {"type": "conductor", "n": 0.4, "k": 5.0},
    {"type": "dielectric", "n": 1.6},
    {
        "type": "tabulated",
        "wavelength_nm": [500, 1000, 1600],
        "angle_deg": [0, 40, 70, 85],
        "emissivity": [[0.3, 0.35, 0.45, 0.6], [0.2, 0.22, 0.3, 0.5], [0.1, 0.12, 0.2, 0.4]],
    },
]


@pytest.mark.parametrize("spec", MATERIALS, ids=lambda s: s["type"])
def test_material_kernel_matches_numpy(mi, spec):
    from pyrosynth.sim.mitsuba.plugins.material_kernel import MaterialKernel

    m = material_from_dict(spec)
    k = MaterialKernel(m)
    cos = np.linspace(0.05, 1.0, 64)
    for lam in (480e-9, 700.5e-9, 1234e-9, 1650e-9):
        ref = directional_emissivity(m, lam, cos)
        node = k.emissivity(lam, mi.Float(cos))
        arr = k.emissivity(mi.Float(np.full_like(cos, lam)), mi.Float(cos))
        # node path: float64 host values, float32 angles; array path: 0.5 nm λ tables, 0.125° θ tables
        np.testing.assert_allclose(np.broadcast_to(np.array(node, dtype=float), cos.shape), ref, atol=2e-4)
        np.testing.assert_allclose(
            np.broadcast_to(np.array(arr), cos.shape), ref, atol=2e-3 if spec["type"] == "tabulated" else 2e-4
        )


def test_soot_factor(mi):
    from pyrosynth.sim.mitsuba.plugins.emissive_grid import soot_spectral_factor

    optics = SootOptics(e_m=0.3, alpha=1.39, reference_wavelength=650e-9)
    lam = np.array([450e-9, 650e-9, 1.3e-6])
    ref = optics.absorption_coefficient(lam, 1.0)
    got = np.array(soot_spectral_factor(mi.Float(lam), 0.3, 1.39, 650e-9))
    np.testing.assert_allclose(got, ref, rtol=1e-5)
    assert soot_spectral_factor(650e-9, 0.26, 1.0, 650e-9) == pytest.approx(6 * np.pi * 0.26 / 650e-9, rel=1e-14)
