"""Two-colour ratio temperature: the Wien form, the exact band form, and the grey-soot bias."""

from __future__ import annotations

import numpy as np
import pytest
from _lab import PAPER_WAVELENGTHS, RGB, RGB_CAMERA, SET_POINTS_K, T_EXPOSURE, local_effective_wavelength, rgb_camera
from scipy.optimize import brentq

from pyrosynth.recon.lab_data import Frame
from pyrosynth.recon.methods import MethodInputs
from pyrosynth.recon.ratio import BandRatioInverter, grey_ratio_temperature, ratio_temperature_Wien
from pyrosynth.recon.registry import calibrate_camera, run_method
from pyrosynth.sim.physics.constants import C1L, C2
from pyrosynth.sim.physics.radiometry import planck_radiance

L1, L2 = PAPER_WAVELENGTHS["R"], PAPER_WAVELENGTHS["G"]
BETWEEN_K = np.arange(800.0, 1001.0, 10.0) + 273.15
ALPHA_SOOT = 1.39  # Hottel–Broughton's visible soot exponent


def soot_emissivity(alpha, eps_at_1um=0.2):
    """ε(λ) = ε₀ (λ / 1 µm)^−α, below 1 over the RGB band for the defaults."""
    return lambda lam: eps_at_1um * (lam / 1e-6) ** (-alpha)


def wien(lam, T):
    return C1L / lam**5 * np.exp(-C2 / (lam * T))


def inputs_for(cam, T, calibration, emissivity=None, t=T_EXPOSURE):
    frame = Frame(signals={c: cam.body(c, T, t, emissivity) for c in ("R", "G", "B")}, integration_time=t)
    return MethodInputs(frame=frame, camera=RGB_CAMERA, calibration=calibration)


@pytest.fixture(scope="module")
def calibrations():
    series = rgb_camera().series(SET_POINTS_K, T_EXPOSURE)
    return {
        "cubic": calibrate_camera("cubic_greylevel", series, RGB_CAMERA),
        "band": calibrate_camera("band_response", series, RGB_CAMERA),
    }


# --------------------------------------------------------------------------- formulas


def test_wien_form_is_exact_on_wien_radiances():
    T = np.array([800.0, 1500.0, 2500.0])
    eps1, eps2 = 0.3, 0.45
    got = ratio_temperature_Wien(
        eps1 * wien(L1, T), eps2 * wien(L2, T), L1, L2, alpha=-np.log(eps1 / eps2) / np.log(L1 / L2)
    )
    # eq. 16 inverts Wien's law algebraically: round-off only
    np.testing.assert_allclose(got, T, rtol=1e-12)
    grey = ratio_temperature_Wien(wien(L2, T), wien(L1, T), L2, L1)  # either order
    np.testing.assert_allclose(grey, T, rtol=1e-12)


def test_wien_form_on_planck_radiances_errs_by_the_wien_approximation():
    T = np.array([1000.0, 2000.0, 3000.0])
    got = ratio_temperature_Wien(planck_radiance(L1, T), planck_radiance(L2, T), L1, L2)
    # Planck = Wien/(1 − e^(−x)); the log-ratio error is ln((1−e^(−x₂))/(1−e^(−x₁))), x = c₂/(λT)
    x1, x2 = C2 / (L1 * T), C2 / (L2 * T)
    dlog = np.log(-np.expm1(-x2)) - np.log(-np.expm1(-x1))
    expected = C2 * (1 / L2 - 1 / L1) / (C2 * (1 / L2 - 1 / L1) / T + dlog)
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    assert np.max(np.abs(got[:2] / T[:2] - 1)) < 1e-5  # small up to 2000 K (2.3e-4 at 3000 K)


@pytest.mark.parametrize("T", [1200.0, 1800.0, 2400.0])
def test_grey_assumption_bias_matches_closed_form_for_monochromatic_channels(T):
    eps = soot_emissivity(ALPHA_SOOT)
    T_grey = ratio_temperature_Wien(eps(L1) * wien(L1, T), eps(L2) * wien(L2, T), L1, L2)
    # closed form derived in pyrosynth.recon.ratio: 1/T_grey − 1/T = −α ln(λ1/λ2) λ1λ2/(c2(λ1−λ2)),
    # written out here independently of the library
    inv = 1 / T - ALPHA_SOOT * np.log(L1 / L2) * L1 * L2 / (C2 * (L1 - L2))
    assert T_grey == pytest.approx(1 / inv, rel=1e-12)
    assert grey_ratio_temperature(T, L1, L2, ALPHA_SOOT) == pytest.approx(1 / inv, rel=1e-12)
    assert T_grey > T  # grey assumption on soot reads high


