"""The ``thermal`` area emitter: L_λ = ε(λ, θ) · B_λ(T(x)) on a shape's surface."""

from __future__ import annotations

import json
from typing import Any

import drjit as dr
import mitsuba as mi
import numpy as np

from pyrosynth.scenes.checks import finite_array, temperature, wavelength
from pyrosynth.scenes.material_tables import material_from_dict
from pyrosynth.scenes.materials import Material
from pyrosynth.sim.mitsuba import drjit_physics as drp
from pyrosynth.sim.mitsuba.plugins.material_kernel import MaterialKernel

__all__ = ["make_thermal_emitter", "parse_material_prop", "parse_temperature_prop"]


def parse_material_prop(props: Any, plugin: str) -> Material:
    """The material of a plugin's ``material`` property (JSON text of the dictionary form)."""
    if "material" not in props.keys():
        raise ValueError(f"{plugin}: missing property 'material' (JSON material description)")
    text = props["material"]
    try:
        spec = json.loads(text)
    except (TypeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{plugin}: property 'material' must be JSON text; {exc}") from None
    return material_from_dict(spec, f"{plugin}.material")


def parse_temperature_prop(props: Any, plugin: str) -> tuple[float, np.ndarray | None]:
    """(uniform temperature [K], temperature map [K] of shape (rows, cols) or None)."""
    keys = props.keys()
    if "temperature_map" in keys:
        t = np.array(props["temperature_map"], dtype=np.float64)
        if t.ndim == 3 and t.shape[-1] == 1:
            t = t[..., 0]
        t = finite_array(t, f"{plugin}: temperature_map", "K", ndim=2, low=0.0)
        if min(t.shape) < 1:
            raise ValueError(f"{plugin}: temperature_map must have at least one row and column; got shape {t.shape}")
        return float(t.mean()), t
    T = float(props.get("temperature", 0.0)) if "temperature" in keys else 0.0
    return temperature(T, f"{plugin}: temperature", allow_zero=True), None


def make_thermal_emitter() -> type:
    """Define the ``thermal`` emitter class for the current Mitsuba variant."""

    class ThermalEmitter(mi.Emitter):
        """``thermal`` — thermal emission of an opaque surface, L_λ = ε(λ, θ) B_λ(T(u, v)).

        Emission is two-sided (a thin heated plate radiates from both faces) and
        Kirchhoff-consistent with the ``kirchhoff`` BSDF of the same material.

        Parameters
        ----------
        material : str          JSON text of the material (:func:`pyrosynth.scenes.material_tables.material_from_dict`).
        temperature : float     Uniform surface temperature [K], >= 0 (0: no emission). Default 0.
        temperature_map : TensorXf (rows, cols)
                                Temperature over the shape's (u, v) parameterisation [K]; bilinear,
                                clamped; row 0 is v = 0.  Overrides ``temperature``.
        wavelength_range_nm : str
                                "min max" of the wavelength interval used when this emitter samples
                                wavelengths itself (light tracing) [nm]. Default "360 1800".
        object_name : str       Name of the object it belongs to (records).  ``mi.load_dict`` merges
                                emitter dictionaries of equal content (ignoring ``id``), and an emitter
                                cannot serve two shapes: a distinct name keeps identical plates apart.

        Radiance is returned in Mitsuba's unit, W m⁻² sr⁻¹ nm⁻¹.
        """

        def __init__(self, props: mi.Properties) -> None:
            super().__init__(props)
            self.object_name = str(props["object_name"]) if "object_name" in props.keys() else ""
            self.material = parse_material_prop(props, "thermal emitter")
            self.kernel = MaterialKernel(self.material)
            self.temperature, tmap = parse_temperature_prop(props, "thermal emitter")
            self.temperature_map = tmap
            self._texture = None
            if tmap is not None:
                self._texture = mi.Texture2f(
                    mi.TensorXf(tmap.astype(np.float32)[..., None]),
                    filter_mode=dr.FilterMode.Linear,
                    wrap_mode=dr.WrapMode.Clamp,
                )
            rng = (
                str(props.get("wavelength_range_nm", "360 1800"))
                if "wavelength_range_nm" in props.keys()
                else "360 1800"
            )
            lo, hi = (wavelength(float(v), "thermal emitter: wavelength_range_nm", "nm") for v in rng.split())
            if not lo < hi:
                raise ValueError(
                    f"thermal emitter: wavelength_range_nm must be 'min max' with min < max nm; got {rng!r}"
                )
            self.wavelength_range_nm = (lo, hi)
            flags = mi.EmitterFlags.Surface
            if tmap is not None:
                flags |= mi.EmitterFlags.SpatiallyVarying
            self.m_flags = flags

        # -- used by the thermal integrator and by eval ----------------------------------
        def temperature_at(self, uv: Any) -> Any:
            """Surface temperature [K] at parameterisation coordinates ``uv``."""
            if self._texture is None:
                return mi.Float(self.temperature)
            return self._texture.eval(uv)[0]

        def radiance(self, wavelength: Any, cos_theta: Any, temperature: Any) -> Any:
            """ε(λ, θ) B_λ(T) [W m⁻² sr⁻¹ m⁻¹] at λ [m] (float or Float)."""
            eps = self.kernel.emissivity(wavelength, cos_theta)
            return eps * drp.planck_radiance(wavelength, temperature)

        def _eval_spectrum(self, si: Any, cos_theta: Any, active: Any) -> Any:
            T = self.temperature_at(si.uv)
            out = mi.Spectrum(0.0)
            for j in range(dr.size_v(mi.Spectrum)):
                lam = si.wavelengths[j] * 1e-9
                out[j] = self.radiance(lam, cos_theta, T) * 1e-9
            return dr.select(active, out, 0.0)

        # -- Mitsuba emitter interface -----------------------------------------------------
        def eval(self, si: Any, active: Any = True) -> Any:
            cos_theta = dr.abs(mi.Frame3f.cos_theta(si.wi))
            return self._eval_spectrum(si, cos_theta, active)

        def _surface_record(self, it: Any, ds: Any) -> tuple[Any, Any]:
            si = dr.zeros(mi.SurfaceInteraction3f)
            si.p, si.n, si.uv, si.time = ds.p, ds.n, ds.uv, ds.time
            si.wavelengths = it.wavelengths
            si.sh_frame = mi.Frame3f(ds.n)
            cos_theta = dr.abs(dr.dot(ds.n, -ds.d))
            return si, cos_theta

        def sample_direction(self, it: Any, sample: Any, active: Any = True) -> Any:
            ds = self.get_shape().sample_direction(it, sample, active)
            ds.emitter = mi.EmitterPtr(self)
            si, cos_theta = self._surface_record(it, ds)
            ok = active & (ds.pdf > 0)
            value = self._eval_spectrum(si, cos_theta, ok) / dr.select(ok, ds.pdf, 1.0)
            return ds, dr.select(ok, value, 0.0)

        def pdf_direction(self, it: Any, ds: Any, active: Any = True) -> Any:
            return self.get_shape().pdf_direction(it, ds, active)

        def eval_direction(self, it: Any, ds: Any, active: Any = True) -> Any:
            si, cos_theta = self._surface_record(it, ds)
            return self._eval_spectrum(si, cos_theta, active)

        def sample_position(self, time: Any, sample: Any, active: Any = True) -> Any:
            ps = self.get_shape().sample_position(time, sample, active)
            return ps, dr.select(ps.pdf > 0, dr.rcp(ps.pdf), 0.0)

        def pdf_position(self, ps: Any, active: Any = True) -> Any:
            return self.get_shape().pdf_position(ps, active)

        def sample_wavelengths(self, si: Any, sample: Any, active: Any = True) -> Any:
            lo, hi = self.wavelength_range_nm
            wav = mi.Spectrum(0.0)
            for j in range(dr.size_v(mi.Spectrum)):
                u = sample + j / dr.size_v(mi.Spectrum)
                wav[j] = lo + (hi - lo) * (u - dr.floor(u))
            si2 = mi.SurfaceInteraction3f(si)
            si2.wavelengths = wav
            return wav, self.eval(si2, active) * (hi - lo)

        def sample_ray(self, time: Any, sample1: Any, sample2: Any, sample3: Any, active: Any = True) -> Any:
            shape = self.get_shape()
            ps = shape.sample_position(time, sample2, active)
            back = sample3.x < 0.5
            s3 = mi.Point2f(dr.select(back, 2.0 * sample3.x, 2.0 * sample3.x - 1.0), sample3.y)
            local = mi.warp.square_to_cosine_hemisphere(s3)
            n = dr.select(back, -ps.n, ps.n)
            d = mi.Frame3f(n).to_world(local)
            si = dr.zeros(mi.SurfaceInteraction3f)
            si.p, si.n, si.uv, si.time = ps.p, ps.n, ps.uv, time
            si.sh_frame = mi.Frame3f(n)
            si.wi = local
            wav, weight = self.sample_wavelengths(si, sample1, active)
            ray = mi.Ray3f(ps.p, d, time, wav)
            # L cosθ / (pdf_pos · pdf_dir · pdf_side) = L · area · π · 2 (pdf_λ already in weight)
            return ray, weight * (2.0 * dr.pi) * dr.select(ps.pdf > 0, dr.rcp(ps.pdf), 0.0)

        def bbox(self) -> Any:
            return self.get_shape().bbox()

        def traverse(self, callback: Any) -> None:
            pass

        def parameters_changed(self, keys: Any = None) -> None:
            pass

        def to_string(self) -> str:
            return f"ThermalEmitter[material={self.material.to_dict()['type']}, temperature={self.temperature} K]"

    return ThermalEmitter
