"""``blackbody_setpoints`` (validation/cases/blackbody.py): the cubic grey-level fit's model error for the chosen
set-points, the pipeline scored against it, and the run's numerical floor."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import constants as sc

from pyrosynth.recon.camera_data import NominalChannel
from pyrosynth.recon.lab_data import BlackbodySeries
from pyrosynth.recon.radiometric_calibration import fit_cubic_greylevel
from pyrosynth.sim.physics.spectral import load_band_set
from pyrosynth.validation.cases import blackbody
from pyrosynth.validation.cases.blackbody import cubic_greylevel_intensity, cubic_greylevel_reading_K, reading_floor_K
from pyrosynth.validation.runners import run_case
from pyrosynth.validation.suite import load_suite

BANDS = load_band_set("rgb_raytrix")
LAM = {"R": 610e-9, "G": 530e-9}  # the light-field paper's wavelengths for eq. 18 and eq. 19 [m]
C2 = sc.h * sc.c / sc.k
PAPER = (800.0, 850.0, 900.0, 950.0, 1000.0)  # the shipped set-points [°C]
LOWER = (700.0, 750.0, 800.0, 850.0, 900.0)  # a lower series [°C]
_X, _W = np.polynomial.legendre.leggauss(4)
WIEN = {"channels": ("R", "G"), "wavelengths": (LAM["R"], LAM["G"]), "alpha": 0.0}


def _band(ch, T):
    """∫ S B_λ dλ [W m⁻² sr⁻¹]: Planck from scipy.constants, Gauss–Legendre with 4 nodes in every interval of
    the response table (exact for its piecewise-linear S times a cubic), written apart from sim's trapezoid."""
    a, b = ch.wavelength[:-1, None], ch.wavelength[1:, None]
    lam = 0.5 * (a + b) + 0.5 * (b - a) * _X
    S = np.interp(lam, ch.wavelength, ch.response)
    B = 2 * sc.h * sc.c**2 / lam**5 / np.expm1(C2 / (lam * np.asarray(T, float)[..., None, None]))
    return np.sum(0.5 * (b - a) * _W * S * B, axis=(-2, -1))


def _planck(lam, T):
    return 2 * sc.h * sc.c**2 / lam**5 / np.expm1(C2 / (lam * T))


def _cubic(ch, cal_K, T):
    """Eq. 18 by numpy.polyfit on the independent band integrals: I(G(T)) [W m⁻² sr⁻¹ m⁻¹]."""
    g = _band(ch, cal_K)
    return np.polyval(np.polyfit(g / g.max(), _planck(LAM[ch.name], cal_K), 3), _band(ch, T) / g.max())


@pytest.mark.parametrize("setpoints", [PAPER, LOWER])
def test_cubic_intensity_matches_recon_and_an_independent_fit(setpoints):
    cal_K = np.array(setpoints) + 273.15
    T = np.linspace(cal_K[0], cal_K[-1], 9)
    for ch in (BANDS["R"], BANDS["G"]):
        mine = cubic_greylevel_intensity(ch, LAM[ch.name], cal_K, T)
        # sim's trapezoid on the 1 nm table against Gauss–Legendre: band integrals agree to ~1e-7; 1e-6 leaves room
        np.testing.assert_allclose(mine, _cubic(ch, cal_K, T), rtol=1e-6)
        # recon's fit (the pipeline's) on the same exact signals: the same least squares, to round-off
        nominal = NominalChannel(
            name=ch.name, wavelength=ch.wavelength, response=ch.response, effective_wavelength=LAM[ch.name]
        )
        series = BlackbodySeries(
            temperature=cal_K, integration_time=1e-3, signals={ch.name: 1e4 * ch.band_radiance(cal_K)}
        )
        model = fit_cubic_greylevel(series, nominal)
        np.testing.assert_allclose(mine, model.spectral_radiance(1e4 * ch.band_radiance(T), 1e-3), rtol=1e-9)


@pytest.mark.parametrize("setpoints, worst_pct", [(PAPER, 0.354), (LOWER, 0.837)])
def test_model_error_is_the_cold_set_points_residual_through_eq_19(setpoints, worst_pct):
    """Why eq. 18 errs: absolute least squares leave the coldest set-point a relative residual δ per
    channel that grows with the span of I, and eq. 19 turns it into δT/T = −T λ_R λ_G (δ_R − δ_G)/(c₂ (λ_R − λ_G))
    (first order, closed form); with the cubic from numpy.polyfit, independent of the case's code."""
    cal_K = np.array(setpoints) + 273.15
    T0 = cal_K[:1]
    delta = {c: float(_cubic(BANDS[c], cal_K, T0)[0] / _planck(LAM[c], T0[0]) - 1) for c in ("R", "G")}
    closed = -T0[0] * LAM["R"] * LAM["G"] * (delta["R"] - delta["G"]) / (C2 * (LAM["R"] - LAM["G"]))
    model = cubic_greylevel_reading_K("ratio_Wien", BANDS, LAM, cal_K, T0, WIEN)[0] / T0[0] - 1
    assert model == pytest.approx(closed, rel=0.05)  # second order in δ (up to 3.8 %): a few % of the error
    tests = np.linspace(cal_K[0], cal_K[-1], 17)
    worst = np.max(np.abs(cubic_greylevel_reading_K("ratio_Wien", BANDS, LAM, cal_K, tests, WIEN) / tests - 1))
    assert 100 * worst == pytest.approx(worst_pct, abs=0.005)  # at the coldest set-point: 0.354 % and 0.837 %


