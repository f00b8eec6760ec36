"""What every camera shares: its name and resolution checks, its pose check, its bands (and filter), its sensor."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pyrosynth.scenes.checks import InputTypeError, folder_name, vector
from pyrosynth.scenes.objects import set_look_at_pose as _look_at_pose
from pyrosynth.sim.physics.spectral import BandSet, SpectralResponse, load_band_set
from pyrosynth.sim.sensor.model import SensorModel
from pyrosynth.sim.sensor.presets import sensor_from_table

__all__ = ["MAX_PIXELS", "camera_name", "camera_resolution", "set_look_at_pose", "bands_from_table", "camera_sensor"]

#: Most pixels a camera may have [px]: 1e8, beyond any camera modelled here (larger is a slip).
MAX_PIXELS = 100_000_000


def camera_name(value: Any) -> str:
    """``value`` as a camera's name, which names its output folder (see :func:`pyrosynth.scenes.checks.folder_name`)."""
    return folder_name(value, "camera name")


def camera_resolution(value: Any, where: str) -> tuple[int, int]:
    """``value`` as a camera's (cols, rows) [px]: two integers >= 1, at most :data:`MAX_PIXELS` in all."""
    cols, rows = vector(value, f"{where} resolution", "px", 2, integer=True, low=1)
    if cols * rows > MAX_PIXELS:
        raise ValueError(f"{where} resolution must be at most {MAX_PIXELS:.0e} pixels; got {cols} x {rows}")
    return cols, rows


def set_look_at_pose(camera: Any) -> None:
    """Validate a frozen camera's ``position``, ``look_at`` and ``up`` [m] and store them as float tuples."""
    _look_at_pose(camera, f"camera {camera.name!r}", "viewing direction", "the camera needs a viewing direction")


def _load_filter(path: Path) -> SpectralResponse:
    bs = load_band_set(path)
    if len(bs) != 1:
        raise ValueError(f"filter file {str(path)!r} must have exactly one transmittance column; got {list(bs.names)}")
    ch = bs.channels[0]
    return SpectralResponse(name=bs.name, wavelength=ch.wavelength, response=ch.response, provenance=bs.provenance)


def bands_from_table(t: dict[str, Any], base_dir: str | Path = ".") -> BandSet:
    """The band set of a camera table: ``bands`` (shipped name or CSV path) times the optional ``filter``."""
    bands_ref = t["bands"]
    if not isinstance(bands_ref, str):  # a bool or number is never a band set's name or file
        raise InputTypeError(f"bands must be a shipped band-set name or a CSV file path (a string); got {bands_ref!r}")
    p = Path(bands_ref)
    bands = load_band_set(bands_ref if not p.suffix else (p if p.is_absolute() else Path(base_dir) / p))
    if "filter" in t:
        if not isinstance(t["filter"], str):
            raise InputTypeError(f"filter must be a CSV file path (a string); got {t['filter']!r}")
        fp = Path(t["filter"])
        bands = bands.with_filter(_load_filter(fp if fp.is_absolute() else Path(base_dir) / fp))
    return bands


def camera_sensor(t: dict[str, Any], where: str) -> SensorModel | None:
    """The sensor of a camera table (``sensor``, with the table's ``f_number`` applied), or None."""
    if "sensor" not in t:
        if "f_number" in t:
            raise ValueError(f"{where}: f_number needs a sensor (the f-number only matters for the sensor model)")
        return None
    s = sensor_from_table(t["sensor"], where)
    return s.with_overrides(f_number=t["f_number"]) if "f_number" in t else s
