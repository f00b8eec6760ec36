"""A lab's stereo NIR recordings, read from session folders and run through the 3D thermometry pipeline.

The lab layout (``docs/stereo.md``; each folder is a recorded session,
:func:`pyrosynth.validation.sessions.recipes.record_session`)::

    LAB/checkerboard/       the board in many poses (session.json names the board's inner corners and square)
    LAB/darks/              dark frames (lens cap on) at >= 3 integration times covering every other session's
    LAB/intensity_series/   frames of scenes of varying intensity (defective-pixel detection)
    LAB/blackbody/          a flat blackbody at set-points (radiometric calibration; optional: without it no
                            temperatures)
    MEASUREMENT/            the object: shots ``projector_on`` and ``projector_off`` (the speckle pair, one
                            integration time) and optionally ``thermal`` (projector off at the thermometry
                            exposure; without it the projector-off frames are measured)

Only ``session.json`` and the raw frames are read (never ``ground_truth/``, ``radiance.exr`` or
``sensor_truth.exr``).  :func:`reconstruct_lab` writes, per measurement folder, ``surface.npz``,
``surface.ply`` and the calibration ``stereo.yml`` into ``OUT/<measurement folder name>/``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from pyrosynth.recon.camera_data import NominalCamera
from pyrosynth.recon.frame_cleanup import FrameCleanup
from pyrosynth.recon.lab_data import BlackbodySeries, Frame
from pyrosynth.recon.registry import active, calibrate_camera
from pyrosynth.recon.stereo_calibration import StereoCalibration, write_stereo_calibration
from pyrosynth.recon.stereo_pipeline import (
    FRAME_CLEANUPS,
    StereoPipeline,
    calibrate_rig,
    reconstruct_surface,
    speckle_image,
    surface_temperature,
)
from pyrosynth.recon.surface_map import SurfaceMap, write_surface_npz, write_surface_ply
from pyrosynth.recon.true_temperature import EmissivityTable
from pyrosynth.sim.io.exr import read_exr
from pyrosynth.sim.io.provenance import provenance
from pyrosynth.sim.physics.spectral import load_band_set
from pyrosynth.validation.lab import calibrator_radiance_temperature, centre_roi, nominal_camera, session_record

__all__ = [
    "LAB_FOLDERS",
    "read_emissivity_table",
    "read_session",
    "rig_camera_names",
    "camera_stack",
    "lab_cleanups",
    "lab_calibration",
    "lab_radiometry",
    "measurement_frame",
    "matching_images",
    "reconstruct_measurement",
    "LabReconstruction",
    "reconstruct_lab",
]

#: Session kind → its folder under LAB (and what it must hold).
LAB_FOLDERS = {
    "checkerboard": "checkerboard",
    "darks": "darks",
    "intensity_series": "intensity_series",
    "blackbody": "blackbody",
}


def read_emissivity_table(spec: str | Path) -> EmissivityTable:
    """An ε(λ, θ) table from the command line: a number (grey, every wavelength and angle) or a ``.npz`` file with
    ``wavelength_m`` (n_λ,), ``angle_deg`` (n_θ,) and ``emissivity`` (n_λ, n_θ)."""
    text = str(spec)
    try:
        eps = float(text)
    except ValueError:
        eps = None
    if eps is not None:
        if not 0 < eps <= 1:
            raise ValueError(f"--emissivity must be within (0, 1] or a .npz table; got {text}")
        return EmissivityTable(
            wavelength=np.array([3e-7, 2e-5]),
            angle=np.deg2rad([0.0, 90.0]),
            emissivity=np.full((2, 2), eps),
            provenance=f"grey ε = {eps:g} (command line)",
        )
    path = Path(text)
    if not path.is_file():
        raise FileNotFoundError(f"emissivity table not found: {text!r} (give a number or a .npz file)")
    with np.load(path, allow_pickle=False) as z:
        missing = [k for k in ("wavelength_m", "angle_deg", "emissivity") if k not in z]
        if missing:
            raise ValueError(f"{text!r}: an emissivity table needs arrays {missing}")
        return EmissivityTable(
            wavelength=z["wavelength_m"],
            angle=np.deg2rad(z["angle_deg"]),
            emissivity=z["emissivity"],
            provenance=f"table {path.name}",
        )


def read_session(folder: str | Path, kind: str) -> dict[str, Any]:
    """``session.json`` of a session folder, checked to be a session of ``kind`` (ValueError naming what is wrong).

    Kinds: ``checkerboard`` (a board record, no dark shots), ``darks`` (only dark shots, >= 3 integration
    times), ``intensity_series`` (>= 3 non-dark frames per camera), ``blackbody`` (set-points),
    ``measurement`` (shots ``projector_on`` and ``projector_off``).
    """
    folder = Path(folder)
    index = session_record(folder, kind, ("shots", "frames"))
    shots, frames = index["shots"], index["frames"]
    labels = {s["label"] for s in shots}
    wrong = f"{str(folder)!r} is not a {kind} session"
    if kind == "checkerboard":
        if not index.get("checkerboards") or any(s["dark"] for s in shots):
            raise ValueError(f"{wrong}: it names no checkerboard (session.json 'checkerboards')")
    elif kind == "darks":
        times = {round(s["integration_time_s"], 12) for s in shots}
        if not all(s["dark"] for s in shots) or len(times) < 3:
            raise ValueError(
                f"{wrong}: it must hold only dark shots at >= 3 integration times; got "
                f"{sum(not s['dark'] for s in shots)} lit shot(s), {len(times)} time(s)"
            )
    elif kind == "intensity_series":
        if sum(not s["dark"] for s in shots) < 1 or sum(not f["dark"] for f in frames) < 3 * len(index["cameras"]):
            raise ValueError(f"{wrong}: it needs >= 3 lit frames per camera")
    elif kind == "blackbody":
        if not any(s["plate_temperatures_K"] for s in shots if not s["dark"]):
            raise ValueError(f"{wrong}: no shot has a blackbody set-point (plate_temperatures_K)")
    elif kind == "measurement":
        missing = sorted({"projector_on", "projector_off"} - labels)
        if missing:
            raise ValueError(f"{wrong}: it has no shot(s) {missing} (the speckle pair)")
    else:
        raise ValueError(f"unknown session kind {kind!r}")
    return index


def rig_camera_names(index: dict[str, Any]) -> tuple[str, str]:
    """(left, right) camera names of a session's stereo rig (``session.json`` camera records)."""
    roles = {c.get("rig", {}).get("role"): c["name"] for c in index["cameras"]}
    if "left" not in roles or "right" not in roles:
        raise ValueError(
            f"the session's cameras {[c['name'] for c in index['cameras']]} are not a stereo rig "
            "(no left and right roles)"
        )
    return roles["left"], roles["right"]


