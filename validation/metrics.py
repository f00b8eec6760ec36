"""Error metrics of a temperature estimate against ground truth (NumPy).

All metrics use the pixels (or points) where both the estimate and the truth are
finite; ``n_invalid`` counts those where the estimate is not (a method's refusal is
reported, not hidden).  Errors are estimate − truth; relative errors are divided by
the truth.
"""

from __future__ import annotations

import difflib

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "temperature_metrics",
    "geometry_metrics",
    "METRIC_UNITS",
    "TEMPERATURE_METRIC_UNITS",
    "GEOMETRY_METRIC_UNITS",
    "TOMOGRAPHY_METRIC_UNITS",
    "check_threshold",
    "missing_metric",
]

#: Unit of every metric returned by :func:`temperature_metrics`.
TEMPERATURE_METRIC_UNITS = {
    "n": "-",
    "n_invalid": "-",
    "bias_K": "K",
    "mae_K": "K",
    "rmse_K": "K",
    "max_abs_K": "K",
    "bias_pct": "%",
    "mae_pct": "%",
    "max_rel_pct": "%",
    "within_1pct": "fraction",
    "within_3pct": "fraction",
    "p50_rel_pct": "%",
    "p50_abs_K": "K",
    "p90_abs_K": "K",
    "p95_abs_K": "K",
    "p99_abs_K": "K",
}
#: Unit of the geometric metrics: :func:`geometry_metrics` (3D point distances [mm]; angles of normals and
#: observation angles [deg]), the fraction of pixels a reconstruction covers, errors of single calibrated values.
GEOMETRY_METRIC_UNITS = {
    "p50_mm": "mm",
    "p95_mm": "mm",
    "rms_mm": "mm",
    "bias_mm": "mm",
    "p50_deg": "deg",
    "p95_deg": "deg",
    "rms_deg": "deg",
    "bias_deg": "deg",
    "fraction": "fraction",
    "abs_err_pct": "%",
    "abs_err_deg": "deg",
    "abs_err_px": "px",
    "p50_px": "px",
    "p95_px": "px",
    "rms_px": "px",
    "bias_px": "px",
    "mean_px": "px",
    "max_px": "px",
}
#: Unit of the tomography metrics (:mod:`pyrosynth.validation.cases.tomography_scoring`): voxel temperature
#: percentiles and coverage, emission errors, axisymmetry, the point phantom's widths.
TOMOGRAPHY_METRIC_UNITS = {
    "p95_rel_pct": "%",
    "coverage": "fraction",
    "emission_R_rel_l2_pct": "%",
    "emission_G_rel_l2_pct": "%",
    "emission_R_total_bias_pct": "%",
    "emission_G_total_bias_pct": "%",
    "axisymmetry_pct": "%",
    "depth_fwhm_mm": "mm",
    "lateral_fwhm_mm": "mm",
    "vertical_fwhm_mm": "mm",
}
#: Unit of every metric a threshold may name.
METRIC_UNITS = {**TEMPERATURE_METRIC_UNITS, **GEOMETRY_METRIC_UNITS, **TOMOGRAPHY_METRIC_UNITS}


