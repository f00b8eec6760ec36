"""A synthetic lab for the recon tests, built independently of recon from sim's radiometry.

The "true" camera here uses the shipped band responses (``pyrosynth.sim.physics.spectral``) and exact band
integrals (``pyrosynth.sim.physics.radiometry.band_radiance``); recon only receives the resulting digital
numbers plus the nominal data a lab would have.  The camera is linear,
DN = g · t · L_b + offset, with an optional mild non-linearity
DN = FS · x (1 − βx)/(1 − β), x = (linear DN)/FS, which bends the response by β at
mid-range and leaves 0 and full scale FS in place (β = 0.03 is a few per cent, typical of
an InGaAs read-out's integral non-linearity).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pyrosynth.recon.camera_data import NominalCamera, NominalChannel
from pyrosynth.recon.lab_data import BlackbodySeries
from pyrosynth.sim.physics.constants import C2
from pyrosynth.sim.physics.radiometry import band_radiance
from pyrosynth.sim.physics.spectral import BandSet, load_band_set

RGB = load_band_set("rgb_raytrix")
INGAAS = load_band_set("ingaas")
#: The light-field paper's R, G, B "response wavelengths" [m].
PAPER_WAVELENGTHS = {"R": 610e-9, "G": 530e-9, "B": 460e-9}
#: The issue's calibration set-points, 800–1000 °C every 50 °C [K].
SET_POINTS_K = np.arange(800.0, 1001.0, 50.0) + 273.15
#: The light-field paper's exposure [s].
T_EXPOSURE = 0.3e-3


def local_effective_wavelength(response, T: float) -> float:
    """c₂ / (T² d ln L_b/dT) by a central difference (written here, not taken from recon) [m]."""
    h = 1e-4
    lp = np.log(band_radiance(T * (1 + h), response.wavelength, response.response))
    lm = np.log(band_radiance(T * (1 - h), response.wavelength, response.response))
    return float(C2 / (T * T * (lp - lm) / (2 * h * T)))


def nominal_camera(bands: BandSet, effective: dict[str, float], name: str) -> NominalCamera:
    """recon's view of a band set: nominal tables and the lab's effective wavelengths."""
    return NominalCamera(
        name=name,
        channels=tuple(
            NominalChannel(
                name=c.name, wavelength=c.wavelength, response=c.response, effective_wavelength=effective[c.name]
            )
            for c in bands.channels
        ),
    )


RGB_CAMERA = nominal_camera(RGB, PAPER_WAVELENGTHS, "plenoptic_rgb")
#: NIR effective wavelength as a data sheet would give it: the local value at 1000 °C [m].
NIR_EFFECTIVE = local_effective_wavelength(INGAAS["NIR"], 1273.15)
NIR_CAMERA = nominal_camera(INGAAS, {"NIR": NIR_EFFECTIVE}, "nir_left")


@dataclass
class LinearCamera:
    """The synthetic sensor: DN = FS · f(g t L_b / FS) + offset, f(x) = x (1 − βx)/(1 − β)."""

    bands: BandSet
    gain: dict[str, float]  # [DN per (W m⁻² sr⁻¹ s)]
    full_scale_dn: float = 4095.0
    offset_dn: float = 0.0
    nonlinearity: float = 0.0
    quantise: bool = False
    dark_dn: float = field(init=False, default=0.0)

    def signal(self, channel: str, L, t):
        x = self.gain[channel] * np.asarray(t) * np.asarray(L) / self.full_scale_dn
        b = self.nonlinearity
        dn = self.full_scale_dn * x * (1 - b * x) / (1 - b) + self.offset_dn
        return np.round(dn) if self.quantise else dn

    def body(self, channel: str, T, t, emissivity=None):
        """Signal of a body at T [K] with ε(λ) given as a function of λ [m] (None: blackbody)."""
        c = self.bands[channel]
        eps = None if emissivity is None else emissivity(c.wavelength)
        return self.signal(channel, band_radiance(T, c.wavelength, c.response, eps), t)

    def series(self, T, t) -> BlackbodySeries:
        """Blackbody series at set-points T [K] and integration times t [s] (mean DN, offset as dark)."""
        T = np.asarray(T, float)
        t = np.broadcast_to(np.asarray(t, float), T.shape)
        return BlackbodySeries(
            temperature=T,
            integration_time=t,
            signals={c.name: self.body(c.name, T, t) for c in self.bands.channels},
            dark={c.name: np.full(T.shape, self.offset_dn) for c in self.bands.channels},
        )

    def time_for_level(self, channel: str, T, level: float, significant: int = 3):
        """Integration time [s] putting the net signal at ``level`` of full scale (rounded as typed)."""
        b = self.nonlinearity
        y = level * (1 - b)
        x = y if b == 0 else (1 - np.sqrt(1 - 4 * b * y)) / (2 * b)
        c = self.bands[channel]
        t = (
            x
            * self.full_scale_dn
            / (self.gain[channel] * band_radiance(np.asarray(T, float), c.wavelength, c.response))
        )
        return np.array([float(f"{v:.{significant}g}") for v in np.atleast_1d(t)])


def rgb_camera(**kw) -> LinearCamera:
    """RGB camera whose brightest channel reaches 95 % of 4095 DN at 1000 °C and 0.3 ms."""
    L = {c.name: float(band_radiance(1273.15, c.wavelength, c.response)) for c in RGB.channels}
    return LinearCamera(bands=RGB, gain={k: 0.95 * 4095 / (v * T_EXPOSURE) for k, v in L.items()}, **kw)


def nir_camera(**kw) -> LinearCamera:
    """14-bit InGaAs camera reaching full scale at 1000 °C in 100 µs."""
    c = INGAAS["NIR"]
    L = float(band_radiance(1273.15, c.wavelength, c.response))
    return LinearCamera(bands=INGAAS, gain={"NIR": 16383 / (L * 1e-4)}, full_scale_dn=16383.0, **kw)
