"""Where a calibration board can be held for geometric calibration, and where the cameras see it.

A lab calibrating a camera (or a stereo rig) waves a checkerboard in front of it: tilted by
10–40° about varying axes, turned in its plane, shifted across the field of view, always
fully visible in every camera (OpenCV's detector needs every inner corner).
:func:`random_board_poses` draws such poses (seeded) around the board's pose in the scene
and keeps only those every camera sees whole; :func:`project_to_image` gives the pixel
positions of world points in any of pyrosynth's cameras (OpenCV convention: pixel centres
at integer coordinates; distortion included for ``opencv`` cameras), which is the
ground truth of where a detector should find the corners.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.scenes.checks import number, vector
from pyrosynth.scenes.objects import rectangle_corners
from pyrosynth.scenes.targets import Checkerboard

__all__ = ["project_to_image", "board_visible", "random_board_poses"]


def _camera_pose(camera: Any) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(K [px], R [-], t [m]) of a camera, world → camera x_c = R X + t (OpenCV frame)."""
    if hasattr(camera, "camera_matrix"):
        return camera.camera_matrix, camera.rotation, camera.translation
    from pyrosynth.sim.cameras.opencv import pose_look_at

    R, t = pose_look_at(camera.position, camera.look_at, camera.up, f"camera {camera.name!r}")
    return camera.intrinsics(), R, t


def project_to_image(camera: Any, points: ArrayLike) -> NDArray[np.float64]:
    """Pixel coordinates (u, v) [px] of world points [m] in ``camera``, shape (n, 3) → (n, 2).

    ``opencv`` cameras project with their distortion (as ``cv2.projectPoints``); pinhole cameras
    with their ideal intrinsics.  Points behind the camera raise ValueError.
    """
    from pyrosynth.sim.cameras.distortion import project_points

    K, R, t = _camera_pose(camera)
    dist = getattr(camera, "distortion", np.zeros(5))
    return project_points(points, K, dist, R, t)


def board_visible(camera: Any, board: Checkerboard, margin_px: float = 2.0, max_view_angle_deg: float = 60.0) -> bool:
    """Whether ``camera`` sees the whole ``board`` (margin included) at least ``margin_px`` [px] inside the
    image, from its front side and at most ``max_view_angle_deg`` [deg] off its normal."""
    C = np.asarray(camera.position, float)
    v = C - np.asarray(board.center)
    cos = float(np.dot(v, board.normal)) / float(np.linalg.norm(v))
    if cos < math.cos(math.radians(max_view_angle_deg)):
        return False
    outline = np.array(rectangle_corners(board.center, board.frame(), board.size))
    K, R, t = _camera_pose(camera)
    if np.any(outline @ R.T[:, 2] + t[2] <= 0):
        return False
    # the outline's edges bow under distortion: test points along them, not only the four corners
    s = np.linspace(0.0, 1.0, 9)[:, None]
    edges = np.concatenate([outline[i] + s * (outline[(i + 1) % 4] - outline[i]) for i in range(4)])
    uv = project_to_image(camera, edges)
    cols, rows = camera.resolution
    lo, hi = margin_px - 0.5, np.array([cols, rows]) - 0.5 - margin_px
    return bool(np.all(uv >= lo) and np.all(uv <= hi))


