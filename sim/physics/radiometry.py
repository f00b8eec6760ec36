"""Thermal radiometry on NumPy arrays: Planck, Wien, their inverses, band integrals.

Everything is SI: wavelength λ [m], temperature T [K], spectral radiance
L_λ [W m⁻² sr⁻¹ m⁻¹], band radiance L_b = ∫ L_λ S(λ) dλ [W m⁻² sr⁻¹] for a
dimensionless relative spectral response S.  Mitsuba works per nanometre: multiply
L_λ by 1e-9 to get its unit.  Constants come from :mod:`pyrosynth.sim.physics.constants` (exact c₂).

The band integral treats a tabulated response as piecewise linear between its
samples (the same convention as :func:`numpy.interp`) and integrates each interval
with 4-point Gauss–Legendre, which is exact for the linear response times any
cubic and has a relative error below 1e-12 for Planck's law on the ≤ 5 nm tables
shipped here (the test suite checks it against :func:`scipy.integrate.quad`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from pyrosynth.sim.physics.constants import C1L, C2

__all__ = [
    "planck_radiance",
    "planck_radiance_dT",
    "wien_radiance",
    "wien_peak_wavelength",
    "brightness_temperature",
    "wien_brightness_temperature",
    "band_radiance",
    "band_brightness_temperature",
    "band_nodes",
    "BandInverter",
    "validate_wavelength",
    "validate_temperature",
]

#: Root of 5(1 − e⁻ˣ) = x, giving Wien's displacement constant b = c₂/x [-].
_WIEN_X = 4.965114231744276
#: Wavelengths accepted as metres (1 nm to 1 m): anything outside is almost surely a unit slip [m].
#: Where the physics laws accept a wavelength in metres (1 nm – 1 m): wide on purpose, since Planck's law holds
#: there (Stefan–Boltzmann at 300 K integrates to beyond 1 mm); it still catches nanometres passed as metres.
#: Scene tables take the narrower ``pyrosynth.scenes.checks.WAVELENGTH_RANGE_M`` (10 nm – 1 mm).
_LAMBDA_RANGE_M = (1e-9, 1.0)


def validate_wavelength(wavelength: ArrayLike, name: str = "wavelength") -> NDArray[np.float64]:
    """Return ``wavelength`` as a float array after checking it is in metres.

    Parameters
    ----------
    wavelength : array_like  Vacuum wavelength λ [m].
    name : str               Parameter name used in the error message.

    Returns
    -------
    ndarray  The same values [m].

    Raises
    ------
    ValueError  If any value is not finite, not positive, or outside 1e-9–1 m
                (for example 650 given where 650e-9 m was meant).
    """
    lam = np.asarray(wavelength, dtype=float)
    if lam.size == 0:
        return lam
    if not np.all(np.isfinite(lam)) or not np.all(lam > 0):
        raise ValueError(f"{name} must be finite and > 0 m; got {_describe(lam)}")
    lo, hi = _LAMBDA_RANGE_M
    if lam.min() < lo or lam.max() > hi:
        if lam.max() > 1.0:
            hint = " — nanometres passed where metres are expected?"
        elif lam.min() < 1e-12:
            hint = " — metres converted from nanometres twice?"
        else:
            hint = ""
        raise ValueError(f"{name} must be in metres within ({lo:g}, {hi:g}); got {_describe(lam)}{hint}")
    return lam


def validate_temperature(temperature: ArrayLike, name: str = "temperature") -> NDArray[np.float64]:
    """Return ``temperature`` as a float array after checking it is a valid absolute temperature.

    Parameters
    ----------
    temperature : array_like  Temperature T [K].
    name : str                Parameter name used in the error message.

    Returns
    -------
    ndarray  The same values [K].

    Raises
    ------
    ValueError  If any value is not finite or not > 0 K.
    """
    T = np.asarray(temperature, dtype=float)
    if T.size and (not np.all(np.isfinite(T)) or not np.all(T > 0)):
        hint = " — degrees Celsius passed where kelvin are expected?" if -273.15 < np.nanmin(T) < 0 else ""
        raise ValueError(f"{name} must be finite and > 0 K; got {_describe(T)}{hint}")
    return T


def _describe(a: NDArray[np.float64]) -> str:
    if a.size == 1:
        return repr(float(a.reshape(-1)[0]))
    return f"values in [{np.nanmin(a)!r}, {np.nanmax(a)!r}]"


def planck_radiance(wavelength: ArrayLike, temperature: ArrayLike) -> NDArray[np.float64]:
    """Spectral radiance of a blackbody per unit wavelength (Planck's law).

    Parameters
    ----------
    wavelength : array_like   Vacuum wavelength λ [m], > 0.
    temperature : array_like  Temperature T [K], > 0; broadcasts against ``wavelength``.

    Returns
    -------
    ndarray  Spectral radiance L_λ [W m⁻² sr⁻¹ m⁻¹]  (Mitsuba's unit is per nm: × 1e-9).
    """
    lam = validate_wavelength(wavelength)
    T = validate_temperature(temperature)
    with np.errstate(over="ignore"):  # expm1 -> inf where c₂/(λT) >> 1; the limit 0 is exact
        return C1L / lam**5 / np.expm1(C2 / (lam * T))


def planck_radiance_dT(wavelength: ArrayLike, temperature: ArrayLike) -> NDArray[np.float64]:
    """Temperature derivative of Planck's law, ∂L_λ/∂T.

    Parameters
    ----------
    wavelength : array_like   Vacuum wavelength λ [m], > 0.
    temperature : array_like  Temperature T [K], > 0; broadcasts against ``wavelength``.

    Returns
    -------
    ndarray  ∂L_λ/∂T [W m⁻² sr⁻¹ m⁻¹ K⁻¹].
    """
    lam = validate_wavelength(wavelength)
    T = validate_temperature(temperature)
    x = C2 / (lam * T)
    with np.errstate(over="ignore", invalid="ignore"):
        em1 = np.expm1(x)
        # x eˣ/(eˣ−1)² written to stay finite: (x/T) · 1/(eˣ−1) · eˣ/(eˣ−1)
        d = C1L / lam**5 * (x / T) / em1 * (1.0 + 1.0 / em1)
    return np.where(np.isfinite(d), d, 0.0)


def wien_radiance(wavelength: ArrayLike, temperature: ArrayLike) -> NDArray[np.float64]:
    """Wien's approximation to Planck's law, L_λ ≈ c₁L λ⁻⁵ exp(−c₂/(λT)).

    Its relative error versus Planck is −exp(−c₂/(λT)): below 1 % while λT < 3.1e-3 m·K.

    Parameters
    ----------
    wavelength : array_like   Vacuum wavelength λ [m], > 0.
    temperature : array_like  Temperature T [K], > 0; broadcasts against ``wavelength``.

    Returns
    -------
    ndarray  Spectral radiance L_λ [W m⁻² sr⁻¹ m⁻¹].
    """
    lam = validate_wavelength(wavelength)
    T = validate_temperature(temperature)
    return C1L / lam**5 * np.exp(-C2 / (lam * T))


def wien_peak_wavelength(temperature: ArrayLike) -> NDArray[np.float64]:
    """Wavelength of maximum spectral radiance per unit wavelength (Wien's displacement law).

    Parameters
    ----------
    temperature : array_like  Temperature T [K], > 0.

    Returns
    -------
    ndarray  λ_max = b/T with b = c₂/4.965114… ≈ 2.897772e-3 m·K  [m].
    """
    T = validate_temperature(temperature)
    return (C2 / _WIEN_X) / T


def brightness_temperature(wavelength: ArrayLike, radiance: ArrayLike) -> NDArray[np.float64]:
    """Inverse of Planck's law at one wavelength: the blackbody temperature giving ``radiance``.

    T = c₂ / (λ ln(1 + c₁L/(λ⁵ L_λ))), exact (no Wien approximation).

    Parameters
    ----------
    wavelength : array_like  Vacuum wavelength λ [m], > 0.
    radiance : array_like    Spectral radiance L_λ [W m⁻² sr⁻¹ m⁻¹], > 0; broadcasts.

    Returns
    -------
    ndarray  Brightness (radiance) temperature T_λ [K].
    """
    lam = validate_wavelength(wavelength)
    L = _positive(radiance, "radiance", "W m⁻² sr⁻¹ m⁻¹")
    return C2 / (lam * np.log1p(C1L / (lam**5 * L)))


def wien_brightness_temperature(wavelength: ArrayLike, radiance: ArrayLike) -> NDArray[np.float64]:
    """Inverse of Wien's approximation: T = c₂ / (λ ln(c₁L/(λ⁵ L_λ))).

    Parameters
    ----------
    wavelength : array_like  Vacuum wavelength λ [m], > 0.
    radiance : array_like    Spectral radiance L_λ [W m⁻² sr⁻¹ m⁻¹], > 0; broadcasts.

    Returns
    -------
    ndarray  Wien brightness temperature [K].
    """
    lam = validate_wavelength(wavelength)
    L = _positive(radiance, "radiance", "W m⁻² sr⁻¹ m⁻¹")
    return C2 / (lam * np.log(C1L / (lam**5 * L)))


def _positive(value: ArrayLike, name: str, unit: str) -> NDArray[np.float64]:
    v = np.asarray(value, dtype=float)
    if v.size and (not np.all(np.isfinite(v)) or not np.all(v > 0)):
        raise ValueError(f"{name} must be finite and > 0 {unit}; got {_describe(v)}")
    return v


# --------------------------------------------------------------------------- band integrals

_GL4_X, _GL4_W = np.polynomial.legendre.leggauss(4)


def band_nodes(wavelength: ArrayLike, response: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Quadrature nodes [m] and weights [m] that integrate f(λ)·S(λ) for piecewise-linear S."""
    lam = validate_wavelength(wavelength, "response wavelength")
    S = np.asarray(response, dtype=float)
    if lam.ndim != 1 or lam.shape != S.shape or lam.size < 2:
        raise ValueError(
            f"response table must be two 1-D arrays of equal length >= 2; got shapes {lam.shape} and {S.shape}"
        )
    if not np.all(np.diff(lam) > 0):
        raise ValueError("response wavelength must be strictly increasing")
    if not np.all(np.isfinite(S)) or np.any(S < 0):
        raise ValueError(f"response must be finite and >= 0; got {_describe(S)}")
    a, b = lam[:-1, None], lam[1:, None]
    half = 0.5 * (b - a)
    x = 0.5 * (a + b) + half * _GL4_X[None, :]
    w = half * _GL4_W[None, :] * np.interp(x, lam, S)
    keep = w.reshape(-1) > 0
    return x.reshape(-1)[keep], w.reshape(-1)[keep]


def band_radiance(
    temperature: ArrayLike,
    wavelength: ArrayLike,
    response: ArrayLike,
    emissivity: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Band radiance of a (grey or spectral) emitter: L_b(T) = ∫ ε(λ) L_λ(λ, T) S(λ) dλ.

    Parameters
    ----------
    temperature : array_like  Temperature T [K], > 0, any shape.
    wavelength : array_like   Response table wavelengths λ_j [m], strictly increasing, shape (n,).
    response : array_like     Relative spectral response S(λ_j) [-], >= 0, shape (n,);
                              piecewise linear between samples, zero outside.
    emissivity : array_like, optional
                              Spectral emissivity ε(λ_j) [-] on the same wavelengths (piecewise
                              linear), or a scalar; default 1 (blackbody).

    Returns
    -------
    ndarray  Band radiance L_b [W m⁻² sr⁻¹], shape of ``temperature``.
    """
    T = validate_temperature(temperature)
    x, w = band_nodes(wavelength, response)
    if emissivity is not None:
        eps = np.asarray(emissivity, dtype=float)
        if np.any(eps < 0) or np.any(eps > 1) or not np.all(np.isfinite(eps)):
            raise ValueError(f"emissivity must be within [0, 1]; got {_describe(eps)}")
        w = w * (np.interp(x, np.asarray(wavelength, float), eps) if eps.ndim else float(eps))
    flat = T.reshape(-1)
    out = np.empty(flat.shape)
    step = max(1, 2_000_000 // max(x.size, 1))
    for i in range(0, flat.size, step):
        t = flat[i : i + step, None]
        with np.errstate(over="ignore"):
            out[i : i + step] = (C1L / x**5 / np.expm1(C2 / (x * t))) @ w
    return out.reshape(T.shape)


def _band_radiance_dT(T: NDArray[np.float64], x: NDArray[np.float64], w: NDArray[np.float64]) -> NDArray[np.float64]:
    flat = T.reshape(-1)
    out = np.empty(flat.shape)
    step = max(1, 2_000_000 // max(x.size, 1))
    for i in range(0, flat.size, step):
        out[i : i + step] = planck_radiance_dT(x[None, :], flat[i : i + step, None]) @ w
    return out.reshape(T.shape)


@functools.lru_cache(maxsize=64)
def _inverter_tables(lam_bytes: bytes, S_bytes: bytes, t_min: float, t_max: float, n_grid: int) -> tuple:
    """Quadrature nodes and the ln L_b → 1/T spline of one response (memoised: building it costs
    n_grid band integrals, and cameras build inverters for the same few responses again and again)."""
    lam = np.frombuffer(lam_bytes, dtype=float)
    S = np.frombuffer(S_bytes, dtype=float)
    x, w = band_nodes(lam, S)
    inv_t = np.linspace(1.0 / t_max, 1.0 / t_min, n_grid)
    lnL = np.log(band_radiance(1.0 / inv_t, lam, S))
    order = np.argsort(lnL)
    return (x, w, CubicSpline(lnL[order], inv_t[order]), (float(lnL.min()), float(lnL.max())), CubicSpline(inv_t, lnL))


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BandInverter:
    """Inverts band radiance to band brightness temperature for one spectral response.

    A cubic spline of 1/T against ln L_b on a dense grid (``n_grid`` points, uniform in
    1/T over [t_min, t_max]) inverts to better than 1e-10 relative over 150–20000 K for
    the shipped bands (measured: 7e-11 worst, at 20000 K; the tests require 1e-9);
    ``newton_steps`` exact Newton iterations on the quadrature polish it to float64
    round-off (each costs two full band integrals per value).

    Parameters
    ----------
    wavelength : array_like  Response table wavelengths [m], shape (n,).
    response : array_like    Relative spectral response S [-], shape (n,).
    t_min, t_max : float     Temperature range of the inversion [K]; values outside raise.
    n_grid : int             Spline grid size [-].
    """

    wavelength: NDArray[np.float64]
    response: NDArray[np.float64]
    t_min: float = 150.0
    t_max: float = 20000.0
    n_grid: int = 16384
    _x: NDArray[np.float64] = field(init=False, repr=False)
    _w: NDArray[np.float64] = field(init=False, repr=False)
    _spline: CubicSpline = field(init=False, repr=False)
    _lnL_range: tuple[float, float] = field(init=False, repr=False)
    _forward: CubicSpline = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (0 < self.t_min < self.t_max):
            raise ValueError(f"need 0 K < t_min < t_max; got t_min={self.t_min!r} K, t_max={self.t_max!r} K")
        lam = np.ascontiguousarray(self.wavelength, dtype=float)
        S = np.ascontiguousarray(self.response, dtype=float)
        x, w, spline, lnL_range, forward = _inverter_tables(
            lam.tobytes(), S.tobytes(), float(self.t_min), float(self.t_max), int(self.n_grid)
        )
        object.__setattr__(self, "_x", x)
        object.__setattr__(self, "_w", w)
        object.__setattr__(self, "_spline", spline)
        object.__setattr__(self, "_lnL_range", lnL_range)
        object.__setattr__(self, "_forward", forward)

    def radiance(self, temperature: ArrayLike) -> NDArray[np.float64]:
        """Band radiance [W m⁻² sr⁻¹] at ``temperature`` [K] within [t_min, t_max], from the same dense
        table (spline of ln L_b in 1/T; < 1e-10 relative): :func:`band_radiance` without its quadrature."""
        T = validate_temperature(temperature)
        if T.size and (T.min() < self.t_min or T.max() > self.t_max):
            raise ValueError(f"temperature {_describe(T)} K is outside the table range [{self.t_min}, {self.t_max}] K")
        return np.exp(self._forward(1.0 / T))

    def __call__(self, radiance: ArrayLike, newton_steps: int = 0) -> NDArray[np.float64]:
        """Band brightness temperature [K] of band radiance ``radiance`` [W m⁻² sr⁻¹] (> 0)."""
        L = _positive(radiance, "band radiance", "W m⁻² sr⁻¹")
        lnL = np.log(L)
        lo, hi = self._lnL_range
        if lnL.size and (lnL.min() < lo - 1e-12 or lnL.max() > hi + 1e-12):
            raise ValueError(
                f"band radiance {_describe(L)} W m⁻² sr⁻¹ is outside the inversion range "
                f"[{np.exp(lo):.4g}, {np.exp(hi):.4g}] (T in [{self.t_min}, {self.t_max}] K)"
            )
        T = 1.0 / self._spline(lnL)
        for _ in range(newton_steps):
            f = band_radiance(T, self.wavelength, self.response) - L
            T = T - f / _band_radiance_dT(T, self._x, self._w)
        return T


def band_brightness_temperature(radiance: ArrayLike, wavelength: ArrayLike, response: ArrayLike) -> NDArray[np.float64]:
    """Band brightness temperature: the blackbody T whose band radiance equals ``radiance``.

    Parameters
    ----------
    radiance : array_like    Band radiance L_b [W m⁻² sr⁻¹], > 0, any shape.
    wavelength : array_like  Response table wavelengths [m], shape (n,).
    response : array_like    Relative spectral response S [-], shape (n,).

    Returns
    -------
    ndarray  Band brightness temperature [K], shape of ``radiance``; round-trips
             :func:`band_radiance` to better than 1e-10 relative within 150–20000 K.
    """
    return BandInverter(wavelength=np.asarray(wavelength, float), response=np.asarray(response, float))(radiance)
