"""OpenCV's pinhole camera with Brown–Conrady lens distortion, on NumPy arrays.

Conventions are OpenCV's (``cv2.projectPoints``): camera frame x right, y down, z forward;
a world point X maps to x_c = R X + t; normalised coordinates (x, y) = (x_c/z_c, y_c/z_c);
distortion coefficients (k1, k2, p1, p2, k3)::

    r² = x² + y²,   g = 1 + k1 r² + k2 r⁴ + k3 r⁶
    x_d = x g + 2 p1 x y + p2 (r² + 2 x²)
    y_d = y g + p1 (r² + 2 y²) + 2 p2 x y
    u = fx x_d + cx,  v = fy y_d + cy     [px], pixel centres at integer coordinates

:func:`undistort_normalized` inverts the distortion by Newton's method on the 2×2 system
(the Dr.Jit twin in :mod:`pyrosynth.sim.mitsuba.plugins.distorted_pinhole` runs the same iteration), which
converges to float64 round-off in a few steps wherever the map is invertible;
:func:`check_invertible` verifies that over an image before a camera is built.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.scenes.checks import finite_array

__all__ = ["distort_normalized", "undistort_normalized", "project_points", "check_invertible", "NEWTON_STEPS"]

#: Newton iterations of the inverse distortion (from x = x_d); 8 reach float64 round-off for the
#: coefficient ranges accepted by :func:`check_invertible` [-].
NEWTON_STEPS = 8


def _coeffs(distortion: ArrayLike) -> tuple[float, float, float, float, float]:
    d = finite_array(distortion, "distortion (k1, k2, p1, p2[, k3])", "-").ravel()
    if d.size not in (4, 5):
        raise ValueError(f"distortion must be 4 or 5 numbers (k1, k2, p1, p2[, k3]) [-]; got {d.size}: {d.tolist()}")
    k1, k2, p1, p2 = d[:4]
    k3 = d[4] if d.size == 5 else 0.0
    return float(k1), float(k2), float(p1), float(p2), float(k3)


def distort_normalized(xy: ArrayLike, distortion: ArrayLike) -> NDArray[np.float64]:
    """Distorted normalised coordinates of undistorted ones [-], shape (..., 2)."""
    k1, k2, p1, p2, k3 = _coeffs(distortion)
    p = np.asarray(xy, dtype=float)
    x, y = p[..., 0], p[..., 1]
    r2 = x * x + y * y
    g = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * g + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * g + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([xd, yd], axis=-1)


def _jacobian(x: NDArray, y: NDArray, c: tuple[float, ...]) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    k1, k2, p1, p2, k3 = c
    r2 = x * x + y * y
    g = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    dg = k1 + r2 * (2 * k2 + 3 * k3 * r2)  # dg/d(r²)
    a = g + 2 * x * x * dg + 2 * p1 * y + 6 * p2 * x
    b = 2 * x * y * dg + 2 * p1 * x + 2 * p2 * y
    d = g + 2 * y * y * dg + 6 * p1 * y + 2 * p2 * x
    return a, b, b, d


def undistort_normalized(
    xy_distorted: ArrayLike, distortion: ArrayLike, steps: int = NEWTON_STEPS
) -> NDArray[np.float64]:
    """Undistorted normalised coordinates of distorted ones (Newton's method from x = x_d) [-], shape (..., 2)."""
    c = _coeffs(distortion)
    t = np.asarray(xy_distorted, dtype=float)
    x, y = t[..., 0].copy(), t[..., 1].copy()
    for _ in range(steps):
        f = distort_normalized(np.stack([x, y], axis=-1), c) - t
        a, b, cc, d = _jacobian(x, y, c)
        det = a * d - b * cc
        x -= (d * f[..., 0] - b * f[..., 1]) / det
        y -= (a * f[..., 1] - cc * f[..., 0]) / det
    return np.stack([x, y], axis=-1)


def project_points(
    points: ArrayLike, camera_matrix: ArrayLike, distortion: ArrayLike, rotation: ArrayLike, translation: ArrayLike
) -> NDArray[np.float64]:
    """Pixel coordinates (u, v) [px] of world points [m], shape (n, 3) → (n, 2) (as ``cv2.projectPoints``)."""
    X = np.asarray(points, dtype=float).reshape(-1, 3)
    xc = X @ np.asarray(rotation, float).T + np.asarray(translation, float)
    if np.any(xc[:, 2] <= 0):
        raise ValueError("project_points: some points are behind the camera (z_c <= 0 m)")
    xd = distort_normalized(xc[:, :2] / xc[:, 2:3], distortion)
    K = np.asarray(camera_matrix, float)
    return np.stack([K[0, 0] * xd[:, 0] + K[0, 1] * xd[:, 1] + K[0, 2], K[1, 1] * xd[:, 1] + K[1, 2]], axis=-1)


def check_invertible(
    camera_matrix: ArrayLike, distortion: ArrayLike, resolution: tuple[int, int], where: str = "camera"
) -> None:
    """Raise ValueError unless the distortion is invertible over the whole image.

    The image border (pixel edges included) and a grid inside it are undistorted and
    distorted again; the round trip must return within 1e-6 px and the Jacobian of the
    distortion must stay positive along every ray from the centre (no fold-over).
    """
    K = np.asarray(camera_matrix, float)
    cols, rows = resolution
    u = np.linspace(-0.5, cols - 0.5, 65)
    v = np.linspace(-0.5, rows - 0.5, 65)
    uu, vv = np.meshgrid(u, v)
    xd = np.stack([(uu - K[0, 2] - K[0, 1] * (vv - K[1, 2]) / K[1, 1]) / K[0, 0], (vv - K[1, 2]) / K[1, 1]], axis=-1)
    x = undistort_normalized(xd, distortion)
    back = distort_normalized(x, distortion)
    err_px = np.max(np.abs(back - xd) * np.array([K[0, 0], K[1, 1]]))
    c = _coeffs(distortion)
    # along rays from the centre to the undistorted corners the distorted radius must grow
    s = np.linspace(0.0, 1.0, 257)[:, None, None]
    ray = s * x.reshape(1, -1, 2)
    a, b, cc, d = _jacobian(ray[..., 0], ray[..., 1], c)
    if not (np.all(np.isfinite(x)) and err_px < 1e-6 and np.all(a * d - b * cc > 0)):
        raise ValueError(
            f"{where}: lens distortion {np.asarray(distortion, float).tolist()} is not invertible over the "
            f"{cols}x{rows} px image (round trip {err_px:.3g} px) — coefficients too strong or of the wrong sign?"
        )
