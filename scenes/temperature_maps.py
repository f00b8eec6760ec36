"""Temperature maps of heated plates: uniform, linear gradient, Gaussian hot spot (SI).

A map is an array ``(rows, cols)`` of temperatures [K] at texel centres of the plate's
(u, v) parameterisation (:mod:`pyrosynth.scenes.objects`): column j sits at u = (j + ½)/cols
along the width, row i at v = (i + ½)/rows along the height (row 0 at the bottom
edge, v = 0).  The renderer interpolates bilinearly between texel centres and holds
the value constant within half a texel of an edge; :func:`map_temperature_at`
evaluates exactly that, so ground truth and rendering agree.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["linear_temperature_map", "hot_spot_temperature_map", "map_temperature_at", "temperature_map_from_dict"]


def _resolution(resolution: Any, where: str) -> tuple[int, int]:
    try:
        cols, rows = (int(v) for v in resolution)
    except (TypeError, ValueError):
        raise ValueError(f"{where}.resolution must be [cols, rows] [px]; got {resolution!r}") from None
    if not (1 <= cols <= 8192 and 1 <= rows <= 8192) or [cols, rows] != list(resolution):
        raise ValueError(f"{where}.resolution must be integers [cols, rows] within 1..8192 px; got {resolution!r}")
    return cols, rows


def _temperature(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{where} must be a number [K]; got {v!r}")
    v = float(v)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{where} must be finite and > 0 K; got {v!r} K")
    return v


def _texel_centres(n: int) -> NDArray[np.float64]:
    return (np.arange(n) + 0.5) / n


def linear_temperature_map(start: float, end: float, *, axis: str = "u", resolution: tuple[int, int] = (64, 64)) -> NDArray[np.float64]:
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
    start = _temperature(start, "linear map start")
    end = _temperature(end, "linear map end")
    cols, rows = _resolution(resolution, "linear map")
    if axis not in ("u", "v"):
        raise ValueError(f"linear map axis must be 'u' (width) or 'v' (height); got {axis!r}")
    s = _texel_centres(cols)[None, :] if axis == "u" else _texel_centres(rows)[:, None]
    return np.broadcast_to(start + (end - start) * s, (rows, cols)).copy()


def hot_spot_temperature_map(background: float, peak: float, *, center_uv: tuple[float, float] = (0.5, 0.5),
                             sigma: float, size: tuple[float, float], resolution: tuple[int, int] = (64, 64)) -> NDArray[np.float64]:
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
    background = _temperature(background, "hot-spot map background")
    peak = _temperature(peak, "hot-spot map peak")
    cols, rows = _resolution(resolution, "hot-spot map")
    cu, cv = (float(x) for x in center_uv)
    if not (0 <= cu <= 1 and 0 <= cv <= 1):
        raise ValueError(f"hot-spot map center_uv must be within [0, 1]² (plate coordinates); got {center_uv!r}")
    if not (math.isfinite(float(sigma)) and 0 < float(sigma) < 100):
        raise ValueError(f"hot-spot map sigma must be in metres within (0, 100); got {sigma!r}")
    w, h = (float(x) for x in size)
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
    if not isinstance(spec, dict):
        raise ValueError(f"{where} must be a table; got {spec!r}")
    kind = spec.get("type")
    allowed = {"linear": {"type", "start", "end", "axis", "resolution"},
               "hot_spot": {"type", "background", "peak", "sigma", "center_uv", "resolution"}}
    if kind not in allowed:
        raise ValueError(f"{where}.type must be one of {sorted(allowed)}; got {kind!r}")
    unknown = sorted(set(spec) - allowed[kind])
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown} for type {kind!r}; allowed: {sorted(allowed[kind])}")
    required = {"linear": {"start", "end"}, "hot_spot": {"background", "peak", "sigma"}}[kind]
    missing = sorted(required - set(spec))
    if missing:
        raise ValueError(f"{where}: missing required key(s) {missing}")
    res = spec.get("resolution", [64, 64])
    try:
        if kind == "linear":
            m = linear_temperature_map(spec["start"], spec["end"], axis=spec.get("axis", "u"), resolution=res)
        else:
            m = hot_spot_temperature_map(spec["background"], spec["peak"], sigma=spec["sigma"],
                                         center_uv=tuple(spec.get("center_uv", (0.5, 0.5))), size=size, resolution=res)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None
    info = {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in spec.items()}
    info.setdefault("resolution", list(res))
    info["units"] = "temperatures K, sigma m, uv in [0, 1]"
    return m, info
