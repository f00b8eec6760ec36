"""Geometric calibration of a stereo rig on a printed checkerboard (Zhang 2000, with OpenCV).

The stereo-NIR paper (§4) calibrates its two InGaAs cameras on "a checkerboard pattern that is
illuminated with a tungsten lamp": lens distortion per camera, then "the translation and
rotational matrices between the cameras".  Here, from the cleaned images of the board in
several poses (one image per pose and camera):

1. :func:`detect_board_corners` finds the inner corners: ``cv2.findChessboardCorners`` on an
   8-bit copy, lightly smoothed (σ = 0.7 px) and enlarged 3× (bilinear) — the ~9 px squares of a
   320 × 256 view are too small for the detector at native size (it misses about half of them) —
   then ``cv2.cornerSubPix`` on the float image at native size (7 × 7 window inside a ~9 px
   square), and (``refine="saddle"``, the default) the saddle point of a quadratic fitted over 5 × 5
   pixels of the image smoothed by σ = 2 px (Lucchese & Mitra 2002): on exactly rendered ~9 px
   squares cornerSubPix leaves ~0.09 px RMS, the saddle point ~0.04 px (tests/recon/test_stereo_calibration.py),
   and the principal point, which a narrow 33° lens constrains weakly, follows the corners' bias.
   OpenCV returns the corners row by row but may start at either end; a board is
   never turned by more than 90° in the image, so the order is flipped when the first corner
   lies right of the last: it then runs from the top-left corner as seen from the front, as
   :func:`board_object_points` does.
2. :func:`calibrate_stereo_Zhang2000`: ``cv2.calibrateCameraExtended`` per camera (k1 k2 p1 p2;
   k3 fixed at 0: a mild 16 mm lens needs no sixth-order term and freeing it lets k2 and k3
   trade off without bound); a view holding a corner further than 10× the fit's RMS from its reprojection
   (:data:`CORNER_ERROR_RATIO`) is left out and the camera refitted — findChessboardCorners mis-links a corner
   by 3–8 px in about one view of 300 on the rendered sessions (45× the RMS or more, against ≤ 4.1× for any
   corner of a good view), which moved a principal point by up to 0.26 px (σ 0.1 px) when kept; then
   ``cv2.stereoCalibrate`` on the kept poses both cameras saw with the intrinsics fixed (or,
   ``refine_intrinsics=True``, refined jointly with R and T: on 40 rendered poses this changed no principal point
   by more than 0.02 px and cost 25× the time).

:class:`StereoCalibration` holds the result in ``cv2.stereoCalibrate``'s convention
(x_right = R x_left + T, T in metres) and is written and read as OpenCV ``FileStorage`` YAML with
the keys of the simulator's ``stereo.yml`` (:func:`write_stereo_calibration`,
:func:`read_stereo_calibration`).
"""

from __future__ import annotations

import math
import numbers
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.recon._checks import finite_array, positive_scalar

__all__ = [
    "StereoCalibration",
    "board_object_points",
    "detect_board_corners",
    "refine_corners_saddle",
    "calibrate_stereo_Zhang2000",
    "write_stereo_calibration",
    "read_stereo_calibration",
    "STEREO_YAML_KEYS",
    "CORNER_ERROR_RATIO",
    "CORNER_ERROR_FLOOR_PX",
]

#: Enlargement of the image handed to the corner detector [-].
DETECTION_UPSCALE = 3
#: Sub-pixel refinement half-window [px] (a 7 × 7 window inside a ~9 px square).
SUBPIX_HALF_WINDOW = 3
_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-6)
_LM_CRITERIA = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
#: A view is left out of a camera's fit when one of its corners reprojects further than this multiple of the fit's
#: RMS [-]: on the rendered 22 × 16 sessions (80 views a camera, seeds 0–19) the worst corner of a good view lies
#: 4.1× the RMS away, a corner mis-linked by findChessboardCorners (3–8 px) 45× or more (docs/stereo.md).
CORNER_ERROR_RATIO = 10.0
#: ... and further than this [px]: exactly placed corners (RMS ~1e-5 px) are not told apart by their ratio.
CORNER_ERROR_FLOOR_PX = 0.5
#: The keys of ``stereo.yml`` (the simulator writes the same; sim/cameras/stereo_calibration.py).
STEREO_YAML_KEYS = ("image_width", "image_height", "K1", "D1", "K2", "D2", "R", "T", "E", "F", "baseline_m")


