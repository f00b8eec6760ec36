"""Focused plenoptic calibration and 3D points from corresponding image points (issue 14).

``plenoptic_calibration``
    The calibration paper's experiment (Sun et al. 2016): its r29-like camera (Table I's L, l_m, u0, v0; a 4 mm
    stop; focused on the board ~520 mm away, as the ``checkerboard_poses`` preset), a white-image session (a
    diffuser at two exposures, dark frames) and a checkerboard session (the preset's four poses of its Table II
    and ``random_poses`` more), recorded as a lab would into ``WORK/lab/`` (white/, checkerboard/, and the data
    sheet the lab has, ``datasheet.json``, from :meth:`pyrosynth.validation.knowledge.LabKnowledge.plenoptic_datasheet`).
    recon then runs on those folders alone (:func:`pyrosynth.validation.plenoptic_lab.calibrate_plenoptic_lab`:
    centres → corners and virtual depth → calibration → 3D corners by eqs. 5–8) and writes
    ``WORK/recon/plenoptic_calibration.json``; :mod:`pyrosynth.validation.cases.plenoptic_scoring` scores it.

    A sensor window (``crop``) keeps every pixel, micro-image and lens of the full sensor there (the principal
    point moves with the window); the board (``inner_corners``, ``square_size``) must fit in the window's field.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pyrosynth.recon.plenoptic_calibration import PlenopticDatasheet
from pyrosynth.sim.cameras.factory import camera_from_dict
from pyrosynth.validation.case import Case, CaseResult
from pyrosynth.validation.cases.harness import StageTimer, load_doc
from pyrosynth.validation.cases.plenoptic_scoring import score_plenoptic
from pyrosynth.validation.knowledge import case_knowledge
from pyrosynth.validation.plenoptic_lab import calibrate_plenoptic_lab, write_plenoptic_calibration
from pyrosynth.validation.sessions.plenoptic import (
    board_scene,
    board_session,
    paper_board_poses,
    random_board_poses_plenoptic,
    record_plenoptic_session,
    white_scene,
    white_session,
)

__all__ = ["run_plenoptic_calibration", "record_plenoptic_lab", "DEFAULT_SCENE"]

#: The scene whose camera the case uses unless ``camera`` is given (its first camera).
DEFAULT_SCENE = "preset:checkerboard_poses"


def _camera(p: dict[str, Any]) -> Any:
    doc, base = load_doc(p.get("scene", DEFAULT_SCENE))
    table = p.get("camera", doc["camera"][0])
    cam = camera_from_dict(dict(table), "camera", base)
    if getattr(cam, "model", None) != "plenoptic":
        raise ValueError(f"plenoptic_calibration: the camera must be a plenoptic camera; got model {cam.model!r}")
    return cam.cropped(tuple(p["crop"])) if "crop" in p else cam


def record_plenoptic_lab(p: dict[str, Any], lab: Path, timer: StageTimer) -> tuple[Any, tuple[Any, ...]]:
    """Record the white-image and checkerboard sessions of the module docstring into ``lab``; returns the camera and
    the boards as posed (shots ``pose_000``, … in this order)."""
    cam = _camera(p)
    seed = timer.seed
    distance = float(p.get("distance", cam.optics.focus_distance))
    with timer("render"):
        ws = white_session(
            white_scene(
                cam,
                distance=distance,
                spp=int(p.get("white_spp", 16)),
                seed=11 + seed,
                stop_fraction=float(p.get("white_stop_fraction", 1.0)),
            ),
            levels=tuple(float(x) for x in p.get("white_levels", (0.35, 0.7))),
            frames=int(p.get("white_frames", 2)),
        )
        record_plenoptic_session(ws, lab / "white")
        board_kw = {  # the board itself: the same for every pose and the registration board
            "inner_corners": tuple(p.get("inner_corners", (22, 10))),
            "square_size": float(p.get("square_size", 0.005)),
            "margin": None if p.get("board_margin") is None else float(p["board_margin"]),
        }
        scene = board_scene(cam, **board_kw, distance=distance, spp=int(p.get("board_spp", 8)), seed=3 + seed)
        board = scene.world.targets[0]
        paper = p.get("paper_poses", True)
        boards = paper_board_poses(board, cam) if paper else ()
        if isinstance(paper, list):  # some of them: indices into the four
            boards = tuple(boards[int(k)] for k in paper)
        if p.get("registration_distance") is not None:  # a board square-on at that distance first (pose_000)
            reg = board_scene(cam, **board_kw, distance=float(p["registration_distance"])).world.targets[0]
            boards = (reg, *boards)
        n_random = int(p.get("random_poses", 2))
        if n_random:
            boards += random_board_poses_plenoptic(
                board,
                cam,
                n_random,
                rng=seed,
                depth_fraction=float(p.get("depth_fraction", 0.15)),
                shift_fraction=float(p.get("shift_fraction", 0.1)),
                tilt_deg=tuple(float(x) for x in p.get("tilt_deg", (10.0, 35.0))),
                stratified=bool(p.get("depth_strata", False)),
            )
        record_plenoptic_session(
            board_session(scene, boards, frames=int(p.get("board_frames", 1))), lab / "checkerboard"
        )
    return cam, boards


def record_and_calibrate(
    p: dict[str, Any], lab: Path, out: Path, knowledge: Any, timer: StageTimer
) -> tuple[Any, tuple[Any, ...], Any]:
    """Record the sessions of ``p`` into ``lab`` (:func:`record_plenoptic_lab`), write the data sheet the lab has
    (``lab/datasheet.json``, from ``knowledge``) and calibrate from those folders alone
    (:func:`~pyrosynth.validation.plenoptic_lab.calibrate_plenoptic_lab` with ``p``'s ``step_options``), writing
    ``out/plenoptic_calibration.json``.  Returns the camera, the boards as posed and the calibration result."""
    cam, boards = record_plenoptic_lab(p, lab, timer)
    sheet = knowledge.plenoptic_datasheet(cam.optics, camera=cam.name)
    lab.mkdir(parents=True, exist_ok=True)
    (lab / "datasheet.json").write_text(json.dumps(sheet, indent=2) + "\n", encoding="utf-8")
    with timer("recon"):
        res = calibrate_plenoptic_lab(
            lab / "white",
            lab / "checkerboard",
            PlenopticDatasheet.from_dict(sheet),
            camera=cam.name,
            step_options=p.get("step_options"),
        )
        out.mkdir(parents=True, exist_ok=True)
        write_plenoptic_calibration(res, out / "plenoptic_calibration.json")
    return cam, boards, res


def run_plenoptic_calibration(case: Case, workdir: Path) -> CaseResult:
    """See the module docstring.  Params: ``scene`` / ``camera`` (a plenoptic camera table with a sensor), ``crop``
    [cols, rows], ``distance`` [m], ``inner_corners``, ``square_size`` [m], ``board_margin`` [m] (default one
    square), ``white_spp``, ``board_spp``, ``white_levels``, ``white_frames``, ``white_stop_fraction`` (the main
    lens's stop for the white images, a fraction of its diameter: < 1 where a matched stop's micro-images overlap),
    ``board_frames``, ``paper_poses`` (true, false or a list of indices into the four), ``registration_distance``
    [m] (a board square-on at this distance as the first image: a registration board), ``random_poses``,
    ``depth_fraction`` (the random poses' depth range, ± this fraction of ``distance``: it is what fixes l_m),
    ``shift_fraction`` (their lateral shift, up to this fraction of ``distance``), ``tilt_deg`` (their tilt range
    [deg]), ``depth_strata`` (draw the random poses' depths from equal parts of that range), ``step_options``
    (recon's step kind → options, :func:`~pyrosynth.validation.plenoptic_lab.calibrate_plenoptic_lab`), ``seed``,
    ``knowledge``."""
    p = case.params
    timer = StageTimer(int(p.get("seed", 0)))
    knowledge = case_knowledge(case)
    lab = workdir / "lab"
    cam, _, res = record_and_calibrate(p, lab, workdir / "recon", knowledge, timer)
    with timer("scoring"):
        result = score_plenoptic(res, lab / "checkerboard", inner_corners=tuple(p.get("inner_corners", (22, 10))))
    result.timings = timer.seconds
    result.knowledge = knowledge.record()
    o = cam.optics
    result.notes.append(
        f"camera {cam.name}: {o.resolution[0]} x {o.resolution[1]} px window, pixel {o.pixel_pitch * 1e6:.3g} "
        f"um, f {o.f_main * 1e3:.4g} mm, L {o.L * 1e3:.4g} mm, l_m {o.l_m * 1e3:.4g} mm; "
        f"{len(res.corners)} board images ({', '.join(res.missed) or 'none'} missed), recon "
        + ", ".join(f"{k} {v:.1f} s" for k, v in res.seconds.items())
    )
    result.notes += res.calibration.notes
    cf = res.calibration.closed_form
    result.notes.append(
        f"the paper's closed form (eqs. 10-20, lens = micro-image centres, Zhang's alpha dx read as "
        f"L - S_v): l_m {cf['l_m'] * 1e3:.4g} mm, S_v {cf['S_v'] * 1e3:.4g} mm, L {cf['L'] * 1e3:.4g} mm "
        f"(truth {o.l_m * 1e3:.4g}, {float(o.S_v_of(res.calibration.translations[0][2])) * 1e3:.4g}, "
        f"{o.L * 1e3:.4g} mm)"
    )
    return result
