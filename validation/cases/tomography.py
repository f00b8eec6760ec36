"""Flame tomography from the plenoptic camera, scored voxel by voxel (issue 15; calibration paper eqs. 21–24).

``candle_tomography`` (default suite) and ``ethylene_tomography`` (slow suite ``tomography_full``) run one
runner, :func:`run_flame_tomography`: a flame scene seen by a plenoptic camera (a sensor window round the flame),
its true emission on the recon grid (:func:`pyrosynth.sim.truth.tomography.emission_truth`) and the true system
matrix of the camera's full ray cones (:func:`pyrosynth.sim.truth.tomography.plenoptic_system_matrix_true`), then
three runs, each scored inside the flame (voxels >= ``min_emission_fraction`` of the peak G-band emission):

1. **true matrix, exact data** (oracle): b = A_true e, solved with A_true — what the view itself allows (its null
   space: one camera sees the flame over ~3° of aperture, so depth is barely resolved).  With self-absorbing data
   b = A_abs e (κ of each band, :func:`~pyrosynth.sim.truth.siddon.siddon_matrices`) it gives the bias of eq. 23's
   neglect of absorption, and solved with A_abs itself what a correction given κ recovers.  With ``second_view`` a second plenoptic camera at 90° adds its true matrix: what a
   second view buys.  A point phantom (one voxel at ``phantom_m``) solved the same way gives the depth and lateral
   resolution (FWHM of the response).
2. **recon's matrix, true camera** (oracle): :func:`pyrosynth.recon.tomography.plenoptic_system_matrix` of the true
   camera parameters (a :class:`~pyrosynth.recon.plenoptic_camera.CalibratedPlenopticCamera` in the world frame),
   on the rendered band radiance (noise-free) flat-fielded by the exact white image.
3. **recon's matrix, calibrated camera, lab**: the raw frames (sensor noise, dark frames), exposed by the lab's
   auto-exposure on a noisy preview frame (:func:`~pyrosynth.validation.cases.harness.auto_exposure`), converted to
   band radiance by the band-response calibration on the cavity blackbody (as ``candle_ratio``; its series at the
   flame's exposure, or with ``calibration_exposure = "auto"`` at the cavity's own auto-exposure, carried to the
   flame's by t: :func:`~pyrosynth.validation.cases.flames.calibrate_on_cavity`), flat-fielded by a rendered white
   image; the
   camera model is the calibration's: ``calibration = "standin"`` draws f, L, l_m and the
   principal point from the truth with the errors measured by the plenoptic calibration case
   (docs/plenoptic-calibration.md: σ 0.16 %, 0.16 %, 0.54 %, 3.3 px of 5.5 µm) and keeps the true micro-image
   centres (their 0.003 px is negligible) and the true pose (the burner frame as a board placed at the burner
   would give it): the pipeline's own calibration is too slow for the default suite.
   ``calibration = "recon"`` (case ``candle_tomography_calibrated``, suite ``tomography_full``) runs recon's own
   calibration instead (:func:`_calibrated_camera`): white-image and checkerboard sessions at the native pixel pitch,
   :func:`~pyrosynth.validation.plenoptic_lab.calibrate_plenoptic_lab` on their folders, the read-out's window and
   binning, and the burner frame from a board placed in a jig at the burner.  The ratio
   temperature uses the lab's nominal bands and soot α (:mod:`pyrosynth.validation.knowledge`).

Temperatures: the two-colour ratio of the solved R and G emission per voxel
(:func:`pyrosynth.recon.tomography.voxel_temperature_ratio`); truth: the emission-weighted voxel temperature
(mean of R and G).  Probes: the light-field paper's thermocouple positions, the reconstruction's trilinear value
against the local gas temperature.  Files kept (``validate --keep``): ``system_matrix.npz``, ``emission_truth.npz``,
``tomography_<run>.npz``, the rendered radiance and the lab's frames (``lab_inputs.npz``) under the case's folder.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from pyrosynth.recon.plenoptic_camera import CalibratedPlenopticCamera, MicrolensArray, PlenopticIntrinsics
from pyrosynth.recon.tomography import ReconGrid, solve, voxel_temperature_ratio
from pyrosynth.recon.tomography_solvers import lipschitz_constant
from pyrosynth.validation.calibration_params import SetpointList
from pyrosynth.validation.case import Case, CaseResult
from pyrosynth.validation.cases.flames import setpoint_lists_cavity
from pyrosynth.validation.cases.harness import (
    StageTimer,
    auto_exposure,
    build,
    expose,
    lab_frame,
    load_doc,
    radiance_of_blackbody,
    render,
    with_cameras,
)
from pyrosynth.validation.cases.tomography_scoring import (
    axisymmetry_pct,
    emission_metrics,
    flame_mask,
    sample_volume,
    spread_widths,
    voxel_temperature_metrics,
)
from pyrosynth.validation.knowledge import case_knowledge
from pyrosynth.validation.tomography_lab import reconstruct_tomography, write_tomography

__all__ = [
    "run_flame_tomography",
    "setpoint_lists_tomography",
    "probe_check",
    "recon_camera_of",
    "metric_groups",
    "lab_group",
    "STANDIN_SIGMA",
    "LAB_GROUPS",
]

#: 1σ of the plenoptic calibration (case plenoptic_calibration, docs/plenoptic-calibration.md) used by the
#: ``standin`` calibrated camera: relative f, L, l_m [-]; principal point [m on the sensor] (3.3 px of 5.5 µm).
STANDIN_SIGMA = {"f": 0.0016, "L": 0.0016, "l_m": 0.0054, "principal_point_m": 3.3 * 5.5e-6}

#: The case's metric groups (module docstring), one per run; :func:`metric_groups` lists those a case reports.
TRUE_EXACT = "true matrix, exact data (oracle)"
TRUE_SELF_ABSORBING = "true matrix, self-absorbing data (eq. 23 bias, oracle)"
ABSORPTION_CORRECTED = "absorbing matrix with the true κ, self-absorbing data (absorption corrected, oracle)"
SELF_ABSORPTION = "self-absorption, G-band pixel radiance"
TWO_VIEWS = "two views at 90°, true matrices, exact data (oracle)"
RECON_TRUE_CAMERA = "recon matrix, true camera, rendered radiance (oracle)"
CALIBRATED_CAMERA = "calibrated camera (lab run)"
#: The lab run's group by ``calibration``: with ``"true"`` recon is given the true camera (intrinsics, micro-image
#: centres, pose), an oracle of the calibration, and the group says so (a threshold written for the lab group then
#: finds no such group).  The stand-in's exact pose and micro-image centres are listed in the run's knowledge
#: (``exact_inputs``) and its notes.
LAB_GROUPS = {
    "standin": "recon matrix, calibrated camera, lab frames",
    "recon": "recon matrix, calibrated camera, lab frames",
    "true": "recon matrix, true camera, lab frames (calibration oracle)",
}
#: What :meth:`_Scorer.score` reports for a run (voxel temperatures, each band's emission, axisymmetry).
SCORED = frozenset(
    {"p50_rel_pct", "p95_rel_pct", "bias_pct", "max_rel_pct", "coverage", "n", "axisymmetry_pct"}
    | {f"emission_{b}_{m}" for b in ("R", "G") for m in ("rel_l2_pct", "total_bias_pct")}
)
#: What a point phantom's group reports.
PHANTOM = frozenset({"depth_fwhm_mm", "lateral_fwhm_mm", "vertical_fwhm_mm"})


def lab_group(p: dict[str, Any]) -> str:
    """The lab run's group name for the case's ``calibration`` (:data:`LAB_GROUPS`)."""
    mode = p.get("calibration", "standin")
    if mode not in LAB_GROUPS:
        raise ValueError(f"calibration must be one of {sorted(LAB_GROUPS)}; got {mode!r}")
    return LAB_GROUPS[mode]


def _solver_options(p: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """The case's solver options and the point phantom's (solved further: ``phantom_solver_options`` over them)."""
    options = dict(p.get("solver_options", {"method": "projected", "max_iter": 200}))
    return options, {**options, **dict(p.get("phantom_solver_options", {"max_iter": 200}))}


def _phantom_groups(label: str, p: dict[str, Any]) -> list[str]:
    converged = _solver_options(p)[1]
    return [f"point phantom, {label}, {tag}" for tag in ("case solver", f"{converged.get('max_iter')} iterations")]


def metric_groups(p: dict[str, Any]) -> dict[str, frozenset[str] | None]:
    """The groups a case with params ``p`` reports, each with its metrics (None: the calibrated camera's record,
    whose keys depend on the calibration), in the order the case fills them."""
    out: dict[str, frozenset[str] | None] = {TRUE_EXACT: SCORED, TRUE_SELF_ABSORBING: SCORED}
    out[ABSORPTION_CORRECTED] = SCORED
    out[SELF_ABSORPTION] = frozenset({"bias_pct", "max_rel_pct"})
    out.update(dict.fromkeys(_phantom_groups("one view (true matrix)", p), PHANTOM))
    if p.get("second_view"):
        out[TWO_VIEWS] = SCORED
        out.update(dict.fromkeys(_phantom_groups("two views at 90° (true matrices)", p), PHANTOM))
    out[RECON_TRUE_CAMERA] = SCORED
    out[CALIBRATED_CAMERA] = None
    out[lab_group(p)] = SCORED
    return out


#: Flip between the simulator's camera frame (X along columns) and recon's OpenCV frame (x = −X, y = −Y).
_FLIP = np.diag([-1.0, -1.0, 1.0])


def recon_camera_of(cam: Any, *, errors: dict[str, float] | None = None) -> CalibratedPlenopticCamera:
    """recon's model of the simulator's plenoptic camera ``cam`` with its true parameters (``errors``: relative
    errors on ``f``, ``L``, ``l_m`` [-] and a principal-point shift ``pp_du``, ``pp_dv`` [px]), posed in the
    world frame (x_cam = R X + t in recon's OpenCV frame)."""
    o = cam.optics
    e = errors or {}
    table = cam.microlens_table()
    intr = PlenopticIntrinsics(
        pixel_pitch=o.pixel_pitch,
        f=o.f_main * (1 + e.get("f", 0.0)),
        L=o.L * (1 + e.get("L", 0.0)),
        l_m=o.l_m * (1 + e.get("l_m", 0.0)),
        principal_point_px=(
            o.principal_point_px[0] + e.get("pp_du", 0.0),
            o.principal_point_px[1] + e.get("pp_dv", 0.0),
        ),
    )
    mla = MicrolensArray(
        micro_image_centres_px=table.micro_image_centre_px,
        micro_image_radius_px=o.D * o.l_m / o.L / 2 / o.pixel_pitch,
        pitch_px=o.p * (1 + o.l_m / o.L) / o.pixel_pitch,
        layout=o.mla_layout,
        lens_type=table.lens_type if o.n_types == 3 else None,
    )
    M = cam.to_world()
    R = _FLIP @ M[:3, :3].T
    return CalibratedPlenopticCamera(
        intrinsics=intr, mla=mla, resolution=o.resolution, rotation=R, translation=-R @ M[:3, 3]
    )


def _standin_errors(cam: Any, seed: int) -> dict[str, float]:
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(15,)))
    s = STANDIN_SIGMA
    pp = rng.normal(0.0, s["principal_point_m"] / cam.optics.pixel_pitch, 2)
    return {
        "f": rng.normal(0, s["f"]),
        "L": rng.normal(0, s["L"]),
        "l_m": rng.normal(0, s["l_m"]),
        "pp_du": float(pp[0]),
        "pp_dv": float(pp[1]),
    }


