"""Light sources as data: lamps, uniform (distant) illumination and a pattern projector (SI).

Every light has a total power over all wavelengths and a *normalised* spectral shape
s(λ) [m⁻¹] with ∫ s dλ = 1, so that spectral quantities are power × s(λ):

``BlackbodySpectrum``     s ∝ ε(λ) B_λ(T): a thermal (tungsten-filament) lamp as a grey- or
                          tabulated-emissivity body at its filament temperature T.
``GaussianLineSpectrum``  s = Gaussian of peak λ₀ and full width at half maximum Δλ: an LED.

Lights (what they deliver at a point p at distance d, direction from the light ω):

``PointLamp``         isotropic point source of radiant flux Φ [W]: irradiance on a surface
                      facing it E = Φ/(4π d²).
``DirectionalLight``  uniform illumination from a distant source: irradiance E [W m⁻²] on
                      a plane normal to the beam, the same everywhere (a flat-field lamp).
``Projector``         pinhole projector: radiant intensity I(ω) = I₀ · P(ω) [W sr⁻¹] with a
                      pattern (mask transmittance) P ∈ [0, 1] over its field of view.

Evaluating s(λ) (Planck's law) is the forward model's job (``pyrosynth.sim.physics.light_spectra``); this
module holds the records only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pyrosynth.scenes.checks import (
    InputTypeError,
    check_keys,
    choice,
    finite_array,
    number,
    positive,
    prefixed,
    temperature,
    vector,
    wavelength,
    wavelength_array,
)
from pyrosynth.scenes.objects import set_look_at_pose

__all__ = [
    "BlackbodySpectrum",
    "GaussianLineSpectrum",
    "Spectrum",
    "PointLamp",
    "DirectionalLight",
    "Projector",
    "Light",
    "spectrum_from_dict",
    "random_cloud_pattern",
]

#: √(8 ln 2): FWHM of a Gaussian in units of its standard deviation [-].
FWHM_PER_SIGMA = math.sqrt(8.0 * math.log(2.0))


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BlackbodySpectrum:
    """Spectral shape of a thermal lamp: s(λ) ∝ ε(λ) B_λ(T).

    Parameters
    ----------
    temperature : float            Filament (or colour) temperature T [K], in (0, 10000].
    emissivity : float or ndarray  ε [-] in (0, 1]; a grey ε only scales and so drops out of the
                                   normalised shape; an array (with ``wavelength``) tilts it.
    wavelength : ndarray or None   Wavelengths of a tabulated ε [m], increasing; ε is linear
                                   between them and constant beyond.
    """

    temperature: float
    emissivity: float | NDArray[np.float64] = 1.0
    wavelength: NDArray[np.float64] | None = None

    kind = "blackbody"
    narrowband = False

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "temperature", temperature(self.temperature, "blackbody spectrum temperature", high=10000.0)
        )
        if self.wavelength is None:
            if np.ndim(self.emissivity) != 0:
                raise ValueError("a tabulated lamp emissivity needs 'wavelength_nm'")
            e = number(self.emissivity, "lamp emissivity", "-", low=0.0, high=1.0, low_open=True)
            object.__setattr__(self, "emissivity", e)
        else:
            lam = wavelength_array(self.wavelength, "lamp emissivity wavelength", increasing=True)
            if lam.size < 2:
                raise ValueError(
                    f"lamp emissivity table: wavelength_nm and emissivity must be lists of equal length >= 2; "
                    f"got {lam.size} wavelength(s)"
                )
            e = finite_array(self.emissivity, "lamp emissivity", "-", shape=lam.shape, low=0.0, high=1.0, low_open=True)
            lam.flags.writeable = False
            e.flags.writeable = False
            object.__setattr__(self, "wavelength", lam)
            object.__setattr__(self, "emissivity", e)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (wavelengths in nm)."""
        d: dict[str, Any] = {"type": "blackbody", "temperature": self.temperature}
        if self.wavelength is None:
            d["emissivity"] = self.emissivity
        else:
            d["wavelength_nm"] = np.round(self.wavelength * 1e9, 6).tolist()
            d["emissivity"] = np.asarray(self.emissivity).tolist()
        return d


