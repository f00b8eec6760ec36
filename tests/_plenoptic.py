"""Exactly projected checkerboard image points through the simulator's plenoptic camera (test helper).

The oracle of the calibration and 3D-point tests: :func:`pyrosynth.sim.plenoptic.geometry.project_camera`, the
simulator's exact thin-lens geometry, for the true optics; recon is handed only the image points and the true
micro-image centres.  Frames: the simulator's camera frame is Mitsuba's (X left, Y up); recon's is OpenCV's.
"""

from __future__ import annotations

import math

import numpy as np

from pyrosynth.recon.plenoptic_calibration import BoardImagePoints, PlenopticDatasheet
from pyrosynth.recon.plenoptic_camera import MicrolensArray
from pyrosynth.sim.plenoptic.geometry import microlens_table, project_camera
from pyrosynth.sim.plenoptic.optics import PlenopticOptics, preset_parameters

FLIP = np.array([-1.0, -1.0, 1.0])  # Mitsuba camera frame <-> OpenCV camera frame
#: The checkerboard_poses preset's r29-like camera: focused on the board 520.7 mm away (Table II's image 1).
R29_F_MAIN = 0.04662040636119636


def r29(resolution=(2048, 1536)) -> PlenopticOptics:
    kw = preset_parameters("r29_like")
    kw["f_main"] = R29_F_MAIN
    return PlenopticOptics(**kw).cropped(resolution)


def rotation(axis, deg) -> np.ndarray:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    th = math.radians(deg)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * K @ K


def board(inner=(22, 10), square=0.004) -> np.ndarray:
    i, j = np.meshgrid(np.arange(inner[0]), np.arange(inner[1]))
    return np.stack([i.ravel() * square, j.ravel() * square, np.zeros(i.size)], axis=1)


def board_poses(o: PlenopticOptics, obj: np.ndarray, n_random: int = 4, rng=0, z=0.5207):
    """The checkerboard_poses preset's four (0°, 30° and −25° about the vertical, 35° about the horizontal) and
    ``n_random`` tilted 10–30° about random in-plane axes, the board's centre imaged at the sensor centre."""
    gen = np.random.default_rng(rng)
    poses = [
        (rotation([0, 1, 0], 0), z),
        (rotation([0, 1, 0], 30), z),
        (rotation([0, 1, 0], -25), z),
        (rotation([1, 0, 0], 35), z),
    ]
    for _ in range(n_random):
        ax = gen.normal(size=3)
        ax[2] = 0
        poses.append(
            (
                rotation(ax, gen.uniform(10, 30)) @ rotation([0, 0, 1], gen.uniform(-15, 15)),
                z + gen.uniform(-0.04, 0.04),
            )
        )
    cols, rows = o.resolution
    direction = (np.array([(cols - 1) / 2, (rows - 1) / 2]) - o.principal_point_px) * o.pixel_pitch / o.f_main
    out = []
    for R, zc in poses:
        centre = np.array([direction[0] * (zc - o.f_main), direction[1] * (zc - o.f_main), zc])
        out.append((R, centre - R @ obj.mean(axis=0)))
    return out


def true_mla(o: PlenopticOptics) -> MicrolensArray:
    table = microlens_table(o)
    return MicrolensArray(
        micro_image_centres_px=table.micro_image_centre_px,
        micro_image_radius_px=o.D * o.l_m / o.L / 2 / o.pixel_pitch,
        pitch_px=o.p * (1 + o.l_m / o.L) / o.pixel_pitch,
        layout=o.mla_layout,
    )


def image_points(o: PlenopticOptics, obj: np.ndarray, poses, noise_px: float = 0.0, rng=1, max_offset=0.7):
    """BoardImagePoints of every pose: the exact image points whose chief ray passes the stop and that lie within
    ``max_offset`` of a micro-image radius of their micro-image centre, plus Gaussian noise [px]."""
    table = microlens_table(o)
    gen = np.random.default_rng(rng)
    r_mi = o.D * o.l_m / o.L / 2 / o.pixel_pitch
    out, truth = [], []
    for n, (R, t) in enumerate(poses):
        P = obj @ R.T + t
        ip = project_camera(o, table, P * FLIP)
        C = table.micro_image_centre_px[ip.lens_id]
        keep = ip.chief_ray_passes & (np.hypot(*(ip.position_px - C).T) < max_offset * r_mi)
        uv = ip.position_px[keep] + gen.normal(0, noise_px, (int(keep.sum()), 2))
        out.append(BoardImagePoints(image=f"pose_{n:03d}", corner=ip.point_index[keep], lens=ip.lens_id[keep], uv=uv))
        truth.append(P)
    return out, truth


def datasheet(o: PlenopticOptics, prior=2e-4) -> PlenopticDatasheet:
    return PlenopticDatasheet(
        pixel_pitch=o.pixel_pitch,
        resolution=o.resolution,
        f_main=0.047,
        f_number=11.0,
        mla_pitch=o.p,
        f_MLA=o.f_MLA,
        mla_pitch_sigma_rel=prior,
    )
