"""3D surface from stereo correspondences: triangulation, normals by PCA, observation angles (stereo-NIR §4).

:func:`triangulate_points`
    Both image points undistorted (``cv2.undistortPointsIter``) to normalised coordinates and
    triangulated linearly (DLT, ``cv2.triangulatePoints``) with P₁ = [I | 0], P₂ = [R | T]: the
    point in the calibrated left-camera frame (OpenCV: x right, y down, z forward) [m].

:func:`estimate_normals_pca`
    "The PCA of n nearest neighbours for each point ... The eigenvector associated with the
    smallest eigenvalue is a statistical approximation of a point's normal": here the neighbours
    are all points within ``radius_m`` (a stated radius rather than a count, so that the
    neighbourhood is the same patch of surface wherever the sampling density changes with
    distance and angle), found with ``scipy.spatial.cKDTree``; the covariance of every
    neighbourhood is accumulated with one sparse matrix product.  Normals are oriented toward
    the viewpoint (the left camera's centre, the origin).  :func:`estimate_normals_open3d` does the
    same with Open3D's ``estimate_normals`` (hybrid radius / max-nn search) where Open3D is installed.

:func:`observation_angles`
    θ = arccos(n · v̂), v̂ the unit vector from the point to the camera centre: the angle
    between the surface normal and the view ray, the θ of ε(λ, θ).
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.recon._checks import finite_array, positive_scalar
from pyrosynth.recon.stereo_calibration import StereoCalibration
from pyrosynth.recon.stereo_matching import undistort_px

__all__ = [
    "triangulate_points",
    "estimate_normals_pca",
    "estimate_normals_open3d",
    "observation_angles",
    "orient_toward",
]


def triangulate_points(calibration: StereoCalibration, left_px: ArrayLike, right_px: ArrayLike) -> NDArray[np.float64]:
    """3D points of matched pixels in the calibrated left-camera frame.

    Parameters
    ----------
    calibration : StereoCalibration   The rig.
    left_px, right_px : array_like (n, 2)  Matched (u, v) in the original images [px].

    Returns
    -------
    ndarray (n, 3)  Points [m] (OpenCV left-camera frame).
    """
    if not isinstance(calibration, StereoCalibration):
        raise TypeError(f"calibration must be a StereoCalibration; got {type(calibration).__name__}")
    pl = np.asarray(finite_array(left_px, "left_px", "px"), np.float64).reshape(-1, 2)
    pr = np.asarray(finite_array(right_px, "right_px", "px"), np.float64).reshape(-1, 2)
    if len(pl) != len(pr):
        raise ValueError(f"left_px and right_px must have the same number of points; got {len(pl)} and {len(pr)}")
    if len(pl) == 0:
        return np.zeros((0, 3))
    xl = undistort_px(pl, calibration.K1, calibration.D1)
    xr = undistort_px(pr, calibration.K2, calibration.D2)
    P1 = np.hstack([np.eye(3), np.zeros((3, 1))])
    P2 = np.hstack([calibration.R, calibration.T.reshape(3, 1)])
    X = cv2.triangulatePoints(P1, P2, xl.T.copy(), xr.T.copy())
    return (X[:3] / X[3]).T


def orient_toward(normals: ArrayLike, points: ArrayLike, viewpoint: ArrayLike = (0.0, 0.0, 0.0)) -> NDArray[np.float64]:
    """``normals`` (n, 3) flipped where needed so that n · (viewpoint − p) >= 0 [-]."""
    n = np.array(normals, np.float64).reshape(-1, 3)
    p = np.asarray(points, np.float64).reshape(-1, 3)
    v = np.asarray(viewpoint, np.float64).reshape(3) - p
    flip = np.einsum("ij,ij->i", n, v) < 0
    n[flip] *= -1.0
    return n


def _check_points(points: ArrayLike) -> NDArray[np.float64]:
    p = np.asarray(finite_array(points, "points", "m"), np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3) [m]; got {p.shape}")
    return p


def estimate_normals_pca(
    points: ArrayLike,
    radius_m: float,
    *,
    min_neighbours: int = 10,
    viewpoint: ArrayLike = (0.0, 0.0, 0.0),
    weights: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Unit normals by PCA of the neighbours within ``radius_m`` (module docstring).

    Parameters
    ----------
    points : array_like (n, 3)   Points [m].
    radius_m : float             Neighbourhood radius [m].
    min_neighbours : int         Fewest points (the point included) for a normal [-], >= 3.
    viewpoint : (x, y, z)        Where the normals point toward [m] (the camera centre).
    weights : array_like (n,), optional  Weight of each point as a neighbour [-], >= 0 (e.g. the matching
                                 window's support: points whose window reached past an edge count less).

    Returns
    -------
    ndarray (n, 3)  Unit normals [-]; NaN rows where the neighbourhood has too few points.
    """
    from scipy.sparse import csr_matrix
    from scipy.spatial import cKDTree

    p = _check_points(points)
    r = positive_scalar(radius_m, "radius_m", "m")
    if r > 10:
        raise ValueError(f"radius_m must be in metres; got {r!r} — millimetres passed?")
    if not (isinstance(min_neighbours, int) and min_neighbours >= 3):
        raise ValueError(f"min_neighbours must be an integer >= 3; got {min_neighbours!r}")
    out = np.full(p.shape, np.nan)
    if len(p) == 0:
        return out
    c = p - p.mean(axis=0)  # centred: the moments below then lose no digits
    tree = cKDTree(c)
    lists = tree.query_ball_point(c, r)
    counts = np.array([len(v) for v in lists])
    indptr = np.concatenate([[0], np.cumsum(counts)])
    indices = np.concatenate([np.asarray(v, np.int64) for v in lists]) if indptr[-1] else np.zeros(0, np.int64)
    w = np.ones(len(c)) if weights is None else np.asarray(finite_array(weights, "weights", "-"), float).ravel()
    if w.shape != (len(c),) or np.any(w < 0):
        raise ValueError(f"weights must be one value >= 0 per point; got shape {w.shape}")
    A = csr_matrix((w[indices], indices, indptr), shape=(len(c), len(c)))  # row i: weights of i's neighbours
    wsum = np.asarray(A.sum(axis=1)).ravel()
    safe = np.maximum(wsum, 1e-300)
    m = np.asarray(A @ c) / safe[:, None]
    cov = np.empty((len(c), 3, 3))
    for i in range(3):
        for j in range(i, 3):
            cov[:, i, j] = cov[:, j, i] = np.asarray(A @ (c[:, i] * c[:, j])) / safe - m[:, i] * m[:, j]
    ok = (counts >= min_neighbours) & (wsum > 0)
    if ok.any():
        _, vec = np.linalg.eigh(cov[ok])  # ascending eigenvalues: column 0 is the normal
        out[ok] = orient_toward(vec[:, :, 0], p[ok], viewpoint)
    return out


