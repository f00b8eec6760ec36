"""Stereo matching against exact correspondences: a textured plane seen by the preset's distorted rig.

Oracle (tests/_stereo_scene.py): each pixel area-integrated over 3 × 3 rays intersected with the plane in
closed form, the texture evaluated analytically; the true right-image position of a left pixel is its ray's
plane point through ``cv2.projectPoints``.  The images are noise-free, so what is left is the matchers'
own error (interpolation of a ~2 px speckle, the affine window on a plane seen in perspective).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from _stereo_scene import lab_rig, render_plane, true_match

from pyrosynth.recon.stereo_matching import (
    Correspondences,
    match_sgbm_refined,
    match_sift_epipolar,
    rectify_pair,
    speckle_mask,
    undistort_px,
)
from pyrosynth.recon.surface import triangulate_points

RIG = lab_rig()
CENTRE = np.array([0.02, 0.0, 0.5])


def _normal(tilt_deg: float) -> np.ndarray:
    t = np.radians(tilt_deg)
    return np.array([np.sin(t), 0.0, -np.cos(t)])


@pytest.fixture(scope="module")
def planes():
    """The plane facing the left camera and turned by 50°, 8 cm square, at 0.5 m."""
    return {tilt: render_plane(RIG, CENTRE, _normal(tilt), half_size_m=0.04, supersample=3) for tilt in (0.0, 50.0)}


@pytest.mark.parametrize("tilt, p50, p95", [(0.0, 0.03, 0.15), (50.0, 0.08, 0.4)])
def test_dense_matches_are_the_true_correspondences(planes, tilt, p50, p95):
    """Every left pixel of the plane is matched (>= 98 %), to the true right position within p50 / p95 px
    (measured 0.015 / 0.067 px facing, 0.039 / 0.27 px at 50°: the affine window's second-order error), and
    triangulates to the plane point (3D median < 0.2 mm; 0.05 / 0.13 mm measured)."""
    L, R = planes[tilt]
    c = match_sgbm_refined(L, R, RIG, left_mask=L > 0, right_mask=R > 0)
    assert isinstance(c, Correspondences) and c.method == "sgbm_refined"
    assert len(c) >= 0.98 * np.count_nonzero(L > 0)
    np.testing.assert_array_equal(c.left_px, np.round(c.left_px))  # pixel centres
    X, uv = true_match(RIG, CENTRE, _normal(tilt), c.left_px)
    err = np.linalg.norm(c.right_px - uv, axis=1)
    assert np.median(err) < p50 and np.percentile(err, 95) < p95, (np.median(err), np.percentile(err, 95))
    Y = triangulate_points(RIG, c.left_px, c.right_px)
    assert np.median(np.linalg.norm(Y - X, axis=1)) < 2e-4
    assert np.all((c.support > 0.25) & (c.support <= 1)) and np.all(c.score >= 0.5)


def test_sparse_sift_matches_satisfy_the_epipolar_constraint_and_the_truth(planes):
    """The paper's SIFT matcher: tens to hundreds of matches, each within 1 px of the other's epipolar line
    (the check it applies) and within 0.5 px of the true correspondence (SIFT's sub-pixel fit: measured
    p50 0.04 px facing)."""
    L, R = planes[0.0]
    s = match_sift_epipolar(L, R, RIG, left_mask=L > 0, right_mask=R > 0)
    assert len(s) > 50 and s.method == "sift_epipolar"
    ul = undistort_px(s.left_px, RIG.K1, RIG.D1, None, RIG.K1)
    ur = undistort_px(s.right_px, RIG.K2, RIG.D2, None, RIG.K2)
    lines = np.column_stack([ul, np.ones(len(ul))]) @ RIG.F.T
    d = np.abs(np.sum(lines * np.column_stack([ur, np.ones(len(ur))]), axis=1)) / np.hypot(lines[:, 0], lines[:, 1])
    assert d.max() <= 1.0
    _, uv = true_match(RIG, CENTRE, _normal(0.0), s.left_px)
    err = np.linalg.norm(s.right_px - uv, axis=1)
    assert np.median(err) < 0.1 and np.percentile(err, 90) < 0.5


def test_rectification_puts_correspondences_on_one_row():
    """Rectified with the module's parameters, a 3D point's two images share their row (to 1e-6 px) and its
    disparity is f·b/Z."""
    rect = rectify_pair(RIG, 2.0)
    gen = np.random.default_rng(0)
    X = np.column_stack([gen.uniform(-0.05, 0.05, 50), gen.uniform(-0.05, 0.05, 50), gen.uniform(0.4, 0.7, 50)])
    pl, _ = cv2.projectPoints(X.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), RIG.K1, RIG.D1)
    pr, _ = cv2.projectPoints(X.reshape(-1, 1, 3), cv2.Rodrigues(RIG.R)[0], RIG.T, RIG.K2, RIG.D2)
    a = undistort_px(pl.reshape(-1, 2), RIG.K1, RIG.D1, rect.R1, rect.P1)
    b = undistort_px(pr.reshape(-1, 2), RIG.K2, RIG.D2, rect.R2, rect.P2)
    np.testing.assert_allclose(a[:, 1], b[:, 1], atol=1e-6)
    Z = (X @ rect.R1.T)[:, 2]
    np.testing.assert_allclose(a[:, 0] - b[:, 0], rect.focal_px * rect.baseline_m / Z, rtol=1e-9)
    assert rect.size == (640, 512) and abs(rect.baseline_m - RIG.baseline_m) < 1e-9


def test_speckle_mask_separates_speckle_from_noise():
    gen = np.random.default_rng(4)
    img = gen.normal(0.0, 10.0, (64, 64))
    img[:, 32:] += 100.0 * (gen.random((64, 32)) > 0.5)  # speckle of mean 50, noise 10 per pixel
    m = speckle_mask(img, 10.0)
    assert m[:, 36:].mean() > 0.99 and m[:, :28].mean() < 0.01


def test_matcher_arguments_are_checked(planes):
    L, R = planes[0.0]
    with pytest.raises(ValueError, match="differs from the calibration"):
        match_sgbm_refined(L[:100], R, RIG)
    with pytest.raises(ValueError, match="near < far"):
        match_sgbm_refined(L, R, RIG, depth_range_m=(1.0, 0.5))
    with pytest.raises(ValueError, match="block_size"):
        match_sgbm_refined(L, R, RIG, block_size=4)
    with pytest.raises(ValueError, match="ratio"):
        match_sift_epipolar(L, R, RIG, ratio=1.5)
