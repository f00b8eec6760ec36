"""Scene-file tables for flames, calibration targets and lights (``[[flame]]``, ``[[target]]``, ``[[light]]``).

Each parser takes the table, a location string for messages (``flame 'candle'``) and the
scene file's folder, and returns the world object; :mod:`pyrosynth.scenes.scene_file` registers them.
The README's scene-file section documents every key, its unit and its default.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pyrosynth.scenes.checks import check_keys, choice, integer, number, string, vector
from pyrosynth.scenes.fields import RESAMPLING_METHODS, GridField, SootOptics, resample_field
from pyrosynth.scenes.flames import (
    FLAME_TYPES,
    LaminarFlameModel,
    candle_flame_model,
    ethylene_flame_model,
    sample_flame,
)
from pyrosynth.scenes.flicker import flickering_flame
from pyrosynth.scenes.lights import DirectionalLight, PointLamp, Projector, random_cloud_pattern, spectrum_from_dict
from pyrosynth.scenes.material_tables import material_from_dict
from pyrosynth.scenes.targets import BlackbodyCavity, Checkerboard, celsius_to_kelvin

__all__ = ["POSE_KEYS", "pose_from_table", "soot_from_table", "parse_flame", "parse_target", "parse_light"]

#: Keys that place a plate or target (see :func:`pyrosynth.scenes.objects.resolve_pose`).
POSE_KEYS = {"center", "normal", "up", "facing", "angle_deg", "tilt_axis"}


def pose_from_table(t: dict, where: str) -> dict[str, Any]:
    """Keyword arguments (center, normal, up, facing, angle_deg, tilt_axis) from a table's pose keys."""
    if "normal" in t and "facing" in t:
        raise ValueError(f"{where}: give either 'normal' or 'facing' (with 'angle_deg'), not both")
    if ("angle_deg" in t or "tilt_axis" in t) and "facing" not in t:
        raise ValueError(f"{where}: 'angle_deg' and 'tilt_axis' need 'facing' (the point the angle is measured to, "
                         "normally the camera position)")
    kw: dict[str, Any] = {"center": vector(t, "center", where, "m"),
                          "normal": vector(t, "normal", where, "-", (0.0, -1.0, 0.0)),
                          "up": vector(t, "up", where, "-", (0.0, 0.0, 1.0)),
                          "tilt_axis": vector(t, "tilt_axis", where, "-", (0.0, 0.0, 1.0)),
                          "angle_deg": number(t, "angle_deg", where, "deg", 0.0)}
    if "facing" in t:
        kw["facing"] = vector(t, "facing", where, "m")
    return kw


def soot_from_table(t: dict | None, where: str) -> SootOptics:
    """Soot optics from ``soot = { e_m, alpha, reference_wavelength_nm }`` (all optional)."""
    if t is None:
        return SootOptics()
    check_keys(t, {"e_m", "alpha", "reference_wavelength_nm"}, where)
    return SootOptics(
        e_m=number(t, "e_m", where, "-", 0.26, lo=0.0, hi=1.0, lo_open=True),
        alpha=number(t, "alpha", where, "-", 1.0, lo=0.0, hi=4.0),
        reference_wavelength=number(t, "reference_wavelength_nm", where, "nm", 650.0, lo=100.0, hi=20000.0) * 1e-9,
    )


# ------------------------------------------------------------------------------------ flames

#: Model keys of ``[[flame]]`` → unit (all optional; defaults from the flame type's model function).
_MODEL_KEYS = {
    "flame_height": "m", "base_radius": "m", "max_radius": "m", "stoichiometric_mixture_fraction": "-",
    "sheet_temperature": "K", "fuel_temperature": "K", "ambient_temperature": "K", "envelope_fraction": "-",
    "rich_exponent": "-", "peak_soot_volume_fraction": "-", "soot_window": "-", "soot_inception_height": "-",
    "soot_growth_height": "-", "soot_tip_fraction": "-", "core_length": "-",
}
_FLICKER_KEYS = {"base_flame", "frame", "n_frames", "frame_rate_hz", "frequency_hz", "amplitude", "turbulence",
                 "correlation_length", "convective_speed", "seed"}
_FLAME_COMMON = {"name", "type", "base", "shape", "oversample", "soot", "render_grid"}


def _flame_model(t: dict, where: str, kind: str) -> LaminarFlameModel:
    kw: dict[str, Any] = {}
    for key, unit in _MODEL_KEYS.items():
        if key in t:
            kw[key] = number(t, key, where, unit, lo=0.0)
    if kind == "candle":
        return candle_flame_model(**kw)
    if "fuel_flow_cm3_s" in t:
        kw["fuel_flow_cm3_s"] = number(t, "fuel_flow_cm3_s", where, "cm^3/s", lo=0.0, lo_open=True)
    return ethylene_flame_model(**kw)


