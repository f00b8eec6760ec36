"""``pyrosynth validate`` and ``ablate``: scorecard, report, --check, ablation tables, bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from _cli import run_cli as cli

ROOT = Path(__file__).resolve().parents[2]

SUITE = """
name = "mini"
[[case]]
name = "soot"
runner = "soot_ratio_bias"
description = "thin soot slab, alpha 1.39"
thresholds = [ {{ group = "grey assumption", metric = "max_rel_pct", op = "<=", value = {limit} }} ]
oracle = false  # one run, and it has exact knowledge: these tests are about the harness, not the lab
[case.params]
knowledge = {{ oracle = true }}
temperature = 1800.0
alpha = 1.39
soot_volume_fraction = 2e-7
thickness = 0.02
setpoints_degC = [800.0, 900.0, 1000.0]
render = {{ spp = 1 }}
camera = {{ name = "rgb", bands = "rgb_raytrix", resolution = [12, 9], fov_deg = 4.0, position = [0.0, -0.370, 0.0], look_at = [0.0, 0.0, 0.0], sensor = {{ preset = "cmos_rgb_plenoptic", bayer = "none", temporal_noise = false, prnu = 0.0, dark_current_nonuniformity = 0.0, dead_pixel_fraction = 0.0, stuck_pixel_fraction = 0.0, bit_depth = 16, gain = 3.2, offset = 1024.0 }} }}
pipelines = [ {{ calibration = "band_response", method = "ratio_band", group = "grey assumption" }} ]
"""


def ablation_spec(tmp_path: Path, body: str, header: str = "") -> Path:
    """The mini suite and an ablation spec of its ``soot`` case (``header``: extra [ablation] lines, ``body``: the
    factors) written into ``tmp_path``; returns the spec's path."""
    suite = tmp_path / "mini.toml"
    suite.write_text(SUITE.format(limit=0.2))
    spec = tmp_path / "abl.toml"
    spec.write_text(f'[ablation]\nname = "alpha"\nsuite = "{suite}"\ncase = "soot"\n{header}\n{body}\n')
    return spec


@pytest.mark.parametrize("limit, status", [(0.2, 0), (1e-9, 1)])
def test_check_mode_fails_exactly_when_a_threshold_breaks(tmp_path, limit, status):
    suite = tmp_path / "mini.toml"
    suite.write_text(SUITE.format(limit=limit))
    out = tmp_path / "out"
    r = cli("validate", "--suite", str(suite), "--out", str(out), "--check", "--no-progress")
    assert r.returncode == status, r.stdout + r.stderr
    card = json.loads((out / "scorecard.json").read_text())
    assert card["passed"] is (status == 0)
    assert not (out / "work").exists()  # the cases' scratch goes once they ran
    check = card["cases"][0]["checks"][0]
    assert check["group"] == "grey assumption" and (check["passed"] is (status == 0))
    html = (out / "report.html").read_text()
    assert "Scorecard" in html and "ratio readings of a thin soot slab" in html
    assert ("FAIL" in r.stdout) is (status == 1)
    # without --check a broken threshold is reported but the exit status stays 0
    if status == 1:
        assert cli("validate", "--suite", str(suite), "--out", str(out), "--no-progress").returncode == 0


