"""recon's plenoptic model against the simulator's exact ray geometry (an independent implementation).

Oracle: :mod:`pyrosynth.sim.plenoptic.geometry` — ``project_camera`` (every image point of a 3D point) and
``principal_rays_camera`` — for the true optics.  recon's model is written from the papers' equations alone;
both are float64, so agreement is to ~1e-9 px / 1e-12 relative (round-off of sums of ~1e3-px terms).
Frames: the simulator's camera frame is Mitsuba's (X left, Y up, Z forward); recon's is OpenCV's
(x right, y down, z forward): x = −X, y = −Y.
"""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.recon.plenoptic_camera import (
    CalibratedPlenopticCamera,
    MicrolensArray,
    PlenopticIntrinsics,
    image_points,
    triangulate_corresponding_points,
)
from pyrosynth.sim.plenoptic.geometry import microlens_table, principal_rays_camera, project_camera
from pyrosynth.sim.plenoptic.optics import PlenopticOptics, preset_parameters

FLIP = np.array([-1.0, -1.0, 1.0])  # Mitsuba camera frame <-> OpenCV camera frame


def true_model(o: PlenopticOptics) -> tuple[PlenopticIntrinsics, MicrolensArray, object]:
    table = microlens_table(o)
    intr = PlenopticIntrinsics(
        pixel_pitch=o.pixel_pitch, f=o.f_main, L=o.L, l_m=o.l_m, principal_point_px=o.principal_point_px
    )
    r = o.D * o.l_m / o.L / 2 / o.pixel_pitch  # the stop's image through a lens centre (circumscribed circle)
    pitch = o.p * (1 + o.l_m / o.L) / o.pixel_pitch
    mla = MicrolensArray(
        micro_image_centres_px=table.micro_image_centre_px,
        micro_image_radius_px=r,
        pitch_px=pitch,
        layout=o.mla_layout,
        lens_type=table.lens_type,
    )
    return intr, mla, table


def optics(name: str, resolution=(640, 480), **kw) -> PlenopticOptics:
    p = {**preset_parameters(name), "resolution": resolution, **kw}
    if name == "r29_like":
        p["f_main"] = 0.04662040636119636  # the checkerboard_poses preset: focused on the board at 520.7 mm
        p.pop("principal_point_px")
    return PlenopticOptics(**p)


@pytest.mark.parametrize("name", ["r29_like", "raytrix_r8_like"])
def test_image_points_equal_the_simulators_projection(name):
    o = optics(name, main_aperture_sides=0) if name == "raytrix_r8_like" else optics(name)
    intr, mla, table = true_model(o)
    rng = np.random.default_rng(1)
    z = rng.uniform(0.35, 0.7, 40) if name == "r29_like" else rng.uniform(0.22, 0.4, 40)
    V = rng.uniform(-0.35, 0.35, (40, 2)) * np.array(o.sensor_size)  # virtual image within the sensor [m]
    P = np.column_stack([V * (z[:, None] - o.f_main) / o.f_main, z])  # OpenCV frame
    ours = image_points(intr, mla, P, max_offset_fraction=0.98)
    sim = project_camera(o, table, P * FLIP)
    assert len(ours) > 40 * 4
    sim_pos = {
        (int(p), int(k)): xy
        for p, k, xy, chief in zip(sim.point_index, sim.lens_id, sim.position_px, sim.chief_ray_passes)
        if chief
    }
    matched = 0
    for p, k, xy in zip(ours.point_index, ours.lens_index, ours.position_px):
        if (int(p), int(k)) in sim_pos:  # the simulator drops image points beyond the sensor edge
            np.testing.assert_allclose(xy, sim_pos[(int(p), int(k))], atol=1e-7)  # float64 round-off
            matched += 1
        else:
            u, v = xy
            assert not (0 <= u <= o.resolution[0] - 1 and 0 <= v <= o.resolution[1] - 1), (p, k, xy)
    assert matched > 0.8 * len(ours)
    # inside its micro-image (offset < 98 % of the radius) <=> the chief ray passes the stop (circular stop)
    ours_keys = set(zip(ours.point_index.tolist(), ours.lens_index.tolist()))
    inner = [
        key
        for key, xy in sim_pos.items()
        if 1 <= xy[0] <= o.resolution[0] - 2
        and 1 <= xy[1] <= o.resolution[1] - 2
        and np.hypot(*(xy - table.micro_image_centre_px[key[1]])) < 0.97 * mla.micro_image_radius_px
    ]
    assert set(inner) <= ours_keys


