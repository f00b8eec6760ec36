"""Reconstruction methods and calibration models, chosen by name.

Two registries with one shape: :data:`METHODS` (per-pixel temperature methods, called
``method(inputs, **options)``) and :data:`CALIBRATION_MODELS` (blackbody calibration
fits, called ``fit(series, channel, **options)``).  Each entry carries metadata the
harness reads instead of special-casing methods: what calibration capability and how
many channels a method needs, whether it needs an emissivity table or an observation
angle, its options and defaults, and the paper equation it implements.

A later issue adds a method by adding an entry here (or, without editing this file,
``METHODS.with_entry(MethodInfo(...))`` gives a new registry the harness can be handed);
the harness itself never changes.  Nothing is registered at import time: the registries
are constants.

Registries in use.  Every look-up by name (:func:`run_method`, :func:`fit_calibration`, the
stereo and plenoptic pipelines' steps) goes through :func:`active`: inside a
``with using_registries(extended, ...):`` block a registry of the same kind
(:attr:`Registry.what`) replaces the built-in one, so a method from outside the package
runs wherever the built-in ones do (:mod:`pyrosynth.validation.plugins` builds such
registries from entry points, ``--plugin`` modules and ``run_suite(methods=...)``).
The choice lives in a :class:`contextvars.ContextVar`: it ends with the block and does
not leak into other threads.

>>> from pyrosynth.recon.registry import available_methods, run_method
>>> available_methods()
('ratio_Wien', 'ratio_band', 'radiance_temperature', 'true_Wien', 'true_band')
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from pyrosynth.recon import methods as _m
from pyrosynth.recon._checks import ReadOnlyMapping
from pyrosynth.recon.camera_data import NominalCamera, NominalChannel
from pyrosynth.recon.lab_data import BlackbodySeries
from pyrosynth.recon.nir_calibration import fit_ew2, fit_ew3, fit_polynomial, fit_power
from pyrosynth.recon.radiometric_calibration import fit_band_response, fit_cubic_greylevel

__all__ = [
    "MethodInfo",
    "CalibrationModelInfo",
    "Registry",
    "active",
    "using_registries",
    "METHODS",
    "CALIBRATION_MODELS",
    "available_methods",
    "get_method",
    "run_method",
    "available_calibration_models",
    "calibration_model",
    "fit_calibration",
    "calibrate_camera",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class MethodInfo:
    """A registered temperature method.

    Parameters
    ----------
    name : str             Registry name (``method="ratio_Wien"``).
    function : callable    ``function(inputs: MethodInputs, **options) -> TemperatureResult``.
    summary : str          One line on what it does.
    reference : str        Paper and equations it implements.
    channels : int         Number of channels it reads [-].
    calibration : str      Capability each channel's calibration model must provide:
                           ``"temperature"``, ``"spectral_radiance"`` or ``"band_radiance"``.
    needs_emissivity : bool  Needs ``inputs.emissivity`` (a known ε(λ, θ) table).
    needs_angle : bool       Needs ``inputs.observation_angle`` [rad].
    options : mapping        Option names and their defaults.
    """

    name: str
    function: Callable[..., Any]
    summary: str
    reference: str
    channels: int
    calibration: str
    needs_emissivity: bool = False
    needs_angle: bool = False
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "options", ReadOnlyMapping(dict(self.options)))


@dataclass(frozen=True, slots=True, kw_only=True)
class CalibrationModelInfo:
    """A registered blackbody-calibration model.

    Parameters
    ----------
    name : str             Registry name (``model="ew3"``).
    fit : callable         ``fit(series: BlackbodySeries, channel: NominalChannel, **options) -> model``.
    summary : str          One line on what it is.
    reference : str        Paper and equations.
    provides : tuple of str  Capabilities of the fitted model (``temperature``, ``spectral_radiance``, ``band_radiance``).
    single_integration_time : bool  The series must have one integration time.
    options : mapping      Option names and their defaults.
    coefficients : callable or None  ``coefficients(**options) -> int``: how many coefficients the fit determines
                           per channel with those options (all of them given); None: not stated.
    """

    name: str
    fit: Callable[..., Any]
    summary: str
    reference: str
    provides: tuple[str, ...]
    single_integration_time: bool = False
    options: Mapping[str, Any] = field(default_factory=dict)
    coefficients: Callable[..., int] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "options", ReadOnlyMapping(dict(self.options)))

    def coefficient_count(self, **options: Any) -> int | None:
        """Coefficients the fit determines per channel with ``options`` (the defaults for those not given) [-]:
        a series of no more set-points leaves its fit no residual to show (None: not stated)."""
        unknown = sorted(set(options) - set(self.options))
        if unknown:
            raise ValueError(
                f"calibration model {self.name!r} has no option(s) {unknown}; its options: {sorted(self.options)}"
            )
        return None if self.coefficients is None else int(self.coefficients(**{**self.options, **options}))


@dataclass(frozen=True, slots=True)
class Registry:
    """An immutable name → entry table (entries are :class:`MethodInfo` or :class:`CalibrationModelInfo`)."""

    what: str
    entries: Mapping[str, Any]

    def __post_init__(self) -> None:
        object.__setattr__(self, "entries", ReadOnlyMapping(dict(self.entries)))
        for key, info in self.entries.items():
            if key != info.name:
                raise ValueError(f"{self.what} registry key {key!r} differs from the entry's name {info.name!r}")

    def names(self) -> tuple[str, ...]:
        """Registered names, in registration order."""
        return tuple(self.entries)

    def __contains__(self, name: object) -> bool:
        return name in self.entries

    def __iter__(self) -> Iterator[str]:
        """Registered names, in registration order."""
        return iter(self.entries)

    def __len__(self) -> int:
        return len(self.entries)

    def __getitem__(self, name: str) -> Any:
        if not isinstance(name, str):
            raise TypeError(f"{self.what} name must be a string; got {type(name).__name__}")
        try:
            return self.entries[name]
        except KeyError:
            raise ValueError(f"unknown {self.what} {name!r}; available: {', '.join(self.entries)}") from None

    def with_entry(self, info: Any) -> Registry:
        """A new registry with ``info`` added (ValueError if the name is taken)."""
        if info.name in self.entries:
            raise ValueError(f"{self.what} {info.name!r} is already registered")
        return Registry(self.what, {**self.entries, info.name: info})

    def check_options(self, name: str, options: Mapping[str, Any]) -> None:
        """ValueError if ``options`` names an option the entry does not take."""
        allowed = self[name].options
        unknown = sorted(set(options) - set(allowed))
        if unknown:
            raise ValueError(f"{self.what} {name!r} has no option(s) {unknown}; its options are {sorted(allowed)}")


#: Kind (``Registry.what``) -> the registry that replaces the built-in one of that kind, in this context.
_IN_USE: ContextVar[Mapping[str, Registry]] = ContextVar("pyrosynth_registries_in_use", default=MappingProxyType({}))


def active(registry: Registry) -> Registry:
    """The registry in use for ``registry``'s kind: the one :func:`using_registries` put in place, else ``registry``."""
    if not isinstance(registry, Registry):
        raise TypeError(f"registry must be a pyrosynth.recon.registry.Registry; got {type(registry).__name__}")
    return _IN_USE.get().get(registry.what, registry)


