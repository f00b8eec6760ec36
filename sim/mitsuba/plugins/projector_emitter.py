"""The ``pattern_projector`` emitter: a pinhole projector throwing a transmittance pattern with a line spectrum."""

from __future__ import annotations

import math
from typing import Any

import drjit as dr
import mitsuba as mi
import numpy as np

from pyrosynth.scenes.checks import number, positive
from pyrosynth.sim.mitsuba.plugins.lamp_emitter import LightInterface, parse_spectrum_prop

__all__ = ["make_projector_emitter"]


def make_projector_emitter() -> type:
    """Define the ``pattern_projector`` emitter class for the current Mitsuba variant."""

    class PatternProjector(mi.Emitter):
        """``pattern_projector`` — pinhole pattern projector for the ``thermal_transfer`` integrator.

        Radiant intensity I(ω) = I₀ · P(u, v) [W sr⁻¹] inside the field of view, 0 outside; the
        irradiance at distance d on a surface facing the projector is I/d².  The pattern's
        column u runs to the projector's right and its row v downwards (image convention: row 0
        at the top, towards ``up``); it spans the horizontal field of view ``fov`` and the
        vertical one set by its aspect ratio.  P is interpolated bilinearly between texel centres.
        Named to stay clear of Mitsuba's own ``projector`` (the plugin namespace is flat).

        Parameters
        ----------
        to_world : transform   Camera-like frame (``look_at``): local +z is the projection axis,
                               +y up, +x to the left [m].
        fov : float            Horizontal field of view [deg], in (0, 170).
        pattern : TensorXf (rows, cols, 1)  Transmittance P [-] in [0, 1].
        intensity : float      I₀ [W sr⁻¹] (all wavelengths), > 0.
        spectrum : str         JSON spectrum (:func:`pyrosynth.scenes.lights.spectrum_from_dict`).
        """

        # nanobind classes take one base: the light interface is copied in
        LightInterface.copy_into(locals())

        def __init__(self, props: mi.Properties) -> None:
            super().__init__(props)
            keys = props.keys()
            self.spectrum = parse_spectrum_prop(props, "pattern_projector")
            self.power = float(props.get("intensity", 0.0)) if "intensity" in keys else 0.0
            positive(self.power, "pattern_projector: intensity", "W/sr")
            fov = float(props.get("fov", 0.0)) if "fov" in keys else 0.0
            number(fov, "pattern_projector: fov", "deg", low=0.0, high=170.0, low_open=True, high_open=True)
            if "pattern" not in keys:
                raise ValueError("pattern_projector: missing property 'pattern' (TensorXf rows x cols x 1)")
            pat = np.array(props["pattern"], dtype=np.float32)
            if pat.ndim == 2:
                pat = pat[..., None]
            if pat.ndim != 3 or pat.shape[-1] != 1 or not np.all(np.isfinite(pat)) or pat.min() < 0 or pat.max() > 1:
                raise ValueError(
                    "pattern_projector: pattern must be a finite (rows, cols, 1) tensor with values in [0, 1]"
                )
            rows, cols = pat.shape[:2]
            self.tan_x = math.tan(math.radians(fov) / 2)
            self.tan_y = self.tan_x * rows / cols
            to_world = props.get("to_world", mi.ScalarTransform4f()) if "to_world" in keys else mi.ScalarTransform4f()
            M = np.array(to_world.matrix, dtype=np.float64)
            self.position = tuple(float(x) for x in M[:3, 3])
            self._inv = np.linalg.inv(M)[:3, :]
            self._texture = mi.Texture2f(
                mi.TensorXf(np.ascontiguousarray(pat)), filter_mode=dr.FilterMode.Linear, wrap_mode=dr.WrapMode.Clamp
            )
            self.m_flags = mi.EmitterFlags.DeltaPosition
            # opaque parameters (made here, outside any kernel): one compiled kernel serves every projector pose
            op = lambda x: dr.opaque(mi.Float, float(x))
            self._jit = (
                [[op(x) for x in row] for row in self._inv],
                mi.Point3f(*(op(x) for x in self.position)),
                op(self.power),
                op(self.tan_x),
                op(self.tan_y),
            )

        # -- used by the thermal integrator ---------------------------------------------------
        def illumination(self, p: Any, active: Any) -> tuple[Any, Any, Any]:
            """(unit direction to the projector, distance [m], irradiance on a surface normal to it [W m⁻²])."""
            A, pos, power, tan_x, tan_y = self._jit
            local = mi.Vector3f(*(A[r][0] * p.x + A[r][1] * p.y + A[r][2] * p.z + A[r][3] for r in range(3)))
            d = pos - p
            dist2 = dr.squared_norm(d)
            dist = dr.sqrt(dist2)
            z = local.z
            safe_z = dr.select(z > 0, z, 1.0)
            u = 0.5 - 0.5 * (local.x / safe_z) / tan_x
            v = 0.5 - 0.5 * (local.y / safe_z) / tan_y
            inside = active & (z > 0) & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
            P = self._texture.eval(mi.Point2f(u, v), inside)[0]
            E = dr.select(inside, power * P * dr.rcp(dr.maximum(dist2, 1e-30)), 0.0)
            return d * dr.rcp(dr.maximum(dist, 1e-30)), dist, E

        # -- Mitsuba emitter interface (the rest is LightInterface's) ---------------------------
        def _source_point(self, it: Any, wi: Any, dist: Any) -> tuple[Any, Any]:
            return mi.Point3f(*self.position), dist

        def bbox(self) -> Any:
            p = mi.ScalarPoint3f(*self.position)
            return mi.ScalarBoundingBox3f(p, p)

        def to_string(self) -> str:
            return f"PatternProjector[intensity={self.power} W/sr, spectrum={self.spectrum.to_dict()}]"

    return PatternProjector
