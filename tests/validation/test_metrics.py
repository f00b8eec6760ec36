"""Metrics against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.validation.metrics import (
    GEOMETRY_METRIC_UNITS,
    METRIC_UNITS,
    TEMPERATURE_METRIC_UNITS,
    check_threshold,
    geometry_metrics,
    missing_metric,
    temperature_metrics,
)


def test_metrics_by_hand():
    truth = np.array([1000.0, 1000.0, 2000.0, 2000.0, np.nan])
    est = np.array([1010.0, 990.0, 2100.0, np.nan, 5.0])
    m = temperature_metrics(est, truth)
    assert m["n"] == 3 and m["n_invalid"] == 1
    err = np.array([10.0, -10.0, 100.0])
    assert m["bias_K"] == pytest.approx(err.mean())
    assert m["mae_K"] == pytest.approx(40.0)
    assert m["rmse_K"] == pytest.approx(np.sqrt((100 + 100 + 10000) / 3))
    assert m["max_abs_K"] == 100.0 and m["max_rel_pct"] == pytest.approx(5.0)
    assert m["within_1pct"] == pytest.approx(2 / 3) and m["within_3pct"] == pytest.approx(2 / 3)
    assert m["p50_abs_K"] == pytest.approx(10.0)
    assert m["p50_rel_pct"] == pytest.approx(1.0)  # |rel| = 1 %, 1 %, 5 %
    assert set(m) == set(TEMPERATURE_METRIC_UNITS)


def test_geometry_metrics_by_hand():
    m = geometry_metrics([1.0, -2.0, 3.0, np.nan, -4.0], "mm")
    assert m["n"] == 4 and m["n_invalid"] == 1
    assert m["p50_mm"] == pytest.approx(2.5) and m["bias_mm"] == pytest.approx(-0.5)
    assert m["rms_mm"] == pytest.approx(np.sqrt(30 / 4))
    assert m["p95_mm"] == pytest.approx(np.percentile([1.0, 2.0, 3.0, 4.0], 95))
    assert set(m) - {"n", "n_invalid"} <= set(GEOMETRY_METRIC_UNITS) <= set(METRIC_UNITS)
    assert np.isnan(geometry_metrics([np.nan], "deg")["p95_deg"])
    with pytest.raises(ValueError, match="unit must be 'mm'"):
        geometry_metrics([1.0], "furlong")


def test_no_valid_pixels_gives_nan_and_fails_thresholds():
    m = temperature_metrics([np.nan, np.nan], [1000.0, 1200.0])
    assert m["n"] == 0 and m["n_invalid"] == 2 and np.isnan(m["rmse_K"])
    assert not check_threshold(m, "rmse_K", "<", 1e9)


def test_threshold_checks_and_errors():
    m = temperature_metrics([1001.0], [1000.0])
    assert check_threshold(m, "max_rel_pct", "<=", 0.1) and not check_threshold(m, "max_rel_pct", "<", 0.1)
    with pytest.raises(ValueError, match="unknown metric"):
        check_threshold(m, "accuracy", "<", 1)
    with pytest.raises(ValueError, match="shape"):
        temperature_metrics([1.0, 2.0], [1.0])


def test_a_metric_the_group_lacks_fails_and_missing_metric_names_that_groups_metrics():
    """A known metric that this group does not hold fails its threshold (no exception: the case keeps its other
    metrics); the reason lists this group's metrics, not every metric name there is."""
    m = temperature_metrics([1001.0], [1000.0])
    assert not check_threshold(m, "p50_mm", "<=", 1e9)
    groups = {"table1 ew3": m, "table1 power": m}
    why = missing_metric(groups, "table1 ew3", "p50_mm")
    assert why == f"group 'table1 ew3' has no metric 'p50_mm'; its metrics: {sorted(m)}"
    assert "p50_mm" not in why.split("its metrics:")[1]
    assert missing_metric(groups, "table1 ew4", "mae_K") == (
        "no group named 'table1 ew4' (closest: 'table1 ew3'); groups: ['table1 ew3', 'table1 power']"
    )
    assert (
        missing_metric(groups, "Table 2", "mae_K") == "no group named 'Table 2'; groups: ['table1 ew3', 'table1 power']"
    )
    assert missing_metric(groups, "table1 ew3", "mae_K") is None