@contextmanager
def using_registries(*registries: Registry) -> Iterator[None]:
    """Within the block, look-ups of each registry's kind (``Registry.what``) use that registry.

    Blocks nest; a later registry of the same kind wins; leaving the block restores what was in use.
    """
    for r in registries:
        if not isinstance(r, Registry):
            raise TypeError(f"using_registries takes Registry objects; got {type(r).__name__}")
    token = _IN_USE.set(MappingProxyType({**_IN_USE.get(), **{r.what: r for r in registries}}))
    try:
        yield
    finally:
        _IN_USE.reset(token)


_SIGNAL = {"min_signal_fraction": _m.DEFAULT_MIN_SIGNAL_FRACTION}

#: The temperature methods.
METHODS = Registry(
    "method",
    {
        "ratio_Wien": MethodInfo(
            name="ratio_Wien",
            function=_m.ratio_Wien,
            summary="two-colour temperature, Wien form with effective wavelengths; grey or known exponent α",
            reference="light-field paper eqs. 16, 17, 19",
            channels=2,
            calibration="spectral_radiance",
            options={"channels": ("R", "G"), "alpha": 0.0, "wavelengths": None, **_SIGNAL},
        ),
        "ratio_band": MethodInfo(
            name="ratio_band",
            function=_m.ratio_band,
            summary="two-colour temperature from the exact band-radiance ratio of the nominal responses",
            reference="light-field paper eq. 14-15 (band integrals), inverted exactly",
            channels=2,
            calibration="band_radiance",
            options={"channels": ("R", "G"), "alpha": 0.0, **_SIGNAL},
        ),
        "radiance_temperature": MethodInfo(
            name="radiance_temperature",
            function=_m.radiance_temperature,
            summary="radiance (brightness) temperature from a calibrated channel, dark subtracted",
            reference="stereo-NIR paper section 3 (eqs. 9-14)",
            channels=1,
            calibration="temperature",
            options={"channel": None, **_SIGNAL},
        ),
        "true_Wien": MethodInfo(
            name="true_Wien",
            function=_m.true_Wien,
            summary="true temperature from T_R and a known ε(λ, θ) at the effective wavelength",
            reference="stereo-NIR paper eq. 3 (= eq. 8 with its '+ ln' read as '× ln')",
            channels=1,
            calibration="temperature",
            needs_emissivity=True,
            needs_angle=True,
            options={"channel": None, "wavelength": None, **_SIGNAL},
        ),
        "true_band": MethodInfo(
            name="true_band",
            function=_m.true_band,
            summary="true temperature solving ∫ε(λ,θ) B(λ,T) S dλ = L_meas over the nominal band",
            reference="stereo-NIR paper eq. 1 over the band, inverted with pyrosynth.sim.physics.radiometry.BandInverter",
            channels=1,
            calibration="temperature",
            needs_emissivity=True,
            needs_angle=True,
            options={"channel": None, **_SIGNAL},
        ),
    },
)

