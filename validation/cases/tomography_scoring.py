"""Scores of a 3-D flame reconstruction against the emission truth on the same grid (issue 15).

All volumes are arrays [z, y, x] on one grid (bounds [m], shape); "inside the flame" means the voxels whose true
emission holds at least ``fraction`` (5 %) of its peak (:func:`flame_mask`).

* :func:`voxel_temperature_metrics` — |T̂ − T|/T per flame voxel: median, p95, mean signed bias [%], and the
  coverage (the fraction of flame voxels that got a temperature at all; the others are not in the percentiles).
* :func:`emission_metrics` — relative L2 error and total-emission bias of a band's emission inside the flame [%].
* :func:`sample_volume` — trilinear values at points (voxel-centre samples, clamped at the outer centres): probes.
* :func:`axisymmetry_pct` — 100·‖V − V̄(r, z)‖/‖V̄(r, z)‖ inside the mask, V̄ the azimuthal mean in rings of one
  voxel width about the flame axis (interpolated in r): 0 for an axisymmetric volume; ε/√2·100 for V = f(r, z)(1 + ε cos θ).
* :func:`spread_widths` — FWHM = 2√(2 ln 2)·σ of a non-negative response (a reconstructed point phantom) along a
  viewing direction (depth) and across it (two lateral axes), σ from the second moments of the piecewise-constant
  response about its centroid (exact for a Gaussian; a single voxel gives its box, σ² = h²/12).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "flame_mask",
    "voxel_temperature_metrics",
    "emission_metrics",
    "sample_volume",
    "axisymmetry_pct",
    "spread_widths",
    "grid_centres",
]

#: FWHM / σ of a Gaussian [-].
FWHM_PER_SIGMA = 2.0 * math.sqrt(2.0 * math.log(2.0))


def grid_centres(bounds_min: Any, bounds_max: Any, shape: Any) -> tuple[NDArray, NDArray, NDArray]:
    """Voxel-centre coordinates x (nx,), y (ny,), z (nz,) [m] of a grid with ``shape`` (nz, ny, nx)."""
    nz, ny, nx = (int(v) for v in shape)
    lo, hi = np.asarray(bounds_min, float), np.asarray(bounds_max, float)
    return tuple(lo[a] + (hi[a] - lo[a]) / n * (np.arange(n) + 0.5) for a, n in enumerate((nx, ny, nz)))  # type: ignore[return-value]


def flame_mask(emission: NDArray, fraction: float = 0.05) -> NDArray[np.bool_]:
    """Voxels whose emission is >= ``fraction`` of the peak [-] (the flame)."""
    e = np.asarray(emission, float)
    if not 0 < fraction < 1:
        raise ValueError(f"flame fraction must be in (0, 1) of the peak emission; got {fraction!r}")
    peak = float(np.nanmax(e)) if e.size else 0.0
    if not peak > 0:
        raise ValueError("the true emission has no positive voxel: no flame to score")
    return np.nan_to_num(e) >= fraction * peak


def voxel_temperature_metrics(estimate: NDArray, truth: NDArray, mask: NDArray) -> dict[str, float]:
    """Relative temperature errors inside ``mask`` (module docstring): ``p50_rel_pct`` (median), ``p95_rel_pct``,
    ``bias_pct`` (mean signed), ``max_rel_pct``, ``coverage`` [-], ``n`` voxels scored."""
    est, tru, m = np.asarray(estimate, float), np.asarray(truth, float), np.asarray(mask, bool)
    if est.shape != tru.shape or m.shape != tru.shape:
        raise ValueError(f"estimate {est.shape}, truth {tru.shape} and mask {m.shape} must have one shape")
    inside = m & np.isfinite(tru) & (tru > 0)
    ok = inside & np.isfinite(est)
    n_in = int(inside.sum())
    if not ok.any():
        return {
            "p50_rel_pct": math.nan,
            "p95_rel_pct": math.nan,
            "bias_pct": math.nan,
            "max_rel_pct": math.nan,
            "coverage": 0.0,
            "n": 0,
        }
    rel = (est[ok] - tru[ok]) / tru[ok] * 100.0
    a = np.abs(rel)
    return {
        "p50_rel_pct": float(np.median(a)),
        "p95_rel_pct": float(np.percentile(a, 95)),
        "bias_pct": float(np.mean(rel)),
        "max_rel_pct": float(a.max()),
        "coverage": float(ok.sum() / max(n_in, 1)),
        "n": int(ok.sum()),
    }


def emission_metrics(estimate: NDArray, truth: NDArray, mask: NDArray) -> dict[str, float]:
    """``rel_l2_pct`` = 100‖ê − e‖/‖e‖ and ``total_bias_pct`` = 100(Σê − Σe)/Σe inside ``mask``."""
    est, tru, m = np.nan_to_num(np.asarray(estimate, float)), np.asarray(truth, float), np.asarray(mask, bool)
    if est.shape != tru.shape or m.shape != tru.shape:
        raise ValueError(f"estimate {est.shape}, truth {tru.shape} and mask {m.shape} must have one shape")
    e, t = est[m], tru[m]
    norm = float(np.linalg.norm(t))
    if not norm > 0:
        raise ValueError("the true emission is zero inside the mask")
    return {
        "rel_l2_pct": float(np.linalg.norm(e - t) / norm * 100.0),
        "total_bias_pct": float((e.sum() - t.sum()) / t.sum() * 100.0),
    }


def sample_volume(
    volume: NDArray, bounds_min: Any, bounds_max: Any, points: Any, *, skip_nan: bool = False
) -> NDArray[np.float64]:
    """Trilinear values of ``volume`` [z, y, x] at world points (n, 3) [m], voxel-centre samples clamped at the
    outermost centres.  A NaN neighbour (of non-zero weight) gives NaN, or with ``skip_nan`` is left out and the
    other neighbours' weights renormalised (NaN only when none has a value): a reconstruction's field read where
    it has values."""
    V = np.asarray(volume, float)
    p = np.atleast_2d(np.asarray(points, float))
    nz, ny, nx = V.shape
    lo, hi = np.asarray(bounds_min, float), np.asarray(bounds_max, float)
    n = np.array([nx, ny, nz], float)
    u = np.clip((p - lo) / (hi - lo) * n - 0.5, 0.0, n - 1)
    i0 = np.minimum(np.floor(u).astype(int), np.maximum(n.astype(int) - 2, 0))
    f = u - i0
    out = np.zeros(len(p))
    weight = np.zeros(len(p))
    for dz in (0, 1):
        for dy in (0, 1):
            for dx in (0, 1):
                w = (
                    (f[:, 0] if dx else 1 - f[:, 0])
                    * (f[:, 1] if dy else 1 - f[:, 1])
                    * (f[:, 2] if dz else 1 - f[:, 2])
                )
                ix = np.minimum(i0[:, 0] + dx, nx - 1)
                iy = np.minimum(i0[:, 1] + dy, ny - 1)
                iz = np.minimum(i0[:, 2] + dz, nz - 1)
                v = V[iz, iy, ix]
                if skip_nan:
                    w = np.where(np.isfinite(v), w, 0.0)
                out += np.where(w > 0, w * v, 0.0)  # a NaN neighbour of weight 0 does not spoil the value
                weight += w
    if skip_nan:
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(weight > 0, out / np.where(weight > 0, weight, 1.0), np.nan)
    return out


def axisymmetry_pct(
    volume: NDArray, bounds_min: Any, bounds_max: Any, mask: NDArray, *, axis_xy: tuple[float, float] = (0.0, 0.0)
) -> float:
    """Departure from axial symmetry about the vertical axis through ``axis_xy`` [m] (module docstring) [%]."""
    V = np.nan_to_num(np.asarray(volume, float))
    m = np.asarray(mask, bool)
    x, y, _ = grid_centres(bounds_min, bounds_max, V.shape)
    X, Y = np.meshgrid(x - axis_xy[0], y - axis_xy[1])
    R = np.hypot(X, Y)
    width = min(x[1] - x[0] if len(x) > 1 else 1.0, y[1] - y[0] if len(y) > 1 else 1.0)
    ring = np.floor(R / width).astype(np.int64).ravel()  # (ny·nx,)
    n_rings = int(ring.max()) + 1
    c = np.bincount(ring, minlength=n_rings)
    used = c > 0
    r_mean = (np.bincount(ring, weights=R.ravel(), minlength=n_rings) / np.maximum(c, 1))[used]
    num = den = 0.0
    for iz in range(V.shape[0]):
        sel = m[iz]
        if not sel.any():
            continue
        # the azimuthal mean over whole rings (not only the masked part, so that a lopsided mask counts),
        # interpolated linearly to each voxel's own radius (second-order in the ring width)
        s = (np.bincount(ring, weights=V[iz].ravel(), minlength=n_rings) / np.maximum(c, 1))[used]
        mean = np.interp(R, r_mean, s)
        num += float(np.sum((V[iz] - mean)[sel] ** 2))
        den += float(np.sum(mean[sel] ** 2))
    return math.sqrt(num / den) * 100.0 if den > 0 else math.nan


def spread_widths(response: NDArray, bounds_min: Any, bounds_max: Any, view_direction: Any) -> dict[str, float]:
    """FWHM [m] of a non-negative response along ``view_direction`` (``depth_fwhm_m``) and across it
    (``lateral_fwhm_m``: the horizontal axis ⟂ view and z; ``vertical_fwhm_m``: the third axis), from second
    moments (module docstring); ``centroid_m`` (3,)."""
    R = np.clip(np.nan_to_num(np.asarray(response, float)), 0.0, None)
    total = float(R.sum())
    if not total > 0:
        raise ValueError("the response has no positive voxel")
    x, y, z = grid_centres(bounds_min, bounds_max, R.shape)
    Z, Y, X = np.meshgrid(z, y, x, indexing="ij")
    P = np.stack([X, Y, Z], axis=-1)
    w = R / total
    c = np.tensordot(w, P, axes=3)
    d = np.asarray(view_direction, float)
    d = d / np.linalg.norm(d)
    lat = np.cross(d, [0.0, 0.0, 1.0])
    if np.linalg.norm(lat) < 1e-9:  # looking along z: any horizontal axis
        lat = np.array([1.0, 0.0, 0.0])
    lat /= np.linalg.norm(lat)
    ver = np.cross(lat, d)
    Q = P - c
    h = (np.asarray(bounds_max, float) - np.asarray(bounds_min, float)) / np.array(R.shape[::-1], float)
    out = {"centroid_m": c}
    for name, a in (("depth_fwhm_m", d), ("lateral_fwhm_m", lat), ("vertical_fwhm_m", ver)):
        # the second moment of the piecewise-constant response: centres' spread + each voxel's own box, Σ (a_k h_k)²/12
        s2 = float(np.sum(w * (Q @ a) ** 2)) + float(np.sum((a * h) ** 2)) / 12.0
        out[name] = FWHM_PER_SIGMA * math.sqrt(max(s2, 0.0))
    return out
