"""The light-field Table 1 case (issue 12): the default suite's case passes, Table 1 stands beside the simulated
grey values, and its check fails when the camera is wrong (a 20 % lower gain, or a linear response)."""

from __future__ import annotations

import copy
import dataclasses

import pytest

from pyrosynth.validation.cases.response import TABLE1, TABLE1_DEGC
from pyrosynth.validation.runners import run_case
from pyrosynth.validation.suite import load_suite


def _case():
    return next(c for c in load_suite("default").cases if c.name == "lightfield_table1")


def _table1_checks(result, case):
    return [r for r in result.check(case.thresholds) if r["group"].startswith("Table 1")]


@pytest.fixture(scope="module")
def default_result(tmp_path_factory):
    case = _case()
    return case, run_case(case, tmp_path_factory.mktemp("table1"))


def test_default_case_matches_table1_within_10_percent(default_result):
    case, result = default_result
    checks = result.check(case.thresholds)
    assert checks and all(r["passed"] for r in checks), checks
    rows = result.tables["Table 1: grey values of the cavity, paper vs simulated"]
    assert [r["set-point [°C]"] for r in rows] == list(TABLE1_DEGC)
    for row, paper in zip(rows, TABLE1):
        for n, g in zip("RGB", paper):
            assert row[f"{n} paper"] == g
            assert abs(row[f"{n} simulated"] / g - 1) <= 0.10  # the acceptance: within 10 %
    assert result.knowledge["inputs"]  # what the lab was given is recorded
    # the finding the report carries: the linear-twin cubic is the method's accuracy, the non-linear camera's
    # linear calibration is far off
    assert abs(result.metrics["linear twin: ratio_Wien (cubic eq. 18 + eq. 19)"]["bias_pct"]) < 0.75
    assert result.metrics["ratio_Wien (linear band response)"]["max_rel_pct"] > 5.0


@pytest.mark.parametrize(
    "sensor",
    [
        {"preset": "raytrix_r8_lightfield", "gain": 0.8 * 4095.0 / 12_000.0},
        {"preset": "raytrix_r8_lightfield", "response": "linear"},
    ],
)
def test_table1_check_fails_for_a_wrong_camera(tmp_path, sensor):
    case = _case()
    params = copy.deepcopy(case.params)
    params["camera"]["sensor"] = sensor
    result = run_case(dataclasses.replace(case, params=params), tmp_path)
    assert not all(r["passed"] for r in _table1_checks(result, case))


def test_fit_script_reproduces_the_preset(tmp_path):
    """docs/fits/lightfield_table1.py refits the preset's response to Table 1 (noise-free): the preset holds its
    values (rounded to 4 digits) and the fit's worst entry is within the 10 % the case checks."""
    import importlib.util
    from pathlib import Path

    import numpy as np

    from pyrosynth.sim.physics.spectral import load_band_set
    from pyrosynth.sim.sensor.presets import sensor_preset

    path = Path(__file__).resolve().parents[2] / "docs" / "fits" / "lightfield_table1.py"
    spec = importlib.util.spec_from_file_location("lightfield_table1_fit", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    s = sensor_preset("raytrix_r8_lightfield")
    bands = load_band_set("rgb_raytrix_nir")
    lam, S = mod.band_table()  # the shipped band table is the script's model
    for n in "RGB":
        np.testing.assert_allclose(bands[n].response, S[n], atol=1e-8)  # 8 decimals in the CSV
    r = mod.fit(s, bands)
    assert np.abs(r["errors_pct"]).max() < 10.0
    np.testing.assert_allclose(s.channel_gains, r["channel_gains"], rtol=1e-3)  # preset rounded to 4 digits
    assert s.gamma == pytest.approx(r["gamma"], rel=1e-3) and s.clip_knee == pytest.approx(r["clip_knee"], rel=1e-3)
    assert s.offset == pytest.approx(r["offset"], rel=1e-3)
