"""Checks of a validation case's ``params`` before anything renders.

Every runner of :data:`pyrosynth.validation.runners.RUNNERS` declares here the parameters it reads,
each with its kind, unit and range, so that a suite or ablation file with an unknown key,
a value out of range, a camera that cannot be built or a method that does not exist fails
at load time with one line naming the case, the key, the value and the unit (exit status
2 on the command line) instead of failing as a case at run time.  The checks are those of
:mod:`pyrosynth.scenes.checks`: a value of the wrong kind is a TypeError, a bad value a ValueError.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from pyrosynth.scenes import checks
from pyrosynth.scenes.checks import InputTypeError, check_keys, prefixed

__all__ = ["check_case_params", "case_scene", "param_unit", "PARAMS", "DEFAULT_SCENES"]

#: A parameter check: ``check(value, where)`` raises TypeError or ValueError naming ``where``.
Check = Callable[[Any, str], None]


def number(
    unit: str, lo: float | None = None, hi: float | None = None, *, lo_open: bool = True, hi_open: bool = False
) -> Check:
    """A finite number in the interval (lo, hi] [``unit``] (ends open or closed as given; None = unbounded)."""

    def check(v: Any, where: str) -> None:
        checks.number(v, where, unit, low=lo, high=hi, low_open=lo_open, high_open=hi_open)

    check.unit = unit  # type: ignore[attr-defined]  # read by ablation plots (axis labels)
    return check


def numbers(
    unit: str, lo: float | None = None, hi: float | None = None, *, lo_open: bool = True, hi_open: bool = False
) -> Check:
    """A non-empty list of such numbers."""

    def check(v: Any, where: str) -> None:
        checks.vector(v, where, unit, None, low=lo, high=hi, low_open=lo_open, high_open=hi_open)

    check.unit = unit  # type: ignore[attr-defined]
    return check


def integer(lo: int, hi: int | None = None, unit: str = "-") -> Check:
    """An integer in [lo, hi] [``unit``] (None = unbounded)."""

    def check(v: Any, where: str) -> None:
        checks.number(v, where, unit, integer=True, low=lo, high=hi)

    check.unit = unit  # type: ignore[attr-defined]
    return check


def pair_of_integers(lo: int, unit: str) -> Check:
    """Two integers >= lo [``unit``] (a sensor window, a board's inner-corner count)."""

    def check(v: Any, where: str) -> None:
        checks.vector(v, where, unit, 2, integer=True, low=lo)

    check.unit = unit  # type: ignore[attr-defined]
    return check


def boolean(v: Any, where: str) -> None:
    checks.boolean(v, where)


def text(v: Any, where: str) -> None:
    checks.text(v, where)


def choice(*options: str) -> Check:
    def check(v: Any, where: str) -> None:
        checks.choice(v, where, options)

    return check


def scene_ref(v: Any, where: str) -> None:
    """``"preset:<name>"`` of a shipped preset, or the path of a scene file."""
    from pyrosynth.validation.cases.harness import load_doc

    text(v, where)
    try:
        with prefixed(where):
            load_doc(v)
    except FileNotFoundError as exc:  # a missing scene is a bad value of this key
        raise ValueError(f"{where}: {exc}") from None


def camera(v: Any, where: str, base_dir: str | Path = ".") -> None:
    """A camera table as in a scene file (built here, sensor included, without rendering); relative file
    paths in it (``bands``, ``filter``) start from ``base_dir``, as when the case builds its scene."""
    from pyrosynth.sim.cameras.factory import camera_from_dict

    try:
        camera_from_dict(v, where, base_dir)
    except FileNotFoundError as exc:
        raise ValueError(f"{where}: {exc}") from None


def cameras(v: Any, where: str, base_dir: str | Path = ".") -> None:
    _nonempty_list(v, where, "camera tables")
    for i, c in enumerate(v):
        camera(c, f"{where}[{i}]", base_dir)


def render(v: Any, where: str) -> None:
    """A ``[render]`` table."""
    from pyrosynth.sim.mitsuba.scene import render_settings

    if not isinstance(v, dict):
        raise InputTypeError(f"{where} must be a table; got {v!r}")
    with prefixed(where):
        render_settings(v)


def _nonempty_list(v: Any, where: str, what: str) -> None:
    if not isinstance(v, list):
        raise InputTypeError(f"{where} must be a non-empty list of {what}; got {v!r}")
    if not v:
        raise ValueError(f"{where} must be a non-empty list of {what}; got []")


def points(v: Any, where: str) -> None:
    """A list of [x, y, z] points [m]."""
    if not isinstance(v, list):
        raise InputTypeError(f"{where} must be a list of [x, y, z] points [m]; got {v!r}")
    for i, p in enumerate(v):
        checks.vector(p, f"{where}[{i}]", "m")


def calibration_model(v: Any, where: str) -> None:
    from pyrosynth.recon.registry import CALIBRATION_MODELS, active

    checks.choice(v, where, active(CALIBRATION_MODELS).names())


def calibration_models(v: Any, where: str) -> None:
    _nonempty_list(v, where, "calibration model names")
    for i, m in enumerate(v):
        calibration_model(m, f"{where}[{i}]")


def _table(v: Any, where: str, fields: dict[str, Check], required: set[str]) -> None:
    check_keys(v, set(fields), where, required)
    for k, c in fields.items():
        if k in v:
            c(v[k], f"{where}.{k}")


def pipelines(*, camera_key: bool, soot: bool = False) -> Check:
    """A non-empty list of ``{calibration, method, group, options, ...}`` tables checked against recon's registries."""
    from pyrosynth.recon.registry import METHODS, active

    def method(v: Any, where: str) -> None:
        checks.choice(v, where, active(METHODS).names())

    fields: dict[str, Check] = {
        "calibration": calibration_model,
        "method": method,
        "group": text,
        "options": lambda v, w: None,
        "channels": lambda v, w: None,
        "check_spread": boolean,
    }
    if camera_key:
        fields["camera"] = text

    def check(v: Any, where: str) -> None:
        _nonempty_list(v, where, "pipeline tables")
        for i, pipe in enumerate(v):
            w = f"{where}[{i}]"
            _table(pipe, w, fields, {"calibration", "method", "group"} | ({"camera"} if camera_key else set()))
            options = pipe.get("options", {})
            if not isinstance(options, dict):
                raise InputTypeError(f"{w}.options must be a table; got {options!r}")
            if options.get("alpha") == "assumed":  # the lab's assumed soot α (validation.knowledge), a number
                if not soot:
                    raise ValueError(
                        f"{w}.options.alpha: 'assumed' (the lab's soot α) needs a case with soot; give a number"
                    )
                options = {**options, "alpha": 1.0}
            try:
                active(METHODS).check_options(pipe["method"], options)
            except ValueError as exc:
                raise ValueError(f"{w}.options: {exc}") from None

    return check


def readouts(v: Any, where: str) -> None:
    _nonempty_list(v, where, "readout tables")
    for i, r in enumerate(v):
        _table(
            r,
            f"{where}[{i}]",
            {"label": lambda x, w: None, "bayer": choice("none", "RGGB"), "informational": boolean},
            set(),
        )


def knowledge(v: Any, where: str) -> None:
    """A ``knowledge`` table: the deviation sizes of :class:`pyrosynth.validation.knowledge.LabKnowledge`."""
    from pyrosynth.validation.knowledge import LabKnowledge

    if not isinstance(v, dict):
        raise InputTypeError(f"{where} must be a table; got {v!r}")
    with prefixed(where):
        LabKnowledge.from_params(v)


def stereo_matcher(v: Any, where: str) -> None:
    from pyrosynth.recon.registry import active
    from pyrosynth.recon.stereo_pipeline import STEREO_MATCHERS

    checks.choice(v, where, active(STEREO_MATCHERS).names())


_COMMON: dict[str, Check] = {"seed": integer(0), "knowledge": knowledge}
_CALIBRATOR_EPS = number("-", 0.0, 1.0)
_LEVEL = number("of the ADC range", 0.0, 1.0, hi_open=True)
_FRAMES = integer(1, unit="frames")
#: What pyrosynth.validation.cases.flames.calibrate_on_cavity reads (the cavity set-point series a lab records).
_CAVITY: dict[str, Check] = {
    "calibration_scene": scene_ref,
    "setpoints_degC": numbers("degC", -273.15),
    "calibration_frames": _FRAMES,
    "calibration_exposure": choice("measurement", "auto"),
    "calibration_level": _LEVEL,
}


def _tomography_grid(v: Any, where: str) -> None:
    if not isinstance(v, dict):
        raise InputTypeError(f"{where} must be a table {{bounds_min, bounds_max [m], shape [nz, ny, nx]}}; got {v!r}")
    check_keys(v, {"bounds_min", "bounds_max", "shape"}, where, {"bounds_min", "bounds_max", "shape"})
    lo = checks.vector(v["bounds_min"], f"{where}.bounds_min", "m", 3)
    hi = checks.vector(v["bounds_max"], f"{where}.bounds_max", "m", 3)
    if not all(b > a for a, b in zip(lo, hi)):
        raise ValueError(f"{where}.bounds_max must exceed bounds_min on every axis [m]; got {list(lo)}, {list(hi)}")
    checks.vector(v["shape"], f"{where}.shape (nz, ny, nx)", "voxels", 3, integer=True, low=1, high=512)


def _true_matrix(v: Any, where: str) -> None:
    if not isinstance(v, dict):
        raise InputTypeError(f"{where} must be a table {{pixel_samples, lens_samples}}; got {v!r}")
    check_keys(v, {"pixel_samples", "lens_samples"}, where, set())
    for k, hi in (("pixel_samples", 8), ("lens_samples", 16)):
        if k in v:
            checks.number(v[k], f"{where}.{k}", "points per edge", integer=True, low=1, high=hi)


def _tomography_solver(v: Any, where: str) -> None:
    """A tomography solver's name: a built-in one or one a plugin registered (the registry in use)."""
    from pyrosynth.recon.registry import active
    from pyrosynth.recon.tomography_solvers import SOLVERS

    checks.choice(v, where, active(SOLVERS).names())


def _solver_options(v: Any, where: str) -> None:
    if not isinstance(v, dict):
        raise InputTypeError(f"{where} must be a table of the solver's options; got {v!r}")


def _paper_poses(v: Any, where: str) -> None:
    """true, false, or a list of indices into the preset's four poses."""
    if isinstance(v, bool):
        return
    checks.vector(v, where, "pose index", None, integer=True, low=0, high=3)


def _step_options(v: Any, where: str) -> None:
    """Step kind → options of that kind's default step (their values are checked by the step when it runs)."""
    from pyrosynth.validation.plenoptic_lab import DEFAULT_STEPS, check_step_options

    if not isinstance(v, dict) or not all(isinstance(o, dict) for o in v.values()):
        raise InputTypeError(f"{where} must be a table of step kind → table of options; got {v!r}")
    check_step_options(v, DEFAULT_STEPS, where)


def _sensor_overrides(v: Any, where: str) -> None:
    if not isinstance(v, dict):
        raise InputTypeError(f"{where} must be a table of sensor fields; got {v!r}")


#: Runner name → the scene its cases build when ``params`` names none (camera files resolve from its folder).
DEFAULT_SCENES = {
    "plates_stereo_3d": "preset:plates_stereo_3d",
    "blackbody_setpoints": "preset:blackbody_calibration",
    "plates_angle": "preset:plates_stereo_nir",
    "candle_ratio": "preset:candle_lightfield",
    "lightfield_table1": "preset:blackbody_calibration",
    "plenoptic_calibration": "preset:checkerboard_poses",
    "flame_tomography": "preset:candle_lightfield",
}

#: The plenoptic calibration sessions' parameters (``plenoptic_calibration``; ``calibration_session`` of a
#: tomography case).
_BOARD_SESSION: dict[str, Check] = {
    "distance": number("m", 0.0, 10.0),
    "inner_corners": pair_of_integers(2, "-"),
    "square_size": number("m", 0.0, 0.1),
    "board_margin": number("m", 0.0, 0.1, lo_open=False),
    "white_spp": integer(1, unit="spp"),
    "board_spp": integer(1, unit="spp"),
    "white_frames": _FRAMES,
    "board_frames": _FRAMES,
    "white_levels": numbers("of the ADC range", 0.0, 1.0, hi_open=True),
    "paper_poses": _paper_poses,
    "random_poses": integer(0, 50, unit="poses"),
    "depth_fraction": number("-", 0.0, 0.5, lo_open=False),
    "shift_fraction": number("-", 0.0, 0.5, lo_open=False),
    "tilt_deg": lambda v, where: checks.vector(v, where, "deg", 2, low=0.0, high=80.0),
    "depth_strata": boolean,
    "white_stop_fraction": number("of the stop's diameter", 0.3, 1.0, lo_open=False),
    "step_options": _step_options,
    "registration_distance": number("m", 0.0, 10.0),
}


def _calibration_session(v: Any, where: str) -> None:
    if not isinstance(v, dict):
        raise InputTypeError(f"{where} must be a table of the calibration sessions' parameters; got {v!r}")
    _table(
        v,
        where,
        {
            **_BOARD_SESSION,
            "binning": integer(1, 64, unit="native px per read-out px"),
            "window": pair_of_integers(1, "px"),
            "sensor": _sensor_overrides,
        },
        set(),
    )


#: Runner name → (parameters it reads → check, required parameters).
PARAMS: dict[str, tuple[dict[str, Check], set[str]]] = {
    "blackbody_setpoints": (
        {
            "scene": scene_ref,
            "cameras": cameras,
            "render": render,
            "setpoints_degC": numbers("degC", -273.15),
            "test_degC": numbers("degC", -273.15),
            "noise": boolean,
            "frames": _FRAMES,
            "level": _LEVEL,
            "target": text,
            "noise_free_adc_bits": integer(1, 24, "bit"),
            "pipelines": pipelines(camera_key=True),
        },
        {"cameras", "setpoints_degC", "pipelines"},
    ),
    "calibration_models": (
        {
            "camera": camera,
            "distance": number("m", 0.0),
            "size": number("m", 0.0),
            "spp": integer(1, unit="samples per pixel"),
            "setpoints_K": numbers("K", 0.0),
            "frames": _FRAMES,
            "level": _LEVEL,
            "levels": numbers("of the ADC range", 0.0, 1.0, hi_open=True),
            "models": calibration_models,
            "expect_best": calibration_model,
            "calibrator_emissivity": _CALIBRATOR_EPS,
        },
        {"camera", "setpoints_K"},
    ),
    "plates_angle": (
        {
            "scene": scene_ref,
            "camera": camera,
            "camera_name": text,
            "render": render,
            "calibration_K": numbers("K", 0.0),
            "calibration_model": calibration_model,
            "calibration_spp": integer(1, unit="samples per pixel"),
            "frames": _FRAMES,
            "level": _LEVEL,
            "emissivity_error": number("(relative)", -1.0, 1.0, hi_open=True),
            "corrected_max_angle_deg": number("deg", 0.0, 90.0, lo_open=False, hi_open=True),
            "calibrator_emissivity": _CALIBRATOR_EPS,
        },
        {"calibration_K"},
    ),
    "grey_plates_ratio": (
        {
            "camera": camera,
            "render": render,
            "temperature": number("K", 0.0),
            "emissivities": numbers("-", 0.0, 1.0),
            "max_spread_pct": number("%", 0.0),
            "frames": _FRAMES,
            "pipelines": pipelines(camera_key=False),
            **_CAVITY,
        },
        {"camera", "temperature", "emissivities", "pipelines"},
    ),
    "soot_ratio_bias": (
        {
            "camera": camera,
            "render": render,
            "temperature": number("K", 0.0),
            "alpha": number("-", 0.0, 4.0, lo_open=False),
            "soot_volume_fraction": number("-", 0.0, 1e-3),
            "thickness": number("m", 0.0, 10.0),
            "pipelines": pipelines(camera_key=False, soot=True),
            **_CAVITY,
        },
        {"camera", "temperature", "alpha", "soot_volume_fraction", "thickness", "pipelines"},
    ),
    "candle_ratio": (
        {
            "scene": scene_ref,
            "camera": camera,
            "render": render,
            **_CAVITY,
            "frames": _FRAMES,
            "level": _LEVEL,
            "min_emission_fraction": number("-", 0.0, 1.0, lo_open=False, hi_open=True),
            "probes": points,
            "readouts": readouts,
            "pipelines": pipelines(camera_key=False, soot=True),
        },
        {"camera", "pipelines"},
    ),
    "plates_stereo_3d": (
        {
            "scene": scene_ref,
            "render": render,
            "angles_deg": numbers("deg", 0.0, 90.0, lo_open=False, hi_open=True),
            "calibration_poses": integer(3, unit="poses"),
            "checkerboard_spp": integer(1, unit="spp"),
            "checkerboard_frames": _FRAMES,
            "calibration_K": numbers("K", 0.0),
            "calibration_model": calibration_model,
            "calibrator_emissivity": number("-", 0.0, 1.0),
            "level": _LEVEL,
            "speckle_frames": integer(2, unit="frames"),
            "thermal_frames": _FRAMES,
            "speckle_integration_time_s": number("s", 0.0, 10.0),
            "board_integration_time_s": number("s", 0.0, 10.0),
            "read_noise_e": number("e-", 0.0, lo_open=False),
            "match_on": choice("speckle", "thermal"),
            "matcher": stereo_matcher,
            "normal_radius_mm": number("mm", 0.0, 100.0),
            "corrected_max_angle_deg": number("deg", 0.0, 90.0, lo_open=False, hi_open=True),
            "sparse_check": boolean,
            "erode_px": integer(0, 10, unit="px"),
        },
        set(),
    ),
    "lightfield_table1": (
        {
            "scene": scene_ref,
            "camera": camera,
            "render": render,
            "test_degC": numbers("degC", -273.15),
            "frames": _FRAMES,
        },
        {"camera"},
    ),
    "plenoptic_calibration": (
        {
            "scene": scene_ref,
            "camera": camera,
            "crop": pair_of_integers(1, "px"),
            **_BOARD_SESSION,
        },
        set(),
    ),
    "flame_tomography": (
        {
            "scene": scene_ref,
            "camera": camera,
            "second_view": camera,
            "render": render,
            "grid": _tomography_grid,
            "truth_supersample": integer(1, 8, unit="points per voxel edge"),
            "true_matrix": _true_matrix,
            "solver": _tomography_solver,
            "solver_options": _solver_options,
            "rays_per_pixel": integer(1, 64, unit="rays"),
            "white_spp": integer(1, unit="spp"),
            "min_white_fraction": number("of the white plateau", 0.0, 1.0, hi_open=True),
            "min_emission_fraction": number("of the peak emission", 0.0, 1.0, hi_open=True),
            "recon_emission_fraction": number("of the peak emission", 0.0, 1.0, hi_open=True),
            "probes": points,
            "phantom_m": lambda v, where: checks.vector(v, where, "m", 3),
            "phantom_solver_options": _solver_options,
            "calibration": choice("standin", "recon", "true"),
            "calibration_session": _calibration_session,
            "fit_band_shift_nm": number("nm", 0.0, 50.0),
            "frames": _FRAMES,
            "level": _LEVEL,
            **_CAVITY,
        },
        {"camera", "grid"},
    ),
}


def param_unit(runner: str, key: str) -> str:
    """The unit of a case parameter by its dotted path ("" when it has none recorded): a top-level parameter's
    declared unit, a lab-knowledge setting's, or a camera sensor field's."""
    from pyrosynth.validation.knowledge import FIXED_KEYS, KNOWLEDGE_KEYS

    parts = key.split(".")
    if len(parts) == 1:
        return getattr({**_COMMON, **PARAMS[runner][0]}.get(key), "unit", "")
    if parts[0] == "knowledge":
        return {**KNOWLEDGE_KEYS, **FIXED_KEYS}.get(parts[-1], "")
    if len(parts) >= 2 and parts[-2] == "sensor":  # the units a sensor records about itself
        from pyrosynth.sim.sensor.presets import SENSOR_PRESETS, sensor_preset

        return sensor_preset(next(iter(SENSOR_PRESETS))).to_dict()["units"].get(parts[-1], "")
    return ""


def check_cavity_exposure(params: dict[str, Any], where: str) -> None:
    """ValueError (one line naming ``where``) unless the cavity series' exposure parameters go together:
    ``calibration_level`` only with ``calibration_exposure = "auto"``, and "auto" only for pipelines that all
    calibrate the linear ``band_response`` model (its exposure is carried to the measurement's by t; the other
    models map grey levels at one exposure).  The case check and the calibration itself both call it."""
    if "calibration_level" in params and params.get("calibration_exposure") != "auto":
        raise ValueError(
            f"{where}.calibration_level sets the cavity's own auto-exposure: it needs calibration_exposure = 'auto' "
            f"(the series is at the measurement's exposure); got calibration_level = {params['calibration_level']!r}"
        )
    if params.get("calibration_exposure") == "auto" and "pipelines" in params:
        other = sorted({p["calibration"] for p in params["pipelines"]} - {"band_response"})
        if other:
            raise ValueError(
                f"{where}.calibration_exposure = 'auto' calibrates the linear band_response model only (the "
                f"cavity's exposure is carried to the measurement's by t); the pipelines also ask for {other}"
            )


def check_case_params(runner: str, params: dict[str, Any], where: str) -> None:
    """TypeError or ValueError (one line naming ``where``, the key, value and unit) unless ``params`` suit ``runner``."""
    fields, required = PARAMS[runner]
    fields = {**_COMMON, **fields}
    check_keys(params, set(fields), f"{where}.params", required)
    for key, check in fields.items():
        if key in params and check not in (camera, cameras):
            check(params[key], f"{where}.params.{key}")
    scene, base = case_scene(runner, params)
    for key, check in fields.items():
        if key in params and check in (camera, cameras):
            check(params[key], f"{where}.params.{key}", base)
    check_cavity_exposure(params, f"{where}.params")
    _check_band_shift(params, where, scene, base)


def case_scene(runner: str, params: dict[str, Any]) -> tuple[str | None, str | Path]:
    """The scene a case of ``runner`` builds (its ``scene``, else :data:`DEFAULT_SCENES`; None: no scene) and the
    folder its camera files resolve from."""
    scene = params.get("scene", DEFAULT_SCENES.get(runner))
    if scene is None:
        return None, "."
    from pyrosynth.validation.cases.harness import load_doc

    return scene, load_doc(scene)[1]


def _check_band_shift(params: dict[str, Any], where: str, scene: str | None, base: Any) -> None:
    """A fixed data-sheet band shift within each band's FWHM of every camera the case calibrates
    (:func:`pyrosynth.validation.knowledge.check_band_shift`): needs the cameras built."""
    shift = (params.get("knowledge") or {}).get("band_shift_nm")
    if shift is None:
        return
    from pyrosynth.validation.calibration_params import case_cameras
    from pyrosynth.validation.knowledge import check_band_shift

    for cam in case_cameras(params, scene, base).values():
        check_band_shift(shift, cam.bands.channels, f"{where}.params.knowledge.band_shift_nm", cam.name)
