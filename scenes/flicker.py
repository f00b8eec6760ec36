"""Flickering flames: a seeded, frame-by-frame perturbation of a laminar flame (not CFD).

A seeded perturbation of a laminar flame: a travelling varicose (puffing) mode that scales
the radius by 1 + A ζ² sin(2π(f t − z/λ) + φ), a sinuous mode that displaces the axis by
A R_m ζ² sin(…), a flame-height oscillation, and multiplicative small-scale "turbulent" noise
on f_v (smoothed Gaussian noise advected upward at the convective speed).  The flicker
frequency defaults to f = 1.5 Hz m^½ / √D (B. M. Cetegen & T. A. Ahmed, Combust. Flame 93,
157 (1993)).  Frames are snapshots at t_k = k / frame rate.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pyrosynth.scenes.checks import number, vector
from pyrosynth.scenes.fields import GridField, SootOptics
from pyrosynth.scenes.flames import LaminarFlameModel, check_grid, ethylene_flame_model, sample_on_grid

__all__ = ["flickering_flame", "cetegen_ahmed_flicker_frequency"]


def cetegen_ahmed_flicker_frequency(diameter: float) -> float:
    """Puffing frequency of a buoyant diffusion flame, f = 1.5 Hz m^½ / √D (Cetegen & Ahmed 1993) [Hz]; D [m]."""
    diameter = number(diameter, "diameter", "m", low=0.0, high=100.0, low_open=True, high_open=True)
    return 1.5 / math.sqrt(diameter)


def _noise_volume(gen: np.random.Generator, extent_lo: NDArray, extent_hi: NDArray, correlation_length: float) -> tuple:
    """Unit-variance Gaussian random field with Gaussian correlation of standard deviation ℓ on a grid of ℓ/4."""
    from scipy.ndimage import gaussian_filter

    spacing = correlation_length / 4.0
    n = np.maximum(np.ceil((extent_hi - extent_lo) / spacing).astype(int) + 2, 4)
    if np.prod(n) > 40_000_000:
        raise ValueError(
            f"flicker noise grid {tuple(n)} too large: raise correlation_length ({correlation_length!r} m)"
        )
    white = gen.standard_normal(tuple(n[::-1]))  # (z, y, x)
    field = gaussian_filter(white, sigma=(4.0 / math.sqrt(2.0)), mode="wrap")  # filter σ = ℓ/√2
    field /= field.std()
    return field, extent_lo, spacing


def flickering_flame(
    model: LaminarFlameModel | None = None,
    *,
    n_frames: int = 8,
    frame_rate_hz: float = 100.0,
    frequency_hz: float | None = None,
    amplitude: float = 0.15,
    turbulence: float = 0.3,
    correlation_length: float = 2e-3,
    convective_speed: float = 1.0,
    rng: np.random.Generator | int | None = None,
    frames: Any = None,
    base: tuple[float, float, float] = (0.0, 0.0, 0.0),
    shape: tuple[int, int, int] = (160, 48, 48),
    oversample: int = 2,
    soot: SootOptics = SootOptics(),
    name: str = "flicker",
) -> tuple[GridField, ...]:
    """Frames of a flickering flame: a seeded perturbation of a laminar one (see the module doc).

    Parameters
    ----------
    model : LaminarFlameModel or None  Base flame; default :func:`ethylene_flame_model`.
    n_frames : int              Frames in the sequence [-], 1–1000.
    frame_rate_hz : float       Frame rate [Hz]; frame k is at t = k / rate.
    frequency_hz : float or None  Flicker frequency f [Hz]; default Cetegen–Ahmed for D = 2·base_radius.
    amplitude : float           Relative amplitude A of the varicose and sinuous modes [-], in [0, 0.5].
    turbulence : float          Relative rms of the f_v noise [-], in [0, 2].
    correlation_length : float  ℓ of the noise [m], in [1e-4, 0.05].
    convective_speed : float    Upward speed of the waves and the noise u [m s⁻¹], in (0, 20].
    rng : Generator, int or None  Random source: phases, amplitude jitter, noise.  Same seed ⇒ same frames.
    frames : iterable of int or None  Which frames to return (default all); frame k does not depend on
                                the others requested.
    base, shape, oversample, soot, name : as :func:`sample_flame`.

    Returns
    -------
    tuple of GridField  One field per requested frame, on one common box.
    """
    model = ethylene_flame_model() if model is None else model
    shape, m = check_grid(shape, oversample)
    n_frames = number(n_frames, "n_frames", "frames", integer=True, low=1, high=1000)
    frame_rate_hz = number(frame_rate_hz, "flicker frame_rate_hz", "Hz", low=0.0, high=1e6, low_open=True)
    amplitude = number(amplitude, "flicker amplitude", "-", low=0.0, high=0.5)
    turbulence = number(turbulence, "flicker turbulence", "-", low=0.0, high=2.0)
    correlation_length = number(correlation_length, "flicker correlation_length", "m", low=1e-4, high=0.05)
    convective_speed = number(convective_speed, "flicker convective_speed", "m/s", low=0.0, high=20.0, low_open=True)
    f = cetegen_ahmed_flicker_frequency(2 * model.base_radius) if frequency_hz is None else frequency_hz
    f = number(f, "flicker frequency_hz", "Hz", low=0.0, high=1e4, low_open=True, high_open=True)
    idx = (
        list(range(n_frames))
        if frames is None
        else list(vector(list(frames), "frames", "-", None, integer=True, low=0, high=n_frames - 1))
    )
    gen = np.random.default_rng(rng)
    # draw every random number first, in a fixed order, so frame k does not depend on `frames`
    phase_v, phase_s, phase_h, psi = gen.uniform(0.0, 2 * np.pi, 4)
    a_v, a_s, a_h = amplitude * gen.uniform(0.7, 1.3, 3) * np.array([1.0, 1.0, 0.5])
    b = vector(base, "flame base", "m")
    L = model.flame_height
    top0 = 1.2 * L
    top = top0 * (1.0 + a_h)
    zeta_max = top / L
    half = 1.02 * model.box_half_width(top0) * (1.0 + a_v * zeta_max**2) + a_s * model.max_radius * zeta_max**2
    t_max = (n_frames - 1) / frame_rate_hz
    ell = float(correlation_length)
    noise_lo = np.array([-half, -half, -convective_speed * t_max]) - 2 * ell
    noise_hi = np.array([half, half, top]) + 2 * ell
    noise, origin, spacing = _noise_volume(gen, noise_lo, noise_hi, ell) if turbulence > 0 else (None, None, None)
    wavelength = convective_speed / f
    out = []
    for k in idx:
        t = k / frame_rate_hz

        def evaluate(X: NDArray, Y: NDArray, Z: NDArray, t: float = t) -> tuple[NDArray, NDArray]:
            from scipy.ndimage import map_coordinates

            zeta = Z / L
            arg = 2 * np.pi * (f * t - Z / wavelength)
            scale = 1.0 + a_v * zeta**2 * np.sin(arg + phase_v)
            offset = a_s * model.max_radius * zeta**2 * np.sin(arg + phase_s)
            stretch = 1.0 + a_h * np.sin(2 * np.pi * f * t + phase_h)
            Xs = X - offset * math.cos(psi)
            Ys = Y - offset * math.sin(psi)
            r = np.sqrt(Xs * Xs + Ys * Ys) / scale
            Zs = Z / stretch
            T, fv = model.fields(r, Zs)
            if noise is not None:
                coords = np.stack(
                    [
                        (Z - convective_speed * t - origin[2]) / spacing,
                        (Y - origin[1]) / spacing,
                        (X - origin[0]) / spacing,
                    ]
                )
                n = map_coordinates(noise, coords.reshape(3, -1), order=1, mode="nearest").reshape(X.shape)
                fv = fv * np.maximum(1.0 + turbulence * n, 0.0)
            return T, fv

        T, fv, lo, hi = sample_on_grid(evaluate, base=b, half_width=half, top=top, shape=shape, oversample=m)
        desc = {
            "type": "flickering",
            "base_model": model.to_dict(),
            "base_m": list(b),
            "oversample": m,
            "axisymmetric": False,
            "frame": k,
            "n_frames": n_frames,
            "time_s": t,
            "frame_rate_hz": frame_rate_hz,
            "frequency_hz": f,
            "amplitude": amplitude,
            "amplitudes_drawn": {"varicose": a_v, "sinuous": a_s, "height": a_h},
            "phases_rad": {"varicose": phase_v, "sinuous": phase_s, "height": phase_h, "sinuous_azimuth": psi},
            "turbulence": turbulence,
            "correlation_length_m": ell,
            "convective_speed_m_s": convective_speed,
            "generator": "pyrosynth.scenes.flames.flickering_flame",
        }
        out.append(
            GridField(
                temperature=T,
                absorption=fv,
                bounds_min=lo,
                bounds_max=hi,
                absorption_model="soot",
                soot=soot,
                name=name if len(idx) == 1 else f"{name}_{k:03d}",
                description=desc,
            )
        )
    return tuple(out)
