"""The emissive grid's quadrature machinery: macrocell bounds, the series step, step control.

Oracles: an independent trilinear interpolation (``scipy.ndimage.map_coordinates``, values at voxel
centres, clamped) for the macrocell bounds; the closed-form support of a single voxel; ``math.expm1``
for the series; Beer–Lambert B(T)(1 − e^(−κℓ)) for an optically thick gridded slab.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import map_coordinates

from pyrosynth.sim.mitsuba.plugins.emissive_grid import X_SERIES, macrocell_max


def _trilinear(g: np.ndarray, u: np.ndarray) -> np.ndarray:
    """g at points u (N, 3) in voxel-edge units (x, y, z), values at voxel centres, clamped at the faces."""
    idx = np.stack([u[:, 2], u[:, 1], u[:, 0]]) - 0.5  # (z, y, x) centre coordinates
    return map_coordinates(g, idx, order=1, mode="nearest")


@pytest.mark.parametrize("size", [1, 3, 8])
def test_macrocell_max_bounds_every_interpolated_value(size):
    """No point of a cell interpolates more than its bound; cells with bound 0 interpolate exactly 0."""
    rng = np.random.default_rng(size)
    shape = (13, 17, 11)  # (nz, ny, nx): not multiples of the cell size
    g = rng.random(shape) * (rng.random(shape) < 0.03)  # sparse: most cells empty
    gmax = macrocell_max(g, size)
    assert gmax.shape == tuple(-(-n // size) for n in shape)
    nx, ny, nz = shape[2], shape[1], shape[0]
    u = rng.random((200_000, 3)) * [nx, ny, nz]
    u[:1000] = np.round(u[:1000] / size) * size  # points on cell faces and corners
    u = np.minimum(u, [nx, ny, nz])
    v = _trilinear(g, u)
    cell = np.minimum((u // size).astype(int), np.array(gmax.shape[::-1]) - 1)
    bound = gmax[cell[:, 2], cell[:, 1], cell[:, 0]]
    assert np.all(v <= bound + 1e-12)
    assert np.all(v[bound == 0] == 0.0)
    assert 0.05 < np.mean(gmax > 0) < 0.95  # the test grid has both kinds of cell


@pytest.mark.parametrize("i", [0, 7, 8, 9, 15, 16, 23])
def test_macrocell_of_one_voxel_is_its_trilinear_support(i):
    """One non-zero voxel i marks exactly the cells k with k·s − 1 <= i <= (k+1)·s (closed form, s = 8)."""
    s, n = 8, 24
    g = np.zeros((n, n, n))
    g[i, i, i] = 2.5
    gmax = macrocell_max(g, s)
    ks = [k for k in range(n // s) if k * s - 1 <= i <= (k + 1) * s]
    expect = np.zeros((n // s,) * 3)
    expect[np.ix_(ks, ks, ks)] = 2.5
    np.testing.assert_array_equal(gmax, expect)


def test_series_of_one_minus_exp_is_exact_below_x_series():
    """The sixth-order series equals 1 − e^(−x) within 2.1e-10 relative on [0, X_SERIES] (Python floats)."""
    from pyrosynth.sim.mitsuba.drjit_physics import one_minus_exp_neg_series

    xs = np.concatenate([np.geomspace(1e-12, X_SERIES, 400), [X_SERIES]])
    rel = [abs(one_minus_exp_neg_series(float(x)) / -math.expm1(-float(x)) - 1) for x in xs]
    assert max(rel) < 2.1e-10


def test_series_of_exp_is_exact_below_x_series():
    """The fifth-order series of e^(−x) (the cells rule's node attenuation) is within 1.6e-9 relative of
    ``math.exp`` on [0, X_SERIES] (Python floats), and its error grows as x⁶ (the truncation's order)."""
    from pyrosynth.sim.mitsuba.drjit_physics import exp_neg_series

    xs = np.concatenate([np.geomspace(1e-12, X_SERIES, 400), [X_SERIES]])
    rel = np.array([abs(exp_neg_series(float(x)) / math.exp(-float(x)) - 1) for x in xs])
    assert rel.max() < 1.6e-9
    assert rel[-1] == pytest.approx(X_SERIES**6 / 720 * math.exp(X_SERIES), rel=0.2)


@pytest.mark.parametrize("step_voxels", [0.5, 4.0])
def test_thick_gridded_slab_keeps_beer_lambert_with_long_steps(mi, step_voxels):
    """τ = 30 through 6 voxels: at 4 voxels a step the optical depth per step would be 20 without step
    control (the series would be wrong there); with it every step stays <= X_SERIES and L = B(T)(1 − e^(−τ))
    within 1e-5."""
    from pyrosynth.sim.mitsuba.render import render_bands
    from pyrosynth.sim.physics.spectral import SpectralQuadrature, load_band_set

    r, tau = 0.05, 30.0
    grid = {
        "type": "emissive_grid",
        "temperature": mi.TensorXf(np.full((6, 6, 6, 1), 1500.0, np.float32)),
        "absorption": mi.TensorXf(np.full((6, 6, 6, 1), tau / (2 * r), np.float32)),
        "step_voxels": step_voxels,
        "to_world": mi.ScalarTransform4f().translate([-r, -r, -r]).scale(2 * r),
    }
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "thermal_transfer", "max_depth": 1, "gas": grid, "background_temperature": 1000.0},
            "sensor": {
                "type": "orthographic",
                "to_world": mi.ScalarTransform4f()
                .look_at(origin=[0, 0, 1], target=[0, 0, 0], up=[0, 1, 0])
                .scale([2e-4, 2e-4, 1.0]),
                "film": {"type": "hdrfilm", "width": 4, "height": 4},
            },
        }
    )
    bands = load_band_set("ingaas")
    img = render_bands(scene, SpectralQuadrature(bands=bands, nodes_per_band=8), spp=1, seed=0)
    B = float(bands["NIR"].band_radiance(1500.0))
    np.testing.assert_allclose(img, B * -math.expm1(-tau), rtol=1e-5)  # background 1000 K hidden by e^-30
