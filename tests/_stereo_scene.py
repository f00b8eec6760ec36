"""Exact synthetic stereo views for the stereo tests: a textured plane seen by a calibrated pair.

Independent of the code under test: each camera pixel is integrated over ``supersample``² sub-pixel rays
(undistorted with OpenCV's ``cv2.undistortPointsIter``), each ray intersected with the plane in closed form,
and the plane's texture evaluated analytically there — a band-limited random field, a sum of sinusoids with
wavelengths between ``min_wavelength_m`` and 4× that on the plane.  The true correspondence of a left pixel
is its ray's plane point projected into the right camera with ``cv2.projectPoints``.
"""

from __future__ import annotations

import cv2
import numpy as np

from pyrosynth.recon.stereo_calibration import StereoCalibration
from pyrosynth.sim.cameras.stereo import convergent_extrinsics

__all__ = ["lab_rig", "plane_frame", "render_plane", "true_match"]


def lab_rig(distortion: bool = True) -> StereoCalibration:
    """The ``stereo_nir_lab`` preset's rig (sim/cameras/stereo.py): 320 × 256, 0.15 m baseline, 8° convergence."""
    R, T = convergent_extrinsics(0.15, 8.0)
    K1 = np.array([[533.3, 0.0, 161.2], [0.0, 533.3, 126.4], [0.0, 0.0, 1.0]])
    K2 = np.array([[531.8, 0.0, 158.7], [0.0, 532.1, 129.1], [0.0, 0.0, 1.0]])
    D1 = np.array([-0.18, 0.12, 4e-4, -3e-4, 0.0]) if distortion else np.zeros(5)
    D2 = np.array([-0.17, 0.10, -2e-4, 5e-4, 0.0]) if distortion else np.zeros(5)
    return StereoCalibration(K1=K1, D1=D1, K2=K2, D2=D2, R=R, T=T, image_size=(320, 256))


def plane_frame(centre: np.ndarray, normal: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centre, unit normal, 2×3 in-plane axes) of a plane in the left-camera frame."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(n, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    return np.asarray(centre, float), n, np.stack([a, b])


def _texture(st: np.ndarray, min_wavelength_m: float, rng: int) -> np.ndarray:
    gen = np.random.default_rng(rng)
    k = 48
    lam = min_wavelength_m * (1.0 + 3.0 * gen.random(k))
    ang = gen.uniform(0, np.pi, k)
    freq = np.stack([np.cos(ang), np.sin(ang)], axis=1) / lam[:, None]
    phase = gen.uniform(0, 2 * np.pi, k)
    out = np.zeros(st.shape[0])
    for f, ph in zip(freq, phase):
        out += np.cos(2 * np.pi * (st @ f) + ph)
    return 1.0 + 0.25 * out / np.sqrt(k / 2)


_RAYS: dict[bytes, np.ndarray] = {}


def _rays(K: np.ndarray, D: np.ndarray, size: tuple[int, int], supersample: int) -> np.ndarray:
    """Normalised ray directions (x, y, 1) of every sub-pixel sample, rows outer (cached: undistorting millions
    of points takes seconds)."""
    key = np.asarray(K, float).tobytes() + np.asarray(D, float).tobytes() + bytes(f"{size}{supersample}", "ascii")
    if key not in _RAYS:
        _RAYS[key] = _undistorted_rays(K, D, size, supersample)
    return _RAYS[key]


def _undistorted_rays(K: np.ndarray, D: np.ndarray, size: tuple[int, int], supersample: int) -> np.ndarray:
    cols, rows = size
    o = (np.arange(supersample) + 0.5) / supersample - 0.5
    u = (np.arange(cols)[:, None] + o[None, :]).ravel()
    v = (np.arange(rows)[:, None] + o[None, :]).ravel()
    U, V = np.meshgrid(u, v)
    uv = np.stack([U.ravel(), V.ravel()], axis=1).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-14)
    xy = cv2.undistortPointsIter(uv, K, D, None, None, crit).reshape(-1, 2)
    return np.column_stack([xy, np.ones(len(xy))])


def render_plane(
    rig: StereoCalibration,
    centre,
    normal,
    *,
    half_size_m: float = 0.05,
    min_wavelength_m: float = 2e-3,
    supersample: int = 3,
    rng: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """(left, right) images (rows, cols) of the textured square plane (texture 0 outside it) [arbitrary unit]."""
    c, n, axes = plane_frame(centre, normal)
    images = []
    for K, D, R, T in ((rig.K1, rig.D1, np.eye(3), np.zeros(3)), (rig.K2, rig.D2, rig.R, rig.T)):
        d = _rays(K, D, rig.image_size, supersample) @ R  # ray directions in the left frame: Rᵀ d_cam
        origin = -R.T @ T
        s = ((c - origin) @ n) / (d @ n)
        X = origin + s[:, None] * d
        st = (X - c) @ axes.T
        inside = np.all(np.abs(st) <= half_size_m, axis=1) & (s > 0)
        val = np.where(inside, _texture(st, min_wavelength_m, rng), 0.0)
        cols, rows = rig.image_size
        k = supersample
        images.append(val.reshape(rows, k, cols, k).mean(axis=(1, 3)))
    return images[0], images[1]


def true_match(rig: StereoCalibration, centre, normal, left_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(plane points [m] in the left frame, their right-image positions [px]) of left pixel positions (n, 2)."""
    c, n, _ = plane_frame(centre, normal)
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-14)
    xy = cv2.undistortPointsIter(
        np.asarray(left_px, float).reshape(-1, 1, 2), rig.K1, rig.D1, None, None, crit
    ).reshape(-1, 2)
    d = np.column_stack([xy, np.ones(len(xy))])
    X = d * ((c @ n) / (d @ n))[:, None]
    rv, _ = cv2.Rodrigues(rig.R)
    uv, _ = cv2.projectPoints(X.reshape(-1, 1, 3), rv, rig.T, rig.K2, rig.D2)
    return X, uv.reshape(-1, 2)


def render_board(
    K: np.ndarray,
    D: np.ndarray,
    size: tuple[int, int],
    rvec: np.ndarray,
    tvec: np.ndarray,
    inner_corners: tuple[int, int],
    square_m: float,
    *,
    supersample: int = 4,
) -> np.ndarray:
    """Image (rows, cols) of a printed checkerboard (white 1, black 0.05, a one-square white margin; the dark
    surroundings 0.02) whose board frame (x right, y down, z into the board; first inner corner at the origin)
    is at (rvec, tvec) in the camera, area-integrated over ``supersample``² sub-pixel rays."""
    R, _ = cv2.Rodrigues(np.asarray(rvec, float))
    t = np.asarray(tvec, float).ravel()
    d = _rays(K, D, size, supersample)
    n = R[:, 2]  # board normal in the camera frame
    s = (t @ n) / (d @ n)
    X = s[:, None] * d
    xy = (X - t) @ R[:, :2]  # board coordinates [m]
    cols, rows = inner_corners
    i = np.floor(xy[:, 0] / square_m) + 1  # square index: the first inner corner joins squares 0 and 1
    j = np.floor(xy[:, 1] / square_m) + 1
    on_board = (i >= 0) & (i <= cols) & (j >= 0) & (j <= rows)
    margin = (i >= -1) & (i <= cols + 1) & (j >= -1) & (j <= rows + 1)
    black = ((i + j) % 2 == 0) & on_board
    val = np.where(margin & (s > 0), np.where(black, 0.05, 1.0), 0.02)
    c, r = size
    return val.reshape(r, supersample, c, supersample).mean(axis=(1, 3))
