"""A stereo rig's true calibration: extrinsics between its two OpenCV cameras and ``stereo.yml``.

Apart from :mod:`pyrosynth.sim.cameras.stereo` (which reads ``[[rig]]`` tables into cameras) so that
the OpenCV camera can write its rig's file without importing the rig reader.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pyrosynth.sim.cameras.filestorage import write_filestorage

__all__ = ["stereo_extrinsics", "write_stereo_calibration"]


def stereo_extrinsics(left: Any, right: Any) -> tuple[np.ndarray, np.ndarray]:
    """(R, T) with x_right = R x_left + T [-], [m] (``cv2.stereoCalibrate``'s convention)."""
    R = right.rotation @ left.rotation.T
    return R, right.translation - R @ left.translation


def write_stereo_calibration(context: Any, camera: Any) -> str | None:
    """Write ``stereo.yml`` of ``camera``'s rig into ``context.folder``; returns its name (None without the partner)."""
    role = camera.rig["role"]
    partner = next((c for c in context.scene.cameras if c.name == camera.rig["partner"]), None)
    if partner is None:  # a rig camera rendered on its own (e.g. a scene built in Python): nothing to pair
        return None
    left, right = (camera, partner) if role == "left" else (partner, camera)
    R, T = stereo_extrinsics(left, right)
    tx = np.array([[0.0, -T[2], T[1]], [T[2], 0.0, -T[0]], [-T[1], T[0], 0.0]])
    E = tx @ R
    F = np.linalg.inv(right.camera_matrix).T @ E @ np.linalg.inv(left.camera_matrix)
    cols, rows = left.resolution
    entries = {
        "rig_name": camera.rig["name"],
        "left_camera": left.name,
        "right_camera": right.name,
        "image_width": cols,
        "image_height": rows,
        "K1": left.camera_matrix,
        "D1": left.distortion[None, :],
        "K2": right.camera_matrix,
        "D2": right.distortion[None, :],
        "R": R,
        "T": T[:, None],
        "E": E,
        "F": F,
        "baseline_m": float(np.linalg.norm(T)),
        "units": "K px; T m; x_right = R x_left + T (cv2.stereoCalibrate convention)",
    }
    write_filestorage(context.folder / "stereo.yml", entries)
    return "stereo.yml"
