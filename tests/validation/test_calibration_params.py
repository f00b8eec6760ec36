"""Calibration set-points checked before anything renders (validation/calibration_params.py).

Oracles: recon's fits themselves (the minimum each states in its refusal), a plugin model with a minimum no table
knows, and the camera's signal at the longest exposure, monotone in temperature.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from pyrosynth.recon.registry import CalibrationModelInfo
from pyrosynth.validation.calibration_params import check_setpoint_signal, fit_refusal
from pyrosynth.validation.plugins import extensions
from pyrosynth.validation.suite import load_suite


def _setpoints(n: int) -> np.ndarray:
    return np.linspace(1073.15, 1273.15, n)


@pytest.mark.parametrize(
    "model, options",
    [
        ("cubic_greylevel", {}),
        ("power", {}),
        ("ew2", {}),
        ("ew3", {}),
        ("band_response", {}),
        ("band_response", {"fit_offset": False}),
        ("band_response", {"fit_shift_nm": 10.0}),
        ("band_response", {"fit_offset": False, "fit_shift_nm": 10.0}),
    ],
)
def test_the_minimum_is_the_one_each_fit_states(model, options):
    """The smallest number of set-points the check accepts is the one recon's fit states when it refuses one fewer
    (one source of truth: the check has no table of minimums)."""
    n_min = next(n for n in range(1, 9) if fit_refusal(model, options, _setpoints(n)) is None)
    assert all(fit_refusal(model, options, _setpoints(n)) is None for n in range(n_min, 9))
    if n_min > 1:
        assert f"needs >= {n_min} " in fit_refusal(model, options, _setpoints(n_min - 1))


def _plugin(name: str, fit) -> CalibrationModelInfo:
    return CalibrationModelInfo(name=name, fit=fit, summary="test", reference="test", provides=("temperature",))


def test_a_plugin_models_own_minimum_and_a_refusal_that_is_not_about_the_count():
    """A model from outside the package is asked the same way: its fit's minimum (7 here) is the check's; a fit that
    refuses the set-points' values whatever their number (below 1100 K) is left to the run."""

    def needs_seven(series, channel):
        if series.size < 7:
            raise ValueError(f"the seven-point fit needs >= 7 set-points; got {series.size}")
        return object()

    def hot_only(series, channel):
        if series.temperature.min() < 1100.0:
            raise ValueError("the hot-only fit takes set-points >= 1100 K")
        return object()

    with extensions(calibration_models=[_plugin("seven", needs_seven), _plugin("hot", hot_only)]).active():
        assert fit_refusal("seven", {}, _setpoints(6)) == "the seven-point fit needs >= 7 set-points; got 6"
        assert fit_refusal("seven", {}, _setpoints(7)) is None
        assert fit_refusal("hot", {}, _setpoints(3)) is None


def test_repeated_set_points_count_once_where_the_fit_wants_distinct_ones():
    refusal = fit_refusal("band_response", {"fit_shift_nm": 10.0}, np.full(5, 1173.15))
    assert refusal is not None and "distinct set-point temperatures; got 1" in refusal
    assert fit_refusal("cubic_greylevel", {}, np.full(5, 1173.15)) is None  # recon takes them: the run judges


def _default(name: str) -> dict:
    (case,) = [c for c in load_suite("default").cases if c.name == name]
    return dict(case.params)


@pytest.mark.parametrize(
    "runner, case, key, values, message",
    [
        (
            "blackbody_setpoints",
            "blackbody_setpoints",
            "setpoints_degC",
            [900.0],
            "setpoints_degC = [900.0] degC: 1 set-point(s) are too few for calibration model(s) 'band_response' (the "
            "band-response fit needs >= 2 set-points; got 1); 'cubic_greylevel' (the cubic grey-level fit needs >= 4 "
            "set-points; got 1); 'ew3' (the degree-3 extended-wavelength fit needs >= 4 set-points; got 1)",
        ),
        (
            "plates_angle",
            "plates_angle",
            "calibration_K",
            [633.15],
            "calibration_K = [633.15] K: 1 set-point(s) are too few for calibration model(s) 'ew3' (the degree-3 "
            "extended-wavelength fit needs >= 4 set-points; got 1)",
        ),
        (
            "calibration_models",
            "calibration_models",
            "setpoints_K",
            [548.15, 598.15],
            "'power' (the power-function fit needs >= 3 set-points; got 2)",
        ),
        (
            "flame_tomography",
            "candle_tomography",
            "setpoints_degC",
            [800.0, 900.0, 1000.0],  # the fitted band shifts need two more than gain and offset
            "'band_response' (the band-response fit with fit_shift_nm needs >= 4 set-points; got 3)",
        ),
        (
            "blackbody_setpoints",
            "blackbody_setpoints",
            "setpoints_degC",
            [-200.0, -150.0, -100.0, -50.0, 0.0],
            "setpoints_degC = [-200.0, -150.0, -100.0, -50.0, 0.0] degC: -200 degC gives camera 'rgb' band 'R'",
        ),
    ],
)
def test_default_cases_with_unusable_set_points_are_refused_by_the_parameter_check(runner, case, key, values, message):
    """The suite's load checks (check_case_params, then check_runner_params with the runner's declared set-point
    lists) refuse each in one line naming the key; the case's own values pass."""
    params = _default(case)
    _load_check(runner, params, f"case {case!r}")
    with pytest.raises(ValueError, match="^" + re.escape(f"case {case!r}.params.")) as info:
        _load_check(runner, {**params, key: values}, f"case {case!r}")
    assert message in str(info.value) and "\n" not in str(info.value)


