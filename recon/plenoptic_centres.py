"""Micro-image centres of a focused plenoptic camera from a white image (calibration paper eqs. 1–2, a lattice fit).

Steps of :func:`detect_micro_image_centres_Sun2016`:

1. **Coarse peaks**: local maxima of the white image smoothed over a quarter of the nominal pitch.
2. **Lattice** (hexagonal or rectangular, from the data sheet): C(i, j) = O + i a₁ + j a₂ with |a₁| = |a₂|
   (the pitch) at 60° or 90°, the rotation free; fitted by linear least squares to the peaks in a region
   grown from the sensor centre (indices by rounding, the radius doubled each round).
3. **Eqs. 1–2** in every micro-image: the centroid of the binarised sub-image, binarised at a level "which
   depends on the illumination" (the paper): a fraction τ of the micro-image's own plateau, the plateau being
   a plane a (1 + g·y) over the micro-image.  The plane is what **removes the cos⁴ bias**: a pixel sees its
   microlens's aperture under a cos⁴-like weight centred on the lens centre M, not on the micro-image centre
   C, so off axis the plateau tilts towards the axis by g ≈ −4 (C − M)/l_m² (per unit length) and an
   intensity-weighted centroid, or a fixed threshold, is pulled towards the axis (≈ (C − M)/(4N²); 0.3–0.7 px
   at 1200+ px from the axis on the R8-like camera).  Cut against the tilted plateau, the blurred edge is cut
   at the same level on every side.  The slope g is taken from an affine fit of every micro-image's plane slope
   over the sensor: a smooth field, free of per-lens noise (it agrees with the cos⁴ prediction within 10 %).
   τ = 0.85 (:data:`DEFAULT_THRESHOLD`) keeps the contour clear of the neighbours' overlapping blurred edges,
   which reach about half the plateau with matched f-numbers: with the R8's pentagonal stop (a vertex on one
   side, an edge on the other) τ = 0.5 lets that overlap shift the centroids by 0.1–0.5 px per lens type.
4. **Lattice refit** to the centroids (outliers beyond 4σ dropped), once with one offset per lens class
   (i − j) mod 3 — the residual per-type offsets are reported — and once without: one lithographic lattice
   for every type, the centres returned.  The types are identified by their edge blur, which grows with
   |l_m/f_MLA − 1|: with l_m below every focal length (Galilean multi-focus arrays, virtual depths > 1) the
   sharpest class has the shortest focal length.

The centres returned are the lattice model's at every lens whose micro-image centre lies on the sensor: the
per-lens centroids' random errors (Monte Carlo and sensor noise, pixel quantisation, ~0.2 px each) average out
over thousands of lenses; what remains is what the lattice inherits from the estimator's systematic errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage
from scipy.spatial import cKDTree

from pyrosynth.recon._checks import finite_array, positive_scalar

__all__ = [
    "MicroImageLattice",
    "MicroImageCentres",
    "coarse_micro_image_peaks",
    "fit_micro_image_lattice",
    "micro_image_centroids_Sun2016",
    "detect_micro_image_centres_Sun2016",
    "equalise_bayer_sites",
    "DEFAULT_THRESHOLD",
]

#: Binarisation level of eqs. 1-2, as a fraction of each micro-image's tilted plateau [-] (module docstring).
DEFAULT_THRESHOLD = 0.85


def _basis(pitch: float, theta: float, layout: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    a1 = pitch * np.array([math.cos(theta), math.sin(theta)])
    phi = theta + (math.pi / 3 if layout == "hexagonal" else math.pi / 2)
    return a1, pitch * np.array([math.cos(phi), math.sin(phi)])


@dataclass(frozen=True, slots=True, kw_only=True)
class MicroImageLattice:
    """Micro-image centres C(i, j) = origin + i a₁ + j a₂ + offset[type] [px].

    Parameters
    ----------
    origin_px : (2,)            C(0, 0) [px].
    pitch_px : float            |a₁| = |a₂| [px].
    rotation_rad : float        Angle of a₁ from +u towards +v [rad].
    layout : str                ``"hexagonal"`` (a₂ at 60°) or ``"rectangular"`` (90°).
    type_of_class : tuple       Lens type of the classes (i − j) mod 3 (three types), or (0,) (one type).
    type_offset_px : (n_types, 2)  Offset of each type's centres [px] (zero for the final, one-lattice model).
    """

    origin_px: tuple[float, float]
    pitch_px: float
    rotation_rad: float
    layout: str = "hexagonal"
    type_of_class: tuple[int, ...] = (0,)
    type_offset_px: tuple[tuple[float, float], ...] = ((0.0, 0.0),)

    @property
    def basis(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(a₁, a₂) [px]."""
        return _basis(self.pitch_px, self.rotation_rad, self.layout)

    def lens_type(self, ij: ArrayLike) -> NDArray[np.int64]:
        """Type of lenses (i, j)."""
        ij = np.asarray(ij, np.int64).reshape(-1, 2)
        if len(self.type_of_class) == 1:
            return np.zeros(len(ij), np.int64)
        return np.asarray(self.type_of_class, np.int64)[np.mod(ij[:, 0] - ij[:, 1], 3)]

    def centres(self, ij: ArrayLike) -> NDArray[np.float64]:
        """C(i, j) [px] of lattice indices (n, 2)."""
        ij = np.asarray(ij, float).reshape(-1, 2)
        a1, a2 = self.basis
        off = np.asarray(self.type_offset_px, float)[self.lens_type(ij)]
        return np.asarray(self.origin_px) + ij[:, :1] * a1 + ij[:, 1:] * a2 + off

    def indices(self, uv: ArrayLike) -> NDArray[np.int64]:
        """Nearest lattice indices (i, j) of points (n, 2) [px] (by rounding lattice coordinates)."""
        a1, a2 = self.basis
        B = np.array([a1, a2]).T
        return np.rint(np.linalg.solve(B, (np.asarray(uv, float).reshape(-1, 2) - self.origin_px).T).T).astype(np.int64)

    def to_dict(self) -> dict[str, Any]:
        return {
            "origin_px": list(self.origin_px),
            "pitch_px": self.pitch_px,
            "rotation_deg": math.degrees(self.rotation_rad),
            "layout": self.layout,
            "type_of_class": list(self.type_of_class),
            "type_offset_px": [list(o) for o in self.type_offset_px],
        }


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class MicroImageCentres:
    """What :func:`detect_micro_image_centres_Sun2016` finds.

    Attributes
    ----------
    lattice : MicroImageLattice     The final (one-lattice) model.
    ij : (n, 2) int                 Lattice indices of the lenses whose micro-image lies on the sensor.
    centres_px : (n, 2)             Their micro-image centres from the lattice model [px].
    lens_type : (n,) int            Their types (index into the data sheet's focal lengths).
    centroids_px : (n, 2)           Eqs. 1–2 centroid of each (NaN where the micro-image is cut by the sensor edge) [px].
    radius_px : float               Micro-image radius (of the circle of equal area, binarised at half plateau) [px].
    diagnostics : dict              What the bias model did: the tilt field, the pitch change it made, the
                                    per-type offsets of the centroids, the lattice residuals.
    """

    lattice: MicroImageLattice
    ij: NDArray[np.int64]
    centres_px: NDArray[np.float64]
    lens_type: NDArray[np.int64]
    centroids_px: NDArray[np.float64]
    radius_px: float
    diagnostics: dict[str, Any] = field(default_factory=dict)


