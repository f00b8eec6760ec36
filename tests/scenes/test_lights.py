"""Light records: spectra, lamps, the projector and its random-cloud pattern."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.scenes.lights import (
    BlackbodySpectrum,
    DirectionalLight,
    GaussianLineSpectrum,
    PointLamp,
    Projector,
    random_cloud_pattern,
    spectrum_from_dict,
)


def test_spectra_from_dicts_round_trip():
    for spec in (
        {"type": "blackbody", "temperature": 3000.0, "emissivity": 1.0},
        {"type": "blackbody", "temperature": 2800.0, "wavelength_nm": [400.0, 1800.0], "emissivity": [0.45, 0.3]},
        {"type": "gaussian", "peak_nm": 940.0, "fwhm_nm": 50.0},
    ):
        s = spectrum_from_dict(spec)
        assert spectrum_from_dict(s.to_dict()).to_dict() == s.to_dict()
    g = spectrum_from_dict({"type": "gaussian", "peak_nm": 940.0, "fwhm_nm": 50.0})
    assert g.narrowband and g.sigma == pytest.approx(50e-9 / (2 * np.sqrt(2 * np.log(2))))


@pytest.mark.parametrize(
    "spec, match",
    [
        ({"type": "laser"}, "type must be one of"),
        ({"type": "blackbody"}, "missing key 'temperature'"),
        (
            {"type": "blackbody", "temperature": -3.0},
            r"temperature must be within \(0, 10000\] K; got -3.0 — degrees Celsius",
        ),
        ({"type": "blackbody", "temperature": 3000.0, "emissivity": 1.5}, "within"),
        ({"type": "gaussian", "peak_nm": 940.0}, "missing key"),
        ({"type": "gaussian", "peak_nm": 9.4e-7, "fwhm_nm": 50.0}, "metres"),
        ({"type": "gaussian", "peak_nm": 940.0, "fwhm_nm": 50.0, "power": 3}, "unknown key"),
    ],
)
def test_bad_spectra(spec, match):
    with pytest.raises(ValueError, match=match):
        spectrum_from_dict(spec, "light 'l'.spectrum")


def test_random_cloud_is_seeded_binary_and_fills_as_asked():
    a = random_cloud_pattern((128, 96), feature_size_px=3.0, fill=0.4, rng=5)
    b = random_cloud_pattern((128, 96), feature_size_px=3.0, fill=0.4, rng=5)
    c = random_cloud_pattern((128, 96), feature_size_px=3.0, fill=0.4, rng=6)
    assert a.shape == (96, 128) and set(np.unique(a)) <= {0.0, 1.0}
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert a.mean() == pytest.approx(0.4, abs=1 / a.size + 1e-12)  # quantile threshold: exact up to one pixel
    # speckles are larger than a pixel: neighbours agree far more often than for white noise (0.5)
    assert np.mean(a[:, 1:] == a[:, :-1]) > 0.7


def test_lights_validate():
    bb = BlackbodySpectrum(temperature=3000.0)
    PointLamp(name="l", position=(0, 0, 1), radiant_flux=50.0, spectrum=bb)
    d = DirectionalLight(name="d", direction=(0, 0, -2), irradiance=10.0, spectrum=bb)
    assert d.direction == (0.0, 0.0, -1.0)
    with pytest.raises(ValueError, match="radiant_flux"):
        PointLamp(name="l", position=(0, 0, 1), radiant_flux=-1.0, spectrum=bb)
    with pytest.raises(ValueError, match="pattern"):
        Projector(
            name="p",
            position=(0, 0, 0),
            look_at=(0, 1, 0),
            fov_deg=30.0,
            radiant_intensity=1.0,
            pattern=np.full((4, 4), 2.0),
            spectrum=GaussianLineSpectrum(peak_wavelength=940e-9, fwhm=50e-9),
        )
    with pytest.raises(ValueError, match="parallel"):
        Projector(
            name="p",
            position=(0, 0, 0),
            look_at=(0, 0, 1),
            fov_deg=30.0,
            radiant_intensity=1.0,
            pattern=np.ones((4, 4)),
            spectrum=bb,
        )
