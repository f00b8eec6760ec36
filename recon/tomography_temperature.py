"""Voxel temperatures from solved band emissions (the tomography's last step).

A voxel of soot with absorption coefficient κ_λ [m⁻¹] at temperature T emits, per unit volume and solid angle,
in a band of relative response S(λ) (absorption neglected, as eq. 23):

    e = ∫ κ_λ B_λ(λ, T) S(λ) dλ                                       [W m⁻³ sr⁻¹]

* **Two-colour ratio** (the light-field paper's method, per voxel instead of per pixel): with the soot model
  κ_λ ∝ λ^−α (α: the lab's assumption, Hottel & Broughton's 1.39 unless told), e_R/e_G does not depend on the
  soot load; :class:`pyrosynth.recon.ratio.BandRatioInverter` inverts it exactly on the lab's nominal band
  responses (ε ∝ λ^−α there is the same λ^−α).
* **Planck inversion of one band** (calibration paper eq. 24): T from e alone **needs κ_λ itself**, not only its
  spectral shape: the solved emission is κ-weighted Planck radiance, so e/κ is inverted.  The assumption is
  that κ_λ is known in every voxel — here one value κ_ref at the band's reference wavelength with the lab's
  λ^−α shape, uniform over the flame (the lab's soot model).  The paper's eq. 24 makes the same assumption
  (I_bλ = κ_λ × Planck with κ_λ given); a wrong κ moves T by ΔT/T ≈ −(λT/c₂)·Δκ/κ (Wien), ~6 % per factor e at
  1800 K and 650 nm, which is why the ratio method is the default.

Voxels holding less than a stated fraction of the peak emission (:data:`DEFAULT_EMISSION_FRACTION`, 5 %) get NaN:
there the solved emission is mostly noise and solver artefacts, and a ratio of two noises is not a temperature.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from pyrosynth.recon._checks import finite_array, positive_scalar
from pyrosynth.recon.camera_data import NominalChannel
from pyrosynth.recon.ratio import band_ratio_inverter
from pyrosynth.sim.physics.radiometry import band_radiance

__all__ = ["DEFAULT_EMISSION_FRACTION", "valid_voxels", "voxel_temperature_ratio", "voxel_temperature_planck"]

#: Voxels below this fraction of the peak emission get no temperature [-] (the issue's scoring threshold).
DEFAULT_EMISSION_FRACTION = 0.05

#: Temperatures the inversions cover [K]; values outside give NaN.
TEMPERATURE_RANGE_K = (400.0, 6000.0)


def valid_voxels(emission: ArrayLike, fraction: float = DEFAULT_EMISSION_FRACTION) -> NDArray[np.bool_]:
    """Voxels whose emission is finite and >= ``fraction`` of the peak (finite) emission [-] (same shape)."""
    e = np.asarray(emission, float)
    f = float(fraction)
    if not 0.0 <= f < 1.0:
        raise ValueError(f"emission fraction must be in [0, 1); got {fraction!r}")
    ok = np.isfinite(e)
    if not np.any(ok):
        return np.zeros(e.shape, bool)
    peak = float(np.max(e[ok]))
    if not peak > 0:
        return np.zeros(e.shape, bool)
    return ok & (np.where(ok, e, -np.inf) >= f * peak) & (np.where(ok, e, 0.0) > 0)


def _valid(emission: NDArray, valid: ArrayLike | None, fraction: float) -> NDArray[np.bool_]:
    if valid is None:
        return valid_voxels(emission, fraction)
    v = np.asarray(valid, bool)
    if v.shape != emission.shape:
        raise ValueError(f"valid must have the emission's shape {emission.shape}; got {v.shape}")
    return v & np.isfinite(emission) & (emission > 0)


def voxel_temperature_ratio(
    emission_a: ArrayLike,
    emission_b: ArrayLike,
    channel_a: NominalChannel,
    channel_b: NominalChannel,
    alpha: float,
    *,
    valid: ArrayLike | None = None,
    fraction: float = DEFAULT_EMISSION_FRACTION,
) -> NDArray[np.float64]:
    """Two-colour temperature [K] per voxel from the band emissions of two channels (e.g. R and G).

    Parameters
    ----------
    emission_a, emission_b : array_like  Solved band emissions [W m⁻³ sr⁻¹], same shape (e.g. (nz, ny, nx)).
    channel_a, channel_b : NominalChannel  The lab's nominal responses of the two bands (never the true SRFs).
    alpha : float         Soot dispersion exponent the lab assumes, κ_λ ∝ λ^−α [-].
    valid : bool array or None  Voxels to invert; default: both emissions >= ``fraction`` of their peaks.
    fraction : float      Emission fraction of :func:`valid_voxels` [-].

    Returns
    -------
    ndarray  T [K], NaN outside ``valid`` and where the ratio is outside the table (400–6000 K).
    """
    ea, eb = np.asarray(emission_a, float), np.asarray(emission_b, float)
    if ea.shape != eb.shape:
        raise ValueError(f"emission_a {ea.shape} and emission_b {eb.shape} must have the same shape")
    ok = _valid(ea, valid, fraction) & _valid(eb, None if valid is None else valid, fraction)
    inv = band_ratio_inverter(channel_a, channel_b, float(finite_array(alpha, "alpha", "-")))
    T = np.full(ea.shape, np.nan)
    T[ok] = inv(ea[ok] / eb[ok])
    return T


def voxel_temperature_planck(
    emission: ArrayLike,
    channel: NominalChannel,
    kappa: float,
    *,
    alpha: float = 0.0,
    reference_wavelength: float | None = None,
    valid: ArrayLike | None = None,
    fraction: float = DEFAULT_EMISSION_FRACTION,
) -> NDArray[np.float64]:
    """Temperature [K] per voxel from one band's emission and a known soot κ (calibration paper eq. 24).

    Solves ∫ κ_ref (λ/λ_ref)^−α B_λ(λ, T) S(λ) dλ = e per voxel (module docstring: κ must be known).

    Parameters
    ----------
    emission : array_like  Solved band emission e [W m⁻³ sr⁻¹].
    channel : NominalChannel  The lab's nominal response of the band.
    kappa : float          κ_ref [m⁻¹] at ``reference_wavelength`` (the lab's soot model), uniform.
    alpha : float          Spectral shape κ ∝ λ^−α [-] (0: grey over the band).
    reference_wavelength : float or None  λ_ref [m]; default the channel's effective wavelength.
    valid, fraction        As :func:`voxel_temperature_ratio`.

    Returns
    -------
    ndarray  T [K], NaN outside ``valid`` and outside 400–6000 K.
    """
    e = np.asarray(emission, float)
    k = positive_scalar(kappa, "kappa", "m^-1")
    a = float(finite_array(alpha, "alpha", "-"))
    lam_ref = channel.effective_wavelength if reference_wavelength is None else float(reference_wavelength)
    shape = (channel.wavelength / lam_ref) ** (-a)
    peak = float(shape.max())  # band_radiance takes an emissivity in [0, 1]: κ/κ_ref scaled by its peak
    shape = shape / peak
    # e(T)/κ_ref tabulated uniform in 1/T, inverted by a cubic spline of 1/T against ln e (monotone: Planck)
    lo, hi = TEMPERATURE_RANGE_K
    inv_t = np.linspace(1.0 / hi, 1.0 / lo, 4096)
    ln_e = np.log(band_radiance(1.0 / inv_t, channel.wavelength, channel.response, shape))
    spline = CubicSpline(ln_e[::-1], inv_t[::-1])
    ok = _valid(e, valid, fraction)
    x = np.log(np.where(ok, e, 1.0) / (k * peak))
    ok &= (x >= ln_e[-1]) & (x <= ln_e[0])
    T = np.full(e.shape, np.nan)
    T[ok] = 1.0 / spline(x[ok])
    return T
