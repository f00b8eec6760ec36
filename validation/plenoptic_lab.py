"""A lab's plenoptic calibration recordings, read from session folders and run through recon's pipeline.

The lab layout (each folder a recorded session, :func:`pyrosynth.validation.sessions.plenoptic.record_plenoptic_session`)::

    WHITE/          white images of a diffuser (shots ``white_*``) and dark frames (``dark_*``) at their exposures
    BOARDS/         the board in several poses (``pose_*``; session.json names its inner corners and square) and
                    dark frames (``dark``)

plus the camera's data sheet (:class:`pyrosynth.recon.plenoptic_calibration.PlenopticDatasheet`, a JSON file).
Only ``session.json`` and the raw frames are read (never ``ground_truth/`` or ``radiance.exr``).
:func:`calibrate_plenoptic_lab` runs the steps of issue 14 in order — micro-image centres, corners and their
virtual depth, the calibration, 3D corners by eqs. 5–8 — and :func:`write_plenoptic_calibration` writes
``plenoptic_calibration.json``.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.recon.plenoptic_calibration import PlenopticCalibration, PlenopticDatasheet
from pyrosynth.recon.plenoptic_camera import CalibratedPlenopticCamera, MicrolensArray
from pyrosynth.recon.plenoptic_centres import MicroImageCentres, equalise_bayer_sites
from pyrosynth.recon.plenoptic_corners import BoardCorners
from pyrosynth.recon.plenoptic_steps import PLENOPTIC_STEPS
from pyrosynth.recon.registry import active
from pyrosynth.sim.io.exr import read_exr
from pyrosynth.sim.io.provenance import provenance
from pyrosynth.validation.lab import session_record

__all__ = [
    "read_plenoptic_session",
    "mean_frame",
    "white_image",
    "board_frames",
    "PlenopticLabResult",
    "calibrate_plenoptic_lab",
    "check_step_options",
    "calibration_record",
    "write_plenoptic_calibration",
    "read_datasheet",
]


def read_plenoptic_session(folder: str | Path, kind: str) -> dict[str, Any]:
    """``session.json`` of a ``white`` or ``checkerboard`` session (ValueError naming what is wrong)."""
    folder = Path(folder)
    index = session_record(folder, kind)
    shots = index["shots"]
    wrong = f"{str(folder)!r} is not a {kind} session"
    lit = [s for s in shots if not s["dark"]]
    if kind == "white":
        if not lit or index.get("checkerboards"):
            raise ValueError(f"{wrong}: it needs lit shots of a white diffuser and no checkerboard")
    elif kind == "checkerboard":
        if not index.get("checkerboards") or len(lit) < 3:
            raise ValueError(f"{wrong}: it needs a checkerboard record and >= 3 board shots")
    else:
        raise ValueError(f"unknown session kind {kind!r}")
    return index


def _camera(index: dict[str, Any], camera: str | None) -> str:
    names = [c["name"] for c in index["cameras"] if c.get("model") == "plenoptic"]
    if camera is None:
        if len(names) != 1:
            raise ValueError(f"the session has plenoptic camera(s) {names}: name one")
        return names[0]
    if camera not in names:
        raise ValueError(f"the session has no plenoptic camera {camera!r}; it has {names}")
    return camera


def mean_frame(folder: Path, index: dict[str, Any], camera: str, shot: str) -> tuple[np.ndarray, dict[str, Any]]:
    """Mean over a shot's frames [DN], channels summed (a Bayer mosaic stays one channel), and the last header."""
    files = [f["file"] for f in index["frames"] if f["camera"] == camera and f["shot"] == shot]
    if not files:
        raise ValueError(f"no frames of camera {camera!r} in shot {shot!r}")
    total, meta = None, {}
    for name in files:
        channels, meta = read_exr(folder / name)
        img = sum(np.asarray(c, np.float64) for c in channels.values())
        total = img if total is None else total + img
    return total / len(files), meta


def _dark(folder: Path, index: dict[str, Any], camera: str, t: float, meta: dict[str, Any]) -> np.ndarray | float:
    """The mean dark frame at integration time ``t`` [s], else the header's offset (per channel, summed)."""
    for s in index["shots"]:
        if s["dark"] and math.isclose(s["integration_time_s"], t, rel_tol=1e-9):
            return mean_frame(folder, index, camera, s["label"])[0]
    n = len(meta.get("channels", ["raw"]))
    return float(meta.get("offset_dn", 0.0)) * n


