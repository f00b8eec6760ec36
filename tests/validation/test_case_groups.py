"""The groups declared for each runner (validation/case_groups.py) are the ones its cases report.

Oracle: the runner itself, on a tiny version of its default-suite case: the groups it reports and the metrics in
each are exactly the declared ones, so a threshold refused at load would have found nothing after the run.
"""

from __future__ import annotations

import copy

import pytest

from pyrosynth.validation.case import Case
from pyrosynth.validation.case_groups import GROUPS, case_groups
from pyrosynth.validation.runners import RUNNERS
from pyrosynth.validation.suite import load_suite


def test_every_declared_runner_is_checked_against_its_runs():
    # flame_tomography: tests/validation/test_tomography_case.py (its tiny run is checked there)
    assert set(GROUPS) == {"lightfield_table1", "flame_tomography"}


def test_declared_groups_are_the_reported_ones(tmp_path):
    (base,) = [c for c in load_suite("default").cases if c.name == "lightfield_table1"]
    params = {**copy.deepcopy(base.params), "frames": 1, "render": {"spp": 1}, "test_degC": [875.0]}
    params["camera"]["resolution"] = [24, 18]
    res = RUNNERS[base.runner](Case(name="t", runner=base.runner, params=params), tmp_path)
    declared = case_groups(base.runner, params)
    assert set(res.metrics) == set(declared)
    for group, metrics in declared.items():
        assert metrics is None or set(res.metrics[group]) == metrics, group
    assert case_groups("plates_angle", {}) is None  # groups known once it ran: checked then


def test_a_threshold_on_a_group_or_metric_the_case_will_not_report_is_refused_at_load():
    from pyrosynth.validation.case import Threshold
    from pyrosynth.validation.case_groups import check_threshold_groups

    (base,) = [c for c in load_suite("default").cases if c.name == "lightfield_table1"]
    params = base.params
    check_threshold_groups("lightfield_table1", params, base.thresholds + base.oracle_thresholds, "case 'l'")
    bad = Threshold(group="Table 1 NIR", metric="max_rel_pct", op="<=", value=10.0)
    with pytest.raises(ValueError, match=r"^case 'l' threshold .*: the case has no group named 'Table 1 NIR'; its "):
        check_threshold_groups("lightfield_table1", params, (bad,), "case 'l'")
    bad = Threshold(group="Table 1 R", metric="mae_K", op="<=", value=1.0)
    with pytest.raises(
        ValueError, match=r"group 'Table 1 R' has no metric 'mae_K'; its metrics: \['bias_pct', 'max_rel_pct', 'n'\]$"
    ):
        check_threshold_groups("lightfield_table1", params, (bad,), "case 'l'")
    every = Threshold(metric="bias_pct", op="<=", value=10.0)  # no group: every group must hold it
    check_threshold_groups("lightfield_table1", params, (every,), "case 'l'")
    every = Threshold(metric="mae_K", op="<=", value=10.0)
    with pytest.raises(ValueError, match="group 'Table 1 R' has no metric 'mae_K'"):
        check_threshold_groups("lightfield_table1", params, (every,), "case 'l'")