def _rotate(v: NDArray[np.float64], axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    """Rodrigues rotation of ``v`` about the unit ``axis`` by ``angle`` [rad]."""
    return v * math.cos(angle) + np.cross(axis, v) * math.sin(angle) + axis * np.dot(axis, v) * (1 - math.cos(angle))


def random_board_poses(
    board: Checkerboard,
    cameras: tuple,
    n: int,
    *,
    rng: np.random.Generator | int | None = None,
    tilt_deg: tuple[float, float] = (10.0, 35.0),
    max_roll_deg: float = 20.0,
    shift_fraction: tuple[float, float] = (0.6, 1.2),
    depth_fraction: float = 0.1,
    margin_px: float = 2.0,
    max_tries: int = 20000,
) -> tuple[Checkerboard, ...]:
    """``n`` poses of ``board`` that every camera sees whole, drawn around its pose in the scene.

    Each pose faces the cameras' mean centre C̄, is shifted in the board's plane by up to
    ``shift_fraction`` × the board's (width, height) and along the line of sight by up to
    ``depth_fraction`` × its distance to C̄, tilted by |angle| ∈ ``tilt_deg`` about a random axis
    in its plane and turned in its plane by up to ``max_roll_deg``; draws that some camera does not
    see whole (:func:`board_visible`) are rejected.

    Parameters
    ----------
    board : Checkerboard          The board as placed in the scene (its centre is the middle of the draws).
    cameras : tuple               Cameras that must see it (``position``, ``resolution``; see :func:`project_to_image`).
    n : int                       Number of poses [-], >= 1.
    rng : Generator | int | None  Randomness; the same seed gives the same poses.
    tilt_deg : (lo, hi)           Range of the tilt magnitude [deg], 0 <= lo <= hi < 80.
    max_roll_deg : float          Largest in-plane rotation [deg], in [0, 180].
    shift_fraction : (x, y)       Largest in-plane shifts as fractions of the board width and height [-], >= 0.
    depth_fraction : float        Largest shift along the line of sight as a fraction of the distance [-], in [0, 0.9].
    margin_px : float             Border every camera must leave around the board [px], >= 0.
    max_tries : int               Draws before giving up [-].

    Returns
    -------
    tuple of Checkerboard  Copies of ``board`` in the drawn poses (``facing`` set, ``angle_deg`` the tilt).
    """
    number(n, "n", "poses", integer=True, low=1)
    lo, hi = vector(tilt_deg, "tilt_deg", "deg", 2, low=0.0, high=80.0, high_open=True)
    if not lo <= hi:
        raise ValueError(f"tilt_deg must be (lo, hi) degrees with lo <= hi; got {tilt_deg!r}")
    number(max_roll_deg, "max_roll_deg", "deg", low=0.0, high=180.0)
    vector(shift_fraction, "shift_fraction", "of the board width and height", 2, low=0.0)
    number(depth_fraction, "depth_fraction", "-", low=0.0, high=0.9)
    if not cameras:
        raise ValueError("random_board_poses needs at least one camera")
    gen = np.random.default_rng(rng)
    C = np.mean([np.asarray(c.position, float) for c in cameras], axis=0)
    c0 = np.asarray(board.center, float)
    F = board.frame()
    right, up = F[:, 0], F[:, 1]
    width, height = board.size
    distance = float(np.linalg.norm(C - c0))
    poses: list[Checkerboard] = []
    for _ in range(max_tries):
        dx, dy = gen.uniform(-1.0, 1.0, 2) * np.array(shift_fraction) * (width, height)
        dz = gen.uniform(-1.0, 1.0) * depth_fraction * distance
        centre = c0 + dx * right + dy * up
        sight = (C - centre) / np.linalg.norm(C - centre)
        centre = centre - dz * sight
        phi = gen.uniform(0.0, 2 * math.pi)
        axis = math.cos(phi) * right + math.sin(phi) * up
        angle = gen.uniform(lo, hi) * gen.choice([-1.0, 1.0])
        roll = math.radians(gen.uniform(-max_roll_deg, max_roll_deg))
        pose = replace(
            board,
            center=tuple(centre.tolist()),
            facing=tuple(C.tolist()),
            angle_deg=float(angle),
            tilt_axis=tuple(axis.tolist()),
            up=tuple(_rotate(up, sight, roll).tolist()),
        )
        if all(board_visible(cam, pose, margin_px) for cam in cameras):
            poses.append(pose)
            if len(poses) == n:
                return tuple(poses)
    raise ValueError(
        f"random_board_poses: only {len(poses)} of {n} poses in {max_tries} draws keep board "
        f"{board.name!r} inside every camera — board too large for the views, or placed outside them?"
    )
