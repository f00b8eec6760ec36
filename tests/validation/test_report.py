"""The report's figures: maps (turned for display, uniform fields), curves, images; one self-contained page."""

from __future__ import annotations

import base64
import io

import numpy as np


def _image(png_b64: str) -> np.ndarray:
    import matplotlib.image as mpimg

    data = base64.b64decode(png_b64)
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return mpimg.imread(io.BytesIO(data), format="png")


def test_maps_turn_for_display_and_keep_a_scale_on_uniform_fields():
    from pyrosynth.validation.report import figure_png

    tall = np.full((60, 20), 1500.0)
    upright = _image(figure_png({"kind": "image", "title": "", "image": np.ones((60, 20))}))
    turned = _image(figure_png({"kind": "image", "title": "", "image": np.ones((60, 20)), "rot90": 1}))
    assert upright.shape[0] > upright.shape[1] and turned.shape[1] > turned.shape[0]  # portrait → landscape
    for spec in (
        {"kind": "maps", "title": "t", "truth": tall, "estimate": tall + 1.0, "unit": "K", "rot90": -1},
        {"kind": "maps", "title": "uniform", "truth": tall, "estimate": tall, "unit": "K"},
        {
            "kind": "curves",
            "title": "c",
            "x": [0, 1],
            "xlabel": "x",
            "ylabel": "y",
            "series": [{"label": "a", "y": [1.0, 2.0]}, {"label": "b", "y": [1.0, 1.5], "yerr": [0.1, 0.1]}],
        },
    ):
        assert _image(figure_png(spec)).size > 0


def test_inputs_given_as_the_truth_in_a_lab_run_are_named_in_the_report_and_the_table(tmp_path):
    """A lab run that recon was given some inputs exactly for (the tomography's stand-in pose) says so under its
    checks in the report and in the terminal scorecard; a run without such inputs says nothing of the kind."""
    from pyrosynth.validation.report import write_report
    from pyrosynth.validation.validate import format_scorecard

    check = {"threshold": "[g] p50_rel_pct <= 3 %", "group": "g", "value": 2.5, "passed": True}
    case = {
        "name": "c",
        "description": "d",
        "passed": True,
        "checks": [check],
        "knowledge": {"oracle": False, "exact_inputs": ["camera pose rgb"], "settings": {}, "inputs": {}},
    }
    card = {"cases": [case], "summary": "1/1 cases pass", "timings_seconds": {"cases_total": 1.0}}
    html = write_report(tmp_path / "r.html", title="t", scorecard=card, results={}).read_text()
    assert "Given as the truth in this run (oracle inputs):</b> camera pose rgb" in html
    assert "given as the truth (oracle inputs): camera pose rgb" in format_scorecard(card)
    case["knowledge"]["exact_inputs"] = []
    html = write_report(tmp_path / "r.html", title="t", scorecard=card, results={}).read_text()
    assert "oracle inputs" not in html and "oracle inputs" not in format_scorecard(card)
