"""The simulator's tomography truth: Siddon path lengths, the plenoptic cone matrix, the emission truth.

Oracles: the chord of a ray through a box (slab method, closed form) and a brute-force midpoint sum along the ray
(an independent discretisation); the pixel value of a uniform field on a microlens axis (τ, the pixel-value
definition), and of a thin slab (the chord t/cos θ weighted by the white image); Beer–Lambert for a uniform
absorbing slab; a uniform field's emission κ_λ B_λ(T) integrated by the band quadrature.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from pyrosynth.scenes.fields import GridField, SootOptics
from pyrosynth.sim.physics.radiometry import planck_radiance
from pyrosynth.sim.physics.spectral import SpectralQuadrature, load_band_set
from pyrosynth.sim.plenoptic.camera import PlenopticCamera
from pyrosynth.sim.plenoptic.optics import FNumberMismatchWarning, PlenopticOptics, preset_parameters
from pyrosynth.sim.truth.siddon import VoxelGrid, ray_box_interval, siddon_matrix
from pyrosynth.sim.truth.tomography import (
    cone_rays,
    emission_truth,
    plenoptic_system_matrix_true,
    read_system_matrix,
    write_system_matrix,
)

GRID = VoxelGrid(bounds_min_m=(-0.004, -0.003, 0.0), bounds_max_m=(0.004, 0.005, 0.01), shape=(10, 8, 16))


def _rays(n: int, rng: int = 0) -> tuple[np.ndarray, np.ndarray]:
    g = np.random.default_rng(rng)
    o = np.stack([g.uniform(-0.005, 0.005, n), np.full(n, -0.05), g.uniform(-0.001, 0.011, n)], axis=1)
    d = np.stack([g.normal(0, 0.05, n), np.ones(n), g.normal(0, 0.05, n)], axis=1)
    return o, d / np.linalg.norm(d, axis=1, keepdims=True)


def test_siddon_row_sums_are_chords() -> None:
    o, d = _rays(3000)
    A = siddon_matrix(o, d, GRID)
    a0, a1 = ray_box_interval(o, d, np.array(GRID.bounds_min_m), np.array(GRID.bounds_max_m))
    chord = np.maximum(a1 - a0, 0.0)
    assert (chord > 0).sum() > 500
    # float64 sums of ~30 differences of O(0.05 m) parameters: ~1e-16 relative each
    np.testing.assert_allclose(np.asarray(A.sum(axis=1)).ravel(), chord, rtol=0, atol=1e-14)


def test_siddon_matches_brute_force_midpoints() -> None:
    o, d = _rays(20, rng=3)
    A = siddon_matrix(o, d, GRID).toarray()
    lo, h = np.array(GRID.bounds_min_m), GRID.voxel_size
    nz, ny, nx = GRID.shape
    a0, a1 = ray_box_interval(o, d, lo, np.array(GRID.bounds_max_m))
    for i in np.nonzero(a1 > a0)[0]:
        n = 400_000
        s = np.linspace(a0[i], a1[i], n + 1)
        p = o[i] + 0.5 * (s[1:] + s[:-1])[:, None] * d[i]
        idx = np.clip(np.floor((p - lo) / h).astype(int), 0, [nx - 1, ny - 1, nz - 1])
        bf = np.bincount((idx[:, 2] * ny + idx[:, 1]) * nx + idx[:, 0], weights=np.diff(s), minlength=GRID.n_voxels)
        # each voxel boundary misplaces at most one step of the brute-force sum
        np.testing.assert_allclose(A[i], bf, atol=2.0 * (a1[i] - a0[i]) / n)


def test_siddon_axis_parallel_ray_and_weights_and_rows() -> None:
    o = np.array([[0.0005, -0.01, 0.0025], [0.0005, -0.01, 0.0025], [0.1, -0.01, 0.0]])
    d = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    A = siddon_matrix(o, d, GRID, weights=[1.0, 2.0, 5.0], rows=[0, 0, 1], n_rows=3).toarray()
    # one column of 8 voxels of 1 mm each, weight 1 + 2; the third ray misses; row 2 is empty
    assert np.count_nonzero(A[0]) == 8
    np.testing.assert_allclose(A[0][A[0] > 0], 3e-3, rtol=1e-12)
    assert not A[1].any() and not A[2].any()


def test_absorbing_matrix_is_beer_lambert() -> None:
    # a ray along y through 8 voxels of κ: Σ (1 − e^(−κℓ))/κ e^(−τ_before) = (1 − e^(−κ·8 mm))/κ (closed form)
    kappa = np.full(GRID.n_voxels, 120.0)
    o, d = np.array([[0.0005, -0.01, 0.0025]]), np.array([[0.0, 1.0, 0.0]])
    A = siddon_matrix(o, d, GRID, kappa=kappa)
    np.testing.assert_allclose(A.sum(), -np.expm1(-120.0 * 0.008) / 120.0, rtol=1e-12)
    # the voxel nearest the origin is seen unattenuated, the next behind its own transmittance
    row = A.toarray()[0]
    vals = row[row > 0]
    np.testing.assert_allclose(vals[1] / vals[0], np.exp(-0.12), rtol=1e-12)


def _camera(**over: object) -> PlenopticCamera:
    kw = {k: v for k, v in preset_parameters("raytrix_r8_like").items()}
    kw.update(resolution=(120, 80), pixel_pitch=8.96e-6, focus_distance=0.3, main_aperture_sides=0)
    kw.pop("L", None)
    kw.update(over)
    return PlenopticCamera(
        name="p",
        bands=load_band_set("rgb_raytrix"),
        optics=PlenopticOptics(**kw),
        position=(0.0, -0.3, 0.0),
        look_at=(0.0, 0.0, 0.0),
        up=(0.0, 0.0, 1.0),
    )


def test_cone_white_value_on_a_lens_axis_is_tau() -> None:
    cam = _camera(transmittance=0.9)
    o = cam.optics
    table = cam.microlens_table()
    # the lens nearest the optical axis; the pixel under its centre sees the whole lens through the matched stop
    k = int(np.argmin(np.hypot(*(table.centre_px - np.array(o.principal_point_px)).T)))
    u, v = np.rint(table.centre_px[k]).astype(int)
    rays = cone_rays(o, np.array([[u, v]]), pixel_samples=1, lens_samples=24)
    # τ × mean over the lens of cos⁴θ/(l_m² sin²θ_m π) dA = τ (the pixel value definition); the pixel sits
    # within half a pixel of the axis (cos⁴ changes by < 1e-3) and the stratified disk quadrature has ~1e-3
    assert rays["white"][0] == pytest.approx(0.9, rel=3e-3)


def test_true_matrix_of_a_slab_is_chord_times_white() -> None:
    cam = _camera()
    # a slab 2 mm thick across the view, filling the field: every ray crosses it for t / cos(angle to y)
    grid = VoxelGrid(bounds_min_m=(-0.05, -0.001, -0.05), bounds_max_m=(0.05, 0.001, 0.05), shape=(4, 4, 4))
    pix = np.array([[60, 40], [10, 5], [100, 70]])
    (A,), rows, white = plenoptic_system_matrix_true(cam, grid, pix, pixel_samples=2, lens_samples=4)
    rays = cone_rays(cam.optics, pix, pixel_samples=2, lens_samples=4)
    d = rays["direction"] @ cam.to_world()[:3, :3].T
    expect = np.bincount(rays["row"], weights=rays["weight"] * 0.002 / np.abs(d[:, 1]), minlength=3)
    np.testing.assert_allclose(np.asarray(A.sum(axis=1)).ravel(), expect, rtol=1e-12)
    np.testing.assert_array_equal(rows, pix)
    # the rays lean by < 3° here: the row sums are the white value times t within 0.2 %
    np.testing.assert_allclose(expect, white * 0.002, rtol=2e-3)


def test_system_matrix_file_round_trip(tmp_path) -> None:
    o, d = _rays(50)
    A = siddon_matrix(o, d, GRID)
    path = write_system_matrix(tmp_path / "system_matrix.npz", A, GRID, np.zeros((50, 2), int), white=np.ones(50))
    B, grid, pix = read_system_matrix(path)
    assert (A != B).nnz == 0 and grid == GRID and pix.shape == (50, 2)


def test_emission_truth_of_a_uniform_soot_field() -> None:
    bands = load_band_set("rgb_raytrix")
    quad = SpectralQuadrature(bands=bands, nodes_per_band=8)
    fv, T = 2e-6, 1600.0
    soot = SootOptics(alpha=1.0)
    field = GridField(
        temperature=np.full((4, 4, 4), T),
        absorption=np.full((4, 4, 4), fv),
        bounds_min=(-0.01, -0.01, -0.01),
        bounds_max=(0.01, 0.01, 0.01),
        soot=soot,
    )
    # the grid's outer half-voxels lie outside the field (no emission there): the x layer 0 straddles the box
    grid = VoxelGrid(bounds_min_m=(-0.012, -0.008, -0.008), bounds_max_m=(0.008, 0.008, 0.008), shape=(2, 2, 5))
    tr = emission_truth(field, quad, grid, supersample=4, temperature_bands=("R", "G"))
    lam = quad.wavelengths
    for k, name in enumerate(bands.names):
        exact = float(quad.weights[k] @ (soot.absorption_coefficient(lam, fv) * planck_radiance(lam, T)))
        e = tr[f"emission_{name}"]
        np.testing.assert_allclose(e[:, :, 1:], exact, rtol=1e-12)
        np.testing.assert_allclose(e[:, :, 0], 0.5 * exact, rtol=1e-12)  # half its sub-samples inside
        np.testing.assert_allclose(
            tr[f"kappa_{name}"][:, :, 1:], exact / float(quad.weights[k] @ planck_radiance(lam, T))
        )
    np.testing.assert_allclose(tr["temperature_K"], T, rtol=1e-12)


@pytest.mark.parametrize("over", [{"main_aperture_sides": 5}, {"main_aperture_sides": 0, "D": 0.02}])
def test_cone_white_values_equal_the_sensor_plugins_white_image(mi, over) -> None:
    """The cone's Σ weight per pixel against the ``plenoptic`` sensor's Monte Carlo white image (an independent
    implementation of the same ray model in Dr.Jit: proposal sampling of the lenses, not stratification): the R8's
    pentagonal matched stop, and a 20 mm circular stop whose micro-images overlap (crosstalk)."""
    from pyrosynth.sim.mitsuba.plugins.plenoptic_sensor import optics_properties

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FNumberMismatchWarning)  # the mismatch is the point of the second case
        cam = _camera(resolution=(64, 48), **over)
    o = cam.optics
    sensor = mi.load_dict(
        {
            "type": "plenoptic",
            **optics_properties(o),
            "to_world": mi.ScalarTransform4f(),
            "film": {"type": "hdrfilm", "width": 64, "height": 48, "rfilter": {"type": "box"}},
        }
    )
    spp = 1024
    white_mc = sensor.render_white(spp, 5)
    v, u = np.mgrid[0:48, 0:64]
    pix = np.stack([u.ravel(), v.ravel()], axis=1)
    white = cone_rays(o, pix, pixel_samples=4, lens_samples=8)["white"].reshape(48, 64)
    lit = white_mc > 0.05
    # per pixel: Monte Carlo σ ≲ 0.5/√spp of the plateau ≈ 0.016 (4σ), plus the stratified quadrature's edge error
    # where a pixel straddles a micro-image rim; over the image the mean must agree to the MC error of the mean
    assert np.median(np.abs(white - white_mc)[lit]) < 0.02
    assert abs(white[lit].mean() - white_mc[lit].mean()) < 4 * 0.5 / np.sqrt(spp * lit.sum()) + 2e-3


def test_siddon_equals_recons_independent_implementation() -> None:
    """The simulator's Siddon (all crossings per ray, sorted) against recon's ``ray_voxel_matrix`` (Amanatides–Woo
    parametric form, written separately): same rays, same matrix to 1e-9 of the largest entry (float64 both)."""
    from pyrosynth.recon.tomography import ReconGrid, ray_voxel_matrix

    o, d = _rays(4000, rng=7)
    rg = ReconGrid(bounds_min_m=GRID.bounds_min_m, bounds_max_m=GRID.bounds_max_m, shape=GRID.shape, frame="world")
    ours = siddon_matrix(o, d, GRID)
    theirs = ray_voxel_matrix(o, d, rg, dtype=np.float64)
    diff = abs(ours - theirs)
    assert diff.max() <= 1e-9 * abs(ours).max()
    assert ours.nnz > 10_000


def test_rendered_thin_volume_equals_the_true_matrix_times_its_emission(tmp_path) -> None:
    """End to end against the renderer (an independent implementation: Mitsuba's plenoptic sensor, Monte Carlo over
    the cone, and the emissive-grid quadrature): a uniform grey box (κ = 0.5 m⁻¹, 1500 K; optical depth ≤ 0.01) seen
    by a plenoptic camera whose ``tomography_truth`` grid is the box itself; per pixel, rendered ≈ A @ j with
    j = Σᵢ W_bi κ Bᵢ(T) exact on that grid, short of the absorption 1 − κℓ/2 ≈ 0.5 %."""
    from pyrosynth.sim.io.exr import read_exr
    from pyrosynth.sim.mitsuba.scene import parse_scene
    from pyrosynth.validation.jobs.render import render_scene

    lo, hi = [-0.01, -0.01, -0.01], [0.01, 0.01, 0.01]
    doc = {
        "name": "tomo",
        "seed": 1,
        "render": {"spp": 64, "max_depth": 1, "nodes_per_band": 6},
        "camera": [
            {
                "name": "lf",
                "model": "plenoptic",
                "preset": "raytrix_r8_like",
                "resolution": [64, 48],
                "pixel_pitch": 8.96e-6,
                "position": [0.0, -0.3, 0.0],
                "look_at": [0.0, 0.0, 0.0],
                "up": [0.0, 0.0, 1.0],
                "tomography_truth": {"bounds_min": lo, "bounds_max": hi, "shape": [4, 4, 4], "lens_samples": 4},
            }
        ],
        "volume": [
            {
                "name": "box",
                "bounds_min": lo,
                "bounds_max": hi,
                "geometry": "box",
                "temperature": 1500.0,
                "absorption": 0.5,
                "absorption_model": "grey",
            }
        ],
    }
    scene = parse_scene(doc)
    render_scene(scene, tmp_path / "o")
    folder = tmp_path / "o" / "lf"
    A, grid, pix = read_system_matrix(folder / "system_matrix.npz")
    assert not (folder / "emission_truth.npz").exists()  # a uniform volume is not a gridded field
    cam = scene.cameras[0]
    bands = cam.bands
    channels, _ = read_exr(folder / "radiance.exr")
    quad = SpectralQuadrature(bands=bands, nodes_per_band=6)
    lam = quad.wavelengths
    for k, name in enumerate(bands.names[:2]):
        j = float(quad.weights[k] @ (0.5 * planck_radiance(lam, 1500.0)))
        pred = np.asarray(A @ np.full(grid.n_voxels, j)).ravel()
        rendered = np.asarray(channels[name], float)[pix[:, 1], pix[:, 0]]
        lit = pred > 0.5 * pred.max()
        # MC: 64 spp over the cone, ~2 % per pixel; the median ratio over ~1000 lit pixels to < 0.5 %; absorption -0.5 %
        assert np.median(rendered[lit] / pred[lit]) == pytest.approx(1.0 - 0.005, abs=0.006)


def test_tomography_truth_table_is_checked() -> None:
    from pyrosynth.sim.truth.tomography import TomographyTruthSpec

    spec = TomographyTruthSpec.from_table({"bounds_min": [0, 0, 0], "bounds_max": [1, 1, 1], "shape": [2, 3, 4]}, "t")
    assert spec.grid.shape == (2, 3, 4) and spec.lens_samples == 3
    with pytest.raises(ValueError, match="t"):
        TomographyTruthSpec.from_table(
            {"bounds_min": [0, 0, 0], "bounds_max": [1, 1, 1], "shape": [2, 3, 4], "spp": 1}, "t"
        )
    with pytest.raises(ValueError, match="bounds_max"):
        TomographyTruthSpec.from_table({"bounds_min": [0, 0, 0], "bounds_max": [1, 0, 1], "shape": [2, 3, 4]}, "t")