def estimate_normals_open3d(
    points: ArrayLike, radius_m: float, *, max_nn: int = 200, viewpoint: ArrayLike = (0.0, 0.0, 0.0)
) -> NDArray[np.float64]:
    """Unit normals with Open3D's ``estimate_normals`` (``KDTreeSearchParamHybrid(radius, max_nn)``), oriented
    toward ``viewpoint`` [m]; ValueError where Open3D is not installed (it is optional)."""
    p = _check_points(points)
    r = positive_scalar(radius_m, "radius_m", "m")
    try:
        import open3d as o3d  # optional: pip install open3d
    except ImportError:
        raise ValueError("normal estimator 'pca_open3d' needs Open3D (pip install open3d); use 'pca_radius'") from None
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=r, max_nn=int(max_nn)))
    return orient_toward(np.asarray(cloud.normals), p, viewpoint)


def observation_angles(
    points: ArrayLike, normals: ArrayLike, viewpoint: ArrayLike = (0.0, 0.0, 0.0)
) -> NDArray[np.float64]:
    """θ = arccos(n · v̂) between each normal and the direction to ``viewpoint`` [rad], in [0, π/2] for oriented
    normals (NaN where the normal is NaN).

    Parameters
    ----------
    points : array_like (n, 3)   Points [m].
    normals : array_like (n, 3)  Unit normals [-].
    viewpoint : (x, y, z)        The camera centre [m].
    """
    p = np.asarray(points, np.float64).reshape(-1, 3)
    n = np.asarray(normals, np.float64).reshape(-1, 3)
    v = np.asarray(viewpoint, np.float64).reshape(3) - p
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return np.arccos(np.clip(np.abs(np.einsum("ij,ij->i", n, v)), 0.0, 1.0))
