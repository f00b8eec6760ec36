"""The plenoptic calibration (modified Zhang + bundle adjustment) on exactly projected image points.

Oracle: the simulator's exact projection (tests/_plenoptic.py) of a 22 x 10 board of 4 mm squares in six
poses through the r29-like camera (a 2048 x 1536 window).  Without noise the adjustment must return the true
optics to float64 round-off; with 0.1 px of Gaussian noise per coordinate, within 3σ of its own uncertainty
(and the issue's 0.5 %), and its reprojection error must be the noise's (mean of a Rayleigh distribution of
σ = 0.1 px: 0.125 px).
"""

from __future__ import annotations

import numpy as np
import pytest
from _plenoptic import board, board_poses, datasheet, image_points, r29, true_mla

from pyrosynth.recon.plenoptic_calibration import calibrate_plenoptic_Sun2016, corner_disparity_fit


@pytest.fixture(scope="module")
def setup():
    o = r29()
    obj = board()
    poses = board_poses(o, obj, n_random=2)
    return o, obj, poses, true_mla(o)


def test_exact_image_points_give_the_true_camera(setup):
    o, obj, poses, mla = setup
    images, truth = image_points(o, obj, poses)
    cal = calibrate_plenoptic_Sun2016(images, obj, mla, datasheet(o, prior=None))
    I = cal.intrinsics
    for name, true in (("f", o.f_main), ("L", o.L), ("l_m", o.l_m)):
        assert getattr(I, name) == pytest.approx(true, rel=1e-9), name
    np.testing.assert_allclose(I.principal_point_px, o.principal_point_px, atol=1e-6)
    for R, t, P in zip(cal.rotations, cal.translations, truth):
        np.testing.assert_allclose(obj @ R.T + t, P, atol=1e-9)
    assert max(r["max"] for r in cal.reprojection) < 1e-6
    # the paper's closed form on the same exact data: it identifies lens and micro-image centres and Zhang's α·dx
    # with L − S_v, which costs it ~10 % in l_m and S_v on this camera (reported, not used)
    assert abs(cal.closed_form["l_m"] / o.l_m - 1) > 0.03


def test_noisy_image_points_within_their_uncertainty(setup):
    o, obj, poses, mla = setup
    images, truth = image_points(o, obj, poses, noise_px=0.1)
    for prior in (None, 2e-4):
        cal = calibrate_plenoptic_Sun2016(images, obj, mla, datasheet(o, prior=prior))
        I = cal.intrinsics
        for name, true in (("f", o.f_main), ("L", o.L), ("l_m", o.l_m)):
            err = getattr(I, name) - true
            assert abs(err) < 3 * cal.sigma[name] + 1e-12, (prior, name, err, cal.sigma[name])
            assert abs(err / true) < 5e-3  # the 0.5 %
        for r in cal.reprojection:
            assert r["mean"] == pytest.approx(0.1 * np.sqrt(np.pi / 2), rel=0.1)  # Rayleigh mean of 0.1 px noise
    # the pitch prior (l_m/L from the nominal microlens pitch to 0.02 %, i.e. to 1.7 % of l_m/L; weighted against the
    # image points' own scatter) adds what it knows: a smaller σ of l_m, never more than the data's alone
    alone = calibrate_plenoptic_Sun2016(images, obj, mla, datasheet(o, None)).sigma["l_m"]
    assert 0.3 * alone < cal.sigma["l_m"] < alone


def test_corner_disparity_fit_is_eq_16_and_drops_outliers():
    rng = np.random.default_rng(3)
    C = rng.uniform(0, 100, (12, 2))
    lam, t = 0.77, np.array([3.0, -2.0])
    uv = lam * C + t
    uv[4] += [2.0, 0.0]  # a mis-detection
    l_fit, t_fit, inl, rms = corner_disparity_fit(C, uv)
    assert l_fit == pytest.approx(lam, abs=1e-12) and np.allclose(t_fit, t, atol=1e-10)
    assert not inl[4] and inl.sum() == 11 and rms < 1e-9
    # eq. 16 itself: β_m = (u1 − u2)/(M_u1 − M_u2) − 1 from any two of the points
    assert (uv[0, 0] - uv[1, 0]) / (C[0, 0] - C[1, 0]) - 1 == pytest.approx(lam - 1)


def test_too_few_images_are_refused(setup):
    o, obj, poses, mla = setup
    images, _ = image_points(o, obj, poses[:2])
    with pytest.raises(ValueError, match=">= 3 board images"):
        calibrate_plenoptic_Sun2016(images, obj, mla, datasheet(o))


def test_every_step_is_registered_once_per_kind():
    from pyrosynth.recon.plenoptic_steps import PLENOPTIC_STEPS, STEP_KINDS

    assert sorted(PLENOPTIC_STEPS[n].step for n in PLENOPTIC_STEPS) == sorted(STEP_KINDS)
    with pytest.raises(ValueError, match="unknown plenoptic step"):
        PLENOPTIC_STEPS["nope"]


def test_step_registry_options_are_the_functions_own_defaults():
    """The registry lists each step's options with their defaults (what `step_options` may change): they must be the
    function's keyword defaults, or the listing misinforms (it said max_offset 0.75 after the default became 0.65)."""
    import inspect

    from pyrosynth.recon.plenoptic_steps import PLENOPTIC_STEPS

    for name in PLENOPTIC_STEPS:
        info = PLENOPTIC_STEPS[name]
        params = inspect.signature(info.function).parameters
        for key, value in info.options.items():
            assert key in params, (name, key)
            assert params[key].default == value, (name, key, params[key].default, value)
