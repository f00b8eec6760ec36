"""3D radiation thermometry with a stereo NIR rig: the stereo-NIR paper's pipeline (§4–5), steps chosen by name.

From what a lab records (arrays here; :mod:`pyrosynth.validation.stereo_lab` reads them from session
folders):

1. frame clean-up of each camera (:data:`FRAME_CLEANUPS`, a :class:`pyrosynth.recon.frame_cleanup.FrameCleanup`:
   defective pixels and dark model), applied to every frame first;
2. stereo calibration on the checkerboard views (:data:`STEREO_CALIBRATIONS`);
3. matching of the speckle images, projector on minus off (:data:`STEREO_MATCHERS`);
4. triangulation into the calibrated left-camera frame, normals (:data:`NORMAL_ESTIMATORS`) and the
   observation angle θ per point;
5. the true temperature per pixel of the left camera's measurement frame: the radiance temperature
   from its radiometric calibration, then ε(λ, θ) at the measured θ (a method of
   :data:`pyrosynth.recon.registry.METHODS`, ``true_band`` by default).

Each registry entry is a :class:`StepInfo`; :class:`StereoPipeline` names one entry per step with its
options, so a user swaps a step by naming another entry (or by handing a registry extended with
``Registry.with_entry``, or by putting one in use with :func:`pyrosynth.recon.registry.using_registries`:
every look-up here goes through :func:`pyrosynth.recon.registry.active`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.recon._checks import ReadOnlyMapping, finite_array, positive_scalar
from pyrosynth.recon.camera_data import NominalCamera
from pyrosynth.recon.frame_cleanup import FrameCleanup, fit_frame_cleanup
from pyrosynth.recon.lab_data import Frame
from pyrosynth.recon.methods import MethodInputs
from pyrosynth.recon.registry import METHODS, Registry, active, run_method
from pyrosynth.recon.stereo_calibration import (
    CORNER_ERROR_RATIO,
    StereoCalibration,
    board_object_points,
    calibrate_stereo_Zhang2000,
    detect_board_corners,
)
from pyrosynth.recon.stereo_matching import Correspondences, match_sgbm_refined, match_sift_epipolar, speckle_mask
from pyrosynth.recon.surface import (
    estimate_normals_open3d,
    estimate_normals_pca,
    observation_angles,
    triangulate_points,
)
from pyrosynth.recon.surface_map import SurfaceMap
from pyrosynth.recon.true_temperature import EmissivityTable

__all__ = [
    "StepInfo",
    "FRAME_CLEANUPS",
    "STEREO_CALIBRATIONS",
    "STEREO_MATCHERS",
    "NORMAL_ESTIMATORS",
    "StereoPipeline",
    "speckle_image",
    "calibrate_rig",
    "match_speckle",
    "reconstruct_surface",
    "surface_temperature",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class StepInfo:
    """A registered step of the stereo pipeline.

    Parameters
    ----------
    name : str            Registry name.
    function : callable   The step (signature per registry: see :data:`STEREO_CALIBRATIONS` etc.).
    summary : str         One line on what it does.
    reference : str       Paper and section.
    options : mapping     Option names and defaults (keyword arguments of ``function``).
    takes_weights : bool  A normal estimator that takes per-point ``weights`` (the matches' window support).
    """

    name: str
    function: Callable[..., Any]
    summary: str
    reference: str
    options: Mapping[str, Any] = field(default_factory=dict)
    takes_weights: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "options", ReadOnlyMapping(dict(self.options)))


#: ``function(intensity_frames, dark_frames, dark_times, **options) -> FrameCleanup``.
FRAME_CLEANUPS = Registry(
    "frame clean-up",
    {
        "variance_dark_polynomial": StepInfo(
            name="variance_dark_polynomial",
            function=fit_frame_cleanup,
            summary="defective pixels: low cluster of temporal variance; dark: per-pixel polynomial in t",
            reference="stereo-NIR paper §4.1",
            options={"dark_degree": 2, "min_separation": 100.0},
        ),
    },
)

#: ``function(corners_left, corners_right, object_points, image_size, **options) -> StereoCalibration``.
STEREO_CALIBRATIONS = Registry(
    "stereo calibration",
    {
        "opencv_Zhang2000": StepInfo(
            name="opencv_Zhang2000",
            function=calibrate_stereo_Zhang2000,
            summary="calibrateCameraExtended per camera (k3 fixed; a view with a corner "
            "over 10x the RMS off left out), "
            "then stereoCalibrate (intrinsics fixed)",
            reference="stereo-NIR paper §4; Zhang 2000; OpenCV calib3d",
            options={"refine_intrinsics": False, "min_views": 3, "max_corner_error_ratio": CORNER_ERROR_RATIO},
        ),
    },
)

#: ``function(left, right, calibration, *, left_mask, right_mask, left_pixels, **options) -> Correspondences``.
STEREO_MATCHERS = Registry(
    "stereo matcher",
    {
        "sgbm_refined": StepInfo(
            name="sgbm_refined",
            function=match_sgbm_refined,
            summary="dense: StereoSGBM on the rectified pair, then per-pixel affine-window Gauss-Newton refinement",
            reference="Hirschmüller 2008 (SGM); stereoRectify (Bouguet); sub-pixel refinement as Lucas-Kanade 1981",
            options={
                "depth_range_m": (0.25, 2.0),
                "rect_scale": 2.0,
                "block_size": 5,
                "window_half_px": 4,
                "iterations": 8,
                "min_zncc": 0.5,
                "normalize_sigma_px": 3.0,
                "edge_erode_px": 1,
            },
        ),
        "sift_epipolar": StepInfo(
            name="sift_epipolar",
            function=match_sift_epipolar,
            summary="sparse: SIFT, brute-force matching with ratio test and cross-check, epipolar distance both ways",
            reference="stereo-NIR paper §4 (its refs. 10, 11: Lowe 2004)",
            options={"ratio": 0.8, "max_epipolar_px": 1.0, "normalize_sigma_px": 3.0},
        ),
    },
)

#: ``function(points, radius_m, *, viewpoint, weights?, **options) -> normals``.
NORMAL_ESTIMATORS = Registry(
    "normal estimator",
    {
        "pca_radius": StepInfo(
            name="pca_radius",
            function=estimate_normals_pca,
            summary="PCA of the neighbours within a radius (scipy cKDTree), weighted by the matching support",
            reference="stereo-NIR paper §4 (smallest-eigenvalue eigenvector)",
            options={"min_neighbours": 10},
            takes_weights=True,
        ),
        "pca_open3d": StepInfo(
            name="pca_open3d",
            function=estimate_normals_open3d,
            summary="Open3D estimate_normals (hybrid radius / max-nn search), where Open3D is installed",
            reference="stereo-NIR paper §4; Open3D",
            options={"max_nn": 200},
        ),
    },
)


def _options(registry: Registry, name: str, options: Mapping[str, Any], what: str) -> dict[str, Any]:
    registry[name]  # ValueError naming the choices
    try:
        registry.check_options(name, options)
    except ValueError as exc:
        raise ValueError(f"{what}: {exc}") from None
    return {**registry[name].options, **dict(options)}


@dataclass(frozen=True, slots=True, kw_only=True)
class StereoPipeline:
    """Which entry of each registry runs, with its options.

    Parameters
    ----------
    cleanup : str                  Entry of :data:`FRAME_CLEANUPS`.
    calibration : str              Entry of :data:`STEREO_CALIBRATIONS`.
    matcher : str                  Entry of :data:`STEREO_MATCHERS`.
    normals : str                  Entry of :data:`NORMAL_ESTIMATORS`.
    normal_radius_m : float        Neighbourhood radius of the normals [m] (10 mm: ~350 points of a 0.5 m
                                   view at 0.94 mm per pixel; the normal error falls as 1/r² for
                                   window-correlated depth noise).
    temperature_method : str       Entry of :data:`pyrosynth.recon.registry.METHODS` needing ε(λ, θ).
    speckle_snr : float            Local signal-to-noise ratio above which a pixel has speckle [-].
    cleanup_options, calibration_options, matcher_options, normals_options : mapping   Options of the chosen
                                   entries.
    """

    cleanup: str = "variance_dark_polynomial"
    calibration: str = "opencv_Zhang2000"
    matcher: str = "sgbm_refined"
    normals: str = "pca_radius"
    normal_radius_m: float = 0.010
    temperature_method: str = "true_band"
    speckle_snr: float = 4.0
    cleanup_options: Mapping[str, Any] = field(default_factory=dict)
    calibration_options: Mapping[str, Any] = field(default_factory=dict)
    matcher_options: Mapping[str, Any] = field(default_factory=dict)
    normals_options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, reg in (
            ("cleanup", FRAME_CLEANUPS),
            ("calibration", STEREO_CALIBRATIONS),
            ("matcher", STEREO_MATCHERS),
            ("normals", NORMAL_ESTIMATORS),
        ):
            opts = _options(active(reg), getattr(self, name), getattr(self, f"{name}_options"), f"pipeline {name}")
            object.__setattr__(self, f"{name}_options", ReadOnlyMapping(opts))
        methods = active(METHODS)
        info = methods[self.temperature_method]
        if not (info.needs_emissivity and info.needs_angle):
            raise ValueError(
                f"temperature_method must be a method that takes ε(λ, θ) and θ "
                f"({[m for m in methods if methods[m].needs_angle]}); got {self.temperature_method!r}"
            )
        r = positive_scalar(self.normal_radius_m, "normal_radius_m", "m")
        if r > 1.0:
            raise ValueError(f"normal_radius_m must be in metres; got {r!r} — millimetres passed?")
        positive_scalar(self.speckle_snr, "speckle_snr", "-")

    def record(self) -> dict[str, Any]:
        """JSON-ready description."""

        def plain(m: Mapping[str, Any]) -> dict[str, Any]:
            return {k: list(v) if isinstance(v, tuple) else v for k, v in m.items()}

        return {
            "cleanup": self.cleanup,
            "cleanup_options": plain(self.cleanup_options),
            "calibration": self.calibration,
            "calibration_options": plain(self.calibration_options),
            "matcher": self.matcher,
            "matcher_options": plain(self.matcher_options),
            "normals": self.normals,
            "normal_radius_m": self.normal_radius_m,
            "normals_options": plain(self.normals_options),
            "temperature_method": self.temperature_method,
            "speckle_snr": self.speckle_snr,
        }


def speckle_image(
    on_frames: ArrayLike, off_frames: ArrayLike, integration_time: float, cleanup: FrameCleanup
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The cleaned speckle image (projector on minus off) and the noise of each of its pixels.

    Parameters
    ----------
    on_frames, off_frames : array_like (n, rows, cols)   Raw frames with the projector on and off [DN], n >= 2.
    integration_time : float                             Their integration time [s].
    cleanup : FrameCleanup                               The camera's clean-up.

    Returns
    -------
    (ndarray, ndarray) (rows, cols)  Speckle [DN], and the standard deviation of its mean [DN] from the
                                     frames' temporal scatter (smoothed over σ = 2 px: 2 frames give a noisy
                                     per-pixel estimate).
    """
    on = np.asarray(finite_array(on_frames, "on_frames", "DN"), np.float64)
    off = np.asarray(finite_array(off_frames, "off_frames", "DN"), np.float64)
    for name, a in (("on_frames", on), ("off_frames", off)):
        if a.ndim != 3 or a.shape[0] < 2:
            raise ValueError(f"{name} must have shape (n >= 2, rows, cols) [DN]; got {a.shape}")
    speckle = cleanup.net(on.mean(axis=0), integration_time) - cleanup.net(off.mean(axis=0), integration_time)
    var = on.var(axis=0, ddof=1) / len(on) + off.var(axis=0, ddof=1) / len(off)
    noise = np.sqrt(cv2.GaussianBlur(cleanup.restore(var), (0, 0), 2.0))
    return speckle, noise


def calibrate_rig(
    images_left: Mapping[str, ArrayLike],
    images_right: Mapping[str, ArrayLike],
    inner_corners: tuple[int, int],
    square_size: float,
    image_size: tuple[int, int],
    pipeline: StereoPipeline | None = None,
    *,
    registry: Registry | None = None,
) -> StereoCalibration:
    """Detect the board in every cleaned view of both cameras and calibrate the rig.

    Parameters
    ----------
    images_left, images_right : mapping of str to ndarray (rows, cols)   Cleaned board views per pose label [DN].
    inner_corners : (cols, rows)   The printed board's inner corners [-].
    square_size : float            Its square size [m].
    image_size : (cols, rows)      [px].
    pipeline : StereoPipeline      Names the calibration entry and its options.

    Returns
    -------
    StereoCalibration  ``details["detected"]`` gives, per camera, the poses the board was found in.
    """
    pipeline = pipeline or StereoPipeline()
    obj = board_object_points(inner_corners, square_size)
    found = {}
    for side, images in (("left", images_left), ("right", images_right)):
        corners = {label: detect_board_corners(img, inner_corners) for label, img in images.items()}
        found[side] = {k: v for k, v in corners.items() if v is not None}
        if len(found[side]) < 0.5 * len(images):
            raise ValueError(
                f"the board ({inner_corners[0]} x {inner_corners[1]} inner corners) was found in only "
                f"{len(found[side])} of {len(images)} {side}-camera views; most views must show it whole"
            )
    info = (active(STEREO_CALIBRATIONS) if registry is None else registry)[pipeline.calibration]
    cal = info.function(found["left"], found["right"], obj, image_size, **pipeline.calibration_options)
    details = {**cal.details, "detected": {s: sorted(found[s]) for s in found}, "views_recorded": len(images_left)}
    return StereoCalibration(
        K1=cal.K1,
        D1=cal.D1,
        K2=cal.K2,
        D2=cal.D2,
        R=cal.R,
        T=cal.T,
        image_size=cal.image_size,
        rms_px=cal.rms_px,
        details=details,
    )


def match_speckle(
    left_speckle: ArrayLike,
    right_speckle: ArrayLike,
    calibration: StereoCalibration,
    pipeline: StereoPipeline | None = None,
    *,
    left_noise: ArrayLike = 0.0,
    right_noise: ArrayLike = 0.0,
    registry: Registry | None = None,
) -> Correspondences:
    """Correspondences of the two speckle images with the pipeline's matcher.

    Masks (:func:`pyrosynth.recon.stereo_matching.speckle_mask` at ``pipeline.speckle_snr``; noise [DN]): the
    matcher's windows sample where each view's local speckle is above the noise; the left pixels matched are
    those also inside their object's half-maximum edge (without the cut the mask reaches 2–3 px into the
    background around every object, and those pixels would get points on the object's extended plane).
    A noise of 0 means no mask.
    """
    pipeline = pipeline or StereoPipeline()
    masks, pixels = [], None
    for k, (img, noise) in enumerate(((left_speckle, left_noise), (right_speckle, right_noise))):
        n = np.asarray(noise, float)
        if not np.any(n > 0):
            masks.append(np.ones(np.shape(img), bool))
            continue
        n = np.maximum(n, 1e-9)
        masks.append(speckle_mask(img, n, snr=pipeline.speckle_snr, edge_fraction=None))
        if k == 0:
            pixels = speckle_mask(img, n, snr=pipeline.speckle_snr)
    info = (active(STEREO_MATCHERS) if registry is None else registry)[pipeline.matcher]
    return info.function(
        left_speckle,
        right_speckle,
        calibration,
        left_mask=masks[0],
        right_mask=masks[1],
        left_pixels=pixels,
        **pipeline.matcher_options,
    )


def reconstruct_surface(
    left_speckle: ArrayLike,
    right_speckle: ArrayLike,
    calibration: StereoCalibration,
    pipeline: StereoPipeline | None = None,
    *,
    left_noise: ArrayLike = 0.0,
    right_noise: ArrayLike = 0.0,
    matchers: Registry | None = None,
    normal_estimators: Registry | None = None,
) -> tuple[SurfaceMap, Correspondences]:
    """Match, triangulate, estimate normals and θ; the surface on the left pixel grid and the correspondences.

    A sparse matcher's points land on their nearest left pixel (up to 0.5 px off that pixel's ray);
    the correspondences keep their exact positions.

    Returns
    -------
    (SurfaceMap, Correspondences)  The map (temperatures NaN: see :func:`surface_temperature`).
    """
    pipeline = pipeline or StereoPipeline()
    corr = match_speckle(
        left_speckle,
        right_speckle,
        calibration,
        pipeline,
        left_noise=left_noise,
        right_noise=right_noise,
        registry=matchers,
    )
    X = triangulate_points(calibration, corr.left_px, corr.right_px)
    info = (active(NORMAL_ESTIMATORS) if normal_estimators is None else normal_estimators)[pipeline.normals]
    kw = dict(pipeline.normals_options)
    if info.takes_weights:
        kw["weights"] = np.asarray(corr.support) ** 2  # a window half off the speckle counts a quarter
    N = info.function(X, pipeline.normal_radius_m, viewpoint=(0.0, 0.0, 0.0), **kw)
    theta = np.degrees(observation_angles(X, N))
    cols, rows = calibration.image_size
    points = np.full((rows, cols, 3), np.nan)
    normals = np.full((rows, cols, 3), np.nan)
    th = np.full((rows, cols), np.nan)
    u = np.clip(np.round(corr.left_px[:, 0]).astype(int), 0, cols - 1)
    v = np.clip(np.round(corr.left_px[:, 1]).astype(int), 0, rows - 1)
    points[v, u], normals[v, u], th[v, u] = X, N, theta
    meta = {
        "pipeline": pipeline.record(),
        "matches": len(corr),
        "matcher": corr.method,
        "frame": "OpenCV left camera (calibrated): x right, y down, z forward; metres",
    }
    return SurfaceMap(points_camera_m=points, normals_camera=normals, theta_deg=th, metadata=meta), corr


def surface_temperature(
    surface: SurfaceMap,
    frame: Frame,
    camera: NominalCamera,
    calibration: Mapping[str, Any],
    emissivity: EmissivityTable | Mapping[int, EmissivityTable],
    *,
    regions: ArrayLike | None = None,
    method: str = "true_band",
    channel: str | None = None,
    unmeasured: ArrayLike | None = None,
) -> SurfaceMap:
    """The surface with its radiance temperature and its true temperature at the measured θ.

    Parameters
    ----------
    surface : SurfaceMap          From :func:`reconstruct_surface` (θ per left pixel).
    frame : Frame                 The left camera's cleaned measurement frame [DN].
    camera : NominalCamera        Its nominal bands.
    calibration : mapping         Its radiometric calibration (channel → fitted model).
    emissivity : EmissivityTable or mapping of int to EmissivityTable
                                  One ε(λ, θ) table for the whole view, or one per region label.
    regions : array_like of int (rows, cols), optional   Region label of each pixel (with a mapping above;
                                  labels without a table, e.g. 0, get no true temperature).
    method : str                  A method of :data:`pyrosynth.recon.registry.METHODS` taking ε(λ, θ) and θ.
    unmeasured : array_like of bool (rows, cols), optional
                                  Pixels that measure nothing (the camera's defective pixels): their restored
                                  values serve the matching, but they get no temperature (a restored pixel at an
                                  object's edge mixes in the background).

    Returns
    -------
    SurfaceMap  With ``temperature_K`` (NaN where θ or a table is missing) and ``radiance_temperature_K``.
    """
    if frame.shape != surface.shape:
        raise ValueError(f"measurement frame of shape {frame.shape} differs from the surface's {surface.shape}")
    if isinstance(emissivity, EmissivityTable):
        tables = {1: emissivity}
        labels = np.ones(surface.shape, int)
    else:
        tables = dict(emissivity)
        if regions is None:
            raise ValueError("one emissivity table per region needs regions (a label per pixel)")
        labels = np.asarray(regions)
        if labels.shape != surface.shape:
            raise ValueError(f"regions of shape {labels.shape} differ from the surface's {surface.shape}")
    opts: dict[str, Any] = {} if channel is None else {"channel": channel}
    T_R = run_method(
        "radiance_temperature", MethodInputs(frame=frame, camera=camera, calibration=calibration), **opts
    ).temperature
    T = np.full(surface.shape, np.nan)
    theta = np.deg2rad(surface.theta_deg)
    for label, table in tables.items():
        here = labels == label
        if not here.any():
            continue
        res = run_method(
            method,
            MethodInputs(
                frame=frame,
                camera=camera,
                calibration=calibration,
                emissivity=table,
                observation_angle=np.where(here, theta, np.nan),
            ),
            **opts,
        )
        T[here] = res.temperature[here]
    if unmeasured is not None:
        bad = np.asarray(unmeasured, bool)
        if bad.shape != surface.shape:
            raise ValueError(f"unmeasured of shape {bad.shape} differs from the surface's {surface.shape}")
        T[bad] = np.nan
        T_R = np.where(bad, np.nan, T_R)
    return surface.with_temperature(
        T, T_R, temperature_method=method, emissivity_tables={str(k): t.provenance for k, t in tables.items()}
    )
