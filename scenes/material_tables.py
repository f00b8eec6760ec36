"""Materials from their dictionary form, as written in scene files and JSON: a type table or a preset's name.

Kept apart from :mod:`pyrosynth.scenes.materials` (the material records) and
:mod:`pyrosynth.scenes.material_presets` (named presets built from those records), which both
sit below it: a preset name and a type table are read here, so neither module needs the other's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pyrosynth.scenes.checks import InputTypeError, check_keys, choice, finite_array, prefixed, text, wavelength_array
from pyrosynth.scenes.material_presets import material_preset
from pyrosynth.scenes.materials import (
    ConductorMaterial,
    DielectricMaterial,
    DiffuseMaterial,
    Material,
    TabulatedMaterial,
    load_optical_constants,
)

__all__ = ["material_from_dict"]


_ALLOWED: dict[str, set[str]] = {
    "diffuse": {"type", "name", "emissivity", "wavelength_nm"},
    "grey": {"type", "name", "emissivity"},
    "conductor": {"type", "name", "n", "k", "wavelength_nm", "nk", "source"},
    "dielectric": {"type", "name", "n"},
    "tabulated": {"type", "name", "wavelength_nm", "angle_deg", "emissivity", "source"},
}


def material_from_dict(spec: dict[str, Any], where: str = "material") -> Material:
    """Build a material from its dictionary form (as written in scene files and JSON).

    Examples: ``{type="grey", emissivity=0.3}``, ``{type="conductor", nk="Ag"}``,
    ``{type="conductor", n=0.2, k=3.4}``, ``{type="dielectric", n=1.5}``,
    ``{type="tabulated", wavelength_nm=[...], angle_deg=[...], emissivity=[[...]]}``.

    A preset of :mod:`pyrosynth.scenes.material_presets` is written as its name (a string) or as
    ``{preset = "name"}``.

    Raises
    ------
    TypeError   A table or value of the wrong kind; the message names ``where``.
    ValueError  Unknown type, preset or key, or out-of-range values; the message names ``where``.
    """
    if isinstance(spec, str) or (isinstance(spec, dict) and "preset" in spec):
        if isinstance(spec, dict) and set(spec) != {"preset"}:
            raise ValueError(f"{where}: a preset table takes only the key 'preset'; got {sorted(spec)}")
        with prefixed(where):
            return material_preset(spec if isinstance(spec, str) else text(spec["preset"], "preset"))
    if not isinstance(spec, dict):
        raise InputTypeError(f"{where} must be a table (dict) or a preset name; got {type(spec).__name__}")
    kind = choice(spec.get("type"), f"{where}.type", sorted(_ALLOWED))
    check_keys(spec, _ALLOWED[kind], f"{where} (type {kind!r})")
    name = text(spec.get("name", kind), f"{where}.name")
    if "source" in spec and not isinstance(spec["source"], str):  # free text (may be empty), but text
        raise InputTypeError(f"{where}.source must be a string; got {spec['source']!r}")

    def metres(key: str = "wavelength_nm") -> Any:
        """The wavelengths of ``spec[key]`` [nm] in metres, or None when absent."""
        return wavelength_array(spec[key], f"{where}.{key}", "nm") * 1e-9 if key in spec else None

    with prefixed(where):
        if kind in ("grey", "diffuse"):
            if "emissivity" not in spec:
                raise ValueError("missing key 'emissivity'")
            lam = metres()
            return DiffuseMaterial(emissivity=spec["emissivity"], wavelength=lam, name=name)
        if kind == "conductor":
            if "nk" in spec:
                if set(spec) & {"n", "k", "wavelength_nm"}:
                    raise ValueError("give either 'nk' (a shipped table) or 'n' and 'k', not both")
                m = load_optical_constants(spec["nk"])
                return ConductorMaterial(
                    n=m.n, k=m.k, wavelength=m.wavelength, name=spec.get("name", m.name), source=m.source
                )
            if "n" not in spec or "k" not in spec:
                raise ValueError("needs 'nk' (a shipped table) or both 'n' and 'k'")
            lam = metres()
            return ConductorMaterial(n=spec["n"], k=spec["k"], wavelength=lam, name=name, source=spec.get("source", ""))
        if kind == "dielectric":
            if "n" not in spec:
                raise ValueError("missing key 'n'")
            return DielectricMaterial(n=spec["n"], name=name)
        missing = {"wavelength_nm", "angle_deg", "emissivity"} - set(spec)
        if missing:
            raise ValueError(f"missing key(s) {sorted(missing)}")
        ang = finite_array(spec["angle_deg"], f"{where}.angle_deg", "deg", low=0.0, high=90.0)
        return TabulatedMaterial(
            wavelength=metres(),
            angle=np.radians(ang),
            emissivity=spec["emissivity"],
            name=name,
            source=spec.get("source", ""),
        )