def _camera_record(index: dict[str, Any], camera: str) -> dict[str, Any]:
    for c in index["cameras"]:
        if c["name"] == camera:
            return c
    raise ValueError(f"the session has no camera {camera!r}; cameras are {[c['name'] for c in index['cameras']]}")


def camera_stack(
    folder: str | Path, index: dict[str, Any], camera: str, shot: str | None = None, *, channel: str | None = None
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Raw frames of ``camera`` (one shot, or all) as (n, rows, cols) [DN], their integration times [s] and the
    last frame's header (bit depth)."""
    folder = Path(folder)
    recs = [f for f in index["frames"] if f["camera"] == camera and (shot is None or f["shot"] == shot)]
    if not recs:
        raise ValueError(
            f"session {str(folder)!r} has no frames of camera {camera!r}" + (f" in shot {shot!r}" if shot else "")
        )
    images, header = [], {}
    for f in recs:
        path = folder / f["file"]
        if not path.is_file():
            raise FileNotFoundError(f"frame file missing: {str(path)!r}")
        ch, header = read_exr(path)
        name = channel or next(iter(ch))
        images.append(np.asarray(ch[name], np.float64))
    return np.stack(images), np.array([f["integration_time_s"] for f in recs], float), header


def lab_cleanups(
    lab: str | Path, cameras: tuple[str, ...], pipeline: StereoPipeline | None = None
) -> dict[str, FrameCleanup]:
    """Each camera's defective pixels (intensity series) and dark model (darks), with the pipeline's clean-up."""
    pipeline = pipeline or StereoPipeline()
    fit = active(FRAME_CLEANUPS)[pipeline.cleanup].function
    lab = Path(lab)
    darks_dir, series_dir = lab / LAB_FOLDERS["darks"], lab / LAB_FOLDERS["intensity_series"]
    darks, series = read_session(darks_dir, "darks"), read_session(series_dir, "intensity_series")
    out = {}
    for cam in cameras:
        d, t, _ = camera_stack(darks_dir, darks, cam)
        s_all, _, _ = camera_stack(series_dir, series, cam)
        lit = [f for f in series["frames"] if f["camera"] == cam]
        s = s_all[[k for k, f in enumerate(lit) if not f["dark"]]]
        out[cam] = fit(s, d, t, **pipeline.cleanup_options)
    return out


def lab_calibration(
    lab: str | Path, cleanups: Mapping[str, FrameCleanup], pipeline: StereoPipeline | None = None
) -> StereoCalibration:
    """The rig's calibration from ``LAB/checkerboard`` (each pose's frames averaged and cleaned)."""
    folder = Path(lab) / LAB_FOLDERS["checkerboard"]
    index = read_session(folder, "checkerboard")
    left, right = rig_camera_names(index)
    board = index["checkerboards"][0]
    images: dict[str, dict[str, np.ndarray]] = {}
    for cam in (left, right):
        images[cam] = {}
        for shot in index["shots"]:
            stack, t, _ = camera_stack(folder, index, cam, shot["label"])
            images[cam][shot["label"]] = cleanups[cam].net(stack.mean(axis=0), float(t[0]))
    size = tuple(_camera_record(index, left)["resolution_px"])
    return calibrate_rig(
        images[left],
        images[right],
        tuple(board["inner_corners_cols_rows"]),
        float(board["square_size_m"]),
        size,
        pipeline,
    )


def lab_radiometry(
    lab: str | Path,
    camera: str,
    cleanup: FrameCleanup,
    *,
    model: str = "ew3",
    plate: str = "blackbody",
    roi_fraction: float = 0.5,
    nominal: NominalCamera | None = None,
    calibrator_emissivity: float = 1.0,
    setpoints: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[dict[str, Any], Any] | None:
    """The camera's radiometric calibration from ``LAB/blackbody`` and the nominal camera it is fitted for; None
    when the lab has no blackbody session.

    Per set-point shot: the mean of the central ``roi_fraction`` of the cleaned frames.  The calibration
    temperatures are the radiance temperatures of a grey calibrator of ``calibrator_emissivity`` [-] at the
    set-points (:func:`pyrosynth.validation.lab.calibrator_radiance_temperature`); ``setpoints`` maps the
    session's set-points [K] to the ones the lab typed (default: as recorded).  ``nominal``: the camera's data
    sheet as the lab has it (default: the nominal band set the session names).
    """
    folder = Path(lab) / LAB_FOLDERS["blackbody"]
    if not (folder / "session.json").exists():
        return None
    index = read_session(folder, "blackbody")
    rec = _camera_record(index, camera)
    if nominal is None:
        nominal = nominal_camera(SimpleNamespace(name=camera, bands=load_band_set(rec["band_set"])))
    ch = rec["channels"][0]
    temps, times, sig, dark = [], [], [], []
    for shot in index["shots"]:
        if shot["dark"] or plate not in shot["plate_temperatures_K"]:
            continue
        stack, t, _ = camera_stack(folder, index, camera, shot["label"])
        roi = centre_roi(stack.shape[1:], roi_fraction)
        sig.append(cleanup.restore(stack.mean(axis=0))[roi].mean())
        dark.append(cleanup.restore(cleanup.dark.dark_frame(float(t[0])))[roi].mean())
        temps.append(shot["plate_temperatures_K"][plate])
        times.append(float(t[0]))
    if not temps:
        raise ValueError(f"{str(folder)!r} holds no shot of a plate named {plate!r}")
    typed = np.array(temps) if setpoints is None else np.asarray(setpoints(np.array(temps)), float)
    series = BlackbodySeries(
        temperature=calibrator_radiance_temperature(typed, calibrator_emissivity, nominal[ch]),
        integration_time=np.array(times),
        signals={ch: np.array(sig)},
        dark={ch: np.array(dark)},
    )
    return calibrate_camera(model, series, nominal, channels=(ch,)), nominal


def measurement_frame(
    folder: str | Path, index: dict[str, Any], camera: str, cleanup: FrameCleanup, channel: str
) -> Frame:
    """The cleaned thermometry frame of ``camera``: the mean of the ``thermal`` shot (else of ``projector_off``)."""
    shot = "thermal" if any(s["label"] == "thermal" for s in index["shots"]) else "projector_off"
    stack, t, header = camera_stack(folder, index, camera, shot)
    bits = header.get("bit_depth")
    return cleanup.frame(
        stack.mean(axis=0),
        float(t[0]),
        channel=channel,
        saturation_dn=None if bits is None else float(2 ** int(bits) - 1),
    )


def matching_images(
    folder: str | Path, index: dict[str, Any], camera: str, cleanup: FrameCleanup, what: str = "speckle"
) -> tuple[np.ndarray, np.ndarray]:
    """The image ``camera`` is matched on and the noise of each pixel [DN]: ``"speckle"`` (projector on minus off,
    :func:`pyrosynth.recon.stereo_pipeline.speckle_image`) or ``"thermal"`` (the projector-off frames alone: the
    object's own emission, what a rig without a projector has)."""
    off, t_off, _ = camera_stack(folder, index, camera, "projector_off")
    if what == "thermal":
        noise = np.sqrt(cleanup.restore(off.var(axis=0, ddof=1) / len(off)))
        return cleanup.net(off.mean(axis=0), float(t_off[0])), noise
    if what != "speckle":
        raise ValueError(f"matching images must be 'speckle' or 'thermal'; got {what!r}")
    on, t_on, _ = camera_stack(folder, index, camera, "projector_on")
    if not np.allclose(t_on, t_on[0]) or not np.allclose(t_off, t_on[0]):
        raise ValueError(f"{str(folder)!r}: the projector on and off frames must share one integration time")
    return speckle_image(on, off, float(t_on[0]), cleanup)


def reconstruct_measurement(
    folder: str | Path,
    calibration: StereoCalibration,
    cleanups: Mapping[str, FrameCleanup],
    pipeline: StereoPipeline | None = None,
    *,
    radiometry: tuple | None = None,
    emissivity: EmissivityTable | Mapping[int, EmissivityTable] | None = None,
    regions: Callable[[Path], np.ndarray] | np.ndarray | None = None,
    match_on: str = "speckle",
) -> tuple[SurfaceMap, Any]:
    """The surface of one measurement session and its correspondences, with temperatures when ``radiometry``
    (from :func:`lab_radiometry`) and ``emissivity`` are given (``regions``: a label map, or a function of the
    measurement folder giving one, for one table per region); ``match_on``: see :func:`matching_images`."""
    folder = Path(folder)
    index = read_session(folder, "measurement")
    left, right = rig_camera_names(index)
    pipeline = pipeline or StereoPipeline()
    (L, nL), (R, nR) = (matching_images(folder, index, cam, cleanups[cam], match_on) for cam in (left, right))
    surface, corr = reconstruct_surface(L, R, calibration, pipeline, left_noise=nL, right_noise=nR)
    if radiometry is not None and emissivity is not None:
        models, nominal = radiometry
        frame = measurement_frame(folder, index, left, cleanups[left], nominal.channels[0].name)
        labels = regions(folder) if callable(regions) else regions
        surface = surface_temperature(
            surface,
            frame,
            nominal,
            models,
            emissivity,
            regions=labels,
            method=pipeline.temperature_method,
            unmeasured=cleanups[left].defective,
        )
    return surface, corr


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class LabReconstruction:
    """What :func:`reconstruct_lab` did: the written files per measurement, and the lab models it used."""

    files: dict[str, dict[str, Path]]
    calibration: StereoCalibration
    cleanups: Mapping[str, FrameCleanup]
    radiometry: tuple | None
    correspondences: dict[str, Any]
    seconds: dict[str, float]


def reconstruct_lab(
    lab: str | Path,
    measurements: list[str | Path],
    out: str | Path,
    *,
    pipeline: StereoPipeline | None = None,
    emissivity: EmissivityTable | Mapping[int, EmissivityTable] | None = None,
    regions: Any = None,
    calibration_model: str = "ew3",
    match_on: str = "speckle",
    radiometry_options: Mapping[str, Any] | None = None,
    say: Callable[[str], None] | None = None,
) -> LabReconstruction:
    """Clean-up, calibration (once) and every measurement's surface; files in ``OUT/<measurement name>/``
    (``surface.npz``, ``surface.ply``, ``stereo.yml``) and ``OUT/stereo.yml``.

    Every input is read and checked before anything is written.  ``radiometry_options``: keywords of
    :func:`lab_radiometry` (``nominal``, ``calibrator_emissivity``, ``setpoints``, ``plate``).
    """
    tell = say or (lambda _m: None)
    pipeline = pipeline or StereoPipeline()
    lab, out = Path(lab), Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out must be a folder; {str(out)!r} is a file")
    folders = [Path(m) for m in measurements]
    if not folders:
        raise ValueError("give at least one measurement folder")
    names = [f.name for f in folders]
    if len(set(names)) != len(names):
        raise ValueError(f"measurement folders must have distinct names (outputs go to OUT/<name>/); got {names}")
    indices = [read_session(f, "measurement") for f in folders]
    cb = read_session(lab / LAB_FOLDERS["checkerboard"], "checkerboard")
    left, right = rig_camera_names(cb)
    for f, idx in zip(folders, indices):
        if rig_camera_names(idx) != (left, right):
            raise ValueError(
                f"{str(f)!r} was recorded with cameras {rig_camera_names(idx)}, the checkerboard with {(left, right)}"
            )
    if emissivity is not None and not (lab / LAB_FOLDERS["blackbody"] / "session.json").is_file():
        raise FileNotFoundError(
            f"true temperatures need the radiometric calibration: no "
            f"{str(lab / LAB_FOLDERS['blackbody'] / 'session.json')!r}"
        )
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    tell("frame clean-up (intensity series, darks)")
    cleanups = lab_cleanups(lab, (left, right), pipeline)
    tell("stereo calibration (checkerboard)")
    calibration = lab_calibration(lab, cleanups, pipeline)
    radiometry = (
        lab_radiometry(lab, left, cleanups[left], model=calibration_model, **dict(radiometry_options or {}))
        if emissivity is not None
        else None
    )
    seconds["calibration"] = time.perf_counter() - t0
    surfaces, corrs = [], {}
    for f in folders:
        tell(f"surface of {f.name}")
        t0 = time.perf_counter()
        surface, corrs[f.name] = reconstruct_measurement(
            f,
            calibration,
            cleanups,
            pipeline,
            radiometry=radiometry,
            emissivity=emissivity,
            regions=regions,
            match_on=match_on,
        )
        seconds[f.name] = time.perf_counter() - t0
        meta = {
            "measurement": str(f),
            "lab": str(lab),
            "matched_on": match_on,
            "calibration_rms_px": calibration.rms_px,
            "calibration_views": len(calibration.details.get("stereo_views", ())),
            "calibration_rejected_views": {
                side: sorted(calibration.details.get(side, {}).get("rejected", {})) for side in ("left", "right")
            },
            "radiometric_calibration": calibration_model if radiometry else None,
            "seconds": seconds[f.name],
            "provenance": provenance(),
        }
        surfaces.append((f.name, replace(surface, metadata={**surface.metadata, **meta})))
    files: dict[str, dict[str, Path]] = {}
    for name, surface in surfaces:  # everything computed: now write
        folder = out / name
        folder.mkdir(parents=True, exist_ok=True)
        files[name] = {
            "surface.npz": write_surface_npz(folder / "surface.npz", surface),
            "surface.ply": write_surface_ply(folder / "surface.ply", surface),
            "stereo.yml": write_stereo_calibration(folder / "stereo.yml", calibration),
        }
    write_stereo_calibration(out / "stereo.yml", calibration)
    return LabReconstruction(
        files=files,
        calibration=calibration,
        cleanups=cleanups,
        radiometry=radiometry,
        correspondences=corrs,
        seconds=seconds,
    )
