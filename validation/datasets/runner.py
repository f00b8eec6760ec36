"""``pyrosynth dataset``: render a dataset spec into a folder, resumably, on the executor."""

from __future__ import annotations

import json
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pyrosynth.validation.datasets.audit import CARD_HASH_KEY, card_sha256
from pyrosynth.validation.datasets.spec import DatasetSpec, load_dataset_spec
from pyrosynth.validation.datasets.writer import (
    CAMERAS_DIR,
    TIMING_KEYS,
    append_index,
    append_run_log,
    compact_index,
    dataset_lock,
    prepare_dataset_folder,
    read_index,
    render_dataset_session,
    render_sample,
    repair_index,
    session_folder,
    write_shared_cameras,
)
from pyrosynth.validation.jobs.executor import Executor, check_scheduler
from pyrosynth.validation.progress import Progress, beside_bars

__all__ = ["run_dataset"]


def _complete(rec: dict[str, Any] | None, root: Path) -> bool:
    if not rec or rec.get("status") != "complete":
        return False
    return all((root / rel).exists() for rel in rec.get("files", {}))


def run_dataset(
    spec: DatasetSpec | str | Path,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    threads_per_worker: int | None = None,
    progress: bool = True,
    say: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Render every sample of ``spec`` not yet complete in ``out``; returns a summary.

    Parameters
    ----------
    spec : DatasetSpec or path   The spec (validated before anything is rendered).
    out : path                   Dataset folder.
    workers : int or None        Local worker processes (0 = in this process; None = one per core).
    scheduler : str or None      Address of an existing Dask scheduler.
    force : bool                 Replace a folder that holds a dataset of another spec.
    threads_per_worker : int     Dr.Jit threads per worker (default: cores // workers).
    progress : bool              Draw a progress line on stderr.

    Returns
    -------
    dict  ``{"rendered", "skipped", "failed", "seconds", "setup_seconds", "render_seconds", "write_seconds",
          "hash_seconds"}`` (the last four summed over samples).
    """
    tell = beside_bars(say or (lambda m: print(f"pyrosynth: {m}", file=sys.stderr)))
    if not isinstance(spec, DatasetSpec):
        spec = load_dataset_spec(spec)
    check_scheduler(scheduler)  # an unreachable cluster is refused before the folder is made
    # the lock comes first: a refused run (--force included) touches nothing of the dataset another run writes
    with dataset_lock(out) as root:
        root = prepare_dataset_folder(spec, root, force=force)
        return _run(
            spec,
            root,
            workers=workers,
            scheduler=scheduler,
            threads_per_worker=threads_per_worker,
            progress=progress,
            tell=tell,
        )


def _run(
    spec: DatasetSpec,
    root: Path,
    *,
    workers: int | None,
    scheduler: str | None,
    threads_per_worker: int | None,
    progress: bool,
    tell: Callable[[str], None],
) -> dict[str, Any]:
    dropped = repair_index(root)
    if dropped:
        tell(f"index.jsonl: dropped {dropped} line(s) a killed run cut short")
    index = read_index(root)
    todo = [s for s in spec.samples if not _complete(index.get(s.index), root)]
    skipped = len(spec.samples) - len(todo)
    tell(f"dataset {spec.name!r}: {len(spec.samples)} samples, {skipped} complete, {len(todo)} to render")
    summary = {
        "rendered": 0,
        "skipped": skipped,
        "failed": 0,
        "setup_seconds": 0.0,
        "render_seconds": 0.0,
        "write_seconds": 0.0,
        "hash_seconds": 0.0,
    }
    t0 = time.perf_counter()
    for stale in [
        *(root / "samples").glob(".*.staging-*"),
        *(root / "calibration").glob(".*.staging-*"),
        *(root / CAMERAS_DIR).glob(".*.staging-*"),
    ]:
        shutil.rmtree(stale, ignore_errors=True)  # staging folders of a killed run
    # camera-only products (plenoptic microlens table, principal rays) of cameras shared by all samples:
    # written once here, omitted from the samples (the card, written with the folder, decides which)
    card = json.loads((root / "dataset.json").read_text(encoding="utf-8"))
    card_hash = card_sha256(root)
    omit = {name: list(entry["files"]) for name, entry in card.get("camera_geometry", {}).items()}
    if omit and (todo or any(not (root / CAMERAS_DIR / n).exists() for n in omit)):
        written = write_shared_cameras(spec, root, omit)
        if written:
            tell(f"camera geometry stored once for the dataset: {', '.join(f'{CAMERAS_DIR}/{n}/' for n in written)}")
    sessions = [s for s in spec.sessions if not session_folder(root, s["name"]).exists()]
    summary["failed_sessions"] = []
    if (sessions and spec.samples) or todo:
        with Executor(workers=workers, scheduler=scheduler) as ex:
            threads = threads_per_worker or ex.threads_per_worker
            if sessions and spec.samples:
                tell(f"calibration sessions to record: {[s['name'] for s in sessions]}")
                cameras = spec.samples[0].scene.cameras
                sbar = Progress(len(sessions), f"dataset {spec.name}: calibration sessions") if progress else None
                for sess, record, error in ex.run(
                    render_dataset_session,
                    sessions,
                    root=str(root),
                    cameras=cameras,
                    seed=spec.root_seed,
                    threads=threads,
                ):
                    if record is None:  # recorded as failed; the samples still render
                        tell(f"calibration session {sess['name']!r} failed twice: {error}")
                        summary["failed_sessions"].append({"session": sess["name"], "error": error})
                    if sbar:
                        sbar.advance(failed=record is None)
            bar = (
                Progress(len(spec.samples), f"dataset {spec.name}: samples", done=skipped)
                if progress and todo
                else None
            )
            for sample, record, error in ex.run(render_sample, todo, root=str(root), threads=threads, omit=omit):
                if record is None:
                    record = {
                        "index": sample.index,
                        "id": sample.sample_id,
                        "status": "failed",
                        "seed": sample.seed,
                        "params": sample.params,
                        "error": error,
                        "files": {},
                    }
                    summary["failed"] += 1
                else:
                    summary["rendered"] += 1
                timings = {k: record.pop(k) for k in TIMING_KEYS if k in record}  # the index stays run-independent
                for k, v in timings.items():
                    summary[k] += v
                record[CARD_HASH_KEY] = card_hash  # verify checks the card against the samples made with it
                append_index(root, record)
                append_run_log(root, {"sample": record["id"], "status": record["status"], **timings})
                if bar:
                    bar.advance(failed=record["status"] != "complete")
    compact_index(root)  # one line per sample, in index order: the same bytes whatever the order of completion
    summary["seconds"] = time.perf_counter() - t0
    append_run_log(
        root,
        {
            "run": "finished",
            "workers": workers,
            "scheduler": scheduler,
            **{k: summary[k] for k in ("rendered", "skipped", "failed", "seconds")},
        },
    )
    return summary