def test_band_ratio_inverter_agrees_with_a_root_finder():
    for alpha in (0.0, ALPHA_SOOT):
        inv = BandRatioInverter(channel_1=RGB_CAMERA["R"], channel_2=RGB_CAMERA["G"], alpha=alpha)
        for T in (700.0, 1234.5, 2100.0, 4000.0):
            r = float(inv.band_ratio(T))
            root = brentq(lambda x: float(inv.band_ratio(x)) - r, 400.0, 6000.0, xtol=1e-12, rtol=1e-15)
            # the spline on 2048 nodes in 1/T interpolates to < 1e-9 relative (root: 1e-15)
            assert float(inv(r)) == pytest.approx(root, rel=1e-9)


# --------------------------------------------------------------------------- methods on a synthetic camera


@pytest.mark.parametrize("method, cal", [("ratio_Wien", "cubic"), ("ratio_Wien", "band"), ("ratio_band", "band")])
@pytest.mark.parametrize("T", [SET_POINTS_K, BETWEEN_K], ids=["set-points", "between"])
def test_noise_free_blackbody_ratio_temperature_within_0p5_percent(calibrations, method, cal, T):
    r = run_method(method, inputs_for(rgb_camera(), T, calibrations[cal]))
    err = np.abs(r.temperature / T - 1)
    # the requirement is 0.5 %.  Measured: cubic fit + Wien ≤ 0.35 % (at 800 °C, the
    # cubic's residual amplified ~30× by the ratio); band model + Wien ~3e-9 (Wien vs Planck);
    # exact band ratio: round-off
    assert np.max(err) < 5e-3
    if method == "ratio_band":
        assert np.max(err) < 1e-9


@pytest.mark.parametrize("eps", [1.0, 0.6, 0.3, 0.1])
def test_ratio_band_is_independent_of_grey_emissivity(calibrations, eps):
    T = BETWEEN_K
    inp = inputs_for(rgb_camera(), T, calibrations["band"], lambda lam: np.full(lam.shape, eps))
    # the formula, not the signal threshold (tested below), is under test: threshold off
    r = run_method("ratio_band", inp, min_signal_fraction=0.0)
    # ε cancels exactly in L_R/L_G: round-off of the band integrals and the spline
    np.testing.assert_allclose(r.temperature, T, rtol=1e-9)


@pytest.mark.parametrize("eps", [0.6, 0.3])
def test_ratio_wien_grey_dependence_matches_first_order_prediction(calibrations, eps):
    """The Wien form is *not* ε-independent for band channels; the shift is what theory predicts.

    I_k = B_λ(λ_k, T_b,k) with the band brightness temperature T_b,k, and to first order
    ln I_k = ln B_λ(λ_k, T) + (λ_e,k/λ_k) ln ε (λ_e: local effective wavelength), so
    1/T_ratio − 1/T = (λ_e1/λ1 − λ_e2/λ2) ln ε / (c₂ (1/λ2 − 1/λ1))  (> 0: it reads low).
    """
    T = np.array([1123.15, 1173.15, 1223.15, 1273.15])
    r = run_method("ratio_Wien", inputs_for(rgb_camera(), T, calibrations["band"], lambda lam: np.full(lam.shape, eps)))
    le1 = np.array([local_effective_wavelength(RGB["R"], x) for x in T])
    le2 = np.array([local_effective_wavelength(RGB["G"], x) for x in T])
    d_inv = (le1 / L1 - le2 / L2) * np.log(eps) / (C2 * (1 / L2 - 1 / L1))
    measured = 1 / r.temperature - 1 / T
    # first order in ln ε, λ_e taken at T (not between T_b and T): agreement within 10 % of the shift
    np.testing.assert_allclose(measured, d_inv, rtol=0.1)
    assert np.all(r.temperature < T)  # it reads low, by ~1.5 % at ε = 0.3
    cubic = run_method(
        "ratio_Wien", inputs_for(rgb_camera(), T, calibrations["cubic"], lambda lam: np.full(lam.shape, eps))
    )
    # the paper's pipeline (cubic eq. 18 + eq. 19) adds its fit residual: measured ≤ 2.0 % at ε = 0.3
    assert np.all(np.abs(cubic.temperature / T - 1) < 0.03)


