"""Scoring of the ``plates_stereo_3d`` case: the reconstructed surfaces against the sessions' ground truth.

Truth per measurement folder: the left camera's per-pixel surface truth of the thermal shot
(``ground_truth/<state>/<left>/ground_truth.exr``: world points and normals, θ, temperature, object id),
moved into the *true* left-camera frame with the true camera's ``calibration.yml`` (x_c = R X + t); the
true rig for the calibration scores is the checkerboard session's ``ground_truth/cameras/<left>/stereo.yml``.

Scored pixels: each plate's interior, its ground-truth mask eroded by ``erode_px`` (default 1, as
``plates_angle``).  Per plate and angle: the fraction of interior pixels with a point, normal and θ;
3D point distance [mm]; angle between estimated and true normal [deg]; θ error [deg]; the true
temperature with the stereo θ, with the stage θ and with the normal-incidence ε(0°) against the
truth [%].  Pooled over 0–``corrected_max_angle_deg``: the groups the suite's thresholds name.  Two
budgets beside them: the same correspondences triangulated with the *true* rig (what matching alone
costs), and the sparse ``sift_epipolar`` matcher of the paper (its points against the truth
interpolated at their sub-pixel positions).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from scipy import ndimage

from pyrosynth.recon.stereo_calibration import StereoCalibration, read_stereo_calibration
from pyrosynth.recon.stereo_pipeline import StereoPipeline, surface_temperature
from pyrosynth.recon.surface import triangulate_points
from pyrosynth.recon.surface_map import SurfaceMap, read_surface_npz
from pyrosynth.sim.io.exr import read_exr
from pyrosynth.validation.case import CaseResult
from pyrosynth.validation.metrics import geometry_metrics, temperature_metrics
from pyrosynth.validation.stereo_lab import measurement_frame, read_session, reconstruct_measurement, rig_camera_names

__all__ = ["left_truth", "true_rig", "plate_regions", "calibration_errors", "score_lab"]


def _read_yml(path: Path, keys: tuple[str, ...]) -> dict[str, np.ndarray]:
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        return {k: fs.getNode(k).mat() for k in keys}
    finally:
        fs.release()


def left_truth(folder: Path, shot: str = "thermal") -> dict[str, np.ndarray]:
    """The left camera's surface truth of one measurement session, points and normals in the true left-camera frame."""
    index = json.loads((folder / "session.json").read_text(encoding="utf-8"))
    left, _ = rig_camera_names(index)
    state = json.loads((folder / "ground_truth" / "shots.json").read_text(encoding="utf-8"))["shots"][shot]["state"]
    gt = read_exr(folder / "ground_truth" / state / left / "ground_truth.exr")[0]
    cam = _read_yml(folder / "ground_truth" / "cameras" / left / "calibration.yml", ("R", "t"))
    R, t = cam["R"], cam["t"].ravel()
    P = np.stack([gt[f"point_{a}"] for a in "xyz"], axis=-1).astype(np.float64)
    N = np.stack([gt[f"normal_{a}"] for a in "xyz"], axis=-1).astype(np.float64)
    return {
        "points": P @ R.T + t,
        "normals": N @ R.T,
        "theta_deg": gt["observation_angle_deg"].astype(np.float64),
        "temperature": gt["temperature"].astype(np.float64),
        "object_id": gt["object_id"],
    }


def true_rig(lab: Path) -> StereoCalibration:
    """The rig as it is (the checkerboard session's true ``stereo.yml``)."""
    index = json.loads((lab / "checkerboard" / "session.json").read_text(encoding="utf-8"))
    left, _ = rig_camera_names(index)
    return read_stereo_calibration(lab / "checkerboard" / "ground_truth" / "cameras" / left / "stereo.yml")


