"""The tomography's grid, ray–voxel path lengths and the plenoptic system matrix.

Oracles: closed forms (axis-parallel rays, the chord of a ray through a box by the slab method); an independent
implementation of the traversal, Amanatides & Woo's (1987) incremental voxel walk, one ray at a time in plain
Python (``_walk``); for the plenoptic rays, the camera's own ``principal_rays`` and the thin-lens conjugate
(every ray of a pixel's cone passes through the object point the microlens and main lens image the pixel on).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from pyrosynth.recon.plenoptic_camera import CalibratedPlenopticCamera, MicrolensArray, PlenopticIntrinsics
from pyrosynth.recon.tomography import (
    ReconGrid,
    average_by_row,
    nnz_upper_bound,
    pixel_bins,
    pixel_rays,
    plenoptic_system_matrix,
    ray_voxel_matrix,
)


def _walk(o, d, lo, hi, n):
    """Amanatides & Woo (1987): step from voxel to voxel, each step to the nearest boundary; {voxel: length}."""
    h = (hi - lo) / n
    t0 = np.where(d != 0, (lo - o) / np.where(d != 0, d, 1), -np.inf)
    t1 = np.where(d != 0, (hi - o) / np.where(d != 0, d, 1), np.inf)
    t_in = max(np.max(np.minimum(t0, t1)), 0.0)
    t_out = np.min(np.maximum(t0, t1))
    out: dict[int, float] = {}
    if t_out <= t_in or np.any((d == 0) & ((o < lo) | (o > hi))):
        return out
    p = o + (t_in + 1e-13) * d
    ijk = np.clip(np.floor((p - lo) / h).astype(int), 0, n - 1)
    step = np.sign(d).astype(int)
    nxt = np.where(d > 0, lo + (ijk + 1) * h, lo + ijk * h)
    t_max = np.where(d != 0, (nxt - o) / np.where(d != 0, d, 1), np.inf)
    t_delta = np.where(d != 0, h / np.abs(np.where(d != 0, d, 1)), np.inf)
    t = t_in
    while True:
        a = int(np.argmin(t_max))
        t_next = min(t_max[a], t_out)
        key = int((ijk[2] * n[1] + ijk[1]) * n[0] + ijk[0])
        out[key] = out.get(key, 0.0) + (t_next - t)
        if t_max[a] >= t_out:
            return out
        t = t_max[a]
        ijk[a] += step[a]
        t_max[a] += t_delta[a]
        if not 0 <= ijk[a] < n[a]:
            return out


def _chord(o, d, lo, hi):
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (lo - o) / d, (hi - o) / d
    t_in = np.maximum(np.nanmax(np.minimum(t0, t1), axis=1), 0)
    t_out = np.nanmin(np.maximum(t0, t1), axis=1)
    return np.maximum(t_out - t_in, 0)


def test_grid_layout_and_centres():
    g = ReconGrid(bounds_min_m=(0, 0, 0), bounds_max_m=(1.0, 2.0, 3.0), shape=(3, 2, 4))
    c = g.centres()
    assert c.shape == (3, 2, 4, 3) and g.n_voxels == 24
    np.testing.assert_allclose(g.voxel_size_m, [0.25, 1.0, 1.0])
    np.testing.assert_allclose(c[2, 1, 3], [0.875, 1.5, 2.5])  # [z, y, x] -> point [x, y, z]
    for bad in (dict(shape=(0, 1, 1)), dict(bounds_max_m=(1.0, 2.0, 0.0)), dict(frame="lab")):
        with pytest.raises(ValueError):
            ReconGrid(**{"bounds_min_m": (0, 0, 0), "bounds_max_m": (1.0, 2.0, 3.0), "shape": (1, 1, 1), **bad})


def test_axis_parallel_rays_are_exact():
    g = ReconGrid(bounds_min_m=(0, 0, 0), bounds_max_m=(1.0, 2.0, 3.0), shape=(3, 2, 1))
    A = ray_voxel_matrix([[0.5, 0.5, -1.0], [0.5, 1.5, 1.5], [2.0, 0.5, 0.5]], [[0, 0, 1], [0, 0, -1], [0, 0, 1]], g)
    assert A.shape == (3, 6) and isinstance(A, sp.csr_matrix)
    np.testing.assert_array_equal(A.toarray()[0], [1, 0, 1, 0, 1, 0])  # voxels (iz, 0, 0), iz = 0, 1, 2
    np.testing.assert_allclose(A.toarray()[1], [0, 1, 0, 0.5, 0, 0])  # from its origin inside the box backwards
    assert A[2].nnz == 0  # misses: an empty row


def test_path_lengths_equal_an_incremental_voxel_walk():
    rng = np.random.default_rng(3)
    lo, hi, n = np.array([-0.01, -0.02, 0.28]), np.array([0.012, 0.015, 0.33]), np.array([7, 5, 11])
    g = ReconGrid(bounds_min_m=lo, bounds_max_m=hi, shape=tuple(n[::-1]))
    o = rng.uniform(-0.05, 0.05, (300, 3)) * [1, 1, 0] + [0, 0, 0.2]
    tgt = rng.uniform(lo - 0.005, hi + 0.005, (300, 3))
    d = tgt - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o[:20, 0] = rng.uniform(lo[0], hi[0], 20)
    d[:20, 0] = 0.0  # some rays in a plane of constant x inside the grid: one axis never crossed
    d[:20] /= np.linalg.norm(d[:20], axis=1, keepdims=True)
    A = ray_voxel_matrix(o, d, g, dtype=np.float64)
    hits = 0
    for i in range(len(o)):
        ref = _walk(o[i], d[i], lo, hi, n)
        row = A.getrow(i)
        got = dict(zip(row.indices.tolist(), row.data.tolist()))
        ref = {k: v for k, v in ref.items() if v > 1e-14}
        assert set(got) == set(ref)
        for k, v in ref.items():
            assert got[k] == pytest.approx(v, rel=1e-9, abs=1e-15)  # float64 round-off of t differences
        hits += bool(ref)
    assert hits > 200
    np.testing.assert_allclose(np.asarray(A.sum(axis=1)).ravel(), _chord(o, d, lo, hi), rtol=1e-12, atol=1e-15)
    n_hit, bound = nnz_upper_bound(o, d, g)
    assert n_hit == np.sum(np.diff(A.indptr) > 0) and A.nnz <= bound <= 3 * A.nnz  # an upper bound, not a loose one


def test_float32_weights_and_row_grouping():
    rng = np.random.default_rng(4)
    g = ReconGrid(bounds_min_m=(0, 0, 0), bounds_max_m=(1.0, 1.0, 1.0), shape=(4, 4, 4))
    o = np.column_stack([rng.uniform(0, 1, (50, 2)), np.full(50, -1.0)])
    d = np.column_stack([rng.normal(0, 0.1, (50, 2)), np.ones(50)])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    A64 = ray_voxel_matrix(o, d, g, dtype=np.float64)
    A32 = ray_voxel_matrix(o, d, g)
    assert A32.dtype == np.float32 and A32.indices.dtype == np.int32
    np.testing.assert_allclose(A32.toarray(), A64.toarray(), rtol=1e-6)  # float32 rounding
    rows = np.arange(50) // 5
    w = rng.uniform(0.5, 2.0, 50)
    G = ray_voxel_matrix(o, d, g, weights=w, rows=rows, n_rows=12, dtype=np.float64)
    ref = sp.csr_matrix((w, (rows, np.arange(50))), shape=(12, 50)) @ A64
    assert G.shape == (12, 64)
    np.testing.assert_allclose(G.toarray(), ref.toarray(), rtol=1e-12, atol=1e-15)
    gaps = 2 * np.arange(50) + 1  # one ray per row, rows increasing with empty rows between (the direct CSR path)
    H = ray_voxel_matrix(o, d, g, weights=w, rows=gaps, n_rows=102, dtype=np.float64)
    ref = sp.csr_matrix((w, (gaps, np.arange(50))), shape=(102, 50)) @ A64
    np.testing.assert_allclose(H.toarray(), ref.toarray(), rtol=1e-12, atol=1e-15)
    assert H.has_sorted_indices


def test_bad_rays_are_refused():
    g = ReconGrid(bounds_min_m=(0, 0, 0), bounds_max_m=(1.0, 1.0, 1.0), shape=(1, 1, 1))
    with pytest.raises(ValueError, match="unit"):
        ray_voxel_matrix([[0, 0, 0]], [[0, 0, 2.0]], g)
    with pytest.raises(ValueError, match="shape"):
        ray_voxel_matrix([[0, 0, 0]], [[0, 0, 1.0], [0, 0, 1.0]], g)


# -- the plenoptic camera ---------------------------------------------------------------------------------------


def _camera(resolution=(160, 120)):
    from pyrosynth.sim.plenoptic.geometry import microlens_table
    from pyrosynth.sim.plenoptic.optics import PlenopticOptics, preset_parameters

    p = {**preset_parameters("r29_like"), "resolution": resolution, "f_main": 0.04662040636119636}
    p.pop("principal_point_px")
    o = PlenopticOptics(**p)
    table = microlens_table(o)
    intr = PlenopticIntrinsics(
        pixel_pitch=o.pixel_pitch, f=o.f_main, L=o.L, l_m=o.l_m, principal_point_px=o.principal_point_px
    )
    mla = MicrolensArray(
        micro_image_centres_px=table.micro_image_centre_px,
        micro_image_radius_px=o.D * o.l_m / o.L / 2 / o.pixel_pitch,
        pitch_px=o.p * (1 + o.l_m / o.L) / o.pixel_pitch,
        layout=o.mla_layout,
        lens_type=table.lens_type,
    )
    return CalibratedPlenopticCamera(intrinsics=intr, mla=mla, resolution=resolution), o


def test_principal_rays_equal_the_cameras():
    cam, _ = _camera()
    ref = cam.principal_rays()
    v, u = np.mgrid[0:120, 0:160]
    uv = np.column_stack([u.ravel(), v.ravel()]).astype(float)
    rays = pixel_rays(cam, uv)
    keep = ref["valid"].ravel()
    np.testing.assert_array_equal(rays["pixel"], np.flatnonzero(keep))
    np.testing.assert_allclose(rays["origin"], ref["origin"].reshape(-1, 3)[keep], rtol=0, atol=1e-15)
    np.testing.assert_allclose(rays["direction"], ref["direction"].reshape(-1, 3)[keep], rtol=0, atol=1e-14)


def test_cone_rays_meet_at_the_pixels_conjugate_point():
    cam, o = _camera()
    intr = cam.intrinsics
    uv = np.array([[80.0, 60.0], [41.0, 77.0], [120.0, 30.0]])
    rays = pixel_rays(cam, uv, rays_per_pixel=64, microlens_focal_lengths_m=o.f_MLA)
    _, k = cam.mla.nearest(uv)
    M = intr.lens_centres_px(cam.mla.micro_image_centres_px[k])
    for i in range(len(uv)):
        sel = rays["pixel"] == i
        assert sel.sum() >= 8
        xs, ms = -(uv[i] - intr.pp) * intr.pixel_pitch, -(M[i] - intr.pp) * intr.pixel_pitch
        f_m = o.f_MLA[cam.mla.lens_type[k[i]]]
        a = 1.0 / (1.0 / f_m - 1.0 / intr.l_m)  # the microlens's image of the pixel, in front of the MLA (a > 0)
        P1 = ms + (ms - xs) * a / intr.l_m  # lateral, at z = −L + a
        s = 1.0 / (1.0 / intr.f - 1.0 / (intr.L - a))  # the main lens's image of it, at z = s
        P = np.array([*(-P1 * s / (intr.L - a)), s])
        org, dirn = rays["origin"][sel], rays["direction"][sel]
        v = P - org
        dist = np.linalg.norm(v - np.sum(v * dirn, axis=1)[:, None] * dirn, axis=1)
        assert dist.max() < 1e-9 * abs(s)  # float64 round-off (thin lenses image exactly in slope space)
    stop = cam.mla.micro_image_radius_px * intr.pixel_pitch * intr.L / intr.l_m
    assert np.all(np.hypot(*rays["origin"][:, :2].T) <= stop * (1 + 1e-12))


def test_plenoptic_matrix_rows_are_chords_and_bins_average_pixels():
    cam, _ = _camera()
    lo, hi = np.array([-0.004, -0.003, 0.50]), np.array([0.004, 0.003, 0.54])
    g = ReconGrid(bounds_min_m=lo, bounds_max_m=hi, shape=(8, 6, 8))
    A, row_px, prow = plenoptic_system_matrix(cam, g, dtype=np.float64, return_pixel_rows=True)
    assert A.shape[1] == 384 and A.shape[0] == len(row_px) > 1000
    assert np.all(np.diff(A.indptr) > 0)  # only rows that hit the grid
    rays = pixel_rays(cam, row_px)
    np.testing.assert_allclose(
        np.asarray(A.sum(axis=1)).ravel(), _chord(rays["origin"], rays["direction"], lo, hi), rtol=1e-12
    )
    v, u = np.mgrid[0:120, 0:160]
    np.testing.assert_array_equal(row_px, np.column_stack([u.ravel(), v.ravel()])[prow >= 0])
    # binning 2: each row the mean of its pixels' rows (those with a ray)
    B, bin_px, brow = plenoptic_system_matrix(
        cam, g, binning=2, dtype=np.float64, drop_empty=False, return_pixel_rows=True
    )
    A_all, _, arow = plenoptic_system_matrix(cam, g, dtype=np.float64, drop_empty=False, return_pixel_rows=True)
    used = arow >= 0
    P = sp.csr_matrix((np.ones(used.sum()), (brow[used], arow[used])), shape=(B.shape[0], A_all.shape[0]))
    P = sp.diags(1.0 / np.asarray(P.sum(axis=1)).ravel()) @ P
    np.testing.assert_allclose(B.toarray(), (P @ A_all).toarray(), rtol=1e-12, atol=1e-18)
    x = np.random.default_rng(0).uniform(1, 2, 120 * 160)
    np.testing.assert_allclose(average_by_row(x, brow, B.shape[0]), P @ x[used], rtol=1e-12)
    # a CFA subset (the R sites of RGGB: even rows, even columns) gives that subset's rows
    mask = np.zeros((120, 160), bool)
    mask[0::2, 0::2] = True
    R, r_px = plenoptic_system_matrix(cam, g, pixels=mask)
    assert np.all(r_px % 2 == 0) and R.shape[0] < A.shape[0] / 3


def test_world_grid_uses_the_pose():
    cam, _ = _camera()
    t = np.array([0.001, -0.002, 0.01])
    posed = cam.with_pose(np.eye(3), t)  # x_cam = X + t
    g_cam = ReconGrid(bounds_min_m=(-0.004, -0.003, 0.50), bounds_max_m=(0.004, 0.003, 0.54), shape=(4, 3, 4))
    g_world = ReconGrid(
        bounds_min_m=np.array(g_cam.bounds_min_m) - t,
        bounds_max_m=np.array(g_cam.bounds_max_m) - t,
        shape=(4, 3, 4),
        frame="world",
    )
    A, pa = plenoptic_system_matrix(cam, g_cam, dtype=np.float64)
    B, pb = plenoptic_system_matrix(posed, g_world, dtype=np.float64)
    np.testing.assert_array_equal(pa, pb)
    np.testing.assert_allclose(A.toarray(), B.toarray(), rtol=1e-9, atol=1e-15)


def test_pixel_bins():
    row, centre = pixel_bins([[0, 0], [1, 1], [2, 0], [3, 1], [0, 2]], 2)
    np.testing.assert_array_equal(row, [0, 0, 1, 1, 2])
    np.testing.assert_allclose(centre, [[0.5, 0.5], [2.5, 0.5], [0, 2]])
