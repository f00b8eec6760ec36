"""Plate poses (facing a point, turned by an angle about an axis) and plate records."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pyrosynth.scenes.material_presets import material_preset
from pyrosynth.scenes.objects import Plate, facing_normal, plate_frame


@pytest.mark.parametrize("angle", [0.0, 10.0, 45.0, 80.0, 85.0, -30.0, 89.9])
def test_facing_angle_is_the_angle_between_normal_and_line_of_sight(angle):
    center, cam = (0.1, 0.2, 0.0), (0.0, -0.5, 0.05)
    v = np.subtract(cam, center)
    axis = np.cross(v, (1.0, 0.0, 0.0))  # any axis perpendicular to the line of sight
    n = facing_normal(center, cam, angle, axis)
    got = math.degrees(math.acos(np.clip(np.dot(n, v / np.linalg.norm(v)), -1, 1)))
    assert got == pytest.approx(abs(angle), abs=1e-9)
    assert abs(np.dot(n, axis)) < 1e-12  # rotation about the axis keeps n perpendicular to it
    # sign: right-handed rotation about the axis
    if angle > 0:
        assert np.dot(np.cross(v, n), axis) > 0


@pytest.mark.parametrize("angle", [90.0, 95.0, -90.0, float("nan")])
def test_angles_of_90_degrees_or_more_fail(angle):
    with pytest.raises(ValueError, match=r"angle_deg must be (finite and )?within \(-90, 90\) deg"):
        facing_normal((0, 0, 0), (0, -1, 0), angle)


def test_tilt_axis_is_projected_perpendicular_to_the_line_of_sight():
    # a camera slightly above the plate, tilting about the world vertical: the angle stays exact
    center, cam = (0.0, 0.0, 0.0), (0.0, -0.5, 0.1)
    n = facing_normal(center, cam, 30.0, (0, 0, 1))
    v = np.subtract(cam, center) / np.linalg.norm(cam)
    assert np.degrees(np.arccos(np.dot(n, v))) == pytest.approx(30.0, abs=1e-9)
    with pytest.raises(ValueError, match="parallel to the line of sight"):
        facing_normal((0, 0, 0), (0, -1, 0), 30.0, (0, 1, 0))


def test_plate_turned_towards_a_camera_about_the_vertical():
    m = material_preset("flat_blackbody")
    p = Plate(
        name="p",
        center=(0, 0, 0),
        size=(0.1, 0.05),
        material=m,
        temperature=633.15,
        facing=(0, -0.5, 0),
        angle_deg=40.0,
    )
    assert np.allclose(p.normal, (math.sin(math.radians(40)), -math.cos(math.radians(40)), 0), atol=1e-12)
    assert p.up == (0.0, 0.0, 1.0)
    F = plate_frame(p.normal, p.up)
    d = p.to_dict()
    corners = np.array(d["corners_m"])
    # corners span width along right and height along up, lie in the plate's plane
    assert np.allclose(corners[1] - corners[0], 0.1 * F[:, 0]) and np.allclose(corners[3] - corners[0], 0.05 * F[:, 1])
    assert np.allclose((corners - p.center) @ F[:, 2], 0)
    assert d["angle_deg"] == 40.0 and d["facing_m"] == [0.0, -0.5, 0.0]
    # tilting about a horizontal axis keeps the world-up hint in the plate's plane
    q = Plate(
        name="q",
        center=(0, 0, 0),
        size=(0.1, 0.1),
        material=m,
        temperature=300.0,
        facing=(0, -0.5, 0),
        angle_deg=30.0,
        tilt_axis=(1, 0, 0),
    )
    assert abs(np.dot(q.normal, (1, 0, 0))) < 1e-12 and q.normal[2] < 0


def test_angle_needs_facing():
    with pytest.raises(ValueError, match="needs 'facing'"):
        Plate(name="p", center=(0, 0, 0), size=(1, 1), material=material_preset("black_coating"), angle_deg=10.0)