def coarse_micro_image_peaks(white: ArrayLike, pitch_px: float) -> NDArray[np.float64]:
    """Local maxima (u, v) [px] of the white image smoothed over pitch/4 (one per micro-image, ±1 px)."""
    W = np.asarray(white, float)
    S = ndimage.gaussian_filter(W, pitch_px / 4.0)
    size = max(3, int(0.7 * pitch_px) | 1)
    peak = (S == ndimage.maximum_filter(S, size=size)) & (S > 0.3 * np.percentile(S, 99))
    v, u = np.nonzero(peak)
    return np.stack([u, v], axis=1).astype(float)


def fit_micro_image_lattice(
    points: ArrayLike, layout: str, shape: tuple[int, int], *, max_residual_px: float | None = None
) -> tuple[MicroImageLattice, NDArray[np.int64], NDArray[np.bool_]]:
    """A lattice fitted to micro-image positions (n, 2) [px] on a sensor of ``shape`` = (rows, cols).

    Pitch and rotation start from the neighbour vectors (median length; the angle from their 6- or 4-fold
    mean), the fit grows from the sensor centre (indices by rounding, doubling the radius each round) and
    drops points further than ``max_residual_px`` (default pitch/4) from the model.

    Returns
    -------
    (lattice, ij, inlier)   The lattice (one type), the indices of every point, which points fit.
    """
    pts = finite_array(points, "points", "px").reshape(-1, 2)
    if layout not in ("hexagonal", "rectangular"):
        raise ValueError(f"layout must be 'hexagonal' or 'rectangular'; got {layout!r}")
    if len(pts) < 20:
        raise ValueError(f"too few micro-images to fit a lattice: {len(pts)} (is the white image lit?)")
    n_nb = 6 if layout == "hexagonal" else 4
    d, idx = cKDTree(pts).query(pts, n_nb + 1)
    vec = pts[idx[:, 1:]] - pts[:, None, :]
    pitch = float(np.median(d[:, 1:]))
    shell = np.abs(d[:, 1:] - pitch) < 0.25 * pitch
    ang = np.arctan2(vec[..., 1], vec[..., 0])[shell]
    theta = float(np.angle(np.mean(np.exp(1j * n_nb * ang))) / n_nb)
    a1, a2 = _basis(pitch, theta, layout)
    rows, cols = shape
    centre = np.array([(cols - 1) / 2, (rows - 1) / 2])
    origin = pts[np.argmin(np.hypot(*(pts - centre).T))]
    tol = pitch / 4 if max_residual_px is None else max_residual_px
    radius = 6 * pitch
    full = math.hypot(rows, cols)
    while True:
        near = np.hypot(*(pts - origin).T) <= radius
        ij = np.rint(np.linalg.solve(np.array([a1, a2]).T, (pts - origin).T).T)
        use = near.copy()
        for _ in range(3):
            A = _design(ij[use], layout)
            sol, *_ = np.linalg.lstsq(A, pts[use].reshape(-1), rcond=None)
            res = np.hypot(*(pts - (_design(ij, layout) @ sol).reshape(-1, 2)).T)
            use = near & (res <= tol)
        a1, a2 = _basis(math.hypot(sol[2], sol[3]), math.atan2(sol[3], sol[2]), layout)
        origin = np.asarray(sol[:2])
        if radius >= full:
            break
        radius *= 2
    ij = np.rint(np.linalg.solve(np.array([a1, a2]).T, (pts - origin).T).T).astype(np.int64)
    lat = MicroImageLattice(
        origin_px=(float(origin[0]), float(origin[1])),
        pitch_px=float(math.hypot(*a1)),
        rotation_rad=float(math.atan2(a1[1], a1[0])),
        layout=layout,
    )
    res = np.hypot(*(pts - lat.centres(ij)).T)
    return lat, ij, res <= tol


