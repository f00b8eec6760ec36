"""Grey plates of several emissivities at one temperature through the RGB camera (``grey_plates_ratio``).

A grey body's two-colour ratio temperature does not depend on ε; the case checks that the mean reading of each
pipeline stays within its bias bounds at every ε and spreads over ε by at most the method's own
``max_spread_pct`` plus what the lab's stated knowledge allows (:func:`grey_ratio_knowledge_budget`: a
calibration that fits an offset turns a band error into an additive error, which weighs 1/ε).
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
    expose,
    lab_frame,
    render,
)
from pyrosynth.validation.cases.plates import mean_valid
from pyrosynth.validation.knowledge import LabKnowledge, case_knowledge
from pyrosynth.validation.lab import centre_roi
from pyrosynth.validation.metrics import temperature_metrics
from pyrosynth.validation.sessions.recipes import integration_time_for_level

__all__ = ["run_grey_plates_ratio", "grey_ratio_knowledge_budget"]


def run_grey_plates_ratio(case: Case, workdir: Path) -> CaseResult:
    """Grey plates of several emissivities at one temperature seen by the RGB camera: the ratio
    temperature must not depend on ε.  Params: ``temperature`` [K], ``emissivities``, ``camera``,
    ``pipelines``, ``setpoints_degC``, ``frames``, ``render``, ``max_spread_pct``.

    The spread of the mean reading over ε must stay within ``max_spread_pct`` (the method's own, what the oracle
    run meets) plus, in a lab-knowledge run, what the lab's stated knowledge allows
    (:func:`grey_ratio_knowledge_budget`): a calibration that fits an offset turns a band-curve error into an
    additive error, which weighs 1/ε more on a dim plate than on a bright one."""
    from pyrosynth.validation.cases.flames import CAVITY_SETPOINTS_DEGC, calibrate_on_cavity, cavity_fit_options
    from pyrosynth.validation.cases.harness import build

    p = case.params
    timer = StageTimer(int(p.get("seed", 0)))
    knowledge = case_knowledge(case)
    T = float(p["temperature"])
    emissivities = [float(e) for e in p["emissivities"]]
    cam_table = dict(p["camera"])
    doc = {
        "name": "grey_plates",
        "render": {"spp": 1, "max_depth": 1, **p.get("render", {})},
        "camera": [cam_table],
        "plate": [
            {
                "name": "plate",
                "center": [0.0, 0.0, 0.0],
                "size": [1.0, 1.0],
                "facing": cam_table["position"],
                "temperature": T,
                "material": {"type": "grey", "emissivity": 1.0},
            }
        ],
    }
    from pyrosynth.validation.cases.harness import radiance_of_blackbody

    images = {}
    for e in emissivities:
        doc["plate"][0]["material"] = {"type": "grey", "emissivity": e}
        scene = build(doc, Path("."))
        _, rad = render(scene, timer)
        images[e] = rad[scene.cameras[0].name]
    cam = scene.cameras[0]
    t_int = integration_time_for_level(
        cam, max(radiance_of_blackbody(cam, T, max(emissivities)), radiance_of_blackbody(cam, 1273.15)), 0.9
    )
    cal = calibrate_on_cavity(cam, {**p, "camera": cam_table}, timer, t_int, knowledge=knowledge)
    models, nominal, t_cal = cal.models, cal.nominal, cal.integration_time
    frames = int(p.get("frames", 1))
    dark = lab_frame(
        cam,
        expose(
            cam, np.zeros_like(images[emissivities[0]]), timer, integration_time=t_int, seed=3, frames=max(frames, 4)
        ),
        t_int,
    )
    roi = centre_roi((cam.resolution[1], cam.resolution[0]), 0.5)
    result = CaseResult(timings=timer.seconds)
    readings: dict[str, list[float]] = {}
    empty: dict[str, dict[float, Any]] = {}  # per pipeline, the ε that gave no reading: where its signals lie
    result.knowledge = knowledge.record()  # filled by the calibration above (the plates' ε is not an input here)
    for i, e in enumerate(emissivities):
        fr = lab_frame(
            cam,
            expose(cam, images[e], timer, integration_time=t_int, seed=10 + i, frames=frames),
            t_int,
            dark=dict(dark.signals),
        )
        for pipe in p["pipelines"]:
            with timer("recon"):
                res = run_method(
                    pipe["method"],
                    MethodInputs(frame=fr, camera=nominal, calibration=models[pipe["calibration"]]),
                    **pipe.get("options", {}),
                )
            vals = res.temperature[roi]
            result.metrics[f"{pipe['group']} ε={e:g}"] = temperature_metrics(vals, np.full(vals.shape, T))
            readings.setdefault(pipe["group"], []).append(mean_valid(vals))
            if not np.any(np.isfinite(vals)):
                where = _signal_against_range(fr, models[pipe["calibration"]], _pipe_channels(pipe), roi)
                empty.setdefault(pipe["group"], {})[e] = where
    base = float(p.get("max_spread_pct", 0.5))
    setpoints_K = np.array([float(t) for t in p.get("setpoints_degC", CAVITY_SETPOINTS_DEGC)]) + 273.15
    fit_options = cavity_fit_options(p)
    for pipe in p["pipelines"]:
        g = pipe["group"]
        r = np.array(readings[g])
        if g in empty:
            roi_px = f"{roi[0].stop - roi[0].start}×{roi[1].stop - roi[1].start} px"
            result.notes.append(_no_reading_note(g, roi_px, empty[g]))
        budget = None
        if not knowledge.oracle:
            with timer("scoring"):
                budget = grey_ratio_knowledge_budget(
                    pipe,
                    nominal,
                    models[pipe["calibration"]],
                    knowledge,
                    setpoints_K=setpoints_K,
                    temperature=T,
                    emissivities=emissivities,
                    integration_time=t_cal,
                    fit_options=fit_options,
                )
            what = (
                f"{g}: what the lab's stated knowledge allows (noise-free: its own calibration and method with its "
                "data sheet and set-points moved by their stated σ, 3σ, set-point accuracy at its bound)"
            )
            if np.isfinite(budget["spread_pct"]):
                result.notes.append(
                    f"{what}: bias "
                    + ", ".join(f"±{b:.2f} % at ε={e:g}" for e, b in zip(emissivities, budget["bias_pct"]))
                    + f"; spread over ε {budget['spread_pct']:.2f} %"
                )
            else:
                result.notes.append(f"{what}: not known, the ideal camera's grey plates give no reading either")
        result.extra_checks.append(
            _spread_check(
                g, r, T, base, budget, sorted(empty.get(g, {})), informational=not pipe.get("check_spread", True)
            )
        )
    result.figures["ratio_vs_emissivity"] = {
        "kind": "curves",
        "title": f"ratio temperature of grey plates at {T:.0f} K",
        "x": emissivities,
        "xlabel": "emissivity ε [-]",
        "ylabel": "ratio temperature [K]",
        "series": [
            *({"label": g, "y": r} for g, r in readings.items()),
            {"label": "truth", "y": [T] * len(emissivities), "style": "k--"},
        ],
    }
    result.notes.append(
        f"exposure {t_int * 1e3:.4g} ms, {frames} frame(s), ROI {roi[0].stop - roi[0].start}×"
        f"{roi[1].stop - roi[1].start} px"
    )
    return result


def _pipe_channels(pipe: dict[str, Any]) -> tuple[str, ...]:
    return tuple(pipe.get("options", {}).get("channels", ("R", "G")))


def _signal_against_range(
    frame: Any, models: dict[str, Any], channels: tuple[str, ...], roi: tuple[slice, slice]
) -> dict[str, tuple[str, float, float]]:
    """Where each channel's signal in ``roi`` lies against its calibration: channel → (``"saturated"``, ``"above"``,
    ``"below"`` or ``"inside"``, median net signal [DN], the signal it is compared with [DN]: the hottest or the
    coldest set-point's net signal at this exposure, or the saturation level)."""
    t = frame.integration_time
    out = {}
    for c in channels:
        raw, net = frame.signals[c][roi], frame.net(c)[roi]
        lo, hi = (r * t for r in models[c].rate_range)
        med = float(np.nanmedian(net)) if np.any(np.isfinite(net)) else float("nan")
        if frame.saturation_dn is not None and np.all(raw >= frame.saturation_dn):
            out[c] = ("saturated", med, float(frame.saturation_dn))
        elif med > hi:
            out[c] = ("above", med, hi)
        elif med < lo:
            out[c] = ("below", med, lo)
        else:
            out[c] = ("inside", med, hi)
    return out


