"""Writing datasets: the folder layout, the index, one sample at a time, and verification.

Layout::

    DIR/dataset.json              spec (resolved), spec hash, units and conventions, channel
                                  dictionary, root seed, versions, git commit
    DIR/index.jsonl               one JSON line per finished sample: status, seed, parameters,
                                  SHA-256 of every file; the last line for an index wins
    DIR/calibration/<session>/    calibration sessions, rendered once per dataset
    DIR/cameras/<camera>/         products that depend on a camera alone (a plenoptic camera's
                                  microlenses.npz, principal_rays.exr), stored once when every
                                  sample has the same camera; manifest.json holds their SHA-256
    DIR/samples/<id>/             one folder per sample: <camera>/radiance.exr, camera.json, …,
                                  sample.json (resolved scene, seed, versions, git commit)

A sample is complete only when ``index.jsonl`` says so.  Samples render into a staging
folder that is renamed into place, and the index line is appended (and fsync'ed) only
after that, so a killed run loses at most the samples in flight; rerunning skips
complete samples and redoes the others.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pyrosynth.scenes.atomic_write import atomic_path, set_published_modes
from pyrosynth.scenes.checks import output_folder
from pyrosynth.sim.io.provenance import provenance
from pyrosynth.validation.datasets.card import CARD_FILE, write_dataset_card
from pyrosynth.validation.datasets.spec import DatasetSpec, SampleSpec
from pyrosynth.validation.jobs.render import sha256_file, write_json

__all__ = [
    "DATASET_FORMAT_VERSION",
    "DatasetFolderInUse",
    "LOCK_FILE",
    "RUN_LOG",
    "TIMING_KEYS",
    "compact_index",
    "append_run_log",
    "dataset_lock",
    "prepare_dataset_folder",
    "read_index",
    "repair_index",
    "append_index",
    "render_sample",
    "sample_folder",
    "verify_dataset",
    "render_dataset_session",
    "session_folder",
    "shared_cameras",
    "write_shared_cameras",
    "CAMERAS_DIR",
    "CONVENTIONS",
]

DATASET_FORMAT_VERSION = (
    3  # 2: camera geometry stored once (DIR/cameras/); 3: index records hold dataset_sha256, timings in run_log.jsonl
)

#: Folder of the camera products stored once per dataset.
CAMERAS_DIR = "cameras"

#: Units and conventions recorded in every dataset.json.
CONVENTIONS = {
    "lengths": "m",
    "temperatures": "K",
    "world_up": "+z",
    "band_radiance": "W m^-2 sr^-1 (integral of L_lambda times the relative spectral response)",
    "wavelengths_in_files": "nm (keys named *_nm)",
    "image_layout": "rows top to bottom, columns left to right; EXR channels (rows, cols)",
    "exr": "single-part, ZIP-compressed, float32 or uint32; metadata as JSON in string attribute 'pyrosynth'",
    "intrinsics": "OpenCV convention, pixel centres at integer coordinates",
}


def sample_folder(root: Path, sample_id: str) -> Path:
    """Folder of one sample."""
    return root / "samples" / sample_id


def _channel_dictionary(spec: DatasetSpec) -> dict[str, Any]:
    """Camera -> every file kind it writes -> channel -> quantity, unit and storage type
    (:func:`pyrosynth.validation.datasets.card.channel_dictionary`)."""
    from pyrosynth.validation.datasets.card import channel_dictionary

    return channel_dictionary(spec.samples[0].scene) if spec.samples else {}


class DatasetFolderInUse(ValueError):
    """The dataset folder holds a dataset of another spec, or other files; ``force=True`` replaces them.

    ``problem`` is the message without that remedy, for a caller that offers its own (the command line's flag).
    """

    def __init__(self, problem: str) -> None:
        super().__init__(f"{problem}; force=True replaces it")
        self.problem = problem


#: The lock file of a dataset folder (held by the run that writes it; not part of the dataset).
LOCK_FILE = ".lock"
#: The run log of a dataset folder: timings and timestamps of every run (not part of the dataset's identity).
RUN_LOG = "run_log.jsonl"
#: Keys of a sample's record that vary between runs: written to the run log, never to the index.
TIMING_KEYS = ("setup_seconds", "render_seconds", "write_seconds", "hash_seconds")


@contextlib.contextmanager
def dataset_lock(root: str | Path) -> Iterator[Path]:
    """Hold ``root/.lock`` (creating ``root`` if missing, nothing else) for as long as the block runs.

    Every path that writes a dataset folder takes it before it touches anything else there (reads the card,
    clears it for ``force``), so a second run on the same folder, refused, changes nothing of the first's.

    Raises
    ------
    ValueError  Another process holds the lock; ``root`` is a file.
    """
    import fcntl

    root = output_folder(root, "dataset folder")
    root.mkdir(parents=True, exist_ok=True)
    with open(root / LOCK_FILE, "a+", encoding="utf-8") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise ValueError(
                f"dataset folder {str(root)!r} is being written by another 'pyrosynth dataset' run; wait "
                f"for it to finish (one run per dataset folder at a time)"
            ) from None
        try:
            yield root
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def prepare_dataset_folder(spec: DatasetSpec, root: str | Path, *, force: bool = False) -> Path:
    """Create or reopen ``root`` for ``spec``; refuse a folder holding another spec unless ``force``.

    With ``force`` the old index, samples and calibration are removed first.  The caller holds
    :func:`dataset_lock` on ``root``.

    Raises
    ------
    DatasetFolderInUse  ``root`` holds another spec's dataset or files that are no dataset (without ``force``).
    ValueError          ``root`` is a file.
    """
    root = output_folder(root, "dataset folder")
    card = root / "dataset.json"
    if card.exists():
        old = json.loads(card.read_text(encoding="utf-8"))
        if old.get("spec_hash") != spec.spec_hash:
            if not force:
                raise DatasetFolderInUse(
                    f"dataset folder {str(root)!r} holds dataset {old.get('name')!r} made from a different spec "
                    f"(hash {str(old.get('spec_hash'))[:12]} vs {spec.spec_hash[:12]})"
                )
            for name in ("index.jsonl", "samples", "calibration", CAMERAS_DIR, "dataset.json", CARD_FILE):
                p = root / name
                if p.is_dir():
                    shutil.rmtree(p)
                elif p.exists():
                    p.unlink()
    elif root.exists() and any(p.name != LOCK_FILE for p in root.iterdir()) and not force:
        raise DatasetFolderInUse(
            f"dataset folder {str(root)!r} is not empty and holds no dataset.json; choose an empty folder"
        )
    (root / "samples").mkdir(parents=True, exist_ok=True)
    if not card.exists():
        write_json(
            card,
            {
                "format": "pyrosynth dataset",
                "format_version": DATASET_FORMAT_VERSION,
                "name": spec.name,
                "spec": spec.to_dict(),
                "spec_hash": spec.spec_hash,
                "root_seed": spec.root_seed,
                "n_samples": len(spec.samples),
                "seeds": "sample i: scene seed SeedSequence(root_seed, spawn_key=(i, 0)), draws spawn_key=(i, 1)",
                "conventions": CONVENTIONS,
                "channels": _channel_dictionary(spec),
                "camera_geometry": {
                    name: {"folder": f"{CAMERAS_DIR}/{name}", "files": files}
                    for name, files in shared_cameras(spec).items()
                },
                **({"splits": spec.split_of()} if spec.splits else {}),
                "provenance": provenance(),
            },
        )
    if not (root / CARD_FILE).exists():  # the dataset card a hub shows, from dataset.json alone
        write_dataset_card(root, json.loads(card.read_text(encoding="utf-8")))
    return root


def read_index(root: str | Path, bad_lines: list[int] | None = None) -> dict[int, dict[str, Any]]:
    """Last record per sample index in ``index.jsonl``.

    A line that is not a sample record (cut short by a killed run) is skipped, and its
    number (1-based) appended to ``bad_lines`` when given.
    """
    path = Path(root) / "index.jsonl"
    out: dict[int, dict[str, Any]] = {}
    if not path.exists():
        return out
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        line = line.strip()
        if not line:
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            rec = None
        if isinstance(rec, dict) and isinstance(rec.get("index"), int):
            out[rec["index"]] = rec
        elif bad_lines is not None:
            bad_lines.append(number)
    return out


def repair_index(root: str | Path) -> int:
    """Rewrite ``index.jsonl`` without the lines that are not sample records (left by a killed run);
    returns how many were dropped.  Done before a run appends to it, so a finished dataset's index is clean."""
    path = Path(root) / "index.jsonl"
    bad: list[int] = []
    read_index(root, bad)
    if not bad:
        return 0
    lines = path.read_text(encoding="utf-8").splitlines()
    keep = [ln for i, ln in enumerate(lines, 1) if i not in set(bad) and ln.strip()]
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write("".join(ln + "\n" for ln in keep))
            f.flush()
            os.fsync(f.fileno())
    return len(bad)


def compact_index(root: str | Path) -> None:
    """Rewrite ``index.jsonl`` as one line per sample in index order (the last record of each wins), so that a
    finished dataset's index has the same bytes whatever the worker count, the completion order or the resumes."""
    path = Path(root) / "index.jsonl"
    index = read_index(root)
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write("".join(_index_line(index[i]) for i in sorted(index)))
            f.flush()
            os.fsync(f.fileno())


def _index_line(record: dict[str, Any]) -> str:
    return json.dumps(record, sort_keys=True, separators=(",", ":"), allow_nan=False) + "\n"


def append_run_log(root: str | Path, record: dict[str, Any]) -> None:
    """Append one line to ``run_log.jsonl``: what varies between runs (timings, timestamps, worker counts).
    It is not part of the dataset's identity: no index or manifest lists it and ``verify`` does not hash it."""
    import datetime as _dt

    line = {"utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"), **record}
    with open(Path(root) / RUN_LOG, "a", encoding="utf-8") as f:
        f.write(json.dumps(line, sort_keys=True, separators=(",", ":"), default=str) + "\n")


