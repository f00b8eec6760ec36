"""``pyrosynth ablate``: sweep factors of a validation case across seeds, tabulate and plot the errors.

.. code-block:: toml

    [ablation]
    name = "nir_read_noise"
    suite = "default"              # where the case comes from (built-in name or a suite file)
    case = "calibration_models"    # the case to repeat
    seeds = [0, 1, 2]              # independent noise realisations per setting
    metric = "mae_K"               # metric plotted against each factor (all are in metrics.csv)
    groups = ["table1 ew3"]        # optional: the metric groups plotted (default: all of them)

    [[factor]]                     # a factor: a dotted path into the case's params and its values
    key = "camera.sensor.read_noise"
    values = [20.0, 60.0, 180.0]

Settings are the Cartesian product of the factors' values; every setting runs once per
seed, as one job on the same executor as datasets (``--workers``, ``--scheduler``).  A
path through a camera's ``sensor`` given as a preset name turns it into
``{preset = name, <key> = value}``.  Output: ``DIR/metrics.csv`` (one row per setting,
seed, metric group and metric: tidy), ``DIR/ablation.json`` (spec, provenance, failures)
and ``DIR/<factor>_<metric>.png`` plots of the metric against each factor, mean over seeds
with their spread (min–max) as error bars, one line per metric group.
"""

from __future__ import annotations

import copy
import csv
import itertools
import shutil
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.scenes.atomic_write import atomic_path
from pyrosynth.scenes.checks import InputTypeError, choice, text, vector
from pyrosynth.scenes.scene_file import check_keys, read_toml
from pyrosynth.sim.io.provenance import provenance
from pyrosynth.validation.case import Case
from pyrosynth.validation.case_params import PARAMS, check_case_params
from pyrosynth.validation.jobs.executor import Executor
from pyrosynth.validation.jobs.render import write_json
from pyrosynth.validation.metrics import METRIC_UNITS
from pyrosynth.validation.progress import Progress
from pyrosynth.validation.runners import check_runner_params, run_case
from pyrosynth.validation.suite import load_suite

__all__ = ["AblationSpec", "load_ablation", "run_ablation", "set_param"]


@dataclass(frozen=True, slots=True, kw_only=True)
class AblationSpec:
    """A validated ablation: the base case, the factors and the seeds."""

    name: str
    case: Case
    factors: tuple[tuple[str, tuple], ...]
    seeds: tuple[int, ...]
    metric: str
    groups: tuple[str, ...] = ()
    source: str = ""
    design: str = "grid"

    def settings(self) -> list[dict[str, Any]]:
        """Every combination of factor values (``grid``), or each factor's values alone with the others left as
        the case has them (``one_at_a_time``)."""
        if self.design == "one_at_a_time":
            return [{k: v} for k, values in self.factors for v in values]
        keys = [k for k, _ in self.factors]
        return [dict(zip(keys, combo)) for combo in itertools.product(*[v for _, v in self.factors])]


def set_param(params: dict[str, Any], key: str, value: Any, declared: frozenset[str] = frozenset()) -> dict[str, Any]:
    """A copy of ``params`` with the dotted path ``key`` set to ``value`` (the path must exist, except
    for keys inside a camera's ``sensor``, which may add overrides to its preset, and for top-level
    parameters the case's runner ``declared`` but the suite leaves at their defaults)."""
    out = copy.deepcopy(params)
    parts = key.split(".")
    if len(parts) == 1 and key in declared:
        out[key] = value
        return out
    if len(parts) == 2 and parts[0] == "knowledge" and "knowledge" in declared:  # a lab-knowledge setting
        out["knowledge"] = {**out.get("knowledge", {}), parts[1]: value}
        return out
    node: Any = out
    for i, part in enumerate(parts[:-1]):
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise ValueError(f"factor {key!r}: {'.'.join(parts[: i + 1])!r} does not exist in the case params")
            node = node[int(part)]
            continue
        if not isinstance(node, dict) or part not in node:
            raise ValueError(f"factor {key!r}: {'.'.join(parts[: i + 1])!r} does not exist in the case params")
        if part == "sensor" and isinstance(node[part], str):
            node[part] = {"preset": node[part]}
        node = node[part]
    last = parts[-1]
    in_sensor = len(parts) > 1 and parts[-2] == "sensor"
    if not isinstance(node, dict) or (last not in node and not in_sensor):
        raise ValueError(f"factor {key!r}: {last!r} does not exist in the case params")
    node[last] = value
    return out


def _setting_params(case: Case, setting: dict[str, Any]) -> dict[str, Any]:
    """The case's params with one setting's factor values in place."""
    declared = frozenset(PARAMS[case.runner][0]) | {"knowledge"}
    params = case.params
    for k, v in setting.items():
        params = set_param(params, k, v, declared)
    return params


def load_ablation(path: str | Path, *, plugins: tuple[str, ...] = ()) -> AblationSpec:
    """Read and validate an ablation spec (every setting's params are built before anything runs; method names
    are checked against the registries extended by entry points and ``plugins``, as ``pyrosynth validate``)."""
    from pyrosynth.validation.plugins import extensions

    with extensions(plugins=plugins).active():
        return _load_ablation(Path(path))


