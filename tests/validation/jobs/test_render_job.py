"""The render job (:mod:`pyrosynth.validation.jobs.render`): what it refuses to publish."""

from __future__ import annotations

import numpy as np
import pytest
from _cli import TINY_SCENE

from pyrosynth.scenes.scene_file import read_toml
from pyrosynth.sim.mitsuba.scene import parse_scene
from pyrosynth.validation.jobs.render import render_scene

SCENE = TINY_SCENE.replace("spp = 2", "spp = 1")


def test_non_finite_pixels_are_never_published(tmp_path, monkeypatch):
    """Issue #17: a rendered image holding inf or NaN fails the run naming camera and band; nothing is written."""
    import pyrosynth.sim.mitsuba.render as mrender

    real = mrender.render_bands

    def with_inf(*args, **kw):
        image = np.array(real(*args, **kw))
        image[0, 0, 0] = np.inf
        return image

    monkeypatch.setattr(mrender, "render_bands", with_inf)
    (tmp_path / "s.toml").write_text(SCENE)
    scene = parse_scene(read_toml(tmp_path / "s.toml", "scene file"), tmp_path)
    with pytest.raises(ValueError, match=r"^camera 'nir' band 'NIR': 1 pixel\(s\) .* NaN or infinite"):
        render_scene(scene, tmp_path / "out")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]
