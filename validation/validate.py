"""``pyrosynth validate``: run a suite, print the scorecard, write scorecard.json and report.html."""

from __future__ import annotations

import dataclasses
import datetime as _dt
import shutil
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pyrosynth.sim.io.provenance import provenance
from pyrosynth.validation.case import CaseResult, Threshold
from pyrosynth.validation.cases.harness import shared_renders
from pyrosynth.validation.jobs.render import write_json
from pyrosynth.validation.metrics import missing_metric
from pyrosynth.validation.plugins import Extensions, extensions
from pyrosynth.validation.progress import Progress, beside_bars
from pyrosynth.validation.report import write_report
from pyrosynth.validation.runners import run_case
from pyrosynth.validation.suite import Suite, load_suite

__all__ = ["run_suite", "format_scorecard"]

#: Stages whose time the scorecard reports (each runner fills what it did).
STAGES = ("render", "sensor", "recon", "scoring")


def run_suite(
    suite: Suite | str,
    out: str | Path,
    *,
    progress: bool = True,
    say: Callable[[str], None] | None = None,
    only: list[str] | None = None,
    oracle: bool | None = None,
    keep: bool = False,
    methods: Any = None,
    calibration_models: Any = None,
    plugins: tuple[str, ...] = (),
    **steps: Any,
) -> tuple[dict[str, Any], dict[str, CaseResult]]:
    """Run every case of ``suite``; write ``out/scorecard.json`` and ``out/report.html``.

    Parameters
    ----------
    suite : Suite or name      The suite (``"default"`` is built in).
    out : path                 Output folder (created).
    progress : bool            Progress line on stderr.
    only : list of str         Run only these cases (by name).
    oracle : bool or None      Also run each case with exact knowledge (True), never (False), or as each case
                               says (None: its ``oracle`` option, default true). The oracle run is reported
                               beside the lab-knowledge run; the case's ``thresholds`` judge the lab-knowledge
                               run and its ``oracle_thresholds`` the oracle run (without an oracle run they are
                               not checked). A crashing oracle run fails the case but keeps the lab run's result.
    keep : bool                Keep each case's inputs and recon outputs (its scratch folder) as ``out/cases/<case>/``
                               (and ``<case>.oracle/``) instead of deleting them.
    methods, calibration_models : MethodInfo / CalibrationModelInfo, a sequence of them, or a Registry
                               Temperature methods and calibration models from outside the package; the suite
                               may name them (docs/own-method.md).
    plugins : tuple of str     Modules listing such entries (as ``--plugin``).
    **steps                    The same for the 3D steps: ``stereo_matchers=``, ``normal_estimators=``,
                               ``frame_cleanups=``, ``stereo_calibrations=``, ``plenoptic_steps=``,
                               ``tomography_solvers=`` (:data:`pyrosynth.validation.plugins.KINDS`).  The installed packages' entry points
                               are read too; ``scorecard["provenance"]["external"]`` records every external entry.

    Returns
    -------
    (dict, dict)  The scorecard and the case results by name.
    """
    ext = extensions(plugins=plugins, methods=methods, calibration_models=calibration_models, **steps)
    with ext.active():
        return _run_suite(suite, out, ext, progress=progress, say=say, only=only, oracle=oracle, keep=keep)


