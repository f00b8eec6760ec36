"""Calibration sessions through a focused plenoptic camera: white images and checkerboard views.

The calibration paper (Sun et al. 2016) detects micro-image centres in white images and calibrates on a
22 × 10 checkerboard in four poses (Table II); these recipes record both, in the lab layout of
:func:`pyrosynth.validation.sessions.recipes.record_session`, with the plenoptic ground truth of
:mod:`pyrosynth.sim.truth.plenoptic_board` added under ``DIR/ground_truth/plenoptic/<camera>/``
(``microlenses.npz``, ``camera_paper.json``, ``<shot>.npz`` per board shot).

* :func:`white_scene` / :func:`white_session` — a sintered-PTFE diffuser (Lambertian, ρ = 0.99) filling the field,
  lit uniformly by a distant 3000 K source 30° off its normal (the ``white_plate`` preset's set-up), at several
  exposures (fractions of the ADC range), with dark frames at each.  Monte Carlo noise: the white image's
  centres average out over the lattice (16 spp put the r29-like camera's full-sensor centres within 0.007 px;
  docs/plenoptic-calibration.md), so the white images need no more than the board frames.
* :func:`board_scene`, :func:`paper_board_poses`, :func:`random_board_poses_plenoptic` and
  :func:`board_session` — the board lit by a 3000 K tungsten lamp, in the ``checkerboard_poses`` preset's four
  poses (the board square to the camera, turned 30° and −25° about the vertical, 35° about the horizontal) and in
  random poses (tilted 10–35° about random in-plane axes, turned ±15° in its plane, shifted and moved in depth),
  each kept only when its whole virtual image, with a margin of two micro-images, falls on the sensor.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.constants import sigma as STEFAN_BOLTZMANN

from pyrosynth.scenes.lights import BlackbodySpectrum, DirectionalLight, PointLamp
from pyrosynth.scenes.material_presets import material_preset
from pyrosynth.scenes.objects import Plate, World
from pyrosynth.scenes.targets import Checkerboard
from pyrosynth.sim.mitsuba.scene import RenderSettings, Scene
from pyrosynth.validation.sessions.recipes import Session, Shot, record_session

__all__ = [
    "white_scene",
    "white_session",
    "board_scene",
    "paper_board_poses",
    "random_board_poses_plenoptic",
    "board_visible_plenoptic",
    "board_session",
    "write_plenoptic_session_truth",
    "record_plenoptic_session",
    "exposure_for_level",
]

_LAMP_T = 3000.0


def _frame(camera: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(position, forward, right, up) of a camera in the world [m], [-] (right and up as the image shows them)."""
    M = camera.to_world()  # columns: +X = left of the view, +Y = up, +Z = forward
    return M[:3, 3].copy(), M[:3, 2].copy(), -M[:3, 0], M[:3, 1].copy()


def _sensor_centre_point(camera: Any, z: float) -> np.ndarray:
    """The world point at depth ``z`` [m] whose virtual image falls on the sensor's centre [m] (the optical axis
    meets the sensor at the principal point, which a sensor window need not centre)."""
    C, fwd, right, up = _frame(camera)
    o = camera.optics
    cols, rows = o.resolution
    u0, v0 = o.principal_point_px
    k = o.pixel_pitch * (z - o.f_main) / o.f_main
    return C + z * fwd + ((cols - 1) / 2 - u0) * k * right - ((rows - 1) / 2 - v0) * k * up


def exposure_for_level(camera: Any, band_radiance: np.ndarray, level: float) -> float:
    """Integration time [s] at which the brightest channel of a pixel on a microlens axis seeing ``band_radiance``
    (per channel) [W m⁻² sr⁻¹] reads ``level`` × the ADC range above the offset (dark signal included)."""
    s = camera.sensor
    e_per_L = s.electrons_per_band_radiance(camera.bands) / s.integration_time  # e⁻ per (W m⁻² sr⁻¹) per s
    per_t = e_per_L * np.asarray(band_radiance, float) + s.dark_current
    return float(min(10.0, level * (s.adc_max - s.offset) / s.gain / per_t.max()))


def _lit_radiance(camera: Any, reflectance: float, irradiance: float) -> np.ndarray:
    """Band radiance per channel of a grey Lambertian surface of ``reflectance`` under ``irradiance`` [W m⁻²] of a
    3000 K blackbody spectrum: ρ E ∫S B_λ dλ/(σT⁴) [W m⁻² sr⁻¹]."""
    return np.array(
        [
            reflectance * irradiance * float(ch.band_radiance(_LAMP_T, 1.0)) / (STEFAN_BOLTZMANN * _LAMP_T**4)
            for ch in camera.bands.channels
        ]
    )


