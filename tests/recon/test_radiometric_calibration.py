"""Blackbody calibration models: they fit and invert consistently, and recover T on a linear camera."""

from __future__ import annotations

import numpy as np
import pytest
from _lab import NIR_CAMERA, RGB_CAMERA, SET_POINTS_K, T_EXPOSURE, nir_camera, rgb_camera

from pyrosynth.recon.lab_data import BlackbodySeries
from pyrosynth.recon.nir_calibration import ExtendedWavelengthModel, PolynomialModel, PowerModel
from pyrosynth.recon.registry import CALIBRATION_MODELS, calibrate_camera, fit_calibration
from pyrosynth.sim.physics.constants import C2
from pyrosynth.sim.physics.radiometry import band_radiance, brightness_temperature, planck_radiance

NIR = NIR_CAMERA["NIR"]
#: Temperatures between the set-points, 800–1000 °C every 10 °C [K].
BETWEEN_K = np.arange(800.0, 1001.0, 10.0) + 273.15


def nir_series(T=SET_POINTS_K, t=1e-4, **kw):
    return nir_camera(**kw).series(T, t)


# --------------------------------------------------------------------------- self-consistency


@pytest.mark.parametrize("name", ["cubic_greylevel", "band_response", "power", "ew2", "ew3"])
def test_signal_and_temperature_are_inverses(name):
    cam = rgb_camera() if name == "cubic_greylevel" else nir_camera()
    ch = RGB_CAMERA["R"] if name == "cubic_greylevel" else NIR
    t = T_EXPOSURE if name == "cubic_greylevel" else 1e-4
    model = fit_calibration(name, cam.series(SET_POINTS_K, t), ch)
    T = np.linspace(1080.0, 1270.0, 11)
    back = model.temperature(model.signal(T, t), t)
    # both directions are closed forms or Newton-polished roots: float64 round-off only
    np.testing.assert_allclose(back, T, rtol=1e-10)


def test_extended_wavelength_fit_recovers_its_own_coefficients():
    truth = ExtendedWavelengthModel(
        channel="NIR", log_D=30.0, a=(7.5e5, 2.0e7, -4.0e9), temperature_range=(800.0, 1300.0), rate_range=(1.0, 2.0)
    )
    T = np.linspace(800.0, 1300.0, 9)
    t = np.geomspace(1e-5, 1e-3, 9)
    series = BlackbodySeries(temperature=T, integration_time=t, signals={"NIR": truth.signal(T, t)})
    fit = fit_calibration("ew3", series, NIR)
    # exact data, 4 unknowns, 9 equations, conditioned design: recovery to ~1e-9 relative
    assert fit.log_D == pytest.approx(truth.log_D, rel=1e-10)
    np.testing.assert_allclose(fit.a, truth.a, rtol=1e-6)


def test_power_fit_recovers_its_own_coefficients():
    T = np.linspace(600.0, 1250.0, 8)
    t = np.geomspace(1e-5, 1e-2, 8)[::-1]
    truth = PowerModel(channel="NIR", log_a=6.5, b=-0.02, c=-0.05, rate_range=(1.0, 2.0))
    series = BlackbodySeries(temperature=T, integration_time=t, signals={"NIR": truth.signal(T, t)})
    fit = fit_calibration("power", series, NIR)
    # exact power-law data: the log-linear start is already the answer, LM keeps it
    assert (fit.log_a, fit.b, fit.c) == pytest.approx((truth.log_a, truth.b, truth.c), rel=1e-9)


def test_polynomial_fit_reproduces_polynomial_data():
    rng = np.random.default_rng(3)
    I = rng.uniform(1000, 12000, 30)
    t = rng.uniform(1e-5, 1e-3, 30)
    a, b = (500.0, 300.0, -40.0, 6.0, -0.5), (20.0, -8.0, 2.0, -0.3)
    truth = PolynomialModel(
        channel="NIR",
        a=a,
        b=b,
        signal_scale=12000.0,
        time_scale=1e-3,
        signal_range=(1000.0, 12000.0),
        rate_range=(1.0, 2.0),
    )
    T = truth.temperature(I, t)
    fit = fit_calibration("polynomial", BlackbodySeries(temperature=T, integration_time=t, signals={"NIR": I}), NIR)
    # 9 unknowns, 30 exact equations: residual at round-off level
    np.testing.assert_allclose(fit.temperature(I, t), T, rtol=1e-9)


