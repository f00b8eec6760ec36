"""Geometric calibration of a focused plenoptic camera: the modified Zhang method of the calibration paper
(Sun et al. 2016, eqs. 5–20) and a bundle adjustment over every image point.

Input: for each board image, the corners' image points in the micro-images (which corner, which lens, where),
the board's printed layout, the micro-image centres (:mod:`pyrosynth.recon.plenoptic_centres`), the pixel pitch
and the data sheet (main-lens focal length and f-number, microlens pitch).  Steps of
:func:`calibrate_plenoptic_Sun2016`:

1. **Eq. 16, generalised**: a corner's image points in lenses k obey x_k = λ C_k + t (the disparity between
   any two is λ (C_k − C_j)); a least-squares fit over all of them (outliers beyond 4σ dropped) gives λ and t.
   The paper identifies lens and micro-image centres, so that β_m = λ − 1 and the virtual image point
   m' = −t/β_m (eq. 10; pixel coordinates taken from the sensor centre).
2. **Zhang** (``cv2.calibrateCamera``; square pixels, no skew, no distortion) on the m' of every board image:
   α = β (eqs. 12–13), (u0, v0) and one pose per image.
3. **Eqs. 17–20**: matched f-numbers L/D = l_m/d with D = f/N from the data sheet and d the micro-image
   diameter, then l_m, S_v, L.  This closed form is reported as the paper's result.
4. **The model of** :mod:`pyrosynth.recon.plenoptic_camera` **and a bundle adjustment**: the thin main lens makes
   the virtual image a pinhole projection from its front focal point with focal length f (so Zhang's α·dx is f,
   not the paper's L − S_v, and its translations are the front focal point's), β_m = l_m/(L − b(z)) varies
   with each corner's depth, and lens centres sit (1 + l_m/L) closer to the axis than micro-image centres.
   Starting from Zhang's f and poses and from L, l_m fitted to the corners' 1/β_m = (L − b)/l_m (a straight
   line in b), ``scipy.optimize.least_squares`` refines f, L, l_m, u0, v0 and every pose on all image points.
   The data sheet's microlens pitch p enters as a prior on l_m/L (the measured micro-image pitch is
   p (1 + l_m/L)) with the maker's stated tolerance; without it (``pitch_sigma_rel = None``) the fit stands on
   the image points alone.  1σ uncertainties are from the Jacobian at the solution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from pyrosynth.recon._checks import finite_array, positive_scalar
from pyrosynth.recon.plenoptic_camera import MicrolensArray, PlenopticIntrinsics

__all__ = [
    "BoardImagePoints",
    "PlenopticDatasheet",
    "PlenopticCalibration",
    "corner_disparity_fit",
    "calibrate_plenoptic_Sun2016",
]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BoardImagePoints:
    """The image points of one board image.

    Parameters
    ----------
    image : str             Label of the image (e.g. the shot ``pose_000``).
    corner : (m,) int       Index of the board corner (row of the board's object points).
    lens : (m,) int         Index of the lens (row of the :class:`MicrolensArray`).
    uv : (m, 2)             Image point [px].
    """

    image: str
    corner: NDArray[np.int64]
    lens: NDArray[np.int64]
    uv: NDArray[np.float64]

    def __post_init__(self) -> None:
        c, k = np.asarray(self.corner, np.int64).ravel(), np.asarray(self.lens, np.int64).ravel()
        uv = finite_array(self.uv, f"image {self.image!r}: uv", "px").reshape(-1, 2)
        if not len(c) == len(k) == len(uv):
            raise ValueError(
                f"image {self.image!r}: corner, lens and uv must have one row per image point; got "
                f"{len(c)}, {len(k)}, {len(uv)}"
            )
        object.__setattr__(self, "corner", c)
        object.__setattr__(self, "lens", k)
        object.__setattr__(self, "uv", uv)


@dataclass(frozen=True, slots=True, kw_only=True)
class PlenopticDatasheet:
    """What the camera's data sheet says (SI).

    Parameters
    ----------
    pixel_pitch : float         Pixel pitch dx [m].
    resolution : (cols, rows)   Sensor size [px].
    f_main : float              Main-lens focal length, nominal [m].
    f_number : float            Main-lens f-number f/D as set [-].
    mla_pitch : float           Microlens pitch, nominal [m].
    f_MLA : tuple of float      Microlens focal lengths per type, nominal [m].
    mla_layout : str            ``"hexagonal"`` or ``"rectangular"``.
    mla_pitch_sigma_rel : float or None   The maker's 1σ tolerance of the pitch, relative [-]; None: no prior.
    """

    pixel_pitch: float
    resolution: tuple[int, int]
    f_main: float
    f_number: float
    mla_pitch: float
    f_MLA: tuple[float, ...]
    mla_layout: str = "hexagonal"
    mla_pitch_sigma_rel: float | None = None

    def __post_init__(self) -> None:
        for name, high in (("pixel_pitch", 1e-3), ("f_main", 10.0), ("mla_pitch", 0.01)):
            v = positive_scalar(getattr(self, name), f"data sheet: {name}", "m")
            if v > high:
                raise ValueError(
                    f"data sheet: {name} must be in metres, <= {high:g} m; got {v!r} — millimetres "
                    "or micrometres passed?"
                )
            object.__setattr__(self, name, v)
        object.__setattr__(self, "f_number", positive_scalar(self.f_number, "data sheet: f_number", "-"))
        f = tuple(float(x) for x in np.atleast_1d(finite_array(self.f_MLA, "data sheet: f_MLA", "m")))
        if len(f) not in (1, 3) or not all(0 < x <= 0.1 for x in f):
            raise ValueError(f"data sheet: f_MLA must be 1 or 3 focal lengths in metres within (0, 0.1]; got {f!r}")
        object.__setattr__(self, "f_MLA", f)
        if self.mla_layout not in ("hexagonal", "rectangular"):
            raise ValueError(f"data sheet: mla_layout must be 'hexagonal' or 'rectangular'; got {self.mla_layout!r}")
        res = tuple(int(x) for x in self.resolution)
        if len(res) != 2 or min(res) < 1:
            raise ValueError(f"data sheet: resolution must be (cols, rows) [px]; got {self.resolution!r}")
        object.__setattr__(self, "resolution", res)
        if self.mla_pitch_sigma_rel is not None:
            object.__setattr__(
                self,
                "mla_pitch_sigma_rel",
                positive_scalar(self.mla_pitch_sigma_rel, "data sheet: mla_pitch_sigma_rel", "-"),
            )

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PlenopticDatasheet:
        """From a JSON record with the field names (units in the names' docs); unknown keys are errors."""
        allowed = {
            "pixel_pitch",
            "resolution",
            "f_main",
            "f_number",
            "mla_pitch",
            "f_MLA",
            "mla_layout",
            "mla_pitch_sigma_rel",
        }
        unknown = sorted(set(d) - allowed)
        if unknown:
            raise ValueError(f"data sheet: unknown key(s) {unknown}; allowed: {sorted(allowed)}")
        missing = sorted({"pixel_pitch", "resolution", "f_main", "f_number", "mla_pitch", "f_MLA"} - set(d))
        if missing:
            raise ValueError(f"data sheet: missing key(s) {missing}")
        fields: dict[str, Any] = {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()}
        return cls(**fields)

    def to_dict(self) -> dict[str, Any]:
        return {
            "pixel_pitch": self.pixel_pitch,
            "resolution": list(self.resolution),
            "f_main": self.f_main,
            "f_number": self.f_number,
            "mla_pitch": self.mla_pitch,
            "f_MLA": list(self.f_MLA),
            "mla_layout": self.mla_layout,
            "mla_pitch_sigma_rel": self.mla_pitch_sigma_rel,
        }


def corner_disparity_fit(
    C: NDArray[np.float64], uv: NDArray[np.float64], *, origin: ArrayLike = (0.0, 0.0), max_sigma: float = 4.0
) -> tuple[float, NDArray[np.float64], NDArray[np.bool_], float]:
    """Eq. 16 generalised: x_k − o = λ (C_k − o) + t by least squares over one corner's image points.

    Returns (λ [-], t (2,) [px], inliers (m,), residual RMS [px]); outliers beyond ``max_sigma`` × a robust σ
    (1.48 × the median residual) and 0.3 px are dropped and the fit repeated.  Needs >= 3 image points in >= 2 distinct lenses.
    """
    o = np.asarray(origin, float)
    use = np.ones(len(uv), bool)
    lam, t, rms = math.nan, np.full(2, np.nan), math.nan
    for _ in range(3):
        if use.sum() < 3 or np.ptp(C[use], axis=0).max() < 1e-6:
            return math.nan, np.full(2, np.nan), np.zeros(len(uv), bool), math.nan
        A = np.zeros((2 * use.sum(), 3))
        d = C[use] - o
        A[0::2, 0], A[1::2, 0] = d[:, 0], d[:, 1]
        A[0::2, 1], A[1::2, 2] = 1.0, 1.0
        sol, *_ = np.linalg.lstsq(A, (uv[use] - o).reshape(-1), rcond=None)
        lam, t = float(sol[0]), sol[1:]
        res = np.hypot(*((uv - o) - lam * (C - o) - t).T)
        rms = float(np.sqrt(np.mean(res[use] ** 2)))
        new = res <= max(
            max_sigma * 1.4826 * float(np.median(res[use])), 0.3
        )  # a robust σ: one outlier can own the RMS
        if np.array_equal(new, use):
            break
        use = new
    return lam, t, use, rms


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PlenopticCalibration:
    """The result of :func:`calibrate_plenoptic_Sun2016`.

    Attributes
    ----------
    intrinsics : PlenopticIntrinsics        The bundle-adjusted optics.
    sigma : dict                            1σ of f, L, l_m [m], u0, v0 [px].
    rotations, translations : lists         Board → camera pose of each image (x_cam = R X + t) [-], [m].
    images : tuple of str                   Their labels.
    closed_form : dict                      The paper's eqs. 10–20 result (α, u0, v0, β_m, l_m, S_v, L, f).
    reprojection : list of dict             Per image ``{"image", "mean", "max", "rms", "points"}`` [px] (Table III).
    corners : dict                          Per image: corner index → (λ, t, rms, n) of the eq. 16 fit.
    residuals : list of arrays              Per image: the residual vectors (m, 2) [px] of the used image points.
    used : list of arrays                   Per image: which image points the adjustment used.
    notes : list of str
    """

    intrinsics: PlenopticIntrinsics
    sigma: dict[str, float]
    rotations: list[NDArray[np.float64]]
    translations: list[NDArray[np.float64]]
    images: tuple[str, ...]
    closed_form: dict[str, float]
    reprojection: list[dict[str, Any]]
    residuals: list[NDArray[np.float64]]
    used: list[NDArray[np.bool_]]
    corners: list[dict[int, tuple[float, NDArray[np.float64], float, int]]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def _rotations(rvecs: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rodrigues: rotation matrices (n, 3, 3) of rotation vectors (n, 3) [rad]."""
    th = np.linalg.norm(rvecs, axis=1)
    k = rvecs / np.where(th > 1e-12, th, 1.0)[:, None]
    K = np.zeros((len(rvecs), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    s, c = np.sin(th)[:, None, None], np.cos(th)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


class _Problem:
    """Residuals of the bundle adjustment; unknowns in mm and px: f, L, l_m, u0, v0, then (r, t) per image."""

    def __init__(
        self,
        images: list[BoardImagePoints],
        object_points: NDArray,
        C: NDArray,
        dx: float,
        pitch_px: float,
        datasheet: PlenopticDatasheet,
    ) -> None:
        self.n = len(images)
        self.P = np.concatenate([object_points[im.corner] for im in images]) * 1e3  # mm
        self.C = np.concatenate([C[im.lens] for im in images])
        self.uv = np.concatenate([im.uv for im in images])
        self.image = np.concatenate([np.full(len(im.corner), i) for i, im in enumerate(images)])
        self.dx = dx * 1e3
        self.pitch_mm = pitch_px * self.dx
        self.prior = datasheet.mla_pitch_sigma_rel
        self.p_nom = datasheet.mla_pitch * 1e3
        self.use = np.ones(len(self.uv), bool)
        # the image residuals are in px, the prior's in its own σ: it is weighted as an image coordinate of the
        # image points' scatter (set from a first adjustment), so that both enter as χ² terms
        self.sigma_px = 0.2

    def predict(self, x: NDArray) -> NDArray:
        f, L, lm, u0, v0 = x[:5]
        pose = x[5:].reshape(self.n, 6)
        R = _rotations(pose[:, :3])[self.image]
        X = np.einsum("nij,nj->ni", R, self.P) + pose[self.image, 3:]
        z = X[:, 2]
        pp = np.array([u0, v0])
        V = pp + f * X[:, :2] / ((z - f)[:, None] * self.dx)
        b = f * z / (z - f)
        beta = lm / (L - b)
        M = pp + (self.C - pp) / (1 + lm / L)
        return M + beta[:, None] * (M - V)

    def residuals(self, x: NDArray) -> NDArray:
        r = (self.predict(x) - self.uv)[self.use].ravel()
        if self.prior is None:
            return r
        f, L, lm = x[:3]
        return np.append(r, self.sigma_px * (self.pitch_mm / (1 + lm / L) - self.p_nom) / (self.prior * self.p_nom))

    def jacobian(self, x: NDArray) -> NDArray:
        """Forward differences in 11 evaluations: each intrinsic alone, each pose parameter of every image at
        once (a residual depends only on its own image's pose)."""
        r0 = self.residuals(x)
        J = np.zeros((len(r0), len(x)))
        h = 1e-7 * np.maximum(np.abs(x), 1.0)
        for q in range(5):
            xp = x.copy()
            xp[q] += h[q]
            J[:, q] = (self.residuals(xp) - r0) / h[q]
        img = np.repeat(self.image[self.use], 2)
        rows = np.arange(len(img))
        for q in range(6):
            xp = x.copy()
            cols = 5 + 6 * np.arange(self.n) + q
            xp[cols] += h[cols]
            d = self.residuals(xp) - r0
            J[rows, 5 + 6 * img + q] = d[: len(img)] / h[5 + 6 * img + q]
        return J


def calibrate_plenoptic_Sun2016(
    images: list[BoardImagePoints],
    object_points: ArrayLike,
    mla: MicrolensArray,
    datasheet: PlenopticDatasheet,
    *,
    max_residual_px: float = 1.0,
) -> PlenopticCalibration:
    """The calibration paper's modified Zhang calibration, then a bundle adjustment (module docstring).

    Parameters
    ----------
    images : list of BoardImagePoints   One per board image (>= 3, in different orientations).
    object_points : (n, 3)              The board's corners in the board frame [m] (rows indexed by ``corner``).
    mla : MicrolensArray                Micro-image centres (rows indexed by ``lens``) and radius.
    datasheet : PlenopticDatasheet
    max_residual_px : float             Image points further than this [px] (and 4σ) from the model after a first
                                        adjustment are dropped (mis-detections), then the adjustment is repeated.
    """
    import cv2

    obj = finite_array(object_points, "object_points", "m").reshape(-1, 3)
    if len(images) < 3:
        raise ValueError(f"the calibration needs >= 3 board images in different orientations; got {len(images)}")
    dx = datasheet.pixel_pitch
    cols, rows = datasheet.resolution
    origin = np.array([(cols - 1) / 2, (rows - 1) / 2])
    C = mla.micro_image_centres_px
    for im in images:
        if (
            im.corner.size == 0
            or im.corner.max() >= len(obj)
            or im.lens.max() >= len(C)
            or min(im.corner.min(), im.lens.min()) < 0
        ):
            raise ValueError(
                f"image {im.image!r}: corner or lens index outside the board ({len(obj)} corners) or the "
                f"lens table ({len(C)} lenses)"
            )
    # 1. eq. 16 generalised per corner; the paper's virtual image points m' (eq. 10, lens centres = micro-image centres)
    fits: list[dict[int, tuple[float, NDArray, float, int]]] = []
    obj_pts, img_pts = [], []
    for im in images:
        per: dict[int, tuple[float, NDArray, float, int]] = {}
        o_i, v_i = [], []
        for c in np.unique(im.corner):
            sel = im.corner == c
            lam, t, inl, rms = corner_disparity_fit(C[im.lens[sel]], im.uv[sel], origin=origin)
            if not math.isfinite(lam) or inl.sum() < 3 or abs(lam - 1) < 1e-3:
                continue
            per[int(c)] = (lam, t, rms, int(inl.sum()))
            o_i.append(obj[c])
            v_i.append(origin - t / (lam - 1.0))
        if len(o_i) < 6:
            raise ValueError(f"image {im.image!r}: only {len(o_i)} corners seen in >= 3 micro-images (need >= 6)")
        fits.append(per)
        obj_pts.append(np.asarray(o_i, np.float32))
        img_pts.append(np.asarray(v_i, np.float32).reshape(-1, 1, 2))
    # 2. Zhang on m'
    K0 = np.array([[datasheet.f_main / dx, 0, origin[0]], [0, datasheet.f_main / dx, origin[1]], [0, 0, 1]])
    flags = (
        cv2.CALIB_USE_INTRINSIC_GUESS
        | cv2.CALIB_FIX_ASPECT_RATIO
        | cv2.CALIB_ZERO_TANGENT_DIST
        | cv2.CALIB_FIX_K1
        | cv2.CALIB_FIX_K2
        | cv2.CALIB_FIX_K3
    )
    rms_z, K, _, rvecs, tvecs = cv2.calibrateCamera(obj_pts, img_pts, (cols, rows), K0, np.zeros(5), flags=flags)
    alpha = float(K[0, 0])
    rvecs = [np.asarray(r, float).ravel() for r in rvecs]
    tvecs = [np.asarray(t, float).ravel() for t in tvecs]
    # 3. eqs. 17-20 (the paper's closed form)
    beta_all = np.array([lam - 1.0 for per in fits for lam, *_ in per.values()])
    beta_bar = float(np.mean(beta_all))
    d = 2 * mla.micro_image_radius_px * dx
    D = datasheet.f_main / datasheet.f_number
    lm_cf = alpha * dx * d * beta_bar / (D * beta_bar - d)
    sv_cf = lm_cf / beta_bar
    z_bar = float(np.mean([t[2] for t in tvecs]))
    closed = {
        "alpha_px": alpha,
        "u0": float(K[0, 2]),
        "v0": float(K[1, 2]),
        "beta_m": beta_bar,
        "l_m": lm_cf,
        "S_v": sv_cf,
        "L": sv_cf + alpha * dx,
        "f": 1.0 / (1.0 / (alpha * dx) + 1.0 / z_bar),
        "zhang_rms_px": float(rms_z),
        "micro_image_diameter_m": d,
        "D_from_datasheet_m": D,
    }
    # 4. start of the adjustment: Zhang's focal length is f (the virtual image is a pinhole projection from the
    # front focal point), its translations the front focal point's; l_m/L from the nominal pitch
    f0 = alpha * dx
    eps0 = mla.pitch_px * dx / datasheet.mla_pitch - 1.0
    if not 1e-4 < eps0 < 0.2:
        eps0 = max(lm_cf / (sv_cf + alpha * dx), 1e-3)
    lm_est = []
    for per, rv, tv in zip(fits, rvecs, tvecs):
        R = _rotations(np.asarray(rv, float)[None])[0]
        for c, (lam, *_rest) in per.items():
            z = (R @ obj[c] + tv)[2] + f0
            b = f0 * z / (z - f0)
            beta = lam * (1 + eps0) - 1
            lm_est.append(b / (1 / eps0 - 1 / beta))
    lm0 = float(np.median(lm_est))
    x0 = np.concatenate(
        [
            [f0 * 1e3, lm0 / eps0 * 1e3, lm0 * 1e3, K[0, 2], K[1, 2]],
            *[np.concatenate([rv, (tv + [0, 0, f0]) * 1e3]) for rv, tv in zip(rvecs, tvecs)],
        ]
    )
    prob = _Problem(images, obj, C, dx, mla.pitch_px, datasheet)

    def adjust(x: np.ndarray) -> Any:
        """The bundle adjustment from ``x`` on the points ``prob`` uses now."""
        return least_squares(
            prob.residuals,
            x,
            jac=prob.jacobian,
            x_scale="jac",
            method="trf",
            tr_solver="exact",
            xtol=1e-10,
            ftol=1e-12,
            gtol=1e-10,
            max_nfev=100,
        )

    sol = adjust(x0)
    for _ in range(2):  # drop mis-detections, adjust again (with the prior weighted by the points' scatter)
        res = np.hypot(*(prob.predict(sol.x) - prob.uv).T)
        sigma = float(np.sqrt(np.mean(res[prob.use] ** 2)))
        keep = res <= min(max_residual_px, max(4 * sigma, 0.05))
        scatter = max(sigma / math.sqrt(2.0), 1e-6)  # per coordinate
        if np.array_equal(keep, prob.use) and abs(scatter / prob.sigma_px - 1) < 0.1:
            break
        prob.use, prob.sigma_px = keep, scatter
        sol = adjust(sol.x)
    x = sol.x
    J = np.asarray(sol.jac)
    r = sol.fun
    dof = max(1, len(r) - len(x))
    cov = np.linalg.pinv(J.T @ J) * float(r @ r) / dof
    sd = np.sqrt(np.diag(cov))
    intr = PlenopticIntrinsics(
        pixel_pitch=dx, f=x[0] * 1e-3, L=x[1] * 1e-3, l_m=x[2] * 1e-3, principal_point_px=(x[3], x[4])
    )
    pose = x[5:].reshape(len(images), 6)
    Rs = list(_rotations(pose[:, :3]))
    ts = [p[3:] * 1e-3 for p in pose]
    pred = prob.predict(x)
    reproj, resid, used = [], [], []
    for i, im in enumerate(images):
        sel = prob.image == i
        e = pred[sel] - prob.uv[sel]
        u = prob.use[sel]
        dist = np.hypot(*e[u].T)
        reproj.append(
            {
                "image": im.image,
                "mean": float(dist.mean()),
                "max": float(dist.max()),
                "rms": float(np.sqrt(np.mean(dist**2))),
                "points": int(u.sum()),
                "dropped": int((~u).sum()),
            }
        )
        resid.append(e)
        used.append(u)
    param_sigma = {"f": sd[0] * 1e-3, "L": sd[1] * 1e-3, "l_m": sd[2] * 1e-3, "u0": sd[3], "v0": sd[4]}
    notes = [
        f"bundle adjustment: {int(prob.use.sum())} image points of {len(images)} images, RMS "
        f"{float(np.sqrt(np.mean(np.sum((pred - prob.uv)[prob.use] ** 2, axis=1)))):.3g} px, "
        f"{sol.nfev} evaluations ({sol.message})"
    ]
    if datasheet.mla_pitch_sigma_rel is not None:
        notes.append(
            f"prior: l_m/L from the data sheet's microlens pitch ({datasheet.mla_pitch * 1e6:.6g} um, "
            f"1 sigma {100 * datasheet.mla_pitch_sigma_rel:.3g} %)"
        )
    return PlenopticCalibration(
        intrinsics=intr,
        sigma=param_sigma,
        rotations=Rs,
        translations=ts,
        images=tuple(im.image for im in images),
        closed_form=closed,
        reprojection=reproj,
        residuals=resid,
        used=used,
        corners=fits,
        notes=notes,
    )
