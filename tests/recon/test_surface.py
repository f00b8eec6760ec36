"""Triangulation, PCA normals and observation angles against closed-form oracles."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from _stereo_scene import lab_rig

from pyrosynth.recon.surface import (
    estimate_normals_open3d,
    estimate_normals_pca,
    observation_angles,
    orient_toward,
    triangulate_points,
)


def test_triangulating_exactly_projected_points_recovers_them():
    """Points projected with cv2.projectPoints through both distorted cameras come back to 1e-9 m."""
    rig = lab_rig()
    rng = np.random.default_rng(1)
    X = np.column_stack([rng.uniform(-0.08, 0.08, 200), rng.uniform(-0.06, 0.06, 200), rng.uniform(0.4, 0.7, 200)])
    pl, _ = cv2.projectPoints(X.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), rig.K1, rig.D1)
    pr, _ = cv2.projectPoints(X.reshape(-1, 1, 3), cv2.Rodrigues(rig.R)[0], rig.T, rig.K2, rig.D2)
    Y = triangulate_points(rig, pl.reshape(-1, 2), pr.reshape(-1, 2))
    # undistortion iterated to 1e-12 and a linear solve in float64: far below a nanometre at 0.5 m
    np.testing.assert_allclose(Y, X, rtol=0, atol=1e-9)


def test_triangulation_checks_its_inputs():
    rig = lab_rig()
    with pytest.raises(ValueError, match="same number of points"):
        triangulate_points(rig, np.zeros((3, 2)), np.zeros((2, 2)))
    with pytest.raises(TypeError, match="StereoCalibration"):
        triangulate_points({"K1": 1}, np.zeros((1, 2)), np.zeros((1, 2)))
    assert triangulate_points(rig, np.zeros((0, 2)), np.zeros((0, 2))).shape == (0, 3)


def _plane_points(normal, centre, n=3000, half=0.03, noise=0.0, rng=0):
    gen = np.random.default_rng(rng)
    nrm = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(nrm, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(nrm, a)
    st = gen.uniform(-half, half, (n, 2))
    P = np.asarray(centre) + st[:, :1] * a + st[:, 1:] * b + noise * gen.standard_normal((n, 1)) * nrm
    return P, nrm


@pytest.mark.parametrize("tilt_deg", [0.0, 35.0, 70.0])
def test_pca_normals_of_an_exact_plane_are_its_normal_toward_the_camera(tilt_deg):
    t = np.radians(tilt_deg)
    P, n = _plane_points([np.sin(t), 0.0, -np.cos(t)], [0.02, -0.01, 0.5])
    N = estimate_normals_pca(P, 0.006)
    assert np.all(np.isfinite(N))
    # exact plane: the covariance's smallest eigenvalue is 0 and its eigenvector the normal (float64 round-off)
    np.testing.assert_allclose(np.abs(N @ n), 1.0, rtol=0, atol=1e-9)
    assert np.all(np.einsum("ij,ij->i", N, -P) > 0)  # toward the camera at the origin
    theta = observation_angles(P, N)
    v = -P / np.linalg.norm(P, axis=1, keepdims=True)
    np.testing.assert_allclose(theta, np.arccos(np.abs(v @ n)), atol=1e-7)  # arccos near 1: √(2·1e-9·...) bound


def test_pca_normals_on_a_sphere_are_radial_within_the_curvature_bound():
    """On a sphere of radius R a radius-r neighbourhood is a cap whose PCA normal is the radial direction at its
    centre (by symmetry) — exactly for an interior point."""
    gen = np.random.default_rng(2)
    R, c = 0.05, np.array([0.0, 0.0, 0.5])
    d = gen.standard_normal((20000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d = d[d[:, 2] < -0.3]  # the half the camera sees
    P = c + R * d
    N = estimate_normals_pca(P, 0.008)
    err = np.degrees(np.arccos(np.clip(np.abs(np.einsum("ij,ij->i", N, d)), 0, 1)))
    inner = d[:, 2] < -0.3 - 0.008 / R  # caps that the cut of the sampled half does not truncate
    # random sampling leaves the cap's centroid off its centre by ~r/√n_points: a few tenths of a degree
    assert np.median(err[inner]) < 0.5 and np.percentile(err[inner], 99) < 1.5


def test_pca_normals_noise_shrinks_with_the_radius_and_weights_and_guards():
    P, n = _plane_points([0.0, 0.0, -1.0], [0.0, 0.0, 0.5], n=4000, noise=2e-4, rng=3)
    err = {}
    for r in (0.004, 0.008):
        N = estimate_normals_pca(P, r)
        err[r] = np.median(np.degrees(np.arccos(np.clip(np.abs(N @ n), 0, 1))))
    # independent depth noise σ: slope error ~ σ / (r/2 · √N_r), N_r ∝ r² → falls as 1/r² (factor 4); allow 2.5
    assert err[0.008] < err[0.004] / 2.5
    # an isolated point has too few neighbours
    Q = np.vstack([P, [[1.0, 1.0, 1.0]]])
    assert np.all(np.isnan(estimate_normals_pca(Q, 0.004)[-1]))
    # zero weight: a far outlier in every neighbourhood changes nothing when it weighs nothing
    out = P.copy()
    out[0] += 0.003 * n
    w = np.ones(len(P))
    w[0] = 0.0
    np.testing.assert_allclose(
        estimate_normals_pca(out, 0.008, weights=w)[1:], estimate_normals_pca(P, 0.008, weights=w)[1:], atol=1e-12
    )
    with pytest.raises(ValueError, match="millimetres passed"):
        estimate_normals_pca(P, 8.0 * 1000)
    with pytest.raises(ValueError, match="min_neighbours"):
        estimate_normals_pca(P, 0.004, min_neighbours=2)


def test_orientation_and_angles_in_closed_form():
    P = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]])
    N = orient_toward(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]), P)
    np.testing.assert_array_equal(N, [[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]])
    np.testing.assert_allclose(np.degrees(observation_angles(P, N)), [0.0, 45.0], atol=1e-12)


def test_open3d_normals_agree_with_pca_or_say_it_is_missing():
    P, n = _plane_points([0.3, 0.0, -1.0], [0.0, 0.0, 0.5], n=2000)
    try:
        import open3d  # noqa: F401
    except ImportError:
        with pytest.raises(ValueError, match="needs Open3D"):
            estimate_normals_open3d(P, 0.006)
        return
    N = estimate_normals_open3d(P, 0.006)
    np.testing.assert_allclose(np.abs(N @ n), 1.0, atol=1e-6)
