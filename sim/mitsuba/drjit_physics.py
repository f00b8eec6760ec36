"""Dr.Jit twins of the NumPy physics in :mod:`pyrosynth.sim.physics.radiometry` and :mod:`pyrosynth.sim.physics.fresnel`.

Used inside the Mitsuba plugins, so they work on any Dr.Jit float array of the
current variant and on Python floats (then the arithmetic happens in float64 in
Python and the result becomes a kernel literal).  Units as in the NumPy versions:
wavelength [m], temperature [K], radiance per metre of wavelength.  Import only
after :func:`pyrosynth.sim.mitsuba.variant.use_variant`.  Tested against the NumPy versions
(``tests/sim/test_drjit_physics.py``).
"""

from __future__ import annotations

import math
from typing import Any

import drjit as dr
import numpy as np

from pyrosynth.scenes.lights import GaussianLineSpectrum
from pyrosynth.sim.physics.constants import C1L, C2
from pyrosynth.sim.physics.light_spectra import blackbody_norm

__all__ = [
    "planck_radiance",
    "one_minus_exp_neg",
    "one_minus_exp_neg_series",
    "exp_neg_series",
    "slab_moment_fraction",
    "fresnel_reflectance",
    "interp_uniform",
    "planck_factors",
    "spectral_density",
]


def planck_factors(wavelength: Any) -> tuple[Any, Any]:
    """(c₁L/λ⁵ [W m⁻² sr⁻¹ m⁻¹], c₂/λ [K]) so that L_λ = a / (exp(b/T) − 1)."""
    if isinstance(wavelength, float):
        return C1L / wavelength**5, C2 / wavelength
    inv = dr.rcp(wavelength)
    inv2 = inv * inv
    return C1L * inv2 * inv2 * inv, C2 * inv


def planck_radiance(wavelength: Any, temperature: Any) -> Any:
    """Planck spectral radiance L_λ [W m⁻² sr⁻¹ m⁻¹] at λ [m] and T [K] (T <= 0 gives 0)."""
    a, b = planck_factors(wavelength)
    if isinstance(b, float) and isinstance(temperature, (int, float)):
        x = b / temperature if temperature > 0 else math.inf
        return a / math.expm1(x) if x < 700 else 0.0
    x = b * dr.rcp(dr.maximum(temperature, 1e-3))
    # exp overflows to +inf beyond x ≈ 88 in float32: a/inf = 0 is the exact limit
    return dr.select(temperature > 0, a * dr.rcp(dr.exp(x) - 1.0), 0.0)


def one_minus_exp_neg(x: Any, exp_neg_x: Any = None) -> Any:
    """1 − exp(−x) without cancellation for small x >= 0 [-].

    Below x = 0.1 a sixth-order Taylor series (truncation < 2e-9 relative); above, the
    direct form, whose float32 cancellation error is < 1e-6 relative there.  ``exp_neg_x``:
    exp(−x) when the caller has it already.
    """
    series = one_minus_exp_neg_series(x)
    return dr.select(x < 0.1, series, 1.0 - (dr.exp(-x) if exp_neg_x is None else exp_neg_x))


def one_minus_exp_neg_series(x: Any) -> Any:
    """The sixth-order Taylor series of 1 − exp(−x) [-], for 0 <= x <= 0.1 only: its truncation
    is < x⁷/5040 <= 2e-11 absolute and 2e-10 relative there."""
    return x * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x * (1.0 / 120.0 - x * (1.0 / 720.0))))))


def exp_neg_series(x: Any) -> Any:
    """The fifth-order Taylor series of exp(−x) [-], for 0 <= x <= 0.1 only: its truncation is < x⁶ e^x/720
    <= 1.6e-9 relative there (five fused multiply-adds)."""
    return dr.fma(x, dr.fma(x, dr.fma(x, dr.fma(x, dr.fma(x, -1.0 / 120.0, 1.0 / 24.0), -1.0 / 6.0), 0.5), -1.0), 1.0)