def plate_regions(folder: Path) -> np.ndarray:
    """The lab's box around each plate (label 1 + plate index, 0 elsewhere): each plate's bounding box in the left
    view plus one pixel (the box a lab draws to say which emissivity table applies; from the truth masks here)."""
    oid = left_truth(Path(folder))["object_id"]
    labels = np.zeros(oid.shape, np.int64)
    for k in sorted(int(v) for v in np.unique(oid) if v > 0):
        rr, cc = np.nonzero(oid == k)
        labels[max(rr.min() - 1, 0) : rr.max() + 2, max(cc.min() - 1, 0) : cc.max() + 2] = k
    return labels


def calibration_errors(est: StereoCalibration, true: StereoCalibration) -> list[dict[str, Any]]:
    """One row per calibrated parameter: estimate, truth, error and OpenCV's σ (where it reports one)."""
    rows = []
    for side, K, D, K0, D0 in (("left", est.K1, est.D1, true.K1, true.D1), ("right", est.K2, est.D2, true.K2, true.D2)):
        std = np.asarray(est.details.get(side, {}).get("std", np.full(9, np.nan)), float)
        values = {
            "fx [px]": (K[0, 0], K0[0, 0], std[0]),
            "fy [px]": (K[1, 1], K0[1, 1], std[1]),
            "cx [px]": (K[0, 2], K0[0, 2], std[2]),
            "cy [px]": (K[1, 2], K0[1, 2], std[3]),
            "k1 [-]": (D[0], D0[0], std[4]),
            "k2 [-]": (D[1], D0[1], std[5]),
            "p1 [-]": (D[2], D0[2], std[6]),
            "p2 [-]": (D[3], D0[3], std[7]),
        }
        for name, (e, t, s) in values.items():
            rows.append(
                {
                    "parameter": f"{side} {name}",
                    "estimate": float(e),
                    "truth": float(t),
                    "error": float(e - t),
                    "OpenCV σ (single-camera fit)": float(s),
                }
            )
    rows.append(
        {
            "parameter": "baseline [m]",
            "estimate": est.baseline_m,
            "truth": true.baseline_m,
            "error": est.baseline_m - true.baseline_m,
            "OpenCV σ (single-camera fit)": float("nan"),
        }
    )
    rot = float(np.degrees(np.linalg.norm(cv2.Rodrigues(est.R @ true.R.T)[0])))
    rows.append(
        {
            "parameter": "rotation left→right [deg]",
            "estimate": rot,
            "truth": 0.0,
            "error": rot,
            "OpenCV σ (single-camera fit)": float("nan"),
        }
    )
    return rows


def _erode(mask: np.ndarray, px: int) -> np.ndarray:
    return ndimage.binary_erosion(mask, iterations=px) if px > 0 else mask


def _normal_angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(np.abs(np.sum(a * b, axis=-1)), 0.0, 1.0)))


def _sparse_errors(
    folder: Path, calibration: StereoCalibration, cleanups: Any, truth: dict[str, np.ndarray], interior: np.ndarray
) -> np.ndarray:
    """Point errors [mm] of the paper's sparse SIFT matcher, truth interpolated at the sub-pixel keypoints."""
    _, corr = reconstruct_measurement(folder, calibration, cleanups, StereoPipeline(matcher="sift_epipolar"))
    if len(corr) == 0:
        return np.zeros(0)
    X = triangulate_points(calibration, corr.left_px, corr.right_px)
    coords = [corr.left_px[:, 1], corr.left_px[:, 0]]
    inside = ndimage.map_coordinates(interior.astype(float), coords, order=1, cval=0.0) > 0.999
    P = np.stack(
        [ndimage.map_coordinates(np.nan_to_num(truth["points"][..., k]), coords, order=1) for k in range(3)], axis=1
    )
    return np.linalg.norm(X - P, axis=1)[inside] * 1e3


