"""Spectral responses: shipped data, filters, Gauss–Christoffel quadrature."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.sim.physics import radiometry as rad
from pyrosynth.sim.physics.spectral import (
    SpectralQuadrature,
    SpectralResponse,
    band_set_names,
    gauss_christoffel,
    load_band_set,
)


def test_shipped_band_sets():
    assert {"rgb_raytrix", "ingaas"} <= set(band_set_names())
    rgb = load_band_set("rgb_raytrix")
    assert rgb.names == ("R", "G", "B")
    # the light-field paper's channel "response wavelengths" (section 3); table step is 1 nm
    for ch, peak_nm in zip(rgb.channels, (610, 530, 460)):
        assert ch.peak_wavelength * 1e9 == pytest.approx(peak_nm, abs=0.5)
        assert 0 < ch.quantum_efficiency_peak <= 1
    nir = load_band_set("ingaas")
    ch = nir["NIR"]
    qe = ch.quantum_efficiency(ch.wavelength)
    half = ch.wavelength[qe >= 0.5 * qe.max()]
    # the stereo-NIR paper's 900–1700 nm band: the model's QE half-maximum edges are 920 and 1660 nm
    assert abs(half.min() - 900e-9) <= 25e-9 and abs(half.max() - 1700e-9) <= 45e-9
    assert "Analytic model" in nir["NIR"].provenance


def test_rgb_model_resembles_colour_science_camera():
    """Cross-check against an independent measured camera: colour-science's Nikon 5100 (NPL)."""
    import colour

    m = colour.MSDS_CAMERA_SENSITIVITIES["Nikon 5100 (NPL)"]
    lam = m.wavelengths * 1e-9
    rgb = load_band_set("rgb_raytrix")
    for i, ch in enumerate(rgb.channels):
        ref = m.values[:, i] / m.values[:, i].max()
        ours = ch(lam)
        # peaks within 20 nm (Nikon: 595/530/460 nm) and strongly correlated shapes
        assert abs(lam[np.argmax(ref)] - ch.peak_wavelength) <= 20e-9
        assert np.corrcoef(ref, ours)[0, 1] > 0.85


def test_quantum_efficiency_peaks_at_stated_value():
    ch = load_band_set("ingaas")["NIR"]
    lam = np.linspace(900e-9, 1700e-9, 4001)
    assert ch.quantum_efficiency(lam).max() == pytest.approx(ch.quantum_efficiency_peak, rel=1e-4)  # 0.2 nm grid


def test_filter_multiplies_response():
    ch = load_band_set("ingaas")["NIR"]
    lam = np.linspace(800e-9, 1800e-9, 1001)
    filt = SpectralResponse(name="bp1550", wavelength=lam, response=np.exp(-0.5 * ((lam - 1550e-9) / 20e-9) ** 2))
    f = ch.with_filter(filt)
    x = np.linspace(1400e-9, 1700e-9, 301)
    np.testing.assert_allclose(f(x), ch(x) * filt(x), atol=2e-4)  # piecewise-linear product on a ≤1 nm grid
    with pytest.raises(ValueError, match="does not overlap"):
        ch.with_filter(SpectralResponse(name="blue", wavelength=[400e-9, 500e-9], response=[1, 1]))


def test_gauss_christoffel_is_exact_for_polynomials():
    ch = load_band_set("rgb_raytrix")["G"]
    x, w = gauss_christoffel(ch, 6)
    for deg in range(0, 12):  # exact up to degree 2n − 1 = 11
        poly = lambda lam: ((lam - 530e-9) / 100e-9) ** deg
        xs, ws = rad.band_nodes(ch.wavelength, ch.response)
        exact = float(np.sum(ws * poly(xs)))
        assert float(np.sum(w * poly(x))) == pytest.approx(exact, rel=1e-9, abs=1e-9 * np.sum(ws))
    assert np.all(w > 0)


@pytest.mark.parametrize("band_set, n, bound", [("rgb_raytrix", 8, 1e-6), ("ingaas", 8, 1e-8)])
def test_quadrature_error_for_blackbodies(band_set, n, bound):
    q = SpectralQuadrature(bands=load_band_set(band_set), nodes_per_band=n)
    assert q.n_nodes == n * len(q.bands)
    assert q.max_error(500.0, 5000.0) < bound


def test_bad_band_set_name():
    with pytest.raises(FileNotFoundError, match="unknown band set 'rgbx'"):
        load_band_set("rgbx")
