"""True surface temperature from a radiance temperature and a known ε(λ, θ) (stereo-NIR paper §2).

Effective-wavelength (Wien) form, eq. 3
    L_b(λ, T_R) = ε(λ) L_b(λ, T)  (eq. 1) with Wien's law (eq. 2) gives

        1/T = 1/T_R + (λ/c₂) · ln ε(λ, θ).                                         (3)

    The paper's eq. 8 prints "1/T = 1/T_R(θ) + λ/c₂ + ln(ε(λ, θ))" — a typo: the last
    "+" must be "×", as in eq. 3; eq. 8 is eq. 3 with the angle made explicit.  For a
    band camera λ is an effective wavelength, so eq. 3 is approximate: it is exact only
    for a monochromatic channel in Wien's limit.

Band form (exact for the nominal band)
    The channel measures L_meas = ∫ ε(λ, θ) B_λ(λ, T) S(λ) dλ = ε_b(θ, T) · L_b(T), with
    the band emissivity ε_b(θ, T) = ∫ ε B S dλ / ∫ B S dλ.  Starting from ε_b(θ, T_R), the
    fixed point T ← L_b⁻¹(L_meas / ε_b(θ, T)) (inverted with
    :class:`pyrosynth.sim.physics.radiometry.BandInverter`) converges in a few steps because ε_b depends
    only weakly on T.  ε_b is computed for each distinct angle (≤ 64 of them — a
    rotation-stage angle is one) on 33 temperatures uniform in 1/T and interpolated
    linearly in 1/T; a dense angle map (stereo) uses a 0.05° angle grid instead, linear
    in θ.

θ is the observation angle from the surface normal [rad]: the rotation-stage angle the
lab set, or a per-pixel map (from stereo, later).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.recon._checks import describe, frozen_array, temperature_array, wavelength_scalar
from pyrosynth.recon.camera_data import INVERSION_RANGE_K, NominalChannel
from pyrosynth.sim.physics.constants import C2
from pyrosynth.sim.physics.fresnel import fresnel_emissivity
from pyrosynth.sim.physics.radiometry import planck_radiance, validate_wavelength

__all__ = ["EmissivityTable", "true_temperature_Wien", "true_temperature_band", "observation_angle"]

#: Number of temperatures on which the band emissivity is tabulated [-].
_N_T = 33
#: Most distinct angles computed exactly; more use the fine grid below [-].
_MAX_EXACT_ANGLES = 64
#: Angle grid step for dense angle maps [rad] (0.05°).
_ANGLE_STEP = np.deg2rad(0.05)


def observation_angle(angle: ArrayLike) -> NDArray[np.float64]:
    """Check observation angles θ [rad] are within [0, π/2] and return them as an array.

    NaN is allowed and means "angle unknown" (e.g. no stereo match): such pixels get NaN.
    """
    try:
        th = np.array(angle, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"observation angle must be numbers [rad]; got {type(angle).__name__}") from None
    known = th[~np.isnan(th)]
    if known.size and (not np.all(np.isfinite(known)) or known.min() < 0 or known.max() > np.pi / 2 + 1e-12):
        hint = " — degrees passed where radians are expected?" if np.nanmax(known) > np.pi / 2 else ""
        raise ValueError(f"observation angle must be within [0, π/2] rad (or NaN); got {describe(th)}{hint}")
    return np.clip(th, 0.0, np.pi / 2)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class EmissivityTable:
    """A known directional spectral emissivity ε(λ, θ) on a grid (bilinear, clamped at the ends).

    Parameters
    ----------
    wavelength : ndarray (n_λ,)       Wavelengths [m], strictly increasing.
    angle : ndarray (n_θ,)            Observation angles from the normal [rad], increasing, in [0, π/2].
    emissivity : ndarray (n_λ, n_θ)   ε [-] in [0, 1].
    provenance : str                  Where the numbers come from.
    """

    wavelength: NDArray[np.float64]
    angle: NDArray[np.float64]
    emissivity: NDArray[np.float64]
    provenance: str = ""

    def __post_init__(self) -> None:
        lam = frozen_array(validate_wavelength(self.wavelength, "emissivity table wavelength"), "wavelength", "m", 1)
        th = frozen_array(observation_angle(self.angle), "angle", "rad", 1)
        eps = frozen_array(self.emissivity, "emissivity", "-", 2)
        if eps.shape != (lam.size, th.size):
            raise ValueError(
                f"emissivity must have shape (n_wavelength, n_angle) = {(lam.size, th.size)}; got {eps.shape}"
            )
        for v, what in ((lam, "wavelength"), (th, "angle")):
            if v.size > 1 and not np.all(np.diff(v) > 0):
                raise ValueError(f"emissivity table {what} must be strictly increasing")
        if eps.min() < 0 or eps.max() > 1:
            raise ValueError(f"emissivity must be within [0, 1]; got {describe(eps)}")
        object.__setattr__(self, "wavelength", lam)
        object.__setattr__(self, "angle", th)
        object.__setattr__(self, "emissivity", eps)

    @classmethod
    def from_fresnel(
        cls, *, wavelength: ArrayLike, n: ArrayLike, k: ArrayLike, angle: ArrayLike | None = None, provenance: str = ""
    ) -> EmissivityTable:
        """ε = 1 − R_Fresnel(θ) of a smooth surface with index N = n + ik at each wavelength (Kirchhoff).

        Parameters
        ----------
        wavelength : array_like (n_λ,)  [m].
        n, k : array_like (n_λ,)         Optical constants at those wavelengths [-].
        angle : array_like, optional     Angles [rad]; default 0–90° every 0.5°.
        """
        lam = validate_wavelength(wavelength, "wavelength")
        th = np.deg2rad(np.arange(0.0, 90.01, 0.5)) if angle is None else observation_angle(angle)
        n = np.broadcast_to(np.asarray(n, float), lam.shape)[:, None]
        k = np.broadcast_to(np.asarray(k, float), lam.shape)[:, None]
        eps = np.clip(fresnel_emissivity(np.cos(th)[None, :], n, k), 0.0, 1.0)  # 1 − R is −2e-16 at 90°
        return cls(wavelength=lam, angle=th, emissivity=eps, provenance=provenance or "Fresnel, smooth surface")

    def __call__(self, wavelength: ArrayLike, angle: ArrayLike) -> NDArray[np.float64]:
        """ε at ``wavelength`` [m] and ``angle`` [rad] (broadcast; bilinear, clamped) [-]."""
        lam = validate_wavelength(wavelength)
        th = observation_angle(angle)
        lam, th = np.broadcast_arrays(lam, th)
        i, f = _cell(self.wavelength, lam)
        j, g = _cell(self.angle, th)
        E = self.emissivity
        if E.shape[0] == 1:
            E = np.concatenate([E, E], axis=0)
        if E.shape[1] == 1:
            E = np.concatenate([E, E], axis=1)
        return (1 - f) * ((1 - g) * E[i, j] + g * E[i, j + 1]) + f * ((1 - g) * E[i + 1, j] + g * E[i + 1, j + 1])

    def band_emissivity(self, channel: NominalChannel, angle: ArrayLike, temperature: ArrayLike) -> NDArray[np.float64]:
        """ε_b(θ, T) = ∫ ε(λ, θ) B_λ S dλ / ∫ B_λ S dλ over the channel's nominal response [-].

        Both integrals use the trapezoidal rule on the response table (one rule for both, so
        their ratio is accurate to ~1e-6 on the ≤ 5 nm tables shipped).  ``angle`` [rad] is
        1-D (n_a,), ``temperature`` [K] 1-D (n_T,); returns shape (n_a, n_T).
        """
        th = observation_angle(angle).reshape(-1)
        T = temperature_array(temperature).reshape(-1)
        keep = channel.response > 0
        keep[:-1] |= keep[1:]
        keep[1:] |= keep[:-1]  # the samples bounding the support carry trapezoid weight too
        lam = channel.wavelength[keep]
        w = _trapezoid_weights(lam) * channel.response[keep]
        B = planck_radiance(lam[:, None], T[None, :]) * w[:, None]  # (n_λ, n_T)
        eps = self(lam[:, None], th[None, :])  # (n_λ, n_a)
        return (eps.T @ B) / B.sum(axis=0)[None, :]


def _cell(grid: NDArray[np.float64], x: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Lower index into ``grid`` and fraction towards the next node, clamped at the ends (1-node grids: 0, 0)."""
    if grid.size == 1:
        return np.zeros(x.shape, dtype=np.intp), np.zeros(x.shape)
    i = np.clip(np.searchsorted(grid, x, side="right") - 1, 0, grid.size - 2)
    f = np.clip((x - grid[i]) / (grid[i + 1] - grid[i]), 0.0, 1.0)
    return i, f


