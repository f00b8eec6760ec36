"""What the lab knows, as distinct from the scene's truth.

Every quantity a case hands ``recon`` besides the frames themselves — the data-sheet band responses, an
emissivity table, a stage angle, the soot dispersion exponent α, the calibrator's set-points and effective
emissivity — is derived here from the truth with a documented, physically sized deviation, drawn from a
seeded generator and recorded next to its source. A case asks :class:`LabKnowledge` for each input, and
:meth:`LabKnowledge.record` returns the ``knowledge`` object of ``scorecard.json``:
``{input: {"given", "truth", "deviation", "source"}}`` (large arrays summarised).

With ``oracle=True`` every ``given`` is the truth itself: the exact-knowledge run that bounds what any
method can do with these frames (labelled as the oracle wherever it is reported).

The sizes (``docs/knowledge.md`` derives what each costs a method):

==========================  ===============================================================================
band response               the unit's centre wavelength differs from the data sheet's typical curve by
                            σ = 2 nm (visible colour-filter sensors) / 5 nm (InGaAs with a band filter), its
                            width by σ = 3 %; the data sheet is a typical curve sampled every 10 / 20 nm and
                            smoothed over 10 / 20 nm (FWHM)
emissivity (grey)           the maker's stated value of a high-emissivity coating or flat blackbody plate:
                            σ = 0.01 absolute (makers quote ±0.02, taken as 2σ)
emissivity (measured)       a reflectometer table (the stereo-NIR paper's spectrometer with a variable-angle
                            accessory): ε = 1 − ρ measured with a systematic σ_ρ = 0.01 absolute at 10°–80° in
                            10° steps (0° extrapolated as flat) and at 4 wavelengths across the band
observation angle           a manual rotation stage with 1° graduations (it sits within half a graduation of
                            the one it is set to) and the plate mounted on it with a σ = 0.5° error (one draw
                            per plate)
soot α                      the literature value α = 1.39 (Hottel & Broughton 1932, visible), whatever the
                            flame's own α
calibrator                  the cavity's effective emissivity as its maker states it (1.0, as the light-field
                            paper quotes for its Lumasense M360; recon's calibrations take the calibrator as a
                            blackbody), and the controller's set-point accuracy: a systematic ±0.25 % of the
                            reading in °C (uniform, one draw per calibrator) plus a repeatability of σ = 0.1 K
                            per set-point (one draw per set-point temperature)
integration time, darks     as the camera reports them (frame header) and as the lab measures them (dark
                            frames): no deviation is modelled
plenoptic data sheet        (:meth:`LabKnowledge.plenoptic_datasheet`) pixel pitch, sensor size, MLA layout and
                            number of lens types exact; the microlens pitch the maker's design value to 0.01 µm,
                            the unit's differing by σ = 0.02 % (mask scale, thermal expansion), stated tolerance
                            0.02 %; each microlens focal length σ = 2.5 % (makers quote ±5 %), to 1 µm; the
                            main lens's focal length σ = 2 % of the engraved value (ISO 517 allows ±5 %), to
                            0.1 mm; its f-number as set on the iris, the stop's diameter σ = 3 %, to 2 digits
==========================  ===============================================================================
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from pyrosynth.recon.camera_data import NominalCamera, NominalChannel
from pyrosynth.recon.true_temperature import EmissivityTable
from pyrosynth.scenes import checks
from pyrosynth.scenes.materials import DiffuseMaterial
from pyrosynth.sim.physics.emissivity import directional_emissivity

__all__ = [
    "LabKnowledge",
    "case_knowledge",
    "KNOWLEDGE_KEYS",
    "FIXED_KEYS",
    "EFFECTIVE_WAVELENGTHS",
    "HOTTEL_BROUGHTON_ALPHA",
    "STATED_CALIBRATOR_EMISSIVITY",
    "PLENOPTIC_DATASHEET_SIGMA",
    "MIN_BAND_WIDTH_CHANGE",
    "band_shift_limit_nm",
    "check_band_shift",
]

#: Effective wavelengths a lab types for Wien-form formulas [m]: the light-field paper's 610/530/460 nm for
#: R/G/B; NIR: a nominal 1.55 µm InGaAs value.
EFFECTIVE_WAVELENGTHS = {"R": 610e-9, "G": 530e-9, "B": 460e-9, "NIR": 1.55e-6}
#: Soot dispersion exponent of Hottel & Broughton (1932) for the visible, the value two-colour pyrometry
#: of soot most often assumes.
HOTTEL_BROUGHTON_ALPHA = 1.39
_VISIBLE_LIMIT = 1.0e-6  # a band whose centroid lies below this is a visible colour-filter band [m]

#: The knowledge parameters a case may set (``[case.params] knowledge = {...}``), with their units.
KNOWLEDGE_KEYS = {
    "seed": "-",
    "oracle": "-",
    "band_centre_sigma_visible_nm": "nm",
    "band_centre_sigma_nir_nm": "nm",
    "band_width_sigma": "-",
    "datasheet_step_visible_nm": "nm",
    "datasheet_step_nir_nm": "nm",
    "emissivity_grey_sigma": "-",
    "reflectance_sigma": "-",
    "angle_resolution_deg": "deg",
    "mounting_sigma_deg": "deg",
    "soot_alpha": "-",
    "setpoint_accuracy_pct": "%",
    "setpoint_repeatability_K": "K",
    "registration_position_sigma_mm": "mm",
    "registration_angle_sigma_deg": "deg",
}
#: Fixed deviations that replace a random draw (for ablations that sweep one error on its own), any sign.
FIXED_KEYS = {
    "band_shift_nm": "nm",
    "band_width_change": "-",
    "emissivity_grey_error": "-",
    "reflectance_error": "-",
    "mounting_error_deg": "deg",
    "setpoint_error_pct": "%",
}
#: The smallest relative width change of a data-sheet band [-] (exclusive): at −90 % or less no band is left.
MIN_BAND_WIDTH_CHANGE = -0.9
#: The calibrator's effective emissivity as makers state it and recon's calibrations assume [-].
STATED_CALIBRATOR_EMISSIVITY = 1.0
#: A plenoptic camera's data sheet against the unit (module docstring): 1σ relative deviations [-].
PLENOPTIC_DATASHEET_SIGMA = {"mla_pitch": 2e-4, "f_MLA": 0.025, "f_main": 0.02, "aperture": 0.03}


def _summary(a: Any) -> Any:
    """A JSON-able value: numbers and short lists as they are, arrays as shape and range."""
    if isinstance(a, (bool, int, str)) or a is None:
        return a
    if isinstance(a, float):
        return round(a, 12)
    if isinstance(a, dict):
        return {k: _summary(v) for k, v in a.items()}
    arr = np.asarray(a, float)
    if arr.size <= 12:
        return arr.round(12).tolist()
    return {
        "shape": list(arr.shape),
        "min": float(np.nanmin(arr)),
        "max": float(np.nanmax(arr)),
        "mean": float(np.nanmean(arr)),
    }


def band_shift_limit_nm(response: Any) -> float:
    """The largest data-sheet shift of a band that still describes that band [nm]: its full width at half maximum,
    from its response table (a sheet moved by more than it no longer overlaps the unit's band at half maximum: a
    different filter, not a unit-to-unit deviation, and its ratio or radiance tables run out of range)."""
    lam, S = np.asarray(response.wavelength, float), np.asarray(response.response, float)
    half = lam[S >= 0.5 * S.max()]
    return float(half[-1] - half[0]) * 1e9


def check_band_shift(shift_nm: Any, responses: Any, where: str, camera: str = "") -> None:
    """ValueError (one line naming ``where``) when ``|shift_nm|`` [nm] reaches the narrowest FWHM of ``responses``
    (:func:`band_shift_limit_nm`; the unit's bands, :class:`~pyrosynth.sim.physics.spectral.SpectralResponse`)."""
    limits = {r.name: band_shift_limit_nm(r) for r in responses}
    name = min(limits, key=limits.__getitem__)
    if not abs(float(shift_nm)) < limits[name]:
        of = f"camera {camera!r} band {name!r}" if camera else f"band {name!r}"
        raise ValueError(
            f"{where} = {shift_nm!r} nm: a data-sheet shift must be smaller than {limits[name]:.3g} nm, the FWHM of "
            f"{of} (a sheet moved by its band's whole width describes another filter; units differ by a few nm)"
        )


def _centroid(lam: np.ndarray, S: np.ndarray) -> float:
    return float(np.sum(lam * S) / np.sum(S))


def _is_visible(lam: np.ndarray, S: np.ndarray) -> bool:
    """A colour-filter band (centroid below :data:`_VISIBLE_LIMIT`), else NIR."""
    return _centroid(lam, S) < _VISIBLE_LIMIT


def _rms_width(lam: np.ndarray, S: np.ndarray) -> float:
    c = _centroid(lam, S)
    return float(np.sqrt(np.sum((lam - c) ** 2 * S) / np.sum(S)))


@dataclass(slots=True, kw_only=True)
class LabKnowledge:
    """The lab's knowledge of one case: deviation sizes (1σ unless said), a seed, and the record of what was given.

    Parameters
    ----------
    seed : int                          Seed of every deviation drawn [-] (a stream per named input).
    oracle : bool                       Give recon the truth itself (the exact-knowledge upper bound).
    band_centre_sigma_visible_nm : float   Unit-to-data-sheet centre shift of colour-filter bands [nm].
    band_centre_sigma_nir_nm : float    Same for NIR bands [nm].
    band_width_sigma : float            Relative width change of the unit's band [-].
    datasheet_step_visible_nm, datasheet_step_nir_nm : float
                                        Sampling (and smoothing FWHM) of the data-sheet curve [nm].
    emissivity_grey_sigma : float       Maker's stated grey ε vs the unit's [-], absolute.
    reflectance_sigma : float           Systematic error of a reflectometer's ρ [-], absolute.
    angle_resolution_deg : float        Graduation of the rotation stage [deg].
    mounting_sigma_deg : float          Mounting error of a plate on the stage [deg].
    soot_alpha : float                  The α the lab assumes [-].
    setpoint_accuracy_pct : float       Half-width of the controller's systematic set-point error [% of reading in K].
    setpoint_repeatability_K : float    Per-set-point repeatability of the controller [K].
    registration_position_sigma_mm, registration_angle_sigma_deg : float
                                        Placement of the board that defines the burner frame (a jig on the
                                        burner), per axis [mm], [deg] (assumed: a machined seat).
    band_shift_nm, band_width_change, emissivity_grey_error, reflectance_error, mounting_error_deg,
    setpoint_error_pct : float or None
                                        A fixed deviation instead of the random draw (unit as named; the
                                        set-point error is systematic, repeatability still drawn).
    """

    seed: int = 0
    oracle: bool = False
    band_centre_sigma_visible_nm: float = 2.0
    band_centre_sigma_nir_nm: float = 5.0
    band_width_sigma: float = 0.03
    datasheet_step_visible_nm: float = 10.0
    datasheet_step_nir_nm: float = 20.0
    emissivity_grey_sigma: float = 0.01
    reflectance_sigma: float = 0.01
    angle_resolution_deg: float = 1.0
    mounting_sigma_deg: float = 0.5
    soot_alpha: float = HOTTEL_BROUGHTON_ALPHA
    setpoint_accuracy_pct: float = 0.25
    setpoint_repeatability_K: float = 0.1
    registration_position_sigma_mm: float = 0.1
    registration_angle_sigma_deg: float = 0.1
    band_shift_nm: float | None = None
    band_width_change: float | None = None
    emissivity_grey_error: float | None = None
    reflectance_error: float | None = None
    mounting_error_deg: float | None = None
    setpoint_error_pct: float | None = None
    records: dict[str, dict[str, Any]] = field(default_factory=dict)
    _mounting: dict[str, float] = field(default_factory=dict)
    _exact: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        checks.number(self.seed, "knowledge.seed", "-", low=0, integer=True)
        checks.boolean(self.oracle, "knowledge.oracle")
        positive = ("datasheet_step_visible_nm", "datasheet_step_nir_nm", "angle_resolution_deg")
        for key, unit in KNOWLEDGE_KEYS.items():
            if key not in ("seed", "oracle"):
                checks.number(getattr(self, key), f"knowledge.{key}", unit, low=0.0, low_open=key in positive)
        for key, unit in FIXED_KEYS.items():
            if getattr(self, key) is not None:
                checks.number(getattr(self, key), f"knowledge.{key}", unit)
        if self.band_width_change is not None and not self.band_width_change > MIN_BAND_WIDTH_CHANGE:
            raise ValueError(
                f"knowledge.band_width_change must be > {MIN_BAND_WIDTH_CHANGE} [-] (the data sheet's band "
                f"{100 * -MIN_BAND_WIDTH_CHANGE:g} % or more narrower is no band); got {self.band_width_change!r}"
            )

    @classmethod
    def from_params(cls, params: dict[str, Any] | None, *, seed: int = 0, oracle: bool = False) -> LabKnowledge:
        """From a case's ``knowledge`` table (unknown keys refused); ``seed`` and ``oracle`` are defaults."""
        params = dict(params or {})
        unknown = sorted(set(params) - set(KNOWLEDGE_KEYS) - set(FIXED_KEYS))
        if unknown:
            raise ValueError(f"knowledge: unknown key(s) {unknown}; allowed: {sorted({*KNOWLEDGE_KEYS, *FIXED_KEYS})}")
        params.setdefault("seed", seed)
        params.setdefault("oracle", oracle)
        return cls(**params)

    def settings(self) -> dict[str, Any]:
        """The deviation sizes, as recorded in the scorecard."""
        out = {k: getattr(self, k) for k in KNOWLEDGE_KEYS}
        out.update({k: getattr(self, k) for k in FIXED_KEYS if getattr(self, k) is not None})
        return out

    # -- the generator: one independent stream per input name, so adding an input never shifts another's draw
    def _rng(self, name: str) -> np.random.Generator:
        key = int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little")
        return np.random.default_rng([self.seed, key])

    def _note(self, name: str, given: Any, truth: Any, deviation: Any, source: str) -> None:
        self.records[name] = {
            "given": _summary(given),
            "truth": _summary(truth),
            "deviation": _summary(deviation),
            "source": source if not self.oracle else f"oracle: the truth itself ({source})",
        }

    def record(self) -> dict[str, Any]:
        """The ``knowledge`` object of the scorecard: ``oracle`` (every input the truth), ``exact_inputs`` (the inputs
        a run without ``oracle`` was nevertheless given exactly, :meth:`exact_input`), ``settings``, ``inputs``."""
        return {
            "oracle": self.oracle,
            "exact_inputs": list(self._exact),
            "settings": self.settings(),
            "inputs": dict(self.records),
        }

    def record_input(self, name: str, given: Any, truth: Any, deviation: Any, source: str) -> None:
        """Record an input a case derives itself (a stand-in calibration's camera): what recon was given against the
        truth, the deviation and where it comes from (arrays summarised)."""
        self._note(name, given, truth, deviation, source)

    def exact_input(self, name: str, truth: Any, source: str) -> None:
        """Record an input that a case gives recon as the truth itself in every run (a stand-in's exact pose): in
        the lab run it is an oracle input, listed in ``exact_inputs`` and its source starting with ``oracle``, so
        that a reader does not take the run for a lab result in that respect."""
        self.records[name] = {
            "given": _summary(truth),
            "truth": _summary(truth),
            "deviation": 0.0,
            "source": f"oracle: the truth itself ({source})",
        }
        if not self.oracle and name not in self._exact:
            self._exact.append(name)

    # -- band responses ------------------------------------------------------------------------------
    def band_centre_sigma_m(self, wavelength: Any, response: Any) -> float:
        """The stated 1σ of a band's unit-to-data-sheet centre shift [m]: ``band_centre_sigma_visible_nm`` for a
        colour-filter band (centroid below 1 µm), ``band_centre_sigma_nir_nm`` otherwise."""
        visible = _is_visible(np.asarray(wavelength, float), np.asarray(response, float))
        return 1e-9 * (self.band_centre_sigma_visible_nm if visible else self.band_centre_sigma_nir_nm)

    def datasheet_channel(
        self, response: Any, *, camera: str = "", effective_wavelength: float | None = None
    ) -> NominalChannel:
        """The data-sheet response of one channel (``response``: the unit's true :class:`SpectralResponse`)."""
        lam, S = np.asarray(response.wavelength, float), np.asarray(response.response, float)
        name = f"band {camera}.{response.name}" if camera else f"band {response.name}"
        eff = effective_wavelength if effective_wavelength is not None else EFFECTIVE_WAVELENGTHS.get(response.name)
        if self.oracle:
            self._note(
                name,
                {"centroid_nm": _centroid(lam, S) * 1e9},
                {"centroid_nm": _centroid(lam, S) * 1e9},
                0.0,
                "the rendering band",
            )
            return NominalChannel(
                name=response.name,
                wavelength=lam,
                response=S,
                effective_wavelength=eff if eff is not None else float(lam[np.argmax(S)]),
            )
        c0 = _centroid(lam, S)
        visible = _is_visible(lam, S)
        sigma_c = self.band_centre_sigma_m(lam, S)
        step = (self.datasheet_step_visible_nm if visible else self.datasheet_step_nir_nm) * 1e-9
        rng = self._rng(name)
        # d: the sheet's centre minus the unit's [m]; wc: the sheet's relative width change [-]
        d, wc = float(rng.normal(0.0, sigma_c)), float(rng.normal(0.0, self.band_width_sigma))
        if self.band_shift_nm is not None:  # a fixed deviation instead of the draw
            check_band_shift(self.band_shift_nm, (response,), "knowledge.band_shift_nm", camera)
            d = 1e-9 * float(self.band_shift_nm)
        if self.band_width_change is not None:
            wc = float(self.band_width_change)
        if not wc > MIN_BAND_WIDTH_CHANGE:  # a drawn change this far (σ 3 %: 30 σ) is not drawn
            raise ValueError(
                f"knowledge: a band width change of {wc!r} leaves no band (need > {MIN_BAND_WIDTH_CHANGE})"
            )
        # the data sheet is the typical curve: S_sheet(λ) = S_unit(c0 + (λ − c0 − d)/(1 + wc)) has its centroid at
        # c0 + d and its width × (1 + wc); it is smoothed over one step and sampled every step
        span = (lam[-1] - lam[0]) * (1.0 + abs(wc))
        fine = np.arange(c0 + d - span - 3 * step, c0 + d + span + 3 * step, step / 20)
        src = c0 + (fine - c0 - d) / (1.0 + wc)
        curve = np.interp(src, lam, S, left=0.0, right=0.0)
        sig = step / 2.3548  # FWHM = step
        kx = np.arange(-4 * sig, 4 * sig + step / 40, step / 20)
        kernel = np.exp(-0.5 * (kx / sig) ** 2)
        smooth = np.convolve(curve, kernel / kernel.sum(), mode="same")
        grid = np.arange(math.floor(fine[0] / step) * step, fine[-1] + step / 2, step)
        sheet = np.clip(np.interp(grid, fine, smooth), 0.0, None)
        keep = np.nonzero(sheet > 1e-4 * sheet.max())[0]
        lo, hi = max(keep[0] - 1, 0), min(keep[-1] + 2, grid.size)
        grid, sheet = grid[lo:hi], sheet[lo:hi] / sheet[lo:hi].max()
        self._note(
            name,
            {
                "centroid_nm": _centroid(grid, sheet) * 1e9,
                "rms_width_nm": _rms_width(grid, sheet) * 1e9,
                "samples": int(grid.size),
                "step_nm": step * 1e9,
            },
            {"centroid_nm": c0 * 1e9, "rms_width_nm": _rms_width(lam, S) * 1e9, "samples": int(lam.size)},
            {"centre_shift_nm": d * 1e9, "width_change": wc},
            f"data-sheet typical curve: unit centre σ {sigma_c * 1e9:g} nm, width σ "
            f"{100 * self.band_width_sigma:g} %, sampled and smoothed over {step * 1e9:g} nm",
        )
        if eff is None:  # a channel the lab has no quoted wavelength for: the data sheet's peak
            eff = float(grid[np.argmax(sheet)])
        return NominalChannel(name=response.name, wavelength=grid, response=sheet, effective_wavelength=eff)

    def nominal_camera(self, camera: Any, effective_wavelengths: dict[str, float] | None = None) -> NominalCamera:
        """The camera's data sheet as the lab has it: every channel through :meth:`datasheet_channel`."""
        eff = {**EFFECTIVE_WAVELENGTHS, **(effective_wavelengths or {})}
        return NominalCamera(
            name=camera.name,
            channels=tuple(
                self.datasheet_channel(ch, camera=camera.name, effective_wavelength=eff.get(ch.name))
                for ch in camera.bands.channels
            ),
        )

    # -- emissivity -----------------------------------------------------------------------------------
    def emissivity_table(self, material: Any, wavelength: np.ndarray, *, name: str = "") -> EmissivityTable:
        """The ε(λ, θ) table the lab has for ``material`` over ``wavelength`` [m].

        A grey (Lambertian) material: the maker's stated ε. Anything else: a reflectometer measurement
        ε = 1 − ρ with a systematic reflectance error, at 10°–80° and 4 wavelengths, interpolated.
        """
        label = f"emissivity {name or material.name}"
        theta = np.deg2rad(np.arange(0.0, 89.51, 0.5))
        lam = np.asarray(wavelength, float)
        true = directional_emissivity(material, lam[:, None], np.cos(theta)[None, :])
        if self.oracle:
            self._note(label, _summary(true), _summary(true), 0.0, "the rendered material")
            return EmissivityTable(
                wavelength=lam,
                angle=theta,
                emissivity=true,
                provenance=f"oracle: the rendered material {name or material.name}",
            )
        rng = self._rng(label)
        if isinstance(material, DiffuseMaterial) and material.wavelength is None:
            eps0 = float(material.emissivity)
            d = (
                rng.normal(0.0, self.emissivity_grey_sigma)
                if self.emissivity_grey_error is None
                else self.emissivity_grey_error
            )
            given = float(np.clip(eps0 + d, 0.0, 1.0))
            table = np.full_like(true, given)
            self._note(
                label,
                given,
                eps0,
                given - eps0,
                f"maker's stated grey emissivity, σ {self.emissivity_grey_sigma:g} absolute",
            )
            src = "maker's stated value"
        else:
            d_rho = (
                float(rng.normal(0.0, self.reflectance_sigma))
                if self.reflectance_error is None
                else float(self.reflectance_error)
            )
            m_theta = np.deg2rad(np.arange(10.0, 80.01, 10.0))
            m_lam = np.linspace(lam[0], lam[-1], 4)
            meas = directional_emissivity(material, m_lam[:, None], np.cos(m_theta)[None, :]) - d_rho
            meas = np.clip(meas, 0.0, 1.0)
            # interpolate the measurement onto the table's grid: linear in λ and θ, flat below 10° and above 80°
            along_lam = np.stack([np.interp(lam, m_lam, meas[:, j]) for j in range(m_theta.size)], axis=1)
            table = np.stack([np.interp(theta, m_theta, along_lam[i]) for i in range(lam.size)], axis=0)
            dev = table - true
            self._note(
                label,
                _summary(table),
                _summary(true),
                {
                    "reflectance_error": d_rho,
                    "max_abs": float(np.max(np.abs(dev))),
                    "max_abs_0_60deg": float(np.max(np.abs(dev[:, theta <= np.deg2rad(60.0) + 1e-9]))),
                },
                f"reflectometer table (10°–80° in 10° steps, 4 wavelengths), ρ error σ {self.reflectance_sigma:g}",
            )
            src = "reflectometer measurement"
        return EmissivityTable(
            wavelength=lam,
            angle=theta,
            emissivity=np.clip(table, 0.0, 1.0),
            provenance=f"lab table of {name or material.name}: {src}",
        )

    # -- angles ---------------------------------------------------------------------------------------
    def stage_angle_deg(self, true_angle_deg: float, *, plate: str = "plate", label: str = "") -> float:
        """The stage angle [deg] the lab has for a plate whose true observation angle is ``true_angle_deg`` [deg].

        The lab turns a manual stage to its setting: the stage really sits within half a graduation of it
        (uniform, per angle), and the plate is mounted on the stage with an error (one draw per plate); the lab's
        angle is the true one minus both.
        """
        name = f"angle {plate} {label}".strip()
        if self.oracle:
            self._note(name, true_angle_deg, true_angle_deg, 0.0, "the rendered pose")
            return float(true_angle_deg)
        if plate not in self._mounting:
            self._mounting[plate] = (
                float(self._rng(f"mounting {plate}").normal(0.0, self.mounting_sigma_deg))
                if self.mounting_error_deg is None
                else float(self.mounting_error_deg)
            )
        setting = float(self._rng(name).uniform(-0.5, 0.5)) * self.angle_resolution_deg
        # an observation angle has no sign: a stage turned past its zero reads the same angle the other way
        reading = float(min(abs(true_angle_deg - self._mounting[plate] - setting), 89.5))
        self._note(
            name,
            reading,
            true_angle_deg,
            reading - true_angle_deg,
            f"the lab's angle: the stage sits within ±{self.angle_resolution_deg / 2:g}° of its setting "
            f"(uniform) and the plate is mounted with σ {self.mounting_sigma_deg:g}°; the true angle is the "
            "lab's plus both",
        )
        return reading

    # -- registration ---------------------------------------------------------------------------------
    def registration_board_to_world(self, true_board_to_world: Any, *, board: str = "board") -> np.ndarray:
        """Where the lab believes it placed the board that defines its world (burner) frame: the 4×4 board → world
        matrix [m] (:meth:`pyrosynth.scenes.targets.Checkerboard.board_to_world`) with a placement error, a small
        rotation about each world axis (σ ``registration_angle_sigma_deg``) about the board's origin and a shift
        per axis (σ ``registration_position_sigma_mm``)."""
        M = np.array(true_board_to_world, float)
        name = f"registration {board}"
        if self.oracle:
            self._note(name, "the true placement", "the true placement", 0.0, "the rendered pose")
            return M
        rng = self._rng(name)
        ang = np.radians(rng.normal(0.0, self.registration_angle_sigma_deg, 3))
        shift = rng.normal(0.0, self.registration_position_sigma_mm, 3) * 1e-3
        turn = Rotation.from_euler("xyz", ang)  # about the world's x, then y, then z: Rz Ry Rx
        dR = turn.as_matrix()
        out = M.copy()
        out[:3, :3] = dR @ M[:3, :3]
        out[:3, 3] = M[:3, 3] + shift
        self._note(
            name,
            {"angles_deg": np.degrees(ang).tolist(), "shift_mm": (shift * 1e3).tolist()},
            "the true placement",
            {
                "angle_deg": float(np.degrees(turn.magnitude())),
                "shift_mm": float(np.linalg.norm(shift) * 1e3),
            },
            f"the board's seat on the burner: σ {self.registration_angle_sigma_deg:g}° per axis, "
            f"{self.registration_position_sigma_mm:g} mm per axis (assumed)",
        )
        return out

    # -- soot -----------------------------------------------------------------------------------------
    def soot_alpha_assumed(self, true_alpha: float, *, flame: str = "flame") -> float:
        """The soot dispersion exponent α the lab assumes for ``flame`` [-]."""
        given = float(true_alpha) if self.oracle else float(self.soot_alpha)
        self._note(
            f"soot alpha {flame}",
            given,
            float(true_alpha),
            given - float(true_alpha),
            "literature value (Hottel & Broughton 1932, visible)"
            if given == HOTTEL_BROUGHTON_ALPHA
            else "the case's assumed value (knowledge.soot_alpha)",
        )
        return given

    # -- calibrator -----------------------------------------------------------------------------------
    def calibrator_setpoints_K(self, true_K: Any, *, calibrator: str = "calibrator") -> np.ndarray:
        """The set-points [K] the lab typed for a calibrator whose true temperatures are ``true_K`` [K]."""
        T = np.atleast_1d(np.asarray(true_K, float))
        name = f"setpoints {calibrator}"
        if self.oracle:
            self._note(name, T, T, np.zeros_like(T), "the rendered temperatures")
            return T.copy()
        half = self.setpoint_accuracy_pct / 100.0
        # the controller's calibration: it reads (1 + e) times the cavity's true Celsius temperature
        e = float(self._rng(name).uniform(-half, half))
        if self.setpoint_error_pct is not None:  # fixed: the set-point reads this far from the truth
            e = 0.01 * float(self.setpoint_error_pct)
        # repeatability: one draw per set-point, keyed by its temperature (order and company do not matter)
        noise = np.array([self._rng(f"{name} at {t:.3f} K").normal(0.0, self.setpoint_repeatability_K) for t in T])
        given = 273.15 + (T - 273.15) * (1.0 + e) + noise
        self._note(
            name,
            given,
            T,
            {"systematic_rel_degC": e, "max_abs_K": float(np.max(np.abs(given - T)))},
            f"controller accuracy ±{self.setpoint_accuracy_pct:g} % of the reading in °C (uniform, "
            f"systematic), repeatability σ {self.setpoint_repeatability_K:g} K",
        )
        return given

    def calibrator_emissivity_stated(
        self, true_emissivity: float, *, calibrator: str = "calibrator", kind: str = "cavity"
    ) -> float:
        """The calibrator's effective emissivity as the lab takes it [-]: a cavity's maker states
        :data:`STATED_CALIBRATOR_EMISSIVITY`; a flat plate's maker states its grey ε to σ ``emissivity_grey_sigma``."""
        name = f"emissivity {calibrator}"
        if kind not in ("cavity", "plate"):
            raise ValueError(f"calibrator kind must be 'cavity' or 'plate'; got {kind!r}")
        if kind == "cavity":  # recon's calibrations take a cavity as a blackbody, in the oracle run too
            given = STATED_CALIBRATOR_EMISSIVITY
            source = (
                "maker's statement, ε_eff = 1.0 (the light-field paper's); recon's calibrations take a cavity "
                "as a blackbody, so the oracle run has it too (it costs < 0.02 %)"
            )
            self.records[name] = {
                "given": given,
                "truth": _summary(float(true_emissivity)),
                "deviation": _summary(given - float(true_emissivity)),
                "source": source,
            }
            return given
        if self.oracle:
            given, source = float(true_emissivity), "the rendered calibrator"
        else:
            d = (
                float(self._rng(name).normal(0.0, self.emissivity_grey_sigma))
                if self.emissivity_grey_error is None
                else float(self.emissivity_grey_error)
            )
            given = float(np.clip(true_emissivity + d, 0.0, 1.0))
            source = f"maker's stated grey emissivity, σ {self.emissivity_grey_sigma:g} absolute"
        self._note(name, given, float(true_emissivity), given - float(true_emissivity), source)
        return given

    # -- plenoptic camera -----------------------------------------------------------------------------
    def plenoptic_datasheet(self, optics: Any, *, camera: str = "camera") -> dict[str, Any]:
        """The data sheet of a plenoptic camera whose true optics are ``optics`` (a
        :class:`~pyrosynth.sim.plenoptic.optics.PlenopticOptics`), as a record of
        :class:`pyrosynth.recon.plenoptic_calibration.PlenopticDatasheet` (SI; sizes in the module docstring)."""
        sig = PLENOPTIC_DATASHEET_SIGMA
        name = f"plenoptic data sheet {camera}"
        truth = {
            "mla_pitch": optics.p,
            "f_MLA": list(optics.f_MLA),
            "f_main": optics.f_main,
            "f_number": optics.f_main / optics.D,
        }
        if self.oracle:
            given = dict(truth)
        else:
            rng = self._rng(name)
            design = optics.p / (1.0 + rng.normal(0.0, sig["mla_pitch"]))  # the unit = design × (1 + δ)
            given = {
                "mla_pitch": round(design, 8),  # 0.01 µm
                "f_MLA": [round(f / (1.0 + rng.normal(0.0, sig["f_MLA"])), 6) for f in optics.f_MLA],
                "f_main": round(optics.f_main / (1.0 + rng.normal(0.0, sig["f_main"])), 4),
                "f_number": float(f"{optics.f_main / (optics.D * (1.0 + rng.normal(0.0, sig['aperture']))):.2g}"),
            }
        record = {
            "pixel_pitch": optics.pixel_pitch,
            "resolution": list(optics.resolution),
            **given,
            "mla_layout": optics.mla_layout,
            "mla_pitch_sigma_rel": sig["mla_pitch"],
        }
        deviation = {k: (np.asarray(given[k], float) / np.asarray(truth[k], float) - 1.0).tolist() for k in truth}
        self._note(
            name,
            given,
            truth,
            {"relative": deviation},
            "maker's data sheet: pitch design value to 0.01 um (unit within 0.02 %), microlens focal lengths "
            "2.5 %, main lens focal length 2 %, f-number as set (stop diameter 3 %)",
        )
        return record


def case_knowledge(case: Any) -> LabKnowledge:
    """The knowledge of one run of ``case``: its ``knowledge`` parameters, seeded by the case's ``seed``, exact on
    the case's oracle run."""
    knowledge = LabKnowledge.from_params(
        case.params.get("knowledge"), seed=int(case.params.get("seed", 0)), oracle=bool(case.exact_knowledge)
    )
    if case.exact_knowledge:  # the oracle run is exact whatever the case's knowledge table says
        knowledge.oracle = True
    return knowledge
