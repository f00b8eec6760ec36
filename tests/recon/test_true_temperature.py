"""True temperature from T_R and a known ε(λ, θ): eq. 3 (Wien form) and the exact band form.

The source side uses the forward model's own emissivity (``pyrosynth.sim.physics.emissivity`` on the shipped
Johnson–Christy n, k tables); recon gets a lab-style table: ε from the Fresnel formula on
a 10 nm × 0.5° grid, built from the same handbook n, k (linearly interpolated).
"""

from __future__ import annotations

import numpy as np
import pytest
from _lab import INGAAS, NIR_CAMERA, NIR_EFFECTIVE, SET_POINTS_K, nir_camera

from pyrosynth.recon.lab_data import Frame
from pyrosynth.recon.methods import MethodInputs
from pyrosynth.recon.registry import calibrate_camera, run_method
from pyrosynth.recon.true_temperature import EmissivityTable, true_temperature_band, true_temperature_Wien
from pyrosynth.scenes.materials import load_optical_constants
from pyrosynth.sim.physics.constants import C1L, C2
from pyrosynth.sim.physics.emissivity import directional_emissivity
from pyrosynth.sim.physics.fresnel import fresnel_emissivity

NIR = NIR_CAMERA["NIR"]
ANGLES_DEG = np.array([0.0, 15.0, 30.0, 45.0, 60.0])
T_PLATE = np.array([1173.15, 1273.15])  # 900 and 1000 °C
T_EXP = 1e-4


def lab_table(metal: str) -> EmissivityTable:
    m = load_optical_constants(metal)
    lam = np.arange(850e-9, 1751e-9, 10e-9)
    return EmissivityTable.from_fresnel(
        wavelength=lam,
        n=np.interp(lam, m.wavelength, m.n),
        k=np.interp(lam, m.wavelength, m.k),
        provenance=f"{metal}, Johnson & Christy",
    )


def plate_signal(metal: str, T, angle_deg: float):
    """Net DN of a smooth metal plate at T seen at angle θ by the synthetic NIR camera."""
    m = load_optical_constants(metal)
    eps = lambda lam: directional_emissivity(m, lam, np.cos(np.deg2rad(angle_deg)))
    return nir_camera().body("NIR", T, T_EXP, eps)


@pytest.fixture(scope="module")
def calibrations():
    series = nir_camera().series(SET_POINTS_K, T_EXP)
    return {name: calibrate_camera(name, series, NIR_CAMERA) for name in ("band_response", "ew3")}


def run(calibration, metal, angle_deg, method):
    frame = Frame(signals={"NIR": plate_signal(metal, T_PLATE, angle_deg)}, integration_time=T_EXP)
    inp = MethodInputs(
        frame=frame,
        camera=NIR_CAMERA,
        calibration=calibration,
        emissivity=lab_table(metal),
        observation_angle=np.deg2rad(angle_deg),
    )
    return run_method(method, inp)


# --------------------------------------------------------------------------- formulas


def test_eq3_inverts_eq1_exactly_for_a_monochromatic_wien_channel():
    lam, T, eps = 1.55e-6, np.array([600.0, 1000.0, 1500.0]), np.array([0.05, 0.3, 0.9])
    L = eps * C1L / lam**5 * np.exp(-C2 / (lam * T))  # eq. 1 with Wien (eq. 2)
    TR = C2 / (lam * np.log(C1L / (lam**5 * L)))  # the blackbody temperature of that radiance
    np.testing.assert_allclose(true_temperature_Wien(TR, lam, eps), T, rtol=1e-13)


def test_emissivity_table_is_fresnel_at_normal_incidence():
    n, k = 3.05, 4.6
    tab = EmissivityTable.from_fresnel(wavelength=[1.2e-6, 1.4e-6], n=n, k=k)
    # Born & Wolf: R(0) = ((n−1)² + k²)/((n+1)² + k²) ⇒ ε(0) = 4n/((n+1)² + k²)
    assert float(tab(1.3e-6, 0.0)) == pytest.approx(4 * n / ((n + 1) ** 2 + k**2), rel=1e-13)


