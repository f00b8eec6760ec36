"""Directional spectral emissivity ε(λ, θ) of the materials in :mod:`pyrosynth.scenes.materials` (NumPy).

This is the one place the forward model turns a material record into numbers; the
Dr.Jit kernels (:mod:`pyrosynth.sim.mitsuba.plugins.material_kernel`) are tested against it.
Tables are piecewise linear and held constant beyond their ends.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.scenes.materials import (
    ConductorMaterial,
    DielectricMaterial,
    DiffuseMaterial,
    Material,
    TabulatedMaterial,
)
from pyrosynth.sim.physics.fresnel import fresnel_emissivity
from pyrosynth.sim.physics.radiometry import validate_wavelength

__all__ = ["directional_emissivity", "refractive_index", "is_specular"]


def refractive_index(
    material: ConductorMaterial | DielectricMaterial, wavelength: ArrayLike
) -> tuple[NDArray, NDArray]:
    """(n, k) of a Fresnel material at ``wavelength`` [m] (linear interpolation, clamped) [-]."""
    lam = validate_wavelength(wavelength)
    if isinstance(material, DielectricMaterial):
        return np.full(lam.shape, material.n), np.zeros(lam.shape)
    if material.wavelength is None:
        return np.full(lam.shape, material.n), np.full(lam.shape, material.k)
    return np.interp(lam, material.wavelength, material.n), np.interp(lam, material.wavelength, material.k)


def is_specular(material: Material) -> bool:
    """True when the material reflects specularly (smooth Fresnel interface)."""
    return isinstance(material, (ConductorMaterial, DielectricMaterial))


def directional_emissivity(material: Material, wavelength: ArrayLike, cos_theta: ArrayLike) -> NDArray[np.float64]:
    """Directional spectral emissivity ε(λ, θ) [-].

    Parameters
    ----------
    material : Material       Any material of :mod:`pyrosynth.scenes.materials`.
    wavelength : array_like   Wavelength λ [m].
    cos_theta : array_like    Cosine of the emission angle from the surface normal [-], in [0, 1];
                              broadcasts against ``wavelength``.

    Returns
    -------
    ndarray  ε [-], broadcast shape.
    """
    lam = validate_wavelength(wavelength)
    c = np.asarray(cos_theta, dtype=float)
    if np.any(c < 0) or np.any(c > 1 + 1e-12):
        raise ValueError(f"cos_theta must be within [0, 1]; got [{c.min()!r}, {c.max()!r}]")
    lam, c = np.broadcast_arrays(lam, np.clip(c, 0.0, 1.0))
    if isinstance(material, DiffuseMaterial):
        if material.wavelength is None:
            return np.full(lam.shape, material.emissivity)
        return np.interp(lam, material.wavelength, material.emissivity)
    if isinstance(material, (ConductorMaterial, DielectricMaterial)):
        n, k = refractive_index(material, lam)
        return fresnel_emissivity(c, n, k)
    if isinstance(material, TabulatedMaterial):
        theta = np.arccos(c)
        # bilinear on the (λ, θ) grid, clamped: interpolate along θ for every λ row, then along λ
        rows = np.stack([np.interp(theta, material.angle, row) for row in material.emissivity], axis=-1)
        if material.wavelength.size == 1:
            return rows[..., 0]
        idx = np.clip(np.searchsorted(material.wavelength, lam) - 1, 0, material.wavelength.size - 2)
        lo, hi = material.wavelength[idx], material.wavelength[idx + 1]
        f = np.clip((lam - lo) / (hi - lo), 0.0, 1.0)
        a = np.take_along_axis(rows, idx[..., None], -1)[..., 0]
        b = np.take_along_axis(rows, idx[..., None] + 1, -1)[..., 0]
        return (1 - f) * a + f * b
    raise TypeError(f"unknown material type {type(material).__name__}")
