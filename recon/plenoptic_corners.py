"""Checkerboard corners in raw focused-plenoptic frames: image points in the micro-images, virtual depth by disparity.

The calibration paper picks the corners "recognizable" in the raw micro-images; the light-field paper finds a
point's corresponding image points in neighbouring micro-images.  :func:`detect_board_corners_plenoptic` does
both, on one board frame:

1. **Flat field**: the frame divided by the white image (both dark subtracted): the micro-images' shape, the
   cos⁴ fall-off and vignetting cancel, leaving the board's reflectance seen through each lens.
2. **Disparity** (eq. 16 over the whole image): a scene point seen through lenses k and j sits at x_k and
   x_j = x_k + λ (C_j − C_k) (C: micro-image centres; λ = (1 + β_m)/(1 + l_m/L)); λ is the value that makes
   neighbouring micro-images' contents agree best (sum of squared differences over textured lens pairs,
   searched over |λ − 1| ∈ [0.05, 0.6] and refined by a parabola).
3. **A virtual image** rendered at that λ (the focused plenoptic camera's full-resolution rendering): each
   virtual-image pixel V takes the flat field at x = C_k + (λ − 1)(C_k − V) in the lens k whose centre is
   nearest V (the calibration paper's eq. 10 read backwards, lens centres taken for micro-image centres: a
   uniformly scaled copy of the true virtual image).  OpenCV's ``findChessboardCornersSB`` finds and orders the
   board's inner corners in it (its sector-based detector, else the classic one, then both on the image averaged
   down; a grid counts only where the squares between its corners alternate dark and bright).
4. **Image points**: for every corner and every lens whose micro-image should show it (x_k within
   ``max_offset`` of a micro-image radius of C_k), the corner is located in the micro-image itself by a
   least-squares fit of a blurred checkerboard saddle, I = m + A erf(n₁·(x − c)/√2σ) erf(n₂·(x − c)/√2σ),
   over the micro-image's inner pixels (the saddle point of a point-symmetric blur of two crossing edges stays
   at the crossing).  Fits that do not converge, move by more than 1.5 px, or show no contrast are dropped;
   then each corner's image points must agree with eq. 16 (:func:`pyrosynth.recon.plenoptic_calibration.corner_disparity_fit`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import erf

from pyrosynth.recon._checks import finite_array
from pyrosynth.recon.plenoptic_calibration import BoardImagePoints, corner_disparity_fit
from pyrosynth.recon.plenoptic_camera import MicrolensArray
from pyrosynth.recon.plenoptic_centres import equalise_bayer_sites

__all__ = [
    "flat_field",
    "estimate_disparity",
    "render_virtual_image",
    "fit_saddles",
    "BoardCorners",
    "detect_board_corners_plenoptic",
    "board_cells_alternate",
]


def flat_field(
    frame: ArrayLike, white: ArrayLike, *, bayer: str | None = None, min_fraction: float = 0.3
) -> NDArray[np.float64]:
    """frame / white where the white image exceeds ``min_fraction`` of its 99th percentile (of each colour-filter
    site's, for a ``bayer`` mosaic: the ratio of two grey surfaces under one lamp is free of the mosaic), else NaN [-]."""
    F = finite_array(frame, "frame", "DN")
    W = finite_array(white, "white", "DN")
    if F.shape != W.shape or F.ndim != 2:
        raise ValueError(f"frame and white must be 2-D images of one shape; got {F.shape} and {W.shape}")
    G = equalise_bayer_sites(W, bayer)
    lit = G > min_fraction * np.percentile(G, 99)
    out = np.full(F.shape, np.nan)
    out[lit] = F[lit] / W[lit]
    return out


def _sample(R: NDArray, u: NDArray, v: NDArray) -> NDArray:
    """Bilinear samples of R at (u, v) [px] (NaN where any of the four neighbours is NaN or off the image)."""
    rows, cols = R.shape
    ok = (u >= 0) & (u <= cols - 1) & (v >= 0) & (v <= rows - 1)
    uc, vc = np.clip(u, 0, cols - 1.000001), np.clip(v, 0, rows - 1.000001)
    i0, j0 = vc.astype(np.int64), uc.astype(np.int64)
    fv, fu = vc - i0, uc - j0
    flat = R.ravel()
    base = i0 * cols + j0
    out = (flat[base] * (1 - fu) + flat[base + 1] * fu) * (1 - fv) + (
        flat[base + cols] * (1 - fu) + flat[base + cols + 1] * fu
    ) * fv
    return np.where(ok, out, np.nan)


def _neighbour_pairs(mla: MicrolensArray) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(k, j) index pairs of nearest-neighbour lenses (each pair once)."""
    d, idx = mla.neighbours(6 if mla.layout == "hexagonal" else 4)
    k = np.repeat(np.arange(len(mla)), idx.shape[1])
    j = idx.ravel()
    near = (d.ravel() < 1.2 * mla.pitch_px) & (j > k) & (j < len(mla))
    return k[near], j[near]


def estimate_disparity(
    R: NDArray[np.float64],
    mla: MicrolensArray,
    *,
    search: tuple[float, float] = (0.05, 0.6),
    max_pairs: int = 10000,
    rng: np.random.Generator | int | None = 0,
) -> dict[str, Any]:
    """The λ that best matches neighbouring micro-images of the flat field ``R`` (module docstring, step 2): a
    search in steps of 0.02 over |λ − 1| in ``search``, then of 0.0025 round the best, refined by a parabola.

    Returns ``{"lambda", "cost" (array over the searched λ), "grid"}``.
    """
    C = mla.micro_image_centres_px
    r = mla.micro_image_radius_px
    k, j = _neighbour_pairs(mla)
    # textured pairs: the flat field varies inside the micro-image
    g = np.linspace(-0.45, 0.45, 5) * r
    du, dv = [a.ravel() for a in np.meshgrid(g, g)]
    inner = np.hypot(du, dv) <= 0.5 * r
    du, dv = du[inner], dv[inner]
    Sk = _sample(R, C[:, 0, None] + du, C[:, 1, None] + dv)
    spread = np.nanstd(Sk, axis=1)
    textured = np.nan_to_num(spread) > 0.1 * np.nanmax(spread)
    keep = textured[k] & textured[j]
    k, j = k[keep], j[keep]
    gen = np.random.default_rng(rng)
    if len(k) > max_pairs:
        sel = gen.choice(len(k), max_pairs, replace=False)
        k, j = k[sel], j[sel]
    if len(k) < 20:
        raise ValueError("the board frame shows too little texture in the micro-images to measure a disparity")
    e = C[j] - C[k]
    a = Sk[k]

    def cost_of(lam: float) -> float:
        shift_u, shift_v = du + (lam - 1) * e[:, 0, None], dv + (lam - 1) * e[:, 1, None]
        b = _sample(R, C[j, 0, None] + shift_u, C[j, 1, None] + shift_v)
        d2 = np.where(np.hypot(shift_u, shift_v) <= 0.8 * r, (a - b) ** 2, np.nan)
        return float(np.nanmean(d2)) if np.isfinite(d2).sum() > 50 else math.inf

    lo, hi = search
    grid = np.concatenate([np.arange(-hi, -lo + 1e-9, 0.02), np.arange(lo, hi + 1e-9, 0.02)]) + 1.0
    cost = np.array([cost_of(x) for x in grid])
    best = float(grid[int(np.argmin(cost))])
    fine = best + np.arange(-0.02, 0.02 + 1e-9, 0.0025)
    fine_cost = np.array([cost_of(x) for x in fine])
    n = int(np.argmin(fine_cost))
    lam = float(fine[n])
    if 0 < n < len(fine) - 1 and np.all(np.isfinite(fine_cost[n - 1 : n + 2])):
        c0, c1, c2 = fine_cost[n - 1 : n + 2]
        den = c0 - 2 * c1 + c2
        if den > 0:
            lam += 0.0025 * 0.5 * (c0 - c2) / den
    return {"lambda": lam, "cost": cost, "grid": grid}


def render_virtual_image(
    R: NDArray[np.float64], mla: MicrolensArray, lam: float, *, step: float = 1.0
) -> NDArray[np.float64]:
    """The virtual image at disparity λ on a grid of ``step`` [px] (module docstring, step 3); pixel (i, j) is
    V = (j·step, i·step) [px]."""
    rows, cols = R.shape
    nv, nu = int(rows / step), int(cols / step)
    out = np.full((nv, nu), np.nan)
    C = mla.micro_image_centres_px
    for r0 in range(0, nv, max(1, 200000 // nu)):
        vv, uu = np.mgrid[r0 : min(nv, r0 + max(1, 200000 // nu)), 0:nu].astype(float) * step
        V = np.stack([uu.ravel(), vv.ravel()], 1)
        _, k = mla.nearest(V)
        x = C[k] + (lam - 1.0) * (C[k] - V)
        out[r0 : r0 + vv.shape[0]] = _sample(R, x[:, 0], x[:, 1]).reshape(vv.shape)
    return out


def _saddle(theta: NDArray, yu: NDArray, yv: NDArray) -> tuple[NDArray, NDArray]:
    """Model and Jacobian (n, p, 7) of the blurred saddle at pixel offsets (yu, yv) (n, p)."""
    cu, cv, p1, p2, ls, m, A = (theta[:, i, None] for i in range(7))
    s = np.exp(ls)
    du, dv = yu - cu, yv - cv
    c1, s1, c2, s2 = np.cos(p1), np.sin(p1), np.cos(p2), np.sin(p2)
    d1, d2 = c1 * du + s1 * dv, c2 * du + s2 * dv
    k = 1.0 / (math.sqrt(2.0) * s)
    e1, e2 = erf(d1 * k), erf(d2 * k)
    g = 2.0 / math.sqrt(math.pi)
    de1, de2 = g * np.exp(-((d1 * k) ** 2)) * k, g * np.exp(-((d2 * k) ** 2)) * k  # d erf / d d
    f = m + A * e1 * e2
    J = np.empty(yu.shape + (7,))
    J[..., 0] = -A * (de1 * c1 * e2 + e1 * de2 * c2)
    J[..., 1] = -A * (de1 * s1 * e2 + e1 * de2 * s2)
    J[..., 2] = A * de1 * (-s1 * du + c1 * dv) * e2
    J[..., 3] = A * e1 * de2 * (-s2 * du + c2 * dv)
    J[..., 4] = -A * (de1 * d1 * e2 + e1 * de2 * d2)  # d/d log s: d(erf(d k))/d ls = −de·d
    J[..., 5] = 1.0
    J[..., 6] = e1 * e2
    return f, J


def fit_saddles(
    R: NDArray[np.float64],
    centres_px: ArrayLike,
    start_px: ArrayLike,
    angles_rad: ArrayLike,
    radius_px: float,
    *,
    iterations: int = 15,
    blur_px: float = 0.8,
) -> dict[str, NDArray]:
    """Fit the blurred saddle of the module docstring (step 4) in many micro-images at once.

    Parameters
    ----------
    R : (rows, cols)           Flat field (NaN outside the micro-images).
    centres_px : (n, 2)        Micro-image centres [px]: the fit uses the pixels within ``radius_px`` of each.
    start_px : (n, 2)          Predicted corner position [px].
    angles_rad : (n, 2)        Directions of the two edge-line normals [rad] (from the board's grid).
    radius_px : float          Radius of the pixels used [px].

    Returns
    -------
    dict  ``uv`` (n, 2) [px], ``ok`` (n,) bool, ``sigma_px``, ``contrast``, ``rms`` (n,).
    """
    C = np.asarray(centres_px, float).reshape(-1, 2)
    x0 = np.asarray(start_px, float).reshape(-1, 2)
    ang = np.asarray(angles_rad, float).reshape(-1, 2)
    h = int(math.ceil(radius_px)) + 1
    off = np.arange(-h, h + 1)
    ci = np.rint(C).astype(np.int64)
    uu, vv = np.broadcast_arrays(ci[:, 0, None, None] + off[None, None, :], ci[:, 1, None, None] + off[None, :, None])
    rows, cols = R.shape
    inside = (uu >= 0) & (uu < cols) & (vv >= 0) & (vv < rows)
    I = R[np.clip(vv, 0, rows - 1), np.clip(uu, 0, cols - 1)]
    w = inside & np.isfinite(I) & (np.hypot(uu - C[:, 0, None, None], vv - C[:, 1, None, None]) <= radius_px)
    n = len(C)
    I = np.where(w, I, 0.0).reshape(n, -1)
    w = w.reshape(n, -1).astype(float)
    yu = (uu - x0[:, 0, None, None]).reshape(n, -1).astype(float)  # coordinates from the start point
    yv = (vv - x0[:, 1, None, None]).reshape(n, -1).astype(float)
    theta = np.zeros((n, 7))
    theta[:, 2:4] = ang
    theta[:, 4] = math.log(blur_px)
    _, J = _saddle(theta, yu, yv)
    # m and A by linear least squares at the start
    B = np.stack([np.ones_like(I), J[..., 6]], -1) * w[..., None]
    BtB = np.swapaxes(B, 1, 2) @ B + 1e-9 * np.eye(2)
    theta[:, 5:7] = np.linalg.solve(BtB, np.swapaxes(B, 1, 2) @ (I * w)[..., None])[..., 0]
    mu = np.full(n, 1e-2)
    f, J = _saddle(theta, yu, yv)
    cost = np.sum(w * (f - I) ** 2, axis=1)
    for _ in range(iterations):
        r = (f - I) * w
        Jw = J * w[..., None]
        JwT = np.swapaxes(Jw, 1, 2)
        H = JwT @ Jw
        g = (JwT @ r[..., None])[..., 0]
        Hd = H + mu[:, None, None] * (np.eye(7) * np.maximum(np.diagonal(H, axis1=1, axis2=2), 1e-12)[:, None, :])
        try:
            step = np.linalg.solve(Hd, -g[..., None])[..., 0]
        except np.linalg.LinAlgError:
            break
        trial = theta + step
        trial[:, 4] = np.clip(trial[:, 4], math.log(0.1), math.log(5.0))
        f_t, J_t = _saddle(trial, yu, yv)
        cost_t = np.sum(w * (f_t - I) ** 2, axis=1)
        better = cost_t < cost
        theta = np.where(better[:, None], trial, theta)
        f = np.where(better[:, None], f_t, f)
        J = np.where(better[:, None, None], J_t, J)
        cost = np.where(better, cost_t, cost)
        mu = np.where(better, mu * 0.3, mu * 10.0)
    npx = w.sum(axis=1)
    rms = np.sqrt(cost / np.maximum(npx - 7, 1))
    contrast = np.abs(theta[:, 6])
    uv = x0 + theta[:, :2]
    # the two edges must cross at an angle, the corner stay near its prediction and inside the pixels used
    cross = np.abs(np.sin(theta[:, 2] - theta[:, 3]))
    ok = (
        (np.hypot(*theta[:, :2].T) <= 1.5)
        & (contrast > 4 * rms)
        & (cross > 0.3)
        & (npx >= 12)
        & (np.hypot(*(uv - C).T) <= radius_px)
    )
    return {"uv": uv, "ok": ok, "sigma_px": np.exp(theta[:, 4]), "contrast": contrast, "rms": rms}


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BoardCorners:
    """What :func:`detect_board_corners_plenoptic` finds in one frame.

    Attributes
    ----------
    points : BoardImagePoints    The corners' image points in the micro-images.
    lam : float                  The frame's disparity λ [-] (step 2).
    virtual_corners_px : (n, 2)  The inner corners found in the rendered virtual image (row by row) [px].
    per_corner : dict            Corner index → (λ, rms [px], image points) of its eq. 16 fit.
    """

    points: BoardImagePoints
    lam: float
    virtual_corners_px: NDArray[np.float64]
    per_corner: dict[int, tuple[float, float, int]]


def board_cells_alternate(
    img: NDArray,
    corners_px: ArrayLike,
    pattern: tuple[int, int],
    *,
    min_contrast: float = 0.1,
    max_grid_error: float = 0.1,
) -> bool:
    """Whether ``corners_px`` (row by row, ``pattern`` = (cols, rows) inner corners) [px] sit on a checkerboard in
    ``img``: they are a view of a plane (a homography of the regular grid, by the DLT, fits them within
    ``max_grid_error`` of a square), and the board's squares (the cells between the corners, and the outer ring
    extrapolated one square out) alternate dark and bright, each differing from the two colours' mid-level by
    ``min_contrast`` of the image's 1-99 % range or more.  OpenCV's detectors can report a grid in noise (seen with
    ``findChessboardCornersSB``'s exhaustive search on the dark surround of a rendered virtual image); this
    rejects it."""
    cols, rows = (int(x) for x in pattern)
    G = np.asarray(corners_px, float).reshape(rows, cols, 2)
    if cols < 2 or rows < 2:
        return False
    G = np.concatenate([2 * G[:1] - G[1:2], G, 2 * G[-1:] - G[-2:-1]], axis=0)
    G = np.concatenate([2 * G[:, :1] - G[:, 1:2], G, 2 * G[:, -1:] - G[:, -2:-1]], axis=1)
    c = 0.25 * (G[:-1, :-1] + G[1:, :-1] + G[:-1, 1:] + G[1:, 1:])  # the squares' centres (rows + 1, cols + 1, 2)
    sign = (-1.0) ** np.add.outer(np.arange(rows + 1), np.arange(cols + 1))
    # a view of a plane: the corners a homography of the regular grid (within a tenth of a square)
    i, j = np.meshgrid(np.arange(cols, dtype=float), np.arange(rows, dtype=float))
    ideal = np.stack([i.ravel(), j.ravel(), np.ones(i.size)], 1)
    spacing = float(np.median(np.hypot(*np.diff(G, axis=1).reshape(-1, 2).T)))
    if not spacing > 0:
        return False
    flat = (G[1:-1, 1:-1].reshape(-1, 2) - G.reshape(-1, 2).mean(axis=0)) / spacing  # conditioned [squares]
    M = np.zeros((2 * len(flat), 9))  # DLT: [x y 1 0 0 0 −u x −u y −u] h = 0, and for v
    M[0::2, 0:3], M[1::2, 3:6] = ideal, ideal
    M[0::2, 6:9], M[1::2, 6:9] = -flat[:, :1] * ideal, -flat[:, 1:] * ideal
    H = np.linalg.svd(M)[2][-1].reshape(3, 3)
    proj = ideal @ H.T
    if not np.all(np.abs(proj[:, 2]) > 1e-12) or (
        np.max(np.hypot(*(proj[:, :2] / proj[:, 2:] - flat).T)) > max_grid_error
    ):
        return False
    h, w = img.shape
    inside = (c[..., 0] >= 0) & (c[..., 0] <= w - 1) & (c[..., 1] >= 0) & (c[..., 1] <= h - 1)
    if (inside & (sign > 0)).sum() < 2 or (inside & (sign < 0)).sum() < 2:
        return False
    s = max(1, int(0.15 * spacing))
    x = np.clip(np.rint(c[..., 0]).astype(np.int64), 0, w - 1)
    y = np.clip(np.rint(c[..., 1]).astype(np.int64), 0, h - 1)
    vals = np.array(
        [
            [float(np.median(img[max(0, yy - s) : yy + s + 1, max(0, xx - s) : xx + s + 1])) for xx, yy in zip(xr, yr)]
            for xr, yr in zip(x, y)
        ]
    )
    # the two colours' mid-level (a median of all would be one colour's when their counts differ)
    mid = 0.5 * (np.median(vals[inside & (sign > 0)]) + np.median(vals[inside & (sign < 0)]))
    d = (vals - mid) * sign
    d = d * (1.0 if d[inside].sum() >= 0 else -1.0)
    span = float(np.percentile(img, 99) - np.percentile(img, 1))
    return bool(span > 0 and np.all(d[inside] >= min_contrast * span))


def _find_chessboard(img8: NDArray[np.uint8], pattern: tuple[int, int]) -> NDArray[np.float64] | None:
    """Inner corners (row by row) [px] of the board in an 8-bit image, or None.  Tried in turn until one gives a
    grid that :func:`board_cells_alternate` accepts: OpenCV's sector-based detector at full size and every second
    pixel, the classic one refined by ``cornerSubPix``, then both on the image averaged down 2x and 4x (which
    averages the noise away; those corners refined by ``cornerSubPix`` at full size).  OpenCV's random generator
    is seeded before each sector-based search (its exhaustive search draws from it), so a frame's corners do not
    depend on the frames searched before it."""
    import cv2

    cols, rows = pattern
    sb_flags = cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE
    classic_flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    term = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 0.01)

    def sb(img: NDArray[np.uint8]) -> NDArray | None:
        cv2.setRNGSeed(0)  # OpenCV's initial state (0 stands for 0xffffffff)
        found, corners = cv2.findChessboardCornersSB(img, pattern, flags=sb_flags)
        return corners.reshape(-1, 2).astype(float) if found else None

    def classic(img: NDArray[np.uint8]) -> NDArray | None:
        found, corners = cv2.findChessboardCorners(img, pattern, flags=classic_flags)
        return corners.reshape(-1, 2).astype(float) if found else None

    def refine(V: NDArray, win: int) -> NDArray:
        c = cv2.cornerSubPix(img8, V.reshape(-1, 1, 2).astype(np.float32), (win, win), (-1, -1), term)
        return c.reshape(-1, 2).astype(float)

    def tries() -> Any:
        yield lambda: sb(img8)
        yield lambda: None if (V := sb(img8[::2, ::2])) is None else V * 2  # pixel i of the subsampled image is 2i
        yield lambda: None if (V := classic(img8)) is None else refine(V, 5)
        h, w = img8.shape
        for k in (2, 4):
            # cropped to whole k x k blocks, so that the averaged image's scale is exactly k
            small = cv2.resize(img8[: h // k * k, : w // k * k], (w // k, h // k), interpolation=cv2.INTER_AREA)
            for find in (sb, classic):
                # pixel i of the averaged image covers k i ... k i + k − 1: its centre is k i + (k − 1)/2
                yield (
                    lambda find=find, small=small, k=k: (
                        None if (V := find(small)) is None else refine(V * k + (k - 1) / 2, 2 * k + 1)
                    )
                )

    for attempt in tries():
        V = attempt()
        if V is not None and len(V) == cols * rows and board_cells_alternate(img8, V, pattern):
            return V
    return None


def _grid_angles(V: NDArray, cols: int, rows: int) -> NDArray[np.float64]:
    """Per corner (row by row), the normals of the two board lines through it [rad], from its grid neighbours."""
    G = V.reshape(rows, cols, 2)
    du = np.gradient(G, axis=1)  # along the board's x lines
    dv = np.gradient(G, axis=0)
    a_u = np.arctan2(du[..., 1], du[..., 0])  # direction of the line of constant row
    a_v = np.arctan2(dv[..., 1], dv[..., 0])
    return np.stack([a_u + math.pi / 2, a_v + math.pi / 2], axis=-1).reshape(-1, 2)


def detect_board_corners_plenoptic(
    frame: ArrayLike,
    white: ArrayLike,
    mla: MicrolensArray,
    inner_corners: tuple[int, int],
    *,
    image: str = "",
    bayer: str | None = None,
    max_offset: float = 0.65,
    fit_fraction: float = 0.85,
    render_step: float = 2.0,
    min_white_fraction: float = 0.3,
) -> BoardCorners | None:
    """The board's image points in one raw plenoptic frame (module docstring); None when the board is not found.

    Parameters
    ----------
    frame, white : (rows, cols)  Board frame and white image, dark subtracted [DN].
    bayer : str or None          The frames' colour-filter mosaic (``"RGGB"``), or None.
    mla : MicrolensArray         Micro-image centres and radius (from the white image).
    inner_corners : (cols, rows) The board's inner-corner count [-].
    image : str                  Label of the frame.
    max_offset : float           Look for a corner in lenses where it should lie within this fraction of the
                                 micro-image radius from the centre [-]: further out the fit's window cuts the
                                 saddle on one side, and on the rendered boards the image points there are
                                 pushed outwards when sharp and inwards when defocused (+0.019 and −0.007 px at
                                 0.67–0.75 of the radius), which scales β_m by ~0.3 % per board and moved l_m
                                 by 1 % at 0.75 (docs/plenoptic-calibration.md).
    fit_fraction : float         The saddle fit uses the pixels within this fraction of the radius [-].  The
                                 radius is the circle round the main-lens stop's image: with an n-sided stop
                                 (the R8's pentagon) keep it below the inscribed circle's cos(π/n) (0.81), or the
                                 fit reaches pixels the stop darkens.
    render_step : float          Virtual-image pixel [px] (only for finding and ordering the corners: their
                                 image points are then measured in the micro-images).
    min_white_fraction : float   Pixels whose white image is below this fraction of its 99th percentile are not
                                 measured (:func:`flat_field`) [-].
    """

    for name, value, in_range, span, unit in (
        ("max_offset", max_offset, 0.0 < max_offset <= 1.0, "in (0, 1] of the micro-image radius", "-"),
        ("fit_fraction", fit_fraction, 0.0 < fit_fraction <= 1.0, "in (0, 1] of the micro-image radius", "-"),
        (
            "min_white_fraction",
            min_white_fraction,
            0.0 <= min_white_fraction < 1.0,
            "in [0, 1) of the white level",
            "-",
        ),
        ("render_step", render_step, 0.0 < render_step <= 16.0, "in (0, 16] px", "px"),
    ):
        if not in_range:
            raise ValueError(f"{name} must be {span} [{unit}]; got {value!r}")
    R = flat_field(frame, white, bayer=bayer, min_fraction=min_white_fraction)
    cols_b, rows_b = (int(x) for x in inner_corners)
    disp = estimate_disparity(R, mla)
    lam = disp["lambda"]
    step = float(render_step)
    Vimg = render_virtual_image(R, mla, lam, step=step)
    finite = np.isfinite(Vimg)
    lo, hi = np.percentile(Vimg[finite], [1, 99])
    img8 = np.clip((np.nan_to_num(Vimg, nan=lo) - lo) / max(hi - lo, 1e-9) * 255, 0, 255).astype(np.uint8)
    V = _find_chessboard(img8, (cols_b, rows_b))
    if V is None:
        return None
    V = V * step
    ang = _grid_angles(V, cols_b, rows_b)
    C = mla.micro_image_centres_px
    r = mla.micro_image_radius_px
    beta = lam - 1.0
    cand = mla.within(V, max_offset * r / abs(beta))
    rows_c, rows_k = [], []
    for c, ks in enumerate(cand):
        rows_c += [c] * len(ks)
        rows_k += ks
    ci, ki = np.asarray(rows_c, np.int64), np.asarray(rows_k, np.int64)
    start = C[ki] + beta * (C[ki] - V[ci])
    # the micro-image shows the virtual image scaled by β (upright for β < 0, turned by 180° for β > 0: the
    # same lines), so the edge normals are the virtual image's
    fit = fit_saddles(R, C[ki], start, ang[ci], fit_fraction * r)
    ok = fit["ok"]
    ci, ki, uv = ci[ok], ki[ok], fit["uv"][ok]
    keep = np.zeros(len(ci), bool)
    per: dict[int, tuple[float, float, int]] = {}
    for c in np.unique(ci):
        sel = np.nonzero(ci == c)[0]
        lam_c, _t, inl, rms = corner_disparity_fit(C[ki[sel]], uv[sel])
        if math.isfinite(lam_c) and inl.sum() >= 3:
            keep[sel[inl]] = True
            per[int(c)] = (lam_c, rms, int(inl.sum()))
    pts = BoardImagePoints(image=image, corner=ci[keep], lens=ki[keep], uv=uv[keep])
    return BoardCorners(points=pts, lam=lam, virtual_corners_px=V, per_corner=per)
