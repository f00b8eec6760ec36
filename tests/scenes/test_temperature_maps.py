"""Plate temperature maps: texel-centre sampling and the renderer's bilinear, edge-clamped reading."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.scenes.temperature_maps import (
    hot_spot_temperature_map,
    linear_temperature_map,
    map_temperature_at,
    temperature_map_from_dict,
)


def test_linear_map_is_exact_between_texel_centres():
    m = linear_temperature_map(800.0, 1000.0, axis="u", resolution=(10, 4))
    assert m.shape == (4, 10)
    np.testing.assert_allclose(m[0], 800 + 200 * (np.arange(10) + 0.5) / 10, rtol=1e-14)
    u = np.linspace(0.05, 0.95, 37)  # texel centres span [0.05, 0.95]: bilinear is exact for a linear map
    np.testing.assert_allclose(map_temperature_at(m, u, 0.3), 800 + 200 * u, rtol=1e-13)
    # clamped within half a texel of the edges
    assert map_temperature_at(m, 0.0, 0.5) == pytest.approx(810.0) and map_temperature_at(m, 1.0, 0.5) == pytest.approx(
        990.0
    )
    v = linear_temperature_map(500.0, 700.0, axis="v", resolution=(3, 5))
    np.testing.assert_allclose(v[:, 1], 500 + 200 * (np.arange(5) + 0.5) / 5)


def test_hot_spot_has_its_peak_and_width_in_metres():
    size = (0.2, 0.1)
    m = hot_spot_temperature_map(600.0, 900.0, center_uv=(0.25, 0.5), sigma=0.01, size=size, resolution=(200, 100))
    rows, cols = m.shape
    i, j = np.unravel_index(np.argmax(m), m.shape)
    assert (j + 0.5) / cols == pytest.approx(0.25, abs=1 / cols) and (i + 0.5) / rows == pytest.approx(
        0.5, abs=1 / rows
    )
    # one sigma away along u (0.01 m = 0.05 in u): T_bg + ΔT e^{-1/2}, read by the renderer's interpolation
    got = float(map_temperature_at(m, 0.25 + 0.05, 0.5))
    # bilinear interpolation error <= h²/8 |T''| per axis, h = 1 mm, |T''| <= ΔT/σ²: 2 × 0.375 K
    assert got == pytest.approx(600 + 300 * np.exp(-0.5), abs=0.75)


@pytest.mark.parametrize(
    "spec, match",
    [
        ({"type": "linear", "start": 800.0}, "missing required key"),
        ({"type": "linear", "start": 800.0, "end": -5.0}, "end must be > 0 K; got -5.0"),
        ({"type": "spiral"}, "type must be one of"),
        ({"type": "hot_spot", "background": 600.0, "peak": 900.0, "sigma": 10.0, "colour": 1}, "unknown key"),
        ({"type": "linear", "start": 800.0, "end": 900.0, "resolution": [0, 4]}, "resolution"),
    ],
)
def test_bad_map_tables(spec, match):
    with pytest.raises(ValueError, match=match):
        temperature_map_from_dict(spec, (0.1, 0.1), "plate 'p'.temperature_map")
