"""The lab's view of rendered data: turns recorded frames into ``recon``'s input types.

Only what a lab would have crosses this line: raw frames (``frame_NNNN.exr``,
``raw.exr``), the settings it chose (integration time, blackbody set-points, stage
angles) and nominal camera data (datasheet band responses, the effective wavelengths
it would use).  Noise-free radiance, ``sensor_truth.exr``, ``ground_truth.exr`` and
scene records are never read here.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.recon.camera_data import NominalCamera, NominalChannel
from pyrosynth.recon.lab_data import BlackbodySeries, Frame
from pyrosynth.sim.io.exr import read_exr

__all__ = [
    "nominal_camera",
    "calibrator_radiance_temperature",
    "read_frame",
    "session_record",
    "session_frames",
    "blackbody_series",
    "dark_levels",
    "roi_mean",
    "centre_roi",
    "EFFECTIVE_WAVELENGTHS",
]

#: Effective wavelengths a lab would type for Wien-form formulas [m]: the light-field
#: paper's 610/530/460 nm for R/G/B; NIR: a nominal 1.55 µm InGaAs value unless given.
EFFECTIVE_WAVELENGTHS = {"R": 610e-9, "G": 530e-9, "B": 460e-9, "NIR": 1.55e-6}


def nominal_camera(camera: Any, effective_wavelengths: dict[str, float] | None = None) -> NominalCamera:
    """``camera``'s band set as ``recon`` takes it, with the effective wavelengths a lab types.

    The bands are passed as they are: right for a real lab's data-sheet band file, but for a rendered camera
    they are the rendering bands themselves (exact knowledge). Validation cases use
    :meth:`pyrosynth.validation.knowledge.LabKnowledge.nominal_camera`, which derives a data sheet instead.
    """
    eff = {**EFFECTIVE_WAVELENGTHS, **(effective_wavelengths or {})}
    channels = tuple(
        NominalChannel(
            name=ch.name,
            wavelength=ch.wavelength,
            response=ch.response,
            effective_wavelength=eff.get(ch.name, float(ch.peak_wavelength)),
        )
        for ch in camera.bands.channels
    )
    return NominalCamera(name=camera.name, channels=channels)


def calibrator_radiance_temperature(setpoints_K: np.ndarray, emissivity: float, channel: NominalChannel) -> np.ndarray:
    """What a lab enters for a grey calibrator of stated ``emissivity`` [-] at ``setpoints_K`` [K]: the radiance
    temperature T_R with L_b(T_R) = ε L_b(T) in ``channel``'s nominal band [K] (the set-points when ε = 1)."""
    T = np.asarray(setpoints_K, float)
    if emissivity == 1.0:
        return T
    return np.asarray(channel.band_temperature(emissivity * channel.band_radiance(T)), float)


def session_record(folder: str | Path, kind: str, keys: tuple[str, ...] = ("shots", "frames", "cameras")) -> dict:
    """``session.json`` of a session folder (the lab layout, docs/validation.md), holding ``keys``.

    FileNotFoundError when the folder has none; ValueError when it is not a session record.  Each lab reader then
    checks that the session is of its ``kind`` (the word its messages use).
    """
    path = Path(folder) / "session.json"
    if not path.is_file():
        raise FileNotFoundError(f"{kind} session not found: no {str(path)!r}")
    try:
        index = json.loads(path.read_text(encoding="utf-8"))
        for key in keys:
            index[key]  # noqa: B018 - keys every session record of this kind has
    except (json.JSONDecodeError, KeyError, TypeError):
        raise ValueError(f"{str(path)!r} is not a session record ({', '.join(keys)})") from None
    return index


def read_frame(path: str | Path, *, dark: dict[str, np.ndarray] | None = None) -> Frame:
    """A raw frame file as a :class:`pyrosynth.recon.lab_data.Frame` (integration time and ADC maximum from its header)."""
    channels, meta = read_exr(path)
    t = meta.get("integration_time_s")
    if t is None:
        raise ValueError(f"{str(path)!r} is not a raw frame (no integration_time_s in its header)")
    bits = meta.get("bit_depth")
    sat = 2 ** int(bits) - 1 if bits is not None else None  # the datasheet's ADC range
    signals = {k: v.astype(np.float64) for k, v in channels.items()}
    return Frame(
        signals=signals, integration_time=float(t), dark=dark, saturation_dn=float(sat) if sat is not None else None
    )