def white_image(folder: str | Path, camera: str | None = None) -> tuple[np.ndarray, str | None, str]:
    """The white image, dark subtracted, of the longest unsaturated exposure [DN], its colour-filter mosaic
    (header ``bayer``; None for full-colour pixels) and the camera's name."""
    folder = Path(folder)
    index = read_plenoptic_session(folder, "white")
    cam = _camera(index, camera)
    best = None
    for s in sorted((s for s in index["shots"] if not s["dark"]), key=lambda s: s["integration_time_s"]):
        img, meta = mean_frame(folder, index, cam, s["label"])
        full = 2 ** int(meta.get("bit_depth", 16)) - 1
        if best is None or np.percentile(img, 99.9) < 0.95 * full:
            best = (img - _dark(folder, index, cam, s["integration_time_s"], meta), meta)
    img, meta = best
    bayer = meta.get("bayer")
    return img, None if bayer in (None, "none") else str(bayer), cam


def board_frames(folder: str | Path, camera: str | None = None) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Every board shot's mean frame, dark subtracted [DN], and the board record of ``session.json``."""
    folder = Path(folder)
    index = read_plenoptic_session(folder, "checkerboard")
    cam = _camera(index, camera)
    frames = {}
    for s in index["shots"]:
        if s["dark"]:
            continue
        img, meta = mean_frame(folder, index, cam, s["label"])
        frames[s["label"]] = img - _dark(folder, index, cam, s["integration_time_s"], meta)
    return frames, index["checkerboards"][0]


def read_datasheet(path: str | Path) -> PlenopticDatasheet:
    """A data sheet JSON file (:meth:`PlenopticDatasheet.from_dict`)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"data sheet not found: {str(path)!r}")
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{str(path)!r} is not JSON: {exc.msg}") from None
    if not isinstance(d, dict):
        raise ValueError(f"{str(path)!r} must hold a JSON object (the data sheet)")
    return PlenopticDatasheet.from_dict(d)


@dataclass(slots=True, kw_only=True)
class PlenopticLabResult:
    """What :func:`calibrate_plenoptic_lab` produces."""

    camera: str
    datasheet: PlenopticDatasheet
    centres: MicroImageCentres
    mla: MicrolensArray
    corners: dict[str, BoardCorners]
    calibration: PlenopticCalibration
    object_points: np.ndarray
    points_3d: dict[str, dict[int, dict[str, Any]]]
    missed: list[str] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)

    def camera_model(self) -> CalibratedPlenopticCamera:
        """The calibrated camera (world frame = camera frame)."""
        return CalibratedPlenopticCamera(
            intrinsics=self.calibration.intrinsics, mla=self.mla, resolution=self.datasheet.resolution
        )


#: The steps :func:`calibrate_plenoptic_lab` runs unless told otherwise (names of :data:`PLENOPTIC_STEPS`).
DEFAULT_STEPS = {
    "centres": "centres_Sun2016",
    "corners": "corners_saddle",
    "calibration": "calibration_Sun2016",
    "points": "points_eqs5_8",
}


def check_step_options(
    step_options: dict[str, dict[str, Any]] | None, steps: dict[str, str], where: str
) -> dict[str, dict[str, Any]]:
    """``step_options`` (step kind → options) checked against the kinds of :data:`DEFAULT_STEPS` and the options
    of the step each kind runs (``steps``: kind → name in :data:`PLENOPTIC_STEPS`); the one check of both the
    library call and a validation case's ``calibration_session.step_options`` (``where`` names it)."""
    given = dict(step_options or {})
    unknown = sorted(set(given) - set(DEFAULT_STEPS))
    if unknown:
        raise ValueError(f"{where}: unknown step kind(s) {unknown}; kinds are {list(DEFAULT_STEPS)}")
    for kind, opts in given.items():
        name = steps[kind]
        known = active(PLENOPTIC_STEPS)[name].options  # the registry in force: a plugin's steps too
        bad = sorted(set(opts) - set(known))
        if bad:
            raise ValueError(f"{where}.{kind}: {name!r} has no option(s) {bad}; its options: {sorted(known)}")
    return given


