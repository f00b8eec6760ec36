"""Radiometry against closed-form physics and independent quadrature."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate, optimize

from pyrosynth.sim.physics import radiometry as rad
from pyrosynth.sim.physics.constants import C1L, C2, SIGMA
from pyrosynth.sim.physics.spectral import load_band_set


@pytest.mark.parametrize("T", [300.0, 1000.0, 1800.0, 5800.0])
def test_planck_integrates_to_stefan_boltzmann(T):
    # ∫ L_λ dλ over (0, ∞) = σT⁴/π; substitute x = c₂/(λT) to integrate on a finite-looking range
    f = lambda lam: rad.planck_radiance(lam, T)
    peak = float(rad.wien_peak_wavelength(T))
    parts = [(0.05 * peak, 0.3 * peak), (0.3 * peak, 3 * peak), (3 * peak, 30 * peak), (30 * peak, 3000 * peak)]
    total = sum(integrate.quad(f, a, b, epsabs=0, epsrel=1e-12, limit=400)[0] for a, b in parts)
    tail = C1L / 3 * (T / C2) ** 4 * (C2 / (3000 * peak * T)) ** 3  # Rayleigh–Jeans tail beyond 3000 λmax
    # tolerance: quad's 1e-12 requests; below 0.05 λmax the integrand is < e^-99 (neglected)
    assert total + tail == pytest.approx(SIGMA * T**4 / np.pi, rel=1e-8)


@pytest.mark.parametrize("T", [500.0, 1300.0, 3000.0])
def test_wien_peak_is_maximum(T):
    res = optimize.minimize_scalar(
        lambda x: -rad.planck_radiance(x * 1e-6, T), bounds=(0.1, 20), method="bounded", options={"xatol": 1e-10}
    )
    # tolerance: the optimiser's xatol (1e-10 µm) relative to λmax (~1–6 µm)
    assert res.x * 1e-6 == pytest.approx(float(rad.wien_peak_wavelength(T)), rel=1e-7)
    assert float(rad.wien_peak_wavelength(1.0)) == pytest.approx(2.897771955e-3, rel=1e-9)  # CODATA 2018 b


def test_wien_approximation_error_matches_closed_form():
    lam, T = 1.0e-6, np.array([600.0, 1200.0, 2400.0])
    ratio = rad.wien_radiance(lam, T) / rad.planck_radiance(lam, T)
    # Wien/Planck = 1 − exp(−c₂/(λT)) exactly
    np.testing.assert_allclose(ratio, -np.expm1(-C2 / (lam * T)), rtol=1e-13)


@pytest.mark.parametrize("lam", [460e-9, 650e-9, 1.55e-6])
def test_brightness_temperature_round_trip(lam):
    T = np.geomspace(300.0, 6000.0, 50)
    for inv, fwd in (
        (rad.brightness_temperature, rad.planck_radiance),
        (rad.wien_brightness_temperature, rad.wien_radiance),
    ):
        np.testing.assert_allclose(inv(lam, fwd(lam, T)), T, rtol=1e-12)  # float64 round-off, well under 1e-9


@pytest.mark.parametrize("band_set", ["rgb_raytrix", "ingaas"])
def test_band_radiance_matches_scipy_quad(band_set):
    for ch in load_band_set(band_set).channels:
        for T in (800.0, 1500.0, 2500.0):
            g = lambda lam: rad.planck_radiance(lam, T) * np.interp(lam, ch.wavelength, ch.response)
            # adaptive quadrature on every table interval, where the integrand is smooth
            ref = sum(integrate.quad(g, a, b, epsrel=1e-13)[0] for a, b in zip(ch.wavelength[:-1], ch.wavelength[1:]))
            # tolerance: quad's requested 1e-13; our 4-point Gauss per table interval is exact to ~1e-13
            assert float(ch.band_radiance(T)) == pytest.approx(ref, rel=1e-9)


@pytest.mark.parametrize("band_set", ["rgb_raytrix", "ingaas"])
def test_band_brightness_temperature_round_trip(band_set):
    T = np.geomspace(400.0, 4000.0, 200)
    for ch in load_band_set(band_set).channels:
        L = ch.band_radiance(T)
        back = rad.band_brightness_temperature(L, ch.wavelength, ch.response)
        np.testing.assert_allclose(back, T, rtol=1e-9)  # the bound; Newton reaches ~1e-14


def test_band_radiance_with_emissivity_scales():
    ch = load_band_set("ingaas")["NIR"]
    assert float(ch.band_radiance(1000.0, 0.4)) == pytest.approx(0.4 * float(ch.band_radiance(1000.0)), rel=1e-14)


def test_planck_derivative_matches_finite_difference():
    lam, T = 900e-9, np.array([700.0, 1500.0])
    h = 1e-3
    fd = (rad.planck_radiance(lam, T + h) - rad.planck_radiance(lam, T - h)) / (2 * h)
    np.testing.assert_allclose(rad.planck_radiance_dT(lam, T), fd, rtol=1e-7)  # O(h²) central difference


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: rad.planck_radiance(650.0, 1000.0), "nanometres passed"),
        (lambda: rad.planck_radiance(650e-9, -5.0), "temperature must be finite and > 0 K"),
        (lambda: rad.planck_radiance(650e-9, 0.0), "> 0 K"),
        (lambda: rad.brightness_temperature(650e-9, -1.0), "radiance must be finite and > 0"),
        (lambda: rad.band_radiance(1000.0, [1, 2], [1, 1]), "nanometres passed"),
        (lambda: rad.planck_radiance(650e-18, 1000.0), "twice"),
    ],
)
def test_bad_input_names_parameter_and_unit(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_band_inverter_forward_table_matches_quadrature():
    ch = load_band_set("rgb_raytrix")["G"]
    inv = rad.BandInverter(wavelength=ch.wavelength, response=ch.response)
    T = np.geomspace(400.0, 6000.0, 500)
    # the dense spline reproduces the quadrature to better than 1e-9 (measured ~1e-11)
    np.testing.assert_allclose(inv.radiance(T), ch.band_radiance(T), rtol=1e-9)
    with pytest.raises(ValueError, match="outside the table range"):
        inv.radiance(100.0)