@dataclass(frozen=True, slots=True, kw_only=True)
class GaussianLineSpectrum:
    """Spectral shape of an LED: s(λ) = exp(−(λ − λ₀)²/(2σ²)) / (σ√(2π)), σ = FWHM/√(8 ln 2).

    Parameters
    ----------
    peak_wavelength : float  λ₀ [m], within the band range [1e-7, 2e-5]
                             (:data:`pyrosynth.scenes.checks.BAND_RANGE_M`).
    fwhm : float             Full width at half maximum Δλ [m], > 0 and < λ₀/2.
    """

    peak_wavelength: float
    fwhm: float

    kind = "gaussian"
    narrowband = True

    def __post_init__(self) -> None:
        lam0 = wavelength(self.peak_wavelength, "gaussian spectrum peak wavelength", band=True)
        w = positive(self.fwhm, "gaussian spectrum fwhm", "m")
        if w >= lam0 / 2:
            raise ValueError(f"gaussian spectrum fwhm must be < peak/2 = {lam0 / 2!r} m; got {w!r} m")
        object.__setattr__(self, "peak_wavelength", lam0)
        object.__setattr__(self, "fwhm", w)

    @property
    def sigma(self) -> float:
        """Standard deviation σ of the line [m]."""
        return self.fwhm / FWHM_PER_SIGMA

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (nm)."""
        return {
            "type": "gaussian",
            "peak_nm": round(self.peak_wavelength * 1e9, 6),
            "fwhm_nm": round(self.fwhm * 1e9, 6),
        }


Spectrum = BlackbodySpectrum | GaussianLineSpectrum


def spectrum_from_dict(spec: Any, where: str = "spectrum") -> Spectrum:
    """A spectrum from its dictionary form: ``{type = "blackbody", temperature = 3000.0}`` (optionally
    ``emissivity`` as a number, or a list with ``wavelength_nm``) or ``{type = "gaussian", peak_nm = 940.0,
    fwhm_nm = 50.0}``.

    Raises
    ------
    TypeError   A table or value of the wrong kind; the message names ``where``.
    ValueError  Unknown type or key, missing key, out-of-range value; the message names ``where``.
    """
    allowed = {
        "blackbody": {"type", "temperature", "emissivity", "wavelength_nm"},
        "gaussian": {"type", "peak_nm", "fwhm_nm"},
    }
    if not isinstance(spec, dict):
        raise InputTypeError(f"{where} must be a table; got {spec!r}")
    kind = choice(spec.get("type"), f"{where}.type", sorted(allowed))
    check_keys(spec, allowed[kind], f"{where} (type {kind!r})", {"type"})
    with prefixed(where):
        if kind == "blackbody":
            if "temperature" not in spec:
                raise ValueError("missing key 'temperature' [K]")
            key = "wavelength_nm"
            lam = wavelength_array(spec[key], f"{where}.{key}", "nm", increasing=True) * 1e-9 if key in spec else None
            return BlackbodySpectrum(
                temperature=spec["temperature"], emissivity=spec.get("emissivity", 1.0), wavelength=lam
            )
        missing = sorted({"peak_nm", "fwhm_nm"} - set(spec))
        if missing:
            raise ValueError(f"missing key(s) {missing} [nm]")
        peak = wavelength(spec["peak_nm"], f"{where}.peak_nm", "nm", band=True)
        return GaussianLineSpectrum(
            peak_wavelength=peak * 1e-9, fwhm=positive(spec["fwhm_nm"], f"{where}.fwhm_nm", "nm") * 1e-9
        )


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PointLamp:
    """An isotropic point lamp (a small tungsten-halogen bulb).

    Parameters
    ----------
    name : str                Unique name.
    position : (x, y, z)      Position [m].
    radiant_flux : float      Φ, radiated power over all directions and wavelengths [W], > 0.
    spectrum : Spectrum       Spectral shape (normally a :class:`BlackbodySpectrum`).
    """

    name: str
    position: tuple[float, float, float]
    radiant_flux: float
    spectrum: Spectrum

    kind = "point"

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", vector(self.position, f"light {self.name!r} position", "m"))
        object.__setattr__(self, "radiant_flux", positive(self.radiant_flux, f"light {self.name!r} radiant_flux", "W"))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {
            "type": "point",
            "name": self.name,
            "position_m": list(self.position),
            "radiant_flux_W": self.radiant_flux,
            "spectrum": self.spectrum.to_dict(),
            "model": "isotropic point source: E = flux / (4 pi d^2) on a surface facing it",
        }


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class DirectionalLight:
    """Uniform illumination from a distant source.

    Parameters
    ----------
    name : str                Unique name.
    direction : (x, y, z)     Direction the light travels (from the source into the scene) [-].
    irradiance : float        E on a plane normal to the beam, all wavelengths [W m⁻²], > 0.
    spectrum : Spectrum       Spectral shape.
    """

    name: str
    direction: tuple[float, float, float]
    irradiance: float
    spectrum: Spectrum

    kind = "directional"

    def __post_init__(self) -> None:
        d = np.array(vector(self.direction, f"light {self.name!r} direction", "-"))
        if np.linalg.norm(d) == 0:
            raise ValueError(f"light {self.name!r} direction must be a non-zero vector")
        object.__setattr__(self, "direction", tuple(float(x) for x in d / np.linalg.norm(d)))
        object.__setattr__(self, "irradiance", positive(self.irradiance, f"light {self.name!r} irradiance", "W m^-2"))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {
            "type": "directional",
            "name": self.name,
            "direction": list(self.direction),
            "irradiance_W_m2": self.irradiance,
            "spectrum": self.spectrum.to_dict(),
            "model": "distant source: irradiance E cos(incidence) everywhere",
        }


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Projector:
    """A pinhole pattern projector (an IR LED behind a random-cloud mask and a lens).

    The pattern is indexed like an image seen from behind the projector: row 0 at the top
    (towards ``up``), column 0 on the left; it spans the horizontal field of view
    ``fov_deg`` and the vertical one that the pattern's aspect ratio gives.  A camera at the
    projector's position with the same field of view and resolution sees the pattern upright.

    Parameters
    ----------
    name : str                    Unique name.
    position : (x, y, z)          Centre of projection [m].
    look_at : (x, y, z)           A point on the optical axis [m].
    up : (x, y, z)                Up hint [-]. Default (0, 0, 1).
    fov_deg : float               Horizontal field of view [deg], in (0, 170).
    radiant_intensity : float     I₀, intensity through a fully transmitting pattern element, all
                                  wavelengths [W sr⁻¹], > 0.
    pattern : ndarray (rows, cols)  Mask transmittance P [-] in [0, 1].
    spectrum : Spectrum           Spectral shape (normally a :class:`GaussianLineSpectrum`).
    pattern_info : dict           How the pattern was made (for the records).
    """

    name: str
    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    fov_deg: float
    radiant_intensity: float
    pattern: NDArray[np.float64]
    spectrum: Spectrum
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    pattern_info: dict | None = None

    kind = "projector"

    def __post_init__(self) -> None:
        w = f"light {self.name!r}"
        set_look_at_pose(self, w, "projection direction", "the light needs a direction")
        fov = number(self.fov_deg, f"{w} fov_deg", "deg", low=0.0, high=170.0, low_open=True, high_open=True)
        object.__setattr__(self, "fov_deg", fov)
        object.__setattr__(
            self, "radiant_intensity", positive(self.radiant_intensity, f"{w} radiant_intensity", "W sr^-1")
        )
        pat = finite_array(self.pattern, f"{w} pattern", "-", ndim=2, low=0.0, high=1.0, read_only=True)
        if min(pat.shape) < 1:
            raise ValueError(f"{w} pattern must have at least one row and column; got shape {pat.shape}")
        object.__setattr__(self, "pattern", pat)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (the pattern itself is written to a file by the ground-truth writer)."""
        return {
            "type": "projector",
            "name": self.name,
            "position_m": list(self.position),
            "look_at_m": list(self.look_at),
            "up": list(self.up),
            "fov_deg": self.fov_deg,
            "radiant_intensity_W_sr": self.radiant_intensity,
            "spectrum": self.spectrum.to_dict(),
            "pattern_shape_rows_cols": list(self.pattern.shape),
            "pattern_mean_transmittance": float(self.pattern.mean()),
            "pattern_info": dict(self.pattern_info or {}),
            "model": "pinhole projector: I = I0 * P(direction); E = I cos(incidence) / d^2",
        }


