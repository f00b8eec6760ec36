"""The case runners a suite can name: each renders, reconstructs and scores one experiment."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from pyrosynth.validation.case import Case, CaseResult
from pyrosynth.validation.cases.blackbody import run_blackbody_setpoints, run_calibration_models
from pyrosynth.validation.cases.flames import run_candle_ratio, run_soot_ratio_bias
from pyrosynth.validation.cases.plates import run_grey_plates_ratio, run_plates_angle
from pyrosynth.validation.cases.plenoptic import run_plenoptic_calibration
from pyrosynth.validation.cases.response import run_lightfield_table1
from pyrosynth.validation.cases.stereo import run_plates_stereo_3d
from pyrosynth.validation.cases.tomography import run_flame_tomography

__all__ = ["RUNNERS", "run_case"]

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


def run_case(case: Case, workdir: Path) -> CaseResult:
    """Run one case with its runner."""
    return RUNNERS[case.runner](case, workdir)
