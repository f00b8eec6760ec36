"""The ``plenoptic`` sensor: rays from sensor pixels through a microlens array and a thin main lens.

Ray model (camera frame of :mod:`pyrosynth.sim.plenoptic.optics`; ideal thin lenses, calibration paper
eqs. 21–22).  A sample starts at its jittered position x on the sensor plane and
picks a point q on the aperture of one microlens:

1. The lenses that can light x are those whose centre M lies within
   :func:`pyrosynth.sim.plenoptic.geometry.lens_reach` of x' = x L/(L + l_m), the point where
   the line from x to the main-lens centre crosses the MLA.  For each candidate the
   rays x → M + r (r on the lens disk, radius d/2) reach the main-lens plane at
   h = c + k r, with c = (1 + L/l_m)(M − x') and k = 1 − L(1/f − 1/l_m); so the
   useful r lie in the intersection of the lens disk and the disk |r + c/k| ≤ (D/2)/|k|
   (the circle around the stop).  Each candidate offers a region holding that
   intersection (the smaller disk, or the intersection's bounding rectangle, whichever
   is smaller); one is chosen with probability ∝ its area and r is drawn uniformly in
   it (one 2-D aperture sample does both: its x coordinate is stretched).  Inside
   the lens apertures (which do not overlap) q is thus uniform, pdf 1/Σ areas.
2. The ray x → q is refracted by the microlens (slope −= r/f_MLA[type]), travels L to
   the main lens, must pass the stop (circle, or a regular polygon: exact test), and
   is refracted there (slope −= h/f_main).  Rays that miss the microlens or the stop
   get weight 0: the MLA is opaque between lenses, and vignetting, micro-image shape
   (the stop's image) and crosstalk (neighbours' micro-images overlapping when
   L/D < l_m/d) follow from the geometry.
3. The weight is the Monte Carlo estimate of the pixel irradiance per unit radiance,
   cos⁴θ/l_m² / pdf(q) (θ: the ray's angle at the sensor), divided by π sin²θ_m
   (sin²θ_m = (d/2)²/((d/2)² + l_m²)), times the transmittance τ: pixel values are **irradiance-equivalent band radiance**
   [W m⁻² sr⁻¹] (:data:`pyrosynth.sim.plenoptic.optics.PIXEL_VALUE_DEFINITION`).  Radiance is
   conserved along rays through the lenses.

Blocked rays still start at the main lens (weight 0); :func:`pyrosynth.sim.mitsuba.render.render_bands`
does not trace rays whose weight is 0.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import drjit as dr
import mitsuba as mi
import numpy as np

from pyrosynth.sim.plenoptic.geometry import Lattice, candidate_offsets, lens_k
from pyrosynth.sim.plenoptic.optics import FNumberMismatchWarning, PlenopticOptics

__all__ = ["make_plenoptic_sensor", "optics_properties", "SENSOR_PROPERTIES"]

#: Mitsuba property name → PlenopticOptics field (Mitsuba property names are lower case and unique).
SENSOR_PROPERTIES = {
    "f_main": "f_main",
    "main_aperture_diameter": "D",
    "main_aperture_sides": "main_aperture_sides",
    "main_aperture_rotation_deg": "main_aperture_rotation_deg",
    "mla_distance": "L",
    "sensor_distance": "l_m",
    "pitch": "p",
    "microlens_diameter": "d",
    "mla_focal_lengths": "f_MLA",
    "mla_layout": "mla_layout",
    "mla_rotation_deg": "mla_rotation_deg",
    "mla_offset": "mla_offset",
    "pixel_pitch": "pixel_pitch",
    "principal_point_px": "principal_point_px",
    "transmittance": "transmittance",
}
_TUPLES = {"f_MLA", "mla_offset", "principal_point_px"}


def optics_properties(o: PlenopticOptics) -> dict[str, Any]:
    """The sensor's Mitsuba properties for optics ``o`` (tuples as space-separated text)."""
    out: dict[str, Any] = {}
    for prop, field in SENSOR_PROPERTIES.items():
        v = getattr(o, field)
        out[prop] = " ".join(repr(float(x)) for x in v) if field in _TUPLES else v
    return out


