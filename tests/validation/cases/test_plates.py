"""validation/cases/plates.py and grey_plates.py: the plates' checks hold on physics, not on a seed, and can still fail.

- ``plates_angle``'s "error without angular correction grows with angle" reads the signed change from the
  normal-incidence reading, which a constant reflectometer error does not move (Wien closed form; the case with
  ρ read 0.03 low, which starts the error 5 K low; a plate whose ε does not change with angle fails it).
- ``grey_plates_ratio``'s spread over ε is bounded by the method's own ``max_spread_pct`` plus what the lab's stated
  knowledge allows (:func:`grey_ratio_knowledge_budget`): checked against an independent Monte Carlo over the
  lab's own draws and against the closed form of the mechanism (a fitted offset acts ∝ 1/ε).
- refusals print enough digits; a pipeline that reads nothing says why, without numpy's warning.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from pyrosynth.recon.camera_data import NominalCamera, NominalChannel
from pyrosynth.recon.lab_data import BlackbodySeries
from pyrosynth.recon.radiometric_calibration import fit_band_response
from pyrosynth.recon.ratio import band_ratio_inverter
from pyrosynth.recon.registry import calibrate_camera
from pyrosynth.scenes.material_presets import material_preset
from pyrosynth.scenes.resources import preset_path
from pyrosynth.sim.physics.constants import C2
from pyrosynth.sim.physics.emissivity import directional_emissivity
from pyrosynth.sim.physics.spectral import load_band_set
from pyrosynth.validation.cases.grey_plates import grey_ratio_knowledge_budget
from pyrosynth.validation.cases.plates import _beside_1, check_emissivity_error, uncorrected_growth_check
from pyrosynth.validation.knowledge import LabKnowledge
from pyrosynth.validation.runners import run_case
from pyrosynth.validation.suite import load_suite

RGB = load_band_set("rgb_raytrix")
ANGLES = np.arange(0.0, 81.0, 10.0)  # the plates_angle series [deg]
T_PLATES = 633.15  # 360 °C [K]
LAM_NIR = 1.55e-6  # an InGaAs wavelength [m]; the band's effective wavelength is close
CAVITY_K = np.arange(800.0, 1001.0, 50.0) + 273.15  # the default cavity set-points [K]
GREY_EPS = np.array([0.2, 0.4, 0.6, 0.8, 1.0])


def _default(name):
    return next(c for c in load_suite("default").cases if c.name == name)


def _with_params(case, **params):
    return dataclasses.replace(case, params={**copy.deepcopy(case.params), **params})


# --------------------------------------------------------------------------- plates_angle: the growth check


def _uncorrected_readings(eps_theta, eps_lab_0):
    """Mean true temperature [K] read with a constant ε_lab(0°) of a plate whose ε is ``eps_theta`` (Wien, eq. 3)."""
    return 1.0 / (1.0 / T_PLATES - (LAM_NIR / C2) * np.log(eps_theta / eps_lab_0))


def _silver_eps(angles_deg):
    silver = material_preset("silver_painted_copper")
    return directional_emissivity(silver, LAM_NIR, np.cos(np.deg2rad(angles_deg)))


def test_the_silver_models_emissivity_rises_with_angle_from_its_fresnel_value():
    # Fresnel at normal incidence for N = n + ik: ε = 1 − ((n−1)² + k²)/((n+1)² + k²); 4 + 6i: 1 − 45/61 = 16/61
    eps = _silver_eps(np.arange(0.0, 80.5, 1.0))
    assert eps[0] == pytest.approx(16.0 / 61.0, rel=1e-9)  # closed form, float64
    assert np.all(np.diff(eps) >= 0.0) and eps[-1] > eps[0] + 0.1  # dε/dθ >= 0 over 0–80°: the readings rise


@pytest.mark.parametrize("table_error", [-0.03, 0.0, 0.03])  # ε_lab(0°) − ε(0°): a reflectometer ρ 0.03 off
def test_growth_from_the_normal_reading_ignores_a_constant_table_error(table_error):
    eps = _silver_eps(ANGLES)
    T_est = _uncorrected_readings(eps, eps[0] + table_error)
    check = uncorrected_growth_check("silver", T_est, ANGLES)
    assert check["passed"], check
    # the change from 0° is ε(θ)'s alone: (λT²/c₂) ln(ε(80°)/ε(0°)) ≈ 16 K, whatever the table's offset (the
    # offset moves T_est(0°) and so T², by < 2 % here)
    assert check["value"] == pytest.approx(LAM_NIR * T_PLATES**2 / C2 * np.log(eps[-1] / eps[0]), rel=0.05)
    if table_error > 0:  # the lab's ε high: the error starts low and crosses zero, so |error| first falls
        assert T_est[0] - T_PLATES < -4.0 and np.any(np.diff(np.abs(T_est - T_PLATES)) < -0.2)


@pytest.mark.parametrize(
    "eps_theta",
    [np.full(ANGLES.size, 0.26), 0.26 * np.cos(np.deg2rad(ANGLES)) ** 0.1],
    ids=["isotropic", "falling with angle"],
)
def test_growth_check_fails_when_the_emissivity_does_not_rise(eps_theta):
    rng = np.random.default_rng(0)
    noise = rng.normal(0.0, 0.05, ANGLES.size)  # > the frames' noise on a plate mean (~0.02 K in the case) [K]
    T_est = _uncorrected_readings(eps_theta, eps_theta[0]) + noise
    assert not uncorrected_growth_check("silver", T_est, ANGLES)["passed"]


def _growth(result):
    return next(c for c in result.extra_checks if "without angular correction" in c["threshold"])


def test_plates_angle_with_a_reflectometer_reading_low_passes_and_an_isotropic_plate_fails(tmp_path):
    case = _with_params(_default("plates_angle"), render={"spp": 4})  # 4 spp: a few seconds, noise still << 1 K
    low = run_case(_with_params(case, knowledge={"reflectance_error": -0.03}), tmp_path / "low")
    check = _growth(low)
    curve = low.tables["mean temperature per angle [K]"]
    start = curve[0]["silver constant ε(0°)"] - T_PLATES
    assert start < -3.0  # the lab's ε(0°) high: the uncorrected reading starts low (|error| then dips through 0)
    assert check["passed"] and check["value"] > 10.0, check  # ~16 K from ε(θ) (closed form above)
    # the mutant: the silver plate replaced by an isotropic grey one of its normal ε
    text = preset_path("plates_stereo_nir").read_text()
    scene = tmp_path / "isotropic.toml"
    scene.write_text(
        text.replace('material = "silver_painted_copper"', 'material = { type = "grey", emissivity = 0.26 }')
    )
    flat = run_case(_with_params(case, scene=str(scene)), tmp_path / "flat")
    assert not _growth(flat)["passed"], _growth(flat)


# --------------------------------------------------------------------------- emissivity_error refusal


def test_a_refusal_just_above_1_prints_a_value_above_1():
    with pytest.raises(ValueError, match=r"\(max ε 0\.97\) to 1\.0001 > 1; the largest error it admits is \+0\.03093"):
        check_emissivity_error({"emissivity_error": 0.031}, "case 'plates_angle'")
    assert _beside_1(0.97 * 1.05) == "1.018"  # 4 digits where they suffice
    assert _beside_1(0.99996) == "0.99996" and _beside_1(1.00007) == "1.0001" and _beside_1(1.0) == "1"


# --------------------------------------------------------------------------- grey_plates_ratio: the budget


def _sheet_camera(channels=("R", "G")):
    return NominalCamera(
        name="rgb",
        channels=tuple(
            NominalChannel(name=n, wavelength=RGB[n].wavelength, response=RGB[n].response, effective_wavelength=w)
            for n, w in zip(channels, (610e-9, 530e-9))
        ),
    )


def _ideal_series(typed_K=CAVITY_K, bands=RGB):
    t = 1e-3  # [s]; the fits are linear in it
    return BlackbodySeries(
        temperature=typed_K, integration_time=t, signals={n: 1e6 * t * bands[n].band_radiance(CAVITY_K) for n in "RG"}
    )


def _budget(knowledge, T=1200.0, pipe=None):
    nominal = _sheet_camera()
    pipe = pipe or {"calibration": "band_response", "method": "ratio_band", "group": "g"}
    models = calibrate_camera(pipe["calibration"], _ideal_series(), nominal, channels=("R", "G"))
    return grey_ratio_knowledge_budget(
        pipe,
        nominal,
        models,
        knowledge,
        setpoints_K=CAVITY_K,
        temperature=T,
        emissivities=GREY_EPS,
        integration_time=1e-3,
    )


def _ratio_bias(sheet, T=1200.0, fit_offset=True):
    """Bias [%] per ε of the band-ratio reading of grey plates at ``T`` [K] through recon's fit and inverter, with
    the data sheet ``sheet`` (channel → NominalChannel) and the unit's true band (the route of
    docs/budgets/knowledge_costs.py)."""
    m = {n: fit_band_response(_ideal_series(), sheet[n], fit_offset=fit_offset) for n in "RG"}
    inv = band_ratio_inverter(sheet["R"], sheet["G"], 0.0)
    L = {n: m[n].band_radiance(GREY_EPS * 1e6 * 1e-3 * float(RGB[n].band_radiance(T)), 1e-3) for n in "RG"}
    return 100.0 * (inv(L["R"] / L["G"]) / T - 1.0), m


def _mc_bias(kn):
    """:func:`_ratio_bias` with the data sheet ``kn`` draws from the unit's band."""
    return _ratio_bias({n: kn.datasheet_channel(RGB[n], camera="rgb") for n in "RG"})[0]


