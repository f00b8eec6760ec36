"""What the lab records: frames of digital numbers and blackbody calibration series.

Signals are digital numbers [DN] exactly as the camera delivers them (integer-valued or
already averaged over frames, as float).  Dark frames are subtracted *first*: every
method works on the net signal ``signal − dark`` (stereo-NIR paper, section 4.1); when a
dark is not given it is taken as 0 DN (the light-field paper's cubic fit absorbs the
offset in its constant term).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.recon._checks import (
    celsius_to_kelvin,
    describe,
    frozen_array,
    frozen_mapping,
    positive_array,
    positive_scalar,
    temperature_array,
)

__all__ = ["Frame", "BlackbodySeries"]


def _check_channels(signals: Mapping[str, NDArray], dark: Mapping[str, NDArray] | None, what: str) -> None:
    if not signals:
        raise ValueError(f"{what}: signals must name at least one channel")
    if dark is None:
        return
    missing = sorted(set(signals) - set(dark))
    if missing:
        raise ValueError(f"{what}: dark has no entry for channels {missing}; give one per channel or none")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Frame:
    """One exposure of one camera.

    Parameters
    ----------
    signals : mapping of str to ndarray (rows, cols)
        Raw signal of each channel [DN]; all channels the same shape.
    integration_time : float
        Integration (exposure) time t [s], > 0.
    dark : mapping of str to ndarray, optional
        Dark frame of each channel at this integration time [DN], broadcastable to the image
        (a measured dark, or :meth:`pyrosynth.recon.preprocessing.DarkModel.dark_frame`).
    saturation_dn : float, optional
        Raw level at or above which a pixel is saturated [DN]; such pixels give NaN.
    """

    signals: Mapping[str, NDArray[np.float64]]
    integration_time: float
    dark: Mapping[str, NDArray[np.float64]] | None = None
    saturation_dn: float | None = None

    def __post_init__(self) -> None:
        sig = {k: frozen_array(v, f"signals[{k!r}]", "DN") for k, v in frozen_mapping(self.signals, "signals").items()}
        shapes = {v.shape for v in sig.values()}
        if len(shapes) > 1:
            raise ValueError(
                f"frame: all channels must have the same shape; got {dict((k, v.shape) for k, v in sig.items())}"
            )
        object.__setattr__(self, "signals", frozen_mapping(sig, "signals"))
        object.__setattr__(self, "integration_time", positive_scalar(self.integration_time, "integration_time", "s"))
        if self.dark is not None:
            dark = {}
            for k, v in frozen_mapping(self.dark, "dark").items():
                d = frozen_array(v, f"dark[{k!r}]", "DN")
                if k in sig:
                    try:
                        ok = np.broadcast_shapes(d.shape, sig[k].shape) == sig[k].shape
                    except ValueError:
                        ok = False
                    if not ok:
                        raise ValueError(
                            f"dark[{k!r}] of shape {d.shape} does not match signals[{k!r}] of shape {sig[k].shape}"
                        )
                dark[k] = d
            object.__setattr__(self, "dark", frozen_mapping(dark, "dark"))
        _check_channels(self.signals, self.dark, "frame")
        if self.saturation_dn is not None:
            object.__setattr__(self, "saturation_dn", positive_scalar(self.saturation_dn, "saturation_dn", "DN"))

    @property
    def shape(self) -> tuple[int, ...]:
        """Image shape (rows, cols) [px]."""
        return next(iter(self.signals.values())).shape

    @property
    def channels(self) -> tuple[str, ...]:
        """Channel names present."""
        return tuple(self.signals)

    def net(self, channel: str) -> NDArray[np.float64]:
        """Dark-subtracted signal of ``channel`` [DN]; saturated pixels are NaN."""
        if channel not in self.signals:
            raise ValueError(f"frame has no channel {channel!r}; channels are {list(self.signals)}")
        raw = self.signals[channel]
        out = raw - (self.dark[channel] if self.dark is not None else 0.0)
        out = np.broadcast_to(out, raw.shape).astype(float, copy=True)
        if self.saturation_dn is not None:
            out[raw >= self.saturation_dn] = np.nan
        return out


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BlackbodySeries:
    """A blackbody calibration session: one mean signal per set-point and channel.

    Each entry is the signal averaged over the blackbody's cavity image (and over frames),
    as both papers do ("the average grayscale value", "each image's mean pixel value").

    Parameters
    ----------
    temperature : ndarray (n,)
        Blackbody set-points T_BB [K] (use :meth:`from_celsius` for °C as typed).
    integration_time : ndarray (n,) or float
        Integration time of each entry [s] (a scalar applies to all).
    signals : mapping of str to ndarray (n,)
        Mean raw signal of each channel [DN].
    dark : mapping of str to ndarray (n,) or float, optional
        Mean dark signal at each entry's integration time [DN]; default 0.
    """

    temperature: NDArray[np.float64]
    integration_time: NDArray[np.float64]
    signals: Mapping[str, NDArray[np.float64]]
    dark: Mapping[str, NDArray[np.float64]] | None = None

    def __post_init__(self) -> None:
        T = temperature_array(self.temperature, "blackbody temperature")
        if T.ndim != 1 or T.size < 1:
            raise ValueError(f"blackbody temperature must be a 1-D array of set-points [K]; got shape {T.shape}")
        n = T.size
        object.__setattr__(self, "temperature", frozen_array(T, "blackbody temperature", "K"))
        t = positive_array(self.integration_time, "integration_time", "s")
        t = np.broadcast_to(t, (n,)) if t.ndim == 0 else t
        if t.shape != (n,):
            raise ValueError(f"integration_time must be a scalar or shape ({n},) [s]; got shape {t.shape}")
        object.__setattr__(self, "integration_time", frozen_array(t, "integration_time", "s"))

        def per_entry(mapping, what):
            out = {}
            for k, v in frozen_mapping(mapping, what).items():
                a = frozen_array(v, f"{what}[{k!r}]", "DN")
                a = np.broadcast_to(a, (n,)) if a.ndim == 0 else a
                if a.shape != (n,):
                    raise ValueError(
                        f"{what}[{k!r}] must have one value per set-point, shape ({n},) [DN]; got shape {a.shape}"
                    )
                out[k] = frozen_array(a, f"{what}[{k!r}]", "DN")
            return frozen_mapping(out, what)

        object.__setattr__(self, "signals", per_entry(self.signals, "signals"))
        if self.dark is not None:
            object.__setattr__(self, "dark", per_entry(self.dark, "dark"))
        _check_channels(self.signals, self.dark, "blackbody series")

    @classmethod
    def from_celsius(
        cls,
        *,
        temperature_degC: ArrayLike,
        integration_time: ArrayLike,
        signals: Mapping[str, ArrayLike],
        dark: Mapping[str, ArrayLike] | None = None,
    ) -> BlackbodySeries:
        """Series whose set-points are typed in degrees Celsius [°C] (T = t + 273.15 K)."""
        # the fields are typed as __post_init__ leaves them; it converts and checks what arrives here
        return cls(
            temperature=celsius_to_kelvin(temperature_degC, "temperature_degC"),
            integration_time=cast(NDArray[np.float64], integration_time),
            signals=cast(Mapping[str, NDArray[np.float64]], signals),
            dark=cast(Mapping[str, NDArray[np.float64]] | None, dark),
        )

    @property
    def size(self) -> int:
        """Number of entries [-]."""
        return int(self.temperature.size)

    @property
    def channels(self) -> tuple[str, ...]:
        """Channel names present."""
        return tuple(self.signals)

    def net(self, channel: str) -> NDArray[np.float64]:
        """Dark-subtracted mean signal of ``channel`` per entry [DN], shape (n,)."""
        if channel not in self.signals:
            raise ValueError(f"blackbody series has no channel {channel!r}; channels are {list(self.signals)}")
        s = self.signals[channel]
        return s - self.dark[channel] if self.dark is not None else s.copy()

    def positive_net(self, channel: str, what: str) -> NDArray[np.float64]:
        """:meth:`net`, checked > 0 (models that take logarithms need it) [DN]."""
        I = self.net(channel)
        if not np.all(I > 0):
            raise ValueError(
                f"{what}: net signal of channel {channel!r} must be > 0 DN at every set-point "
                f"(dark subtracted?); got {describe(I)}"
            )
        return I

    def subset(self, keep: ArrayLike) -> BlackbodySeries:
        """The entries selected by a boolean mask or an index array."""
        idx = np.arange(self.size)[np.asarray(keep)]
        if idx.size == 0:
            raise ValueError("subset selects no entries")
        return BlackbodySeries(
            temperature=self.temperature[idx],
            integration_time=self.integration_time[idx],
            signals={k: v[idx] for k, v in self.signals.items()},
            dark=None if self.dark is None else {k: v[idx] for k, v in self.dark.items()},
        )
