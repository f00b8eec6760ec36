"""recon's model of a focused plenoptic camera: projection, 3D points from corresponding image points, principal rays.

Written from the papers' equations alone (recon never sees the simulator's camera): the
calibration paper (Sun et al. 2016, eqs. 5–8, 16, 21–22) and the light-field paper (eqs. 1–8).
A thin main lens of focal length ``f`` at Z = 0, a microlens array (MLA) a distance ``L`` behind
it, the sensor ``l_m`` behind the MLA; pixel pitch ``dx``; the optical axis meets the sensor at
the principal point (u0, v0).

Frames and symbols
------------------
* **Camera frame**: OpenCV's (x right, y down, z forward into the scene) [m], origin at the main
  lens centre.  Pixels (u, v) in OpenCV's convention (pixel centres at integers).  The raw image
  shows the scene upright (the main lens inverts, the read-out inverts back).
* **Virtual image point** V of a scene point (x, y, z): the main lens images it at the distance
  b = f z/(z − f) (eq. 21) behind the lens, laterally at b·(x, y)/z (eq. 22); in pixels of the
  sensor V = (u0, v0) + f·(x, y)/((z − f)·dx) — a pinhole projection from the front focal point
  with focal length f.  Its distance from the MLA is S_v = L − b (signed: < 0 when V lies behind
  the MLA, on the sensor's side: the Galilean set-up of the calibration paper's Table I).
* **Lens centre** M_k [px]: microlens k's centre projected orthogonally onto the sensor (the M_x
  of eqs. 5 and 16, the D(m, n) of the light-field paper).  The white image shows instead the
  **micro-image centre** C_k, where the line from the main-lens centre through M_k meets the
  sensor: C_k − pp = (M_k − pp)(1 + l_m/L).  The calibration paper identifies the two; here they
  are kept apart.
* **Image point** of V through lens k (eqs. 5, 7; light-field eq. 4):
  x_k = M_k + β_m (M_k − V), β_m = l_m/S_v (eq. 16).  It is seen where it falls inside lens k's
  micro-image (then the ray from V through M_k passes the main-lens stop).

3D points (light-field paper eqs. 5–8 on a hexagonal or rectangular lattice): for a point seen
through lenses k, x_k = (1 + β_m) M_k − β_m V is linear in (1 + β_m) and β_m V; a least-squares fit
over all its image points gives β_m (eq. 5/6: the disparity between any two is (1 + β_m)(M_k − M_j))
and V (eq. 7); S_v = l_m/β_m, b = L − S_v and the main lens's thin-lens equation give the point (eq. 8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from pyrosynth.recon._checks import finite_array, frozen_array, positive_scalar

__all__ = [
    "PlenopticIntrinsics",
    "MicrolensArray",
    "CorrespondingPoints",
    "CalibratedPlenopticCamera",
    "triangulate_corresponding_points",
    "world_pose_from_board",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class PlenopticIntrinsics:
    """The calibrated optics of a focused plenoptic camera (see the module docstring).

    Parameters
    ----------
    pixel_pitch : float               dx [m] (square pixels).
    f : float                         Main-lens focal length [m].
    L : float                         Main lens – MLA distance [m].
    l_m : float                       MLA – sensor distance [m], < L.
    principal_point_px : (u0, v0)     Where the optical axis meets the sensor [px].
    """

    pixel_pitch: float
    f: float
    L: float
    l_m: float
    principal_point_px: tuple[float, float]

    def __post_init__(self) -> None:
        for name, high in (("pixel_pitch", 1e-3), ("f", 10.0), ("L", 10.0), ("l_m", 0.1)):
            v = positive_scalar(getattr(self, name), f"plenoptic intrinsics: {name}", "m")
            if v > high:
                raise ValueError(
                    f"plenoptic intrinsics: {name} must be in metres, <= {high:g} m; got {v!r} — "
                    "millimetres passed where metres are expected?"
                )
            object.__setattr__(self, name, v)
        if self.l_m >= self.L:
            raise ValueError(f"plenoptic intrinsics: l_m = {self.l_m!r} m must be < L = {self.L!r} m")
        pp = finite_array(self.principal_point_px, "plenoptic intrinsics: principal_point_px", "px")
        if pp.shape != (2,):
            raise ValueError(f"plenoptic intrinsics: principal_point_px must be (u0, v0) [px]; got shape {pp.shape}")
        object.__setattr__(self, "principal_point_px", (float(pp[0]), float(pp[1])))

    @property
    def pp(self) -> NDArray[np.float64]:
        """(u0, v0) [px] as an array."""
        return np.array(self.principal_point_px)

    @property
    def epsilon(self) -> float:
        """l_m/L [-]: micro-image centres sit (1 + l_m/L) times further from the axis than lens centres."""
        return self.l_m / self.L

    def image_distance(self, z: ArrayLike) -> NDArray[np.float64]:
        """b = f z/(z − f) [m] of object depths z [m] (thin lens, eq. 21)."""
        z = np.asarray(z, float)
        return self.f * z / (z - self.f)

    def S_v(self, z: ArrayLike) -> NDArray[np.float64]:
        """S_v = L − b [m]: signed distance MLA – virtual image of depths z [m]."""
        return self.L - self.image_distance(z)

    def beta_m(self, z: ArrayLike) -> NDArray[np.float64]:
        """β_m = l_m/S_v [-] of depths z [m] (eq. 16)."""
        return self.l_m / self.S_v(z)

    def virtual_image_px(self, points: ArrayLike) -> NDArray[np.float64]:
        """V [px] of camera-frame points (n, 3) [m] (z > f): (u0, v0) + f (x, y)/((z − f) dx)."""
        P = np.atleast_2d(np.asarray(points, float))
        return self.pp + self.f * P[:, :2] / ((P[:, 2:3] - self.f) * self.pixel_pitch)

    def lens_centres_px(self, micro_image_centres_px: ArrayLike) -> NDArray[np.float64]:
        """M_k [px] of micro-image centres C_k [px]: pp + (C_k − pp)/(1 + l_m/L)."""
        C = np.asarray(micro_image_centres_px, float)
        return self.pp + (C - self.pp) / (1.0 + self.epsilon)

    def to_dict(self) -> dict[str, Any]:
        return {
            "pixel_pitch": self.pixel_pitch,
            "f": self.f,
            "L": self.L,
            "l_m": self.l_m,
            "principal_point_px": list(self.principal_point_px),
        }


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class MicrolensArray:
    """The microlenses as the white image shows them.

    Parameters
    ----------
    micro_image_centres_px : (n, 2)   Micro-image centre C_k of every lens (u, v) [px].
    micro_image_radius_px : float     Radius of a micro-image (the main-lens stop's image) [px].
    lens_type : (n,) int or None      Lens type 0, 1, 2 (multi-focus arrays) or None (one type).
    pitch_px : float                  Micro-image pitch [px] (the lattice's spacing of C).
    layout : str                      ``"hexagonal"`` or ``"rectangular"``.
    """

    micro_image_centres_px: NDArray[np.float64]
    micro_image_radius_px: float
    pitch_px: float
    layout: str = "hexagonal"
    lens_type: NDArray[np.int64] | None = None
    _tree: Any = None

    def __post_init__(self) -> None:
        C = frozen_array(self.micro_image_centres_px, "micro_image_centres_px", "px", ndim=2)
        if C.shape[1] != 2 or len(C) < 2:
            raise ValueError(f"micro_image_centres_px must have shape (n >= 2, 2) [px]; got {C.shape}")
        object.__setattr__(self, "micro_image_centres_px", C)
        object.__setattr__(
            self, "micro_image_radius_px", positive_scalar(self.micro_image_radius_px, "micro_image_radius_px", "px")
        )
        object.__setattr__(self, "pitch_px", positive_scalar(self.pitch_px, "pitch_px", "px"))
        if self.layout not in ("hexagonal", "rectangular"):
            raise ValueError(f"layout must be 'hexagonal' or 'rectangular'; got {self.layout!r}")
        if self.lens_type is not None:
            t = np.asarray(self.lens_type)
            if t.shape != (len(C),) or not np.issubdtype(t.dtype, np.integer):
                raise ValueError(f"lens_type must be {len(C)} integers; got shape {t.shape}, dtype {t.dtype}")
            t = t.astype(np.int64)
            t.flags.writeable = False
            object.__setattr__(self, "lens_type", t)
        object.__setattr__(self, "_tree", cKDTree(C))

    def __len__(self) -> int:
        return len(self.micro_image_centres_px)

    def nearest(self, uv: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Distance [px] to, and index of, the micro-image centre nearest each (u, v) [px] (the home lens)."""
        d, k = self._tree.query(np.asarray(uv, float))
        return np.asarray(d, float), np.asarray(k, np.int64)

    def neighbours(self, n: int) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Distances [px] and indices (lenses, n) of each lens's n nearest other lenses."""
        d, k = self._tree.query(self.micro_image_centres_px, n + 1)
        return np.asarray(d[:, 1:], float), np.asarray(k[:, 1:], np.int64)

    def within(self, uv: ArrayLike, radius: ArrayLike) -> list[list[int]]:
        """Indices of the lenses whose micro-image centre lies within ``radius`` [px] of each (u, v) [px]."""
        uv = np.atleast_2d(np.asarray(uv, float))
        r = np.broadcast_to(np.asarray(radius, float), (len(uv),))
        return [self._tree.query_ball_point(p, float(rr)) for p, rr in zip(uv, r)]


@dataclass(frozen=True, slots=True, eq=False)
class CorrespondingPoints:
    """Image points of a set of points: one row per (point, lens).

    Attributes
    ----------
    point_index : (m,) int      Which point.
    lens_index : (m,) int       Which lens (row of the :class:`MicrolensArray`).
    position_px : (m, 2)        Image point (u, v) [px].
    offset_fraction : (m,)      |x_k − C_k| over the micro-image radius [-] (< 1: inside its micro-image).
    """

    point_index: NDArray[np.int64]
    lens_index: NDArray[np.int64]
    position_px: NDArray[np.float64]
    offset_fraction: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.point_index)


def image_points(
    intrinsics: PlenopticIntrinsics, mla: MicrolensArray, points: ArrayLike, *, max_offset_fraction: float = 1.0
) -> CorrespondingPoints:
    """Every image point x_k = M_k + β_m (M_k − V) of camera-frame points (n, 3) [m] that falls within
    ``max_offset_fraction`` of a micro-image radius of its lens's micro-image centre (eqs. 5, 7)."""
    P = np.atleast_2d(finite_array(points, "points", "m"))
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3) [m]; got {P.shape}")
    if np.any(P[:, 2] <= intrinsics.f):
        raise ValueError(
            f"points must lie beyond the main lens's focal length z > f = {intrinsics.f!r} m (a real "
            f"virtual image); got z min {P[:, 2].min()!r} m"
        )
    pp, eps = intrinsics.pp, intrinsics.epsilon
    V = intrinsics.virtual_image_px(P)
    beta = intrinsics.beta_m(P[:, 2])
    r = mla.micro_image_radius_px * max_offset_fraction
    # x_k − C_k = (C_k − pp)(β − ε)/(1 + ε) − β (V − pp): inside radius r iff C_k lies within
    # r (1 + ε)/|β − ε| of pp + β (1 + ε)/(β − ε) (V − pp)
    centre = pp + (beta * (1 + eps) / (beta - eps))[:, None] * (V - pp)
    reach = r * (1 + eps) / np.abs(beta - eps)
    C = mla.micro_image_centres_px
    rows_p, rows_k = [], []
    for n, ks in enumerate(mla.within(centre, reach * (1 + 1e-9) + 1e-9)):
        rows_p += [n] * len(ks)
        rows_k += ks
    pi, ki = np.asarray(rows_p, np.int64), np.asarray(rows_k, np.int64)
    M = intrinsics.lens_centres_px(C[ki])
    x = M + beta[pi, None] * (M - V[pi])
    frac = np.hypot(*(x - C[ki]).T) / mla.micro_image_radius_px
    keep = frac <= max_offset_fraction
    order = np.lexsort((ki[keep], pi[keep]))
    return CorrespondingPoints(
        point_index=pi[keep][order],
        lens_index=ki[keep][order],
        position_px=x[keep][order],
        offset_fraction=frac[keep][order],
    )


