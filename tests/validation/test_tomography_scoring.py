"""Scores of the tomography cases on synthetic volumes with closed-form answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pyrosynth.validation.cases.tomography_scoring import (
    FWHM_PER_SIGMA,
    axisymmetry_pct,
    emission_metrics,
    flame_mask,
    grid_centres,
    sample_volume,
    spread_widths,
    voxel_temperature_metrics,
)

LO, HI, SHAPE = (-0.01, -0.01, 0.0), (0.01, 0.01, 0.04), (40, 64, 64)


def _polar() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x, y, z = grid_centres(LO, HI, SHAPE)
    Z, Y, X = np.meshgrid(z, y, x, indexing="ij")
    return np.hypot(X, Y), np.arctan2(Y, X), Z


def test_flame_mask_and_temperature_metrics() -> None:
    e = np.array([[[0.0, 0.04, 0.05, 1.0]]])
    m = flame_mask(e, 0.05)
    assert m.tolist() == [[[False, False, True, True]]]
    truth = np.full(e.shape, 1000.0)
    est = np.array([[[5.0, 5.0, 1020.0, np.nan]]])  # one flame voxel 2 % high, one without a temperature
    r = voxel_temperature_metrics(est, truth, m)
    assert r["p50_rel_pct"] == pytest.approx(2.0) and r["bias_pct"] == pytest.approx(2.0)
    assert r["coverage"] == 0.5 and r["n"] == 1
    # percentiles of |error| over a known set: 1..100 % -> median 50.5, p95 95.05 (linear interpolation)
    est = 1000.0 * (1 + np.arange(1, 101) / 100.0)
    r = voxel_temperature_metrics(est, np.full(100, 1000.0), np.ones(100, bool))
    assert r["p50_rel_pct"] == pytest.approx(50.5) and r["p95_rel_pct"] == pytest.approx(95.05)
    with pytest.raises(ValueError, match="no positive voxel"):
        flame_mask(np.zeros((2, 2, 2)))


def test_emission_metrics() -> None:
    t = np.ones((2, 2, 2))
    r = emission_metrics(1.1 * t, t, t > 0)
    assert r["rel_l2_pct"] == pytest.approx(10.0) and r["total_bias_pct"] == pytest.approx(10.0)


def test_sample_volume_is_exact_for_linear_fields() -> None:
    x, y, z = grid_centres(LO, HI, SHAPE)
    Z, Y, X = np.meshgrid(z, y, x, indexing="ij")
    V = 3.0 * X - 2.0 * Y + 5.0 * Z + 1.0
    p = np.array([[0.001, -0.002, 0.013], [0.0, 0.0, 0.02]])
    np.testing.assert_allclose(sample_volume(V, LO, HI, p), 3 * p[:, 0] - 2 * p[:, 1] + 5 * p[:, 2] + 1, atol=1e-12)


def test_sample_volume_reads_a_reconstruction_where_it_has_values() -> None:
    """With skip_nan a neighbour without a value is left out and the others' trilinear weights renormalised: a
    constant field reads its constant with a hole beside the point; the value is the hand-computed weighted mean of
    the seven others; with every neighbour a hole, NaN; without skip_nan one hole spoils the value."""
    x, y, z = grid_centres(LO, HI, SHAPE)
    q = np.array([[0.3 * x[3] + 0.7 * x[4], 0.6 * y[2] + 0.4 * y[3], 0.5 * z[5] + 0.5 * z[6]]])
    V = np.full(SHAPE, 1500.0)
    V[5, 2, 3] = np.nan
    assert np.isnan(sample_volume(V, LO, HI, q)[0])
    assert sample_volume(V, LO, HI, q, skip_nan=True)[0] == pytest.approx(1500.0, rel=1e-12)
    Z, Y, X = np.meshgrid(z, y, x, indexing="ij")
    L = 1e4 * X + 3e4 * Y + 2e4 * Z
    L[5, 2, 3] = np.nan
    num = den = 0.0
    for iz, wz in ((5, 0.5), (6, 0.5)):
        for iy, wy in ((2, 0.6), (3, 0.4)):
            for ix, wx in ((3, 0.3), (4, 0.7)):
                if np.isfinite(L[iz, iy, ix]):
                    num, den = num + wz * wy * wx * L[iz, iy, ix], den + wz * wy * wx
    assert sample_volume(L, LO, HI, q, skip_nan=True)[0] == pytest.approx(num / den, rel=1e-9)
    L[5:7, 2:4, 3:5] = np.nan
    assert np.isnan(sample_volume(L, LO, HI, q, skip_nan=True)[0])


def test_axisymmetry_closed_form() -> None:
    r, th, Z = _polar()
    f = np.exp(-((r / 0.004) ** 2)) * (1 + Z / 0.04)
    mask = f > 0.05 * f.max()
    assert axisymmetry_pct(f, LO, HI, mask) < 0.5  # rings one voxel wide: residual discretisation only
    eps = 0.2
    a = axisymmetry_pct(f * (1 + eps * np.cos(th)), LO, HI, mask)
    # ‖f ε cos θ‖/‖f‖ = ε/√2 (mean of cos² over the angle); the grid's rings sample θ unevenly: 3 % of the value
    assert a == pytest.approx(100 * eps / math.sqrt(2), rel=0.03)


def test_spread_widths_of_a_gaussian() -> None:
    x, y, z = grid_centres(LO, HI, SHAPE)
    Z, Y, X = np.meshgrid(z, y, x, indexing="ij")
    sx, sy, sz = 0.0008, 0.002, 0.0015
    g = np.exp(-0.5 * ((X / sx) ** 2 + (Y / sy) ** 2 + ((Z - 0.02) / sz) ** 2))
    w = spread_widths(g, LO, HI, view_direction=(0.0, 1.0, 0.0))
    # voxels of 0.3125 x 0.3125 x 1 mm: the box of each voxel adds h²/12 to the sampled centres' σ², which the
    # midpoint rule already holds for a smooth profile, so the widths sit above σ by h²/(24 σ²) relative
    hx, hy, hz = 0.02 / 64, 0.02 / 64, 0.001
    for key, s, h in (("depth_fwhm_m", sy, hy), ("lateral_fwhm_m", sx, hx), ("vertical_fwhm_m", sz, hz)):
        assert w[key] == pytest.approx(FWHM_PER_SIGMA * math.sqrt(s * s + h * h / 12), rel=0.01)
    # a single voxel: its box, FWHM = 2.355 h/√12
    one = np.zeros(SHAPE)
    one[20, 32, 32] = 1.0
    w1 = spread_widths(one, LO, HI, view_direction=(0.0, 1.0, 0.0))
    assert w1["lateral_fwhm_m"] == pytest.approx(FWHM_PER_SIGMA * hx / math.sqrt(12), rel=1e-9)
    np.testing.assert_allclose(w["centroid_m"], [0.0, 0.0, 0.02], atol=1e-9)