@pytest.mark.parametrize("name", ["r29_like", "raytrix_r8_like"])
def test_triangulation_recovers_points_from_exact_image_points(name):
    """Light-field paper eqs. 5-8 on exactly projected spots: the point back to float64 round-off."""
    o = optics(name)
    intr, mla, table = true_model(o)
    rng = np.random.default_rng(2)
    # depths where the virtual image lies well behind the MLA (S_v -> 0 near 0.36 m for the R8: no disparity)
    z = rng.uniform(0.35, 0.7, 20) if name == "r29_like" else rng.uniform(0.2, 0.32, 20)
    V = rng.uniform(-0.3, 0.3, (20, 2)) * np.array(o.sensor_size)
    P = np.column_stack([V * (z[:, None] - o.f_main) / o.f_main, z])
    sim = project_camera(o, table, P * FLIP)
    for n in range(len(P)):
        sel = (sim.point_index == n) & sim.chief_ray_passes
        assert sel.sum() >= 2
        M = table.centre_px[sim.lens_id[sel]]
        out = triangulate_corresponding_points(intr, M, sim.position_px[sel])
        np.testing.assert_allclose(out["point"], P[n], rtol=1e-9, atol=1e-12)
        assert out["beta_m"] == pytest.approx(o.l_m / float(sim.S_v[n]), rel=1e-9)


@pytest.mark.parametrize("name", ["r29_like", "raytrix_r8_like"])
def test_principal_rays_equal_the_simulators(name):
    o = optics(name, resolution=(256, 192), **({"main_aperture_sides": 0} if name == "raytrix_r8_like" else {}))
    intr, mla, table = true_model(o)
    cam = CalibratedPlenopticCamera(intrinsics=intr, mla=mla, resolution=o.resolution)
    ours = cam.principal_rays()
    sim = principal_rays_camera(o, table)
    same_lens = ours["lens_index"] == sim["lens_id"]  # both take the nearest micro-image centre (ties aside)
    assert same_lens.mean() > 0.999
    np.testing.assert_allclose(ours["origin"][same_lens], (sim["origin"] * FLIP)[same_lens], atol=1e-12)
    np.testing.assert_allclose(ours["direction"][same_lens], (sim["direction"] * FLIP)[same_lens], atol=1e-12)
    # recon's validity (inside the micro-image circle) vs the exact stop test: they differ only at the rim
    agree = ours["valid"] == sim["valid"]
    assert agree.mean() > 0.97


def test_principal_ray_validity_of_a_polygonal_stop_is_within_the_circle():
    """recon models the micro-image as the circle round the stop's image: with the R8's pentagonal stop every
    valid pixel of the simulator is valid for recon too (the circle circumscribes the pentagon)."""
    o = optics("raytrix_r8_like", resolution=(256, 192))
    intr, mla, table = true_model(o)
    ours = CalibratedPlenopticCamera(intrinsics=intr, mla=mla, resolution=o.resolution).principal_rays()
    sim = principal_rays_camera(o, table)
    assert np.all(ours["valid"][sim["valid"]])


