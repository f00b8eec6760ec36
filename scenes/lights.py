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
from typing import Any, Union

import numpy as np
from numpy.typing import NDArray

from pyrosynth.scenes.objects import set_look_at_pose, vec3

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


def _positive(v: Any, name: str, unit: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name} must be a number [{unit}]; got {v!r}")
    v = float(v)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be finite and > 0 {unit}; got {v!r} {unit}")
    return v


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
        T = _positive(self.temperature, "blackbody spectrum temperature", "K")
        if T > 10000:
            raise ValueError(f"blackbody spectrum temperature must be <= 10000 K; got {T!r} K — degrees Celsius + 273?")
        object.__setattr__(self, "temperature", T)
        if self.wavelength is None:
            if np.ndim(self.emissivity) != 0:
                raise ValueError("a tabulated lamp emissivity needs 'wavelength_nm'")
            e = float(self.emissivity)
            if not (math.isfinite(e) and 0 < e <= 1):
                raise ValueError(f"lamp emissivity must be within (0, 1]; got {self.emissivity!r}")
            object.__setattr__(self, "emissivity", e)
        else:
            lam = np.array(self.wavelength, dtype=float)
            e = np.array(self.emissivity, dtype=float)
            if lam.ndim != 1 or e.shape != lam.shape or lam.size < 2:
                raise ValueError("lamp emissivity table: wavelength_nm and emissivity must be lists of equal length >= 2")
            if not (np.all(np.isfinite(lam)) and lam.min() > 1e-8 and lam.max() < 1e-3 and np.all(np.diff(lam) > 0)):
                raise ValueError(f"lamp emissivity wavelengths must be increasing metres within (1e-8, 1e-3); got {lam!r}")
            if not (np.all(np.isfinite(e)) and e.min() > 0 and e.max() <= 1):
                raise ValueError(f"lamp emissivity must be within (0, 1]; got values in [{e.min()!r}, {e.max()!r}]")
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
    peak_wavelength : float  λ₀ [m], within (2e-7, 2e-5).
    fwhm : float             Full width at half maximum Δλ [m], > 0 and < λ₀/2.
    """

    peak_wavelength: float
    fwhm: float

    kind = "gaussian"
    narrowband = True

    def __post_init__(self) -> None:
        lam0 = _positive(self.peak_wavelength, "gaussian spectrum peak wavelength", "m")
        if not 2e-7 < lam0 < 2e-5:
            hint = " — nanometres passed where metres are expected?" if lam0 > 1e-3 else ""
            raise ValueError(f"gaussian spectrum peak wavelength must be in metres within (2e-7, 2e-5); got {lam0!r}{hint}")
        w = _positive(self.fwhm, "gaussian spectrum fwhm", "m")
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
        return {"type": "gaussian", "peak_nm": round(self.peak_wavelength * 1e9, 6), "fwhm_nm": round(self.fwhm * 1e9, 6)}


Spectrum = Union[BlackbodySpectrum, GaussianLineSpectrum]


def spectrum_from_dict(spec: Any, where: str = "spectrum") -> Spectrum:
    """A spectrum from its dictionary form: ``{type = "blackbody", temperature = 3000.0}`` (optionally
    ``emissivity`` as a number, or a list with ``wavelength_nm``) or ``{type = "gaussian", peak_nm = 940.0,
    fwhm_nm = 50.0}``.

    Raises
    ------
    ValueError  Unknown type or key, missing key, out-of-range value; the message names ``where``.
    """
    if not isinstance(spec, dict):
        raise ValueError(f"{where} must be a table; got {spec!r}")
    kind = spec.get("type")
    allowed = {"blackbody": {"type", "temperature", "emissivity", "wavelength_nm"},
               "gaussian": {"type", "peak_nm", "fwhm_nm"}}
    if kind not in allowed:
        raise ValueError(f"{where}.type must be one of {sorted(allowed)}; got {kind!r}")
    unknown = sorted(set(spec) - allowed[kind])
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown} for type {kind!r}; allowed: {sorted(allowed[kind])}")
    try:
        if kind == "blackbody":
            if "temperature" not in spec:
                raise ValueError("missing key 'temperature' [K]")
            lam = np.asarray(spec["wavelength_nm"], float) * 1e-9 if "wavelength_nm" in spec else None
            return BlackbodySpectrum(temperature=spec["temperature"], emissivity=spec.get("emissivity", 1.0), wavelength=lam)
        missing = sorted({"peak_nm", "fwhm_nm"} - set(spec))
        if missing:
            raise ValueError(f"missing key(s) {missing} [nm]")
        for key in ("peak_nm", "fwhm_nm"):
            if isinstance(spec[key], bool) or not isinstance(spec[key], (int, float)):
                raise ValueError(f"{key} must be a number [nm]; got {spec[key]!r}")
        return GaussianLineSpectrum(peak_wavelength=spec["peak_nm"] * 1e-9, fwhm=spec["fwhm_nm"] * 1e-9)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None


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
        object.__setattr__(self, "position", vec3(self.position, f"light {self.name!r} position"))
        object.__setattr__(self, "radiant_flux", _positive(self.radiant_flux, f"light {self.name!r} radiant_flux", "W"))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"type": "point", "name": self.name, "position_m": list(self.position),
                "radiant_flux_W": self.radiant_flux, "spectrum": self.spectrum.to_dict(),
                "model": "isotropic point source: E = flux / (4 pi d^2) on a surface facing it"}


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
        d = np.array(vec3(self.direction, f"light {self.name!r} direction", "-"))
        if np.linalg.norm(d) == 0:
            raise ValueError(f"light {self.name!r} direction must be a non-zero vector")
        object.__setattr__(self, "direction", tuple(float(x) for x in d / np.linalg.norm(d)))
        object.__setattr__(self, "irradiance", _positive(self.irradiance, f"light {self.name!r} irradiance", "W m^-2"))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"type": "directional", "name": self.name, "direction": list(self.direction),
                "irradiance_W_m2": self.irradiance, "spectrum": self.spectrum.to_dict(),
                "model": "distant source: irradiance E cos(incidence) everywhere"}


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
        fov = float(self.fov_deg)
        if not 0 < fov < 170:
            raise ValueError(f"{w} fov_deg must be within (0, 170) degrees; got {self.fov_deg!r}")
        object.__setattr__(self, "fov_deg", fov)
        object.__setattr__(self, "radiant_intensity", _positive(self.radiant_intensity, f"{w} radiant_intensity", "W sr^-1"))
        pat = np.array(self.pattern, dtype=float)
        if pat.ndim != 2 or min(pat.shape) < 1 or not np.all(np.isfinite(pat)) or pat.min() < 0 or pat.max() > 1:
            raise ValueError(f"{w} pattern must be a finite 2-D array with values in [0, 1]")
        pat.flags.writeable = False
        object.__setattr__(self, "pattern", pat)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (the pattern itself is written to a file by the ground-truth writer)."""
        return {"type": "projector", "name": self.name, "position_m": list(self.position),
                "look_at_m": list(self.look_at), "up": list(self.up), "fov_deg": self.fov_deg,
                "radiant_intensity_W_sr": self.radiant_intensity, "spectrum": self.spectrum.to_dict(),
                "pattern_shape_rows_cols": list(self.pattern.shape),
                "pattern_mean_transmittance": float(self.pattern.mean()),
                "pattern_info": dict(self.pattern_info or {}),
                "model": "pinhole projector: I = I0 * P(direction); E = I cos(incidence) / d^2"}


Light = Union[PointLamp, DirectionalLight, Projector]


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

    cols, rows = (int(v) for v in resolution)
    if not (2 <= cols <= 8192 and 2 <= rows <= 8192):
        raise ValueError(f"pattern resolution must be [cols, rows] within 2..8192 px; got {resolution!r}")
    if not (0.5 <= float(feature_size_px) <= 1000):
        raise ValueError(f"pattern feature_size_px must be within [0.5, 1000] px; got {feature_size_px!r}")
    if not (0 < float(fill) < 1):
        raise ValueError(f"pattern fill must be within (0, 1) (transmitting fraction); got {fill!r}")
    gen = np.random.default_rng(rng)
    noise = gaussian_filter(gen.standard_normal((rows, cols)), sigma=float(feature_size_px) / 2, mode="wrap")
    threshold = np.quantile(noise, 1.0 - float(fill))
    return (noise > threshold).astype(np.float64)
