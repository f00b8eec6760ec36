"""Plenoptic calibration sessions: the poses, the visibility check, the exposures, the recorded truth.

Oracles: the ``checkerboard_poses`` preset's four orientations (angles between board normals); the simulator's
thin-lens virtual image (``board_visible_plenoptic`` against a direct projection of the board's outline); the
recorded truth against an independent projection of the posed board (``PlenopticCamera.project``).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from _plenoptic import R29_F_MAIN

from pyrosynth.sim.cameras.factory import camera_from_dict
from pyrosynth.validation.sessions.plenoptic import (
    board_scene,
    board_session,
    board_visible_plenoptic,
    paper_board_poses,
    random_board_poses_plenoptic,
    record_plenoptic_session,
    white_scene,
    white_session,
)


def camera(resolution=(1024, 768)):
    return camera_from_dict(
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
    ).cropped(resolution)


def angle(a, b):
    return math.degrees(math.acos(np.clip(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))


def test_paper_poses_are_the_presets_orientations():
    cam = camera()
    scene = board_scene(cam, inner_corners=(10, 6), square_size=0.0025, distance=0.5207)
    boards = paper_board_poses(scene.world.targets[0], cam)
    n0 = np.asarray(boards[0].normal)
    assert angle(n0, np.subtract(cam.position, boards[0].center)) < 1e-9  # square to the camera
    for b, deg in zip(boards[1:], (30.0, 25.0, 35.0)):
        assert angle(n0, b.normal) == pytest.approx(deg, abs=1e-9)
    # turned about the board's vertical twice (the camera's up, square to the line of sight), its horizontal once
    assert abs(np.dot(boards[1].normal, boards[0].up)) < 1e-12 and abs(np.dot(boards[3].normal, boards[0].up)) > 0.5
    assert all(board_visible_plenoptic(cam, b) for b in boards)


def test_visibility_follows_the_virtual_image():
    cam = camera()
    scene = board_scene(cam, inner_corners=(10, 6), square_size=0.0025, distance=0.5207)
    board = scene.world.targets[0]
    assert board_visible_plenoptic(cam, board)
    from dataclasses import replace

    shifted = replace(board, center=tuple(np.add(board.center, [0.03, 0.0, 0.0])))  # 30 mm: half the field
    assert not board_visible_plenoptic(cam, shifted)
    poses = random_board_poses_plenoptic(board, cam, 5, rng=2)
    assert len(poses) == 5 and all(board_visible_plenoptic(cam, b) for b in poses)
    with pytest.raises(ValueError, match="only"):
        random_board_poses_plenoptic(replace(board, square_size=0.01), cam, 3, rng=0, max_tries=50)


def test_recorded_sessions_hold_frames_and_plenoptic_truth(tmp_path):
    """A 384 x 320 window at 1 spp: the white session's exposures put the plateau near the asked levels; the board
    session's truth holds every image point of every corner where the camera's own projection puts them."""
    from pyrosynth.sim.io.exr import read_exr

    cam = camera((384, 320))
    ws = white_session(white_scene(cam, distance=0.5207, spp=1), levels=(0.5,), frames=1)
    record_plenoptic_session(ws, tmp_path / "white")
    index = json.loads((tmp_path / "white" / "session.json").read_text())
    lit = next(s for s in index["shots"] if not s["dark"])
    raw, meta = read_exr(tmp_path / "white" / "rgb" / lit["label"] / "frame_0000.exr")
    dn = raw["raw"].astype(float) - meta["offset_dn"]
    full = 2 ** meta["bit_depth"] - 1 - meta["offset_dn"]
    top = np.percentile(dn, 99.5) / full  # the brightest colour site's plateau
    assert 0.35 < top < 0.7  # asked 0.5 of the range on a microlens axis; the plateau's cos⁴ and the sites spread it

    scene = board_scene(cam, inner_corners=(3, 2), square_size=0.0015, distance=0.5207, spp=1)
    boards = paper_board_poses(scene.world.targets[0], cam)[:2]
    record_plenoptic_session(board_session(scene, boards), tmp_path / "boards")
    tdir = tmp_path / "boards" / "ground_truth" / "plenoptic" / "rgb"
    assert {p.name for p in tdir.iterdir()} == {"microlenses.npz", "camera_paper.json", "pose_000.npz", "pose_001.npz"}
    T = np.load(tdir / "pose_001.npz")
    proj = cam.project(boards[1].corner_positions())
    np.testing.assert_array_equal(T["lens"], proj.lens_id)
    np.testing.assert_allclose(T["uv_px"], proj.position_px, atol=1e-12)
    P_cam = cam.world_to_camera(boards[1].corner_positions())
    np.testing.assert_allclose(T["corners_camera_m"], P_cam * [-1, -1, 1], atol=1e-15)
    paper = json.loads((tdir / "camera_paper.json").read_text())
    assert paper["l_m"] == cam.optics.l_m and paper["beta_m"] == pytest.approx(cam.optics.l_m / paper["S_v"])
    index = json.loads((tmp_path / "boards" / "session.json").read_text())
    assert [s["label"] for s in index["shots"]] == ["pose_000", "pose_001", "dark"]
    assert "ground_truth" not in json.dumps(index["shots"])  # the poses reach the lab only as labels


def test_white_images_with_the_stop_closed():
    """``stop_fraction`` closes the main lens's stop for the white images only: the scene's camera has the smaller
    D, the same micro-image centres (the projections of the main lens's centre: independent of the stop) and the
    same exposures (a pixel on a microlens axis still sees the whole microlens aperture); out-of-range refused."""
    cam = camera((384, 320))
    full = white_scene(cam, distance=0.5207)
    closed = white_scene(cam, distance=0.5207, stop_fraction=0.8)
    o, o8 = full.cameras[0].optics, closed.cameras[0].optics
    assert o8.D == pytest.approx(0.8 * o.D, rel=1e-15) and o.D == cam.optics.D
    np.testing.assert_array_equal(
        closed.cameras[0].microlens_table().micro_image_centre_px,
        full.cameras[0].microlens_table().micro_image_centre_px,
    )
    times = [[s.integration_time for s in white_session(sc, levels=(0.5,)).shots] for sc in (full, closed)]
    assert times[0] == times[1]
    with pytest.raises(ValueError, match="stop_fraction"):
        white_scene(cam, stop_fraction=1.2)


def test_stratified_random_poses_spread_over_the_depth_range():
    """``stratified``: pose k's depth change lies in the k-th of n equal parts of ±depth_fraction (nearest first)."""
    cam = camera()
    scene = board_scene(cam, inner_corners=(6, 4), square_size=0.0025, distance=0.5207)
    board = scene.world.targets[0]
    poses = random_board_poses_plenoptic(board, cam, 3, rng=1, depth_fraction=0.12, stratified=True)
    fwd = np.asarray(cam.to_world())[:3, 2]  # the camera frame's +Z looks into the scene
    z0 = float(np.dot(np.subtract(board.center, cam.position), fwd))
    change = [float(np.dot(np.subtract(b.center, cam.position), fwd)) / z0 - 1 for b in poses]
    edges = np.linspace(-0.12, 0.12, 4)
    assert all(edges[k] - 1e-12 <= c <= edges[k + 1] + 1e-12 for k, c in enumerate(change))
    assert all(board_visible_plenoptic(cam, b) for b in poses)
