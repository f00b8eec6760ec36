"""Named materials that scene files can use by name: ``material = "silver_painted_copper"``.

Each preset is a function returning a :class:`~pyrosynth.scenes.materials.Material` plus a
one-line description and its provenance.  ``kind`` says what the numbers are:
``"data"`` (a shipped measured table), or ``"model"`` (chosen values, reasoned in
the description; not a measurement).  Scene files write either the bare name or
``{ preset = "name" }``; ground-truth records keep the preset's name and source.

=========================  =====  ===========================================================
name                       kind   what
=========================  =====  ===========================================================
``black_coating``          model  high-emissivity black paint, grey Lambertian ε = 0.95
``flat_blackbody``         model  commercial flat (extended-area) blackbody plate, ε = 0.97
``white_diffuser``         model  sintered-PTFE white diffuser, Lambertian ρ = 0.99
``white_paper``            model  printer paper, Lambertian ρ = 0.80
``black_toner``            model  carbon-black laser toner, Lambertian ρ = 0.05
``polished_silver``        data   smooth Ag, Fresnel with the shipped n, k (``nk/Ag.csv``)
``polished_aluminium``     data   smooth Al (``nk/Al.csv``)
``polished_copper``        data   smooth Cu (``nk/Cu.csv``)
``polished_iron``          data   smooth Fe (``nk/Fe.csv``)
``oxidised_steel``         model  heavily oxidised steel: Fresnel angular shape of n = 2.2, diffuse
``silver_painted_copper``  model  the stereo-NIR paper's silver-painted copper plate, N = 4.0 + 6.0i
``silver_paint_diffuse``   model  the same emissivity, diffuse reflection (a projected speckle shows on it)
=========================  =====  ===========================================================
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pyrosynth.scenes.materials import (
    ConductorMaterial,
    DiffuseMaterial,
    Material,
    TabulatedMaterial,
    load_optical_constants,
)

__all__ = ["MaterialPreset", "MATERIAL_PRESETS", "material_preset", "preset_names"]


@dataclass(frozen=True, slots=True, kw_only=True)
class MaterialPreset:
    """A named material.

    Parameters
    ----------
    name : str          Preset name used in scene files.
    kind : str          ``"data"`` (measured table) or ``"model"`` (reasoned choice, not measured).
    description : str   What it represents and why these numbers.
    build : callable    Returns the :class:`~pyrosynth.scenes.materials.Material`.
    """

    name: str
    kind: str
    description: str
    build: Callable[[], Material]


def _fresnel_emissivity(cos_theta: np.ndarray, n: float, k: float = 0.0) -> np.ndarray:
    """ε(θ) = 1 − R(θ) of a smooth surface of complex index N = n + ik seen from vacuum (Born & Wolf §14.4.1;
    k = 0: a dielectric, §1.5.3) [-]."""
    c = np.clip(cos_theta, 0.0, 1.0)
    N2 = (n + 1j * k) ** 2
    q = np.sqrt(N2 - (1.0 - c * c))
    rs = (c - q) / (c + q)
    rp = (N2 * c - q) / (N2 * c + q)
    return 1.0 - 0.5 * (np.abs(rs) ** 2 + np.abs(rp) ** 2)


def _oxidised_steel() -> TabulatedMaterial:
    angle = np.radians(np.arange(0.0, 90.01, 2.5))
    eps = _fresnel_emissivity(np.cos(angle), 2.2)
    eps[-1] = 0.0  # exactly 1 - R(90°) = 0; the formula's float result is ~1e-17
    return TabulatedMaterial(
        wavelength=np.array([400e-9, 1800e-9]),
        angle=angle,
        emissivity=np.vstack([eps, eps]),
        name="oxidised_steel",
        source="model: Fresnel angular shape of a smooth dielectric with n = 2.2 (normal emissivity 0.86), "
        "grey over 400-1800 nm, diffuse reflection; not measured data",
    )


def _silver_paint_diffuse() -> TabulatedMaterial:
    angle = np.radians(np.arange(0.0, 90.01, 1.0))
    eps = _fresnel_emissivity(np.cos(angle), 4.0, 6.0)
    eps[-1] = 0.0  # exactly 1 - R(90°) = 0
    return TabulatedMaterial(
        wavelength=np.array([400e-9, 1800e-9]),
        angle=angle,
        emissivity=np.vstack([eps, eps]),
        name="silver_paint_diffuse",
        source="model: the emissivity of silver_painted_copper (Fresnel, N = 4.0 + 6.0i, grey) on a 1° grid, with "
        "diffuse reflection for the slightly roughened paint; not measured data",
    )


def _nk(table: str, name: str) -> Callable[[], Material]:
    def build() -> Material:
        m = load_optical_constants(table)
        return ConductorMaterial(n=m.n, k=m.k, wavelength=m.wavelength, name=name, source=m.source)

    return build


_PRESETS = (
    MaterialPreset(
        name="black_coating",
        kind="model",
        description="High-emissivity black paint (Nextel-Velvet / Pyromark type), grey and Lambertian, "
        "epsilon = 0.95 over 400-1800 nm: the value such coatings are usually quoted at in the visible and "
        "near infrared (0.93-0.97); a reasoned choice, not a measurement.",
        build=lambda: DiffuseMaterial(emissivity=0.95, name="black_coating"),
    ),
    MaterialPreset(
        name="flat_blackbody",
        kind="model",
        description="Commercial flat (extended-area) blackbody plate: isotropic (Lambertian) grey epsilon = 0.97, "
        "inside the 0.95-0.98 that makers of structured high-emissivity plates specify; the stereo-NIR paper "
        "finds its commercial blackbody 'realistically isotropic'.",
        build=lambda: DiffuseMaterial(emissivity=0.97, name="flat_blackbody"),
    ),
    MaterialPreset(
        name="white_diffuser",
        kind="model",
        description="Sintered-PTFE (Spectralon-type) white diffuser for flat-field (white) images: Lambertian, "
        "reflectance 0.99 (epsilon = 0.01), grey over 400-1800 nm (makers quote > 0.98 over 400-1500 nm).",
        build=lambda: DiffuseMaterial(emissivity=0.01, name="white_diffuser"),
    ),
    MaterialPreset(
        name="white_paper",
        kind="model",
        description="Printer paper of a printed calibration target: Lambertian, reflectance 0.80 (epsilon = 0.20), "
        "grey over 400-1800 nm; a typical value, not a measurement.",
        build=lambda: DiffuseMaterial(emissivity=0.20, name="white_paper"),
    ),
    MaterialPreset(
        name="black_toner",
        kind="model",
        description="Carbon-black laser toner of a printed calibration target: Lambertian, reflectance 0.05 "
        "(epsilon = 0.95), grey over 400-1800 nm.  Carbon black stays dark in the NIR (dye inks would not), which "
        "is why a checkerboard for an InGaAs camera is laser-printed.",
        build=lambda: DiffuseMaterial(emissivity=0.95, name="black_toner"),
    ),
    MaterialPreset(
        name="polished_silver",
        kind="data",
        description="Smooth silver, Fresnel with nk/Ag.csv.",
        build=_nk("Ag", "polished_silver"),
    ),
    MaterialPreset(
        name="polished_aluminium",
        kind="data",
        description="Smooth aluminium, Fresnel with nk/Al.csv.",
        build=_nk("Al", "polished_aluminium"),
    ),
    MaterialPreset(
        name="polished_copper",
        kind="data",
        description="Smooth copper, Fresnel with nk/Cu.csv.",
        build=_nk("Cu", "polished_copper"),
    ),
    MaterialPreset(
        name="polished_iron",
        kind="data",
        description="Smooth iron, Fresnel with nk/Fe.csv.",
        build=_nk("Fe", "polished_iron"),
    ),
    MaterialPreset(
        name="oxidised_steel",
        kind="model",
        description="Heavily oxidised steel: the angular shape of a smooth dielectric of index n = 2.2 "
        "(normal epsilon 0.86, within the 0.7-0.9 handbooks give for oxidised steel in the NIR; epsilon falls "
        "towards grazing angles as for non-metals), grey, with diffuse (Lambertian, albedo 1 - epsilon(view)) "
        "reflection for a rough oxide.  A model, not measured data.",
        build=_oxidised_steel,
    ),
    MaterialPreset(
        name="silver_painted_copper",
        kind="model",
        description="The stereo-NIR paper's copper plate with an even, slightly roughened silver paint.  No public "
        "NIR emissivity data for silver paint were found, so it is modelled as a smooth conductor with a grey "
        "effective index N = 4.0 + 6.0i: normal epsilon 0.26 (the order of the 0.2-0.5 tabulated for "
        "metallic-pigment paints; bulk silver, epsilon ~ 0.01, would be far too reflective because binder and "
        "flakes lower the reflectance), rising monotonically with angle to 0.38 at 80 degrees (peak near 82 "
        "degrees) - the metallic trend the paper reports (its Figs. 6-7: apparent temperature rising with "
        "angle).  Roughness and oxidation are not modelled; reflection is specular.",
        build=lambda: ConductorMaterial(
            n=4.0,
            k=6.0,
            name="silver_painted_copper",
            source="model: effective index N = 4.0 + 6.0i chosen for normal emissivity 0.26 and a metallic "
            "rise with angle (no public NIR data for silver paint)",
        ),
    ),
    MaterialPreset(
        name="silver_paint_diffuse",
        kind="model",
        description="silver_painted_copper's emissivity (Fresnel of N = 4.0 + 6.0i, tabulated every 1 degree) with "
        "diffuse (Lambertian, albedo 1 - epsilon(view)) instead of specular reflection: the 'slightly roughened' "
        "paint as a scatterer, so that a projected speckle pattern is seen on it (a mirror sends the projector's "
        "light away from the cameras) - what stereo matching on the plate needs.  A model, not measured data.",
        build=_silver_paint_diffuse,
    ),
)

#: Preset name → :class:`MaterialPreset`.
MATERIAL_PRESETS: dict[str, MaterialPreset] = {p.name: p for p in _PRESETS}


def preset_names() -> tuple[str, ...]:
    """Names of the material presets [-]."""
    return tuple(sorted(MATERIAL_PRESETS))


def material_preset(name: str) -> Material:
    """The material of preset ``name``.

    Raises
    ------
    ValueError  Unknown name (the message lists the presets).
    """
    if not isinstance(name, str) or name not in MATERIAL_PRESETS:
        raise ValueError(f"unknown material preset {name!r}; presets are {list(preset_names())}")
    return MATERIAL_PRESETS[name].build()