def _no_reading_note(group: str, roi_px: str, where: dict[float, dict[str, tuple[str, float, float]]]) -> str:
    """A note naming why ``group`` read nothing at the ε of ``where`` (ε → :func:`_signal_against_range`)."""
    eps = sorted(where)
    parts = []
    for c in where[eps[0]]:
        kinds = {where[e][c][0] for e in eps}
        f = [where[e][c][1] / where[e][c][2] for e in eps]
        ref = where[eps[0]][c][2]
        span = f"{min(f):.3g}" if len(eps) == 1 else f"{min(f):.3g}–{max(f):.3g}"
        if kinds == {"above"}:
            parts.append(f"{c} {span}× the hottest set-point's net signal ({ref:.4g} DN)")
        elif kinds == {"below"}:
            parts.append(f"{c} {span}× the coldest set-point's net signal ({ref:.4g} DN)")
        elif kinds == {"saturated"}:
            parts.append(f"{c} saturated (≥ {ref:g} DN)")
        else:
            parts.append(f"{c} " + ", ".join(f"{where[e][c][0]} at ε={e:g}" for e in eps))
    kinds = frozenset(k for w in where.values() for k, _, _ in w.values())
    why = {
        frozenset({"above"}): ": above the calibrated range, where the calibration extrapolates",
        frozenset({"below"}): ": below the calibrated range",
        frozenset({"saturated"}): "",
    }.get(kinds, " (against the calibrated range)")
    at = ", ".join(f"{e:g}" for e in eps)
    return f"{group}: no reading at ε = {at}, every pixel of the {roi_px} ROI NaN; " + "; ".join(parts) + why