def _optics_from_properties(props: Any, resolution: tuple[int, int]) -> PlenopticOptics:
    keys = set(props.keys())
    kw: dict[str, Any] = {"resolution": resolution}
    for prop, field in SENSOR_PROPERTIES.items():
        if prop not in keys:
            continue
        v = props[prop]
        if field in _TUPLES:
            try:
                v = tuple(float(x) for x in str(v).split())
            except ValueError:
                raise ValueError(
                    f"plenoptic sensor: property {prop!r} must be numbers separated by spaces; got {v!r}"
                ) from None
        elif field in ("main_aperture_sides",):
            v = int(v)
        elif field == "mla_layout":
            v = str(v)
        else:
            v = float(v)
        kw[field] = v
    for need in ("f_main", "mla_distance", "sensor_distance", "pitch", "mla_focal_lengths", "pixel_pitch"):
        if need not in keys:
            raise ValueError(f"plenoptic sensor: missing property {need!r}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FNumberMismatchWarning)  # the camera object says it once
        return PlenopticOptics(**kw)


def _overlap_proposal(a: float, b: Any, cx: Any, cy: Any) -> tuple[Any, ...]:
    """A region containing the intersection of the disks |r| <= a and |r − c| <= b, to sample uniformly (Dr.Jit).

    Either the smaller disk, or the bounding rectangle of the intersection, whichever is
    smaller.  The intersection is convex and its width at distance x along the axis e
    towards c is the smaller of the two disks' widths, so its widest point is one disk's
    centre or the chord.  Returns (use_disk, disk centre x, y, disk radius, e_x, e_y,
    rectangle extent lo, hi along e, half-width w across e, area); area is 0 where the
    disks do not meet.
    """
    delta = dr.sqrt(cx * cx + cy * cy)
    tiny = delta < 1e-12
    ex = dr.select(tiny, 1.0, cx / dr.maximum(delta, 1e-12))
    ey = dr.select(tiny, 0.0, cy / dr.maximum(delta, 1e-12))
    lo = dr.maximum(-a, delta - b)
    hi = dr.minimum(a, delta + b)
    chord = (delta * delta + a * a - b * b) / (2.0 * dr.maximum(delta, 1e-12))
    w = mi.Float(0.0)
    for x in (mi.Float(0.0), delta, chord):
        half = dr.minimum(dr.safe_sqrt(a * a - x * x), dr.safe_sqrt(b * b - (x - delta) * (x - delta)))
        w = dr.maximum(w, dr.select((x >= lo) & (x <= hi), half, 0.0))
    rect = (hi - lo) * 2.0 * w
    lens_smaller = a <= b
    rad = dr.select(lens_smaller, a, b)
    disk = math.pi * rad * rad
    use_disk = disk <= rect
    area = dr.select((delta < a + b) & (hi > lo), dr.minimum(disk, rect), 0.0)
    dcx = dr.select(lens_smaller, 0.0, cx)
    dcy = dr.select(lens_smaller, 0.0, cy)
    return dr.select(use_disk, 1.0, 0.0), dcx, dcy, rad, ex, ey, lo, hi, w, area


def inside_stop(o: PlenopticOptics, hx: Any, hy: Any, unit: float = 1.0) -> Any:
    """Dr.Jit twin of :func:`pyrosynth.sim.plenoptic.geometry.inside_main_aperture` (lengths in ``unit`` metres)."""
    R = o.D / 2 / unit
    n = o.main_aperture_sides
    r2 = hx * hx + hy * hy
    if n == 0:
        return r2 <= R * R
    sector = 2 * math.pi / n
    ang = dr.atan2(hy, hx) - math.radians(o.main_aperture_rotation_deg)
    rel = ang - dr.floor(ang / sector) * sector - math.pi / n  # from the nearest edge normal
    return dr.sqrt(r2) * dr.cos(rel) <= R * math.cos(math.pi / n)


def make_plenoptic_sensor() -> type:
    """Define the ``plenoptic`` sensor class for the current Mitsuba variant."""

    class PlenopticSensor(mi.Sensor):
        """``plenoptic`` — focused plenoptic camera: thin main lens, thin-lens microlens array, sensor.

        Parameters (SI; the papers' names in brackets; see :mod:`pyrosynth.sim.plenoptic.optics`)
        ----------
        to_world : transform           Camera pose (``look_at``: +Z into the scene, +Y up).
        film : film                    Its size is the resolution [px] (box filter).
        f_main : float                 Main-lens focal length [f_main] [m].
        main_aperture_diameter : float Stop diameter [D] [m] (circumscribed circle); default matched, L d/l_m.
        main_aperture_sides : int      0 = circular stop, n >= 3 = regular polygon. Default 0.
        main_aperture_rotation_deg : float  Angle of a polygon vertex from +X to +Y [deg]. Default 0.
        mla_distance : float           Main lens – MLA distance [L] [m].
        sensor_distance : float        MLA – sensor distance [l_m] [m].
        pitch : float                  Microlens pitch [p] [m].
        microlens_diameter : float     Microlens aperture [d] [m], <= pitch; default = pitch.
        mla_focal_lengths : str        1 or 3 focal lengths [f_MLA] [m], space-separated.
        mla_layout : str               ``hexagonal`` (default) or ``rectangular``.
        mla_rotation_deg : float       Lattice rotation [deg]. Default 0.
        mla_offset : str               "x y" lattice origin relative to the optical axis [m]. Default "0 0".
        pixel_pitch : float            Pixel pitch [m].
        principal_point_px : str       "u0 v0" where the optical axis meets the sensor [px]; default centre.
        transmittance : float          τ of the optics [-]. Default 1.

        ``sample_ray_geometric(film_pos, aperture_sample)`` returns (ray, weight) for
        :func:`pyrosynth.sim.mitsuba.render.render_bands`; ``sample_ray`` / ``sample_ray_differential``
        serve ``mi.render`` with stock integrators (weight × wavelength weight);
        ``principal_ray(film_pos)`` returns a pixel's principal ray and its validity (ground truth).
        """

        def __init__(self, props: mi.Properties) -> None:
            super().__init__(props)
            size = self.film().size()
            o = _optics_from_properties(props, (int(size[0]), int(size[1])))
            self.optics = o
            self.m_needs_sample_3 = True
            unit = o.p  # kernel lengths in microlens pitches keep float32 well scaled
            self._unit = unit
            self._pix = o.pixel_pitch / unit
            self._u0, self._v0 = o.principal_point_px
            self._L, self._lm, self._F = o.L / unit, o.l_m / unit, o.f_main / unit
            self._a = o.d / 2 / unit
            self._g = 1.0 + o.L / o.l_m
            self._s = o.L / (o.L + o.l_m)
            self._f = [f / unit for f in o.f_MLA]
            self._k = [lens_k(o, f) for f in o.f_MLA]
            self._b = [o.D / 2 / unit / max(abs(k), 1e-9) for k in self._k]
            lat = Lattice.of(o)
            # Python floats: NumPy scalars would turn Dr.Jit arithmetic into object arrays
            self._a1, self._a2, self._origin = ([float(v) / unit for v in vec] for vec in (lat.a1, lat.a2, lat.origin))
            inv = np.linalg.inv(np.array([self._a1, self._a2]).T)
            self._inv = [[float(inv[0, 0]), float(inv[0, 1])], [float(inv[1, 0]), float(inv[1, 1])]]
            self._offsets = candidate_offsets(o)
            self._hexagonal = o.mla_layout == "hexagonal"
            self._norm = 1.0 / (self._lm * self._lm * o.sin2_theta_m)

        # -- the ray model -------------------------------------------------------------
        def _per_type(self, values: list, t: Any) -> Any:
            if len(values) == 1:
                return values[0]
            return dr.select(t < 0.5, values[0], dr.select(t < 1.5, values[1], values[2]))

        def _sensor_point(self, film_pos: Any) -> tuple[Any, ...]:
            """Sensor-plane point (X, Y) of a film position, the point x' = x L/(L + l_m) where its line to the
            main-lens centre crosses the MLA, and the rounded lattice coordinates (i0, j0) of x' (lengths in
            microlens pitches)."""
            cols, rows = self.optics.resolution
            X = (film_pos.x * cols - (0.5 + self._u0)) * self._pix
            Y = (film_pos.y * rows - (0.5 + self._v0)) * self._pix
            xp, yp = X * self._s, Y * self._s
            dx0, dy0 = xp - self._origin[0], yp - self._origin[1]
            inv = self._inv
            i0 = dr.round(inv[0][0] * dx0 + inv[0][1] * dy0)
            j0 = dr.round(inv[1][0] * dx0 + inv[1][1] * dy0)
            return X, Y, xp, yp, i0, j0

        def sample_ray_geometric(self, film_pos: Any, aperture_sample: Any, active: Any = True) -> tuple[Any, Any]:
            """A ray leaving the main lens for a sensor position and a 2-D aperture sample, and its weight.

            Parameters
            ----------
            film_pos : Point2f         Position on the film in [0, 1]² (x along columns, y along rows).
            aperture_sample : Point2f  Uniform sample in [0, 1]² (chooses the microlens and the point on it).

            Returns
            -------
            (Ray3f, Float)  World-space ray starting on the main-lens plane, and its weight
                            (pixel irradiance per unit radiance / π sin²θ_m, × τ; 0 when blocked) [-].
            """
            o = self.optics
            X, Y, xp, yp, i0, j0 = self._sensor_point(film_pos)
            a = self._a
            total = mi.Float(0.0)
            cands = []
            for di, dj in self._offsets:
                i, j = i0 + di, j0 + dj
                Mx = self._origin[0] + i * self._a1[0] + j * self._a2[0]
                My = self._origin[1] + i * self._a1[1] + j * self._a2[1]
                if len(self._f) == 3:
                    q = i - j
                    t = q - 3.0 * dr.floor(q / 3.0)
                else:
                    t = 0.0
                k, f, b = self._per_type(self._k, t), self._per_type(self._f, t), self._per_type(self._b, t)
                safe_k = dr.select(dr.abs(k) > 1e-9, k, 1e-9)
                # the stop's circumscribed disk, seen from the lens: centre −c/k, radius b
                cx, cy = self._g * (xp - Mx) / safe_k, self._g * (yp - My) / safe_k
                prop = _overlap_proposal(a, b, cx, cy)
                cands.append((Mx, My, f, *prop, total))
                total = total + prop[-1]
            ux = aperture_sample.x * total
            found = mi.Bool(False)
            sel = [mi.Float(0.0)] * 14
            for cand in cands:
                area, start = cand[12], cand[13]
                take = ~found & (ux < start + area) & (area > 0.0)
                sel = [dr.select(take, c, s) for c, s in zip(cand, sel)]
                found |= take
            Mx, My, f, use_disk, dcx, dcy, rad, ex, ey, lo, hi, w, area, start = sel
            tu = dr.clip((ux - start) / dr.maximum(area, 1e-30), 0.0, 0.99999994)
            along = lo + (hi - lo) * tu
            across = w * (2.0 * aperture_sample.y - 1.0)
            disk = mi.warp.square_to_uniform_disk_concentric(mi.Point2f(tu, aperture_sample.y))
            in_disk = use_disk > 0.5
            rx = dr.select(in_disk, dcx + rad * disk.x, along * ex - across * ey)
            ry = dr.select(in_disk, dcy + rad * disk.y, along * ey + across * ex)
            in_lens = rx * rx + ry * ry <= a * a
            qx, qy = Mx + rx, My + ry
            ddx, ddy = qx - X, qy - Y
            lm = self._lm
            sx = ddx / lm - rx / f
            sy = ddy / lm - ry / f
            hx, hy = qx + self._L * sx, qy + self._L * sy
            passes = inside_stop(o, hx, hy, self._unit)
            fx, fy = sx - hx / self._F, sy - hy / self._F
            cos2 = lm * lm / (lm * lm + ddx * ddx + ddy * ddy)
            # pdf(q) = 1/total (uniform over the proposals), E = L cos⁴θ/l_m² / pdf
            weight = (o.transmittance * self._norm / math.pi) * cos2 * cos2 * total
            weight = dr.select(found & in_lens & passes & mi.Bool(active), weight, 0.0)
            origin = mi.Point3f(hx * self._unit, hy * self._unit, 0.0)
            direction = dr.normalize(mi.Vector3f(fx, fy, 1.0))
            ray = self.world_transform() @ mi.Ray3f(origin, direction)
            return ray, weight

        def principal_ray(self, film_pos: Any, active: Any = True) -> tuple[Any, Any]:
            """The principal ("corresponding") ray of a sensor position, as the calibration paper traces it.

            From the sensor point through the centre of its home microlens (the lens whose micro-image
            centre is nearest), undeviated, to the main lens, refracted there; the Dr.Jit twin of
            :func:`pyrosynth.sim.plenoptic.geometry.principal_rays_camera` (which ``principal_rays.exr`` holds).
            ``sample_ray_geometric`` at aperture sample (0.5, 0.5) is *not* this ray: that sample picks
            a lens by proposal area and a point by its proposal region.

            Parameters
            ----------
            film_pos : Point2f  Position on the film in [0, 1]² (pixel centre: ((u + ½)/cols, (v + ½)/rows)).

            Returns
            -------
            (Ray3f, Bool)  World-space ray starting on the main-lens plane [m], and whether it passes the stop.
            """
            o = self.optics
            X, Y, xp, yp, i0, j0 = self._sensor_point(film_pos)
            Mx = self._origin[0] + i0 * self._a1[0] + j0 * self._a2[0]
            My = self._origin[1] + i0 * self._a1[1] + j0 * self._a2[1]
            if self._hexagonal:  # rounded lattice coordinates, then their six neighbours (Lattice.nearest)
                best = (xp - Mx) * (xp - Mx) + (yp - My) * (yp - My)
                bx, by = Mx, My
                for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1), (1, -1), (-1, 1)):
                    cx = Mx + di * self._a1[0] + dj * self._a2[0]
                    cy = My + di * self._a1[1] + dj * self._a2[1]
                    dist = (xp - cx) * (xp - cx) + (yp - cy) * (yp - cy)
                    better = dist < best
                    best = dr.select(better, dist, best)
                    bx, by = dr.select(better, cx, bx), dr.select(better, cy, by)
                Mx, My = bx, by
            ux, uy = (Mx - X) / self._lm, (My - Y) / self._lm
            hx, hy = Mx + self._L * ux, My + self._L * uy
            valid = inside_stop(o, hx, hy, self._unit) & mi.Bool(active)
            direction = dr.normalize(mi.Vector3f(ux - hx / self._F, uy - hy / self._F, 1.0))
            ray = self.world_transform() @ mi.Ray3f(mi.Point3f(hx * self._unit, hy * self._unit, 0.0), direction)
            return ray, valid

        # -- Mitsuba's sensor interface ----------------------------------------------------
        def sample_ray(
            self, time: Any, sample1: Any, sample2: Any, sample3: Any, active: Any = True
        ) -> tuple[Any, Any]:
            wavelengths, wav_weight = self.sample_wavelengths(dr.zeros(mi.SurfaceInteraction3f), sample1, active)
            ray, weight = self.sample_ray_geometric(sample2, sample3, active)
            ray.time = mi.Float(time)
            ray.wavelengths = wavelengths
            return ray, wav_weight * weight

        def sample_ray_differential(
            self, time: Any, sample1: Any, sample2: Any, sample3: Any, active: Any = True
        ) -> tuple[Any, Any]:
            ray, weight = self.sample_ray(time, sample1, sample2, sample3, active)
            return mi.RayDifferential3f(ray), weight

        def render_white(self, spp: int, seed: int = 0, block_lanes: int = 1 << 20) -> np.ndarray:
            """White image: pixel values for a uniform Lambertian field of unit radiance, (rows, cols) [-]."""
            from pyrosynth.sim.mitsuba import sampling

            cols, rows = self.optics.resolution
            image = np.zeros((rows, cols))

            def block_seed(b: int) -> int:
                return int(np.random.SeedSequence(seed, spawn_key=(0x77, b)).generate_state(1, np.uint32)[0])

            for r0, nr, sampler in sampling.launches(rows, cols, spp, block_lanes, block_seed):
                pix = dr.arange(mi.UInt32, nr * cols * spp) // spp
                x = mi.Float(pix % cols)
                y = mi.Float(pix // cols) + dr.opaque(mi.Float, r0)
                jitter = sampler.next_2d()
                _, w = self.sample_ray_geometric(
                    mi.Point2f((x + jitter.x) / cols, (y + jitter.y) / rows), sampler.next_2d()
                )
                s = dr.block_sum(w, spp)
                image[r0 : r0 + nr] = np.asarray(s, dtype=np.float64).reshape(nr, cols) / spp
            return image

        def to_string(self) -> str:
            o = self.optics
            return (
                f"PlenopticSensor[f_main={o.f_main}, D={o.D}, L={o.L}, l_m={o.l_m}, p={o.p}, "
                f"f_MLA={o.f_MLA}, layout={o.mla_layout}, resolution={o.resolution}]"
            )

        def traverse(self, callback: Any) -> None:
            pass

    return PlenopticSensor
