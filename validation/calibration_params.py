"""Checks of a case's calibration set-points before anything renders.

A case calibrates its cameras on a blackbody at a list of set-points (``setpoints_degC``, ``setpoints_K``,
``calibration_K``) with one or more calibration models; its runner declares which lists and which models (with
their fit options) as :class:`SetpointList` s, beside the code that fits them
(:data:`pyrosynth.validation.runners.CALIBRATION_SETPOINTS`).  Two things make such a list unusable whatever the
renders show, and both are refused here, when the suite or ablation loads (one line naming the case, the key, the
values and the unit; exit status 2 on the command line):

* **too few set-points for a model**: each model's fit in ``recon`` states its own minimum (the cubic grey-level
  fit 4, the power function 3, ``ewN`` N + 1, the band response 1 or 2, 2 more with a fitted band shift, ...).
  The check asks the fit itself (:func:`fit_refusal`): it fits perfect data at the case's set-points, and a
  refusal counts when the same fit takes a denser series over the same span (so the refusal is about the number
  of set-points, not their values).  recon's message is the one shown; a plugin model's fit is asked the same way.
* **a set-point below the camera's noise floor**: a blackbody whose mean signal stays below the sensor's read
  noise (at least 1 e⁻) even at the longest exposure a case sets (:data:`~pyrosynth.validation.cases.harness.
  LONGEST_EXPOSURE_S`) cannot be seen, let alone calibrated on (:func:`check_setpoint_signal`); the message gives
  the coldest set-point the camera can see.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "SetpointList",
    "check_calibration_setpoints",
    "fit_refusal",
    "check_setpoint_signal",
    "case_cameras",
]


@dataclass(frozen=True, slots=True)
class SetpointList:
    """One list of blackbody set-points a case calibrates on, as its runner declares it
    (:data:`pyrosynth.validation.runners.CALIBRATION_SETPOINTS`, beside the code that fits them).

    Parameters
    ----------
    key : str                 The params key that gives the list.
    unit : str                The unit the values are written in ("K", "degC").
    offset_K : float          Written value + offset_K = K [K].
    values : tuple            The set-points as written (one per distinct image).
    models : frozenset        (calibration model, its fit options as sorted (key, value) pairs).
    """

    key: str
    unit: str
    offset_K: float
    values: tuple[Any, ...]
    models: frozenset[tuple[str, tuple]]

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", tuple(self.values))

    @staticmethod
    def fits(fits: dict[str, dict[str, Any]]) -> frozenset[tuple[str, tuple]]:
        """``models`` from {model: fit options}."""
        return frozenset((m, tuple(sorted(o.items()))) for m, o in fits.items())


#: Set-points a denser series takes instead (:func:`fit_refusal`) [-].
_DENSE = 16


def _channel() -> Any:
    """A nominal channel for the perfect data of :func:`fit_refusal` (a 60 nm wide band at 900 nm: any band
    serves, the data follow it exactly)."""
    from pyrosynth.recon.camera_data import NominalChannel

    lam = np.linspace(800e-9, 1000e-9, 81)
    return NominalChannel(
        name="C",
        wavelength=lam,
        response=np.exp(-0.5 * ((lam - 900e-9) / 25.5e-9) ** 2),
        effective_wavelength=900e-9,
    )


def _perfect_series(temperatures_K: np.ndarray, channel: Any) -> Any:
    """A blackbody series with noise-free signals k ∫ S B dλ (the hottest at 3000 DN) at one integration time."""
    from pyrosynth.recon.lab_data import BlackbodySeries

    L = np.asarray(channel.band_radiance(temperatures_K), float)
    return BlackbodySeries(
        temperature=temperatures_K, integration_time=1e-3, signals={channel.name: 3000.0 * L / L.max()}
    )


def fit_refusal(model: str, options: dict[str, Any], temperatures_K: Any) -> str | None:
    """recon's refusal to fit calibration ``model`` (with ``options``) to perfect data at ``temperatures_K`` [K],
    when the number of set-points is what it refuses: None when the fit takes them, or when it also refuses
    :data:`_DENSE` set-points spread over their span (±2.5 % around a single one); the run then tells."""
    from pyrosynth.recon.registry import fit_calibration

    T = np.asarray(temperatures_K, float)
    channel = _channel()
    try:
        fit_calibration(model, _perfect_series(T, channel), channel, **options)
        return None
    except ValueError as exc:
        refusal = str(exc)
    lo, hi = float(T.min()), float(T.max())
    if hi - lo < 1e-3 * hi:
        lo, hi = 0.975 * lo, 1.025 * hi
    try:
        fit_calibration(model, _perfect_series(np.linspace(lo, hi, max(_DENSE, T.size)), channel), channel, **options)
    except ValueError:
        return None  # not the number of set-points: their values, which the run judges
    return refusal


def check_setpoint_signal(camera: Any, temperatures_K: Any, where: str, unit: str, offset: float) -> None:
    """ValueError (one line naming ``where``) when a blackbody at a set-point gives ``camera``'s first band (the band
    the lab finds the calibrator in) a mean signal below the sensor's read noise (at least 1 e⁻) even at
    :data:`~pyrosynth.validation.cases.harness.LONGEST_EXPOSURE_S`; ``unit`` and ``offset`` (the set-points as
    written are ``T − offset``: 273.15 for °C) name the values as the case writes them.  A camera without a sensor
    model is not checked (the case refuses it)."""
    from pyrosynth.validation.cases.harness import LONGEST_EXPOSURE_S

    s = camera.sensor
    if s is None:
        return
    band = camera.bands.channels[0]
    per_radiance = float(s.electrons_per_band_radiance(camera.bands)[0]) / s.integration_time * LONGEST_EXPOSURE_S
    floor = max(float(s.read_noise), 1.0)  # [e⁻]

    def electrons(T: float) -> float:
        return per_radiance * float(band.band_radiance(T))

    T = np.asarray(temperatures_K, float)
    cold = float(T.min())
    if electrons(cold) >= floor:
        return
    lo, hi = cold, 6000.0  # the coldest visible set-point: bisection on the monotone signal
    if electrons(hi) < floor:
        seen = "no blackbody below 6000 K is seen"
    else:
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if electrons(mid) < floor else (lo, mid)
        seen = f"it sees set-points from {hi - offset:.4g} {unit}"
    raise ValueError(
        f"{where} = {[round(float(t) - offset, 6) for t in T]} {unit}: {cold - offset:.6g} {unit} gives camera "
        f"{camera.name!r} band {band.name!r} {electrons(cold):.3g} e- at the longest exposure "
        f"({LONGEST_EXPOSURE_S:g} s), below its noise floor ({floor:g} e- read noise): {seen}"
    )


def check_calibration_setpoints(lists: list[SetpointList], where: str, cameras: dict[str, Any] | None = None) -> None:
    """ValueError (one line) when one of a case's set-point ``lists`` is too short for one of its models (recon's
    own minimum, :func:`fit_refusal`) or a set-point lies below a camera's noise floor (:func:`check_setpoint_signal`);
    ``cameras``: the built cameras each list is seen by (name → camera), checked for the signal."""
    for sp in lists:
        key, unit, offset, values, models = sp.key, sp.unit, sp.offset_K, list(sp.values), sp.models
        w = f"{where}.params.{key}"
        T = np.asarray(values, float) + offset
        for cam in (cameras or {}).values():
            check_setpoint_signal(cam, T, w, unit, offset)
        refusals = {m: fit_refusal(m, dict(o), T) for m, o in sorted(models, key=str)}
        refused = {m: r for m, r in refusals.items() if r is not None}
        if refused:
            raise ValueError(
                f"{w} = {values} {unit}: {len(values)} set-point(s) are too few for calibration model(s) "
                + "; ".join(f"{m!r} ({r})" for m, r in refused.items())
            )


def case_cameras(params: dict[str, Any], scene: str | None, base: str | Path) -> dict[str, Any]:
    """The built cameras a case calibrates (name → camera): its ``camera``/``cameras`` tables (those its pipelines
    name), or the ``scene``'s own (a plates case's ``camera_name``, else all of them); nothing is rendered."""
    from pyrosynth.sim.cameras.factory import camera_from_dict

    if "cameras" in params:
        used = {pipe.get("camera") for pipe in params.get("pipelines", [])}
        return {t["name"]: camera_from_dict(t, "camera", base) for t in params["cameras"] if t.get("name") in used}
    if "camera" in params:
        cam = camera_from_dict(params["camera"], "camera", base)
        return {cam.name: cam}
    if scene is None:
        return {}
    name = params.get("camera_name")
    return {c.name: c for c in _scene_cameras(scene) if name is None or c.name == name}


_SCENE_CAMERAS: dict[tuple[str, int], tuple[Any, ...]] = {}


def _scene_cameras(scene: str) -> tuple[Any, ...]:
    """The cameras of a scene (its first member; built once per file version: an ablation checks many settings)."""
    from pyrosynth.scenes.resources import preset_path
    from pyrosynth.validation.cases.harness import build, load_doc

    path = preset_path(scene[7:]) if scene.startswith("preset:") else Path(scene)
    key = (str(Path(path).resolve()), Path(path).stat().st_mtime_ns)
    if key not in _SCENE_CAMERAS:
        doc, folder = load_doc(scene)
        _SCENE_CAMERAS[key] = build({k: v for k, v in doc.items() if k != "series"}, folder).cameras
    return _SCENE_CAMERAS[key]
