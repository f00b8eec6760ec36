"""Blackbody cases: calibrate cameras on a set-point series, recover the set-points, compare models.

``blackbody_setpoints``
    The light-field paper's calibration (a cavity 370 mm away, 800–1000 °C every 50 °C, one
    exposure) imaged by an RGB and an NIR camera.  Each pipeline (calibration model + method)
    is fitted on the calibration set-points and asked for the temperature of the cavity at
    every test set-point, calibration points and points in between.  Truth: the set-point.

    A pipeline on the paper's cubic grey-level fit (``cubic_greylevel``, eq. 18) has a model error of
    its own: the cubic, fitted by absolute least squares to I = B_λ(λ, T) over set-points whose I spans
    exp(c₂/λ (1/T_min − 1/T_max)) (31x at 610 nm over 800–1000 °C, 62x over 700–900 °C), leaves the
    cold set-points a relative residual that grows with that span (G: −1.5 % at 800 °C, −3.8 % at
    700 °C), and eq. 19 turns a ratio error δ into δT/T = T λ_R λ_G δ/(c₂ (λ_R − λ_G)) ≈ 0.3 δ.
    The reading the method must give is therefore the one eq. 18 + eq. 19 give on the exact signals of
    a linear camera (:func:`cubic_greylevel_reading_K`: the true bands, the true set-points, no noise,
    no ADC), and the pipeline's group is scored against it; ``<group> vs set-point`` scores the same
    readings against the set-points (the method's model error plus the pipeline's), the case's notes
    give the model error and the run's numerical floor (:func:`reading_floor_K`), and an informational
    check reports the model error.  The other pipelines' models are exact for a blackbody on a linear
    camera (band response) or below the floor (EW3), so their groups are scored against the set-point.

``calibration_models``
    The stereo-NIR paper's comparison of radiometric-calibration models (its Tables 1–2): a
    flat blackbody at set-points across 550–1250 K, each frame exposed so its mean reads a
    given fraction of the ADC range (75 % for Table 1; 25–75 % in 10 % steps for Table 2),
    averaged over frames, recorded as a calibration session and read back as a lab would.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.recon.calibration_comparison import compare_calibration_models
from pyrosynth.recon.lab_data import BlackbodySeries, Frame
from pyrosynth.recon.methods import MethodInputs
from pyrosynth.recon.registry import calibrate_camera, run_method
from pyrosynth.sim.physics.constants import C2
from pyrosynth.sim.physics.radiometry import brightness_temperature, planck_radiance
from pyrosynth.validation.calibration_params import SetpointList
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

__all__ = [
    "run_blackbody_setpoints",
    "run_calibration_models",
    "COMPARED_MODELS",
    "setpoint_lists_blackbody",
    "setpoint_lists_models",
    "check_calibration_models",
    "cubic_greylevel_intensity",
    "cubic_greylevel_reading_K",
    "reading_floor_K",
    "roi_mean_bound_dn",
    "shifted_frame",
]

#: The models ``calibration_models`` compares unless its ``models`` say otherwise.
COMPARED_MODELS = ("polynomial", "power", "ew2", "ew3")
#: The model ``calibration_models`` expects to rank first in Table 1 unless ``expect_best`` says otherwise.
EXPECTED_BEST = "ew3"

#: ADC rounding of a frame's ROI mean at its worst [DN]: every pixel of a noise-free ROI may round the same way.
ROUNDING_DN = 0.5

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


def cubic_greylevel_intensity(
    response: Any,
    wavelength: float,
    calibration_K: ArrayLike,
    temperature_K: ArrayLike,
    setpoint_K: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """What eq. 18 fitted on a linear camera's exact signals gives for a blackbody at ``temperature_K``.

    The cubic I = Σ c_j G^j is fitted by least squares to I = B_λ(``wavelength``, T_set) at the set-points,
    G being the band signal ∫ S B_λ dλ of ``response`` at the calibrator's temperature (any gain cancels: a
    cubic in a scaled G is a cubic); written apart from recon's fit (NumPy ``lstsq`` on the Vandermonde
    matrix) so the two check each other.

    Parameters
    ----------
    response : SpectralResponse      The channel's true band (``band_radiance(T)`` [W m⁻² sr⁻¹]).
    wavelength : float               λ of I [m] (the light-field paper: 610 nm for R, 530 nm for G).
    calibration_K : array_like (n,)  The calibrator's temperatures [K], n >= 4.
    temperature_K : array_like       Blackbody temperatures to read [K].
    setpoint_K : array_like (n,)     The temperatures the lab enters for I [K] (its controller's set-points);
                                     default ``calibration_K``.

    Returns
    -------
    ndarray  I(G(T)) [W m⁻² sr⁻¹ m⁻¹], the shape of ``temperature_K``.
    """
    Tc = np.asarray(calibration_K, float)
    g = np.asarray(response.band_radiance(Tc), float)
    i = planck_radiance(wavelength, Tc if setpoint_K is None else np.asarray(setpoint_K, float))
    g_s, i_s = g.max(), i.max()
    coef, *_ = np.linalg.lstsq(np.vander(g / g_s, 4, increasing=True), i / i_s, rcond=None)
    G = np.asarray(response.band_radiance(np.asarray(temperature_K, float)), float) / g_s
    return np.polynomial.polynomial.polyval(G, coef) * i_s


def cubic_greylevel_reading_K(
    method: str,
    responses: Mapping[str, Any],
    fit_wavelengths: Mapping[str, float],
    calibration_K: ArrayLike,
    temperature_K: ArrayLike,
    options: Mapping[str, Any],
    setpoint_K: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """The reading [K] a method on eq. 18 gives for a blackbody at ``temperature_K`` on exact signals: the
    method's own model error, without noise, ADC or lab knowledge (T itself where eq. 18 were exact).

    ``method`` is ``ratio_Wien`` (eq. 19; ``options``: ``channels`` (c₁, c₂), ``wavelengths`` (λ₁, λ₂) [m],
    ``alpha`` [-], as the method's result records them) or ``radiance_temperature`` (inverse Planck of I at
    the fit's λ; ``options``: ``channel``); ``responses`` and ``fit_wavelengths`` [m] map channel names to the
    true bands and to eq. 18's λ; ``calibration_K`` and ``setpoint_K`` as :func:`cubic_greylevel_intensity`.
    """
    T = np.asarray(temperature_K, float)
    if method == "ratio_Wien":
        c1, c2 = options["channels"]
        l1, l2 = (float(w) for w in options["wavelengths"])
        a = float(options.get("alpha", 0.0))
        I1, I2 = (
            cubic_greylevel_intensity(responses[c], fit_wavelengths[c], calibration_K, T, setpoint_K) for c in (c1, c2)
        )
        # eq. 16: ln(I₁/I₂) = −(5 + α) ln(λ₁/λ₂) + (c₂/T)(1/λ₂ − 1/λ₁)
        return C2 * (1.0 / l2 - 1.0 / l1) / (np.log(I1 / I2) + (5.0 + a) * np.log(l1 / l2))
    if method == "radiance_temperature":
        c = options["channel"]
        return brightness_temperature(
            fit_wavelengths[c],
            cubic_greylevel_intensity(responses[c], fit_wavelengths[c], calibration_K, T, setpoint_K),
        )
    raise ValueError(f"no eq. 18 model reading for method {method!r}; known: 'ratio_Wien', 'radiance_temperature'")


def roi_mean_bound_dn(values: ArrayLike, sensor: Any) -> float:
    """Bound on the error of a ROI mean signal [DN]: the ADC's rounding at its worst (:data:`ROUNDING_DN`, all
    pixels rounding alike) plus, for a sensor with temporal noise or fixed pattern, 3 standard errors of the
    mean from the ROI's pixel spread (99.73 %; the spread also holds real radiance structure, so it errs large).
    """
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    noisy = bool(sensor.temporal_noise) or sensor.prnu > 0 or sensor.dark_current_nonuniformity > 0
    return ROUNDING_DN + (3.0 * float(v.std(ddof=1)) / np.sqrt(v.size) if noisy and v.size > 1 else 0.0)


def reading_floor_K(
    series: BlackbodySeries,
    series_bound_dn: Mapping[str, ArrayLike],
    fit: Callable[[BlackbodySeries], Any],
    read: Callable[[Any, Mapping[str, float]], NDArray[np.float64]],
    frame_bound_dn: Mapping[str, float],
) -> NDArray[np.float64]:
    """The run's numerical floor [K]: how far a pipeline's readings move when every ROI-mean signal it used is
    off by its bound, each with the sign that hurts: the sum, over the calibration set-points and the measured
    frames' channels, of the change one signal's bound makes on its own (refit and read again; first order in
    the bounds, which are a fraction of a DN against hundreds to tens of thousands).

    Parameters
    ----------
    series : BlackbodySeries                       The calibration series the pipeline was fitted on.
    series_bound_dn : mapping str → array (n,)     Bound on each set-point's ROI-mean signal [DN] per channel.
    fit : callable(series) → models                The pipeline's calibration.
    read : callable(models, {channel: shift}) → ndarray
                                                   Its readings [K] with the measured frames' signals shifted
                                                   [DN] (channels not named unshifted).
    frame_bound_dn : mapping str → float           Bound on the measured frames' ROI-mean signal [DN].

    Returns
    -------
    ndarray  Floor [K], the shape of ``read``'s readings.
    """
    models = fit(series)
    base = np.asarray(read(models, {}), float)
    total = np.zeros_like(base)
    for c, bounds in series_bound_dn.items():
        for k, b in enumerate(np.broadcast_to(np.asarray(bounds, float), series.signals[c].shape)):
            if b > 0:
                signals = dict(series.signals)
                signals[c] = np.array(signals[c], float)
                signals[c][k] += b
                total += np.abs(np.asarray(read(fit(replace(series, signals=signals)), {}), float) - base)
    for c, b in frame_bound_dn.items():
        if b > 0:
            total += np.abs(np.asarray(read(models, {c: float(b)}), float) - base)
    return total


def shifted_frame(frame: Frame, shift_dn: Mapping[str, float]) -> Frame:
    """``frame`` with ``shift_dn`` [DN] added to the named channels' signals (for :func:`reading_floor_K`)."""
    if not shift_dn:
        return frame
    signals = {k: np.asarray(v) + shift_dn.get(k, 0.0) for k, v in frame.signals.items()}
    return replace(frame, signals=signals)


def setpoint_lists_blackbody(p: dict[str, Any]) -> list[SetpointList]:
    """The set-points ``blackbody_setpoints`` calibrates on (``setpoints_degC``, each pipeline's model, default
    fit options), for the load check (:mod:`pyrosynth.validation.calibration_params`)."""
    if "setpoints_degC" not in p:
        return []
    fits: dict[str, dict[str, Any]] = {pipe["calibration"]: {} for pipe in p["pipelines"]}
    return [SetpointList("setpoints_degC", "degC", 273.15, list(p["setpoints_degC"]), SetpointList.fits(fits))]


def setpoint_lists_models(p: dict[str, Any]) -> list[SetpointList]:
    """The set-points ``calibration_models`` fits every compared model to (``setpoints_K``)."""
    fits: dict[str, dict[str, Any]] = {m: {} for m in p.get("models", COMPARED_MODELS)}
    return [SetpointList("setpoints_K", "K", 0.0, list(p["setpoints_K"]), SetpointList.fits(fits))]


def check_calibration_models(p: dict[str, Any], where: str) -> None:
    """ValueError (one line) unless ``calibration_models``' ``expect_best`` is one of the models it compares and
    its set-points outnumber every compared model's coefficients: Table 1 ranks the models by their residuals at
    the set-points they were fitted to (the paper's definition), and a fit with as many coefficients as set-points
    (the 9 of eq. 13's polynomial at n = m = 4) reproduces them whatever the model's worth."""
    from pyrosynth.recon.registry import calibration_model

    models = list(p.get("models", COMPARED_MODELS))
    best = p.get("expect_best", EXPECTED_BEST)
    if best not in models:
        raise ValueError(f"{where}.params.expect_best must be one of the compared models {models}; got {best!r}")
    n = len(set(float(t) for t in p["setpoints_K"]))
    for m in models:
        k = calibration_model(m).coefficient_count()
        if k is not None and n <= k:
            raise ValueError(
                f"{where}.params.setpoints_K = {list(p['setpoints_K'])} K: Table 1 ranks the models by their fit "
                f"residuals at these {n} set-points, and {m!r} fits {k} coefficients, which reproduce them whatever "
                f"the model is worth; give >= {k + 1} set-points or leave {m!r} out of models"
            )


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
    checks: list[dict[str, Any]] = []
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
        roi, frames_T = r["roi"], r["lab"]
        with timer("recon"):
            series = BlackbodySeries(
                temperature=np.array([lab_K[T] for T in cal_T]),
                integration_time=r["t"],
                signals={n: np.array([np.mean(frames_T[T].signals[n][roi]) for T in cal_T]) for n in cam.bands.names},
                dark={n: np.array([np.mean(r["dark"].signals[n][roi]) for _ in cal_T]) for n in cam.bands.names},
            )
            nominal = knowledge.nominal_camera(cam)
            channels = tuple(pipe.get("channels", cam.bands.names if len(cam.bands) == 1 else ("R", "G")))

            def fit(s: BlackbodySeries, name: str = pipe["calibration"], channels: tuple = channels) -> dict:
                return calibrate_camera(name, s, nominal, channels=channels)

            def readings(models: dict, shift: Mapping[str, float], pipe: dict = pipe) -> list[Any]:
                """Each test set-point's result, the frames' signals shifted by ``shift`` [DN]."""
                return [
                    run_method(
                        pipe["method"],
                        MethodInputs(frame=shifted_frame(frames_T[T], shift), camera=nominal, calibration=models),
                        **pipe.get("options", {}),
                    )
                    for T in test_T
                ]

            models = fit(series)
            results_T = readings(models, {})
        group = pipe["group"]
        with timer("scoring"):
            est = [res.temperature[roi] for res in results_T]
            per_T = [100 * (np.nanmean(v) / (T + 273.15) - 1) for v, T in zip(est, test_T)]
            curves[group] = per_T
            truth = np.concatenate([np.full(v.shape, T + 273.15) for v, T in zip(est, test_T)])
            if pipe["calibration"] != "cubic_greylevel":
                metrics[group] = temperature_metrics(np.concatenate(est), truth)
            else:
                # what eq. 18 + the method read on exact signals (the true bands and set-points): the method's
                # model error; the pipeline is scored against it, and against the set-point in `vs set-point`
                def eq18(setpoint_K: Any = None, channels: tuple = channels, models: dict = models) -> np.ndarray:
                    """Eq. 18 + the method on exact signals, the cubic fitted to I at ``setpoint_K`` [K] (default
                    the calibrator's true temperatures)."""
                    return cubic_greylevel_reading_K(
                        pipe["method"],
                        {c: cam.bands[c] for c in channels},
                        {c: models[c].wavelength for c in channels},
                        np.array(cal_T) + 273.15,
                        np.array(test_T) + 273.15,
                        results_T[0].options,
                        setpoint_K=setpoint_K,
                    )

                model_K = eq18()
                model_pct = 100 * (model_K / (np.array(test_T) + 273.15) - 1)
                expected = np.concatenate([np.full(v.shape, K) for v, K in zip(est, model_K)])
                metrics[group] = temperature_metrics(np.concatenate(est), expected)
                metrics[f"{group} vs set-point"] = temperature_metrics(np.concatenate(est), truth)
                floor = reading_floor_K(
                    series,
                    {c: [roi_mean_bound_dn(frames_T[T].signals[c][roi], cam.sensor) for T in cal_T] for c in channels},
                    fit,
                    lambda m, shift: np.array([np.nanmean(res.temperature[roi]) for res in readings(m, shift)]),
                    {
                        c: max(roi_mean_bound_dn(frames_T[T].signals[c][roi], cam.sensor) for T in test_T)
                        for c in channels
                    },
                )
                floor_pct = 100 * floor / (np.array(test_T) + 273.15)
                # the pipeline, on this run's frames and with the set-points this run's lab typed, against eq. 18
                # + the method on exact signals with the same set-points: apart only by the numerical floor
                typed_K = eq18([lab_K[T] for T in cal_T])
                excess = float(np.max(np.abs(np.array([np.nanmean(v) for v in est]) - typed_K) / floor))
                # (floor > 0: every signal's bound holds the ADC's half step)
                checks.append(
                    {
                        "threshold": f"{group}: ROI mean within the run's numerical floor of its exact-signal reading "
                        "(set-points as typed) [× floor]",
                        "group": group,
                        "value": excess,
                        "passed": bool(excess <= 1.0),
                    }
                )
                curves[f"{group}: eq. 18 model error"] = list(model_pct)
                notes.append(
                    f"{group}: eq. 18's model error on exact signals (set-points {min(cal_T):g}–{max(cal_T):g} °C) up to "
                    f"{np.max(np.abs(model_pct)):.3g} % (at {test_T[int(np.argmax(np.abs(model_pct)))]:g} °C); the "
                    f"group is scored against that reading, `{group} vs set-point` against the set-point; numerical "
                    f"floor (ADC rounding{', noise' if noise else ''} through the fit and the method) up to "
                    f"{np.max(floor_pct):.3g} %"
                )
                checks.append(
                    {
                        "threshold": f"{group}: eq. 18 model error for these set-points [%] (finding)",
                        "group": f"{group} vs set-point",
                        "value": float(np.max(np.abs(model_pct))),
                        "passed": None,
                        "informational": True,
                    }
                )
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
        extra_checks=checks,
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
    models = tuple(p.get("models", COMPARED_MODELS))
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
        best = p.get("expect_best", EXPECTED_BEST)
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
