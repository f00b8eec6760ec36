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