def test_ablation_writes_tidy_metrics_and_plots(tmp_path):
    spec = ablation_spec(
        tmp_path, '[[factor]]\nkey = "alpha"\nvalues = [1.0, 1.39]', 'seeds = [0, 1]\nmetric = "bias_pct"'
    )
    out = tmp_path / "abl"
    r = cli("ablate", str(spec), "--out", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    with (out / "metrics.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert {row["alpha"] for row in rows} == {"1.0", "1.39"} and {row["seed"] for row in rows} == {"0", "1"}
    bias = {
        row["alpha"]: float(row["value"])
        for row in rows
        if row["metric"] == "bias_pct" and row["seed"] == "0" and row["group"] == "grey assumption"
    }
    # the grey reading is compared with its own prediction, so its bias stays small for every alpha
    assert all(abs(v) < 0.2 for v in bias.values())
    assert (out / "alpha_bias_pct.png").stat().st_size > 1000
    record = json.loads((out / "ablation.json").read_text())
    assert record["n_jobs"] == 4 and record["failures"] == []
    assert not (out / "work").exists()  # finished jobs leave no scratch


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda t: t.replace('key = "alpha"', 'key = "nosuch"'), "does not exist in the case params"),
        (lambda t: t.replace('case = "soot"', 'case = "other"'), "has no case 'other'"),
        (lambda t: t.replace("values = [1.0, 1.39]", "values = []"), "non-empty list"),
        (
            lambda t: t.replace('case = "soot"', 'case = "soot"\ngroups = "grey assumption"'),
            "ablation.groups must be a list",
        ),
    ],
)
def test_bad_ablation_specs_exit_2(tmp_path, edit, message):
    spec = ablation_spec(tmp_path, '[[factor]]\nkey = "alpha"\nvalues = [1.0, 1.39]')
    spec.write_text(edit(spec.read_text()))
    r = cli("ablate", str(spec), "--out", str(tmp_path / "abl"))
    assert r.returncode == 2 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda t: t.replace("thickness = 0.02", "thickness = 0.02\nthicknes = 0.03"), "unknown key(s) ['thicknes']"),
        (lambda t: t.replace("alpha = 1.39", "alpha = -1.0"), "params.alpha must be within [0, 4] [-]; got -1.0"),
        (
            lambda t: t.replace("thickness = 0.02", "thickness = 0.0"),
            "params.thickness must be within (0, 10] m; got 0.0",
        ),
        (lambda t: t.replace("gain = 3.2", "gain = -1.0"), "gain"),
        (lambda t: t.replace("resolution = [12, 9]", "resolution = [0, 9]"), "resolution"),
        (
            lambda t: t.replace('method = "ratio_band"', 'method = "ratio_nope"'),
            "params.pipelines[0].method must be one of",
        ),
        (
            lambda t: t.replace("value = 0.2", "value = nan"),
            "threshold 'max_rel_pct': value must be a finite number [%]; got nan",
        ),
        # refused when the suite loads, not after the renders: too few set-points for the model's own fit minimum,
        # a set-point the camera cannot see, a knowledge deviation that leaves no band or another band
        (
            lambda t: t.replace("setpoints_degC = [800.0, 900.0, 1000.0]", "setpoints_degC = [900.0]"),
            "params.setpoints_degC = [900.0] degC: 1 set-point(s) are too few for calibration model(s) "
            "'band_response' (the band-response fit needs >= 2 set-points; got 1)",
        ),
        (
            lambda t: t.replace("[800.0, 900.0, 1000.0]", "[-200.0, -100.0, 0.0]"),
            "params.setpoints_degC = [-200.0, -100.0, 0.0] degC: -200 degC gives camera 'rgb' band 'R'",
        ),
        (
            lambda t: t.replace("knowledge = { oracle = true }", "knowledge = { band_width_change = -0.95 }"),
            "knowledge.band_width_change must be > -0.9 [-]",
        ),
        (
            lambda t: t.replace("knowledge = { oracle = true }", "knowledge = { band_shift_nm = 500.0 }"),
            "params.knowledge.band_shift_nm = 500.0 nm: a data-sheet shift must be smaller than 60 nm, the FWHM of "
            "camera 'rgb' band 'R'",
        ),
    ],
)
def test_bad_suite_params_exit_2_before_rendering(tmp_path, edit, message):
    """A suite file's case parameters are checked when it loads: one line naming the key, nothing written."""
    suite = tmp_path / "mini.toml"
    suite.write_text(edit(SUITE.format(limit=0.2)))
    out = tmp_path / "o"
    r = cli("validate", "--suite", str(suite), "--out", str(out))
    assert r.returncode == 2 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not out.exists()


