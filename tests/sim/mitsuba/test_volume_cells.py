"""The emissive grid's ``quadrature = "cells"`` rule against an independent ray integration.

Oracle: NumPy/SciPy in float64. The ray is cut at every plane of voxel centres (where the trilinear field
has its kinks), κ and T come from ``scipy.ndimage.map_coordinates`` (order 1, values at voxel centres, clamped),
and each piece is integrated with 8-point Gauss–Legendre, the optical depth to each node with its own 8-point
rule: exact for the cubic κ of a trilinear cell, and converged for the smooth B(T(s)) e^(−τ(s)) on each piece.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial.legendre import leggauss
from scipy.ndimage import map_coordinates

from pyrosynth.sim.mitsuba.plugins.emissive_grid import lattice_macrocell_max, soot_spectral_factor
from pyrosynth.sim.physics import radiometry as rad

LO = np.array([-0.01, -0.012, -0.008])
SIZE = np.array([0.02, 0.024, 0.016])
LAMBDAS = np.array([450e-9, 550e-9, 650e-9, 900e-9])
#: κ_λ per unit soot volume fraction at LAMBDAS [m⁻¹] (E(m) = 0.26, α = 1, the plugin's defaults)
KFAC = np.array([soot_spectral_factor(float(v), 0.26, 1.0, 650e-9) for v in LAMBDAS])


def _trilinear(grid: np.ndarray, p: np.ndarray) -> np.ndarray:
    nz, ny, nx = grid.shape
    u = (p - LO) / SIZE * np.array([nx, ny, nz]) - 0.5
    return map_coordinates(grid, np.stack([u[:, 2], u[:, 1], u[:, 0]]), order=1, mode="nearest")


def _oracle(T: np.ndarray, g: np.ndarray, kfac: np.ndarray, o: np.ndarray, d: np.ndarray) -> tuple:
    """(L, τ, ∫ j e^(−τ) T ds, ∫ s j e^(−τ) ds) per wavelength along o + s d (d a unit vector)."""
    nz, ny, nx = T.shape
    n = np.array([nx, ny, nz])
    hi = LO + SIZE
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = (LO - o) / d, (hi - o) / d
    t0, t1 = max(np.nanmax(np.minimum(ta, tb)), 0.0), np.nanmin(np.maximum(ta, tb))
    zero = np.zeros(len(kfac))
    if t1 <= t0:
        return zero, zero + 1.0, zero, zero
    cuts = [t0, t1]
    for ax in range(3):
        if abs(d[ax]) > 1e-15:
            planes = LO[ax] + (np.arange(n[ax]) + 0.5) * SIZE[ax] / n[ax]
            t = (planes - o[ax]) / d[ax]
            cuts += list(t[(t > t0) & (t < t1)])
    cuts = np.unique(cuts)
    x, w = leggauss(8)
    x, w = (x + 1) / 2, w / 2
    L, LT, LS, depth = zero.copy(), zero.copy(), zero.copy(), 0.0
    for a, b in zip(cuts[:-1], cuts[1:]):
        s = a + x * (b - a)
        p = o + s[:, None] * d
        g_s, T_s = _trilinear(g, p), _trilinear(T, p)
        D = np.array([np.sum(w * (sk - a) * _trilinear(g, o + (a + x * (sk - a))[:, None] * d)) for sk in s])
        dL = (w * (b - a))[:, None] * np.exp(-kfac * (depth + D[:, None])) * kfac * g_s[:, None]
        dL *= rad.planck_radiance(LAMBDAS, T_s[:, None])
        L += dL.sum(0)
        LT += (dL * T_s[:, None]).sum(0)
        LS += (dL * s[:, None]).sum(0)
        depth += np.sum(w * (b - a) * g_s)
    return L, np.exp(-kfac * depth), LT, LS


def _oracle_rays(T: np.ndarray, g: np.ndarray, o: np.ndarray, d: np.ndarray) -> list[np.ndarray]:
    """:func:`_oracle` for each ray (o[i], d[i]): [L, τ, LT, LS], each (rays, wavelengths)."""
    return [np.array(part) for part in zip(*(_oracle(T, g, KFAC, o[i], d[i]) for i in range(len(o))))]


def _rays(rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray]:
    o = np.column_stack([rng.uniform(-0.03, 0.03, count), np.full(count, -0.06), rng.uniform(-0.03, 0.03, count)])
    d = rng.uniform(-0.35, 0.35, (count, 3)) * SIZE - o
    return o, d / np.linalg.norm(d, axis=1, keepdims=True)


def _march(
    mi,
    T: np.ndarray | float,
    g: np.ndarray | float,
    o: np.ndarray,
    d: np.ndarray,
    t_max: float | np.ndarray = 1.0,
    with_t0: bool = False,
    **params,
) -> list:
    def grid(a: np.ndarray | float):
        return a if isinstance(a, float) else mi.TensorXf(a.astype(np.float32)[..., None])

    medium = mi.load_dict(
        {
            "type": "emissive_grid",
            "absorption_model": "soot",
            "temperature": grid(T),
            "absorption": grid(g),
            "to_world": mi.ScalarTransform4f().translate(LO.tolist()).scale(SIZE.tolist()),
            **params,
        }
    )
    ray = mi.Ray3f(mi.Point3f(*(mi.Float(c) for c in o.T)), mi.Vector3f(*(mi.Float(c) for c in d.T)))
    lam = [mi.Float(float(v)) for v in LAMBDAS]
    L, tau, t0, LT, LS = medium.march_moments(ray, mi.Float(t_max), lam, mi.Bool(True))
    out = [np.stack([np.array(v, dtype=np.float64) for v in part], axis=1) for part in (L, tau, LT, LS)]
    return out + [np.array(t0, dtype=np.float64)] if with_t0 else out


def _fields(kind: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    shape = (9, 8, 7)  # (nz, ny, nx)
    if kind == "rough":  # every voxel its own T in 1200–2000 K: ln B jumps by up to 10 per voxel at 450 nm
        return 1200.0 + 800.0 * rng.random(shape), 4e-6 * rng.random(shape) * (rng.random(shape) < 0.8)
    if kind == "sparse":  # gas in a few scattered voxels only, the rest of the box empty
        return 1200.0 + 800.0 * rng.random(shape), 4e-6 * rng.random(shape) * (rng.random(shape) < 0.12)
    z, y, x = np.meshgrid(*(np.linspace(-1, 1, k) for k in shape), indexing="ij")
    r2 = x**2 + y**2 + 0.5 * z**2
    return 300.0 + 1600.0 * np.exp(-2.0 * r2), 5e-6 * np.exp(-3.0 * r2) * (r2 < 1.2)


@pytest.mark.parametrize(
    ("kind", "macrocell", "seed"),
    [("smooth", 8, 7), ("rough", 8, 7), ("rough", 8, 4), ("sparse", 2, 7), ("sparse", 3, 4), ("sparse", 8, 4)],
)
def test_cells_rule_matches_an_independent_ray_integration(mi, kind, macrocell, seed):
    """L, τ, the T-weighted and the distance-weighted emission within 5e-5 of the oracle at every wavelength
    (float32 kernel, whose floor here is 1–2e-5; the midpoint rule at its default half-voxel step is 1e-2–5e-2 off
    on the rough field); on the sparse field, small macrocells make the rays cross many of them, empty and
    occupied.  Seed 4's sparse field holds a piece where T dips inside a cell: an estimate of the change of ln B
    from the piece's ends alone missed it (1.3e-4)."""
    rng = np.random.default_rng(seed)
    T, g = _fields(kind, rng)
    o, d = _rays(rng, 12)
    ref = _oracle_rays(T, g, o, d)
    assert np.all(ref[0] > 0) and np.min(ref[1]) < 0.9  # every ray crosses gas, some of it absorbs
    ours = _march(mi, T, g, o, d, quadrature="cells", macrocell_voxels=macrocell)
    for name, a, b in zip(("L", "tau", "LT", "LS"), ours, ref):
        np.testing.assert_allclose(a, b, rtol=5e-5, atol=0, err_msg=name)
    if kind == "rough":  # the oracle can tell the rules apart: the midpoint rule is far off here
        mid = _march(mi, T, g, o, d)[0]
        assert np.max(np.abs(mid / ref[0] - 1)) > 1e-2


