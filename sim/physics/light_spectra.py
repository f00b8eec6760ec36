"""Spectral shapes of light sources and the band quadrature of narrow lines.

A light's spectrum (:mod:`pyrosynth.scenes.lights`) is a normalised shape s(λ) [m⁻¹], ∫ s dλ = 1:

* blackbody (a tungsten lamp): s = ε(λ) B_λ(T) / ∫ ε B_λ dλ; for a grey ε this is π B_λ(T)/(σT⁴).
* Gaussian line (an LED): s = exp(−(λ − λ₀)²/(2σ²)) / (σ √(2π)).

**Narrow lines and band quadrature.**  The renderer evaluates radiance at the Gauss nodes
of each band's measure S(λ)dλ, which integrate smooth spectra (Planck's law, Fresnel
emissivities, soot transmittance) to ~1e-6.  A 50 nm LED line under a 900–1700 nm band
is not smooth on that scale: 8 nodes would sample it at one or two points.  Because
radiance is linear in the sources, a line source's contribution to band k is
∫ S_k(λ) s(λ) f(λ) dλ, with f(λ) the smooth part (reflectances, transmittances); it is
integrated with the Gauss rule of the *product* measure S_k(λ) s(λ) dλ
(:func:`line_quadrature`), whose nodes cluster inside the line.  The renderer traces
those nodes alongside the band's own nodes, counting only the line source there (and
only the other sources at the band's nodes).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.scenes.lights import BlackbodySpectrum, GaussianLineSpectrum, Spectrum
from pyrosynth.sim.physics import radiometry
from pyrosynth.sim.physics.constants import SIGMA
from pyrosynth.sim.physics.spectral import BandSet, gauss_from_discrete_measure

__all__ = ["spectral_density", "blackbody_norm", "line_quadrature", "LINE_HALF_WIDTH_SIGMA"]

#: The line measure is cut at λ₀ ± this many σ (the Gaussian mass beyond 8σ is 1.2e-15) [-].
LINE_HALF_WIDTH_SIGMA = 8.0


def blackbody_norm(spectrum: BlackbodySpectrum) -> float:
    """∫ ε(λ) B_λ(T) dλ [W m⁻² sr⁻¹] (closed form for grey ε, else trapezoid on a fine log grid)."""
    T = spectrum.temperature
    if spectrum.wavelength is None:
        return float(spectrum.emissivity) * SIGMA * T**4 / math.pi
    lam = np.geomspace(1e-8, 1e-3, 200_001)  # Planck mass outside [10 nm, 1 mm] < 1e-9 for 300–10000 K
    f = np.interp(lam, spectrum.wavelength, spectrum.emissivity) * radiometry.planck_radiance(lam, T)
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(lam)))


def spectral_density(spectrum: Spectrum, wavelength: ArrayLike) -> NDArray[np.float64]:
    """Normalised spectral shape s(λ) [m⁻¹] at ``wavelength`` [m]."""
    lam = radiometry.validate_wavelength(wavelength)
    if isinstance(spectrum, GaussianLineSpectrum):
        sig = spectrum.sigma
        return np.exp(-0.5 * ((lam - spectrum.peak_wavelength) / sig) ** 2) / (sig * math.sqrt(2 * math.pi))
    if isinstance(spectrum, BlackbodySpectrum):
        eps = (
            spectrum.emissivity
            if spectrum.wavelength is None
            else np.interp(lam, spectrum.wavelength, spectrum.emissivity)
        )
        return eps * radiometry.planck_radiance(lam, spectrum.temperature) / blackbody_norm(spectrum)
    raise TypeError(f"unknown spectrum {type(spectrum).__name__}")


def _refined_band_measure(
    wavelength: NDArray, response: NDArray, lo: float, hi: float, step: float
) -> tuple[NDArray, NDArray]:
    """4-point Gauss–Legendre nodes/weights of S(λ)dλ on [lo, hi], with intervals no wider than ``step``."""
    inside = wavelength[(wavelength > lo) & (wavelength < hi)]
    edges = np.union1d(np.union1d(inside, [lo, hi]), np.arange(lo, hi, step))
    S = np.interp(edges, wavelength, response, left=0.0, right=0.0)  # S stays exactly piecewise linear
    if not np.any(S > 0):
        return np.zeros(0), np.zeros(0)
    return radiometry.band_nodes(edges, S)


def line_quadrature(
    bands: BandSet, spectrum: Spectrum, nodes_per_band: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gauss nodes and weights of the measures S_k(λ) s(λ) dλ of a narrow line, band by band.

    Parameters
    ----------
    bands : BandSet          The camera's channels (piecewise-linear responses S_k).
    spectrum : Spectrum      The line (a :class:`~pyrosynth.scenes.lights.GaussianLineSpectrum`).
    nodes_per_band : int     Nodes per overlapping band [-], 1–40.

    Returns
    -------
    (ndarray (m,), ndarray (n_bands, m))
        Nodes λ_j [m] and weights [-] such that Σ_j W[k, j] f(λ_j) ≈ ∫ S_k s f dλ for smooth f;
        bands the line does not reach get no nodes (their row is zero).
    """
    if not isinstance(spectrum, GaussianLineSpectrum):
        raise TypeError(f"line_quadrature needs a narrow line spectrum; got {type(spectrum).__name__}")
    sig = spectrum.sigma
    lo = max(spectrum.peak_wavelength - LINE_HALF_WIDTH_SIGMA * sig, 1e-8)
    hi = spectrum.peak_wavelength + LINE_HALF_WIDTH_SIGMA * sig
    nodes, cols = [], []
    for k, ch in enumerate(bands.channels):
        x, w = _refined_band_measure(ch.wavelength, ch.response, lo, hi, sig / 8)
        if x.size == 0:
            continue
        w = w * spectral_density(spectrum, x)
        if not np.any(w > 0):
            continue
        n = min(nodes_per_band, int(np.count_nonzero(w > 0)))
        xk, wk = gauss_from_discrete_measure(x[w > 0], w[w > 0], n)
        col = np.zeros((len(bands), n))
        col[k] = wk
        nodes.append(xk)
        cols.append(col)
    if not nodes:
        return np.zeros(0), np.zeros((len(bands), 0))
    return np.concatenate(nodes), np.concatenate(cols, axis=1)