@pytest.mark.parametrize(
    "factor, message",
    [
        ('key = "camera.sensor.read_nois"\nvalues = [20.0]', "read_nois"),
        ('key = "camera.sensor.read_noise"\nvalues = [-20.0]', "read_noise"),
        ('key = "thickness"\nvalues = [0.01, -0.01]', "thickness = -0.01"),
    ],
)
def test_ablation_settings_are_checked_before_running(tmp_path, factor, message):
    spec = ablation_spec(tmp_path, f"[[factor]]\n{factor}")
    out = tmp_path / "abl"
    r = cli("ablate", str(spec), "--out", str(out))
    assert r.returncode == 2 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not out.exists()


def test_shipped_ablations_load():
    """Every ablation spec in scenes/ablations/ loads (each setting's case parameters checked); a factor may
    set a parameter the suite leaves at its default (plates_emissivity_error's emissivity_error)."""
    from pyrosynth.validation.ablation import load_ablation

    specs = sorted((ROOT / "scenes" / "ablations").glob("*.toml"))
    assert len(specs) >= 3
    for path in specs:
        assert load_ablation(path).settings()
    assert load_ablation(ROOT / "scenes/ablations/plates_emissivity_error.toml").groups == (
        "silver true temperature 0–60°",
        "blackbody true temperature 0–60°",
    )


