"""Flame tomography from a lab's plenoptic recordings: exposure + radiometric calibration + camera calibration → 3D.

The lab layout (each folder a session recorded by :func:`pyrosynth.validation.sessions.recipes.record_session`)::

    FLAME/       the flame through the plenoptic camera: one lit shot (``flame``, or the only lit one) and, at its
                 integration time, dark shots (else the frame header's offset is the dark level)
    BLACKBODY/   a flat blackbody filling the same camera's view at one or more set-points (lit shots with
                 ``plate_temperatures_K``), dark shots at the same integration times (else the header's offset)
    CALIBRATION  ``plenoptic_calibration.json`` of ``pyrosynth recon plenoptic-calibrate`` (the same camera)

Only ``session.json`` and the raw frames are read (never ``ground_truth/`` or ``radiance.exr``).

DN → band radiance, per band (:func:`band_radiance_images`)
    Each band's pixels are its colour-filter sites of the raw RGGB mosaic (R: even row and column; G: the two
    other sites of each 2 × 2 cell; B: odd, odd), or every pixel of a full-colour frame.  Dark frames at the same
    integration time are subtracted.  The blackbody frames give every pixel's **flat field** F_p, its net rate
    over the nominal band radiance of the set-point, relative to the band's plateau (the 90th percentile of the
    band's pixels inside their micro-images): it takes out the micro-image
    vignetting, cos⁴ and the mosaic's sites (the white image's job in a 2D camera).  The global gain of the band is
    recon's ``band_response`` calibration model (:func:`pyrosynth.recon.registry.calibrate_camera`, the candle
    case's model, darks subtracted: no offset fitted) on the flat-fielded mean over the band's pixels.  The
    flame's radiance is then L_p = (DN_p − dark_p)/(F_p k t).  Pixels with F_p < ``min_flat`` (0.5: the
    micro-images' dim rims and the gaps between them), saturated pixels and pixels outside their micro-image get
    NaN: no row.

Reconstruction (:func:`reconstruct_tomography`)
    Per band, the rows of the band's measured pixels (:func:`pyrosynth.recon.tomography.plenoptic_system_matrix`),
    their radiances averaged the same way (binning), one solve per band, then the temperature per voxel: the
    two-colour ratio of R and G with the soot α the lab assumes (default), or eq. 24 with a known κ.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.recon.camera_data import NominalCamera
from pyrosynth.recon.lab_data import BlackbodySeries
from pyrosynth.recon.plenoptic_camera import CalibratedPlenopticCamera, MicrolensArray, PlenopticIntrinsics
from pyrosynth.recon.registry import calibrate_camera
from pyrosynth.recon.tomography import (
    RAY_CHUNK,
    ReconGrid,
    average_by_row,
    nnz_upper_bound,
    pixel_rays,
    plenoptic_system_matrix,
    solve,
    valid_voxels,
    voxel_temperature_planck,
    voxel_temperature_ratio,
)
from pyrosynth.recon.tomography_solvers import check_solver
from pyrosynth.sim.io.exr import read_exr
from pyrosynth.validation.lab import session_record

__all__ = [
    "PlenopticCalibrationFile",
    "read_plenoptic_calibration",
    "read_lab_session",
    "band_radiance_images",
    "fitted_nominal",
    "TomographyResult",
    "reconstruct_tomography",
    "write_tomography",
    "tomography_record",
    "TOMOGRAPHY_KEYS",
]

#: Bytes per non-zero of a CSR system matrix while it is built (float32 value, int32 column, COO row) [B].
BYTES_PER_NNZ = 12

#: Bytes per voxel a band's solve holds besides the matrix [B]: the transpose's row pointers (int64), the built-in
#: solvers' iterates, gradient and temporaries (<= 8 float64 vectors), the emission and temperature arrays.
BYTES_PER_VOXEL = 96

#: Bytes per (ray, plane crossing) of :func:`ray_voxel_matrix`'s padded temporaries over one chunk of rays [B]
#: (crossing times, their sorted copy, pieces, midpoints, voxel indices: ~7 arrays of 8 B).
BYTES_PER_CROSSING = 64

#: The keys of ``tomography.npz`` besides the per-band ``emission_<band>``.
TOMOGRAPHY_KEYS = ("temperature_K", "valid", "bounds_min_m", "bounds_max_m", "frame", "solver", "shape")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PlenopticCalibrationFile:
    """What ``plenoptic_calibration.json`` gives the tomography: the camera model, the microlens focal lengths of
    the data sheet, and the record itself."""

    camera_name: str
    camera: CalibratedPlenopticCamera
    microlens_focal_lengths_m: tuple[float, ...]
    record: dict[str, Any]


def read_plenoptic_calibration(path: str | Path) -> PlenopticCalibrationFile:
    """The calibrated camera of ``plenoptic_calibration.json`` (camera frame = world frame: the file has no pose of
    the camera in a lab frame)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"plenoptic calibration not found: {str(path)!r}")
    try:
        rec = json.loads(path.read_text(encoding="utf-8"))
        p, sheet = rec["parameters"], rec["datasheet"]
        intr = PlenopticIntrinsics(
            pixel_pitch=float(sheet["pixel_pitch"]),
            f=float(p["f"]["value"]),
            L=float(p["L"]["value"]),
            l_m=float(p["l_m"]["value"]),
            principal_point_px=(float(p["u0"]["value"]), float(p["v0"]["value"])),
        )
        mla = MicrolensArray(
            micro_image_centres_px=np.asarray(rec["micro_image_centres_px"], float),
            micro_image_radius_px=float(rec["micro_image_radius_px"]),
            pitch_px=float(p["micro_image_pitch"]["value"]),
            layout=str(sheet.get("mla_layout", "hexagonal")),
            lens_type=None if rec.get("lens_type") is None else np.asarray(rec["lens_type"], np.int64),
        )
        res = tuple(int(n) for n in sheet["resolution"])
        f_mla = tuple(float(f) for f in sheet["f_MLA"])
        name = str(rec["camera"])
    except json.JSONDecodeError as exc:
        raise ValueError(f"{str(path)!r} is not JSON: {exc.msg}") from None
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{str(path)!r} is not a plenoptic calibration (missing {exc})") from None
    cam = CalibratedPlenopticCamera(intrinsics=intr, mla=mla, resolution=(res[0], res[1]))
    return PlenopticCalibrationFile(camera_name=name, camera=cam, microlens_focal_lengths_m=f_mla, record=rec)


