"""Voxel temperatures from band emissions against closed forms.

Oracle: the band emission e = ∫ κ_ref (λ/λ_ref)^−α B_λ(λ, T) S(λ) dλ computed by adaptive quadrature
(``scipy.integrate.quad`` over the piecewise-linear response, Planck's law written out here), an implementation
independent of the package's band quadrature; the inversions must give T back to 1e-6 relative.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.constants import Boltzmann, Planck, speed_of_light
from scipy.integrate import quad

from pyrosynth.recon.camera_data import NominalChannel
from pyrosynth.recon.tomography import (
    valid_voxels,
    voxel_temperature_planck,
    voxel_temperature_ratio,
)

C1L = 2 * Planck * speed_of_light**2  # [W m^2 sr^-1]
C2 = Planck * speed_of_light / Boltzmann  # [m K]


def _channel(name, centre_nm, width_nm, eff_nm):
    lam = np.arange(centre_nm - 3 * width_nm, centre_nm + 3 * width_nm + 1e-9, 2.0) * 1e-9
    S = np.exp(-0.5 * ((lam * 1e9 - centre_nm) / width_nm) ** 2)
    return NominalChannel(name=name, wavelength=lam, response=S, effective_wavelength=eff_nm * 1e-9)


R = _channel("R", 610.0, 25.0, 610.0)
G = _channel("G", 535.0, 30.0, 530.0)


def _emission(T, ch, kappa, alpha, lam_ref):
    def f(lam):
        S = np.interp(lam, ch.wavelength, ch.response)
        return kappa * (lam / lam_ref) ** (-alpha) * C1L / lam**5 / np.expm1(C2 / (lam * T)) * S

    pts = ch.wavelength
    return sum(quad(f, a, b, epsabs=0, epsrel=1e-12)[0] for a, b in zip(pts[:-1], pts[1:]))


TEMPS = np.array([1100.0, 1500.0, 1800.0, 2100.0])


@pytest.mark.parametrize("alpha", [0.0, 1.39])
def test_ratio_recovers_temperature(alpha):
    eR = np.array([_emission(T, R, 300.0, alpha, 600e-9) for T in TEMPS])
    eG = np.array([_emission(T, G, 300.0, alpha, 600e-9) for T in TEMPS])
    T = voxel_temperature_ratio(eR, eG, R, G, alpha, valid=np.ones(4, bool))
    np.testing.assert_allclose(T, TEMPS, rtol=1e-6)  # the ratio table's spline and λ^−α between table nodes


@pytest.mark.parametrize("alpha", [0.0, 1.39])
def test_planck_inversion_with_known_kappa_recovers_temperature(alpha):
    kappa = 250.0  # [m^-1] at the channel's effective wavelength
    e = np.array([_emission(T, R, kappa, alpha, R.effective_wavelength) for T in TEMPS])
    T = voxel_temperature_planck(e, R, kappa, alpha=alpha, valid=np.ones(4, bool))
    np.testing.assert_allclose(T, TEMPS, rtol=1e-6)  # spline of 1/T vs ln e on 4096 nodes: ~1e-9
    T2 = voxel_temperature_planck(e, R, 2 * kappa, alpha=alpha, valid=np.ones(4, bool))
    assert np.all(T2 < TEMPS)  # a κ twice the truth reads low (Wien: ΔT/T ≈ −λT ln2/c₂)
    np.testing.assert_allclose(1 / T2 - 1 / TEMPS, np.log(2) * 610e-9 / C2, rtol=0.05)


def test_weak_voxels_get_no_temperature():
    e = np.array([[1.0, 0.5, 0.049, 0.0], [-0.2, np.nan, 0.06, 0.9]]) * 1e6
    v = valid_voxels(e)
    np.testing.assert_array_equal(v, [[True, True, False, False], [False, False, True, True]])
    eG = e * _emission(1800.0, G, 1, 0, 6e-7) / _emission(1800.0, R, 1, 0, 6e-7)
    T = voxel_temperature_ratio(e, eG, R, G, 0.0)
    assert np.all(np.isnan(T[~v])) and np.allclose(T[v], 1800.0, rtol=1e-6)
    assert np.all(np.isnan(voxel_temperature_planck(e, R, 1.0)[~v]))
    assert not valid_voxels(np.zeros(3)).any()
    with pytest.raises(ValueError, match="fraction"):
        valid_voxels(e, 1.5)
