"""Dr.Jit evaluation of a material's directional emissivity ε(λ, θ) inside kernels.

The same record (:mod:`pyrosynth.scenes.materials`) drives the NumPy reference
(:func:`pyrosynth.sim.physics.emissivity.directional_emissivity`) and this kernel; the tests compare
them.  Wavelengths are given either as Python floats (the renderer's fixed
quadrature nodes: the wavelength dependence is then resolved in float64 on the host
and only the angular part runs in the kernel) or as Dr.Jit arrays (Mitsuba's sampled
wavelengths, resolved by table look-up in the kernel).
"""

from __future__ import annotations

import math
from typing import Any

import drjit as dr
import mitsuba as mi
import numpy as np

from pyrosynth.scenes.materials import (
    ConductorMaterial,
    DielectricMaterial,
    DiffuseMaterial,
    Material,
    TabulatedMaterial,
)
from pyrosynth.sim.mitsuba import drjit_physics as drp
from pyrosynth.sim.physics.emissivity import directional_emissivity, is_specular, refractive_index

__all__ = ["MaterialKernel"]

#: Spacing of the uniform wavelength tables used for sampled (array) wavelengths [m].
_TABLE_DLAMBDA = 0.5e-9
#: Number of samples of the uniform θ tables of tabulated materials over [0, π/2] [-].
_TABLE_N_THETA = 721


class MaterialKernel:
    """Kernel-side evaluator of one material.

    Parameters
    ----------
    material : Material  Any material of :mod:`pyrosynth.scenes.materials`.

    Attributes
    ----------
    specular : bool      True for smooth Fresnel materials (mirror reflection).
    """

    def __init__(self, material: Material) -> None:
        self.material = material
        self.specular = is_specular(material)
        self._tables: dict[str, Any] = {}
        self._node_cache: dict[float, Any] = {}

    # -- uniform wavelength tables for array wavelengths -------------------------------
    def _lambda_table(self, key: str, lam_tab: np.ndarray, values: np.ndarray) -> tuple[float, float, Any, int]:
        if key not in self._tables:
            lo, hi = float(lam_tab[0]), float(lam_tab[-1])
            n = max(2, int(math.ceil((hi - lo) / _TABLE_DLAMBDA)) + 1)
            grid = np.linspace(lo, hi, n)
            self._tables[key] = (
                lo,
                (hi - lo) / (n - 1) if n > 1 else 1.0,
                mi.Float(np.interp(grid, lam_tab, values)),
                n,
            )
        return self._tables[key]

    def _eval_table(self, key: str, lam_tab: np.ndarray, values: np.ndarray, lam: Any) -> Any:
        x0, dx, tab, n = self._lambda_table(key, lam_tab, values)
        return drp.interp_uniform(lam, x0, dx, tab, n)

    # -- public --------------------------------------------------------------------------
    def emissivity(self, wavelength: Any, cos_theta: Any) -> Any:
        """ε at wavelength λ [m] (float or Float) and emission-angle cosine [-] (Float).

        Returns a Float, or a Python float when ε does not depend on angle and λ is a float.
        """
        m = self.material
        if isinstance(wavelength, float):
            return self._emissivity_at_node(wavelength, cos_theta)
        if isinstance(m, DiffuseMaterial):
            if m.wavelength is None:
                return mi.Float(m.emissivity)
            return self._eval_table("eps", m.wavelength, m.emissivity, wavelength)
        if isinstance(m, (ConductorMaterial, DielectricMaterial)):
            if isinstance(m, DielectricMaterial) or m.wavelength is None:
                n, k = (m.n, 0.0) if isinstance(m, DielectricMaterial) else (m.n, m.k)
            else:
                n = self._eval_table("n", m.wavelength, m.n, wavelength)
                k = self._eval_table("k", m.wavelength, m.k, wavelength)
            return 1.0 - drp.fresnel_reflectance(cos_theta, n, k)
        if isinstance(m, TabulatedMaterial):
            return self._tabulated_array(wavelength, cos_theta)
        raise TypeError(f"unknown material {type(m).__name__}")

    def _emissivity_at_node(self, lam: float, cos_theta: Any) -> Any:
        m = self.material
        if isinstance(m, DiffuseMaterial):
            if lam not in self._node_cache:
                self._node_cache[lam] = float(directional_emissivity(m, lam, 1.0))
            return self._node_cache[lam]
        if isinstance(m, (ConductorMaterial, DielectricMaterial)):
            if lam not in self._node_cache:
                n, k = refractive_index(m, lam)
                self._node_cache[lam] = (float(n), float(k))
            n, k = self._node_cache[lam]
            return 1.0 - drp.fresnel_reflectance(cos_theta, n, k)
        if isinstance(m, TabulatedMaterial):
            if lam not in self._node_cache:
                theta = np.linspace(0.0, math.pi / 2, _TABLE_N_THETA)
                self._node_cache[lam] = mi.Float(directional_emissivity(m, np.full_like(theta, lam), np.cos(theta)))
            theta = dr.acos(dr.clip(cos_theta, 0.0, 1.0))
            return drp.interp_uniform(
                theta, 0.0, (math.pi / 2) / (_TABLE_N_THETA - 1), self._node_cache[lam], _TABLE_N_THETA
            )
        raise TypeError(f"unknown material {type(m).__name__}")

    def _tabulated_array(self, lam: Any, cos_theta: Any) -> Any:
        m = self.material
        key = "tab2d"
        if key not in self._tables:
            lo, hi = float(m.wavelength[0]), float(m.wavelength[-1])
            n_l = max(2, int(math.ceil((hi - lo) / _TABLE_DLAMBDA)) + 1) if hi > lo else 2
            grid_l = np.linspace(lo, hi if hi > lo else lo * (1 + 1e-9), n_l)
            theta = np.linspace(0.0, math.pi / 2, _TABLE_N_THETA)
            eps = directional_emissivity(m, grid_l[:, None], np.cos(theta)[None, :])
            self._tables[key] = (lo, (grid_l[-1] - lo) / (n_l - 1), n_l, mi.Float(eps.ravel()))
        x0, dx, n_l, tab = self._tables[key]
        dth = (math.pi / 2) / (_TABLE_N_THETA - 1)
        u = dr.clip((lam - x0) / dx, 0.0, float(n_l - 1))
        v = dr.clip(dr.acos(dr.clip(cos_theta, 0.0, 1.0)) / dth, 0.0, float(_TABLE_N_THETA - 1))
        i = dr.minimum(mi.UInt32(dr.floor(u)), n_l - 2)
        j = dr.minimum(mi.UInt32(dr.floor(v)), _TABLE_N_THETA - 2)
        fu, fv = u - mi.Float(i), v - mi.Float(j)
        base = i * _TABLE_N_THETA + j
        e00 = dr.gather(mi.Float, tab, base)
        e01 = dr.gather(mi.Float, tab, base + 1)
        e10 = dr.gather(mi.Float, tab, base + _TABLE_N_THETA)
        e11 = dr.gather(mi.Float, tab, base + _TABLE_N_THETA + 1)
        return dr.lerp(dr.lerp(e00, e01, fv), dr.lerp(e10, e11, fv), fu)
