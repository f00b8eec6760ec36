"""The ``distorted_pinhole`` sensor: OpenCV's pinhole model with Brown–Conrady distortion, applied by the sensor."""

from __future__ import annotations

from typing import Any

import drjit as dr
import mitsuba as mi

from pyrosynth.sim.cameras.distortion import NEWTON_STEPS

__all__ = ["make_distorted_pinhole", "undistort_dr"]

_COEFFS = ("k1", "k2", "p1", "p2", "k3")
_INTRINSICS = ("fx", "fy", "cx", "cy")


def undistort_dr(xd: Any, yd: Any, c: tuple[float, ...], steps: int = NEWTON_STEPS) -> tuple[Any, Any]:
    """Dr.Jit twin of :func:`pyrosynth.sim.cameras.distortion.undistort_normalized`: Newton from x = x_d [-]."""
    k1, k2, p1, p2, k3 = c
    x, y = mi.Float(xd), mi.Float(yd)
    for _ in range(steps):
        r2 = x * x + y * y
        g = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dg = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)
        fx = x * g + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x) - xd
        fy = y * g + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y - yd
        a = g + 2.0 * x * x * dg + 2.0 * p1 * y + 6.0 * p2 * x
        b = 2.0 * x * y * dg + 2.0 * p1 * x + 2.0 * p2 * y
        d = g + 2.0 * y * y * dg + 6.0 * p1 * y + 2.0 * p2 * x
        inv_det = dr.rcp(a * d - b * b)
        x, y = x - (d * fx - b * fy) * inv_det, y - (a * fy - b * fx) * inv_det
    return x, y


def make_distorted_pinhole() -> type:
    """Define the ``distorted_pinhole`` sensor class for the current Mitsuba variant."""

    class DistortedPinhole(mi.Sensor):
        """``distorted_pinhole`` — a pinhole camera whose rays follow OpenCV's distortion model.

        Every film position is mapped to pixel coordinates (u, v) (OpenCV: pixel centres at
        integers), to distorted normalised coordinates ((u − cx)/fx, (v − cy)/fy), undistorted
        by Newton's method, and traced from the centre of projection along (x, y, 1) in the
        camera frame (x right, y down, z forward).  So a rendered image is distorted exactly as
        ``cv2.projectPoints`` with the same K and coefficients says.

        Parameters
        ----------
        fx, fy : float      Focal lengths [px].
        cx, cy : float      Principal point [px].
        k1, k2, p1, p2, k3 : float  Distortion coefficients (OpenCV order) [-]. Default 0.
        to_world : transform   Camera → world (columns: camera x, y, z axes and the centre [m]).
        film : film         Its size is the resolution [px].

        The geometric ray weight is 1: a pixel records the average radiance over its area
        [W m⁻² sr⁻¹]; the sensor model (:mod:`pyrosynth.sim.sensor.model`) applies the camera equation.
        """

        def __init__(self, props: mi.Properties) -> None:
            super().__init__(props)
            keys = props.keys()
            for k in _INTRINSICS:
                if k not in keys:
                    raise ValueError(f"distorted_pinhole: missing property {k!r} [px]")
            self.intrinsics = tuple(float(props[k]) for k in _INTRINSICS)
            self.coefficients = tuple(float(props[k]) if k in keys else 0.0 for k in _COEFFS)
            if not (self.intrinsics[0] > 0 and self.intrinsics[1] > 0):
                raise ValueError(f"distorted_pinhole: fx, fy must be > 0 px; got {self.intrinsics[:2]}")
            size = self.film().size()
            self.resolution = (int(size[0]), int(size[1]))

        def _direction(self, film_pos: Any) -> Any:
            fx, fy, cx, cy = self.intrinsics
            cols, rows = self.resolution
            xd = (film_pos.x * cols - 0.5 - cx) / fx
            yd = (film_pos.y * rows - 0.5 - cy) / fy
            x, y = undistort_dr(xd, yd, self.coefficients)
            return dr.normalize(mi.Vector3f(x, y, 1.0))

        def sample_ray_geometric(self, film_pos: Any, aperture_sample: Any) -> tuple[Any, Any]:
            """Ray through ``film_pos`` ∈ [0, 1]² and its geometric weight (1) [-]."""
            trafo = self.world_transform()
            ray = mi.Ray3f(trafo @ mi.Point3f(0.0), trafo @ self._direction(film_pos))
            ray.d = dr.normalize(ray.d)
            return ray, mi.Float(1.0)

        def sample_ray(
            self, time: Any, wavelength_sample: Any, film_pos: Any, aperture_sample: Any, active: Any = True
        ) -> tuple[Any, Any]:
            ray, _ = self.sample_ray_geometric(film_pos, aperture_sample)
            wavelengths, weight = self.sample_wavelengths(dr.zeros(mi.SurfaceInteraction3f), wavelength_sample, active)
            ray.time = time
            ray.wavelengths = wavelengths
            return ray, weight

        def sample_ray_differential(
            self, time: Any, wavelength_sample: Any, film_pos: Any, aperture_sample: Any, active: Any = True
        ) -> tuple[Any, Any]:
            ray, weight = self.sample_ray(time, wavelength_sample, film_pos, aperture_sample, active)
            return mi.RayDifferential3f(ray), weight

        def traverse(self, callback: Any) -> None:
            pass

        def parameters_changed(self, keys: Any = None) -> None:
            pass

        def to_string(self) -> str:
            return f"DistortedPinhole[intrinsics={self.intrinsics}, distortion={self.coefficients}]"

    return DistortedPinhole