def append_index(root: str | Path, record: dict[str, Any]) -> None:
    """Append one record to ``index.jsonl`` durably (one write, flush, fsync)."""
    path = Path(root) / "index.jsonl"
    line = _index_line(record)
    with open(path, "a", encoding="utf-8") as f:
        # a previous run killed mid-line leaves no newline: start on a fresh line
        if f.tell() > 0:
            with open(path, "rb") as r:
                r.seek(-1, os.SEEK_END)
                if r.read(1) != b"\n":
                    f.write("\n")
        f.write(line)
        f.flush()
        os.fsync(f.fileno())


def shared_cameras(spec: DatasetSpec) -> dict[str, list[str]]:
    """Camera name → its camera-only product files, for every camera that is the same in all samples.

    Such files (a plenoptic camera's microlens table and principal rays) are stored once in
    ``DIR/cameras/<camera>/``; a camera whose optics or pose is swept keeps them per sample.
    """
    if not spec.samples:
        return {}
    out = {}
    for cam in spec.samples[0].scene.cameras:
        files = tuple(getattr(cam, "geometry_files", ()))
        if not files:
            continue
        key = cam.geometry_key()
        same = all(
            next((c.geometry_key() for c in s.scene.cameras if c.name == cam.name), None) == key
            for s in spec.samples[1:]
        )
        if same:
            out[cam.name] = list(files)
    return out


