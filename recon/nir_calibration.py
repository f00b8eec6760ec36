"""The stereo-NIR paper's calibration models: T_R as a function of net signal I_D and integration time t_i.

All three share the interface described in :mod:`pyrosynth.recon.radiometric_calibration`
(``temperature``, ``signal``, ``rate_range``, ``to_dict``).  I_D is the dark-subtracted,
temporally averaged signal [DN]; t_i the integration time [s].

Extended wavelength, eqs. 9–11 (Petrocelli, Sentenac & Le Maoult; the "[8]" model)
    I_D = t_i · D · exp(−c₂ / (λ_x(T) T)),   1/λ_x(T) = a₀ + a₁/T (+ a₂/T²)
    ⇒ ln(I_D/t_i) = ln D − c₂ a₀/T − c₂ a₁/T² (− c₂ a₂/T³)                      (eq. 11)
  linear in the unknowns (ln D, a₀, a₁, a₂): solved by least squares through the SVD
  (``numpy.linalg.lstsq``), as the paper does.  Degree 2 has (a₀, a₁), degree 3 adds a₂.
  λ_x is an "extended effective wavelength" [m]; c₂ is the exact hc/k (the paper prints
  14388 K µm: the fitted a's absorb the difference, T_R is unaffected).  Inversion solves
  the cubic/quartic in x = 1/T on the calibrated range ×(1/1.25, 1.25) where it is
  monotone (vectorised table start + Newton, :mod:`pyrosynth.recon._monotone`); outside → NaN.
  The model assumes I_D ∝ t_i (linear ADC), which the paper checks at 75 % of full scale.

Polynomial, eq. 13
    T_R = Σ_{j=0..n} a_j I_D^j + Σ_{k=0..m} b_k t_i^k,  default n = m = 4.
  a₀ and b₀ are one and the same constant, so b₀ is dropped (b₀ ≡ 0).  Variables are
  scaled by the calibration maxima (I_D/I_s, t_i/t_s) before the least-squares (SVD) fit;
  rank-deficient designs (e.g. one integration time) get the minimum-norm solution.

Power function, eq. 14
    T_R = a I_D^b t_i^c
  fitted linearly in logarithms (ln T = ln a + b ln I + c ln t), then refined by
  Levenberg–Marquardt on the temperature residuals (what the comparison tables score).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from pyrosynth.recon._checks import finite_array, temperature_array
from pyrosynth.recon._monotone import invert_monotone, is_monotone
from pyrosynth.recon.camera_data import NominalChannel
from pyrosynth.recon.lab_data import BlackbodySeries
from pyrosynth.recon.radiometric_calibration import rate_range, signal_and_time
from pyrosynth.sim.physics.constants import C2

__all__ = [
    "ExtendedWavelengthModel",
    "PolynomialModel",
    "PowerModel",
    "fit_extended_wavelength",
    "fit_ew2",
    "fit_ew3",
    "fit_polynomial",
    "fit_power",
]

#: Factor by which the models may extrapolate beyond the calibrated temperatures / signals [-].
EXTRAPOLATION = 1.25


def _positive_signal(s: NDArray[np.float64]) -> NDArray[np.float64]:
    """Signal with non-positive or non-finite entries replaced by NaN (they have no logarithm)."""
    return np.where(np.isfinite(s) & (s > 0), s, np.nan)


# --------------------------------------------------------------------------- extended wavelength


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ExtendedWavelengthModel:
    """Extended-wavelength calibration (stereo-NIR paper eqs. 9–11), degree 2 or 3.

    Parameters
    ----------
    channel : str              Channel name.
    log_D : float              ln D, D in [DN s⁻¹].
    a : tuple of float         (a₀ [m⁻¹], a₁ [m⁻¹ K], a₂ [m⁻¹ K²]) — two entries for degree 2.
    temperature_range : (float, float)  Calibrated set-points (min, max) [K].
    rate_range : (float, float)         Calibrated I_D/t_i (min, max) [DN s⁻¹].
    """

    channel: str
    log_D: float
    a: tuple[float, ...]
    temperature_range: tuple[float, float]
    rate_range: tuple[float, float]

    def __post_init__(self) -> None:
        a = tuple(float(v) for v in finite_array(self.a, "a", "m⁻¹ K^k"))
        if len(a) not in (2, 3):
            raise ValueError(f"extended-wavelength model needs 2 or 3 coefficients a_k; got {len(a)}")
        object.__setattr__(self, "a", a)

    @property
    def degree(self) -> int:
        """Model degree (2 or 3): the number of 1/T terms in eq. 11 [-]."""
        return len(self.a)

    @property
    def kind(self) -> str:
        """Registry name, ``"ew2"`` or ``"ew3"``."""
        return f"ew{self.degree}"

    def log_rate(self, temperature: ArrayLike) -> NDArray[np.float64]:
        """ln(I_D/t_i) of eq. 11 at ``temperature`` [K] (I_D/t_i in DN s⁻¹)."""
        x = 1.0 / temperature_array(temperature)
        return self._poly(x)

    def _poly(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(self.log_D - C2 * sum(ak * x ** (k + 1) for k, ak in enumerate(self.a)), np.float64)

    def _dpoly(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(-C2 * sum((k + 1) * ak * x**k for k, ak in enumerate(self.a)), np.float64)

    def extended_wavelength(self, temperature: ArrayLike) -> NDArray[np.float64]:
        """λ_x(T) = 1/(a₀ + a₁/T + a₂/T²) of eq. 10 [m]."""
        T = temperature_array(temperature)
        return np.asarray(1.0 / sum(ak / T**k for k, ak in enumerate(self.a)), np.float64)

    def _x_bounds(self) -> tuple[float, float]:
        t_lo, t_hi = self.temperature_range
        return 1.0 / (t_hi * EXTRAPOLATION), EXTRAPOLATION / t_lo

    def temperature(self, signal: ArrayLike, integration_time: ArrayLike) -> NDArray[np.float64]:
        """Radiance temperature T_R [K]: root of eq. 11 in 1/T; NaN outside the calibrated range ×1.25."""
        s, t = signal_and_time(signal, integration_time)
        y = np.log(_positive_signal(s) / t)
        lo, hi = self._x_bounds()
        x = invert_monotone(self._poly, self._dpoly, y, lo, hi)
        return 1.0 / x

    def signal(self, temperature: ArrayLike, integration_time: ArrayLike) -> NDArray[np.float64]:
        """Net signal I_D = t_i exp(eq. 11) [DN]."""
        y = self.log_rate(temperature)
        y, t = signal_and_time(y, integration_time)
        return t * np.exp(y)

    def to_dict(self) -> dict:
        """JSON-ready record."""
        return {
            "kind": self.kind,
            "channel": self.channel,
            "log_D_DN_s-1": self.log_D,
            "a_m-1_K^k": list(self.a),
            "temperature_range_K": list(self.temperature_range),
        }


def fit_extended_wavelength(
    series: BlackbodySeries, channel: NominalChannel, *, degree: int = 3
) -> ExtendedWavelengthModel:
    """Fit eq. 11 by linear least squares (SVD), degree 2 or 3.

    Parameters
    ----------
    series : BlackbodySeries   Set-points (> degree + 1 of them), any integration times; net signal > 0.
    channel : NominalChannel   The channel (only its name is used).
    degree : int               2 or 3.
    """
    if degree not in (2, 3):
        raise ValueError(f"extended-wavelength degree must be 2 or 3; got {degree!r}")
    if series.size < degree + 1:
        raise ValueError(
            f"the degree-{degree} extended-wavelength fit needs >= {degree + 1} set-points; got {series.size}"
        )
    I = series.positive_net(channel.name, f"ew{degree} fit")
    y = np.log(I / series.integration_time)
    T_s = float(series.temperature.max())
    u = T_s / series.temperature  # scaled 1/T, ~1, for a well-conditioned design
    A = np.stack([np.ones_like(u)] + [-(u ** (k + 1)) for k in range(degree)], axis=1)
    beta, *_ = np.linalg.lstsq(A, y, rcond=None)
    a = tuple(float(beta[k + 1] * T_s ** (k + 1) / C2) for k in range(degree))
    model = ExtendedWavelengthModel(
        channel=channel.name,
        log_D=float(beta[0]),
        a=a,
        temperature_range=(float(series.temperature.min()), T_s),
        rate_range=rate_range(series, channel.name),
    )
    if not is_monotone(model._poly, *model._x_bounds()):
        raise ValueError(
            f"the fitted ew{degree} model of channel {channel.name!r} is not monotone in T over "
            f"{model.temperature_range[0] / EXTRAPOLATION:.1f}-{T_s * EXTRAPOLATION:.1f} K, so it cannot be "
            "inverted; too few or too noisy set-points for this degree?"
        )
    return model


def fit_ew2(series: BlackbodySeries, channel: NominalChannel) -> ExtendedWavelengthModel:
    """Degree-2 extended-wavelength fit (eq. 11 with a₀, a₁)."""
    return fit_extended_wavelength(series, channel, degree=2)


def fit_ew3(series: BlackbodySeries, channel: NominalChannel) -> ExtendedWavelengthModel:
    """Degree-3 extended-wavelength fit (eq. 11 with a₀, a₁, a₂)."""
    return fit_extended_wavelength(series, channel, degree=3)


# --------------------------------------------------------------------------- polynomial, eq. 13


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PolynomialModel:
    """Polynomial calibration T_R = Σ a_j (I/I_s)^j + Σ_{k>=1} b_k (t/t_s)^k (stereo-NIR eq. 13).

    Parameters
    ----------
    channel : str                    Channel name.
    a : tuple of float               a₀ … a_n [K] (coefficients of the scaled signal).
    b : tuple of float               b₁ … b_m [K] (coefficients of the scaled time; b₀ ≡ 0, merged into a₀).
    signal_scale : float             I_s [DN].
    time_scale : float               t_s [s].
    signal_range : (float, float)    Calibrated net signals (min, max) [DN].
    rate_range : (float, float)      Calibrated I_D/t_i [DN s⁻¹].
    """

    kind: ClassVar[str] = "polynomial"
    channel: str
    a: tuple[float, ...]
    b: tuple[float, ...]
    signal_scale: float
    time_scale: float
    signal_range: tuple[float, float]
    rate_range: tuple[float, float]

    def _time_part(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        ts = t / self.time_scale
        return np.asarray(sum(bk * ts ** (k + 1) for k, bk in enumerate(self.b)), np.float64)

    def temperature(self, signal: ArrayLike, integration_time: ArrayLike) -> NDArray[np.float64]:
        """T_R [K] of eq. 13 (evaluated directly; NaN where the signal is NaN)."""
        s, t = signal_and_time(signal, integration_time)
        return np.polynomial.polynomial.polyval(s / self.signal_scale, self.a) + self._time_part(t)

    def signal(self, temperature: ArrayLike, integration_time: ArrayLike) -> NDArray[np.float64]:
        """Net signal [DN] solving eq. 13 for I_D on the calibrated signals ×(1/1.25, 1.25); NaN outside.

        Raises ValueError where the fitted polynomial is not monotone in I_D on that range.
        """
        T = temperature_array(temperature)
        T, t = signal_and_time(T, integration_time)
        P = np.polynomial.Polynomial(self.a)
        lo, hi = (
            self.signal_range[0] / EXTRAPOLATION / self.signal_scale,
            self.signal_range[1] * EXTRAPOLATION / self.signal_scale,
        )
        return invert_monotone(P, P.deriv(), T - self._time_part(t), lo, hi) * self.signal_scale

    def to_dict(self) -> dict:
        """JSON-ready record."""
        return {
            "kind": self.kind,
            "channel": self.channel,
            "a_K": list(self.a),
            "b_K": list(self.b),
            "signal_scale_dn": self.signal_scale,
            "time_scale_s": self.time_scale,
        }


def fit_polynomial(series: BlackbodySeries, channel: NominalChannel, *, n: int = 4, m: int = 4) -> PolynomialModel:
    """Fit eq. 13 by linear least squares (SVD; minimum-norm if rank-deficient).

    Parameters
    ----------
    series : BlackbodySeries   Set-points; net signal > 0.
    channel : NominalChannel   The channel (only its name is used).
    n, m : int                 Degrees in I_D and in t_i (>= 0).
    """
    if not (isinstance(n, int) and isinstance(m, int) and n >= 0 and m >= 0):
        raise ValueError(f"polynomial degrees n, m must be integers >= 0; got n={n!r}, m={m!r}")
    I = series.positive_net(channel.name, "polynomial fit")
    t = series.integration_time
    I_s, t_s = float(I.max()), float(t.max())
    cols = [(I / I_s) ** j for j in range(n + 1)] + [(t / t_s) ** k for k in range(1, m + 1)]
    coef, *_ = np.linalg.lstsq(np.stack(cols, axis=1), series.temperature, rcond=None)
    return PolynomialModel(
        channel=channel.name,
        a=tuple(float(v) for v in coef[: n + 1]),
        b=tuple(float(v) for v in coef[n + 1 :]),
        signal_scale=I_s,
        time_scale=t_s,
        signal_range=(float(I.min()), I_s),
        rate_range=rate_range(series, channel.name),
    )


# --------------------------------------------------------------------------- power function, eq. 14


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PowerModel:
    """Power-function calibration T_R = a I_D^b t_i^c (stereo-NIR eq. 14).

    Parameters
    ----------
    channel : str    Channel name.
    log_a : float    ln a, with a in [K DN^-b s^-c].
    b, c : float     Exponents of I_D [DN] and t_i [s] [-].
    rate_range : (float, float)  Calibrated I_D/t_i [DN s⁻¹].
    """

    kind: ClassVar[str] = "power"
    channel: str
    log_a: float
    b: float
    c: float
    rate_range: tuple[float, float]

    def __post_init__(self) -> None:
        if self.b == 0:
            raise ValueError("power model exponent b must be non-zero (T_R must depend on I_D)")

    def temperature(self, signal: ArrayLike, integration_time: ArrayLike) -> NDArray[np.float64]:
        """T_R [K] of eq. 14; NaN where the net signal is not > 0."""
        s, t = signal_and_time(signal, integration_time)
        return np.exp(self.log_a + self.b * np.log(_positive_signal(s)) + self.c * np.log(t))

    def signal(self, temperature: ArrayLike, integration_time: ArrayLike) -> NDArray[np.float64]:
        """I_D = (T/(a t^c))^(1/b) [DN]."""
        T = temperature_array(temperature)
        T, t = signal_and_time(T, integration_time)
        return np.exp((np.log(T) - self.log_a - self.c * np.log(t)) / self.b)

    def to_dict(self) -> dict:
        """JSON-ready record."""
        return {"kind": self.kind, "channel": self.channel, "log_a": self.log_a, "b": self.b, "c": self.c}


def fit_power(series: BlackbodySeries, channel: NominalChannel) -> PowerModel:
    """Fit eq. 14: linear least squares on logarithms, then Levenberg–Marquardt on T residuals [K].

    Parameters
    ----------
    series : BlackbodySeries   >= 3 set-points; net signal > 0.
    channel : NominalChannel   The channel (only its name is used).
    """
    if series.size < 3:
        raise ValueError(f"the power-function fit needs >= 3 set-points; got {series.size}")
    I = series.positive_net(channel.name, "power fit")
    lnI, lnt, T = np.log(I), np.log(series.integration_time), series.temperature
    A = np.stack([np.ones_like(lnI), lnI, lnt], axis=1)
    p0, *_ = np.linalg.lstsq(A, np.log(T), rcond=None)

    def residual(p):
        return np.exp(A @ p) - T

    def jacobian(p):
        return np.exp(A @ p)[:, None] * A

    p = least_squares(residual, p0, jac=jacobian, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    return PowerModel(
        channel=channel.name,
        log_a=float(p[0]),
        b=float(p[1]),
        c=float(p[2]),
        rate_range=rate_range(series, channel.name),
    )
