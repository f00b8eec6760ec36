"""Checkerboard corners in raw plenoptic frames: the saddle fit on a closed-form corner, and the whole detector on a
board rendered through the r29-like camera against the simulator's exact image points (``project``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.special import erf

from pyrosynth.recon.plenoptic_camera import MicrolensArray
from pyrosynth.recon.plenoptic_centres import detect_micro_image_centres_Sun2016
from pyrosynth.recon.plenoptic_corners import detect_board_corners_plenoptic, fit_saddles


def test_saddle_fit_finds_a_closed_form_corner():
    """I = m + A erf(n1·(x − c)/√2σ) erf(n2·(x − c)/√2σ) sampled at pixel centres in 9 px discs (the r29-like
    micro-images), the corner up to 3 px off the disc centre: recovered to 1e-4 px without noise, to the
    Cramér-Rao-sized ~0.05 px with 2 % noise."""
    rng = np.random.default_rng(0)
    n = 200
    C = np.column_stack([rng.uniform(10, 190, n), rng.uniform(10, 190, n)]).round() + 0.3
    true = C + rng.uniform(-2.5, 2.5, (n, 2))
    ang = np.column_stack([rng.uniform(0, np.pi, n)])
    ang = np.column_stack([ang[:, 0], ang[:, 0] + rng.uniform(1.2, 1.9, n)])
    v, u = np.mgrid[0:200, 0:200].astype(float)
    R = np.full((200, 200), np.nan)
    start = true + rng.normal(0, 0.5, (n, 2))
    jitter = ang + rng.normal(0, 0.1, ang.shape)
    errs, errs_noisy = [], []
    for k in range(n):
        Rk = np.full_like(R, np.nan)
        sel = np.hypot(u - C[k, 0], v - C[k, 1]) <= 4.2
        du, dv = u[sel] - true[k, 0], v[sel] - true[k, 1]
        d1 = np.cos(ang[k, 0]) * du + np.sin(ang[k, 0]) * dv
        d2 = np.cos(ang[k, 1]) * du + np.sin(ang[k, 1]) * dv
        Rk[sel] = 0.45 + 0.4 * erf(d1 / (math.sqrt(2) * 0.7)) * erf(d2 / (math.sqrt(2) * 0.7))
        out = fit_saddles(Rk, C[k : k + 1], start[k : k + 1], jitter[k : k + 1], 4.0, iterations=30)
        if out["ok"][0]:
            errs.append(np.hypot(*(out["uv"][0] - true[k])))
        Rk[sel] += rng.normal(0, 0.02, sel.sum())
        out = fit_saddles(Rk, C[k : k + 1], start[k : k + 1], jitter[k : k + 1], 4.0, iterations=30)
        if out["ok"][0]:
            errs_noisy.append(np.hypot(*(out["uv"][0] - true[k])))
    assert len(errs) > 0.9 * n and np.median(errs) < 1e-4
    assert len(errs_noisy) > 0.9 * n and np.sqrt(np.mean(np.square(errs_noisy))) < 0.1


def _disc_blurred_saddle(corner, a1, a2, blur_px, size=15, ss=16):
    """A sharp saddle sign(n1·(x − c)) sign(n2·(x − c)) convolved with a uniform disc of diameter ``blur_px`` (a
    defocused microlens's blur) and integrated over each pixel's area (``ss`` × ``ss`` sub-samples)."""
    from scipy import ndimage

    g = (np.arange(size * ss) + 0.5) / ss - 0.5
    X, Y = np.meshgrid(g, g)
    d1 = np.cos(a1) * (X - corner[0]) + np.sin(a1) * (Y - corner[1])
    d2 = np.cos(a2) * (X - corner[0]) + np.sin(a2) * (Y - corner[1])
    img = np.sign(d1) * np.sign(d2)
    if blur_px > 0:
        R = blur_px / 2 * ss
        k = int(math.ceil(R))
        yy, xx = np.mgrid[-k : k + 1, -k : k + 1]
        K = (np.hypot(xx, yy) <= R).astype(float)
        img = ndimage.convolve(img, K / K.sum(), mode="nearest")
    return 0.5 + 0.35 * img.reshape(size, ss, size, ss).mean(axis=(1, 3))


@pytest.mark.parametrize("blur_px", [0.0, 0.8])
def test_saddle_fit_has_no_radial_scale_bias(blur_px):
    """The detector's fit (its 0.85 × 4.48 px window in a 4.48 px micro-image) on pixel-integrated saddles, sharp or
    blurred by a 0.8 px disc (a board ~600 mm away through the r29-like camera), the corner anywhere up to 0.65 of
    the radius from the micro-image centre (the detector's ``max_offset``): the errors' radial component scales
    with the corner's distance from the centre by less than 0.0015 (it would change β_m by as much; the case's
    frames showed −0.003 on its defocused boards with corners up to 0.75 of the radius,
    docs/plenoptic-calibration.md).  Without noise: RMS error < 0.06 px, 95 % within 0.1 px."""
    rng = np.random.default_rng(1)
    rho_err = []
    v, u = np.mgrid[0:15, 0:15]
    for _ in range(300):
        C = np.array([7.0, 7.0]) + rng.uniform(-0.5, 0.5, 2)
        rho, phi = 0.65 * 4.48 * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)  # the detector's max_offset
        e_r = np.array([math.cos(phi), math.sin(phi)])
        c = C + rho * e_r
        a1 = rng.uniform(0, math.pi)
        a2 = a1 + rng.uniform(1.2, 1.9)
        img = _disc_blurred_saddle(c, a1, a2, blur_px)
        img = np.where(np.hypot(u - C[0], v - C[1]) <= 4.48, img, np.nan)
        start = (c + rng.normal(0, 0.3, 2))[None]
        out = fit_saddles(img, C[None], start, np.array([[a1, a2]]) + rng.normal(0, 0.05, 2), 0.85 * 4.48)
        assert out["ok"][0]
        err = out["uv"][0] - c
        rho_err.append((rho, float(err @ e_r), float(np.hypot(*err))))
    r, radial, dist = np.array(rho_err).T
    assert np.percentile(dist, 95) < 0.1 and np.sqrt(np.mean(dist**2)) < 0.06  # the erf product's mismatch, pixel phase
    assert abs(np.sum(radial * r) / np.sum(r * r)) < 0.0015


@pytest.fixture(scope="module")
def rendered_board(mi):
    """A 10 x 6 board of 2.5 mm squares square to the r29-like camera (a 1024 x 768 window) at 520.7 mm, 16 spp,
    with the white image (uniform unit radiance, 32 spp) and the true image points."""

    from _plenoptic import R29_F_MAIN

    from pyrosynth.sim.cameras.factory import camera_from_dict
    from pyrosynth.sim.mitsuba.plugins.plenoptic_sensor import optics_properties
    from pyrosynth.sim.truth.plenoptic_board import board_truth
    from pyrosynth.validation.cases.harness import StageTimer, render
    from pyrosynth.validation.sessions.plenoptic import board_scene

    cam = camera_from_dict(
        {
            "name": "rgb",
            "model": "plenoptic",
            "preset": "r29_like",
            "f_main": R29_F_MAIN,
            "position": [0.0, -0.5207, 0.0],
            "look_at": [0.0, 0.0, 0.0],
        },
        "camera",
    ).cropped((1024, 768))
    scene = board_scene(cam, inner_corners=(10, 6), square_size=0.0025, distance=0.5207, spp=16)
    _, images = render(scene, StageTimer(0))
    o = cam.optics
    sensor = mi.load_dict(
        {
            "type": "plenoptic",
            **optics_properties(o),
            "to_world": mi.ScalarTransform4f(),
            "film": {
                "type": "hdrfilm",
                "width": o.resolution[0],
                "height": o.resolution[1],
                "rfilter": {"type": "box"},
            },
        }
    )
    white = sensor.render_white(32, 5)
    truth = board_truth(cam, scene.world.targets[0])
    return images["rgb"].sum(axis=-1), white, cam, truth


def test_board_corners_in_a_rendered_frame(rendered_board):
    frame, white, cam, truth = rendered_board
    o = cam.optics
    found = detect_micro_image_centres_Sun2016(white, pitch_px=o.p / o.pixel_pitch)
    mla = MicrolensArray(
        micro_image_centres_px=found.centres_px, micro_image_radius_px=found.radius_px, pitch_px=found.lattice.pitch_px
    )
    res = detect_board_corners_plenoptic(frame, white, mla, (10, 6), image="pose")
    assert res is not None
    assert len(res.per_corner) == 60  # every inner corner, each in >= 3 micro-images
    # λ = (1 + β_m)/(1 + l_m/L) at the board (square to the camera: one depth)
    lam_true = (1 + float(np.mean(truth["beta_m"]))) / (1 + o.l_m / o.L)
    assert res.lam == pytest.approx(lam_true, abs=0.01)  # the search's global value, before per-corner fits
    # image points against the exact ones: match lens by centre, corner by the board's 180° symmetry
    from pyrosynth.sim.plenoptic.geometry import microlens_table

    table = microlens_table(o)
    _, lens = cKDTree(table.micro_image_centre_px).query(mla.micro_image_centres_px)
    key = {(int(p), int(k)): xy for p, k, xy in zip(truth["point"], truth["lens"], truth["uv_px"])}
    best = None
    for order in (np.arange(60), np.arange(60)[::-1]):
        e = [
            uv - key[(int(order[c]), int(lens[k]))]
            for c, k, uv in zip(res.points.corner, res.points.lens, res.points.uv)
            if (int(order[c]), int(lens[k])) in key
        ]
        if e and (best is None or len(e) > len(best)):
            best = np.array(e)
    assert len(best) == len(res.points.uv) > 400
    # no bias: the mean of ~500 errors of ~0.15 px each is within 3σ ≈ 0.02 px of zero
    assert np.all(np.abs(best.mean(axis=0)) < 0.03)
    # the scatter at 16 spp in 9 px micro-images: ~0.14 px per coordinate as measured here (Monte Carlo noise and
    # the erf-product model of a non-orthogonal blurred corner)
    assert np.all(best.std(axis=0) < 0.18)


def _synthetic_board(noise: float, rng: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """An 8-bit image of a 8 x 4-square board (40 px squares, a white margin, turned by 10 deg) on a dark noisy
    surround, and its 7 x 3 inner corners (row by row) [px], from the closed form."""
    h, w, sq, a = 360, 520, 40.0, math.radians(10.0)
    o = np.array([90.0, 70.0])
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    yy, xx = np.mgrid[0:h, 0:w] + 0.0
    uv = (np.stack([xx - o[0], yy - o[1]], -1) @ R) / sq  # board coordinates [squares]
    u, v = uv[..., 0], uv[..., 1]
    on_board = (u > -0.3) & (u < 8.3) & (v > -0.3) & (v < 4.3)
    squares = (u >= 0) & (u < 8) & (v >= 0) & (v < 4)
    dark = squares & ((np.floor(u) + np.floor(v)) % 2 == 0)
    img = np.where(on_board, np.where(dark, 30.0, 220.0), 10.0)
    img += np.random.default_rng(rng).normal(0.0, noise, img.shape)
    i, j = np.meshgrid(np.arange(1, 8), np.arange(1, 4))
    corners = o + (np.stack([i.ravel(), j.ravel()], 1) * sq) @ R.T
    return np.clip(img, 0, 255).astype(np.uint8), corners


def test_board_cells_alternate_accepts_a_board_and_rejects_grids_off_it():
    """The check on OpenCV's grids: the true corners of a closed-form board pass; the same grid moved by half a
    square (cell centres on the corners: no contrast) or onto the dark surround, or with its rows swapped (the
    squares no longer alternate), fails."""
    from pyrosynth.recon.plenoptic_corners import board_cells_alternate

    img, V = _synthetic_board(noise=8.0)
    assert board_cells_alternate(img, V, (7, 3))
    assert board_cells_alternate(img, V[::-1], (7, 3))  # the 180-degree order is the same board
    d = (V[1] - V[0]) / 2 + (V[7] - V[0]) / 2
    assert not board_cells_alternate(img, V + d, (7, 3))
    assert not board_cells_alternate(img, V - V.min(axis=0) + 2.0, (7, 3))  # top-left, mostly off the board
    G = V.reshape(3, 7, 2)
    assert not board_cells_alternate(img, G[[1, 0, 2]].reshape(-1, 2), (7, 3))


def test_find_chessboard_finds_the_board_whatever_came_before():
    """The corner finder on a noisy closed-form board: the corners within 1 px of the truth, in either order (they
    only start the saddle fits, which reach 1.5 px, at |β| ≤ 0.6 of a 2 px virtual pixel); None on noise alone;
    and the same corners to the bit after a search in noise (OpenCV's random generator is seeded per search)."""
    from pyrosynth.recon.plenoptic_corners import _find_chessboard

    img, V = _synthetic_board(noise=25.0)
    first = _find_chessboard(img, (7, 3))
    assert first is not None
    err = min(np.abs(first - V).max(), np.abs(first[::-1] - V).max())
    assert err < 1.0, err
    noise = np.random.default_rng(3).integers(0, 256, img.shape).astype(np.uint8)
    assert _find_chessboard(noise, (7, 3)) is None
    again = _find_chessboard(img, (7, 3))
    assert again is not None and np.array_equal(again, first)


@pytest.mark.parametrize(
    "option, value",
    [
        ("min_white_fraction", 50.0),
        ("max_offset", 0.0),
        ("fit_fraction", 1.5),
        ("render_step", -1.0),
        ("max_offset", math.nan),
    ],
)
def test_corner_step_options_out_of_range_are_refused(option, value):
    """Fractions outside their range (a percentage given for a fraction, say) are refused in one line naming the
    option, its range and unit, before the frame is read."""
    mla = MicrolensArray(
        micro_image_centres_px=np.array([[5.0, 5.0], [15.0, 5.0]]), micro_image_radius_px=4.0, pitch_px=10.0
    )
    frame = np.ones((20, 20))
    with pytest.raises(ValueError, match=rf"{option} must be in .* \[(-|px)\]; got"):
        detect_board_corners_plenoptic(frame, frame, mla, (3, 2), **{option: value})