def temperature_metrics(estimate: ArrayLike, truth: ArrayLike) -> dict[str, float]:
    """Bias, MAE, RMSE, max absolute and relative error, fractions within 1 %/3 %, percentiles, median relative error.

    Parameters
    ----------
    estimate : array_like  Recovered temperature [K], any shape.
    truth : array_like     True temperature [K], same shape, > 0 where finite.

    Returns
    -------
    dict  Metric name → value, units in :data:`TEMPERATURE_METRIC_UNITS`; NaN values when no pixel is valid.
    """
    est = np.asarray(estimate, dtype=float)
    tru = np.asarray(truth, dtype=float)
    if est.shape != tru.shape:
        raise ValueError(f"estimate shape {est.shape} differs from truth shape {tru.shape}")
    has_truth = np.isfinite(tru)
    if np.any(tru[has_truth] <= 0):
        raise ValueError("truth temperatures must be > 0 K where finite")
    ok = has_truth & np.isfinite(est)
    n = int(ok.sum())
    out: dict[str, float] = {"n": n, "n_invalid": int((has_truth & ~np.isfinite(est)).sum())}
    if n == 0:
        out.update({k: float("nan") for k in TEMPERATURE_METRIC_UNITS if k not in out})
        return out
    err = est[ok] - tru[ok]
    rel = err / tru[ok]
    a = np.abs(err)
    out.update(
        bias_K=float(err.mean()),
        mae_K=float(a.mean()),
        rmse_K=float(np.sqrt(np.mean(err**2))),
        max_abs_K=float(a.max()),
        bias_pct=float(100 * rel.mean()),
        mae_pct=float(100 * np.abs(rel).mean()),
        max_rel_pct=float(100 * np.abs(rel).max()),
        within_1pct=float(np.mean(np.abs(rel) <= 0.01)),
        within_3pct=float(np.mean(np.abs(rel) <= 0.03)),
    )
    for q in (50, 90, 95, 99):
        out[f"p{q}_abs_K"] = float(np.percentile(a, q))
    out["p50_rel_pct"] = float(100 * np.median(np.abs(rel)))
    return out


def geometry_metrics(errors: ArrayLike, unit: str) -> dict[str, float]:
    """Median, 95th percentile, RMS and mean of geometric errors (point distances, or angles when signed).

    Parameters
    ----------
    errors : array_like   Errors [``unit``], any shape; NaN entries are counted in ``n_invalid`` and left out.
    unit : str            ``"mm"``, ``"deg"`` or ``"px"`` (names the metrics: ``p50_mm``, ``p95_deg``, …).

    Returns
    -------
    dict  ``n``, ``n_invalid``, ``p50_<unit>`` and ``p95_<unit>`` of |error|, ``rms_<unit>``, ``bias_<unit>``
          (the signed mean); NaN when no error is finite.
    """
    if unit not in ("mm", "deg", "px"):
        raise ValueError(f"unit must be 'mm', 'deg' or 'px'; got {unit!r}")
    e = np.asarray(errors, dtype=float).ravel()
    ok = np.isfinite(e)
    out: dict[str, float] = {"n": int(ok.sum()), "n_invalid": int((~ok).sum())}
    if not ok.any():
        out.update({f"{k}_{unit}": float("nan") for k in ("p50", "p95", "rms", "bias")})
        return out
    a = np.abs(e[ok])
    out.update(
        {
            f"p50_{unit}": float(np.median(a)),
            f"p95_{unit}": float(np.percentile(a, 95)),
            f"rms_{unit}": float(np.sqrt(np.mean(a**2))),
            f"bias_{unit}": float(np.mean(e[ok])),
        }
    )
    return out


_OPS = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal}


def check_threshold(metrics: dict[str, float], metric: str, op: str, limit: float) -> bool:
    """True when ``metrics[metric] op limit`` holds (NaN never passes, nor a metric the group does not have:
    :func:`missing_metric` says why).  ValueError for a name that is no metric at all or a bad operator."""
    if metric not in METRIC_UNITS:
        raise ValueError(f"unknown metric {metric!r}; known: {sorted(METRIC_UNITS)}")
    if op not in _OPS:
        raise ValueError(f"threshold operator must be one of {sorted(_OPS)}; got {op!r}")
    if metric not in metrics:
        return False
    v = metrics[metric]
    return bool(np.isfinite(v) and _OPS[op](v, limit))


def missing_metric(groups: dict[str, dict[str, float]], group: str, metric: str) -> str | None:
    """Why a threshold on ``metric`` of ``group`` has no value in a case's metrics (``groups``: group → metrics),
    naming what exists: ``"no group named 'X'; groups: [...]"`` or ``"group 'X' has no metric 'm'; its metrics:
    [...]"``; None when the value exists (it may still be NaN)."""
    if group not in groups:
        close = difflib.get_close_matches(group, list(groups), n=1, cutoff=0.6)
        hint = f" (closest: {close[0]!r})" if close else ""
        return f"no group named {group!r}{hint}; groups: {sorted(groups)}"
    if metric not in groups[group]:
        return f"group {group!r} has no metric {metric!r}; its metrics: {sorted(groups[group])}"
    return None
