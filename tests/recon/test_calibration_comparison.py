"""The calibration-model comparison (stereo-NIR paper Tables 1–2) on an honest synthetic camera.

Camera: the shipped InGaAs band, 14-bit, integral non-linearity β = 0.03, DN rounded to
integers, a 200 DN offset removed with its dark.  Set-points 275–975 °C every 25 °C
(548–1248 K, the paper's 550–1250 K range).  Table 1 protocol: one pixel level (the
integration time of each set-point chosen, to 3 significant digits, for 75 % of full
scale); Table 2: levels 25–75 % in steps of 10 %.
"""

from __future__ import annotations

import numpy as np
import pytest
from _lab import NIR_CAMERA, nir_camera

from pyrosynth.recon.calibration_comparison import calibration_residuals, compare_calibration_models
from pyrosynth.recon.lab_data import BlackbodySeries
from pyrosynth.recon.registry import fit_calibration

NIR = NIR_CAMERA["NIR"]
T_BB = np.arange(275.0, 976.0, 25.0) + 273.15
LEVELS = (0.25, 0.35, 0.45, 0.55, 0.65, 0.75)


def protocol_series(levels, nonlinearity=0.03) -> BlackbodySeries:
    cam = nir_camera(nonlinearity=nonlinearity, quantise=True, offset_dn=200.0)
    T = np.concatenate([T_BB] * len(levels))
    t = np.concatenate([cam.time_for_level("NIR", T_BB, lev) for lev in levels])
    return cam.series(T, t)


@pytest.fixture(scope="module")
def single():
    return compare_calibration_models(protocol_series([0.75]), NIR, title="single pixel level (75 %)")


@pytest.fixture(scope="module")
def across():
    return compare_calibration_models(protocol_series(LEVELS), NIR, title="pixel levels 25-75 %")


def test_single_level_ranks_extended_wavelength_3_best(single):
    # the paper's Table 1: E.W. 3 has the smallest mean error (0.038 K there; measured here
    # 0.05 K), and the polynomial the largest.  Measured order here: EW3 < EW2 < Power < Poly —
    # the paper has Power (0.31 K) before EW2 (0.45 K); our power law misses by ~16 K over a
    # 700 K span, see the issue note.
    assert single.best == "ew3", single.table()
    assert single.ranking()[-1] == "polynomial", single.table()
    # measured 0.05 K, the same with a linear camera: EW3's own model error (1/λ_x is not exactly
    # quadratic in 1/T for this band over 700 K), not the non-linearity, which one level hides
    assert single["ew3"].mean < 0.2, single.table()
    assert all(r.n_failed == 0 for r in single.rows)


def test_across_levels_the_nonlinearity_hurts_the_extended_wavelength_models(across, single):
    # EW models assume I_D ∝ t_i; with β = 0.03 the level-to-level change of DN/t breaks that
    # (measured: EW3 mean 0.05 K at one level → 0.4 K across levels)
    assert across["ew3"].mean > 3 * single["ew3"].mean, across.table()
    linear = compare_calibration_models(protocol_series(LEVELS, nonlinearity=0.0), NIR, models=("ew3",))
    # without the non-linearity the extra levels cost nothing (measured 0.051 K vs 0.051 K):
    # 20 % covers the DN rounding, which differs between the two protocols
    assert linear["ew3"].mean == pytest.approx(single["ew3"].mean, rel=0.2), linear.table()


def test_statistics_are_those_of_the_absolute_residuals():
    series = protocol_series([0.75])
    table = compare_calibration_models(series, NIR, models=("ew2",))
    err = np.abs(calibration_residuals(fit_calibration("ew2", series, NIR), series))
    row = table["ew2"]
    assert (row.min, row.max, row.mean, row.std) == pytest.approx(
        (err.min(), err.max(), err.mean(), err.std()), rel=1e-12
    )
    assert row.n == T_BB.size and row.n_failed == 0


def test_table_has_the_papers_layout(single):
    text = single.table().splitlines()
    assert text[0] == "single pixel level (75 %)"
    assert text[1].split() == ["Func", "Min", "Max", "Mean", "Std.", "Dev."]
    assert [line.split()[0] for line in text[2:]] == ["Poly", "Power", "E.W.", "E.W."]
    d = single.to_dict()
    assert d["unit"] == "K" and [r["model"] for r in d["rows"]] == ["polynomial", "power", "ew2", "ew3"]


def test_held_out_evaluation_uses_the_other_series():
    fit_on = protocol_series([0.75])
    held = protocol_series([0.45])
    own = compare_calibration_models(fit_on, NIR, models=("ew3",))
    other = compare_calibration_models(fit_on, NIR, models=("ew3",), evaluate_on=held)
    assert other["ew3"].mean != own["ew3"].mean
    err = np.abs(calibration_residuals(fit_calibration("ew3", fit_on, NIR), held))
    assert other["ew3"].mean == pytest.approx(err.mean(), rel=1e-12)


def test_unknown_model_is_refused():
    with pytest.raises(ValueError, match="unknown calibration model 'spline'; available:"):
        compare_calibration_models(protocol_series([0.75]), NIR, models=("spline",))
