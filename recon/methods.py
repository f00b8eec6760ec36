"""Per-pixel temperature methods with one calling convention: ``method(inputs, **options)``.

Each takes a :class:`MethodInputs` (what the lab has for one exposure) and keyword
options, and returns a :class:`TemperatureResult`.  They are registered by name in
:mod:`pyrosynth.recon.registry`; call them through :func:`pyrosynth.recon.registry.run_method`.

Signal threshold (all methods)
    A pixel is NaN when, in any channel the method reads, the net signal (raw − dark)
    per unit integration time is below ``min_signal_fraction`` × the smallest net
    signal per unit time of that channel's blackbody calibration (default 0.1: a tenth of
    the coolest set-point's signal, well into extrapolation for every fitted model), is
    not > 0, is saturated (:attr:`pyrosynth.recon.lab_data.Frame.saturation_dn`), or where the
    formula itself has no answer (ratio out of range, inversion outside its range).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pyrosynth.recon._checks import ReadOnlyMapping, finite_array, frozen_mapping, wavelength_scalar
from pyrosynth.recon.camera_data import NominalCamera, NominalChannel
from pyrosynth.recon.lab_data import Frame
from pyrosynth.recon.ratio import band_ratio_inverter, ratio_temperature_Wien
from pyrosynth.recon.true_temperature import (
    EmissivityTable,
    observation_angle,
    true_temperature_band,
    true_temperature_Wien,
)

__all__ = [
    "MethodInputs",
    "TemperatureResult",
    "ratio_Wien",
    "ratio_band",
    "radiance_temperature",
    "true_Wien",
    "true_band",
    "DEFAULT_MIN_SIGNAL_FRACTION",
]

#: Default signal threshold, as a fraction of the coolest calibration set-point's signal rate [-].
DEFAULT_MIN_SIGNAL_FRACTION = 0.1


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class MethodInputs:
    """Everything a method may use for one exposure — and nothing else.

    Parameters
    ----------
    frame : Frame                    Raw signals, dark, integration time [DN, s].
    camera : NominalCamera           Nominal band responses and effective wavelengths.
    calibration : mapping of str to fitted model
                                     Per-channel blackbody calibration (``pyrosynth.recon.registry.fit_calibration``).
    emissivity : EmissivityTable, optional  Known ε(λ, θ) of the surface (true-temperature methods).
    observation_angle : float or ndarray, optional
                                     Observation angle θ from the surface normal [rad]: the
                                     rotation-stage angle (``np.deg2rad(stage_angle_deg)``) or a
                                     per-pixel map broadcastable to the image (NaN: unknown).
    """

    frame: Frame
    camera: NominalCamera
    calibration: Mapping[str, Any]
    emissivity: EmissivityTable | None = None
    observation_angle: float | NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.frame, Frame):
            raise TypeError(f"frame must be a pyrosynth.recon.lab_data.Frame; got {type(self.frame).__name__}")
        if not isinstance(self.camera, NominalCamera):
            raise TypeError(
                f"camera must be a pyrosynth.recon.camera_data.NominalCamera; got {type(self.camera).__name__}"
            )
        cal = frozen_mapping(self.calibration, "calibration")
        for name, model in cal.items():
            if getattr(model, "channel", None) != name:
                raise ValueError(f"calibration[{name!r}] is a model of channel {getattr(model, 'channel', None)!r}")
        object.__setattr__(self, "calibration", cal)
        if self.emissivity is not None and not isinstance(self.emissivity, EmissivityTable):
            raise TypeError(
                f"emissivity must be a pyrosynth.recon.true_temperature.EmissivityTable; got {type(self.emissivity).__name__}"
            )
        if self.observation_angle is not None:
            th = observation_angle(self.observation_angle)
            try:
                np.broadcast_shapes(th.shape, self.frame.shape)
            except ValueError:
                raise ValueError(
                    f"observation_angle of shape {th.shape} does not broadcast to the image shape {self.frame.shape}"
                ) from None
            object.__setattr__(self, "observation_angle", th)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class TemperatureResult:
    """A method's answer for one exposure.

    Parameters
    ----------
    temperature : ndarray (rows, cols)  Temperature [K]; NaN where the method gives none.
    method : str                         Registry name of the method.
    options : mapping                    The options it ran with, defaults resolved.
    details : mapping of str to ndarray  Intermediate per-pixel results (e.g. ``radiance_temperature`` [K]).
    """

    temperature: NDArray[np.float64]
    method: str
    options: Mapping[str, Any] = field(default_factory=dict)
    details: Mapping[str, NDArray[np.float64]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "options", ReadOnlyMapping(dict(self.options)))
        object.__setattr__(self, "details", ReadOnlyMapping(dict(self.details)))

    @property
    def valid(self) -> NDArray[np.bool_]:
        """True where a temperature was obtained."""
        return np.isfinite(self.temperature)


# --------------------------------------------------------------------------- shared steps


def _single_channel(inputs: MethodInputs, channel: str | None) -> str:
    if channel is not None:
        return channel
    if len(inputs.camera.channels) == 1:
        return inputs.camera.channels[0].name
    raise ValueError(f"camera {inputs.camera.name!r} has channels {list(inputs.camera.names)}; pass channel=")


def _model(inputs: MethodInputs, channel: str, capability: str) -> Any:
    if channel not in inputs.calibration:
        raise ValueError(f"no calibration for channel {channel!r}; calibrated channels are {list(inputs.calibration)}")
    model = inputs.calibration[channel]
    if not hasattr(model, capability):
        raise ValueError(
            f"calibration model {model.kind!r} of channel {channel!r} has no {capability}(); "
            f"this method needs a model that provides it"
        )
    return model


def _net(inputs: MethodInputs, channel: str, model: Any, min_signal_fraction: float) -> NDArray[np.float64]:
    """Net signal [DN] with pixels below the threshold (module docstring) set to NaN."""
    frac = float(finite_array(min_signal_fraction, "min_signal_fraction", "-"))
    if frac < 0:
        raise ValueError(f"min_signal_fraction must be >= 0; got {frac!r}")
    net = inputs.frame.net(channel)
    rate = net / inputs.frame.integration_time
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(rate) & (rate > 0) & (rate >= frac * model.rate_range[0])
    return np.where(ok, net, np.nan)


def _channel_pair(inputs: MethodInputs, channels: tuple[str, str]) -> tuple[str, str]:
    pair = tuple(channels)
    if len(pair) != 2 or pair[0] == pair[1]:
        raise ValueError(f"channels must name two different channels; got {channels!r}")
    for c in pair:
        inputs.camera[c]  # raises ValueError naming the camera's channels
    return pair[0], pair[1]


def _band_radiance_of(channel: NominalChannel, T: NDArray[np.float64]) -> NDArray[np.float64]:
    """Nominal blackbody band radiance at T (NaN stays NaN), from the channel's inversion table."""
    out = np.full(T.shape, np.nan)
    ok = np.isfinite(T)
    lo, hi = channel.inverter.t_min, channel.inverter.t_max
    inside = ok & (T >= lo) & (T <= hi)
    out[inside] = channel.inverter.radiance(T[inside])
    outside = ok & ~inside
    if np.any(outside):
        out[outside] = channel.band_radiance(T[outside])
    return out


