"""``soot_ratio_bias`` (validation/cases/flames.py): what each pipeline must read on the soot slab, the
self-absorption bias of an optically thick slab, and the grey-assumption sign check against the run's floor."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import constants as sc
from scipy.optimize import brentq

from pyrosynth.sim.physics.spectral import load_band_set
from pyrosynth.validation.cases.flames import grey_bias_check, ratio_reading_K
from pyrosynth.validation.runners import run_case
from pyrosynth.validation.suite import load_suite

BANDS = load_band_set("rgb_raytrix")
T_GAS, ELL = 1800.0, 0.02  # the default case's slab [K], [m]
E_M, LAMBDA_REF = 0.26, 650e-9  # the case's soot E(m) [-] and the soot model's reference wavelength [m]
_X, _W = np.polynomial.legendre.leggauss(4)


def _planck(lam, T):
    """Planck's law from scipy.constants' h, c, k [W m⁻² sr⁻¹ m⁻¹] (written apart from sim's radiometry)."""
    return 2 * sc.h * sc.c**2 / lam**5 / np.expm1(sc.h * sc.c / (lam * sc.k * T))


def _band(ch, T, eps):
    """∫ S ε B_λ dλ by Gauss–Legendre, 4 nodes in every interval of the response table: exact for the
    table's piecewise-linear S times a cubic, so the rule's error is far below the trapezoid sim uses."""
    a, b = ch.wavelength[:-1, None], ch.wavelength[1:, None]
    lam = 0.5 * (a + b) + 0.5 * (b - a) * _X
    S = np.interp(lam, ch.wavelength, ch.response)
    return float(np.sum(0.5 * (b - a) * _W * S * eps(lam) * _planck(lam, T)))


def _reading(eps, assumed_alpha):
    """The independent solve: the ε ∝ λ^−α body whose R/G band ratio is the slab's (scipy brentq)."""
    target = _band(BANDS["R"], T_GAS, eps) / _band(BANDS["G"], T_GAS, eps)
    law = lambda lam: lam**-assumed_alpha  # noqa: E731
    return brentq(lambda T: _band(BANDS["R"], T, law) / _band(BANDS["G"], T, law) - target, 500.0, 1e4, xtol=1e-10)


def _slab(alpha, fv):
    """ε = 1 − exp(−κ_λ ℓ) of the slab, κ_λ = 6π E(m) f_v / λ · (λ_ref/λ)^(α−1) (Rayleigh soot, ε ∝ λ^−α thin)."""
    return lambda lam: -np.expm1(-6 * np.pi * E_M * fv / lam * (LAMBDA_REF / lam) ** (alpha - 1) * ELL)


@pytest.mark.parametrize(
    "alpha, fv, assumed",
    [(1.0, 2e-6, 1.0), (1.0, 2e-6, 0.0), (1.0, 2e-7, 1.39), (4.0, 2e-7, 4.0), (0.0, 2e-7, 0.0)],
)
def test_expected_reading_matches_an_independent_quadrature_solve(alpha, fv, assumed):
    # sim's band integral is a trapezoid on the 1 nm table: the two agree to ~3e-4 K at 1800 K (measured);
    # 2e-3 K leaves room and is 1e-6 of T, far below any threshold of the case
    assert ratio_reading_K(BANDS, T_GAS, _slab(alpha, fv), assumed) == pytest.approx(
        _reading(_slab(alpha, fv), assumed), abs=2e-3
    )


def test_self_absorption_reads_low_and_vanishes_in_the_thin_limit():
    """With the slab's own α the reading is T only where the slab is thin (ε ∝ κ ∝ λ^−α, exactly the method's
    law): an independent band-ratio solve gave −1.14 % at f_v 2e-6 and −0.73 % at α = 4 (f_v 2e-7)."""
    assert _reading(_slab(1.0, 2e-6), 1.0) / T_GAS - 1 == pytest.approx(-0.01143, abs=5e-5)
    assert _reading(_slab(4.0, 2e-7), 4.0) / T_GAS - 1 == pytest.approx(-0.00729, abs=5e-5)
    # thin limit: ε = κℓ (1 − κℓ/2 + …) → the exact law; at f_v 1e-11 the first-order term is ~1e-6 of ε
    assert ratio_reading_K(BANDS, T_GAS, _slab(1.0, 1e-11), 1.0) == pytest.approx(T_GAS, rel=1e-6)


def test_grey_bias_check_needs_a_bias_above_the_floor():
    # α = 0: 2.3e-13 K of rounding passed "bias > 0"
    assert grey_bias_check(1.0, 2.3e-13, 1.0)["passed"] is None  # below the floor: nothing this run resolves
    assert grey_bias_check(1.0, 2.3e-13, 1.0)["informational"] is True
    assert grey_bias_check(1.0, 137.0, 1.0)["passed"] is True
    assert grey_bias_check(1.0, -5.0, 1.0)["passed"] is False  # α > 0 reading low: the physics is wrong
    grey = grey_bias_check(0.0, 2.3e-13, 1.0)  # grey soot: the expected outcome is no bias
    assert grey["passed"] is True and "unbiased" in grey["threshold"]
    assert grey_bias_check(0.0, 5.0, 1.0)["passed"] is False
    # a run that read no pixel has no floor and shows nothing (a slab below the calibration's signal threshold)
    assert grey_bias_check(1.0, 137.0, float("nan"))["passed"] is False
    assert grey_bias_check(0.0, 0.0, float("nan"))["passed"] is False


def _soot_case(**params):
    case = next(c for c in load_suite("default").cases if c.name == "soot_ratio_bias")
    p = {**case.params, **params}
    p["camera"] = {**p["camera"], "resolution": [12, 9]}
    return dataclasses.replace(case, params=p, exact_knowledge=True)


@pytest.fixture(scope="module")
def oracle_runs(tmp_path_factory):
    """The oracle run of the default slab, of a 10x denser one (optical depth 0.3) and of grey soot."""
    variants = {"default": {}, "dense": {"soot_volume_fraction": 2e-6}, "grey": {"alpha": 0.0}}
    return {k: run_case(_soot_case(**v), tmp_path_factory.mktemp(k)) for k, v in variants.items()}


def test_oracle_is_scored_against_the_exact_forward_model(oracle_runs):
    """The old expected value (T where the assumed α is the slab's) put the self-absorption bias into the
    oracle's error: 1.05 % at f_v 2e-6.  Scored against the exact band-ratio reading the pipeline is within
    its floor, and the bias is reported beside it."""
    res = oracle_runs["dense"]
    rows = {r["pipeline"]: r for r in res.tables["ratio readings of a thin soot slab"]}
    own = rows["α assumed by the lab"]  # the oracle's lab assumes the slab's own α = 1.0
    assert own["assumed α"] == 1.0
    assert own["expected [K]"] == pytest.approx(_reading(_slab(1.0, 2e-6), 1.0), abs=2e-3)
    assert res.metrics["α assumed by the lab"]["max_rel_pct"] < 0.2  # was 1.05 % against T
    assert res.metrics["α assumed by the lab vs gas temperature"]["bias_pct"] == pytest.approx(-1.14, abs=0.2)
    finding = next(c for c in res.extra_checks if c["group"] == "self-absorption")
    assert finding["informational"] and finding["value"] == pytest.approx(-1.143, abs=1e-3)


@pytest.mark.parametrize("variant", ["default", "dense", "grey"])
def test_the_floor_bounds_the_pipelines_deviation(oracle_runs, variant):
    """The floor is a bound, not a fit: every pipeline's ROI-mean reading lies within it of the exact reading
    (measured 0.02 K of 1.1 K, 1.9 K of 9.3 K), and it is not vacuous (ADC half steps through the calibration)."""
    for row in oracle_runs[variant].tables["ratio readings of a thin soot slab"]:
        assert abs(row["reading [K]"] - row["expected [K]"]) <= row["numerical floor [K]"]
        assert 0.05 < row["numerical floor [K]"] < 0.02 * T_GAS


def test_sign_check_states_its_outcome_for_every_alpha(oracle_runs):
    grey = next(c for c in oracle_runs["grey"].extra_checks if c["group"] == "grey")
    assert "α = 0" in grey["threshold"] and grey["passed"] is True and abs(grey["value"]) <= grey["floor_K"]
    sooty = next(c for c in oracle_runs["default"].extra_checks if c["group"] == "grey")
    assert "reads high" in sooty["threshold"] and sooty["passed"] is True
    assert sooty["value"] > 50 * sooty["floor_K"]  # 137 K against ~1 K
