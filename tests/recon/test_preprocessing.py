"""Dead-pixel detection and restoration, and active-striping removal (stereo-NIR paper §4.1).

The raw frames are simulated here from a small, explicit detector model (seeded):
uniform scenes of varying level with shot-like noise, ±1 % PRNU, planted dead pixels
(0 DN plus read noise) and stuck pixels (a constant), and dark frames with per-pixel
offset (DSNU), per-pixel dark current ∝ t, column stripes whose amplitude grows with t,
and read noise.
"""

from __future__ import annotations

import numpy as np
import pytest
from _lab import NIR_CAMERA, SET_POINTS_K, nir_camera

from pyrosynth.recon.lab_data import Frame
from pyrosynth.recon.methods import MethodInputs
from pyrosynth.recon.preprocessing import dead_pixel_mask, fit_dark_model, restore_pixels, temporal_variance
from pyrosynth.recon.registry import calibrate_camera, run_method

ROWS, COLS = 48, 256


def scene_series(rng, n_frames=40, dead=(), stuck=()):
    levels = rng.uniform(500.0, 3000.0, n_frames)
    prnu = 1 + 0.01 * rng.standard_normal((ROWS, COLS))
    mean = levels[:, None, None] * prnu
    frames = mean + np.sqrt(mean) * rng.standard_normal(mean.shape)  # shot noise, gain 1 DN/e⁻
    for r, c in dead:
        frames[:, r, c] = 2.0 * rng.standard_normal(n_frames)  # 0 DN + 2 DN read noise
    for r, c in stuck:
        frames[:, r, c] = 4095.0
    return frames


def planted(rng, n):
    idx = rng.choice(ROWS * COLS, size=n, replace=False)
    return [tuple(int(v) for v in np.unravel_index(i, (ROWS, COLS))) for i in idx]


# --------------------------------------------------------------------------- dead pixels


def test_dead_and_stuck_pixels_are_found_exactly():
    rng = np.random.default_rng(7)
    cells = planted(rng, 20)
    dead, stuck = cells[:12], cells[12:]
    mask = dead_pixel_mask(scene_series(rng, dead=dead, stuck=stuck))
    expected = np.zeros((ROWS, COLS), dtype=bool)
    for r, c in cells:
        expected[r, c] = True
    # live variance ~5e5 DN² (the scene), dead 4 DN², stuck 0: three clusters decades apart
    np.testing.assert_array_equal(mask, expected)


def test_noisy_dead_pixels_are_not_hidden_behind_many_stuck_ones():
    rng = np.random.default_rng(7)
    cells = planted(rng, 34)
    dead, stuck = cells[:4], cells[4:]
    mask = dead_pixel_mask(scene_series(rng, dead=dead, stuck=stuck))
    # one two-means split separates only the 30 stuck pixels (log-variance floor) from the rest;
    # the repeated split then finds the 4 dead ones (4 DN²) below the live cluster (~5e5 DN²)
    assert sorted(zip(*np.nonzero(mask))) == sorted(cells)


def test_no_dead_pixels_flags_nothing():
    rng = np.random.default_rng(8)
    assert not dead_pixel_mask(scene_series(rng)).any()


def test_only_stuck_pixels_are_found():
    rng = np.random.default_rng(9)
    stuck = planted(rng, 5)
    mask = dead_pixel_mask(scene_series(rng, stuck=stuck))
    assert sorted(zip(*np.nonzero(mask))) == sorted(stuck)


def test_temporal_variance_is_numpy_variance():
    frames = np.random.default_rng(1).normal(size=(5, 3, 4))
    np.testing.assert_allclose(temporal_variance(frames), frames.var(axis=0), rtol=1e-14)


def test_restoration_is_exact_on_a_linear_image():
    r, c = np.mgrid[0:ROWS, 0:COLS]
    image = 100.0 + 3.0 * r - 0.5 * c
    mask = np.zeros(image.shape, dtype=bool)
    mask[[5, 20, 30], [7, 100, 200]] = True  # isolated interior pixels: 8 valid neighbours
    corrupted = np.where(mask, 0.0, image)
    # the mean of the 8 neighbours of a linear function is its centre value: round-off only
    np.testing.assert_allclose(restore_pixels(corrupted, mask), image, rtol=1e-13)