def test_band_response_fit_recovers_gain_and_offset():
    cam = nir_camera(offset_dn=100.0)
    raw = cam.series(SET_POINTS_K, 1e-4)
    series = BlackbodySeries(temperature=raw.temperature, integration_time=raw.integration_time, signals=raw.signals)
    model = fit_calibration("band_response", series, NIR)  # no dark given: the offset is fitted
    # exact linear data: least squares recovers gain and offset to round-off
    assert model.gain == pytest.approx(cam.gain["NIR"], rel=1e-10)
    assert model.offset == pytest.approx(100.0, abs=1e-7)


def test_cubic_fit_is_planck_at_the_channel_wavelength():
    cam = rgb_camera()
    series = cam.series(SET_POINTS_K, T_EXPOSURE)
    model = fit_calibration("cubic_greylevel", series, RGB_CAMERA["R"], full_scale_dn=4095.0)
    I = model.spectral_radiance(series.net("R"), T_EXPOSURE)
    # 5 points, 4 coefficients: the residual is what a cubic cannot follow; < 0.3 % here
    np.testing.assert_allclose(I, planck_radiance(610e-9, SET_POINTS_K), rtol=3e-3)
    assert model.wavelength == 610e-9


# --------------------------------------------------------------------------- accuracy on a linear camera


@pytest.mark.parametrize("name", ["band_response", "ew2", "ew3"])
@pytest.mark.parametrize("T", [SET_POINTS_K, BETWEEN_K], ids=["set-points", "between"])
def test_nir_radiance_temperature_of_noise_free_blackbody_within_0p2_percent(name, T):
    model = fit_calibration(name, nir_series(), NIR)
    net = nir_camera().body("NIR", T, 1e-4)
    err = model.temperature(net, 1e-4) / T - 1
    # the requirement: 0.2 %; band_response is exact (same physics), EW2/EW3 are
    # smooth 3-/4-parameter fits of a 5-point series (measured: ≤ 7.4e-6 and ≤ 1.9e-7 relative)
    assert np.max(np.abs(err)) < 2e-3
    if name == "band_response":
        assert np.max(np.abs(err)) < 1e-9  # same band integral both ways: round-off


def test_extended_wavelength_lies_inside_the_band():
    model = fit_calibration("ew3", nir_series(), NIR)
    lam = model.extended_wavelength(SET_POINTS_K)
    # λ_x = 1/(a0 + a1/T + a2/T²) is a "mean effective wavelength" of the 0.9–1.7 µm band
    assert np.all((lam > 0.9e-6) & (lam < 1.7e-6))


def test_ew_models_are_exact_for_a_monochromatic_wien_camera():
    lam = 1.55e-6
    T = SET_POINTS_K
    t = np.array([1e-4, 2e-4, 5e-4, 1e-3, 2e-3])
    I = 1e18 * t * np.exp(-C2 / (lam * T))  # Wien at one wavelength: eq. 9 with λ_x ≡ λ
    series = BlackbodySeries(temperature=T, integration_time=t, signals={"NIR": I})
    for name in ("ew2", "ew3"):
        m = fit_calibration(name, series, NIR)
        assert m.a[0] == pytest.approx(1 / lam, rel=1e-9)  # a0 = 1/λ, higher terms vanish
        np.testing.assert_allclose(m.temperature(I, t), T, rtol=1e-12)


def test_cubic_radiance_temperature_is_inverse_planck():
    cam = rgb_camera()
    model = fit_calibration("cubic_greylevel", cam.series(SET_POINTS_K, T_EXPOSURE), RGB_CAMERA["G"])
    net = cam.body("G", BETWEEN_K, T_EXPOSURE)
    I = model.spectral_radiance(net, T_EXPOSURE)
    np.testing.assert_allclose(model.temperature(net, T_EXPOSURE), brightness_temperature(530e-9, I), rtol=1e-13)
    # and the cubic follows the band between the set-points: measured ≤ 5.8e-4 relative (at
    # 800 °C, the end of the fit, where a cubic through 5 points deviates most); bound 1e-3
    np.testing.assert_allclose(model.temperature(net, T_EXPOSURE), BETWEEN_K, rtol=1e-3)


def test_calibrate_camera_fits_every_channel():
    cal = calibrate_camera("band_response", rgb_camera().series(SET_POINTS_K, T_EXPOSURE), RGB_CAMERA)
    assert set(cal) == {"R", "G", "B"}
    assert all(m.channel == k for k, m in cal.items())


def test_registry_lists_the_papers_models():
    assert CALIBRATION_MODELS.names() == ("cubic_greylevel", "band_response", "polynomial", "power", "ew2", "ew3")


