"""Board poses for calibration sessions: seeded, within the asked ranges, wholly in view; projection against OpenCV."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from pyrosynth.scenes.objects import rectangle_corners
from pyrosynth.scenes.targets import Checkerboard
from pyrosynth.sim.cameras.pinhole import PinholeCamera
from pyrosynth.sim.cameras.stereo import rig_cameras
from pyrosynth.sim.physics.spectral import load_band_set
from pyrosynth.validation.sessions.board_poses import board_visible, project_to_image, random_board_poses

RIG = {"name": "nir", "preset": "stereo_nir_lab", "position": [-0.075, -0.55, 0.0], "look_at": [0.0, 0.0, 0.0]}


def board(**kw):
    return Checkerboard(name="board", center=(0.035, -0.01, 0.0), square_size=0.009, facing=(0.0, -0.55, 0.0), **kw)


def test_projection_is_opencv_for_rig_cameras_and_the_ideal_pinhole_otherwise():
    left, _ = rig_cameras(RIG, "rig")
    X = board().corner_positions()
    ref = cv2.projectPoints(X, left.rvec, left.translation, left.camera_matrix, left.distortion)[0][:, 0, :]
    np.testing.assert_allclose(project_to_image(left, X), ref, atol=1e-9)  # same closed form, float64
    pin = PinholeCamera(
        name="p",
        bands=load_band_set("ingaas"),
        resolution=(320, 256),
        fov_deg=30.0,
        position=(0.0, -0.55, 0.0),
        look_at=(0.0, 0.0, 0.0),
    )
    # the point on the axis lands on the image centre; a point 0.1 m right at depth 0.55 m at f·0.1/0.55
    uv = project_to_image(pin, [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 0.1]])
    f, c = pin.focal_length_px, np.array([159.5, 127.5])
    np.testing.assert_allclose(uv, [c, c + [f * 0.1 / 0.55, 0.0], c + [0.0, -f * 0.1 / 0.55]], atol=1e-9)


def test_random_poses_are_seeded_in_range_and_in_view():
    cams = rig_cameras(RIG, "rig")
    b = board()
    poses = random_board_poses(b, cams, 8, rng=5)
    again = random_board_poses(b, cams, 8, rng=5)
    other = random_board_poses(b, cams, 8, rng=6)
    assert [p.center for p in poses] == [p.center for p in again]
    assert [p.center for p in poses] != [p.center for p in other]
    C = np.mean([c.position for c in cams], axis=0)
    for p in poses:
        assert p.name == b.name and p.square_size == b.square_size and p.inner_corners == b.inner_corners
        sight = (C - np.asarray(p.center)) / np.linalg.norm(C - np.asarray(p.center))
        tilt = np.degrees(np.arccos(float(np.dot(sight, p.normal))))
        assert 10.0 - 1e-9 <= tilt <= 35.0 + 1e-9  # the tilt range asked for
        for cam in cams:
            assert board_visible(cam, p)
            # the board's outer corners at least the default 2 px margin inside the image (edges at -0.5 px)
            uv = project_to_image(cam, np.array(rectangle_corners(p.center, p.frame(), p.size)))
            assert np.all(uv >= 1.5) and np.all(uv <= np.array(cam.resolution) - 2.5)


def test_visibility_and_impossible_requests():
    left, right = rig_cameras(RIG, "rig")
    assert board_visible(left, board())
    # turned away from the cameras, or too large for the views
    assert not board_visible(
        left, Checkerboard(name="board", center=(0.0, 0.0, 0.0), square_size=0.009, normal=(0.0, 1.0, 0.0))
    )
    huge = Checkerboard(name="board", center=(0.035, -0.01, 0.0), square_size=0.03, facing=(0.0, -0.55, 0.0))
    assert not board_visible(left, huge)
    with pytest.raises(ValueError, match="keep board 'board' inside every camera"):
        random_board_poses(huge, (left, right), 2, rng=0, max_tries=50)
    with pytest.raises(ValueError, match="tilt_deg"):
        random_board_poses(board(), (left,), 2, tilt_deg=(30.0, 10.0))
    with pytest.raises(ValueError, match="n must be an integer"):
        random_board_poses(board(), (left,), 0)
