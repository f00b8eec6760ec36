"""Two-colour (ratio) temperature from two channels, per pixel.

Wien form (light-field paper eqs. 16, 17, 19)
    With Wien's law I_k = ε_k c₁ λ_k⁻⁵ exp(−c₂/(λ_k T)) at two wavelengths λ₁ > λ₂
    (R = 610 nm, G = 530 nm in the paper),

        T = c₂ (1/λ₂ − 1/λ₁) / ( ln(I₁/I₂) − ln(ε₁/ε₂) − 5 ln(λ₂/λ₁) ).        (16)

    Grey body: ε₁ = ε₂ (eq. 17, eq. 19 with the calibrated I_R, I_G).  Non-grey with a
    known exponent, ε ∝ λ^−α: ln(ε₁/ε₂) = −α ln(λ₁/λ₂).  The paper's eq. 9/10 carry a
    1/π that cancels in the ratio; c₂ here is the exact hc/k (the paper prints 0.014388).

Grey assumption on a non-grey body (closed form)
    Subtracting eq. 17 from eq. 16 at the same I₁/I₂:

        1/T_grey − 1/T = ln(ε₁/ε₂) / (c₂ (1/λ₂ − 1/λ₁))
                       = −α ln(λ₁/λ₂) · λ₁λ₂ / (c₂ (λ₁ − λ₂)),

    which is < 0 for α > 0 and λ₁ > λ₂: assuming grey soot (α = 1.39, Hottel–Broughton's
    visible value) where ε falls with λ biases the ratio temperature *upward*.  Exact for
    monochromatic Wien channels; for bands it holds with effective wavelengths to first
    order (:func:`grey_ratio_temperature`).

Band form
    A channel really records L_k = ∫ ε(λ) B_λ(λ, T) S_k(λ) dλ.  For ε = ε₀ (λ/λ_ref)^−α
    the ratio ρ(T) = L₁/L₂ does not depend on ε₀; :class:`BandRatioInverter` tabulates
    ρ(T) of the nominal responses, checks it is monotone and inverts it — no Wien, no
    effective wavelength.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from pyrosynth.recon._checks import finite_array, temperature_array, wavelength_scalar
from pyrosynth.recon.camera_data import NominalChannel
from pyrosynth.sim.physics.constants import C2
from pyrosynth.sim.physics.radiometry import band_radiance

__all__ = ["ratio_temperature_Wien", "grey_ratio_temperature", "BandRatioInverter", "band_ratio_inverter"]


def _wavelength_pair(wavelength_1: float, wavelength_2: float) -> tuple[float, float]:
    l1 = wavelength_scalar(wavelength_1, "wavelength_1")
    l2 = wavelength_scalar(wavelength_2, "wavelength_2")
    if l1 == l2:
        raise ValueError(f"the two wavelengths must differ; got {l1!r} m twice")
    return l1, l2


def _alpha(alpha: float) -> float:
    a = float(finite_array(alpha, "alpha", "-"))
    return a


def ratio_temperature_Wien(
    radiance_1: ArrayLike,
    radiance_2: ArrayLike,
    wavelength_1: float,
    wavelength_2: float,
    alpha: float = 0.0,
) -> NDArray[np.float64]:
    """Two-colour temperature in Wien's approximation (light-field paper eq. 16; eq. 17/19 for α = 0).

    Parameters
    ----------
    radiance_1, radiance_2 : array_like  Spectral radiances I₁, I₂ at λ₁, λ₂ [W m⁻² sr⁻¹ m⁻¹]
                                        (any common factor cancels); broadcast together.
    wavelength_1, wavelength_2 : float  λ₁, λ₂ [m] (either order).
    alpha : float                       Emissivity exponent, ε ∝ λ^−α [-]; 0 = grey body.

    Returns
    -------
    ndarray  Ratio temperature T [K]; NaN where a radiance is not > 0 or the formula gives T <= 0.
    """
    l1, l2 = _wavelength_pair(wavelength_1, wavelength_2)
    a = _alpha(alpha)
    I1, I2 = np.broadcast_arrays(np.asarray(radiance_1, dtype=float), np.asarray(radiance_2, dtype=float))
    ok = np.isfinite(I1) & np.isfinite(I2) & (I1 > 0) & (I2 > 0)
    log_ratio = np.log(np.where(ok, I1, 1.0) / np.where(ok, I2, 1.0))
    log_eps_ratio = -a * np.log(l1 / l2)
    denom = log_ratio - log_eps_ratio - 5.0 * np.log(l2 / l1)
    num = C2 * (1.0 / l2 - 1.0 / l1)
    with np.errstate(divide="ignore", invalid="ignore"):
        T = num / denom
    return np.where(ok & (T > 0) & np.isfinite(T), T, np.nan)


def grey_ratio_temperature(
    temperature: ArrayLike, wavelength_1: float, wavelength_2: float, alpha: float
) -> NDArray[np.float64]:
    """The ratio temperature a grey-body pyrometer reports for a body with ε ∝ λ^−α (closed form).

    1/T_grey = 1/T − α ln(λ₁/λ₂) λ₁λ₂ / (c₂ (λ₁ − λ₂))   (see the module docstring).

    Parameters
    ----------
    temperature : array_like      True temperature T [K].
    wavelength_1, wavelength_2 : float  λ₁, λ₂ [m].
    alpha : float                 Emissivity exponent of the body [-].

    Returns
    -------
    ndarray  T_grey [K] (NaN where 1/T_grey <= 0: the grey formula has no positive answer).
    """
    T = temperature_array(temperature)
    l1, l2 = _wavelength_pair(wavelength_1, wavelength_2)
    a = _alpha(alpha)
    inv = 1.0 / T - a * np.log(l1 / l2) * l1 * l2 / (C2 * (l1 - l2))
    with np.errstate(divide="ignore"):
        return np.where(inv > 0, 1.0 / np.where(inv > 0, inv, 1.0), np.nan)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BandRatioInverter:
    """Exact band-ratio thermometry: T from ρ = L₁/L₂ of two nominal band responses.

    ρ(T) = ∫ λ^−α B_λ(λ, T) S₁ dλ / ∫ λ^−α B_λ(λ, T) S₂ dλ is tabulated on ``n_grid``
    temperatures uniform in 1/T over [t_min, t_max] (the band integrals of
    :func:`pyrosynth.sim.physics.radiometry.band_radiance`, with λ^−α as a spectral emissivity sampled on the
    response table — the forward model's convention), checked
    strictly monotone, and inverted with a cubic spline of 1/T against ln ρ (interpolation
    error < 1e-9 relative for the default grid; the tests check it against a root finder).

    Parameters
    ----------
    channel_1, channel_2 : NominalChannel  The two channels (any order).
    alpha : float                          Emissivity exponent, ε ∝ λ^−α [-]; 0 = grey.
    t_min, t_max : float                   Tabulated temperature range [K]; ratios outside give NaN.
    n_grid : int                           Table size [-].
    """

    channel_1: NominalChannel
    channel_2: NominalChannel
    alpha: float = 0.0
    t_min: float = 400.0
    t_max: float = 6000.0
    n_grid: int = 2048
    _spline: CubicSpline = field(init=False, repr=False)
    _log_ratio_range: tuple[float, float] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "alpha", _alpha(self.alpha))
        lo, hi = temperature_array([self.t_min, self.t_max], "t_min, t_max")
        if not lo < hi:
            raise ValueError(f"need t_min < t_max; got t_min={self.t_min!r} K, t_max={self.t_max!r} K")
        inv_t = np.linspace(1.0 / hi, 1.0 / lo, self.n_grid)
        lnr = np.log(self.band_ratio(1.0 / inv_t))
        d = np.diff(lnr)
        if not (np.all(d > 0) or np.all(d < 0)):
            raise ValueError(
                f"band ratio {self.channel_1.name}/{self.channel_2.name} is not monotone in T over "
                f"[{lo}, {hi}] K; the two responses cannot be used for ratio thermometry"
            )
        order = np.argsort(lnr)
        object.__setattr__(self, "_spline", CubicSpline(lnr[order], inv_t[order]))
        object.__setattr__(self, "_log_ratio_range", (float(lnr.min()), float(lnr.max())))

    def _emissivity(self, channel: NominalChannel) -> NDArray[np.float64] | None:
        """(λ/λ_ref)^−α on the channel's table, with one λ_ref for both channels (so the
        factor cancels in the ratio) chosen to keep the values within [0, 1]."""
        if self.alpha == 0.0:
            return None
        tables = (self.channel_1.wavelength, self.channel_2.wavelength)
        lam_ref = min(t[0] for t in tables) if self.alpha > 0 else max(t[-1] for t in tables)
        return np.minimum((channel.wavelength / lam_ref) ** (-self.alpha), 1.0)

    def band_ratio(self, temperature: ArrayLike) -> NDArray[np.float64]:
        """ρ(T) = L₁/L₂ of a body with ε ∝ λ^−α at ``temperature`` [K] [-]."""
        T = temperature_array(temperature)
        c1, c2 = self.channel_1, self.channel_2
        L1 = band_radiance(T, c1.wavelength, c1.response, self._emissivity(c1))
        L2 = band_radiance(T, c2.wavelength, c2.response, self._emissivity(c2))
        return L1 / L2

    def __call__(self, ratio: ArrayLike) -> NDArray[np.float64]:
        """Temperature [K] of band ratio ``ratio`` = L₁/L₂ [-]; NaN where not > 0 or outside the table."""
        r = np.asarray(ratio, dtype=float)
        ok = np.isfinite(r) & (r > 0)
        lnr = np.log(np.where(ok, r, 1.0))
        lo, hi = self._log_ratio_range
        ok &= (lnr >= lo) & (lnr <= hi)
        out = np.full(r.shape, np.nan)
        out[ok] = 1.0 / self._spline(lnr[ok])
        return out


_INVERTERS: dict[tuple, BandRatioInverter] = {}


def band_ratio_inverter(channel_1: NominalChannel, channel_2: NominalChannel, alpha: float = 0.0) -> BandRatioInverter:
    """A :class:`BandRatioInverter`, shared between calls with the same response tables and α
    (building one costs ``n_grid`` pairs of band integrals; a camera's frames all use the same)."""
    key = (
        channel_1.wavelength.tobytes(),
        channel_1.response.tobytes(),
        channel_2.wavelength.tobytes(),
        channel_2.response.tobytes(),
        float(alpha),
    )
    if key not in _INVERTERS:
        if len(_INVERTERS) >= 64:
            _INVERTERS.pop(next(iter(_INVERTERS)))
        _INVERTERS[key] = BandRatioInverter(channel_1=channel_1, channel_2=channel_2, alpha=alpha)
    return _INVERTERS[key]
