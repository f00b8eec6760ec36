"""The steps of the focused plenoptic calibration, by name (issue 14: "each step is a registered function").

:data:`PLENOPTIC_STEPS` is a :class:`pyrosynth.recon.registry.Registry` of :class:`PlenopticStepInfo`; the lab
pipeline (:func:`pyrosynth.validation.plenoptic_lab.calibrate_plenoptic_lab`) calls each step through it, so a
later method joins by a new entry (``PLENOPTIC_STEPS.with_entry(...)``) and is picked by name.

=====================  ================  ==================================================================
name                   step              what
=====================  ================  ==================================================================
``centres_Sun2016``    centres           eqs. 1–2 against each micro-image's tilted plateau, a lattice fit
``corners_saddle``     corners           flat field, disparity, virtual image + OpenCV, saddle fits
``calibration_Sun2016`` calibration      eq. 16, Zhang, eqs. 17–20, then a bundle adjustment
``points_eqs5_8``      points            light-field paper eqs. 5–8 on any lattice
=====================  ================  ==================================================================
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from pyrosynth.recon._checks import ReadOnlyMapping
from pyrosynth.recon.plenoptic_calibration import calibrate_plenoptic_Sun2016
from pyrosynth.recon.plenoptic_camera import triangulate_corresponding_points
from pyrosynth.recon.plenoptic_centres import detect_micro_image_centres_Sun2016
from pyrosynth.recon.plenoptic_corners import detect_board_corners_plenoptic
from pyrosynth.recon.registry import Registry

__all__ = ["PlenopticStepInfo", "PLENOPTIC_STEPS", "STEP_KINDS"]

#: The pipeline's steps, in order.
STEP_KINDS = ("centres", "corners", "calibration", "points")


@dataclass(frozen=True, slots=True, kw_only=True)
class PlenopticStepInfo:
    """A registered step.

    Parameters
    ----------
    name : str             Registry name.
    step : str             One of :data:`STEP_KINDS`.
    function : callable    The function.
    summary : str          One line on what it does.
    reference : str        Paper and equations.
    options : mapping      Option names and their defaults.
    """

    name: str
    step: str
    function: Callable[..., Any]
    summary: str
    reference: str
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.step not in STEP_KINDS:
            raise ValueError(f"plenoptic step kind must be one of {STEP_KINDS}; got {self.step!r}")
        object.__setattr__(self, "options", ReadOnlyMapping(dict(self.options)))


#: The plenoptic calibration's steps.
PLENOPTIC_STEPS = Registry(
    "plenoptic step",
    {
        "centres_Sun2016": PlenopticStepInfo(
            name="centres_Sun2016",
            step="centres",
            function=detect_micro_image_centres_Sun2016,
            summary="micro-image centres: binarised centroids against each micro-image's tilted plateau, a lattice fit",
            reference="calibration paper eqs. 1-2",
            options={"threshold": 0.85, "tilt_model": True},
        ),
        "corners_saddle": PlenopticStepInfo(
            name="corners_saddle",
            step="corners",
            function=detect_board_corners_plenoptic,
            summary="board corners in the micro-images: disparity, virtual image, blurred-saddle fits",
            reference="calibration paper eq. 16; light-field paper eq. 5",
            options={"max_offset": 0.65, "fit_fraction": 0.85, "render_step": 2.0, "min_white_fraction": 0.3},
        ),
        "calibration_Sun2016": PlenopticStepInfo(
            name="calibration_Sun2016",
            step="calibration",
            function=calibrate_plenoptic_Sun2016,
            summary="modified Zhang calibration (closed form), then a bundle adjustment with the thin-lens model",
            reference="calibration paper eqs. 5-20",
            options={"max_residual_px": 1.0},
        ),
        "points_eqs5_8": PlenopticStepInfo(
            name="points_eqs5_8",
            step="points",
            function=triangulate_corresponding_points,
            summary="a point from its corresponding image points: disparity, virtual point, main-lens conjugate",
            reference="light-field paper eqs. 5-8",
        ),
    },
)
