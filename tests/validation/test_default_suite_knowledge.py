"""The default suite gives recon no exact copy of the rendering truth but what it says it gives exactly (slow: it runs
the whole suite)."""

from __future__ import annotations

import json

import pytest
from _cli import run_cli as cli

#: What each default-suite case must record as given to recon (input-name prefixes).
EXPECTED = {
    "blackbody_setpoints": ("band rgb.", "band nir.", "setpoints cavity", "emissivity cavity"),
    "calibration_models": ("band nir.", "setpoints flat blackbody", "emissivity flat blackbody"),
    "plates_angle": (
        "band nir_left.",
        "setpoints flat blackbody",
        "emissivity flat blackbody",
        "emissivity silver",
        "emissivity blackbody",
        "angle silver",
        "angle blackbody",
    ),
    "grey_plates_ratio": ("band rgb.", "setpoints cavity"),
    "soot_ratio_bias": ("band rgb.", "setpoints cavity", "soot alpha"),
    "candle_ratio": ("band rgb.", "setpoints cavity", "soot alpha"),
    "lightfield_table1": ("band rgb.", "setpoints cavity", "emissivity cavity"),
    "plates_stereo_3d": (
        "band nir_left.",
        "setpoints flat blackbody",
        "emissivity flat blackbody",
        "emissivity ",
        "angle ",
    ),
    "plenoptic_calibration": ("plenoptic data sheet rgb",),
    "candle_tomography": ("band rgb.", "setpoints cavity", "soot alpha", "camera intrinsics rgb"),
}
#: What a default-suite case gives recon as the truth itself, said so in its record (``exact_inputs``): the
#: tomography's stand-in calibration keeps the true micro-image centres and pose (docs/tomography.md).
EXACT = {"candle_tomography": ["micro-image centres rgb", "camera pose rgb"]}


def _nonzero(dev) -> bool:
    if isinstance(dev, dict):
        return any(_nonzero(v) for v in dev.values())
    if isinstance(dev, list):
        return any(_nonzero(v) for v in dev)
    return isinstance(dev, (int, float)) and dev != 0


@pytest.mark.slow
def test_no_recon_input_of_the_default_suite_is_the_truth(tmp_path):
    r = cli("validate", "--out", str(tmp_path / "out"), "--no-oracle", "--no-progress")
    assert r.returncode == 0, r.stderr[-2000:]
    cases = {c["name"]: c for c in json.loads((tmp_path / "out" / "scorecard.json").read_text())["cases"]}
    assert set(cases) == set(EXPECTED)
    for name, prefixes in EXPECTED.items():
        inputs = cases[name]["knowledge"]["inputs"]
        assert cases[name]["knowledge"]["oracle"] is False
        for p in prefixes:
            assert any(k.startswith(p) for k in inputs), f"{name}: no input {p!r} recorded"
        exact = cases[name]["knowledge"]["exact_inputs"]
        assert exact == EXACT.get(name, []), name
        for key in exact:  # given as the truth, and labelled so
            assert inputs[key]["given"] == inputs[key]["truth"] and inputs[key]["source"].startswith("oracle")
        for key, rec in inputs.items():
            if key in exact:
                continue
            assert rec["given"] != rec["truth"] and _nonzero(rec["deviation"]), f"{name}: {key} is the truth"
            assert rec["source"] and not rec["source"].startswith("oracle")
