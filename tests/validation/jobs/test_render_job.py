"""The render job (:mod:`pyrosynth.validation.jobs.render`): what it refuses to publish."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.scenes.scene_file import read_toml
from pyrosynth.sim.mitsuba.scene import parse_scene
from pyrosynth.validation.jobs.render import render_scene

SCENE = """
name = "t"
[render]
spp = 1
[[camera]]
name = "nir"
bands = "ingaas"
resolution = [8, 6]
fov_deg = 20.0
position = [0.0, -0.5, 0.0]
look_at = [0.0, 0.0, 0.0]
[[plate]]
name = "p"
center = [0.0, 0.0, 0.0]
size = [0.4, 0.4]
temperature = 1000.0
material = { type = "grey", emissivity = 0.5 }
"""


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