def _spread_check(
    group: str,
    readings: np.ndarray,
    temperature: float,
    base_pct: float,
    budget: dict[str, Any] | None,
    missing: list[float],
    *,
    informational: bool,
) -> dict[str, Any]:
    """The check that the mean ratio reading over ε spreads by at most ``base_pct`` [%] of ``temperature`` [K] (the
    method's own) plus, with lab knowledge, the spread ``budget`` allows; ``missing``: the ε that gave no reading."""
    lab = budget is not None and np.isfinite(budget["spread_pct"])
    if lab:
        limit = base_pct + float(budget["spread_pct"])
        text = f"{base_pct:g} + {budget['spread_pct']:.2f} (the lab's stated knowledge) = {limit:.2f} %"
    else:
        limit, text = base_pct, f"{base_pct:g} %"
    check: dict[str, Any] = {
        "threshold": f"{group}: spread of the mean over ε ≤ {text}",
        "group": "all ε",
        "informational": informational,
    }
    if missing:
        return {
            **check,
            "threshold": f"{check['threshold']}: no reading at ε = {', '.join(f'{e:g}' for e in missing)} (every "
            "pixel NaN; the notes say why)",
            "value": None,
            "passed": False,
        }
    if budget is not None and not lab:
        return {
            **check,
            "threshold": f"{check['threshold']}: the lab's knowledge budget is not known",
            "value": None,
            "passed": False,
        }
    spread = 100 * float(readings.max() - readings.min()) / temperature
    return {**check, "value": spread, "passed": bool(spread <= limit)}


def _moved_band(channel: Any, shift: float, width_change: float) -> Any:
    """``channel``'s response moved by ``shift`` [m] and widened by 1 + ``width_change`` [-] about its centroid (its
    effective wavelength kept): a data sheet that far from the unit."""
    from pyrosynth.recon.camera_data import NominalChannel

    lam, S = np.asarray(channel.wavelength, float), np.asarray(channel.response, float)
    c = float(np.trapezoid(lam * S, lam)) / channel.response_integral
    return NominalChannel(
        name=channel.name,
        wavelength=c + shift + (lam - c) * (1.0 + width_change),
        response=S,
        effective_wavelength=channel.effective_wavelength,
    )