def _trapezoid_weights(x: NDArray[np.float64]) -> NDArray[np.float64]:
    w = np.zeros(x.shape)
    d = np.diff(x)
    w[:-1] += 0.5 * d
    w[1:] += 0.5 * d
    return w


def true_temperature_Wien(
    radiance_temperature: ArrayLike, wavelength: float, emissivity: ArrayLike
) -> NDArray[np.float64]:
    """True temperature from eq. 3: 1/T = 1/T_R + (λ/c₂) ln ε.

    Parameters
    ----------
    radiance_temperature : array_like  T_R [K] (NaN passes through).
    wavelength : float                 (Effective) wavelength λ [m].
    emissivity : array_like            ε(λ, θ) [-] in (0, 1] (NaN: unknown), broadcast against T_R.

    Returns
    -------
    ndarray  T [K]; NaN where T_R or ε is NaN, or 1/T <= 0.
    """
    lam = wavelength_scalar(wavelength)
    eps = np.asarray(emissivity, dtype=float)
    known = eps[~np.isnan(eps)]
    if known.size and not (np.all(known > 0) and np.all(known <= 1)):
        raise ValueError(f"emissivity must be within (0, 1] (or NaN: unknown); got {describe(eps)}")
    TR = np.asarray(radiance_temperature, dtype=float)
    bad = np.isfinite(TR) & (TR <= 0)
    if np.any(bad):
        raise ValueError(f"radiance_temperature must be > 0 K; got {describe(TR[bad])}")
    inv = 1.0 / TR + lam / C2 * np.log(eps)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(inv > 0, 1.0 / np.where(inv > 0, inv, 1.0), np.nan)