def _manifest_files(manifest: Path) -> dict[str, str] | None:
    """The ``files`` table of a manifest, or None when it is missing or not valid JSON."""
    try:
        listed = json.loads(manifest.read_text(encoding="utf-8")).get("files")
    except (OSError, json.JSONDecodeError, AttributeError):
        return None
    return listed if isinstance(listed, dict) else None


def _intact(folder: Path, files: list[str]) -> bool:
    """Whether ``folder/manifest.json`` lists ``files`` and every one passes :func:`_check_file` (present, its
    SHA-256, decodable)."""
    listed = _manifest_files(folder / "manifest.json")
    return listed is not None and all(_check_file(folder, folder / f, listed.get(f), "manifest") is None for f in files)


def write_shared_cameras(spec: DatasetSpec, root: str | Path, shared: dict[str, list[str]]) -> list[str]:
    """Write the files of the ``shared`` cameras (name → files, as :func:`shared_cameras` and the card's
    ``camera_geometry`` say) not yet stored intact (staged, renamed into place); returns the cameras written."""
    import tempfile

    root = Path(root)
    done = []
    cams = {c.name: c for c in spec.samples[0].scene.cameras} if spec.samples else {}
    for name, files in shared.items():
        final = root / CAMERAS_DIR / name
        if final.exists():
            if _intact(final, files):
                continue
            shutil.rmtree(final)  # damaged (edited, truncated, manifest lost): written again
        final.parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{name}.staging-", dir=final.parent))
        try:
            written = cams[name].write_geometry(stage)
            if sorted(written) != sorted(files):
                raise RuntimeError(f"camera {name!r} wrote {written}, expected {files}")
            write_json(
                stage / "manifest.json",
                {
                    "camera": name,
                    "geometry_key": json.loads(cams[name].geometry_key()),
                    "files": {f: sha256_file(stage / f) for f in sorted(written)},
                    "note": "the same for every sample of the dataset (samples/<id>/<camera>/ omits these files)",
                },
            )
            set_published_modes(stage)
            os.replace(stage, final)
        finally:
            if stage.exists():
                shutil.rmtree(stage, ignore_errors=True)
        done.append(name)
    return done


