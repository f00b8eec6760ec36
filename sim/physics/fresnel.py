"""Fresnel reflectance of smooth interfaces (NumPy), for Kirchhoff emissivities ε = 1 − R.

Light arrives from vacuum (index 1) onto a medium of complex index N = n + ik
(k >= 0; k = 0 is a dielectric).  With q = √(N² − sin²θ) (principal root),

    r_s = (cos θ − q) / (cos θ + q),    r_p = (N² cos θ − q) / (N² cos θ + q),

and the unpolarised reflectance is R = (|r_s|² + |r_p|²)/2 (Born & Wolf §14.4.1).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["fresnel_reflectance", "fresnel_emissivity"]


def fresnel_reflectance(cos_theta: ArrayLike, n: ArrayLike, k: ArrayLike = 0.0) -> NDArray[np.float64]:
    """Unpolarised specular reflectance of a smooth surface seen from vacuum.

    Parameters
    ----------
    cos_theta : array_like  Cosine of the incidence angle from the normal [-], in [0, 1].
    n : array_like          Real part of the refractive index [-], > 0.
    k : array_like          Extinction coefficient (imaginary part) [-], >= 0.

    Returns
    -------
    ndarray  Reflectance R [-] in [0, 1], broadcast shape of the inputs.
    """
    c = np.asarray(cos_theta, dtype=float)
    if np.any(c < 0) or np.any(c > 1 + 1e-12):
        raise ValueError(f"cos_theta must be within [0, 1]; got [{c.min()!r}, {c.max()!r}]")
    n = np.asarray(n, dtype=float)
    k = np.asarray(k, dtype=float)
    if np.any(n <= 0) or np.any(k < 0):
        raise ValueError("refractive index needs n > 0 and k >= 0")
    c = np.clip(c, 0.0, 1.0)
    N2 = (n + 1j * k) ** 2
    q = np.sqrt(N2 - (1.0 - c * c))
    rs = (c - q) / (c + q)
    rp = (N2 * c - q) / (N2 * c + q)
    return 0.5 * (np.abs(rs) ** 2 + np.abs(rp) ** 2)


def fresnel_emissivity(cos_theta: ArrayLike, n: ArrayLike, k: ArrayLike = 0.0) -> NDArray[np.float64]:
    """Directional emissivity ε(θ) = 1 − R(θ) of a smooth opaque surface (Kirchhoff).

    Parameters and return as :func:`fresnel_reflectance`; ε [-].
    """
    return 1.0 - fresnel_reflectance(cos_theta, n, k)
