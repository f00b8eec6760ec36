"""Temperature maps of heated plates: uniform, linear gradient, Gaussian hot spot (SI).

A map is an array ``(rows, cols)`` of temperatures [K] at texel centres of the plate's
(u, v) parameterisation (:mod:`pyrosynth.scenes.objects`): column j sits at u = (j + ½)/cols
along the width, row i at v = (i + ½)/rows along the height (row 0 at the bottom
edge, v = 0).  The renderer interpolates bilinearly between texel centres and holds
the value constant within half a texel of an edge; :func:`map_temperature_at`
evaluates exactly that, so ground truth and rendering agree.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.scenes.checks import InputTypeError, check_keys, choice, number, prefixed, temperature, vector

__all__ = ["linear_temperature_map", "hot_spot_temperature_map", "map_temperature_at", "temperature_map_from_dict"]


def _resolution(resolution: Any, where: str) -> tuple[int, int]:
    """[cols, rows] of a map [px], integers within 1..8192."""
    return vector(resolution, f"{where} resolution", "px", 2, integer=True, low=1, high=8192)  # type: ignore[return-value]


def _texel_centres(n: int) -> NDArray[np.float64]:
    return (np.arange(n) + 0.5) / n


def linear_temperature_map(
    start: float, end: float, *, axis: str = "u", resolution: tuple[int, int] = (64, 64)
) -> NDArray[np.float64]:
    """A linear gradient T = start + (end − start)·s, s = u or v ∈ [0, 1], sampled at texel centres.

    Parameters
    ----------
    start, end : float      Temperatures at s = 0 and s = 1 [K], > 0.
    axis : str              ``"u"`` (along the width, left → right) or ``"v"`` (bottom → top).
    resolution : (cols, rows)  Map size [px].

    Returns
    -------
    ndarray of shape (rows, cols)  T [K].
    """
    start = temperature(start, "linear map start")
    end = temperature(end, "linear map end")
    cols, rows = _resolution(resolution, "linear map")
    choice(axis, "linear map axis ('u': width, 'v': height)", ("u", "v"))
    s = _texel_centres(cols)[None, :] if axis == "u" else _texel_centres(rows)[:, None]
    return np.broadcast_to(start + (end - start) * s, (rows, cols)).copy()


def hot_spot_temperature_map(
    background: float,
    peak: float,
    *,
    center_uv: tuple[float, float] = (0.5, 0.5),
    sigma: float,
    size: tuple[float, float],
    resolution: tuple[int, int] = (64, 64),
) -> NDArray[np.float64]:
    """A Gaussian hot spot T = T_bg + (T_peak − T_bg)·exp(−d²/(2σ²)), d the distance on the plate.

    Parameters
    ----------
    background, peak : float   T_bg and T_peak [K], > 0.
    center_uv : (u, v)         Spot centre in plate coordinates [-], each in [0, 1].
    sigma : float              Standard deviation σ of the spot on the plate [m], > 0.
    size : (width, height)     Plate size [m] (distances are measured in metres, not in u, v).
    resolution : (cols, rows)  Map size [px].

    Returns
    -------
    ndarray of shape (rows, cols)  T [K].
    """
    background = temperature(background, "hot-spot map background")
    peak = temperature(peak, "hot-spot map peak")
    cols, rows = _resolution(resolution, "hot-spot map")
    cu, cv = vector(center_uv, "hot-spot map center_uv (plate coordinates)", "-", 2, low=0.0, high=1.0)
    sigma = number(sigma, "hot-spot map sigma", "m", low=0.0, high=100.0, low_open=True, high_open=True)
    w, h = vector(size, "hot-spot map plate size", "m", 2)
    du = (_texel_centres(cols)[None, :] - cu) * w
    dv = (_texel_centres(rows)[:, None] - cv) * h
    return background + (peak - background) * np.exp(-(du * du + dv * dv) / (2.0 * float(sigma) ** 2))


def map_temperature_at(tmap: ArrayLike, u: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """The renderer's reading of a map: bilinear between texel centres, clamped at the edges [K].

    Parameters
    ----------
    tmap : array (rows, cols)  Map [K].
    u, v : array_like          Plate coordinates [-] in [0, 1] (broadcast).
    """
    m = np.asarray(tmap, dtype=float)
    rows, cols = m.shape
    x = np.clip(np.asarray(u, float) * cols - 0.5, 0.0, cols - 1.0)
    y = np.clip(np.asarray(v, float) * rows - 0.5, 0.0, rows - 1.0)
    j = np.minimum(np.floor(x).astype(int), max(cols - 2, 0))
    i = np.minimum(np.floor(y).astype(int), max(rows - 2, 0))
    fx, fy = x - j, y - i
    j1, i1 = np.minimum(j + 1, cols - 1), np.minimum(i + 1, rows - 1)
    top = m[i, j] * (1 - fx) + m[i, j1] * fx
    bot = m[i1, j] * (1 - fx) + m[i1, j1] * fx
    return top * (1 - fy) + bot * fy


def temperature_map_from_dict(spec: Any, size: tuple[float, float], where: str) -> tuple[NDArray[np.float64], dict]:
    """A map and its description from a scene-file table ``temperature_map = { type = ..., ... }``.

    ``{type = "linear", start, end, axis = "u", resolution = [64, 64]}`` or
    ``{type = "hot_spot", background, peak, sigma, center_uv = [0.5, 0.5], resolution = [64, 64]}``
    (temperatures [K], ``sigma`` [m]).
    """
    allowed = {
        "linear": {"type", "start", "end", "axis", "resolution"},
        "hot_spot": {"type", "background", "peak", "sigma", "center_uv", "resolution"},
    }
    if not isinstance(spec, dict):
        raise InputTypeError(f"{where} must be a table; got {spec!r}")
    kind = choice(spec.get("type"), f"{where}.type", sorted(allowed))
    required = {"linear": {"start", "end"}, "hot_spot": {"background", "peak", "sigma"}}[kind]
    check_keys(spec, allowed[kind], f"{where} (type {kind!r})", required)
    res = spec.get("resolution", [64, 64])
    with prefixed(where):
        if kind == "linear":
            m = linear_temperature_map(spec["start"], spec["end"], axis=spec.get("axis", "u"), resolution=res)
        else:
            m = hot_spot_temperature_map(
                spec["background"],
                spec["peak"],
                sigma=spec["sigma"],
                center_uv=spec.get("center_uv", (0.5, 0.5)),
                size=size,
                resolution=res,
            )
    info = {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in spec.items()}
    info.setdefault("resolution", list(res))
    info["units"] = "temperatures K, sigma m, uv in [0, 1]"
    return m, info