def render_sample(
    sample: SampleSpec, root: str | Path, *, threads: int | None = None, omit: dict[str, list[str]] | None = None
) -> dict[str, Any]:
    """Render one sample into ``root/samples/<id>`` and return its index record.

    Runs in a Dask worker or in the calling process.  A stale folder of an unfinished
    earlier attempt is replaced.  ``omit``: camera name → files stored once for the dataset
    (:func:`shared_cameras`), not written into the sample.
    """
    from pyrosynth.validation.jobs.render import render_scene

    if threads is not None:
        import drjit as dr

        from pyrosynth.sim.mitsuba.variant import use_variant

        use_variant(sample.scene.render.variant)
        dr.set_thread_count(max(1, int(threads)))
    root = Path(root)
    folder = sample_folder(root, sample.sample_id)
    if folder.exists():
        shutil.rmtree(folder)
    timings: dict[str, float] = {}
    render_scene(
        sample.scene,
        folder,
        manifest_name="sample.json",
        timestamp=False,
        extra_manifest={
            "sample": {"index": sample.index, "id": sample.sample_id, "params": sample.params, "seed": sample.seed},
            "shared_camera_files": {
                f"{cam}/{f}": f"{CAMERAS_DIR}/{cam}/{f}" for cam, files in sorted((omit or {}).items()) for f in files
            },
        },
        timings=timings,
        omit_products={cam: frozenset(files) for cam, files in (omit or {}).items()},
    )
    t1 = time.perf_counter()
    # sample.json already holds the SHA-256 of every other file of the sample (render_scene hashed them once)
    listed = json.loads((folder / "sample.json").read_text(encoding="utf-8"))["files"]
    listed = {**listed, "sample.json": sha256_file(folder / "sample.json")}
    files = {f"samples/{sample.sample_id}/{k}": v for k, v in sorted(listed.items())}
    return {  # the *_seconds go to the run log, not the index (see TIMING_KEYS)
        "index": sample.index,
        "id": sample.sample_id,
        "status": "complete",
        "seed": sample.seed,
        "params": sample.params,
        "files": files,
        "setup_seconds": round(timings["setup"], 4),
        "render_seconds": round(timings["render"], 4),
        "write_seconds": round(timings["total"] - timings["render"] - timings["setup"] - timings["hash"], 4),
        "hash_seconds": round(timings["hash"] + time.perf_counter() - t1, 4),
    }


def session_folder(root: Path, name: str) -> Path:
    """Folder of a calibration session of the dataset."""
    return root / "calibration" / name


def render_dataset_session(
    session: dict[str, Any], root: str | Path, cameras: tuple, seed: int, threads: int | None = None
) -> dict[str, Any]:
    """Record one calibration session into ``root/calibration/<name>/`` (staged, renamed into place)."""
    import tempfile

    from pyrosynth.validation.datasets.sessions import render_session

    if threads is not None:
        import drjit as dr

        from pyrosynth.sim.mitsuba.variant import use_variant

        use_variant()
        dr.set_thread_count(max(1, int(threads)))
    root = Path(root)
    params = {k: v for k, v in session.items() if k != "name"}
    final = session_folder(root, session["name"])
    final.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{session['name']}.staging-", dir=final.parent))
    try:
        files = render_session(session["name"], params, cameras, stage, seed=seed)
        if final.exists():
            shutil.rmtree(final)
        set_published_modes(stage)
        os.replace(stage, final)
    finally:
        if stage.exists():
            shutil.rmtree(stage, ignore_errors=True)
    return {"session": session["name"], "files": files}


def _required_files(sample_record: dict[str, Any], card: dict[str, Any]) -> list[str]:
    sid = sample_record["id"]
    req = [f"samples/{sid}/sample.json"]
    for cam in card.get("channels", {}):
        req += [f"samples/{sid}/{cam}/radiance.exr", f"samples/{sid}/{cam}/camera.json"]
    return req


def _check_file(root: Path, path: Path, digest: str | None, listing: str) -> str | None:
    """The problem with one listed file (missing, SHA-256 differs from ``listing``, EXR not decodable), or None."""
    from pyrosynth.sim.io.exr import read_exr

    rel = path.relative_to(root).as_posix()
    if digest is None or not path.exists():
        return f"{rel}: missing"
    if sha256_file(path) != digest:
        return f"{rel}: corrupt (SHA-256 differs from {listing})"
    if path.suffix == ".exr":
        try:
            read_exr(path)
        except Exception as exc:  # noqa: BLE001 - any decoder failure means a bad file
            return f"{rel}: unreadable EXR ({type(exc).__name__})"
    return None