def _matrix(value: ArrayLike, name: str, shape: tuple[int, ...], unit: str) -> NDArray[np.float64]:
    """A read-only float64 copy of ``value`` with ``shape`` (a column or row vector of the right size is reshaped)."""
    a = np.array(finite_array(value, name, unit), dtype=float)
    if a.shape != shape and a.size == math.prod(shape) and a.squeeze().ndim <= 1 and len(shape) == 1:
        a = a.reshape(shape)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape} [{unit}]; got {a.shape}")
    a.flags.writeable = False
    return a


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class StereoCalibration:
    """A calibrated stereo pair in OpenCV's convention.

    Parameters
    ----------
    K1, K2 : ndarray (3, 3)        Camera matrices of the left and right camera [px].
    D1, D2 : ndarray (5,)          Distortion (k1, k2, p1, p2, k3) [-].
    R : ndarray (3, 3)             Rotation left → right camera frame [-]: x_right = R x_left + T.
    T : ndarray (3,)               Translation left → right [m].
    image_size : (cols, rows)      Image size both were calibrated at [px].
    rms_px : float                 Reprojection RMS of the stereo fit [px] (NaN when unknown, e.g. read from a file).
    details : mapping              Per-camera fit records (``rms_px``, ``std`` of fx fy cx cy k1 k2 p1 p2 k3, the
                                   ``views`` kept, ``view_errors_px``, ``worst_corner_px``, the ``rejected`` views;
                                   :func:`calibrate_stereo_Zhang2000`).
    """

    K1: NDArray[np.float64]
    D1: NDArray[np.float64]
    K2: NDArray[np.float64]
    D2: NDArray[np.float64]
    R: NDArray[np.float64]
    T: NDArray[np.float64]
    image_size: tuple[int, int]
    rms_px: float = float("nan")
    details: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("K1", "K2"):
            K = _matrix(getattr(self, name), name, (3, 3), "px")
            if not (K[0, 0] > 0 and K[1, 1] > 0 and K[2, 2] == 1 and not K[2, :2].any()):
                raise ValueError(
                    f"{name} must be a camera matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] [px]; got {K.tolist()}"
                )
            object.__setattr__(self, name, K)
        for name in ("D1", "D2"):
            d = np.asarray(finite_array(getattr(self, name), name, "-"), float).ravel()
            if d.size == 4:
                d = np.append(d, 0.0)
            object.__setattr__(self, name, _matrix(d, name, (5,), "-"))
        R = _matrix(self.R, "R", (3, 3), "-")
        if not (np.allclose(R @ R.T, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0):
            raise ValueError(f"R must be a rotation matrix (R Rᵀ = I, det R = +1); got {R.tolist()}")
        object.__setattr__(self, "R", R)
        T = _matrix(np.asarray(self.T, float).ravel(), "T", (3,), "m")
        positive_scalar(float(np.linalg.norm(T)), "baseline |T|", "m")
        if np.linalg.norm(T) > 100:
            raise ValueError(f"T must be in metres; got |T| = {np.linalg.norm(T)!r} — millimetres passed?")
        object.__setattr__(self, "T", T)
        size = tuple(int(v) for v in self.image_size)
        if len(size) != 2 or min(size) < 1:
            raise ValueError(f"image_size must be (cols, rows) >= 1 px; got {self.image_size!r}")
        object.__setattr__(self, "image_size", size)
        object.__setattr__(self, "rms_px", float(self.rms_px))

    @property
    def baseline_m(self) -> float:
        """Distance between the two centres of projection |T| [m]."""
        return float(np.linalg.norm(self.T))

    @property
    def E(self) -> NDArray[np.float64]:
        """Essential matrix [T]ₓ R [m]."""
        t = self.T
        tx = np.array([[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]])
        return tx @ self.R

    @property
    def F(self) -> NDArray[np.float64]:
        """Fundamental matrix K2⁻ᵀ E K1⁻¹ of undistorted pixel coordinates [px⁻¹ m]."""
        return np.linalg.inv(self.K2).T @ self.E @ np.linalg.inv(self.K1)

    def entries(self) -> dict[str, Any]:
        """The ``stereo.yml`` entries (keys as the simulator writes them)."""
        return {
            "image_width": self.image_size[0],
            "image_height": self.image_size[1],
            "K1": self.K1,
            "D1": self.D1[None, :],
            "K2": self.K2,
            "D2": self.D2[None, :],
            "R": self.R,
            "T": self.T[:, None],
            "E": self.E,
            "F": self.F,
            "baseline_m": self.baseline_m,
            "rms_px": self.rms_px,
            "units": "K px; T m; x_right = R x_left + T (cv2.stereoCalibrate convention)",
        }


def board_object_points(inner_corners: tuple[int, int], square_size: float) -> NDArray[np.float32]:
    """Board-frame positions of the inner corners, row by row from the top-left (x right, y down) [m].

    Parameters
    ----------
    inner_corners : (cols, rows)   Inner corners per row and per column [-], each >= 2.
    square_size : float            Side of a printed square [m].

    Returns
    -------
    ndarray (cols·rows, 3) float32  Corner positions, z = 0 [m].
    """
    cols, rows = (int(v) for v in inner_corners)
    if cols < 2 or rows < 2:
        raise ValueError(f"inner_corners must be (cols, rows) >= 2 each; got {inner_corners!r}")
    s = positive_scalar(square_size, "square_size", "m")
    if s > 1.0:
        raise ValueError(f"square_size must be in metres; got {s!r} — millimetres passed?")
    obj = np.zeros((rows * cols, 3), np.float32)
    obj[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * s
    return obj


def refine_corners_saddle(
    image: ArrayLike, corners: ArrayLike, *, sigma_px: float = 2.0, half_px: int = 2, iterations: int = 3
) -> NDArray[np.float64]:
    """Corners moved to the saddle point of the smoothed image (Lucchese & Mitra 2002).

    The image is smoothed with a Gaussian of ``sigma_px``; around each corner's nearest pixel a quadratic
    f = a x² + b xy + c y² + d x + e y + g is fitted (least squares) to the (2 ``half_px`` + 1)² samples, and the
    corner moved to its stationary point ∇f = 0; repeated ``iterations`` times.

    Parameters
    ----------
    image : array_like (rows, cols)   Image [any linear unit].
    corners : array_like (n, 2) or (n, 1, 2)   Starting positions [px].

    Returns
    -------
    ndarray (n, 2)  Refined positions [px] (a corner whose fit has no saddle keeps its start).
    """
    sm = cv2.GaussianBlur(np.asarray(image, np.float64), (0, 0), positive_scalar(sigma_px, "sigma_px", "px"))
    sm32 = sm.astype(np.float32)
    c = np.asarray(corners, np.float64).reshape(-1, 2).copy()
    oy, ox = np.mgrid[-half_px : half_px + 1, -half_px : half_px + 1]
    ox, oy = ox.ravel().astype(np.float64), oy.ravel().astype(np.float64)
    A = np.column_stack([ox * ox, ox * oy, oy * oy, ox, oy, np.ones_like(ox)])
    pinv = np.linalg.pinv(A)
    for _ in range(int(iterations)):
        x0, y0 = np.round(c[:, 0]), np.round(c[:, 1])
        vals = np.stack(
            [
                cv2.remap(
                    sm32,
                    (x0 + dx).astype(np.float32).reshape(-1, 1),
                    (y0 + dy).astype(np.float32).reshape(-1, 1),
                    cv2.INTER_LINEAR,
                ).ravel()
                for dx, dy in zip(ox, oy)
            ],
            axis=1,
        )
        a, b, cc, d, e = (vals @ pinv.T)[:, :5].T
        det = 4.0 * a * cc - b * b  # < 0 at a saddle
        with np.errstate(invalid="ignore", divide="ignore"):
            dx = (b * e - 2.0 * cc * d) / det
            dy = (b * d - 2.0 * a * e) / det
        ok = (det < 0) & (np.abs(dx) <= 1.0) & (np.abs(dy) <= 1.0)
        c = np.where(ok[:, None], np.column_stack([x0 + dx, y0 + dy]), c)
    return c


def detect_board_corners(
    image: ArrayLike, inner_corners: tuple[int, int], *, refine: str = "saddle"
) -> NDArray[np.float32] | None:
    """Sub-pixel inner corners of a checkerboard image, or None where the board is not found.

    Parameters
    ----------
    image : array_like (rows, cols)   Cleaned image of the board [DN] (any linear unit).
    inner_corners : (cols, rows)      The printed board's inner corners [-].
    refine : str                      ``"saddle"`` (:func:`refine_corners_saddle` after cornerSubPix) or
                                      ``"cornerSubPix"`` (OpenCV's alone).

    Returns
    -------
    ndarray (n, 1, 2) float32 or None  Corner positions, OpenCV pixel convention (centre of the first
                                       pixel at (0, 0)) [px], in :func:`board_object_points` order.
    """
    if refine not in ("saddle", "cornerSubPix"):
        raise ValueError(f"refine must be 'saddle' or 'cornerSubPix'; got {refine!r}")
    img = np.asarray(finite_array(image, "image", "DN"), np.float32)
    if img.ndim != 2:
        raise ValueError(f"image must be 2-D (rows, cols) [DN]; got shape {img.shape}")
    pattern = (int(inner_corners[0]), int(inner_corners[1]))
    lo, hi = np.percentile(img, [1.0, 99.5])
    if not hi > lo:
        return None
    smooth = cv2.GaussianBlur(img, (0, 0), 0.7)
    img8 = np.clip((smooth - lo) / (hi - lo) * 255.0, 0, 255).astype(np.uint8)
    big = cv2.resize(img8, None, fx=DETECTION_UPSCALE, fy=DETECTION_UPSCALE, interpolation=cv2.INTER_LINEAR)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(big, pattern, flags=flags)
    if not found:
        return None
    corners = ((corners + 0.5) / DETECTION_UPSCALE - 0.5).astype(np.float32)  # cv2.resize maps pixel centres so
    w = SUBPIX_HALF_WINDOW
    corners = cv2.cornerSubPix(img, corners, (w, w), (-1, -1), _SUBPIX_CRITERIA).reshape(-1, 1, 2)
    if refine == "saddle":
        corners = refine_corners_saddle(img, corners).astype(np.float32).reshape(-1, 1, 2)
    if corners[0, 0, 0] > corners[-1, 0, 0]:
        corners = corners[::-1].copy()
    return corners


def _check_corner_sets(corners: Mapping[str, ArrayLike], n: int, name: str) -> dict[str, NDArray[np.float32]]:
    if not isinstance(corners, Mapping):
        raise TypeError(
            f"{name} must be a mapping of view label to corners (n, 1, 2) [px]; got {type(corners).__name__}"
        )
    out = {}
    for label, c in corners.items():
        a = np.asarray(finite_array(c, f"{name}[{label!r}]", "px"), np.float32).reshape(-1, 1, 2)
        if a.shape[0] != n:
            raise ValueError(f"{name}[{label!r}] has {a.shape[0]} corners; the board has {n}")
        out[str(label)] = a
    return out


def _calibrate_camera(
    obj: NDArray[np.float32],
    corners: Mapping[str, NDArray[np.float32]],
    views: list[str],
    size: tuple[int, int],
    side: str,
    max_ratio: float | None,
    min_views: int,
) -> dict[str, Any]:
    """``cv2.calibrateCameraExtended`` on ``views``; while a corner reprojects further than ``max_ratio`` × the
    fit's RMS and :data:`CORNER_ERROR_FLOOR_PX`, the views holding such corners are left out and the camera
    refitted."""
    rejected: dict[str, dict[str, float]] = {}
    while True:
        rms, K, D, rvecs, tvecs, std, _, per_view = cv2.calibrateCameraExtended(
            [obj] * len(views),
            [corners[v] for v in views],
            size,
            np.eye(3),
            np.zeros(5),
            flags=cv2.CALIB_FIX_K3,
            criteria=_LM_CRITERIA,
        )  # the starting K, D are ignored without CALIB_USE_INTRINSIC_GUESS
        worst = np.array(
            [
                np.linalg.norm(
                    cv2.projectPoints(obj, r, t, K, D)[0].reshape(-1, 2) - corners[v].reshape(-1, 2), axis=1
                ).max()
                for v, r, t in zip(views, rvecs, tvecs)
            ]
        )
        limit = max(float(max_ratio) * float(rms), CORNER_ERROR_FLOOR_PX) if max_ratio is not None else np.inf
        bad = worst > limit
        if not bad.any():
            break
        if len(views) - int(bad.sum()) < min_views:
            raise ValueError(
                f"{int(bad.sum())} of the {side} camera's {len(views)} views hold a corner further than "
                f"{limit:.3g} px from its reprojection (max_corner_error_ratio = {max_ratio} x the fit's RMS); "
                f"fewer than min_views = {min_views} would remain"
            )
        rejected |= {
            v: {"worst_corner_px": float(e), "fit_rms_px": float(rms)} for v, e, b in zip(views, worst, bad) if b
        }
        views = [v for v, b in zip(views, bad) if not b]
    return {
        "rms_px": float(rms),
        "K": np.asarray(K, np.float64),
        "D": np.asarray(D, np.float64).ravel(),
        "std": np.asarray(std, np.float64).ravel(),
        "views": tuple(views),
        "view_errors_px": {v: float(e) for v, e in zip(views, np.asarray(per_view, np.float64).ravel())},
        "worst_corner_px": {v: float(e) for v, e in zip(views, worst)},
        "rejected": rejected,
    }


def calibrate_stereo_Zhang2000(
    corners_left: Mapping[str, ArrayLike],
    corners_right: Mapping[str, ArrayLike],
    object_points: ArrayLike,
    image_size: tuple[int, int],
    *,
    refine_intrinsics: bool = False,
    min_views: int = 3,
    max_corner_error_ratio: float | None = CORNER_ERROR_RATIO,
) -> StereoCalibration:
    """Calibrate each camera, then the pair (module docstring).

    Parameters
    ----------
    corners_left, corners_right : mapping of str to ndarray (n, 1, 2)
                                   Detected corners per view label (a pose missed by a camera is left out) [px].
    object_points : array_like (n, 3)  The board's corners in its own frame [m] (:func:`board_object_points`).
    image_size : (cols, rows)      Image size [px].
    refine_intrinsics : bool       Refine both cameras' intrinsics in the stereo fit (else fixed).
    min_views : int                Fewest views per camera and in common [-].
    max_corner_error_ratio : float or None
                                   A view holding a corner further from its reprojection than this multiple of the
                                   camera fit's RMS (and :data:`CORNER_ERROR_FLOOR_PX`) is left out and the camera
                                   refitted, until none does; None or inf (a pipeline file's ``inf``) keeps
                                   every view [-].

    Returns
    -------
    StereoCalibration  With ``details``: ``left``/``right`` → {``rms_px``, ``std`` (9,), ``views`` (those kept),
                       ``view_errors_px`` and ``worst_corner_px`` (label → the view's RMS and its worst corner's
                       distance from its reprojection in the final fit [px]), ``rejected`` (label →
                       {``worst_corner_px``, ``fit_rms_px``}: its worst corner's distance and the RMS of the fit that
                       left it out [px])} and ``stereo_views`` (the kept labels both cameras saw).
    """
    if max_corner_error_ratio is not None:
        if isinstance(max_corner_error_ratio, bool) or not isinstance(max_corner_error_ratio, numbers.Real):
            raise TypeError(
                f"max_corner_error_ratio must be a number > 1 [-] or None; got {type(max_corner_error_ratio).__name__}"
            )
        if not max_corner_error_ratio > 1:  # NaN fails too; inf keeps every view
            raise ValueError(f"max_corner_error_ratio must be a number > 1 [-] or None; got {max_corner_error_ratio!r}")
    obj = np.asarray(finite_array(object_points, "object_points", "m"), np.float32).reshape(-1, 3)
    left = _check_corner_sets(corners_left, len(obj), "corners_left")
    right = _check_corner_sets(corners_right, len(obj), "corners_right")
    size = (int(image_size[0]), int(image_size[1]))
    cams: dict[str, dict[str, Any]] = {}
    for side, corners in (("left", left), ("right", right)):
        views = sorted(corners)
        if len(views) < min_views:
            raise ValueError(
                f"the board was found in {len(views)} view(s) of the {side} camera; calibration needs >= {min_views}"
            )
        cams[side] = _calibrate_camera(obj, corners, views, size, side, max_corner_error_ratio, min_views)
    common = sorted(set(cams["left"]["views"]) & set(cams["right"]["views"]))
    if len(common) < min_views:
        found = len(set(left) & set(right))
        dropped = sorted(set(cams["left"]["rejected"]) | set(cams["right"]["rejected"]))
        why = (
            f" ({found} found by both, {', '.join(dropped)} left out for a corner far from its reprojection)"
            if dropped
            else ""
        )
        raise ValueError(
            f"both cameras found the board in only {len(common)} view(s){why}; stereo calibration needs >= {min_views}"
        )
    flags = (cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_K3) if refine_intrinsics else cv2.CALIB_FIX_INTRINSIC
    rms, K1, D1, K2, D2, R, T, _, _ = cv2.stereoCalibrate(
        [obj] * len(common),
        [left[v] for v in common],
        [right[v] for v in common],
        np.array(cams["left"]["K"]),
        np.array(cams["left"]["D"]),
        np.array(cams["right"]["K"]),
        np.array(cams["right"]["D"]),
        size,
        flags=flags,
        criteria=_LM_CRITERIA,
    )
    details = {side: {k: v for k, v in cams[side].items() if k not in ("K", "D")} for side in ("left", "right")} | {
        "stereo_views": tuple(common),
        "refine_intrinsics": bool(refine_intrinsics),
    }
    f64 = lambda a: np.asarray(a, np.float64)  # noqa: E731
    return StereoCalibration(
        K1=f64(K1),
        D1=f64(D1).ravel(),
        K2=f64(K2),
        D2=f64(D2).ravel(),
        R=f64(R),
        T=f64(T).ravel(),
        image_size=size,
        rms_px=float(rms),
        details=details,
    )


def write_stereo_calibration(path: str | Path, calibration: StereoCalibration) -> Path:
    """Write ``calibration`` as OpenCV ``FileStorage`` YAML (``stereo.yml`` keys), atomically; returns the path."""
    if not isinstance(calibration, StereoCalibration):
        raise TypeError(f"calibration must be a StereoCalibration; got {type(calibration).__name__}")
    path = Path(path)
    if path.suffix not in (".yml", ".yaml"):
        raise ValueError(f"stereo calibration file must end in .yml or .yaml; got {str(path)!r}")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        fs = cv2.FileStorage(tmp, cv2.FILE_STORAGE_WRITE)
        try:
            for key, value in calibration.entries().items():
                if isinstance(value, str):
                    fs.write(key, value)
                elif isinstance(value, (int, np.integer)):
                    fs.write(key, int(value))
                elif np.ndim(value) == 0:
                    fs.write(key, float(value))
                else:
                    fs.write(key, np.atleast_2d(np.asarray(value, np.float64)))
        finally:
            fs.release()
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def read_stereo_calibration(path: str | Path) -> StereoCalibration:
    """Read a ``stereo.yml`` (this module's or the simulator's) as a :class:`StereoCalibration`."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"stereo calibration file not found: {str(path)!r}")
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        missing = [
            k for k in ("K1", "D1", "K2", "D2", "R", "T", "image_width", "image_height") if fs.getNode(k).empty()
        ]
        if missing:
            raise ValueError(f"{str(path)!r} is not a stereo calibration: no {', '.join(missing)}")
        mats = {k: np.asarray(fs.getNode(k).mat(), np.float64) for k in ("K1", "D1", "K2", "D2", "R", "T")}
        size = (int(fs.getNode("image_width").real()), int(fs.getNode("image_height").real()))
        rms = fs.getNode("rms_px").real() if not fs.getNode("rms_px").empty() else float("nan")
    finally:
        fs.release()
    return StereoCalibration(
        K1=mats["K1"],
        D1=mats["D1"],
        K2=mats["K2"],
        D2=mats["D2"],
        R=mats["R"],
        T=mats["T"],
        image_size=size,
        rms_px=rms,
    )
