"""Fresnel reflectance against the textbook real-arithmetic form and closed-form limits."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.sim.physics.fresnel import fresnel_emissivity, fresnel_reflectance


def _born_wolf(cos_t, n, k):
    """Independent form: Born & Wolf / Siegel–Howell a², b² parameterisation for an absorbing medium."""
    s2 = 1 - cos_t**2
    t = n**2 - k**2 - s2
    root = np.sqrt(t**2 + 4 * n**2 * k**2)
    a2 = 0.5 * (root + t)
    b2 = 0.5 * (root - t)
    a = np.sqrt(a2)
    rs = (a2 + b2 - 2 * a * cos_t + cos_t**2) / (a2 + b2 + 2 * a * cos_t + cos_t**2)
    sin_tan = s2 / np.where(cos_t > 0, cos_t, 1e-300)
    rp = rs * (a2 + b2 - 2 * a * sin_tan + sin_tan**2) / (a2 + b2 + 2 * a * sin_tan + sin_tan**2)
    return 0.5 * (rs + rp)


@pytest.mark.parametrize("n, k", [(0.05, 7.0), (1.2, 7.2), (2.9, 3.0), (1.5, 0.0), (3.5, 0.1)])
def test_matches_born_wolf(n, k):
    c = np.linspace(0.01, 1.0, 200)
    np.testing.assert_allclose(fresnel_reflectance(c, n, k), _born_wolf(c, n, k), rtol=1e-10, atol=1e-14)


def test_normal_incidence_and_grazing():
    n, k = 2.0, 3.0
    assert fresnel_reflectance(1.0, n, k) == pytest.approx(((n - 1) ** 2 + k**2) / ((n + 1) ** 2 + k**2), rel=1e-14)
    assert fresnel_reflectance(0.0, n, k) == pytest.approx(1.0, abs=1e-14)


def test_dielectric_brewster_angle_has_zero_p_reflectance():
    n = 1.5
    theta_b = np.arctan(n)
    # at Brewster's angle R_p = 0, so R = R_s/2 with R_s = ((cos − n cos_t)/(cos + n cos_t))²
    c = np.cos(theta_b)
    ct = np.sqrt(1 - (np.sin(theta_b) / n) ** 2)
    rs = ((c - n * ct) / (c + n * ct)) ** 2
    assert fresnel_reflectance(c, n) == pytest.approx(rs / 2, rel=1e-12)


def test_metal_emissivity_rises_with_angle_then_falls():
    c = np.cos(np.radians(np.arange(0, 90, 1.0)))
    eps = fresnel_emissivity(c, 0.3, 6.0)  # silver-like in the NIR
    peak = int(np.argmax(eps))
    assert 70 <= peak <= 89 and np.all(np.diff(eps[: peak + 1]) > 0)


def test_against_mitsuba_fresnel_conductor(mi):
    """Independent implementation: Mitsuba's own fresnel_conductor (C++)."""
    import drjit as dr

    c = np.linspace(0.02, 1.0, 50)
    for n, k in [(0.2, 3.5), (1.1, 6.0), (2.5, 3.4)]:
        ref = mi.fresnel_conductor(mi.Float(c), dr.scalar.Complex2f(n, k))
        np.testing.assert_allclose(fresnel_reflectance(c, n, k), np.array(ref), rtol=2e-5)  # float32 in Mitsuba
