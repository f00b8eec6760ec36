"""Geometry of the focused plenoptic camera in NumPy: lattice, microlens table, principal rays, projection.

Everything here works in the camera frame of :mod:`pyrosynth.sim.plenoptic.optics` (main lens Z = 0,
scene Z > 0, MLA Z = −L, sensor Z = −(L + l_m), X along columns, Y along rows) and
uses the ideal thin-lens model the sensor plugin traces (calibration paper eqs.
21–22): a ray crossing a thin lens of focal length f at height h (from the lens
centre) changes its slope (tangent) by −h/f, so every ray from a point passes through
the point's conjugate, and a ray through a lens centre is not deviated.

* The **micro-image centre** of lens k is the main-lens centre projected through the
  lens centre M_k onto the sensor, C_k = M_k (1 + l_m/L): the centre of its
  micro-image in a white image (the calibration paper's eqs. 1–2 measure this; the
  paper identifies it with the lens centre, which holds only to the factor 1 + l_m/L).
* The **microlens centre** in pixels is M_k itself, projected orthogonally onto the
  sensor: the M_x of the calibration paper's eqs. 5 and 16 and the D(m, n) of the
  light-field paper's eqs. 3–7.
* A pixel's **home lens** is the lens whose micro-image centre is nearest (its
  micro-image cell); its **principal ray** (the calibration paper's "corresponding
  ray") runs from the pixel centre through the home lens centre, undeviated, to the
  main lens and is refracted there.  It is valid when it passes the main-lens stop.
* :func:`project_camera` maps a 3-D point to all its corresponding image points: its
  main-lens image V (eq. 1), then the line from V through each lens centre M_k to the
  sensor (eq. 2, 4: x_k = M_k + β_m (M_k − V), β_m = l_m/S_v), for every lens whose
  aperture receives light of the point (the cone from the stop to V meets it).  For a
  point imaged sharply (its S_v focused by the lens type) the spot is a point at x_k;
  otherwise x_k is the centre of its blur spot (exact while the cone covers the whole
  lens aperture).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pyrosynth.sim.plenoptic.optics import PlenopticOptics

__all__ = [
    "Lattice",
    "MicrolensTable",
    "ImagePoints",
    "inside_main_aperture",
    "distance_to_main_aperture",
    "depth_inside_main_aperture",
    "microlens_table",
    "principal_rays_camera",
    "project_camera",
    "lens_reach",
    "lens_k",
    "candidate_offsets",
    "sensor_xy",
    "xy_to_px",
]

NO_LENS = np.iinfo(np.uint32).max

#: Bound on |Δi|, |Δj| per unit of metric distance / p for either lattice (hexagonal: 1 + 1/√3) [-].
_INDEX_PER_METRIC = 1.0 + 1.0 / math.sqrt(3.0)


@dataclass(frozen=True, slots=True)
class Lattice:
    """The microlens lattice of some optics: M(i, j) = O + R(θ)(i a₁ + j a₂) [m]."""

    a1: NDArray[np.float64]
    a2: NDArray[np.float64]
    origin: NDArray[np.float64]
    hexagonal: bool

    @classmethod
    def of(cls, o: PlenopticOptics) -> Lattice:
        th = math.radians(o.mla_rotation_deg)
        R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
        hexagonal = o.mla_layout == "hexagonal"
        a2 = (0.5, math.sqrt(3) / 2) if hexagonal else (0.0, 1.0)
        return cls(
            a1=R @ np.array([o.p, 0.0]),
            a2=R @ (o.p * np.array(a2)),
            origin=np.array(o.mla_offset, float),
            hexagonal=hexagonal,
        )

    def centre(self, i: NDArray, j: NDArray) -> tuple[NDArray, NDArray]:
        """Lens centres (x, y) in the MLA plane [m] of lattice indices i, j."""
        i, j = np.asarray(i, float), np.asarray(j, float)
        return (self.origin[0] + i * self.a1[0] + j * self.a2[0], self.origin[1] + i * self.a1[1] + j * self.a2[1])

    def coords(self, x: NDArray, y: NDArray) -> tuple[NDArray, NDArray]:
        """Fractional lattice coordinates (i, j) of MLA-plane points (x, y) [m]."""
        B = np.array([self.a1, self.a2]).T
        inv = np.linalg.inv(B)
        dx, dy = np.asarray(x) - self.origin[0], np.asarray(y) - self.origin[1]
        return inv[0, 0] * dx + inv[0, 1] * dy, inv[1, 0] * dx + inv[1, 1] * dy

    def nearest(self, x: NDArray, y: NDArray) -> tuple[NDArray, NDArray]:
        """Integer indices (i, j) of the lens centre nearest to each MLA-plane point (x, y)."""
        fi, fj = self.coords(x, y)
        i0, j0 = np.rint(fi), np.rint(fj)
        if not self.hexagonal:
            return i0.astype(np.int64), j0.astype(np.int64)
        best_i, best_j = i0.copy(), j0.copy()
        cx, cy = self.centre(i0, j0)
        best = (np.asarray(x) - cx) ** 2 + (np.asarray(y) - cy) ** 2
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1), (1, -1), (-1, 1)):
            cx, cy = self.centre(i0 + di, j0 + dj)
            dist = (np.asarray(x) - cx) ** 2 + (np.asarray(y) - cy) ** 2
            better = dist < best
            best = np.where(better, dist, best)
            best_i = np.where(better, i0 + di, best_i)
            best_j = np.where(better, j0 + dj, best_j)
        return best_i.astype(np.int64), best_j.astype(np.int64)

    def lens_type(self, i: NDArray, j: NDArray, n_types: int) -> NDArray[np.int64]:
        """Type of lens (i, j): (i − j) mod 3 with three types, else 0."""
        if n_types == 1:
            return np.zeros(np.shape(i), np.int64)
        return np.mod(np.asarray(i, np.int64) - np.asarray(j, np.int64), 3)


def inside_main_aperture(o: PlenopticOptics, hx: NDArray, hy: NDArray) -> NDArray[np.bool_]:
    """Whether main-lens-plane points (hx, hy) [m] lie inside the stop (circle or regular polygon)."""
    R = o.D / 2
    r = np.hypot(hx, hy)
    n = o.main_aperture_sides
    if n == 0:
        return r <= R
    sector = 2 * math.pi / n
    # angle from the nearest edge normal (normals at rotation + π/n + m·sector), in [−π/n, π/n)
    ang = np.arctan2(hy, hx) - math.radians(o.main_aperture_rotation_deg)
    rel = ang - np.floor(ang / sector) * sector - math.pi / n
    return r * np.cos(rel) <= R * math.cos(math.pi / n)


def distance_to_main_aperture(o: PlenopticOptics, hx: NDArray, hy: NDArray) -> NDArray[np.float64]:
    """Euclidean distance [m] from main-lens-plane points (hx, hy) to the stop; 0 inside."""
    hx, hy = np.asarray(hx, float), np.asarray(hy, float)
    R = o.D / 2
    n = o.main_aperture_sides
    if n == 0:
        return np.maximum(np.hypot(hx, hy) - R, 0.0)
    ang = math.radians(o.main_aperture_rotation_deg) + 2 * math.pi * np.arange(n + 1) / n
    vx, vy = R * np.cos(ang), R * np.sin(ang)
    best = np.full(np.shape(hx), np.inf)
    for m in range(n):
        ex, ey = vx[m + 1] - vx[m], vy[m + 1] - vy[m]
        t = np.clip(((hx - vx[m]) * ex + (hy - vy[m]) * ey) / (ex * ex + ey * ey), 0.0, 1.0)
        best = np.minimum(best, np.hypot(hx - vx[m] - t * ex, hy - vy[m] - t * ey))
    return np.where(inside_main_aperture(o, hx, hy), 0.0, best)


def depth_inside_main_aperture(o: PlenopticOptics, hx: NDArray, hy: NDArray) -> NDArray[np.float64]:
    """Distance [m] from main-lens-plane points (hx, hy) to the stop's edge, positive inside, negative outside
    (exact inside; outside, the largest edge-line distance, a lower bound of the true distance)."""
    hx, hy = np.asarray(hx, float), np.asarray(hy, float)
    R = o.D / 2
    n = o.main_aperture_sides
    if n == 0:
        return R - np.hypot(hx, hy)
    normals = math.radians(o.main_aperture_rotation_deg) + math.pi / n + 2 * math.pi * np.arange(n) / n
    apothem = R * math.cos(math.pi / n)
    return np.min([apothem - (hx * math.cos(t) + hy * math.sin(t)) for t in normals], axis=0)


def lens_k(o: PlenopticOptics, f: float) -> float:
    """Gain k = 1 − L(1/f − 1/l_m): main-plane offset per unit offset on a lens of focal length f [-]."""
    return 1.0 - o.L * (1.0 / f - 1.0 / o.l_m)


def lens_reach(o: PlenopticOptics) -> float:
    """Largest distance [m] in the MLA plane between a lens centre M and the point x' = x L/(L + l_m)
    of a pixel x that receives light through it: (|k| d/2 + D/2)/(1 + L/l_m), over the lens types."""
    g = 1.0 + o.L / o.l_m
    return max((abs(lens_k(o, f)) * o.d / 2 + o.D / 2) / g for f in o.f_MLA)


def candidate_offsets(o: PlenopticOptics) -> list[tuple[int, int]]:
    """Lattice offsets (di, dj) around the rounded lattice point of x' that cover every lens in reach.

    Rounding the fractional lattice coordinates of x' leaves x' within half the long
    diagonal of a lattice cell of the rounded point; adding :func:`lens_reach` bounds the
    distance to any lens that can light the pixel.
    """
    lat = Lattice.of(o)
    half_diag = 0.5 * max(np.linalg.norm(lat.a1 + lat.a2), np.linalg.norm(lat.a1 - lat.a2))
    radius = lens_reach(o) + half_diag
    n = int(math.ceil(_INDEX_PER_METRIC * radius / o.p)) + 1
    out = []
    for di in range(-n, n + 1):
        for dj in range(-n, n + 1):
            v = di * lat.a1 + dj * lat.a2
            if np.hypot(*v) <= radius * (1 + 1e-9):
                out.append((di, dj))
    out.sort(key=lambda t: (abs(t[0]) + abs(t[1]), t))
    return out


def sensor_xy(o: PlenopticOptics, u: NDArray, v: NDArray) -> tuple[NDArray, NDArray]:
    """Sensor-plane position (X, Y) [m] of pixel coordinates (u, v) [px] (OpenCV convention)."""
    u0, v0 = o.principal_point_px
    return (np.asarray(u, float) - u0) * o.pixel_pitch, (np.asarray(v, float) - v0) * o.pixel_pitch


def xy_to_px(o: PlenopticOptics, x: NDArray, y: NDArray) -> tuple[NDArray, NDArray]:
    """Pixel coordinates (u, v) [px] of sensor-plane positions (X, Y) [m]."""
    u0, v0 = o.principal_point_px
    return np.asarray(x) / o.pixel_pitch + u0, np.asarray(y) / o.pixel_pitch + v0


@dataclass(frozen=True, slots=True, eq=False)
class MicrolensTable:
    """Every microlens that can put light on the sensor (ids 0..n−1, sorted by row then column).

    Attributes (arrays of length n unless stated)
    ----------
    ij : (n, 2) int64             Lattice indices (i, j).
    lens_type : (n,) int64        Type 0, 1, 2.
    focal_length : (n,)           f_MLA of the lens [m].
    centre_px : (n, 2)            Lens centre projected orthogonally onto the sensor (u, v) [px].
    micro_image_centre_px : (n, 2) Micro-image centre C = M(1 + l_m/L) (u, v) [px].
    centre_camera : (n, 3)        Lens centre in the camera frame [m] (Z = −L).
    """

    ij: NDArray[np.int64]
    lens_type: NDArray[np.int64]
    focal_length: NDArray[np.float64]
    centre_px: NDArray[np.float64]
    micro_image_centre_px: NDArray[np.float64]
    centre_camera: NDArray[np.float64]
    _lookup: NDArray[np.int64]
    _i_min: int
    _j_min: int

    def __len__(self) -> int:
        return len(self.ij)

    def ids(self, i: NDArray, j: NDArray) -> NDArray[np.int64]:
        """Lens ids of lattice indices (i, j); −1 where the lens is not in the table."""
        i, j = np.asarray(i, np.int64) - self._i_min, np.asarray(j, np.int64) - self._j_min
        ok = (i >= 0) & (j >= 0) & (i < self._lookup.shape[0]) & (j < self._lookup.shape[1])
        out = np.full(np.shape(i), -1, np.int64)
        out[ok] = self._lookup[i[ok], j[ok]]
        return out


def microlens_table(o: PlenopticOptics) -> MicrolensTable:
    """The lenses whose micro-image centre lies within reach of the sensor (see :func:`lens_reach`)."""
    lat = Lattice.of(o)
    g = 1.0 + o.l_m / o.L
    cols, rows = o.resolution
    x0, y0 = sensor_xy(o, -0.5, -0.5)
    x1, y1 = sensor_xy(o, cols - 0.5, rows - 0.5)
    margin = lens_reach(o) * g + o.pixel_pitch
    # the box of micro-image centres, mapped into the MLA plane (divide by g)
    bx = np.array([x0 - margin, x1 + margin]) / g
    by = np.array([y0 - margin, y1 + margin]) / g
    ci, cj = lat.coords(*np.meshgrid(bx, by))
    i_range = range(int(np.floor(ci.min())) - 1, int(np.ceil(ci.max())) + 2)
    j_range = range(int(np.floor(cj.min())) - 1, int(np.ceil(cj.max())) + 2)
    I, J = np.meshgrid(np.array(i_range), np.array(j_range), indexing="ij")
    mx, my = lat.centre(I, J)
    keep = (mx * g >= x0 - margin) & (mx * g <= x1 + margin) & (my * g >= y0 - margin) & (my * g <= y1 + margin)
    I, J, mx, my = I[keep], J[keep], mx[keep], my[keep]
    order = np.lexsort((mx, my))
    I, J, mx, my = I[order], J[order], mx[order], my[order]
    t = lat.lens_type(I, J, o.n_types)
    lookup = np.full((len(i_range), len(j_range)), -1, np.int64)
    lookup[I - i_range.start, J - j_range.start] = np.arange(len(I))
    cu, cv = xy_to_px(o, mx, my)
    mu, mv = xy_to_px(o, mx * g, my * g)
    return MicrolensTable(
        ij=np.stack([I, J], axis=1),
        lens_type=t,
        focal_length=np.asarray(o.f_MLA, float)[t],
        centre_px=np.stack([cu, cv], axis=1),
        micro_image_centre_px=np.stack([mu, mv], axis=1),
        centre_camera=np.stack([mx, my, np.full_like(mx, -o.L)], axis=1),
        _lookup=lookup,
        _i_min=i_range.start,
        _j_min=j_range.start,
    )


def principal_rays_camera(o: PlenopticOptics, table: MicrolensTable, rows: slice | None = None) -> dict[str, NDArray]:
    """Principal ("corresponding") rays of the pixel centres of ``rows``, in the camera frame.

    Returns
    -------
    dict of arrays of shape (n_rows, cols[, 3])
        ``origin`` [m] (on the main-lens plane), ``direction`` (unit, towards the scene),
        ``valid`` (bool: the ray passes the main-lens stop and its lens is in the table),
        ``lens_id`` (int64, −1 where none).
    """
    cols, nrows = o.resolution
    rows = rows or slice(0, nrows)
    v, u = np.mgrid[rows, 0:cols].astype(float)
    x, y = sensor_xy(o, u, v)
    s = o.L / (o.L + o.l_m)
    lat = Lattice.of(o)
    i, j = lat.nearest(x * s, y * s)
    lens_id = table.ids(i, j)
    mx, my = lat.centre(i, j)
    ux, uy = (mx - x) / o.l_m, (my - y) / o.l_m  # slopes from the pixel through the lens centre
    hx, hy = mx + o.L * ux, my + o.L * uy
    valid = inside_main_aperture(o, hx, hy) & (lens_id >= 0)
    dx, dy = ux - hx / o.f_main, uy - hy / o.f_main
    norm = np.sqrt(dx * dx + dy * dy + 1.0)
    origin = np.stack([hx, hy, np.zeros_like(hx)], axis=-1)
    direction = np.stack([dx / norm, dy / norm, 1.0 / norm], axis=-1)
    return {"origin": origin, "direction": direction, "valid": valid, "lens_id": lens_id}


@dataclass(frozen=True, slots=True, eq=False)
class ImagePoints:
    """All corresponding image points of a set of 3-D points.

    Attributes (arrays of length m, one entry per image point)
    ----------
    point_index : int64   Index of the 3-D point.
    lens_id : int64       Microlens producing it (row of the :class:`MicrolensTable`).
    position_px : (m, 2)  Sub-pixel position (u, v) [px], OpenCV convention.
    in_own_micro_image : bool
                          False where it falls into a neighbour's micro-image cell (crosstalk).
    chief_ray_passes : bool
                          Whether the ray through the lens centre passes the stop; where not, only
                          part of the lens aperture sees the point (a dimmer spot, still at this
                          position when in focus).
    unclipped : bool      Whether the cone of light of the point covers the whole lens aperture (the
                          spot is then complete and centred on ``position_px`` in or out of focus).
    S_v : (n,)            Per 3-D point: signed distance MLA – its virtual image [m] (NaN behind the lens).
    virtual_point : (n, 3) Per 3-D point: its main-lens image V in the camera frame [m].
    """

    point_index: NDArray[np.int64]
    lens_id: NDArray[np.int64]
    position_px: NDArray[np.float64]
    in_own_micro_image: NDArray[np.bool_]
    chief_ray_passes: NDArray[np.bool_]
    unclipped: NDArray[np.bool_]
    S_v: NDArray[np.float64]
    virtual_point: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.point_index)


def project_camera(o: PlenopticOptics, table: MicrolensTable, points: NDArray, *, chunk: int = 4096) -> ImagePoints:
    """All image points of camera-frame points (n, 3) [m] (see the module docstring)."""
    P = np.atleast_2d(np.asarray(points, float))
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3) [m]; got {np.shape(points)}")
    a = P[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        b = np.where(a > 0, 1.0 / (1.0 / o.f_main - 1.0 / a), np.nan)
        V = np.stack([-b / a * P[:, 0], -b / a * P[:, 1], -b], axis=1)
        S_v = o.L - b
    lat = Lattice.of(o)
    cols, rows = o.resolution
    R = o.D / 2
    s_home = o.L / (o.L + o.l_m)
    out_p, out_l, out_xy, out_own, out_chief, out_full = [], [], [], [], [], []
    ok_pts = np.nonzero(np.isfinite(S_v) & (np.abs(S_v) > 1e-12) & np.isfinite(b) & (b != 0))[0]
    for start in range(0, len(ok_pts), chunk):
        idx = ok_pts[start : start + chunk]
        Vx, Vy, bb, sv = V[idx, 0], V[idx, 1], b[idx], S_v[idx]
        # lenses whose aperture meets the cone from the stop to V: the cone cuts the MLA plane in the stop
        # scaled by −S_v/b about V L/b, so |M − V L/b| <= (D/2)|S_v/b| + d/2 bounds them
        cx, cy = Vx * o.L / bb, Vy * o.L / bb
        scale = np.abs(sv / bb)
        rad = R * scale + o.d / 2
        fi, fj = lat.coords(cx, cy)
        span = int(np.ceil(_INDEX_PER_METRIC * np.max(rad) / o.p)) + 2
        i0, j0 = np.rint(fi).astype(np.int64), np.rint(fj).astype(np.int64)
        beta = o.l_m / sv
        for di in range(-span, span + 1):
            for dj in range(-span, span + 1):
                i, j = i0 + di, j0 + dj
                mx, my = lat.centre(i, j)
                near = np.hypot(mx - cx, my - cy) <= rad * (1 + 1e-9)
                if not np.any(near):
                    continue
                # the line from V through the lens centre, extended back to the main-lens plane
                hx, hy = Vx - bb / sv * (mx - Vx), Vy - bb / sv * (my - Vy)
                lit = distance_to_main_aperture(o, hx, hy) * scale <= o.d / 2
                xs, ys = mx + beta * (mx - Vx), my + beta * (my - Vy)
                u, v = xy_to_px(o, xs, ys)
                keep = near & lit & (u >= -0.5) & (u <= cols - 0.5) & (v >= -0.5) & (v <= rows - 0.5)
                if not np.any(keep):
                    continue
                lid = table.ids(i[keep], j[keep])
                hi, hj = lat.nearest(xs[keep] * s_home, ys[keep] * s_home)
                found = lid >= 0
                out_p.append(idx[keep][found])
                out_l.append(lid[found])
                out_xy.append(np.stack([u[keep][found], v[keep][found]], axis=1))
                out_own.append(((hi == i[keep]) & (hj == j[keep]))[found])
                out_chief.append(inside_main_aperture(o, hx[keep], hy[keep])[found])
                out_full.append((depth_inside_main_aperture(o, hx[keep], hy[keep]) * scale[keep] >= o.d / 2)[found])
    if out_p:
        pi, li = np.concatenate(out_p), np.concatenate(out_l)
        xy, own = np.concatenate(out_xy), np.concatenate(out_own)
        chief, full = np.concatenate(out_chief), np.concatenate(out_full)
        order = np.lexsort((li, pi))
        pi, li, xy, own, chief, full = pi[order], li[order], xy[order], own[order], chief[order], full[order]
    else:
        pi = li = np.zeros(0, np.int64)
        xy, own, chief, full = np.zeros((0, 2)), np.zeros(0, bool), np.zeros(0, bool), np.zeros(0, bool)
    return ImagePoints(
        point_index=pi,
        lens_id=li,
        position_px=xy,
        in_own_micro_image=own,
        chief_ray_passes=chief,
        unclipped=full,
        S_v=np.where(np.isfinite(S_v), S_v, np.nan),
        virtual_point=V,
    )
