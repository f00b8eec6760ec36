"""Scores of a plenoptic calibration (:mod:`pyrosynth.validation.plenoptic_lab`) against its sessions' ground truth.

The truth is what :mod:`pyrosynth.sim.truth.plenoptic_board` wrote under ``BOARDS/ground_truth/plenoptic/<camera>/``.
Recon's lenses are matched to the true ones by their micro-image centres (nearest, within half a pitch); its
corners to the board's by the board's symmetry: a 22 × 10 board of 23 × 11 squares looks the same turned by
180° in its plane, so each image's labelling is the one (as is, or turned) whose calibrated corners lie nearest
the true ones.

Groups of :func:`score_plenoptic`:

* ``centres (whole sensor)``, ``centres (centre)``, ``centres (edge)`` — micro-image centre errors [px]
  (``rms_px``, ``max_px``, …) over every lens, the inner and the outer third in radius from the principal point;
* ``f``, ``L``, ``l_m``, ``S_v``, ``beta_m``, ``pitch`` — ``abs_err_pct`` [%]; ``principal point`` — ``abs_err_px``;
* ``poses`` — translation (``rms_mm``) and rotation (``abs_err_deg``, the worst image);
* ``reprojection`` — the calibration's own residuals (Table III; ``mean_px`` the worst image's mean);
  ``reprojection vs truth`` — the calibrated model's image points against the true ones;
* ``3D corners (eqs. 5-8)`` — depth error in % of the true distance (``bias_pct`` signed mean, ``mae_pct``,
  ``p50_rel_pct``, ``max_rel_pct``) and lateral error (``rms_mm``); ``3D corners (board pose)`` — the same for
  the adjusted board poses.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from pyrosynth.validation.case import CaseResult
from pyrosynth.validation.metrics import geometry_metrics

__all__ = ["PAPER_TABLE_III", "score_plenoptic", "truth_folder"]

#: The calibration paper's Table III: per image mean, maximum and RMS reprojection error [px].
PAPER_TABLE_III = [(5.89, 34.27, 7.56), (15.60, 39.37, 18.57), (9.97, 21.85, 11.10), (21.40, 58.95, 25.87)]


def truth_folder(board_dir: Path, camera: str) -> Path:
    """Where a board session's plenoptic truth lies (scoring only)."""
    return Path(board_dir) / "ground_truth" / "plenoptic" / camera


def _px_metrics(d: np.ndarray) -> dict[str, float]:
    out = geometry_metrics(np.abs(d), "px")
    out.update(
        {
            "mean_px": float(np.nanmean(np.abs(d))) if np.isfinite(d).any() else math.nan,
            "max_px": float(np.nanmax(np.abs(d))) if np.isfinite(d).any() else math.nan,
        }
    )
    return out


