"""Stereo rigs: two :class:`~pyrosynth.sim.cameras.opencv.OpenCVCamera` with known extrinsics, declared as one ``[[rig]]``.

A scene file's ``[[rig]]`` table expands into two cameras ``<name>_left`` and ``<name>_right``
(appended after the ``[[camera]]`` tables, in that order)::

    [[rig]]
    name = "stereo"
    preset = "stereo_nir_lab"        # optional: fills every key below that is not given
    position = [0.0, -0.6, 0.0]      # left camera centre [m]
    look_at = [0.0, 0.0, 0.0]        # left optical axis through this point [m]
    up = [0.0, 0.0, 1.0]
    rotation_left_to_right = [[...], [...], [...]]   # R: x_right = R x_left + T
    translation_left_to_right = [-0.1485, 0.0, 0.0209] # T [m]
    bands = "ingaas"                 # rig-level camera keys apply to both cameras ...
    resolution = [320, 256]
    sensor = "ingaas_xeva_like"
    [rig.left]                       # ... per-camera keys override them
    intrinsics_px = [fx, fy, cx, cy]
    distortion = [k1, k2, p1, p2, k3]
    [rig.right]
    intrinsics_px = [...]
    filter = "bandpass_1550.csv"

Per-camera keys: ``bands``, ``filter``, ``resolution``, ``intrinsics_px``, ``distortion``,
``f_number``, ``sensor``, ``ground_truth``.  Each camera writes ``stereo.yml``
(``cv2.FileStorage``; the names of ``cv2.stereoCalibrate``): ``K1``, ``D1``, ``K2``, ``D2``,
``R``, ``T`` [m], ``E``, ``F``, ``image_width``, ``image_height``, ``baseline_m``.

Preset ``stereo_nir_lab``: the rig of the stereo-NIR paper (two InGaAs NIR cameras,
320 × 256, known extrinsics; §4 and Fig. 8).  The paper gives no lens or baseline figures; this
preset assumes 16 mm SWIR lenses on 30 µm pixels (fx ≈ 533 px, 33° horizontal field),
mild barrel distortion typical of such lenses (≤ 6 px at the corners), principal points a
few pixels off centre, a 0.15 m baseline and 8° convergence (axes crossing b/tan 8° ≈ 1.07 m ahead),
and two different ``ingaas_xeva_like`` sensors (fixed-pattern seeds 11 and 12).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.scenes.checks import check_keys, choice, finite_array, number, positive
from pyrosynth.sim.cameras.opencv import OpenCVCamera, opencv_camera_from_dict, pose_look_at

__all__ = ["rig_cameras", "RIG_PRESETS", "convergent_extrinsics"]

_CAMERA_KEYS = {"bands", "filter", "resolution", "intrinsics_px", "distortion", "f_number", "sensor", "ground_truth"}
_RIG_KEYS = {
    "name",
    "preset",
    "position",
    "look_at",
    "up",
    "rotation_left_to_right",
    "translation_left_to_right",
    "left",
    "right",
    *_CAMERA_KEYS,
}


def convergent_extrinsics(baseline: float, convergence_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(R, T) left → right of a right camera ``baseline`` [m] to the left camera's right, toed in by ``convergence_deg`` [deg].

    The right camera's centre is (b, 0, 0) in the left frame and its axis is the left axis
    rotated by α about the left y axis (down) towards the left camera: R = R_y(−α), T = −R C.
    """
    baseline = positive(baseline, "baseline", "m")
    a = math.radians(number(convergence_deg, "convergence_deg", "deg"))
    R = np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]])
    return R, -R @ np.array([baseline, 0.0, 0.0])


def _preset_lab() -> dict[str, Any]:
    R, T = convergent_extrinsics(0.15, 8.0)
    return {
        "bands": "ingaas",
        "resolution": [320, 256],
        "rotation_left_to_right": R.tolist(),
        "translation_left_to_right": T.tolist(),
        "left": {
            "intrinsics_px": [533.3, 533.3, 161.2, 126.4],
            "distortion": [-0.18, 0.12, 4e-4, -3e-4, 0.0],
            "sensor": {"preset": "ingaas_xeva_like", "fixed_pattern_seed": 11},
        },
        "right": {
            "intrinsics_px": [531.8, 532.1, 158.7, 129.1],
            "distortion": [-0.17, 0.10, -2e-4, 5e-4, 0.0],
            "sensor": {"preset": "ingaas_xeva_like", "fixed_pattern_seed": 12},
        },
    }


#: Rig preset name → a function returning its table (SI).
RIG_PRESETS = {"stereo_nir_lab": _preset_lab}


def rig_cameras(t: dict[str, Any], where: str, base_dir: str | Path = ".") -> tuple[OpenCVCamera, OpenCVCamera]:
    """The (left, right) cameras of a ``[[rig]]`` table."""
    check_keys(t, _RIG_KEYS, where, {"name", "position", "look_at"})
    t = dict(t)
    if "preset" in t:
        name = t.pop("preset")
        choice(name, f"{where}.preset", sorted(RIG_PRESETS))
        base = RIG_PRESETS[name]()
        # precedence: the preset's per-camera values < the user's rig-level keys < the user's [rig.left/right];
        # a rig-level sensor table without its own preset adjusts each camera's preset sensor (both keep
        # their own fixed pattern unless it sets fixed_pattern_seed)
        user_shared = {k: t.pop(k) for k in list(t) if k in _CAMERA_KEYS}
        for side in ("left", "right"):
            own = dict(base[side])
            for k, v in user_shared.items():
                if k == "sensor" and isinstance(v, dict) and "preset" not in v and isinstance(own.get(k), dict):
                    own[k] = {**own[k], **v}
                else:
                    own[k] = v
            if side in t:
                check_keys(t[side], _CAMERA_KEYS, f"{where}.{side}")
                own.update(t.pop(side))
            base[side] = own
        t = {**base, **t}
    for key in ("rotation_left_to_right", "translation_left_to_right"):
        if key not in t:
            raise ValueError(f"{where}: missing required key {key!r} (or give preset = one of {sorted(RIG_PRESETS)})")
    rig_name = str(t["name"])
    R_l, t_l = pose_look_at(t["position"], t["look_at"], t.get("up", (0.0, 0.0, 1.0)), where)
    R_lr = finite_array(t["rotation_left_to_right"], f"{where}.rotation_left_to_right", "-", shape=(3, 3))
    T_lr = finite_array(t["translation_left_to_right"], f"{where}.translation_left_to_right", "m", shape=(3,))
    shared = {k: t[k] for k in _CAMERA_KEYS if k in t}
    poses = {"left": (R_l, t_l), "right": (R_lr @ R_l, R_lr @ t_l + T_lr)}
    cams = []
    for side in ("left", "right"):
        own = t.get(side, {})
        check_keys(own, _CAMERA_KEYS, f"{where}.{side}")
        R, tr = poses[side]
        table = {
            **shared,
            **own,
            "name": f"{rig_name}_{side}",
            "model": "opencv",
            "rotation": R.tolist(),
            "translation": tr.tolist(),
        }
        rig = {"name": rig_name, "role": side, "partner": f"{rig_name}_{'right' if side == 'left' else 'left'}"}
        cams.append(opencv_camera_from_dict(table, f"{where}.{side}", base_dir, rig=rig))
    return cams[0], cams[1]