Light = PointLamp | DirectionalLight | Projector


def random_cloud_pattern(
    resolution: tuple[int, int] = (256, 192),
    *,
    feature_size_px: float = 4.0,
    fill: float = 0.5,
    rng: np.random.Generator | int | None = None,
) -> NDArray[np.float64]:
    """A binary random-cloud mask (the stereo-NIR paper's speckle projector).

    White noise is low-pass filtered with a periodic Gaussian of standard deviation
    ``feature_size_px / 2`` and thresholded at the quantile that leaves a fraction ``fill``
    of the pixels transmitting (1); the rest are opaque (0).

    Parameters
    ----------
    resolution : (cols, rows)   Pattern size [px], each in [2, 8192].
    feature_size_px : float     Typical speckle size [px], in [0.5, 1000].
    fill : float                Transmitting fraction [-], in (0, 1).
    rng : Generator, int or None  Random source (same seed ⇒ same pattern).

    Returns
    -------
    ndarray of shape (rows, cols)  Transmittance [-], 0 or 1.
    """
    from scipy.ndimage import gaussian_filter

    cols, rows = vector(resolution, "pattern resolution", "px", 2, integer=True, low=2, high=8192)
    size = number(feature_size_px, "pattern feature_size_px", "px", low=0.5, high=1000.0)
    fill = number(fill, "pattern fill (transmitting fraction)", "-", low=0.0, high=1.0, low_open=True, high_open=True)
    gen = np.random.default_rng(rng)
    noise = gaussian_filter(gen.standard_normal((rows, cols)), sigma=size / 2, mode="wrap")
    threshold = np.quantile(noise, 1.0 - fill)
    return (noise > threshold).astype(np.float64)
