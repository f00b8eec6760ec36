"""Where jobs run: in this process, on a local Dask cluster, or on an existing Dask cluster.

Datasets and ablations use the same executor.  ``workers=0`` runs jobs serially in
the calling process (no Dask); ``workers=N`` starts a ``dask.distributed.LocalCluster``
with N worker processes of one Python thread each, and gives each worker's Dr.Jit a
share of the machine's cores (``threads = max(1, cores // N)``); ``scheduler=ADDR``
connects to a running cluster (``dask scheduler`` / ``dask worker ADDR``, or
dask-jobqueue on SLURM), whose workers must have pyrosynth installed.

Each job is retried once; a job that fails twice is reported with its error and the
run goes on.
"""

from __future__ import annotations

import logging
import os
import traceback
import uuid
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from pyrosynth.scenes.checks import number

__all__ = ["Executor", "connect", "check_scheduler"]


def connect(address: str, timeout: str = "30s") -> Any:
    """A ``dask.distributed.Client`` of the scheduler at ``address``.

    Raises
    ------
    ValueError  No scheduler answers there (one line naming the address).
    """
    from dask.distributed import Client

    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ValueError(
            f"scheduler address {address!r}: no Dask scheduler answers there within {timeout} ({reason})"
        ) from None


def check_scheduler(address: str | None, timeout: str = "30s") -> None:
    """Fail early (before any folder is written) when ``address`` names no reachable scheduler."""
    if address is not None:
        connect(address, timeout).close()


class Executor:
    """Runs ``fn(item)`` for many items and yields ``(item, result, error)`` as they finish.

    Parameters
    ----------
    workers : int or None   0 = serial in-process; N >= 1 = local cluster of N processes; None = number of cores.
    scheduler : str or None Address of an existing Dask scheduler (``tcp://host:8786``); overrides ``workers``.
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None) -> None:
        if workers is not None:
            number(workers, "workers", "processes", integer=True, low=0)
        self.scheduler = scheduler
        self.workers = (os.cpu_count() or 1) if workers is None else workers
        self._client = None
        self._cluster = None

    @property
    def threads_per_worker(self) -> int:
        """Dr.Jit threads each worker gets [-]."""
        if self.workers == 0:
            return os.cpu_count() or 1
        return max(1, (os.cpu_count() or 1) // max(self.workers, 1))

    @property
    def is_serial(self) -> bool:
        return self.scheduler is None and self.workers == 0

    def __enter__(self) -> Executor:
        if self.is_serial:
            return self
        from dask.distributed import Client, LocalCluster

        if self.scheduler is not None:
            self._client = connect(self.scheduler)
        else:
            self._cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            self._client = Client(self._cluster)
        return self

    def __exit__(self, *exc: Any) -> None:
        # a worker's last heartbeat can race the shutdown and log a harmless CommClosedError traceback
        quiet = [logging.getLogger(n) for n in ("distributed", "tornado")]
        levels = [lg.level for lg in quiet]
        for lg in quiet:
            lg.setLevel(logging.CRITICAL)
        try:
            if self._client is not None:
                self._client.close()
            if self._cluster is not None:
                self._cluster.close()
        finally:
            for lg, lv in zip(quiet, levels):
                lg.setLevel(lv)
            self._client = self._cluster = None

    def run(self, fn: Callable[..., Any], items: Iterable[Any], **kwargs: Any) -> Iterator[tuple[Any, Any, str | None]]:
        """Yield ``(item, result, None)`` or ``(item, None, error_text)`` as jobs finish (retried once)."""
        items = list(items)
        if self.is_serial:
            for item in items:
                yield (item, *_attempt(fn, item, kwargs))
            return
        from dask.distributed import as_completed

        run = uuid.uuid4().hex[:12]  # keys must be unique per run: Dask returns a finished key's result again
        futures = {
            self._client.submit(_attempt, fn, item, kwargs, pure=False, key=f"{fn.__name__}-{run}-{i}"): item
            for i, item in enumerate(items)
        }
        for fut in as_completed(futures):
            result, error = fut.result()
            yield futures[fut], result, error


def _attempt(fn: Callable[..., Any], item: Any, kwargs: dict[str, Any]) -> tuple[Any, str | None]:
    """Run fn(item, **kwargs) at most twice; return (result, None) or (None, error text)."""
    error = None
    for _ in range(2):
        try:
            return fn(item, **kwargs), None
        except Exception as exc:  # noqa: BLE001 - a job's failure is data, recorded in the index
            error = f"{type(exc).__name__}: {exc}".strip()
            error += "\n" + "".join(traceback.format_exception_only(type(exc), exc)).strip()
    return None, error.splitlines()[0] if error else "unknown error"