@pytest.mark.parametrize("distance", [0.3, 1.0, 3.0])
def test_cells_rule_keeps_its_accuracy_from_a_far_camera(mi, distance):
    """Rays from 0.3–3 m (12–125 box lengths) through a fine rough grid (48 x 48 x 128 voxels of 0.42 x 0.5 x
    0.125 mm): within 5e-5 of the oracle, fed the same float32 rays.  Marching from the local transform of the far
    origin instead, float32 rounding moved every position by ~|o|·2⁻²⁴ across the ray (up to ~1e-4 voxel): 1.7e-4
    at 3 m here (an independent audit measured 1.2e-4 at 1 m and 3.3e-4 at 3 m on a 16 mm box of 0.125 mm voxels)."""
    rng = np.random.default_rng(11)
    shape = (128, 48, 48)
    T, g = 1200.0 + 800.0 * rng.random(shape), 4e-6 * rng.random(shape) * (rng.random(shape) < 0.8)
    centre = LO + SIZE / 2
    o = centre + np.column_stack([rng.uniform(-0.01, 0.01, 8), np.full(8, -distance), rng.uniform(-0.01, 0.01, 8)])
    d = centre + rng.uniform(-0.35, 0.35, (8, 3)) * SIZE - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o, d = o.astype(np.float32).astype(np.float64), d.astype(np.float32).astype(np.float64)  # the rays the kernel gets
    ref = _oracle_rays(T, g, o, d)
    assert np.all(ref[0] > 0)
    ours = _march(mi, T, g, o, d, t_max=10.0, quadrature="cells")
    for name, a, b in zip(("L", "tau", "LT", "LS"), ours, ref):
        np.testing.assert_allclose(a, b, rtol=5e-5, atol=0, err_msg=name)