def test_knowledge_budget_matches_a_monte_carlo_over_the_labs_draws():
    # bands alone (set-points exact), 300 lab-knowledge seeds: an independent route (sheets drawn around the unit's
    # true band by LabKnowledge, fitted and inverted directly) against the budget's linear propagation around the
    # sheet.  The std of 300 draws is known to 1/√600 ≈ 4 % (1σ): 15 % is ~4σ of that
    quiet = {"setpoint_accuracy_pct": 0.0, "setpoint_repeatability_K": 0.0}
    B = np.array([_mc_bias(LabKnowledge(seed=s, **quiet)) for s in range(300)])
    budget = _budget(LabKnowledge(**quiet))
    J = np.array(list(budget["sensitivities_pct"].values()))
    assert J.shape == (4, GREY_EPS.size)  # centre and width of R and G
    sigma = np.sqrt(np.sum(J**2, axis=0))
    assert np.std(B, axis=0) == pytest.approx(sigma, rel=0.15)
    spread_sigma = np.sqrt(np.sum((J[:, 0] - J[:, -1]) ** 2))
    assert np.std(B[:, 0] - B[:, -1]) == pytest.approx(spread_sigma, rel=0.15)
    assert budget["spread_pct"] == pytest.approx(3.0 * spread_sigma, rel=1e-9)  # ε = 0.2 and 1 are the far pair
    assert budget["bias_pct"] == pytest.approx(3.0 * sigma, rel=1e-9)
    # what seeds 1–18 saw: a 2 nm (1σ) sheet error costs ~0.8 % of spread, five times more at ε = 0.2 than 1
    assert 2.0 < budget["spread_pct"] < 3.0 and budget["bias_pct"][0] > 4.0 * budget["bias_pct"][-1]