def _ideal_bias_pct(
    pipe: dict[str, Any],
    given: Any,
    unit: Any,
    scale: dict[str, float],
    setpoints_K: np.ndarray,
    typed_K: np.ndarray,
    temperature: float,
    emissivities: np.ndarray,
    integration_time: float,
    fit_options: dict[str, Any],
) -> np.ndarray:
    """Relative error [%] of ``pipe``'s reading of grey plates at ``temperature`` [K], one per ε: an ideal linear
    camera with the channels of ``unit`` (signal = scale·t·∫S B dλ, no noise) is calibrated on a blackbody at
    ``setpoints_K`` [K] that the lab types as ``typed_K`` [K], and read with the data sheet ``given``."""
    from pyrosynth.recon.lab_data import Frame

    t, chans = integration_time, tuple(scale)
    series = BlackbodySeries(
        temperature=typed_K,
        integration_time=t,
        signals={c: scale[c] * t * unit[c].band_radiance(setpoints_K) for c in chans},
    )
    models = calibrate_camera(pipe["calibration"], series, given, channels=chans, **fit_options)
    frame = Frame(
        signals={c: (emissivities * scale[c] * t * float(unit[c].band_radiance(temperature)))[None, :] for c in chans},
        integration_time=t,
    )
    res = run_method(
        pipe["method"], MethodInputs(frame=frame, camera=given, calibration=models), **pipe.get("options", {})
    )
    return 100.0 * (np.asarray(res.temperature, float)[0] / temperature - 1.0)