def score_lab(
    members: tuple,
    lab: Path,
    rec: Any,
    tables: dict[int, Any],
    pipeline: StereoPipeline,
    p: dict[str, Any],
    stage: dict[str, dict[str, float]],
) -> CaseResult:
    """Metrics, tables and figures of the case (module docstring); ``stage``: measurement label → plate → the stage
    reading the lab has [deg]."""
    erode_px = int(p.get("erode_px", 1))
    max_corr = float(p.get("corrected_max_angle_deg", 60.0))
    plates = members[0][2].world.plates
    rig = true_rig(lab)
    models, nominal = rec.radiometry
    metrics: dict[str, dict[str, float]] = {}
    pooled: dict[str, list[np.ndarray]] = {}
    coverage: dict[str, list[float]] = {pl.name: [] for pl in plates}
    curves: dict[str, list[float]] = {}
    rows = []
    fig_angle = min((float(m[1][0]) for m in members), key=lambda a: abs(a - 40.0))
    maps: dict[str, np.ndarray] = {}
    angles = []
    for label, values, _ in members:
        angle = float(values[0])
        angles.append(angle)
        folder = lab / label
        truth = left_truth(folder)
        surface = read_surface_npz(rec.files[label]["surface.npz"])
        index = read_session(folder, "measurement")
        left, _ = rig_camera_names(index)
        frame = measurement_frame(folder, index, left, rec.cleanups[left], nominal.channels[0].name)
        regions = plate_regions(folder)
        fixed = {}
        reading = np.zeros(surface.shape)
        for k, plate in enumerate(plates):
            reading[regions == k + 1] = stage[label][plate.name]
        for kind, theta in (("stage θ", reading), ("ε(0°), no correction", np.zeros(surface.shape))):
            const = SurfaceMap(
                points_camera_m=surface.points_camera_m, normals_camera=surface.normals_camera, theta_deg=theta
            )
            fixed[kind] = surface_temperature(
                const,
                frame,
                nominal,
                models,
                tables,
                regions=regions,
                method=pipeline.temperature_method,
                unmeasured=rec.cleanups[left].defective,
            ).temperature_K
        corr = rec.correspondences[label]
        X_true_rig = triangulate_points(rig, corr.left_px, corr.right_px)
        u, v = np.round(corr.left_px[:, 0]).astype(int), np.round(corr.left_px[:, 1]).astype(int)
        in_budget = angle <= max_corr
        for k, plate in enumerate(plates):
            interior = _erode(truth["object_id"] == k + 1, erode_px)
            ok = surface.valid & interior
            cover = float(ok.sum() / max(interior.sum(), 1))
            coverage[plate.name].append(cover)
            dp = np.linalg.norm(surface.points_camera_m[ok] - truth["points"][ok], axis=1) * 1e3
            dn = _normal_angle_deg(surface.normals_camera[ok], truth["normals"][ok])
            dth = surface.theta_deg[ok] - truth["theta_deg"][ok]
            on = interior[v, u]
            dp_rig = np.linalg.norm(X_true_rig[on] - truth["points"][v[on], u[on]], axis=1) * 1e3
            T0 = truth["temperature"][interior]
            est = {
                "stereo θ": surface.temperature_K[interior],
                **{kk: vv[interior] for kk, vv in fixed.items()},
                "radiance temperature": surface.radiance_temperature_K[interior],
            }
            g = f"{plate.name} {angle:.0f}°"
            metrics[f"{g} points"] = geometry_metrics(dp, "mm")
            metrics[f"{g} normals"] = geometry_metrics(dn, "deg")
            metrics[f"{g} θ"] = geometry_metrics(dth, "deg")
            metrics[f"{g} coverage"] = {"fraction": cover, "n": int(interior.sum())}
            for kind, T in est.items():
                metrics[f"{g} {kind}"] = temperature_metrics(T, T0)
                curves.setdefault(f"{plate.name} {kind}", []).append(
                    float(np.nanmean(T)) if np.isfinite(T).any() else np.nan
                )
            rows.append(
                {
                    "angle [deg]": angle,
                    "plate": plate.name,
                    "reconstructed": cover,
                    "points p50 [mm]": metrics[f"{g} points"]["p50_mm"],
                    "points p95 [mm]": metrics[f"{g} points"]["p95_mm"],
                    "true rig p50 [mm]": float(np.median(dp_rig)) if dp_rig.size else np.nan,
                    "normals p50 [deg]": metrics[f"{g} normals"]["p50_deg"],
                    "normals p95 [deg]": metrics[f"{g} normals"]["p95_deg"],
                    "θ bias [deg]": metrics[f"{g} θ"]["bias_deg"],
                    "T stereo θ max [%]": metrics[f"{g} stereo θ"]["max_rel_pct"],
                    "T stage θ max [%]": metrics[f"{g} stage θ"]["max_rel_pct"],
                }
            )
            if in_budget:
                for key, val in (
                    ("points", dp),
                    ("normals", dn),
                    ("θ", dth),
                    ("points, true rig", dp_rig),
                    (f"{plate.name} stereo θ", surface.temperature_K[interior]),
                    (f"{plate.name} stereo θ truth", T0),
                    (f"{plate.name} stage θ", fixed["stage θ"][interior]),
                ):
                    pooled.setdefault(key, []).append(val)
                if p.get("sparse_check", True):
                    pooled.setdefault("points, sift_epipolar", []).append(
                        _sparse_errors(folder, rec.calibration, rec.cleanups, truth, interior)
                    )
            if angle == fig_angle:
                m = interior
                maps.setdefault("z_true", np.full(m.shape, np.nan))[m] = truth["points"][m, 2] * 1e3
                maps.setdefault("z_est", np.full(m.shape, np.nan))[m] = surface.points_camera_m[m, 2] * 1e3
                maps.setdefault("th_true", np.full(m.shape, np.nan))[m] = truth["theta_deg"][m]
                maps.setdefault("th_est", np.full(m.shape, np.nan))[m] = surface.theta_deg[m]
                maps.setdefault("T_true", np.full(m.shape, np.nan))[m] = truth["temperature"][m]
                maps.setdefault("T_est", np.full(m.shape, np.nan))[m] = surface.temperature_K[m]
    span = f"0–{max_corr:.0f}°"
    cat = {k: np.concatenate(v) for k, v in pooled.items()}
    metrics[f"points {span}"] = geometry_metrics(cat["points"], "mm")
    metrics[f"normals {span}"] = geometry_metrics(cat["normals"], "deg")
    metrics[f"θ {span}"] = geometry_metrics(cat["θ"], "deg")
    metrics[f"points {span}, true rig (matching alone)"] = geometry_metrics(cat["points, true rig"], "mm")
    if "points, sift_epipolar" in cat:
        metrics[f"points {span}, sift_epipolar (sparse)"] = geometry_metrics(cat["points, sift_epipolar"], "mm")
    budget = [a for a in angles if a <= max_corr]
    for plate in plates:
        cov = [c for c, a in zip(coverage[plate.name], angles) if a <= max_corr]
        metrics[f"{plate.name} coverage {span}"] = {"fraction": float(min(cov)) if cov else float("nan")}
        for kind in ("stereo θ", "stage θ"):
            metrics[f"{plate.name} true temperature, {kind}, {span}"] = temperature_metrics(
                cat[f"{plate.name} {kind}"], cat[f"{plate.name} stereo θ truth"]
            )
    cal_rows = calibration_errors(rec.calibration, rig)
    base = next(r for r in cal_rows if r["parameter"] == "baseline [m]")
    rot = next(r for r in cal_rows if r["parameter"].startswith("rotation"))
    metrics["calibration baseline"] = {"abs_err_pct": abs(100.0 * base["error"] / base["truth"])}
    metrics["calibration rotation"] = {"abs_err_deg": rot["error"]}
    metrics["calibration principal points"] = {
        "abs_err_px": max(abs(r["error"]) for r in cal_rows if r["parameter"].split()[1] in ("cx", "cy"))
    }
    result = CaseResult(metrics=metrics)
    result.tables["per angle and plate"] = rows
    result.tables["calibration against the true rig"] = cal_rows
    result.tables["mean temperature per angle [K]"] = [
        {"angle [deg]": a, **{g: curves[g][i] for g in curves}} for i, a in enumerate(angles)
    ]
    T_truth = [float(plates[0].temperature)] * len(angles)
    for plate in plates:
        result.figures[f"{plate.name}_T_vs_angle"] = {
            "kind": "curves",
            "title": f"{plate.name}: temperature vs angle, stage θ, stereo θ and no correction",
            "x": angles,
            "xlabel": "stage angle [deg]",
            "ylabel": "mean over the plate interior [K]",
            "series": [
                {"label": "radiance temperature T_R (ε = 1)", "y": curves[f"{plate.name} radiance temperature"]},
                {"label": "ε(0°) at every angle (no correction)", "y": curves[f"{plate.name} ε(0°), no correction"]},
                {"label": "ε(θ), stage θ", "y": curves[f"{plate.name} stage θ"]},
                {"label": "ε(θ), stereo θ (per pixel)", "y": curves[f"{plate.name} stereo θ"]},
                {"label": "truth", "y": T_truth, "style": "k--"},
            ],
        }
    if maps:
        for key, title, unit in (
            ("z", "depth z in the left-camera frame", "mm"),
            ("th", "observation angle θ from the stereo normals", "deg"),
            ("T", "true temperature with the stereo θ", "K"),
        ):
            result.figures[f"{key}_map"] = {
                "kind": "maps",
                "unit": unit,
                "truth": maps[f"{key}_true"],
                "estimate": maps[f"{key}_est"],
                "title": f"{title} at {fig_angle:.0f}° (plate interiors)",
            }
    result.figures["normal_error_histogram"] = {
        "kind": "histogram",
        "title": f"normal error, both plates, {span}",
        "xlabel": "normal error [deg]",
        "bins": np.linspace(0.0, 6.0, 49).tolist(),
        "series": [
            {"label": f"{pipeline.normals}, r = {pipeline.normal_radius_m * 1e3:.3g} mm", "values": cat["normals"]}
        ],
    }
    result.figures["geometry_vs_angle"] = {
        "kind": "curves",
        "title": "3D point error vs angle (median per plate)",
        "x": angles,
        "xlabel": "stage angle [deg]",
        "ylabel": "median point error [mm]",
        "series": [
            {"label": f"{pl.name}", "y": [r["points p50 [mm]"] for r in rows if r["plate"] == pl.name]} for pl in plates
        ]
        + [
            {
                "label": f"{pl.name}, true rig (matching alone)",
                "y": [r["true rig p50 [mm]"] for r in rows if r["plate"] == pl.name],
                "style": "x--",
            }
            for pl in plates
        ],
    }
    sig = [r["OpenCV σ (single-camera fit)"] for r in cal_rows if r["parameter"] in ("left cx [px]", "left cy [px]")]
    f = float(rec.calibration.K1[0, 0])
    result.notes.append(
        f"error budget at 0.5 m: one pixel of disparity is "
        f"Z²/(f b) = {0.5**2 / (f * rig.baseline_m) * 1e3:.2f} mm of depth; the left principal point's OpenCV σ "
        f"({sig[0]:.2f}, {sig[1]:.2f}) px turns the calibrated frame by σ/f, {0.5 * sig[0] / f * 1e3:.2f} mm at 0.5 m; "
        f"with the true rig the same matches give {metrics[f'points {span}, true rig (matching alone)']['p50_mm']:.3f} mm "
        f"median over {span}"
    )
    left_out = [
        f"{side} {v} ({r['worst_corner_px']:.2f} px; that fit's RMS {r['fit_rms_px']:.3f} px)"
        for side in ("left", "right")
        for v, r in sorted(rec.calibration.details.get(side, {}).get("rejected", {}).items())
    ]
    result.notes.append(
        f"{len(budget)} angles within {span}; calibration: {len(rec.calibration.details.get('stereo_views', ()))} "
        f"stereo views, RMS {rec.calibration.rms_px:.3f} px"
        + (f"; views left out (a corner far from its reprojection): {', '.join(left_out)}" if left_out else "")
    )
    return result