#: The blackbody calibration models.
CALIBRATION_MODELS = Registry(
    "calibration model",
    {
        "cubic_greylevel": CalibrationModelInfo(
            name="cubic_greylevel",
            fit=fit_cubic_greylevel,
            summary="I = c0 + c1 G + c2 G² + c3 G³, I = Planck at the channel wavelength",
            reference="light-field paper eq. 18",
            provides=("temperature", "spectral_radiance"),
            single_integration_time=True,
            options={"full_scale_dn": 1.0, "wavelength": None},
            coefficients=lambda **_: 4,
        ),
        "band_response": CalibrationModelInfo(
            name="band_response",
            fit=fit_band_response,
            summary="DN = k t ∫ S B dλ + offset on the nominal band response",
            reference="light-field paper eqs. 12-14 (H = A ∫ L Y dλ)",
            provides=("temperature", "spectral_radiance", "band_radiance"),
            options={"fit_offset": True, "fit_shift_nm": None},
            coefficients=lambda fit_offset, fit_shift_nm: 1 + int(bool(fit_offset)) + int(fit_shift_nm is not None),
        ),
        "polynomial": CalibrationModelInfo(
            name="polynomial",
            fit=fit_polynomial,
            summary="T = Σ a_j I^j + Σ b_k t^k",
            reference="stereo-NIR paper eq. 13",
            provides=("temperature",),
            options={"n": 4, "m": 4},
            coefficients=lambda n, m: n + 1 + m,
        ),
        "power": CalibrationModelInfo(
            name="power",
            fit=fit_power,
            summary="T = a I^b t^c",
            reference="stereo-NIR paper eq. 14",
            provides=("temperature",),
            coefficients=lambda **_: 3,
        ),
        "ew2": CalibrationModelInfo(
            name="ew2",
            fit=fit_ew2,
            summary="ln(I/t) = ln D − c2 a0/T − c2 a1/T²",
            reference="stereo-NIR paper eqs. 9-11, degree 2",
            provides=("temperature",),
            coefficients=lambda **_: 3,
        ),
        "ew3": CalibrationModelInfo(
            name="ew3",
            fit=fit_ew3,
            summary="ln(I/t) = ln D − c2 a0/T − c2 a1/T² − c2 a2/T³",
            reference="stereo-NIR paper eqs. 9-11, degree 3",
            provides=("temperature",),
            coefficients=lambda **_: 4,
        ),
    },
)