def test_the_epsilon_dependence_is_the_fitted_offset_acting_as_one_over_epsilon():
    # closed form: L_c ∝ ε y_c − o_c, so ΔT/T(ε) − ΔT/T(1) ≈ (T/k)(f_R − f_G)(1/ε − 1), f_c = o_c / y_c and
    # k = d ln(L_R/L_G)/d(1/T) of the bands (Wien: c₂(1/λ_G − 1/λ_R)); second order in f/ε: ~1 % at ε = 0.2
    T = 1200.0
    quiet = {"band_width_change": 0.0, "setpoint_accuracy_pct": 0.0, "setpoint_repeatability_K": 0.0}
    # the sheets of R and G 2 nm (1σ) off in opposite directions: their offsets differ most
    sheet = {n: LabKnowledge(band_shift_nm=d, **quiet).datasheet_channel(RGB[n]) for n, d in (("R", 2.0), ("G", -2.0))}
    b, m = _ratio_bias(sheet, T)
    y = {n: 1e6 * 1e-3 * float(RGB[n].band_radiance(T)) for n in "RG"}
    f = {n: m[n].offset / y[n] for n in "RG"}
    dT = 0.5
    lnr = [np.log(float(sheet["R"].band_radiance(t)) / float(sheet["G"].band_radiance(t))) for t in (T - dT, T + dT)]
    k = (lnr[1] - lnr[0]) / (1.0 / (T + dT) - 1.0 / (T - dT))  # d ln(L_R/L_G)/d(1/T) > 0
    predicted = 100.0 * (T / k) * (f["R"] - f["G"]) * (1.0 / GREY_EPS - 1.0)
    assert abs(predicted[0]) > 0.5  # the shifts leave offsets that matter
    assert b - b[-1] == pytest.approx(predicted, rel=0.1, abs=1e-3)
    # a fit without the offset: the band error is a gain only, which cancels in the ratio at every ε
    flat = _ratio_bias(sheet, T, fit_offset=False)[0]
    assert np.ptp(flat) < 1e-6  # the inverter's table interpolation, not physics