# --------------------------------------------------------------------------- bad input


def test_negative_and_celsius_temperatures_are_refused():
    with pytest.raises(ValueError, match="degrees Celsius passed"):
        BlackbodySeries(temperature=[-20.0, 800.0], integration_time=1e-3, signals={"NIR": [1.0, 2.0]})
    with pytest.raises(ValueError, match="above -273.15"):
        BlackbodySeries.from_celsius(temperature_degC=[-300.0], integration_time=1e-3, signals={"NIR": [1.0]})
    s = BlackbodySeries.from_celsius(
        temperature_degC=[800.0, 850.0], integration_time=1e-3, signals={"NIR": [1.0, 2.0]}
    )
    np.testing.assert_allclose(s.temperature, [1073.15, 1123.15])


def test_mismatched_series_shapes_are_refused():
    with pytest.raises(ValueError, match="one value per set-point"):
        BlackbodySeries(temperature=SET_POINTS_K, integration_time=1e-3, signals={"NIR": [1.0, 2.0]})
    with pytest.raises(ValueError, match="integration_time"):
        BlackbodySeries(temperature=SET_POINTS_K, integration_time=[1e-3, 2e-3], signals={"NIR": np.ones(5)})
    with pytest.raises(ValueError, match="dark has no entry"):
        BlackbodySeries(temperature=SET_POINTS_K, integration_time=1e-3, signals={"NIR": np.ones(5)}, dark={"R": 0.0})


def test_models_refuse_what_they_cannot_fit():
    series = nir_series()
    with pytest.raises(ValueError, match="one integration time"):
        mixed = nir_camera().series(SET_POINTS_K, [1e-4, 1e-4, 2e-4, 2e-4, 3e-4])
        fit_calibration("cubic_greylevel", mixed, NIR)
    with pytest.raises(ValueError, match=">= 4 set-points"):
        fit_calibration("ew3", series.subset([0, 1, 2]), NIR)
    with pytest.raises(ValueError, match="must be > 0 DN"):
        neg = BlackbodySeries(temperature=SET_POINTS_K, integration_time=1e-4, signals={"NIR": np.arange(5.0) - 1})
        fit_calibration("ew2", neg, NIR)
    with pytest.raises(ValueError, match="unknown calibration model 'ew4'; available: cubic_greylevel"):
        fit_calibration("ew4", series, NIR)
    with pytest.raises(ValueError, match="has no option"):
        fit_calibration("ew3", series, NIR, degree=2)
    model = fit_calibration("cubic_greylevel", rgb_camera().series(SET_POINTS_K, T_EXPOSURE), RGB_CAMERA["R"])
    with pytest.raises(ValueError, match="holds for one exposure"):
        model.temperature(1000.0, 1e-3)


def test_out_of_range_signals_give_nan_not_an_error():
    model = fit_calibration("ew3", nir_series(), NIR)
    T = model.temperature(np.array([-5.0, 0.0, np.nan, 1e-9, 1e12]), 1e-4)
    # non-positive, NaN, and far outside the calibrated range ×1.25 → NaN
    assert np.all(np.isnan(T))
    band = fit_calibration("band_response", nir_series(), NIR)
    assert np.all(np.isnan(band.temperature(np.array([-5.0, np.nan]), 1e-4)))
    # band radiance inversion covers 250–6000 K: a plausible signal inverts
    assert np.isfinite(band.temperature(np.array([band.signal(900.0, 1e-4)]), 1e-4)).all()


def test_band_radiance_of_model_matches_sim():
    model = fit_calibration("band_response", nir_series(), NIR)
    L = model.band_radiance(nir_camera().body("NIR", 1200.0, 1e-4), 1e-4)
    c = NIR_CAMERA["NIR"]
    assert L == pytest.approx(band_radiance(1200.0, c.wavelength, c.response), rel=1e-12)


def test_nominal_camera_with_channels_replaces_only_the_named_ones():
    moved = RGB_CAMERA["G"].shifted(2e-9)
    cam = RGB_CAMERA.with_channels({"G": moved})
    assert cam.names == RGB_CAMERA.names and cam["G"] is moved
    assert all(cam[c] is RGB_CAMERA[c] for c in RGB_CAMERA.names if c != "G")
    with pytest.raises(ValueError, match="has no channel 'NIR'"):
        RGB_CAMERA.with_channels({"NIR": moved})
    with pytest.raises(ValueError, match="replacement for channel 'R' is named 'G'"):
        RGB_CAMERA.with_channels({"R": moved})