def white_scene(
    camera: Any,
    *,
    distance: float | None = None,
    irradiance: float = 10.0,
    spp: int = 16,
    seed: int = 0,
    nodes_per_band: int = 2,
    stop_fraction: float = 1.0,
    name: str = "plenoptic_white",
) -> Scene:
    """A diffuser filling the field of ``camera`` at ``distance`` [m] (default its focus distance), lit by a distant
    3000 K source of ``irradiance`` [W m⁻²] arriving 30° off the plate's normal.  ``nodes_per_band``: the
    spectral quadrature (2 by default: a grey surface under one smooth lamp spectrum needs no more for geometry; the
    render time grows with it).  ``stop_fraction``: the main lens's stop closed to this fraction of its diameter
    for the white images, as labs do where a matched stop's blurred micro-images overlap (the R8-like camera's
    pentagon): the micro-image centres, the projections of the main lens's centre, do not depend on the stop's size,
    and a pixel on a microlens axis still sees the whole microlens aperture (same exposure)."""
    if not 0.3 <= stop_fraction <= 1.0:
        raise ValueError(f"stop_fraction must be in [0.3, 1] (of the main lens's stop diameter); got {stop_fraction!r}")
    if stop_fraction != 1.0:
        from pyrosynth.sim.plenoptic.optics import FNumberMismatchWarning

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FNumberMismatchWarning)  # a closed stop leaves gaps: intended
            camera = replace(camera, optics=replace(camera.optics, D=stop_fraction * camera.optics.D))
    C, fwd, right, up = _frame(camera)
    o = camera.optics
    z = float(distance if distance is not None else o.focus_distance)
    w, h = o.sensor_size
    size = 2.0 * max(w, h) * z / float(o.image_distance(z)) + 0.02
    centre = _sensor_centre_point(camera, z)
    plate = Plate(
        name="diffuser",
        center=tuple(centre),
        size=(size, size),
        normal=tuple(-fwd),
        up=tuple(up),
        material=material_preset("white_diffuser"),
        temperature=295.65,
    )
    direction = math.cos(math.radians(30.0)) * fwd + math.sin(math.radians(30.0)) * right
    lamp = DirectionalLight(
        name="flat_field_lamp",
        direction=tuple(direction),
        irradiance=irradiance,
        spectrum=BlackbodySpectrum(temperature=_LAMP_T),
    )
    return Scene(
        name=name,
        world=World(plates=(plate,), lights=(lamp,)),
        cameras=(camera,),
        render=RenderSettings(spp=spp, background_temperature=295.65, max_depth=1, nodes_per_band=nodes_per_band),
        seed=seed,
    )


def white_session(
    scene: Scene, *, levels: tuple[float, ...] = (0.35, 0.7), frames: int = 4, name: str = "white"
) -> Session:
    """White images at the exposures putting the diffuser at ``levels`` of the ADC range, and dark frames at each."""
    cam = scene.cameras[0]
    plate, lamp = scene.world.plates[0], scene.world.lights[0]
    cos_i = abs(float(np.dot(plate.normal, lamp.direction)))
    L = _lit_radiance(cam, 1.0 - plate.material.emissivity, lamp.irradiance * cos_i)
    shots = []
    for level in levels:
        t = exposure_for_level(cam, L, level)
        shots += [
            Shot(label=f"white_t{t:.6e}s", integration_time=t, frames=frames),
            Shot(label=f"dark_t{t:.6e}s", integration_time=t, frames=frames, dark=True),
        ]
    return Session(name=name, scene=scene, shots=tuple(shots), surface_truth=False)


