"""Plenoptic geometry: lattice, stop, principal rays, project(), and the sensor kernel's rays.

Oracles: brute-force nearest neighbours; a ray-casting point-in-polygon test; the
thin-lens conjugate equations (calibration paper eqs. 21–22) applied step by step;
an independent forward ray trace from object points through the stop, the main lens
and the MLA (NumPy), against the backward model (project, principal rays, the
Dr.Jit sensor kernel).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pyrosynth.sim.physics.spectral import load_band_set
from pyrosynth.sim.plenoptic.camera import PlenopticCamera
from pyrosynth.sim.plenoptic.geometry import (
    Lattice,
    inside_main_aperture,
    microlens_table,
    principal_rays_camera,
    project_camera,
    sensor_xy,
    xy_to_px,
)
from pyrosynth.sim.plenoptic.optics import PlenopticOptics, preset_parameters

BASE = dict(
    resolution=(384, 320),
    pixel_pitch=2.24e-6,
    f_main=35e-3,
    focus_distance=0.3,
    l_m=0.28e-3,
    p=100e-6,
    f_MLA=(0.42e-3,),
)
CASES = {
    "hex-pentagon-3types": dict(
        BASE,
        f_MLA=(0.42e-3, 0.56e-3, 0.35e-3),
        main_aperture_sides=5,
        main_aperture_rotation_deg=-90.0,
        mla_rotation_deg=7.0,
        mla_offset=(13e-6, -4e-6),
    ),
    "rect-circle": dict(BASE, mla_layout="rectangular"),
    "keplerian": dict(BASE, f_MLA=(0.2e-3,), mla_rotation_deg=-3.0),  # S_v > 0: image in front of the MLA
}


def optics(name: str) -> PlenopticOptics:
    return PlenopticOptics(**CASES[name])


def conjugate(o: PlenopticOptics, x: np.ndarray, m: np.ndarray, f: float) -> np.ndarray:
    """Object-space point (camera frame) imaged at sensor point x through the lens centred at m (eqs. 21–22)."""
    s_img = 1.0 / (1.0 / f - 1.0 / o.l_m)  # microlens: object distance l_m behind, image s' in front
    x1 = m - s_img / o.l_m * (x - m)  # x'/x = −s'/s
    s_main = o.L - s_img  # that image seen from the main lens (image side)
    a = 1.0 / (1.0 / o.f_main - 1.0 / s_main)
    return np.array([*(-a / s_main * x1), a])


def forward_trace(o: PlenopticOptics, P: np.ndarray, n: int, rng: np.random.Generator):
    """Rays from camera-frame point P through uniform points of the stop, the main lens and the MLA.

    Returns lattice indices (i, j) of the lens each ray enters (−huge where it misses every
    lens aperture) and the sensor position (x, y) [m] where it lands.
    """
    R = o.D / 2
    r, t = R * np.sqrt(rng.random(n)), 2 * np.pi * rng.random(n)
    h = np.stack([r * np.cos(t), r * np.sin(t)], axis=1)
    h = h[inside_main_aperture(o, h[:, 0], h[:, 1])]
    s = (h - P[:2]) / P[2]  # slope per unit length towards the sensor (−Z): from P to h
    s = s - h / o.f_main  # main lens, slope convention "per unit length travelled"
    q = h + o.L * s  # MLA plane
    lat = Lattice.of(o)
    i, j = lat.nearest(q[:, 0], q[:, 1])
    mx, my = lat.centre(i, j)
    inside = np.hypot(q[:, 0] - mx, q[:, 1] - my) <= o.d / 2
    f = np.asarray(o.f_MLA)[lat.lens_type(i, j, o.n_types)]
    s2 = s - (q - np.stack([mx, my], axis=1)) / f[:, None]
    land = q + o.l_m * s2
    return i[inside], j[inside], land[inside]


@pytest.mark.parametrize("name", CASES)
def test_nearest_lens_is_brute_force_nearest(name):
    o = optics(name)
    lat = Lattice.of(o)
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-4e-4, 4e-4, (2, 2000))
    i, j = lat.nearest(x, y)
    I, J = np.meshgrid(np.arange(-12, 13), np.arange(-12, 13), indexing="ij")
    mx, my = lat.centre(I.ravel(), J.ravel())
    d2 = (x[:, None] - mx) ** 2 + (y[:, None] - my) ** 2
    best = d2.argmin(axis=1)
    np.testing.assert_array_equal(i, I.ravel()[best])
    np.testing.assert_array_equal(j, J.ravel()[best])


def point_in_polygon(px, py, vx, vy):
    """Even–odd ray casting (independent of the half-plane test under test)."""
    inside = np.zeros(px.shape, bool)
    n = len(vx)
    for k in range(n):
        x1, y1, x2, y2 = vx[k], vy[k], vx[(k + 1) % n], vy[(k + 1) % n]
        crosses = (y1 > py) != (y2 > py)
        xint = x1 + (py - y1) * (x2 - x1) / (y2 - y1 + 1e-300)
        inside ^= crosses & (px < xint)
    return inside


@pytest.mark.parametrize("sides, rot", [(5, -90.0), (6, 10.0), (3, 0.0)])
def test_polygon_stop_against_ray_casting_and_drjit_twin(mi, sides, rot):
    from pyrosynth.sim.mitsuba.plugins.plenoptic_sensor import inside_stop

    o = PlenopticOptics(**dict(BASE, main_aperture_sides=sides, main_aperture_rotation_deg=rot))
    R = o.D / 2
    ang = math.radians(rot) + 2 * math.pi * np.arange(sides) / sides
    rng = np.random.default_rng(2)
    hx, hy = rng.uniform(-1.1 * R, 1.1 * R, (2, 20000))
    ours = inside_main_aperture(o, hx, hy)
    np.testing.assert_array_equal(ours, point_in_polygon(hx, hy, R * np.cos(ang), R * np.sin(ang)))
    twin = np.asarray(inside_stop(o, mi.Float(hx / o.p), mi.Float(hy / o.p), o.p))
    # float32: points within 1e-6 R of an edge may fall either way
    apothem = R * math.cos(math.pi / sides)
    normals = ang + math.pi / sides
    margin = np.min([np.abs(apothem - (hx * np.cos(t) + hy * np.sin(t))) for t in normals], axis=0)
    edge = margin < 1e-6 * R
    np.testing.assert_array_equal(twin[~edge], ours[~edge])
    assert 0.2 < ours.mean() < 0.9 and edge.mean() < 1e-3  # both outcomes occur; few points at edges


@pytest.mark.parametrize("name", CASES)
def test_conjugate_points_project_back_to_their_pixel(name):
    """The object point imaged at pixel x through lens k (thin-lens eqs. 21–22) projects to x via k."""
    o = optics(name)
    table = microlens_table(o)
    rng = np.random.default_rng(3)
    u, v = rng.uniform(40, 280, (2, 40))
    x = np.stack(sensor_xy(o, u, v), axis=1)
    lat = Lattice.of(o)
    s = o.L / (o.L + o.l_m)
    i, j = lat.nearest(x[:, 0] * s, x[:, 1] * s)
    mx, my = lat.centre(i, j)
    f = np.asarray(o.f_MLA)[lat.lens_type(i, j, o.n_types)]
    P = np.array([conjugate(o, x[n], np.array([mx[n], my[n]]), f[n]) for n in range(len(x))])
    proj = project_camera(o, table, P)
    ids = table.ids(i, j)
    for n in range(len(x)):
        sel = (proj.point_index == n) & (proj.lens_id == ids[n])
        # the pixel receives light through its home lens unless that lens's beam misses the stop
        if not sel.any():
            continue
        np.testing.assert_allclose(proj.position_px[sel][0], [u[n], v[n]], atol=1e-6)  # float64 round trip
    assert sum(((proj.point_index == n) & (proj.lens_id == ids[n])).any() for n in range(len(x))) >= 30


@pytest.mark.parametrize("name", CASES)
def test_principal_ray_passes_through_the_pixels_conjugate_point(name):
    o = optics(name)
    table = microlens_table(o)
    r = principal_rays_camera(o, table, slice(100, 101))
    cols = o.resolution[0]
    tid = table.lens_type[r["lens_id"][0]]
    for c in range(0, cols, 7):
        x = np.array(sensor_xy(o, c, 100))
        m = table.centre_camera[r["lens_id"][0, c], :2]
        P = conjugate(o, x, m, float(np.asarray(o.f_MLA)[tid[c]]))
        oo, d = r["origin"][0, c], r["direction"][0, c]
        miss = np.linalg.norm(np.cross(P - oo, d))
        assert miss < 1e-9 * np.linalg.norm(P)  # float64 geometry
        # its lens is the one whose micro-image centre is nearest (brute force over the table)
        d2 = np.hypot(*(table.micro_image_centre_px - [c, 100]).T)
        assert d2[r["lens_id"][0, c]] == pytest.approx(d2.min(), abs=1e-9)
    assert 0 < r["valid"].mean() < 1


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("depth", [0.3, 0.45, 0.22])
def test_project_agrees_with_a_forward_ray_trace(name, depth):
    """Forward trace from a point: the lenses it enters are project()'s lenses (for image points on the sensor);
    in focus every ray through lens k lands on x_k; out of focus the rays of an unclipped lens average to x_k."""
    o = optics(name)
    table = microlens_table(o)
    rng = np.random.default_rng(4)
    P = np.array([0.7e-3, -0.4e-3, depth])
    proj = project_camera(o, table, P[None])
    i, j, land = forward_trace(o, P, 400_000, rng)
    u, v = xy_to_px(o, land[:, 0], land[:, 1])
    cols, rows = o.resolution

    def core(pu, pv):  # well inside the sensor: spots there are whole (blur radius < 30 px here)
        return (pu > 30) & (pu < cols - 31) & (pv > 30) & (pv < rows - 31)

    lenses = {}
    for key in set(zip(i.tolist(), j.tolist())):
        sel = (i == key[0]) & (j == key[1])
        lenses[key] = (u[sel].mean(), v[sel].mean(), sel.sum())
    projected = {tuple(table.ij[k]): pos for k, pos in zip(proj.lens_id, proj.position_px)}
    traced_core = {k for k, (mu, mv, _n) in lenses.items() if core(mu, mv)}
    projected_core = {k for k, pos in projected.items() if core(*pos)}
    assert traced_core <= set(projected)
    assert projected_core <= set(lenses)
    assert len(projected_core) >= 3
    focus_plane = math.isclose(depth, o.focus_distance, rel_tol=1e-9)
    for k, pos, unclipped in zip(proj.lens_id, proj.position_px, proj.unclipped):
        sel = (i == table.ij[k, 0]) & (j == table.ij[k, 1])
        pu, pv = u[sel], v[sel]
        if focus_plane and table.lens_type[k] == 0:  # focus_distance is type 0's sharp plane
            np.testing.assert_allclose(np.c_[pu, pv], np.broadcast_to(pos, (sel.sum(), 2)), atol=1e-6)
        elif unclipped:
            sigma = np.hypot(pu.std(), pv.std()) / math.sqrt(sel.sum())
            assert np.hypot(pu.mean() - pos[0], pv.mean() - pos[1]) < 5 * sigma + 1e-6  # 5σ Monte Carlo


def test_camera_project_uses_the_pose():
    o = PlenopticOptics(**CASES["rect-circle"])
    cam = PlenopticCamera(
        name="c",
        bands=load_band_set("ingaas"),
        optics=o,
        position=(0.1, -0.2, 0.05),
        look_at=(0.0, 0.1, 0.06),
        up=(0.0, 0.0, 1.0),
    )
    P_cam = np.array([[0.4e-3, -0.2e-3, 0.3], [-0.3e-3, 0.1e-3, 0.35]])
    M = cam.to_world()
    P_world = P_cam @ M[:3, :3].T + M[:3, 3]
    np.testing.assert_allclose(cam.world_to_camera(P_world), P_cam, atol=1e-12)
    a, b = cam.project(P_world), project_camera(o, cam.microlens_table(), P_cam)
    np.testing.assert_array_equal(a.lens_id, b.lens_id)
    np.testing.assert_allclose(a.position_px, b.position_px, atol=1e-6)
    assert len(a) > 4


@pytest.mark.parametrize("name", CASES)
def test_sensor_rays_pass_through_pixel_conjugates(mi, name):
    """Every traced ray from a sensor point passes the conjugate point of that sensor point through the lens
    it entered (ideal imaging), leaves from inside the stop, and blocked samples weigh 0."""
    o = optics(name)
    sensor = mi.load_dict(
        {
            "type": "plenoptic",
            **_props(o),
            "to_world": mi.ScalarTransform4f(),
            "film": {"type": "hdrfilm", "width": o.resolution[0], "height": o.resolution[1]},
        }
    )
    table = microlens_table(o)
    lat = Lattice.of(o)
    rng = np.random.default_rng(5)
    for u, v in [(191.3, 160.2), (20.7, 300.1), (255.5, 33.3)]:
        n = 4096
        fx = np.full(n, (u + 0.5) / o.resolution[0], np.float32)
        fy = np.full(n, (v + 0.5) / o.resolution[1], np.float32)
        ap = rng.random((2, n)).astype(np.float32)
        ray, w = sensor.sample_ray_geometric(mi.Point2f(fx, fy), mi.Point2f(ap[0], ap[1]))
        w = np.asarray(w)
        O = np.stack([np.asarray(ray.o[k]) for k in range(3)], axis=1).astype(float)
        D = np.stack([np.asarray(ray.d[k]) for k in range(3)], axis=1).astype(float)
        x = np.array(sensor_xy(o, u, v))
        s = o.L / (o.L + o.l_m)
        i0, j0 = lat.nearest(np.array([x[0] * s]), np.array([x[1] * s]))
        P = []
        for di in range(-3, 4):
            for dj in range(-3, 4):
                ii, jj = i0[0] + di, j0[0] + dj
                m = np.array(lat.centre(ii, jj))
                P.append(conjugate(o, x, m, float(np.asarray(o.f_MLA)[lat.lens_type(ii, jj, o.n_types)])))
        P = np.array(P)
        lit = w > 0
        assert lit.sum() > 100 and (w >= 0).all()
        miss = np.linalg.norm(np.cross(P[None] - O[lit, None], D[lit, None]), axis=-1).min(axis=1)
        assert np.all(miss < 2e-6 * np.linalg.norm(P, axis=1).max())  # float32 kernel (~1e-7) over 0.3 m
        assert inside_main_aperture(o, O[lit, 0] * (1 - 1e-6), O[lit, 1] * (1 - 1e-6)).all()  # float32 slack
        assert np.all(np.abs(O[:, 2]) < 1e-9) and np.all(D[lit, 2] > 0)
    assert len(table) > 0


def _props(o):
    from pyrosynth.sim.mitsuba.plugins.plenoptic_sensor import optics_properties

    return optics_properties(o)


@pytest.mark.parametrize("name", CASES)
def test_sensor_principal_ray_is_the_numpy_principal_ray(mi, name):
    """The plugin's Dr.Jit ``principal_ray`` (float32) against :func:`principal_rays_camera` (float64), every pixel,
    in world coordinates of a posed camera."""
    from pyrosynth.sim.plenoptic.geometry import depth_inside_main_aperture

    o = optics(name)
    cam = PlenopticCamera(
        name="c",
        bands=load_band_set("rgb_raytrix"),
        optics=o,
        position=(0.01, -0.3, 0.02),
        look_at=(0.0, 0.0, 0.0),
        up=(0.1, 0.0, 1.0),
    )
    sensor = mi.load_dict(cam.mitsuba_dict())
    cols, rows = o.resolution
    v, u = np.mgrid[0:rows, 0:cols]
    fx, fy = ((u.ravel() + 0.5) / cols).astype(np.float32), ((v.ravel() + 0.5) / rows).astype(np.float32)
    ray, valid = sensor.principal_ray(mi.Point2f(fx, fy))
    O = np.asarray(ray.o, dtype=float).reshape(3, -1).T
    D = np.asarray(ray.d, dtype=float).reshape(3, -1).T
    ref = cam.principal_rays()
    ok = ref["valid"].ravel()
    np.testing.assert_allclose(O, ref["origin"].reshape(-1, 3), atol=2e-8 + 1e-6 * o.D)  # float32 on the lens plane
    np.testing.assert_allclose(D, ref["direction"].reshape(-1, 3), atol=1e-6)  # float32 unit vectors
    # validity agrees except where the ray grazes the stop's edge within float32 round-off
    local = (ref["origin"].reshape(-1, 3) - cam.position) @ cam.to_world()[:3, :3]
    edge = np.abs(depth_inside_main_aperture(o, local[:, 0], local[:, 1])) < 1e-6 * o.D
    assert np.array_equal(np.asarray(valid)[~edge], ok[~edge])
    assert 0 < ok.mean() < 1


def test_raytrix_preset_table_covers_sensor():
    o = PlenopticOptics(**{**preset_parameters("raytrix_r8_like"), "resolution": (480, 270)})
    table = microlens_table(o)
    cols, rows = o.resolution
    c = table.micro_image_centre_px
    assert c[:, 0].min() < 0 and c[:, 0].max() > cols - 1 and c[:, 1].min() < 0 and c[:, 1].max() > rows - 1
    np.testing.assert_array_equal(np.bincount(table.lens_type, minlength=3) > len(table) // 4, True)
    # ids are rows of the table and the lookup inverts them
    np.testing.assert_array_equal(table.ids(table.ij[:, 0], table.ij[:, 1]), np.arange(len(table)))


def test_sampling_regions_hold_the_lens_stop_overlap(mi):
    """The Dr.Jit proposal of each candidate lens (smaller disk or bounding rectangle of the overlap) contains
    every point of the overlap of the lens disk and the stop's disk (else the estimator would be biased)."""
    from pyrosynth.sim.mitsuba.plugins.plenoptic_sensor import _overlap_proposal

    rng = np.random.default_rng(6)
    n = 3000
    a = 0.5
    b = rng.uniform(0.1, 3.0, n)
    cx, cy = rng.uniform(-3.0, 3.0, (2, n))
    prop = [np.asarray(v) for v in _overlap_proposal(a, mi.Float(b), mi.Float(cx), mi.Float(cy))]
    use_disk, dcx, dcy, rad, ex, ey, lo, hi, w, area = prop
    pts = rng.uniform(-1, 1, (400, 2)) * np.maximum(a, 1e-9)  # candidate points of the lens disk's square
    for k in range(n):
        p = pts[(np.hypot(*pts.T) <= a) & (np.hypot(pts[:, 0] - cx[k], pts[:, 1] - cy[k]) <= b[k])]
        if len(p) == 0:
            continue
        assert area[k] > 0
        if use_disk[k] > 0.5:
            inside = np.hypot(p[:, 0] - dcx[k], p[:, 1] - dcy[k]) <= rad[k] * (1 + 1e-5)
        else:
            along, across = p @ [ex[k], ey[k]], p @ [-ey[k], ex[k]]
            inside = (along >= lo[k] - 1e-5) & (along <= hi[k] + 1e-5) & (np.abs(across) <= w[k] + 1e-5)
        assert inside.all()  # float32 kernel: 1e-5 slack
        overlap = np.pi * min(a, b[k]) ** 2 if np.hypot(cx[k], cy[k]) + min(a, b[k]) <= max(a, b[k]) else None
        if overlap is not None:
            assert area[k] == pytest.approx(overlap, rel=1e-5)  # containment: the smaller disk itself