def triangulate_corresponding_points(
    intrinsics: PlenopticIntrinsics, lens_centres_px: ArrayLike, positions_px: ArrayLike
) -> dict[str, Any]:
    """The 3D point of one set of corresponding image points (light-field paper eqs. 5–8, any lattice).

    Parameters
    ----------
    intrinsics : PlenopticIntrinsics
    lens_centres_px : (m, 2)   Lens centres M_k [px] of the lenses that see the point, m >= 2, not all equal.
    positions_px : (m, 2)      Its image points x_k [px].

    Returns
    -------
    dict  ``point`` (3,) camera frame [m]; ``beta_m`` [-]; ``virtual_image_px`` (2,) [px]; ``S_v`` [m];
          ``residual_rms_px`` [px] of the linear fit (NaN with two lenses: no redundancy).
    """
    M = finite_array(lens_centres_px, "lens_centres_px", "px").reshape(-1, 2)
    x = finite_array(positions_px, "positions_px", "px").reshape(-1, 2)
    if len(M) != len(x) or len(M) < 2:
        raise ValueError(f"need >= 2 image points with one lens centre each; got {len(x)} points, {len(M)} centres")
    if np.ptp(M, axis=0).max() < 1e-9:
        raise ValueError("the image points must lie in different microlenses (eq. 16 needs M_u1 != M_u2)")
    pp = intrinsics.pp
    # x_k − pp = a (M_k − pp) + w with a = 1 + β_m, w = −β_m (V − pp): linear least squares in (a, w_u, w_v)
    A = np.zeros((2 * len(M), 3))
    A[0::2, 0], A[1::2, 0] = M[:, 0] - pp[0], M[:, 1] - pp[1]
    A[0::2, 1], A[1::2, 2] = 1.0, 1.0
    sol, *_ = np.linalg.lstsq(A, (x - pp).reshape(-1), rcond=None)
    beta = sol[0] - 1.0
    if abs(beta) < 1e-9:
        raise ValueError("the image points show no disparity (β_m = 0: the virtual image lies at infinity)")
    V = pp - sol[1:] / beta
    res = A @ sol - (x - pp).reshape(-1)
    dof = 2 * len(M) - 3
    S_v = intrinsics.l_m / beta
    b = intrinsics.L - S_v
    z = intrinsics.f * b / (b - intrinsics.f)  # eq. 8 (thin lens: 1/z + 1/b = 1/f)
    xy = (V - pp) * intrinsics.pixel_pitch * (z - intrinsics.f) / intrinsics.f
    return {
        "point": np.array([xy[0], xy[1], z]),
        "beta_m": float(beta),
        "virtual_image_px": V,
        "S_v": float(S_v),
        "residual_rms_px": float(math.sqrt(res @ res / dof)) if dof > 0 else math.nan,
    }


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class CalibratedPlenopticCamera:
    """A calibrated focused plenoptic camera: every pixel's principal ray, projection, 3D points.

    Parameters
    ----------
    intrinsics : PlenopticIntrinsics
    mla : MicrolensArray
    resolution : (cols, rows)  Sensor size [px].
    rotation : (3, 3) or None  World → camera rotation R (x_cam = R X + t) [-]; default identity (world = camera).
    translation : (3,) or None t [m]; default 0.
    """

    intrinsics: PlenopticIntrinsics
    mla: MicrolensArray
    resolution: tuple[int, int]
    rotation: NDArray[np.float64] | None = None
    translation: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        res = tuple(self.resolution)
        if len(res) != 2 or not all(
            isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 1 for n in res
        ):
            raise ValueError(f"resolution must be (cols, rows), integers >= 1 [px]; got {self.resolution!r}")
        object.__setattr__(self, "resolution", (int(res[0]), int(res[1])))
        R = frozen_array(np.eye(3) if self.rotation is None else self.rotation, "rotation", "-", ndim=2)
        t = frozen_array(np.zeros(3) if self.translation is None else self.translation, "translation", "m", ndim=1)
        if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
            raise ValueError(f"rotation must be a proper 3x3 rotation matrix; got {R.tolist()!r}")
        if t.shape != (3,):
            raise ValueError(f"translation must have 3 entries [m]; got shape {t.shape}")
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "translation", t)

    def with_pose(self, rotation: ArrayLike, translation: ArrayLike) -> CalibratedPlenopticCamera:
        """The same camera with another world frame (e.g. one board's: the calibration paper's burner frame)."""
        return replace(self, rotation=np.asarray(rotation, float), translation=np.asarray(translation, float))

    def read_out(
        self, *, offset_px: tuple[int, int] = (0, 0), resolution: tuple[int, int] | None = None, binning: int = 1
    ) -> CalibratedPlenopticCamera:
        """The same camera read out through a sensor window and with pixel binning, as a lab reads out a camera
        calibrated at full resolution: the window's top-left native pixel is ``offset_px`` (u, v), it is
        ``resolution`` (cols, rows) native pixels large (default: the rest of the sensor) and each output pixel sums
        ``binning`` × ``binning`` native ones.  Native pixel u becomes (u − u_off + ½)/b − ½ (pixel centres at
        integers); the pixel pitch grows b times, the optics and the pose stay; every lens is kept."""
        b = int(binning)
        if b != binning or b < 1:
            raise ValueError(f"read_out: binning must be an integer >= 1; got {binning!r}")
        off = np.asarray(offset_px)
        if off.shape != (2,) or not np.issubdtype(off.dtype, np.integer) or np.any(off < 0):
            raise ValueError(f"read_out: offset_px must be two integers >= 0 [px]; got {offset_px!r}")
        cols, rows = self.resolution
        size = (cols - int(off[0]), rows - int(off[1])) if resolution is None else tuple(int(n) for n in resolution)
        if size[0] < b or size[1] < b or off[0] + size[0] > cols or off[1] + size[1] > rows:
            raise ValueError(
                f"read_out: a window of {size[0]} x {size[1]} px at offset ({off[0]}, {off[1]}) px does not fit the "
                f"{cols} x {rows} px sensor (or holds no {b} x {b} bin)"
            )
        if size[0] % b or size[1] % b:
            raise ValueError(f"read_out: the window {size[0]} x {size[1]} px is not a multiple of the binning {b}")

        def to_new(uv: NDArray[np.float64]) -> NDArray[np.float64]:
            return (np.asarray(uv, float) - off + 0.5) / b - 0.5

        intr = self.intrinsics
        u0, v0 = (float(x) for x in to_new(intr.pp))
        new_intr = replace(intr, pixel_pitch=intr.pixel_pitch * b, principal_point_px=(u0, v0))
        mla = self.mla
        new_mla = MicrolensArray(
            micro_image_centres_px=to_new(mla.micro_image_centres_px),
            micro_image_radius_px=mla.micro_image_radius_px / b,
            pitch_px=mla.pitch_px / b,
            layout=mla.layout,
            lens_type=mla.lens_type,
        )
        return replace(self, intrinsics=new_intr, mla=new_mla, resolution=(size[0] // b, size[1] // b))

    def _pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(R, t) of the world → camera transform [-], [m]; the camera frame itself when no pose is set."""
        R = np.eye(3) if self.rotation is None else self.rotation
        t = np.zeros(3) if self.translation is None else self.translation
        return R, t

    def to_camera(self, points_world: ArrayLike) -> NDArray[np.float64]:
        """Camera-frame coordinates (n, 3) [m] of world points (n, 3) [m]."""
        R, t = self._pose()
        return np.atleast_2d(np.asarray(points_world, float)) @ R.T + t

    def project(self, points_world: ArrayLike, *, max_offset_fraction: float = 1.0) -> CorrespondingPoints:
        """All corresponding image points of world points (see :func:`image_points`)."""
        return image_points(
            self.intrinsics, self.mla, self.to_camera(points_world), max_offset_fraction=max_offset_fraction
        )

    def triangulate(self, lens_index: ArrayLike, positions_px: ArrayLike) -> dict[str, Any]:
        """The world point of one set of corresponding image points (:func:`triangulate_corresponding_points`)."""
        k = np.asarray(lens_index, np.int64)
        M = self.intrinsics.lens_centres_px(self.mla.micro_image_centres_px[k])
        out = triangulate_corresponding_points(self.intrinsics, M, positions_px)
        out["point"] = (out["point"] - self.translation) @ self.rotation
        return out

    def principal_rays(self, rows: slice | None = None) -> dict[str, NDArray]:
        """Every pixel's principal ("corresponding") ray: from the pixel centre through its lens centre, refracted
        by the main lens (eqs. 21–22); its lens is the one whose micro-image centre is nearest.

        Returns
        -------
        dict of arrays of shape (n_rows, cols[, 3]): ``origin`` on the main-lens plane (world) [m], ``direction``
        (world, unit, towards the scene), ``valid`` (bool: the pixel lies inside its lens's micro-image, i.e. the
        ray passes the main-lens stop), ``lens_index`` (int64).
        """
        cols, nrows = self.resolution
        rows = rows or slice(0, nrows)
        v, u = np.mgrid[rows, 0:cols].astype(float)
        uv = np.stack([u.ravel(), v.ravel()], axis=1)
        dist, k = self.mla.nearest(uv)
        intr = self.intrinsics
        M = intr.lens_centres_px(self.mla.micro_image_centres_px[k])
        dx, pp = intr.pixel_pitch, intr.pp
        # camera frame: the sensor's +u runs along −x, +v along −y (the read-out undoes the main lens's inversion)
        xs, ms = -(uv - pp) * dx, -(M - pp) * dx  # lateral positions of pixel and lens centre [m]
        slope = (ms - xs) / intr.l_m  # lateral direction per unit z, pixel → lens centre (towards the scene)
        h = ms + intr.L * slope  # where it meets the main-lens plane [m]
        out_slope = slope - h / intr.f
        d = np.concatenate([out_slope, np.ones((len(uv), 1))], axis=1)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        origin = np.concatenate([h, np.zeros((len(uv), 1))], axis=1)
        R, t = self._pose()
        shape = u.shape
        return {
            "origin": ((origin - t) @ R).reshape(*shape, 3),
            "direction": (d @ R).reshape(*shape, 3),
            "valid": (dist <= self.mla.micro_image_radius_px).reshape(shape),
            "lens_index": k.reshape(shape),
        }


def world_pose_from_board(
    rotation: ArrayLike,
    translation: ArrayLike,
    board_to_world: ArrayLike,
    *,
    inner_corners: tuple[int, int],
    square_size: float,
    image_up_world: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The world → camera pose (R, t) (x_cam = R X + t) from one calibrated board image whose placement in the world
    the lab knows (the calibration paper's burner frame: a board placed at the burner).

    ``rotation``, ``translation``: the calibration's board → camera pose of that image (x_cam = R_b p + t_b for
    board points p = (i s, j s, 0), corners counted row by row as detected); ``board_to_world``: the 4×4 matrix taking
    the board's own corner coordinates (the same grid, counted from the corner the lab calls the first) to the world
    [m].  A checkerboard's detected corner order is fixed only up to a turn of 180° about its normal (the grid maps
    onto itself), so both readings are formed and the one whose image "up" (−y of the camera) lies nearer
    ``image_up_world`` (how the lab mounted the camera, roughly) is kept."""
    Rb = np.asarray(rotation, float)
    tb = np.asarray(translation, float)
    B = np.asarray(board_to_world, float)
    if Rb.shape != (3, 3) or tb.shape != (3,) or B.shape != (4, 4):
        raise ValueError(
            f"world_pose_from_board: rotation (3, 3), translation (3,) and board_to_world (4, 4) expected; got "
            f"{Rb.shape}, {tb.shape}, {B.shape}"
        )
    for name, Q in (("rotation", Rb), ("board_to_world's rotation", B[:3, :3])):
        if not (np.allclose(Q.T @ Q, np.eye(3), atol=1e-6) and np.linalg.det(Q) > 0):
            raise ValueError(f"world_pose_from_board: {name} must be a proper rotation (orthonormal, det +1)")
    cols, rows = (int(n) for n in inner_corners)
    s = positive_scalar(square_size, "world_pose_from_board: square_size", "m")
    up = np.asarray(image_up_world, float)
    turn = np.eye(4)
    turn[:3, :3] = np.diag([-1.0, -1.0, 1.0])
    turn[:3, 3] = [(cols - 1) * s, (rows - 1) * s, 0.0]
    best: tuple[float, NDArray[np.float64], NDArray[np.float64]] | None = None
    for T in (np.eye(4), turn):  # detected p → the lab's board coordinates T p → world B T p
        M = B @ T
        R = Rb @ M[:3, :3].T
        t = tb - R @ M[:3, 3]
        score = float(np.dot(R.T @ np.array([0.0, -1.0, 0.0]), up))
        if best is None or score > best[0]:
            best = (score, R, t)
    assert best is not None
    if abs(best[0]) < 0.1 * float(np.linalg.norm(up)):
        raise ValueError(
            "world_pose_from_board: image_up_world lies almost along the board's normal or the view's axis: it cannot "
            "tell the board's two corner orders apart"
        )
    return best[1], best[2]
