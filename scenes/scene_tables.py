"""Scene-file tables for flames, calibration targets and lights (``[[flame]]``, ``[[target]]``, ``[[light]]``).

Each parser takes the table, a location string for messages (``flame 'candle'``) and the
scene file's folder, and returns the world object; :mod:`pyrosynth.scenes.scene_file` registers them.
The README's scene-file section documents every key, its unit and its default.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from pyrosynth.scenes.checks import (
    WORLD_EXTENT_M,
    check_keys,
    folder_name,
    get_choice,
    get_number,
    get_text,
    get_vector,
    grid_memory,
    prefixed,
    wavelength,
)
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
        raise ValueError(
            f"{where}: 'angle_deg' and 'tilt_axis' need 'facing' (the point the angle is measured to, "
            "normally the camera position)"
        )
    kw: dict[str, Any] = {
        "center": get_vector(t, "center", where, "m", low=-WORLD_EXTENT_M, high=WORLD_EXTENT_M),
        "normal": get_vector(t, "normal", where, "-", (0.0, -1.0, 0.0)),
        "up": get_vector(t, "up", where, "-", (0.0, 0.0, 1.0)),
        "tilt_axis": get_vector(t, "tilt_axis", where, "-", (0.0, 0.0, 1.0)),
        "angle_deg": get_number(t, "angle_deg", where, "deg", 0.0),
    }
    if "facing" in t:
        kw["facing"] = get_vector(t, "facing", where, "m")
    return kw


def soot_from_table(t: dict | None, where: str) -> SootOptics:
    """Soot optics from ``soot = { e_m, alpha, reference_wavelength_nm }`` (all optional)."""
    if t is None:
        return SootOptics()
    check_keys(t, {"e_m", "alpha", "reference_wavelength_nm"}, where)
    key = "reference_wavelength_nm"
    ref_nm = wavelength(t[key], f"{where}.{key}", "nm", band=True) if key in t else 650.0
    return SootOptics(
        e_m=get_number(t, "e_m", where, "-", 0.26, low=0.0, high=1.0, low_open=True),
        alpha=get_number(t, "alpha", where, "-", 1.0, low=0.0, high=4.0),
        reference_wavelength=ref_nm * 1e-9,
    )


# ------------------------------------------------------------------------------------ flames

#: Model keys of ``[[flame]]`` → unit (all optional; defaults from the flame type's model function).
_MODEL_KEYS = {
    "flame_height": "m",
    "base_radius": "m",
    "max_radius": "m",
    "stoichiometric_mixture_fraction": "-",
    "sheet_temperature": "K",
    "fuel_temperature": "K",
    "ambient_temperature": "K",
    "envelope_fraction": "-",
    "rich_exponent": "-",
    "peak_soot_volume_fraction": "-",
    "soot_window": "-",
    "soot_inception_height": "-",
    "soot_growth_height": "-",
    "soot_tip_fraction": "-",
    "core_length": "-",
}
_FLICKER_KEYS = {
    "base_flame",
    "frame",
    "n_frames",
    "frame_rate_hz",
    "frequency_hz",
    "amplitude",
    "turbulence",
    "correlation_length",
    "convective_speed",
    "seed",
}
_FLAME_COMMON = {"name", "type", "base", "shape", "oversample", "soot", "render_grid"}


def _flame_model(t: dict, where: str, kind: str) -> LaminarFlameModel:
    kw: dict[str, Any] = {}
    for key, unit in _MODEL_KEYS.items():
        if key in t:
            kw[key] = get_number(t, key, where, unit, low=0.0)
    if kind == "candle":
        return candle_flame_model(**kw)
    if "fuel_flow_cm3_s" in t:
        kw["fuel_flow_cm3_s"] = get_number(t, "fuel_flow_cm3_s", where, "cm^3/s", low=0.0, low_open=True)
    return ethylene_flame_model(**kw)


def parse_flame(t: dict, where: str, base_dir: Path) -> GridField:
    """A flame GridField from a ``[[flame]]`` table."""
    kind = get_choice(t, "type", where, FLAME_TYPES)
    allowed = _FLAME_COMMON | set(_MODEL_KEYS)
    if kind != "candle":
        allowed |= {"fuel_flow_cm3_s"}
    if kind == "flickering":
        allowed |= _FLICKER_KEYS
    check_keys(t, allowed, where, {"name", "type"})
    name = folder_name(t["name"], f"{where}.name")  # names its ground-truth file
    base = get_vector(t, "base", where, "m", (0.0, 0.0, 0.0))
    shape = get_vector(
        t,
        "shape",
        where,
        "voxels",
        (128, 48, 48) if kind == "candle" else (160, 48, 48),
        integer=True,
        low=2,
        high=1024,
    )
    oversample = get_number(t, "oversample", where, "-", integer=True, default=2, low=1, high=4)
    grid_memory(math.prod(shape) * oversample**3, f"{where}: shape {list(shape)} x oversample {oversample}^3")
    soot = soot_from_table(t.get("soot"), f"{where}.soot")
    with prefixed(where):
        if kind == "flickering":
            base_kind = get_choice(t, "base_flame", where, ("ethylene_coflow", "candle"), "ethylene_coflow")
            if base_kind == "candle" and "fuel_flow_cm3_s" in t:
                raise ValueError("fuel_flow_cm3_s applies to an ethylene base flame only")
            model = _flame_model(t, where, base_kind)
            n_frames = get_number(t, "n_frames", where, "-", integer=True, default=8, low=1, high=1000)
            field = flickering_flame(
                model,
                n_frames=n_frames,
                frames=[get_number(t, "frame", where, "-", integer=True, default=0, low=0, high=n_frames - 1)],
                frame_rate_hz=get_number(t, "frame_rate_hz", where, "Hz", 100.0, low=0.0, low_open=True),
                frequency_hz=get_number(t, "frequency_hz", where, "Hz", low=0.0, low_open=True)
                if "frequency_hz" in t
                else None,
                amplitude=get_number(t, "amplitude", where, "-", 0.15, low=0.0, high=0.5),
                turbulence=get_number(t, "turbulence", where, "-", 0.3, low=0.0, high=2.0),
                correlation_length=get_number(t, "correlation_length", where, "m", 2e-3, low=1e-4, high=0.05),
                convective_speed=get_number(
                    t, "convective_speed", where, "m/s", 1.0, low=0.0, high=20.0, low_open=True
                ),
                rng=get_number(t, "seed", where, "-", integer=True, default=0, low=0),
                base=base,
                shape=shape,
                oversample=oversample,
                soot=soot,
                name=name,
            )[0]
        else:
            field = sample_flame(
                _flame_model(t, where, kind),
                base=base,
                shape=shape,
                oversample=oversample,
                soot=soot,
                name=name,
                kind=kind,
            )
    if "render_grid" in t:
        g = t["render_grid"]
        w = f"{where}.render_grid"
        check_keys(g, {"shape", "method"}, w, {"shape"})
        rshape = get_vector(g, "shape", w, "voxels", integer=True)
        field = resample_field(
            field,
            bounds_min=field.bounds_min,
            bounds_max=field.bounds_max,
            shape=rshape,
            method=get_choice(g, "method", w, RESAMPLING_METHODS, "average"),
        )
    return field


# ----------------------------------------------------------------------------------- targets


def parse_target(t: dict, where: str, base_dir: Path) -> BlackbodyCavity | Checkerboard:
    """A calibration target from a ``[[target]]`` table."""
    kind = get_choice(t, "type", where, ("blackbody_cavity", "checkerboard"))
    if kind == "blackbody_cavity":
        allowed = {
            "name",
            "type",
            "setpoint_degC",
            "temperature",
            "aperture_diameter",
            "cavity_diameter",
            "cavity_depth",
            "wall_emissivity",
            "effective_emissivity",
        } | POSE_KEYS
        check_keys(t, allowed, where, {"name", "type", "center"})
        if ("setpoint_degC" in t) == ("temperature" in t):
            raise ValueError(f"{where}: give exactly one of 'setpoint_degC' [degC] or 'temperature' [K]")
        setpoint = get_number(t, "setpoint_degC", where, "degC") if "setpoint_degC" in t else None
        T = (
            celsius_to_kelvin(setpoint, f"{where}.setpoint_degC")
            if setpoint is not None
            else get_number(t, "temperature", where, "K", low=0.0, low_open=True)
        )
        kw: dict[str, Any] = {}
        for key in ("aperture_diameter", "cavity_diameter", "cavity_depth"):
            if key in t:
                kw[key] = get_number(t, key, where, "m", low=0.0, low_open=True)
        if "wall_emissivity" in t:
            kw["wall_emissivity"] = get_number(t, "wall_emissivity", where, "-", low=0.0, high=1.0, low_open=True)
        if "effective_emissivity" in t:
            kw["effective_emissivity"] = get_number(
                t, "effective_emissivity", where, "-", low=0.0, high=1.0, low_open=True
            )
        return BlackbodyCavity(
            name=get_text(t, "name", where), temperature=T, setpoint_degC=setpoint, **pose_from_table(t, where), **kw
        )
    allowed = {"name", "type", "inner_corners", "square_size", "margin", "temperature", "white", "black"} | POSE_KEYS
    check_keys(t, allowed, where, {"name", "type", "center", "square_size"})
    return Checkerboard(
        name=get_text(t, "name", where),
        inner_corners=get_vector(t, "inner_corners", where, "-", (22, 10), 2, integer=True),
        square_size=get_number(t, "square_size", where, "m", low=0.0, low_open=True),
        margin=get_number(t, "margin", where, "m", low=0.0) if "margin" in t else None,
        temperature=get_number(t, "temperature", where, "K", 293.15, low=0.0, low_open=True),
        white=material_from_dict(t.get("white", "white_paper"), f"{where}.white"),
        black=material_from_dict(t.get("black", "black_toner"), f"{where}.black"),
        **pose_from_table(t, where),
    )


# ------------------------------------------------------------------------------------ lights


def _pattern(t: Any, where: str) -> tuple[Any, dict]:
    check_keys(t, {"type", "resolution", "feature_size_px", "fill", "seed"}, where, {"type"})
    kind = get_choice(t, "type", where, ("random_cloud", "uniform"))
    res = list(get_vector(t, "resolution", where, "px", (256, 192), 2, integer=True))
    if kind == "uniform":
        extra = sorted(set(t) - {"type", "resolution"})
        if extra:
            raise ValueError(f"{where}: key(s) {extra} do not apply to a uniform pattern")
        import numpy as np

        return np.ones((res[1], res[0])), {"type": "uniform", "resolution": res}
    fs = get_number(t, "feature_size_px", where, "px", 4.0, low=0.5, high=1000.0)
    fill = get_number(t, "fill", where, "-", 0.5, low=0.0, high=1.0, low_open=True, high_open=True)
    seed = get_number(t, "seed", where, "-", integer=True, default=0, low=0)
    return (
        random_cloud_pattern(tuple(res), feature_size_px=fs, fill=fill, rng=seed),
        {"type": "random_cloud", "resolution": res, "feature_size_px": fs, "fill": fill, "seed": seed},
    )


def parse_light(t: dict, where: str, base_dir: Path) -> PointLamp | DirectionalLight | Projector:
    """A light from a ``[[light]]`` table."""
    kind = get_choice(t, "type", where, ("point", "directional", "projector"))
    spectrum_key = {"spectrum"}
    if kind == "point":
        check_keys(
            t,
            {"name", "type", "position", "radiant_flux"} | spectrum_key,
            where,
            {"name", "type", "position", "radiant_flux", "spectrum"},
        )
        return PointLamp(
            name=get_text(t, "name", where),
            position=get_vector(t, "position", where, "m"),
            radiant_flux=get_number(t, "radiant_flux", where, "W", low=0.0, low_open=True),
            spectrum=spectrum_from_dict(t["spectrum"], f"{where}.spectrum"),
        )
    if kind == "directional":
        check_keys(
            t,
            {"name", "type", "direction", "irradiance"} | spectrum_key,
            where,
            {"name", "type", "direction", "irradiance", "spectrum"},
        )
        return DirectionalLight(
            name=get_text(t, "name", where),
            direction=get_vector(t, "direction", where, "-"),
            irradiance=get_number(t, "irradiance", where, "W m^-2", low=0.0, low_open=True),
            spectrum=spectrum_from_dict(t["spectrum"], f"{where}.spectrum"),
        )
    check_keys(
        t,
        {"name", "type", "position", "look_at", "up", "fov_deg", "radiant_intensity", "pattern"} | spectrum_key,
        where,
        {"name", "type", "position", "look_at", "fov_deg", "radiant_intensity", "spectrum"},
    )
    pattern, info = _pattern(t.get("pattern", {"type": "random_cloud"}), f"{where}.pattern")
    return Projector(
        name=get_text(t, "name", where),
        position=get_vector(t, "position", where, "m"),
        look_at=get_vector(t, "look_at", where, "m"),
        up=get_vector(t, "up", where, "-", (0.0, 0.0, 1.0)),
        fov_deg=get_number(t, "fov_deg", where, "deg", low=0.0, high=170.0, low_open=True, high_open=True),
        radiant_intensity=get_number(t, "radiant_intensity", where, "W sr^-1", low=0.0, low_open=True),
        pattern=pattern,
        pattern_info=info,
        spectrum=spectrum_from_dict(t["spectrum"], f"{where}.spectrum"),
    )