# --------------------------------------------------------------------------- ratio methods


def ratio_Wien(
    inputs: MethodInputs,
    *,
    channels: tuple[str, str] = ("R", "G"),
    alpha: float = 0.0,
    wavelengths: tuple[float, float] | None = None,
    min_signal_fraction: float = DEFAULT_MIN_SIGNAL_FRACTION,
) -> TemperatureResult:
    """Two-colour temperature, Wien form (light-field paper eq. 19; eq. 16 with α ≠ 0).

    I₁, I₂ are the calibrated spectral radiances at the channels' effective wavelengths
    (``spectral_radiance`` of the calibration: the cubic grey-level fit of eq. 18, as the
    paper, or the band-response model).  ``wavelengths`` [m] overrides the camera's
    effective wavelengths; ``alpha`` [-] is a known emissivity exponent (ε ∝ λ^−α).
    For band channels the result is not exactly ε-independent: I_k behaves like
    ε^(λ_e,k/λ_k) (λ_e the band's local effective wavelength), which shifts 1/T by
    +(λ_e1/λ₁ − λ_e2/λ₂) ln ε / (c₂ (1/λ₂ − 1/λ₁)) to first order (for the shipped R, G
    bands and 610/530 nm a grey body of ε = 0.3 reads ~1.5 % low at 1000 °C).
    """
    c1, c2 = _channel_pair(inputs, channels)
    m1, m2 = _model(inputs, c1, "spectral_radiance"), _model(inputs, c2, "spectral_radiance")
    t = inputs.frame.integration_time
    I1 = m1.spectral_radiance(_net(inputs, c1, m1, min_signal_fraction), t)
    I2 = m2.spectral_radiance(_net(inputs, c2, m2, min_signal_fraction), t)
    if wavelengths is None:
        l1, l2 = inputs.camera[c1].effective_wavelength, inputs.camera[c2].effective_wavelength
    else:
        if len(tuple(wavelengths)) != 2:
            raise ValueError(f"wavelengths must be two wavelengths [m]; got {wavelengths!r}")
        l1, l2 = (wavelength_scalar(w, "wavelengths") for w in wavelengths)
    T = ratio_temperature_Wien(I1, I2, l1, l2, alpha)
    return TemperatureResult(
        temperature=T,
        method="ratio_Wien",
        options={
            "channels": (c1, c2),
            "alpha": alpha,
            "wavelengths": (l1, l2),
            "min_signal_fraction": min_signal_fraction,
        },
        details={f"spectral_radiance_{c1}": I1, f"spectral_radiance_{c2}": I2},
    )


