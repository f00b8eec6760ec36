"""Procedural flames: symmetry, positivity, envelopes, the papers' numbers, flicker determinism.

Oracles: exact grid symmetry (bit-identical mirrored voxels); the analytic flame-sheet and
envelope radii of the plume model (checked against root-finding on the field itself);
Roper's correlation by hand; the Rayleigh soot law κ = 6πE(m)f_v/λ; the issue's ranges.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from pyrosynth.scenes.fields import SootOptics
from pyrosynth.scenes.flames import (
    LaminarFlameModel,
    candle_flame,
    candle_flame_model,
    ethylene_coflow_flame,
    ethylene_flame_model,
    roper_flame_height,
    sample_flame,
)
from pyrosynth.scenes.flicker import cetegen_ahmed_flicker_frequency, flickering_flame

SMALL = dict(shape=(48, 24, 24), oversample=2)


@pytest.fixture(scope="module")
def candle():
    return candle_flame(**SMALL)


@pytest.fixture(scope="module")
def ethylene():
    return ethylene_coflow_flame(shape=(80, 32, 32), oversample=2)


@pytest.mark.parametrize("which", ["candle", "ethylene"])
def test_axisymmetric_flames_are_exactly_symmetric_on_the_grid(which, candle, ethylene):
    f = candle if which == "candle" else ethylene
    for a in (f.temperature, f.absorption):
        # mirrored offsets are exact negatives and block sums are order-independent: bit-identical
        assert np.array_equal(a, a[:, ::-1, :]) and np.array_equal(a, a[:, :, ::-1])
        assert np.array_equal(a, np.swapaxes(a, 1, 2))
    # the axis is the centre of the box
    assert f.bounds_min[0] == pytest.approx(-f.bounds_max[0], abs=1e-15)


@pytest.mark.parametrize("which", ["candle", "ethylene"])
def test_fields_positive_inside_and_exactly_ambient_or_zero_outside_the_envelope(which, candle, ethylene):
    f = candle if which == "candle" else ethylene
    model = candle_flame_model() if which == "candle" else ethylene_flame_model()
    T, fv = f.temperature, f.absorption
    assert T.min() == model.ambient_temperature > 0 and fv.min() == 0.0 and fv.max() > 0
    x, y, z = f.centres()
    dx, dy, dz = f.voxel_size
    half_diag = 0.5 * math.hypot(dx, dy)
    r = np.hypot(x[None, :], y[:, None])
    # largest envelope / flame-sheet radius over each voxel's height range (fine z sampling)
    zz = z[:, None] + dz * np.linspace(-0.5, 0.5, 21)[None, :]
    r_env = model.envelope_radius(zz).max(axis=1)
    r_sheet = model.flame_sheet_radius(zz).max(axis=1)
    outside_env = r[None, :, :] - half_diag > r_env[:, None, None]
    outside_sheet = r[None, :, :] - half_diag > r_sheet[:, None, None]
    assert outside_env.any() and outside_sheet.any()
    assert np.all(T[outside_env] == model.ambient_temperature)  # exactly ambient beyond the hot envelope
    assert np.all(fv[outside_sheet] == 0.0)  # soot only on the fuel side of the flame sheet
    assert np.all(T[~outside_env] >= model.ambient_temperature)


def test_flame_sheet_radius_is_where_the_mixture_fraction_is_stoichiometric():
    for model in (candle_flame_model(), ethylene_flame_model()):
        zst = model.stoichiometric_mixture_fraction
        assert float(model.flame_sheet_radius(0.0)) == pytest.approx(model.base_radius, rel=1e-9)
        zs = np.linspace(0.02, 0.98, 9) * model.flame_height
        rf = model.flame_sheet_radius(zs)
        for zi, ri in zip(zs, rf):
            root = brentq(lambda rr: float(model.mixture_fraction(rr, zi)) - zst, 1e-7, 0.05, xtol=1e-12)
            assert root == pytest.approx(ri, rel=1e-6)
        zfine = np.linspace(0, model.flame_height, 20001)
        assert model.flame_sheet_radius(zfine).max() == pytest.approx(model.max_radius, rel=1e-6)
        # the flame sheet closes on the axis at the flame height (Z = Z_st there)
        assert float(model.mixture_fraction(0.0, model.flame_height)) == pytest.approx(zst, rel=1e-9)


def test_candle_matches_the_issue_and_the_light_field_paper(candle):
    model = candle_flame_model()
    T, fv = candle.temperature, candle.absorption
    x, y, z = candle.centres()
    # 40-50 mm tall (luminous), ~10 mm wide, 800-1700 K, hot sheath around a cooler dark core
    lum = np.nonzero(fv.max(axis=(1, 2)) > 1e-3 * fv.max())[0]
    assert 0.040 <= z[lum.max()] + candle.voxel_size[2] / 2 <= 0.050
    assert 2 * model.max_radius == pytest.approx(0.010)
    assert 1600 <= T.max() <= 1750
    hot = T > 700
    assert T[hot].min() <= 800 + 1  # the fuel core near the wick is at ~800 K
    # the paper's thermocouple readings (789-1098 K) occur inside the flame (plausibility, not a fit)
    assert T[hot].min() <= 789 and np.any((T > 1090) & (T < 1100))
    k = int(np.argmin(np.abs(z - 0.25 * model.flame_height)))
    row = T[k, T.shape[1] // 2]
    axis = row[row.size // 2]
    assert row.max() > axis + 300  # sheath hotter than the core at a quarter height


def test_ethylene_flame_is_santoro_like(ethylene):
    T, fv = ethylene.temperature, ethylene.absorption
    x, y, z = ethylene.centres()
    lum = np.nonzero(fv.max(axis=(1, 2)) > 1e-3 * fv.max())[0]
    assert 0.060 <= z[lum.max()] <= 0.090  # visible height 60-90 mm
    assert 1e-6 <= fv.max() <= 10e-6  # peak soot of order 1-10 ppm
    assert 1900 <= T.max() <= 2000  # peak temperature
    k = int(np.argmax(fv.max(axis=(1, 2))))
    row = fv[k, fv.shape[1] // 2]
    assert row[row.size // 2] < 0.5 * row.max()  # the peak sits in an annulus, not on the axis
    r_peak = abs(x[int(np.argmax(row))])
    assert 0.002 < r_peak < 0.0065
    # the fuel leaves the port cold on the axis
    assert T[0, T.shape[1] // 2, T.shape[2] // 2] < 500


def test_roper_height_for_santoro_flow():
    # L_f = 1330 s/m² · Q_F / ln(1 + 1/S), Q_F = 3.85 cm³/s, S = 3 · 4.76 for ethylene: 75.7 mm
    assert roper_flame_height(3.85e-6, 14.28) == pytest.approx(1330 * 3.85e-6 / math.log(1 + 1 / 14.28), rel=1e-14)
    assert ethylene_flame_model().flame_height == pytest.approx(0.0757, abs=2e-4)
    with pytest.raises(ValueError, match="cm"):
        roper_flame_height(3.85, 14.28)
    assert cetegen_ahmed_flicker_frequency(0.0111) == pytest.approx(1.5 / math.sqrt(0.0111))


def test_soot_absorption_of_a_flame_grid_is_rayleigh(ethylene):
    kappa = ethylene.absorption_coefficient(650e-9)
    # κ(650 nm) = 6π E(m) f_v / λ, E(m) = 0.26: 7.54 m⁻¹ per ppm
    np.testing.assert_allclose(kappa, 6 * np.pi * 0.26 * ethylene.absorption / 650e-9, rtol=1e-14)
    hb = sample_flame(ethylene_flame_model(), shape=(16, 8, 8), oversample=1, soot=SootOptics(alpha=1.39))
    np.testing.assert_allclose(hb.absorption_coefficient(650e-9), 6 * np.pi * 0.26 * hb.absorption / 650e-9, rtol=1e-14)
    k5 = hb.absorption_coefficient(500e-9)
    nz = hb.absorption > 0
    np.testing.assert_allclose(k5[nz] / hb.absorption_coefficient(650e-9)[nz], (650 / 500) ** 1.39, rtol=1e-12)


def test_flicker_without_perturbation_is_the_laminar_flame():
    model = ethylene_flame_model()
    lam = sample_flame(model, shape=(24, 12, 12), oversample=1)
    (fl,) = flickering_flame(
        model, amplitude=0.0, turbulence=0.0, n_frames=3, frames=[2], shape=(24, 12, 12), oversample=1, rng=5
    )
    assert fl.bounds_min == lam.bounds_min and fl.bounds_max == lam.bounds_max
    assert np.array_equal(fl.temperature, lam.temperature) and np.array_equal(fl.absorption, lam.absorption)


def test_flicker_is_seeded_and_frames_are_independent_of_the_selection():
    kw = dict(n_frames=4, shape=(24, 12, 12), oversample=1, correlation_length=3e-3)
    a = flickering_flame(rng=7, **kw)
    b = flickering_flame(rng=7, **kw)
    c = flickering_flame(rng=8, **kw)
    (a2,) = flickering_flame(rng=7, frames=[2], **kw)
    assert len(a) == 4
    for fa, fb in zip(a, b):
        assert np.array_equal(fa.absorption, fb.absorption) and np.array_equal(fa.temperature, fb.temperature)
    assert np.array_equal(a[2].absorption, a2.absorption)
    assert not np.array_equal(a[0].absorption, c[0].absorption)
    assert not np.array_equal(a[0].absorption, a[1].absorption)  # frames move
    lam = ethylene_flame_model()
    for f in a:
        assert f.absorption.min() >= 0 and f.absorption.max() > 0
        assert f.temperature.min() >= lam.ambient_temperature
        for face in (f.absorption[:, 0, :], f.absorption[:, -1, :], f.absorption[:, :, 0], f.absorption[:, :, -1]):
            assert np.all(face == 0)  # the widened box holds the whole perturbed flame
    assert a[0].description["axisymmetric"] is False and a[0].description["frame"] == 0


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(flame_height=-0.01), "flame_height"),
        (dict(flame_height=45.0), "flame_height"),
        (dict(max_radius=0.002), "max_radius"),
        (dict(peak_soot_volume_fraction=-1e-6), "peak_soot_volume_fraction"),
        (dict(sheet_temperature=float("nan")), "sheet_temperature"),
        (dict(soot_growth_height=0.01), "soot_growth_height"),
    ],
)
def test_bad_flame_parameters(kw, match):
    params = dict(flame_height=0.045, base_radius=0.003, max_radius=0.005)
    params.update(kw)
    with pytest.raises(ValueError, match=match):
        LaminarFlameModel(**params)


def test_bad_sampling_arguments():
    with pytest.raises(ValueError, match="shape"):
        candle_flame(shape=(10, 10))
    with pytest.raises(ValueError, match="oversample"):
        candle_flame(shape=(8, 8, 8), oversample=7)
    with pytest.raises(ValueError, match="frames"):
        flickering_flame(n_frames=2, frames=[5], shape=(8, 8, 8), oversample=1)
