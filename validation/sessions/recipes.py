"""Calibration sessions a lab would record, rendered: many raw frames of a scene under changing settings.

A :class:`Session` is a scene (cameras with sensors, plates, targets, lights) and a list of
:class:`Shot` — each a world setting (plate temperatures, targets moved to another pose, lights
switched off), an integration time and a number of frames, or a dark shot (lens cap on: zero
radiance, nothing rendered).  :func:`record_session` renders every distinct world state once
(noise-free band radiance), then exposes each camera's sensor ``frames`` times per shot.
Output folder::

    DIR/session.json                       what the lab has: the recipe as the lab knows it (shot labels,
                                           integration times, set-points, lights on/off, nominal cameras
                                           and board specifications) and one entry per frame
    DIR/<camera>/<shot>/frame_NNNN.exr     raw frames, uint32 DN (header as raw.exr, plus shot and frame)
    DIR/<camera>/<shot>/radiance.exr       noise-free band radiance of that world state (not for dark shots)
    DIR/<camera>/sensor_truth.exr          the fixed pattern (same camera throughout the session)
    DIR/ground_truth/shots.json            per shot: its world state, the targets as posed (checkerboard
                                           corners in world coordinates) and per camera the image
                                           positions of those corners [px]
    DIR/ground_truth/state_NNN/            per distinct world state: world.json (:mod:`pyrosynth.scenes.ground_truth`)
                                           and <camera>/ground_truth.exr (:mod:`pyrosynth.sim.truth.surface`; not
                                           for the radiometric recipes, see ``Session.surface_truth``)
    DIR/ground_truth/cameras/<camera>/     the true cameras: camera.json, calibration.yml and stereo.yml
                                           (``opencv`` cameras; what a geometric calibration should recover)
    DIR/manifest.json                      provenance (the resolved scene) and SHA-256 of every file

A lab reads ``session.json`` and the frames; ``ground_truth/``, ``radiance.exr``,
``sensor_truth.exr`` and the manifest's scene are for scoring, never for reconstruction (a
checkerboard's poses, for instance, reach the lab only as the labels ``pose_000``, ``pose_001``, …).

Noise of frame f of shot s of camera i: ``SeedSequence(seed, spawn_key=(i, RAW_STREAM, s, f))``.

Recipes (the stereo-NIR paper's §3 and §4.1):

* :func:`dark_session` — dark frames at several integration times (striping and dark-signal
  polynomials per pixel);
* :func:`blackbody_session` — a flat blackbody at several set-points and integration times, or
  at integration times chosen for given mean DN levels (Tables 1–2: 75 %, and 25–75 % in 10 % steps);
* :func:`intensity_series_session` — a many-frame series over scenes of varying intensity
  (dead/stuck-pixel detection by per-pixel variance);
* :func:`checkerboard_session` — checkerboard views for (stereo) geometric calibration (§4: "a
  checkerboard pattern that is illuminated with a tungsten lamp"), the board in several poses
  (:func:`pyrosynth.validation.sessions.board_poses.random_board_poses`), built e.g. by :func:`checkerboard_scene`;
* :func:`speckle_session` — the 940 nm random-cloud speckle projector on the plates (§4, Fig. 4),
  with the projector on and off, for stereo matching.
"""

from __future__ import annotations

import datetime as _dt
import json
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.scenes.checks import folder_name, number, temperature
from pyrosynth.scenes.ground_truth import GROUND_TRUTH_DIR
from pyrosynth.scenes.lights import BlackbodySpectrum, PointLamp, Projector
from pyrosynth.scenes.materials import DiffuseMaterial
from pyrosynth.scenes.objects import Plate, World
from pyrosynth.scenes.targets import Checkerboard
from pyrosynth.sim.io.exr import write_exr
from pyrosynth.sim.io.provenance import provenance
from pyrosynth.sim.mitsuba.scene import RenderSettings, Scene
from pyrosynth.sim.truth.camera_products import raw_record, raw_seed, sensor_truth_record
from pyrosynth.validation.jobs.render import publish_staged, sha256_file, write_json
from pyrosynth.validation.sessions.board_poses import board_visible, random_board_poses
from pyrosynth.validation.sessions.records import lab_record, render_state, shot_truth, world_with, write_true_cameras

