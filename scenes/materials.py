"""Opaque surface materials as data: what a surface is made of, not how it is rendered.

Every material is opaque, so by Kirchhoff's law its directional emissivity and its
directional–hemispherical reflectance add to one, ε(λ, θ) + ρ(λ, θ) = 1.  The
forward model (``pyrosynth.sim.physics.emissivity``, ``pyrosynth.sim.mitsuba.plugins``) evaluates ε from these records
and reflects 1 − ε, so emission and reflection cannot disagree.

Kinds
-----
``diffuse``     Lambertian emitter and reflector; ε constant or tabulated against λ.
``conductor``   Smooth metal with complex index N = n + ik (constants, a table, or a
                shipped optical-constant file such as ``"Ag"``); ε(θ) = 1 − R_Fresnel(θ),
                specular reflection.
``dielectric``  Smooth opaque dielectric (absorbing bulk) with real index n;
                ε(θ) = 1 − R_Fresnel(θ), specular reflection.
``tabulated``   Measured ε(λ, θ) on a grid; diffuse reflection with albedo 1 − ε(λ, θ_view).

Wavelengths are metres inside; the dictionary form (scene files, JSON) uses
``wavelength_nm`` because people type nanometres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pyrosynth.scenes.checks import finite_array, number, wavelength_array
from pyrosynth.scenes.resources import shipped_names, shipped_path

__all__ = [
    "DiffuseMaterial",
    "ConductorMaterial",
    "DielectricMaterial",
    "TabulatedMaterial",
    "Material",
    "load_optical_constants",
    "optical_constant_names",
]


def _wavelengths(values: Any) -> NDArray[np.float64]:
    """A table's wavelength axis [m]: increasing, within :data:`pyrosynth.scenes.checks.WAVELENGTH_RANGE_M`, read-only."""
    lam = wavelength_array(values, "wavelength", increasing=True)
    lam.flags.writeable = False
    return lam