def slab_moment_fraction(x: Any) -> Any:
    """h(x) = (1 − e^(−x)(1 + x)) / x [-] for an optical depth x >= 0: a uniform slab of thickness ℓ emits
    ∫₀^ℓ u κB e^(−κu) du = B ℓ h(κℓ) (its first moment about the entry).  Below x = 0.5 the series
    Σ_{n>=2} (−1)ⁿ (n−1)/n! x^(n−1) to n = 9 (truncation < 3e-8 relative there), which the closed form's
    cancellation would spoil in float32; above it the closed form (float32 rounding < 2e-6 relative)."""
    series = x * (
        1.0 / 2.0
        - x
        * (
            1.0 / 3.0
            - x
            * (1.0 / 8.0 - x * (1.0 / 30.0 - x * (1.0 / 144.0 - x * (1.0 / 840.0 - x * (1.0 / 5760.0 - x / 45360.0)))))
        )
    )
    closed = (1.0 - dr.exp(-x) * (1.0 + x)) / dr.select(x > 0, x, 1.0)
    return dr.select(x < 0.5, series, closed)


def fresnel_reflectance(cos_theta: Any, n: Any, k: Any) -> Any:
    """Unpolarised Fresnel reflectance from vacuum onto N = n + ik [-] (see :mod:`pyrosynth.sim.physics.fresnel`).

    Written in real arithmetic: with A = n² − k² − sin²θ, B = 2nk and q = a + ib = √(A + iB),
    R_s = ((c−a)² + b²)/((c+a)² + b²) and, with N² = P + iB, P = n² − k²,
    R_p = ((Pc−a)² + (Bc−b)²)/((Pc+a)² + (Bc+b)²).
    """
    c = dr.clip(cos_theta, 0.0, 1.0)
    s2 = 1.0 - c * c
    P = n * n - k * k
    B = 2.0 * n * k
    A = P - s2
    mod = dr.sqrt(A * A + B * B)
    a = dr.sqrt(dr.maximum(0.5 * (mod + A), 0.0))
    b = dr.sqrt(dr.maximum(0.5 * (mod - A), 0.0))
    rs = ((c - a) ** 2 + b * b) / ((c + a) ** 2 + b * b)
    pc, bc = P * c, B * c
    rp = ((pc - a) ** 2 + (bc - b) ** 2) / ((pc + a) ** 2 + (bc + b) ** 2)
    return 0.5 * (rs + rp)


def interp_uniform(x: Any, x0: float, dx: float, table: Any, n: int) -> Any:
    """Linear interpolation in a table sampled at x0 + i·dx, i < n, clamped at both ends.

    Parameters
    ----------
    x : Float        Query points (same unit as x0, dx).
    x0, dx : float   Grid origin and spacing.
    table : Float    The n samples (a Dr.Jit array).
    n : int          Number of samples, >= 2.
    """
    UInt32 = dr.uint32_array_t(type(x)) if not isinstance(x, float) else None
    u = dr.clip((x - x0) * (1.0 / dx), 0.0, float(n - 1))
    i = dr.minimum(UInt32(dr.floor(u)), n - 2)
    f = u - type(u)(i)
    lo = dr.gather(type(table), table, i)
    hi = dr.gather(type(table), table, i + 1)
    return dr.fma(f, hi - lo, lo)


def spectral_density(spectrum: Any, wavelength: Any) -> Any:
    """Dr.Jit twin of :func:`pyrosynth.sim.physics.light_spectra.spectral_density` for array wavelengths [m]
    (Mitsuba's sampled λ): the normalised spectral shape s(λ) [m⁻¹] of a light's spectrum."""
    if isinstance(spectrum, GaussianLineSpectrum):
        sig = spectrum.sigma
        x = (wavelength - spectrum.peak_wavelength) * (1.0 / sig)
        return dr.exp(-0.5 * x * x) * (1.0 / (sig * math.sqrt(2 * math.pi)))
    norm = blackbody_norm(spectrum)
    B = planck_radiance(wavelength, spectrum.temperature)
    if spectrum.wavelength is None:
        return B * (spectrum.emissivity / norm)
    lo, hi = float(spectrum.wavelength[0]), float(spectrum.wavelength[-1])
    n = max(2, int(math.ceil((hi - lo) / 0.5e-9)) + 1)
    grid = np.linspace(lo, hi, n)
    table = type(wavelength)(np.interp(grid, spectrum.wavelength, spectrum.emissivity))
    return B * interp_uniform(wavelength, lo, (hi - lo) / (n - 1), table, n) * (1.0 / norm)
