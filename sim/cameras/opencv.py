"""A calibrated camera in OpenCV's convention: intrinsics K, distortion (k1 k2 p1 p2 k3), extrinsics R, t.

The camera renders through the ``distorted_pinhole`` sensor, so its images are distorted
exactly as ``cv2.projectPoints`` with its calibration predicts.  Besides ``radiance.exr`` and
``camera.json`` it writes ``calibration.yml`` (``cv2.FileStorage``: ``image_width``,
``image_height``, ``camera_matrix``, ``distortion_coefficients``, ``R``, ``t``, ``rvec``; R and
t map world to camera, x_c = R X + t, t in metres), and for a member of a stereo rig
``stereo.yml`` (:mod:`pyrosynth.sim.cameras.stereo`); with a ``sensor`` also ``raw.exr`` and
``sensor_truth.exr``, and ``ground_truth.exr`` unless ``ground_truth = false``
(:mod:`pyrosynth.sim.truth.camera_products`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pyrosynth.scenes.checks import InputTypeError, boolean, check_keys, finite_array, positive, prefixed, vector
from pyrosynth.sim.cameras.distortion import check_invertible
from pyrosynth.sim.cameras.filestorage import write_filestorage
from pyrosynth.sim.cameras.stereo_calibration import write_stereo_calibration
from pyrosynth.sim.cameras.tables import bands_from_table, camera_name, camera_resolution, camera_sensor
from pyrosynth.sim.sensor.model import SensorModel

__all__ = ["OpenCVCamera", "pose_look_at", "opencv_camera_from_dict", "OPENCV_KEYS"]


def pose_look_at(
    position: Any, look_at: Any, up: Any = (0.0, 0.0, 1.0), where: str = "camera"
) -> tuple[NDArray, NDArray]:
    """World→camera (R, t) of a camera at ``position`` [m] looking at ``look_at`` [m], image up along ``up``.

    OpenCV's camera frame: z forward, x right (= forward × up), y down.
    """
    C, T, U = (
        np.array(vector(v, f"{where} {key}", unit))
        for v, key, unit in ((position, "position", "m"), (look_at, "look_at", "m"), (up, "up", "-"))
    )
    z = T - C
    if np.linalg.norm(z) == 0:
        raise ValueError(f"{where}: position and look_at must be distinct [m]; got {C.tolist()}, {T.tolist()}")
    z /= np.linalg.norm(z)
    x = np.cross(z, U)
    if np.linalg.norm(x) < 1e-9 * max(np.linalg.norm(U), 1e-300):
        raise ValueError(f"{where}: up {U.tolist()} is parallel to the viewing direction")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return R, -R @ C


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class OpenCVCamera:
    """A pinhole camera with lens distortion, parameterised as OpenCV calibrates it.

    Parameters
    ----------
    name : str                       Unique camera name (output folder).
    bands : BandSet                  Channels it records.
    resolution : (cols, rows)        Image size [px].
    camera_matrix : ndarray (3, 3)   K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] [px] (no skew).
    distortion : ndarray (5,)        (k1, k2, p1, p2, k3) [-].
    rotation : ndarray (3, 3)        R, world → camera [-], orthonormal, det +1.
    translation : ndarray (3,)       t, world → camera [m] (x_c = R X + t).
    sensor : SensorModel or None     Sensor model producing ``raw.exr``.
    ground_truth : bool              Write ``ground_truth.exr``. Default True.
    rig : dict or None               {"name", "role" ("left"/"right"), "partner"} for a stereo-rig member.
    """

    name: str
    bands: Any
    resolution: tuple[int, int]
    camera_matrix: NDArray[np.float64]
    distortion: NDArray[np.float64]
    rotation: NDArray[np.float64]
    translation: NDArray[np.float64]
    sensor: SensorModel | None = None
    ground_truth: bool = True
    rig: dict | None = None

    model = "opencv"

    def __post_init__(self) -> None:
        w = f"camera {camera_name(self.name)!r}"
        object.__setattr__(self, "resolution", camera_resolution(self.resolution, w))
        object.__setattr__(self, "ground_truth", boolean(self.ground_truth, f"{w} ground_truth"))
        K = finite_array(self.camera_matrix, f"{w} camera_matrix", "px", shape=(3, 3), read_only=True)
        if not (
            K[0, 0] > 0
            and K[1, 1] > 0
            and K[0, 1] == 0
            and K[1, 0] == 0
            and K[2, 0] == 0
            and K[2, 1] == 0
            and K[2, 2] == 1
        ):
            raise ValueError(
                f"{w} camera_matrix must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0 px; got {K.tolist()}"
            )
        object.__setattr__(self, "camera_matrix", K)
        d = finite_array(self.distortion, f"{w} distortion (k1, k2, p1, p2[, k3])", "-").ravel()
        if d.size == 4:
            d = np.append(d, 0.0)
        object.__setattr__(
            self, "distortion", finite_array(d, f"{w} distortion (k1, k2, p1, p2, k3)", "-", shape=(5,), read_only=True)
        )
        R = finite_array(self.rotation, f"{w} rotation", "-", shape=(3, 3), read_only=True)
        if not (np.allclose(R @ R.T, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0):
            raise ValueError(f"{w} rotation must be a proper rotation matrix (R Rᵀ = I, det R = +1); got {R.tolist()}")
        object.__setattr__(self, "rotation", R)
        object.__setattr__(
            self, "translation", finite_array(self.translation, f"{w} translation", "m", shape=(3,), read_only=True)
        )
        if self.sensor is not None and not isinstance(self.sensor, SensorModel):
            raise InputTypeError(f"{w} sensor must be a SensorModel; got {type(self.sensor).__name__}")
        check_invertible(K, self.distortion, self.resolution, w)

    # ------------------------------------------------------------------ geometry
    @property
    def position(self) -> NDArray[np.float64]:
        """Centre of projection C = −Rᵀ t [m]."""
        return -self.rotation.T @ self.translation

    @property
    def rvec(self) -> NDArray[np.float64]:
        """Rodrigues vector of R [rad]."""
        import cv2

        return cv2.Rodrigues(self.rotation)[0].ravel()

    def intrinsics(self) -> NDArray[np.float64]:
        """3×3 camera matrix K [px]."""
        return self.camera_matrix.copy()

    def project(self, points: Any) -> NDArray[np.float64]:
        """Pixel coordinates [px] of world points [m], shape (n, 3) → (n, 2)."""
        from pyrosynth.sim.cameras.distortion import project_points

        return project_points(points, self.camera_matrix, self.distortion, self.rotation, self.translation)

    def scaled(self, factor: float) -> OpenCVCamera:
        """The same camera sampled at ``factor`` × the resolution (field of view and distortion kept)."""
        factor = positive(factor, "resolution scale", "-")
        cols, rows = self.resolution
        nc, nr = max(1, round(cols * factor)), max(1, round(rows * factor))
        sx, sy = nc / cols, nr / rows
        K = self.camera_matrix.copy()
        K[0, 0] *= sx
        K[1, 1] *= sy
        K[0, 2] = (K[0, 2] + 0.5) * sx - 0.5
        K[1, 2] = (K[1, 2] + 0.5) * sy - 0.5
        return replace(self, resolution=(nc, nr), camera_matrix=K)

    # ------------------------------------------------------------------ Mitsuba and records
    def mitsuba_dict(self) -> dict[str, Any]:
        """Mitsuba ``distorted_pinhole`` sensor dictionary (needs the variant set)."""
        import mitsuba as mi

        M = np.eye(4)
        M[:3, :3] = self.rotation.T
        M[:3, 3] = self.position
        (fx, _, cx), (_, fy, cy) = self.camera_matrix[0], self.camera_matrix[1]
        k1, k2, p1, p2, k3 = (float(v) for v in self.distortion)
        cols, rows = self.resolution
        return {
            "type": "distorted_pinhole",
            "id": self.name,
            "fx": float(fx),
            "fy": float(fy),
            "cx": float(cx),
            "cy": float(cy),
            "k1": k1,
            "k2": k2,
            "p1": p1,
            "p2": p2,
            "k3": k3,
            "to_world": mi.ScalarTransform4f(M.tolist()),
            "film": {"type": "hdrfilm", "width": cols, "height": rows, "rfilter": {"type": "box"}},
        }

    def calibration_entries(self) -> dict[str, Any]:
        """What ``calibration.yml`` holds (OpenCV names)."""
        cols, rows = self.resolution
        return {
            "camera_name": self.name,
            "image_width": cols,
            "image_height": rows,
            "camera_matrix": self.camera_matrix,
            "distortion_coefficients": self.distortion[None, :],
            "R": self.rotation,
            "t": self.translation[:, None],
            "rvec": self.rvec[:, None],
            "units": "camera_matrix px; t m (world to camera: x_c = R X + t); rvec rad",
        }

    def extra_products(self, context: Any) -> list[str]:
        """``calibration.yml`` (and ``stereo.yml`` for a rig member), raw frame, sensor truth, ground truth."""
        from pyrosynth.sim.truth.camera_products import write_camera_products

        files = [write_filestorage(context.folder / "calibration.yml", self.calibration_entries()).name]
        if self.rig is not None:
            stereo = write_stereo_calibration(context, self)
            files += [stereo] if stereo else []
        return files + write_camera_products(context, sensor=self.sensor, ground_truth=self.ground_truth)

    def to_dict(self) -> dict[str, Any]:
        """The ``camera.json`` description (SI; pixels as stated)."""
        d = {
            "name": self.name,
            "model": self.model,
            "resolution_px": list(self.resolution),
            "camera_matrix_px": self.camera_matrix.tolist(),
            "distortion_opencv": self.distortion.tolist(),
            "distortion_order": ["k1", "k2", "p1", "p2", "k3"],
            "rotation_world_to_camera": self.rotation.tolist(),
            "translation_world_to_camera_m": self.translation.tolist(),
            "rvec_world_to_camera_rad": self.rvec.tolist(),
            "position_m": self.position.tolist(),
            "camera_frame": "OpenCV: x right, y down, z forward; x_c = R X + t",
            "pixel_convention": "pixel centres at integer coordinates (OpenCV)",
            "pixel_filter": "box (each pixel integrates over its area in the distorted image)",
            "calibration_file": "calibration.yml (cv2.FileStorage)",
            "bands": self.bands.to_dict(),
            "sensor": None if self.sensor is None else self.sensor.to_dict(),
            "ground_truth": self.ground_truth,
        }
        if self.rig is not None:
            d["rig"] = dict(self.rig, calibration_file="stereo.yml (cv2.FileStorage)")
        return d


#: Keys of an ``opencv`` camera table.
OPENCV_KEYS = {
    "name",
    "model",
    "bands",
    "filter",
    "resolution",
    "intrinsics_px",
    "distortion",
    "position",
    "look_at",
    "up",
    "rotation",
    "translation",
    "f_number",
    "sensor",
    "ground_truth",
}


def opencv_camera_from_dict(
    t: dict[str, Any], where: str, base_dir: str | Path = ".", rig: dict | None = None
) -> OpenCVCamera:
    """An :class:`OpenCVCamera` from a ``model = "opencv"`` camera table."""
    check_keys(t, OPENCV_KEYS, where, {"name", "bands", "resolution", "intrinsics_px"})
    with prefixed(where):
        has_look, has_rt = "position" in t or "look_at" in t, "rotation" in t or "translation" in t
        if has_look == has_rt:
            raise ValueError("give the pose either as position + look_at (+ up) or as rotation + translation")
        if has_look:
            check_keys(
                {k: t[k] for k in ("position", "look_at") if k in t},
                {"position", "look_at"},
                where,
                {"position", "look_at"},
            )
            R, tr = pose_look_at(t["position"], t["look_at"], t.get("up", (0.0, 0.0, 1.0)), where)
        else:
            check_keys(
                {k: t[k] for k in ("rotation", "translation") if k in t},
                {"rotation", "translation"},
                where,
                {"rotation", "translation"},
            )
            R, tr = t["rotation"], t["translation"]
        fx, fy, cx, cy = vector(t["intrinsics_px"], f"{where}.intrinsics_px", "px", 4)
        return OpenCVCamera(
            name=t["name"],
            bands=bands_from_table(t, base_dir),
            resolution=t["resolution"],
            camera_matrix=[[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]],
            distortion=t.get("distortion", (0.0, 0.0, 0.0, 0.0, 0.0)),
            rotation=R,
            translation=tr,
            sensor=camera_sensor(t, where),
            ground_truth=t.get("ground_truth", True),
            rig=rig,
        )