def test_a_pipeline_without_the_band_curve_pays_only_the_set_points():
    pipe = {"calibration": "cubic_greylevel", "method": "ratio_Wien", "group": "g"}
    budget = _budget(LabKnowledge(), pipe=pipe)
    bands = [v for k, v in budget["sensitivities_pct"].items() if k.startswith("band")]
    assert np.max(np.abs(bands)) < 1e-9  # fixed 610/530 nm: the data sheet never enters
    assert budget["spread_pct"] < 0.1  # set-points move every ε alike


def _spread(result, group="RGB ratio_band (band response)"):
    return next(c for c in result.extra_checks if c["threshold"].startswith(f"{group}: spread"))


def test_grey_plates_spread_check_passes_on_seed_6_and_still_fails_an_epsilon_dependent_method(tmp_path):
    # seed 6: the lab's R band +1.36 nm, G −1.01 nm; the spread reads 1.71 % (0.30 % with the oracle), over the
    # method's own bound alone
    case = _with_params(_default("grey_plates_ratio"), seed=6)
    base = float(case.params["max_spread_pct"])
    lab = run_case(case, tmp_path / "lab")
    check = _spread(lab)
    assert check["passed"] and 1.0 < check["value"] < 2.5, check
    assert f"{base:g} + " in check["threshold"] and "the lab's stated knowledge" in check["threshold"]
    oracle = run_case(dataclasses.replace(case, exact_knowledge=True), tmp_path / "oracle")
    assert _spread(oracle)["threshold"].endswith(f"≤ {base:g} %") and _spread(oracle)["passed"]
    # the paper's cubic + Wien pipeline is not ε-independent on band channels (~1.7 %); its budget is the
    # set-points' (< 0.1 %), so the same check, made deciding, fails it
    cubic = _spread(lab, "RGB ratio_Wien (cubic eq. 18)")
    assert cubic["informational"] and not cubic["passed"] and cubic["value"] > 1.0, cubic


def test_grey_plates_at_1500_K_say_why_the_cubic_reads_nothing(tmp_path):
    # pytest turns warnings into errors: numpy's "Mean of empty slice" would fail this test
    result = run_case(_with_params(_default("grey_plates_ratio"), temperature=1500.0), tmp_path)
    cubic = _spread(result, "RGB ratio_Wien (cubic eq. 18)")
    assert cubic["value"] is None and not cubic["passed"] and cubic["informational"]
    assert "no reading at ε = 0.2, 0.4, 0.6, 0.8, 1" in cubic["threshold"]
    note = next(n for n in result.notes if n.startswith("RGB ratio_Wien (cubic eq. 18): no reading"))
    assert "the hottest set-point's net signal" in note and "above the calibrated range" in note
    assert result.metrics["RGB ratio_Wien (cubic eq. 18) ε=1"]["n"] == 0
    assert _spread(result)["passed"]  # the band-response pipeline reads every plate
