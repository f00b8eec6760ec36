"""The stereo lab layout, `pyrosynth recon stereo`, and the plates_stereo_3d case on small rendered session sets."""

from __future__ import annotations

import copy
import json
import shutil

import numpy as np
import pytest
from _cli import run_cli
from _ply import read_ply_plain

from pyrosynth.recon.stereo_calibration import calibrate_stereo_Zhang2000
from pyrosynth.recon.surface import triangulate_points
from pyrosynth.recon.surface_map import SURFACE_NPZ_KEYS
from pyrosynth.scenes.objects import plate_frame
from pyrosynth.validation.case import Case
from pyrosynth.validation.case_params import check_case_params
from pyrosynth.validation.cases.harness import StageTimer, build_series, load_doc
from pyrosynth.validation.cases.stereo import (
    BOARD_INNER_CORNERS,
    CALIBRATION_POSES,
    calibration_board,
    record_stereo_lab,
    run_plates_stereo_3d,
)
from pyrosynth.validation.cases.stereo_scoring import left_truth
from pyrosynth.validation.sessions.board_poses import project_to_image
from pyrosynth.validation.stereo_lab import read_emissivity_table, read_session

#: A small lab: 16 board poses at 16 spp, the plates at 40° only (about 15 s to record on two cores).
SMALL = {"calibration_poses": 16, "checkerboard_spp": 16, "render": {"spp": 16}, "angles_deg": [40.0]}


def _session(folder, shots, frames=(), **extra):
    folder.mkdir(parents=True)
    (folder / "session.json").write_text(json.dumps({"shots": shots, "frames": list(frames), "cameras": [], **extra}))
    return folder


def _shot(label, dark=False, t=1e-5, plates=None):
    return {
        "label": label,
        "dark": dark,
        "integration_time_s": t,
        "plate_temperatures_K": plates or {},
        "lights_off": [],
        "frames": 1,
    }


def test_sessions_of_the_wrong_kind_are_named(tmp_path):
    darks = _session(tmp_path / "darks", [_shot(f"d{k}", dark=True, t=t) for k, t in enumerate((1e-5, 2e-5, 3e-5))])
    assert read_session(darks, "darks")["shots"][0]["dark"]
    with pytest.raises(
        ValueError, match="is not a measurement session: it has no shot.s. .'projector_off', 'projector_on'"
    ):
        read_session(darks, "measurement")
    with pytest.raises(ValueError, match="is not a checkerboard session"):
        read_session(darks, "checkerboard")
    two = _session(tmp_path / "two", [_shot("d0", dark=True), _shot("d1", dark=True, t=2e-5)])
    with pytest.raises(ValueError, match="only dark shots at >= 3 integration times; got 0 lit shot.s., 2 time"):
        read_session(two, "darks")
    with pytest.raises(FileNotFoundError, match="blackbody session not found"):
        read_session(tmp_path / "nothing", "blackbody")


def test_emissivity_tables_from_the_command_line(tmp_path):
    grey = read_emissivity_table("0.97")
    assert grey(1.55e-6, np.deg2rad(40.0)) == pytest.approx(0.97)
    np.savez(
        tmp_path / "e.npz",
        wavelength_m=[1e-6, 1.6e-6],
        angle_deg=[0.0, 45.0, 89.0],
        emissivity=[[0.2, 0.25, 0.3], [0.3, 0.35, 0.4]],
    )
    table = read_emissivity_table(str(tmp_path / "e.npz"))
    assert table(1.3e-6, np.deg2rad(45.0)) == pytest.approx(0.30)  # bilinear: halfway in λ at the 45° node
    with pytest.raises(ValueError, match="within .0, 1.|emissivity"):
        read_emissivity_table("1.5")
    with pytest.raises(FileNotFoundError, match="give a number or a .npz"):
        read_emissivity_table(str(tmp_path / "none.npz"))


