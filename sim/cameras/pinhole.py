"""Camera models and their scene-file tables: the pinhole camera here, ``opencv`` in :mod:`pyrosynth.sim.cameras.opencv`.

A camera records a :class:`~pyrosynth.sim.physics.spectral.BandSet`; its pixels are box-filtered
(each pixel integrates over its own area).  Conventions: image columns run left to
right and rows top to bottom; intrinsics are written in OpenCV's convention (pixel
centres at integer coordinates, so the principal point of an ideal centred camera
is at ((cols − 1)/2, (rows − 1)/2)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.scenes.checks import boolean, check_keys, number, positive, prefixed
from pyrosynth.sim.cameras.tables import (
    bands_from_table,
    camera_name,
    camera_resolution,
    camera_sensor,
    set_look_at_pose,
)
from pyrosynth.sim.physics.spectral import BandSet

__all__ = ["PinholeCamera", "pinhole_from_dict"]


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
    sensor : SensorModel or None  Sensor model producing ``raw.exr`` (:mod:`pyrosynth.sim.sensor.model`). Default None.
    ground_truth : bool           Write ``ground_truth.exr`` (:mod:`pyrosynth.sim.truth.surface`). Default True.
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
        w = f"camera {camera_name(self.name)!r}"
        object.__setattr__(self, "resolution", camera_resolution(self.resolution, w))
        object.__setattr__(
            self,
            "fov_deg",
            number(self.fov_deg, f"{w} fov_deg", "deg", low=0.0, high=180.0, low_open=True, high_open=True),
        )
        object.__setattr__(self, "ground_truth", boolean(self.ground_truth, f"{w} ground_truth"))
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

    def scaled(self, factor: float) -> PinholeCamera:
        """The same camera with the resolution scaled by ``factor`` (field of view kept)."""
        factor = positive(factor, "resolution scale", "-")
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
            "to_world": mi.ScalarTransform4f().look_at(
                origin=list(self.position), target=list(self.look_at), up=list(self.up)
            ),
            "film": {"type": "hdrfilm", "width": cols, "height": rows, "rfilter": {"type": "box"}},
        }

    def extra_products(self, context: Any) -> list[str]:
        """Files beyond ``radiance.exr`` and ``camera.json``: raw frame and sensor truth (with a sensor), ground truth."""
        from pyrosynth.sim.truth.camera_products import write_camera_products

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


def pinhole_from_dict(t: dict[str, Any], where: str, base_dir: str | Path = ".") -> PinholeCamera:
    check_keys(
        t,
        {
            "name",
            "model",
            "bands",
            "filter",
            "resolution",
            "fov_deg",
            "position",
            "look_at",
            "up",
            "sensor",
            "f_number",
            "ground_truth",
        },
        where,
        {"name", "bands", "resolution", "fov_deg", "position", "look_at"},
    )
    with prefixed(where):
        return PinholeCamera(
            name=t["name"],
            bands=bands_from_table(t, base_dir),
            resolution=t["resolution"],
            fov_deg=t["fov_deg"],
            position=t["position"],
            look_at=t["look_at"],
            up=t.get("up", (0.0, 0.0, 1.0)),
            sensor=camera_sensor(t, where),
            ground_truth=t.get("ground_truth", True),
        )
