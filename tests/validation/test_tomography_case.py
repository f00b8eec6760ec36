"""Smoke test of the flame tomography case (validation/cases/tomography.py) on a tiny window and grid."""

from __future__ import annotations

import numpy as np

from pyrosynth.validation.case import Case
from pyrosynth.validation.runners import RUNNERS

TINY = {
    "scene": "preset:candle_lightfield",
    "render": {"spp": 1},
    "camera": {
        "name": "rgb",
        "model": "plenoptic",
        "preset": "raytrix_r8_like",
        "resolution": [96, 40],
        "principal_point_px": [47.5, 19.5],
        "pixel_pitch": 17.92e-6,
        "position": [0.0, -0.3, 0.027],
        "look_at": [0.0, 0.0, 0.027],
        "up": [1.0, 0.0, 0.0],
        "focus_distance": 0.3,
        "sensor": {
            "preset": "cmos_rgb_plenoptic",
            "bayer": "none",
            "integration_time": 3e-4,
            "full_well": 211200.0,
            "gain": 0.0191,
        },
    },
    "grid": {"bounds_min": [-0.0064, -0.0064, 0.018], "bounds_max": [0.0064, 0.0064, 0.036], "shape": [8, 8, 8]},
    "truth_supersample": 1,
    "true_matrix": {"pixel_samples": 1, "lens_samples": 1},
    "solver_options": {"max_iter": 20},
    "phantom_solver_options": {"max_iter": 30},
    "setpoints_degC": [800.0, 1000.0],
    "frames": 1,
    "white_spp": 2,
    "probes": [[0.003, 0.0, 0.025]],
    "second_view": {
        "name": "side",
        "model": "plenoptic",
        "preset": "raytrix_r8_like",
        "resolution": [96, 40],
        "principal_point_px": [47.5, 19.5],
        "pixel_pitch": 17.92e-6,
        "position": [0.3, 0.0, 0.027],
        "look_at": [0.0, 0.0, 0.027],
        "up": [0.0, 1.0, 0.0],
        "focus_distance": 0.3,
    },
}


def test_flame_tomography_case_runs_and_keeps_its_files(tmp_path) -> None:
    case = Case(name="candle_tomography", runner="flame_tomography", params=TINY)
    res = RUNNERS["flame_tomography"](case, tmp_path)
    lab = res.metrics["recon matrix, calibrated camera, lab frames"]
    assert {"p50_rel_pct", "p95_rel_pct", "bias_pct", "coverage", "axisymmetry_pct"} <= set(lab)
    assert "point phantom, two views at 90° (true matrices), case solver" in res.metrics
    for name in ("system_matrix.npz", "emission_truth.npz", "tomography.npz", "radiance.npy", "lab_inputs.npz"):
        assert (tmp_path / name).is_file()
    with np.load(tmp_path / "tomography.npz") as z:
        assert z["temperature_K"].shape == (8, 8, 8) and str(z["frame"]) == "world"
    (rows,) = [v for k, v in res.tables.items() if k.startswith("probe points")]
    assert len(rows) == 1 and "local gas T [K]" in rows[0]