def _run_suite(
    suite: Suite | str,
    out: str | Path,
    ext: Extensions,
    *,
    progress: bool,
    say: Callable[[str], None] | None,
    only: list[str] | None,
    oracle: bool | None,
    keep: bool,
) -> tuple[dict[str, Any], dict[str, CaseResult]]:
    tell = beside_bars(say or (lambda m: print(f"pyrosynth: {m}", file=sys.stderr)))
    if not isinstance(suite, Suite):
        suite = load_suite(suite)
    cases = [c for c in suite.cases if only is None or c.name in only]
    if only is not None:
        missing = sorted(set(only) - {c.name for c in suite.cases})
        if missing:
            raise ValueError(f"unknown case(s) {missing}; suite {suite.name!r} has {[c.name for c in suite.cases]}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    work = out / "work"
    work.mkdir(exist_ok=True)
    bar = Progress(len(cases), f"suite {suite.name}") if progress else None
    results: dict[str, CaseResult] = {}
    records = []
    timings = {s: 0.0 for s in STAGES}
    t0 = time.perf_counter()
    for case in cases:
        tell(f"case {case.name}: {case.description}")
        rec: dict[str, Any] = {
            "name": case.name,
            "description": case.description,
            "runner": case.runner,
            "params": case.params,
        }
        try:
            with shared_renders():  # the oracle run sees the lab run's radiance
                res, exact = _run_both(
                    case, work, tell, case.oracle if oracle is None else oracle, out / "cases" if keep else None
                )
            results[case.name] = res
            checks = _scored(res, case.thresholds)
            if exact is not None and case.oracle_thresholds:  # the method itself, given exact knowledge
                checks += [
                    {**c, "threshold": f"oracle: {c['threshold']}", "run": "oracle"}
                    for c in _scored(exact, case.oracle_thresholds, extra=False)
                ]
            if exact is not None:  # a crashed oracle run fails the case in a check of its own
                checks += [{**c, "run": "oracle"} for c in exact.extra_checks if c["threshold"] == "oracle run ran"]
            rec.update(
                metrics=res.metrics,
                checks=checks,
                passed=all(c["passed"] for c in checks if not c.get("informational")),
                timings=res.timings,
                notes=res.notes,
                knowledge=res.knowledge,
            )
            for k, v in res.timings.items():
                timings[k] = timings.get(k, 0.0) + v
            if exact is not None:
                results[f"{case.name} (oracle)"] = exact
                rec["oracle"] = {
                    "metrics": exact.metrics,
                    "checks": _scored(exact, case.thresholds),
                    "timings": exact.timings,
                    "knowledge": exact.knowledge,
                }
                for k, v in exact.timings.items():
                    timings[k] = timings.get(k, 0.0) + v
        except Exception as exc:  # noqa: BLE001 - a crashing case is a failed case, reported with its error
            rec.update(
                metrics={},
                checks=[{"threshold": "case ran", "group": "-", "value": None, "passed": False}],
                passed=False,
                error=f"{type(exc).__name__}: {exc}",
                traceback=traceback.format_exc(limit=6),
            )
            tell(f"case {case.name} failed: {type(exc).__name__}: {exc}")
        records.append(rec)
        if bar:
            bar.advance(failed=not rec["passed"])
    t_cases = time.perf_counter() - t0
    if not any(work.iterdir()):
        work.rmdir()
    n_pass = sum(r["passed"] for r in records)
    scorecard: dict[str, Any] = {
        "suite": suite.name,
        "source": suite.source,
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "passed": n_pass == len(records),
        "summary": f"{n_pass}/{len(records)} cases pass",
        "cases": records,
        "timings_seconds": {**timings, "cases_total": t_cases},
        "provenance": {**provenance(), "external": ext.record()},
    }
    t1 = time.perf_counter()
    write_report(
        out / "report.html", title=f"pyrosynth validation — suite {suite.name}", scorecard=scorecard, results=results
    )
    scorecard["timings_seconds"]["report"] = time.perf_counter() - t1
    write_json(out / "scorecard.json", _jsonable(scorecard))
    return scorecard, results


def _run_both(
    case: Any, work: Path, tell: Callable[[str], None], oracle: bool, keep_in: Path | None = None
) -> tuple[CaseResult, CaseResult | None]:
    """The case with the lab's knowledge, and (``oracle``) again with exact knowledge; each run's scratch is
    removed, or moved into ``keep_in`` (``--keep``)."""
    res = run_case(case, work / case.name)
    _finish(work / case.name, keep_in)  # scratch of a case that ran; a crashed one's stays
    if not oracle:
        return res, None
    tell(f"case {case.name}: oracle run (exact knowledge)")
    try:
        exact = run_case(dataclasses.replace(case, exact_knowledge=True), work / f"{case.name}.oracle")
    except Exception as exc:  # noqa: BLE001 - reported as a failed check; the lab run's result stays
        tell(f"case {case.name}: oracle run failed: {type(exc).__name__}: {exc}")
        failed = CaseResult(
            extra_checks=[
                {
                    "threshold": "oracle run ran",
                    "group": "-",
                    "value": None,
                    "passed": False,
                    "error": f"{type(exc).__name__}: {exc}",
                }
            ]
        )
        return res, failed
    _finish(work / f"{case.name}.oracle", keep_in)
    return res, exact


def _scored(result: CaseResult, thresholds: tuple[Threshold, ...], *, extra: bool = True) -> list[dict[str, Any]]:
    """``result.check(thresholds, extra=extra)``; a threshold's check without a value says why in ``"why"``: no such
    group in the case's metrics (their names listed), or no such metric in that group (its metrics listed)."""
    checks = result.check(thresholds, extra=extra)
    by_text = {t.describe(): t for t in thresholds}  # a check's text names its threshold's group and metric
    for c in checks:
        t = by_text.get(c["threshold"])
        if t is not None and c["value"] is None:
            why = missing_metric(result.metrics, str(c["group"]), t.metric)
            if why is not None:
                c["why"] = why
    return checks


def _finish(scratch: Path, keep_in: Path | None) -> None:
    """Delete a finished run's scratch folder, or move it into ``keep_in`` (replacing an earlier one)."""
    if keep_in is None:
        shutil.rmtree(scratch, ignore_errors=True)
    elif scratch.exists():
        keep_in.mkdir(parents=True, exist_ok=True)
        shutil.rmtree(keep_in / scratch.name, ignore_errors=True)
        shutil.move(str(scratch), str(keep_in / scratch.name))


def _jsonable(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if np.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _value(v: Any) -> str:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return f"{v:.4g}"
    return "–" if v is None else str(v)


def format_scorecard(scorecard: dict[str, Any]) -> str:
    """The scorecard as a terminal table: one row per check, the oracle run's value beside the lab run's; under a check
    without a value, a line that says why (not counted in the column widths)."""
    rows: list[tuple[str, ...] | str] = []
    for case in scorecard["cases"]:
        oracle = {(c["threshold"], str(c["group"])): c for c in case.get("oracle", {}).get("checks", [])}
        exact = bool(case.get("knowledge", {}).get("oracle"))  # its one run had exact knowledge: an oracle run
        for c in case["checks"]:
            verdict = "info" if c.get("informational") else ("pass" if c["passed"] else "FAIL")
            if c.get("run") == "oracle" or exact:  # an oracle threshold (or run): its value is the oracle run's
                lab, other = "", _value(c["value"])
            else:
                o = oracle.get((c["threshold"], str(c["group"])))
                lab, other = _value(c["value"]), "" if o is None else _value(o["value"])
            rows.append((case["name"], c["threshold"], str(c["group"]), lab, other, verdict))
            if c.get("why"):  # no value: the group or metric the threshold names, and what there is
                rows.append(f"no value: {c['why']}")
        exact_inputs = case.get("knowledge", {}).get("exact_inputs", [])
        if exact_inputs:  # a lab run given some inputs as the truth
            rows.append(f"given as the truth (oracle inputs): {', '.join(exact_inputs)}")
        if "error" in case:
            rows.append(("", f"error: {case['error']}", "", "", "", ""))
    head = ("case", "check", "group", "value", "oracle", "result")
    widths = [max(len(r[i]) for r in (head, *rows) if isinstance(r, tuple)) for i in range(len(head))]

    def line(r: tuple[str, ...] | str) -> str:
        if isinstance(r, str):  # a note under the row above, from its check column on
            return " " * (widths[0] + 2) + r
        cells = [
            r[0].ljust(widths[0]),
            r[1].ljust(widths[1]),
            r[2].ljust(widths[2]),
            r[3].rjust(widths[3]),
            r[4].rjust(widths[4]),
            r[5],
        ]
        return "  ".join(cells).rstrip()

    lines = [line(head), "-" * (sum(widths) + 2 * (len(widths) - 1))]
    lines += [line(r) for r in rows]
    t = scorecard["timings_seconds"]
    lines.append(lines[1])
    extra = [k for k in t if k not in (*STAGES, "report", "cases_total")]  # e.g. the tomography's truth
    stages = ", ".join(f"{k} {t.get(k, 0.0):.1f} s" for k in (*STAGES, *extra, "report"))
    lines.append(f"{scorecard['summary']}; {stages}; total {t['cases_total'] + t.get('report', 0.0):.1f} s")
    return "\n".join(lines)
