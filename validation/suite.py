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
(:mod:`pyrosynth.validation.case_params`).  A runner (a function in :data:`pyrosynth.validation.runners.RUNNERS`)
receives the case and a work folder, renders what it needs with ``sim``, hands ``recon`` only the lab view, scores the
result against ground truth and returns a :class:`CaseResult`.  Thresholds live with
the suite; ``pyrosynth validate --check`` exits 1 when any is broken.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pyrosynth.scenes.checks import InputTypeError, boolean, folder_name, number
from pyrosynth.scenes.resources import shipped_names, shipped_path
from pyrosynth.scenes.scene_file import check_keys, read_toml
from pyrosynth.validation.case import Case, Threshold
from pyrosynth.validation.case_groups import check_threshold_groups
from pyrosynth.validation.case_params import check_case_params
from pyrosynth.validation.metrics import METRIC_UNITS
from pyrosynth.validation.runners import RUNNERS, check_runner_params

__all__ = ["Suite", "load_suite", "suite_names"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Suite:
    """A named list of cases."""

    name: str
    cases: tuple[Case, ...]
    source: str = ""


def suite_names() -> tuple[str, ...]:
    """Names of the built-in suites."""
    return shipped_names("pyrosynth.validation", "suites", ".toml")


def _thresholds(raw: Any, where: str) -> list[Threshold]:
    """The pass conditions of a case's ``thresholds`` (or ``oracle_thresholds``) list."""
    if not isinstance(raw, list):
        raise ValueError(f"{where} thresholds must be a list of tables; got {raw!r}")
    out = []
    for t in raw:
        check_keys(t, {"metric", "op", "value", "group"}, f"{where} threshold", {"metric", "op", "value"})
        v = number(t["value"], f"{where} threshold {t['metric']!r}: value", METRIC_UNITS.get(t["metric"], "-"))
        try:
            out.append(Threshold(metric=t["metric"], op=t["op"], value=v, group=t.get("group")))
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
    return out


def load_suite(name_or_path: str | Path, *, plugins: tuple[str, ...] = (), **registries: Any) -> Suite:
    """A built-in suite by name, or a suite file.

    Its method, calibration-model and step names are checked against the registries in use, extended by the
    installed packages' entry points, ``plugins`` (modules) and ``registries`` (``methods=``,
    ``calibration_models=``, ...: :func:`pyrosynth.validation.plugins.extensions`).
    """
    from pyrosynth.validation.plugins import extensions

    with extensions(plugins=plugins, **registries).active():
        return _load_suite(name_or_path)


def _load_suite(name_or_path: str | Path) -> Suite:
    p = Path(name_or_path)
    if not p.suffix and str(name_or_path) in suite_names():  # a built-in suite's name
        p = shipped_path("pyrosynth.validation", "suites", f"{name_or_path}.toml")
    elif p.is_dir():
        raise ValueError(f"suite {str(name_or_path)!r} is a folder; give a suite file (.toml) or a built-in name")
    elif not p.suffix and not p.is_file():
        raise ValueError(
            f"unknown suite {str(name_or_path)!r}: no such file, and not a built-in suite ({list(suite_names())})"
        )
    doc = read_toml(p, "suite file")
    check_keys(doc, {"name", "description", "case"}, "suite", {"name", "case"})
    cases = []
    if not isinstance(doc["case"], list):
        raise InputTypeError(f"suite.case must be a list of tables ([[case]]); got {type(doc['case']).__name__}")
    for i, c in enumerate(doc["case"]):
        where = f"case {c.get('name', i)!r}" if isinstance(c, dict) else f"case {i}"
        check_keys(
            c,
            {"name", "runner", "description", "params", "thresholds", "oracle", "oracle_thresholds"},
            where,
            {"name", "runner"},
        )
        folder_name(c["name"], f"case {i} name")  # names its folder in the validation output
        boolean(c.get("oracle", True), f"{where} oracle")
        if c["runner"] not in RUNNERS:
            raise ValueError(f"{where}: unknown runner {c['runner']!r}; available: {sorted(RUNNERS)}")
        ths = _thresholds(c.get("thresholds", []), where)
        oracle_ths = _thresholds(c.get("oracle_thresholds", []), f"{where} oracle")
        params = c.get("params", {})
        check_case_params(c["runner"], params, where)  # a bad key or value fails here, before any rendering
        check_runner_params(c["runner"], params, where)
        check_threshold_groups(c["runner"], params, ths, where)  # a group or metric the case will not report
        check_threshold_groups(c["runner"], params, oracle_ths, f"{where} oracle")
        cases.append(
            Case(
                name=c["name"],
                runner=c["runner"],
                description=c.get("description", ""),
                params=dict(params),
                thresholds=tuple(ths),
                oracle=c.get("oracle", True),
                oracle_thresholds=tuple(oracle_ths),
            )
        )
    names = [c.name for c in cases]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"case names must be unique; repeated: {dup}")
    return Suite(name=doc["name"], cases=tuple(cases), source=str(p))