def board_scene(
    camera: Any,
    *,
    inner_corners: tuple[int, int] = (22, 10),
    square_size: float = 0.005,
    margin: float | None = None,
    distance: float | None = None,
    lamp_flux: float = 100.0,
    spp: int = 8,
    seed: int = 0,
    nodes_per_band: int = 2,
    name: str = "plenoptic_checkerboard",
) -> Scene:
    """The printed board (white ``margin`` [m] round the squares, default one square) square to ``camera`` at
    ``distance`` [m] (default its focus distance), its centre seen at the sensor's centre, a 3000 K point lamp of
    ``lamp_flux`` [W] 0.15 m above, 0.15 m to the right of and 0.2 m in front of the camera (the
    ``checkerboard_poses`` preset's lamp); ``nodes_per_band`` as :func:`white_scene`."""
    C, fwd, right, up = _frame(camera)
    z = float(distance if distance is not None else camera.optics.focus_distance)
    board = Checkerboard(
        name="board",
        center=tuple(_sensor_centre_point(camera, z)),
        square_size=square_size,
        normal=tuple(-fwd),
        up=tuple(up),
        inner_corners=inner_corners,
        margin=margin,
        temperature=295.65,
    )
    lamp = PointLamp(
        name="tungsten_lamp",
        position=tuple(C + 0.15 * up + 0.15 * right + 0.2 * fwd),
        radiant_flux=lamp_flux,
        spectrum=BlackbodySpectrum(temperature=_LAMP_T),
    )
    return Scene(
        name=name,
        world=World(targets=(board,), lights=(lamp,)),
        cameras=(camera,),
        render=RenderSettings(spp=spp, background_temperature=295.65, max_depth=1, nodes_per_band=nodes_per_band),
        seed=seed,
    )


def _posed(board: Checkerboard, centre: np.ndarray, normal: np.ndarray, up: np.ndarray) -> Checkerboard:
    return replace(
        board,
        center=tuple(centre),
        normal=tuple(normal / np.linalg.norm(normal)),
        up=tuple(up / np.linalg.norm(up)),
        facing=None,
        angle_deg=0.0,
    )


