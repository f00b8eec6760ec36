"""Camera models and their scene-file tables: the pinhole camera here, ``opencv`` in :mod:`sim.opencv_camera`.

A camera records a :class:`~sim.spectral.BandSet`; its pixels are box-filtered
(each pixel integrates over its own area).  Conventions: image columns run left to
right and rows top to bottom; intrinsics are written in OpenCV's convention (pixel
centres at integer coordinates, so the principal point of an ideal centred camera
is at ((cols − 1)/2, (rows − 1)/2)).
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from scenes.objects import set_look_at_pose as _look_at_pose
from scenes.scene_file import check_keys
from sim.spectral import BandSet, SpectralResponse, load_band_set

__all__ = ["PinholeCamera", "camera_from_dict", "bands_from_table", "CAMERA_MODELS"]


def set_look_at_pose(camera: Any) -> None:
    """Validate a frozen camera's ``position``, ``look_at`` and ``up`` [m] and store them as float tuples."""
    _look_at_pose(camera, f"camera {camera.name!r}", "viewing direction", "the camera needs a viewing direction")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PinholeCamera:
    """An ideal perspective camera.

    Parameters
    ----------
    name : str                    Unique camera name (output folder name).
    bands : BandSet               Channels it records.
    resolution : (cols, rows)     Image size [px], each >= 1.
    fov_deg : float               Horizontal field of view [deg], in (0, 180).
    position : (x, y, z)          Centre of projection [m].
    look_at : (x, y, z)           A point on the optical axis [m].
    up : (x, y, z)                Up hint for the image's vertical [-]. Default (0, 0, 1).
    sensor : SensorModel or None  Sensor model producing ``raw.exr`` (:mod:`sim.sensor`). Default None.
    ground_truth : bool           Write ``ground_truth.exr`` (:mod:`sim.ground_truth`). Default True.
    """

    name: str
    bands: BandSet
    resolution: tuple[int, int]
    fov_deg: float
    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    sensor: Any = None
    ground_truth: bool = True

    model = "pinhole"

    def __post_init__(self) -> None:
        if not self.name or "/" in self.name or self.name.startswith("."):
            raise ValueError(f"camera name must be a non-empty folder name without '/'; got {self.name!r}")
        res = tuple(self.resolution)
        if len(res) != 2 or not all(isinstance(v, (int, np.integer)) and v >= 1 for v in res):
            raise ValueError(f"camera {self.name!r} resolution must be [cols, rows], integers >= 1 px; got {self.resolution!r}")
        if res[0] * res[1] > 100_000_000:
            raise ValueError(f"camera {self.name!r} resolution {res} exceeds 1e8 pixels")
        object.__setattr__(self, "resolution", (int(res[0]), int(res[1])))
        if not (0 < float(self.fov_deg) < 180):
            raise ValueError(f"camera {self.name!r} fov_deg must be within (0, 180) degrees; got {self.fov_deg!r}")
        object.__setattr__(self, "fov_deg", float(self.fov_deg))
        set_look_at_pose(self)

    @property
    def focal_length_px(self) -> float:
        """Focal length in pixels f = (cols/2)/tan(fov/2) [px]."""
        return self.resolution[0] / 2 / math.tan(math.radians(self.fov_deg) / 2)

    def intrinsics(self) -> np.ndarray:
        """3×3 camera matrix K in OpenCV's convention [px]."""
        f = self.focal_length_px
        cols, rows = self.resolution
        return np.array([[f, 0.0, (cols - 1) / 2], [0.0, f, (rows - 1) / 2], [0.0, 0.0, 1.0]])

    def scaled(self, factor: float) -> "PinholeCamera":
        """The same camera with the resolution scaled by ``factor`` (field of view kept)."""
        if not (factor > 0 and math.isfinite(factor)):
            raise ValueError(f"resolution scale must be > 0; got {factor!r}")
        cols, rows = self.resolution
        return replace(self, resolution=(max(1, round(cols * factor)), max(1, round(rows * factor))))

    def mitsuba_dict(self) -> dict[str, Any]:
        """Mitsuba ``perspective`` sensor dictionary (needs the variant set)."""
        import mitsuba as mi

        cols, rows = self.resolution
        return {
            "type": "perspective",
            "id": self.name,
            "fov": self.fov_deg,
            "fov_axis": "x",
            "near_clip": 1e-4,
            "far_clip": 1e4,
            "to_world": mi.ScalarTransform4f().look_at(origin=list(self.position), target=list(self.look_at), up=list(self.up)),
            "film": {"type": "hdrfilm", "width": cols, "height": rows, "rfilter": {"type": "box"}},
        }

    def extra_products(self, context: Any) -> list[str]:
        """Files beyond ``radiance.exr`` and ``camera.json``: raw frame and sensor truth (with a sensor), ground truth."""
        from sim.camera_products import write_camera_products

        return write_camera_products(context, sensor=self.sensor, ground_truth=self.ground_truth)

    def to_dict(self) -> dict[str, Any]:
        """The ``camera.json`` description (SI, angles in degrees, pixels as stated)."""
        return {
            "name": self.name,
            "model": self.model,
            "resolution_px": list(self.resolution),
            "fov_deg": self.fov_deg,
            "position_m": list(self.position),
            "look_at_m": list(self.look_at),
            "up": list(self.up),
            "intrinsics_opencv_px": self.intrinsics().tolist(),
            "pixel_filter": "box (each pixel integrates over its area)",
            "bands": self.bands.to_dict(),
            "sensor": None if self.sensor is None else self.sensor.to_dict(),
            "ground_truth": self.ground_truth,
        }