def calibrate_plenoptic_lab(
    white_dir: str | Path,
    board_dir: str | Path,
    datasheet: PlenopticDatasheet,
    *,
    camera: str | None = None,
    steps: dict[str, str] | None = None,
    step_options: dict[str, dict[str, Any]] | None = None,
) -> PlenopticLabResult:
    """Centres → corners and virtual depth → calibration → 3D corners, from the lab's folders (module docstring);
    each step by its name in :data:`pyrosynth.recon.plenoptic_steps.PLENOPTIC_STEPS` (``steps``: step kind → name,
    default :data:`DEFAULT_STEPS`), with ``step_options`` (step kind → options of that step, among its registry
    entry's ``options``) instead of their defaults."""
    import time

    chosen = {**DEFAULT_STEPS, **(steps or {})}
    unknown = sorted(set(chosen) - set(DEFAULT_STEPS))
    if unknown:
        raise ValueError(f"steps: unknown step kind(s) {unknown}; kinds are {list(DEFAULT_STEPS)}")
    infos = {kind: active(PLENOPTIC_STEPS)[name] for kind, name in chosen.items()}
    for kind, info in infos.items():
        if info.step != kind:
            raise ValueError(f"steps: {info.name!r} is a {info.step} step, not a {kind} step")
    given = check_step_options(step_options, chosen, "step_options")
    run = {
        kind: functools.partial(info.function, **given[kind]) if given.get(kind) else info.function
        for kind, info in infos.items()
    }

    t0 = time.perf_counter()
    seconds: dict[str, float] = {}
    white, bayer, cam = white_image(white_dir, camera)
    if white.shape != datasheet.resolution[::-1]:
        raise ValueError(
            f"the white image is {white.shape[1]} x {white.shape[0]} px, the data sheet's sensor "
            f"{datasheet.resolution[0]} x {datasheet.resolution[1]} px"
        )
    centres = run["centres"](
        equalise_bayer_sites(white, bayer),
        pitch_px=datasheet.mla_pitch / datasheet.pixel_pitch,
        layout=datasheet.mla_layout,
        focal_lengths=datasheet.f_MLA,
    )
    mla = MicrolensArray(
        micro_image_centres_px=centres.centres_px,
        micro_image_radius_px=centres.radius_px,
        pitch_px=centres.lattice.pitch_px,
        layout=datasheet.mla_layout,
        lens_type=centres.lens_type,
    )
    seconds["centres"] = time.perf_counter() - t0
    frames, board = board_frames(board_dir, cam)
    inner = tuple(int(x) for x in board["inner_corners_cols_rows"])
    sq = float(board["square_size_m"])
    i, j = np.meshgrid(np.arange(inner[0]), np.arange(inner[1]))
    obj = np.stack([i.ravel() * sq, j.ravel() * sq, np.zeros(i.size)], axis=1)
    corners, missed = {}, []
    t1 = time.perf_counter()
    for label, frame in frames.items():  # the flat field divides by the white image as recorded (mosaic and all)
        found = run["corners"](frame, white, mla, inner, image=label, bayer=bayer)
        if found is None or len(found.per_corner) < 6:
            missed.append(label)
        else:
            corners[label] = found
    seconds["corners"] = time.perf_counter() - t1
    if len(corners) < 3:
        raise ValueError(
            f"the board was found in only {len(corners)} of {len(frames)} frames ({sorted(corners)}); "
            "the calibration needs >= 3"
        )
    t2 = time.perf_counter()
    cal = run["calibration"]([c.points for c in corners.values()], obj, mla, datasheet)
    seconds["calibration"] = time.perf_counter() - t2
    lens_centres = cal.intrinsics.lens_centres_px(mla.micro_image_centres_px)
    points: dict[str, dict[int, dict[str, Any]]] = {}
    for label, c in corners.items():
        p = c.points
        per = {}
        for k in np.unique(p.corner):
            sel = p.corner == k
            if sel.sum() >= 3:
                out = run["points"](cal.intrinsics, lens_centres[p.lens[sel]], p.uv[sel])
                per[int(k)] = {
                    "point_m": out["point"],
                    "beta_m": out["beta_m"],
                    "image_points": int(sel.sum()),
                    "residual_rms_px": out["residual_rms_px"],
                }
        points[label] = per
    seconds["total"] = time.perf_counter() - t0
    return PlenopticLabResult(
        camera=cam,
        datasheet=datasheet,
        centres=centres,
        mla=mla,
        corners=corners,
        calibration=cal,
        object_points=obj,
        points_3d=points,
        missed=missed,
        seconds=seconds,
    )


def _param(value: float, unit: str, sigma: float | None) -> dict[str, Any]:
    return {"value": float(value), "unit": unit, "sigma": None if sigma is None else float(sigma)}