#: What ``calibration_session`` holds unless the case says otherwise (``calibration = "recon"``).
CALIBRATION_SESSION_DEFAULTS: dict[str, Any] = {
    "binning": 8,
    "window": None,  # native [cols, rows] round the principal point; default the binned window's native size
    "sensor": {},
    "white_spp": 8,
    "board_spp": 8,
    "board_frames": 2,
    "paper_poses": True,
    "random_poses": 3,
}


def _calibration_session(
    p: dict[str, Any], cam: Any
) -> tuple[dict[str, Any], tuple[int, int], tuple[int, int], int] | None:
    """``calibration_session`` with its defaults, the calibration window and the read-out's size [native px] and the
    binning, checked against the case's camera before anything is rendered (for :func:`_calibrated_camera`); None
    unless ``calibration = "recon"``."""
    mode = p.get("calibration", "standin")
    if mode != "recon":
        if "calibration_session" in p:
            raise ValueError(f"calibration_session is read only with calibration = 'recon'; got calibration = {mode!r}")
        return None
    cs = {**CALIBRATION_SESSION_DEFAULTS, **dict(p.get("calibration_session", {}))}
    if cs.get("registration_distance") is None:
        raise ValueError(
            "calibration = 'recon' needs calibration_session.registration_distance [m]: the board in the burner jig "
            "(pose_000) that poses the camera in the burner frame"
        )
    b = int(cs["binning"])
    o = cam.optics
    out_native = (o.resolution[0] * b, o.resolution[1] * b)
    window = (int(cs["window"][0]), int(cs["window"][1])) if cs["window"] else out_native
    if (
        window[0] < out_native[0]
        or window[1] < out_native[1]
        or (window[0] - out_native[0]) % 2
        or (window[1] - out_native[1]) % 2
    ):
        raise ValueError(
            f"calibration_session.window {list(window)} px must hold the read-out's {list(out_native)} native px, "
            "centred (even margins)"
        )
    # the read-out window is centred on the calibration window (both round the principal point)
    pp = np.asarray(o.principal_point_px, float)
    if not np.allclose(pp, (np.asarray(o.resolution) - 1) / 2):
        raise ValueError(
            f"calibration = 'recon' needs camera.principal_point_px at the window's centre "
            f"{((np.asarray(o.resolution) - 1) / 2).tolist()} px; got {pp.tolist()} px"
        )
    return cs, window, out_native, b


