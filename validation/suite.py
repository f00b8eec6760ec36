"""Validation suites: cases (data + method + metrics + thresholds) and their results.

A suite file (TOML, ``validation/suites/<name>.toml``) lists cases:

.. code-block:: toml

    name = "default"
    [[case]]
    name = "blackbody_setpoints"
    runner = "blackbody_setpoints"      # a name in RUNNERS
    description = "..."
    params = { cameras = [...], pipelines = [...], setpoints_degC = [800, 850, 900, 950, 1000] }
    thresholds = [ { metric = "max_rel_pct", op = "<=", value = 0.5 } ]

Each case's ``params`` are checked on loading against what its runner declares
(:mod:`validation.case_params`).  A runner (``module:function`` in :data:`RUNNERS`)
receives the case and a work folder, renders what it needs with ``sim``, hands ``recon`` only the lab view, scores the
result against ground truth and returns a :class:`CaseResult`.  Thresholds live with
the suite; ``pyrosynth validate --check`` exits 1 when any is broken.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scenes.scene_file import check_keys, read_toml
from validation.case_params import check_case_params
from validation.metrics import METRIC_UNITS, check_threshold

__all__ = ["Threshold", "Case", "Suite", "CaseResult", "load_suite", "suite_names", "RUNNERS", "run_case"]

_SUITES = Path(__file__).parent / "suites"

#: Runner name → "module:function(case, workdir, timer) -> CaseResult" (imported on use).
RUNNERS: dict[str, str] = {
    "blackbody_setpoints": "validation.cases.blackbody:run_blackbody_setpoints",
    "calibration_models": "validation.cases.blackbody:run_calibration_models",
    "plates_angle": "validation.cases.plates:run_plates_angle",
    "grey_plates_ratio": "validation.cases.plates:run_grey_plates_ratio",
    "candle_ratio": "validation.cases.flames:run_candle_ratio",
    "soot_ratio_bias": "validation.cases.flames:run_soot_ratio_bias",
}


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


@dataclass(frozen=True, slots=True, kw_only=True)
class Suite:
    """A named list of cases."""

    name: str
    cases: tuple[Case, ...]
    source: str = ""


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
    """

    metrics: dict[str, dict[str, float]] = field(default_factory=dict)
    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    figures: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    extra_checks: list[dict[str, Any]] = field(default_factory=list)

    def check(self, thresholds: tuple[Threshold, ...]) -> list[dict[str, Any]]:
        """Evaluate every threshold on its group (or every group), then the runner's own checks
        (``extra_checks``: conditions that are not a metric bound, e.g. a model ranking)."""
        out = []
        for t in thresholds:
            groups = [t.group] if t.group else sorted(self.metrics)
            for g in groups:
                if g not in self.metrics:
                    out.append({"threshold": t.describe(), "group": g, "value": None, "passed": False})
                    continue
                v = self.metrics[g].get(t.metric)
                out.append({"threshold": t.describe(), "group": g, "value": v,
                            "passed": check_threshold(self.metrics[g], t.metric, t.op, t.value)})
        return out + list(self.extra_checks)


def suite_names() -> tuple[str, ...]:
    """Names of the built-in suites."""
    return tuple(sorted(p.stem for p in _SUITES.glob("*.toml")))


def load_suite(name_or_path: str | Path) -> Suite:
    """A built-in suite by name, or a suite file."""
    p = Path(name_or_path)
    if not p.suffix:
        p = _SUITES / f"{name_or_path}.toml"
        if not p.exists():
            raise ValueError(f"unknown suite {str(name_or_path)!r}; built-in suites are {list(suite_names())}")
    doc = read_toml(p, "suite file")
    check_keys(doc, {"name", "description", "case"}, "suite", {"name", "case"})
    cases = []
    for i, c in enumerate(doc["case"]):
        where = f"case {c.get('name', i)!r}"
        check_keys(c, {"name", "runner", "description", "params", "thresholds"}, where, {"name", "runner"})
        if c["runner"] not in RUNNERS:
            raise ValueError(f"{where}: unknown runner {c['runner']!r}; available: {sorted(RUNNERS)}")
        ths = []
        for t in c.get("thresholds", []):
            check_keys(t, {"metric", "op", "value", "group"}, f"{where} threshold", {"metric", "op", "value"})
            v = t["value"]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{where} threshold {t['metric']!r}: value must be a finite number; got {v!r}")
            try:
                ths.append(Threshold(metric=t["metric"], op=t["op"], value=float(v), group=t.get("group")))
            except ValueError as exc:
                raise ValueError(f"{where}: {exc}") from None
        params = c.get("params", {})
        check_case_params(c["runner"], params, where)  # a bad key or value fails here, before any rendering
        cases.append(Case(name=c["name"], runner=c["runner"], description=c.get("description", ""),
                          params=dict(params), thresholds=tuple(ths)))
    names = [c.name for c in cases]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"case names must be unique; repeated: {dup}")
    return Suite(name=doc["name"], cases=tuple(cases), source=str(p))


def run_case(case: Case, workdir: Path) -> CaseResult:
    """Run one case with its runner."""
    module, func = RUNNERS[case.runner].split(":")
    return getattr(importlib.import_module(module), func)(case, workdir)
