"""The reconstructed surface on the left camera's pixel grid, and its files ``surface.npz`` and ``surface.ply``.

``surface.npz`` (``numpy.savez_compressed``), every map at the left camera's resolution (rows, cols):

=========================  ============  ==========================================================
``points_camera_m``        (H, W, 3) m   3D point of each pixel's ray, OpenCV left-camera frame (NaN: none)
``normals_camera``         (H, W, 3) -   unit surface normal, same frame, toward the camera (NaN: none)
``theta_deg``              (H, W) deg    observation angle between normal and view ray
``temperature_K``          (H, W) K      true temperature with ε(λ, θ) at the measured θ (NaN: no θ or no table)
``radiance_temperature_K`` (H, W) K      radiance temperature T_R (ε = 1) of the measurement frame
``valid``                  (H, W) bool   a 3D point, normal and θ exist
``metadata``               str           JSON: what made the file (pipeline, calibration, inputs, versions)
=========================  ============  ==========================================================

``surface.ply``: the valid pixels as a binary little-endian PLY point cloud with the standard
vertex properties ``x y z nx ny nz`` (float32, metres, left-camera frame) and two more,
``temperature`` [K] and ``theta`` [deg]; Open3D (``o3d.io.read_point_cloud``), MeshLab and
CloudCompare read it (the extra properties show as scalar fields in the latter two).
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["SurfaceMap", "write_surface_npz", "read_surface_npz", "write_surface_ply", "SURFACE_NPZ_KEYS"]

#: The arrays of ``surface.npz`` (besides ``metadata``).
SURFACE_NPZ_KEYS = (
    "points_camera_m",
    "normals_camera",
    "theta_deg",
    "temperature_K",
    "radiance_temperature_K",
    "valid",
)


def _map(value: ArrayLike | None, shape: tuple[int, ...], name: str) -> NDArray[np.float64]:
    a = np.full(shape, np.nan) if value is None else np.array(value, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}; got {a.shape}")
    a.flags.writeable = False
    return a


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SurfaceMap:
    """Per-pixel surface of the left camera (module docstring for the quantities and units).

    Parameters
    ----------
    points_camera_m : ndarray (H, W, 3)   [m].
    normals_camera : ndarray (H, W, 3)    [-].
    theta_deg : ndarray (H, W)            [deg].
    temperature_K, radiance_temperature_K : ndarray (H, W), optional   [K] (NaN when not given).
    metadata : mapping                    JSON-ready record of what made it.
    """

    points_camera_m: NDArray[np.float64]
    normals_camera: NDArray[np.float64]
    theta_deg: NDArray[np.float64]
    temperature_K: NDArray[np.float64] | None = None
    radiance_temperature_K: NDArray[np.float64] | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        p = np.asarray(self.points_camera_m)
        if p.ndim != 3 or p.shape[2] != 3:
            raise ValueError(f"points_camera_m must have shape (rows, cols, 3) [m]; got {p.shape}")
        hw = p.shape[:2]
        object.__setattr__(self, "points_camera_m", _map(p, (*hw, 3), "points_camera_m"))
        object.__setattr__(self, "normals_camera", _map(self.normals_camera, (*hw, 3), "normals_camera"))
        for name in ("theta_deg", "temperature_K", "radiance_temperature_K"):
            object.__setattr__(self, name, _map(getattr(self, name), hw, name))
        json.dumps(dict(self.metadata))  # must be JSON-ready (raises TypeError otherwise)

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) [px]."""
        return self.theta_deg.shape

    @property
    def valid(self) -> NDArray[np.bool_]:
        """True where a 3D point, a normal and θ exist."""
        return (
            np.all(np.isfinite(self.points_camera_m), axis=2)
            & np.all(np.isfinite(self.normals_camera), axis=2)
            & np.isfinite(self.theta_deg)
        )

    def with_temperature(
        self, temperature_K: ArrayLike, radiance_temperature_K: ArrayLike | None = None, **metadata: Any
    ) -> SurfaceMap:
        """A copy with the temperature maps [K] set and ``metadata`` added."""
        return replace(
            self,
            temperature_K=np.asarray(temperature_K, float),
            radiance_temperature_K=(
                self.radiance_temperature_K
                if radiance_temperature_K is None
                else np.asarray(radiance_temperature_K, float)
            ),
            metadata={**self.metadata, **metadata},
        )


def _atomic(path: Path, write: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def write_surface_npz(path: str | Path, surface: SurfaceMap) -> Path:
    """Write ``surface.npz`` (module docstring), atomically; returns its path."""
    if not isinstance(surface, SurfaceMap):
        raise TypeError(f"surface must be a SurfaceMap; got {type(surface).__name__}")
    arrays: dict[str, Any] = {k: np.asarray(getattr(surface, k)) for k in SURFACE_NPZ_KEYS if k != "valid"}
    arrays["valid"] = surface.valid
    arrays["metadata"] = np.array(json.dumps(dict(surface.metadata)))

    def write(tmp: str) -> None:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)

    return _atomic(Path(path), write)


def read_surface_npz(path: str | Path) -> SurfaceMap:
    """Read a ``surface.npz`` back."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"surface file not found: {str(path)!r}")
    with np.load(path, allow_pickle=False) as z:
        missing = [k for k in SURFACE_NPZ_KEYS if k not in z]
        if missing:
            raise ValueError(f"{str(path)!r} is not a surface.npz: no {', '.join(missing)}")
        meta = json.loads(str(z["metadata"])) if "metadata" in z else {}
        return SurfaceMap(
            points_camera_m=z["points_camera_m"],
            normals_camera=z["normals_camera"],
            theta_deg=z["theta_deg"],
            temperature_K=z["temperature_K"],
            radiance_temperature_K=z["radiance_temperature_K"],
            metadata=meta,
        )


def write_surface_ply(path: str | Path, surface: SurfaceMap) -> Path:
    """Write the valid pixels of ``surface`` as ``surface.ply`` (module docstring), atomically; returns its path."""
    if not isinstance(surface, SurfaceMap):
        raise TypeError(f"surface must be a SurfaceMap; got {type(surface).__name__}")
    v = surface.valid
    names = ("x", "y", "z", "nx", "ny", "nz", "temperature", "theta")
    cols = [
        surface.points_camera_m[v],
        surface.normals_camera[v],
        np.asarray(surface.temperature_K)[v][:, None],
        surface.theta_deg[v][:, None],
    ]
    data = np.hstack(cols).astype("<f4") if v.any() else np.zeros((0, len(names)), "<f4")
    header = [
        "ply",
        "format binary_little_endian 1.0",
        "comment pyrosynth stereo surface: OpenCV left-camera frame, x y z [m], normals toward the camera, "
        "temperature [K] (NaN: none), theta [deg]",
        f"element vertex {len(data)}",
        *(f"property float {n}" for n in names),
        "end_header",
    ]

    def write(tmp: str) -> None:
        with open(tmp, "wb") as f:
            f.write(("\n".join(header) + "\n").encode("ascii"))
            f.write(np.ascontiguousarray(data).tobytes())

    return _atomic(Path(path), write)