def available_methods(registry: Registry | None = None) -> tuple[str, ...]:
    """Names of the temperature methods (``registry``, default: the one in use, :func:`active`)."""
    return (active(METHODS) if registry is None else registry).names()


def get_method(name: str, registry: Registry | None = None) -> MethodInfo:
    """The :class:`MethodInfo` registered as ``name`` (ValueError listing the available ones)."""
    return (active(METHODS) if registry is None else registry)[name]


def run_method(name: str, inputs: _m.MethodInputs, *, registry: Registry | None = None, **options: Any):
    """Run method ``name`` on ``inputs`` with ``options``; returns a :class:`pyrosynth.recon.methods.TemperatureResult`.

    ``registry`` defaults to the methods in use (:func:`active`).  Raises ValueError for an
    unknown name or option, and when the inputs lack what the method's metadata says it
    needs (emissivity table, observation angle).
    """
    registry = active(METHODS) if registry is None else registry
    info = registry[name]
    registry.check_options(name, options)
    if not isinstance(inputs, _m.MethodInputs):
        raise TypeError(f"inputs must be a pyrosynth.recon.methods.MethodInputs; got {type(inputs).__name__}")
    if info.needs_emissivity and inputs.emissivity is None:
        raise ValueError(f"method {name!r} needs a known emissivity table (inputs.emissivity is None)")
    if info.needs_angle and inputs.observation_angle is None:
        raise ValueError(f"method {name!r} needs the observation angle (inputs.observation_angle is None)")
    return info.function(inputs, **options)


def calibration_model(name: str, registry: Registry | None = None) -> CalibrationModelInfo:
    """The :class:`CalibrationModelInfo` registered as ``name`` (ValueError listing the available ones)."""
    return (active(CALIBRATION_MODELS) if registry is None else registry)[name]


def available_calibration_models(registry: Registry | None = None) -> tuple[str, ...]:
    """Names of the calibration models (``registry``, default: the one in use, :func:`active`)."""
    return (active(CALIBRATION_MODELS) if registry is None else registry).names()


def fit_calibration(
    model: str,
    series: BlackbodySeries,
    channel: NominalChannel,
    *,
    registry: Registry | None = None,
    **options: Any,
):
    """Fit calibration model ``model`` to ``series`` for ``channel`` (ValueError for unknown names/options;
    ``registry`` defaults to the models in use, :func:`active`)."""
    registry = active(CALIBRATION_MODELS) if registry is None else registry
    info = registry[model]
    registry.check_options(model, options)
    if not isinstance(series, BlackbodySeries):
        raise TypeError(f"series must be a pyrosynth.recon.lab_data.BlackbodySeries; got {type(series).__name__}")
    if not isinstance(channel, NominalChannel):
        raise TypeError(f"channel must be a pyrosynth.recon.camera_data.NominalChannel; got {type(channel).__name__}")
    return info.fit(series, channel, **options)


def calibrate_camera(
    model: str,
    series: BlackbodySeries,
    camera: NominalCamera,
    *,
    channels: tuple[str, ...] | None = None,
    registry: Registry | None = None,
    **options: Any,
) -> dict[str, Any]:
    """Fit ``model`` for each channel (default: every camera channel present in the series).

    Returns a dict channel name → fitted model, ready for :class:`pyrosynth.recon.methods.MethodInputs`.
    """
    names = tuple(c for c in camera.names if c in series.signals) if channels is None else tuple(channels)
    if not names:
        raise ValueError(
            f"series has channels {list(series.channels)}, none of camera {camera.name!r}'s {list(camera.names)}"
        )
    return {c: fit_calibration(model, series, camera[c], registry=registry, **options) for c in names}
