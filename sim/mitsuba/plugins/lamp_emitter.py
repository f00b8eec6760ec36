"""The ``lamp`` emitter: an isotropic point lamp or a distant (directional) source with a spectral shape."""

from __future__ import annotations

import json
import math
from typing import Any

import drjit as dr
import mitsuba as mi
import numpy as np

from pyrosynth.scenes.checks import choice, positive
from pyrosynth.scenes.lights import spectrum_from_dict
from pyrosynth.sim.mitsuba import drjit_physics as drp
from pyrosynth.sim.physics.light_spectra import spectral_density

__all__ = ["make_lamp_emitter", "parse_spectrum_prop"]


def parse_spectrum_prop(props: Any, plugin: str) -> Any:
    """The spectrum of a plugin's ``spectrum`` property (JSON text of :func:`pyrosynth.scenes.lights.spectrum_from_dict`'s form)."""
    if "spectrum" not in props.keys():
        raise ValueError(f"{plugin}: missing property 'spectrum' (JSON spectrum description)")
    try:
        spec = json.loads(props["spectrum"])
    except (TypeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{plugin}: property 'spectrum' must be JSON text; {exc}") from None
    return spectrum_from_dict(spec, f"{plugin}.spectrum")


class LightInterface:
    """What the ``thermal_transfer`` integrator asks of a light, besides ``illumination`` (copied into
    the emitter classes: nanobind types accept a single base class)."""

    spectrum: Any

    @property
    def narrowband(self) -> bool:
        """True for a line spectrum, which gets its own quadrature nodes (:mod:`pyrosynth.sim.physics.light_spectra`)."""
        return bool(self.spectrum.narrowband)

    def spectral_factor(self, wavelength: Any) -> Any:
        """s(λ) [m⁻¹] at λ [m]: a Python float for a float node, a Float for Dr.Jit wavelengths."""
        if isinstance(wavelength, float):
            return float(spectral_density(self.spectrum, wavelength))
        return drp.spectral_density(self.spectrum, wavelength)

    def _spectral_value(self, wavelengths: Any, E: Any) -> Any:
        out = mi.Spectrum(0.0)
        for j in range(dr.size_v(mi.Spectrum)):
            out[j] = E * self.spectral_factor(wavelengths[j] * 1e-9) * 1e-9  # Mitsuba: per nm
        return out

    # -- Mitsuba's emitter interface for a delta light (no area, no light tracing) -----------
    # ``illumination(p, active) -> (wi, dist, E)`` and ``_source_point(it, wi, dist) -> (p, dist)``
    # come from the class.
    def sample_direction(self, it: Any, sample: Any, active: Any = True) -> Any:
        wi, dist, E = self.illumination(it.p, active)
        ds = dr.zeros(mi.DirectionSample3f)
        ds.p, ds.dist = self._source_point(it, wi, dist)
        ds.d = wi
        ds.n = -wi
        ds.pdf = 1.0
        ds.delta = True
        ds.time = it.time
        ds.emitter = mi.EmitterPtr(self)
        return ds, dr.select(active, self._spectral_value(it.wavelengths, E), 0.0)

    def pdf_direction(self, it: Any, ds: Any, active: Any = True) -> Any:
        return mi.Float(0.0)

    def eval_direction(self, it: Any, ds: Any, active: Any = True) -> Any:
        return mi.Spectrum(0.0)

    def eval(self, si: Any, active: Any = True) -> Any:
        return mi.Spectrum(0.0)

    def sample_position(self, time: Any, sample: Any, active: Any = True) -> Any:
        return dr.zeros(mi.PositionSample3f), mi.Spectrum(0.0)

    def pdf_position(self, ps: Any, active: Any = True) -> Any:
        return mi.Float(0.0)

    def sample_wavelengths(self, si: Any, sample: Any, active: Any = True) -> Any:
        return mi.Spectrum(0.0), mi.Spectrum(0.0)

    def sample_ray(self, time: Any, sample1: Any, sample2: Any, sample3: Any, active: Any = True) -> Any:
        # light tracing from lamps is not supported (the thermal integrator traces from the camera)
        return dr.zeros(mi.Ray3f), mi.Spectrum(0.0)

    def traverse(self, callback: Any) -> None:
        pass

    def parameters_changed(self, keys: Any = None) -> None:
        pass

    @classmethod
    def copy_into(cls, namespace: dict) -> None:
        """Put the interface into a class body (``LightInterface.copy_into(locals())``)."""
        for name in (
            "narrowband",
            "spectral_factor",
            "_spectral_value",
            "sample_direction",
            "pdf_direction",
            "eval_direction",
            "eval",
            "sample_position",
            "pdf_position",
            "sample_wavelengths",
            "sample_ray",
            "traverse",
            "parameters_changed",
        ):
            namespace[name] = cls.__dict__[name]


def make_lamp_emitter() -> type:
    """Define the ``lamp`` emitter class for the current Mitsuba variant."""

    class LampEmitter(mi.Emitter):
        """``lamp`` — analytic lamp for the ``thermal_transfer`` integrator (nested in its properties).

        ``point``: an isotropic point source; the irradiance on a surface facing it at distance d is
        E = Φ/(4π d²).  ``directional``: a distant source giving irradiance E on a plane normal to
        the beam everywhere.  Spectral quantities are these times the normalised shape s(λ).
        The integrator lights diffuse surfaces with shadow rays (next-event estimation); the
        Mitsuba emitter interface is implemented too (``sample_direction``), so the same lamp in
        a scene also works with Mitsuba's own integrators.

        Parameters
        ----------
        kind : str            ``point`` or ``directional``.
        position : point      Lamp position [m] (``point``).
        direction : vector    Direction the light travels [-] (``directional``).
        power : float         ``point``: radiant flux Φ [W]; ``directional``: irradiance E [W m⁻²]; > 0.
        spectrum : str        JSON spectrum (:func:`pyrosynth.scenes.lights.spectrum_from_dict`).
        """

        # nanobind classes take one base: the light interface is copied in
        LightInterface.copy_into(locals())

        def __init__(self, props: mi.Properties) -> None:
            super().__init__(props)
            keys = props.keys()
            self.kind = props.get("kind", "point") if "kind" in keys else "point"
            choice(self.kind, "lamp: kind", ("point", "directional"))
            self.spectrum = parse_spectrum_prop(props, "lamp")
            self.power = float(props.get("power", 0.0)) if "power" in keys else 0.0
            positive(self.power, "lamp: power", "W (point) or W m^-2 (directional)")
            if self.kind == "point":
                if "position" not in keys:
                    raise ValueError("lamp: a point lamp needs 'position' [m]")
                self.position = tuple(float(x) for x in props["position"])
                self.m_flags = mi.EmitterFlags.DeltaPosition
            else:
                if "direction" not in keys:
                    raise ValueError("lamp: a directional lamp needs 'direction'")
                d = np.array(list(props["direction"]), dtype=float)
                if not np.linalg.norm(d) > 0:
                    raise ValueError("lamp: direction must be a non-zero vector")
                self.direction = tuple(float(x) for x in d / np.linalg.norm(d))
                self.m_flags = mi.EmitterFlags.DeltaDirection | mi.EmitterFlags.Infinite
            # opaque parameters (made here, outside any kernel): one compiled kernel serves every lamp
            v = self.position if self.kind == "point" else tuple(-x for x in self.direction)
            self._jit = (mi.Vector3f(*(dr.opaque(mi.Float, x) for x in v)), dr.opaque(mi.Float, self.power))

        # -- used by the thermal integrator ---------------------------------------------------
        def illumination(self, p: Any, active: Any) -> tuple[Any, Any, Any]:
            """(unit direction to the light, distance [m] (largest float for a distant source), irradiance on a
            surface normal to that direction, all wavelengths [W m⁻²]) at points ``p``."""
            v, power = self._jit
            if self.kind == "point":
                d = mi.Point3f(v) - p
                dist2 = dr.squared_norm(d)
                dist = dr.sqrt(dist2)
                E = power * (1.0 / (4.0 * math.pi)) * dr.rcp(dr.maximum(dist2, 1e-30))
                return d * dr.rcp(dr.maximum(dist, 1e-30)), dist, dr.select(active, E, 0.0)
            return mi.Vector3f(v), mi.Float(dr.largest(mi.Float)), dr.select(active, power, 0.0)

        # -- Mitsuba emitter interface (the rest is LightInterface's) ---------------------------
        def _source_point(self, it: Any, wi: Any, dist: Any) -> tuple[Any, Any]:
            far = 1e6  # stand-in distance of a distant source (its shadow ray needs an end point) [m]
            d = dist if self.kind == "point" else mi.Float(far)
            return it.p + wi * d, d

        def bbox(self) -> Any:
            if self.kind == "point":
                p = mi.ScalarPoint3f(*self.position)
                return mi.ScalarBoundingBox3f(p, p)
            return mi.ScalarBoundingBox3f()

        def to_string(self) -> str:
            return f"Lamp[kind={self.kind}, power={self.power}, spectrum={self.spectrum.to_dict()}]"

    return LampEmitter
