"""A validation case, its pass conditions, and what its runner returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from pyrosynth.validation.metrics import METRIC_UNITS, check_threshold

__all__ = ["Threshold", "Case", "CaseResult"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Threshold:
    """A pass condition ``metric op value`` on one group of a case's metrics (or all groups)."""

    metric: str
    op: str
    value: float
    group: str | None = None

    def __post_init__(self) -> None:
        if self.metric not in METRIC_UNITS:
            raise ValueError(f"threshold metric must be one of {sorted(METRIC_UNITS)}; got {self.metric!r}")
        if self.op not in ("<", "<=", ">", ">="):
            raise ValueError(f"threshold op must be <, <=, > or >=; got {self.op!r}")

    def describe(self) -> str:
        unit = METRIC_UNITS[self.metric]
        where = f"[{self.group}] " if self.group else ""
        return f"{where}{self.metric} {self.op} {self.value:g} {unit}"


@dataclass(frozen=True, slots=True, kw_only=True)
class Case:
    """One validation case."""

    name: str
    runner: str
    description: str = ""
    params: dict[str, Any] = field(default_factory=dict)
    thresholds: tuple[Threshold, ...] = ()
    #: Also run the case with exact knowledge (the oracle, reported beside the lab-knowledge run).
    oracle: bool = True
    #: Pass conditions on the oracle run (the method's own accuracy with exact knowledge); they decide too.
    oracle_thresholds: tuple[Threshold, ...] = ()
    #: This run is the oracle run: every input recon is given is the truth itself.
    exact_knowledge: bool = False


@dataclass(slots=True, kw_only=True)
class CaseResult:
    """What a runner returns.

    Attributes
    ----------
    metrics : dict[str, dict[str, float]]   Group name (e.g. ``"800C"``, ``"all"``) → metrics.
    tables : dict[str, list[dict]]          Tables for the report (rows as dicts).
    figures : dict[str, Any]                Arrays for the report's plots.
    notes : list[str]                       Lines for the report.
    timings : dict[str, float]              Seconds per stage (render, sensor, recon, scoring).
    extra_checks : list[dict]               Pass/fail conditions beyond metric bounds
                                            (``{"threshold", "group", "value", "passed"}``; with
                                            ``"informational": True`` a finding that is reported but
                                            does not decide the case).
    knowledge : dict                        What recon was given, against the truth
                                            (:meth:`pyrosynth.validation.knowledge.LabKnowledge.record`).
    """

    metrics: dict[str, dict[str, float]] = field(default_factory=dict)
    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    figures: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    extra_checks: list[dict[str, Any]] = field(default_factory=list)
    knowledge: dict[str, Any] = field(default_factory=dict)

    def check(self, thresholds: tuple[Threshold, ...], *, extra: bool = True) -> list[dict[str, Any]]:
        """Evaluate every threshold on its group (or every group), then (``extra``) the runner's own checks
        (``extra_checks``: conditions that are not a metric bound, e.g. a model ranking)."""
        out = []
        for t in thresholds:
            groups = [t.group] if t.group else sorted(self.metrics)
            for g in groups:
                if g not in self.metrics:
                    out.append({"threshold": t.describe(), "group": g, "value": None, "passed": False})
                    continue
                v = self.metrics[g].get(t.metric)
                out.append(
                    {
                        "threshold": t.describe(),
                        "group": g,
                        "value": v,
                        "passed": check_threshold(self.metrics[g], t.metric, t.op, t.value),
                    }
                )
        return out + (list(self.extra_checks) if extra else [])
