"""Heated plates in 3D: the stereo-NIR pipeline from lab sessions to per-pixel true temperature (issue 13).

``plates_stereo_3d``
    The stereo-NIR paper's experiments of Figs. 5 and 7 (a flat blackbody and a silver-painted
    copper plate at 360 °C, turned 0–80° before the rig) with the observation angle θ measured
    by the stereo rig instead of read from the stage.  The case records, as a lab would, every
    session the pipeline needs into ``WORK/lab/`` (the layout of :mod:`pyrosynth.validation.stereo_lab`):

    ``checkerboard``       the tungsten-lit board (:func:`calibration_board`: 22 × 16 inner corners) in
                           ``calibration_poses`` random poses at 0.5 m;
    ``darks``              dark frames at the integration times used (and a few more);
    ``intensity_series``   a flat blackbody at several temperatures (defective pixels);
    ``blackbody``          the flat blackbody at the ``calibration_K`` set-points (radiometric calibration);
    ``angle_NN``           the plates at each stage angle: the speckle pair (projector on, off) at a short
                           exposure and the thermal frames (projector off) at the thermometry exposure.

    Then :func:`pyrosynth.validation.stereo_lab.reconstruct_lab` runs the pipeline on those folders alone and
    writes ``WORK/recon/angle_NN/{surface.npz, surface.ply, stereo.yml}`` (kept with ``validate --keep``), and
    :mod:`pyrosynth.validation.cases.stereo_scoring` scores them against the sessions' ground truth.

    What recon is given besides the frames comes from the case's lab knowledge
    (:mod:`pyrosynth.validation.knowledge`, exact on the oracle run), as ``plates_angle`` takes it: the data-sheet
    InGaAs band, the blackbody's typed set-points and stated ε (a flat plate of ε = ``calibrator_emissivity``),
    one ε(λ, θ) table per plate (:func:`lab_emissivity_tables`), the stage readings (only for the "stage θ"
    comparison), and the printed board's layout; the lab's box around each plate says which table applies
    where (from the truth masks, as the ``plates_angle`` case crops its frames).
"""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.recon.stereo_pipeline import StereoPipeline
from pyrosynth.recon.true_temperature import EmissivityTable
from pyrosynth.validation.case import Case, CaseResult
from pyrosynth.validation.cases.harness import StageTimer, build_series, load_doc
from pyrosynth.validation.cases.plates import CALIBRATION_MODEL, emissivity_table
from pyrosynth.validation.cases.stereo_scoring import plate_regions, score_lab
from pyrosynth.validation.knowledge import LabKnowledge, case_knowledge
from pyrosynth.validation.sessions.board_poses import random_board_poses
from pyrosynth.validation.sessions.recipes import (
    Session,
    Shot,
    blackbody_session,
    checkerboard_scene,
    checkerboard_session,
    dark_session,
    flat_blackbody_scene,
    integration_time_for_level,
    intensity_series_session,
    record_session,
)
from pyrosynth.validation.stereo_lab import reconstruct_lab

__all__ = ["run_plates_stereo_3d", "record_stereo_lab", "lab_emissivity_tables", "calibration_board"]

#: The checkerboard's distance from the rig [m]: the plates' 0.5 m.
BOARD_DISTANCE_M = 0.5
#: The printed board: 22 × 16 inner corners of 9 mm (225 × 171 mm with its one-square margin, an A4 print), about
#: 3/4 of the 320 × 256 view's width and height at 0.5 m.  The narrow 33° lens pins its principal point only through
#: the perspective of boards that fill the view: OpenCV's σ of the left principal point is (0.30, 0.17) px with 40
#: poses of 22 × 10 corners (45 % of the height) and (0.10, 0.08) px with 80 of 22 × 16, on the rendered sessions
#: (docs/stereo.md, the points' error budget).
BOARD_INNER_CORNERS = (22, 16)
BOARD_SQUARE_M = 0.009
#: Board poses when the case names none: what the point budget needs (docs/stereo.md).
CALIBRATION_POSES = 80
#: Samples per pixel of the board renders when the case names none (``checkerboard_spp``).
CHECKERBOARD_SPP = 32


def lab_emissivity_tables(plates: tuple, wavelength: np.ndarray, knowledge: LabKnowledge) -> dict[int, EmissivityTable]:
    """Region label (1 + plate index) → the ε(λ, θ) table the lab has for that plate: one call per plate of
    :func:`pyrosynth.validation.cases.plates.emissivity_table`, as ``plates_angle`` takes them."""
    return {
        k + 1: emissivity_table(plate.material, wavelength, name=plate.name, knowledge=knowledge)
        for k, plate in enumerate(plates)
    }


