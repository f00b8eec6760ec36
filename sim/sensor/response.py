"""Camera response curves: the linear signal above black level [DN] → the recorded signal [DN].

Pure functions on float32 arrays, used by :meth:`pyrosynth.sim.sensor.model.SensorModel._response`
after the analog gain (white balance included) and before the ADC's rounding.  ``x`` is the linear
signal above the black level and ``fs`` the full scale above it, fs = 2^bits − 1 − offset [DN].

``power_law``
    y = sign(x) · fs · (|x| / fs)^γ: a display gamma (γ < 1) or an expansive curve (γ > 1);
    odd in x so that read noise around zero keeps a zero mean.
``soft_clip``
    On a normalised signal p = y/fs: identity up to the knee k, then
    k + (1 − k) · tanh((p − k)/(1 − k)) — continuous with slope 1 at the knee, slope → 0 and
    value → 1 (full scale) as p → ∞: the "shoulder" of an 8-bit camera LUT, which keeps
    over-range light from clipping hard.  k = 1 is the identity (the ADC's hard clip stays).
``power_soft_clip``
    fs · soft_clip(power_law(x)/fs, k): a power law followed by a soft clip.
``table_response``
    Piecewise-linear interpolation (``numpy.interp``) of a measured response, DN out vs
    linear DN in, both above black level; constant beyond the table's ends.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["power_law", "soft_clip", "power_soft_clip", "table_response"]


def power_law(x: NDArray[np.float32], full_scale: float, gamma: float) -> NDArray[np.float32]:
    """y = sign(x) · fs · (|x|/fs)^γ [DN]; ``x`` [DN above black level], ``full_scale`` fs [DN], ``gamma`` γ [-]."""
    fs = np.float32(full_scale)
    return (np.sign(x) * fs * np.power(np.abs(x) / fs, np.float32(gamma))).astype(np.float32)


def soft_clip(p: NDArray[np.float32], knee: float) -> NDArray[np.float32]:
    """Soft clip of a normalised signal ``p`` [-] (1 = full scale) with knee k in (0, 1] [-]:
    p for p <= k, k + (1 − k) tanh((p − k)/(1 − k)) above (continuous, slope 1 at k, limit 1)."""
    k = np.float32(knee)
    if k >= 1:
        return np.asarray(p, np.float32)
    w = np.float32(1.0) - k
    return np.where(p > k, k + w * np.tanh((p - k) / w), p).astype(np.float32)


def power_soft_clip(x: NDArray[np.float32], full_scale: float, gamma: float, knee: float) -> NDArray[np.float32]:
    """fs · soft_clip(power_law(x, fs, γ)/fs, k) [DN] (see :func:`power_law`, :func:`soft_clip`)."""
    fs = np.float32(full_scale)
    return (fs * soft_clip(power_law(x, full_scale, gamma) / fs, knee)).astype(np.float32)


def table_response(
    x: NDArray[np.float32], dn_in: NDArray[np.float64], dn_out: NDArray[np.float64]
) -> NDArray[np.float32]:
    """Recorded signal [DN above black level] by linear interpolation of the table (``dn_in`` increasing [DN],
    ``dn_out`` [DN]); constant ``dn_out[0]`` below and ``dn_out[-1]`` above the table (``numpy.interp``)."""
    return np.interp(x, dn_in, dn_out).astype(np.float32)