def test_grey_soot_assumption_biases_upward_by_the_closed_form(calibrations):
    T = np.array([1100.0, 1273.15])  # inside the calibration range, so the signals are valid
    soot = soot_emissivity(ALPHA_SOOT)
    inp = inputs_for(rgb_camera(), T, calibrations["band"], soot)
    grey = run_method("ratio_band", inp).temperature
    known = run_method("ratio_band", inp, alpha=ALPHA_SOOT).temperature
    # with α known the band form is exact (same band integral both ways; spline < 1e-9)
    np.testing.assert_allclose(known, T, rtol=1e-9)
    # the closed form with the bands' local effective wavelengths predicts the bias to first order
    le = [[local_effective_wavelength(RGB[c], x) for x in T] for c in ("R", "G")]
    predicted = np.array([grey_ratio_temperature(x, a, b, ALPHA_SOOT) for x, a, b in zip(T, *le)]).ravel()
    assert np.all(grey > T + 50)  # upward, by 6.6 % (1100 K) to 7.7 % (1273 K)
    # measured agreement 1.0 % of the bias; 3 % allows for the band's emissivity weighting
    # not being exactly its temperature sensitivity (both enter the first-order closed form)
    np.testing.assert_allclose(grey - T, predicted - T, rtol=0.03)


def test_low_signal_pixels_are_nan_with_the_documented_threshold(calibrations):
    cam = rgb_camera()
    cal = calibrations["band"]
    # grey bodies at the coolest set-point (800 °C) with ε around the threshold
    eps = np.array([[0.05, 0.09, 0.11, 0.5]])
    frame = Frame(
        signals={c: eps * cam.body(c, SET_POINTS_K[0], T_EXPOSURE) for c in "RGB"}, integration_time=T_EXPOSURE
    )
    inp = MethodInputs(frame=frame, camera=RGB_CAMERA, calibration=cal)
    # threshold: net rate below 0.1 × the coolest set-point's rate (DEFAULT_MIN_SIGNAL_FRACTION) → NaN
    r = run_method("ratio_band", inp)
    np.testing.assert_array_equal(r.valid, [[False, False, True, True]])
    r = run_method("ratio_band", inp, min_signal_fraction=0.0)
    np.testing.assert_allclose(r.temperature, SET_POINTS_K[0], rtol=1e-9)


def test_saturated_and_dark_pixels_are_nan(calibrations):
    cam = rgb_camera()
    sig = {c: np.array([cam.body(c, 1200.0, T_EXPOSURE), 4095.0, 0.0]) for c in "RGB"}
    frame = Frame(signals=sig, integration_time=T_EXPOSURE, saturation_dn=4095.0)
    r = run_method("ratio_Wien", MethodInputs(frame=frame, camera=RGB_CAMERA, calibration=calibrations["band"]))
    np.testing.assert_array_equal(r.valid, [True, False, False])
    assert r.temperature[0] == pytest.approx(1200.0, rel=1e-6)


def test_image_shaped_inputs_keep_their_shape(calibrations):
    T = np.linspace(1080.0, 1270.0, 12).reshape(3, 4)
    r = run_method("ratio_band", inputs_for(rgb_camera(), T, calibrations["band"]))
    assert r.temperature.shape == (3, 4)
    np.testing.assert_allclose(r.temperature, T, rtol=1e-9)


def test_ratio_bad_inputs():
    with pytest.raises(ValueError, match="must differ"):
        ratio_temperature_Wien(1.0, 1.0, L1, L1)
    with pytest.raises(ValueError, match="nanometres passed"):
        ratio_temperature_Wien(1.0, 1.0, 610.0, 530.0)
    with pytest.raises(ValueError, match="degrees Celsius"):
        grey_ratio_temperature(-10.0, L1, L2, 1.0)
    with pytest.raises(ValueError, match="broadcast"):
        ratio_temperature_Wien(np.ones(3), np.ones(4), L1, L2)
    assert np.isnan(ratio_temperature_Wien(-1.0, 1.0, L1, L2))
