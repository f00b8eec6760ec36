"""Nominal camera data as a lab has it: band-response tables, effective wavelengths, f-number.

These are the manufacturer's (or the lab's own) *nominal* numbers — the reconstruction
never sees the responses the forward model really used, only what is written on the
data sheet.  A channel's band radiance is L_b(T) = ∫ ε(λ) B_λ(λ, T) S(λ) dλ [W m⁻² sr⁻¹]
with the nominal relative response S [-] (piecewise linear, zero outside the table), as
in :func:`pyrosynth.sim.physics.radiometry.band_radiance`.

Effective wavelength
--------------------
The *local effective wavelength* of a band at temperature T is the wavelength at which a
monochromatic Wien pyrometer has the same logarithmic sensitivity as the band:

    λ_e(T) = c₂ / (T² · d ln L_b/dT).

:func:`effective_wavelength` evaluates it from the nominal response.  The light-field
paper instead quotes the R, G, B "response wavelengths" 610, 530 and 460 nm (peaks);
:class:`NominalChannel` carries whichever number the lab uses.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.recon._checks import (
    finite_array,
    frozen_array,
    positive_scalar,
    temperature_array,
    wavelength_scalar,
)
from pyrosynth.sim.physics.constants import C2
from pyrosynth.sim.physics.radiometry import BandInverter, band_radiance, validate_wavelength

__all__ = ["NominalChannel", "NominalCamera", "effective_wavelength"]

#: Temperature range in which band radiance is inverted [K] (pixels outside become NaN).
INVERSION_RANGE_K = (250.0, 6000.0)


def effective_wavelength(temperature: ArrayLike, wavelength: ArrayLike, response: ArrayLike) -> NDArray[np.float64]:
    """Local effective wavelength λ_e(T) = c₂ / (T² d ln L_b/dT) of a band.

    The derivative is a central difference with relative step 1e-4 (truncation error
    ~1e-8 relative, far below anything a band model resolves).

    Parameters
    ----------
    temperature : array_like  Temperature T [K], > 0, any shape.
    wavelength : array_like   Response table wavelengths [m], shape (n,).
    response : array_like     Relative spectral response S [-], shape (n,).

    Returns
    -------
    ndarray  λ_e [m], shape of ``temperature``.
    """
    T = temperature_array(temperature)
    h = 1e-4
    hi = np.log(band_radiance(T * (1 + h), wavelength, response))
    lo = np.log(band_radiance(T * (1 - h), wavelength, response))
    dlnL_dT = (hi - lo) / (2 * h * T)
    return C2 / (T * T * dlnL_dT)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class NominalChannel:
    """One camera channel's nominal spectral data.

    Parameters
    ----------
    name : str                     Channel name as the images label it (``"R"``, ``"NIR"``).
    wavelength : ndarray (n,)      Response table wavelengths [m], strictly increasing.
    response : ndarray (n,)        Nominal relative spectral response S [-], >= 0, not all 0.
    effective_wavelength : float   The wavelength the lab uses for this channel in Wien-form
                                   formulas [m] (the light-field paper: 610/530/460 nm).
    """

    name: str
    wavelength: NDArray[np.float64]
    response: NDArray[np.float64]
    effective_wavelength: float
    _inverter: list = field(init=False, repr=False, default_factory=list)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"channel name must be a non-empty string; got {self.name!r}")
        lam = validate_wavelength(self.wavelength, f"wavelength of channel {self.name!r}")
        object.__setattr__(self, "wavelength", frozen_array(lam, f"wavelength of channel {self.name!r}", "m", 1))
        S = frozen_array(self.response, f"response of channel {self.name!r}", "-", 1)
        if S.shape != self.wavelength.shape or S.size < 2:
            raise ValueError(
                f"channel {self.name!r}: wavelength and response must be 1-D of equal length >= 2; "
                f"got shapes {self.wavelength.shape} and {S.shape}"
            )
        if not np.all(np.diff(self.wavelength) > 0):
            raise ValueError(f"channel {self.name!r}: wavelength must be strictly increasing")
        if np.any(S < 0) or not np.any(S > 0):
            raise ValueError(f"channel {self.name!r}: response must be >= 0 and not all zero")
        object.__setattr__(self, "response", S)
        object.__setattr__(
            self,
            "effective_wavelength",
            wavelength_scalar(self.effective_wavelength, f"effective_wavelength of channel {self.name!r}"),
        )

    def shifted(self, shift: float) -> NominalChannel:
        """The same response moved along the wavelength axis by ``shift`` [m] (its effective wavelength too)."""
        d = float(finite_array(shift, "shift", "m"))
        return NominalChannel(
            name=self.name,
            wavelength=self.wavelength + d,
            response=self.response,
            effective_wavelength=self.effective_wavelength + d,
        )

    @property
    def response_integral(self) -> float:
        """∫ S dλ of the piecewise-linear response [m]."""
        return float(np.trapezoid(self.response, self.wavelength))

    def band_radiance(self, temperature: ArrayLike, emissivity: ArrayLike | None = None) -> NDArray[np.float64]:
        """Band radiance ∫ ε B_λ(T) S dλ [W m⁻² sr⁻¹] at ``temperature`` [K]; ``emissivity`` [-] as
        :func:`pyrosynth.sim.physics.radiometry.band_radiance` (scalar, or sampled on :attr:`wavelength`)."""
        return band_radiance(temperature, self.wavelength, self.response, emissivity)

    def band_temperature(self, radiance: ArrayLike) -> NDArray[np.float64]:
        """Band brightness temperature [K] of band radiance ``radiance`` [W m⁻² sr⁻¹].

        Pixels that are not finite, not > 0, or outside :data:`INVERSION_RANGE_K` give NaN
        (they are measurements, not arguments: one bad pixel must not stop an image).
        """
        L = np.asarray(radiance, dtype=float)
        inv = self.inverter
        lo, hi = self.band_radiance(np.array(INVERSION_RANGE_K))
        ok = np.isfinite(L) & (L >= lo) & (L <= hi)
        out = np.full(L.shape, np.nan)
        if np.any(ok):
            out[ok] = inv(L[ok])
        return out

    @property
    def inverter(self) -> BandInverter:
        """The :class:`pyrosynth.sim.physics.radiometry.BandInverter` of the nominal response (built on first use)."""
        if not self._inverter:
            t_min, t_max = INVERSION_RANGE_K
            self._inverter.append(
                BandInverter(wavelength=self.wavelength, response=self.response, t_min=t_min, t_max=t_max)
            )
        return self._inverter[0]

    def local_effective_wavelength(self, temperature: ArrayLike) -> NDArray[np.float64]:
        """λ_e(T) of the nominal response [m] (:func:`effective_wavelength`)."""
        return effective_wavelength(temperature, self.wavelength, self.response)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class NominalCamera:
    """A camera's nominal data.

    Parameters
    ----------
    name : str                         Camera name.
    channels : tuple of NominalChannel Channels, in the camera's order.
    f_number : float or None           Nominal f-number N = f/D [-] (kept for methods that need
                                       the étendue; the first methods do not).
    """

    name: str
    channels: tuple[NominalChannel, ...]
    f_number: float | None = None

    def __post_init__(self) -> None:
        chans = tuple(self.channels)
        if not chans or not all(isinstance(c, NominalChannel) for c in chans):
            raise TypeError(f"camera {self.name!r}: channels must be a non-empty sequence of NominalChannel")
        names = [c.name for c in chans]
        if len(set(names)) != len(names):
            raise ValueError(f"camera {self.name!r} has duplicate channel names {names}")
        object.__setattr__(self, "channels", chans)
        if self.f_number is not None:
            object.__setattr__(self, "f_number", positive_scalar(self.f_number, "f_number", "-"))

    @property
    def names(self) -> tuple[str, ...]:
        """Channel names in order."""
        return tuple(c.name for c in self.channels)

    def __getitem__(self, name: str) -> NominalChannel:
        for c in self.channels:
            if c.name == name:
                return c
        raise ValueError(f"camera {self.name!r} has no channel {name!r}; channels are {list(self.names)}")

    def with_channels(self, replacements: Mapping[str, NominalChannel]) -> NominalCamera:
        """The same camera with the channels named in ``replacements`` (name → channel of that name) replaced, e.g.
        by bands a calibration moved; the others and their order kept."""
        for name, c in replacements.items():
            self[name]  # a channel the camera has
            if c.name != name:
                raise ValueError(f"camera {self.name!r}: replacement for channel {name!r} is named {c.name!r}")
        return dataclasses.replace(self, channels=tuple(replacements.get(c.name, c) for c in self.channels))
