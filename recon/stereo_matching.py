"""Stereo correspondence on projected speckle (stereo-NIR paper §4, Fig. 4).

The paper's 320 × 256 InGaAs views have few features of their own, so an IR LED at 940 nm is
projected through a random-cloud mask onto the object; the speckle image is the frame with
the projector on minus the frame with it off (the object's own emission and the dark signal
cancel).  Two matchers, each giving :class:`Correspondences` in the original (distorted) pixel
coordinates of both cameras:

``sift_epipolar`` (:func:`match_sift_epipolar`, the paper's method, sparse)
    SIFT keypoints (Lowe 2004) in both views, brute-force matching of their descriptors with
    Lowe's ratio test and cross-checking, then the "cross referenced point to epipolar line
    distance constraint": a pair is kept when each point lies within ``max_epipolar_px`` of
    the other's epipolar line (undistorted coordinates).  Keypoints are sub-pixel (SIFT's
    quadratic fit of the difference-of-Gaussians extremum).

``sgbm_refined`` (:func:`match_sgbm_refined`, dense)
    Both views rectified (``cv2.stereoRectify``, Bouguet's method, sampled at ``rect_scale`` ×
    the native resolution so that the resampling keeps the speckle), their speckle
    normalised to zero local mean and unit local variance (the two plates of a scene may
    differ 25-fold in reflectance), semi-global matching (Hirschmüller 2008,
    ``cv2.StereoSGBM`` with its left-right check) for an integer-accurate disparity, then
    per left pixel a Gauss–Newton refinement of the disparity that minimises the weighted
    squared difference over a Gaussian window in which the disparity varies as the local
    disparity plane does (an affine window: a plane seen at an angle is foreshortened
    differently in the two views; the plane's slope comes from a local least-squares fit of
    the semi-global disparities).  The result is the disparity at every left pixel centre
    (mapped into the rectified frame), so every pixel of the left image gets its own 3D point;
    pixels whose final window correlation is below ``min_zncc`` are dropped.

Masks (``left_mask``, ``right_mask``) say where there is speckle to match (see
:func:`speckle_mask`); every left pixel inside its mask is matched, but the windows take their
samples only ``edge_erode_px`` inside the masks: the pixels an object's edge crosses carry a
fraction of the speckle that differs between the views (the edge falls at another sub-pixel phase
in each), and left in the window they pull the disparity of every pixel near the edge (measured on the
``plates_stereo_3d`` case's plates without it: −0.2 to −0.35 mm of depth within 3 px of an edge, and the
normals' 95th percentile 2.9° instead of 2.65°).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from pyrosynth.recon._checks import finite_array, positive_scalar
from pyrosynth.recon.stereo_calibration import StereoCalibration

__all__ = [
    "Correspondences",
    "Rectification",
    "rectify_pair",
    "normalize_speckle",
    "speckle_mask",
    "match_sgbm_refined",
    "match_sift_epipolar",
    "undistort_px",
]

_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 50, 1e-12)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Correspondences:
    """Matched image points of the left and right camera.

    Parameters
    ----------
    left_px, right_px : ndarray (n, 2)   (u, v) in each camera's original (distorted) image, OpenCV pixel
                                         convention (centre of the first pixel at (0, 0)) [px].
    score : ndarray (n,)                 Match quality (window correlation, or SIFT descriptor distance ratio) [-].
    method : str                         The matcher's registry name.
    support : ndarray (n,), optional     Fraction of the matching window that lay on speckle in both views [-]
                                         (1 for point features); low near an object's edge.
    """

    left_px: NDArray[np.float64]
    right_px: NDArray[np.float64]
    score: NDArray[np.float64]
    method: str
    support: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        for name in ("left_px", "right_px"):
            a = np.asarray(getattr(self, name), float).reshape(-1, 2)
            a.flags.writeable = False
            object.__setattr__(self, name, a)
        s = np.asarray(self.score, float).ravel()
        if not (len(self.left_px) == len(self.right_px) == len(s)):
            raise ValueError(
                f"left_px, right_px and score must have one row per match; got {len(self.left_px)}, "
                f"{len(self.right_px)}, {len(s)}"
            )
        s.flags.writeable = False
        object.__setattr__(self, "score", s)
        sup = np.ones(len(s)) if self.support is None else np.asarray(self.support, float).ravel()
        if len(sup) != len(s) or np.any(~np.isfinite(sup)) or np.any((sup < 0) | (sup > 1)):
            raise ValueError(f"support must be one fraction in [0, 1] per match; got {len(sup)} values")
        sup.flags.writeable = False
        object.__setattr__(self, "support", sup)

    def __len__(self) -> int:
        return len(self.left_px)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Rectification:
    """Bouguet rectification of a calibrated pair (``cv2.stereoRectify``) at ``scale`` × the native size.

    ``R1``, ``R2`` rotate each camera frame into its rectified frame; ``P1``, ``P2`` project the
    rectified frames ([px], P2 carries f·(−b)); ``Q`` maps (x, y, disparity, 1) to homogeneous
    rectified-left coordinates; ``size`` is the rectified image size (cols, rows) [px].
    """

    R1: NDArray[np.float64]
    R2: NDArray[np.float64]
    P1: NDArray[np.float64]
    P2: NDArray[np.float64]
    Q: NDArray[np.float64]
    size: tuple[int, int]
    scale: float

    @property
    def focal_px(self) -> float:
        """Focal length of the rectified views [px]."""
        return float(self.P1[0, 0])

    @property
    def baseline_m(self) -> float:
        """Baseline along the rectified x axis [m]."""
        return float(-self.P2[0, 3] / self.P2[0, 0])


def rectify_pair(calibration: StereoCalibration, scale: float = 2.0) -> Rectification:
    """Rectify ``calibration`` (zero disparity at infinity, every source pixel kept: ``alpha = 1``)."""
    s = positive_scalar(scale, "rect_scale", "-")
    W, H = calibration.image_size
    size = (int(round(W * s)), int(round(H * s)))
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(
        calibration.K1,
        calibration.D1,
        calibration.K2,
        calibration.D2,
        (W, H),
        calibration.R,
        calibration.T.reshape(3, 1),
        flags=cv2.CALIB_ZERO_DISPARITY,
        alpha=1.0,
        newImageSize=size,
    )
    if abs(P2[1, 3]) > 1e-9 * abs(P2[0, 3]):
        raise ValueError(
            "the rig is rectified vertically (cameras above each other); this matcher needs a horizontal baseline"
        )
    f64 = lambda a: np.asarray(a, np.float64)  # noqa: E731
    return Rectification(R1=f64(R1), R2=f64(R2), P1=f64(P1), P2=f64(P2), Q=f64(Q), size=size, scale=s)


def undistort_px(
    points: ArrayLike, K: NDArray, D: NDArray, R: NDArray | None = None, P: NDArray | None = None
) -> NDArray[np.float64]:
    """Undistorted normalised coordinates (or, with ``R``, ``P``, rectified pixels) of image points [px] → (n, 2).

    ``cv2.undistortPointsIter`` with 50 iterations to 1e-12: OpenCV's default 5 leave ~0.01 px at the
    corners of a k1 = −0.18 lens.
    """
    uv = np.asarray(points, np.float64).reshape(-1, 1, 2)
    if len(uv) == 0:
        return np.zeros((0, 2))
    eye = np.eye(3)  # R = I: no rectification; P = I: normalised coordinates
    out = cv2.undistortPointsIter(uv, K, D, eye if R is None else R, eye if P is None else P, _UNDISTORT_CRITERIA)
    return np.asarray(out, np.float64).reshape(-1, 2)


def _rect_to_original(xy: NDArray, K: NDArray, D: NDArray, R: NDArray, P: NDArray) -> NDArray[np.float64]:
    """Original (distorted) pixels [px] of rectified pixels ``xy`` (n, 2) of the view with rectification R, P."""
    if len(xy) == 0:
        return np.zeros((0, 2))
    ray = np.column_stack([(xy[:, 0] - P[0, 2]) / P[0, 0], (xy[:, 1] - P[1, 2]) / P[1, 1], np.ones(len(xy))])
    cam = ray @ R  # Rᵀ applied to each row: rectified frame → camera frame
    uv, _ = cv2.projectPoints(cam.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, D)
    return np.asarray(uv, np.float64).reshape(-1, 2)


def normalize_speckle(image: ArrayLike, mask: ArrayLike | None = None, sigma_px: float = 3.0) -> NDArray[np.float32]:
    """Speckle at zero local mean and unit local variance inside ``mask`` (Gaussian weights of ``sigma_px``), 0 outside [-]."""
    img = np.asarray(finite_array(image, "image", "DN"), np.float64)
    m = np.ones(img.shape, bool) if mask is None else np.asarray(mask, bool)
    if m.shape != img.shape:
        raise ValueError(f"mask of shape {m.shape} does not match the image {img.shape}")
    s = positive_scalar(sigma_px, "sigma_px", "px")
    w = m.astype(np.float64)
    blur = lambda a: cv2.GaussianBlur(a, (0, 0), s)  # noqa: E731
    wsum = blur(w) + 1e-12
    mu = blur(img * w) / wsum
    var = blur((img - mu) ** 2 * w) / wsum
    floor = 1e-6 * max(float(np.percentile(var[m], 90)) if m.any() else 1.0, 1e-30)
    return np.asarray(np.where(m, (img - mu) / np.sqrt(var + floor), 0.0), dtype=np.float32)


def speckle_mask(
    speckle: ArrayLike,
    noise_dn: ArrayLike,
    *,
    snr: float = 4.0,
    sigma_px: float = 1.5,
    edge_fraction: float | None = 0.5,
    hole_px: int = 4,
) -> NDArray[np.bool_]:
    """Where there is projected speckle: a local mean above the noise, cut at the object's half-maximum edge.

    The local mean m (Gaussian of ``sigma_px``) must exceed ``snr`` × its own noise.  Alone, that test lets the
    mask spread past an object's edge by the kernel's reach (2–3 px on the plates); so the mask is also cut
    where m falls below ``edge_fraction`` × its largest value within 1.5 ``sigma_px`` — a straight edge between
    speckle of level s and empty background puts m at s/2 exactly on the edge for any symmetric kernel,
    whatever the object's brightness — and the holes this cut leaves in the speckle's dark blobs are
    filled again (holes enclosed by the mask, and notches up to 2 ``hole_px`` wide by a closing with a disc
    of radius ``hole_px``; all kept inside the noise test, so that a real hole in an object stays out).  A
    dark blob that reaches the object's edge stays out: nothing there tells object from background.  Two touching objects of very different reflectance: the dimmer loses a strip of
    about ``sigma_px`` along the shared edge.

    Parameters
    ----------
    speckle : array_like (rows, cols)   Projector on minus off [DN].
    noise_dn : array_like               Standard deviation of one pixel of ``speckle`` [DN] (a map or a number),
                                        e.g. from the temporal scatter of the on and off frames.
    snr : float                         Signal-to-noise ratio of the local mean to call a pixel speckled [-].
    sigma_px : float                    Smoothing of the local mean [px].
    edge_fraction : float or None       Fraction of the local plateau that marks the edge [-], in (0, 1); None:
                                        the noise test alone (a mask that reaches a little past the edges).
    hole_px : int                       Radius of the closing that fills dark speckle blobs [px], >= 0.
    """
    img = np.asarray(finite_array(speckle, "speckle", "DN"), np.float64)
    noise = np.broadcast_to(np.asarray(finite_array(noise_dn, "noise_dn", "DN"), np.float64), img.shape)
    s = positive_scalar(sigma_px, "sigma_px", "px")
    if edge_fraction is not None and not 0 < edge_fraction < 1:
        raise ValueError(f"edge_fraction must be within (0, 1) or None; got {edge_fraction!r}")
    if not (isinstance(hole_px, int) and hole_px >= 0):
        raise ValueError(f"hole_px must be an integer >= 0 [px]; got {hole_px!r}")
    mean = cv2.GaussianBlur(img, (0, 0), s)
    # the noise of a Gaussian-weighted mean of independent pixels: σ / sqrt(4π s²)
    above_noise = mean > positive_scalar(snr, "snr", "-") * noise / np.sqrt(4.0 * np.pi * s * s)
    if edge_fraction is None:
        return above_noise
    size = 2 * int(np.ceil(1.5 * s)) + 1
    plateau = cv2.dilate(mean, np.ones((size, size), np.uint8))  # grey-level dilation: the local maximum
    cut = (above_noise & (mean >= edge_fraction * plateau)).astype(np.uint8)
    if hole_px:
        disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * hole_px + 1, 2 * hole_px + 1))
        cut = cv2.morphologyEx(cut, cv2.MORPH_CLOSE, disc)
    return above_noise & ndimage.binary_fill_holes(cut.astype(bool))


def _sample(img: NDArray[Any], x: NDArray[Any], y: NDArray[Any], interp: int = cv2.INTER_CUBIC) -> NDArray[np.float32]:
    """``img`` (float32) at points (x, y) [px] (NaN outside)."""
    out = cv2.remap(
        img,
        x.astype(np.float32).reshape(-1, 1),
        y.astype(np.float32).reshape(-1, 1),
        interp,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=np.nan,
    )
    return np.asarray(out, np.float32).ravel()


def _plane_fit(disp: NDArray, sigma: float) -> tuple[NDArray, NDArray, NDArray]:
    """Local weighted least-squares plane d ≈ a + gx·(x − x0) + gy·(y − y0) of a disparity map (NaN = missing) at
    every pixel, Gaussian weights of ``sigma`` [px]; returns (a, gx, gy), NaN where the fit is not determined."""
    valid = np.isfinite(disp)
    w = valid.astype(np.float64)
    d = np.where(valid, disp, 0.0)
    rows, cols = disp.shape
    X, Y = np.meshgrid(np.arange(cols, dtype=np.float64), np.arange(rows, dtype=np.float64))
    g = lambda a: cv2.GaussianBlur(a, (0, 0), sigma)  # noqa: E731
    # moments about each pixel: with x' = x − x0, Σw x' = Σw x − x0 Σw, etc.
    S0, Sx, Sy = g(w), g(w * X), g(w * Y)
    Sxx, Sxy, Syy = g(w * X * X), g(w * X * Y), g(w * Y * Y)
    Sd, Sxd, Syd = g(w * d), g(w * X * d), g(w * Y * d)
    mx, my = Sx / np.maximum(S0, 1e-12), Sy / np.maximum(S0, 1e-12)
    cxx = Sxx / np.maximum(S0, 1e-12) - mx * mx
    cxy = Sxy / np.maximum(S0, 1e-12) - mx * my
    cyy = Syy / np.maximum(S0, 1e-12) - my * my
    md = Sd / np.maximum(S0, 1e-12)
    cxd = Sxd / np.maximum(S0, 1e-12) - mx * md
    cyd = Syd / np.maximum(S0, 1e-12) - my * md
    det = cxx * cyy - cxy * cxy
    ok = (S0 > 0.05) & (det > 0.05 * sigma**4)
    with np.errstate(invalid="ignore", divide="ignore"):
        gx = (cyy * cxd - cxy * cyd) / det
        gy = (cxx * cyd - cxy * cxd) / det
        a = md + gx * (X - mx) + gy * (Y - my)
    return np.where(ok, a, np.nan), np.where(ok, gx, np.nan), np.where(ok, gy, np.nan)


def match_sgbm_refined(
    left: ArrayLike,
    right: ArrayLike,
    calibration: StereoCalibration,
    *,
    left_mask: ArrayLike | None = None,
    right_mask: ArrayLike | None = None,
    left_pixels: ArrayLike | None = None,
    depth_range_m: tuple[float, float] = (0.25, 2.0),
    rect_scale: float = 2.0,
    block_size: int = 5,
    window_half_px: int = 4,
    iterations: int = 8,
    min_zncc: float = 0.5,
    normalize_sigma_px: float = 3.0,
    edge_erode_px: int = 1,
) -> Correspondences:
    """Dense matching: semi-global matching on the rectified pair, refined per left pixel (module docstring).

    Parameters
    ----------
    left, right : array_like (rows, cols)   Speckle images (projector on minus off) of the two cameras [DN].
    calibration : StereoCalibration         The rig.
    left_mask, right_mask : array_like of bool, optional   Where each view has speckle (default: everywhere);
                                            the windows sample only these.
    left_pixels : array_like of bool, optional   The left pixels to match (default: ``left_mask``).
    depth_range_m : (near, far)             Depths the object may be at [m] (sets the disparity search).
    rect_scale : float                      Rectified images at this multiple of the native resolution [-].
    block_size : int                        SGBM matching block [rectified px], odd.
    window_half_px : int                    Refinement window half-width [native px] (Gaussian weights, σ = 2/3 of it).
    iterations : int                        Gauss–Newton steps [-].
    min_zncc : float                        Least window correlation of a kept pixel [-].
    normalize_sigma_px : float              Scale of the local contrast normalisation [native px].
    edge_erode_px : int                     Window samples stay this far inside the masks [native px].

    Returns
    -------
    Correspondences  One per kept left pixel, ``left_px`` the pixel centres, ``score`` the window ZNCC.
    """
    L = np.asarray(finite_array(left, "left", "DN"), np.float64)
    Rimg = np.asarray(finite_array(right, "right", "DN"), np.float64)
    W, H = calibration.image_size
    for name, img in (("left", L), ("right", Rimg)):
        if img.shape != (H, W):
            raise ValueError(
                f"{name} image of shape {img.shape} differs from the calibration's (rows, cols) = {(H, W)}"
            )
    mL = np.ones(L.shape, bool) if left_mask is None else np.asarray(left_mask, bool)
    mR = np.ones(L.shape, bool) if right_mask is None else np.asarray(right_mask, bool)
    todo = mL if left_pixels is None else np.asarray(left_pixels, bool)
    for name, m in (("left_mask", mL), ("right_mask", mR), ("left_pixels", todo)):
        if m.shape != (H, W):
            raise ValueError(f"{name} of shape {m.shape} differs from the images' {(H, W)}")
    near, far = (positive_scalar(v, "depth_range_m", "m") for v in depth_range_m)
    if not near < far:
        raise ValueError(f"depth_range_m must be (near, far) with near < far [m]; got {depth_range_m!r}")
    if not (isinstance(block_size, int) and block_size % 2 == 1 and block_size >= 3):
        raise ValueError(f"block_size must be an odd integer >= 3 [px]; got {block_size!r}")
    rect = rectify_pair(calibration, rect_scale)
    s = rect.scale
    K1, D1, K2, D2 = calibration.K1, calibration.D1, calibration.K2, calibration.D2
    maps = [
        cv2.initUndistortRectifyMap(K, D, Rr, P, rect.size, cv2.CV_32FC1)
        for K, D, Rr, P in ((K1, D1, rect.R1, rect.P1), (K2, D2, rect.R2, rect.P2))
    ]
    if not (isinstance(edge_erode_px, int) and edge_erode_px >= 0):
        raise ValueError(f"edge_erode_px must be an integer >= 0 [px]; got {edge_erode_px!r}")
    kernel = np.ones((3, 3), np.uint8)
    inner = [
        cv2.erode(m.astype(np.uint8), kernel, iterations=edge_erode_px).astype(bool) if edge_erode_px else m
        for m in (mL, mR)
    ]
    nL = np.asarray(
        cv2.remap(normalize_speckle(L, inner[0], normalize_sigma_px), *maps[0], cv2.INTER_CUBIC), np.float32
    )
    nR = np.asarray(
        cv2.remap(normalize_speckle(Rimg, inner[1], normalize_sigma_px), *maps[1], cv2.INTER_CUBIC), np.float32
    )
    rmL = cv2.remap(inner[0].astype(np.float32), *maps[0], cv2.INTER_LINEAR) > 0.99
    rmR = cv2.remap(inner[1].astype(np.float32), *maps[1], cv2.INTER_LINEAR) > 0.99

    # --- semi-global matching (integer-accurate, 1/16 px output)
    fb = rect.focal_px * rect.baseline_m
    d_lo = int(np.floor(fb / far / 16.0) * 16)
    d_hi = int(np.ceil(fb / near / 16.0) * 16)
    to8 = lambda a, m: np.where(m, np.clip(a * 40.0 + 128.0, 0, 255), 0).astype(np.uint8)  # noqa: E731
    bs = block_size
    sgbm = cv2.StereoSGBM.create(
        minDisparity=d_lo,
        numDisparities=max(16, d_hi - d_lo),
        blockSize=bs,
        P1=8 * bs * bs,
        P2=32 * bs * bs,
        disp12MaxDiff=2,
        uniquenessRatio=5,
        speckleWindowSize=50,
        speckleRange=2,
        mode=cv2.STEREO_SGBM_MODE_HH,
    )
    disp = sgbm.compute(to8(nL, rmL), to8(nR, rmR)).astype(np.float64) / 16.0
    disp[(disp < d_lo) | ~rmL] = np.nan
    plane, gx, gy = _plane_fit(disp, 3.0 * s)
    # robust second fit: SGBM values off the first local plane by more than 2 px are outliers
    disp[np.abs(disp - plane) > 2.0 * s] = np.nan
    plane, gx, gy = _plane_fit(disp, 3.0 * s)

    # --- every left pixel centre in the rectified frame
    rows, cols = np.nonzero(todo)
    xy = undistort_px(np.column_stack([cols, rows]).astype(np.float64), K1, D1, rect.R1, rect.P1)
    ix = np.round(xy).astype(int)
    inside = (ix[:, 0] >= 0) & (ix[:, 0] < rect.size[0]) & (ix[:, 1] >= 0) & (ix[:, 1] < rect.size[1])
    rows, cols, xy, ix = rows[inside], cols[inside], xy[inside], ix[inside]
    has = np.isfinite(plane[ix[:, 1], ix[:, 0]])  # pixels at the edge start from the local plane of their inside
    rows, cols, xy, ix = rows[has], cols[has], xy[has], ix[has]
    d = _sample(plane.astype(np.float32), xy[:, 0], xy[:, 1], cv2.INTER_LINEAR).astype(np.float64)
    sx = _sample(gx.astype(np.float32), xy[:, 0], xy[:, 1], cv2.INTER_LINEAR).astype(np.float64)
    sy = _sample(gy.astype(np.float32), xy[:, 0], xy[:, 1], cv2.INTER_LINEAR).astype(np.float64)
    ok = np.isfinite(d) & np.isfinite(sx) & np.isfinite(sy)
    rows, cols, xy, d, sx, sy = rows[ok], cols[ok], xy[ok], d[ok], sx[ok], sy[ok]
    d_start = d.copy()

    # --- Gauss–Newton refinement of the disparity over an affine window
    h = int(window_half_px)
    offsets = [(a * s, b * s) for b in range(-h, h + 1) for a in range(-h, h + 1)]
    sig_w = max(h, 1) * s / 1.5
    weights = np.array([np.exp(-(a * a + b * b) / (2.0 * sig_w * sig_w)) for a, b in offsets])
    grad_R = np.zeros_like(nR)
    grad_R[:, 1:-1] = 0.5 * (nR[:, 2:] - nR[:, :-2])
    fmL, fmR = rmL.astype(np.float32), rmR.astype(np.float32)
    Lw = [_sample(nL, xy[:, 0] + a, xy[:, 1] + b) for a, b in offsets]
    Lmask = [_sample(fmL, xy[:, 0] + a, xy[:, 1] + b, cv2.INTER_LINEAR) > 0.99 for a, b in offsets]

    def window_terms(disparity: NDArray) -> tuple[NDArray, ...]:
        num = np.zeros(len(disparity))
        den = np.zeros(len(disparity))
        sums = np.zeros((5, len(disparity)))  # Σw, Σw l, Σw r, Σw l², Σw r², and Σw l r below
        slr = np.zeros(len(disparity))
        for k, (a, b) in enumerate(offsets):
            x = xy[:, 0] + a - (disparity + sx * a + sy * b)
            y = xy[:, 1] + b
            r_val = _sample(nR, x, y)
            g_val = _sample(grad_R, x, y)
            use = Lmask[k] & (_sample(fmR, x, y, cv2.INTER_LINEAR) > 0.99) & np.isfinite(r_val) & np.isfinite(g_val)
            w = np.where(use, weights[k], 0.0)
            lv, rv, gv = np.nan_to_num(Lw[k]), np.nan_to_num(r_val), np.nan_to_num(g_val)
            res = lv - rv
            num += w * res * gv
            den += w * gv * gv
            sums += w * np.array([np.ones_like(lv), lv, rv, lv * lv, rv * rv])
            slr += w * lv * rv
        return num, den, sums, slr

    for _ in range(int(iterations)):
        num, den, _, _ = window_terms(d)
        # r = L − R(x − d): ∂r/∂d = R'(x − d), so the Gauss–Newton step is −Σ w r R' / Σ w R'²
        step = np.clip(-num / np.maximum(den, 1e-12), -0.5 * s, 0.5 * s)
        d = d + step
    _, den, sums, slr = window_terms(d)
    n, sl, sr, sll, srr = sums
    with np.errstate(invalid="ignore", divide="ignore"):
        cov = slr / n - sl * sr / n**2
        zncc = cov / np.sqrt(np.maximum(sll / n - (sl / n) ** 2, 0) * np.maximum(srr / n - (sr / n) ** 2, 0))
    keep = np.isfinite(zncc) & (zncc >= min_zncc) & (np.abs(d - d_start) <= 2.0 * s) & (n >= 0.25 * weights.sum())
    xy_r = np.column_stack([xy[keep, 0] - d[keep], xy[keep, 1]])
    right_px = _rect_to_original(xy_r, K2, D2, rect.R2, rect.P2)
    left_px = np.column_stack([cols[keep], rows[keep]]).astype(np.float64)
    return Correspondences(
        left_px=left_px,
        right_px=right_px,
        score=zncc[keep],
        method="sgbm_refined",
        support=np.clip(n[keep] / weights.sum(), 0.0, 1.0),
    )


def match_sift_epipolar(
    left: ArrayLike,
    right: ArrayLike,
    calibration: StereoCalibration,
    *,
    left_mask: ArrayLike | None = None,
    right_mask: ArrayLike | None = None,
    left_pixels: ArrayLike | None = None,
    ratio: float = 0.8,
    max_epipolar_px: float = 1.0,
    normalize_sigma_px: float = 3.0,
) -> Correspondences:
    """Sparse matching: SIFT + brute force + cross-referenced epipolar distance (module docstring).

    Parameters
    ----------
    left, right : array_like (rows, cols)   Speckle images [DN].
    calibration : StereoCalibration         The rig.
    left_mask, right_mask : array_like of bool, optional   Where to look for keypoints.
    left_pixels : array_like of bool, optional   Keep only matches whose left keypoint lies on these pixels.
    ratio : float                           Lowe's ratio test: best / second-best descriptor distance below this [-].
    max_epipolar_px : float                 Largest distance of each point from the other's epipolar line [px].
    normalize_sigma_px : float              Scale of the local contrast normalisation before detection [px].

    Returns
    -------
    Correspondences  ``score`` is the descriptor distance ratio (lower is better).
    """
    images = []
    for name, img, m in (("left", left, left_mask), ("right", right, right_mask)):
        a = np.asarray(finite_array(img, name, "DN"), np.float64)
        mask = np.ones(a.shape, bool) if m is None else np.asarray(m, bool)
        n = normalize_speckle(a, mask, normalize_sigma_px)
        images.append((np.clip(n * 40.0 + 128.0, 0, 255).astype(np.uint8), mask.astype(np.uint8) * 255))
    if not 0 < ratio < 1:
        raise ValueError(f"ratio must be within (0, 1); got {ratio!r}")
    tol = positive_scalar(max_epipolar_px, "max_epipolar_px", "px")
    sift = cv2.SIFT.create()
    (kl, dl), (kr, dr) = (sift.detectAndCompute(img, mask) for img, mask in images)
    empty = Correspondences(
        left_px=np.zeros((0, 2)), right_px=np.zeros((0, 2)), score=np.zeros(0), method="sift_epipolar"
    )
    if dl is None or dr is None or len(kl) < 2 or len(kr) < 2:
        return empty
    bf = cv2.BFMatcher(cv2.NORM_L2)
    fwd = bf.knnMatch(dl, dr, k=2)
    back = {nn[0].queryIdx: nn[0].trainIdx for nn in bf.knnMatch(dr, dl, k=1) if len(nn)}
    pairs, scores = [], []
    for two in fwd:
        if len(two) < 2:
            continue
        best, second = two[0], two[1]
        r = best.distance / max(second.distance, 1e-12)
        if r < ratio and back.get(best.trainIdx) == best.queryIdx:
            pairs.append((best.queryIdx, best.trainIdx))
            scores.append(r)
    if not pairs:
        return empty
    idx = np.array(pairs)
    pl = np.array([kl[i].pt for i in idx[:, 0]], np.float64)
    pr = np.array([kr[j].pt for j in idx[:, 1]], np.float64)
    # epipolar lines in undistorted pixel coordinates (undistort to K's own pixels)
    ul = undistort_px(pl, calibration.K1, calibration.D1, None, calibration.K1)
    ur = undistort_px(pr, calibration.K2, calibration.D2, None, calibration.K2)
    F = calibration.F
    hl = np.column_stack([ul, np.ones(len(ul))])
    hr = np.column_stack([ur, np.ones(len(ur))])
    line_r = hl @ F.T  # l' = F x
    line_l = hr @ F  # l = Fᵀ x'
    dist_r = np.abs(np.sum(line_r * hr, axis=1)) / np.hypot(line_r[:, 0], line_r[:, 1])
    dist_l = np.abs(np.sum(line_l * hl, axis=1)) / np.hypot(line_l[:, 0], line_l[:, 1])
    keep = (dist_r <= tol) & (dist_l <= tol)
    if left_pixels is not None:
        lp = np.asarray(left_pixels, bool)
        u = np.clip(np.round(pl[:, 0]).astype(int), 0, lp.shape[1] - 1)
        v = np.clip(np.round(pl[:, 1]).astype(int), 0, lp.shape[0] - 1)
        keep &= lp[v, u]
    return Correspondences(left_px=pl[keep], right_px=pr[keep], score=np.array(scores)[keep], method="sift_epipolar")
