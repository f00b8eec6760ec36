"""The metric groups a case reports, where its parameters fix them before it runs, and the metrics in each.

A threshold names a group and a metric (:class:`pyrosynth.validation.case.Threshold`).  A runner listed in
:data:`GROUPS` declares, in its own module, the groups its cases report as a function of their ``params`` (the
tomography's fixed runs, the response case's pipelines and bands), so a threshold on a group or a metric the case
will not produce is refused when the suite loads (:func:`check_threshold_groups`: one line, exit status 2), not
found missing after the renders.  The other runners' thresholds are checked when the case has run, and one
without a value says why (:func:`pyrosynth.validation.metrics.missing_metric`).  The tests run each declared
runner on a tiny case and compare the groups it reports with its declaration.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

__all__ = ["GROUPS", "case_groups", "check_threshold_groups", "Groups"]

#: Group name → the metrics it holds (None: not known before the case runs; any metric is accepted).
Groups = dict[str, frozenset[str] | None]


def _flame_tomography(p: dict[str, Any]) -> Groups:
    from pyrosynth.validation.cases.tomography import metric_groups

    return metric_groups(p)


def _lightfield_table1(p: dict[str, Any]) -> Groups:
    from pyrosynth.validation.cases.response import metric_groups

    return metric_groups(p)


#: Runner name → its groups from the case's params.  Each entry is the runner module's own declaration (its
#: ``metric_groups``, from which the runner takes its group names), so that the names live in one place.
GROUPS: dict[str, Callable[[dict[str, Any]], Groups]] = {
    "flame_tomography": _flame_tomography,
    "lightfield_table1": _lightfield_table1,
}


def case_groups(runner: str, params: dict[str, Any]) -> Groups | None:
    """The groups a case of ``runner`` with ``params`` (already checked) will report, or None when they are known
    only once it has run."""
    declare = GROUPS.get(runner)
    return None if declare is None else declare(params)


def check_threshold_groups(runner: str, params: dict[str, Any], thresholds: Iterable[Any], where: str) -> None:
    """ValueError (one line) when a threshold names a group the case will not report, or a metric its group (every
    group, for a threshold without one) does not hold; the message lists the groups, or that group's metrics."""
    groups = case_groups(runner, params)
    if groups is None:
        return
    for t in thresholds:
        if t.group is not None and t.group not in groups:
            raise ValueError(
                f"{where} threshold {t.describe()!r}: the case has no group named {t.group!r}; its groups: "
                f"{list(groups)}"
            )
        for g in [t.group] if t.group is not None else list(groups):
            metrics = groups[g]
            if metrics is not None and t.metric not in metrics:
                raise ValueError(
                    f"{where} threshold {t.describe()!r}: group {g!r} has no metric {t.metric!r}; its metrics: "
                    f"{sorted(metrics)}"
                )
