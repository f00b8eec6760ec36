"""Calibration sessions stored once per dataset (``[dataset] sessions = [...]``).

Each session records, for every camera of the dataset that has a sensor model, what a
lab would take once per campaign, through :func:`pyrosynth.validation.sessions.recipes.record_session`, into
``DIR/calibration/<session>/<camera>/`` (one recorded session per camera, since cameras
have their own exposures):

==============  =============================================================================
``darks``       dark frames at 1/4, 1/2, 1 and 2 × the camera's integration time (``frames``, default 8)
``blackbody``   a flat blackbody filling the view at set-points (``setpoints_degC``; default
                800–1000 °C every 50 °C for visible cameras, 250–450 °C for NIR ones) at the
                camera's integration time, or at ``levels`` of the ADC range
``white``       white images: a PTFE diffuser (``white_diffuser``) 0.3 m away filling the view,
                under uniform 3000 K tungsten light of 10 W m⁻² (as the ``white_plate`` preset)
``checkerboard``  views of the 22×10 board lit by a tungsten lamp in ``poses`` seeded poses (default 8),
                  seen by all sensor cameras at once (stereo calibration), into ``calibration/checkerboard/``
==============  =============================================================================

A session entry is a name or a table ``{ name = "blackbody", setpoints_degC = [...], frames = 4 }``.
A session is complete when its folder exists: it is published in one rename.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from pyrosynth.scenes.checks import InputTypeError, check_keys, number, vector

__all__ = ["render_session", "session_entries", "SESSION_PARAMS"]

#: Session name → its allowed parameters.
SESSION_PARAMS: dict[str, set[str]] = {
    "darks": {"frames", "integration_times_s"},
    "blackbody": {"frames", "setpoints_degC", "levels", "spp"},
    "white": {"frames", "spp"},
    "checkerboard": {"frames", "spp", "poses", "integration_time_s", "distance"},
}


def session_entries(entries: list[Any]) -> list[tuple[str, dict[str, Any]]]:
    """(name, params) of every session entry, validated."""
    out = []
    for i, e in enumerate(entries):
        if isinstance(e, str):
            name, params = e, {}
        elif isinstance(e, dict):
            params = dict(e)
            name = params.pop("name", None)
        else:
            raise InputTypeError(f"dataset.sessions[{i}] must be a session name or a table; got {e!r}")
        if not isinstance(name, str):
            raise InputTypeError(f"dataset.sessions[{i}] name must be one of {sorted(SESSION_PARAMS)}; got {name!r}")
        if name not in SESSION_PARAMS:
            raise ValueError(f"dataset.sessions[{i}]: unknown session {name!r}; available: {sorted(SESSION_PARAMS)}")
        where = f"dataset.sessions[{i}] ({name})"
        check_keys(params, SESSION_PARAMS[name], where)
        _check_values(params, where)
        out.append((name, params))
    names = [n for n, _ in out]
    if len(set(names)) != len(names):
        raise ValueError(f"dataset.sessions lists a session twice: {names}")
    return out


def _check_values(params: dict[str, Any], where: str) -> None:
    """Range checks of session parameters, so that a bad value fails before anything is rendered."""
    counts = {"frames": "frames", "spp": "samples per pixel", "poses": "poses"}
    for key, unit in counts.items():
        if key in params:
            number(params[key], f"{where}: {key}", unit, integer=True, low=1)
    scalar = {"distance": ("m", 0.0, 100.0), "integration_time_s": ("s", 0.0, 10.0)}
    for key, (unit, lo, hi) in scalar.items():
        if key in params:
            number(params[key], f"{where}: {key}", unit, low=lo, high=hi, low_open=True)
    lists = {
        "integration_times_s": ("s", {"low": 0.0, "high": 10.0, "low_open": True}),
        "setpoints_degC": ("degC", {"low": -273.15, "low_open": True}),
        "levels": ("of the ADC range", {"low": 0.0, "high": 1.0, "low_open": True, "high_open": True}),
    }
    for key, (unit, limits) in lists.items():
        if key in params:
            vector(params[key], f"{where}: {key}", unit, None, **limits)


def _is_visible(camera: Any) -> bool:
    return camera.bands.support[1] < 1.0e-6


def render_session(
    name: str, params: dict[str, Any], cameras: tuple, folder: str | Path, *, seed: int = 0
) -> list[str]:
    """Record session ``name`` for every camera with a sensor into ``folder/<camera>/``; returns the files
    written (relative to ``folder``)."""
    from pyrosynth.validation.sessions.recipes import (
        blackbody_session,
        dark_session,
        flat_blackbody_scene,
        record_session,
    )

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    frames = int(params.get("frames", 8 if name == "darks" else 4))
    if name == "checkerboard":  # all cameras at once: stereo calibration needs simultaneous views
        from pyrosynth.validation.sessions.recipes import checkerboard_scene, checkerboard_session

        cams = tuple(c for c in cameras if getattr(c, "sensor", None) is not None)
        if cams:
            scene = checkerboard_scene(
                cams, distance=float(params.get("distance", 0.55)), spp=int(params.get("spp", 16)), seed=seed
            )
            t = params.get("integration_time_s")
            session = checkerboard_session(
                scene,
                int(params.get("poses", 8)),
                frames=int(params.get("frames", 1)),
                integration_time=float(t) if t is not None else None,
                rng=seed,
            )
            record_session(session, folder, timestamp=False)  # a dataset: same spec, same bytes
        return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())
    for cam in cameras:
        if getattr(cam, "sensor", None) is None:
            continue
        t = cam.sensor.integration_time
        if name == "darks":
            times = tuple(params.get("integration_times_s", (t / 4, t / 2, t, 2 * t)))
            scene = flat_blackbody_scene((cam,), seed=seed)
            session = dark_session(scene, times, frames=frames, name=f"darks_{cam.name}")
        elif name == "blackbody":
            default = (800.0, 850.0, 900.0, 950.0, 1000.0) if _is_visible(cam) else (250.0, 300.0, 350.0, 400.0, 450.0)
            setpoints = tuple(float(v) + 273.15 for v in params.get("setpoints_degC", default))
            scene = flat_blackbody_scene((cam,), spp=int(params.get("spp", 1)), seed=seed)
            levels = tuple(float(v) for v in params.get("levels", ()))
            session = blackbody_session(
                scene,
                setpoints,
                integration_times=() if levels else (t,),
                levels=levels,
                frames=frames,
                name=f"blackbody_{cam.name}",
            )
        else:  # white: the white_plate preset's diffuser and tungsten light, placed to fill this camera's view
            import numpy as np

            from pyrosynth.scenes.lights import BlackbodySpectrum, DirectionalLight
            from pyrosynth.scenes.material_presets import material_preset
            from pyrosynth.validation.sessions.recipes import Session, Shot

            base = flat_blackbody_scene(
                (cam,), distance=0.3, temperature=295.65, spp=int(params.get("spp", 4)), seed=seed, name="white"
            )
            plate = replace(base.world.plates[0], name="diffuser", material=material_preset("white_diffuser"))
            axis = -np.asarray(plate.normal, float)  # the light travels along the view, like a ring light
            lamp = DirectionalLight(
                name="flat_field_lamp",
                direction=tuple(axis),
                irradiance=10.0,
                spectrum=BlackbodySpectrum(temperature=3000.0),
            )
            scene = replace(base, world=replace(base.world, plates=(plate,), lights=(lamp,)))
            session = Session(
                name=f"white_{cam.name}",
                scene=scene,
                surface_truth=False,
                shots=(Shot(label="white", integration_time=t, frames=frames),),
            )
        record_session(session, folder / cam.name, timestamp=False)
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())
