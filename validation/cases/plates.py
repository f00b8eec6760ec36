"""Heated plates seen at an angle: NIR radiance temperature and true temperature (stereo-NIR paper §2, §6).

``plates_angle``
    The stereo-NIR paper's experiments of Figs. 5 and 7: a flat commercial blackbody and a
    silver-painted copper plate at 360 °C, turned from 0° to 80° in front of one InGaAs
    camera.  The camera is calibrated on a flat blackbody at set-points around the plates'
    temperature (extended-wavelength model of degree 3, the paper's choice).  Three readings
    per pixel: the radiance temperature T_R (ε = 1, the paper's Figs. 5 and 7), the true
    temperature with the constant normal-incidence emissivity ε(λ, 0°) a commercial camera
    would be given ("without correction"), and the true temperature with the angular
    emissivity ε(λ, θ) at the rotation-stage angle (eq. 3/8, exact band form, "corrected").
    Truth: the plates' temperature.  The
    pixels of each plate are chosen by the scoring with the ground-truth object mask
    (eroded by one pixel); the reconstruction sees only the frames.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.recon.lab_data import BlackbodySeries
from pyrosynth.recon.methods import MethodInputs
from pyrosynth.recon.registry import calibrate_camera, run_method
from pyrosynth.recon.true_temperature import EmissivityTable
from pyrosynth.sim.physics.emissivity import directional_emissivity
from pyrosynth.validation.calibration_params import SetpointList
from pyrosynth.validation.case import Case, CaseResult
from pyrosynth.validation.cases.harness import (
    StageTimer,
    build_series,
    expose,
    lab_frame,
    load_doc,
    render,
    with_cameras,
)
from pyrosynth.validation.knowledge import LabKnowledge, case_knowledge
from pyrosynth.validation.lab import calibrator_radiance_temperature, centre_roi
from pyrosynth.validation.metrics import temperature_metrics
from pyrosynth.validation.sessions.recipes import flat_blackbody_scene, integration_time_for_level

__all__ = [
    "run_plates_angle",
    "emissivity_table",
    "check_emissivity_error",
    "uncorrected_growth_check",
    "mean_valid",
    "CALIBRATION_MODEL",
    "setpoint_lists_plates",
]

#: The radiometric model a plates case (``plates_angle``, ``plates_stereo_3d``) fits to its flat-blackbody
#: set-points unless ``calibration_model`` names another.
CALIBRATION_MODEL = "ew3"


def setpoint_lists_plates(p: dict[str, Any]) -> list[SetpointList]:
    """The flat-blackbody set-points a plates case calibrates on (``calibration_K``, its ``calibration_model``),
    for the load check (:mod:`pyrosynth.validation.calibration_params`)."""
    if "calibration_K" not in p:
        return []
    fits: dict[str, dict[str, Any]] = {p.get("calibration_model", CALIBRATION_MODEL): {}}
    return [SetpointList("calibration_K", "K", 0.0, list(p["calibration_K"]), SetpointList.fits(fits))]


def emissivity_table(
    material: Any, wavelength: np.ndarray, *, error: float = 0.0, name: str = "", knowledge: LabKnowledge | None = None
) -> EmissivityTable:
    """The ε(λ, θ) table a lab has for ``material`` over ``wavelength`` [m]: the lab's own
    (:meth:`LabKnowledge.emissivity_table`) when ``knowledge`` is given, else the material's exact ε(λ, θ)
    (an oracle table); optionally with a further relative error ``error`` [-] (ablations: ε·(1 + error)).

    An emissivity above 1 does not exist: :func:`check_emissivity_error` refuses, when the suite or ablation
    loads, an error that pushes the material's true ε above 1.  The lab's own table may read up to its stated
    uncertainty above the true ε; where that table times (1 + error) passes 1 it saturates at 1, and the table's
    provenance says where (``saturated at 1 in N % of the table``), never silently."""
    if knowledge is not None:
        base = knowledge.emissivity_table(material, wavelength, name=name)
        theta, eps = base.angle, np.asarray(base.emissivity, float)
        src = base.provenance
    else:
        theta = np.deg2rad(np.arange(0.0, 89.51, 0.5))
        eps = directional_emissivity(material, wavelength[:, None], np.cos(theta)[None, :])
        src = f"exact ε(λ, θ) of {name or material.name} ({type(material).__name__}; oracle)"
    scaled = eps * (1.0 + error)
    over = scaled > 1.0
    note = f", error {error:+.3g}"
    if np.any(over):
        note += f", saturated at 1 in {100 * over.mean():.3g} % of the table (max ε(1 + error) {scaled.max():.4f})"
    return EmissivityTable(
        wavelength=wavelength, angle=theta, emissivity=np.clip(scaled, 0.0, 1.0), provenance=f"{src}{note}"
    )


def check_emissivity_error(params: dict[str, Any], where: str) -> None:
    """ValueError (one line) when ``params['emissivity_error']`` pushes ε(λ, θ)·(1 + error) of a plate of the case's
    scene above 1 at any wavelength of the camera's band and any angle (checked when a suite or an ablation loads,
    before anything renders; an emissivity above 1 does not exist, and clipping it would bend the error curve)."""
    error = float(params.get("emissivity_error", 0.0))
    if error <= 0.0:
        return
    from pyrosynth.sim.physics.spectral import load_band_set

    doc, base = load_doc(params.get("scene", "preset:plates_stereo_nir"))
    scene = build_series(doc, base).members[0][2]
    bands = params["camera"].get("bands") if isinstance(params.get("camera"), dict) else None
    channel = load_band_set(bands).channels[0] if bands else scene.cameras[0].bands.channels[0]
    lam = np.linspace(channel.wavelength[0], channel.wavelength[-1], 181)
    cos = np.cos(np.deg2rad(np.arange(0.0, 89.51, 0.5)))
    for plate in scene.world.plates:
        top = float(np.max(directional_emissivity(plate.material, lam[:, None], cos[None, :])))
        if top * (1.0 + error) > 1.0:
            raise ValueError(
                f"{where}.params.emissivity_error = {error!r} (relative) pushes the emissivity of plate "
                f"{plate.name!r} (max ε {_beside_1(top)}) to {_beside_1(top * (1.0 + error))} > 1; the largest "
                f"error it admits is {1.0 / top - 1.0:+.4g}"
            )


def _beside_1(value: float) -> str:
    """``value`` [-] with the fewest significant digits, at least 4, that keep it on its side of 1 as printed
    (1.00007 prints ``1.0001``, not ``1``; 0.99996 prints ``0.99996``, not ``1``)."""
    for digits in range(4, 18):
        text = f"{value:.{digits}g}"
        if (float(text) > 1.0) == (value > 1.0) and (float(text) < 1.0) == (value < 1.0):
            return text
    return repr(value)


def uncorrected_growth_check(metal: str, readings: Any, angles: Any) -> dict[str, Any]:
    """The check that the constant-ε(0°) reading of ``metal`` drifts up, more and more, as the plate turns.

    ``readings`` [K] are the mean true temperatures read with the normal emissivity at every angle, over the stage
    ``angles`` [deg] (first 0°).  Read with ε(0°), 1/T_est(θ) = 1/T − (λ/c₂) ln(ε(θ)/ε_lab(0°)) (Wien), so the
    change from the normal-incidence reading, T_est(θ) − T_est(0°) ≈ (λT²/c₂) ln(ε(θ)/ε(0°)), is the angular
    emissivity's alone: it grows with θ wherever dε/dθ > 0 (the silver model's Fresnel ε, 0.262 at 0° to 0.380 at
    80°: about +16 K at 633 K and 1.55 µm), and the lab's table error, a constant ε_lab(0°) − ε(0°), only moves the
    whole curve.  The error itself, T_est − T, starts at that constant offset and may cross zero (a reflectometer
    reading ρ 0.03 low starts it 5 K low), so its magnitude need not grow; the signed change from 0° must.

    Passes when every step of T_est(θ) − T_est(0°) is > −0.2 K (near normal incidence ε(θ) is flat to second order:
    the closed form steps 0.003 K over 0–10° and 0.04 K over 10–20°, and the default case's steps there read −0.01 to
    +0.06 K over 13 seeds) and the last angle reads > 1 K above 0° (the default case: 16.0–16.5 K; a plate whose ε
    does not change with angle reads 0 ± noise there and fails)."""
    T_est, theta = np.asarray(readings, float), np.asarray(angles, float)
    change = T_est - T_est[0]
    steps = np.diff(change)
    return {
        "threshold": f"{metal}: error without angular correction grows with angle (signed, from the "
        f"{theta[0]:.0f}° reading)",
        "group": f"{theta[0]:.0f}–{theta[-1]:.0f}°",
        "value": float(change[-1]),
        "passed": bool(np.all(np.isfinite(change)) and np.all(steps > -0.2) and change[-1] > 1.0),
    }


def mean_valid(values: np.ndarray) -> float:
    """Mean of the finite ``values`` [K]; NaN, without numpy's empty-slice warning, when there is none."""
    v = np.asarray(values, float)
    ok = np.isfinite(v)
    return float(v[ok].mean()) if ok.any() else float("nan")


