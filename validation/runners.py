"""The case runners a suite can name: each renders, reconstructs and scores one experiment."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from pyrosynth.validation.calibration_params import SetpointList, case_cameras, check_calibration_setpoints
from pyrosynth.validation.case import Case, CaseResult
from pyrosynth.validation.case_params import case_scene
from pyrosynth.validation.cases.blackbody import (
    check_calibration_models,
    run_blackbody_setpoints,
    run_calibration_models,
    setpoint_lists_blackbody,
    setpoint_lists_models,
)
from pyrosynth.validation.cases.flames import run_candle_ratio, run_soot_ratio_bias, setpoint_lists_cavity
from pyrosynth.validation.cases.grey_plates import run_grey_plates_ratio
from pyrosynth.validation.cases.plates import check_emissivity_error, run_plates_angle, setpoint_lists_plates
from pyrosynth.validation.cases.plenoptic import run_plenoptic_calibration
from pyrosynth.validation.cases.response import run_lightfield_table1
from pyrosynth.validation.cases.stereo import run_plates_stereo_3d
from pyrosynth.validation.cases.tomography import run_flame_tomography, setpoint_lists_tomography

__all__ = ["RUNNERS", "PARAM_CHECKS", "CALIBRATION_SETPOINTS", "run_case", "check_runner_params"]

#: Runner name -> ``function(case, workdir) -> CaseResult``.
RUNNERS: dict[str, Callable[[Case, Path], CaseResult]] = {
    "blackbody_setpoints": run_blackbody_setpoints,
    "calibration_models": run_calibration_models,
    "plates_angle": run_plates_angle,
    "grey_plates_ratio": run_grey_plates_ratio,
    "candle_ratio": run_candle_ratio,
    "soot_ratio_bias": run_soot_ratio_bias,
    "plates_stereo_3d": run_plates_stereo_3d,
    "lightfield_table1": run_lightfield_table1,
    "plenoptic_calibration": run_plenoptic_calibration,
    "flame_tomography": run_flame_tomography,
}


#: Runner name -> a check of a case's params as a whole, run when a suite or an ablation setting loads, after the
#: per-key checks of :mod:`pyrosynth.validation.case_params`: what needs the case's scene built.
PARAM_CHECKS: dict[str, Callable[[dict, str], None]] = {
    "plates_angle": check_emissivity_error,  # ε(1 + emissivity_error) <= 1 for every plate
    "calibration_models": check_calibration_models,  # expect_best compared; set-points outnumber coefficients
}

#: Runner name -> ``function(params) -> [SetpointList]``: the blackbody set-point lists a case's params give and the
#: models (with their fit options) the runner fits to each, declared beside the code that fits them; checked when
#: a suite or an ablation setting loads (:mod:`pyrosynth.validation.calibration_params`: enough set-points for
#: every model, each above the camera's noise floor).
CALIBRATION_SETPOINTS: dict[str, Callable[[dict], list[SetpointList]]] = {
    "blackbody_setpoints": setpoint_lists_blackbody,
    "calibration_models": setpoint_lists_models,
    "plates_angle": setpoint_lists_plates,
    "plates_stereo_3d": setpoint_lists_plates,
    "grey_plates_ratio": setpoint_lists_cavity,
    "soot_ratio_bias": setpoint_lists_cavity,
    "candle_ratio": setpoint_lists_cavity,
    "flame_tomography": setpoint_lists_tomography,
}


def check_runner_params(runner: str, params: dict, where: str) -> None:
    """ValueError (one line) when ``params`` fail their runner's whole-case check (:data:`PARAM_CHECKS`) or their
    calibration set-points are unusable (:data:`CALIBRATION_SETPOINTS`); run after
    :func:`pyrosynth.validation.case_params.check_case_params`."""
    declared = CALIBRATION_SETPOINTS.get(runner)
    lists = declared(params) if declared is not None else []
    if lists:
        scene, base = case_scene(runner, params)
        check_calibration_setpoints(lists, where, case_cameras(params, scene, base))
    check = PARAM_CHECKS.get(runner)
    if check is not None:
        check(params, where)


def run_case(case: Case, workdir: Path) -> CaseResult:
    """Run one case with its runner."""
    return RUNNERS[case.runner](case, workdir)