def verify_dataset(root: str | Path) -> list[str]:
    """Re-hash every file listed in the index, the sessions' and the shared cameras' manifests, decode every
    EXR, and check each sample against the dataset card.

    Returns
    -------
    list of str  One line per problem (missing sample, missing file, hash mismatch, unreadable EXR, a card
                 that disagrees with its spec or its samples, a session without its manifests or camera
                 folders, a file nothing lists); empty when the dataset is complete and intact.
    """
    root = Path(root)
    card_path = root / "dataset.json"
    if not card_path.exists():
        raise FileNotFoundError(f"not a dataset folder (no dataset.json): {str(root)!r}")
    try:
        card = json.loads(card_path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{str(card_path)!r} is not valid JSON ({exc}): the dataset card is damaged") from None
    from pyrosynth.validation.datasets.audit import card_problems, session_problems, unlisted_files

    if not isinstance(card, dict):
        raise ValueError(f"{str(card_path)!r} is not a JSON object: the dataset card is damaged")
    bad_lines: list[int] = []
    index = read_index(root, bad_lines)
    problems: list[str | None] = [
        f"index.jsonl line {n}: not a sample record (cut short by a killed run? "
        f"rerun 'pyrosynth dataset' to finish and repair)"
        for n in bad_lines
    ]
    problems += card_problems(root, card, index)
    problems += session_problems(root, card)
    listed_all: set[str] = {f for rec in index.values() for f in rec.get("files", {})}
    for manifest in [
        *root.glob("calibration/*/manifest.json"),
        *root.glob("calibration/*/*/manifest.json"),
        *root.glob(f"{CAMERAS_DIR}/*/manifest.json"),
    ]:
        files = _manifest_files(manifest) or {}
        listed_all |= {
            manifest.relative_to(root).as_posix(),
            *((manifest.parent / f).relative_to(root).as_posix() for f in files),
        }
    for sess in card.get("spec", {}).get("sessions", []):
        folder = session_folder(root, sess["name"])
        if not folder.exists():
            problems.append(f"calibration/{sess['name']}: missing (never finished)")
            continue
        for manifest in sorted([*folder.glob("manifest.json"), *folder.glob("*/manifest.json")]):
            listed = _manifest_files(manifest)
            if listed is None:
                problems.append(
                    f"{manifest.relative_to(root).as_posix()}: not a valid manifest (delete "
                    f"calibration/{sess['name']}/ and rerun to record the session again)"
                )
                continue
            problems += [
                _check_file(root, manifest.parent / rel, digest, "the session manifest")
                for rel, digest in sorted(listed.items())
            ]
    for _name, entry in sorted(card.get("camera_geometry", {}).items()):
        folder = root / entry["folder"]
        manifest = folder / "manifest.json"
        if not manifest.exists():
            problems.append(f"{entry['folder']}: missing (never finished; a rerun writes it)")
            continue
        listed = _manifest_files(manifest)
        if listed is None:
            problems.append(f"{entry['folder']}/manifest.json: not a valid manifest (a rerun writes the folder again)")
            continue
        problems += [_check_file(root, folder / rel, listed.get(rel), "the camera manifest") for rel in entry["files"]]
    # every complete sample must hold the same files, per camera, as the others
    reference: set[str] = set()
    for rec in index.values():
        if rec.get("status") == "complete":
            reference |= {rel.split("/", 2)[2] for rel in rec.get("files", {})}
    for i in range(int(card["n_samples"])):
        rec = index.get(i)
        if rec is None:
            problems.append(f"sample {i:06d}: missing (never finished)")
            continue
        if rec.get("status") != "complete":
            problems.append(f"sample {rec.get('id', i)}: status {rec.get('status')!r}: {rec.get('error', '')}")
            continue
        listed = rec.get("files", {})
        for req in _required_files(rec, card):
            if req not in listed:
                problems.append(f"sample {rec['id']}: required file {req} is not in the index")
        own = {rel.split("/", 2)[2] for rel in listed}
        for missing in sorted(reference - own):
            problems.append(f"sample {rec['id']}: lacks {missing}, which the other samples have")
        problems += [_check_file(root, root / rel, digest, "index") for rel, digest in sorted(listed.items())]
    problems += unlisted_files(root, listed_all)
    return [p for p in problems if p is not None]