@pytest.mark.parametrize("distance", [0.06, 1.0])
def test_cells_rule_composes_along_the_ray(mi, distance):
    """A ray cut at a point inside the volume: the march up to it (``t_max``) and the march of a ray from it add up
    to the whole ray, L = L₁ + τ₁ L₂, τ = τ₁ τ₂, the T weight alike and the first moment LS = LS₁ + τ₁ (LS₂ + s L₂)
    (s the cut's distance), within 5e-5; the part up to the cut enters where the whole ray does, and the part from
    inside enters at 0.  This holds the entry shift of the march (distances measured from the entry point, then put
    back) to the ray's own origin and ``t_max``."""
    rng = np.random.default_rng(5)
    T, g = _fields("rough", rng)
    centre = LO + SIZE / 2
    o = centre + np.column_stack([rng.uniform(-0.003, 0.003, 6), np.full(6, -distance), rng.uniform(-0.003, 0.003, 6)])
    d = centre + rng.uniform(-0.2, 0.2, (6, 3)) * SIZE - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o, d = o.astype(np.float32).astype(np.float64), d.astype(np.float32).astype(np.float64)
    L, tau, LT, LS, t0 = _march(mi, T, g, o, d, t_max=10.0, with_t0=True, quadrature="cells")
    s = (t0 + 0.45 * SIZE[1]).astype(np.float32).astype(np.float64)  # a cut ~half way through the box
    L1, tau1, LT1, LS1, t01 = _march(mi, T, g, o, d, t_max=s, with_t0=True, quadrature="cells")
    inner = (o + s[:, None] * d).astype(np.float32).astype(np.float64)
    L2, tau2, LT2, LS2, t02 = _march(mi, T, g, inner, d, t_max=10.0, with_t0=True, quadrature="cells")
    assert np.all(L1 > 0.02 * L) and np.all(tau1 * L2 > 0.02 * L)  # both parts count
    np.testing.assert_allclose(t01, t0, rtol=1e-6)
    np.testing.assert_array_equal(t02, 0.0)
    np.testing.assert_allclose(L1 + tau1 * L2, L, rtol=5e-5)
    np.testing.assert_allclose(tau1 * tau2, tau, rtol=5e-5)
    np.testing.assert_allclose(LT1 + tau1 * LT2, LT, rtol=5e-5)
    np.testing.assert_allclose(LS1 + tau1 * (LS2 + s[:, None] * L2), LS, rtol=5e-5)


