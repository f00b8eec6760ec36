"""The ``kirchhoff`` BSDF: reflection of an opaque material that is the complement of its emission."""

from __future__ import annotations

from typing import Any

import drjit as dr
import mitsuba as mi

from pyrosynth.sim.mitsuba.plugins.material_kernel import MaterialKernel
from pyrosynth.sim.mitsuba.plugins.thermal_emitter import parse_material_prop

__all__ = ["make_kirchhoff_bsdf"]


def make_kirchhoff_bsdf() -> type:
    """Define the ``kirchhoff`` BSDF class for the current Mitsuba variant."""

    class KirchhoffBSDF(mi.BSDF):
        """``kirchhoff`` — opaque, two-sided reflection with ρ(λ, θ) = 1 − ε(λ, θ).

        Smooth Fresnel materials (``conductor``, ``dielectric``) reflect as a mirror with
        weight R(λ, θ) = 1 − ε; ``diffuse`` and ``tabulated`` materials reflect
        Lambertian-distributed light with albedo 1 − ε(λ, θ_view), θ_view being the
        angle of the direction the radiance leaves towards.  Paired with a ``thermal``
        emitter of the same material, an isothermal enclosure of any such walls shows
        exactly B(T).

        Parameters
        ----------
        material : str  JSON text of the material (:func:`pyrosynth.scenes.material_tables.material_from_dict`).
        """

        def __init__(self, props: mi.Properties) -> None:
            super().__init__(props)
            self.material = parse_material_prop(props, "kirchhoff BSDF")
            self.kernel = MaterialKernel(self.material)
            if self.kernel.specular:
                flags = mi.BSDFFlags.DeltaReflection | mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide
            else:
                flags = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide
            self.m_components = [flags]
            self.m_flags = flags

        def _albedo(self, si: Any, cos_view: Any) -> Any:
            out = mi.Spectrum(0.0)
            for j in range(dr.size_v(mi.Spectrum)):
                out[j] = 1.0 - self.kernel.emissivity(si.wavelengths[j] * 1e-9, cos_view)
            return out

        def sample(self, ctx: Any, si: Any, sample1: Any, sample2: Any, active: Any = True) -> Any:
            cos_i = mi.Frame3f.cos_theta(si.wi)
            side = dr.select(cos_i < 0, -1.0, 1.0)
            bs = dr.zeros(mi.BSDFSample3f)
            weight = self._albedo(si, dr.abs(cos_i))
            if self.kernel.specular:
                bs.wo = mi.Vector3f(-si.wi.x, -si.wi.y, si.wi.z)
                bs.pdf = 1.0
                bs.sampled_type = mi.UInt32(+mi.BSDFFlags.DeltaReflection)
            else:
                local = mi.warp.square_to_cosine_hemisphere(sample2)
                bs.wo = mi.Vector3f(local.x, local.y, local.z * side)
                bs.pdf = mi.warp.square_to_cosine_hemisphere_pdf(local)
                bs.sampled_type = mi.UInt32(+mi.BSDFFlags.DiffuseReflection)
            bs.eta = 1.0
            bs.sampled_component = 0
            ok = active & (dr.abs(cos_i) > 0) & (bs.pdf > 0)
            return bs, dr.select(ok, weight, 0.0)

        def eval(self, ctx: Any, si: Any, wo: Any, active: Any = True) -> Any:
            if self.kernel.specular:
                return mi.Spectrum(0.0)
            cos_i = mi.Frame3f.cos_theta(si.wi)
            cos_o = mi.Frame3f.cos_theta(wo)
            same = cos_i * cos_o > 0
            value = self._albedo(si, dr.abs(cos_i)) * (dr.abs(cos_o) * dr.inv_pi)
            return dr.select(active & same, value, 0.0)

        def pdf(self, ctx: Any, si: Any, wo: Any, active: Any = True) -> Any:
            if self.kernel.specular:
                return mi.Float(0.0)
            cos_i = mi.Frame3f.cos_theta(si.wi)
            cos_o = mi.Frame3f.cos_theta(wo)
            return dr.select(active & (cos_i * cos_o > 0), dr.abs(cos_o) * dr.inv_pi, 0.0)

        def eval_pdf(self, ctx: Any, si: Any, wo: Any, active: Any = True) -> Any:
            return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

        def traverse(self, callback: Any) -> None:
            pass

        def parameters_changed(self, keys: Any = None) -> None:
            pass

        def to_string(self) -> str:
            return f"KirchhoffBSDF[material={self.material.to_dict()['type']}]"

    return KirchhoffBSDF
