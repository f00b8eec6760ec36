"""``pyrosynth recon plenoptic-calibrate``: bad input exits 2 with one line and writes nothing; on rendered sessions
it writes plenoptic_calibration.json with the issue's layout."""

from __future__ import annotations

import json

import pytest
from _cli import run_cli


def test_bad_input_exits_2_with_one_line(tmp_path):
    out = tmp_path / "out"
    good, bad = tmp_path / "datasheet.json", tmp_path / "datasheet_um.json"
    sheet = {
        "pixel_pitch": 5.5e-6,
        "resolution": [64, 48],
        "f_main": 0.046,
        "f_number": 11.0,
        "mla_pitch": 4.9e-5,
        "f_MLA": [7.7e-4],
    }
    good.write_text(json.dumps(sheet))
    bad.write_text(json.dumps({**sheet, "pixel_pitch": 5.5}))
    for args, message in (
        (
            ["--white", str(tmp_path / "none"), "--boards", str(tmp_path), "--datasheet", str(good)],
            "white session not found",
        ),
        (
            ["--white", str(tmp_path), "--boards", str(tmp_path), "--datasheet", str(tmp_path / "x.json")],
            "data sheet not found",
        ),
        (["--white", str(tmp_path), "--boards", str(tmp_path), "--datasheet", str(bad)], "millimetres or micrometres"),
    ):
        r = run_cli("recon", "plenoptic-calibrate", *args, "--out", str(out))
        assert r.returncode == 2, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("pyrosynth: error:") and message in lines[0], lines
        assert not out.exists()


@pytest.mark.slow
def test_calibrates_rendered_sessions(tmp_path):
    """A 1024 x 768 window of the r29-like camera, a 10 x 6 board of 2.5 mm squares in the four preset poses at
    8 spp: the command runs and the file holds the issue's keys; the mean reprojection is the image points' noise
    (< 0.3 px).  The parameters' accuracy is the suite case's to judge (a window this narrow, ±3°, fixes f only to
    several per cent: the perspective of a tilted board is what separates f from the board's distance)."""
    from _plenoptic import R29_F_MAIN

    from pyrosynth.sim.cameras.factory import camera_from_dict
    from pyrosynth.validation.knowledge import LabKnowledge
    from pyrosynth.validation.sessions.plenoptic import (
        board_scene,
        board_session,
        paper_board_poses,
        record_plenoptic_session,
        white_scene,
        white_session,
    )

    cam = camera_from_dict(
        {
            "name": "rgb",
            "model": "plenoptic",
            "preset": "r29_like",
            "f_main": R29_F_MAIN,
            "position": [0.0, -0.5207, 0.0],
            "look_at": [0.0, 0.0, 0.0],
            "sensor": {"preset": "cmos_rgb_plenoptic", "integration_time": 0.1},
        },
        "camera",
    ).cropped((1024, 768))
    record_plenoptic_session(
        white_session(white_scene(cam, distance=0.5207, spp=8), levels=(0.6,), frames=1), tmp_path / "white"
    )
    scene = board_scene(cam, inner_corners=(10, 6), square_size=0.0025, distance=0.5207, spp=8)
    record_plenoptic_session(board_session(scene, paper_board_poses(scene.world.targets[0], cam)), tmp_path / "boards")
    sheet = tmp_path / "datasheet.json"
    sheet.write_text(json.dumps(LabKnowledge(seed=1).plenoptic_datasheet(cam.optics)))
    r = run_cli(
        "recon",
        "plenoptic-calibrate",
        "--white",
        str(tmp_path / "white"),
        "--boards",
        str(tmp_path / "boards"),
        "--datasheet",
        str(sheet),
        "--out",
        str(tmp_path / "out"),
    )
    assert r.returncode == 0, r.stderr
    rec = json.loads((tmp_path / "out" / "plenoptic_calibration.json").read_text())
    for key in ("f", "L", "l_m", "S_v", "beta_m", "pitch", "u0", "v0"):
        assert set(rec["parameters"][key]) == {"value", "unit", "sigma"}, key
    assert rec["parameters"]["f"]["sigma"] > 0
    assert max(r["mean"] for r in rec["reprojection_px"]) < 0.3
    assert len(rec["micro_image_centres_px"]) > 8000 and len(rec["micro_image_centres_px"][0]) == 2
    assert [set(r) >= {"image", "mean", "max", "rms"} for r in rec["reprojection_px"]] == [True] * 4


def test_step_options_are_checked_before_anything_is_read(tmp_path):
    from pyrosynth.recon.plenoptic_calibration import PlenopticDatasheet
    from pyrosynth.validation.plenoptic_lab import calibrate_plenoptic_lab

    sheet = PlenopticDatasheet(
        pixel_pitch=5.5e-6, resolution=(64, 48), f_main=0.0466, f_number=11.0, mla_pitch=1.2e-4, f_MLA=(0.0006,)
    )
    with pytest.raises(
        ValueError, match=r"step_options.corners: 'corners_saddle' has no option\(s\) \['fit_fractoin'\]"
    ):
        calibrate_plenoptic_lab(tmp_path, tmp_path, sheet, step_options={"corners": {"fit_fractoin": 0.7}})
    with pytest.raises(ValueError, match=r"unknown step kind\(s\) \['corner'\]"):
        calibrate_plenoptic_lab(tmp_path, tmp_path, sheet, step_options={"corner": {}})


def test_a_plugin_steps_options_are_checked_against_its_own_entry(tmp_path):
    """A step added by a plugin registry (``using_registries``) takes its own options: they pass the check and the
    call gets as far as reading the (empty) folders; an option it lacks is refused naming it."""
    import dataclasses

    from pyrosynth.recon.plenoptic_calibration import PlenopticDatasheet
    from pyrosynth.recon.plenoptic_steps import PLENOPTIC_STEPS
    from pyrosynth.recon.registry import using_registries
    from pyrosynth.validation.plenoptic_lab import calibrate_plenoptic_lab

    mine = dataclasses.replace(PLENOPTIC_STEPS["corners_saddle"], name="corners_mine", options={"window": 5})
    sheet = PlenopticDatasheet(
        pixel_pitch=5.5e-6, resolution=(64, 48), f_main=0.0466, f_number=11.0, mla_pitch=1.2e-4, f_MLA=(0.0006,)
    )
    with using_registries(PLENOPTIC_STEPS.with_entry(mine)):
        with pytest.raises(FileNotFoundError):  # past the checks: the folders hold no session
            calibrate_plenoptic_lab(
                tmp_path, tmp_path, sheet, steps={"corners": "corners_mine"}, step_options={"corners": {"window": 3}}
            )
        with pytest.raises(ValueError, match=r"'corners_mine' has no option\(s\) \['fit_fraction'\]"):
            calibrate_plenoptic_lab(
                tmp_path,
                tmp_path,
                sheet,
                steps={"corners": "corners_mine"},
                step_options={"corners": {"fit_fraction": 0.7}},
            )
