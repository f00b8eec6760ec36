"""surface.npz and surface.ply: written, read back, and the PLY parsed by a plain reader."""

from __future__ import annotations

import json

import numpy as np
import pytest
from _ply import read_ply_plain

from pyrosynth.recon.surface_map import (
    SURFACE_NPZ_KEYS,
    SurfaceMap,
    read_surface_npz,
    write_surface_npz,
    write_surface_ply,
)


def _surface() -> SurfaceMap:
    gen = np.random.default_rng(0)
    rows, cols = 6, 8
    P = gen.normal(0.0, 0.05, (rows, cols, 3)) + [0.0, 0.0, 0.5]
    N = gen.normal(0.0, 1.0, (rows, cols, 3))
    N /= np.linalg.norm(N, axis=2, keepdims=True)
    th = gen.uniform(0, 80, (rows, cols))
    T = gen.uniform(600, 650, (rows, cols))
    P[0, :3] = np.nan  # no point
    th[1, 1] = np.nan  # no angle
    T[2, 2] = np.nan  # a point without temperature stays in the cloud
    return SurfaceMap(
        points_camera_m=P,
        normals_camera=N,
        theta_deg=th,
        temperature_K=T,
        radiance_temperature_K=T - 30,
        metadata={"pipeline": {"matcher": "sgbm_refined"}},
    )


def test_npz_round_trip(tmp_path):
    s = _surface()
    path = write_surface_npz(tmp_path / "surface.npz", s)
    with np.load(path) as z:
        assert set(SURFACE_NPZ_KEYS) | {"metadata"} == set(z.files)
        assert z["points_camera_m"].shape == (6, 8, 3) and z["valid"].dtype == bool
        np.testing.assert_array_equal(z["valid"], s.valid)
        assert json.loads(str(z["metadata"]))["pipeline"]["matcher"] == "sgbm_refined"
    back = read_surface_npz(path)
    for k in ("points_camera_m", "normals_camera", "theta_deg", "temperature_K", "radiance_temperature_K"):
        np.testing.assert_array_equal(getattr(back, k), getattr(s, k))
    assert s.valid.sum() == 6 * 8 - 3 - 1


def test_ply_holds_the_valid_points_with_normals_and_temperature(tmp_path):
    s = _surface()
    v = read_ply_plain(write_surface_ply(tmp_path / "surface.ply", s))
    assert list(v) == ["x", "y", "z", "nx", "ny", "nz", "temperature", "theta"]  # Open3D reads x y z nx ny nz
    m = s.valid
    np.testing.assert_allclose(np.column_stack([v["x"], v["y"], v["z"]]), s.points_camera_m[m], rtol=1e-6)  # float32
    np.testing.assert_allclose(np.column_stack([v["nx"], v["ny"], v["nz"]]), s.normals_camera[m], atol=1e-7)
    np.testing.assert_allclose(v["temperature"], s.temperature_K[m], rtol=1e-6)
    assert np.isnan(v["temperature"]).sum() == 1


def test_ply_opens_in_open3d_where_installed(tmp_path):
    o3d = pytest.importorskip("open3d")  # optional, not a core dependency
    s = _surface()
    cloud = o3d.io.read_point_cloud(str(write_surface_ply(tmp_path / "surface.ply", s)))
    np.testing.assert_allclose(np.asarray(cloud.points), s.points_camera_m[s.valid], rtol=1e-6)
    assert cloud.has_normals()


def test_surface_map_checks_shapes(tmp_path):
    with pytest.raises(ValueError, match="rows, cols, 3"):
        SurfaceMap(points_camera_m=np.zeros((4, 4)), normals_camera=np.zeros((4, 4, 3)), theta_deg=np.zeros((4, 4)))
    with pytest.raises(ValueError, match="theta_deg must have shape"):
        SurfaceMap(points_camera_m=np.zeros((4, 4, 3)), normals_camera=np.zeros((4, 4, 3)), theta_deg=np.zeros((3, 4)))
    with pytest.raises(FileNotFoundError):
        read_surface_npz(tmp_path / "none.npz")
