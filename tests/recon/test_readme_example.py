"""The README's reconstruction example runs as written and recovers its scene's temperature."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def test_readme_recon_example_runs():
    text = README.read_text(encoding="utf-8")
    section = text[text.index("## Reconstruction (`recon/`)"):]
    code = section[section.index("```python\n") + len("```python\n"):]
    code = code[: code.index("```")]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, str(README), "exec"), {"__name__": "readme_example"})  # noqa: S102 - our own README
    assert out.getvalue().strip() == "1200.000 K"


def test_registries_iterate_over_their_names():
    from pyrosynth.recon.registry import CALIBRATION_MODELS, METHODS

    assert list(METHODS) == list(METHODS.names()) and "ratio_band" in sorted(METHODS)
    assert len(CALIBRATION_MODELS) == len(CALIBRATION_MODELS.names()) >= 6