def _table(values: Any, name: str, ndim: int, **limits: Any) -> NDArray[np.float64]:
    """A read-only table of finite dimensionless values (ε, n, k) [-]."""
    return finite_array(values, name, "-", ndim=ndim, read_only=True, **limits)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class DiffuseMaterial:
    """Lambertian opaque surface: isotropic emission ε(λ), diffuse reflection 1 − ε(λ).

    Parameters
    ----------
    emissivity : float or ndarray (n,)  ε [-] in [0, 1]; an array needs ``wavelength``.
    wavelength : ndarray (n,), optional Wavelengths of a spectral ε [m], increasing;
                                        ε is piecewise linear between them and constant beyond.
    name : str                          Label for reports.
    """

    emissivity: float | NDArray[np.float64]
    wavelength: NDArray[np.float64] | None = None
    name: str = "diffuse"

    def __post_init__(self) -> None:
        if self.wavelength is None:
            if np.ndim(self.emissivity) != 0:
                raise ValueError("a spectral emissivity needs 'wavelength' (or 'wavelength_nm' in files)")
            object.__setattr__(self, "emissivity", number(self.emissivity, "emissivity", "-", low=0.0, high=1.0))
        else:
            lam = _wavelengths(self.wavelength)
            eps = _table(self.emissivity, "emissivity", 1, low=0.0, high=1.0)
            if eps.shape != lam.shape:
                raise ValueError(f"emissivity has {eps.size} values but wavelength has {lam.size}")
            object.__setattr__(self, "wavelength", lam)
            object.__setattr__(self, "emissivity", eps)

    kind = "diffuse"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (wavelengths in nm)."""
        if self.wavelength is None:
            return {"type": "diffuse", "name": self.name, "emissivity": self.emissivity}
        return {
            "type": "diffuse",
            "name": self.name,
            "wavelength_nm": np.round(self.wavelength * 1e9, 6).tolist(),
            "emissivity": self.emissivity.tolist(),
        }


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ConductorMaterial:
    """Smooth metal: N = n + ik, ε(λ, θ) = 1 − R_Fresnel(λ, θ), specular reflection.

    Parameters
    ----------
    n, k : float or ndarray (m,)        Real and imaginary index [-]; n > 0, k >= 0.
    wavelength : ndarray (m,), optional Table wavelengths [m] for array n, k (piecewise
                                        linear, constant beyond the ends).
    name : str                          Label (``"Ag"`` for shipped data).
    source : str                        Provenance of the optical constants.
    """

    n: float | NDArray[np.float64]
    k: float | NDArray[np.float64]
    wavelength: NDArray[np.float64] | None = None
    name: str = "conductor"
    source: str = ""

    kind = "conductor"

    def __post_init__(self) -> None:
        if self.wavelength is None:
            if np.ndim(self.n) or np.ndim(self.k):
                raise ValueError("tabulated n, k need 'wavelength' (or 'wavelength_nm' in files)")
            object.__setattr__(self, "n", number(self.n, "conductor n", "-", low=0.0, low_open=True))
            object.__setattr__(self, "k", number(self.k, "conductor k", "-", low=0.0))
        else:
            lam = _wavelengths(self.wavelength)
            n = _table(self.n, "conductor n", 1, low=0.0, low_open=True)
            k = _table(self.k, "conductor k", 1, low=0.0)
            if n.shape != lam.shape or k.shape != lam.shape:
                raise ValueError(f"n, k and wavelength must have equal length; got {n.size}, {k.size}, {lam.size}")
            object.__setattr__(self, "wavelength", lam)
            object.__setattr__(self, "n", n)
            object.__setattr__(self, "k", k)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (wavelengths in nm)."""
        if self.wavelength is None:
            return {"type": "conductor", "name": self.name, "n": self.n, "k": self.k}
        return {
            "type": "conductor",
            "name": self.name,
            "source": self.source,
            "wavelength_nm": np.round(self.wavelength * 1e9, 6).tolist(),
            "n": self.n.tolist(),
            "k": self.k.tolist(),
        }


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class DielectricMaterial:
    """Smooth opaque dielectric (absorbing bulk, no light returns from inside).

    Parameters
    ----------
    n : float  Real refractive index [-], > 0 (n = 1 would be a perfect blackbody).
    name : str Label.
    """

    n: float
    name: str = "dielectric"

    kind = "dielectric"

    def __post_init__(self) -> None:
        object.__setattr__(self, "n", number(self.n, "dielectric n", "-", low=0.0, low_open=True))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"type": "dielectric", "name": self.name, "n": self.n}


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class TabulatedMaterial:
    """Measured directional emissivity ε(λ, θ) on a grid (bilinear, clamped at the edges).

    Reflection is diffuse with albedo 1 − ε(λ, θ_view), which keeps the surface
    Kirchhoff-consistent along every viewing direction.

    Parameters
    ----------
    wavelength : ndarray (m,)            Wavelengths [m], increasing.
    angle : ndarray (a,)                 Emission angles θ from the normal [rad], increasing in [0, π/2].
    emissivity : ndarray (m, a)          ε [-] in [0, 1].
    name : str                           Label.
    source : str                         Provenance.
    """

    wavelength: NDArray[np.float64]
    angle: NDArray[np.float64]
    emissivity: NDArray[np.float64]
    name: str = "tabulated"
    source: str = ""

    kind = "tabulated"

    def __post_init__(self) -> None:
        lam = _wavelengths(self.wavelength)
        ang = finite_array(self.angle, "angle", "rad", ndim=1, read_only=True)
        if ang.size < 1 or ang.min() < 0 or ang.max() > math.pi / 2 + 1e-12 or np.any(np.diff(ang) <= 0):
            hint = " — degrees passed where radians are expected?" if ang.size and ang.max() > 2 else ""
            raise ValueError(
                f"angle must be increasing radians within [0, pi/2]; got [{ang.min()!r}, {ang.max()!r}]{hint}"
            )
        eps = _table(self.emissivity, "emissivity", 2, low=0.0, high=1.0)
        if eps.shape != (lam.size, ang.size):
            raise ValueError(
                f"emissivity must have shape (len(wavelength), len(angle)) = {(lam.size, ang.size)}; got {eps.shape}"
            )
        object.__setattr__(self, "wavelength", lam)
        object.__setattr__(self, "angle", ang)
        object.__setattr__(self, "emissivity", eps)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (wavelengths in nm, angles in degrees)."""
        return {
            "type": "tabulated",
            "name": self.name,
            "source": self.source,
            "wavelength_nm": np.round(self.wavelength * 1e9, 6).tolist(),
            "angle_deg": np.degrees(self.angle).tolist(),
            "emissivity": self.emissivity.tolist(),
        }


Material = DiffuseMaterial | ConductorMaterial | DielectricMaterial | TabulatedMaterial


def optical_constant_names() -> tuple[str, ...]:
    """Names of the shipped optical-constant tables (``scenes/data/nk/*.csv``)."""
    return shipped_names("pyrosynth.scenes", "data/nk", ".csv")


def load_optical_constants(name: str) -> ConductorMaterial:
    """A :class:`ConductorMaterial` from a shipped n, k table (``"Ag"``, ``"Al"``, ``"Cu"``, ``"Fe"``).

    Raises
    ------
    ValueError  If no table of that name is shipped.
    """
    path = shipped_path("pyrosynth.scenes", "data", "nk", f"{name}.csv")
    if not path.exists():
        raise ValueError(
            f"unknown optical-constant table {name!r}; shipped tables are {list(optical_constant_names())}"
        )
    source_lines = []
    rows = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            source_lines.append(line[1:].strip())
        elif line.strip() and not line.startswith("wavelength_nm"):
            rows.append([float(v) for v in line.split(",")])
    t = np.array(rows)
    source = " ".join(source_lines[1:3]) if len(source_lines) > 2 else " ".join(source_lines)
    return ConductorMaterial(n=t[:, 1], k=t[:, 2], wavelength=t[:, 0] * 1e-9, name=name, source=source)
