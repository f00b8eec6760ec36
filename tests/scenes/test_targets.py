"""Calibration targets: Gouffé's cavity emissivity, checkerboard corners and tiling."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.scenes.targets import (
    BlackbodyCavity,
    Checkerboard,
    cavity_effective_emissivity_Gouffe1945,
    celsius_to_kelvin,
)


def test_gouffe_limits_and_trends():
    assert cavity_effective_emissivity_Gouffe1945(1.0, 0.02, 0.03, 0.1) == 1.0
    # a sphere (depth = diameter, no correction term for A = A0 only in the spherical case): the
    # integrating-sphere result eps_w / (1 - (1 - eps_w)(1 - a/A)) is the ε₀ part of the formula
    ew, da, dc, L = 0.8, 0.025, 0.025, 0.15
    a = np.pi * da**2 / 4
    A = np.pi * dc * L + np.pi * dc**2 / 2
    e0 = ew / (1 - (1 - ew) * (1 - a / A))
    assert cavity_effective_emissivity_Gouffe1945(ew, da, dc, L) == pytest.approx(
        e0 * (1 + (1 - ew) * (a / A - a / (np.pi * L**2)))
    )
    deep = [cavity_effective_emissivity_Gouffe1945(0.8, 0.025, 0.025, d) for d in (0.05, 0.1, 0.15, 0.3)]
    assert np.all(np.diff(deep) > 0) and 0.99 < deep[2] < 1.0  # default graphite cavity: ~0.997
    walls = [cavity_effective_emissivity_Gouffe1945(e, 0.025, 0.025, 0.15) for e in (0.5, 0.7, 0.9)]
    assert np.all(np.diff(walls) > 0)
    with pytest.raises(ValueError, match="wall_emissivity"):
        cavity_effective_emissivity_Gouffe1945(1.2, 0.02, 0.03, 0.1)
    with pytest.raises(ValueError, match="millimetres|metres"):
        cavity_effective_emissivity_Gouffe1945(0.8, 25.0, 25.0, 150.0)


def test_cavity_set_point_in_celsius():
    c = BlackbodyCavity(name="bb", center=(0, 0.37, 0), temperature=celsius_to_kelvin(900.0), setpoint_degC=900.0)
    assert c.temperature == pytest.approx(1173.15) and c.to_dict()["setpoint_degC"] == 900.0
    assert c.material.emissivity == pytest.approx(c.emissivity)
    assert BlackbodyCavity(name="b", center=(0, 0, 0), temperature=1000, effective_emissivity=1.0).emissivity == 1.0
    with pytest.raises(ValueError, match=r"must be > -273.15 degC; got -300.0"):
        celsius_to_kelvin(-300.0)


@pytest.fixture
def board():
    return Checkerboard(name="cb", center=(0.01, 0.5, 0.02), square_size=0.005, facing=(0, 0, 0), angle_deg=30.0)


def test_checkerboard_corners(board):
    P = board.corner_positions()
    cols, rows = board.inner_corners
    assert (cols, rows) == (22, 10) and P.shape == (220, 3)
    F = board.frame()
    grid = P.reshape(rows, cols, 3)
    np.testing.assert_allclose(
        grid[:, 1:] - grid[:, :-1], np.broadcast_to(0.005 * F[:, 0], (rows, cols - 1, 3)), atol=1e-15
    )
    np.testing.assert_allclose(grid[1:] - grid[:-1], np.broadcast_to(-0.005 * F[:, 1], (rows - 1, cols, 3)), atol=1e-15)
    np.testing.assert_allclose(P.mean(axis=0), board.center, atol=1e-15)  # corners centred on the board
    np.testing.assert_allclose((P - board.center) @ F[:, 2], 0, atol=1e-15)  # in the board plane
    # the board frame maps object points onto the corners (OpenCV convention: x right, y down)
    M = board.board_to_world()
    obj = board.object_points()
    np.testing.assert_allclose(obj @ M[:3, :3].T + M[:3, 3], P, atol=1e-15)
    assert np.allclose(M[:3, :3].T @ M[:3, :3], np.eye(3)) and np.linalg.det(M[:3, :3]) == pytest.approx(1.0)


def test_checkerboard_quads_tile_the_board_and_meet_at_the_corners(board):
    q = board.quads()
    n_sq = 23 * 11
    assert q["black"].shape == ((n_sq + 1) // 2, 4, 3) and q["white"].shape == (n_sq // 2 + 4, 4, 3)

    def area(quads):
        return np.linalg.norm(np.cross(quads[:, 1] - quads[:, 0], quads[:, 3] - quads[:, 0]), axis=1).sum()

    w, h = board.size
    assert area(q["black"]) + area(q["white"]) == pytest.approx(w * h, rel=1e-12)
    assert area(q["black"]) == pytest.approx(127 * 0.005**2, rel=1e-12)
    # every inner corner is a vertex of two black and two white squares
    for c in board.corner_positions()[::37]:
        for colour in ("black", "white"):
            d = np.linalg.norm(q[colour] - c, axis=2).min(axis=1)
            assert np.sum(d < 1e-12) == 2
    # the top-left square is black: its top-left vertex is the board's pattern corner
    F = board.frame()
    tl = np.asarray(board.center) - 0.5 * board.pattern_size[0] * F[:, 0] + 0.5 * board.pattern_size[1] * F[:, 1]
    assert np.linalg.norm(q["black"][:, 3] - tl, axis=1).min() < 1e-12


def test_bad_targets():
    with pytest.raises(ValueError, match="inner_corners"):
        Checkerboard(name="c", center=(0, 0, 0), square_size=0.005, inner_corners=(1, 10))
    with pytest.raises(ValueError, match="square_size"):
        Checkerboard(name="c", center=(0, 0, 0), square_size=5.0e3)
    with pytest.raises(ValueError, match="angle_deg"):
        BlackbodyCavity(name="b", center=(0, 0, 0), temperature=1000.0, facing=(0, -1, 0), angle_deg=90.0)