def _calibrated_camera(
    p: dict[str, Any],
    cam: Any,
    cam_table: dict[str, Any],
    session: tuple[dict[str, Any], tuple[int, int], tuple[int, int], int],
    knowledge: Any,
    workdir: Path,
    timer: StageTimer,
) -> tuple[CalibratedPlenopticCamera, dict[str, Any]]:
    """recon's own plenoptic calibration of the case's camera, then the read-out and the burner frame.

    The lab calibrates the camera at its native pixel pitch (the case's camera bins ``binning`` × ``binning``
    native pixels): a white-image and a checkerboard session (:func:`~pyrosynth.validation.cases.plenoptic.
    record_plenoptic_lab`, parameters from ``calibration_session``) of a ``window`` round the principal point,
    calibrated by :func:`~pyrosynth.validation.plenoptic_lab.calibrate_plenoptic_lab` from its folders alone.  The
    result is read out as the flame exposure is (:meth:`CalibratedPlenopticCamera.read_out`: the window and the
    binning) and posed in the burner frame by the first board image (square to the camera, placed in a jig on the
    burner whose placement the lab knows to :meth:`~pyrosynth.validation.knowledge.LabKnowledge.
    registration_board_to_world`'s tolerance; :func:`~pyrosynth.recon.plenoptic_camera.world_pose_from_board`)."""
    from pyrosynth.recon.plenoptic_camera import world_pose_from_board
    from pyrosynth.validation.cases.plenoptic import record_and_calibrate

    cs, window, out_native, b = session
    o = cam.optics
    native_table = {
        **cam_table,
        "resolution": list(window),
        "principal_point_px": [(window[0] - 1) / 2, (window[1] - 1) / 2],
        "pixel_pitch": o.pixel_pitch / b,
        "sensor": {**dict(cam_table.get("sensor", {})), **dict(cs["sensor"])},
    }
    cal_p = {k: v for k, v in cs.items() if k not in ("binning", "window", "sensor")} | {
        "camera": native_table,
        "scene": p.get("scene", "preset:candle_lightfield"),
        "seed": timer.seed,
    }
    native, boards, res = record_and_calibrate(
        cal_p, workdir / "calibration" / "lab", workdir / "calibration" / "recon", knowledge, timer
    )
    cal = res.calibration
    if "pose_000" not in cal.images:
        raise ValueError(
            f"{p.get('name', 'tomography')}: the registration board (pose_000) was not found in its image; "
            f"calibrated on {list(cal.images)}"
        )
    k = cal.images.index("pose_000")
    reg = boards[0]
    B_lab = knowledge.registration_board_to_world(reg.board_to_world(), board="burner jig")
    R, t = world_pose_from_board(
        cal.rotations[k],
        cal.translations[k],
        B_lab,
        inner_corners=tuple(reg.inner_corners),
        square_size=reg.square_size,
        image_up_world=np.asarray(cam_table.get("up", (0.0, 0.0, 1.0)), float),
    )
    off = ((window[0] - out_native[0]) // 2, (window[1] - out_native[1]) // 2)
    camera = res.camera_model().read_out(offset_px=off, resolution=out_native, binning=b).with_pose(R, t)
    I, no = cal.intrinsics, native.optics
    info = {
        "f_err_pct": 100 * (I.f / no.f_main - 1),
        "f_sigma_pct": 100 * cal.sigma["f"] / I.f,
        "l_m_sigma_pct": 100 * cal.sigma["l_m"] / I.l_m,
        "L_err_pct": 100 * (I.L / no.L - 1),
        "l_m_err_pct": 100 * (I.l_m / no.l_m - 1),
        "principal_point_err_px": float(np.hypot(*(I.pp - np.asarray(no.principal_point_px)))),
        "mean_reprojection_px": float(np.mean([r["mean"] for r in cal.reprojection])),
        "board_images": len(cal.images),
        "window": list(window),
        "binning": b,
        "seconds": dict(res.seconds),
    }
    return camera, info


def _ray_errors_mm(cal_cam: CalibratedPlenopticCamera, true_cam: CalibratedPlenopticCamera, grid: ReconGrid) -> dict:
    """Where each pixel's principal ray of the calibrated camera crosses a plane square to the view, against the true
    camera's ray of that pixel [mm] (pixels valid in both), at the grid's centre and at its near and far ends along
    the view: what the reconstruction sees of the calibration's errors (errors of f, L or the principal point that
    the pose compensates where the rays cross the grid cost nothing)."""
    lo, hi = np.asarray(grid.bounds_min_m), np.asarray(grid.bounds_max_m)
    centre = 0.5 * (lo + hi)
    a, b = cal_cam.principal_rays(), true_cam.principal_rays()
    n = b["direction"][b["valid"]].mean(axis=0)
    n /= np.linalg.norm(n)
    half = 0.5 * float(np.abs(n) @ (hi - lo))  # the grid's half depth along the view
    ok = (a["valid"] & b["valid"]).ravel()
    out = {}
    for tag, q in (("centre", centre), ("near", centre - half * n), ("far", centre + half * n)):
        hit = []
        for r in (a, b):
            o, d = r["origin"].reshape(-1, 3), r["direction"].reshape(-1, 3)
            hit.append(o + (((q - o) @ n) / (d @ n))[:, None] * d)
        e = 1e3 * np.linalg.norm(hit[0][ok] - hit[1][ok], axis=1)
        out[f"ray_err_{tag}_p50_mm"] = float(np.median(e))
        out[f"ray_err_{tag}_p95_mm"] = float(np.percentile(e, 95))
    return out


def _white_image(mscene: Any, spp: int, seed: int) -> np.ndarray:
    """The white image of the scene's first (plenoptic) sensor (a diffuser's flat field) [-]."""
    return mscene.sensors()[0].render_white(spp, seed=seed)


def _with_step(A: sp.csr_matrix, solver: str, options: dict[str, Any]) -> dict[str, Any]:
    """``options`` with the projected NNLS step's ‖A‖₂² estimated once for ``A`` (reused over its solves)."""
    if solver != "nnls" or options.get("method", "projected") != "projected" or "lipschitz" in options:
        return options
    return {**options, "lipschitz": lipschitz_constant(A)}


def _solve_bands(
    A: sp.csr_matrix, bs: dict[str, np.ndarray], solver: str, options: dict[str, Any]
) -> dict[str, np.ndarray]:
    return {k: np.asarray(solve(A, b, solver=solver, **options), float) for k, b in bs.items()}


def _nonempty(A: sp.csr_matrix) -> np.ndarray:
    return np.diff(A.indptr) > 0


class _Scorer:
    """Scores one run's solved emissions (module docstring) into ``result``."""

    def __init__(
        self,
        result: CaseResult,
        truth: dict[str, Any],
        grid: ReconGrid,
        mask: np.ndarray,
        probes: np.ndarray,
        probe_T: np.ndarray,
        recon_fraction: float,
    ) -> None:
        self.result, self.truth, self.grid, self.mask = result, truth, grid, mask
        self.probes, self.probe_T, self.recon_fraction = probes, probe_T, recon_fraction
        self.volumes: dict[str, dict[str, np.ndarray]] = {}

    def score(
        self,
        group: str,
        x: dict[str, np.ndarray],
        channels: tuple[Any, Any] | None,
        alpha: float,
        temperature: np.ndarray | None = None,
    ) -> dict[str, float]:
        """Score solved emissions ``x`` (band → (n_voxels,) or [z, y, x]); their ratio temperature with ``channels``
        and ``alpha`` unless ``temperature`` [K] is given (recon's own)."""
        shape = self.grid.shape
        eR, eG = x["R"].reshape(shape), x["G"].reshape(shape)
        if temperature is None:
            T = voxel_temperature_ratio(eR, eG, channels[0], channels[1], alpha, fraction=self.recon_fraction)
        else:
            T = np.asarray(temperature, float)
        m = voxel_temperature_metrics(T, self.truth["temperature_K"], self.mask)
        for band, e in (("R", eR), ("G", eG)):
            em = emission_metrics(e, self.truth[f"emission_{band}"], self.mask)
            m[f"emission_{band}_rel_l2_pct"] = em["rel_l2_pct"]
            m[f"emission_{band}_total_bias_pct"] = em["total_bias_pct"]
        lo, hi = self.grid.bounds_min_m, self.grid.bounds_max_m
        m["axisymmetry_pct"] = axisymmetry_pct(eG, lo, hi, self.mask)
        self.result.metrics[group] = m
        self.volumes[group] = {"temperature_K": T, "emission_R": eR, "emission_G": eG}
        return m

    def probe_rows(self, groups: list[str]) -> list[dict[str, Any]]:
        rows = []
        lo, hi = self.grid.bounds_min_m, self.grid.bounds_max_m
        true_voxel = sample_volume(self.truth["temperature_K"], lo, hi, self.probes)
        # a reconstruction's temperature read where it has one: voxels below recon's emission cut are left out of
        # the probe's eight neighbours (their weights renormalised), as a thermocouple reads the gas around it
        est = {g: sample_volume(self.volumes[g]["temperature_K"], lo, hi, self.probes, skip_nan=True) for g in groups}
        for k, q in enumerate(self.probes):
            row = {
                "probe": k + 1,
                "x [mm]": 1e3 * q[0],
                "y [mm]": 1e3 * q[1],
                "z [mm]": 1e3 * q[2],
                "local gas T [K]": float(self.probe_T[k]),
                "voxel truth T [K]": float(true_voxel[k]),
            }
            for g in groups:
                row[f"{g} [K]"] = float(est[g][k])
                row[f"{g} error [%]"] = float((est[g][k] - self.probe_T[k]) / self.probe_T[k] * 100.0)
            rows.append(row)
        return rows


def probe_check(
    errors_pct: np.ndarray, inside: np.ndarray, probes: np.ndarray, group: str, fraction: float
) -> dict[str, Any]:
    """The check "every probe inside the flame within 3.31 % of the local gas temperature" (the light-field paper's
    agreement with its thermocouples) on the ``group`` run's probe errors [%] (NaN: no reading); ``inside``: which
    probes lie inside the flame (voxels >= ``fraction`` of the peak G emission).  It fails, saying why, when no probe
    lies inside the flame or one inside has no reading."""
    check: dict[str, Any] = {
        "threshold": f"{group}: every probe inside the flame within 3.31 % of the local gas temperature "
        "(the light-field paper's agreement with its thermocouples)",
        "group": group,
    }
    inside = np.asarray(inside, bool)
    unread = [k for k in np.flatnonzero(inside) if not np.isfinite(errors_pct[k])]
    if not inside.any():
        return check | {
            "value": None,
            "passed": False,
            "why": f"no probe lies inside the flame (voxels >= {100 * fraction:g} % of the peak G emission): none "
            "measures a temperature",
        }
    if unread:
        where = "; ".join(f"probe {k + 1} at ({', '.join(f'{1e3 * c:g}' for c in probes[k])}) mm" for k in unread)
        return check | {
            "value": None,
            "passed": False,
            "why": f"{where}: none of the voxels it is interpolated from got a temperature (all below recon's "
            "emission cut)",
        }
    e = np.abs(np.asarray(errors_pct, float)[inside])
    return check | {"value": float(e.max()), "passed": bool(np.all(e <= 3.31))}


def _cavity_fit(p: dict[str, Any]) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The cavity calibration's pipelines and fit options: the ``band_response`` model (carried to the flame's
    exposure by t), with the unit's band shifts fitted when ``fit_band_shift_nm`` bounds them (else the data
    sheet's bands)."""
    shift = p.get("fit_band_shift_nm")
    return [{"calibration": "band_response"}], ({} if shift is None else {"fit_shift_nm": float(shift)})