@pytest.mark.parametrize("seed", [7, 4])
def test_cells_rule_is_converged_at_one_sub_piece(mi, seed):
    """On the rough field, forcing 2 and 4 sub-pieces per cell piece moves L by less than float32's noise
    (5e-6) and every result stays within 1e-5 of the oracle: the adaptive cut (optical depth, change of ln B)
    already converges the four-point rule, where the midpoint rule would need steps of ~0.01 voxel.  The forced
    cuts do reach the kernel (the results are not bit-identical)."""
    rng = np.random.default_rng(seed)
    T, g = _fields("rough", rng)
    o, d = _rays(rng, 12)
    ref = _oracle_rays(T, g, o, d)[0]
    L = [_march(mi, T, g, o, d, quadrature="cells", cell_subdivisions=m)[0] for m in (1, 2, 4)]
    for Lm in L:
        assert np.max(np.abs(Lm / ref - 1)) < 1e-5
        assert np.max(np.abs(Lm / L[0] - 1)) < 5e-6
    assert not np.array_equal(L[0], L[2])


def test_cells_rule_from_inside_and_along_the_axes(mi):
    """Rays that start inside the volume (any direction) and rays parallel to each axis, both ways, some on
    planes of voxel centres: within 5e-5 of the oracle, as from outside, wherever the ray's radiance is at least
    1e-9 of the brightest ray's at that wavelength (the line-of-sight truth's floor, ``LOS_FLOOR``: fainter rays
    see only gas near ambient temperature, B ~ 1e-25 of the flame's at 450 nm, where float32 Planck terms lose
    their relative precision)."""
    rng = np.random.default_rng(11)
    T, g = _fields("smooth", rng)
    inside = LO + SIZE * rng.uniform(0.1, 0.9, (8, 3))
    d_in = rng.normal(size=(8, 3))
    d_in /= np.linalg.norm(d_in, axis=1, keepdims=True)
    n = np.array(g.shape[::-1])
    on_plane = LO + (np.array([3, 4, 4]) + 0.5) * SIZE / n  # a point on voxel-centre planes of all three axes
    o_ax, d_ax = [], []
    for ax in range(3):
        for sign in (1.0, -1.0):
            for p in (LO + SIZE * np.array([0.43, 0.51, 0.47]), on_plane):
                d = np.zeros(3)
                d[ax] = sign
                o = p.copy()
                o[ax] = (LO[ax] - 0.01) if sign > 0 else (LO[ax] + SIZE[ax] + 0.01)
                o_ax.append(o)
                d_ax.append(d)
    o, d = np.vstack([inside, o_ax]), np.vstack([d_in, d_ax])
    ref = _oracle_rays(T, g, o, d)
    assert np.all(ref[0] > 0)
    ours = _march(mi, T, g, o, d, quadrature="cells", macrocell_voxels=3)
    lit = ref[0] >= 1e-9 * ref[0].max(axis=0)
    assert lit.mean() > 0.8
    np.testing.assert_allclose(ours[1], ref[1], rtol=5e-5, atol=0, err_msg="tau")
    for k, name in ((0, "L"), (2, "LT"), (3, "LS")):
        np.testing.assert_allclose(ours[k][lit], ref[k][lit], rtol=5e-5, atol=0, err_msg=name)


def test_cells_rule_keeps_a_hot_layer_behind_an_optically_thick_one(mi):
    """A 1000 K layer of optical depth 17–35 (900–450 nm) in front of a 2600 K one: the hot layer still shows
    (~6e-4 of the radiance at 900 nm, ten times the tolerance; a march that stopped integrating emission behind the
    thick layer on a bound from the local temperature, tried and measured, lost it: 4.6e-4), and L, the T weight and
    the optical depth match the float64 oracle (≤ 1.3 of optical depth per voxel, where its 8-point rules are
    converged)."""
    shape = (4, 4, 40)  # along x: 20 voxels at 1000 K, then 20 at 2600 K
    T = np.full(shape, 1000.0)
    T[..., 20:] = 2600.0
    g = np.full(shape, 24.0 / (KFAC[2] * SIZE[0] / 2))  # τ ≈ 24 at 650 nm over the front half
    g[..., 20:] *= 0.1
    y, z = LO[1] + SIZE[1] * np.array([0.45, 0.5, 0.55]), LO[2] + SIZE[2] * np.array([0.5, 0.45, 0.55])
    o = np.column_stack([np.full(3, LO[0] - 0.01), y, z])
    d = np.array([[1.0, 0.01, -0.005], [1.0, 0.0, 0.0], [1.0, -0.01, 0.01]])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    L, tau, LT = _march(mi, T, g, o, d, quadrature="cells")[:3]
    L_ref, tau_ref, LT_ref = _oracle_rays(T, g, o, d)[:3]
    B_front = np.array([rad.planck_radiance(float(v), 1000.0) for v in LAMBDAS])
    back = 1.0 - B_front[None, :] * (1.0 - tau_ref) / L_ref  # the hot layer's share, roughly
    assert np.all(back[:, 3] > 3e-4), back
    np.testing.assert_allclose(L, L_ref, rtol=5e-5)
    np.testing.assert_allclose(LT, LT_ref, rtol=5e-5)
    np.testing.assert_allclose(np.log(tau), np.log(tau_ref), rtol=5e-6)  # the optical depth


