"""A lab's stereo calibration of a recorded checkerboard session, with OpenCV (shared by the session tests).

It reads only what a lab has — ``session.json`` (shot labels, the printed board's layout) and
the raw frames — and does what a lab does with a low-resolution InGaAs rig:

1. per camera, average each pose's frames; find dead/stuck pixels as those with zero temporal
   variance over the whole session (working pixels always carry read noise) and restore them
   (:func:`pyrosynth.recon.preprocessing.restore_pixels`, the stereo-NIR paper's §4.1);
2. detect and refine the inner corners as the reconstruction does
   (:func:`pyrosynth.recon.stereo_calibration.detect_board_corners`: findChessboardCorners on an enlarged
   copy, cornerSubPix, then the saddle point);
3. ``cv2.calibrateCameraExtended`` per camera (k1 k2 p1 p2, k3 fixed at 0: a mild 16 mm lens needs
   no sixth-order term and freeing it lets k2, k3 trade off without bound), then
   ``cv2.stereoCalibrate`` with those intrinsics fixed.

The corners come in the board's order (row by row from the top-left corner as seen from the front, as
the board's object points and the ground truth run). Kept apart from recon's
:func:`pyrosynth.recon.stereo_calibration.calibrate_stereo_Zhang2000` because the session tests compare
more of OpenCV's output (per-view poses, standard deviations, the corners themselves) than recon returns.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from pyrosynth.recon.preprocessing import restore_pixels, temporal_variance
from pyrosynth.recon.stereo_calibration import board_object_points, detect_board_corners
from pyrosynth.sim.io.exr import read_exr


def object_points(board: dict[str, Any]) -> np.ndarray:
    """Board-frame corner positions (x right, y down) [m] of a ``session.json`` board record, shape (n, 3) float32."""
    return board_object_points(tuple(board["inner_corners_cols_rows"]), board["square_size_m"])


def pose_images(session_dir: Path, index: dict[str, Any], camera: str) -> dict[str, np.ndarray]:
    """Shot label → frame-averaged raw image of ``camera`` with its defective pixels restored [DN]."""
    records = [f for f in index["frames"] if f["camera"] == camera]
    stack = np.stack([read_exr(session_dir / f["file"])[0]["NIR"] for f in records]).astype(np.float64)
    frozen = temporal_variance(stack) == 0
    out = {}
    for shot in index["shots"]:
        sel = [k for k, f in enumerate(records) if f["shot"] == shot["label"]]
        out[shot["label"]] = restore_pixels(stack[sel].mean(axis=0), frozen).astype(np.float32)
    return out


def detect_corners(image: np.ndarray, pattern: tuple[int, int]) -> np.ndarray | None:
    """Sub-pixel inner corners (n, 1, 2) float32 [px], OpenCV pixel convention, or None if not found
    (:func:`pyrosynth.recon.stereo_calibration.detect_board_corners`)."""
    return detect_board_corners(image, pattern)


def calibrate_rig(session_dir: str | Path, left: str, right: str) -> dict[str, Any]:
    """Detect, calibrate each camera, calibrate the pair; returns everything a comparison needs.

    Returns
    -------
    dict  ``"corners"``: camera → {shot → (n, 1, 2)}; ``"cameras"``: camera → {"rms" [px], "K" [px],
          "D" [-], "std" (OpenCV's standard deviations of fx fy cx cy k1 k2 p1 p2 k3), "views", "rvecs",
          "tvecs"}; ``"stereo"``: {"rms" [px], "R" [-], "T" [m], "views"}; ``"object_points"`` [m]; ``"image_size"``.
    """
    session_dir = Path(session_dir)
    index = json.loads((session_dir / "session.json").read_text(encoding="utf-8"))
    board = index["checkerboards"][0]
    pattern = tuple(board["inner_corners_cols_rows"])
    obj = object_points(board)
    size = tuple(next(c["resolution_px"] for c in index["cameras"] if c["name"] == left))
    corners: dict[str, dict[str, np.ndarray]] = {}
    cams: dict[str, dict[str, Any]] = {}
    for cam in (left, right):
        found = {label: detect_corners(img, pattern) for label, img in pose_images(session_dir, index, cam).items()}
        corners[cam] = {label: c for label, c in found.items() if c is not None}
        views = sorted(corners[cam])
        rms, K, D, rvecs, tvecs, std, _, _ = cv2.calibrateCameraExtended(
            [obj] * len(views),
            [corners[cam][v] for v in views],
            size,
            None,
            None,
            flags=cv2.CALIB_FIX_K3,
            criteria=(cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12),
        )
        cams[cam] = {
            "rms": rms,
            "K": K,
            "D": D.ravel(),
            "std": std.ravel(),
            "views": views,
            "rvecs": rvecs,
            "tvecs": tvecs,
        }
    common = sorted(set(corners[left]) & set(corners[right]))
    rms, *_, R, T, _, _ = cv2.stereoCalibrate(
        [obj] * len(common),
        [corners[left][v] for v in common],
        [corners[right][v] for v in common],
        cams[left]["K"],
        cams[left]["D"],
        cams[right]["K"],
        cams[right]["D"],
        size,
        flags=cv2.CALIB_FIX_INTRINSIC,
        criteria=(cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12),
    )
    return {
        "corners": corners,
        "cameras": cams,
        "stereo": {"rms": rms, "R": R, "T": T.ravel(), "views": common},
        "object_points": obj,
        "image_size": size,
        "index": index,
    }


def triangulate(calibration: dict[str, Any], left: str, right: str, view: str) -> np.ndarray:
    """The corners of one view triangulated with the calibration, in the (calibrated) left camera frame [m], (n, 3)."""
    cl, cr, st = calibration["cameras"][left], calibration["cameras"][right], calibration["stereo"]
    xl = cv2.undistortPoints(calibration["corners"][left][view], cl["K"], cl["D"]).reshape(-1, 2)
    xr = cv2.undistortPoints(calibration["corners"][right][view], cr["K"], cr["D"]).reshape(-1, 2)
    P1 = np.hstack([np.eye(3), np.zeros((3, 1))])
    P2 = np.hstack([st["R"], st["T"].reshape(3, 1)])
    X = cv2.triangulatePoints(P1, P2, xl.T, xr.T)
    return (X[:3] / X[3]).T