def setpoint_lists_tomography(p: dict[str, Any]) -> list[SetpointList]:
    """The cavity set-points ``flame_tomography`` calibrates on, with :func:`_cavity_fit`'s model and options, for
    the load check (:mod:`pyrosynth.validation.calibration_params`)."""
    pipelines, options = _cavity_fit(p)
    return setpoint_lists_cavity({**p, "pipelines": pipelines}, options)


def run_flame_tomography(case: Case, workdir: Path) -> CaseResult:
    """See the module docstring.  Params: ``scene``, ``camera`` (plenoptic table with a sensor; its
    ``resolution`` is the sensor window), ``grid`` ({bounds_min, bounds_max [m], shape [nz, ny, nx]}),
    ``render``, ``truth_supersample``, ``true_matrix`` ({pixel_samples, lens_samples}), ``solver``,
    ``solver_options``, ``rays_per_pixel``, ``white_spp``, ``min_white_fraction``, ``min_emission_fraction``,
    ``probes`` ([x, y, z] m), ``phantom_solver_options`` (the point phantom solved further, default
    ``{max_iter = 200}``), ``recon_emission_fraction`` (recon's own threshold: voxels below it of
    the solved peak get no temperature; default ``min_emission_fraction``), ``phantom_m``, ``second_view`` (a camera table, or absent), ``calibration``
    (``"standin"``; ``"recon"``: recon's own calibration, :func:`_calibrated_camera`, its sessions set by
    ``calibration_session``; ``"true"``: the true parameters, an oracle), ``fit_band_shift_nm`` (the lab fits its
    unit's R and G band shifts, within this many nm, on the cavity series and takes temperatures from the fitted
    bands; absent: the data sheet's bands), ``setpoints_degC``, ``frames``, ``level``, ``seed``."""
    from pyrosynth.scenes.fields import GridField
    from pyrosynth.sim.cameras.factory import camera_from_dict
    from pyrosynth.sim.truth.tomography import (
        emission_truth,
        plenoptic_system_matrix_true,
        write_emission_truth,
        write_system_matrix,
    )
    from pyrosynth.validation.cases.flames import CAVITY_SETPOINTS_DEGC, calibrate_on_cavity
    from pyrosynth.validation.jobs.render import band_quadrature
    from pyrosynth.validation.sessions.recipes import integration_time_for_level

    p = case.params
    timer = StageTimer(int(p.get("seed", 0)))
    knowledge = case_knowledge(case)
    oracle_knowledge = case_knowledge(dataclasses.replace(case, exact_knowledge=True))
    fraction = float(p.get("min_emission_fraction", 0.05))
    solver = str(p.get("solver", "nnls"))
    options, converged = _solver_options(p)
    g3 = lab_group(p)  # a bad calibration mode is refused before anything renders
    doc, base = load_doc(p.get("scene", "preset:candle_lightfield"))
    cam_table = dict(p["camera"])
    scene = build(with_cameras(doc, [cam_table], p.get("render")), base)
    cam = scene.cameras[0]
    if getattr(cam, "model", None) != "plenoptic":
        raise ValueError(
            f"{case.name}: the camera must be a plenoptic camera; got model {getattr(cam, 'model', None)!r}"
        )
    field = next((v for v in scene.world.volumes if isinstance(v, GridField)), None)
    if field is None:
        raise ValueError(f"{case.name}: the scene has no gridded flame to reconstruct")
    session = _calibration_session(p, cam)  # checked before anything is rendered
    g = p["grid"]
    grid = ReconGrid(
        bounds_min_m=tuple(g["bounds_min"]), bounds_max_m=tuple(g["bounds_max"]), shape=tuple(g["shape"]), frame="world"
    )
    workdir.mkdir(parents=True, exist_ok=True)
    mscene, rad = render(scene, timer)
    image = rad[cam.name]
    np.save(workdir / "radiance.npy", image.astype(np.float32))
    result = CaseResult(timings=timer.seconds)
    names = list(cam.bands.names)

    # ---- truth on the recon grid
    with timer("truth"):
        quad = band_quadrature(cam.bands, scene.render.nodes_per_band, mscene.integrator().temperature_range(mscene))
        truth = emission_truth(
            field, quad, grid, supersample=int(p.get("truth_supersample", 2)), temperature_bands=("R", "G")
        )
        mask = flame_mask(truth["emission_G"], fraction)
        tm = p.get("true_matrix", {})
        kappas = (None, truth["kappa_R"].ravel(), truth["kappa_G"].ravel())
        (A_true, A_abs_R, A_abs_G), row_pixels, white_true = plenoptic_system_matrix_true(
            cam,
            grid,
            np.ones(image.shape[:2], bool),
            pixel_samples=int(tm.get("pixel_samples", 2)),
            lens_samples=int(tm.get("lens_samples", 2)),
            kappas=kappas,
        )
        write_system_matrix(
            workdir / "system_matrix.npz",
            A_true,
            grid,
            row_pixels,
            white=white_true,
            meta={
                "camera": cam.name,
                "pixel_samples": int(tm.get("pixel_samples", 2)),
                "lens_samples": int(tm.get("lens_samples", 2)),
            },
        )
        write_emission_truth(workdir / "emission_truth.npz", truth, meta={"field": field.name, "camera": cam.name})
    keep = _nonempty(A_true)
    At = A_true[keep]
    e_true = {b: truth[f"emission_{b}"].ravel() for b in ("R", "G")}
    probes = np.array(p.get("probes", []), float).reshape(-1, 3)
    probe_T = field.sample(probes)[0] if len(probes) else np.zeros(0)
    scorer = _Scorer(result, truth, grid, mask, probes, probe_T, float(p.get("recon_emission_fraction", fraction)))
    flame_alpha = float(field.soot.alpha) if field.absorption_model == "soot" else 0.0
    true_ch = oracle_knowledge.nominal_camera(cam)
    true_pair = (true_ch["R"], true_ch["G"])

    # ---- 1. true matrix, exact data (oracle); self-absorbing data (eq. 23 bias)
    g1 = TRUE_EXACT
    with timer("recon"):
        opts_t = _with_step(At, solver, options)
        x1 = _solve_bands(At, {b: At @ e_true[b] for b in e_true}, solver, opts_t)
    scorer.score(g1, x1, true_pair, flame_alpha)
    g1a = TRUE_SELF_ABSORBING
    with timer("recon"):
        x1a = _solve_bands(At, {"R": A_abs_R[keep] @ e_true["R"], "G": A_abs_G[keep] @ e_true["G"]}, solver, opts_t)
    scorer.score(g1a, x1a, true_pair, flame_alpha)
    # the correction when κ is known: each band's self-absorbing matrix inverts its own data (an oracle: the true κ)
    with timer("recon"):
        x1k = {}
        for b, Ab in (("R", A_abs_R[keep]), ("G", A_abs_G[keep])):
            x1k[b] = np.asarray(solve(Ab, Ab @ e_true[b], solver=solver, **_with_step(Ab, solver, options)), float)
    scorer.score(ABSORPTION_CORRECTED, x1k, true_pair, flame_alpha)
    thin = np.asarray(At @ e_true["G"]).ravel()
    absd = np.asarray(A_abs_G[keep] @ e_true["G"]).ravel()
    lit = thin > 0.05 * thin.max()
    result.metrics[SELF_ABSORPTION] = {
        "bias_pct": float(np.mean((absd[lit] - thin[lit]) / thin[lit]) * 100.0),
        "max_rel_pct": float(np.max(np.abs(absd[lit] - thin[lit]) / thin[lit]) * 100.0),
    }
    view = np.asarray(cam.look_at, float) - np.asarray(cam.position, float)
    phantom = np.asarray(p.get("phantom_m", [0.0, 0.0, 0.5 * (grid.bounds_min_m[2] + grid.bounds_max_m[2])]), float)
    delta = np.zeros(grid.n_voxels)
    idx = np.floor((phantom - np.array(grid.bounds_min_m)) / grid.voxel_size_m).astype(int)
    nz, ny, nx = grid.shape
    delta[(idx[2] * ny + idx[1]) * nx + idx[0]] = 1.0

    def phantom_widths(A: sp.csr_matrix, label: str) -> None:
        """FWHM of the point phantom's response with the case's solver settings and solved further (the view's
        own resolution, not the early stop's smoothing)."""
        with timer("recon"):
            step = _with_step(A, solver, options)
        for opts, group in zip((step, {**step, **converged}), _phantom_groups(label, p)):
            with timer("recon"):
                psf = solve(A, A @ delta, solver=solver, **opts).reshape(grid.shape)
            w = spread_widths(psf, grid.bounds_min_m, grid.bounds_max_m, view)
            result.metrics[group] = {
                "depth_fwhm_mm": 1e3 * w["depth_fwhm_m"],
                "lateral_fwhm_mm": 1e3 * w["lateral_fwhm_m"],
                "vertical_fwhm_mm": 1e3 * w["vertical_fwhm_m"],
            }

    phantom_widths(At, "one view (true matrix)")
    if p.get("second_view"):
        cam2 = camera_from_dict(dict(p["second_view"]), "second_view", base)
        with timer("truth"):
            (A2,), _, _ = plenoptic_system_matrix_true(
                cam2,
                grid,
                np.ones(cam2.optics.resolution[::-1], bool),
                pixel_samples=int(tm.get("pixel_samples", 2)),
                lens_samples=int(tm.get("lens_samples", 2)),
            )
        A12 = sp.vstack([At, A2[_nonempty(A2)]], format="csr")
        with timer("recon"):
            x12 = _solve_bands(A12, {b: A12 @ e_true[b] for b in e_true}, solver, _with_step(A12, solver, options))
        scorer.score(TWO_VIEWS, x12, true_pair, flame_alpha)
        phantom_widths(A12, "two views at 90° (true matrices)")

    # ---- 2. recon's matrix, true camera, rendered radiance (oracle); 3. calibrated camera, lab frames
    min_white = float(p.get("min_white_fraction", 0.5))
    rpp = int(p.get("rays_per_pixel", 1))
    f_mla = tuple(cam.optics.f_MLA)
    plateau = float(np.percentile(white_true[white_true > 0], 90))
    w_rel = np.zeros(image.shape[:2])
    w_rel[row_pixels[:, 1], row_pixels[:, 0]] = white_true / plateau
    recon_kw = {
        "solver": solver,
        "solver_options": options,
        "rays_per_pixel": rpp,
        "microlens_focal_lengths_m": f_mla,
        "fraction": float(p.get("recon_emission_fraction", fraction)),
    }

    def flat(values: np.ndarray, rel_white: np.ndarray) -> np.ndarray:
        """Band radiance: pixel value / relative white image, NaN (no measurement) below ``min_white_fraction``."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(rel_white >= min_white, values / rel_white, np.nan)

    g2 = RECON_TRUE_CAMERA
    with timer("recon"):
        res2 = reconstruct_tomography(
            {b: flat(image[..., names.index(b)], w_rel) for b in ("R", "G")},
            recon_camera_of(cam),
            grid,
            true_ch,
            alpha=flame_alpha,
            **recon_kw,
        )
    scorer.score(g2, res2.emission, None, flame_alpha, temperature=res2.temperature_K)
    write_tomography(res2, workdir / "tomography_recon_true_camera.npz")

    frames = int(p.get("frames", 4))
    level = float(p.get("level", 0.8))
    setpoints = [float(t) for t in p.get("setpoints_degC", CAVITY_SETPOINTS_DEGC)]
    t_int = auto_exposure(cam, image, timer, level)
    if p.get("calibration_exposure", "measurement") == "measurement":  # the cavity must not clip at it either
        t_int = min(t_int, integration_time_for_level(cam, radiance_of_blackbody(cam, max(setpoints) + 273.15), 0.95))
    # the lab aims the same camera at the cavity's centre (the calibration scene's origin) so that it fills the window
    aim = np.asarray(cam_table["look_at"], float)
    cal_table = {
        **cam_table,
        "position": list(np.asarray(cam_table["position"], float) - aim),
        "look_at": [0.0, 0.0, 0.0],
    }
    pipelines, options = _cavity_fit(p)
    cal_p = {**p, "camera": cal_table, "pipelines": pipelines, "setpoints_degC": setpoints}
    cal = calibrate_on_cavity(cam, cal_p, timer, t_int, knowledge=knowledge, options=options)
    models, nominal, t_cal = cal.models, cal.nominal, cal.integration_time
    if "fit_shift_nm" in options:  # the temperatures then come from the fitted bands
        nominal = nominal.with_channels({b: models["band_response"][b].band for b in ("R", "G")})
    dark = lab_frame(
        cam, expose(cam, np.zeros_like(image), timer, integration_time=t_int, seed=5, frames=max(frames, 4)), t_int
    )
    frame = lab_frame(
        cam, expose(cam, image, timer, integration_time=t_int, seed=6, frames=frames), t_int, dark=dict(dark.signals)
    )
    with timer("render"):
        white = _white_image(mscene, int(p.get("white_spp", 16)), seed=17 + timer.seed)
    np.savez_compressed(  # what the lab recorded (kept with --keep): mean frames and darks [DN], the white image [-]
        workdir / "lab_inputs.npz",
        integration_time_s=np.array(t_int),
        white=white.astype(np.float32),
        **{f"frame_{b}": np.asarray(frame.signals[b], np.float32) for b in names},
        **{f"dark_{b}": np.asarray(frame.dark[b], np.float32) for b in names},
    )
    alpha_lab = knowledge.soot_alpha_assumed(flame_alpha, flame=field.name)
    mode = p.get("calibration", "standin")
    errors: dict[str, float] = {}
    cal_info: dict[str, Any] = {}
    if mode == "recon":
        assert session is not None  # calibration = 'recon'
        cal_cam, cal_info = _calibrated_camera(p, cam, cam_table, session, knowledge, workdir, timer)
    elif mode == "standin":
        errors = _standin_errors(cam, timer.seed)
        cal_cam = recon_camera_of(cam, errors=errors)
    else:  # "true": the true parameters (an oracle of the calibration)
        cal_cam = recon_camera_of(cam)
    _record_camera(knowledge, cam, cal_cam, mode, errors)
    result.metrics[CALIBRATED_CAMERA] = {
        **{k: float(v) for k, v in cal_info.items() if isinstance(v, (int, float))},
        **(
            {f"band_shift_{b}_nm": models["band_response"][b].band_shift_nm for b in ("R", "G")}
            if "fit_shift_nm" in options
            else {}
        ),
        **_ray_errors_mm(cal_cam, recon_camera_of(cam), grid),
        "cavity_integration_time_ms": t_cal * 1e3,
    }
    with timer("recon"):
        wl = white / float(np.percentile(white[white > 0], 90))
        radiance = {
            b: flat(models["band_response"][b].band_radiance(frame.signals[b] - frame.dark[b], t_int), wl)
            for b in ("R", "G")
        }
        res3 = reconstruct_tomography(radiance, cal_cam, grid, nominal, alpha=alpha_lab, **recon_kw)
    m3 = scorer.score(g3, res3.emission, None, alpha_lab, temperature=res3.temperature_K)
    write_tomography(res3, workdir / "tomography.npz")

    # ---- probes, figures, files
    with timer("scoring"):
        groups = [g1, g2, g3]
        rows = scorer.probe_rows(groups)
        result.tables["probe points (thermocouple positions): reconstruction vs local gas temperature"] = rows
        if len(rows):
            lo, hi = grid.bounds_min_m, grid.bounds_max_m
            inside = sample_volume(mask.astype(float), lo, hi, probes) >= 0.5
            for row, ok in zip(rows, inside):
                row["in the flame"] = bool(ok)
            errs = np.array([r[f"{g3} error [%]"] for r in rows])
            result.extra_checks.append(probe_check(errs, inside, probes, g3, fraction))
            if (~inside).any():
                e = errs[~inside]
                result.extra_checks.append(
                    {
                        "threshold": f"{g3}: every probe outside the flame (no emission to measure: finding) within "
                        "3.31 % of the local gas temperature (the light-field paper's agreement with its "
                        "thermocouples)",
                        "group": g3,
                        "value": float(np.nanmax(np.abs(e))) if np.isfinite(e).any() else None,
                        "passed": None,
                        "informational": True,
                    }
                )
        # the tomography issue's targets for the lab run, reported beside the suite's budget-derived bounds: the
        # lab's literature soot alpha alone reads ~2.5 % low at the candle's temperatures (docs/tomography.md)
        lab = result.metrics.get(g3, {})
        for metric, target in (("p50_rel_pct", 3.0), ("p95_rel_pct", 8.0)):
            v = lab.get(metric)
            result.extra_checks.append(
                {
                    "threshold": f"issue 15 target: {metric} <= {target:g} %",
                    "group": g3,
                    "value": v,
                    "informational": True,
                    "passed": v is not None and bool(v <= target),
                    **({} if v is not None else {"why": f"group {g3!r} has no {metric}"}),
                }
            )
        for name, vol in scorer.volumes.items():
            if name in (g2, g3):
                continue  # written by recon (write_tomography)
            slug = "".join(ch if ch.isalnum() else "_" for ch in name).strip("_")[:60]
            np.savez_compressed(
                workdir / f"tomography_{slug}.npz",
                valid=np.isfinite(vol["temperature_K"]),
                bounds_min_m=np.array(grid.bounds_min_m),
                bounds_max_m=np.array(grid.bounds_max_m),
                frame=np.array("world"),
                shape=np.array(grid.shape),
                solver=np.array(solver),
                **vol,
            )
        T_true = np.where(mask, truth["temperature_K"], np.nan)
        iy = grid.shape[1] // 2
        iz = int(np.argmax(mask.sum(axis=(1, 2))))
        for g in (g3, g1):
            T_est = np.where(mask, scorer.volumes[g]["temperature_K"], np.nan)
            key = "lab" if g == g3 else "oracle"
            # along the axis: the x-z plane through the axis (z up); across: the x-y plane of the widest layer
            result.figures[f"slice along the flame axis, {key}"] = {
                "kind": "maps",
                "title": f"voxel temperature in the x-z plane through the axis (z up): {g}",
                "truth": np.flipud(T_true[:, iy, :]),
                "estimate": np.flipud(T_est[:, iy, :]),
                "unit": "K",
            }
            result.figures[f"slice across the flame axis, {key}"] = {
                "kind": "maps",
                "title": f"voxel temperature across the axis at z = "
                f"{1e3 * (grid.bounds_min_m[2] + (iz + 0.5) * grid.voxel_size_m[2]):.1f} mm (camera looks along +y): {g}",
                "truth": T_true[iz],
                "estimate": T_est[iz],
                "unit": "K",
            }
    result.knowledge = knowledge.record()
    o = cam.optics
    result.notes.append(
        f"camera {cam.name}: {o.resolution[0]} x {o.resolution[1]} px window of {o.pixel_pitch * 1e6:.3g} um; grid "
        f"{grid.shape[2]} x {grid.shape[1]} x {grid.shape[0]} voxels of "
        f"{' x '.join(f'{v * 1e3:.3g}' for v in grid.voxel_size_m)} mm (x, y, z), {int(mask.sum())} flame voxels "
        f"(G emission >= {100 * fraction:.0f} % of its peak); true matrix {A_true.shape[0]} x {A_true.shape[1]}, "
        f"nnz {A_true.nnz}; recon matrix (calibrated) {res3.rows['G']} rows, nnz {res3.nnz['G']}; solver {solver} "
        f"{options}; "
        f"exposure {t_int * 1e3:.4g} ms, {frames} frame(s); cavity series at "
        + ("the same exposure" if t_cal == t_int else f"its own auto-exposure, {t_cal * 1e3:.4g} ms")
        + "; calibrated camera: "
        + (
            "stand-in (the true camera with the calibration case's 1 sigma errors on "
            + ", ".join(f"{k} {v:+.3g}" for k, v in errors.items())
            + "; the true pose and micro-image centres: docs/tomography.md)"
            if mode == "standin"
            else "true parameters (oracle)"
            if mode == "true"
            else f"recon's own calibration at the native pitch ({cal_info['window'][0]} x {cal_info['window'][1]} px, "
            f"{cal_info['board_images']} board images, f {cal_info['f_err_pct']:+.3g} %, L {cal_info['L_err_pct']:+.3g} %, "
            f"l_m {cal_info['l_m_err_pct']:+.3g} %), read out binned {cal_info['binning']} x {cal_info['binning']}, "
            "posed by the board in the burner jig (calibration/ under the case's folder)"
        )
    )
    result.notes.insert(0, _CAMERA_NOTES[mode])
    result.notes.append(
        f"{g3}: median {m3['p50_rel_pct']:.3g} %, p95 {m3['p95_rel_pct']:.3g} % inside the flame "
        "(issue targets 3 % and 8 %)"
    )
    return result


#: The first note of a tomography case: what its lab run's camera model is (docs/tomography.md).
_CAMERA_NOTES = {
    "standin": "stand-in calibration: exact pose and micro-image centres. The lab run's camera model is the true "
    "camera with f, L, l_m and the principal point drawn at the plenoptic calibration's 1 sigma, and the true pose "
    "and micro-image centres (recon's own calibration: calibration = 'recon', suite tomography_full)",
    "true": "calibration oracle: the lab run's camera model is the true camera (intrinsics, micro-image centres and "
    "pose exact); its frames, bands and soot alpha are the lab's. Not a lab result: the group says so",
    "recon": "recon's own plenoptic calibration: the lab run's camera model comes from its white-image and board "
    "sessions, posed by the board in the burner jig",
}


def _record_camera(knowledge: Any, cam: Any, cal_cam: CalibratedPlenopticCamera, mode: str, errors: dict) -> None:
    """What the lab run's camera model gave recon, in the knowledge record: the stand-in's drawn intrinsics against
    the truth, and each part given as the truth itself (``exact_inputs``: the stand-in's pose and micro-image
    centres; everything with ``calibration = "true"``)."""
    if mode == "recon":  # recon's own calibration: its data sheet is recorded by the calibration
        return
    true_cam = recon_camera_of(cam)
    truth = {
        "f_m": true_cam.intrinsics.f,
        "L_m": true_cam.intrinsics.L,
        "l_m_m": true_cam.intrinsics.l_m,
        "principal_point_px": list(true_cam.intrinsics.principal_point_px),
    }
    why = "calibration = 'true'" if mode == "true" else "the stand-in calibration keeps it exact"
    if mode == "standin":
        given = {
            "f_m": cal_cam.intrinsics.f,
            "L_m": cal_cam.intrinsics.L,
            "l_m_m": cal_cam.intrinsics.l_m,
            "principal_point_px": list(cal_cam.intrinsics.principal_point_px),
        }
        knowledge.record_input(
            f"camera intrinsics {cam.name}",
            given,
            truth,
            {k: float(v) for k, v in errors.items()},
            "stand-in for the plenoptic calibration: the truth with relative errors on f, L, l_m and a principal-point "
            "shift [px] drawn at its 1 sigma (STANDIN_SIGMA)",
        )
    else:
        knowledge.exact_input(f"camera intrinsics {cam.name}", truth, f"the rendered camera's optics; {why}")
    knowledge.exact_input(
        f"micro-image centres {cam.name}",
        np.asarray(true_cam.mla.micro_image_centres_px, float),
        f"the rendered camera's microlens table [px]; {why}",
    )
    knowledge.exact_input(
        f"camera pose {cam.name}",
        {"rotation": np.asarray(true_cam.rotation, float).tolist(), "translation_m": true_cam.translation.tolist()},
        f"the rendered camera's pose in the burner frame; {why}",
    )