def _load_ablation(path: Path) -> AblationSpec:
    doc = read_toml(path, "ablation spec")
    check_keys(doc, {"ablation", "factor"}, "ablation spec", {"ablation", "factor"})
    a = doc["ablation"]
    check_keys(
        a, {"name", "suite", "case", "seeds", "metric", "groups", "description", "design"}, "ablation", {"name", "case"}
    )
    design = a.get("design", "grid")
    if design not in ("grid", "one_at_a_time"):
        raise ValueError(f"ablation.design must be 'grid' or 'one_at_a_time'; got {design!r}")
    suite = load_suite(a.get("suite", "default") if "/" not in str(a.get("suite", "")) else path.parent / a["suite"])
    cases = {c.name: c for c in suite.cases}
    if a["case"] not in cases:
        raise ValueError(f"ablation.case: suite {suite.name!r} has no case {a['case']!r}; cases: {sorted(cases)}")
    seeds = vector(a.get("seeds", [0]), "ablation.seeds", "-", None, integer=True, low=0)
    metric = choice(a.get("metric", "mae_K"), "ablation.metric", sorted(METRIC_UNITS))
    groups = a.get("groups", [])
    if not isinstance(groups, list):
        raise InputTypeError(f"ablation.groups must be a list of metric group names; got {groups!r}")
    for i, g in enumerate(groups):
        text(g, f"ablation.groups[{i}] (a metric group name)")
    factors = []
    raw = doc["factor"] if isinstance(doc["factor"], list) else [doc["factor"]]
    for i, f in enumerate(raw):
        check_keys(f, {"key", "values"}, f"factor[{i}]", {"key", "values"})
        if not isinstance(f["values"], list):
            raise InputTypeError(f"factor[{i}] ({f['key']!r}): values must be a non-empty list; got {f['values']!r}")
        if not f["values"]:
            raise ValueError(f"factor[{i}] ({f['key']!r}): values must be a non-empty list; got []")
        factors.append((str(f["key"]), tuple(f["values"])))
    spec = AblationSpec(
        name=str(a["name"]),
        case=cases[a["case"]],
        factors=tuple(factors),
        seeds=tuple(seeds),
        metric=metric,
        groups=tuple(groups),
        source=str(path),
        design=design,
    )
    for setting in spec.settings():  # fail on a bad path or value before any rendering
        params = _setting_params(spec.case, setting)
        where = f"ablation setting {', '.join(f'{k} = {v!r}' for k, v in setting.items())}: case {spec.case.name!r}"
        check_case_params(spec.case.runner, params, where)
        check_runner_params(spec.case.runner, params, where)
    return spec


def _job(
    item: tuple[int, dict[str, Any], int],
    *,
    case: Case,
    workdir: str,
    threads: int | None = None,
    plugins: tuple[str, ...] = (),
) -> dict[str, Any]:
    from pyrosynth.validation.plugins import extensions

    with extensions(plugins=plugins).active():  # in a worker process too: entry points and plugins, again
        return _run_job(item, case=case, workdir=workdir, threads=threads)


def _run_job(item: tuple[int, dict[str, Any], int], *, case: Case, workdir: str, threads: int | None) -> dict[str, Any]:
    index, setting, seed = item
    if threads is not None:
        import drjit as dr

        from pyrosynth.sim.mitsuba.variant import use_variant

        use_variant()
        dr.set_thread_count(max(1, int(threads)))
    params = {**_setting_params(case, setting), "seed": seed}
    scratch = Path(workdir) / f"job_{index:04d}"
    res = run_case(replace(case, params=params), scratch)
    shutil.rmtree(scratch, ignore_errors=True)  # a job that ran leaves no scratch; a failed one's stays for inspection
    return {"metrics": res.metrics, "timings": res.timings}