def grey_ratio_knowledge_budget(
    pipe: dict[str, Any],
    nominal: Any,
    models: dict[str, Any],
    knowledge: LabKnowledge,
    *,
    setpoints_K: Any,
    temperature: float,
    emissivities: Any,
    integration_time: float,
    fit_options: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """What the lab's stated knowledge uncertainties allow a ratio pipeline's reading of grey plates: the bias at
    each ε and the spread over ε (a lab's own error budget: it uses only its data sheet, its set-points, its
    calibration's signal range and the stated σ, never the unit's true band or the drawn deviations).

    The pipeline ``pipe`` (``calibration``, ``method``, ``options``) is run, noise-free, on an ideal linear camera
    whose channels are the lab's data sheet, read with that sheet moved by ±1σ of each stated deviation in turn
    (centre ``band_centre_sigma_visible_nm`` / ``_nir_nm`` and width ``band_width_sigma``, each channel), and with
    the set-points moved by each one's repeatability (``setpoint_repeatability_K``): each gives a sensitivity
    J_k(ε) = (b(+σ_k) − b(−σ_k))/2 of the bias b [%].  Random terms add in quadrature and count at 3σ (the suite's
    99.73 % coverage); the systematic set-point accuracy (``setpoint_accuracy_pct``, uniform) counts at its bound:

        bias(ε) = max± |b(±a) − b₀|(ε) + 3 √(Σ_k J_k(ε)²)
        spread  = max over pairs i, j of  max± |Δb_a(ε_i) − Δb_a(ε_j)| + 3 √(Σ_k (J_k(ε_i) − J_k(ε_j))²)

    A pipeline that does not use the band curve (the cubic grey-level fit at fixed wavelengths) gets the set-point
    terms alone.  Why a grey ratio depends on the band at all: ``band_response`` fits
    signal = k·t·∫S_sheet B dλ + o on the set-points; a sheet moved from the unit grows with T differently from the
    unit's signal, and the fit takes up the difference with its gain *and its offset* o_c.  The gain cancels in the
    ratio at every ε; the offset does not: L_c ∝ ε y_c − o_c (y_c the ε = 1 net signal), so ln(L_R/L_G) moves by
    −(o_R/y_R − o_G/y_G)/ε to first order, and the reading by ΔT/T ≈ −(T/k)·Δln(L_R/L_G), k = c₂(1/λ_G − 1/λ_R)
    (3350 K for the ``rgb_raytrix`` centroids 531.6/606.8 nm; T/k = 0.36 at 1200 K).  So a knowledge error acts
    ∝ 1/ε: five times more on the ε = 0.2 plate than on the ε = 1 plate, and the spread over ε grows with what the
    lab does not know about its bands (a fit without an offset would keep the grey ratio ε-independent).

    Parameters
    ----------
    pipe : dict                  The case's pipeline table.
    nominal : NominalCamera      The lab's data sheet.
    models : dict                The pipeline's calibration as fitted on the lab's series (its signal range sets the
                                 ideal camera's scale, so a grey-level calibration sees its own grey levels).
    knowledge : LabKnowledge     The stated uncertainties (its settings; nothing drawn is used).
    setpoints_K : array_like     The calibrator's set-points [K].
    temperature : float          The plates' temperature [K].
    emissivities : array_like    The plates' ε [-].
    integration_time : float     The calibration series' exposure [s].
    fit_options : dict, optional Options of the calibration fit (as the case's calibration used).

    Returns
    -------
    dict  ``bias_pct`` (ndarray, one per ε) and ``spread_pct`` [%]; ``sensitivities_pct`` (input → J_k(ε) per
          1σ [%]) and ``setpoint_bound_pct`` (the set-point accuracy's Δb at ±bound [%]).  NaN where the ideal
          pipeline gives no reading (e.g. a grey-level calibration far outside its range).
    """
    from pyrosynth.recon.camera_data import NominalCamera

    cal_T = np.asarray(setpoints_K, float)
    eps = np.asarray(emissivities, float)
    fit_options = dict(fit_options or {})
    chans = _pipe_channels(pipe)
    hottest = float(cal_T.max())
    scale = {c: models[c].rate_range[1] / float(nominal[c].band_radiance(hottest)) for c in chans}

    def bias(given: Any, typed: np.ndarray) -> np.ndarray:
        return _ideal_bias_pct(
            pipe, given, nominal, scale, cal_T, typed, temperature, eps, integration_time, fit_options
        )

    def moved(c: str, d: float, w: float) -> Any:
        return NominalCamera(
            name=nominal.name,
            channels=tuple(_moved_band(ch, d, w) if ch.name == c else ch for ch in nominal.channels),
            f_number=nominal.f_number,
        )

    b0 = bias(nominal, cal_T)
    J: dict[str, np.ndarray] = {}
    for c in chans:
        sigma_c = knowledge.band_centre_sigma_m(nominal[c].wavelength, nominal[c].response)
        for what, d, w in (("centre", sigma_c, 0.0), ("width", 0.0, knowledge.band_width_sigma)):
            if d == 0.0 and w == 0.0:
                continue
            J[f"band {c} {what}"] = (bias(moved(c, d, w), cal_T) - bias(moved(c, -d, -w), cal_T)) / 2.0
    rep = knowledge.setpoint_repeatability_K
    for i, T_i in enumerate(cal_T):
        if rep > 0:
            step = np.zeros_like(cal_T)
            step[i] = rep
            J[f"set-point {T_i:.2f} K repeatability"] = (
                bias(nominal, cal_T + step) - bias(nominal, cal_T - step)
            ) / 2.0
    a = knowledge.setpoint_accuracy_pct / 100.0
    systematic = [bias(nominal, 273.15 + (cal_T - 273.15) * (1.0 + s * a)) - b0 for s in (-1.0, 1.0)]
    Jm = np.array(list(J.values())) if J else np.zeros((1, eps.size))
    bias_budget = np.max(np.abs(systematic), axis=0) + 3.0 * np.sqrt(np.sum(Jm**2, axis=0))
    spread = 0.0
    for i in range(eps.size):
        for j in range(i + 1, eps.size):
            rand = 3.0 * np.sqrt(np.sum((Jm[:, i] - Jm[:, j]) ** 2))
            spread = max(spread, max(abs(d[i] - d[j]) for d in systematic) + rand)
    if not np.all(np.isfinite(b0)):
        bias_budget, spread = np.full(eps.size, np.nan), float("nan")
    return {
        "bias_pct": bias_budget,
        "spread_pct": float(spread),
        "sensitivities_pct": J,
        "setpoint_bound_pct": systematic,
    }