def _design(ij: NDArray, layout: str, types: NDArray | None = None, n_types: int = 1) -> NDArray[np.float64]:
    """Design matrix of C = O + i a₁ + j a₂ (+ offset[type] for types 1..n−1), unknowns (O_u, O_v, a, b[, δ…])
    with a₁ = (a, b), a₂ = R(60° or 90°) a₁; rows interleaved (u, v) per point."""
    ij = np.asarray(ij, float)
    phi = math.pi / 3 if layout == "hexagonal" else math.pi / 2
    c, s = math.cos(phi), math.sin(phi)
    i, j = ij[:, 0], ij[:, 1]
    n = len(ij)
    extra = 2 * (n_types - 1)
    A = np.zeros((2 * n, 4 + extra))
    A[0::2, 0], A[1::2, 1] = 1.0, 1.0
    # u = O_u + i a + j (c a − s b);  v = O_v + i b + j (s a + c b)
    A[0::2, 2], A[0::2, 3] = i + j * c, -j * s
    A[1::2, 2], A[1::2, 3] = j * s, i + j * c
    for t in range(1, n_types):
        sel = np.asarray(types == t, dtype=float)
        A[0::2, 4 + 2 * (t - 1)], A[1::2, 5 + 2 * (t - 1)] = sel, sel
    return A