def _angle_nodes(theta: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.float64]]:
    """Angle nodes, and for each pixel the lower node index and the fraction towards the next."""
    u, inverse = np.unique(theta, return_inverse=True)
    if u.size <= _MAX_EXACT_ANGLES:
        return u, inverse.reshape(theta.shape), np.zeros(theta.shape)
    nodes = np.arange(np.floor(u[0] / _ANGLE_STEP), np.ceil(u[-1] / _ANGLE_STEP) + 1) * _ANGLE_STEP
    nodes = np.clip(nodes, 0.0, np.pi / 2)
    pos = np.clip((theta - nodes[0]) / _ANGLE_STEP, 0, nodes.size - 1 - 1e-12)
    i = np.floor(pos).astype(np.intp)
    return nodes, np.minimum(i, nodes.size - 1), pos - i


def true_temperature_band(
    band_radiance: ArrayLike,
    channel: NominalChannel,
    emissivity: EmissivityTable,
    angle: ArrayLike,
    *,
    tolerance: float = 1e-7,
    max_iterations: int = 50,
) -> NDArray[np.float64]:
    """True temperature solving ∫ ε(λ, θ) B_λ(λ, T) S(λ) dλ = L_meas per pixel (band form).

    Parameters
    ----------
    band_radiance : array_like  Measured band radiance L_meas [W m⁻² sr⁻¹] (NaN passes through).
    channel : NominalChannel    The channel and its nominal response S.
    emissivity : EmissivityTable  Known ε(λ, θ).
    angle : array_like          Observation angle θ [rad], broadcast against ``band_radiance``.
    tolerance : float           Stop when every pixel's relative change of T is below this [-].
    max_iterations : int        Fixed-point iteration cap [-].

    Returns
    -------
    ndarray  T [K]; NaN where L_meas is not > 0 or out of the inversion range.
    """
    L = np.asarray(band_radiance, dtype=float)
    th = observation_angle(angle)
    L, th = np.broadcast_arrays(L, th)
    out = np.full(L.shape, np.nan)
    with np.errstate(invalid="ignore"):
        TR = channel.band_temperature(np.where(L > 0, L, np.nan))
    ok = np.isfinite(TR) & np.isfinite(th)
    if not np.any(ok):
        return out
    L, th, TR = L[ok], th[ok], TR[ok]
    nodes, i_a, f_a = _angle_nodes(th)
    i_b = np.minimum(i_a + 1, nodes.size - 1)
    # T lies between T_R (ε_b <= 1) and the temperature of L / min ε over the band: tabulate ε_b there
    eps_nodes = emissivity(channel.wavelength[channel.response > 0][None, :], nodes[:, None])
    e_min = np.maximum(eps_nodes.min(axis=1), 1e-6)
    T_up = channel.band_temperature(L / e_min[i_a])
    T_hi = INVERSION_RANGE_K[1] if np.any(np.isnan(T_up)) else min(1.01 * float(T_up.max()), INVERSION_RANGE_K[1])
    inv_grid = np.linspace(1.0 / T_hi, 1.0 / (0.99 * float(TR.min())), _N_T)
    eb = emissivity.band_emissivity(channel, nodes, 1.0 / inv_grid)  # (n_nodes, n_T)

    def eps_b(T: NDArray[np.float64]) -> NDArray[np.float64]:
        pos = np.clip((1.0 / T - inv_grid[0]) / (inv_grid[1] - inv_grid[0]), 0, _N_T - 1 - 1e-12)
        j = np.floor(pos).astype(np.intp)
        g = pos - j
        at = lambda rows: (1 - g) * eb[rows, j] + g * eb[rows, j + 1]
        return (1 - f_a) * at(i_a) + f_a * at(i_b)

    T = TR
    live = np.ones(T.shape, dtype=bool)  # pixels still inside the inversion range
    for _ in range(max_iterations):
        T_new = channel.band_temperature(L / eps_b(np.where(live, T, TR)))
        live = np.isfinite(T_new)
        change = np.abs(T_new[live] - T[live]) / T[live]
        T = np.where(live, T_new, TR)
        if not change.size or change.max() < tolerance:
            break
    out[ok] = np.where(live, T, np.nan)
    return out
