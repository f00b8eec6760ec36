"""raw.exr, sensor_truth.exr and the stereo rig through ``pyrosynth render``; bad sensor tables exit with status 2."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from _cli import run_cli

from pyrosynth.sim.io.exr import read_exr

SCENE = """
name = "raw"
seed = 5
[render]
spp = 1
[[camera]]
name = "nir"
bands = "ingaas"
resolution = [32, 24]
fov_deg = 20.0
position = [0.0, -0.5, 0.0]
look_at = [0.0, 0.0, 0.0]
sensor = { preset = "ingaas_xeva_like", integration_time = 1e-4, dead_pixel_fraction = 0.01 }
[[rig]]
name = "stereo"
preset = "stereo_nir_lab"
position = [-0.075, -0.55, 0.0]
look_at = [0.0, 0.0, 0.0]
[rig.right]
sensor = { preset = "ingaas_xeva_like", fixed_pattern_seed = 12, integration_time = 3e-5 }
[[plate]]
name = "p"
center = [0.0, 0.0, 0.0]
size = [0.4, 0.4]
temperature = 600.0
material = { type = "grey", emissivity = 0.9 }
"""


def test_raw_frames_rig_and_calibration_files_through_the_cli(tmp_path):
    from pyrosynth.sim.mitsuba.scene import load_scene

    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    r = run_cli("render", str(path), "--out", str(tmp_path / "a"), "--resolution-scale", "0.25")
    assert r.returncode == 0, r.stderr
    raw, meta = read_exr(tmp_path / "a" / "nir" / "raw.exr")
    assert raw["NIR"].dtype == np.uint32 and raw["NIR"].shape == (6, 8)
    assert meta["unit"] == "DN" and meta["integration_time_s"] == 1e-4 and meta["seed"] == 5
    assert meta["gain_dn_per_electron"] == 0.38 and meta["sensor"]["name"] == "ingaas_xeva_like"
    # the raw frame is the sensor model applied to the rendered radiance with the recorded seed
    from pyrosynth.sim.truth.camera_products import raw_seed

    scene = load_scene(path).with_overrides(resolution_scale=0.25)
    radiance = read_exr(tmp_path / "a" / "nir" / "radiance.exr")[0]["NIR"][..., None]
    again = scene.cameras[0].sensor.expose(radiance, scene.cameras[0].bands, rng=raw_seed(5, 0))[..., 0]
    assert np.mean(again == raw["NIR"]) > 0.95  # float32 radiance.exr vs float64 in memory: rare rounding flips
    truth, tmeta = read_exr(tmp_path / "a" / "nir" / "sensor_truth.exr")
    np.testing.assert_array_equal(truth["defect"] == 1, raw["NIR"] == round(scene.cameras[0].sensor.offset))
    # rig: both cameras, OpenCV-readable calibration, the right camera's own sensor settings
    for side in ("left", "right"):
        folder = tmp_path / "a" / f"stereo_{side}"
        fs = cv2.FileStorage(str(folder / "stereo.yml"), cv2.FILE_STORAGE_READ)
        assert fs.getNode("K1").mat().shape == (3, 3) and fs.getNode("baseline_m").real() == pytest.approx(0.15)
        fs.release()
        assert (folder / "calibration.yml").exists() and (folder / "ground_truth.exr").exists()
    assert read_exr(tmp_path / "a" / "stereo_right" / "raw.exr")[1]["integration_time_s"] == 3e-5
    cam = json.loads((tmp_path / "a" / "stereo_right" / "camera.json").read_text())
    assert cam["sensor"]["fixed_pattern_seed"] == 12 and cam["rig"]["role"] == "right"
    # same seed, same raw frames; another seed, other noise
    r = run_cli("render", str(path), "--out", str(tmp_path / "b"), "--resolution-scale", "0.25")
    np.testing.assert_array_equal(read_exr(tmp_path / "b" / "nir" / "raw.exr")[0]["NIR"], raw["NIR"])
    r = run_cli("render", str(path), "--out", str(tmp_path / "c"), "--resolution-scale", "0.25", "--seed", "6")
    assert np.any(read_exr(tmp_path / "c" / "nir" / "raw.exr")[0]["NIR"] != raw["NIR"])


BAD = [
    ("negative gain", "gain = -1.0", "gain must be > 0"),
    ("bit depth 0", "bit_depth = 0", "bit_depth must be an integer within [1, 24]"),
    ("dead fraction > 1", "dead_pixel_fraction = 1.5", "dead_pixel_fraction must be within [0, 1]"),
    ("integration time in ms", "integration_time = 20.0", "milliseconds passed"),
    ("unknown key", "gian = 0.4", "unknown key(s) ['gian']"),
]


@pytest.mark.parametrize("label, override, message", BAD, ids=[b[0] for b in BAD])
def test_bad_sensor_parameters_exit_2_with_one_line(tmp_path, label, override, message):
    key = override.split("=")[0].strip()
    old = {"dead_pixel_fraction": "dead_pixel_fraction = 0.01", "integration_time": "integration_time = 1e-4"}.get(key)
    text = (
        SCENE.replace(old, override)
        if old
        else SCENE.replace("dead_pixel_fraction = 0.01 }", f"dead_pixel_fraction = 0.01, {override} }}")
    )
    path = tmp_path / "s.toml"
    path.write_text(text)
    r = run_cli("render", str(path), "--out", str(tmp_path / "out"))
    assert r.returncode == 2, (label, r.stderr)
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("pyrosynth: error: camera 'nir'"), r.stderr
    assert message in lines[0], lines[0]
    assert not (tmp_path / "out").exists()