def _patches(W: NDArray, centres: NDArray, half: int) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Pixel values, u and v of the (2h+1)² pixels round each centre (rounded) and whether they lie on the sensor."""
    off = np.arange(-half, half + 1)
    ci = np.rint(centres).astype(np.int64)
    uu = ci[:, 0, None, None] + off[None, None, :]
    vv = ci[:, 1, None, None] + off[None, :, None]
    rows, cols = W.shape
    ok = (uu >= 0) & (uu < cols) & (vv >= 0) & (vv < rows)
    I = W[np.clip(vv, 0, rows - 1), np.clip(uu, 0, cols - 1)]
    return np.where(ok, I, 0.0), uu.astype(float), vv.astype(float), ok


def _planes(I: NDArray, yu: NDArray, yv: NDArray, mask: NDArray) -> NDArray[np.float64]:
    """Least-squares plane a + g_u y_u + g_v y_v of I over ``mask`` per patch: (n, 3)."""
    m = mask.astype(float)
    S = lambda x: (x * m).sum(axis=(1, 2))  # noqa: E731
    n, su, sv, suu, svv, suv = S(1.0), S(yu), S(yv), S(yu * yu), S(yv * yv), S(yu * yv)
    N = np.stack([np.stack([n, su, sv], -1), np.stack([su, suu, suv], -1), np.stack([sv, suv, svv], -1)], -2)
    rhs = np.stack([S(I), S(I * yu), S(I * yv)], -1)
    ok = n >= 6
    out = np.full((len(I), 3), np.nan)
    out[ok] = np.linalg.solve(N[ok], rhs[ok][..., None])[..., 0]
    return out


def _home_lens(lattice: MicroImageLattice, u: NDArray, v: NDArray) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Lattice indices (..., 2) of the lattice point nearest each pixel (u, v), and the pixel's distance [px] from
    the bisector between it and the second nearest: the nearest is one of the four corners of the lattice cell
    holding the pixel (a 60° rhombus is two equilateral triangles, a square cell its own Voronoi cell)."""
    a1, a2 = lattice.basis
    B = np.linalg.inv(np.array([a1, a2]).T)
    du, dv = u - lattice.origin_px[0], v - lattice.origin_px[1]
    s, t = B[0, 0] * du + B[0, 1] * dv, B[1, 0] * du + B[1, 1] * dv
    i0, j0 = np.floor(s), np.floor(t)
    best = np.full(u.shape, np.inf)
    second = np.full(u.shape, np.inf)
    bi, bj = i0.copy(), j0.copy()
    for di, dj in ((0, 0), (1, 0), (0, 1), (1, 1)):
        cu = lattice.origin_px[0] + (i0 + di) * a1[0] + (j0 + dj) * a2[0]
        cv = lattice.origin_px[1] + (i0 + di) * a1[1] + (j0 + dj) * a2[1]
        d = (u - cu) ** 2 + (v - cv) ** 2
        better = d < best
        second = np.where(better, best, np.minimum(second, d))
        best, bi, bj = np.where(better, d, best), np.where(better, i0 + di, bi), np.where(better, j0 + dj, bj)
    return np.stack([bi, bj], axis=-1).astype(np.int64), (second - best) / (2 * lattice.pitch_px)