def test_floor_matches_the_closed_form_of_a_straight_line_fit():
    """reading_floor_K against least-squares error propagation written out: y = a x + b on n points, the reading
    x* = (y* − b)/a.  y_i off by q moves the slope by c_i q and the intercept by d_i q (c_i = (x_i − x̄)/S_xx,
    d_i = 1/n − x̄ c_i), so x* by (y* − b − d_i q)/(a + c_i q) − x*; y* off by q moves it by q/a."""
    x = np.array([1.0, 2.0, 4.0, 8.0, 16.0])
    a, b, q, y_star = 3.0, 5.0, 0.5, 200.0
    series = BlackbodySeries(temperature=x * 100, integration_time=1.0, signals={"R": a * x + b})

    def fit(s):
        return np.polyfit(x, s.signals["R"], 1)

    def read(m, shift):
        return np.array([(y_star + shift.get("R", 0.0) - m[1]) / m[0]])

    floor = reading_floor_K(series, {"R": np.full(5, q)}, fit, read, {"R": q})[0]
    xs = (y_star - b) / a
    c = (x - x.mean()) / np.sum((x - x.mean()) ** 2)
    d = 1 / x.size - x.mean() * c
    exact = np.sum(np.abs((y_star - b - d * q) / (a + c * q) - xs)) + q / a
    assert floor == pytest.approx(exact, rel=1e-9)  # polyfit's round-off on O(100) numbers
    first_order = np.sum(np.abs(d + xs * c)) * q / a + q / a  # the linearised bound: within O(c q / a) = 1 %
    assert floor == pytest.approx(first_order, rel=0.01)


def _bb_case(setpoints, test, exact):
    case = next(c for c in load_suite("default").cases if c.name == "blackbody_setpoints")
    p = dict(case.params)
    p.update(
        setpoints_degC=list(setpoints),
        test_degC=list(test),
        cameras=[cam for cam in p["cameras"] if cam["name"] == "rgb"],
        pipelines=[pipe for pipe in p["pipelines"] if pipe["calibration"] == "cubic_greylevel"],
    )
    return dataclasses.replace(case, params=p, exact_knowledge=exact)


GROUP = "RGB ratio_Wien (cubic eq. 18 + eq. 19)"
LOWER_TEST = (700.0, 725.0, 775.0, 825.0, 875.0, 900.0)


@pytest.fixture(scope="module")
def lower_runs(tmp_path_factory):
    """The 700–900 °C variant, oracle and lab knowledge (seed 0)."""
    return {
        run: run_case(_bb_case(LOWER, LOWER_TEST, run == "oracle"), tmp_path_factory.mktemp(run))
        for run in ("oracle", "lab")
    }


def test_cubic_group_is_scored_against_the_methods_own_reading(lower_runs):
    """Before, the group held the model error: 0.817 % against the set-points in the oracle run (over its 0.5 %).
    Now the group is the pipeline against eq. 18 on exact signals, and the model error stands beside it."""
    res = lower_runs["oracle"]
    assert res.metrics[GROUP]["max_rel_pct"] < 0.2
    assert res.metrics[f"{GROUP} vs set-point"]["max_rel_pct"] == pytest.approx(0.837, abs=0.2)
    finding = next(c for c in res.extra_checks if c.get("informational"))
    assert finding["value"] == pytest.approx(0.837, abs=1e-3)


@pytest.mark.parametrize("run", ["oracle", "lab"])
def test_pipeline_is_within_its_floor_of_the_exact_signal_reading(lower_runs, run):
    check = next(c for c in lower_runs[run].extra_checks if "floor" in c["threshold"])
    assert check["passed"] is True and 0.01 < check["value"] <= 1.0  # measured 0.47 of the floor


def test_a_wrong_calibration_fails_the_floor_check(tmp_path, monkeypatch):
    """The check can fail: eq. 18's G channel 1 % too steep (c₁ × 1.01) reads ~0.3 % off, beyond the floor."""
    fit = blackbody.calibrate_camera

    def steeper(name, series, nominal, **kw):
        models = fit(name, series, nominal, **kw)
        g = models["G"]
        c = list(g.coefficients)
        c[1] *= 1.01
        return {**models, "G": dataclasses.replace(g, coefficients=tuple(c))}

    monkeypatch.setattr(blackbody, "calibrate_camera", steeper)
    res = run_case(_bb_case(PAPER, PAPER, True), tmp_path)
    check = next(c for c in res.extra_checks if "floor" in c["threshold"])
    assert check["passed"] is False
    assert res.metrics[GROUP]["max_rel_pct"] > 0.2