def calibration_board(cameras: tuple, poses: int, *, spp: int = CHECKERBOARD_SPP, seed: int = 0) -> tuple[Any, tuple]:
    """The lab's checkerboard scene for ``cameras`` (:data:`BOARD_INNER_CORNERS` of :data:`BOARD_SQUARE_M` at
    :data:`BOARD_DISTANCE_M`, rendered at ``spp``) and ``poses`` random poses of the board that every camera sees
    whole (:func:`pyrosynth.validation.sessions.board_poses.random_board_poses`, seeded by ``seed``: tilts 10–35°,
    ±20 % in distance)."""
    scene = checkerboard_scene(
        cameras,
        distance=BOARD_DISTANCE_M,
        square_size=BOARD_SQUARE_M,
        inner_corners=BOARD_INNER_CORNERS,
        spp=int(spp),
        seed=3 + int(seed),
    )
    boards = random_board_poses(scene.world.targets[0], cameras, int(poses), rng=int(seed), depth_fraction=0.2)
    return scene, boards


def _with_sensor(scene: Any, overrides: dict[str, float]) -> Any:
    if not overrides:
        return scene
    cams = tuple(replace(c, sensor=c.sensor.with_overrides(**overrides)) for c in scene.cameras)
    return replace(scene, cameras=cams)


def record_stereo_lab(
    members: tuple, lab: Path, p: dict[str, Any], timer: StageTimer, say: Any = None
) -> dict[str, Any]:
    """Record every session of the module docstring into ``lab``; returns the exposures chosen [s]."""
    tell = say or (lambda _m: None)
    seed = timer.seed
    sensor = {"read_noise": float(p["read_noise_e"])} if "read_noise_e" in p else {}
    first = _with_sensor(members[0][2], sensor)
    cams = first.cameras
    left = cams[0]
    # the thermometry exposure: the hottest calibration set-point at `level` of the ADC range (as plates_angle)
    cal_T = tuple(float(t) for t in p.get("calibration_K", (573.15, 598.15, 623.15, 648.15, 673.15, 698.15)))
    t_thermal = integration_time_for_level(
        left, float(left.bands.channels[0].band_radiance(max(cal_T))), float(p.get("level", 0.8))
    )
    t_speckle = float(p.get("speckle_integration_time_s", 5e-6))
    t_board = float(p.get("board_integration_time_s", 2e-5))
    times = {"thermal_s": t_thermal, "speckle_s": t_speckle, "board_s": t_board}
    with timer("render"):
        tell("recording the checkerboard session")
        board_scene, boards = calibration_board(
            cams,
            int(p.get("calibration_poses", CALIBRATION_POSES)),
            spp=int(p.get("checkerboard_spp", CHECKERBOARD_SPP)),
            seed=seed,
        )
        board_session = checkerboard_session(
            board_scene, boards, frames=int(p.get("checkerboard_frames", 2)), integration_time=t_board
        )
        record_session(replace(board_session, surface_truth=False), lab / "checkerboard")
        dark_times = tuple(sorted({t_speckle, t_board, t_thermal, 0.5 * t_speckle, 2.0 * t_thermal}))
        record_session(dark_session(first, dark_times, frames=8), lab / "darks")
        bb = flat_blackbody_scene(
            cams, distance=0.3, size=1.0, spp=1, seed=7 + seed, emissivity=float(p.get("calibrator_emissivity", 0.97))
        )
        series = (373.15, 473.15, 523.15, 573.15, 623.15, 673.15)
        record_session(intensity_series_session(bb, series, t_thermal, frames_per_level=1), lab / "intensity_series")
        record_session(blackbody_session(bb, cal_T, integration_times=(t_thermal,), frames=4), lab / "blackbody")
        n_speckle, n_thermal = int(p.get("speckle_frames", 8)), int(p.get("thermal_frames", 8))
        for label, _, scene in members:
            tell(f"recording {label}")
            scene = _with_sensor(replace(scene, seed=scene.seed + seed), sensor)
            projector = next(light.name for light in scene.world.lights if light.kind == "projector")
            shots = (
                Shot(label="projector_on", integration_time=t_speckle, frames=n_speckle),
                Shot(label="projector_off", integration_time=t_speckle, frames=n_speckle, lights_off=(projector,)),
                Shot(label="thermal", integration_time=t_thermal, frames=n_thermal, lights_off=(projector,)),
            )
            record_session(Session(name=label, scene=scene, shots=shots), lab / label)
    return times