def _crop(frame: Any, mask: np.ndarray) -> tuple[tuple[slice, slice], Any]:
    """The bounding box of ``mask`` (plus one pixel) and the frame cut to it."""
    from pyrosynth.recon.lab_data import Frame

    rr, cc = np.nonzero(mask)
    if rr.size == 0:
        roi = (slice(0, 1), slice(0, 1))
    else:
        roi = (slice(max(rr.min() - 1, 0), rr.max() + 2), slice(max(cc.min() - 1, 0), cc.max() + 2))
    dark = None if frame.dark is None else {k: np.broadcast_to(v, frame.shape)[roi] for k, v in frame.dark.items()}
    return roi, Frame(
        signals={k: v[roi] for k, v in frame.signals.items()},
        integration_time=frame.integration_time,
        dark=dark,
        saturation_dn=frame.saturation_dn,
    )


def _uncrop(values: np.ndarray, roi: tuple[slice, slice], shape: tuple[int, int]) -> np.ndarray:
    out = np.full(shape, np.nan)
    out[roi] = values
    return out


def _erode(mask: np.ndarray) -> np.ndarray:
    m = mask.copy()
    m[1:, :] &= mask[:-1, :]
    m[:-1, :] &= mask[1:, :]
    m[:, 1:] &= mask[:, :-1]
    m[:, :-1] &= mask[:, 1:]
    return m