def _load_check(runner, params, where):
    """What the suite runs on a case's params when it loads (validation/suite.py)."""
    from pyrosynth.validation.case_params import check_case_params
    from pyrosynth.validation.runners import check_runner_params

    check_case_params(runner, params, where)
    check_runner_params(runner, params, where)


def test_every_runner_that_calibrates_on_set_points_declares_them():
    """Each runner whose params take a set-point list declares what it fits to it; the declarations give the models
    and options the runners fit (the cavity's offset-free fit at its own exposure, the tomography's band shift)."""
    from pyrosynth.validation.case_params import PARAMS
    from pyrosynth.validation.runners import CALIBRATION_SETPOINTS

    keys = ("setpoints_degC", "setpoints_K", "calibration_K")
    takes = {r for r, (fields, _) in PARAMS.items() if any(k in fields for k in keys)}
    assert takes == set(CALIBRATION_SETPOINTS)
    tomo = _default("candle_tomography")
    [lst] = CALIBRATION_SETPOINTS["flame_tomography"]({**tomo, "setpoints_degC": [800.0, 900.0, 900.0, 1000.0]})
    assert lst.values == (800.0, 900.0, 1000.0) and lst.offset_K == 273.15
    shift = float(tomo["fit_band_shift_nm"])
    fit_offset = () if tomo.get("calibration_exposure") != "auto" else (("fit_offset", False),)
    assert lst.models == {("band_response", tuple(sorted((("fit_shift_nm", shift), *fit_offset))))}
    [plates] = CALIBRATION_SETPOINTS["plates_angle"]({"calibration_K": [600.0, 650.0]})
    assert plates.models == {("ew3", ())}
    assert CALIBRATION_SETPOINTS["plates_angle"]({}) == []


def test_calibration_models_expects_a_compared_model_to_rank_first():
    params = _default("calibration_models")
    _load_check("calibration_models", params, "case 'm'")
    with pytest.raises(ValueError, match=r"^case 'm'.params.expect_best must be one of the compared models"):
        _load_check("calibration_models", {**params, "models": ["power", "ew2"], "expect_best": "ew3"}, "case 'm'")


def test_calibration_models_refuses_set_points_a_compared_fit_reproduces_whatever_its_worth():
    """Table 1 ranks fit residuals at the fitted set-points: eq. 13's polynomial (n = m = 4: 9 coefficients) on 8
    set-points reproduces them exactly (an independent run ranked it first at 0.0001 K against ew3's 0.07 K, its
    Table 2 error 112 K); 10 set-points leave it one residual; without the polynomial 8 are enough (ew3: 4)."""
    from pyrosynth.recon.registry import CALIBRATION_MODELS, calibration_model

    assert all(calibration_model(m).coefficient_count() is not None for m in CALIBRATION_MODELS)
    assert calibration_model("polynomial").coefficient_count() == 9
    assert calibration_model("polynomial").coefficient_count(n=2, m=1) == 4
    assert calibration_model("band_response").coefficient_count(fit_shift_nm=10.0) == 3
    with pytest.raises(ValueError, match=r"calibration model 'polynomial' has no option\(s\) \['degree'\]"):
        calibration_model("polynomial").coefficient_count(degree=3)
    params = _default("calibration_models")
    eight = [548.15 + 100.0 * k for k in range(8)]
    with pytest.raises(ValueError, match=r"^case 'm'.params.setpoints_K = .*'polynomial' fits 9 coefficients") as e:
        _load_check("calibration_models", {**params, "setpoints_K": eight}, "case 'm'")
    assert "give >= 10 set-points" in str(e.value) and "\n" not in str(e.value)
    _load_check("calibration_models", {**params, "setpoints_K": eight + [1348.15, 1448.15]}, "case 'm'")
    _load_check("calibration_models", {**params, "setpoints_K": eight, "models": ["power", "ew2", "ew3"]}, "case 'm'")


def test_the_coldest_visible_set_point_is_where_the_signal_meets_the_noise_floor():
    """Below the reported set-point the camera's first band gets less than its read noise at 10 s, above it more:
    the refusal names a temperature the check itself accepts (the signal grows with T)."""
    from pyrosynth.sim.cameras.factory import camera_from_dict

    table = _default("blackbody_setpoints")["cameras"][0]
    cam = camera_from_dict(table, "rgb")
    with pytest.raises(ValueError, match=r"it sees set-points from [0-9.]+ degC") as info:
        check_setpoint_signal(cam, np.array([73.15, 273.15]), "w", "degC", 273.15)
    coldest = float(re.search(r"from ([0-9.]+) degC", str(info.value)).group(1)) + 273.15
    check_setpoint_signal(cam, np.array([coldest * 1.002]), "w", "degC", 273.15)
    with pytest.raises(ValueError, match="below its noise floor"):
        check_setpoint_signal(cam, np.array([coldest * 0.998]), "w", "degC", 273.15)
    # the default suite's set-points lie far above it
    check_setpoint_signal(cam, np.array([1073.15]), "w", "degC", 273.15)
