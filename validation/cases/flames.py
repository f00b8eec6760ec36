"""Flame cases: two-colour ratio thermometry of sooty flames (light-field paper §2.2–§4).

``candle_ratio``
    The light-field paper's candle, 300 mm from an RGB camera, calibrated on the cavity
    blackbody at 800–1000 °C with the same exposure (the paper: 0.3 ms for both).  Each
    pipeline (calibration model + ratio method, grey or with a known soot exponent) gives a
    ratio temperature per pixel.  Truth per pixel: the emission-weighted line-of-sight
    temperature of the pixel's principal ray, averaged over the R and G bands
    (:mod:`pyrosynth.sim.truth.volume`); scored where the flame's G-band emission exceeds
    ``min_emission_fraction`` of its maximum.  Probe points (thermocouple positions) are
    reported with the local gas temperature next to the ratio temperature of the pixel
    whose ray passes closest.

``soot_ratio_bias``
    A uniform soot slab with dispersion exponent α: a grey-body ratio pyrometer reads high.
    Each pipeline is scored against what an exact band-ratio method with its assumption (ε ∝ λ^−α,
    α = 0 grey, or the lab's α) reads on the slab's exact R/G band ratio, ε_λ = 1 − exp(−κ_λ ℓ)
    (:func:`ratio_reading_K`: scipy root finding on the band integrals), and in ``<group> vs gas
    temperature`` against the gas temperature.  Even the slab's own α reads low where the slab is not
    optically thin (self-absorption makes ε flatter than λ^−α: −0.12 % at the default's optical depth
    0.03, −1.1 % at 0.3); that is physics, reported as a finding, not folded into a bound.  The sign
    check (:func:`grey_bias_check`) asks the grey assumption's predicted bias to exceed the run's
    numerical floor (:func:`~pyrosynth.validation.cases.blackbody.reading_floor_K`: ADC rounding and
    noise of the cavity series and the slab's frame through the calibration and the method), or, for
    grey soot (α = 0), to stay within it.  The report adds the Wien closed form at 610/530 nm.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import brentq

from pyrosynth.recon.lab_data import BlackbodySeries
from pyrosynth.recon.methods import MethodInputs
from pyrosynth.recon.registry import calibrate_camera, run_method
from pyrosynth.sim.physics.spectral import SpectralQuadrature
from pyrosynth.validation.calibration_params import SetpointList
from pyrosynth.validation.case import Case, CaseResult
from pyrosynth.validation.case_params import check_cavity_exposure
from pyrosynth.validation.cases.blackbody import reading_floor_K, roi_mean_bound_dn, shifted_frame
from pyrosynth.validation.cases.harness import (
    StageTimer,
    auto_exposure,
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
from pyrosynth.validation.knowledge import LabKnowledge, case_knowledge
from pyrosynth.validation.metrics import temperature_metrics
from pyrosynth.validation.sessions.recipes import integration_time_for_level

__all__ = [
    "run_candle_ratio",
    "run_soot_ratio_bias",
    "CAVITY_SETPOINTS_DEGC",
    "CavityCalibration",
    "calibrate_on_cavity",
    "cavity_fit_options",
    "cavity_fits",
    "setpoint_lists_cavity",
]

#: The cavity's calibration set-points [°C] when a case gives no ``setpoints_degC``.
CAVITY_SETPOINTS_DEGC = (800.0, 850.0, 900.0, 950.0, 1000.0)


def _cavity_images(cam: Any, p: dict[str, Any], timer: StageTimer) -> dict[float, np.ndarray]:
    """Band radiance of the cavity blackbody at each calibration set-point [°C] seen by ``cam``."""
    doc, base = load_doc(p.get("calibration_scene", "preset:blackbody_calibration"))
    doc = with_cameras(doc, [dict(p["camera"])], p.get("render"))
    images = {}
    for T in [float(t) for t in p.get("setpoints_degC", CAVITY_SETPOINTS_DEGC)]:
        set_path(doc, "target.cavity.setpoint_degC", T)
        scene = build(doc, base)
        _, rad = render(scene, timer)
        images[T] = rad[scene.cameras[0].name]
    return images


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class CavityCalibration:
    """What :func:`calibrate_on_cavity` returns: the fitted models per calibration name, the nominal camera, the
    series' integration time [s], the series, the bound on each set-point's ROI-mean signal per channel [DN]
    (:func:`~pyrosynth.validation.cases.blackbody.roi_mean_bound_dn`) and the options every fit was given."""

    models: dict[str, Any]
    nominal: Any
    integration_time: float
    series: BlackbodySeries
    bound_dn: dict[str, np.ndarray]
    options: dict[str, Any]


def cavity_fit_options(p: dict[str, Any], options: dict[str, Any] | None = None) -> dict[str, Any]:
    """The options of every model's fit on the cavity series of a case with params ``p``: ``options`` plus, with
    ``calibration_exposure = "auto"``, no fitted offset (darks are taken at the series' own exposure)."""
    out = dict(options or {})
    if p.get("calibration_exposure", "measurement") == "auto":
        out["fit_offset"] = False
    return out


def cavity_fits(p: dict[str, Any], options: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """{calibration model: fit options} of the cavity calibration of a case with params ``p``: each pipeline's
    model, each with ``options`` (as :func:`cavity_fit_options` gives them)."""
    return {pipe["calibration"]: dict(options) for pipe in p["pipelines"]}


def setpoint_lists_cavity(p: dict[str, Any], options: dict[str, Any] | None = None) -> list[SetpointList]:
    """The cavity set-points a flame or grey-plates case calibrates on (``setpoints_degC``, one image per distinct
    value) with :func:`cavity_fits` and :func:`cavity_fit_options`, for the load check
    (:mod:`pyrosynth.validation.calibration_params`)."""
    if "setpoints_degC" not in p:
        return []
    values = sorted(set(p["setpoints_degC"]))
    fits = cavity_fits(p, cavity_fit_options(p, options))
    return [SetpointList("setpoints_degC", "degC", 273.15, values, SetpointList.fits(fits))]


def calibrate_on_cavity(
    cam: Any,
    p: dict[str, Any],
    timer: StageTimer,
    t_int: float,
    images: dict[float, np.ndarray] | None = None,
    *,
    knowledge: LabKnowledge,
    options: dict[str, Any] | None = None,
) -> CavityCalibration:
    """Calibrate ``cam`` on the cavity blackbody series (:class:`CavityCalibration`): each pipeline's model, fitted
    with ``options`` (:func:`cavity_fit_options`, :func:`cavity_fits`), the nominal camera the lab's data sheet gives (from ``knowledge``, which
    also gives the controller's set-points and the maker's ε_eff), the series and its integration time [s].

    The series is exposed at the measurement's ``t_int`` (``calibration_exposure = "measurement"``, the default:
    the light-field paper's 0.3 ms for both), or (``"auto"``) at the lab's own auto-exposure on the hottest
    set-point (two previews), ``calibration_level`` (default 0.8) of the ADC range: for a flame much brighter than
    the cavity, whose set-points would give only a few DN at the flame's exposure.  A series at its own exposure
    calibrates the linear ``band_response`` model only (net DN = k t L_b, carried to ``t_int`` by t; darks at each
    exposure are subtracted, so no offset is fitted); the other models map grey levels at one exposure and are
    refused (:func:`~pyrosynth.validation.case_params.check_cavity_exposure`, at the parameter check and here)."""
    images = images if images is not None else _cavity_images(cam, p, timer)
    setpoints = sorted(images)
    frames = int(p.get("calibration_frames", 4))
    check_cavity_exposure(p, "cavity calibration")
    options = cavity_fit_options(p, options)
    fits = cavity_fits(p, options)  # every pipeline's model, each with those options
    if p.get("calibration_exposure", "measurement") == "auto":
        level = float(p.get("calibration_level", 0.8))
        t_int = auto_exposure(cam, images[setpoints[-1]], timer, level)  # a preview at the camera's set time,
        t_int = auto_exposure(cam, images[setpoints[-1]], timer, level, preview_time=t_int)  # then at that estimate
    zero = np.zeros_like(images[setpoints[0]])
    dark = lab_frame(cam, expose(cam, zero, timer, integration_time=t_int, seed=77, frames=frames), t_int)
    sig: dict[str, list[float]] = {}
    bound: dict[str, list[float]] = {}
    # a dark common to every set-point moves them alike: the fitted offset takes it up, else it counts
    fit_offset = bool(options.get("fit_offset", True))
    roi = None
    for i, T in enumerate(setpoints):
        fr = lab_frame(cam, expose(cam, images[T], timer, integration_time=t_int, seed=300 + i, frames=frames), t_int)
        if roi is None:
            roi = disc_roi(fr.signals[cam.bands.names[0]] - dark.signals[cam.bands.names[0]])
        for n in cam.bands.names:
            sig.setdefault(n, []).append(float(fr.signals[n][roi].mean()))
            dark_bound = 0.0 if fit_offset else roi_mean_bound_dn(dark.signals[n][roi], cam.sensor)
            bound.setdefault(n, []).append(roi_mean_bound_dn(fr.signals[n][roi], cam.sensor) + dark_bound)
    doc, base = load_doc(p.get("calibration_scene", "preset:blackbody_calibration"))
    cavity = build(with_cameras(doc, [dict(p["camera"])], p.get("render")), base).world.targets[0]
    knowledge.calibrator_emissivity_stated(cavity.emissivity, calibrator="cavity")
    typed = knowledge.calibrator_setpoints_K(np.array(setpoints) + 273.15, calibrator="cavity")
    series = BlackbodySeries(
        temperature=typed,
        integration_time=t_int,
        signals={n: np.array(v) for n, v in sig.items()},
        dark={n: np.full(len(setpoints), float(dark.signals[n][roi].mean())) for n in sig},
    )
    nominal = knowledge.nominal_camera(cam)
    with timer("recon"):
        models = {name: calibrate_camera(name, series, nominal, channels=("R", "G"), **o) for name, o in fits.items()}
    return CavityCalibration(
        models=models,
        nominal=nominal,
        integration_time=t_int,
        series=series,
        bound_dn={n: np.array(v) for n, v in bound.items()},
        options=options,
    )


def _flame_alpha(scene: Any) -> float:
    """The soot dispersion exponent α of the scene's (first) soot volume [-]; 0 without one (grey)."""
    for v in scene.world.volumes:
        if getattr(v, "absorption_model", None) == "soot":
            return float(v.soot.alpha)
    return 0.0


def _options(pipe: dict[str, Any], knowledge: LabKnowledge, true_alpha: float, flame: str) -> dict[str, Any]:
    """A pipeline's method options; ``soot_alpha = "assumed"`` puts in the α the lab assumes for soot."""
    options = dict(pipe.get("options", {}))
    if options.get("alpha") == "assumed":
        options["alpha"] = knowledge.soot_alpha_assumed(true_alpha, flame=flame)
    return options


def _closest_pixels(
    mscene: Any, sensor_index: int, resolution: tuple[int, int], points: np.ndarray
) -> list[tuple[int, int]]:
    """(row, col) of the pixel whose centre ray passes closest to each world point."""
    from pyrosynth.sim.truth.surface import pixel_centre_rays

    sensor = mscene.sensors()[sensor_index]
    _, o, d = pixel_centre_rays(sensor, resolution)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    out = []
    for q in np.atleast_2d(points):
        v = q[None, :] - o
        t = np.sum(v * d, axis=1)
        dist = np.linalg.norm(v - t[:, None] * d, axis=1)
        i = int(np.argmin(dist))
        out.append((i // resolution[0], i % resolution[0]))
    return out


def _upright_turns(mscene: Any, cam: Any, scene: Any) -> int:
    """Quarter turns (counter-clockwise) that show the flame upright: the image direction of world +z through the
    flame's axis, from the pixels whose rays pass closest to two points on it."""
    from pyrosynth.scenes.fields import GridField

    field = next((v for v in scene.world.volumes if isinstance(v, GridField)), None)
    if field is None:
        return 0
    lo, hi = np.asarray(field.bounds_min, float), np.asarray(field.bounds_max, float)
    c = (lo + hi) / 2
    pts = np.array([[c[0], c[1], lo[2] + 0.3 * (hi[2] - lo[2])], [c[0], c[1], lo[2] + 0.7 * (hi[2] - lo[2])]])
    (r0, c0), (r1, c1) = _closest_pixels(mscene, 0, cam.resolution, pts)
    du, dv = c1 - c0, r1 - r0  # columns to the right, rows down
    if abs(du) > abs(dv):
        return 1 if du > 0 else -1  # right → up: one turn counter-clockwise; left → up: one clockwise
    return 2 if dv > 0 else 0


def run_candle_ratio(case: Case, workdir: Path) -> CaseResult:
    """See the module docstring.  Params: ``scene``, ``camera`` (RGB table with a sensor), ``setpoints_degC``,
    ``pipelines`` (``{calibration, method, options?, group}``), ``readouts`` (``{label, bayer,
    informational?}``: the same radiance read out through variants of the sensor), ``frames``, ``level``,
    ``min_emission_fraction``, ``probes`` ([x, y, z] in m), ``render``."""
    from pyrosynth.sim.truth.volume import render_los_temperature

    p = case.params
    timer = StageTimer(int(p.get("seed", 0)))
    knowledge = case_knowledge(case)
    doc, base = load_doc(p.get("scene", "preset:candle_lightfield"))
    doc = with_cameras(doc, [p["camera"]], p.get("render"))
    scene = build(doc, base)
    cam = scene.cameras[0]
    frames = int(p.get("frames", 1))
    mscene, rad = render(scene, timer)
    image = rad[cam.name]
    flame_alpha = _flame_alpha(scene)
    # the lab sets one exposure for the flame and the calibration (the paper: 0.3 ms for both): the flame's
    # brightest pixel at `level` of the ADC range, unless the hottest set-point would then saturate
    level = float(p.get("level", 0.8))
    t_flame = integration_time_for_level(cam, float(np.percentile(image[..., 0], 99.9)), level)
    t_bb = integration_time_for_level(
        cam, radiance_of_blackbody(cam, max(p.get("setpoints_degC", [1000.0])) + 273.15), 0.95
    )
    t_int = min(t_flame, t_bb)
    cavity = _cavity_images(cam, p, timer)
    with timer("scoring"):
        quad = SpectralQuadrature.for_scene(cam.bands, *mscene.integrator().temperature_range(mscene))
        los_T, los_L = render_los_temperature(mscene, quad, 0)
        names = list(cam.bands.names)
        truth = 0.5 * (los_T[..., names.index("R")] + los_T[..., names.index("G")])
        g_emission = los_L[..., names.index("G")]
        scored = np.isfinite(truth) & (g_emission > float(p.get("min_emission_fraction", 0.05)) * np.nanmax(g_emission))
    result = CaseResult(timings=timer.seconds)
    estimates = {}
    # each read-out of the same radiance: e.g. the sensor's Bayer mosaic + bilinear demosaicing, and full-colour pixels
    readouts = p.get("readouts", [{"label": "", "bayer": cam.sensor.bayer}])
    for ro in readouts:
        cam_ro = replace(cam, sensor=cam.sensor.with_overrides(bayer=ro.get("bayer", cam.sensor.bayer)))
        cal = calibrate_on_cavity(cam_ro, p, timer, t_int, cavity, knowledge=knowledge)
        models, nominal = cal.models, cal.nominal
        zero = np.zeros_like(image)
        dark = lab_frame(
            cam_ro, expose(cam_ro, zero, timer, integration_time=t_int, seed=5, frames=max(frames, 4)), t_int
        )
        frame = lab_frame(
            cam_ro,
            expose(cam_ro, image, timer, integration_time=t_int, seed=6, frames=frames),
            t_int,
            dark=dict(dark.signals),
        )
        for pipe in p["pipelines"]:
            group = f"{pipe['group']}{' [' + ro['label'] + ']' if ro.get('label') else ''}"
            with timer("recon"):
                res = run_method(
                    pipe["method"],
                    MethodInputs(frame=frame, camera=nominal, calibration=models[pipe["calibration"]]),
                    **_options(pipe, knowledge, flame_alpha, "candle"),
                )
            with timer("scoring"):
                est = np.where(scored, res.temperature, np.nan)
                result.metrics[group] = temperature_metrics(est[scored], truth[scored])
                estimates[group] = res.temperature
            if ro.get("informational"):
                m = result.metrics[group]
                result.extra_checks.append(
                    {
                        "threshold": f"{group}: median per-pixel error [%] (finding)",
                        "group": group,
                        "value": m["p50_rel_pct"],
                        "passed": None,
                        "informational": True,
                    }
                )
    first = next(iter(estimates))
    turn = _upright_turns(mscene, cam, scene)
    result.figures["maps"] = {
        "kind": "maps",
        "title": f"candle: ratio temperature ({first}) vs emission-weighted truth",
        "truth": np.where(scored, truth, np.nan),
        "rot90": turn,
        "estimate": np.where(scored, estimates[first], np.nan),
        "unit": "K",
    }
    preview = image[..., :3] / max(float(np.percentile(image[..., 0], 99.5)), 1e-30)
    result.figures["preview"] = {
        "kind": "image",
        "title": "candle, band radiance R/G/B (normalised)",
        "rot90": turn,
        "image": np.clip(preview, 0, 1) ** (1 / 2.2),
    }
    probes = np.array(p.get("probes", []), float).reshape(-1, 3)
    if probes.size:
        from pyrosynth.scenes.fields import GridField

        field = next(v for v in scene.world.volumes if isinstance(v, GridField))
        local_T, _ = field.sample(probes)
        rows = []
        for k, (q, (r, c)) in enumerate(zip(probes, _closest_pixels(mscene, 0, cam.resolution, probes))):
            row = {
                "probe": k + 1,
                "x [mm]": 1e3 * q[0],
                "y [mm]": 1e3 * q[1],
                "z [mm]": 1e3 * q[2],
                "local T [K]": float(local_T[k]),
                "emission-weighted LOS T [K]": float(truth[r, c]),
            }
            row.update({f"{g} [K]": float(v[r, c]) for g, v in estimates.items()})
            rows.append(row)
        result.tables["probe points (thermocouple positions)"] = rows
    result.knowledge = knowledge.record()
    result.notes.append(
        f"camera {cam.name}: {cam.resolution[0]}×{cam.resolution[1]} px, exposure {t_int * 1e3:.4g} ms "
        f"for flame and calibration, {frames} frame(s); {int(scored.sum())} pixels scored (G-band "
        f"emission above {100 * float(p.get('min_emission_fraction', 0.05)):.0f} % of its maximum); "
        "truth = emission-weighted line-of-sight temperature, mean of the R and G bands"
    )
    return result


def _band_ratio(bands: Any, T: float, eps: Any) -> float:
    """R/G band-radiance ratio [-] of an emitter at ``T`` [K] with spectral emissivity ``eps(λ [m])`` [-]."""
    R, G = bands["R"], bands["G"]
    return float(R.band_radiance(T, eps(R.wavelength)) / G.band_radiance(T, eps(G.wavelength)))


def ratio_reading_K(bands: Any, temperature: float, emissivity: Any, assumed_alpha: float) -> float:
    """What an exact R/G band-ratio method reads on an emitter when it takes ε ∝ λ^−α (α = ``assumed_alpha``).

    The root T' of ρ_α(T') = ρ(T), ρ(T) = ∫ ε B_λ(T) S_R dλ / ∫ ε B_λ(T) S_G dλ the emitter's band ratio and ρ_α
    the same with ε = λ^−α (scipy ``brentq`` on 300–20000 K, to 1e-9 K).  With the emitter's own law (a thin
    soot slab, ε ∝ κ_λ ∝ λ^−α) it is ``temperature``; an optically thick slab's ε = 1 − exp(−κ_λ ℓ) is flatter
    than λ^−α, so the same α reads low.

    Parameters
    ----------
    bands : BandSet            The camera's true bands (channels ``R`` and ``G``).
    temperature : float        The emitter's temperature T [K].
    emissivity : callable      ε(λ) [-] of wavelength λ [m] (arrays).
    assumed_alpha : float      The method's dispersion exponent α [-], 0 = grey.

    Returns
    -------
    float  The reading T' [K].
    """
    ratio = _band_ratio(bands, temperature, emissivity)
    lam_min = min(float(ch.wavelength[0]) for ch in bands.channels)  # (λ/λ_min)^-α <= 1: an emissivity
    return float(
        brentq(
            lambda Tg: _band_ratio(bands, Tg, lambda lam: (lam / lam_min) ** -assumed_alpha) - ratio,
            300.0,
            20000.0,
            xtol=1e-9,
        )
    )


def grey_bias_check(alpha: float, bias_K: float, floor_K: float) -> dict[str, Any]:
    """The sign check of ``soot_ratio_bias``: what a grey-body reading of soot of exponent ``alpha`` [-] must show.

    ``bias_K`` is the grey assumption's predicted reading minus the gas temperature [K] (exact band ratio,
    :func:`ratio_reading_K`), ``floor_K`` the run's numerical floor for that reading [K]
    (:func:`~pyrosynth.validation.cases.blackbody.reading_floor_K`).  Soot of α > 0 emits relatively more at the
    shorter band, so the grey reading is high: passed when the bias exceeds the floor, failed when it is below
    −floor (the physics is wrong), informational in between (a slab so thick that ε → 1 in both bands: no bias
    this run can resolve).  Grey soot (α = 0): the grey assumption is exact, passed when |bias| <= floor.  A NaN
    floor (the pipeline read no pixel: a slab below the calibration's signal threshold) fails: the run shows nothing.
    """
    # the floor rides along as a number, not in the text: the lab and oracle runs' checks pair up by their text
    value = {"group": "grey", "value": float(bias_K), "floor_K": float(floor_K)}
    if alpha == 0.0:
        return {
            **value,
            "threshold": "grey soot (α = 0): grey assumption unbiased (|bias| <= the run's numerical floor)",
            "passed": bool(abs(bias_K) <= floor_K),
        }
    out = {**value, "threshold": "grey assumption reads high (bias > the run's numerical floor)"}
    if not np.isfinite(floor_K):
        return {**out, "passed": False}
    if abs(bias_K) <= floor_K:
        return {**out, "passed": None, "informational": True}
    return {**out, "passed": bool(bias_K > floor_K)}


def run_soot_ratio_bias(case: Case, workdir: Path) -> CaseResult:
    """See the module docstring.  Params: ``temperature`` [K], ``alpha``, ``soot_volume_fraction``,
    ``thickness`` [m], ``camera`` (RGB table with a sensor), ``pipelines``, ``setpoints_degC``, ``render``."""
    p = case.params
    timer = StageTimer(int(p.get("seed", 0)))
    knowledge = case_knowledge(case)
    T, alpha, fv, ell = (
        float(p["temperature"]),
        float(p["alpha"]),
        float(p["soot_volume_fraction"]),
        float(p["thickness"]),
    )
    cam_table = dict(p["camera"])
    half = 0.05
    doc = {
        "name": "soot_slab",
        "render": {"spp": 1, "max_depth": 1, **p.get("render", {})},
        "camera": [cam_table],
        "volume": [
            {
                "name": "slab",
                "bounds_min": [-half, -ell / 2, -half],
                "bounds_max": [half, ell / 2, half],
                "temperature": T,
                "absorption": fv,
                "absorption_model": "soot",
                "soot": {"e_m": 0.26, "alpha": alpha},
            }
        ],
    }
    scene = build(doc, Path("."))
    cam = scene.cameras[0]
    _, rad = render(scene, timer)
    image = rad[cam.name]
    t_int = min(
        integration_time_for_level(cam, float(image[..., 0].max()), 0.8),
        integration_time_for_level(cam, radiance_of_blackbody(cam, 1273.15), 0.95),
    )
    cal = calibrate_on_cavity(cam, {**p, "camera": cam_table}, timer, t_int, knowledge=knowledge)
    models, nominal = cal.models, cal.nominal
    dark = lab_frame(cam, expose(cam, np.zeros_like(image), timer, integration_time=t_int, seed=2), t_int)
    frame = lab_frame(
        cam, expose(cam, image, timer, integration_time=t_int, seed=1, frames=1), t_int, dark=dict(dark.signals)
    )
    optics = next(v for v in scene.world.volumes if v.absorption_model == "soot").soot
    eps = lambda lam: -np.expm1(-optics.absorption_coefficient(lam, fv) * ell)  # noqa: E731
    # what a method assuming ε ∝ λ^-α reads on the slab's exact band ratio (the true bands, no noise, no ADC)
    predicted = ratio_reading_K(cam.bands, T, eps, 0.0)
    own_alpha = ratio_reading_K(cam.bands, T, eps, alpha)
    from pyrosynth.sim.physics.constants import C2

    l1, l2 = 610e-9, 530e-9
    wien = 1.0 / (1.0 / T - alpha * np.log(l1 / l2) * l1 * l2 / (C2 * (l1 - l2)))
    result = CaseResult(timings=timer.seconds)
    roi = np.zeros(frame.shape, bool)
    roi[frame.shape[0] // 4 : 3 * frame.shape[0] // 4, frame.shape[1] // 4 : 3 * frame.shape[1] // 4] = True
    # the darks of slab and series are the same exposure of a noise-free sensor: they cancel, else they count
    dark_common = p.get("calibration_exposure", "measurement") != "auto" and not cam.sensor.temporal_noise
    frame_bound = {
        c: roi_mean_bound_dn(frame.signals[c][roi], cam.sensor)
        + (0.0 if dark_common else roi_mean_bound_dn(dark.signals[c][roi], cam.sensor))
        for c in ("R", "G")
    }

    def floor_K(pipe: dict[str, Any], options: dict[str, Any]) -> float:
        """The run's numerical floor of ``pipe``'s ROI-mean reading [K] (ADC rounding and noise of the series
        and of the slab's frame, through the calibration and the method)."""

        def fit(s: Any) -> dict:
            return calibrate_camera(pipe["calibration"], s, nominal, channels=("R", "G"), **cal.options)

        def read(m: dict, shift: dict[str, float]) -> np.ndarray:
            inputs = MethodInputs(frame=shifted_frame(frame, shift), camera=nominal, calibration=m)
            return np.array([np.nanmean(run_method(pipe["method"], inputs, **options).temperature[roi])])

        bounds = {c: cal.bound_dn[c] for c in ("R", "G")}
        return float(reading_floor_K(cal.series, bounds, fit, read, frame_bound)[0])

    rows = []
    grey_floor = None
    for pipe in p["pipelines"]:
        options = _options(pipe, knowledge, alpha, "soot slab")
        with timer("recon"):
            res = run_method(
                pipe["method"],
                MethodInputs(frame=frame, camera=nominal, calibration=models[pipe["calibration"]]),
                **options,
            )
        vals = res.temperature[roi]
        # what the method must read: the slab's exact band ratio inverted with the α it assumes.  With the slab's
        # own α that is the gas temperature only where the slab is optically thin; `... vs gas temperature`
        # holds what the assumption and the slab's optical thickness cost together
        assumed = float(options.get("alpha", 0.0))
        expected = ratio_reading_K(cam.bands, T, eps, assumed)
        result.metrics[pipe["group"]] = temperature_metrics(vals, np.full(vals.shape, expected))
        result.metrics[f"{pipe['group']} vs gas temperature"] = temperature_metrics(vals, np.full(vals.shape, T))
        with timer("scoring"):
            floor = floor_K(pipe, options)
        if assumed == 0.0 and grey_floor is None:
            grey_floor = floor
        rows.append(
            {
                "pipeline": pipe["group"],
                "assumed α": assumed,
                "reading [K]": float(np.nanmean(vals)),
                "expected [K]": expected,
                "numerical floor [K]": floor,
                "true gas T [K]": T,
            }
        )
    if grey_floor is None:  # no grey pipeline: the floor of the first pipeline's method, taken grey
        first = p["pipelines"][0]
        with timer("scoring"):
            grey_floor = floor_K(first, {**dict(first.get("options", {})), "alpha": 0.0})
    result.tables["ratio readings of a thin soot slab"] = rows
    tau = {c: float(optics.absorption_coefficient(lam, fv) * ell) for c, lam in (("R", l1), ("G", l2))}
    result.notes.append(
        f"soot slab {T:.0f} K, f_v {fv:.3g}, ℓ {ell * 1e3:.1f} mm, α = {alpha}: optical depth at 650 nm "
        f"{optics.absorption_coefficient(650e-9, fv) * ell:.3g}; grey-body reading predicted "
        f"{predicted:.2f} K from the exact band ratio ({predicted - T:+.1f} K), {wien:.2f} K from the Wien "
        f"closed form at 610/530 nm (optically thin); the slab's own α = {alpha} reads {own_alpha:.2f} K "
        f"({100 * (own_alpha / T - 1):+.3g} %: self-absorption, ε = 1 − exp(−κ_λ ℓ) is flatter than λ^−α); "
        f"numerical floor of the grey reading {grey_floor:.3g} K"
    )
    result.extra_checks.append(grey_bias_check(alpha, predicted - T, grey_floor))
    result.extra_checks.append(
        {
            "threshold": "self-absorption: the slab's own α reads off the gas temperature by [%] (finding; "
            f"optical depth {tau['R']:.3g} at 610 nm, {tau['G']:.3g} at 530 nm)",
            "group": "self-absorption",
            "value": float(100 * (own_alpha / T - 1)),
            "passed": None,
            "informational": True,
        }
    )
    result.knowledge = knowledge.record()
    return result