def test_restoration_fills_clusters_and_stacks():
    rng = np.random.default_rng(2)
    image = rng.uniform(900, 1100, (3, ROWS, COLS))
    mask = np.zeros((ROWS, COLS), dtype=bool)
    mask[10:14, 10:14] = True  # a 4×4 cluster needs two passes
    mask[0, 0] = True  # a corner pixel has 3 neighbours
    out = restore_pixels(image, mask)
    assert out.shape == image.shape
    np.testing.assert_array_equal(out[:, ~mask], image[:, ~mask])  # valid pixels untouched
    assert np.all((out[:, mask] > 900) & (out[:, mask] < 1100))  # a convex combination of neighbours


def test_preprocessing_bad_inputs():
    with pytest.raises(ValueError, match="n_frames >= 3"):
        dead_pixel_mask(np.zeros((2, 4, 4)))
    with pytest.raises(ValueError, match="min_separation must be > 1"):
        dead_pixel_mask(np.zeros((5, 4, 4)), min_separation=0.5)
    with pytest.raises(TypeError, match="boolean"):
        restore_pixels(np.zeros((4, 4)), np.zeros((4, 4)))
    with pytest.raises(ValueError, match="does not match"):
        restore_pixels(np.zeros((4, 4)), np.zeros((3, 4), dtype=bool))
    with pytest.raises(ValueError, match="every pixel"):
        restore_pixels(np.zeros((2, 2)), np.ones((2, 2), dtype=bool))


# --------------------------------------------------------------------------- active striping


SIGMA_READ = 3.0  # [DN]
SIGMA_STRIPE = 4.0  # [DN] column stripe amplitude at t = 0; grows as (1 + t / 5 ms)
DARK_TIMES = np.linspace(0.5e-3, 20e-3, 8)  # [s]


def dark_frames(rng, times):
    offset = 100.0 + 2.0 * rng.standard_normal((ROWS, COLS))  # DSNU [DN]
    current = 200.0 * (1 + 0.1 * rng.standard_normal((ROWS, COLS)))  # dark current [DN/s]
    stripes = SIGMA_STRIPE * rng.standard_normal(COLS)

    def frame(t):
        return offset + current * t + stripes[None, :] * (1 + t / 5e-3) + SIGMA_READ * rng.standard_normal((ROWS, COLS))

    return np.stack([frame(t) for t in times]), frame


def column_pattern_std(image):
    """Std over columns of the column means [DN] — the size of a vertical striping pattern."""
    return float(np.std(image.mean(axis=0)))


def test_striping_removal_reduces_the_column_pattern_by_the_expected_factor():
    rng = np.random.default_rng(11)
    darks, frame = dark_frames(rng, DARK_TIMES)
    degree = 2
    model = fit_dark_model(darks, DARK_TIMES, degree=degree)
    t = 7.3e-3  # not one of the dark exposures
    raw = frame(t)
    before = column_pattern_std(raw)
    after = column_pattern_std(model.subtract(raw, t))
    # expected residual: the frame's read noise and the fitted model's, averaged over the rows;
    # the model's variance at t is σ² h(t) with the least-squares leverage h = vᵀ(VᵀV)⁻¹v
    V = (DARK_TIMES[:, None] / DARK_TIMES.max()) ** np.arange(degree + 1)
    v = (t / DARK_TIMES.max()) ** np.arange(degree + 1)
    h = v @ np.linalg.solve(V.T @ V, v)
    expected_after = SIGMA_READ * np.sqrt((1 + h) / ROWS)
    # 256 columns: the std estimate has ~4.4 % relative spread; 15 % is ~3.4 σ
    # (measured: before 9.5 DN, after 0.479 DN, expected 0.485 DN)
    assert after == pytest.approx(expected_after, rel=0.15)
    assert before / after == pytest.approx(before / expected_after, rel=0.15)
    assert before / after > 15  # stripes of ~10 DN against a 0.5 DN residual