def test_emissivity_table_interpolates_between_angles():
    n, k = 3.05, 4.6
    tab = EmissivityTable.from_fresnel(wavelength=[1.2e-6, 1.4e-6], n=n, k=k)
    th = np.deg2rad(np.array([7.3, 33.3, 61.1, 79.9]))
    # linear interpolation on a 0.5° grid: error ~ (Δθ)²/8 ε'' — below 2e-4 up to 80°
    np.testing.assert_allclose(tab(1.3e-6, th), fresnel_emissivity(np.cos(th), n, k), rtol=2e-4)


@pytest.mark.parametrize("metal", ["Fe", "Ag"])
def test_band_form_recovers_T_from_the_band_radiance(metal):
    m = load_optical_constants(metal)
    c = INGAAS["NIR"]
    for angle in (0.0, 45.0, 75.0):
        eps = directional_emissivity(m, c.wavelength, np.cos(np.deg2rad(angle)))
        L = c.band_radiance(T_PLATE, eps)
        T = true_temperature_band(L, NIR, lab_table(metal), np.deg2rad(angle))
        # exact up to the lab table's ε interpolation (10 nm, 0.5°) and the trapezoidal band
        # emissivity: measured ≤ 6e-7 (Fe), ≤ 6e-6 (Ag) relative
        np.testing.assert_allclose(T, T_PLATE, rtol=3e-5)


def test_wien_form_is_worse_for_a_low_emissivity_metal():
    """Silver (ε ≈ 0.005 in the NIR): eq. 3 with one effective wavelength is off by percents."""
    c = INGAAS["NIR"]
    m = load_optical_constants("Ag")
    eps = directional_emissivity(m, c.wavelength, 1.0)
    TR = NIR.band_temperature(c.band_radiance(T_PLATE, eps))
    e_eff = lab_table("Ag")(NIR_EFFECTIVE, 0.0)
    err_wien = true_temperature_Wien(TR, NIR_EFFECTIVE, e_eff) / T_PLATE - 1
    err_band = true_temperature_band(c.band_radiance(T_PLATE, eps), NIR, lab_table("Ag"), 0.0) / T_PLATE - 1
    assert np.all(np.abs(err_band) < 1e-4)
    # measured −4.0 % (900 °C) and −3.8 % (1000 °C): T_R ≈ 710–750 K is far from the 1000 °C at
    # which the nominal effective wavelength was taken, and ln ε ≈ −5.3 amplifies any λ error
    assert np.all(err_wien < -0.02)
    assert np.all(np.abs(err_wien) > 100 * np.abs(err_band))


# --------------------------------------------------------------------------- end to end through the registry


@pytest.mark.parametrize("model", ["band_response", "ew3"])
@pytest.mark.parametrize("method", ["true_Wien", "true_band"])
@pytest.mark.parametrize("angle", ANGLES_DEG)
def test_fe_plate_true_temperature_within_1_percent_from_0_to_60_degrees(calibrations, model, method, angle):
    r = run(calibrations[model], "Fe", angle, method)
    err = r.temperature / T_PLATE - 1
    # the requirement: 1 %.  Measured: true_band ≤ 3e-6 (table interpolation, EW3 fit);
    # true_Wien ≤ 0.52 % (one effective wavelength for a band, ε ≈ 0.33); uncorrected T_R: −13 %
    assert np.all(np.abs(err) < 1e-2)
    if method == "true_band":
        assert np.all(np.abs(err) < 2e-5)


