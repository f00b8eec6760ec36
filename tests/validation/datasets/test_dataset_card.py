"""Datasets for flames (issue 16): ``los_truth.exr`` and ``preview.png`` for every camera, ``dataset.json``'s
channels of every file kind, the dataset card ``README.md`` (YAML front matter as hubs read it), splits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from pyrosynth.sim.io.exr import read_exr
from pyrosynth.validation.datasets.card import dataset_card
from pyrosynth.validation.datasets.reader import DatasetReader
from pyrosynth.validation.datasets.runner import run_dataset
from pyrosynth.validation.datasets.spec import load_dataset_spec, split_samples
from pyrosynth.validation.datasets.writer import verify_dataset

#: A uniform grey gas box (1500 K, κ = 20 m⁻¹, 8 x 10 x 8 mm) in front of a 900 K plate, seen by a pinhole NIR
#: camera with a sensor and an OpenCV camera without one: every camera model but the plenoptic (tests/sim/truth
#: covers its principal rays), both with ground truth.
SCENE = """
name = "gas_box"
[render]
spp = 1
max_depth = 1
[[plate]]
name = "back"
center = [0.0, 0.05, 0.0]
size = [0.2, 0.2]
normal = [0.0, -1.0, 0.0]
temperature = 900.0
material = { type = "grey", emissivity = 0.8 }
[[volume]]
name = "gas"
bounds_min = [-0.004, -0.005, -0.004]
bounds_max = [0.004, 0.005, 0.004]
temperature = 1500.0
absorption = 20.0
[[camera]]
name = "nir"
bands = "ingaas"
resolution = [8, 6]
fov_deg = 6.0
position = [0.0, -0.3, 0.0]
look_at = [0.0, 0.0, 0.0]
sensor = { preset = "ingaas_xeva_like", integration_time = 2e-4 }
[[camera]]
name = "cv"
model = "opencv"
bands = "rgb_raytrix"
resolution = [8, 6]
intrinsics_px = [200.0, 200.0, 3.5, 2.5]
position = [0.0, -0.3, 0.0]
look_at = [0.0, 0.0, 0.0]
"""

SPEC = """
[dataset]
name = "gas"
description = "a grey gas box in front of a plate"
base_scene = "scene.toml"
root_seed = 3
license = "cc0-1.0"
splits = { train = 0.5, test = 0.5 }
[[sweep]]
key = "volume.gas.temperature"
values = [1400.0, 1600.0]
"""


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("card")
    (tmp / "scene.toml").write_text(SCENE)
    (tmp / "spec.toml").write_text(SPEC)
    out = tmp / "ds"
    s = run_dataset(tmp / "spec.toml", out, workers=0, progress=False, say=lambda m: None)
    assert s["failed"] == 0
    return out


def test_every_camera_writes_los_truth_and_a_preview(dataset):
    view = DatasetReader(dataset).sample(1)  # the gas at 1600 K
    for cam in ("nir", "cv"):
        folder = view.folder / cam
        assert (folder / "preview.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        ch, header = read_exr(folder / "los_truth.exr")
        bands = ["NIR"] if cam == "nir" else ["R", "G", "B"]
        assert set(ch) == {f"{q}_{b}" for q in ("temperature", "depth", "band_radiance") for b in bands}
        assert header["units"]["depth_" + bands[0]] == "m"
        T = ch[f"temperature_{bands[0]}"]
        hit = np.isfinite(T)
        assert hit.any() and not hit.all()  # the box covers the centre of the view, not its corners
        np.testing.assert_allclose(T[hit], 1600.0, rtol=1e-6)  # a uniform gas: its own temperature (float32)
        # depth: camera 0.3 m in front of the box's centre plane; a uniform slab of 10 mm, kappa 20 m^-1, along the
        # optical axis: entry at 0.295 m plus the emission-weighted distance into it (closed form)
        k, d = 20.0, 0.01
        expected = 0.295 + 1 / k - d * np.exp(-k * d) / -np.expm1(-k * d)
        centre = ch[f"depth_{bands[0]}"][2:4, 3:5]  # rays within 0.1 deg of the axis: chord d / cos ~ d
        np.testing.assert_allclose(centre, expected, rtol=1e-4)


def test_dataset_json_lists_every_file_and_channel(dataset):
    card = DatasetReader(dataset).card
    view = DatasetReader(dataset).sample(0)
    for cam in ("nir", "cv"):
        listed = card["channels"][cam]
        present = sorted(p.name for p in (view.folder / cam).iterdir() if p.name != "camera.json")
        assert sorted(f for f in listed if f not in ("model", "bands")) == present
        for name in present:
            if name.endswith(".exr"):
                channels, _ = read_exr(view.folder / cam / name)
                assert set(listed[name]) == set(channels), name
                assert all("[" in v and "]" in v for v in listed[name].values()), "every channel has a unit"


def test_dataset_card_front_matter(dataset):
    text = (dataset / "README.md").read_text()
    assert text.startswith("---\n")
    meta = yaml.safe_load(text.split("---\n")[1])
    assert meta["license"] == "cc0-1.0" and meta["pretty_name"] == "gas"
    assert "flame" in meta["tags"]
    splits = {s["name"]: s["num_examples"] for s in meta["dataset_info"]["splits"]}
    assert splits == {"train": 1, "test": 1}
    features = {f["name"]: f for f in meta["dataset_info"]["features"]}
    assert features["nir/los_truth.exr:depth_NIR"]["unit"] == "m"
    assert features["nir/raw.exr:NIR"] == {
        "name": "nir/raw.exr:NIR",
        "dtype": "uint32",
        "unit": "DN",
        "description": "raw digital numbers",
    }
    assert features["cv/ground_truth.exr:temperature"]["unit"] == "K"
    titles = [c["title"] for c in meta["citation"]]
    assert len(titles) == 2 and titles[1].startswith("3D Thermal Imaging")  # RGB bands and the InGaAs camera
    card = DatasetReader(dataset).card
    assert sorted(sum(card["splits"].values(), [])) == ["000000", "000001"]


def test_verify_checks_the_card(dataset, tmp_path):
    assert verify_dataset(dataset) == []
    readme = dataset / "README.md"
    good = readme.read_text()
    try:
        readme.write_text(good.replace("cc0-1.0", "mit"))
        assert any("README.md: differs" in p for p in verify_dataset(dataset))
    finally:
        readme.write_text(good)
    assert dataset_card(DatasetReader(dataset).card) == good  # regenerated from dataset.json alone


def test_splits_are_seeded_and_cover_every_sample():
    ids = [f"{i:06d}" for i in range(10)]
    a = split_samples(7, ids, {"train": 0.7, "val": 0.1, "test": 0.2})
    assert a == split_samples(7, ids, {"train": 0.7, "val": 0.1, "test": 0.2})
    assert [len(v) for v in a.values()] == [7, 1, 2] and sorted(sum(a.values(), [])) == ids
    assert a != split_samples(8, ids, {"train": 0.7, "val": 0.1, "test": 0.2})


@pytest.mark.parametrize(
    "splits, match",
    [
        ("{ train = 0.5, test = 0.4 }", "must sum to 1"),
        ("{ train = 1.5 }", "dataset.splits.train"),
        ("0.5", "must be a table"),
        ('{ "a b" = 0.5, test = 0.5 }', "dataset.splits name 'a b' must be letters"),  # hubs: \w+ names
        ("{ train = 0.9, test = 0.05, val = 0.05 }", r"dataset.splits.test = 0.05 of the 2 samples gives"),
    ],
)
def test_bad_splits_are_refused(tmp_path, splits, match):
    (tmp_path / "scene.toml").write_text(SCENE)
    (tmp_path / "spec.toml").write_text(SPEC.replace("{ train = 0.5, test = 0.5 }", splits))
    with pytest.raises(Exception, match=match):
        load_dataset_spec(tmp_path / "spec.toml")


@pytest.mark.parametrize("license_", ['"cc by 4.0"', '"mit\\nfoo: bar"', '"x: y"', '""', "4"])
def test_bad_licence_is_refused_on_the_command_line(tmp_path, license_):
    """The card's front matter writes the licence as it is: anything but an id would break its YAML."""
    from _cli import run_cli

    (tmp_path / "scene.toml").write_text(SCENE)
    (tmp_path / "spec.toml").write_text(SPEC.replace('"cc0-1.0"', license_))
    r = run_cli("dataset", str(tmp_path / "spec.toml"), "--out", str(tmp_path / "ds"), "--workers", "0")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "dataset.license must be" in r.stderr, r.stderr
    assert not (tmp_path / "ds").exists()