def read_lab_session(folder: str | Path, kind: str) -> dict[str, Any]:
    """``session.json`` of a ``flame`` or ``blackbody`` session (ValueError naming what is wrong)."""
    folder = Path(folder)
    index = session_record(folder, kind)
    shots = index["shots"]
    lit = [s for s in shots if not s["dark"]]
    if kind == "flame" and not lit:
        raise ValueError(f"{str(folder)!r} is not a flame session: it has no lit shot")
    if kind == "blackbody" and not any(s.get("plate_temperatures_K") for s in lit):
        raise ValueError(f"{str(folder)!r} is not a blackbody session: no shot has a set-point (plate_temperatures_K)")
    return index


def _camera_record(index: dict[str, Any], cal: PlenopticCalibrationFile, folder: Path) -> dict[str, Any]:
    recs = [c for c in index["cameras"] if c.get("model") == "plenoptic"]
    rec = next((c for c in recs if c["name"] == cal.camera_name), None)
    if rec is None:
        raise ValueError(
            f"the calibration is of camera {cal.camera_name!r}; session {str(folder)!r} has plenoptic camera(s) "
            f"{[c['name'] for c in recs]}"
        )
    res = tuple(int(n) for n in rec["resolution_px"])
    if res != cal.camera.resolution:
        raise ValueError(
            f"the calibration of camera {cal.camera_name!r} is for {cal.camera.resolution[0]} x "
            f"{cal.camera.resolution[1]} px; session {str(folder)!r} records it at {res[0]} x {res[1]} px"
        )
    return rec


def _shot_frames(folder: Path, index: dict[str, Any], camera: str, shot: str) -> tuple[dict[str, np.ndarray], dict]:
    """Mean over a shot's frames of each channel [DN] (``raw`` for a mosaic) and the last header."""
    files = [f["file"] for f in index["frames"] if f["camera"] == camera and f["shot"] == shot]
    if not files:
        raise ValueError(f"no frames of camera {camera!r} in shot {shot!r} of {str(folder)!r}")
    total: dict[str, np.ndarray] = {}
    meta: dict[str, Any] = {}
    for name in files:
        path = folder / name
        if not path.is_file():
            raise FileNotFoundError(f"frame file missing: {str(path)!r}")
        try:
            channels, meta = read_exr(path)
        except RuntimeError as exc:  # OpenEXR's "Unable to open ... for read" for a truncated or foreign file
            raise ValueError(f"frame file {str(path)!r} is not a readable OpenEXR image ({exc})") from None
        for k, v in channels.items():
            v = np.asarray(v, np.float64)
            if k in total and np.shape(total[k]) != v.shape:
                raise ValueError(
                    f"frame file {str(path)!r}: channel {k!r} is {v.shape[1]} x {v.shape[0]} px, the shot's other "
                    f"frames {np.shape(total[k])[1]} x {np.shape(total[k])[0]} px"
                )
            total[k] = total.get(k, 0.0) + v
    return {k: v / len(files) for k, v in total.items()}, meta


