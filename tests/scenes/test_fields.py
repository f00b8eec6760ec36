"""Gridded fields: files, soot optics, the demo flame."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.scenes.fields import GridField, SootOptics, gaussian_flame, load_field


def test_soot_absorption_matches_rayleigh_formula():
    optics = SootOptics()
    fv = 1e-6
    # κ(650 nm) for 1 ppm soot with E(m) = 0.26: 6π·0.26·1e-6/650e-9 = 7.540 m⁻¹
    assert float(optics.absorption_coefficient(650e-9, fv)) == pytest.approx(6 * np.pi * 0.26 * fv / 650e-9, rel=1e-14)
    hb = SootOptics(alpha=1.39)
    assert float(hb.absorption_coefficient(650e-9, fv)) == pytest.approx(6 * np.pi * 0.26 * fv / 650e-9, rel=1e-14)
    ratio = hb.absorption_coefficient(500e-9, fv) / hb.absorption_coefficient(700e-9, fv)
    assert float(ratio) == pytest.approx((700 / 500) ** 1.39, rel=1e-12)


def test_field_file_round_trip(tmp_path):
    f = gaussian_flame(shape=(12, 8, 8))
    path = f.save(tmp_path / "flame.npz")
    g = load_field(path)
    np.testing.assert_allclose(g.temperature, f.temperature, rtol=1e-7)  # stored as float32
    np.testing.assert_allclose(g.absorption, f.absorption, rtol=1e-7)
    assert g.bounds_min == f.bounds_min and g.bounds_max == f.bounds_max
    assert g.soot == f.soot and g.absorption_model == "soot"
    assert not list(tmp_path.glob(".*tmp*"))


def test_gaussian_flame_is_axisymmetric_and_positive():
    f = gaussian_flame(shape=(20, 16, 16))
    T, fv = f.temperature, f.absorption
    assert T.min() > 0 and fv.min() >= 0 and fv.max() > 0
    np.testing.assert_allclose(T, T[:, ::-1, :], rtol=1e-12)  # mirror in y
    np.testing.assert_allclose(T, np.swapaxes(T, 1, 2), rtol=1e-12)  # x ↔ y swap


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(temperature=-np.ones((2, 2, 2))), "temperature must be >= 0 K"),
        (dict(absorption=-np.ones((2, 2, 2))), "soot volume fraction"),
        (dict(temperature=np.full((2, 2, 2), np.nan)), "finite"),
        (dict(bounds_max=(0.0, 1.0, 1.0)), "bounds_max must exceed"),
        (dict(bounds_max=(200.0, 200.0, 200.0)), "millimetres"),
    ],
)
def test_bad_fields(kw, match):
    base = dict(
        temperature=np.ones((2, 2, 2)) * 1000,
        absorption=np.zeros((2, 2, 2)),
        bounds_min=(0, 0, 0),
        bounds_max=(1, 1, 1),
    )
    base.update(kw)
    with pytest.raises(ValueError, match=match):
        GridField(**base)


def test_load_missing_field(tmp_path):
    with pytest.raises(FileNotFoundError, match="field file not found"):
        load_field(tmp_path / "nope.npz")


def _random_field(rng, shape=(6, 7, 5)):
    gen = np.random.default_rng(rng)
    fv = gen.uniform(0, 1e-5, shape) * (gen.uniform(size=shape) > 0.5)  # sharp, with exact zeros
    T = gen.uniform(300, 2000, shape)
    return GridField(temperature=T, absorption=fv, bounds_min=(-0.01, -0.02, 0.0), bounds_max=(0.015, 0.02, 0.03))


@pytest.mark.parametrize("method", ["average", "trilinear"])
def test_resampling_is_safe_and_an_identity_on_the_same_grid(method):
    from pyrosynth.scenes.fields import resample_field

    f = _random_field(1)
    same = resample_field(f, bounds_min=f.bounds_min, bounds_max=f.bounds_max, shape=f.shape, method=method)
    np.testing.assert_allclose(same.absorption, f.absorption, rtol=1e-12, atol=1e-22)  # float64 weights of 0 and 1
    np.testing.assert_allclose(same.temperature, f.temperature, rtol=1e-12)
    for shape in ((3, 3, 2), (13, 17, 11)):
        g = resample_field(
            f,
            bounds_min=(-0.02, -0.03, -0.01),
            bounds_max=(0.02, 0.03, 0.04),
            shape=shape,
            method=method,
            fill_temperature=295.0,
        )
        assert g.absorption.min() >= 0 and g.absorption.max() <= f.absorption.max() * (1 + 1e-12)
        assert 295.0 - 1e-9 <= g.temperature.min() and g.temperature.max() <= f.temperature.max() + 1e-9


def test_average_resampling_conserves_the_soot_volume():
    from pyrosynth.scenes.fields import resample_field

    f = _random_field(2)

    def total(field):
        return field.absorption.sum() * np.prod(field.voxel_size)

    for lo, hi, shape in [
        (f.bounds_min, f.bounds_max, (4, 3, 3)),
        ((-0.03, -0.05, -0.01), (0.03, 0.05, 0.05), (9, 8, 7)),
    ]:
        g = resample_field(f, bounds_min=lo, bounds_max=hi, shape=shape, method="average")
        assert total(g) == pytest.approx(total(f), rel=1e-12)  # the target box covers the source: exact
    # outside the source box: no soot, fill temperature
    g = resample_field(
        f, bounds_min=(0.1, 0.1, 0.1), bounds_max=(0.2, 0.2, 0.2), shape=(2, 2, 2), fill_temperature=290.0
    )
    assert np.all(g.absorption == 0) and np.all(g.temperature == 290.0)


def test_trilinear_resampling_reproduces_a_linear_field():
    from pyrosynth.scenes.fields import resample_field

    lo, hi, shape = (0.0, 0.0, 0.0), (0.02, 0.03, 0.04), (8, 6, 5)
    base = GridField(temperature=np.ones(shape) * 1000, absorption=np.zeros(shape), bounds_min=lo, bounds_max=hi)
    x, y, z = base.centres()
    lin = lambda X, Y, Z: 1e-6 * (1 + 30 * X + 20 * Y + 10 * Z)
    Z, Y, X = np.meshgrid(z, y, x, indexing="ij")
    f = GridField(temperature=base.temperature, absorption=lin(X, Y, Z), bounds_min=lo, bounds_max=hi)
    # target centres strictly inside the source's centre lattice (no clamping there)
    tlo = (x[0], y[0], z[0])
    thi = (x[-1], y[-1], z[-1])
    g = resample_field(f, bounds_min=tlo, bounds_max=thi, shape=(7, 5, 4), method="trilinear")
    gx, gy, gz = g.centres()
    GZ, GY, GX = np.meshgrid(gz, gy, gx, indexing="ij")
    np.testing.assert_allclose(g.absorption, lin(GX, GY, GZ), rtol=1e-12)


def test_resampling_rejects_bad_arguments():
    from pyrosynth.scenes.fields import resample_field

    f = _random_field(3)
    with pytest.raises(ValueError, match="method"):
        resample_field(f, bounds_min=f.bounds_min, bounds_max=f.bounds_max, shape=f.shape, method="cubic")
    with pytest.raises(ValueError, match="shape"):
        resample_field(f, bounds_min=f.bounds_min, bounds_max=f.bounds_max, shape=(0, 2, 2))
    with pytest.raises(ValueError, match="bounds_max"):
        resample_field(f, bounds_min=(0, 0, 0), bounds_max=(0, 1, 1), shape=(2, 2, 2))


def test_field_description_round_trips(tmp_path):
    f = GridField(
        temperature=np.ones((2, 2, 2)) * 900,
        absorption=np.zeros((2, 2, 2)),
        bounds_min=(0, 0, 0),
        bounds_max=(1, 1, 1),
        description={"type": "candle", "model": {"flame_height": 0.045}},
    )
    g = load_field(f.save(tmp_path / "f.npz", extra_arrays={"kappa_x_per_m": np.ones((2, 2, 2))}))
    assert g.description == f.description
    with pytest.raises(ValueError, match="clash"):
        f.save(tmp_path / "g.npz", extra_arrays={"temperature": np.ones(1)})