def session_frames(session_dir: str | Path, camera: str) -> list[dict[str, Any]]:
    """The frame records of one camera in a recorded session (file, shot, integration time, set-points, dark).

    The set-point temperatures are what the lab typed into its blackbody controller.
    """
    session_dir = Path(session_dir)
    doc = json.loads((session_dir / "session.json").read_text(encoding="utf-8"))
    out = []
    for f in doc["frames"]:
        if f["camera"] == camera:
            out.append(
                {
                    "file": session_dir / f["file"],
                    "shot": f["shot"],
                    "integration_time_s": f["integration_time_s"],
                    "dark": f["dark"],
                    "setpoints_K": f["plate_temperatures_K"],
                }
            )
    return out


def centre_roi(shape: tuple[int, int], fraction: float = 0.5) -> tuple[slice, slice]:
    """The central ``fraction`` of an image (the region a lab marks on a cavity image)."""
    rows, cols = shape
    dr, dc = max(1, int(rows * fraction / 2)), max(1, int(cols * fraction / 2))
    return slice(rows // 2 - dr, rows // 2 + dr), slice(cols // 2 - dc, cols // 2 + dc)


def roi_mean(values: np.ndarray, roi: Any = None, mask: np.ndarray | None = None) -> float:
    """Mean over a region (slices or boolean mask) ignoring NaN."""
    v = values if roi is None else values[roi]
    if mask is not None:
        v = v[mask if roi is None else mask[roi]]
    return float(np.nanmean(v))


def dark_levels(dark_session_dir: str | Path, camera: str, roi: Any = None) -> dict[float, dict[str, float]]:
    """Mean dark signal per integration time [s] → channel → DN, from a dark session."""
    acc: dict[float, dict[str, list[float]]] = {}
    for rec in session_frames(dark_session_dir, camera):
        if not rec["dark"]:
            continue
        channels, _ = read_exr(rec["file"])
        d = acc.setdefault(round(rec["integration_time_s"], 12), {})
        for k, v in channels.items():
            d.setdefault(k, []).append(roi_mean(v.astype(np.float64), roi))
    return {t: {k: float(np.mean(v)) for k, v in ch.items()} for t, ch in acc.items()}


def blackbody_series(
    session_dir: str | Path,
    camera: str,
    *,
    plate: str = "blackbody",
    roi: Any = None,
    darks: dict[float, dict[str, float]] | None = None,
) -> BlackbodySeries:
    """A blackbody set-point series from a recorded session: mean raw signal over ``roi`` and frames per shot.

    ``darks`` (from :func:`dark_levels`) gives the dark signal at each integration time; without
    it the series has no dark term (the calibration fit then absorbs the offset).
    """
    shots: dict[str, dict[str, Any]] = {}
    for rec in session_frames(session_dir, camera):
        if rec["dark"] or plate not in rec["setpoints_K"]:
            continue
        channels, _ = read_exr(rec["file"])
        s = shots.setdefault(rec["shot"], {"T": rec["setpoints_K"][plate], "t": rec["integration_time_s"], "sig": {}})
        for k, v in channels.items():
            s["sig"].setdefault(k, []).append(roi_mean(v.astype(np.float64), roi))
    if not shots:
        raise ValueError(f"session {str(session_dir)!r} holds no frames of plate {plate!r} for camera {camera!r}")
    order = sorted(shots.values(), key=lambda s: (s["T"], s["t"]))
    names = list(order[0]["sig"])
    signals = {k: np.array([np.mean(s["sig"][k]) for s in order]) for k in names}
    dark = None
    if darks is not None:
        dark = {}
        for k in names:
            vals = []
            for s in order:
                key = round(s["t"], 12)
                if key not in darks:
                    raise ValueError(f"no dark frames at integration time {s['t']!r} s for camera {camera!r}")
                vals.append(darks[key][k])
            dark[k] = np.array(vals)
    return BlackbodySeries(
        temperature=np.array([s["T"] for s in order]),
        integration_time=np.array([s["t"] for s in order]),
        signals=signals,
        dark=dark,
    )