def calibration_record(res: PlenopticLabResult) -> dict[str, Any]:
    """The content of ``plenoptic_calibration.json``."""
    cal, ds = res.calibration, res.datasheet
    I, s = cal.intrinsics, cal.sigma
    z_bar = float(np.mean([t[2] for t in cal.translations]))
    b = float(I.image_distance(z_bar))
    S_v = I.L - b
    # S_v = L − f z/(z − f) at the mean board depth: its σ from those of L and f (l_m enters only β_m)
    sig_sv = math.hypot(s["L"], s["f"] * (z_bar / (z_bar - I.f)) ** 2)
    pitch_m = res.mla.pitch_px * ds.pixel_pitch / (1 + I.l_m / I.L)
    params = {
        "f": _param(I.f, "m", s["f"]),
        "L": _param(I.L, "m", s["L"]),
        "l_m": _param(I.l_m, "m", s["l_m"]),
        "S_v": _param(S_v, "m", sig_sv),
        "beta_m": _param(I.l_m / S_v, "-", abs(I.l_m / S_v) * math.hypot(s["l_m"] / I.l_m, sig_sv / abs(S_v))),
        "pitch": _param(pitch_m, "m", None),
        "micro_image_pitch": _param(res.mla.pitch_px, "px", None),
        "u0": _param(I.principal_point_px[0], "px", s["u0"]),
        "v0": _param(I.principal_point_px[1], "px", s["v0"]),
        "board_depth_mean": _param(z_bar, "m", None),
    }
    for t, f in enumerate(ds.f_MLA):  # the plane each lens type focuses on the sensor (nominal f_MLA)
        sv_t = 1.0 / (1.0 / f - 1.0 / I.l_m)
        params[f"S_v_in_focus_type{t}"] = _param(sv_t, "m", sv_t**2 / I.l_m**2 * s["l_m"])
        params[f"beta_m_in_focus_type{t}"] = _param(I.l_m / sv_t, "-", None)
    D = I.f / ds.f_number
    d = 2 * res.mla.micro_image_radius_px * ds.pixel_pitch
    return {
        "camera": res.camera,
        "method": "Sun et al. 2016 eqs. 1-2 (white-image centres, lattice), eq. 16 per corner, Zhang on eq. 10's "
        "virtual image points, eqs. 17-20 (closed form); bundle adjustment with the thin-lens model",
        "frame": "camera frame as OpenCV's (x right, y down, z forward), origin at the main lens; pixels (u, v) "
        "in OpenCV's convention",
        "parameters": params,
        "micro_image_centres_px": res.centres.centres_px.round(4).tolist(),
        "lens_type": res.centres.lens_type.tolist(),
        "micro_image_radius_px": res.mla.micro_image_radius_px,
        "centre_diagnostics": res.centres.diagnostics,
        "reprojection_px": [
            {k: r[k] for k in ("image", "mean", "max", "rms", "points", "dropped")} for r in cal.reprojection
        ],
        "closed_form_Sun2016": cal.closed_form,
        "f_number_check_eq17": {
            "L_over_D": I.L / D,
            "l_m_over_d": I.l_m / d,
            "D_m": D,
            "d_m": d,
            "relative_difference": (I.L / D) / (I.l_m / d) - 1.0,
        },
        "poses": [
            {"image": im, "rotation": R.tolist(), "translation_m": t.tolist()}
            for im, R, t in zip(cal.images, cal.rotations, cal.translations)
        ],
        "corners": {
            label: {"lambda": c.lam, "corners_found": len(c.per_corner), "image_points": len(c.points.uv)}
            for label, c in res.corners.items()
        },
        "points_3d": {
            label: [[k, *v["point_m"].tolist(), v["beta_m"], v["image_points"]] for k, v in per.items()]
            for label, per in res.points_3d.items()
        },
        "points_3d_columns": ["corner", "x_m", "y_m", "z_m", "beta_m", "image_points"],
        "boards_missed": res.missed,
        "datasheet": ds.to_dict(),
        "notes": cal.notes,
        "seconds": res.seconds,
        "provenance": provenance(),
    }


def write_plenoptic_calibration(res: PlenopticLabResult, path: str | Path) -> Path:
    """Write ``plenoptic_calibration.json`` (:func:`calibration_record`) atomically."""
    from pyrosynth.validation.jobs.render import write_json

    path = Path(path)
    write_json(path, calibration_record(res))
    return path