def test_output_folder_that_is_a_file_exits_2(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    for args in (
        ("validate", "--out", str(f)),
        ("ablate", str(ROOT / "scenes/ablations/soot_dispersion.toml"), "--out", str(f)),
    ):
        r = cli(*args)
        assert r.returncode == 2 and "is a file" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_unreachable_scheduler_is_refused_in_one_line():
    from pyrosynth.validation.jobs.executor import check_scheduler

    check_scheduler(None)
    with pytest.raises(
        ValueError, match="scheduler address 'tcp://127.0.0.1:1': no Dask scheduler answers there"
    ) as info:
        check_scheduler("tcp://127.0.0.1:1", timeout="2s")
    assert "--" not in str(info.value)  # the library names no command-line flag


def test_unknown_suite_and_case_exit_2(tmp_path):
    r = cli("validate", "--suite", "nosuch", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "unknown suite" in r.stderr
    r = cli("validate", "--out", str(tmp_path / "o"), "--case", "nosuch")
    assert r.returncode == 2 and "unknown case" in r.stderr


def test_a_suite_file_without_a_suffix_loads_and_a_folder_is_refused(tmp_path):
    from pyrosynth.validation.suite import load_suite, shipped_path

    plain = tmp_path / "my_suite"  # a suite file named without .toml
    plain.write_text(shipped_path("pyrosynth.validation", "suites", "default.toml").read_text())
    assert load_suite(plain).name == load_suite("default").name
    with pytest.raises(ValueError, match=r"is a folder; give a suite file \(.toml\) or a built-in name"):
        load_suite(tmp_path)
    with pytest.raises(ValueError, match="no such file, and not a built-in suite"):
        load_suite(tmp_path / "nosuch")


def test_default_suite_loads_and_every_case_has_thresholds():
    from pyrosynth.validation.suite import load_suite

    suite = load_suite("default")
    names = {c.name for c in suite.cases}
    assert {"blackbody_setpoints", "calibration_models", "plates_angle", "candle_ratio"} <= names
    assert all(c.thresholds for c in suite.cases)


def test_case_param_checks_accept_what_the_runners_accept():
    """Edge values the runners take are not refused (α = 0: grey soot), camera files resolve from the folder the
    case builds its scene in, and a list where a name belongs is one clear line."""
    import tomllib

    from pyrosynth.validation.case_params import check_case_params

    params = tomllib.loads(SUITE.format(limit=0.2))["case"][0]["params"]
    check_case_params("soot_ratio_bias", {**params, "alpha": 0.0}, "case 'soot'")
    bad = {**params, "pipelines": [{"calibration": ["band_response"], "method": "ratio_band", "group": "g"}]}
    with pytest.raises(TypeError, match=r"pipelines\[0\]\.calibration must be one of \[.*\]; got \['band_response'\]"):
        check_case_params("soot_ratio_bias", bad, "case 'soot'")
    # the plates_angle case builds its scene from scenes/presets/: a camera file path starts there
    cam = {
        "name": "nir",
        "bands": "../../sim/physics/data/bands/ingaas.csv",
        "resolution": [8, 6],
        "fov_deg": 10.0,
        "position": [0.0, -0.5, 0.0],
        "look_at": [0.0, 0.0, 0.0],
    }
    cal_K = [600.0, 633.0, 666.0, 700.0]
    check_case_params("plates_angle", {"calibration_K": cal_K, "camera": cam}, "case 'p'")
    with pytest.raises(ValueError, match="case 'p'.params.camera"):
        check_case_params("plates_angle", {"calibration_K": cal_K, "camera": {**cam, "bands": "nope.csv"}}, "case 'p'")


def test_lab_knowledge_and_oracle_runs_side_by_side(tmp_path):
    """A case runs with the lab's knowledge and again with exact knowledge: the scorecard records what recon was
    given against the truth for each run, the terminal table and the report show both values."""
    suite = tmp_path / "mini.toml"
    text = (
        SUITE.format(limit=50.0)
        .replace("oracle = false  #", "oracle = true  #")
        .replace("knowledge = { oracle = true }\n", "")
    )
    suite.write_text(text)
    out = tmp_path / "out"
    r = cli("validate", "--suite", str(suite), "--out", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    case = json.loads((out / "scorecard.json").read_text())["cases"][0]
    lab, exact = case["knowledge"], case["oracle"]["knowledge"]
    assert lab["oracle"] is False and exact["oracle"] is True
    assert {"band rgb.R", "band rgb.G", "setpoints cavity", "emissivity cavity"} <= set(lab["inputs"])
    for name, rec in lab["inputs"].items():
        assert set(rec) == {"given", "truth", "deviation", "source"} and rec["given"] != rec["truth"], name
    # exact knowledge: every input is the truth, but the cavity's ε_eff, which recon's calibrations take as 1.0
    assert exact["inputs"]["emissivity cavity"]["given"] == 1.0
    assert all(
        rec["given"] == rec["truth"] and rec["source"].startswith("oracle")
        for name, rec in exact["inputs"].items()
        if name != "emissivity cavity"
    )
    lab_value = case["checks"][0]["value"]
    oracle_value = case["oracle"]["checks"][0]["value"]
    assert lab_value != oracle_value
    assert "oracle" in r.stdout.splitlines()[0]  # the terminal table has the oracle column
    html = (out / "report.html").read_text()
    assert "oracle (exact knowledge)" in html and "What recon was given" in html


def test_two_factor_ablation_plots_each_level_and_labels_units(tmp_path):
    """With two factors each plot has one line per level of the other factor (no silent pooling); axis labels
    carry the units the runner declares; a signed metric is plotted on a linear axis."""
    import matplotlib.image as mpimg

    from pyrosynth.validation.ablation import SIGNED_METRICS
    from pyrosynth.validation.case_params import param_unit

    assert param_unit("soot_ratio_bias", "thickness") == "m" and param_unit("soot_ratio_bias", "alpha") == "-"
    assert param_unit("plates_angle", "knowledge.mounting_error_deg") == "deg"
    assert param_unit("calibration_models", "camera.sensor.read_noise") == "e- rms"
    assert "bias_pct" in SIGNED_METRICS
    spec = ablation_spec(
        tmp_path,
        '[[factor]]\nkey = "alpha"\nvalues = [1.0, 1.39]\n\n[[factor]]\nkey = "thickness"\nvalues = [0.01, 0.02]',
        header='metric = "bias_pct"\nseeds = [0]',
    )
    out = tmp_path / "out"
    r = cli("ablate", str(spec), "--out", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    with (out / "metrics.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert {(row["alpha"], row["thickness"]) for row in rows} == {
        ("1.0", "0.01"),
        ("1.0", "0.02"),
        ("1.39", "0.01"),
        ("1.39", "0.02"),
    }
    for name in ("alpha_bias_pct.png", "thickness_bias_pct.png"):
        img = mpimg.imread(out / name)
        assert img.shape[1] >= 900  # >= 150 dpi at 7 in wide (bbox-tight)


def test_the_summary_line_lists_every_stage_timed():
    """The scorecard's last line: the four stages, then any other stage the cases timed (the tomography's truth),
    the report, and the total."""
    from pyrosynth.validation.validate import format_scorecard

    card = {
        "cases": [{"name": "c", "checks": [{"threshold": "t <= 1", "group": "g", "value": 0.5, "passed": True}]}],
        "summary": "1/1 cases pass",
        "timings_seconds": {"cases_total": 10.0, "render": 4.0, "recon": 3.0, "truth": 2.0, "report": 0.5},
    }
    last = format_scorecard(card).splitlines()[-1]
    assert last == (
        "1/1 cases pass; render 4.0 s, sensor 0.0 s, recon 3.0 s, scoring 0.0 s, truth 2.0 s, report 0.5 s; "
        "total 10.5 s"
    )


def test_a_threshold_without_a_value_fails_saying_why_and_the_case_keeps_its_metrics(tmp_path, monkeypatch):
    """A threshold on a group the case did not report, or on a metric its group does not hold (groups known only
    once the case has run, as plates_angle's), fails as a check of its own: the scorecard, the terminal table and
    the report say why, naming that group's metrics or the case's groups; the other checks and metrics stay."""
    from pyrosynth.validation.case import Case, CaseResult, Threshold
    from pyrosynth.validation.runners import RUNNERS
    from pyrosynth.validation.suite import Suite
    from pyrosynth.validation.validate import format_scorecard, run_suite

    groups = {"silver true temperature 0–0°": {"max_rel_pct": 0.5, "mae_K": 1.0}, "blackbody 0°": {"mae_K": 0.2}}
    monkeypatch.setitem(RUNNERS, "plates_angle", lambda case, workdir: CaseResult(metrics=groups))
    case = Case(
        name="plates",
        runner="plates_angle",
        oracle=False,
        thresholds=(
            Threshold(group="silver true temperature 0–60°", metric="max_rel_pct", op="<=", value=2.0),
            Threshold(group="blackbody 0°", metric="p50_mm", op="<=", value=0.5),
            Threshold(group="blackbody 0°", metric="mae_K", op="<=", value=0.5),
        ),
    )
    card, _ = run_suite(Suite(name="s", cases=(case,)), tmp_path / "out", progress=False, say=lambda m: None)
    rec = card["cases"][0]
    assert "error" not in rec and rec["metrics"] == groups and not rec["passed"]
    no_group, no_metric, ok = rec["checks"]
    assert no_group["value"] is None and not no_group["passed"]
    assert no_group["why"] == (
        "no group named 'silver true temperature 0–60°' (closest: 'silver true temperature 0–0°'); groups: "
        "['blackbody 0°', 'silver true temperature 0–0°']"
    )
    assert no_metric["why"] == "group 'blackbody 0°' has no metric 'p50_mm'; its metrics: ['mae_K']"
    assert ok["passed"] and "why" not in ok
    table = format_scorecard(card)
    assert f"no value: {no_metric['why']}" in table
    assert "no value: no group named 'silver true temperature 0–60°'" in table
    html = (tmp_path / "out" / "report.html").read_text()
    assert "why no value" in html and "has no metric &#x27;p50_mm&#x27;; its metrics: [&#x27;mae_K&#x27;]" in html
