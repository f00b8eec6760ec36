"""Flame tomography from a focused plenoptic camera: the recon grid and the ray–voxel system matrix.

The calibration paper (Sun et al. 2016, eqs. 21–23) traces every pixel's corresponding (principal) ray with
the calibrated camera and writes the pixel's band radiance as the line integral of the band emission along it,
absorption neglected (eq. 23):  I_ccd = A I_b, with A[i, j] the length [m] of ray i inside voxel j, I_b the
band emission [W m⁻³ sr⁻¹] of each voxel and I_ccd the band radiance [W m⁻² sr⁻¹] of each pixel.

* :class:`ReconGrid`: a box of voxels the user chooses (never the simulator's grid), arrays [z, y, x].
* :func:`ray_voxel_matrix`: exact path lengths of straight rays through the grid (Siddon 1985, in the
  parametric form of Amanatides & Woo 1987), vectorised over chunks of rays — no Python loop over rays.
* :func:`plenoptic_system_matrix`: the rows of a calibrated plenoptic camera's pixels; principal rays (the
  paper) or several rays per pixel across its microlens's aperture.

The solvers are in :mod:`pyrosynth.recon.tomography_solvers` and the voxel temperatures in
:mod:`pyrosynth.recon.tomography_temperature`; both are re-exported here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from pyrosynth.recon._checks import finite_array, positive_scalar
from pyrosynth.recon.plenoptic_camera import CalibratedPlenopticCamera
from pyrosynth.recon.tomography_solvers import SOLVERS, SolverInfo, solve
from pyrosynth.recon.tomography_temperature import (
    DEFAULT_EMISSION_FRACTION,
    valid_voxels,
    voxel_temperature_planck,
    voxel_temperature_ratio,
)

__all__ = [
    "ReconGrid",
    "ray_voxel_matrix",
    "pixel_rays",
    "pixel_bins",
    "average_by_row",
    "plenoptic_system_matrix",
    "nnz_upper_bound",
    "SOLVERS",
    "SolverInfo",
    "solve",
    "DEFAULT_EMISSION_FRACTION",
    "valid_voxels",
    "voxel_temperature_planck",
    "voxel_temperature_ratio",
]

#: Rays traced at once by :func:`ray_voxel_matrix` (bounds the temporary arrays to ~100 MB per chunk).
RAY_CHUNK = 65536


@dataclass(frozen=True, slots=True, kw_only=True)
class ReconGrid:
    """A box of voxels; arrays on it are [z, y, x] in C order, voxel index = (iz·ny + iy)·nx + ix.

    Parameters
    ----------
    bounds_min_m : (3,)  Lower corner [x, y, z] [m].
    bounds_max_m : (3,)  Upper corner [x, y, z] [m], each > the lower one.
    shape : (nz, ny, nx) Voxels per axis, integers >= 1.
    frame : str          ``"camera"`` (OpenCV's camera frame, origin at the main lens) or ``"world"``.
    """

    bounds_min_m: tuple[float, float, float]
    bounds_max_m: tuple[float, float, float]
    shape: tuple[int, int, int]
    frame: str = "camera"

    def __post_init__(self) -> None:
        lo = finite_array(self.bounds_min_m, "grid bounds_min_m", "m").reshape(-1)
        hi = finite_array(self.bounds_max_m, "grid bounds_max_m", "m").reshape(-1)
        if lo.shape != (3,) or hi.shape != (3,):
            raise ValueError(f"grid bounds must be [x, y, z] [m]; got {lo.tolist()} and {hi.tolist()}")
        if not np.all(hi > lo):
            raise ValueError(f"grid bounds_max_m {hi.tolist()} must exceed bounds_min_m {lo.tolist()} [m] per axis")
        shp = tuple(self.shape)
        if len(shp) != 3 or not all(
            isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 1 for n in shp
        ):
            raise ValueError(f"grid shape must be (nz, ny, nx), integers >= 1; got {self.shape!r}")
        if self.frame not in ("camera", "world"):
            raise ValueError(f"grid frame must be 'camera' or 'world'; got {self.frame!r}")
        object.__setattr__(self, "bounds_min_m", tuple(float(v) for v in lo))
        object.__setattr__(self, "bounds_max_m", tuple(float(v) for v in hi))
        object.__setattr__(self, "shape", tuple(int(n) for n in shp))

    @property
    def n_voxels(self) -> int:
        """nz·ny·nx [-]."""
        nz, ny, nx = self.shape
        return nz * ny * nx

    @property
    def counts_xyz(self) -> NDArray[np.int64]:
        """(nx, ny, nz) [-]."""
        return np.array(self.shape[::-1], np.int64)

    @property
    def voxel_size_m(self) -> NDArray[np.float64]:
        """Voxel edge lengths [x, y, z] [m]."""
        return (np.array(self.bounds_max_m) - np.array(self.bounds_min_m)) / self.counts_xyz

    def centres(self) -> NDArray[np.float64]:
        """Voxel centres, shape (nz, ny, nx, 3), each [x, y, z] [m]."""
        lo, h = np.array(self.bounds_min_m), self.voxel_size_m
        nz, ny, nx = self.shape
        z, y, x = np.meshgrid(
            lo[2] + (np.arange(nz) + 0.5) * h[2],
            lo[1] + (np.arange(ny) + 0.5) * h[1],
            lo[0] + (np.arange(nx) + 0.5) * h[0],
            indexing="ij",
        )
        return np.stack([x, y, z], axis=-1)

    def to_dict(self) -> dict[str, Any]:
        return {
            "bounds_min_m": list(self.bounds_min_m),
            "bounds_max_m": list(self.bounds_max_m),
            "shape": list(self.shape),
            "frame": self.frame,
        }


def _rays(origins: ArrayLike, directions: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    o = finite_array(origins, "ray origins", "m")
    d = finite_array(directions, "ray directions", "-")
    if o.ndim != 2 or o.shape[1] != 3 or d.shape != o.shape:
        raise ValueError(f"ray origins and directions must both have shape (n, 3); got {o.shape} and {d.shape}")
    norm = np.linalg.norm(d, axis=1)
    if np.any(np.abs(norm - 1.0) > 1e-6):
        raise ValueError(f"ray directions must be unit vectors; got norms in [{norm.min()!r}, {norm.max()!r}]")
    return o, d / norm[:, None]


def _trace_chunk(
    o: NDArray[np.float64], d: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64], n: NDArray
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """(ray, voxel, length [m]) of every segment of rays o + t d inside the grid (one chunk)."""
    h = (hi - lo) / n
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d  # ±inf for an axis-parallel ray: its slab is all or nothing (handled below)
        t0, t1 = (lo - o) * inv, (hi - o) * inv
    par = d == 0.0
    inside = (o >= lo) & (o <= hi)
    t0 = np.where(par, np.where(inside, -np.inf, np.inf), t0)  # outside its slab: entry at +inf, a miss
    t1 = np.where(par, np.inf, t1)
    t_in = np.maximum(np.max(np.minimum(t0, t1), axis=1), 0.0)  # rays start at their origin (t >= 0)
    t_out = np.min(np.maximum(t0, t1), axis=1)
    hit = t_out > t_in
    if not np.any(hit):
        e = np.zeros(0, np.int64)
        return e, e, np.zeros(0)
    rid = np.flatnonzero(hit)
    o, d, inv, t_in, t_out = o[hit], d[hit], inv[hit], t_in[hit], t_out[hit]
    # the plane crossings of each axis strictly between entry and exit: planes lo + k h, k in [k_a, k_b]
    ts = [t_in[:, None], t_out[:, None]]
    for a in range(3):
        moving = d[:, a] != 0.0
        p_in, p_out = o[:, a] + t_in * d[:, a], o[:, a] + t_out * d[:, a]
        k_a = np.ceil((np.minimum(p_in, p_out) - lo[a]) / h[a]).astype(np.int64)
        k_b = np.floor((np.maximum(p_in, p_out) - lo[a]) / h[a]).astype(np.int64)
        k_a, k_b = np.clip(k_a, 0, n[a]), np.clip(k_b, 0, n[a])
        count = np.where(moving, k_b - k_a + 1, 0)
        m = int(count.max(initial=0))
        if m <= 0:
            continue
        k = k_a[:, None] + np.minimum(np.arange(m)[None, :], np.maximum(count - 1, 0)[:, None])
        with np.errstate(invalid="ignore"):
            t = (lo[a] + k * h[a] - o[:, a : a + 1]) * inv[:, a : a + 1]
        t = np.where(moving[:, None], t, t_in[:, None])  # padding repeats a crossing: a zero-length segment
        ts.append(np.clip(t, t_in[:, None], t_out[:, None]))
    t = np.sort(np.concatenate(ts, axis=1), axis=1)
    seg = np.diff(t, axis=1)
    mid = t[:, :-1] + 0.5 * seg
    keep = seg > 1e-12 * max(float(np.max(hi - lo)), 1e-30)  # drop the repeated crossings (< 1e-12 of the box)
    # voxel of each piece's midpoint, axis by axis on the (rays, pieces) arrays (contiguous: fast)
    vox = np.zeros(seg.shape, np.int64)
    for a in (2, 1, 0):
        ia = np.floor((o[:, a : a + 1] - lo[a] + mid * d[:, a : a + 1]) / h[a]).astype(np.int64)
        np.clip(ia, 0, n[a] - 1, out=ia)  # a midpoint lies inside its voxel; the clip only absorbs round-off
        vox *= n[a]
        vox += ia
    r_idx = np.broadcast_to(np.arange(len(rid))[:, None], seg.shape)[keep]
    return rid[r_idx], vox[keep], seg[keep]


def ray_voxel_matrix(
    origins: ArrayLike,
    directions: ArrayLike,
    grid: ReconGrid,
    *,
    weights: ArrayLike | None = None,
    rows: ArrayLike | None = None,
    n_rows: int | None = None,
    dtype: Any = np.float32,
) -> sp.csr_matrix:
    """Exact path length of each ray inside each voxel (Siddon 1985 / Amanatides & Woo 1987), as CSR.

    Each ray o + t d, t >= 0, is cut at every voxel boundary plane it crosses inside the grid; the pieces'
    lengths and the voxels holding their midpoints are the entries.  Vectorised over chunks of
    :data:`RAY_CHUNK` rays (each axis's crossings padded to the chunk's longest, then one sort per ray).

    Parameters
    ----------
    origins : (n, 3)      Ray origins [x, y, z] [m] in the grid's frame.
    directions : (n, 3)   Unit directions [-].
    grid : ReconGrid
    weights : (n,) or None  Factor on each ray's entries [-] (e.g. 1/rays-per-pixel to average rays).
    rows : (n,) int or None Output row of each ray (several rays summed into one row); default row i = ray i.
    n_rows : int or None    Number of rows when ``rows`` is given (default max(rows) + 1).
    dtype : numpy dtype     Value type (float32 default: path lengths to 6e-8 relative, half the memory).

    Returns
    -------
    csr_matrix of shape (n_rows, grid.n_voxels)  Path lengths [m] (× weights); int32 indices when they fit.
    Rays that miss the grid give empty rows.
    """
    if not isinstance(grid, ReconGrid):
        raise TypeError(f"grid must be a ReconGrid; got {type(grid).__name__}")
    o, d = _rays(origins, directions)
    n_rays = len(o)
    w = None if weights is None else finite_array(weights, "ray weights", "-").reshape(-1)
    if w is not None and w.shape != (n_rays,):
        raise ValueError(f"weights must have one entry per ray ({n_rays}); got shape {w.shape}")
    if rows is None:
        r_of = np.arange(n_rays, dtype=np.int64)
        n_out = n_rays
    else:
        r_of = np.asarray(rows).reshape(-1)
        if r_of.shape != (n_rays,) or not np.issubdtype(r_of.dtype, np.integer) or (n_rays and r_of.min() < 0):
            raise ValueError(f"rows must be {n_rays} integers >= 0 (one output row per ray); got shape {r_of.shape}")
        r_of = r_of.astype(np.int64)
        n_out = int(r_of.max(initial=-1)) + 1 if n_rows is None else int(n_rows)
        if n_rays and r_of.max() >= n_out:
            raise ValueError(f"rows must be < n_rows = {n_out}; got max {int(r_of.max())}")
    lo, hi, n = np.array(grid.bounds_min_m), np.array(grid.bounds_max_m), grid.counts_xyz
    parts_r, parts_c, parts_v = [], [], []
    for s in range(0, n_rays, RAY_CHUNK):
        ri, vox, seg = _trace_chunk(o[s : s + RAY_CHUNK], d[s : s + RAY_CHUNK], lo, hi, n)
        ri += s
        if w is not None:
            seg = seg * w[ri]
        parts_r.append(r_of[ri])
        parts_c.append(vox)
        parts_v.append(seg.astype(dtype))
    idx = np.int32 if max(n_out, grid.n_voxels) < 2**31 - 1 else np.int64
    r = np.concatenate(parts_r).astype(idx) if parts_r else np.zeros(0, idx)
    c = np.concatenate(parts_c).astype(idx) if parts_c else np.zeros(0, idx)
    v = np.concatenate(parts_v) if parts_v else np.zeros(0, dtype)
    if rows is None or n_rays < 2 or np.all(np.diff(r_of) > 0):  # one ray per row, rows in order: CSR directly
        indptr = np.zeros(n_out + 1, idx)
        np.cumsum(np.bincount(r, minlength=n_out), out=indptr[1:])
        A = sp.csr_matrix((v, c, indptr), shape=(n_out, grid.n_voxels))
    else:
        A = sp.coo_matrix((v, (r, c)), shape=(n_out, grid.n_voxels)).tocsr()  # sums the rays of one row
    A.sort_indices()
    return A


def nnz_upper_bound(origins: ArrayLike, directions: ArrayLike, grid: ReconGrid) -> tuple[int, int]:
    """(rays that cross the grid, an upper bound of their non-zeros in :func:`ray_voxel_matrix`) [-], cheaply, before
    building: a chord spanning Δ_a along axis a crosses at most Δ_a/h_a + 1 planes of that axis, so it has at most
    1 + Σ_a (Δ_a/h_a + 1) pieces.  The matrix then needs ~12 B per non-zero while it is built."""
    o, d = _rays(origins, directions)
    lo, hi = np.array(grid.bounds_min_m), np.array(grid.bounds_max_m)
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (lo - o) / d, (hi - o) / d
    par = d == 0.0
    inside = (o >= lo) & (o <= hi)
    t0 = np.where(par, np.where(inside, -np.inf, np.inf), t0)
    t1 = np.where(par, np.inf, t1)
    t_in = np.maximum(np.max(np.minimum(t0, t1), axis=1), 0.0)
    t_out = np.min(np.maximum(t0, t1), axis=1)
    hit = t_out > t_in
    span = np.abs(d[hit]) * (t_out - t_in)[hit, None] / grid.voxel_size_m
    return int(hit.sum()), int(np.sum(1 + np.sum(np.floor(span) + 1, axis=1)))


def _disc_samples(n: int) -> NDArray[np.float64]:
    """n points (n, 2) on the unit disc, equal area each (Vogel's sunflower spiral; deterministic) [-]."""
    k = np.arange(n) + 0.5
    r = np.sqrt(k / n)
    phi = k * np.pi * (3.0 - np.sqrt(5.0))
    return np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)


def pixel_rays(
    camera: CalibratedPlenopticCamera,
    pixels_uv: ArrayLike,
    *,
    rays_per_pixel: int = 1,
    microlens_focal_lengths_m: tuple[float, ...] | None = None,
    frame: str = "camera",
) -> dict[str, NDArray]:
    """Rays of pixels (u, v) through the calibrated camera (eqs. 21–22, thin lenses).

    ``rays_per_pixel = 1``: the principal ray (pixel centre → its lens centre, refracted by the main lens), the
    same rays as :meth:`CalibratedPlenopticCamera.principal_rays`; it is kept where the pixel lies inside its
    lens's micro-image.  ``rays_per_pixel = n > 1``: from the pixel centre through n equal-area points of its
    microlens's aperture (a disc of the lens pitch's diameter), refracted by that thin microlens (focal length of
    its type, ``microlens_focal_lengths_m``: the data sheet's) and by the main lens; rays outside the main lens's
    stop (radius = micro-image radius · dx · L / l_m, the stop the micro-images show) are dropped.

    Returns
    -------
    dict  ``origin`` (k, 3) on the main-lens plane [m], ``direction`` (k, 3) unit, towards the scene, ``pixel``
          (k,) int: the row of ``pixels_uv`` each ray belongs to; in the camera frame, or the world frame of the
          camera's pose with ``frame="world"``.
    """
    uv = finite_array(pixels_uv, "pixels_uv", "px").reshape(-1, 2)
    n = int(rays_per_pixel)
    if n < 1:
        raise ValueError(f"rays_per_pixel must be an integer >= 1; got {rays_per_pixel!r}")
    if frame not in ("camera", "world"):
        raise ValueError(f"frame must be 'camera' or 'world'; got {frame!r}")
    intr, mla = camera.intrinsics, camera.mla
    dist, k = mla.nearest(uv)
    M = intr.lens_centres_px(mla.micro_image_centres_px[k])
    dx, pp = intr.pixel_pitch, intr.pp
    xs, ms = -(uv - pp) * dx, -(M - pp) * dx  # sensor +u runs along −x, +v along −y (plenoptic_camera)
    if n == 1:
        keep = dist <= mla.micro_image_radius_px
        pix = np.flatnonzero(keep)
        q, slope = ms[keep], (ms[keep] - xs[keep]) / intr.l_m
    else:
        if microlens_focal_lengths_m is None:
            raise ValueError("rays_per_pixel > 1 needs microlens_focal_lengths_m (the data sheet's f_MLA) [m]")
        f_ml = np.array([positive_scalar(f, "microlens_focal_lengths_m", "m") for f in microlens_focal_lengths_m])
        types = np.zeros(len(mla), np.int64) if mla.lens_type is None else mla.lens_type
        if types.max() >= len(f_ml):
            raise ValueError(
                f"microlens_focal_lengths_m has {len(f_ml)} entries; the array has lens types up to {types.max()}"
            )
        radius = 0.5 * mla.pitch_px * dx / (1.0 + intr.epsilon)  # a microlens's half pitch on the MLA plane [m]
        pix = np.repeat(np.arange(len(uv)), n)
        q = ms[pix] + radius * np.tile(_disc_samples(n), (len(uv), 1))
        slope = (q - xs[pix]) / intr.l_m - (q - ms[pix]) / f_ml[types[k[pix]]][:, None]
    h = q + intr.L * slope  # on the main-lens plane [m]
    if n > 1:
        stop = mla.micro_image_radius_px * dx * intr.L / intr.l_m
        inside = np.hypot(h[:, 0], h[:, 1]) <= stop
        pix, h, slope = pix[inside], h[inside], slope[inside]
    d = np.concatenate([slope - h / intr.f, np.ones((len(h), 1))], axis=1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    origin = np.concatenate([h, np.zeros((len(h), 1))], axis=1)
    if frame == "world":
        R, t = np.asarray(camera.rotation, float), np.asarray(camera.translation, float)  # x_cam = R X + t
        origin, d = (origin - t) @ R, d @ R
    return {"origin": origin, "direction": d, "pixel": pix}


def pixel_bins(pixels_uv: ArrayLike, binning: int) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Group pixels into bins of binning × binning pixels of the sensor (u // b, v // b).

    Returns
    -------
    (row_of_pixel (m,) int, row_pixels (n_rows, 2) [px])  each pixel's bin (rows in order of (v // b, u // b))
    and the mean (u, v) of each bin's pixels.
    """
    uv = np.asarray(pixels_uv, float).reshape(-1, 2)
    b = int(binning)
    if b < 1:
        raise ValueError(f"binning must be an integer >= 1 [px]; got {binning!r}")
    key = np.floor(uv[:, 1] / b).astype(np.int64) * (2**31) + np.floor(uv[:, 0] / b).astype(np.int64)
    _, row, count = np.unique(key, return_inverse=True, return_counts=True)
    row = row.reshape(-1)
    centre = np.stack([np.bincount(row, uv[:, i]) for i in (0, 1)], axis=1) / count[:, None]
    return row.astype(np.int64), centre


def _pixels(camera: CalibratedPlenopticCamera, pixels: ArrayLike | None) -> NDArray[np.float64]:
    cols, nrows = camera.resolution
    if pixels is None:
        v, u = np.mgrid[0:nrows, 0:cols]
        return np.stack([u.ravel(), v.ravel()], axis=1).astype(float)
    p = np.asarray(pixels)
    if p.dtype == bool:
        if p.shape != (nrows, cols):
            raise ValueError(f"pixel mask must have the sensor's shape (rows, cols) = ({nrows}, {cols}); got {p.shape}")
        v, u = np.nonzero(p)
        return np.stack([u, v], axis=1).astype(float)
    uv = finite_array(p, "pixels", "px").reshape(-1, 2)
    if uv.size and (np.any(uv.min(axis=0) < -0.5) or np.any(uv.max(axis=0) > np.array([cols, nrows]) - 0.5)):
        raise ValueError(f"pixels must lie on the {cols} x {nrows} px sensor; got u, v in {uv.min(0)}..{uv.max(0)}")
    return uv


def plenoptic_system_matrix(
    camera: CalibratedPlenopticCamera,
    grid: ReconGrid,
    *,
    pixels: ArrayLike | None = None,
    rays_per_pixel: int = 1,
    binning: int = 1,
    microlens_focal_lengths_m: tuple[float, ...] | None = None,
    drop_empty: bool = True,
    dtype: Any = np.float32,
    return_pixel_rows: bool = False,
) -> Any:
    """The system matrix A of eq. 23 for a calibrated plenoptic camera: A @ emission = band radiance.

    Parameters
    ----------
    camera : CalibratedPlenopticCamera   recon's calibrated (or data-sheet) camera, never the true one.
    grid : ReconGrid                     The user's grid; ``frame="world"`` uses the camera's pose.
    pixels : (m, 2) [u, v] [px], or bool mask (rows, cols), or None (every pixel)
        The pixels to build rows for — e.g. one CFA colour's sites of a raw Bayer frame, or every s-th pixel of
        each micro-image (subsampling).  Pixels outside their micro-image are left out (rays_per_pixel = 1).
    rays_per_pixel : int   1: principal rays (the paper); n > 1: n rays across the microlens aperture, averaged
                           over those that pass the main-lens stop (:func:`pixel_rays`).
    binning : int          Rows are bins of binning × binning sensor pixels (:func:`pixel_bins`), the mean of
                           their pixels' rows — average the measurements the same way.
    microlens_focal_lengths_m : tuple  Per lens type [m]; needed when rays_per_pixel > 1.
    drop_empty : bool      Leave out rows whose rays all miss the grid (only rays that hit it are kept).
    dtype : numpy dtype    Value type (float32 default).
    return_pixel_rows : bool  Also return ``pixel_row`` (m,) int: the row of each given pixel (-1: not used —
                           outside its micro-image or its row empty); :func:`average_by_row` uses it.

    Returns
    -------
    (A, row_pixels[, pixel_row])  A: csr_matrix (n_rows, grid.n_voxels) [m]; row_pixels: (n_rows, 2) [u, v] [px] of each
    row (the pixel, or the mean of the bin's pixels).  Multiply by band emission [W m⁻³ sr⁻¹] to get band
    radiance [W m⁻² sr⁻¹].
    """
    if not isinstance(camera, CalibratedPlenopticCamera):
        raise TypeError(f"camera must be a CalibratedPlenopticCamera; got {type(camera).__name__}")
    uv = _pixels(camera, pixels)
    rays = pixel_rays(
        camera,
        uv,
        rays_per_pixel=rays_per_pixel,
        microlens_focal_lengths_m=microlens_focal_lengths_m,
        frame=grid.frame,
    )
    pix = rays["pixel"]
    rays_of_pixel = np.bincount(pix, minlength=len(uv))
    used = np.flatnonzero(rays_of_pixel > 0)
    row_of_used, row_pixels = pixel_bins(uv[used], binning)
    pixel_row = np.full(len(uv), -1, np.int64)
    pixel_row[used] = row_of_used
    # each row is the mean over its pixels of the mean over each pixel's surviving rays
    pixels_of_row = np.bincount(row_of_used, minlength=len(row_pixels))
    ray_row = pixel_row[pix]
    w = 1.0 / (rays_of_pixel[pix] * pixels_of_row[ray_row])
    A = ray_voxel_matrix(
        rays["origin"], rays["direction"], grid, weights=w, rows=ray_row, n_rows=len(row_pixels), dtype=dtype
    )
    if drop_empty:
        keep = np.diff(A.indptr) > 0
        new = np.where(keep, np.cumsum(keep) - 1, -1)
        A, row_pixels = A[np.flatnonzero(keep)].tocsr(), row_pixels[keep]
        pixel_row = np.where(pixel_row >= 0, new[np.maximum(pixel_row, 0)], -1)
    if return_pixel_rows:
        return A, row_pixels, pixel_row
    return A, row_pixels


def average_by_row(values: ArrayLike, pixel_row: ArrayLike, n_rows: int) -> NDArray[np.float64]:
    """Measurements (m,) of the pixels, averaged per matrix row (n_rows,): the right-hand side that matches
    :func:`plenoptic_system_matrix`'s rows (``pixel_row`` from ``return_pixel_rows=True``; -1 = unused pixel)."""
    y = np.asarray(values, float).reshape(-1)
    r = np.asarray(pixel_row).reshape(-1)
    if y.shape != r.shape:
        raise ValueError(f"values ({y.shape}) and pixel_row ({r.shape}) must have one entry per pixel")
    ok = r >= 0
    count = np.bincount(r[ok], minlength=n_rows)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.bincount(r[ok], y[ok], minlength=n_rows) / count
