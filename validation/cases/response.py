"""Camera-response case: the light-field paper's Table 1 and what a non-linear camera does to the ratio temperature.

``lightfield_table1``
    The light-field paper's blackbody calibration (its section 3: a cavity 370 mm away, in the
    dark, 800–1000 °C every 50 °C, one exposure of 0.3 ms) seen by a camera with the sensor
    preset ``raytrix_r8_lightfield`` (white balance, power law with a soft shoulder, black-level
    pedestal, 8-bit output; band set ``rgb_raytrix_nir``).  The case renders the cavity, exposes
    it with noise (several frames), demosaics, takes the mean grey value of the cavity's image in
    each channel as the paper does ("the average grayscale value", section 3) and sets it beside
    Table 1 (metric groups ``Table 1 R/G/B``: ``max_rel_pct`` and ``bias_pct`` of the simulated
    grey values against the paper's).

    Then the ratio temperature (R/G) at the calibration set-points and between them, four ways:
    the paper's cubic grey-level calibration (eq. 18) with eq. 19 (``cubic_greylevel`` +
    ``ratio_Wien``) and a calibration that assumes a linear camera (``band_response``, whose
    spectral radiance at the effective wavelengths eq. 19 takes the same way; ``ratio_band`` cannot
    serve: without an IR-cut filter the R/G band ratio is not monotone over its 400–6000 K
    table), each on this camera and on its linear twin (the same sensor with a linear
    12-bit read-out: no white balance, no power law or shoulder, same black level).  Truth: the
    set-point.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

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
    render,
    set_path,
    with_cameras,
)
from pyrosynth.validation.knowledge import case_knowledge
from pyrosynth.validation.metrics import TEMPERATURE_METRIC_UNITS, temperature_metrics

__all__ = ["run_lightfield_table1", "metric_groups", "TABLE1_DEGC", "TABLE1"]

#: Table 1 of the light-field paper (seed file, "Grayscale values of the central cavity image of blackbody at
#: different temperatures"): set-points [°C] and grey values R, G, B in [0, 1] [-].
TABLE1_DEGC = (800.0, 850.0, 900.0, 950.0, 1000.0)
TABLE1 = (
    (0.137, 0.118, 0.145),
    (0.235, 0.201, 0.243),
    (0.404, 0.326, 0.396),
    (0.796, 0.675, 0.801),
    (0.992, 0.902, 0.977),
)

#: The linear twin: the same sensor read out linearly at 12 bit (what a calibration assuming linearity expects).
_LINEAR = dict(response="linear", channel_gains=(), output_bit_depth=0)

_PIPELINES = (
    ("cubic_greylevel", "ratio_Wien", "ratio_Wien (cubic eq. 18 + eq. 19)"),
    ("band_response", "ratio_Wien", "ratio_Wien (linear band response)"),
)
#: The camera's two read-outs (group-name prefix → sensor overrides): as it is, and its linear twin.
_READOUTS = {"": {}, "linear twin: ": _LINEAR}
#: What a ``Table 1 <band>`` group holds: the simulated grey values against the paper's.
_TABLE1_METRICS = frozenset({"n", "max_rel_pct", "bias_pct"})


def metric_groups(p: dict[str, Any]) -> dict[str, frozenset[str] | None]:
    """The groups a case with params ``p`` reports (``Table 1 <band>`` for each band of its camera, then each
    pipeline on each read-out), with their metrics; the camera is built, nothing rendered."""
    from pyrosynth.sim.cameras.factory import camera_from_dict

    base = load_doc(p.get("scene", "preset:blackbody_calibration"))[1]
    names = camera_from_dict(p["camera"], "camera", base).bands.names
    out: dict[str, frozenset[str] | None] = {f"Table 1 {n}": _TABLE1_METRICS for n in names}
    temperature = frozenset(TEMPERATURE_METRIC_UNITS)
    out.update({label + group: temperature for label in _READOUTS for *_, group in _PIPELINES})
    return out


def run_lightfield_table1(case: Case, workdir: Path) -> CaseResult:
    """See the module docstring.  Params: ``camera`` (a camera table whose sensor is the preset or a variant),
    ``scene``, ``render``, ``test_degC`` (set-points for the ratio temperature besides Table 1's), ``frames``."""
    p = case.params
    timer = StageTimer(int(p.get("seed", 0)))
    knowledge = case_knowledge(case)
    doc, base = load_doc(p.get("scene", "preset:blackbody_calibration"))
    doc = with_cameras(doc, [p["camera"]], p.get("render"))
    target = "cavity"
    cal_T = list(TABLE1_DEGC)
    test_T = sorted(set(cal_T) | {float(t) for t in p.get("test_degC", ())})
    frames = int(p.get("frames", 4))

    radiance: dict[float, np.ndarray] = {}
    scene = None
    for T in test_T:
        set_path(doc, f"target.{target}.setpoint_degC", T)
        scene = build(doc, base)
        _, images = render(scene, timer)
        radiance[T] = images[scene.cameras[0].name]
    cam = scene.cameras[0]
    if cam.sensor is None:
        raise ValueError(f"camera {cam.name!r} needs a sensor model for this case")
    t_int = cam.sensor.integration_time
    cavity = next(t for t in scene.world.targets if t.name == target)
    lab_K = dict(zip(test_T, knowledge.calibrator_setpoints_K(np.array(test_T) + 273.15, calibrator=target)))
    knowledge.calibrator_emissivity_stated(cavity.emissivity, calibrator=target)
    nominal = knowledge.nominal_camera(cam)
    names = cam.bands.names

    from dataclasses import replace

    cameras = {
        label: replace(cam, sensor=cam.sensor.with_overrides(**o)) if o else cam for label, o in _READOUTS.items()
    }
    result = CaseResult(knowledge={}, timings=timer.seconds)
    roi = None
    for label, c in cameras.items():
        zero = np.zeros_like(radiance[cal_T[0]])
        dark = lab_frame(c, expose(c, zero, timer, seed=9_000_000, frames=frames), t_int)
        lab = {
            T: lab_frame(c, expose(c, radiance[T], timer, seed=i, frames=frames), t_int, dark=dict(dark.signals))
            for i, T in enumerate(test_T)
        }
        if roi is None:  # the cavity's image, marked once on the hottest frame of the camera itself
            roi = disc_roi(lab[max(cal_T)].signals[names[0]] - dark.signals[names[0]])
        mean = {T: {n: float(np.mean(lab[T].signals[n][roi])) for n in names} for T in test_T}
        if not label:
            _table1(result, mean, c.sensor.output_max, names)
        with timer("recon"):
            series = BlackbodySeries(
                temperature=np.array([lab_K[T] for T in cal_T]),
                integration_time=t_int,
                signals={n: np.array([mean[T][n] for T in cal_T]) for n in names},
                dark={n: np.full(len(cal_T), float(np.mean(dark.signals[n][roi]))) for n in names},
            )
            for model, method, group in _PIPELINES:
                options = {"full_scale_dn": float(c.sensor.output_max)} if model == "cubic_greylevel" else {}
                models = calibrate_camera(model, series, nominal, channels=("R", "G"), **options)
                est, tru, per_T = [], [], []
                for T in test_T:
                    res = run_method(method, MethodInputs(frame=lab[T], camera=nominal, calibration=models))
                    vals = res.temperature[roi]
                    est.append(vals)
                    tru.append(np.full(vals.shape, T + 273.15))
                    ok = np.isfinite(vals)  # none where a wrong camera saturates or reads nothing
                    per_T.append(100 * (float(np.mean(vals[ok])) / (T + 273.15) - 1) if ok.any() else float("nan"))
                with timer("scoring"):
                    result.metrics[label + group] = temperature_metrics(np.concatenate(est), np.concatenate(tru))
                result.figures.setdefault(
                    "errors",
                    {
                        "kind": "curves",
                        "title": "Ratio temperature vs set-point (ROI mean), non-linear camera and its linear twin",
                        "x": test_T,
                        "xlabel": "set-point [°C]",
                        "ylabel": "error [%]",
                        "series": [],
                    },
                )
                result.figures["errors"]["series"].append({"label": label + group, "y": per_T})
                table = result.tables.setdefault(
                    "ratio temperature error per set-point [%] (ROI mean)", [{"set-point [°C]": T} for T in test_T]
                )
                for row, e in zip(table, per_T):
                    row[label + group] = e
    s = cam.sensor
    result.notes.append(
        f"{cam.name}: {cam.resolution[0]}x{cam.resolution[1]} px pinhole view of the cavity 370 mm away with the sensor "
        f"{s.name!r} ({s.pixel_pitch * 1e6:.3g} um pixels, f/{s.f_number:g}, {t_int * 1e3:.3g} ms, {s.response} "
        f"gamma {s.gamma:g}, soft clip from {s.clip_knee:g} of full scale, white balance {list(s.channel_gains)}, "
        f"black level {s.offset:g} DN of {s.adc_max}, {s.output_bit_depth or s.bit_depth}-bit output), bands "
        f"{cam.bands.name!r}; ROI {int(roi.sum())} px, {frames} frames per set-point, with noise"
    )
    result.notes.append(
        "linear twin: the same sensor read out linearly at 12 bit (no white balance, power law or "
        "shoulder; same black level): what a calibration assuming a linear camera expects"
    )
    result.knowledge = knowledge.record()
    return result


def _table1(result: CaseResult, mean: dict[float, dict[str, float]], full_scale: float, names: tuple[str, ...]) -> None:
    """Table 1 beside the simulated grey values (raw means / full scale, black level included, as the paper's)."""
    rows, err = [], {n: [] for n in names}
    for T, paper in zip(TABLE1_DEGC, TABLE1):
        row: dict[str, Any] = {"set-point [°C]": T}
        for n, g_paper in zip(names, paper):
            g = mean[T][n] / full_scale
            e = 100 * (g / g_paper - 1)
            err[n].append(e)
            row.update({f"{n} paper": g_paper, f"{n} simulated": g, f"{n} error [%]": e})
        rows.append(row)
    result.tables["Table 1: grey values of the cavity, paper vs simulated"] = rows
    for n in names:
        e = np.array(err[n])
        result.metrics[f"Table 1 {n}"] = {
            "n": len(e),
            "max_rel_pct": float(np.max(np.abs(e))),
            "bias_pct": float(np.mean(e)),
        }
