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


@pytest.mark.parametrize("sensor", [{"preset": "raytrix_r8_lightfield", "gain": 0.8 * 4095.0 / 12_000.0},
                                    {"preset": "raytrix_r8_lightfield", "response": "linear"}])
def test_table1_check_fails_for_a_wrong_camera(tmp_path, sensor):
    case = _case()
    params = copy.deepcopy(case.params)
    params["camera"]["sensor"] = sensor
    result = run_case(dataclasses.replace(case, params=params), tmp_path)
    assert not all(r["passed"] for r in _table1_checks(result, case))
