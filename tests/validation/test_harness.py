"""The case harness's shared renders: a lab run and its oracle run see one render, two different scenes never."""

from __future__ import annotations

import dataclasses

import numpy as np

from pyrosynth.scenes.resources import preset_path
from pyrosynth.sim.mitsuba.scene import load_scene
from pyrosynth.validation.cases.harness import StageTimer, _scene_key


def test_render_key_covers_every_array_a_render_depends_on():
    """to_dict() only summarises a plate's temperature map (shape, range): the key hashes the array itself, so a
    map and its transpose (same summary) get different keys, and an identical scene the same key."""
    series = load_scene(preset_path("plates_stereo_nir"))
    scene = series.members[0][2]
    plate = scene.world.plates[0]
    tmap = np.linspace(600.0, 640.0, 12).reshape(3, 4)
    a = dataclasses.replace(
        scene,
        world=dataclasses.replace(
            scene.world,
            plates=(dataclasses.replace(plate, temperature_map=np.tile(tmap, (4, 3))), *scene.world.plates[1:]),
        ),
    )
    b = dataclasses.replace(
        scene,
        world=dataclasses.replace(
            scene.world,
            plates=(
                dataclasses.replace(
                    plate, temperature_map=np.tile(tmap, (4, 3)).T.copy().reshape(12, 12)[:, ::-1].copy()
                ),
                *scene.world.plates[1:],
            ),
        ),
    )
    t = StageTimer(0)
    assert _scene_key(a, t) == _scene_key(dataclasses.replace(a), t)
    assert _scene_key(a, t) != _scene_key(b, t)
    assert _scene_key(a, t) != _scene_key(a, StageTimer(1))  # the case seed enters the render seed