@pytest.mark.parametrize("step_voxels", [0.5, 4.0])
def test_cells_rule_keeps_beer_lambert_through_a_thick_slab(mi, step_voxels):
    """τ = 30 across 6 voxels of uniform gas: the pieces are cut to X_SERIES of optical depth, and
    L = B(T)(1 − e^(−τ)), τ = e^(−30) (closed form), whatever the midpoint step setting."""
    T = np.full((6, 6, 6), 1500.0)
    g = np.full((6, 6, 6), 30.0 / SIZE[1] / soot_spectral_factor(650e-9, 0.26, 1.0, 650e-9))
    o, d = np.array([[0.0, -0.06, 0.0], [0.001, -0.06, -0.002]]), np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    L, tau, LT, _ = _march(mi, T, g, o, d, quadrature="cells", step_voxels=step_voxels)
    B = rad.planck_radiance(LAMBDAS, 1500.0)
    x = KFAC * g[0, 0, 0] * SIZE[1]
    np.testing.assert_allclose(L, np.broadcast_to(B * -np.expm1(-x), L.shape), rtol=1e-5)
    np.testing.assert_allclose(LT / L, 1500.0, rtol=5e-6)  # float32 sums over the pieces
    np.testing.assert_allclose(tau, np.broadcast_to(np.exp(-x), tau.shape), rtol=1e-3, atol=0)


def test_cells_rule_rejects_bad_parameters(mi):
    """A misspelt rule and a zero, fractional, string or too large subdivision are refused by name."""

    def load(**params):
        one = np.full((2, 2, 2), 1500.0)
        return _march(mi, one, one * 1e-9, np.zeros((1, 3)), np.ones((1, 3)), **params)

    with pytest.raises(RuntimeError, match="quadrature"):
        load(quadrature="simpson")
    for bad in (0, 2.7, "4", 65):
        with pytest.raises(RuntimeError, match="cell_subdivisions"):
            load(quadrature="cells", cell_subdivisions=bad)


def test_cells_rule_gives_a_uniform_volumes_closed_form(mi):
    """A uniform volume keeps its closed form under either rule (the same numbers)."""
    o, d = np.array([[0.0, -0.06, 0.0]]), np.array([[0.0, 1.0, 0.0]])
    a = _march(mi, 1500.0, 2e-6, o, d, quadrature="cells")
    b = _march(mi, 1500.0, 2e-6, o, d)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert math.isfinite(float(a[0][0, 0]))


@pytest.mark.parametrize("size", [1, 3, 8])
def test_lattice_macrocells_bound_every_interpolated_value(size):
    """No point of a lattice macrocell (u in [M·s − 1, (M + 1)·s − 1] per axis) interpolates more than its bound,
    and a bound of 0 means every point there interpolates 0 (oracle: ``map_coordinates``, clamped)."""
    rng = np.random.default_rng(size)
    shape = (13, 17, 11)
    g = rng.random(shape) * (rng.random(shape) < 0.03)
    bound = lattice_macrocell_max(g, size)
    assert bound.shape == tuple(n // size + 1 for n in shape)
    n = np.array(shape[::-1])  # (nx, ny, nz)
    u = rng.random((200_000, 3)) * (n + 0.0) - 0.5  # every point of the box, in grid coordinates
    u[:1000] = np.clip(np.round((u[:1000] + 1) / size) * size - 1, -0.5, n - 0.5)  # on macrocell faces
    v = map_coordinates(g, np.stack([u[:, 2], u[:, 1], u[:, 0]]), order=1, mode="nearest")
    cell = np.minimum(np.floor((u + 1) / size).astype(int), np.array(bound.shape[::-1]) - 1)
    b = bound[cell[:, 2], cell[:, 1], cell[:, 0]]
    assert np.all(v <= b + 1e-12)
    assert np.all(v[b == 0] == 0.0)
    assert 0.05 < np.mean(bound > 0) < 0.95 or size == 8
