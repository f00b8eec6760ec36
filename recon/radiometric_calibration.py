"""Blackbody radiometric calibration of one camera channel: signal ↔ radiance ↔ temperature.

Every fitted model is a frozen dataclass with the same interface, so methods and the
harness can use any of them:

``kind``                       registry name of the model (``"band_response"``, ``"ew3"``, …)
``channel``                    name of the channel it calibrates
``temperature(signal, t)``     radiance temperature T_R [K] of net signal [DN] at integration time t [s]
``signal(T, t)``               the net signal [DN] the model predicts for a blackbody at T [K]
``rate_range``                 (min, max) of net signal / t over the calibration [DN s⁻¹]
``to_dict()``                  JSON-ready record of the fitted numbers (units in the keys)

and, where the model knows radiance:

``spectral_radiance(signal, t)`` spectral radiance at the channel's effective wavelength
                                 [W m⁻² sr⁻¹ m⁻¹] (what the ratio-Wien method needs)
``band_radiance(signal, t)``     band radiance ∫ L_λ S dλ [W m⁻² sr⁻¹] (what band methods need)

This module holds the light-field paper's cubic grey-level fit (eq. 18) and a physically
based band-response fit; :mod:`pyrosynth.recon.nir_calibration` holds the stereo-NIR paper's models.
Signals are net signals (dark subtracted, :meth:`pyrosynth.recon.lab_data.BlackbodySeries.net`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.recon._checks import describe, finite_array, positive_array, positive_scalar, wavelength_scalar
from pyrosynth.recon._monotone import invert_monotone
from pyrosynth.recon.camera_data import NominalChannel
from pyrosynth.recon.lab_data import BlackbodySeries
from pyrosynth.sim.physics.radiometry import brightness_temperature, planck_radiance

__all__ = [
    "CubicGreyLevelModel",
    "BandResponseModel",
    "fit_cubic_greylevel",
    "fit_band_response",
    "signal_and_time",
]


def signal_and_time(signal: ArrayLike, integration_time: ArrayLike) -> tuple[NDArray, NDArray]:
    """Net signal [DN] (NaN allowed: masked pixels) and integration time [s] (> 0), broadcast together."""
    s = np.asarray(signal, dtype=float)
    t = positive_array(integration_time, "integration_time", "s")
    try:
        s, t = np.broadcast_arrays(s, t)
    except ValueError:
        raise ValueError(
            f"signal of shape {s.shape} and integration_time of shape {t.shape} do not broadcast"
        ) from None
    return s, t


def rate_range(series: BlackbodySeries, channel: str) -> tuple[float, float]:
    """(min, max) of net signal / integration time over a series [DN s⁻¹]."""
    r = series.net(channel) / series.integration_time
    return float(r.min()), float(r.max())


# --------------------------------------------------------------------------- light-field paper, eq. 18


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class CubicGreyLevelModel:
    """The light-field paper's grey-level → radiation-intensity fit (eq. 18), one channel.

    I = c₀ + c₁ G + c₂ G² + c₃ G³, with G = net signal / ``full_scale_dn`` the grey level
    (the paper's "binary grayscale value" in [0, 1]) and I the channel's radiation
    intensity, which the paper computes from each set-point with Planck's law at the
    channel's response wavelength (610/530/460 nm for R/G/B): I = B_λ(λ, T_BB).  So I is a
    spectral radiance [W m⁻² sr⁻¹ m⁻¹] *at one wavelength*, although the camera integrates
    over a band; the cubic absorbs the difference for blackbodies.  The fit holds for the
    single exposure it was recorded at (the paper: 0.3 ms).

    Parameters
    ----------
    channel : str                      Channel name.
    wavelength : float                 The channel's wavelength λ used for I [m].
    coefficients : (c0, c1, c2, c3)    Fit coefficients [W m⁻² sr⁻¹ m⁻¹ per unit G^j].
    full_scale_dn : float              Signal that maps to G = 1 [DN].
    integration_time : float           Exposure of the calibration [s].
    rate_range : (float, float)        Calibrated net signal / t [DN s⁻¹].
    """

    kind: ClassVar[str] = "cubic_greylevel"
    channel: str
    wavelength: float
    coefficients: tuple[float, float, float, float]
    full_scale_dn: float
    integration_time: float
    rate_range: tuple[float, float]

    def __post_init__(self) -> None:
        c = tuple(float(v) for v in finite_array(self.coefficients, "coefficients", "W m⁻² sr⁻¹ m⁻¹"))
        if len(c) != 4:
            raise ValueError(f"coefficients must be (c0, c1, c2, c3); got {len(c)} numbers")
        object.__setattr__(self, "coefficients", c)

    def _check_time(self, integration_time: ArrayLike) -> None:
        t = positive_array(integration_time, "integration_time", "s")
        if not np.allclose(t, self.integration_time, rtol=1e-9, atol=0):
            raise ValueError(
                f"cubic grey-level model of channel {self.channel!r} was fitted at integration_time "
                f"{self.integration_time!r} s; got {describe(t)} s — the paper's eq. 18 holds for one exposure"
            )

    def _grey_level(self, signal: ArrayLike, integration_time: ArrayLike) -> NDArray[np.float64]:
        s, t = signal_and_time(signal, integration_time)
        self._check_time(t)
        return s / self.full_scale_dn

    def spectral_radiance(self, signal: ArrayLike, integration_time: ArrayLike) -> NDArray[np.float64]:
        """Radiation intensity I(G) [W m⁻² sr⁻¹ m⁻¹] of net ``signal`` [DN] (eq. 18)."""
        G = self._grey_level(signal, integration_time)
        return np.asarray(np.polynomial.polynomial.polyval(G, self.coefficients), np.float64)

    def temperature(self, signal: ArrayLike, integration_time: ArrayLike) -> NDArray[np.float64]:
        """Radiance temperature [K]: inverse Planck of I at λ; NaN where I <= 0 or the signal is NaN."""
        I = self.spectral_radiance(signal, integration_time)
        ok = np.isfinite(I) & (I > 0)
        out = np.full(I.shape, np.nan)
        out[ok] = brightness_temperature(self.wavelength, I[ok])
        return out

    def signal(self, temperature: ArrayLike, integration_time: ArrayLike) -> NDArray[np.float64]:
        """Net signal [DN] whose I equals B_λ(λ, T); NaN outside the calibrated grey levels (±25 %)."""
        self._check_time(integration_time)
        I = planck_radiance(self.wavelength, temperature)
        lo = self.rate_range[0] * self.integration_time / self.full_scale_dn / 1.25
        hi = self.rate_range[1] * self.integration_time / self.full_scale_dn * 1.25
        P = np.polynomial.Polynomial(self.coefficients)
        G = invert_monotone(P, P.deriv(), I, lo, hi)
        return G * self.full_scale_dn

    def to_dict(self) -> dict:
        """JSON-ready record."""
        return {
            "kind": self.kind,
            "channel": self.channel,
            "wavelength_m": self.wavelength,
            "coefficients_W_m-3_sr-1": list(self.coefficients),
            "full_scale_dn": self.full_scale_dn,
            "integration_time_s": self.integration_time,
        }


def fit_cubic_greylevel(
    series: BlackbodySeries, channel: NominalChannel, *, full_scale_dn: float = 1.0, wavelength: float | None = None
) -> CubicGreyLevelModel:
    """Fit eq. 18 of the light-field paper by linear least squares (4 coefficients).

    Parameters
    ----------
    series : BlackbodySeries    Set-points (>= 4) recorded at one integration time.
    channel : NominalChannel    The channel; its ``effective_wavelength`` is λ unless ``wavelength`` is given.
    full_scale_dn : float       Signal of grey level 1 [DN] (e.g. 2^bits − 1; 1 when signals are already in [0, 1]).
    wavelength : float, optional  λ for I = B_λ(λ, T_BB) [m].
    """
    lam = channel.effective_wavelength if wavelength is None else wavelength_scalar(wavelength)
    full = positive_scalar(full_scale_dn, "full_scale_dn", "DN")
    t = series.integration_time
    if not np.allclose(t, t[0], rtol=1e-9, atol=0):
        raise ValueError(f"the cubic grey-level fit needs one integration time; the series has {describe(t)} s")
    if series.size < 4:
        raise ValueError(f"the cubic grey-level fit needs >= 4 set-points; got {series.size}")
    G = series.net(channel.name) / full
    I = planck_radiance(lam, series.temperature)
    g_s, i_s = np.max(np.abs(G)), np.max(I)  # scale columns and target for conditioning
    A = np.stack([(G / g_s) ** j for j in range(4)], axis=1)
    beta, *_ = np.linalg.lstsq(A, I / i_s, rcond=None)
    c0, c1, c2, c3 = (float(b * i_s / g_s**j) for j, b in enumerate(beta))
    return CubicGreyLevelModel(
        channel=channel.name,
        wavelength=lam,
        coefficients=(c0, c1, c2, c3),
        full_scale_dn=full,
        integration_time=float(t[0]),
        rate_range=rate_range(series, channel.name),
    )


# --------------------------------------------------------------------------- physically based band fit


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BandResponseModel:
    """A linear camera on the nominal band: net DN = k · t · ∫ S(λ) B_λ(λ, T) dλ + offset.

    Parameters
    ----------
    channel : str             Channel name.
    band : NominalChannel     The channel's nominal data (response S, effective wavelength).
    gain : float              k [DN per (W m⁻² sr⁻¹ · s)], > 0.
    offset : float            Residual offset after dark subtraction [DN].
    rate_range : (float, float)  Calibrated net signal / t [DN s⁻¹].
    band_shift_nm : float     How far the fit moved the data sheet's band (``band`` is the moved one) [nm];
                              0 when the band is the data sheet's.
    """

    kind: ClassVar[str] = "band_response"
    channel: str
    band: NominalChannel
    gain: float
    offset: float
    rate_range: tuple[float, float]
    band_shift_nm: float = 0.0

    def __post_init__(self) -> None:
        if self.band.name != self.channel:
            raise ValueError(
                f"band-response model of channel {self.channel!r} got nominal data of channel {self.band.name!r}"
            )
        object.__setattr__(self, "gain", positive_scalar(self.gain, "gain", "DN W⁻¹ m² sr s⁻¹"))
        object.__setattr__(self, "offset", float(finite_array(self.offset, "offset", "DN")))

    def band_radiance(self, signal: ArrayLike, integration_time: ArrayLike) -> NDArray[np.float64]:
        """Band radiance L_b = (signal − offset)/(k t) [W m⁻² sr⁻¹] of net ``signal`` [DN]."""
        s, t = signal_and_time(signal, integration_time)
        return (s - self.offset) / (self.gain * t)

    def temperature(self, signal: ArrayLike, integration_time: ArrayLike) -> NDArray[np.float64]:
        """Band radiance temperature [K] (inverse of the nominal band integral); NaN where L_b <= 0."""
        return self.band.band_temperature(self.band_radiance(signal, integration_time))

    def spectral_radiance(self, signal: ArrayLike, integration_time: ArrayLike) -> NDArray[np.float64]:
        """B_λ(λ_eff, T_R) [W m⁻² sr⁻¹ m⁻¹]: the spectral radiance at the channel's effective
        wavelength of the blackbody giving this signal — the same quantity the cubic fit learns."""
        T = self.temperature(signal, integration_time)
        out = np.full(T.shape, np.nan)
        ok = np.isfinite(T)
        out[ok] = planck_radiance(self.band.effective_wavelength, T[ok])
        return out

    def signal(self, temperature: ArrayLike, integration_time: ArrayLike) -> NDArray[np.float64]:
        """Net signal [DN] of a blackbody at ``temperature`` [K] exposed ``integration_time`` [s]."""
        L = self.band.band_radiance(temperature)
        L, t = signal_and_time(L, integration_time)
        return self.gain * t * L + self.offset

    def to_dict(self) -> dict:
        """JSON-ready record."""
        return {
            "kind": self.kind,
            "channel": self.channel,
            "gain_DN_W-1_m2_sr_s-1": self.gain,
            "offset_dn": self.offset,
            "band_shift_nm": self.band_shift_nm,
        }


def _band_response_lstsq(
    series: BlackbodySeries, channel: NominalChannel, fit_offset: bool
) -> tuple[float, float, NDArray[np.float64]]:
    """Gain, offset and the residuals relative to the signals of the linear fit on ``channel``'s response."""
    x = series.integration_time * channel.band_radiance(series.temperature)
    y = series.net(channel.name)
    if fit_offset:
        xs = x.max()
        (k, off), *_ = np.linalg.lstsq(np.stack([x / xs, np.ones_like(x)], axis=1), y, rcond=None)
        k = k / xs
    else:
        k, off = float(x @ y / (x @ x)), 0.0
    return float(k), float(off), (k * x + off - y) / np.abs(y)


def fit_band_response(
    series: BlackbodySeries,
    channel: NominalChannel,
    *,
    fit_offset: bool = True,
    fit_shift_nm: float | None = None,
) -> BandResponseModel:
    """Fit gain k (and offset) of :class:`BandResponseModel` by linear least squares.

    Parameters
    ----------
    series : BlackbodySeries   Set-points (>= 2 with an offset, >= 1 without), any integration times.
    channel : NominalChannel   The channel; its nominal response gives ∫ S B_λ dλ.
    fit_offset : bool          Fit a constant offset [DN]; otherwise it is 0 (darks subtracted exactly).
    fit_shift_nm : float or None  Also move the data sheet's band along λ, by up to this many nm either way, to
                               the shift whose linear fit leaves the least relative residual: the signals' growth
                               over the set-points tells where the unit's band sits (a band 1 nm redder grows
                               ~0.6 % less between 1073 and 1273 K at 610 nm).  Needs >= 3 set-points (>= 4 with an
                               offset) at distinct temperatures and net signals > 0; refused when the best shift
                               lies at the search's edge (the growth follows no moved band: saturated or
                               non-linear set-points) or the set-points pin it only to more than w/3 (1σ, from the
                               cost's curvature and the residual variance).  None: the data sheet's band as it is.
    """
    need = 2 if fit_offset else 1
    if fit_shift_nm is not None:
        w = positive_scalar(fit_shift_nm, "fit_shift_nm", "nm")
        need += 2
    if series.size < need:
        with_shift = " with fit_shift_nm" if fit_shift_nm is not None else ""
        raise ValueError(f"the band-response fit{with_shift} needs >= {need} set-points; got {series.size}")
    shift = 0.0
    if fit_shift_nm is not None:
        from scipy.optimize import minimize_scalar

        distinct = np.unique(np.round(series.temperature, 6)).size
        if distinct < need:
            raise ValueError(
                f"band-response fit of channel {channel.name!r}: fit_shift_nm needs >= {need} distinct set-point "
                f"temperatures; got {distinct}"
            )
        if not np.all(series.net(channel.name) > 0):
            raise ValueError(
                f"band-response fit of channel {channel.name!r}: fit_shift_nm needs net signals > 0 [DN] at every "
                f"set-point; got {series.net(channel.name).tolist()}"
            )

        def cost(d_nm: float) -> float:
            return float(np.sum(_band_response_lstsq(series, channel.shifted(d_nm * 1e-9), fit_offset)[2] ** 2))

        shift = float(minimize_scalar(cost, bounds=(-w, w), method="bounded", options={"xatol": 1e-3}).x)
        if abs(shift) > 0.98 * w:
            raise ValueError(
                f"band-response fit of channel {channel.name!r}: the best band shift lies at the search's edge "
                f"({shift:+.2f} nm of fit_shift_nm = {w:g} nm): the signals' growth with T follows no moved band "
                "(saturated or non-linear set-points?)"
            )
        # the shift's own uncertainty from the cost's curvature and the residual variance (Gauss-Newton: σ² ≈
        # 2 s² / C''); a shift the set-points do not pin down to a third of the search is refused
        h, c0 = 0.05, cost(shift)
        curv = (cost(shift + h) - 2 * c0 + cost(shift - h)) / h**2
        dof = series.size - (3 if fit_offset else 2)  # gain, offset, shift
        s2 = c0 / dof if dof > 0 else 0.0
        sigma = math.sqrt(2 * s2 / curv) if curv > 0 else math.inf
        if not sigma <= w / 3:
            raise ValueError(
                f"band-response fit of channel {channel.name!r}: the set-points pin the band shift only to "
                f"±{sigma:.3g} nm (1σ), more than a third of fit_shift_nm = {w:g} nm (too little growth with T, "
                "or too noisy)"
            )
        channel = channel.shifted(shift * 1e-9)
    k, off, _ = _band_response_lstsq(series, channel, fit_offset)
    if not k > 0:
        raise ValueError(
            f"band-response fit of channel {channel.name!r} gave gain {k!r} <= 0; signals do not rise with T"
        )
    return BandResponseModel(
        channel=channel.name,
        band=channel,
        gain=float(k),
        offset=float(off),
        rate_range=rate_range(series, channel.name),
        band_shift_nm=shift,
    )