def test_principal_ray_through_a_world_pose():
    o = optics("r29_like", resolution=(96, 64))
    intr, mla, _ = true_model(o)
    th = 0.3
    R = np.array([[np.cos(th), 0, np.sin(th)], [0, 1, 0], [-np.sin(th), 0, np.cos(th)]])
    t = np.array([0.01, -0.02, 0.5])
    cam = CalibratedPlenopticCamera(intrinsics=intr, mla=mla, resolution=o.resolution)
    posed = cam.with_pose(R, t)
    a, b = cam.principal_rays(), posed.principal_rays()
    np.testing.assert_allclose(b["origin"] @ R.T + t, a["origin"], atol=1e-12)
    np.testing.assert_allclose(b["direction"] @ R.T, a["direction"], atol=1e-12)


def test_intrinsics_reject_millimetres_and_bad_order():
    with pytest.raises(ValueError, match="millimetres"):
        PlenopticIntrinsics(pixel_pitch=5.5e-6, f=46.6, L=0.0486, l_m=0.00059, principal_point_px=(0, 0))
    with pytest.raises(ValueError, match="l_m"):
        PlenopticIntrinsics(pixel_pitch=5.5e-6, f=0.0466, L=0.0005, l_m=0.00059, principal_point_px=(0, 0))