def _load_filter(path: Path) -> SpectralResponse:
    bs = load_band_set(path)
    if len(bs) != 1:
        raise ValueError(f"filter file {str(path)!r} must have exactly one transmittance column; got {list(bs.names)}")
    ch = bs.channels[0]
    return SpectralResponse(name=bs.name, wavelength=ch.wavelength, response=ch.response, provenance=bs.provenance)


def bands_from_table(t: dict[str, Any], base_dir: str | Path = ".") -> BandSet:
    """The band set of a camera table: ``bands`` (shipped name or CSV path) times the optional ``filter``."""
    bands_ref = t["bands"]
    p = Path(bands_ref)
    bands = load_band_set(bands_ref if not p.suffix else (p if p.is_absolute() else Path(base_dir) / p))
    if "filter" in t:
        fp = Path(t["filter"])
        bands = bands.with_filter(_load_filter(fp if fp.is_absolute() else Path(base_dir) / fp))
    return bands


def _pinhole_from_dict(t: dict[str, Any], where: str, base_dir: str | Path = ".") -> PinholeCamera:
    from sim.opencv_camera import camera_sensor

    check_keys(t, {"name", "model", "bands", "filter", "resolution", "fov_deg", "position", "look_at", "up", "sensor",
                   "f_number", "ground_truth"}, where, {"name", "bands", "resolution", "fov_deg", "position", "look_at"})
    try:
        if not isinstance(t.get("ground_truth", True), bool):
            raise ValueError(f"ground_truth must be true or false; got {t['ground_truth']!r}")
        return PinholeCamera(
            name=str(t["name"]),
            bands=bands_from_table(t, base_dir),
            resolution=tuple(t["resolution"]),
            fov_deg=t["fov_deg"],
            position=t["position"],
            look_at=t["look_at"],
            up=t.get("up", (0.0, 0.0, 1.0)),
            sensor=camera_sensor(t, where),
            ground_truth=t.get("ground_truth", True),
        )
    except (TypeError, ValueError) as exc:
        msg = str(exc)
        raise ValueError(msg if msg.startswith(where) else f"{where}: {msg}") from None


#: Camera model name → "module:function" parsing its scene-file table (imported on use).
CAMERA_MODELS: dict[str, str] = {
    "pinhole": "sim.cameras:_pinhole_from_dict",
    "opencv": "sim.opencv_camera:opencv_camera_from_dict",
    "plenoptic": "sim.plenoptic_camera:plenoptic_from_dict",
}


def camera_from_dict(t: dict[str, Any], where: str, base_dir: str | Path = ".") -> Any:
    """A camera from its scene-file table (``[[camera]]``), dispatched on ``model`` (default ``pinhole``).

    Every camera object provides ``name``, ``bands``, ``resolution``, ``to_dict()``,
    ``mitsuba_dict()``, ``scaled(factor)`` and ``extra_products(context)``.
    """
    if not isinstance(t, dict):
        raise ValueError(f"{where} must be a table")
    model = t.get("model", "pinhole")
    if model not in CAMERA_MODELS:
        raise ValueError(f"{where}.model must be one of {sorted(CAMERA_MODELS)}; got {model!r}")
    module, func = CAMERA_MODELS[model].split(":")
    return getattr(importlib.import_module(module), func)(t, where, base_dir)