def micro_image_centroids_Sun2016(
    white: ArrayLike,
    lattice: MicroImageLattice,
    ij: ArrayLike,
    *,
    tilt: NDArray[np.float64] | None = None,
    threshold: float = DEFAULT_THRESHOLD,
    chunk: int = 20000,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Calibration paper eqs. 1–2: centroid of each binarised micro-image (module docstring, step 3).

    Every pixel is binarised against ``threshold`` × the plateau plane of its home lens (the lattice point
    nearest it); each micro-image is the connected region of the binarised image that holds its lattice point
    (the paper's step b, "the edge of each sub-image from the binarised image"), the image being cut along the
    boundaries of the lattice cells (touching micro-images of a round, matched stop would merge).

    Parameters
    ----------
    white : (rows, cols)        White image (dark subtracted) [DN or any linear unit].
    lattice : MicroImageLattice Where the micro-images are, ±pitch/4 [px].
    ij : (n, 2)                 The lenses to measure (lattice indices).
    tilt : (3, 2) or None       Plateau slope field g/a = [1, u, v] @ tilt [1/px]; None: flat plateaus (the
                                plateau level alone, as a fixed threshold would do).
    threshold : float           Binarisation level, fraction of the local plateau [-].

    Returns
    -------
    (centroids, planes, edge)   Centroids (n, 2) [px] (NaN where the region touches the sensor edge, holds two
                                lattice points or misses its own), each micro-image's plateau plane (a, g_u, g_v)
                                (n, 3) fitted in pixels from its lattice point over the pixels within 0.3 pitch
                                and above 70 % of their maximum, and the number of pixels of its cell between
                                20 % and 80 % of the local plateau (n,) [px] (the edge ring: it widens with the
                                blur of the stop's image).
    """
    W = np.asarray(white, float)
    ij = np.asarray(ij, np.int64).reshape(-1, 2)
    C = lattice.centres(ij)
    pitch = lattice.pitch_px
    rows, cols = W.shape
    half = int(math.ceil(0.3 * pitch)) + 1
    planes = np.full((len(C), 3), np.nan)
    for s in range(0, len(C), chunk):
        c = C[s : s + chunk]
        I, uu, vv, ok = _patches(W, c, half)
        yu, yv = uu - c[:, 0, None, None], vv - c[:, 1, None, None]
        inner = ok & (np.hypot(yu, yv) <= 0.3 * pitch)
        level = np.where(inner, I, -np.inf).max(axis=(1, 2))
        planes[s : s + chunk] = _planes(I, yu, yv, inner & (I >= 0.7 * level[:, None, None]))
    g = np.zeros((len(C), 2)) if tilt is None else np.column_stack([np.ones(len(C)), C]) @ tilt
    lo = ij.min(axis=0)
    lookup = np.full(tuple(ij.max(axis=0) - lo + 3), -1, np.int64)
    lookup[ij[:, 0] - lo[0] + 1, ij[:, 1] - lo[1] + 1] = np.arange(len(ij))
    binary = np.zeros(W.shape, bool)
    seam = np.zeros(W.shape, bool)
    ring = np.zeros(len(C))
    step = max(1, (1 << 21) // cols)
    for r0 in range(0, rows, step):
        v, u = np.mgrid[r0 : min(rows, r0 + step), 0:cols].astype(float)
        h, bisector = _home_lens(lattice, u, v)
        h = h - lo + 1
        inside = np.all((h >= 0) & (h < np.array(lookup.shape)), axis=-1)
        k = np.where(
            inside, lookup[np.clip(h[..., 0], 0, lookup.shape[0] - 1), np.clip(h[..., 1], 0, lookup.shape[1] - 1)], -1
        )
        kk = np.maximum(k, 0)
        local = planes[kk, 0] * (1.0 + g[kk, 0] * (u - C[kk, 0]) + g[kk, 1] * (v - C[kk, 1]))
        valid = (k >= 0) & np.isfinite(local) & (local > 0)
        I = W[r0 : r0 + step]
        binary[r0 : r0 + step] = valid & (I > threshold * np.where(valid, local, np.inf))
        seam[r0 : r0 + step] = bisector < 0.5
        band = valid & (I > 0.2 * local) & (I < 0.8 * local)
        ring += np.bincount(kk[band], minlength=len(C))
    # cut along the cell boundaries (pixels within 0.5 px of a bisector, on either side: a symmetric seam about
    # one pixel wide), so that touching micro-images (a round, matched stop) stay apart
    labels, n_labels = ndimage.label(binary & ~seam)
    cu = np.clip(np.rint(C[:, 0]).astype(np.int64), 0, cols - 1)
    cv = np.clip(np.rint(C[:, 1]).astype(np.int64), 0, rows - 1)
    own = labels[cv, cu]
    flat = labels.ravel()
    n_px = np.bincount(flat, minlength=n_labels + 1).astype(float)
    vv_, uu_ = np.divmod(np.arange(flat.size), cols)
    su = np.bincount(flat, weights=uu_, minlength=n_labels + 1)
    sv = np.bincount(flat, weights=vv_, minlength=n_labels + 1)
    border = np.zeros(n_labels + 1, bool)
    for edge_px in (labels[0], labels[-1], labels[:, 0], labels[:, -1]):
        border[edge_px] = True
    claimed = np.bincount(own, minlength=n_labels + 1)
    good = (own > 0) & ~border[own] & (claimed[own] == 1) & np.isfinite(planes[:, 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        cents = np.where(good[:, None], np.stack([su[own], sv[own]], axis=1) / n_px[own][:, None], np.nan)
    return cents, planes, np.where(good, ring, np.nan)


def _class_of(ij: NDArray, n_classes: int) -> NDArray[np.int64]:
    return np.mod(ij[:, 0] - ij[:, 1], 3) if n_classes == 3 else np.zeros(len(ij), np.int64)


def _refit(
    cen: NDArray, ij: NDArray, layout: str, pitch: float, n_classes: int
) -> tuple[MicroImageLattice, NDArray, NDArray]:
    """Lattice (with an offset per class when three) fitted to centroids, dropping those > 4σ (and > pitch/8) off."""
    good = np.isfinite(cen[:, 0])
    cls = _class_of(ij, n_classes)
    use = good.copy()
    for _ in range(4):
        A = _design(ij[use], layout, cls[use], n_classes)
        sol, *_ = np.linalg.lstsq(A, cen[use].reshape(-1), rcond=None)
        pred = (_design(ij, layout, cls, n_classes) @ sol).reshape(-1, 2)
        res = np.where(good, np.hypot(*(np.nan_to_num(cen) - pred).T), np.inf)
        sigma = float(np.sqrt(np.mean(res[use] ** 2)))
        use = good & (res <= max(4 * sigma, 0.05)) & (res <= pitch / 8)
    offs = [(0.0, 0.0)] + [(float(sol[4 + 2 * t]), float(sol[5 + 2 * t])) for t in range(n_classes - 1)]
    out = MicroImageLattice(
        origin_px=(float(sol[0]), float(sol[1])),
        pitch_px=float(math.hypot(sol[2], sol[3])),
        rotation_rad=float(math.atan2(sol[3], sol[2])),
        layout=layout,
        type_of_class=(0, 1, 2) if n_classes == 3 else (0,),
        type_offset_px=tuple(offs),
    )
    return out, res, use


def _tilt_field(centres: NDArray, planes: NDArray) -> NDArray[np.float64]:
    """(3, 2) coefficients of the plateau slope field g/a = [1, u, v] @ T [1/px], a trimmed least-squares fit."""
    ok = np.isfinite(planes[:, 0]) & (planes[:, 0] > 0) & np.all(np.isfinite(centres), axis=1)
    X = np.column_stack([np.ones(ok.sum()), centres[ok]])
    g = planes[ok, 1:] / planes[ok, :1]
    use = np.ones(len(g), bool)
    for _ in range(3):
        T, *_ = np.linalg.lstsq(X[use], g[use], rcond=None)
        res = np.hypot(*(g - X @ T).T)
        use = res <= 4 * np.median(res) / 0.6745
    return T


def detect_micro_image_centres_Sun2016(
    white: ArrayLike,
    *,
    pitch_px: float,
    layout: str = "hexagonal",
    focal_lengths: ArrayLike | None = None,
    threshold: float = DEFAULT_THRESHOLD,
    tilt_model: bool = True,
) -> MicroImageCentres:
    """Micro-image centres of every lens on the sensor from a white image (module docstring).

    Parameters
    ----------
    white : (rows, cols)          White image, dark subtracted, channels summed [DN].
    pitch_px : float              Nominal micro-image pitch [px] (the data sheet's microlens pitch / pixel pitch; the
                                  fit measures the true one, which is (1 + l_m/L) larger), within ±20 %.
    layout : str                  ``"hexagonal"`` or ``"rectangular"`` (data sheet).
    focal_lengths : 1 or 3 floats Nominal microlens focal lengths [m] (data sheet); with three the types are
                                  identified (type t has ``focal_lengths[t]``); default one type.
    threshold : float             Binarisation level τ of eqs. 1–2 [-], fraction of the local plateau.
    tilt_model : bool             Binarise against the tilted plateau (step 3); False: against its level alone
                                  (shows the cos⁴ bias).
    """
    W = finite_array(white, "white", "DN")
    if W.ndim != 2:
        raise ValueError(f"white must be a 2-D image (rows, cols); got shape {W.shape}")
    pitch0 = positive_scalar(pitch_px, "pitch_px", "px")
    if not 4 <= pitch0 <= min(W.shape) / 4:
        raise ValueError(
            f"pitch_px must be between 4 px and a quarter of the image; got {pitch0!r} px "
            "(metres passed, or the pixel pitch wrong?)"
        )
    if not 0.05 <= threshold <= 0.98:
        raise ValueError(f"threshold must be a fraction of the plateau in [0.05, 0.98]; got {threshold!r}")
    f = None if focal_lengths is None else np.atleast_1d(_focal_lengths(focal_lengths))
    if f is not None and len(f) not in (1, 3):
        raise ValueError(f"focal_lengths must hold 1 or 3 values [m] (lens types); got {len(f)}")
    n_classes = 3 if f is not None and len(f) == 3 else 1
    rows, cols = W.shape
    lat, ij_p, inl = fit_micro_image_lattice(coarse_micro_image_peaks(W, pitch0), layout, W.shape)
    if layout not in ("hexagonal", "rectangular"):
        raise ValueError(f"layout must be 'hexagonal' or 'rectangular'; got {layout!r}")
    if abs(lat.pitch_px / pitch0 - 1) > 0.2:
        raise ValueError(
            f"the white image's micro-images are {lat.pitch_px:.4g} px apart, not near the nominal "
            f"{pitch0:.4g} px: wrong pitch, pixel pitch or layout?"
        )
    lo, hi = ij_p[inl].min(axis=0) - 3, ij_p[inl].max(axis=0) + 3
    I, J = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1), indexing="ij")
    ij = np.stack([I.ravel(), J.ravel()], axis=1)
    c = lat.centres(ij)
    ij = ij[(c[:, 0] >= -0.5) & (c[:, 0] <= cols - 0.5) & (c[:, 1] >= -0.5) & (c[:, 1] <= rows - 0.5)]
    # eqs. 1-2 against the untilted plateau, the tilt field from every micro-image's plane, then against the tilt
    cen, planes, _ = micro_image_centroids_Sun2016(W, lat, ij, threshold=threshold)
    untilted, _, _ = _refit(cen, ij, layout, lat.pitch_px, 1)
    tilt = _tilt_field(untilted.centres(ij), planes) if tilt_model else np.zeros((3, 2))
    lat = untilted
    for _ in range(2):
        cen, planes, edge = micro_image_centroids_Sun2016(W, lat, ij, tilt=tilt, threshold=threshold)
        lat, resid, used = _refit(cen, ij, layout, lat.pitch_px, 1)
    by_class, _, _ = _refit(cen, ij, layout, lat.pitch_px, n_classes)
    cls = _class_of(ij, n_classes)
    offs = np.asarray(by_class.type_offset_px)
    offs = offs - offs.mean(axis=0)  # relative to the one-lattice fit (equal class counts)
    if n_classes == 3:
        blur = np.array([np.nanmean(edge[cls == k]) for k in range(3)])
        rank_of_class = np.argsort(np.argsort(blur))  # 0: the sharpest class
        rank_of_type = np.argsort(np.argsort(np.asarray(f, float)))  # 0: the shortest focal length
        type_of_class = tuple(int(np.nonzero(rank_of_type == r)[0][0]) for r in rank_of_class)
    else:
        blur, type_of_class = np.array([np.nanmean(edge)]), (0,)
    final = MicroImageLattice(
        origin_px=lat.origin_px,
        pitch_px=lat.pitch_px,
        rotation_rad=lat.rotation_rad,
        layout=layout,
        type_of_class=type_of_class,
        type_offset_px=tuple((0.0, 0.0) for _ in range(len(f) if f is not None else 1)),
    )
    diag: dict[str, Any] = {
        "threshold": threshold,
        "tilt_field_per_px": tilt.tolist(),
        "cos4_pitch_change_px": lat.pitch_px - untilted.pitch_px,
        "cos4_shift_at_corner_px": float((lat.pitch_px / untilted.pitch_px - 1) * math.hypot(rows, cols) / 2),
        "centroid_residual_rms_px": float(np.sqrt(np.mean(resid[used] ** 2))),
        "centroids_used": int(used.sum()),
        "micro_images": len(ij),
        "type_offset_px": {int(type_of_class[k]): offs[k].tolist() for k in range(n_classes)},
        "edge_ring_px": {int(type_of_class[k]): float(blur[k]) for k in range(n_classes)},
        "pitch_px": final.pitch_px,
        "rotation_deg": math.degrees(final.rotation_rad),
    }
    return MicroImageCentres(
        lattice=final,
        ij=ij,
        centres_px=final.centres(ij),
        lens_type=final.lens_type(ij),
        centroids_px=cen,
        radius_px=_equal_area_radius(W, final, ij, planes, tilt),
        diagnostics=diag,
    )


def _focal_lengths(value: ArrayLike) -> NDArray[np.float64]:
    """Focal lengths [m] (> 0, <= 0.1 m: larger ones are millimetres)."""
    a = np.atleast_1d(finite_array(value, "focal_lengths", "m"))
    if not np.all((a > 0) & (a <= 0.1)):
        raise ValueError(f"focal_lengths must be in metres within (0, 0.1]; got {a.tolist()!r} — millimetres passed?")
    return a


def _equal_area_radius(W: NDArray, lattice: MicroImageLattice, ij: NDArray, planes: NDArray, tilt: NDArray) -> float:
    """Radius [px] of the circle with the median area of the micro-images binarised at half their plateau, each
    within its lattice cell (touching micro-images fill their cells: then about the cell's equal-area radius)."""
    ok = np.nonzero(np.isfinite(planes[:, 0]) & (planes[:, 0] > 0))[0]
    ok = ok[:: max(1, len(ok) // 5000)]
    centres = lattice.centres(ij[ok])
    half = int(math.ceil(0.6 * lattice.pitch_px)) + 1
    I, uu, vv, inside = _patches(W, centres, half)
    yu, yv = uu - centres[:, 0, None, None], vv - centres[:, 1, None, None]
    g = np.column_stack([np.ones(len(ok)), centres]) @ tilt
    local = planes[ok, 0, None, None] * (1.0 + g[:, 0, None, None] * yu + g[:, 1, None, None] * yv)
    home, _ = _home_lens(lattice, uu, vv)
    mine = np.all(home == ij[ok][:, None, None, :], axis=-1)
    area = ((I > 0.5 * local) & inside & mine).sum(axis=(1, 2))
    return float(math.sqrt(np.median(area) / math.pi))


def equalise_bayer_sites(image: ArrayLike, bayer: str | None) -> NDArray[np.float64]:
    """A white image read through a colour-filter mosaic, each of its four 2 × 2 sites divided by that site's
    median over its lit pixels (above half the site's 99th percentile) [-]: a grey white image whose
    micro-images eqs. 1–2 can binarise.  ``bayer`` None or ``"none"``: the image as it is."""
    W = finite_array(image, "image", "DN")
    if bayer in (None, "none"):
        return W
    if W.ndim != 2:
        raise ValueError(f"a mosaic image must be 2-D (rows, cols); got shape {W.shape}")
    out = np.empty_like(W)
    for r in (0, 1):
        for c in (0, 1):
            site = W[r::2, c::2]
            top = np.percentile(site, 99)
            g = float(np.median(site[site > 0.5 * top])) if top > 0 else 0.0
            if not g > 0:
                raise ValueError("the white image has an unlit colour-filter site")
            out[r::2, c::2] = site / g
    return out
