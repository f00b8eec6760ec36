"""Ground truth of checkerboard views through a focused plenoptic camera (for scoring plenoptic calibrations).

For a camera and a posed board :func:`board_truth` gives, from the camera's exact thin-lens geometry
(:mod:`pyrosynth.sim.plenoptic.geometry`):

* ``corners_camera_m`` (n, 3): the board's inner corners in the camera frame **as OpenCV's** (x right, y down,
  z forward, origin at the main-lens centre) [m] — the frame recon calibrates in; the simulator's own camera
  frame (Mitsuba's: X left, Y up) is (−x, −y, z);
* ``virtual_image_px`` (n, 2): their main-lens images V projected onto the sensor [px]; ``S_v_m`` (n,) [m],
  ``beta_m`` (n,) = l_m/S_v [-];
* every image point of every corner (``point``, ``lens`` (row of ``microlenses.npz``), ``uv_px``, and the flags
  ``in_own_micro_image``, ``chief_ray_passes``, ``unclipped`` of :class:`~pyrosynth.sim.plenoptic.geometry.ImagePoints`).

:func:`camera_truth` gives the camera in the calibration paper's notation (f, L, l_m, S_v and β_m of a depth,
pitch, principal point, per lens type the in-focus S_v and β_m).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["OPENCV_FROM_CAMERA", "board_truth", "camera_truth", "write_board_truth"]

#: The simulator's camera frame (Mitsuba: X left, Y up, Z forward) → OpenCV's (x right, y down, z forward).
OPENCV_FROM_CAMERA = np.array([-1.0, -1.0, 1.0])


def board_truth(camera: Any, board: Any, table: Any = None) -> dict[str, np.ndarray]:
    """Arrays of the module docstring for one board (a :class:`~pyrosynth.scenes.targets.Checkerboard`) seen by
    ``camera`` (a :class:`~pyrosynth.sim.plenoptic.camera.PlenopticCamera`)."""
    from pyrosynth.sim.plenoptic.geometry import project_camera

    o = camera.optics
    table = table if table is not None else camera.microlens_table()
    P = camera.world_to_camera(board.corner_positions())
    ip = project_camera(o, table, P)
    b = o.image_distance(P[:, 2])
    V = ip.virtual_point
    u0, v0 = o.principal_point_px
    return {
        "corners_camera_m": P * OPENCV_FROM_CAMERA,
        "corners_world_m": board.corner_positions(),
        "object_points_board_m": board.object_points(),
        "virtual_image_px": np.stack([V[:, 0] / o.pixel_pitch + u0, V[:, 1] / o.pixel_pitch + v0], axis=1),
        "S_v_m": o.L - b,
        "beta_m": o.l_m / (o.L - b),
        "point": ip.point_index,
        "lens": ip.lens_id,
        "uv_px": ip.position_px,
        "in_own_micro_image": ip.in_own_micro_image,
        "chief_ray_passes": ip.chief_ray_passes,
        "unclipped": ip.unclipped,
    }


def camera_truth(camera: Any, depth_m: float | None = None) -> dict[str, Any]:
    """The camera in the calibration paper's notation, SI (``depth_m``: the object depth whose S_v and β_m are
    given, default the lens type 0's focus distance)."""
    o = camera.optics
    z = float(depth_m if depth_m is not None else (o.focus_distance or float("nan")))
    b = float(o.image_distance(z))
    types = []
    for t, f in enumerate(o.f_MLA):
        inv = 1.0 / f - 1.0 / o.l_m
        sv = 1.0 / inv if inv != 0 else float("inf")
        types.append({"type": t, "f_MLA": f, "S_v_in_focus": sv, "beta_m_in_focus": o.l_m / sv})
    return {
        "f": o.f_main,
        "L": o.L,
        "l_m": o.l_m,
        "D": o.D,
        "d": o.d,
        "p": o.p,
        "pixel_pitch": o.pixel_pitch,
        "u0": o.principal_point_px[0],
        "v0": o.principal_point_px[1],
        "depth": z,
        "b": b,
        "S_v": o.L - b,
        "beta_m": o.l_m / (o.L - b),
        "micro_image_pitch_px": o.p * (1 + o.l_m / o.L) / o.pixel_pitch,
        "epsilon": o.l_m / o.L,
        "mla_layout": o.mla_layout,
        "mla_rotation_deg": o.mla_rotation_deg,
        "lens_types": types,
        "resolution": list(o.resolution),
        "frame": "recon's camera frame is OpenCV's (x right, y down, z forward); the simulator's is (-x, -y, z)",
    }


def write_board_truth(camera: Any, boards: dict[str, Any], folder: str | Path) -> list[str]:
    """``folder/<shot>.npz`` (:func:`board_truth`) for every shot → board, ``folder/microlenses.npz`` and
    ``folder/camera_paper.json`` (:func:`camera_truth` at the boards' mean depth); returns the file names."""
    import json

    from pyrosynth.sim.plenoptic.products import write_microlenses

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    table = camera.microlens_table()
    names, depths = [write_microlenses(camera, folder)], []
    for shot, board in boards.items():
        arrays = board_truth(camera, board, table)
        np.savez_compressed(folder / f"{shot}.npz", **arrays)
        depths.append(float(arrays["corners_camera_m"][:, 2].mean()))
        names.append(f"{shot}.npz")
    record = camera_truth(camera, float(np.mean(depths)) if depths else None)
    (folder / "camera_paper.json").write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    return [*names, "camera_paper.json"]
