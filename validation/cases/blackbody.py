"""Blackbody cases: calibrate cameras on a set-point series, recover the set-points, compare models.

``blackbody_setpoints``
    The light-field paper's calibration (a cavity 370 mm away, 800–1000 °C every 50 °C, one
    exposure) imaged by an RGB and an NIR camera.  Each pipeline (calibration model + method)
    is fitted on the calibration set-points and asked for the temperature of the cavity at
    every test set-point, calibration points and points in between.  Truth: the set-point.

``calibration_models``
    The stereo-NIR paper's comparison of radiometric-calibration models (its Tables 1–2): a
    flat blackbody at set-points across 550–1250 K, each frame exposed so its mean reads a
    given fraction of the ADC range (75 % for Table 1; 25–75 % in 10 % steps for Table 2),
    averaged over frames, recorded as a calibration session and read back as a lab would.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.recon.calibration_comparison import compare_calibration_models
from pyrosynth.recon.lab_data import BlackbodySeries
from pyrosynth.recon.methods import MethodInputs
from pyrosynth.recon.registry import calibrate_camera, run_method
from pyrosynth.validation.case import Case, CaseResult
from pyrosynth.validation.cases.harness import (
    StageTimer,
    build,
    disc_roi,
    expose,
    lab_frame,
    load_doc,
    radiance_of_blackbody,
    render,
    set_path,
    with_cameras,
)
from pyrosynth.validation.knowledge import case_knowledge
from pyrosynth.validation.metrics import temperature_metrics
from pyrosynth.validation.sessions.recipes import integration_time_for_level

__all__ = ["run_blackbody_setpoints", "run_calibration_models"]

#: Sensor parameters set to zero for ``noise = false``: what remains is the deterministic chain
#: (camera equation, QE, gain, offset, ADC rounding and clipping).
_NOISE_FREE = dict(
    temporal_noise=False,
    prnu=0.0,
    dark_current_nonuniformity=0.0,
    dead_pixel_fraction=0.0,
    stuck_pixel_fraction=0.0,
    striping_offset=0.0,
    striping_rate=0.0,
)


def _cameras(scene: Any, noise: bool, adc_bits: int | None = None) -> dict[str, Any]:
    """The scene's cameras; without ``noise`` their sensors lose temporal noise and fixed pattern, and with
    ``adc_bits`` they read out through a finer ADC of the same full scale (gain and offset scaled by
    2^(adc_bits − bit_depth)), so that quantization does not stand in for the noise that was removed."""
    from dataclasses import replace

    out = {}
    for cam in scene.cameras:
        if cam.sensor is None:
            raise ValueError(f"camera {cam.name!r} needs a sensor model for this case")
        if noise:
            out[cam.name] = cam
            continue
        s = cam.sensor.with_overrides(**_NOISE_FREE)
        if adc_bits is not None and adc_bits != s.bit_depth:
            f = 2.0 ** (adc_bits - s.bit_depth)
            s = s.with_overrides(bit_depth=int(adc_bits), gain=s.gain * f, offset=s.offset * f)
        out[cam.name] = replace(cam, sensor=s)
    return out


def run_blackbody_setpoints(case: Case, workdir: Path) -> CaseResult:
    """See the module docstring.  Params: ``scene``, ``cameras`` (tables with sensors),
    ``setpoints_degC``, ``test_degC``, ``noise``, ``noise_free_adc_bits``, ``level``, ``frames``,
    ``pipelines`` (each ``{camera, calibration, method, options?, group}``)."""
    p = case.params
    timer = StageTimer(int(p.get("seed", 0)))
    knowledge = case_knowledge(case)
    doc, base = load_doc(p.get("scene", "preset:blackbody_calibration"))
    doc = with_cameras(doc, p["cameras"], p.get("render"))
    cal_T = [float(t) for t in p["setpoints_degC"]]
    test_T = [float(t) for t in p.get("test_degC", p["setpoints_degC"])]
    all_T = sorted(set(cal_T) | set(test_T))
    noise = bool(p.get("noise", False))
    frames = int(p.get("frames", 1))
    level = float(p.get("level", 0.8))
    target = p.get("target", "cavity")

    # render the cavity at every set-point (one world state, all cameras)
    radiance: dict[float, dict[str, np.ndarray]] = {}
    scene = None
    for T in all_T:
        set_path(doc, f"target.{target}.setpoint_degC", T)
        scene = build(doc, base)
        _, radiance[T] = render(scene, timer)
    adc_bits = p.get("noise_free_adc_bits")
    cams = _cameras(scene, noise, int(adc_bits) if adc_bits is not None else None)
    hottest = max(all_T) + 273.15
    # the cavity sits at the rendered temperatures; the lab has the controller's set-points and the maker's ε_eff
    cavity = next(t for t in scene.world.targets if t.name == target)
    lab_K = dict(zip(cal_T, knowledge.calibrator_setpoints_K(np.array(cal_T) + 273.15, calibrator=target)))
    knowledge.calibrator_emissivity_stated(cavity.emissivity, calibrator=target)

    # the lab sets one exposure per camera (the hottest set-point at `level` of the ADC range) and records
    # a dark frame at it, then the blackbody at each set-point
    results: dict[str, dict[str, Any]] = {}
    metrics, curves, notes = {}, {}, []
    for pipe in p["pipelines"]:
        cam = cams[pipe["camera"]]
        t_int = integration_time_for_level(cam, radiance_of_blackbody(cam, hottest), level)
        key = pipe["camera"]
        if key not in results:
            zero = np.zeros_like(next(iter(radiance.values()))[cam.name])
            dark_dn = expose(cam, zero, timer, integration_time=t_int, seed=9_000_000, frames=frames)
            dark_frame = lab_frame(cam, dark_dn, t_int)
            lab = {}
            for i, T in enumerate(all_T):
                dn = expose(cam, radiance[T][cam.name], timer, integration_time=t_int, seed=i, frames=frames)
                lab[T] = lab_frame(cam, dn, t_int, dark={k: v for k, v in dark_frame.signals.items()})
            roi = disc_roi(lab[max(all_T)].net(cam.bands.names[0]))
            results[key] = {"lab": lab, "roi": roi, "t": t_int, "dark": dark_frame}
            adc = f", {cam.sensor.bit_depth}-bit ADC" if not noise else ""
            notes.append(
                f"{key}: exposure {t_int * 1e3:.4g} ms (hottest set-point at {100 * level:.0f} % of the ADC "
                f"range), ROI {int(roi.sum())} px of the cavity image, {'with' if noise else 'no'} noise{adc}"
            )
        r = results[key]
        with timer("recon"):
            series = BlackbodySeries(
                temperature=np.array([lab_K[T] for T in cal_T]),
                integration_time=r["t"],
                signals={
                    n: np.array([np.mean(r["lab"][T].signals[n][r["roi"]]) for T in cal_T]) for n in cam.bands.names
                },
                dark={n: np.array([np.mean(r["dark"].signals[n][r["roi"]]) for _ in cal_T]) for n in cam.bands.names},
            )
            nominal = knowledge.nominal_camera(cam)
            channels = tuple(pipe.get("channels", cam.bands.names if len(cam.bands) == 1 else ("R", "G")))
            models = calibrate_camera(pipe["calibration"], series, nominal, channels=channels)
            est, tru, per_T = [], [], []
            for T in test_T:
                res = run_method(
                    pipe["method"],
                    MethodInputs(frame=r["lab"][T], camera=nominal, calibration=models),
                    **pipe.get("options", {}),
                )
                vals = res.temperature[r["roi"]]
                est.append(vals)
                tru.append(np.full(vals.shape, T + 273.15))
                per_T.append(100 * (np.nanmean(vals) / (T + 273.15) - 1))
        with timer("scoring"):
            metrics[pipe["group"]] = temperature_metrics(np.concatenate(est), np.concatenate(tru))
        curves[pipe["group"]] = per_T
    figures = {
        "errors": {
            "kind": "curves",
            "title": "Recovered cavity temperature vs set-point (ROI mean)",
            "x": test_T,
            "xlabel": "set-point [°C]",
            "ylabel": "error [%]",
            "series": [{"label": g, "y": y} for g, y in curves.items()],
        }
    }
    table = [{"set-point [°C]": T, **{g: curves[g][i] for g in curves}} for i, T in enumerate(test_T)]
    return CaseResult(
        metrics=metrics,
        figures=figures,
        tables={"error per set-point [%] (ROI mean)": table},
        notes=notes,
        timings=timer.seconds,
        knowledge=knowledge.record(),
    )


def run_calibration_models(case: Case, workdir: Path) -> CaseResult:
    """See the module docstring.  Params: ``camera`` (an NIR camera table with a sensor),
    ``setpoints_K``, ``level`` (Table 1), ``levels`` (Table 2), ``frames``, ``models``, ``spp``,
    ``distance`` and ``size`` of the flat blackbody [m], ``expect_best`` (model that must rank first
    in Table 1)."""
    from pyrosynth.sim.cameras.factory import camera_from_dict
    from pyrosynth.validation.lab import blackbody_series, calibrator_radiance_temperature, centre_roi, dark_levels
    from pyrosynth.validation.sessions.recipes import (
        blackbody_session,
        dark_session,
        flat_blackbody_scene,
        record_session,
    )

    p = case.params
    timer = StageTimer(int(p.get("seed", 0)))
    knowledge = case_knowledge(case)
    cam = camera_from_dict(p["camera"], "case camera")
    eps_cal = float(p.get("calibrator_emissivity", 0.97))
    scene = flat_blackbody_scene(
        (cam,),
        distance=float(p.get("distance", 0.37)),
        size=float(p.get("size", 1.0)),
        spp=int(p.get("spp", 1)),
        seed=int(p.get("seed", 0)),
        emissivity=eps_cal,
    )
    setpoints = tuple(float(t) for t in p["setpoints_K"])
    frames = int(p.get("frames", 4))
    models = tuple(p.get("models", ("polynomial", "power", "ew2", "ew3")))
    tables = {
        "table1": (float(p.get("level", 0.75)),),
        "table2": tuple(float(v) for v in p.get("levels", (0.25, 0.35, 0.45, 0.55, 0.65, 0.75))),
    }
    sessions = {
        name: blackbody_session(scene, setpoints, levels=lv, frames=frames, name=name) for name, lv in tables.items()
    }
    times = sorted({s.integration_time for sess in sessions.values() for s in sess.shots})
    darks_session = dark_session(scene, tuple(times), frames=frames)
    with timer("render"):  # rendering and exposure of the recorded sessions (one call each)
        folders = {}
        for name, sess in (*sessions.items(), ("darks", darks_session)):
            record_session(sess, workdir / name)
            folders[name] = workdir / name
    nominal = knowledge.nominal_camera(cam)
    channel = nominal[cam.bands.names[0]]
    roi = centre_roi((cam.resolution[1], cam.resolution[0]), 0.5)
    result = CaseResult(timings=timer.seconds)
    # the session records the rendered temperatures; the lab has its controller's set-points and the maker's ε
    lab_K = dict(zip(setpoints, knowledge.calibrator_setpoints_K(np.array(setpoints), calibrator="flat blackbody")))
    eps_stated = knowledge.calibrator_emissivity_stated(eps_cal, calibrator="flat blackbody", kind="plate")
    with timer("recon"):
        darks = dark_levels(folders["darks"], cam.name, roi)
        comparisons = {}
        for name in tables:
            series = blackbody_series(folders[name], cam.name, roi=roi, darks=darks)
            typed = np.array([lab_K[float(t)] for t in series.temperature])
            series = replace(series, temperature=calibrator_radiance_temperature(typed, eps_stated, channel))
            comparisons[name] = (
                series,
                compare_calibration_models(series, channel, models=models, title=f"{name}: levels {tables[name]}"),
            )
    with timer("scoring"):
        from pyrosynth.recon.registry import fit_calibration

        for name, (series, comp) in comparisons.items():
            label = "Table 1 (one pixel level)" if name == "table1" else "Table 2 (series of pixel levels)"
            result.tables[f"{label}: |T_fit − T_BB| [K]"] = [
                {
                    "model": r.model,
                    "min": r.min,
                    "max": r.max,
                    "mean": r.mean,
                    "std dev": r.std,
                    "n": r.n,
                    "failed": r.n_failed,
                }
                for r in comp.rows
            ]
            for m in models:
                model = fit_calibration(m, series, channel)
                net = series.net(channel.name)
                est = model.temperature(net, series.integration_time)
                result.metrics[f"{name} {m}"] = temperature_metrics(est, series.temperature)
            ranking = comp.ranking()
            result.notes.append(f"{label}: ranking by mean error {' < '.join(ranking)}")
        best = p.get("expect_best", "ew3")
        rank1 = comparisons["table1"][1].ranking()[0]
        result.extra_checks.append(
            {"threshold": f"{best} ranks first in Table 1", "group": "table1", "value": rank1, "passed": rank1 == best}
        )
    result.knowledge = knowledge.record()
    result.notes.append(
        f"set-points {setpoints[0]:.0f}–{setpoints[-1]:.0f} K ({len(setpoints)}), {frames} frames "
        f"averaged per shot, ROI {roi[0].stop - roi[0].start}×{roi[1].stop - roi[1].start} px, "
        f"exposures {times[0] * 1e3:.3g}–{times[-1] * 1e3:.3g} ms"
    )
    return result