def parse_flame(t: dict, where: str, base_dir: Path) -> GridField:
    """A flame GridField from a ``[[flame]]`` table."""
    kind = choice(t, "type", where, FLAME_TYPES)
    allowed = _FLAME_COMMON | set(_MODEL_KEYS)
    if kind != "candle":
        allowed |= {"fuel_flow_cm3_s"}
    if kind == "flickering":
        allowed |= _FLICKER_KEYS
    check_keys(t, allowed, where, {"name", "type"})
    name = string(t, "name", where)
    base = vector(t, "base", where, "m", (0.0, 0.0, 0.0))
    default_shape = [128, 48, 48] if kind == "candle" else [160, 48, 48]
    shape = t.get("shape", default_shape)
    if not isinstance(shape, list) or len(shape) != 3 or any(isinstance(v, bool) or not isinstance(v, int) for v in shape):
        raise ValueError(f"{where}.shape must be [nz, ny, nx], three integers [voxels]; got {shape!r}")
    oversample = integer(t, "oversample", where, 2, lo=1, hi=4)
    soot = soot_from_table(t.get("soot"), f"{where}.soot")
    try:
        if kind == "flickering":
            base_kind = choice(t, "base_flame", where, ("ethylene_coflow", "candle"), "ethylene_coflow")
            if base_kind == "candle" and "fuel_flow_cm3_s" in t:
                raise ValueError("fuel_flow_cm3_s applies to an ethylene base flame only")
            model = _flame_model(t, where, base_kind)
            n_frames = integer(t, "n_frames", where, 8, lo=1, hi=1000)
            field = flickering_flame(
                model, n_frames=n_frames, frames=[integer(t, "frame", where, 0, lo=0, hi=n_frames - 1)],
                frame_rate_hz=number(t, "frame_rate_hz", where, "Hz", 100.0, lo=0.0, lo_open=True),
                frequency_hz=number(t, "frequency_hz", where, "Hz", lo=0.0, lo_open=True) if "frequency_hz" in t else None,
                amplitude=number(t, "amplitude", where, "-", 0.15, lo=0.0, hi=0.5),
                turbulence=number(t, "turbulence", where, "-", 0.3, lo=0.0, hi=2.0),
                correlation_length=number(t, "correlation_length", where, "m", 2e-3, lo=1e-4, hi=0.05),
                convective_speed=number(t, "convective_speed", where, "m/s", 1.0, lo=0.0, hi=20.0, lo_open=True),
                rng=integer(t, "seed", where, 0, lo=0),
                base=base, shape=tuple(shape), oversample=oversample, soot=soot, name=name)[0]
        else:
            field = sample_flame(_flame_model(t, where, kind), base=base, shape=tuple(shape), oversample=oversample,
                                 soot=soot, name=name, kind=kind)
    except ValueError as exc:
        msg = str(exc)
        raise ValueError(msg if msg.startswith(where) else f"{where}: {msg}") from None
    if "render_grid" in t:
        g = t["render_grid"]
        w = f"{where}.render_grid"
        check_keys(g, {"shape", "method"}, w, {"shape"})
        rshape = g["shape"]
        if not isinstance(rshape, list) or len(rshape) != 3 or any(isinstance(v, bool) or not isinstance(v, int) for v in rshape):
            raise ValueError(f"{w}.shape must be [nz, ny, nx], three integers [voxels]; got {rshape!r}")
        field = resample_field(field, bounds_min=field.bounds_min, bounds_max=field.bounds_max, shape=tuple(rshape),
                               method=choice(g, "method", w, RESAMPLING_METHODS, "average"))
    return field


# ----------------------------------------------------------------------------------- targets


def parse_target(t: dict, where: str, base_dir: Path) -> BlackbodyCavity | Checkerboard:
    """A calibration target from a ``[[target]]`` table."""
    kind = choice(t, "type", where, ("blackbody_cavity", "checkerboard"))
    if kind == "blackbody_cavity":
        allowed = {"name", "type", "setpoint_degC", "temperature", "aperture_diameter", "cavity_diameter",
                   "cavity_depth", "wall_emissivity", "effective_emissivity"} | POSE_KEYS
        check_keys(t, allowed, where, {"name", "type", "center"})
        if ("setpoint_degC" in t) == ("temperature" in t):
            raise ValueError(f"{where}: give exactly one of 'setpoint_degC' [degC] or 'temperature' [K]")
        setpoint = number(t, "setpoint_degC", where, "degC") if "setpoint_degC" in t else None
        T = celsius_to_kelvin(setpoint, f"{where}.setpoint_degC") if setpoint is not None else \
            number(t, "temperature", where, "K", lo=0.0, lo_open=True)
        kw: dict[str, Any] = {}
        for key in ("aperture_diameter", "cavity_diameter", "cavity_depth"):
            if key in t:
                kw[key] = number(t, key, where, "m", lo=0.0, lo_open=True)
        if "wall_emissivity" in t:
            kw["wall_emissivity"] = number(t, "wall_emissivity", where, "-", lo=0.0, hi=1.0, lo_open=True)
        if "effective_emissivity" in t:
            kw["effective_emissivity"] = number(t, "effective_emissivity", where, "-", lo=0.0, hi=1.0, lo_open=True)
        return BlackbodyCavity(name=string(t, "name", where), temperature=T, setpoint_degC=setpoint,
                               **pose_from_table(t, where), **kw)
    allowed = {"name", "type", "inner_corners", "square_size", "margin", "temperature", "white", "black"} | POSE_KEYS
    check_keys(t, allowed, where, {"name", "type", "center", "square_size"})
    ic = t.get("inner_corners", [22, 10])
    if not isinstance(ic, list) or len(ic) != 2 or any(isinstance(v, bool) or not isinstance(v, int) for v in ic):
        raise ValueError(f"{where}.inner_corners must be [cols, rows], two integers; got {ic!r}")
    return Checkerboard(
        name=string(t, "name", where), inner_corners=tuple(ic),
        square_size=number(t, "square_size", where, "m", lo=0.0, lo_open=True),
        margin=number(t, "margin", where, "m", lo=0.0) if "margin" in t else None,
        temperature=number(t, "temperature", where, "K", 293.15, lo=0.0, lo_open=True),
        white=material_from_dict(t.get("white", "white_paper"), f"{where}.white"),
        black=material_from_dict(t.get("black", "black_toner"), f"{where}.black"),
        **pose_from_table(t, where),
    )