def _net_shot(folder: Path, index: dict[str, Any], camera: str, shot: dict[str, Any]) -> tuple[dict, dict, dict]:
    """(net DN per channel, dark per channel, header) of a lit shot: minus the mean dark shot at its time."""
    img, meta = _shot_frames(folder, index, camera, shot["label"])
    t = shot["integration_time_s"]
    dark_shot = next(
        (s for s in index["shots"] if s["dark"] and math.isclose(s["integration_time_s"], t, rel_tol=1e-9)), None
    )
    if dark_shot is not None:
        dark, _ = _shot_frames(folder, index, camera, dark_shot["label"])
    else:
        dark = {k: np.full(v.shape, float(meta.get("offset_dn", 0.0))) for k, v in img.items()}
    return {k: img[k] - dark[k] for k in img}, dark, {**meta, "raw": img}


def _band_sites(meta: dict[str, Any], channels: dict[str, np.ndarray], bands: tuple[str, ...]) -> dict[str, tuple]:
    """band → (channel name, bool mask of its sites (rows, cols)) of a frame."""
    bayer = meta.get("bayer")
    if "raw" in channels and bayer not in (None, "none"):
        if bayer != "RGGB":
            raise ValueError(f"the raw frames have colour-filter pattern {bayer!r}; only RGGB is read")
        rows, cols = channels["raw"].shape
        r, c = np.mgrid[0:rows, 0:cols]
        sites = {"R": (r % 2 == 0) & (c % 2 == 0), "G": (r % 2) != (c % 2), "B": (r % 2 == 1) & (c % 2 == 1)}
        have = ("R", "G", "B")
        out = {b: ("raw", sites[b]) for b in bands if b in have}
    else:
        have = tuple(channels)
        out = {b: (b, np.ones(channels[b].shape, bool)) for b in bands if b in channels}
    missing = [b for b in bands if b not in out]
    if missing:
        raise ValueError(f"the flame exposure has bands {list(have)}; the method needs {list(bands)} (no {missing})")
    return out