def test_dark_model_is_exact_for_a_polynomial_dark():
    rng = np.random.default_rng(4)
    c = rng.normal(size=(3, 5, 6))
    times = np.array([1e-3, 2e-3, 4e-3, 8e-3])
    darks = np.stack([c[0] + c[1] * t / 8e-3 + c[2] * (t / 8e-3) ** 2 for t in times])
    model = fit_dark_model(darks, times, degree=2)
    t = 5e-3
    # exact quadratic data, 3 unknowns per pixel, 4 equations: round-off only
    np.testing.assert_allclose(model.dark_frame(t), c[0] + c[1] * t / 8e-3 + c[2] * (t / 8e-3) ** 2, atol=1e-12)


def test_dark_model_feeds_a_frame_before_calibration():
    """Dark subtraction first: a raw NIR frame with an offset + striping still gives the blackbody T."""
    rng = np.random.default_rng(5)
    t = 1e-4
    darks, frame = dark_frames(rng, DARK_TIMES / 100)  # darks at the camera's short exposures
    model = fit_dark_model(darks, DARK_TIMES / 100, degree=2)
    cal = calibrate_camera("ew3", nir_camera().series(SET_POINTS_K, t), NIR_CAMERA)
    signal = nir_camera().body("NIR", 1200.0, t)
    raw = frame(t) + signal  # dark pattern (offset, dark current, stripes, read noise) + signal
    inp = MethodInputs(
        frame=Frame(signals={"NIR": raw}, integration_time=t, dark={"NIR": model.dark_frame(t)}),
        camera=NIR_CAMERA,
        calibration=cal,
    )
    T = run_method("radiance_temperature", inp).temperature
    # residual dark error ~3 DN of read noise on ~1e4 DN: ΔT/T ≈ (λT/c₂)·3e-4 ≈ 3e-5
    np.testing.assert_allclose(np.median(T), 1200.0, rtol=2e-5)
    assert np.all(np.abs(T / 1200.0 - 1) < 5e-4)


def test_dark_model_bad_inputs():
    with pytest.raises(ValueError, match="distinct integration times"):
        fit_dark_model(np.zeros((3, 2, 2)), [1e-3, 1e-3, 2e-3], degree=2)
    with pytest.raises(ValueError, match="3 entries for 2"):
        fit_dark_model(np.zeros((2, 2, 2)), [1e-3, 2e-3, 3e-3], degree=1)
    model = fit_dark_model(np.zeros((3, 2, 2)), [1e-3, 2e-3, 3e-3], degree=1)
    with pytest.raises(ValueError, match="beyond 1.5×"):
        model.dark_frame(1.0)
    with pytest.raises(ValueError, match="does not match"):
        model.subtract(np.zeros((3, 3)), 1e-3)


def test_demosaic_bilinear_is_exact_on_linear_images():
    from pyrosynth.recon.preprocessing import demosaic_bilinear

    rows, cols = 12, 16
    R, C = np.mgrid[:rows, :cols].astype(float)
    planes = np.stack([100 + 2 * R + 3 * C, 50 + R - C, 80 - 0.5 * R + 0.25 * C], -1)
    mosaic = np.empty((rows, cols))
    mosaic[0::2, 0::2] = planes[0::2, 0::2, 0]
    mosaic[0::2, 1::2] = planes[0::2, 1::2, 1]
    mosaic[1::2, 0::2] = planes[1::2, 0::2, 1]
    mosaic[1::2, 1::2] = planes[1::2, 1::2, 2]
    out = demosaic_bilinear(mosaic)
    # bilinear interpolation reproduces linear ramps exactly away from the mirrored border
    np.testing.assert_allclose(out[2:-2, 2:-2], planes[2:-2, 2:-2], atol=1e-9)
    flat = demosaic_bilinear(np.full((6, 6), 7.0))
    np.testing.assert_allclose(flat, 7.0)
    with pytest.raises(ValueError, match="Bayer pattern"):
        demosaic_bilinear(mosaic, pattern="XYZW")
