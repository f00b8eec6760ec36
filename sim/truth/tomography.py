"""Ground truth for flame tomography: the true system matrix of a plenoptic camera and the true emission on a grid.

**System matrix** (:func:`plenoptic_system_matrix_true`).  A pixel value of the ``plenoptic`` sensor
(:data:`pyrosynth.sim.plenoptic.optics.PIXEL_VALUE_DEFINITION`) is its mean irradiance over the pixel area divided by
π sin²θ_m.  For an optically thin emitter j [W m⁻³ sr⁻¹] that is

    V = (1/A_pix) ∫_pix dx ∫_lenses dq  τ cos⁴θ(x, q) / (l_m² π sin²θ_m) ∫_ray(x, q) j ds,

the ray from the sensor point x through the point q of a microlens aperture, refracted there and by the thin
main lens, passing the stop (calibration paper eqs. 21–22, the sensor plugin's model).  Discretising x on
``pixel_samples``² stratified points of the pixel and q on ``lens_samples``² equal-area stratified points of every
microlens disk that can light x (the neighbours too: crosstalk where the stop allows it), each ray carries the
weight τ cos⁴θ/(l_m² π sin²θ_m) · (π a²/n_q)/n_x and its exact path length in each voxel (Siddon,
:mod:`pyrosynth.sim.truth.siddon`); row i of A holds Σ weight × length, so that A @ j = V [W m⁻² sr⁻¹] (eq. 23,
absorption neglected).  A @ 1 over a medium filling the view is the white image times the chord, and Σ weight is
the white image itself (:func:`cone_rays` returns it).

**Self-absorption** (``kappa``): with κ per voxel, each segment of length ℓ behind an
optical depth τ_before contributes (1 − e^(−κℓ))/κ · e^(−τ_before) instead of ℓ: the exact emission–absorption
solution for piecewise-constant κ and j.  The difference to A is what eq. 23's neglect of absorption costs.

**Emission truth** (:func:`emission_truth`): j_b = Σᵢ W_bi κ_λᵢ B_λᵢ(T) [W m⁻³ sr⁻¹] for each band b (the band
quadrature the renderer integrates with), κ and T trilinear from the scene's field exactly as the renderer samples
them, averaged over ``supersample``³ points inside each recon voxel; the voxel temperature is the emission-weighted
mean Σ j_b T / Σ j_b (per band, and their mean over ``temperature_bands``), κ_b the effective band absorption
coefficient Σ j_b / Σ Σᵢ W_bi B_λᵢ(T) [m⁻¹] (what eq. 24 needs: j_b = κ_b B_b(T) in a uniform voxel).

Files (:func:`write_system_matrix`, :func:`write_emission_truth`): docs/ground-truth.md, "Tomography".
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pyrosynth.scenes.atomic_write import atomic_path
from pyrosynth.sim.physics.radiometry import planck_radiance
from pyrosynth.sim.plenoptic.geometry import Lattice, candidate_offsets, inside_main_aperture, sensor_xy
from pyrosynth.sim.truth.siddon import VoxelGrid, siddon_matrices

__all__ = [
    "TomographyTruthSpec",
    "write_tomography_truth",
    "VoxelGrid",
    "cone_rays",
    "plenoptic_system_matrix_true",
    "emission_truth",
    "write_system_matrix",
    "read_system_matrix",
    "write_emission_truth",
    "pixels_of",
]


def _square_to_disk(u: NDArray, v: NDArray) -> tuple[NDArray, NDArray]:
    """Shirley–Chiu concentric map of [0, 1]² onto the unit disk (area-preserving)."""
    a, b = 2 * u - 1, 2 * v - 1
    r = np.where(np.abs(a) > np.abs(b), a, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.where(
            np.abs(a) > np.abs(b),
            (np.pi / 4) * (b / np.where(a == 0, 1, a)),
            np.pi / 2 - (np.pi / 4) * (a / np.where(b == 0, 1, b)),
        )
    phi = np.where((a == 0) & (b == 0), 0.0, phi)
    return r * np.cos(phi), r * np.sin(phi)


def pixels_of(selection: Any, resolution: tuple[int, int]) -> NDArray[np.int64]:
    """Pixels (m, 2) [u, v] from a (rows, cols) boolean mask or an (m, 2) integer array [px]."""
    a = np.asarray(selection)
    cols, rows = resolution
    if a.dtype == bool:
        if a.shape != (rows, cols):
            raise ValueError(f"pixel mask must have shape (rows, cols) = ({rows}, {cols}); got {a.shape}")
        v, u = np.nonzero(a)
        return np.stack([u, v], axis=1).astype(np.int64)
    a = np.atleast_2d(a).astype(np.int64)
    if a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f"pixels must have shape (m, 2) [u, v] px; got {a.shape}")
    if a.size and (a[:, 0].min() < 0 or a[:, 0].max() >= cols or a[:, 1].min() < 0 or a[:, 1].max() >= rows):
        raise ValueError(f"pixels must lie on the {cols} x {rows} px sensor")
    return a


def cone_rays(optics: Any, pixels: NDArray, *, pixel_samples: int = 2, lens_samples: int = 3) -> dict[str, NDArray]:
    """Every ray of the pixels' cones that reaches the scene, in the camera frame (module docstring).

    Parameters
    ----------
    optics : PlenopticOptics
    pixels : ndarray (m, 2) of int       Pixels [u, v] [px].
    pixel_samples : int                  Stratified points per pixel edge (n_x = pixel_samples²).
    lens_samples : int                   Stratified points per microlens-disk edge (n_q = lens_samples²).

    Returns
    -------
    dict  ``origin`` (n, 3) on the main-lens plane [m], ``direction`` (n, 3) unit, ``weight`` (n,) [-] (Σ per pixel
          = its white-image value), ``row`` (n,) index into ``pixels``, ``white`` (m,) [-].
    """
    o = optics
    px = np.asarray(pixels, float).reshape(-1, 2)
    ps, ls = int(pixel_samples), int(lens_samples)
    if ps < 1 or ls < 1:
        raise ValueError(f"pixel_samples and lens_samples must be >= 1; got {pixel_samples!r}, {lens_samples!r}")
    lat = Lattice.of(o)
    g = 1.0 + o.L / o.l_m
    s = o.L / (o.L + o.l_m)
    a = o.d / 2
    offs = np.array(candidate_offsets(o), np.int64)  # (n_off, 2)
    t = (np.arange(ps) + 0.5) / ps - 0.5
    du, dv = (c.ravel() for c in np.meshgrid(t, t))
    su = (px[:, 0:1] + du[None, :]).ravel()
    sv = (px[:, 1:2] + dv[None, :]).ravel()
    srow = np.repeat(np.arange(len(px)), ps * ps)
    X, Y = sensor_xy(o, su, sv)
    fi, fj = lat.coords(X * s, Y * s)
    i0, j0 = np.rint(fi).astype(np.int64), np.rint(fj).astype(np.int64)
    # candidates: every (sample, offset); keep those whose lens disk meets the stop's circumscribed disk
    I = i0[:, None] + offs[None, :, 0]
    J = j0[:, None] + offs[None, :, 1]
    Mx, My = lat.centre(I, J)
    ftype = lat.lens_type(I, J, o.n_types)
    f = np.asarray(o.f_MLA, float)[ftype]
    k = 1.0 - o.L * (1.0 / f - 1.0 / o.l_m)
    kk = np.where(np.abs(k) > 1e-12, k, 1e-12)
    cx, cy = g * (X[:, None] * s - Mx) / kk, g * (Y[:, None] * s - My) / kk
    meets = np.hypot(cx, cy) < a + (o.D / 2) / np.abs(kk)
    si, ci = np.nonzero(meets)
    Mx, My, f = Mx[si, ci], My[si, ci], f[si, ci]
    Xc, Yc, rows = X[si], Y[si], srow[si]
    q = (np.arange(ls) + 0.5) / ls
    qu, qv = (c.ravel() for c in np.meshgrid(q, q))
    rx, ry = _square_to_disk(qu, qv)
    rx, ry = a * rx[None, :], a * ry[None, :]
    qx, qy = Mx[:, None] + rx, My[:, None] + ry
    ddx, ddy = qx - Xc[:, None], qy - Yc[:, None]
    sx = ddx / o.l_m - rx / f[:, None]
    sy = ddy / o.l_m - ry / f[:, None]
    hx, hy = qx + o.L * sx, qy + o.L * sy
    passes = inside_main_aperture(o, hx, hy)
    cos2 = o.l_m**2 / (o.l_m**2 + ddx * ddx + ddy * ddy)
    w = (
        (o.transmittance / (o.l_m**2 * math.pi * o.sin2_theta_m))
        * cos2
        * cos2
        * (math.pi * a * a / (ls * ls))
        / (ps * ps)
    )
    fx, fy = sx - hx / o.f_main, sy - hy / o.f_main
    sel = passes
    d = np.stack([fx[sel], fy[sel], np.ones(int(sel.sum()))], axis=1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    origin = np.stack([hx[sel], hy[sel], np.zeros(int(sel.sum()))], axis=1)
    row = np.broadcast_to(rows[:, None], hx.shape)[sel]
    weight = w[sel]
    white = np.bincount(row, weights=weight, minlength=len(px))
    return {"origin": origin, "direction": d, "weight": weight, "row": row, "white": white}


def plenoptic_system_matrix_true(
    camera: Any,
    grid: Any,
    pixels: Any,
    *,
    pixel_samples: int = 2,
    lens_samples: int = 3,
    kappas: Any = (None,),
    pixel_chunk: int = 4096,
) -> tuple[list[sp.csr_matrix], NDArray[np.int64], NDArray[np.float64]]:
    """The true system matrix of ``camera`` (a :class:`~pyrosynth.sim.plenoptic.camera.PlenopticCamera`) on ``grid``.

    Parameters
    ----------
    camera : PlenopticCamera          Its optics and pose (the rays are traced in the world frame unless
                                      ``grid.frame`` is ``"camera"``: the sim's camera frame).
    grid : VoxelGrid (or alike)       Bounds [m], shape (nz, ny, nx).
    pixels : (rows, cols) bool mask or (m, 2) int [u, v]  The rows of the matrix, in this order.
    pixel_samples, lens_samples : int Stratification (see :func:`cone_rays`).
    kappas : sequence of None or ndarray (n_voxels,)  One matrix per entry: None the optically thin one (eq. 23),
                                      an absorption coefficient per voxel [m⁻¹] (one band) the self-absorbing one
                                      of the module docstring.  The rays are traced once for all.
    pixel_chunk : int                 Pixels per batch (bounds the memory of the rays).

    Returns
    -------
    (list of csr_matrix (m, n_voxels) [m], ndarray (m, 2) row pixels [u, v] [px], ndarray (m,) white value [-])
    """
    g = VoxelGrid.like(grid)
    pix = pixels_of(pixels, camera.optics.resolution)
    M = camera.to_world()
    kappas = tuple(kappas)
    blocks: list[list[sp.csr_matrix]] = [[] for _ in kappas]
    white = np.zeros(len(pix))
    for s in range(0, len(pix), pixel_chunk):
        rays = cone_rays(
            camera.optics, pix[s : s + pixel_chunk], pixel_samples=pixel_samples, lens_samples=lens_samples
        )
        o, d = rays["origin"], rays["direction"]
        if g.frame == "world":
            o, d = o @ M[:3, :3].T + M[:3, 3], d @ M[:3, :3].T
        n = min(pixel_chunk, len(pix) - s)
        mats = siddon_matrices(o, d, g, weights=rays["weight"], rows=rays["row"], n_rows=n, kappas=kappas)
        for b, A in zip(blocks, mats):
            b.append(A)
        white[s : s + n] = rays["white"]
    out = [sp.vstack(b, format="csr") if b else sp.csr_matrix((0, g.n_voxels)) for b in blocks]
    return out, pix, white


def emission_truth(
    field: Any,
    quadrature: Any,
    grid: Any,
    *,
    supersample: int = 3,
    temperature_bands: tuple[str, ...] | None = None,
) -> dict[str, Any]:
    """The true band emission, temperature and κ of a gridded field resampled onto ``grid`` (module docstring).

    Parameters
    ----------
    field : GridField                  The scene's flame (T, f_v or κ, soot optics), world frame.
    quadrature : SpectralQuadrature    The camera's band quadrature (the renderer's).
    grid : VoxelGrid (or alike)        The recon grid, world frame [m].
    supersample : int                  Points per voxel edge averaged (1–8).
    temperature_bands : tuple or None  Bands whose emission-weighted temperatures ``temperature_K`` averages
                                       (default all).

    Returns
    -------
    dict of arrays [z, y, x]: ``emission_<band>`` [W m⁻³ sr⁻¹], ``temperature_<band>`` and ``temperature_K`` [K]
    (NaN where nothing emits), ``gas_temperature_K`` [K] (plain mean), ``kappa_<band>`` [m⁻¹]; ``bounds_min_m``,
    ``bounds_max_m``, ``shape``.
    """
    g = VoxelGrid.like(grid)
    if g.frame != "world":
        raise ValueError(f"emission truth is sampled in the world frame; got a grid in the {g.frame!r} frame")
    m = int(supersample)
    if not 1 <= m <= 8:
        raise ValueError(f"supersample must be in [1, 8] points per voxel edge; got {supersample!r}")
    names = list(quadrature.bands.names)
    tb = list(temperature_bands or names)
    unknown = sorted(set(tb) - set(names))
    if unknown:
        raise ValueError(f"temperature_bands {unknown} are not bands of the quadrature {names}")
    lams, W = np.asarray(quadrature.wavelengths, float), np.asarray(quadrature.weights, float)
    nz, ny, nx = g.shape
    h = g.voxel_size
    lo = np.array(g.bounds_min_m)
    off = (np.arange(m) + 0.5) / m
    x = lo[0] + h[0] * (np.arange(nx)[:, None] + off[None, :]).ravel()
    y = lo[1] + h[1] * (np.arange(ny)[:, None] + off[None, :]).ravel()
    nb = len(names)
    em = np.zeros((nb, nz, ny, nx))
    emT = np.zeros((nb, nz, ny, nx))
    bb = np.zeros((nb, nz, ny, nx))
    gasT = np.zeros((nz, ny, nx))
    for iz in range(nz):
        z = lo[2] + h[2] * (iz + off)
        Z, Y, X = np.meshgrid(z, y, x, indexing="ij")
        T, absorb = field.sample(np.stack([X, Y, Z], axis=-1))
        if field.absorption_model == "soot":
            kap = field.soot.absorption_coefficient(lams[None, None, None, :], absorb[..., None])
        else:
            kap = np.broadcast_to(absorb[..., None], absorb.shape + (lams.size,))
        B = planck_radiance(lams[None, None, None, :], np.maximum(T, 1e-3)[..., None])
        j = (kap * B) @ W.T  # (m, ny m, nx m, bands)
        b = B @ W.T

        def voxel_mean(a: NDArray) -> NDArray:
            return a.reshape(m, ny, m, nx, m, *a.shape[3:]).mean(axis=(0, 2, 4))

        em[:, iz] = np.moveaxis(voxel_mean(j), -1, 0)
        emT[:, iz] = np.moveaxis(voxel_mean(j * T[..., None]), -1, 0)
        bb[:, iz] = np.moveaxis(voxel_mean(b), -1, 0)
        gasT[iz] = voxel_mean(T)
    out: dict[str, Any] = {}
    temps = []
    with np.errstate(divide="ignore", invalid="ignore"):
        for k, n in enumerate(names):
            out[f"emission_{n}"] = em[k]
            Tk = np.where(em[k] > 0, emT[k] / em[k], np.nan)
            out[f"temperature_{n}"] = Tk
            out[f"kappa_{n}"] = np.where(bb[k] > 0, em[k] / bb[k], 0.0)
            if n in tb:
                temps.append(Tk)
    out["temperature_K"] = np.mean(temps, axis=0)
    out["gas_temperature_K"] = gasT
    out["bounds_min_m"] = np.array(g.bounds_min_m)
    out["bounds_max_m"] = np.array(g.bounds_max_m)
    out["shape"] = np.array(g.shape)
    out["temperature_bands"] = np.array(tb)
    return out


def write_system_matrix(
    path: str | Path, A: sp.spmatrix, grid: Any, row_pixels: NDArray, meta: dict[str, Any] | None = None, **arrays: Any
) -> Path:
    """Write ``system_matrix.npz`` atomically: scipy.sparse.save_npz's CSR arrays (``data``, ``indices``,
    ``indptr``, ``format``, ``shape`` = the matrix's) + ``bounds_min_m``, ``bounds_max_m``, ``grid_shape`` (nz, ny,
    nx), ``frame``, ``row_pixels`` (m, 2) [u, v], ``meta`` (JSON) and any ``arrays`` (e.g. ``white``)."""
    g = VoxelGrid.like(grid)
    A = sp.csr_matrix(A)
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(
            f,
            data=A.data,
            indices=A.indices,
            indptr=A.indptr,
            format=np.array(b"csr"),
            shape=np.array(A.shape),
            bounds_min_m=np.array(g.bounds_min_m),
            bounds_max_m=np.array(g.bounds_max_m),
            grid_shape=np.array(g.shape),
            frame=np.array(g.frame),
            row_pixels=np.asarray(row_pixels, np.int64),
            meta=np.array(json.dumps({"grid": g.to_dict(), "units": "path length x weight [m]", **(meta or {})})),
            **{k: np.asarray(v) for k, v in arrays.items()},
        )
    return path


def read_system_matrix(path: str | Path) -> tuple[sp.csr_matrix, VoxelGrid, NDArray[np.int64]]:
    """(A, grid, row_pixels) of a file written by :func:`write_system_matrix`."""
    A = sp.load_npz(path).tocsr()
    with np.load(path, allow_pickle=False) as z:
        grid = VoxelGrid(
            bounds_min_m=tuple(z["bounds_min_m"]),
            bounds_max_m=tuple(z["bounds_max_m"]),
            shape=tuple(z["grid_shape"]),
            frame=str(z["frame"]),
        )
        pix = np.array(z["row_pixels"])
    return A, grid, pix


def write_emission_truth(path: str | Path, truth: dict[str, Any], meta: dict[str, Any] | None = None) -> Path:
    """Write ``emission_truth.npz`` (the arrays of :func:`emission_truth` + ``meta`` JSON) atomically."""
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(
            f,
            meta=np.array(json.dumps({"units": _TRUTH_UNITS, **(meta or {})})),
            **{k: np.asarray(v) for k, v in truth.items()},
        )
    return path


_TRUTH_UNITS = {
    "emission_<band>": "W m^-3 sr^-1 (sum_i W_bi kappa_i B_i(T), voxel mean)",
    "temperature_<band>": "K (emission-weighted voxel mean)",
    "temperature_K": "K (mean of temperature_<band> over temperature_bands)",
    "gas_temperature_K": "K (plain voxel mean)",
    "kappa_<band>": "m^-1 (emission_<band> / band blackbody radiance, voxel means)",
    "layout": "arrays [z, y, x]; voxel centres bounds_min_m + (index + 0.5) * voxel size; world frame",
}


@dataclass(frozen=True, slots=True, kw_only=True)
class TomographyTruthSpec:
    """What a plenoptic camera's ``tomography_truth`` table asks every render to write (docs/ground-truth.md).

    Parameters
    ----------
    grid : VoxelGrid        The recon grid (world frame) [m].
    pixel_samples : int     Stratified points per pixel edge (1–8).
    lens_samples : int      Stratified points per microlens-disk edge (1–16).
    supersample : int       Emission-truth points per voxel edge (1–8).
    """

    grid: VoxelGrid
    pixel_samples: int = 2
    lens_samples: int = 3
    supersample: int = 2

    @classmethod
    def from_table(cls, t: Any, where: str) -> TomographyTruthSpec:
        """From ``{bounds_min = [x, y, z], bounds_max = [...], shape = [nz, ny, nx], pixel_samples?,
        lens_samples?, supersample?}`` (metres, voxels)."""
        from pyrosynth.scenes.checks import InputTypeError, check_keys, number, vector

        if not isinstance(t, dict):
            raise InputTypeError(
                f"{where} must be a table {{bounds_min, bounds_max [m], shape [nz, ny, nx]}}; got {t!r}"
            )
        keys = {"bounds_min", "bounds_max", "shape", "pixel_samples", "lens_samples", "supersample"}
        check_keys(t, keys, where, {"bounds_min", "bounds_max", "shape"})
        grid = VoxelGrid(
            bounds_min_m=vector(t["bounds_min"], f"{where}.bounds_min", "m"),
            bounds_max_m=vector(t["bounds_max"], f"{where}.bounds_max", "m"),
            shape=vector(t["shape"], f"{where}.shape (nz, ny, nx)", "voxels", integer=True, low=1, high=1024),
            frame="world",
        )
        kw = {
            k: number(t[k], f"{where}.{k}", "points per edge", integer=True, low=1, high=hi)
            for k, hi in (("pixel_samples", 8), ("lens_samples", 16), ("supersample", 8))
            if k in t
        }
        return cls(grid=grid, **kw)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record."""
        return {
            "grid": self.grid.to_dict(),
            "pixel_samples": self.pixel_samples,
            "lens_samples": self.lens_samples,
            "supersample": self.supersample,
        }