def test_uncorrected_radiance_temperature_rises_with_angle_for_a_metal(calibrations):
    """Stereo-NIR paper Fig. 7: a metal's radiance temperature rises with angle (ε(θ) rises to ~80°)."""
    TR = np.array(
        [
            run(calibrations["band_response"], "Fe", a, "true_band").details["radiance_temperature"][1]
            for a in ANGLES_DEG
        ]
    )
    assert np.all(np.diff(TR) > 0)
    assert np.all(TR < T_PLATE[1])  # and it stays below the true temperature (ε < 1)


def test_a_per_pixel_angle_map_matches_the_stage_angle_results(calibrations):
    angles = np.deg2rad(np.linspace(0.0, 60.0, 100)).reshape(10, 10)  # > 64 distinct: the grid path
    m = load_optical_constants("Fe")
    sig = np.empty(angles.shape)
    for idx, a in np.ndenumerate(angles):
        sig[idx] = nir_camera().body("NIR", 1273.15, T_EXP, lambda lam: directional_emissivity(m, lam, np.cos(a)))
    inp = MethodInputs(
        frame=Frame(signals={"NIR": sig}, integration_time=T_EXP),
        camera=NIR_CAMERA,
        calibration=calibrations["band_response"],
        emissivity=lab_table("Fe"),
        observation_angle=angles,
    )
    r = run_method("true_band", inp)
    assert r.temperature.shape == (10, 10)
    # 0.05° angle grid, linear in θ, plus the table's own interpolation: measured ≤ 1.8e-6
    np.testing.assert_allclose(r.temperature, 1273.15, rtol=2e-5)


def test_true_temperature_methods_refuse_missing_inputs(calibrations):
    frame = Frame(signals={"NIR": plate_signal("Fe", T_PLATE, 0.0)}, integration_time=T_EXP)
    bare = MethodInputs(frame=frame, camera=NIR_CAMERA, calibration=calibrations["ew3"])
    with pytest.raises(ValueError, match="needs a known emissivity table"):
        run_method("true_band", bare)
    with_eps = MethodInputs(frame=frame, camera=NIR_CAMERA, calibration=calibrations["ew3"], emissivity=lab_table("Fe"))
    with pytest.raises(ValueError, match="needs the observation angle"):
        run_method("true_Wien", with_eps)
    with pytest.raises(ValueError, match="degrees passed"):
        MethodInputs(
            frame=frame,
            camera=NIR_CAMERA,
            calibration=calibrations["ew3"],
            emissivity=lab_table("Fe"),
            observation_angle=45.0,
        )
    with pytest.raises(ValueError, match="does not broadcast"):
        MethodInputs(
            frame=frame,
            camera=NIR_CAMERA,
            calibration=calibrations["ew3"],
            emissivity=lab_table("Fe"),
            observation_angle=np.zeros(3),
        )
    with pytest.raises(ValueError, match=r"within \(0, 1\]"):
        true_temperature_Wien(1000.0, 1.5e-6, 0.0)
    with pytest.raises(ValueError, match="shape"):
        EmissivityTable(wavelength=[1e-6, 2e-6], angle=[0.0, 0.5], emissivity=np.ones((3, 2)))


def test_unknown_angles_and_unreachable_pixels_give_nan(calibrations):
    c = INGAAS["NIR"]
    m = load_optical_constants("Fe")
    L = c.band_radiance(1273.15, directional_emissivity(m, c.wavelength, 1.0))
    L_img = np.array([L, L, L * 1e12, -1.0])  # the third is beyond 6000 K for any ε; the fourth has no log
    theta = np.array([0.0, np.nan, 0.0, 0.0])  # NaN: no angle known (no stereo match)
    T = true_temperature_band(L_img, NIR, lab_table("Fe"), theta)
    assert T[0] == pytest.approx(1273.15, rel=3e-5)
    assert np.all(np.isnan(T[1:]))
    TR = np.array([1100.0, np.nan])
    assert np.isnan(true_temperature_Wien(TR, NIR_EFFECTIVE, np.array([np.nan, 0.3]))).all()
