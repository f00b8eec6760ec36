"""Smoke test of the flame tomography case (validation/cases/tomography.py) on a tiny window and grid."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.validation.case import Case
from pyrosynth.validation.cases.tomography import metric_groups
from pyrosynth.validation.runners import RUNNERS

TINY = {
    "scene": "preset:candle_lightfield",
    "render": {"spp": 1},
    "camera": {
        "name": "rgb",
        "model": "plenoptic",
        "preset": "raytrix_r8_like",
        "resolution": [96, 40],
        "principal_point_px": [47.5, 19.5],
        "pixel_pitch": 17.92e-6,
        "position": [0.0, -0.3, 0.027],
        "look_at": [0.0, 0.0, 0.027],
        "up": [1.0, 0.0, 0.0],
        "focus_distance": 0.3,
        "sensor": {
            "preset": "cmos_rgb_plenoptic",
            "bayer": "none",
            "integration_time": 3e-4,
            "full_well": 211200.0,
            "gain": 0.0191,
        },
    },
    "grid": {"bounds_min": [-0.0064, -0.0064, 0.018], "bounds_max": [0.0064, 0.0064, 0.036], "shape": [8, 8, 8]},
    "truth_supersample": 1,
    "true_matrix": {"pixel_samples": 1, "lens_samples": 1},
    "solver_options": {"max_iter": 20},
    "phantom_solver_options": {"max_iter": 30},
    "setpoints_degC": [800.0, 1000.0],
    "frames": 1,
    "white_spp": 2,
    "probes": [[0.003, 0.0, 0.025]],
    "second_view": {
        "name": "side",
        "model": "plenoptic",
        "preset": "raytrix_r8_like",
        "resolution": [96, 40],
        "principal_point_px": [47.5, 19.5],
        "pixel_pitch": 17.92e-6,
        "position": [0.3, 0.0, 0.027],
        "look_at": [0.0, 0.0, 0.027],
        "up": [0.0, 1.0, 0.0],
        "focus_distance": 0.3,
    },
}


def test_flame_tomography_case_runs_and_keeps_its_files(tmp_path) -> None:
    case = Case(name="candle_tomography", runner="flame_tomography", params=TINY)
    res = RUNNERS["flame_tomography"](case, tmp_path)
    lab = res.metrics["recon matrix, calibrated camera, lab frames"]
    assert {"p50_rel_pct", "p95_rel_pct", "bias_pct", "coverage", "axisymmetry_pct"} <= set(lab)
    assert "point phantom, two views at 90° (true matrices), case solver" in res.metrics
    for name in ("system_matrix.npz", "emission_truth.npz", "tomography.npz", "radiance.npy", "lab_inputs.npz"):
        assert (tmp_path / name).is_file()
    with np.load(tmp_path / "tomography.npz") as z:
        assert z["temperature_K"].shape == (8, 8, 8) and str(z["frame"]) == "world"
    (rows,) = [v for k, v in res.tables.items() if k.startswith("probe points")]
    assert len(rows) == 1 and "local gas T [K]" in rows[0]
    # the groups are the ones the case declares (a threshold on any other is refused when the suite loads)
    declared = metric_groups(TINY)
    assert set(res.metrics) == set(declared)
    for group, metrics in declared.items():
        assert metrics is None or set(res.metrics[group]) == metrics, group
    # the stand-in calibration's exact pose and micro-image centres are said plainly: oracle inputs of the lab run
    assert res.notes[0].startswith("stand-in calibration: exact pose and micro-image centres")
    assert res.knowledge["oracle"] is False
    assert res.knowledge["exact_inputs"] == ["micro-image centres rgb", "camera pose rgb"]
    intr = res.knowledge["inputs"]["camera intrinsics rgb"]
    assert intr["given"] != intr["truth"] and not intr["source"].startswith("oracle")


def test_the_true_camera_run_is_labelled_a_calibration_oracle(tmp_path) -> None:
    """``calibration = "true"`` gives recon the true camera: the lab frames' group says it is an oracle of the
    calibration (a threshold written for the calibrated camera's group is refused when the suite loads), the
    knowledge lists the camera's parts as oracle inputs, and the first note says it is not a lab result."""
    from pyrosynth.validation.suite import load_suite, shipped_path

    params = {**TINY, "calibration": "true"}
    res = RUNNERS["flame_tomography"](Case(name="t", runner="flame_tomography", params=params), tmp_path)
    lab = "recon matrix, true camera, lab frames (calibration oracle)"
    assert lab in res.metrics and "recon matrix, calibrated camera, lab frames" not in res.metrics
    assert set(res.metrics) == set(metric_groups(params))
    assert res.knowledge["exact_inputs"] == ["camera intrinsics rgb", "micro-image centres rgb", "camera pose rgb"]
    assert all(res.knowledge["inputs"][k]["source"].startswith("oracle") for k in res.knowledge["exact_inputs"])
    assert res.notes[0].startswith("calibration oracle:") and any(n.startswith(lab) for n in res.notes)
    suite = tmp_path / "true.toml"
    text = shipped_path("pyrosynth.validation", "suites", "default.toml").read_text()
    suite.write_text(text.replace("fit_band_shift_nm = 10.0\n", 'fit_band_shift_nm = 10.0\ncalibration = "true"\n', 1))
    with pytest.raises(
        ValueError,
        match=r"^case 'candle_tomography' threshold '\[recon matrix, calibrated camera, lab frames\] p50_rel_pct <= 6.5 %'"
        r": the case has no group named 'recon matrix, calibrated camera, lab frames'; its groups: \[.*'recon matrix, "
        r"true camera, lab frames \(calibration oracle\)'\]$",
    ):
        load_suite(suite)


def test_calibration_session_parameters_are_checked() -> None:
    from pyrosynth.validation.case_params import check_case_params

    base = {"camera": TINY["camera"], "grid": TINY["grid"], "calibration": "recon"}
    check_case_params("flame_tomography", {**base, "calibration_session": {"binning": 4, "paper_poses": [0, 1]}}, "c")
    for bad, match in (
        ({"binning": 0}, r"calibration_session.binning"),
        ({"paper_poses": [4]}, r"calibration_session.paper_poses"),
        ({"tilt_deg": [10.0]}, r"calibration_session.tilt_deg"),
        ({"boards": 3}, r"boards"),
        ({"step_options": {"corners": 0.7}}, r"calibration_session.step_options"),
        ({"step_options": {"corners": {"fit_fraktion": 0.7}}}, r"step_options.corners: 'corners_saddle' has no"),
        ({"step_options": {"corner": {"fit_fraction": 0.7}}}, r"unknown step kind\(s\) \['corner'\]"),
    ):
        with pytest.raises((ValueError, TypeError), match=match):
            check_case_params("flame_tomography", {**base, "calibration_session": bad}, "c")
    with pytest.raises(ValueError, match="calibration"):
        check_case_params("flame_tomography", {**base, "calibration": "exact"}, "c")


@pytest.mark.slow
def test_candle_tomography_with_recons_own_calibration(tmp_path) -> None:
    """The slow suite's case end to end (~3 min): recon's own calibration at the native pitch, read out binned and
    posed by the jig's board.  Its principal rays cross the grid within one voxel (0.4 mm across the view) of the
    true camera's at the grid's centre and at its near and far ends (a 0.5 mm shift already costs coverage:
    docs/tomography.md); the calibrated f lies within 3σ of the calibration's own stated uncertainty (l_m is not
    held to its σ: the corner points up to 0.75 of the micro-image radius bias it by 1.7-2.8σ, a systematic the
    statistical σ leaves out, docs/tomography.md); the lab folders and the calibration file are kept."""
    from pyrosynth.validation.suite import load_suite

    (case,) = [c for c in load_suite("tomography_full").cases if c.name == "candle_tomography_calibrated"]
    res = RUNNERS["flame_tomography"](case, tmp_path)
    cal = res.metrics["calibrated camera (lab run)"]
    assert max(cal[f"ray_err_{where}_p95_mm"] for where in ("near", "centre", "far")) < 0.4
    assert abs(cal["f_err_pct"]) < 3 * cal["f_sigma_pct"]
    for name in (
        "lab/white/session.json",
        "lab/checkerboard/session.json",
        "lab/datasheet.json",
        "recon/plenoptic_calibration.json",
    ):
        assert (tmp_path / "calibration" / name).is_file(), name
    assert res.metrics["recon matrix, calibrated camera, lab frames"]["coverage"] > 0.9


@pytest.mark.parametrize("output", [{}, {"output_bit_depth": 8, "offset": 200.0}])
def test_auto_exposure_puts_the_bright_end_at_the_level(output) -> None:
    """The lab's auto-exposure on a sensor of known response: a frame at the time it picks has its 99.9th percentile
    at the asked fraction of the delivered range above black (within the noise of one preview), whether the set time
    under-exposes or clips the preview (1000x the radiance: shortened until it does not), at the ADC's depth and in an
    8-bit output mode with a black level; the time scales as 1/radiance and is set by the brightest band.  A
    non-linear response is refused."""
    from pyrosynth.sim.cameras.factory import camera_from_dict
    from pyrosynth.validation.cases.harness import StageTimer, auto_exposure, expose, lab_frame

    table = {**TINY["camera"], "sensor": {**TINY["camera"]["sensor"], **output}}
    cam = camera_from_dict(table, "camera")
    w, h = cam.optics.resolution
    L = np.array([ch.band_radiance(1800.0, 1.0) for ch in cam.bands.channels])
    ramp = np.linspace(0.05, 1.0, w)[None, :, None]  # a flame-like spread of levels across the window
    image = np.broadcast_to(ramp * L, (h, w, len(L))).copy()
    s = cam.sensor
    black = s.offset * s.output_max / s.adc_max
    times = []
    for scale in (1.0, 1000.0):
        t = auto_exposure(cam, image * scale, StageTimer(0), 0.8)
        frame = lab_frame(cam, expose(cam, image * scale, StageTimer(0), integration_time=t, seed=9), t)
        level = np.percentile(frame.signals[cam.bands.names[0]] - black, 99.9) / (s.output_max - black)
        assert level == pytest.approx(0.8, abs=0.02), (scale, level)
        times.append(t)
    assert times[1] * 1000.0 == pytest.approx(times[0], rel=0.02)
    # the brightest band sets the time, whichever it is (here G, made 3x the R band's signal)
    e = s.electrons_per_band_radiance(cam.bands) * L  # electrons per band at the image's brightest pixel
    green = image.copy()
    green[..., 1] *= 3.0 * e[0] / e[1]
    t = auto_exposure(cam, green, StageTimer(0), 0.8)
    frame = lab_frame(cam, expose(cam, green, StageTimer(0), integration_time=t, seed=9), t)
    levels = {b: np.percentile(frame.signals[b] - black, 99.9) / (s.output_max - black) for b in ("R", "G")}
    assert levels["G"] == pytest.approx(0.8, abs=0.02) and levels["R"] < 0.4, levels
    gamma = camera_from_dict({**table, "sensor": {**table["sensor"], "response": "gamma"}}, "camera")
    with pytest.raises(ValueError, match="'gamma' response"):
        auto_exposure(gamma, image, StageTimer(0), 0.8)


def test_cavity_series_at_its_own_exposure() -> None:
    """``calibration_exposure = "auto"``: the lab exposes the cavity series at its own auto-exposure (two previews:
    the hottest set-point at ``calibration_level`` of the range, dark charge included), not the measurement's; the
    linear band-response model carries it to the measurement's exposure by t.  The gain k [DN per W m⁻² sr⁻¹ s] it
    fits agrees with the one fitted at the measurement's exposure, on the same rendered cavity images, within the
    noise of the shorter series (the model is exact for this linear sensor), with a dark current large enough
    (2e6 e⁻/s: ~3 % of the range at the cavity's exposure) that darks at the wrong exposure would move k by
    percents; no offset is fitted.  Other calibration models, which map grey levels at one exposure, are refused."""
    from pyrosynth.sim.cameras.factory import camera_from_dict
    from pyrosynth.validation.cases.flames import _cavity_images, calibrate_on_cavity
    from pyrosynth.validation.cases.harness import StageTimer, radiance_of_blackbody
    from pyrosynth.validation.knowledge import LabKnowledge
    from pyrosynth.validation.sessions.recipes import integration_time_for_level

    aimed = {  # at the cavity's centre
        **TINY["camera"],
        "position": [0.0, -0.3, 0.0],
        "look_at": [0.0, 0.0, 0.0],
        # set to 2 µs: the first preview is dim (~0.05 % of the range), the second lands on the level
        "sensor": {**TINY["camera"]["sensor"], "dark_current": 2e6, "integration_time": 2e-6},
    }
    p = {
        "camera": aimed,
        "render": {"spp": 1},
        "setpoints_degC": [800.0, 900.0, 1000.0],
        "calibration_frames": 4,
        "pipelines": [{"calibration": "band_response"}],
    }
    cam = camera_from_dict(aimed, "camera")
    timer = StageTimer(0)
    images = _cavity_images(cam, p, timer)
    # a measurement exposure at which the hottest set-point gives ~5 % of the range
    t_meas = integration_time_for_level(cam, radiance_of_blackbody(cam, 1273.15), 0.05)
    fits = {}
    for mode in ("measurement", "auto"):
        cal = calibrate_on_cavity(
            cam, {**p, "calibration_exposure": mode}, timer, t_meas, images, knowledge=LabKnowledge(oracle=True)
        )
        fits[mode] = (cal.models["band_response"], cal.integration_time)
    (m_meas, t1), (m_auto, t2) = fits["measurement"], fits["auto"]
    assert t1 == t_meas and t2 > 10 * t_meas
    s = cam.sensor
    hot = float(np.percentile(images[1000.0][..., 0], 99.9))
    level = (m_auto["R"].gain * t2 * hot + s.dark_current * t2 * s.gain) / (s.adc_max - s.offset)
    assert level == pytest.approx(0.8, abs=0.03)  # the series' hottest set-point sits at the asked level
    for b in ("R", "G"):
        assert m_auto[b].offset == 0.0
        assert m_auto[b].gain == pytest.approx(m_meas[b].gain, rel=2e-3), b
    with pytest.raises(ValueError, match="band_response model only"):
        calibrate_on_cavity(
            cam,
            {**p, "calibration_exposure": "auto", "pipelines": [{"calibration": "cubic_greylevel"}]},
            timer,
            t_meas,
            images,
            knowledge=LabKnowledge(oracle=True),
        )


def test_lab_run_with_the_cavity_at_its_own_exposure(tmp_path) -> None:
    """The tomography case's lab run with ``calibration_exposure = "auto"``: the cavity series is exposed longer than
    the flame (its own auto-exposure, reported), and the lab run's temperatures and solved emission agree with
    those calibrated at the flame's exposure (the same frames; the gain carried by t): a radiance scaled by the
    ratio of the two exposures would leave the ratio temperatures alone but move the emission's total by it."""
    runs = {}
    for mode in ("measurement", "auto"):
        case = Case(name="tiny", runner="flame_tomography", params={**TINY, "calibration_exposure": mode})
        runs[mode] = RUNNERS["flame_tomography"](case, tmp_path / mode)
    lab = "recon matrix, calibrated camera, lab frames"
    cal = {m: r.metrics["calibrated camera (lab run)"]["cavity_integration_time_ms"] for m, r in runs.items()}
    assert cal["auto"] > 2 * cal["measurement"], cal
    a, b = runs["measurement"].metrics[lab], runs["auto"].metrics[lab]
    assert a["p50_rel_pct"] == pytest.approx(b["p50_rel_pct"], abs=0.3)
    assert 1 + b["emission_G_total_bias_pct"] / 100 == pytest.approx(1 + a["emission_G_total_bias_pct"] / 100, rel=0.02)
    assert any("its own auto-exposure" in n for n in runs["auto"].notes)


def test_calibration_exposure_is_checked() -> None:
    from pyrosynth.validation.case_params import check_case_params

    base = {"camera": TINY["camera"], "grid": TINY["grid"]}
    check_case_params("flame_tomography", {**base, "calibration_exposure": "auto", "calibration_level": 0.7}, "c")
    with pytest.raises(ValueError, match="calibration_exposure"):
        check_case_params("flame_tomography", {**base, "calibration_exposure": "flame"}, "c")
    with pytest.raises(ValueError, match="calibration_level"):
        check_case_params("flame_tomography", {**base, "calibration_exposure": "auto", "calibration_level": 1.0}, "c")
    with pytest.raises(ValueError, match="calibration_level sets the cavity's own auto-exposure: it needs"):
        check_case_params("flame_tomography", {**base, "calibration_level": 0.5}, "c")  # ignored otherwise
    # a model that maps grey levels at one exposure is refused with the cavity at its own, before anything runs
    from pyrosynth.validation.suite import load_suite

    (ratio,) = [c for c in load_suite("default").cases if c.name == "candle_ratio"]
    check_case_params("candle_ratio", ratio.params, "c")
    with pytest.raises(ValueError, match=r"c.params.calibration_exposure = 'auto'.*\['cubic_greylevel'\]"):
        check_case_params("candle_ratio", {**ratio.params, "calibration_exposure": "auto"}, "c")


@pytest.mark.parametrize(
    "params, match",
    [
        ({"calibration": "standin", "calibration_session": {"binning": 4}}, "read only with calibration = 'recon'"),
        ({"calibration": "recon", "calibration_session": {"binning": 4}}, "registration_distance"),
        (
            {
                "calibration": "recon",
                "calibration_session": {"binning": 4, "registration_distance": 0.29, "window": [100, 100]},
            },
            r"calibration_session.window \[100, 100\] px must hold the read-out's \[384, 160\]",
        ),
    ],
)
def test_calibration_session_refused_before_anything_is_rendered(tmp_path, params, match) -> None:
    """A calibration session the case cannot run is refused with one line before the flame is rendered (nothing
    written under the case's folder)."""
    case = Case(name="tiny", runner="flame_tomography", params={**TINY, **params})
    with pytest.raises(ValueError, match=match):
        RUNNERS["flame_tomography"](case, tmp_path / "case")
    assert not (tmp_path / "case").exists()


def test_lab_run_with_fitted_band_shifts(tmp_path) -> None:
    """``fit_band_shift_nm``: the lab fits its unit's R and G band shifts on the cavity series (within ±10 nm) and
    the lab run's temperatures come from the fitted bands: the shifts are reported with the calibrated camera,
    inside the search range, and the lab run's voxel temperatures differ from those with the data sheet's bands
    (the same frames otherwise), by what the shifts' R-G difference moves a two-colour reading (~0.7 % per nm)."""
    base = {**TINY, "setpoints_degC": [800.0, 850.0, 900.0, 950.0, 1000.0]}
    runs = {}
    for name, extra in (("sheet", {}), ("fitted", {"fit_band_shift_nm": 10.0})):
        case = Case(name="candle_tomography", runner="flame_tomography", params={**base, **extra})
        res = RUNNERS["flame_tomography"](case, tmp_path / name)
        with np.load(tmp_path / name / "tomography.npz") as z:
            runs[name] = (res, z["temperature_K"].copy())
    cal = runs["fitted"][0].metrics["calibrated camera (lab run)"]
    for b in ("R", "G"):
        assert 0.0 < abs(cal[f"band_shift_{b}_nm"]) < 9.0, cal
    assert "band_shift_R_nm" not in runs["sheet"][0].metrics["calibrated camera (lab run)"]
    a, b = runs["sheet"][1], runs["fitted"][1]
    both = np.isfinite(a) & np.isfinite(b)
    assert both.sum() > 10
    moved = float(np.median(b[both] / a[both] - 1))
    dk = cal["band_shift_R_nm"] - cal["band_shift_G_nm"]
    assert abs(moved) > 1e-4 and abs(moved) < 0.02 * max(abs(dk), 0.5), (moved, dk)


def test_the_probe_check_fails_saying_why_without_a_reading() -> None:
    """Inside-the-flame probes within 3.31 % pass, one beyond fails with its value; a probe inside with no reading
    or no probe inside at all fails with why (a bare '–' before); probes outside do not count."""
    from pyrosynth.validation.cases.tomography import probe_check

    probes = np.array([[0.0, 0.0, 0.01], [0.0, 0.0, 0.04], [0.003, 0.0, 0.025]])
    inside = np.array([False, True, True])
    ok = probe_check(np.array([9.0, -2.1, 3.0]), inside, probes, "g", 0.05)
    assert ok["passed"] is True and ok["value"] == pytest.approx(3.0)
    bad = probe_check(np.array([0.0, -3.5, 1.0]), inside, probes, "g", 0.05)
    assert bad["passed"] is False and bad["value"] == pytest.approx(3.5)
    unread = probe_check(np.array([np.nan, np.nan, 1.0]), inside, probes, "g", 0.05)
    assert unread["passed"] is False and unread["value"] is None
    assert unread["why"].startswith("probe 2 at (0, 0, 40) mm: none of the voxels it is interpolated from")
    none = probe_check(np.array([1.0, 1.0, 1.0]), np.zeros(3, bool), probes, "g", 0.05)
    assert none["passed"] is False and "no probe lies inside the flame (voxels >= 5 %" in none["why"]