def run_plates_stereo_3d(case: Case, workdir: Path) -> CaseResult:
    """See the module docstring.  Params: ``scene`` (a series over angles with a projector and a ``[[rig]]``),
    ``angles_deg`` (members to run; default all), ``render``, ``calibration_poses``, ``checkerboard_spp``,
    ``checkerboard_frames``, ``calibration_K``, ``calibration_model``, ``level``, ``speckle_frames``,
    ``thermal_frames``, ``speckle_integration_time_s``, ``board_integration_time_s``, ``read_noise_e``,
    ``match_on`` (``speckle`` or ``thermal``), ``matcher``, ``normal_radius_mm``, ``corrected_max_angle_deg``,
    ``calibrator_emissivity``, ``sparse_check``, ``erode_px``, ``knowledge``."""
    p = case.params
    timer = StageTimer(int(p.get("seed", 0)))
    knowledge = case_knowledge(case)
    doc, base = load_doc(p.get("scene", "preset:plates_stereo_3d"))
    doc = copy.deepcopy(doc)
    doc.setdefault("render", {}).update(p.get("render", {}))
    members = build_series(doc, base).members
    if "angles_deg" in p:
        want = [float(a) for a in p["angles_deg"]]
        members = tuple(m for m in members if float(m[1][0]) in want)
        if len(members) != len(want):
            have = [float(m[1][0]) for m in build_series(doc, base).members]
            raise ValueError(f"plates_stereo_3d: angles_deg {want} must be angles of the scene's series {have}")
    lab, out = workdir / "lab", workdir / "recon"
    times = record_stereo_lab(members, lab, p, timer)
    pipeline = StereoPipeline(
        matcher=p.get("matcher", "sgbm_refined"), normal_radius_m=float(p.get("normal_radius_mm", 10.0)) * 1e-3
    )
    plates = members[0][2].world.plates
    left = members[0][2].cameras[0]
    nominal = knowledge.nominal_camera(left)
    ch = nominal.channels[0]
    lam = np.linspace(ch.wavelength[0], ch.wavelength[-1], 181)
    tables = lab_emissivity_tables(plates, lam, knowledge)
    eps_cal = knowledge.calibrator_emissivity_stated(
        float(p.get("calibrator_emissivity", 0.97)), calibrator="flat blackbody", kind="plate"
    )
    radiometry = {
        "nominal": nominal,
        "calibrator_emissivity": eps_cal,
        "setpoints": lambda T: knowledge.calibrator_setpoints_K(T, calibrator="flat blackbody"),
    }
    stage = {
        m[0]: {pl.name: knowledge.stage_angle_deg(float(m[1][0]), plate=pl.name, label=m[0]) for pl in plates}
        for m in members
    }
    with timer("recon"):
        rec = reconstruct_lab(
            lab,
            [lab / m[0] for m in members],
            out,
            pipeline=pipeline,
            emissivity=tables,
            regions=plate_regions,
            calibration_model=p.get("calibration_model", CALIBRATION_MODEL),
            match_on=p.get("match_on", "speckle"),
            radiometry_options=radiometry,
        )
    with timer("scoring"):
        result = score_lab(members, lab, rec, tables, pipeline, p, stage)
    result.timings = timer.seconds
    result.knowledge = knowledge.record()
    result.notes.append(
        f"exposures: thermal {times['thermal_s'] * 1e6:.3g} µs, speckle pair "
        f"{times['speckle_s'] * 1e6:.3g} µs, board {times['board_s'] * 1e6:.3g} µs; "
        f"{p.get('calibration_poses', CALIBRATION_POSES)} poses of a {BOARD_INNER_CORNERS[0]} x "
        f"{BOARD_INNER_CORNERS[1]} board at {p.get('checkerboard_spp', CHECKERBOARD_SPP)} spp; "
        f"matcher {pipeline.matcher} on the {p.get('match_on', 'speckle')} images; normals: "
        f"{pipeline.normals}, radius {pipeline.normal_radius_m * 1e3:.3g} mm"
    )
    result.notes.append(
        "ε(λ, θ) tables, band, calibrator and stage readings from the lab knowledge "
        "(validation.knowledge" + (", oracle run: exact)" if knowledge.oracle else ")")
    )
    return result