def band_radiance_images(
    flame_dir: str | Path,
    blackbody_dir: str | Path,
    calibration: PlenopticCalibrationFile,
    nominal: NominalCamera,
    *,
    bands: tuple[str, ...] = ("R", "G"),
    min_flat: float = 0.5,
    fit_shift_nm: float | None = None,
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Band radiance [W m⁻² sr⁻¹] of every measured pixel of the flame exposure, per band (module docstring).

    ``fit_shift_nm``: the band-response fit also moves each band of ``nominal`` along λ by up to this many nm,
    to the shift the set-points' growth with T asks for (``band_response``'s ``fit_shift_nm``: >= 3 set-points
    at distinct temperatures); the radiance is then of the moved band, and :func:`fitted_nominal` gives the
    camera with those bands for the temperature inversion.  None: the bands of ``nominal`` as they are.

    Returns
    -------
    (radiance, info)  radiance: band → (rows, cols) array, NaN where the band has no usable pixel; info: the
                      calibration per band (gain, set-points, pixels used, saturated, the band shift [nm] when
                      fitted) for the record.
    """
    flame_dir, blackbody_dir = Path(flame_dir), Path(blackbody_dir)
    fl_index = read_lab_session(flame_dir, "flame")
    bb_index = read_lab_session(blackbody_dir, "blackbody")
    rec = _camera_record(fl_index, calibration, flame_dir)
    _camera_record(bb_index, calibration, blackbody_dir)
    cam = rec["name"]
    lit = [s for s in fl_index["shots"] if not s["dark"]]
    shot = next((s for s in lit if s["label"] == "flame"), lit[0] if len(lit) == 1 else None)
    if shot is None:
        raise ValueError(f"the flame session has lit shots {[s['label'] for s in lit]}: name one 'flame'")
    net, _, meta = _net_shot(flame_dir, fl_index, cam, shot)
    sites = _band_sites(meta, net, bands)
    full = float(2 ** int(meta.get("bit_depth", 16)) - 1)
    cols, rows = calibration.camera.resolution
    v, u = np.mgrid[0:rows, 0:cols]
    dist, _ = calibration.camera.mla.nearest(np.column_stack([u.ravel(), v.ravel()]))
    inside = (dist <= calibration.camera.mla.micro_image_radius_px).reshape(rows, cols)
    # the blackbody: per set-point shot the net rate over the nominal band radiance, per pixel
    bb_shots = [s for s in bb_index["shots"] if not s["dark"] and s.get("plate_temperatures_K")]
    per_band: dict[str, list[np.ndarray]] = {b: [] for b in bands}
    temps, times = [], []
    for s in bb_shots:
        bnet, _, bmeta = _net_shot(blackbody_dir, bb_index, cam, s)
        bsites = _band_sites(bmeta, bnet, bands)
        T = float(next(iter(s["plate_temperatures_K"].values())))
        temps.append(T)
        times.append(float(s["integration_time_s"]))
        for b in bands:
            ch, _ = bsites[b]
            per_band[b].append(bnet[ch] / (times[-1] * float(nominal[b].band_radiance(T))))
    radiance, info = {}, {"shot": shot["label"], "integration_time_s": shot["integration_time_s"], "bands": {}}
    for b in bands:
        ch, mask = sites[b]
        rate = np.mean(per_band[b], axis=0)  # DN s⁻¹ per (W m⁻² sr⁻¹), per pixel
        use = mask & inside
        ref = float(np.percentile(rate[use], 90)) if np.any(use) else 0.0  # the micro-images' plateau
        if not ref > 0:
            raise ValueError(f"the blackbody session shows no signal in band {b!r} inside the micro-images")
        flat = rate / ref
        saturated = mask & (meta["raw"][ch] >= full)
        good = use & (flat >= float(min_flat)) & ~saturated
        # the band's gain: recon's band_response model on the flat-fielded mean of the good pixels, darks subtracted
        series = BlackbodySeries(
            temperature=np.array(temps),
            integration_time=np.array(times),
            signals={
                b: np.array(
                    [
                        float(np.mean(pb[good] / flat[good])) * t * float(nominal[b].band_radiance(T))
                        for pb, t, T in zip(per_band[b], times, temps)
                    ]
                )
            },
            dark={b: np.zeros(len(temps))},
        )
        options: dict[str, Any] = {} if fit_shift_nm is None else {"fit_shift_nm": fit_shift_nm}
        model = calibrate_camera("band_response", series, nominal, channels=(b,), fit_offset=False, **options)[b]
        L = np.full((rows, cols), np.nan)
        L[good] = model.band_radiance(net[ch][good] / flat[good], float(shot["integration_time_s"]))
        radiance[b] = L
        info["bands"][b] = {
            "gain_DN_W-1_m2_sr_s-1": model.gain,
            "setpoints_K": temps,
            "pixels": int(good.sum()),
            "saturated": int(saturated.sum()),
            "min_flat": float(min_flat),
        }
        if fit_shift_nm is not None:
            info["bands"][b]["band_shift_nm"] = float(model.band_shift_nm)
    return radiance, info


def fitted_nominal(nominal: NominalCamera, info: dict[str, Any]) -> NominalCamera:
    """``nominal`` with each band that :func:`band_radiance_images` moved (``info["bands"][b]["band_shift_nm"]``)
    moved by that shift: the bands its radiance is of."""
    return nominal.with_channels(
        {
            b: nominal[b].shifted(rec["band_shift_nm"] * 1e-9)
            for b, rec in info["bands"].items()
            if "band_shift_nm" in rec
        }
    )


def _available_memory_bytes() -> int:
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return 2**62


@dataclass(slots=True, kw_only=True)
class TomographyResult:
    """What :func:`reconstruct_tomography` produces."""

    grid: ReconGrid
    solver: str
    emission: dict[str, np.ndarray]
    temperature_K: np.ndarray
    valid: np.ndarray
    method: str
    alpha: float | None
    fraction: float
    rows: dict[str, int]
    nnz: dict[str, int]
    seconds: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    def arrays(self) -> dict[str, Any]:
        """The content of ``tomography.npz`` (arrays [z, y, x] on the recon grid)."""
        out: dict[str, Any] = {
            "temperature_K": self.temperature_K,
            "valid": self.valid,
            "bounds_min_m": np.array(self.grid.bounds_min_m),
            "bounds_max_m": np.array(self.grid.bounds_max_m),
            "frame": np.array(self.grid.frame),
            "solver": np.array(self.solver),
            "shape": np.array(self.grid.shape),
            "temperature_method": np.array(self.method),
            "emission_fraction": np.array(self.fraction),
        }
        for b, e in self.emission.items():
            out[f"emission_{b}"] = e
        return out


def reconstruct_tomography(
    radiance: dict[str, np.ndarray],
    camera: CalibratedPlenopticCamera,
    grid: ReconGrid,
    nominal: NominalCamera,
    *,
    alpha: float | None = None,
    solver: str = "nnls",
    solver_options: dict[str, Any] | None = None,
    rays_per_pixel: int = 1,
    binning: int = 1,
    microlens_focal_lengths_m: tuple[float, ...] | None = None,
    bands: tuple[str, str] = ("R", "G"),
    temperature: str = "ratio",
    kappa: float | None = None,
    fraction: float = 0.05,
    memory_bytes: int | None = None,
) -> TomographyResult:
    """Band emission per voxel from each band's measured pixels, then temperature (module docstring).

    Parameters
    ----------
    radiance : band → (rows, cols)  Band radiance [W m⁻² sr⁻¹]; NaN where the band has no measurement.
    camera : CalibratedPlenopticCamera   recon's camera (calibrated or data sheet).
    grid : ReconGrid                      The user's grid (its frame: the camera's, or the world of its pose).
    nominal : NominalCamera               The lab's band data (ratio and eq. 24 use its responses).
    alpha : float                         Soot dispersion exponent the lab assumes [-] (needed by the ratio).
    solver, solver_options                A :data:`pyrosynth.recon.tomography.SOLVERS` entry and its options
                                          (``tv`` gets the grid's shape unless given).
    rays_per_pixel, binning, microlens_focal_lengths_m  As :func:`plenoptic_system_matrix`.
    bands : (str, str)                    The ratio's bands (first / second); eq. 24 uses the first.
    temperature : str                     ``"ratio"`` (two-colour) or ``"planck"`` (eq. 24, needs ``kappa`` [m⁻¹]).
    fraction : float                      Voxels below this fraction of the peak emission get NaN [-].
    memory_bytes : int or None            Refuse a matrix estimated above this [B] (default: available memory).

    Raises ValueError (one line) for a grid no ray crosses, a missing band, a matrix too large for the memory.
    """
    t0 = time.perf_counter()
    if temperature not in ("ratio", "planck"):
        raise ValueError(f"temperature must be 'ratio' or 'planck'; got {temperature!r}")
    if temperature == "ratio" and alpha is None:
        raise ValueError("the two-colour ratio needs the soot alpha the lab assumes (alpha)")
    if temperature == "planck" and kappa is None:
        raise ValueError("eq. 24 needs the soot absorption coefficient kappa [m^-1] (the lab's soot model)")
    need = bands if temperature == "ratio" else bands[:1]
    missing = [b for b in need if b not in radiance]
    if missing:
        raise ValueError(f"the exposure has bands {sorted(radiance)}; the method needs {list(need)} (no {missing})")
    cols, rows = camera.resolution
    budget = _available_memory_bytes() if memory_bytes is None else int(memory_bytes)
    opts = dict(solver_options or {})
    if solver == "tv":
        opts.setdefault("shape", grid.shape)
    check_solver(solver, opts)  # an unknown solver or a bad option fails before the matrix is built
    emission, n_rows, nnz, seconds = {}, {}, {}, {}
    for b in need:
        img = np.asarray(radiance[b], float)
        if img.shape != (rows, cols):
            raise ValueError(
                f"radiance of band {b!r} is {img.shape[1]} x {img.shape[0]} px; the camera {cols} x {rows}"
            )
        mask = np.isfinite(img)
        v, u = np.nonzero(mask)
        # the estimate from the principal rays (a pixel's cone crosses about as many voxels as its axis)
        rays = pixel_rays(camera, np.column_stack([u, v]).astype(float), frame=grid.frame)
        hits, bound = nnz_upper_bound(rays["origin"], rays["direction"], grid)
        bound *= int(rays_per_pixel)
        if hits == 0:
            raise ValueError(
                f"no ray of band {b!r}'s {int(mask.sum())} pixels crosses the grid {list(grid.bounds_min_m)} .. "
                f"{list(grid.bounds_max_m)} m ({grid.frame} frame)"
            )
        # the matrix, the solve's per-voxel vectors and the tracer's padded (ray, crossing) temporaries of a chunk
        crossings = 1 + int(np.sum(grid.counts_xyz + 1))  # a ray's most pieces: every plane of every axis
        chunk = min(hits * int(rays_per_pixel), RAY_CHUNK) * crossings * BYTES_PER_CROSSING
        need_bytes = bound * BYTES_PER_NNZ + grid.n_voxels * BYTES_PER_VOXEL + chunk
        if need_bytes > budget:
            raise ValueError(
                f"the system matrix and solve of band {b!r} are estimated at {need_bytes / 2**30:.2f} GiB "
                f"({bound} non-zeros x {BYTES_PER_NNZ} B, {hits} pixels x {int(rays_per_pixel)} rays; "
                f"{grid.n_voxels} voxels x {BYTES_PER_VOXEL} B; ray temporaries {chunk / 2**30:.2f} GiB), above the "
                f"{budget / 2**30:.2f} GiB available; "
                "use a coarser grid, --binning or fewer --rays-per-pixel"
            )
        t1 = time.perf_counter()
        A, _, prow = plenoptic_system_matrix(
            camera,
            grid,
            pixels=mask,
            rays_per_pixel=rays_per_pixel,
            binning=binning,
            microlens_focal_lengths_m=microlens_focal_lengths_m,
            return_pixel_rows=True,
        )
        seconds[f"matrix_{b}"] = time.perf_counter() - t1
        y = average_by_row(img[mask], prow, A.shape[0])
        t2 = time.perf_counter()
        x = solve(A, y, solver=solver, **opts)
        seconds[f"solve_{b}"] = time.perf_counter() - t2
        emission[b] = np.asarray(x, float).reshape(grid.shape)
        n_rows[b], nnz[b] = int(A.shape[0]), int(A.nnz)
    if temperature == "ratio":
        a, c = need
        valid = valid_voxels(emission[a], fraction) & valid_voxels(emission[c], fraction)
        T = voxel_temperature_ratio(emission[a], emission[c], nominal[a], nominal[c], float(alpha or 0.0), valid=valid)
    else:
        valid = valid_voxels(emission[need[0]], fraction)
        T = voxel_temperature_planck(
            emission[need[0]], nominal[need[0]], float(kappa or 0.0), alpha=float(alpha or 0.0), valid=valid
        )
    valid = valid & np.isfinite(T)
    seconds["total"] = time.perf_counter() - t0
    info = {
        "solver_options": {k: v for k, v in opts.items() if k != "shape"},
        "rays_per_pixel": int(rays_per_pixel),
        "binning": int(binning),
        "bands": list(need),
        "kappa_m-1": kappa,
    }
    return TomographyResult(
        grid=grid,
        solver=solver,
        emission=emission,
        temperature_K=T,
        valid=valid,
        method=temperature,
        alpha=alpha,
        fraction=fraction,
        rows=n_rows,
        nnz=nnz,
        seconds=seconds,
        info=info,
    )


def tomography_record(result: TomographyResult) -> dict[str, Any]:
    """What made a reconstruction (the ``record`` entry of ``tomography.npz``, JSON): grid, solver and its
    options, temperature method, α, κ, rows and non-zeros per band, seconds, the caller's ``info`` and provenance
    (versions, git commit)."""
    from pyrosynth.sim.io.provenance import provenance

    return {
        "grid": result.grid.to_dict(),
        "solver": result.solver,
        "temperature_method": result.method,
        "alpha": result.alpha,
        "emission_fraction": result.fraction,
        "rows": result.rows,
        "nnz": result.nnz,
        "seconds": result.seconds,
        **result.info,
        "provenance": provenance(),
    }


def write_tomography(result: TomographyResult, path: str | Path) -> Path:
    """Write ``tomography.npz`` atomically (a temporary file renamed into place), with its ``record`` (JSON)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.npz")
    record = json.dumps(tomography_record(result), default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o))
    try:
        np.savez_compressed(tmp, **result.arrays(), record=np.array(record))
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