def _kabsch(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) minimising |R A + t − B| (rows are points)."""
    ca, cb = A.mean(axis=0), B.mean(axis=0)
    U, _, Vt = np.linalg.svd((A - ca).T @ (B - cb))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return R, cb - R @ ca


def _labelling(n_cols: int, n_rows: int, predicted: np.ndarray, true: np.ndarray) -> np.ndarray:
    """recon corner k → true corner index: as is, or turned by 180° (whichever fits the calibrated corners)."""
    idx = np.arange(n_cols * n_rows)
    turned = idx[::-1]
    e0 = np.linalg.norm(predicted - true[idx], axis=1).mean()
    e1 = np.linalg.norm(predicted - true[turned], axis=1).mean()
    return idx if e0 <= e1 else turned


def score_plenoptic(res: Any, board_dir: Path, *, inner_corners: tuple[int, int]) -> CaseResult:
    """The groups of the module docstring (metrics), Table III and the figures, for one lab calibration ``res``."""
    tdir = truth_folder(board_dir, res.camera)
    mic = np.load(tdir / "microlenses.npz")
    cam = json.loads((tdir / "camera_paper.json").read_text(encoding="utf-8"))
    cal = res.calibration
    I = cal.intrinsics
    out = CaseResult()
    # -- centres
    true_C = mic["micro_image_centre_px"]
    cols, rows = cam["resolution"]
    on = (true_C[:, 0] >= 0) & (true_C[:, 0] <= cols - 1) & (true_C[:, 1] >= 0) & (true_C[:, 1] <= rows - 1)
    d, lens_map = cKDTree(true_C).query(res.mla.micro_image_centres_px)
    matched = d < 0.5 * cam["micro_image_pitch_px"]
    err = res.mla.micro_image_centres_px - true_C[lens_map]
    pp_true = np.array([cam["u0"], cam["v0"]])
    radius = np.hypot(*(true_C[lens_map] - pp_true).T)
    r_max = float(np.hypot(*(true_C[on] - pp_true).T).max())
    dist = np.where(matched, np.hypot(*err.T), np.nan)
    for name, sel in (
        ("centres (whole sensor)", np.ones(len(d), bool)),
        ("centres (centre)", radius < r_max / 3),
        ("centres (edge)", radius > 2 * r_max / 3),
    ):
        out.metrics[name] = {**_px_metrics(dist[sel]), "fraction": float(matched[sel].mean())}
    out.metrics["centres (whole sensor)"]["lenses_found"] = int(matched.sum())
    out.metrics["centres (whole sensor)"]["lenses_on_sensor"] = int(on.sum())
    if len(np.unique(mic["type"])) > 1:
        out.metrics["lens types"] = {
            "fraction": float(np.mean(res.mla.lens_type[matched] == mic["type"][lens_map[matched]]))
        }
    bins = np.linspace(0, r_max, 9)
    which = np.digitize(radius, bins) - 1
    centre_curve = [
        (float((bins[k] + bins[k + 1]) / 2), float(np.nanmean(dist[which == k])), float(np.nanmax(dist[which == k])))
        for k in range(8)
        if np.isfinite(dist[which == k]).any()
    ]
    out.figures["centre error vs radius"] = {
        "kind": "curves",
        "title": "micro-image centre error vs distance from the principal point",
        "x": [c[0] for c in centre_curve],
        "xlabel": "radius [px]",
        "ylabel": "centre error [px]",
        "series": [
            {"label": "mean", "y": [c[1] for c in centre_curve]},
            {"label": "max", "y": [c[2] for c in centre_curve]},
        ],
    }
    # -- parameters
    z_rec = float(np.mean([t[2] for t in cal.translations]))
    rec = {
        "f": I.f,
        "L": I.L,
        "l_m": I.l_m,
        "S_v": I.L - float(I.image_distance(z_rec)),
        "pitch": res.mla.pitch_px * I.pixel_pitch / (1 + I.l_m / I.L),
    }
    rec["beta_m"] = I.l_m / rec["S_v"]
    true = {
        "f": cam["f"],
        "L": cam["L"],
        "l_m": cam["l_m"],
        "S_v": cam["S_v"],
        "beta_m": cam["beta_m"],
        "pitch": cam["p"],
    }
    rows_p = []
    for k in ("f", "L", "l_m", "S_v", "beta_m", "pitch"):
        e = rec[k] / true[k] - 1.0
        sig = cal.sigma.get(k)
        out.metrics[k] = {"abs_err_pct": abs(100 * e), "error_pct": 100 * e}
        if sig is not None:  # the adjustment's own 1σ: its error should lie within 3σ
            out.metrics[k]["sigma_pct"] = 100 * sig / abs(true[k])
            out.extra_checks.append(
                {
                    "threshold": f"{k} error <= 3 sigma (its stated uncertainty)",
                    "group": k,
                    "value": abs(e) / (sig / abs(true[k])),
                    "passed": abs(e) <= 3 * sig / abs(true[k]),
                }
            )
        rows_p.append(
            {
                "parameter": k,
                "truth": true[k],
                "recon": rec[k],
                "error_pct": 100 * e,
                "sigma_pct": None if sig is None else 100 * sig / abs(true[k]),
                "paper_closed_form": cal.closed_form.get(k),
            }
        )
    dpp = np.asarray(I.principal_point_px) - pp_true
    out.metrics["principal point"] = {
        "abs_err_px": float(np.hypot(*dpp)),
        "du_px": float(dpp[0]),
        "dv_px": float(dpp[1]),
    }
    out.tables["parameters"] = rows_p
    # -- per image: poses, reprojection, 3D corners
    cb, rb = inner_corners
    t_err, r_err, tab3 = [], [], []
    depth_rel, lateral, pose_depth_rel, pose_lateral, vs_truth = [], [], [], [], []
    obj = res.object_points
    for n, label in enumerate(cal.images):
        T = np.load(tdir / f"{label}.npz")
        P_true = T["corners_camera_m"]
        P_pose = obj @ cal.rotations[n].T + cal.translations[n]
        lab = _labelling(cb, rb, P_pose, P_true)
        R_t, t_t = _kabsch(obj, P_true[lab])
        t_err.append(1e3 * float(np.linalg.norm(cal.translations[n] - t_t)))
        cosang = (np.trace(cal.rotations[n] @ R_t.T) - 1) / 2
        r_err.append(math.degrees(math.acos(float(np.clip(cosang, -1.0, 1.0)))))
        zt = P_true[lab, 2]
        pose_depth_rel += list((P_pose[:, 2] - zt) / zt)
        pose_lateral += list(1e3 * np.hypot(*(P_pose[:, :2] - P_true[lab, :2]).T))
        for k, v in res.points_3d.get(label, {}).items():
            p_true = P_true[lab[k]]
            depth_rel.append((v["point_m"][2] - p_true[2]) / p_true[2])
            lateral.append(1e3 * float(np.hypot(*(v["point_m"][:2] - p_true[:2]))))
        # the calibrated model's image points (observed − residual) against the true ones
        pts = res.corners[label].points
        key = {(int(a), int(b)): xy for a, b, xy in zip(T["point"], T["lens"], T["uv_px"])}
        model_uv = pts.uv + cal.residuals[n]
        e_t = [
            np.hypot(*(model_uv[i] - key[(int(lab[c]), int(lens_map[k]))]))
            for i, (c, k) in enumerate(zip(pts.corner, pts.lens))
            if cal.used[n][i] and (int(lab[c]), int(lens_map[k])) in key
        ]
        vs_truth += e_t
        r = cal.reprojection[n]
        paper = PAPER_TABLE_III[n] if n < len(PAPER_TABLE_III) else (None, None, None)
        e_t = np.asarray(e_t)
        tab3.append(
            {
                "image": label,
                "paper mean": paper[0],
                "paper max": paper[1],
                "paper RMS": paper[2],
                "mean": r["mean"],
                "max": r["max"],
                "RMS": r["rms"],
                "points": r["points"],
                "vs truth mean": float(e_t.mean()) if e_t.size else None,
                "vs truth max": float(e_t.max()) if e_t.size else None,
                "vs truth RMS": float(np.sqrt(np.mean(e_t**2))) if e_t.size else None,
            }
        )
    out.tables["Table III: reprojection error per image [px] (paper's images 1-4 beside ours)"] = tab3
    out.metrics["poses"] = {**geometry_metrics(np.asarray(t_err), "mm"), "abs_err_deg": float(max(r_err))}
    out.metrics["reprojection"] = {
        "mean_px": float(max(r["mean"] for r in cal.reprojection)),
        "max_px": float(max(r["max"] for r in cal.reprojection)),
        "rms_px": float(np.sqrt(np.mean([r["rms"] ** 2 for r in cal.reprojection]))),
    }
    out.metrics["reprojection vs truth"] = _px_metrics(np.asarray(vs_truth))
    for name, rel, lat in (
        ("3D corners (eqs. 5-8)", depth_rel, lateral),
        ("3D corners (board pose)", pose_depth_rel, pose_lateral),
    ):
        rel_a = 100 * np.asarray(rel)
        out.metrics[name] = {
            "n": int(rel_a.size),
            "bias_pct": float(rel_a.mean()),
            "mae_pct": float(np.abs(rel_a).mean()),
            "p50_rel_pct": float(np.median(np.abs(rel_a))),
            "max_rel_pct": float(np.abs(rel_a).max()),
            "rms_pct": float(np.sqrt(np.mean(rel_a**2))),
            **{k: v for k, v in geometry_metrics(np.asarray(lat), "mm").items() if k != "n"},
        }
    # the targets where the suite's bound is the error budget instead (reported, not deciding)
    out.extra_checks.append(
        {
            "threshold": "issue 14 target: l_m abs_err_pct <= 0.5 %",
            "group": "l_m",
            "value": out.metrics["l_m"]["abs_err_pct"],
            "informational": True,
            "passed": out.metrics["l_m"]["abs_err_pct"] <= 0.5,
        }
    )
    out.extra_checks.append(
        {
            "threshold": "issue 14 target per corner: mae_pct <= 0.5 %",
            "group": "3D corners (eqs. 5-8)",
            "informational": True,
            "value": out.metrics["3D corners (eqs. 5-8)"]["mae_pct"],
            "passed": out.metrics["3D corners (eqs. 5-8)"]["mae_pct"] <= 0.5,
        }
    )
    out.figures["reprojection per image"] = {
        "kind": "curves",
        "title": "reprojection error per board image (Table III's layout)",
        "x": list(range(1, len(tab3) + 1)),
        "xlabel": "image",
        "ylabel": "reprojection error [px]",
        "series": [
            {"label": "mean", "y": [r["mean"] for r in tab3]},
            {"label": "RMS", "y": [r["RMS"] for r in tab3]},
            {"label": "max", "y": [r["max"] for r in tab3]},
            {"label": "model vs truth, mean", "y": [r["vs truth mean"] for r in tab3]},
        ],
    }
    out.tables["poses"] = [
        {"image": im, "translation_err_mm": te, "rotation_err_deg": re} for im, te, re in zip(cal.images, t_err, r_err)
    ]
    return out