def write_tomography_truth(camera: Any, context: Any) -> list[str]:
    """Write ``system_matrix.npz`` (every pixel of ``camera``, optically thin) and, when the scene has gridded volumes,
    ``emission_truth.npz`` (their emissions summed; temperatures of the first) on ``camera.tomography_truth``'s grid
    into ``context.folder``; returns the names written."""
    from pyrosynth.scenes.fields import GridField

    spec = camera.tomography_truth
    cols, rows = camera.optics.resolution
    (A,), pix, white = plenoptic_system_matrix_true(
        camera, spec.grid, np.ones((rows, cols), bool), pixel_samples=spec.pixel_samples, lens_samples=spec.lens_samples
    )
    meta = {
        "camera": camera.name,
        **spec.to_dict(),
        "definition": "A @ emission [W m^-3 sr^-1] = pixel value [W m^-2 sr^-1] of an optically thin medium "
        "(calibration paper eq. 23) from each pixel's full ray cone; rows: row_pixels [u, v]; white: row weight sums",
    }
    write_system_matrix(context.folder / "system_matrix.npz", A, spec.grid, pix, meta=meta, white=white)
    names = ["system_matrix.npz"]
    fields = [v for v in context.scene.world.volumes if isinstance(v, GridField)]
    if fields:
        parts = [emission_truth(f, context.quadrature, spec.grid, supersample=spec.supersample) for f in fields]
        truth = parts[0]
        for extra in parts[1:]:  # several gridded volumes (they do not overlap): emissions and kappas add
            for key in [k for k in truth if k.startswith(("emission_", "kappa_"))]:
                truth[key] = truth[key] + extra[key]
        write_emission_truth(
            context.folder / "emission_truth.npz",
            truth,
            meta={"fields": [f.name for f in fields], "camera": camera.name},
        )
        names.append("emission_truth.npz")
    return names