def run_plates_angle(case: Case, workdir: Path) -> CaseResult:
    """See the module docstring.  Params: ``scene`` (a series over angles), ``camera`` (NIR table with a
    sensor; or ``camera_name``: one of the scene's own cameras), ``calibration_K`` (blackbody set-points), ``calibration_model``, ``frames``, ``level``,
    ``emissivity_error``, ``corrected_max_angle_deg``, ``render``."""
    from pyrosynth.sim.truth.surface import surface_ground_truth

    p = case.params
    timer = StageTimer(int(p.get("seed", 0)))
    knowledge = case_knowledge(case)
    doc, base = load_doc(p.get("scene", "preset:plates_stereo_nir"))
    if "camera" in p:  # a camera table of the case replaces the scene's cameras
        series_doc = with_cameras(doc, [p["camera"]], p.get("render"))
    else:  # the scene's own camera (e.g. one camera of its stereo rig), by name
        import copy

        series_doc = copy.deepcopy(doc)
        series_doc.setdefault("render", {}).update(p.get("render", {}))
    series_doc["series"] = doc["series"]
    members = build_series(series_doc, base).members
    if "camera" not in p:
        name = p.get("camera_name", members[0][2].cameras[0].name)
        members = tuple(
            (lab, vals, replace(sc, cameras=tuple(c for c in sc.cameras if c.name == name)))
            for lab, vals, sc in members
        )
        if not members[0][2].cameras:
            raise ValueError(f"plates_angle: the scene has no camera {name!r}")
    frames = int(p.get("frames", 4))
    eps_error = float(p.get("emissivity_error", 0.0))

    # --- calibration: a flat blackbody filling the view, set-points around the plates' temperature
    cam = members[0][2].cameras[0]
    cal_T = [float(t) for t in p["calibration_K"]]
    plates_T = max(pl.temperature for pl in members[0][2].world.plates)
    t_int = integration_time_for_level(
        cam, float(cam.bands.channels[0].band_radiance(max(cal_T))), float(p.get("level", 0.8))
    )
    cam = replace(cam, sensor=cam.sensor.with_overrides(integration_time=t_int))
    eps_cal = float(p.get("calibrator_emissivity", 0.97))
    bb = flat_blackbody_scene(
        (cam,), distance=0.3, size=1.0, spp=int(p.get("calibration_spp", 1)), seed=7, emissivity=eps_cal
    )
    zero = np.zeros((cam.resolution[1], cam.resolution[0], len(cam.bands)))
    dark = lab_frame(cam, expose(cam, zero, timer, seed=99, frames=frames), t_int)
    dark_signals = dict(dark.signals)
    sig = []
    roi = None
    for i, T in enumerate(cal_T):
        bscene = replace(
            bb, world=replace(bb.world, plates=tuple(replace(pl, temperature=T) for pl in bb.world.plates))
        )
        _, rad = render(bscene, timer)
        fr = lab_frame(cam, expose(cam, rad[cam.name], timer, seed=1000 + i, frames=frames), t_int)
        roi = centre_roi(fr.shape, 0.5) if roi is None else roi
        sig.append(fr.signals[cam.bands.names[0]][roi].mean())
    with timer("recon"):
        nominal = knowledge.nominal_camera(cam)
        ch = cam.bands.names[0]
        # the lab's set-points and the maker's ε of the flat blackbody, entered as its radiance temperatures
        typed = knowledge.calibrator_setpoints_K(np.array(cal_T), calibrator="flat blackbody")
        eps_stated = knowledge.calibrator_emissivity_stated(eps_cal, calibrator="flat blackbody", kind="plate")
        series = BlackbodySeries(
            temperature=calibrator_radiance_temperature(typed, eps_stated, nominal[ch]),
            integration_time=t_int,
            signals={ch: np.array(sig)},
            dark={ch: np.full(len(cal_T), dark.signals[ch][roi].mean())},
        )
        models = calibrate_camera(p.get("calibration_model", CALIBRATION_MODEL), series, nominal, channels=(ch,))

    # --- the plates at each stage angle
    lam = np.linspace(nominal[ch].wavelength[0], nominal[ch].wavelength[-1], 181)
    curves: dict[str, list[float]] = {}
    angles = []
    est_all: dict[str, list[np.ndarray]] = {}
    metrics = {}
    maps = None
    max_corr = float(p.get("corrected_max_angle_deg", 60.0))
    for label, values, scene in members:
        scene_cam = scene.cameras[0]
        scene = replace(scene, cameras=(replace(scene_cam, sensor=cam.sensor),))
        mscene, rad = render(scene, timer)
        angle = float(values[0])
        angles.append(angle)
        with timer("render"):
            gt, _ = surface_ground_truth(mscene, 0, cam.resolution, scene.world.plates, cam.bands)
        fr = lab_frame(
            cam, expose(cam, rad[cam.name], timer, seed=2000 + len(angles), frames=frames), t_int, dark=dark_signals
        )
        with timer("recon"):
            radiance_t = run_method("radiance_temperature", MethodInputs(frame=fr, camera=nominal, calibration=models))
        map_here = maps is None and angle >= 40  # the report's maps: every plate, each with its own ε(θ)
        if map_here:
            est_map = np.full(gt["temperature"].shape, np.nan)
            scored = np.zeros(gt["temperature"].shape, bool)
        for k, plate in enumerate(scene.world.plates):
            mask = _erode(gt["object_id"] == k + 1)
            table = emissivity_table(plate.material, lam, error=eps_error, name=plate.name, knowledge=knowledge)
            stage = knowledge.stage_angle_deg(angle, plate=plate.name, label=label)  # what the lab reads
            roi, sub_frame = _crop(fr, mask)  # the lab draws a box around the plate
            with timer("recon"):
                normal_eps = run_method(
                    "true_band",
                    MethodInputs(
                        frame=sub_frame, camera=nominal, calibration=models, emissivity=table, observation_angle=0.0
                    ),
                )
                corrected = run_method(
                    "true_band",
                    MethodInputs(
                        frame=sub_frame,
                        camera=nominal,
                        calibration=models,
                        emissivity=table,
                        observation_angle=np.deg2rad(stage),
                    ),
                )
            with timer("scoring"):
                truth = np.full(int(mask.sum()), plate.temperature)
                for kind, T_map in (
                    ("radiance temperature", radiance_t.temperature),
                    ("constant ε(0°)", _uncrop(normal_eps.temperature, roi, mask.shape)),
                    ("true temperature", _uncrop(corrected.temperature, roi, mask.shape)),
                ):
                    vals = T_map[mask]
                    group = f"{plate.name} {kind}"
                    curves.setdefault(group, []).append(mean_valid(vals))
                    metrics[f"{group} {angle:.0f}°"] = temperature_metrics(vals, truth)
                    if kind == "true temperature" and angle <= max_corr:
                        est_all.setdefault(f"{plate.name} true temperature 0–{max_corr:.0f}°", []).append(vals)
            if map_here:
                est_map[mask] = _uncrop(corrected.temperature, roi, mask.shape)[mask]
                scored |= mask
        if map_here:
            maps = {"truth": np.where(scored, gt["temperature"], np.nan), "estimate": est_map, "angle": angle}
    with timer("scoring"):
        for group, vals in est_all.items():
            v = np.concatenate(vals)
            metrics[group] = temperature_metrics(v, np.full(v.shape, plates_T))
    result = CaseResult(metrics=metrics, timings=timer.seconds, knowledge=knowledge.record())
    truth_line = [plates_T] * len(angles)
    for plate in members[0][2].world.plates:
        result.figures[f"{plate.name}_vs_angle"] = {
            "kind": "curves",
            "title": f"{plate.name}: temperature vs observation angle (stereo-NIR paper Figs. 5/7)",
            "x": angles,
            "xlabel": "observation angle [deg]",
            "ylabel": "mean over the plate [K]",
            "series": [
                {"label": "radiance temperature T_R (ε = 1)", "y": curves[f"{plate.name} radiance temperature"]},
                {
                    "label": "normal emissivity ε(0°) at every angle (no correction)",
                    "y": curves[f"{plate.name} constant ε(0°)"],
                },
                {"label": "angular emissivity ε(θ) (corrected)", "y": curves[f"{plate.name} true temperature"]},
                {"label": "truth", "y": truth_line, "style": "k--"},
            ],
        }
    if maps is not None:
        result.figures["maps"] = {
            "kind": "maps",
            "unit": "K",
            "truth": maps["truth"],
            "estimate": maps["estimate"],
            "title": f"ε(θ)-corrected true temperature of every plate at {maps['angle']:.0f}° (plate interiors)",
        }
    result.tables["mean temperature per angle [K]"] = [
        {"angle [deg]": a, **{g: curves[g][i] for g in curves}} for i, a in enumerate(angles)
    ]
    # the paper's observations: the metal's apparent temperature rises with angle (Fig. 7), so a constant
    # emissivity misreads it more and more; the blackbody plate is isotropic (Fig. 5)
    metal = members[0][2].world.plates[-1].name
    tr = np.array(curves[f"{metal} radiance temperature"])
    # near normal incidence Fresnel ε(θ) is flat to second order: allow steps within the frame noise there
    result.extra_checks.append(
        {
            "threshold": f"{metal}: radiance temperature rises with angle (Fig. 7)",
            "group": "0–80°",
            "value": float(tr[-1] - tr[0]),
            "passed": bool(np.all(np.diff(tr) > -0.2) and tr[-1] - tr[0] > 1.0),
        }
    )
    result.extra_checks.append(uncorrected_growth_check(metal, curves[f"{metal} constant ε(0°)"], angles))
    result.notes.append(
        f"camera {cam.name}: {cam.resolution[0]}×{cam.resolution[1]} px, exposure {t_int * 1e6:.3g} µs, "
        f"{frames} frames averaged, calibration {p.get('calibration_model', CALIBRATION_MODEL)} on "
        f"{cal_T[0]:.0f}–{cal_T[-1]:.0f} K; emissivity table error {eps_error:+.3g}"
    )
    return result
