"""Calibration-model comparison in the layout of the stereo-NIR paper's Tables 1 and 2.

For each model: fit it on a blackbody series, evaluate T_fit = model.temperature(I_D, t_i)
at every entry (of the same series, as the paper does — a fit residual — or of a held-out
series), and report min, max, mean and standard deviation (population, ddof = 0) of
|T_fit − T_BB| [K].  Table 1 is a series recorded at one pixel level (the paper: 75 % of
full scale, integration time chosen per set-point); Table 2 is the same models on a
series over several levels (25–75 % in steps of 10 %).  An entry the model cannot invert
counts as a failure (``n_failed``) and is left out of the statistics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pyrosynth.recon.camera_data import NominalChannel
from pyrosynth.recon.lab_data import BlackbodySeries
from pyrosynth.recon.registry import Registry, fit_calibration

__all__ = ["ResidualStatistics", "CalibrationComparison", "calibration_residuals", "compare_calibration_models"]

#: The paper's row labels for the registry names.
PAPER_LABELS = {"polynomial": "Poly", "power": "Power", "ew2": "E.W. 2", "ew3": "E.W. 3"}


@dataclass(frozen=True, slots=True, kw_only=True)
class ResidualStatistics:
    """Statistics of |T_fit − T_BB| over a series, one model.

    Parameters
    ----------
    model : str       Registry name.
    n : int           Entries scored [-].
    n_failed : int    Entries the model gave no temperature for [-].
    min, max, mean, std : float  Of |T_fit − T_BB| [K] (std with ddof = 0).
    """

    model: str
    n: int
    n_failed: int
    min: float
    max: float
    mean: float
    std: float


def calibration_residuals(model, series: BlackbodySeries) -> NDArray[np.float64]:
    """T_fit − T_BB [K] of a fitted ``model`` at every entry of ``series`` (NaN where it fails)."""
    return model.temperature(series.net(model.channel), series.integration_time) - series.temperature


@dataclass(frozen=True, slots=True, kw_only=True)
class CalibrationComparison:
    """Per-model residual statistics, in the order compared.

    Parameters
    ----------
    rows : tuple of ResidualStatistics
    title : str   Caption (e.g. "single pixel level").
    """

    rows: tuple[ResidualStatistics, ...]
    title: str = ""

    @property
    def best(self) -> str:
        """Model with the smallest mean |T_fit − T_BB| (failures rank last)."""
        return min(self.rows, key=lambda r: (r.n_failed > 0, r.mean)).model

    def ranking(self) -> tuple[str, ...]:
        """Models from smallest to largest mean error."""
        return tuple(r.model for r in sorted(self.rows, key=lambda r: (r.n_failed > 0, r.mean)))

    def __getitem__(self, model: str) -> ResidualStatistics:
        for r in self.rows:
            if r.model == model:
                return r
        raise ValueError(f"no row for model {model!r}; rows are {[r.model for r in self.rows]}")

    def table(self) -> str:
        """Plain-text table in the paper's layout: Func, Min, Max, Mean, Std. Dev. [K]."""
        lines = [self.title] if self.title else []
        lines.append(f"{'Func':<8}{'Min':>9}{'Max':>9}{'Mean':>9}{'Std. Dev.':>11}")
        for r in self.rows:
            label = PAPER_LABELS.get(r.model, r.model)
            fail = f"  ({r.n_failed} failed)" if r.n_failed else ""
            lines.append(f"{label:<8}{r.min:>9.3f}{r.max:>9.3f}{r.mean:>9.3f}{r.std:>11.3f}{fail}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready record (temperatures in K)."""
        return {
            "title": self.title,
            "unit": "K",
            "rows": [
                {
                    "model": r.model,
                    "n": r.n,
                    "n_failed": r.n_failed,
                    "min_K": r.min,
                    "max_K": r.max,
                    "mean_K": r.mean,
                    "std_K": r.std,
                }
                for r in self.rows
            ],
        }


def compare_calibration_models(
    series: BlackbodySeries,
    channel: NominalChannel,
    *,
    models: tuple[str, ...] = ("polynomial", "power", "ew2", "ew3"),
    evaluate_on: BlackbodySeries | None = None,
    title: str = "",
    registry: Registry | None = None,
) -> CalibrationComparison:
    """Fit each of ``models`` on ``series`` and tabulate |T_fit − T_BB| [K].

    Parameters
    ----------
    series : BlackbodySeries     Calibration series (one channel named ``channel.name``).
    channel : NominalChannel     The channel.
    models : tuple of str        Calibration-model registry names (default: the paper's four).
    evaluate_on : BlackbodySeries, optional  Score on this series instead of the fitting one.
    title : str                  Caption of the table.
    """
    target = series if evaluate_on is None else evaluate_on
    rows = []
    for name in models:
        model = fit_calibration(name, series, channel, registry=registry)
        err = np.abs(calibration_residuals(model, target))
        ok = np.isfinite(err)
        e = err[ok]
        stats = (float(e.min()), float(e.max()), float(e.mean()), float(e.std())) if e.size else (np.nan,) * 4
        rows.append(
            ResidualStatistics(
                model=name,
                n=int(ok.sum()),
                n_failed=int((~ok).sum()),
                min=stats[0],
                max=stats[1],
                mean=stats[2],
                std=stats[3],
            )
        )
    return CalibrationComparison(rows=tuple(rows), title=title)