@pytest.mark.parametrize("shift_nm", [-3.0, 2.5])
def test_band_response_fit_finds_the_units_band_shift(shift_nm):
    """A unit whose R band sits ``shift_nm`` off the data sheet's: exact signals (gain, offset) of the moved band at
    the set-points; with ``fit_shift_nm`` the fit moves the data sheet's band back onto it (to 0.01 nm; the signals'
    growth with T is what tells) and then reads a 1600 K blackbody, outside the calibrated range, to 0.01 %; the
    data sheet's band as it is reads it ten times further off."""
    nominal = RGB_CAMERA["R"]
    unit = nominal.shifted(shift_nm * 1e-9)
    gain, offset, t = 3.0e4, 50.0, 1e-3
    T = np.array([800.0, 850.0, 900.0, 950.0, 1000.0]) + 273.15
    series = BlackbodySeries(
        temperature=T, integration_time=t, signals={"R": gain * t * unit.band_radiance(T) + offset}
    )
    fitted = fit_calibration("band_response", series, nominal, fit_shift_nm=8.0)
    assert fitted.band_shift_nm == pytest.approx(shift_nm, abs=0.01)
    assert fitted.gain == pytest.approx(gain, rel=1e-4)
    hot = gain * t * unit.band_radiance(np.array([1600.0])) + offset
    assert fitted.temperature(hot, t)[0] == pytest.approx(1600.0, rel=1e-4)
    plain = fit_calibration("band_response", series, nominal)
    assert plain.band_shift_nm == 0.0
    # the shift's cost without the fit: the gain and offset absorb most of it over the set-points, the rest shows
    # when the fit is extrapolated to 1600 K (~0.04 % per nm here), ten times what the fitted band leaves
    e_plain = abs(plain.temperature(hot, t)[0] / 1600.0 - 1)
    e_fit = abs(fitted.temperature(hot, t)[0] / 1600.0 - 1)
    assert e_plain > 2e-4 * abs(shift_nm) and e_plain > 10 * e_fit, (e_plain, e_fit)
    # a band 12 nm off, searched within 8 nm: the best shift sits at the edge, refused
    far = BlackbodySeries(
        temperature=T,
        integration_time=t,
        signals={"R": gain * t * nominal.shifted(12e-9).band_radiance(T) + offset},
    )
    with pytest.raises(ValueError, match="search's edge"):
        fit_calibration("band_response", far, nominal, fit_shift_nm=8.0)
    with pytest.raises(ValueError, match="fit_shift_nm must be"):
        fit_calibration("band_response", series, nominal, fit_shift_nm=-1.0)
    with pytest.raises(ValueError, match="needs >= 4 set-points"):
        fit_calibration(
            "band_response",
            BlackbodySeries(temperature=T[:3], integration_time=t, signals={"R": series.signals["R"][:3]}),
            nominal,
            fit_shift_nm=8.0,
        )


def test_band_shift_fit_refuses_set_points_that_cannot_pin_it():
    """One temperature at several exposures, a net signal of 0, and signals of a few DN with noise (growth the noise
    hides) are refused in one line, never turned into a shift."""
    nominal = RGB_CAMERA["R"]
    gain, t = 3.0e4, 1e-3
    one_T = np.full(5, 1173.15)
    same = BlackbodySeries(
        temperature=one_T,
        integration_time=np.array([1, 2, 3, 4, 5]) * 1e-4,
        signals={"R": gain * np.array([1, 2, 3, 4, 5]) * 1e-4 * nominal.band_radiance(one_T)},
    )
    with pytest.raises(ValueError, match="distinct set-point"):
        fit_calibration("band_response", same, nominal, fit_shift_nm=8.0)
    T = np.array([800.0, 850.0, 900.0, 950.0, 1000.0]) + 273.15
    zero = BlackbodySeries(temperature=T, integration_time=t, signals={"R": np.array([0.0, 1.0, 2.0, 3.0, 4.0])})
    with pytest.raises(ValueError, match="net signals > 0"):
        fit_calibration("band_response", zero, nominal, fit_shift_nm=8.0)
    L = nominal.band_radiance(T)
    faint = 24.0 * L / L.max() + np.random.default_rng(1).normal(0.0, 0.5, T.size)  # <= 24 DN, 0.5 DN noise
    noisy = BlackbodySeries(temperature=T, integration_time=t, signals={"R": faint})
    with pytest.raises(ValueError, match="pin the band shift only|search's edge"):
        fit_calibration("band_response", noisy, nominal, fit_shift_nm=8.0)
