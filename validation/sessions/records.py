"""What a recorded session writes besides its frames: per-state and per-shot ground truth, the true
cameras, and the lab's record of its set-up (:func:`pyrosynth.validation.sessions.recipes.record_session` lays them out)."""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from pyrosynth.scenes.ground_truth import write_ground_truth as write_world_truth
from pyrosynth.scenes.objects import World
from pyrosynth.scenes.targets import Checkerboard
from pyrosynth.sim.mitsuba.scene import Scene, mitsuba_scene_dict
from pyrosynth.validation.jobs.render import ProductContext, band_quadrature, ground_truth_extras, write_json
from pyrosynth.validation.sessions.board_poses import project_to_image

__all__ = ["world_with", "render_state", "shot_truth", "write_true_cameras", "lab_record"]


def world_with(world: World, shot: Any) -> World:
    """The world of one shot: its plate temperatures, its targets' poses, its lights."""
    T = dict(shot.plate_temperatures)
    moved = {t.name: t for t in shot.targets}
    return replace(
        world,
        plates=tuple(
            replace(p, temperature=T[p.name], temperature_map=None) if p.name in T else p for p in world.plates
        ),
        targets=tuple(moved.get(t.name, t) for t in world.targets),
        lights=tuple(light for light in world.lights if light.name not in shot.lights_off),
    )


def render_state(
    mi: Any, scene: Scene, truth_dir: Path, same_surfaces: Path | None, surface_truth: bool = True
) -> list[np.ndarray]:
    """Band radiance of every camera for one world state; writes that state's ground truth into ``truth_dir``
    (``world.json``, and with ``surface_truth`` each camera's ``ground_truth.exr``).

    The per-camera surface truth does not depend on the lights: where an earlier state had the same
    surfaces (``same_surfaces``, its truth folder) its ``ground_truth.exr`` files are copied.
    """
    from pyrosynth.sim.mitsuba.render import render_bands
    from pyrosynth.sim.truth.surface import write_ground_truth

    try:
        mscene = mi.load_dict(mitsuba_scene_dict(scene))
    except RuntimeError as exc:  # errors raised in plugin constructors arrive as RuntimeError
        raise ValueError(str(exc).strip().splitlines()[-1]) from None
    t_range = mscene.integrator().temperature_range(mscene)  # the render job's quadrature rule
    lams, extra = ground_truth_extras(scene)
    write_world_truth(scene.world, truth_dir, wavelengths=lams, extra=extra)
    images = []
    for i, cam in enumerate(scene.cameras):
        quad = band_quadrature(cam.bands, scene.render.nodes_per_band, t_range)
        images.append(render_bands(mscene, quad, spp=scene.render.spp, seed=scene.seed, sensor_index=i))
        if surface_truth and cam.ground_truth:
            (truth_dir / cam.name).mkdir()
            if same_surfaces is not None:
                shutil.copy2(same_surfaces / cam.name / "ground_truth.exr", truth_dir / cam.name / "ground_truth.exr")
            else:
                write_ground_truth(
                    ProductContext(
                        scene=scene,
                        camera=cam,
                        mitsuba_scene=mscene,
                        sensor_index=i,
                        radiance=images[-1],
                        quadrature=quad,
                        folder=truth_dir / cam.name,
                    )
                )
    return images


def shot_truth(scene: Scene, shot: Any, state: str | None) -> dict[str, Any]:
    """Ground truth of one shot: world state, targets as posed, image positions of checkerboard corners [px]."""
    world = world_with(scene.world, shot)
    points: dict[str, dict[str, Any]] = {}
    for cam in scene.cameras:
        pinhole = hasattr(cam, "camera_matrix") or hasattr(cam, "intrinsics")
        for board in (t for t in world.targets if isinstance(t, Checkerboard)):
            try:  # a plenoptic camera has no single image point per corner: its truth has its own writer
                uv = project_to_image(cam, board.corner_positions()).tolist() if pinhole else None
            except ValueError:  # corners behind the camera
                uv = None
            points.setdefault(cam.name, {})[board.name] = uv
    return {
        "state": state,
        "dark": shot.dark,
        "plate_temperatures_K": dict(shot.plate_temperatures),
        "lights_off": list(shot.lights_off),
        "targets": [t.to_dict() for t in shot.targets],
        "corner_image_points_px": points,
    }


def write_true_cameras(scene: Scene, folder: Path) -> None:
    """The cameras as they really are: camera.json, and calibration.yml / stereo.yml for ``opencv`` cameras."""
    from pyrosynth.sim.cameras.filestorage import write_filestorage
    from pyrosynth.sim.cameras.stereo_calibration import write_stereo_calibration

    for cam in scene.cameras:
        (folder / cam.name).mkdir(parents=True)
        write_json(folder / cam.name / "camera.json", cam.to_dict())
        if hasattr(cam, "calibration_entries"):
            write_filestorage(folder / cam.name / "calibration.yml", cam.calibration_entries())
        if getattr(cam, "rig", None) is not None:
            write_stereo_calibration(SimpleNamespace(folder=folder / cam.name, scene=scene), cam)


def lab_record(scene: Scene) -> dict[str, Any]:
    """What the lab knows of its set-up: camera names, formats and nominal bands; printed boards' layout."""
    cams = []
    for cam in scene.cameras:
        c = {
            "name": cam.name,
            "model": cam.model,
            "resolution_px": list(cam.resolution),
            "band_set": cam.bands.name,
            "channels": list(cam.bands.names),
        }
        rig = getattr(cam, "rig", None)
        if rig is not None:
            c["rig"] = dict(rig)
        cams.append(c)
    boards = [
        {
            "name": t.name,
            "type": t.kind,
            "inner_corners_cols_rows": list(t.inner_corners),
            "square_size_m": t.square_size,
            "corner_order": "row by row from the top-left inner corner",
        }
        for t in scene.world.targets
        if isinstance(t, Checkerboard)
    ]
    return {"cameras": cams, "checkerboards": boards}