__all__ = [
    "Shot",
    "Session",
    "record_session",
    "dark_session",
    "blackbody_session",
    "intensity_series_session",
    "checkerboard_session",
    "speckle_session",
    "flat_blackbody_scene",
    "checkerboard_scene",
    "integration_time_for_level",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class Shot:
    """One setting of a session.

    Parameters
    ----------
    label : str                  Folder name of the shot (unique in the session).
    integration_time : float     t [s] for every camera (overrides its sensor's).
    frames : int                 Raw frames to record [-], >= 1.
    plate_temperatures : tuple of (name, T)   Plate temperatures of this shot [K]; others as in the scene.
    targets : tuple of Target    Targets replacing the scene's same-named targets in this shot (e.g. a
                                 checkerboard in another pose).  Ground truth: they go to
                                 ``ground_truth/shots.json``, not into :meth:`to_dict` (what the lab reads).
    lights_off : tuple of str    Names of the scene's lights switched off in this shot (e.g. a projector).
    dark : bool                  Lens cap on: zero radiance (nothing rendered).
    """

    label: str
    integration_time: float
    frames: int = 1
    plate_temperatures: tuple[tuple[str, float], ...] = ()
    targets: tuple[Any, ...] = ()
    lights_off: tuple[str, ...] = ()
    dark: bool = False

    def __post_init__(self) -> None:
        w = f"shot {folder_name(self.label, 'shot label')!r}:"
        number(self.frames, f"{w} frames", "frames", integer=True, low=1)
        number(
            self.integration_time,
            f"{w} integration_time",
            "s",
            low=0.0,
            high=10.0,
            low_open=True,
            hint="milliseconds passed where seconds are expected?",
        )
        for name, T in self.plate_temperatures:
            temperature(T, f"{w} plate {name!r} temperature")
        names = [getattr(t, "name", None) for t in self.targets]
        if None in names or len(set(names)) != len(names):
            raise ValueError(
                f"shot {self.label!r}: targets must be named target objects, each at most once; got {names}"
            )
        if not all(isinstance(n, str) for n in self.lights_off) or len(set(self.lights_off)) != len(self.lights_off):
            raise ValueError(f"shot {self.label!r}: lights_off must be distinct light names; got {self.lights_off!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description as the lab knows it (target poses are ground truth and left out)."""
        return {
            "label": self.label,
            "integration_time_s": self.integration_time,
            "frames": self.frames,
            "plate_temperatures_K": dict(self.plate_temperatures),
            "lights_off": list(self.lights_off),
            "dark": self.dark,
        }

    def world_key(self) -> tuple:
        """What identifies this shot's world state (shots with equal keys share one rendering):
        (plate temperatures, targets, lights off) — the first two fix the surfaces."""
        targets = sorted(json.dumps(t.to_dict(), sort_keys=True) for t in self.targets)
        return tuple(sorted(self.plate_temperatures)), tuple(targets), tuple(sorted(self.lights_off))


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Session:
    """A scene and the shots to record of it (every camera needs a sensor).

    Parameters
    ----------
    name : str              Session name.
    scene : Scene           Cameras with sensors and the world.
    shots : tuple of Shot   What to record.
    surface_truth : bool    Write every camera's per-pixel surface truth (``ground_truth.exr``: depth, 3D
                            points, normals, T, ε, T_R) for each world state (cameras with
                            ``ground_truth = false`` excepted).  The geometric recipes need it; the
                            radiometric ones switch it off: their truth is the set-point, and the per-pixel
                            T_R inversion costs seconds per full-frame camera and state.
    """

    name: str
    scene: Scene
    shots: tuple[Shot, ...]
    surface_truth: bool = True

    def __post_init__(self) -> None:
        folder_name(self.name, "session name")  # names its folder (calibration/<session>/)
        if not self.shots:
            raise ValueError(f"session {self.name!r} has no shots")
        labels = [s.label for s in self.shots]
        if len(set(labels)) != len(labels):
            raise ValueError(f"session {self.name!r}: shot labels must be unique; got {labels}")
        for cam in self.scene.cameras:
            if getattr(cam, "sensor", None) is None:
                raise ValueError(f"session {self.name!r}: camera {cam.name!r} has no sensor (give it sensor = ...)")
        world = self.scene.world
        plates = {p.name for p in world.plates}
        targets = {t.name: type(t) for t in world.targets}
        lights = {light.name for light in world.lights}
        for s in self.shots:
            where = f"session {self.name!r}, shot {s.label!r}"
            unknown = sorted({n for n, _ in s.plate_temperatures} - plates)
            if unknown:
                raise ValueError(f"{where}: no plate(s) {unknown}; plates are {sorted(plates)}")
            for t in s.targets:
                if targets.get(t.name) is not type(t):
                    raise ValueError(
                        f"{where}: target {t.name!r} ({type(t).__name__}) replaces no target of that name "
                        f"and kind; targets are {sorted(targets)}"
                    )
            unknown = sorted(set(s.lights_off) - lights)
            if unknown:
                raise ValueError(f"{where}: no light(s) {unknown} to switch off; lights are {sorted(lights)}")


def record_session(
    session: Session,
    out_dir: str | Path,
    *,
    progress: Callable[[str], None] | None = None,
    extra_truth: Callable[[Session, Path], None] | None = None,
    timestamp: bool = True,
) -> Path:
    """Render and expose every shot of ``session`` into ``out_dir``; returns the path of ``session.json``.

    ``timestamp``: record the creation time in the manifest (a dataset omits it: same spec and seed, same bytes).

    ``extra_truth(session, truth_dir)`` writes further ground truth into ``DIR/ground_truth/`` before the
    manifest is made (e.g. :func:`pyrosynth.validation.sessions.plenoptic.write_plenoptic_session_truth`)."""
    from pyrosynth.sim.mitsuba.variant import use_variant

    say = progress or (lambda _msg: None)
    scene = session.scene
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    mi = use_variant(scene.render.variant)
    stage = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.staging-", dir=out_dir.parent))
    truth = stage / GROUND_TRUTH_DIR
    try:
        for cam in scene.cameras:
            (stage / cam.name).mkdir()
            ch, hd = sensor_truth_record(cam, cam.sensor, cam.resolution[::-1])
            write_exr(stage / cam.name / "sensor_truth.exr", ch, hd)
        rendered: dict[tuple, tuple[str, list[np.ndarray]]] = {}
        surfaces: dict[tuple, Path] = {}  # world key without the lights → the first state's truth folder
        frames, shots_truth = [], {}
        for s_idx, shot in enumerate(session.shots):
            key, state = shot.world_key(), None
            if shot.dark:
                images = [np.zeros((c.resolution[1], c.resolution[0], len(c.bands))) for c in scene.cameras]
            elif key in rendered:
                state, images = rendered[key]
            else:
                state = f"state_{len(rendered):03d}"
                say(f"session {session.name!r}: rendering world state {state} (shot {shot.label!r})")
                images = render_state(
                    mi,
                    replace(scene, world=world_with(scene.world, shot)),
                    truth / state,
                    surfaces.get(key[:2]),
                    session.surface_truth,
                )
                surfaces.setdefault(key[:2], truth / state)
                rendered[key] = (state, images)
            shots_truth[shot.label] = shot_truth(scene, shot, state)
            for i, (cam, image) in enumerate(zip(scene.cameras, images)):
                folder = stage / cam.name / shot.label
                folder.mkdir()
                if not shot.dark:
                    write_exr(
                        folder / "radiance.exr",
                        {b: image[..., k] for k, b in enumerate(cam.bands.names)},
                        {
                            "camera": cam.name,
                            "quantity": "band radiance",
                            "unit": "W m^-2 sr^-1",
                            "shot": shot.to_dict(),
                            "spp": scene.render.spp,
                            "seed": scene.seed,
                        },
                    )
                sensor = cam.sensor.with_overrides(integration_time=shot.integration_time)
                for f in range(shot.frames):
                    seed = raw_seed(scene.seed, i, s_idx, f)
                    ch, hd = raw_record(
                        cam,
                        sensor,
                        image,
                        seed,
                        {
                            "session": session.name,
                            "shot": shot.to_dict(),
                            "frame": f,
                            "seed": scene.seed,
                            "camera_index": i,
                        },
                    )
                    name = f"{cam.name}/{shot.label}/frame_{f:04d}.exr"
                    write_exr(stage / name, ch, hd)
                    frames.append(
                        {
                            "file": name,
                            "camera": cam.name,
                            "shot": shot.label,
                            "frame": f,
                            "integration_time_s": shot.integration_time,
                            "dark": shot.dark,
                            "plate_temperatures_K": dict(shot.plate_temperatures),
                            "lights_off": list(shot.lights_off),
                            "noise_seed_spawn_key": [int(k) for k in seed.spawn_key],
                        }
                    )
        write_true_cameras(scene, truth / "cameras")
        if extra_truth is not None:
            extra_truth(session, truth)
        write_json(
            truth / "shots.json",
            {"session": session.name, "shots": shots_truth, "note": "ground truth: not for reconstruction"},
        )
        index = {
            "session": session.name,
            "shots": [s.to_dict() for s in session.shots],
            "frames": frames,
            "seed": scene.seed,
            **lab_record(scene),
            "ground_truth": f"{GROUND_TRUTH_DIR}/ (scoring only, never for reconstruction)",
        }
        write_json(stage / "session.json", index)
        files = sorted(str(p.relative_to(stage)) for p in stage.rglob("*") if p.is_file())
        manifest = {
            "tool": "pyrosynth session",
            "session": session.name,
            "scene": scene.to_dict(),
            "provenance": provenance(),
            "files": {f: sha256_file(stage / f) for f in files},
        }
        if timestamp:
            manifest["created_utc"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        write_json(stage / "manifest.json", manifest)
        publish_staged(stage, out_dir)  # sets folders 0755, files 0644
    finally:
        if stage.exists():
            shutil.rmtree(stage, ignore_errors=True)
    return out_dir / "session.json"


# ------------------------------------------------------------------------------- recipes


def _view(cameras: tuple) -> tuple[np.ndarray, np.ndarray]:
    """Mean centre of projection [m] and mean unit optical axis [-] of ``cameras``."""
    centres, axes = [], []
    for cam in cameras:
        C = np.asarray(cam.position, float)
        a = cam.rotation[2] if hasattr(cam, "rotation") else np.subtract(cam.look_at, C)
        centres.append(C)
        axes.append(np.asarray(a, float) / np.linalg.norm(a))
    axis = np.mean(axes, axis=0)
    return np.mean(centres, axis=0), axis / np.linalg.norm(axis)


def flat_blackbody_scene(
    cameras: tuple,
    *,
    distance: float = 0.37,
    size: float = 1.0,
    temperature: float = 873.15,
    emissivity: float = 1.0,
    spp: int = 4,
    seed: int = 0,
    name: str = "flat_blackbody",
) -> Scene:
    """A flat, isotropic blackbody plate ``size`` [m] square, ``distance`` [m] along the first camera's axis,
    facing it (the stereo-NIR paper's commercial flat blackbody; 370 mm is the light-field paper's distance)."""
    C, axis = _view(cameras[:1])
    up = (0.0, 0.0, 1.0) if abs(axis[2]) < 0.9 else (0.0, 1.0, 0.0)
    plate = Plate(
        name="blackbody",
        center=tuple(C + distance * axis),
        size=(size, size),
        normal=tuple(-axis),
        up=up,
        material=DiffuseMaterial(emissivity=emissivity, name="blackbody"),
        temperature=temperature,
    )
    return Scene(
        name=name, world=World(plates=(plate,)), cameras=tuple(cameras), render=RenderSettings(spp=spp), seed=seed
    )


def integration_time_for_level(camera: Any, band_radiance: float, level: float) -> float:
    """Integration time [s] at which a pixel seeing ``band_radiance`` [W m⁻² sr⁻¹] (first band) reads
    ``level`` × the ADC range above offset on average (dark signal included), clipped to (0, 10] s (the cases'
    :data:`~pyrosynth.validation.cases.harness.LONGEST_EXPOSURE_S`)."""
    from pyrosynth.validation.cases.harness import LONGEST_EXPOSURE_S

    s = camera.sensor
    number(level, "level", "of the ADC range", low=0.0, high=1.0, low_open=True, high_open=True)
    per_t = s.electrons_per_band_radiance(camera.bands)[0] / s.integration_time * band_radiance + s.dark_current
    target = level * (s.adc_max - s.offset) / s.gain
    return float(min(LONGEST_EXPOSURE_S, target / per_t))


def dark_session(scene: Scene, integration_times: tuple[float, ...], frames: int = 8, name: str = "darks") -> Session:
    """Dark frames (lens cap on) at each integration time [s]."""
    shots = tuple(
        Shot(label=f"dark_t{t:.6e}s", integration_time=t, frames=frames, dark=True) for t in integration_times
    )
    return Session(name=name, scene=scene, shots=shots, surface_truth=False)


def blackbody_session(
    scene: Scene,
    setpoints: tuple[float, ...],
    *,
    integration_times: tuple[float, ...] = (),
    levels: tuple[float, ...] = (),
    frames: int = 4,
    plate: str = "blackbody",
    name: str = "blackbody",
) -> Session:
    """The blackbody plate ``plate`` at each set-point [K], at fixed ``integration_times`` [s] and/or at the
    integration times that put the mean DN at ``levels`` (fractions of the ADC range, first camera, first band)."""
    if not integration_times and not levels:
        raise ValueError("blackbody_session needs integration_times [s] or levels (fractions of the ADC range)")
    material = next((p.material for p in scene.world.plates if p.name == plate), None)
    if material is None:
        raise ValueError(f"blackbody_session: the scene has no plate {plate!r}")
    if levels and not (isinstance(material, DiffuseMaterial) and material.wavelength is None):
        raise ValueError(f"blackbody_session: levels need a grey plate {plate!r} (type 'grey'); give integration_times")
    cam = scene.cameras[0]
    shots = []
    for T in setpoints:
        times = list(integration_times)
        L = float(cam.bands.channels[0].band_radiance(T, material.emissivity)) if levels else 0.0
        times += [integration_time_for_level(cam, L, f) for f in levels]
        for t in times:
            shots.append(
                Shot(
                    label=f"T{T:.2f}K_t{t:.6e}s",
                    integration_time=t,
                    frames=frames,
                    plate_temperatures=((plate, float(T)),),
                )
            )
    return Session(name=name, scene=scene, shots=tuple(shots), surface_truth=False)


def intensity_series_session(
    scene: Scene,
    temperatures: tuple[float, ...],
    integration_time: float,
    *,
    frames_per_level: int = 1,
    plate: str = "blackbody",
    name: str = "intensity_series",
) -> Session:
    """A series of frames of ``plate`` at varying temperatures [K] (varying intensity) at one integration time [s]."""
    shots = tuple(
        Shot(
            label=f"level{i:03d}_T{T:.2f}K",
            integration_time=integration_time,
            frames=frames_per_level,
            plate_temperatures=((plate, float(T)),),
        )
        for i, T in enumerate(temperatures)
    )
    return Session(name=name, scene=scene, shots=shots, surface_truth=False)


def _session_time(scene: Scene, integration_time: float | None) -> float:
    """``integration_time`` [s], or the first camera's sensor setting."""
    if integration_time is not None:
        return float(integration_time)
    sensor = getattr(scene.cameras[0], "sensor", None)
    if sensor is None:
        raise ValueError(f"camera {scene.cameras[0].name!r} has no sensor: give it one, or give integration_time [s]")
    return sensor.integration_time


def _named(objects: tuple, kind: type, name: str | None, what: str) -> Any:
    """The object of type ``kind`` called ``name`` among ``objects`` (or the only one when ``name`` is None)."""
    found = [o for o in objects if isinstance(o, kind) and (name is None or o.name == name)]
    if len(found) != 1:
        names = [o.name for o in objects if isinstance(o, kind)]
        raise ValueError(
            f"the scene must hold {'one' if name is None else 'a'} {what} "
            f"{'' if name is None else repr(name) + ' '}(give its name); {what}s are {names}"
        )
    return found[0]


def checkerboard_scene(
    cameras: tuple,
    *,
    distance: float = 0.55,
    square_size: float = 0.009,
    inner_corners: tuple[int, int] = (22, 10),
    lamp_flux: float = 60.0,
    lamp_temperature: float = 3000.0,
    lamp_position: tuple[float, float, float] | None = None,
    temperature: float = 295.15,
    spp: int = 16,
    seed: int = 0,
    name: str = "checkerboard",
) -> Scene:
    """A printed checkerboard (22 × 10 inner corners) lit by a tungsten lamp, for geometric calibration.

    The board faces the cameras' mean centre C̄ from ``distance`` [m] along their mean optical axis
    a (for a convergent stereo rig: centred between the two views); the lamp, an isotropic point
    source of ``lamp_flux`` [W] with a ``lamp_temperature`` [K] blackbody spectrum (a tungsten
    filament), sits at ``lamp_position`` [m], by default 0.15 m above and 0.1 m ahead of C̄
    (C̄ + 0.15 up + 0.1 a).  The surroundings are at ``temperature`` [K], like the board, so the
    lamp light is all the cameras see.  The default 9 mm squares make the board about 2/3 of the
    ``stereo_nir_lab`` image width at 0.55 m (≈ 9 px squares), which leaves room for tilts and
    shifts in both views; 60 W puts the white squares at the board's centre at ≈ 16 ke⁻ (40 % of
    the ``ingaas_xeva_like`` 40 ke⁻ full well) in its 20 µs, more where a pose brings them nearer the lamp.
    """
    C, axis = _view(tuple(cameras))
    up = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    board = Checkerboard(
        name="board",
        center=tuple((C + distance * axis).tolist()),
        square_size=square_size,
        facing=tuple(C.tolist()),
        up=tuple(up.tolist()),
        inner_corners=inner_corners,
        temperature=temperature,
    )
    lamp_at = C + 0.15 * up + 0.1 * axis if lamp_position is None else np.asarray(lamp_position, float)
    lamp = PointLamp(
        name="tungsten_lamp",
        position=tuple(lamp_at.tolist()),
        radiant_flux=lamp_flux,
        spectrum=BlackbodySpectrum(temperature=lamp_temperature),
    )
    return Scene(
        name=name,
        world=World(targets=(board,), lights=(lamp,)),
        cameras=tuple(cameras),
        render=RenderSettings(spp=spp, background_temperature=temperature),
        seed=seed,
    )


def checkerboard_session(
    scene: Scene,
    poses: int | tuple[Checkerboard, ...] = 12,
    *,
    board: str | None = None,
    integration_time: float | None = None,
    frames: int = 1,
    rng: np.random.Generator | int | None = 0,
    name: str = "checkerboard",
) -> Session:
    """Views of the scene's checkerboard in several poses, for (stereo) geometric calibration.

    Parameters
    ----------
    scene : Scene                 Cameras with sensors (e.g. a ``[[rig]]``), a checkerboard and a lamp
                                  (:func:`checkerboard_scene`, or a scene file such as ``checkerboard_poses``).
    poses : int or tuple          How many poses to draw (:func:`pyrosynth.validation.sessions.board_poses.random_board_poses`
                                  around the board's pose in the scene), or the posed boards themselves
                                  (copies of the scene's board, same name); every camera must see each whole.
    board : str or None           The board's name (default: the scene's only checkerboard).
    integration_time : float      t [s] of every shot (default: the first camera's sensor setting).
    frames : int                  Raw frames per pose [-].
    rng : Generator | int | None  Randomness of the drawn poses.
    name : str                    Session name.

    The lab sees the shots as ``pose_000``, ``pose_001``, … and the board's printed layout (inner
    corners, square size) in ``session.json``; the poses and the corners' world and image positions
    are in ``ground_truth/shots.json``.
    """
    target = _named(scene.world.targets, Checkerboard, board, "checkerboard")
    if isinstance(poses, int) and not isinstance(poses, bool):
        boards = random_board_poses(target, scene.cameras, poses, rng=rng)
    else:
        boards = tuple(poses)
        for k, b in enumerate(boards):
            if not isinstance(b, Checkerboard) or b.name != target.name:
                raise ValueError(
                    f"checkerboard_session: pose {k} must be a Checkerboard named {target.name!r}; got {b!r}"
                )
            hidden = [c.name for c in scene.cameras if not board_visible(c, b)]
            if hidden:
                raise ValueError(f"checkerboard_session: camera(s) {hidden} do not see the whole board in pose {k}")
    t = _session_time(scene, integration_time)
    shots = tuple(
        Shot(label=f"pose_{k:03d}", integration_time=t, frames=frames, targets=(b,)) for k, b in enumerate(boards)
    )
    return Session(name=name, scene=scene, shots=shots)


def speckle_session(
    scene: Scene,
    *,
    projector: str | None = None,
    integration_time: float | None = None,
    frames: int = 4,
    projector_off: bool = True,
    name: str = "speckle",
) -> Session:
    """The scene with its speckle projector on (shot ``projector_on``) and, if asked, off (``projector_off``).

    For stereo matching (the stereo-NIR paper's 940 nm LED behind a random-cloud mask, Fig. 4): the
    lab has the frames; the ground truth of each camera (depth, 3D points, normals per pixel) and
    the projected pattern are in ``ground_truth/state_NNN/``.

    Parameters
    ----------
    scene : Scene              Cameras with sensors and a :class:`~pyrosynth.scenes.lights.Projector` (e.g. ``speckle_plates``).
    projector : str or None    The projector's name (default: the scene's only projector).
    integration_time : float   t [s] (default: the first camera's sensor setting).
    frames : int               Raw frames per shot [-].
    projector_off : bool       Also record the scene with the projector switched off.
    name : str                 Session name.
    """
    light = _named(scene.world.lights, Projector, projector, "projector")
    t = _session_time(scene, integration_time)
    shots = [Shot(label="projector_on", integration_time=t, frames=frames)]
    if projector_off:
        shots.append(Shot(label="projector_off", integration_time=t, frames=frames, lights_off=(light.name,)))
    return Session(name=name, scene=scene, shots=tuple(shots))
