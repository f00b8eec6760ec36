"""Camera response (issue 12): the response curves against their closed forms, per-channel (white-balance) gain
on a Bayer mosaic against a hand-built expectation, the 8-bit output, and the unchanged behaviour of the
parameters that existed before (a regression snapshot)."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from pyrosynth.sim.physics.spectral import load_band_set
from pyrosynth.sim.sensor.model import SensorModel
from pyrosynth.sim.sensor.presets import SENSOR_PRESETS, sensor_from_table, sensor_preset
from pyrosynth.sim.sensor.response import power_law, power_soft_clip, soft_clip, table_response

RGB = load_band_set("rgb_raytrix")
NIR = load_band_set("ingaas")
F32 = 2e-6  # float32 arithmetic on values of order 1: a few ulp (1.2e-7) per operation


def _clean(**over) -> SensorModel:
    """A noise-free sensor without fixed pattern: DN = round(offset + y(K g_b μ_e)) exactly."""
    base = dict(
        pixel_pitch=5e-6,
        integration_time=1e-3,
        f_number=2.0,
        full_well=1e6,
        read_noise=0.0,
        gain=0.5,
        bit_depth=12,
        offset=100.0,
        temporal_noise=False,
    )
    return SensorModel(**{**base, **over})


def _expected_dn(radiance, gains) -> np.ndarray:
    """The hand-built DN of :func:`_clean` without noise: the mean charge μ_b = k_b L_b (not rounded to electrons
    without temporal noise), × K × g_b + offset, rounded; in float32 as the sensor computes it."""
    k = _clean().electrons_per_band_radiance(RGB).astype(np.float32)
    mu = np.asarray(radiance, np.float32) * k
    return np.rint(mu * np.float32(0.5) * np.asarray(gains, np.float32) + np.float32(100.0))


def test_power_law_closed_form():
    x = np.linspace(-500.0, 4000.0, 91).astype(np.float32)
    for g in (0.45, 1.0, 1.379, 2.2):
        expect = np.sign(x) * 3995.0 * (np.abs(x.astype(float)) / 3995.0) ** g
        np.testing.assert_allclose(power_law(x, 3995.0, g), expect, rtol=F32, atol=F32 * 3995)


def test_soft_clip_continuity_slope_and_limit():
    k = 0.495
    p = np.linspace(-0.2, k, 50).astype(np.float32)
    np.testing.assert_array_equal(soft_clip(p, k), p)  # identity up to the knee
    h = 1e-3
    lo, at, hi = (soft_clip(np.array([v], np.float64), k)[0] for v in (k - h, k, k + h))
    assert abs(at - k) < F32  # continuous at the knee
    assert abs((hi - lo) / (2 * h) - 1.0) < 1e-3  # slope 1 on both sides (tanh' = 1 - O(h^2); float32 / h ~ 1e-4)
    big = soft_clip(np.array([2.0, 10.0, 1e3], np.float32), k)
    assert np.all(big <= 1.0) and big[-1] == pytest.approx(1.0, abs=F32)  # limit: full scale
    expect = k + (1 - k) * np.tanh((0.8 - k) / (1 - k))  # the closed form above the knee
    assert soft_clip(np.array([0.8], np.float32), k)[0] == pytest.approx(expect, rel=F32)
    q = np.linspace(0.0, 3.0, 400).astype(np.float32)
    assert np.all(np.diff(soft_clip(q, k)) >= 0)  # monotone
    np.testing.assert_array_equal(soft_clip(q, 1.0), q)  # knee 1: no soft clip


def test_power_soft_clip_is_the_composition():
    x = np.linspace(0.0, 8000.0, 77).astype(np.float32)
    fs, g, k = 3798.3, 1.379, 0.495
    expect = fs * soft_clip(power_law(x, fs, g) / np.float32(fs), k)
    np.testing.assert_allclose(power_soft_clip(x, fs, g, k), expect, rtol=F32)


def test_table_response_is_numpy_interp():
    x_in = np.array([0.0, 100.0, 1000.0, 3000.0])
    y_out = np.array([0.0, 300.0, 2000.0, 3900.0])
    x = np.linspace(-50.0, 4000.0, 333).astype(np.float32)
    np.testing.assert_allclose(table_response(x, x_in, y_out), np.interp(x.astype(float), x_in, y_out), rtol=F32)
    s = _clean(response="table", response_table=tuple(zip(x_in, y_out)))
    np.testing.assert_allclose(s.response_curve(x), np.interp(x.astype(float), x_in, y_out), rtol=F32)


def test_power_clip_response_curve():
    s = _clean(response="power_clip", gamma=1.379, clip_knee=0.495)
    x = np.linspace(0.0, 6000.0, 61)
    np.testing.assert_allclose(
        s.response_curve(x), power_soft_clip(x.astype(np.float32), 3995.0, 1.379, 0.495), rtol=F32
    )


def test_channel_gains_on_a_bayer_mosaic_match_a_hand_built_mosaic():
    """R at (even, even), G at (even, odd) and (odd, even), B at (odd, odd): DN = round(offset + K g_b μ_b);
    3 columns make a chunk of 87381 rows (odd), so the second chunk starts on an odd row (mosaic parity)."""
    g = (1.6, 1.25, 2.4)
    s = _clean(bayer="RGGB", channel_gains=g)
    rows, cols = 87_384, 3
    L = np.empty((rows, cols, 3))
    L[...] = np.array([3.0, 2.0, 1.0]) * 1e-1
    dn = s.expose(L, RGB, rng=0)
    band = np.empty((rows, cols), int)
    band[0::2, 0::2], band[0::2, 1::2], band[1::2, 0::2], band[1::2, 1::2] = 0, 1, 1, 2
    expect = _expected_dn(L[0, 0], g)[band]
    np.testing.assert_array_equal(dn, expect)
    assert len(np.unique(dn[:, 0])) == 2  # both parities survive the chunk boundary


def test_channel_gains_without_mosaic_and_their_checks():
    s = _clean(channel_gains=(2.0, 1.0, 0.5))
    dn = s.expose(np.full((4, 5, 3), 0.2), RGB, rng=0)
    np.testing.assert_array_equal(dn[0, 0], _expected_dn(np.full(3, 0.2), (2.0, 1.0, 0.5)))
    with pytest.raises(ValueError, match="channel_gains has 3 value"):
        s.expose(np.zeros((2, 2, 1)), NIR)
    with pytest.raises(ValueError, match=r"channel_gains\[1\]"):
        _clean(channel_gains=(1.0, -1.0, 1.0))
    with pytest.raises(TypeError, match="channel_gains"):
        _clean(channel_gains=1.5)
    with pytest.raises(ValueError, match="strictly increasing"):
        _clean(response="table", response_table=((0.0, 0.0), (0.0, 1.0)))
    with pytest.raises(ValueError, match="needs response_table"):
        _clean(response="table")
    with pytest.raises(ValueError, match="clip_knee"):
        _clean(clip_knee=0.0)


def test_eight_bit_output_range_and_scale():
    s = _clean(output_bit_depth=8, response="power_clip", gamma=1.0, clip_knee=0.5)
    assert s.output_max == 255 and s.adc_max == 4095
    L = np.linspace(0.0, 50.0, 4 * 5 * 3).reshape(4, 5, 3)
    dn = s.expose(L, RGB, rng=0)
    assert dn.dtype == np.uint32 and dn.min() >= 0 and dn.max() <= 255
    x = 0.5 * np.rint(L * s.electrons_per_band_radiance(RGB))
    y = s.response_curve(x)
    np.testing.assert_array_equal(dn, np.rint((100.0 + y) * np.float32(255 / 4095)))  # (offset + y) on the 8-bit scale
    assert s.expose(np.full((2, 2, 3), 1e6), RGB).max() == 255  # saturates at 2^8 - 1, never wraps


#: Regression snapshot: SHA-256 (first 16 hex digits) of the frames below, computed with the sensor model as it
#: was before issue 12's response parameters (commit f3faa0a); new parameters at their defaults must not change them.
_SNAPSHOT = {
    "cmos": "ad3e253610e1b24d",
    "cmos_none_gamma": "d356f345a96dce23",
    "cmos_knee": "ed32664379e664a3",
    "ingaas": "602753b6c8877cc9",
}


def test_existing_parameters_give_byte_identical_frames():
    rng = np.random.default_rng(5)
    L = rng.uniform(0, 1, (37, 29, 3)) * np.array([2.0, 1.5, 3.0])
    cmos = SENSOR_PRESETS["cmos_rgb_plenoptic"]
    cases = {
        "cmos": (cmos, L, RGB),
        "cmos_none_gamma": ({**cmos, "bayer": "none", "response": "gamma", "gamma": 0.6}, L, RGB),
        "cmos_knee": ({**cmos, "response": "knee", "knee_dn": 300.0, "knee_slope": 0.3}, L, RGB),
    }
    Ln = rng.uniform(0, 1, (21, 17, 1)) * 3.0
    cases["ingaas"] = (SENSOR_PRESETS["ingaas_xeva_like"], Ln, NIR)
    for name, (p, radiance, bands) in cases.items():
        dn = SensorModel(**p).expose(radiance, bands, rng=7)
        assert hashlib.sha256(dn.tobytes()).hexdigest()[:16] == _SNAPSHOT[name], name


def test_lightfield_preset_from_a_camera_table():
    s = sensor_from_table(
        {
            "preset": "raytrix_r8_lightfield",
            "channel_gains": [1.0, 1.0, 1.0],
            "response_table": [[0, 0], [4000, 4000]],
            "response": "table",
        },
        "camera",
    )
    assert s.channel_gains == (1.0, 1.0, 1.0) and s.response_table == ((0.0, 0.0), (4000.0, 4000.0))
    p = sensor_preset("raytrix_r8_lightfield")
    assert p.output_max == 255 and p.response == "power_clip" and len(p.channel_gains) == 3
    d = p.to_dict()
    assert d["channel_gains"] == list(p.channel_gains) and d["units"]["output_bit_depth"] == "bit"