def run_ablation(
    spec: AblationSpec,
    out: str | Path,
    *,
    workers: int | None = 0,
    scheduler: str | None = None,
    progress: bool = True,
    plugins: tuple[str, ...] = (),
) -> dict[str, Any]:
    """Run every setting × seed; write ``metrics.csv``, ``ablation.json`` and the plots (``plugins``: modules
    listing methods from outside, imported in every worker; ``ablation.json`` records each external entry)."""
    from pyrosynth.validation.plugins import extensions

    plugins = tuple(str(Path(p).resolve()) if str(p).endswith(".py") else str(p) for p in plugins)
    external = extensions(plugins=plugins).record()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [
        (i, setting, seed) for i, (setting, seed) in enumerate((st, sd) for st in spec.settings() for sd in spec.seeds)
    ]
    bar = Progress(len(jobs), f"ablation {spec.name}") if progress else None
    rows, failures = [], []
    with Executor(workers=workers, scheduler=scheduler) as ex:
        for (_, setting, seed), record, error in ex.run(
            _job, jobs, case=spec.case, workdir=str(out / "work"), threads=ex.threads_per_worker, plugins=plugins
        ):
            if record is None:
                failures.append({"setting": setting, "seed": seed, "error": error})
            else:
                for group, metrics in record["metrics"].items():
                    for name, value in metrics.items():
                        rows.append(
                            {
                                **{k: "" for k, _ in spec.factors},  # "" = as the case has it
                                **{k: _cell(v) for k, v in setting.items()},
                                "seed": seed,
                                "group": group,
                                "metric": name,
                                "value": value,
                                "unit": METRIC_UNITS.get(name, ""),
                            }
                        )
            if bar:
                bar.advance(failed=record is None)
    fields = [k for k, _ in spec.factors] + ["seed", "group", "metric", "value", "unit"]
    with atomic_path(out / "metrics.csv") as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in sorted(rows, key=lambda r: tuple(str(r[k]) for k in fields[:-2])):
            w.writerow(r)
    work = out / "work"
    if work.is_dir() and not any(work.iterdir()):
        work.rmdir()
    plots = _plots(spec, rows, out)
    write_json(
        out / "ablation.json",
        {
            "name": spec.name,
            "source": spec.source,
            "case": spec.case.name,
            "factors": [{"key": k, "values": [_cell(v) for v in vals]} for k, vals in spec.factors],
            "seeds": list(spec.seeds),
            "metric": spec.metric,
            "n_jobs": len(jobs),
            "failures": failures,
            "plots": plots,
            "provenance": {**provenance(), "external": external},
        },
    )
    return {"rows": len(rows), "failures": failures, "plots": plots}


def _cell(v: Any) -> Any:
    return v if isinstance(v, (int, float, str)) else str(v)


#: Metrics that take either sign: always plotted on a linear axis (a log axis would drop the negative points).
SIGNED_METRICS = ("bias_pct", "bias_K", "bias_mm", "bias_deg")


def _plots(spec: AblationSpec, rows: list[dict[str, Any]], out: Path) -> list[str]:
    """One plot per factor: the metric against the factor's values, one line per metric group and per level of
    every other factor (a grid design never pools over the others), mean over seeds with the min–max spread."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pyrosynth.validation.case_params import param_unit

    files = []
    metric_rows = [r for r in rows if r["metric"] == spec.metric]
    groups = sorted({r["group"] for r in metric_rows})
    if spec.groups:
        missing = [g for g in spec.groups if g not in groups]
        if missing:
            warnings.warn(
                f"ablation.groups: no results for {missing}; groups of {spec.case.name!r}: {groups}", stacklevel=2
            )
        groups = [g for g in spec.groups if g in groups]
    for key, values in spec.factors:
        xs = [_cell(v) for v in values]
        numeric = all(isinstance(x, (int, float)) for x in xs)
        others = [k for k, _ in spec.factors if k != key] if spec.design == "grid" else []
        levels = sorted({tuple(r[k] for k in others) for r in metric_rows if r[key] != ""}, key=str)
        fig, ax = plt.subplots(figsize=(7.0, 4.4))
        n_lines = 0
        for g in groups:
            for level in levels:
                mean, lo, hi = [], [], []
                for x in xs:
                    vals = [
                        r["value"]
                        for r in metric_rows
                        if r["group"] == g
                        and r[key] == x
                        and tuple(r[k] for k in others) == level
                        and r["value"] is not None
                        and np.isfinite(r["value"])
                    ]
                    mean.append(np.mean(vals) if vals else np.nan)
                    lo.append(np.min(vals) if vals else np.nan)
                    hi.append(np.max(vals) if vals else np.nan)
                pos = np.asarray(xs, float) if numeric else np.arange(len(xs))
                m = np.asarray(mean)
                label = g + "".join(
                    f", {k} = {v} {param_unit(spec.case.runner, k)}".rstrip() for k, v in zip(others, level)
                )
                ax.errorbar(pos, m, yerr=[m - np.asarray(lo), np.asarray(hi) - m], fmt="o-", capsize=3, label=label)
                n_lines += 1
        if not numeric:
            ax.set_xticks(np.arange(len(xs)), [str(x) for x in xs], rotation=20)
        finite = [r["value"] for r in metric_rows if r["value"] is not None and np.isfinite(r["value"])]
        if spec.metric not in SIGNED_METRICS and finite and min(finite) > 0 and max(finite) / min(finite) > 100:
            ax.set_yscale("log")
        unit = param_unit(spec.case.runner, key)
        ax.set_xlabel(f"{key} [{unit}]" if unit else key)
        ax.set_ylabel(f"{spec.metric} [{METRIC_UNITS[spec.metric]}]")
        ax.set_title(
            f"{spec.case.name}: {spec.metric} vs {key}\n(mean, min–max over {len(spec.seeds)} seeds)", fontsize=10
        )
        ax.grid(alpha=0.3)
        if spec.metric in SIGNED_METRICS:
            ax.axhline(0.0, color="k", lw=0.6)
        if n_lines <= 12:
            ax.legend(fontsize=7)
        name = f"{key.replace('.', '_')}_{spec.metric}.png"
        with atomic_path(out / name) as tmp:
            fig.savefig(tmp, dpi=150, bbox_inches="tight", format="png")
        plt.close(fig)
        files.append(name)
    return files
