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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

import numpy as np
from numpy.typing import NDArray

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



def _frozen_array(values: Any, name: str, ndim: int) -> NDArray[np.float64]:
    a = np.array(values, dtype=float)
    if a.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-D array; got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite; got NaN or infinity")
    a.flags.writeable = False
    return a


def _check_wavelength_grid(lam: NDArray[np.float64], name: str) -> None:
    if lam.size < 1:
        raise ValueError(f"{name} is empty")
    if lam.min() < 1e-8 or lam.max() > 1e-3:  # 10 nm – 1 mm: anything else is a unit slip
        if lam.max() > 1e-3:
            hint = " — nanometres passed where metres are expected?"
        elif lam.min() < 1e-12:
            hint = " — metres converted from nanometres twice (metres given in a *_nm key)?"
        else:
            hint = ""
        raise ValueError(f"{name} must be in metres within [1e-8, 1e-3]; got [{float(lam.min())!r}, {float(lam.max())!r}] m{hint}")
    if lam.size > 1 and not np.all(np.diff(lam) > 0):
        raise ValueError(f"{name} must be strictly increasing")


def _check_emissivity(eps: NDArray[np.float64] | float, name: str = "emissivity") -> None:
    e = np.asarray(eps, dtype=float)
    if not np.all(np.isfinite(e)) or np.any(e < 0) or np.any(e > 1):
        got = repr(float(e)) if e.size == 1 else f"values in [{e.min()!r}, {e.max()!r}]"
        raise ValueError(f"{name} must be within [0, 1] (dimensionless); got {got}")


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
            _check_emissivity(self.emissivity)
            object.__setattr__(self, "emissivity", float(self.emissivity))
        else:
            lam = _frozen_array(self.wavelength, "wavelength", 1)
            eps = _frozen_array(self.emissivity, "emissivity", 1)
            _check_wavelength_grid(lam, "wavelength")
            if eps.shape != lam.shape:
                raise ValueError(f"emissivity has {eps.size} values but wavelength has {lam.size}")
            _check_emissivity(eps)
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
            n, k = float(self.n), float(self.k)
            if not (math.isfinite(n) and n > 0):
                raise ValueError(f"conductor n must be > 0 (dimensionless); got {n!r}")
            if not (math.isfinite(k) and k >= 0):
                raise ValueError(f"conductor k must be >= 0 (dimensionless); got {k!r}")
            object.__setattr__(self, "n", n)
            object.__setattr__(self, "k", k)
        else:
            lam = _frozen_array(self.wavelength, "wavelength", 1)
            _check_wavelength_grid(lam, "wavelength")
            n = _frozen_array(self.n, "n", 1)
            k = _frozen_array(self.k, "k", 1)
            if n.shape != lam.shape or k.shape != lam.shape:
                raise ValueError(f"n, k and wavelength must have equal length; got {n.size}, {k.size}, {lam.size}")
            if np.any(n <= 0) or np.any(k < 0):
                raise ValueError(f"conductor n must be > 0 and k >= 0; got n min {n.min()!r}, k min {k.min()!r}")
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
        n = float(self.n)
        if not (math.isfinite(n) and n > 0):
            raise ValueError(f"dielectric n must be > 0 (dimensionless); got {self.n!r}")
        object.__setattr__(self, "n", n)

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
        lam = _frozen_array(self.wavelength, "wavelength", 1)
        _check_wavelength_grid(lam, "wavelength")
        ang = _frozen_array(self.angle, "angle", 1)
        if ang.size < 1 or ang.min() < 0 or ang.max() > math.pi / 2 + 1e-12 or np.any(np.diff(ang) <= 0):
            hint = " — degrees passed where radians are expected?" if ang.size and ang.max() > 2 else ""
            raise ValueError(
                f"angle must be increasing radians within [0, pi/2]; got [{ang.min()!r}, {ang.max()!r}]{hint}"
            )
        eps = _frozen_array(self.emissivity, "emissivity", 2)
        if eps.shape != (lam.size, ang.size):
            raise ValueError(f"emissivity must have shape (len(wavelength), len(angle)) = {(lam.size, ang.size)}; got {eps.shape}")
        _check_emissivity(eps)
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


Material = Union[DiffuseMaterial, ConductorMaterial, DielectricMaterial, TabulatedMaterial]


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
        raise ValueError(f"unknown optical-constant table {name!r}; shipped tables are {list(optical_constant_names())}")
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
