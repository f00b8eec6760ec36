"""Exact ray–voxel path lengths on a regular grid (Siddon 1985), vectorised in NumPy, for the simulator's truth.

R. L. Siddon, "Fast calculation of the exact radiological path for a three-dimensional CT array", Med. Phys. 12,
252 (1985): a ray o + α d (d unit, α >= 0 the distance [m]) enters the grid's box at α_min and leaves at α_max
(slab method); every plane x = x_k, y = y_k, z = z_k it crosses in between adds one parameter α; the sorted list
α_min, …, α_max cuts the ray into segments, each inside one voxel (the one holding the segment's midpoint) with
length α_{m+1} − α_m.  The planes each ray crosses are found per axis from the coordinates at entry and exit, so
a chunk of rays is padded only to the largest count of crossings per axis in that chunk.

This module is the simulator's own implementation (ground truth); ``recon`` has an independent one
(:func:`pyrosynth.recon.tomography.ray_voxel_matrix`), and the tests compare the two on the same rays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

__all__ = ["VoxelGrid", "ray_box_interval", "ray_segments", "siddon_matrix", "siddon_matrices"]


@dataclass(frozen=True, slots=True, kw_only=True)
class VoxelGrid:
    """A regular voxel grid filling an axis-aligned box (the ground-truth volume layout).

    Parameters
    ----------
    bounds_min_m, bounds_max_m : (x, y, z)  Box corners [m].
    shape : (nz, ny, nx)                    Voxels per axis; arrays are [z, y, x], voxel index (iz·ny + iy)·nx + ix.
    frame : str                             ``"world"`` or ``"camera"`` (which frame the bounds are in).
    """

    bounds_min_m: tuple[float, float, float]
    bounds_max_m: tuple[float, float, float]
    shape: tuple[int, int, int]
    frame: str = "world"

    def __post_init__(self) -> None:
        lo = tuple(float(v) for v in self.bounds_min_m)
        hi = tuple(float(v) for v in self.bounds_max_m)
        shp = tuple(int(v) for v in self.shape)
        if len(lo) != 3 or len(hi) != 3 or not all(math.isfinite(v) for v in lo + hi):
            raise ValueError(
                f"voxel grid bounds must be 3 finite values each [m]; got {self.bounds_min_m!r}, {self.bounds_max_m!r}"
            )
        if not all(b > a for a, b in zip(lo, hi)):
            raise ValueError(f"voxel grid bounds_max_m must exceed bounds_min_m on every axis [m]; got {lo}, {hi}")
        if len(shp) != 3 or min(shp) < 1:
            raise ValueError(f"voxel grid shape must be (nz, ny, nx), each >= 1 [voxels]; got {self.shape!r}")
        if self.frame not in ("world", "camera"):
            raise ValueError(f"voxel grid frame must be 'world' or 'camera'; got {self.frame!r}")
        object.__setattr__(self, "bounds_min_m", lo)
        object.__setattr__(self, "bounds_max_m", hi)
        object.__setattr__(self, "shape", shp)

    @classmethod
    def like(cls, grid: Any) -> VoxelGrid:
        """A :class:`VoxelGrid` from any object with ``bounds_min_m``, ``bounds_max_m``, ``shape`` (and ``frame``)."""
        return cls(
            bounds_min_m=tuple(grid.bounds_min_m),
            bounds_max_m=tuple(grid.bounds_max_m),
            shape=tuple(grid.shape),
            frame=str(getattr(grid, "frame", "world")),
        )

    @property
    def n_voxels(self) -> int:
        """Number of voxels [-]."""
        nz, ny, nx = self.shape
        return nz * ny * nx

    @property
    def voxel_size(self) -> NDArray[np.float64]:
        """Voxel edges (dx, dy, dz) [m]."""
        nz, ny, nx = self.shape
        return (np.array(self.bounds_max_m) - np.array(self.bounds_min_m)) / np.array([nx, ny, nz], float)

    def axis_centres(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Voxel-centre coordinates x (nx,), y (ny,), z (nz,) [m]."""
        nz, ny, nx = self.shape
        h = self.voxel_size
        lo = self.bounds_min_m
        return tuple(lo[a] + h[a] * (np.arange(n) + 0.5) for a, n in enumerate((nx, ny, nz)))  # type: ignore[return-value]

    def centres(self) -> NDArray[np.float64]:
        """Voxel centres, shape (nz, ny, nx, 3), [x, y, z] [m]."""
        x, y, z = self.axis_centres()
        Z, Y, X = np.meshgrid(z, y, x, indexing="ij")
        return np.stack([X, Y, Z], axis=-1)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record."""
        return {
            "bounds_min_m": list(self.bounds_min_m),
            "bounds_max_m": list(self.bounds_max_m),
            "shape_zyx": list(self.shape),
            "frame": self.frame,
            "layout": "arrays [z, y, x], voxel index (iz*ny + iy)*nx + ix",
        }


def ray_box_interval(
    origins: NDArray, directions: NDArray, lo: NDArray, hi: NDArray
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Entry and exit distances (α_min, α_max) [m] of rays o + α d (α >= 0) in the box [lo, hi] (slab method);
    α_max <= α_min where the ray misses."""
    o, d = np.asarray(origins, float), np.asarray(directions, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        a0 = (lo - o) * inv
        a1 = (hi - o) * inv
    # a direction component 0: inside the slab → (−inf, inf); outside → (inf, inf), never entered
    par = d == 0
    inside = (o >= lo) & (o <= hi)
    a0 = np.where(par, np.where(inside, -np.inf, np.inf), a0)
    a1 = np.where(par, np.inf, a1)  # outside: entry at +inf, so α_min = inf > α_max
    amin = np.maximum(np.max(np.minimum(a0, a1), axis=1), 0.0)
    amax = np.min(np.maximum(a0, a1), axis=1)
    return amin, amax


def _crossings(o: NDArray, d: NDArray, amin: NDArray, amax: NDArray, lo: float, h: float, n: int) -> NDArray:
    """α of the planes lo + k h (k = 1 … n−1) each ray crosses strictly between α_min and α_max, padded with
    α_max; shape (rays, K) with K the largest count in the chunk."""
    c0, c1 = o + amin * d, o + amax * d
    cmin, cmax = np.minimum(c0, c1), np.maximum(c0, c1)
    k0 = np.clip(np.floor((cmin - lo) / h).astype(np.int64) + 1, 1, n)
    k1 = np.clip(np.ceil((cmax - lo) / h).astype(np.int64) - 1, 0, n - 1)
    count = np.maximum(k1 - k0 + 1, 0)
    K = int(count.max()) if count.size else 0
    if K == 0:
        return np.zeros((o.size, 0))
    k = k0[:, None] + np.arange(K)[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (lo + k * h - o[:, None]) / d[:, None]
    a = np.where(np.arange(K)[None, :] < count[:, None], a, amax[:, None])
    return np.clip(a, amin[:, None], amax[:, None])


def ray_segments(
    origins: NDArray, directions: NDArray, grid: Any
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int64], NDArray[np.bool_]]:
    """The voxel segments of rays (unit ``directions``), in order from the origin (Siddon; module docstring).

    Returns
    -------
    (hit (k,), length (k, S) [m], voxel (k, S), keep (k, S))  the indices of the k rays that meet the box, each
    one's S padded segments (sorted along the ray), their voxel indices and which segments are real (length > 0).
    """
    g = VoxelGrid.like(grid)
    nz, ny, nx = g.shape
    lo, hi, h = np.array(g.bounds_min_m), np.array(g.bounds_max_m), g.voxel_size
    counts = (nx, ny, nz)
    amin, amax = ray_box_interval(origins, directions, lo, hi)
    hit = np.nonzero(amax > amin)[0]
    o, d, amin, amax = origins[hit], directions[hit], amin[hit], amax[hit]
    parts = [amin[:, None]]
    parts += [_crossings(o[:, a], d[:, a], amin, amax, lo[a], h[a], counts[a]) for a in range(3)]
    parts.append(amax[:, None])
    alpha = np.sort(np.concatenate(parts, axis=1), axis=1)
    seg = np.diff(alpha, axis=1)
    mid = 0.5 * (alpha[:, 1:] + alpha[:, :-1])
    idx = [
        np.clip(np.floor((o[:, a : a + 1] + mid * d[:, a : a + 1] - lo[a]) / h[a]).astype(np.int64), 0, counts[a] - 1)
        for a in range(3)
    ]
    voxel = (idx[2] * ny + idx[1]) * nx + idx[0]
    keep = seg > 1e-12 * float(h.min())
    return hit, seg, voxel, keep


def _check_rays(origins: Any, directions: Any, weights: Any, rows: Any, n_rows: int | None) -> tuple:
    O = np.atleast_2d(np.asarray(origins, float))
    D = np.atleast_2d(np.asarray(directions, float))
    if O.shape != D.shape or O.ndim != 2 or O.shape[1] != 3:
        raise ValueError(f"origins and directions must both have shape (n, 3); got {O.shape} and {D.shape}")
    norm = np.linalg.norm(D, axis=1)
    if not np.all(norm > 0) or not np.all(np.isfinite(O)):
        raise ValueError("ray directions must be non-zero and origins finite")
    n = len(O)
    w = np.ones(n) if weights is None else np.broadcast_to(np.asarray(weights, float), (n,))
    r = np.arange(n) if rows is None else np.asarray(rows, np.int64)
    if r.shape != (n,):
        raise ValueError(f"rows must have shape ({n},); got {r.shape}")
    m = (int(r.max()) + 1 if n else 0) if n_rows is None else int(n_rows)
    return O, D / norm[:, None], w, r, m


def siddon_matrix(
    origins: Any,
    directions: Any,
    grid: Any,
    *,
    weights: Any = None,
    rows: Any = None,
    n_rows: int | None = None,
    kappa: Any = None,
    chunk: int = 65536,
) -> sp.csr_matrix:
    """Sparse matrix of exact path lengths of rays in the voxels of ``grid`` (Siddon 1985; module docstring).

    Parameters
    ----------
    origins, directions : ndarray (n, 3)  Ray origins [m] and directions (normalised here) in the grid's frame.
    grid : VoxelGrid (or any object with bounds_min_m, bounds_max_m, shape)
    weights : ndarray (n,) or None        Factor on each ray's lengths [-] (default 1).
    rows : ndarray (n,) of int or None    Row of each ray (several rays may share a row: their weighted lengths
                                          add up); default one row per ray.
    n_rows : int or None                  Rows of the matrix; default max(rows) + 1.
    kappa : ndarray (n_voxels,) or None   Absorption coefficient per voxel [m⁻¹]: each segment of length ℓ then
                                          counts (1 − e^(−κℓ))/κ · e^(−τ_before) [m], τ_before the optical depth
                                          between it and the origin (the exact escape of piecewise-constant κ).
    chunk : int                           Rays per vectorised batch (memory ~ chunk × crossings × 8 bytes).

    Returns
    -------
    scipy.sparse.csr_matrix of shape (n_rows, n_voxels)  Σ weight × path length [m] (× the weights' unit).
    """
    return siddon_matrices(
        origins, directions, grid, weights=weights, rows=rows, n_rows=n_rows, kappas=(kappa,), chunk=chunk
    )[0]


def siddon_matrices(
    origins: Any,
    directions: Any,
    grid: Any,
    *,
    weights: Any = None,
    rows: Any = None,
    n_rows: int | None = None,
    kappas: Any = (None,),
    chunk: int = 65536,
) -> list[sp.csr_matrix]:
    """:func:`siddon_matrix` for several absorption fields at once (``kappas``: a sequence of None or
    (n_voxels,) [m⁻¹], e.g. None and one κ per band): the rays are traced once; one matrix per entry."""
    g = VoxelGrid.like(grid)
    O, D, w, r, m = _check_rays(origins, directions, weights, rows, n_rows)
    kaps = []
    for kappa in kappas:
        if kappa is None:
            kaps.append(None)
            continue
        kap = np.asarray(kappa, float).ravel()
        if kap.size != g.n_voxels or not np.all(kap >= 0):
            raise ValueError(f"kappa must hold one value >= 0 m^-1 per voxel ({g.n_voxels}); got {kap.size} values")
        kaps.append(kap)
    out_r, out_c = [], []
    out_v: list[list[NDArray]] = [[] for _ in kaps]
    for s in range(0, len(O), chunk):
        hit, seg, voxel, keep = ray_segments(O[s : s + chunk], D[s : s + chunk], g)
        if not hit.size:
            continue
        ridx = np.broadcast_to(hit[:, None], seg.shape)[keep] + s
        out_c.append(voxel[keep])
        out_r.append(r[ridx])
        for vals, kap in zip(out_v, kaps):
            val = seg
            if kap is not None:
                kl = np.where(keep, kap[voxel] * seg, 0.0)
                before = np.cumsum(kl, axis=1) - kl
                safe = np.where(kl > 1e-9, kap[voxel], 1.0)
                val = np.where(kl > 1e-9, -np.expm1(-kl) / safe, seg * (1.0 - 0.5 * kl)) * np.exp(-before)
            vals.append(val[keep] * w[ridx])
    if not out_r:
        return [sp.csr_matrix((m, g.n_voxels)) for _ in kaps]
    rr, cc = np.concatenate(out_r), np.concatenate(out_c)
    mats = []
    for vals in out_v:
        A = sp.coo_matrix((np.concatenate(vals), (rr, cc)), shape=(m, g.n_voxels)).tocsr()
        A.sum_duplicates()
        mats.append(A)
    return mats