def test_read_out_window_and_binning_equal_the_simulators_camera_at_that_pitch():
    """A camera calibrated at full resolution, read out through a window and binned 4 x 4, is the simulator's camera
    with 4x the pixel pitch and that window's principal point: same micro-image centres, radius and pitch, and the
    same principal rays of every pixel (oracle: the simulator's own microlens table at the other pitch)."""
    b, off = 4, (8, 12)
    native = optics("raytrix_r8_like", resolution=(256, 192), main_aperture_sides=0)
    u0, v0 = native.principal_point_px
    size = (224, 160)
    binned = PlenopticOptics(
        **{
            **preset_parameters("raytrix_r8_like"),
            "main_aperture_sides": 0,
            "resolution": (size[0] // b, size[1] // b),
            "pixel_pitch": native.pixel_pitch * b,
            "principal_point_px": ((u0 - off[0] + 0.5) / b - 0.5, (v0 - off[1] + 0.5) / b - 0.5),
        }
    )
    intr, mla, _ = true_model(native)
    got = CalibratedPlenopticCamera(intrinsics=intr, mla=mla, resolution=native.resolution).read_out(
        offset_px=off, resolution=size, binning=b
    )
    intr_b, mla_b, table_b = true_model(binned)
    assert got.resolution == binned.resolution
    np.testing.assert_allclose(got.intrinsics.pixel_pitch, intr_b.pixel_pitch, rtol=1e-15)
    np.testing.assert_allclose(got.intrinsics.pp, intr_b.pp, atol=1e-12)
    np.testing.assert_allclose(got.mla.micro_image_radius_px, mla_b.micro_image_radius_px, rtol=1e-12)
    np.testing.assert_allclose(got.mla.pitch_px, mla_b.pitch_px, rtol=1e-12)
    d, k = got.mla.nearest(mla_b.micro_image_centres_px)
    inside = np.all((mla_b.micro_image_centres_px >= 0) & (mla_b.micro_image_centres_px < binned.resolution), axis=1)
    assert inside.sum() > 20
    assert d[inside].max() < 1e-9
    np.testing.assert_array_equal(got.mla.lens_type[k[inside]], table_b.lens_type[inside])
    ours = got.principal_rays()
    sim = principal_rays_camera(binned, table_b)
    np.testing.assert_allclose(ours["direction"], sim["direction"] * FLIP, atol=1e-12)
    np.testing.assert_allclose(ours["origin"], sim["origin"] * FLIP, atol=1e-12)


def test_read_out_refuses_a_window_off_the_sensor_or_a_bad_binning():
    intr, mla, _ = true_model(optics("r29_like", resolution=(96, 64)))
    cam = CalibratedPlenopticCamera(intrinsics=intr, mla=mla, resolution=(96, 64))
    with pytest.raises(ValueError, match="does not fit"):
        cam.read_out(offset_px=(8, 0), resolution=(96, 64))
    with pytest.raises(ValueError, match="multiple of the binning 5"):
        cam.read_out(binning=5)
    with pytest.raises(ValueError, match="binning must be an integer"):
        cam.read_out(binning=0)
    with pytest.raises(ValueError, match="offset_px"):
        cam.read_out(offset_px=(-1, 0))


def _rot(axis, deg):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    t = np.radians(deg)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K


@pytest.mark.parametrize("turned", [False, True])
def test_world_pose_from_a_board_of_known_placement(turned):
    """The board → camera pose of one image and the board's world placement give the camera's world pose, whichever
    of the two corner orders (as is, or turned by 180°) the detector used; oracle: the pose the data were made from,
    and the corners' world positions mapped through it."""
    from pyrosynth.recon.plenoptic_camera import world_pose_from_board

    cols, rows, s = 12, 4, 0.002
    R_c = _rot([0.3, 1.0, 0.2], 95.0)  # world -> camera
    t_c = np.array([0.004, -0.002, 0.31])
    B = np.eye(4)
    B[:3, :3] = _rot([1.0, 0.0, 0.4], 80.0)
    B[:3, 3] = [0.01, -0.003, 0.02]
    Rb, tb = R_c @ B[:3, :3], R_c @ B[:3, 3] + t_c  # board -> camera
    p = np.stack(np.meshgrid(np.arange(cols) * s, np.arange(rows) * s), -1).reshape(-1, 2)
    p = np.c_[p, np.zeros(len(p))]
    if turned:  # the detector counted from the far corner: detected p_k is the lab's corner n-1-k
        Rb, tb = Rb @ np.diag([-1.0, -1.0, 1.0]), Rb @ [(cols - 1) * s, (rows - 1) * s, 0.0] + tb
        p_lab = p[::-1]
    else:
        p_lab = p
    up = R_c.T @ np.array([0.0, -1.0, 0.0]) + 0.2 * np.array([1.0, 0.0, 0.0])  # the mounting, roughly
    R, t = world_pose_from_board(Rb, tb, B, inner_corners=(cols, rows), square_size=s, image_up_world=up)
    np.testing.assert_allclose(R, R_c, atol=1e-12)
    np.testing.assert_allclose(t, t_c, atol=1e-12)
    X = p_lab @ B[:3, :3].T + B[:3, 3]  # the world corners detected as p
    np.testing.assert_allclose(X @ R.T + t, p @ Rb.T + tb, atol=1e-12)


def test_world_pose_from_board_refuses_what_it_cannot_settle():
    """A placement that is not a rigid motion, and a mounting "up" along the view's axis (it cannot tell the two
    corner orders apart), are refused in one line."""
    from pyrosynth.recon.plenoptic_camera import world_pose_from_board

    Rb, tb = _rot([0.0, 1.0, 0.0], 10.0), np.array([0.0, 0.0, 0.3])
    B = np.eye(4)
    kw = {"inner_corners": (7, 3), "square_size": 0.003}
    world_pose_from_board(Rb, tb, B, image_up_world=[0.0, -1.0, 0.0], **kw)
    B2 = B.copy()
    B2[:3, :3] *= 1.01  # a scale, not a rotation
    with pytest.raises(ValueError, match="proper rotation"):
        world_pose_from_board(Rb, tb, B2, image_up_world=[0.0, -1.0, 0.0], **kw)
    B3 = B.copy()
    B3[0, 0] = -1.0  # a mirror
    with pytest.raises(ValueError, match="proper rotation"):
        world_pose_from_board(Rb, tb, B3, image_up_world=[0.0, -1.0, 0.0], **kw)
    axis = Rb.T @ np.array([0.0, 0.0, 1.0])  # the camera's optical axis in the board's (= world's) frame
    with pytest.raises(ValueError, match="corner orders"):
        world_pose_from_board(Rb, tb, B, image_up_world=axis, **kw)
