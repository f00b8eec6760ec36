"""Cameras from scene-file tables (``[[camera]]``), dispatched on ``model``."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from pyrosynth.scenes.checks import InputTypeError, choice
from pyrosynth.sim.cameras.opencv import opencv_camera_from_dict
from pyrosynth.sim.cameras.pinhole import pinhole_from_dict
from pyrosynth.sim.plenoptic.camera import plenoptic_from_dict

__all__ = ["CAMERA_MODELS", "camera_from_dict"]

#: Camera model name -> the function that reads its scene-file table ``(table, where, base_dir)``.
CAMERA_MODELS: dict[str, Callable[..., Any]] = {
    "pinhole": pinhole_from_dict,
    "opencv": opencv_camera_from_dict,
    "plenoptic": plenoptic_from_dict,
}


def camera_from_dict(t: dict[str, Any], where: str, base_dir: str | Path = ".") -> Any:
    """A camera from its scene-file table (``[[camera]]``), dispatched on ``model`` (default ``pinhole``).

    Every camera object provides ``name``, ``bands``, ``resolution``, ``to_dict()``,
    ``mitsuba_dict()``, ``scaled(factor)`` and ``extra_products(context)``.
    """
    if not isinstance(t, dict):
        raise InputTypeError(f"{where} must be a table; got {type(t).__name__}")
    model = choice(t.get("model", "pinhole"), f"{where}.model", sorted(CAMERA_MODELS))
    return CAMERA_MODELS[model](t, where, base_dir)
