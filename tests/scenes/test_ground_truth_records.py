"""Ground truth written by pyrosynth.scenes.ground_truth reads back identically (float32 arrays, exact JSON)."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from pyrosynth.scenes.ground_truth import read_ground_truth, write_ground_truth
from pyrosynth.scenes.scene_file import parse_world


def test_world_ground_truth_round_trips(tmp_path, world_toml):
    world = parse_world(tomllib.loads(world_toml))
    files = write_ground_truth(world, tmp_path / "gt", wavelengths={"R": 610e-9, "NIR": 1.3e-6})
    assert files[0] == "world.json" and all((tmp_path / "gt" / f).exists() for f in files)
    gt = read_ground_truth(tmp_path / "gt")
    flame = world.volumes[0]
    got = gt["fields"]["candle"]
    # float32 storage: relative 6e-8
    np.testing.assert_allclose(got.temperature, flame.temperature, rtol=6e-8)
    np.testing.assert_allclose(got.absorption, flame.absorption, rtol=6e-8)
    assert got.bounds_min == flame.bounds_min and got.bounds_max == flame.bounds_max and got.soot == flame.soot
    assert got.description == json.loads(json.dumps(flame.description))
    np.testing.assert_allclose(gt["kappa"]["candle"]["kappa_R_per_m"], flame.absorption_coefficient(610e-9), rtol=6e-8)
    board = world.targets[1]
    np.testing.assert_array_equal(gt["corners"]["board"], board.corner_positions())  # JSON floats are exact
    np.testing.assert_allclose(gt["temperature_maps"]["grad"], world.plates[1].temperature_map, rtol=6e-8)
    np.testing.assert_array_equal(gt["patterns"]["speckle"], world.lights[1].pattern)
    rec = {p["name"]: p for p in gt["plates"]}
    assert rec["silver"]["material_preset"]["kind"] == "model" and rec["silver"]["angle_deg"] == 40.0
    assert rec["silver"]["temperature_K"] == pytest.approx(633.15)
    cav = gt["targets"][0]
    assert cav["setpoint_degC"] == 850.0 and cav["effective_emissivity"] == pytest.approx(world.targets[0].emissivity)
    assert gt["lights"][0]["spectrum"] == {"type": "blackbody", "temperature": 3000.0, "emissivity": 1.0}


def test_read_rejects_foreign_folders(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_ground_truth(tmp_path)
    (tmp_path / "world.json").write_text('{"format": "other"}')
    with pytest.raises(ValueError, match="not a pyrosynth-ground-truth-1"):
        read_ground_truth(tmp_path)