def ratio_band(
    inputs: MethodInputs,
    *,
    channels: tuple[str, str] = ("R", "G"),
    alpha: float = 0.0,
    min_signal_fraction: float = DEFAULT_MIN_SIGNAL_FRACTION,
) -> TemperatureResult:
    """Two-colour temperature from the exact band-radiance ratio of the nominal responses.

    L₁/L₂ comes from a calibration that knows band radiance (``band_response``) and is
    inverted by :class:`pyrosynth.recon.ratio.BandRatioInverter` for ε ∝ λ^−α (``alpha`` [-], 0 = grey).
    """
    c1, c2 = _channel_pair(inputs, channels)
    m1, m2 = _model(inputs, c1, "band_radiance"), _model(inputs, c2, "band_radiance")
    t = inputs.frame.integration_time
    L1 = m1.band_radiance(_net(inputs, c1, m1, min_signal_fraction), t)
    L2 = m2.band_radiance(_net(inputs, c2, m2, min_signal_fraction), t)
    inverter = band_ratio_inverter(inputs.camera[c1], inputs.camera[c2], alpha)
    with np.errstate(invalid="ignore", divide="ignore"):
        T = inverter(L1 / L2)
    return TemperatureResult(
        temperature=T,
        method="ratio_band",
        options={"channels": (c1, c2), "alpha": alpha, "min_signal_fraction": min_signal_fraction},
        details={f"band_radiance_{c1}": L1, f"band_radiance_{c2}": L2},
    )


# --------------------------------------------------------------------------- single-channel methods


def radiance_temperature(
    inputs: MethodInputs, *, channel: str | None = None, min_signal_fraction: float = DEFAULT_MIN_SIGNAL_FRACTION
) -> TemperatureResult:
    """Radiance (brightness) temperature T_R per pixel from any calibration model of one channel."""
    c = _single_channel(inputs, channel)
    m = _model(inputs, c, "temperature")
    T = m.temperature(_net(inputs, c, m, min_signal_fraction), inputs.frame.integration_time)
    return TemperatureResult(
        temperature=T, method="radiance_temperature", options={"channel": c, "min_signal_fraction": min_signal_fraction}
    )


def _need_surface(inputs: MethodInputs, method: str) -> tuple[EmissivityTable, NDArray[np.float64]]:
    if inputs.emissivity is None:
        raise ValueError(f"method {method!r} needs a known emissivity table (inputs.emissivity is None)")
    if inputs.observation_angle is None:
        raise ValueError(f"method {method!r} needs the observation angle (inputs.observation_angle is None)")
    return inputs.emissivity, np.broadcast_to(inputs.observation_angle, inputs.frame.shape)


def true_Wien(
    inputs: MethodInputs,
    *,
    channel: str | None = None,
    wavelength: float | None = None,
    min_signal_fraction: float = DEFAULT_MIN_SIGNAL_FRACTION,
) -> TemperatureResult:
    """True temperature by eq. 3 of the stereo-NIR paper: 1/T = 1/T_R + (λ/c₂) ln ε(λ, θ).

    λ is the channel's effective wavelength (or ``wavelength`` [m]); ε is read from the
    known table at (λ, θ).  (The paper's eq. 8 prints "+ ln" for "× ln".)
    """
    table, theta = _need_surface(inputs, "true_Wien")
    TR = radiance_temperature(inputs, channel=channel, min_signal_fraction=min_signal_fraction)
    c = TR.options["channel"]
    lam = inputs.camera[c].effective_wavelength if wavelength is None else wavelength_scalar(wavelength)
    eps = table(lam, theta)
    T = true_temperature_Wien(TR.temperature, lam, eps)
    return TemperatureResult(
        temperature=T,
        method="true_Wien",
        options={"channel": c, "wavelength": lam, "min_signal_fraction": min_signal_fraction},
        details={"radiance_temperature": TR.temperature, "emissivity": eps},
    )


def true_band(
    inputs: MethodInputs, *, channel: str | None = None, min_signal_fraction: float = DEFAULT_MIN_SIGNAL_FRACTION
) -> TemperatureResult:
    """True temperature solving ∫ ε(λ, θ) B_λ(T) S dλ = L_meas per pixel (band form).

    L_meas is the band radiance the calibration says the pixel saw: directly for a
    ``band_response`` model, otherwise the nominal band radiance of a blackbody at the
    pixel's radiance temperature (the same number for a consistent calibration).
    """
    table, theta = _need_surface(inputs, "true_band")
    c = _single_channel(inputs, channel)
    m = _model(inputs, c, "temperature")
    net = _net(inputs, c, m, min_signal_fraction)
    t = inputs.frame.integration_time
    TR = m.temperature(net, t)
    L = m.band_radiance(net, t) if hasattr(m, "band_radiance") else _band_radiance_of(inputs.camera[c], TR)
    L = np.where(np.isfinite(TR), L, np.nan)
    T = true_temperature_band(L, inputs.camera[c], table, theta)
    return TemperatureResult(
        temperature=T,
        method="true_band",
        options={"channel": c, "min_signal_fraction": min_signal_fraction},
        details={"radiance_temperature": TR, "band_radiance": L},
    )
