"""Reading datasets: iterate samples, load arrays with metadata, keep ground truth apart.

:meth:`SampleView.lab` returns only what a lab would have — the camera frames (``raw.exr``
when the camera has a sensor model, otherwise the noise-free ``radiance.exr`` flagged as
an ideal linear camera), the nominal camera description, and the dataset's calibration
sessions.  :meth:`SampleView.ground_truth` returns the rest (resolved scene, fields,
per-pixel ground truth).  The harness hands ``recon`` the former only.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.sim.io.exr import read_exr
from pyrosynth.validation.datasets.writer import read_index, sample_folder

__all__ = ["DatasetReader", "SampleView", "LabCamera", "NOMINAL_CAMERA_KEYS"]

#: camera.json entries a lab knows from datasheets and its own settings.
NOMINAL_CAMERA_KEYS = ("name", "model", "resolution_px", "bands", "radiance_unit", "nominal")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class LabCamera:
    """One camera's frames as a lab sees them.

    Attributes
    ----------
    name : str                        Camera name.
    frames : dict[str, ndarray]       Channel → (rows, cols) array (DN for raw frames; band radiance
                                      [W m⁻² sr⁻¹] for an ideal camera).
    kind : str                        ``"raw"`` or ``"ideal"``.
    metadata : dict                   The EXR header metadata (integration time, gain, … for raw frames).
    nominal : dict                    Nominal camera description (see :data:`NOMINAL_CAMERA_KEYS`).
    """

    name: str
    frames: dict[str, np.ndarray]
    kind: str
    metadata: dict[str, Any]
    nominal: dict[str, Any]


class SampleView:
    """One sample of a dataset."""

    def __init__(self, root: Path, record: dict[str, Any], shared: dict[str, Path] | None = None) -> None:
        self.root = root
        self.record = record
        self._shared = shared or {}  # camera name → folder of its products stored once for the dataset
        self.id: str = record["id"]
        self.index: int = record["index"]
        self.params: dict[str, Any] = record.get("params", {})
        self.seed: int = record.get("seed", 0)
        self.status: str = record.get("status", "")
        self.folder = sample_folder(root, self.id)

    @property
    def cameras(self) -> tuple[str, ...]:
        """Camera names of this sample."""
        return tuple(sorted(p.name for p in self.folder.iterdir() if p.is_dir() and (p / "camera.json").exists()))

    def lab(self) -> dict[str, LabCamera]:
        """What a lab would have of this sample, per camera (no ground truth)."""
        out = {}
        for cam in self.cameras:
            cdir = self.folder / cam
            record = json.loads((cdir / "camera.json").read_text(encoding="utf-8"))
            nominal = {k: record[k] for k in NOMINAL_CAMERA_KEYS if k in record}
            raw = cdir / "raw.exr"
            path, kind = (raw, "raw") if raw.exists() else (cdir / "radiance.exr", "ideal")
            frames, meta = read_exr(path)
            out[cam] = LabCamera(name=cam, frames=frames, kind=kind, metadata=meta, nominal=nominal)
        return out

    def ground_truth(self) -> dict[str, Any]:
        """The sample's resolved scene, noise-free radiance and every other file, for scoring only (a
        camera's geometry stored once for the dataset, ``DIR/cameras/<camera>/``, included)."""
        gt: dict[str, Any] = {"sample": json.loads((self.folder / "sample.json").read_text(encoding="utf-8"))}
        for cam in self.cameras:
            cdir = self.folder / cam
            entry: dict[str, Any] = {"camera": json.loads((cdir / "camera.json").read_text(encoding="utf-8"))}
            for base in (self._shared.get(cam), cdir):  # a sample's own file wins over the shared one
                if base is None:
                    continue
                for exr in sorted(base.rglob("*.exr")):
                    entry[str(exr.relative_to(base))] = read_exr(exr)
                for npz in sorted(base.rglob("*.npz")):
                    with np.load(npz, allow_pickle=False) as z:
                        entry[str(npz.relative_to(base))] = {k: z[k] for k in z.files}
            gt[cam] = entry
        return gt


class DatasetReader:
    """A dataset folder written by ``pyrosynth dataset``.

    Parameters
    ----------
    root : path  The dataset folder.

    Raises
    ------
    FileNotFoundError  No ``dataset.json`` there.
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        card = self.root / "dataset.json"
        if not card.exists():
            raise FileNotFoundError(f"not a dataset folder (no dataset.json): {str(self.root)!r}")
        self.card: dict[str, Any] = json.loads(card.read_text(encoding="utf-8"))
        self._index = read_index(self.root)
        self._shared = {name: self.root / e["folder"] for name, e in self.card.get("camera_geometry", {}).items()}

    @property
    def name(self) -> str:
        return self.card["name"]

    def __len__(self) -> int:
        return int(self.card["n_samples"])

    def samples(self, status: str | None = "complete") -> Iterator[SampleView]:
        """Samples in index order (only those with ``status``; None = all recorded)."""
        for i in sorted(self._index):
            rec = self._index[i]
            if status is None or rec.get("status") == status:
                yield SampleView(self.root, rec, self._shared)

    def sample(self, key: int | str) -> SampleView:
        """One sample by index or id."""
        for rec in self._index.values():
            if rec["index"] == key or rec["id"] == key:
                return SampleView(self.root, rec, self._shared)
        raise KeyError(f"dataset {self.name!r} has no recorded sample {key!r}")

    def calibration_sessions(self) -> dict[str, Path]:
        """Session name → folder of the calibration sessions stored once for the dataset."""
        base = self.root / "calibration"
        return {p.name: p for p in sorted(base.iterdir()) if p.is_dir()} if base.exists() else {}
