"""The ``thermal_transfer`` integrator: surfaces, emissive volumes and lamps, band radiance by quadrature."""

from __future__ import annotations

import json
from typing import Any

import drjit as dr
import mitsuba as mi
import numpy as np

from pyrosynth.scenes.checks import number, temperature
from pyrosynth.scenes.materials import DiffuseMaterial
from pyrosynth.sim.mitsuba import drjit_physics as drp
from pyrosynth.sim.mitsuba.plugins.emissive_grid import front_transmittances
from pyrosynth.sim.mitsuba.plugins.material_kernel import MaterialKernel
from pyrosynth.sim.physics.light_spectra import line_quadrature

__all__ = ["make_thermal_integrator"]


def make_thermal_integrator(emitter_cls: type, bsdf_cls: type, grid_cls: type, light_classes: tuple = ()) -> type:
    """Define the ``thermal_transfer`` integrator class for the current Mitsuba variant.

    ``light_classes`` are the analytic light plugins (``lamp``, ``pattern_projector``) it accepts
    nested in its properties.
    """

    class ThermalIntegrator(mi.SamplingIntegrator):
        """``thermal_transfer`` — thermal radiative transfer through emitting–absorbing volumes and opaque surfaces.

        Along each path segment it integrates every ``emissive_grid`` volume (nested in
        this integrator's properties) deterministically, then adds the emission
        ε(λ, θ) B_λ(T) of the surface hit and continues by reflection with weight
        1 − ε (Kirchhoff), mirror-like for Fresnel materials and cosine-distributed
        otherwise.  Every shape needs a ``thermal`` emitter or a ``kirchhoff`` BSDF;
        a shape with only the BSDF is at 0 K.  Rays that escape see a blackbody
        background at ``background_temperature``.

        Lights (``lamp``, ``pattern_projector`` nested in the properties, like the volumes) are
        delta sources: at every diffuse (non-Fresnel) surface hit each light adds
        ρ(λ, θ_view)/π · E_λ cos θ_i · V · τ_λ, with ρ = 1 − ε the albedo the ``kirchhoff`` BSDF
        uses, E_λ the light's spectral irradiance, V a shadow ray's visibility and τ_λ the
        transmittance of the volumes along it (next-event estimation; no noise from the
        lights).  Mirror-like surfaces cannot reflect a delta light towards the camera.  In band
        mode a line-spectrum light (an LED) is integrated with its own quadrature nodes
        (:func:`pyrosynth.sim.physics.light_spectra.line_quadrature`), traced alongside the band nodes but
        counting only that light, while the band nodes count everything else.

        Two ways to use it:

        * ``mi.render`` — Mitsuba samples wavelengths (e.g. through a ``specfilm``); the
          result is L_λ in W m⁻² sr⁻¹ nm⁻¹ per sampled wavelength (Monte Carlo in λ).
        * :func:`pyrosynth.sim.mitsuba.render.render_bands` — radiance at the fixed nodes of a
          :class:`pyrosynth.sim.physics.spectral.SpectralQuadrature`, contracted to band radiance
          [W m⁻² sr⁻¹] with no spectral noise.

        Parameters
        ----------
        max_depth : int               Longest path in surface interactions; 1 = emission seen directly,
                                      no reflections; -1 = unbounded (Russian roulette ends paths). Default -1.
        rr_depth : int                Surface interaction from which Russian roulette starts. Default 5.
        background_temperature : float
                                      Blackbody temperature of the surroundings seen by escaping rays [K];
                                      0 = black. Default 0.
        (any name) : emissive_grid    Volumes; they must not overlap.
        (any name) : lamp, pattern_projector
                                      Lights.
        """

        def __init__(self, props: mi.Properties) -> None:
            super().__init__(props)
            keys = props.keys()
            self.max_depth = int(props.get("max_depth", -1)) if "max_depth" in keys else -1
            self.rr_depth = int(props.get("rr_depth", 5)) if "rr_depth" in keys else 5
            self.background_temperature = (
                float(props.get("background_temperature", 0.0)) if "background_temperature" in keys else 0.0
            )
            if self.max_depth != -1:
                number(
                    self.max_depth,
                    "thermal integrator: max_depth",
                    "interactions (or -1 for unbounded)",
                    integer=True,
                    low=1,
                )
            number(self.rr_depth, "thermal integrator: rr_depth", "interactions", integer=True, low=1)
            temperature(self.background_temperature, "thermal integrator: background_temperature", allow_zero=True)
            self.volumes = []
            self.lights = []
            for k in keys:
                v = props[k]
                if isinstance(v, mi.Object) and isinstance(v, grid_cls):
                    self.volumes.append(v)
                elif light_classes and isinstance(v, mi.Object) and isinstance(v, tuple(light_classes)):
                    self.lights.append(v)
            self._scene_key = None
            self._plans: dict[int, tuple] = {}

        # -- scene tables ----------------------------------------------------------------
        def _prepare(self, scene: Any) -> None:
            key = id(scene)
            if self._scene_key == key:
                return
            slot_of_rid: dict[int, int] = {}
            groups: dict[str, int] = {}
            self._group_kernels = []
            # slot 0 stands for "no shape": never read where a ray hit something
            group_of_slot, spec_of_slot, T_of_slot = [0], [False], [0.0]
            self._textured = []
            for shape in scene.shapes():
                em, bsdf = shape.emitter(), shape.bsdf()
                src = em if isinstance(em, emitter_cls) else bsdf if isinstance(bsdf, bsdf_cls) else None
                if src is None:
                    raise ValueError(
                        f"shape {shape.id()!r}: the thermal integrator needs a 'thermal' emitter "
                        "or a 'kirchhoff' BSDF on every shape"
                    )
                mkey = json.dumps(src.material.to_dict(), sort_keys=True)
                if mkey not in groups:
                    groups[mkey] = len(self._group_kernels)
                    self._group_kernels.append(src.kernel)
                slot = len(group_of_slot)
                rid = int(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(shape))[0])
                slot_of_rid[rid] = slot
                group_of_slot.append(groups[mkey])
                spec_of_slot.append(bool(src.kernel.specular))
                emitting = isinstance(em, emitter_cls)
                T_of_slot.append(em.temperature if emitting else 0.0)
                if emitting and em._texture is not None:
                    self._textured.append((slot, em))
            table = np.zeros(max(slot_of_rid, default=0) + 1, np.uint32)
            for rid, slot in slot_of_rid.items():
                table[rid] = slot
            if not self._group_kernels:
                self._group_kernels.append(MaterialKernel(DiffuseMaterial(emissivity=1.0, name="none")))
            self._slot_table = mi.UInt32(table)
            self._group_of_slot = mi.UInt32(np.array(group_of_slot, np.uint32))
            self._spec_of_slot = mi.Bool(np.array(spec_of_slot, bool))
            self._T_of_slot = mi.Float(np.array(T_of_slot, np.float32))
            self._scene_key = key

        def temperature_range(self, scene: Any) -> tuple[float, float]:
            """Smallest and largest non-zero temperature of any emitter or volume in ``scene`` [K]."""
            temps = []
            for shape in scene.shapes():
                em = shape.emitter()
                if isinstance(em, emitter_cls):
                    if em.temperature_map is not None:
                        nz = em.temperature_map[em.temperature_map > 0]
                        temps += [float(nz.min()), float(nz.max())] if nz.size else []
                    elif em.temperature > 0:
                        temps.append(em.temperature)
            for v in self.volumes:
                lo, hi = v.temperature_range
                temps += [t for t in (lo, hi) if t > 0]
            if self.background_temperature > 0:
                temps.append(self.background_temperature)
            return (min(temps), max(temps)) if temps else (0.0, 0.0)

        # -- transfer --------------------------------------------------------------------
        def _volumes(self, ray: Any, t_hit: Any, lams: list, active: Any, sampler: Any = None) -> tuple[list, list]:
            """Radiance added by all volumes before ``t_hit`` and their joint transmittance
            (Monte Carlo estimates for volumes with ``estimator = "tracking"``, given a sampler)."""
            parts = [v.march(ray, t_hit, lams, active, sampler) for v in self.volumes]
            n = len(lams)
            if len(parts) == 1:
                return parts[0][0], parts[0][1]
            L = [mi.Float(0.0) for _ in range(n)]
            tau = [mi.Float(1.0) for _ in range(n)]
            for (La, taua, _), front in zip(parts, front_transmittances(parts, n)):
                for i in range(n):
                    L[i] += front[i] * La[i]
                    tau[i] *= taua[i]
            return L, tau

        def _direct(
            self, scene: Any, sampler: Any, si: Any, active: Any, n_f: Any, lams: list, light_factors: list
        ) -> list:
            """Σ over lights of E_λ cos θ_i V τ_λ / π at surface points ``si`` [W m⁻² sr⁻¹ m⁻¹ per unit albedo]."""
            n = len(lams)
            out = [mi.Float(0.0) for _ in range(n)]
            for light, factors in zip(self.lights, light_factors):
                if all(isinstance(f, float) and f == 0.0 for f in factors):
                    continue
                wi, dist, E = light.illumination(si.p, active)
                cos_i = dr.dot(n_f, wi)
                lit = active & (cos_i > 0) & (E > 0)
                shadow = si.spawn_ray(wi)
                shadow.maxt = dr.minimum(dist * (1.0 - 1e-5), dr.largest(mi.Float))
                visible = lit & ~scene.ray_test(shadow, lit)
                G = dr.select(visible, E * cos_i * dr.inv_pi, 0.0)
                tau = self._volumes(shadow, mi.Float(shadow.maxt), lams, visible, sampler)[1] if self.volumes else None
                for i in range(n):
                    f = factors[i]
                    if isinstance(f, float) and f == 0.0:
                        continue
                    out[i] += G * f * tau[i] if tau is not None else G * f
            return out

        def _default_sources(self, lams: list) -> tuple[list, list]:
            """Every source at every wavelength: (thermal flags, per-light spectral factors s(λ) [m⁻¹])."""
            thermal = [True] * len(lams)
            factors = [[light.spectral_factor(lam) for lam in lams] for light in self.lights]
            return thermal, factors

        @dr.syntax
        def radiance(
            self,
            scene: Any,
            sampler: Any,
            ray: Any,
            lams: list,
            active: Any = True,
            thermal: list | None = None,
            light_factors: list | None = None,
        ) -> list:
            """Spectral radiance arriving along ``ray`` at each wavelength of ``lams`` [W m⁻² sr⁻¹ m⁻¹].

            ``lams`` holds wavelengths [m]: Python floats (fixed nodes) or Float arrays.
            ``thermal[i]`` says whether thermal emission (surfaces, volumes, background) counts at
            node i, ``light_factors[l][i]`` is light l's spectral factor there (0: it does not
            count); by default everything counts with its spectral shape.
            """
            self._prepare(scene)
            n = len(lams)
            if thermal is None or light_factors is None:
                thermal, light_factors = self._default_sources(lams)
            n_lights = len(self.lights)
            planck = [drp.planck_factors(lam) for lam in lams]
            L = [mi.Float(0.0) for _ in range(n)]
            thr = [mi.Float(1.0) for _ in range(n)]
            ray = mi.Ray3f(ray)
            active = mi.Bool(active)
            depth = mi.UInt32(0)
            T_bg = self.background_temperature
            n_groups = len(self._group_kernels)
            while active:
                si = scene.ray_intersect(ray, active)
                hit = active & si.is_valid()
                if len(self.volumes) > 0:
                    Lv, tv = self._volumes(ray, dr.select(hit, si.t, dr.inf), lams, active, sampler)
                    for i in range(n):
                        if thermal[i]:
                            L[i] += thr[i] * Lv[i]
                        thr[i] *= tv[i]
                if T_bg > 0:
                    for i in range(n):
                        if thermal[i]:
                            L[i] += dr.select(active & ~hit, thr[i] * drp.planck_radiance(lams[i], T_bg), 0.0)

                rid = dr.reinterpret_array(mi.UInt32, si.shape)
                slot = dr.gather(mi.UInt32, self._slot_table, rid, hit)
                group = dr.gather(mi.UInt32, self._group_of_slot, slot, hit)
                specular = dr.gather(mi.Bool, self._spec_of_slot, slot, hit)
                T = dr.gather(mi.Float, self._T_of_slot, slot, hit)
                for s, em in self._textured:
                    T = dr.select(hit & (slot == s), em.temperature_at(si.uv), T)
                normal = si.sh_frame.n
                cos_raw = dr.dot(normal, -ray.d)
                n_f = dr.select(cos_raw < 0, -normal, normal)
                cos_o = dr.abs(cos_raw)

                eps = [mi.Float(0.0) for _ in range(n)]
                for g in range(n_groups):
                    in_g = hit & (group == g) if n_groups > 1 else hit
                    kernel = self._group_kernels[g]
                    for i in range(n):
                        eps[i] = dr.select(in_g, kernel.emissivity(lams[i], cos_o), eps[i])
                inv_T = dr.rcp(dr.maximum(T, 1e-3))
                for i in range(n):
                    if thermal[i]:
                        a, b = planck[i]
                        B = dr.select(T > 0, a * dr.rcp(dr.exp(b * inv_T) - 1.0), 0.0)
                        L[i] += dr.select(hit, thr[i] * eps[i] * B, 0.0)
                if n_lights > 0:
                    direct = self._direct(scene, sampler, si, hit & ~specular, n_f, lams, light_factors)
                    for i in range(n):
                        L[i] += thr[i] * (1.0 - eps[i]) * direct[i]

                depth += 1
                cont = mi.Bool(hit)
                if self.max_depth > 0:
                    cont &= depth < self.max_depth
                for i in range(n):
                    thr[i] *= 1.0 - eps[i]
                peak = mi.Float(thr[0])
                for i in range(1, n):
                    peak = dr.maximum(peak, thr[i])
                u_dir = sampler.next_2d(cont)
                u_rr = sampler.next_1d(cont)
                roulette = depth >= self.rr_depth
                q = dr.select(roulette, dr.minimum(peak, 0.95), 1.0)
                inv_q = dr.rcp(dr.maximum(q, 1e-12))
                for i in range(n):
                    thr[i] *= inv_q
                cont &= (~roulette | (u_rr < q)) & (peak > 0)
                d_spec = ray.d - 2.0 * dr.dot(ray.d, n_f) * n_f
                d_diff = mi.Frame3f(n_f).to_world(mi.warp.square_to_cosine_hemisphere(u_dir))
                d_new = dr.normalize(dr.select(specular, d_spec, d_diff))
                ray = si.spawn_ray(d_new)
                active = cont
            return L

        def source_plan(self, quadrature: Any) -> tuple[list, list, list, np.ndarray]:
            """Wavelength nodes and source gating for band mode (cached per quadrature).

            Returns ``(lams [m], thermal flags, light factors, weights (n_bands, n_nodes))``: the
            quadrature's own nodes, where thermal sources and broadband lights (factor s(λ)
            [m⁻¹]) count, then for each line-spectrum light the nodes of
            :func:`~pyrosynth.sim.physics.light_spectra.line_quadrature`, where only that light counts (factor 1:
            its shape is in the weights).
            """
            key = id(quadrature)
            if key in self._plans and self._plans[key][0] is quadrature:
                return self._plans[key][1]
            lams = [float(x) for x in quadrature.wavelengths]
            thermal = [True] * len(lams)
            factors = [
                [0.0 if light.narrowband else light.spectral_factor(lam) for lam in lams] for light in self.lights
            ]
            W = [np.asarray(quadrature.weights, dtype=np.float64)]
            for l, light in enumerate(self.lights):
                if not light.narrowband:
                    continue
                x, w = line_quadrature(quadrature.bands, light.spectrum, quadrature.nodes_per_band)
                m = len(x)
                lams += [float(v) for v in x]
                thermal += [False] * m
                for j, f in enumerate(factors):
                    f += [1.0 if j == l else 0.0] * m
                W.append(w)
            plan = (lams, thermal, factors, np.concatenate(W, axis=1))
            self._plans[key] = (quadrature, plan)
            return plan

        def band_radiance(self, scene: Any, sampler: Any, ray: Any, quadrature: Any, active: Any = True) -> list:
            """Band radiance [W m⁻² sr⁻¹] of every band of ``quadrature`` along ``ray``."""
            lams, thermal, factors, W = self.source_plan(quadrature)
            L = self.radiance(scene, sampler, ray, lams, active, thermal=thermal, light_factors=factors)
            out = []
            for k in range(W.shape[0]):
                acc = mi.Float(0.0)
                for i in np.nonzero(W[k])[0]:
                    acc = dr.fma(L[int(i)], float(W[k, i]), acc)
                out.append(acc)
            return out

        # -- Mitsuba integrator interface --------------------------------------------------
        def sample(self, scene: Any, sampler: Any, ray: Any, medium: Any = None, active: Any = True) -> Any:
            lams = [ray.wavelengths[j] * 1e-9 for j in range(dr.size_v(mi.Spectrum))]
            L = self.radiance(scene, sampler, ray, lams, active)
            spec = mi.Spectrum(0.0)
            for j in range(dr.size_v(mi.Spectrum)):
                spec[j] = L[j] * 1e-9
            return spec, mi.Bool(active), []

        def aov_names(self) -> list:
            return []

        def to_string(self) -> str:
            return (
                f"ThermalIntegrator[max_depth={self.max_depth}, volumes={len(self.volumes)}, lights={len(self.lights)}]"
            )

        def traverse(self, callback: Any) -> None:
            pass

    return ThermalIntegrator
