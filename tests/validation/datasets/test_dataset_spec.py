"""Dataset specs: expansion, seeds, validation before rendering."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.validation.datasets.spec import load_dataset_spec, sample_seed

BASE = """
[dataset]
name = "t"
base_scene = "preset:blackbody_plate"
root_seed = 5
samples_per_point = 2
{extra}
[[sweep]]
key = "plate.blackbody.temperature"
values = [900.0, 1000.0, 1100.0]
[[sweep]]
key = "plate.blackbody.material.emissivity"
uniform = [0.5, 1.0]
"""


def write(tmp_path, text):
    p = tmp_path / "spec.toml"
    p.write_text(text)
    return p


def test_expansion_and_seeds(tmp_path):
    spec = load_dataset_spec(write(tmp_path, BASE.format(extra="")))
    assert len(spec.samples) == 6
    temps = [s.params["plate.blackbody.temperature"] for s in spec.samples]
    assert temps == [900.0, 900.0, 1000.0, 1000.0, 1100.0, 1100.0]
    eps = [s.params["plate.blackbody.material.emissivity"] for s in spec.samples]
    assert all(0.5 <= e <= 1.0 for e in eps) and len(set(eps)) == 6
    # seeds come from SeedSequence(root, spawn_key=(i, 0)): independent of order and worker
    assert [s.seed for s in spec.samples] == [sample_seed(5, i, 0) for i in range(6)]
    rng = np.random.default_rng(np.random.SeedSequence(5, spawn_key=(3, 1)))
    assert eps[3] == rng.uniform(0.5, 1.0)
    assert spec.samples[2].scene.world.plates[0].temperature == 1000.0
    assert spec.samples[2].scene.seed == spec.samples[2].seed
    # same file, same spec hash; another root seed, another hash
    assert load_dataset_spec(write(tmp_path, BASE.format(extra=""))).spec_hash == spec.spec_hash
    other = load_dataset_spec(write(tmp_path, BASE.format(extra="").replace("root_seed = 5", "root_seed = 6")))
    assert other.spec_hash != spec.spec_hash


@pytest.mark.parametrize(
    "mutate, match",
    [
        (
            lambda t: t.replace("plate.blackbody.temperature", "plate.nosuch.temperature"),
            "does not exist in the base scene",
        ),
        (lambda t: t.replace("values = [900.0, 1000.0, 1100.0]", "values = []"), "non-empty list"),
        (lambda t: t.replace("uniform = [0.5, 1.0]", "uniform = [1.0, 0.5]"), "range is empty"),
        # a range reaching past ε = 1 is refused whatever the seed would draw
        (
            lambda t: t.replace("uniform = [0.5, 1.0]", "uniform = [0.5, 1.2]"),
            "uniform allows 1.2, which is not a valid value",
        ),
        (lambda t: t.replace("uniform = [0.5, 1.0]", "choice = [0.5, -0.1]"), "choice allows -0.1"),
        (lambda t: t.replace("[dataset]", "[dataset]\nspp = -4"), "dataset.spp must be an integer >= 1"),
        (lambda t: t.replace("[dataset]", "[dataset]\ncolour = 1"), "unknown key"),
        (
            lambda t: t.replace("values = [900.0, 1000.0, 1100.0]", "values = [900.0, -3.0]"),
            "temperature must be > 0 K",
        ),
        (lambda t: t.replace("preset:blackbody_plate", "nope.toml"), "base_scene not found"),
        (lambda t: t.replace("[dataset]", '[dataset]\nsessions = ["nosuch"]'), "unknown session"),
    ],
)
def test_bad_specs_fail_before_rendering(tmp_path, mutate, match):
    with pytest.raises((ValueError, FileNotFoundError), match=match):
        load_dataset_spec(write(tmp_path, mutate(BASE.format(extra=""))))