def test_recon_stereo_refuses_a_missing_lab_and_writes_nothing(tmp_path):
    meas = _session(tmp_path / "m", [_shot("projector_on"), _shot("projector_off")])
    r = run_cli("recon", "stereo", "--lab", str(tmp_path / "lab"), str(meas), "--out", str(tmp_path / "out"))
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip().count("\n") == 0 and "checkerboard session not found" in r.stderr
    assert not (tmp_path / "out").exists()
    r = run_cli("recon", "stereo", "--lab", str(tmp_path / "lab"), str(tmp_path / "lab"), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "measurement session not found" in r.stderr


def test_case_params_of_the_stereo_case_are_checked():
    check_case_params("plates_stereo_3d", {"angles_deg": [0.0, 40.0], "matcher": "sift_epipolar"}, "case 'x'")
    with pytest.raises(ValueError, match="matcher must be one of .'sgbm_refined', 'sift_epipolar'.; got 'bm'"):
        check_case_params("plates_stereo_3d", {"matcher": "bm"}, "case 'x'")
    with pytest.raises(ValueError, match="match_on"):
        check_case_params("plates_stereo_3d", {"match_on": "laser"}, "case 'x'")


#: Error of the corners recon's detector finds on the case's rendered boards, per coordinate [px], against their
#: exact projections: median 0.048 (0.046–0.054) over the 22 x 16 board's sessions of seeds 0–19 (2 x 80 views at
#: 32 spp, the two with a mis-linked corner left out); 0.043–0.049 for the former 22 x 10 board.
CORNER_ERROR_PX = 0.048


def _plate_points(members):
    """World points on both plates at 0–60° (a 13 x 13 grid over each 60 mm plate) [m]."""
    out = []
    for _, values, scene in members:
        if float(values[0]) <= 60.0:
            for plate in scene.world.plates:
                F = plate_frame(plate.normal, plate.up)
                a, b = (g.ravel() for g in np.meshgrid(*(np.linspace(-0.027, 0.027, 13),) * 2))
                out.append(np.asarray(plate.center) + np.outer(a, F[:, 0]) + np.outer(b, F[:, 1]))
    return np.concatenate(out)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_the_lab_board_pins_the_principal_points(seed):
    """The case's board and poses (calibration_board, CALIBRATION_POSES) through recon's calibration, with the
    corners at their exact projections (the simulator's distortion model, board_poses.project_to_image) plus the
    rendered corners' error drawn independently (the oracle: the true rig).

    The points' median target is 0.5 mm at 0.5 m; matching alone costs 0.12 mm (the case's true-rig budget), which
    leaves the calibration 0.38 mm at its 99.73 % quantile.  A principal point off by δ turns the calibrated frame
    by δ/f, Z δ/f at depth Z, so 3σ must stay within 0.38 mm: σ <= 0.38 mm · 533 px / (3 · 500 mm) = 0.135 px.  The
    former 22 x 10 board with 40 poses gave σ = (0.31, 0.17) px (and points off by 0.4 mm in the median seed).
    Slow: about 10 s a seed (the 80 poses' rejection sampling and OpenCV's fits)."""
    doc, base = load_doc("preset:plates_stereo_3d")
    members = build_series(doc, base).members
    left, right = members[0][2].cameras
    scene, boards = calibration_board((left, right), CALIBRATION_POSES, spp=1, seed=seed)
    assert scene.world.targets[0].inner_corners == BOARD_INNER_CORNERS
    obj = scene.world.targets[0].object_points()
    gen = np.random.default_rng(seed)
    corners = {
        cam.name: {
            f"pose_{k:03d}": project_to_image(cam, b.corner_positions())
            + gen.normal(0.0, CORNER_ERROR_PX, obj[:, :2].shape)
            for k, b in enumerate(boards)
        }
        for cam in (left, right)
    }
    cal = calibrate_stereo_Zhang2000(corners[left.name], corners[right.name], obj, left.resolution)
    for side, cam in (("left", left), ("right", right)):
        sigma = np.asarray(cal.details[side]["std"])[2:4]
        assert np.all(sigma <= 0.135), (side, sigma)
        K = cal.K1 if side == "left" else cal.K2
        # the estimate lies within 4σ of the truth (4σ: two seeds x two cameras x two coordinates tested)
        assert np.all(np.abs(K[:2, 2] - cam.camera_matrix[:2, 2]) <= 4.0 * sigma), (side, K[:2, 2])
    # exact correspondences triangulated with the calibrated rig: the calibration's share of the points' error
    P = _plate_points(members)
    X = triangulate_points(cal, project_to_image(left, P), project_to_image(right, P))
    err_mm = np.linalg.norm(X - (P @ left.rotation.T + left.translation), axis=1) * 1e3
    assert np.median(err_mm) <= 0.38


@pytest.fixture(scope="module")
def small_lab(tmp_path_factory):
    """The case's own recorder (validation.cases.stereo.record_stereo_lab) on the SMALL settings."""
    doc, base = load_doc("preset:plates_stereo_3d")
    doc = copy.deepcopy(doc)
    doc["render"].update(SMALL["render"])
    members = tuple(m for m in build_series(doc, base).members if float(m[1][0]) in SMALL["angles_deg"])
    lab = tmp_path_factory.mktemp("stereo") / "lab"
    record_stereo_lab(members, lab, SMALL, StageTimer(0))
    return lab


@pytest.mark.slow
def test_recon_stereo_runs_on_a_rendered_session_set(small_lab, tmp_path):
    """The command on the lab layout: surface.npz (the documented keys, left-camera resolution), a PLY a plain
    reader parses into the valid points, and the calibration YAML; the plates within a millimetre (median) of the
    truth with 16 board poses (the case's 40 give ~0.25 mm); a board layout that is not the printed one exits 2,
    naming the views, and writes nothing."""
    out = tmp_path / "out"
    r = run_cli(
        "recon",
        "stereo",
        "--lab",
        str(small_lab),
        str(small_lab / "angle_40"),
        "--out",
        str(out),
        "--emissivity",
        "0.97",
    )
    assert r.returncode == 0, r.stderr
    assert "angle_40 surface.ply" in r.stdout
    with np.load(out / "angle_40" / "surface.npz") as z:
        assert set(SURFACE_NPZ_KEYS) <= set(z.files)
        assert z["points_camera_m"].shape == (256, 320, 3) and z["valid"].dtype == bool
        P, valid, T = z["points_camera_m"], z["valid"], z["temperature_K"]
        meta = json.loads(str(z["metadata"]))
    assert meta["pipeline"]["matcher"] == "sgbm_refined" and meta["radiometric_calibration"] == "ew3"
    # 16 poses recorded; any view left out for a mis-linked corner is named, and not among the stereo views used
    rejected = meta["calibration_rejected_views"]
    assert set(rejected) == {"left", "right"} and all(v.startswith("pose_") for r in rejected.values() for v in r)
    assert meta["calibration_views"] <= 16 - len(set(rejected["left"]) | set(rejected["right"]))
    v = read_ply_plain(out / "angle_40" / "surface.ply")
    assert len(v["x"]) == valid.sum() > 3000
    np.testing.assert_allclose(v["z"], P[valid][:, 2], rtol=1e-6)
    truth = left_truth(small_lab / "angle_40")
    on = valid & (truth["object_id"] == 1)
    assert np.median(np.linalg.norm(P[on] - truth["points"][on], axis=1)) < 1e-3
    assert np.nanmedian(T[on]) == pytest.approx(633.15, rel=0.01)  # the blackbody plate with its grey 0.97
    assert (out / "stereo.yml").is_file() and (out / "angle_40" / "stereo.yml").is_file()
    board = read_session(small_lab / "checkerboard", "checkerboard")["checkerboards"][0]
    assert tuple(board["inner_corners_cols_rows"]) == BOARD_INNER_CORNERS  # the board calibration_board prints
    # a board layout the detector never finds
    bad = tmp_path / "bad"
    shutil.copytree(small_lab, bad, ignore=shutil.ignore_patterns("angle_*"))
    index = json.loads((bad / "checkerboard" / "session.json").read_text())
    index["checkerboards"][0]["inner_corners_cols_rows"] = [9, 6]
    (bad / "checkerboard" / "session.json").write_text(json.dumps(index))
    r = run_cli("recon", "stereo", "--lab", str(bad), str(small_lab / "angle_40"), "--out", str(tmp_path / "o2"))
    assert r.returncode == 2 and "was found in only 0 of 16 left-camera views" in r.stderr
    assert not (tmp_path / "o2").exists()


@pytest.mark.slow
def test_the_case_scores_every_stage(tmp_path):
    """plates_stereo_3d on two angles with the SMALL calibration: every metric group the suite names, the figures,
    and the issue's targets at 0–60° except the points' median (with 16 board poses the principal points' σ is
    ~0.23 px, 0.10 px with the case's 80; test_the_lab_board_pins_the_principal_points)."""
    params = {**SMALL, "angles_deg": [0.0, 60.0]}
    res = run_plates_stereo_3d(Case(name="s", runner="plates_stereo_3d", params=params), tmp_path / "w")
    m = res.metrics
    assert m["points 0–60°"]["p95_mm"] <= 2.0 and m["normals 0–60°"]["p50_deg"] <= 1.0
    assert m["normals 0–60°"]["p95_deg"] <= 3.0
    for plate in ("blackbody", "silver"):
        assert m[f"{plate} coverage 0–60°"]["fraction"] >= 0.9
        assert m[f"{plate} true temperature, stereo θ, 0–60°"]["max_rel_pct"] <= 1.0
    assert m["calibration baseline"]["abs_err_pct"] <= 0.5
    assert m["points 0–60°, true rig (matching alone)"]["p50_mm"] < 0.3  # matching alone (measured ~0.12 mm)
    assert {"normal_error_histogram", "z_map", "th_map", "T_map", "blackbody_T_vs_angle"} <= set(res.figures)
    assert res.knowledge["inputs"]  # what recon was given, against the truth
    for label in ("angle_00", "angle_60"):
        assert (tmp_path / "w" / "recon" / label / "surface.ply").is_file()