def _rotate(v: np.ndarray, axis: np.ndarray, deg: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    t = math.radians(deg)
    return v * math.cos(t) + np.cross(a, v) * math.sin(t) + a * np.dot(a, v) * (1 - math.cos(t))


def paper_board_poses(board: Checkerboard, camera: Any) -> tuple[Checkerboard, ...]:
    """The ``checkerboard_poses`` preset's four poses of ``board`` (its centre kept): square to the camera, turned
    30° and −25° about the camera's vertical, 35° about its horizontal."""
    C, fwd, right, up = _frame(camera)
    centre = np.asarray(board.center, float)
    n0 = (C - centre) / np.linalg.norm(C - centre)
    b_up = up - np.dot(up, n0) * n0  # the board's own vertical and horizontal, square to the line of sight
    b_up /= np.linalg.norm(b_up)
    b_right = np.cross(b_up, n0)
    out = []
    for axis, deg in ((b_up, 0.0), (b_up, 30.0), (b_up, -25.0), (b_right, 35.0)):
        out.append(_posed(board, centre, _rotate(n0, axis, deg), _rotate(b_up, axis, deg)))
    return tuple(out)


def board_visible_plenoptic(camera: Any, board: Checkerboard, *, margin_micro_images: float = 2.0) -> bool:
    """Whether the whole board's virtual image (margin included) lies on the sensor with ``margin_micro_images``
    micro-image pitches to spare (every corner then has its full set of image points), the board in front of
    the camera, facing it within 60°."""
    from pyrosynth.scenes.objects import rectangle_corners

    o = camera.optics
    C = np.asarray(camera.position, float)
    v = C - np.asarray(board.center)
    if float(np.dot(v, board.normal)) < math.cos(math.radians(60.0)) * float(np.linalg.norm(v)):
        return False
    outline = np.array(rectangle_corners(board.center, board.frame(), board.size))
    s = np.linspace(0.0, 1.0, 5)[:, None]
    edges = np.concatenate([outline[i] + s * (outline[(i + 1) % 4] - outline[i]) for i in range(4)])
    P = camera.world_to_camera(edges)
    if np.any(P[:, 2] <= o.f_main * 1.01):
        return False
    b = o.image_distance(P[:, 2])
    u0, v0 = o.principal_point_px
    u = -b / P[:, 2] * P[:, 0] / o.pixel_pitch + u0
    vv = -b / P[:, 2] * P[:, 1] / o.pixel_pitch + v0
    m = margin_micro_images * o.p * (1 + o.l_m / o.L) / o.pixel_pitch
    cols, rows = o.resolution
    return bool(np.all((u >= m) & (u <= cols - 1 - m) & (vv >= m) & (vv <= rows - 1 - m)))


def random_board_poses_plenoptic(
    board: Checkerboard,
    camera: Any,
    n: int,
    *,
    rng: np.random.Generator | int | None = 0,
    tilt_deg: tuple[float, float] = (10.0, 35.0),
    max_roll_deg: float = 15.0,
    shift_fraction: float = 0.1,
    depth_fraction: float = 0.06,
    stratified: bool = False,
    max_tries: int = 2000,
) -> tuple[Checkerboard, ...]:
    """``n`` random poses of ``board`` round its scene pose that the camera sees whole (module docstring); the shift
    is up to ``shift_fraction`` of the board's distance across the view, the depth change up to ``depth_fraction``.
    ``stratified``: pose k's depth change is drawn from the k-th of n equal parts of ±``depth_fraction`` (nearest
    first), so that the poses spread over the whole depth range (what fixes a plenoptic camera's l_m), each part
    n × ``max_tries`` tries in all."""
    gen = np.random.default_rng(rng)
    C, fwd, right, up = _frame(camera)
    centre0 = np.asarray(board.center, float)
    z0 = float(np.dot(centre0 - C, fwd))
    out: list[Checkerboard] = []
    edges = np.linspace(-depth_fraction, depth_fraction, n + 1)
    for _ in range(max_tries * (n if stratified else 1)):
        if len(out) == n:
            break
        lo, hi = (edges[len(out)], edges[len(out) + 1]) if stratified else (-depth_fraction, depth_fraction)
        phi = gen.uniform(0, 2 * math.pi)
        axis = math.cos(phi) * right + math.sin(phi) * up
        tilt = gen.uniform(*tilt_deg)
        roll = gen.uniform(-max_roll_deg, max_roll_deg)
        shift = gen.uniform(-shift_fraction, shift_fraction, 2) * z0
        centre = centre0 + shift[0] * right + shift[1] * up + gen.uniform(lo, hi) * z0 * fwd
        normal = _rotate(-fwd, axis, tilt)
        b_up = _rotate(_rotate(up, fwd, roll), axis, tilt)
        cand = _posed(board, centre, normal, b_up)
        if board_visible_plenoptic(camera, cand):
            out.append(cand)
    if len(out) < n:
        raise ValueError(
            f"random_board_poses_plenoptic: only {len(out)} of {n} poses keep the board on the sensor; "
            "a smaller board, a smaller shift or tilt, or a larger sensor window"
        )
    return tuple(out)


def board_session(
    scene: Scene,
    boards: tuple[Checkerboard, ...],
    *,
    integration_time: float | None = None,
    level: float = 0.6,
    frames: int = 1,
    name: str = "checkerboard",
) -> Session:
    """The board in each pose (shots ``pose_000``, …) and a dark shot; the exposure puts white paper lit square-on by
    the lamp at the board's distance at ``level`` of the ADC range unless ``integration_time`` [s] is given."""
    cam = scene.cameras[0]
    hidden = [k for k, b in enumerate(boards) if not board_visible_plenoptic(cam, b)]
    if hidden:
        raise ValueError(f"board_session: camera {cam.name!r} does not see the whole board in pose(s) {hidden}")
    if integration_time is None:
        lamp = scene.world.lights[0]
        d = float(np.linalg.norm(np.asarray(lamp.position) - np.asarray(boards[0].center)))
        E = lamp.radiant_flux / (4 * math.pi * d * d)
        integration_time = exposure_for_level(cam, _lit_radiance(cam, 1.0 - boards[0].white.emissivity, E), level)
    shots = tuple(
        Shot(label=f"pose_{k:03d}", integration_time=integration_time, frames=frames, targets=(b,))
        for k, b in enumerate(boards)
    )
    dark = Shot(label="dark", integration_time=integration_time, frames=max(frames, 4), dark=True)
    return Session(name=name, scene=scene, shots=(*shots, dark), surface_truth=False)


def write_plenoptic_session_truth(session: Session, truth: Path) -> None:
    """``truth/plenoptic/<camera>/``: ``microlenses.npz``, ``camera_paper.json`` and per board shot ``<shot>.npz``
    (:func:`pyrosynth.sim.truth.plenoptic_board.write_board_truth`), for every plenoptic camera of the session."""
    from pyrosynth.sim.truth.plenoptic_board import write_board_truth

    for cam in session.scene.cameras:
        if getattr(cam, "model", None) != "plenoptic":
            continue
        boards = {s.label: t for s in session.shots for t in s.targets if isinstance(t, Checkerboard)}
        write_board_truth(cam, boards, truth / "plenoptic" / cam.name)


def record_plenoptic_session(session: Session, out_dir: str | Path, **kw: Any) -> Path:
    """:func:`~pyrosynth.validation.sessions.recipes.record_session` with the plenoptic ground truth added."""
    return record_session(session, out_dir, extra_truth=write_plenoptic_session_truth, **kw)
