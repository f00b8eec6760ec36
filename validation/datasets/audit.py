"""What ``pyrosynth dataset verify`` checks beyond the listed files' hashes: the card against its own spec and the
samples, the calibration sessions' manifests and folders, and files that nothing lists.

Used by :func:`pyrosynth.validation.datasets.writer.verify_dataset`; each function returns one line per problem.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from pyrosynth.scenes.ground_truth import GROUND_TRUTH_DIR
from pyrosynth.validation.datasets.spec import sample_seed

__all__ = ["CARD_HASH_KEY", "NOT_LISTED", "card_sha256", "card_problems", "session_problems", "unlisted_files"]

#: Key of every index record holding the SHA-256 of ``dataset.json`` as it was when the sample was made.
CARD_HASH_KEY = "dataset_sha256"
#: Files of a dataset folder that no index or manifest lists, by design: the card, its README.md (the dataset card
#: a hub shows, checked against the card instead) and the index themselves, the run log (timings, not part of the
#: dataset's identity) and the lock.
NOT_LISTED = frozenset({"dataset.json", "README.md", "index.jsonl", "run_log.jsonl", ".lock"})


def card_sha256(root: Path) -> str:
    """SHA-256 of ``root/dataset.json``'s bytes."""
    return hashlib.sha256((root / "dataset.json").read_bytes()).hexdigest()


def card_problems(root: Path, card: dict[str, Any], index: dict[int, dict[str, Any]]) -> list[str]:
    """``dataset.json`` checked against its own spec (the spec hash, the copies of name, root seed and sample
    count) and against the samples (their card hash, seeds, cameras, indices)."""
    problems = []
    spec = card.get("spec")
    if not isinstance(spec, dict):
        return ["dataset.json: no 'spec' table (the card is damaged)"]
    text = json.dumps(spec, sort_keys=True, separators=(",", ":"))
    if hashlib.sha256(text.encode()).hexdigest() != card.get("spec_hash"):
        problems.append("dataset.json: spec_hash does not match its spec (the spec or the hash was edited)")
    for key, spec_key in (("name", "name"), ("root_seed", "root_seed"), ("n_samples", "n_samples")):
        if card.get(key) != spec.get(spec_key):
            problems.append(f"dataset.json: {key} {card.get(key)!r} differs from the spec's {spec.get(spec_key)!r}")
    from pyrosynth.validation.datasets.card import CARD_FILE, dataset_card

    readme = root / CARD_FILE
    if not readme.is_file():
        problems.append(f"{CARD_FILE}: missing (the dataset card pyrosynth writes beside dataset.json)")
    elif readme.read_text(encoding="utf-8") != dataset_card(card):
        problems.append(f"{CARD_FILE}: differs from the dataset card dataset.json gives (edited or stale)")
    digest = card_sha256(root)
    n = spec.get("n_samples") if isinstance(spec.get("n_samples"), int) else card.get("n_samples")
    channels = set(card.get("channels", {}))
    for i, rec in sorted(index.items()):
        sid = rec.get("id", f"{i:06d}")
        if not isinstance(n, int) or not 0 <= i < n:
            problems.append(f"sample {sid}: in the index but not in the spec ({n} samples)")
            continue
        if rec.get("status") != "complete":
            continue
        if rec.get(CARD_HASH_KEY) != digest:
            problems.append(f"sample {sid}: made with another dataset.json (the card was edited or replaced)")
        root_seed = spec.get("root_seed")
        if isinstance(root_seed, int) and rec.get("seed") != sample_seed(root_seed, i, 0):
            problems.append(f"sample {sid}: seed {rec.get('seed')!r} is not the one root_seed {root_seed} gives")
        cams = {rel.split("/")[2] for rel in rec.get("files", {}) if rel.count("/") >= 3} - {GROUND_TRUTH_DIR}
        if cams != channels:
            problems.append(
                f"sample {sid}: cameras {sorted(cams)} differ from dataset.json channels {sorted(channels)}"
            )
    return problems


def _session_cameras(spec: dict[str, Any]) -> list[str]:
    """The cameras a per-camera session records: those of the base scene with a sensor (and chosen by the spec)."""
    doc = spec.get("base_scene_document", {})
    chosen = spec.get("cameras")
    cams = doc.get("camera", []) if isinstance(doc, dict) else []
    return [
        c["name"]
        for c in (cams if isinstance(cams, list) else [cams])
        if isinstance(c, dict)
        and "sensor" in c
        and isinstance(c.get("name"), str)
        and (chosen is None or c["name"] in chosen)
    ]


def session_problems(root: Path, card: dict[str, Any]) -> list[str]:
    """Every session of the spec has its folder and its manifest(s): one per camera with a sensor (darks,
    blackbody, white), or one for the whole session (checkerboard)."""
    problems = []
    spec = card.get("spec", {})
    sessions = spec.get("sessions", []) if isinstance(spec, dict) else []
    for sess in sessions:
        name = sess.get("name") if isinstance(sess, dict) else None
        folder = root / "calibration" / str(name)
        if not folder.exists():
            continue  # reported as missing by verify_dataset
        if name == "checkerboard":
            if not (folder / "manifest.json").exists() and not list(folder.glob("*/manifest.json")):
                problems.append(f"calibration/{name}: no manifest.json (the session is incomplete)")
            continue
        for cam in _session_cameras(spec):
            if not (folder / cam).is_dir():
                problems.append(f"calibration/{name}/{cam}: missing (the session records every camera with a sensor)")
            elif not (folder / cam / "manifest.json").exists():
                problems.append(f"calibration/{name}/{cam}/manifest.json: missing (the session is incomplete)")
    listed_names = {s.get("name") for s in sessions if isinstance(s, dict)}
    for extra in (
        sorted(p.name for p in (root / "calibration").iterdir() if p.name not in listed_names)
        if (root / "calibration").is_dir()
        else ()
    ):
        problems.append(f"calibration/{extra}: not a session of the spec")
    return problems


def unlisted_files(root: Path, listed: set[str]) -> list[str]:
    """Every file under ``root`` that neither the index nor a manifest lists (``listed``: paths relative to
    ``root``), :data:`NOT_LISTED` apart."""
    out = []
    for p in sorted(root.rglob("*")):
        if p.is_dir() and not p.is_symlink():
            continue
        rel = p.relative_to(root).as_posix()
        if rel not in listed and rel not in NOT_LISTED:
            out.append(f"{rel}: not listed by the index or any manifest (an extra or left-over file)")
    return out