# ------------------------------------------------------------------------------------ lights


def _pattern(t: Any, where: str) -> tuple[Any, dict]:
    check_keys(t, {"type", "resolution", "feature_size_px", "fill", "seed"}, where, {"type"})
    kind = choice(t, "type", where, ("random_cloud", "uniform"))
    res = t.get("resolution", [256, 192])
    if not isinstance(res, list) or len(res) != 2 or any(isinstance(v, bool) or not isinstance(v, int) for v in res):
        raise ValueError(f"{where}.resolution must be [cols, rows], two integers [px]; got {res!r}")
    if kind == "uniform":
        extra = sorted(set(t) - {"type", "resolution"})
        if extra:
            raise ValueError(f"{where}: key(s) {extra} do not apply to a uniform pattern")
        import numpy as np

        return np.ones((res[1], res[0])), {"type": "uniform", "resolution": res}
    fs = number(t, "feature_size_px", where, "px", 4.0, lo=0.5, hi=1000.0)
    fill = number(t, "fill", where, "-", 0.5, lo=0.0, hi=1.0, lo_open=True, hi_open=True)
    seed = integer(t, "seed", where, 0, lo=0)
    return (random_cloud_pattern(tuple(res), feature_size_px=fs, fill=fill, rng=seed),
            {"type": "random_cloud", "resolution": res, "feature_size_px": fs, "fill": fill, "seed": seed})


def parse_light(t: dict, where: str, base_dir: Path) -> PointLamp | DirectionalLight | Projector:
    """A light from a ``[[light]]`` table."""
    kind = choice(t, "type", where, ("point", "directional", "projector"))
    spectrum_key = {"spectrum"}
    if kind == "point":
        check_keys(t, {"name", "type", "position", "radiant_flux"} | spectrum_key, where,
                   {"name", "type", "position", "radiant_flux", "spectrum"})
        return PointLamp(name=string(t, "name", where), position=vector(t, "position", where, "m"),
                         radiant_flux=number(t, "radiant_flux", where, "W", lo=0.0, lo_open=True),
                         spectrum=spectrum_from_dict(t["spectrum"], f"{where}.spectrum"))
    if kind == "directional":
        check_keys(t, {"name", "type", "direction", "irradiance"} | spectrum_key, where,
                   {"name", "type", "direction", "irradiance", "spectrum"})
        return DirectionalLight(name=string(t, "name", where), direction=vector(t, "direction", where, "-"),
                                irradiance=number(t, "irradiance", where, "W m^-2", lo=0.0, lo_open=True),
                                spectrum=spectrum_from_dict(t["spectrum"], f"{where}.spectrum"))
    check_keys(t, {"name", "type", "position", "look_at", "up", "fov_deg", "radiant_intensity", "pattern"} | spectrum_key,
               where, {"name", "type", "position", "look_at", "fov_deg", "radiant_intensity", "spectrum"})
    pattern, info = _pattern(t.get("pattern", {"type": "random_cloud"}), f"{where}.pattern")
    return Projector(name=string(t, "name", where), position=vector(t, "position", where, "m"),
                     look_at=vector(t, "look_at", where, "m"), up=vector(t, "up", where, "-", (0.0, 0.0, 1.0)),
                     fov_deg=number(t, "fov_deg", where, "deg", lo=0.0, hi=170.0, lo_open=True, hi_open=True),
                     radiant_intensity=number(t, "radiant_intensity", where, "W sr^-1", lo=0.0, lo_open=True),
                     pattern=pattern, pattern_info=info,
                     spectrum=spectrum_from_dict(t["spectrum"], f"{where}.spectrum"))
