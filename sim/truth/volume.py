"""Ground truth for flames: emission-weighted line-of-sight temperature per pixel.

For a ray through emitting–absorbing volumes and band k with quadrature weights W_ki,

    T_k = Σᵢ W_ki ∫ jᵢ(s) e^(−τᵢ(s)) T(s) ds  /  Σᵢ W_ki ∫ jᵢ(s) e^(−τᵢ(s)) ds,   jᵢ = κᵢ Bᵢ(T),

the temperature of the gas weighted by how much of the band radiance reaching the
camera it emits.  It is what a single-line-of-sight pyrometer would call "the"
temperature of the ray, and what pixel-wise reconstructions are scored against.
Pixels whose ray meets no emitting gas are NaN.  Surfaces are ignored (they have
their own ground truth).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pyrosynth.sim.physics.spectral import SpectralQuadrature

__all__ = ["los_temperature", "render_los_temperature"]


def los_temperature(mscene: Any, quadrature: SpectralQuadrature, rays: Any) -> tuple[list, list]:
    """Emission-weighted temperature [K] and volume band radiance [W m⁻² sr⁻¹] along ``rays``, per band.

    Volumes are composed in the order the ray enters them (they must not overlap), and
    the first opaque surface hit ends the ray.
    """
    import drjit as dr
    import mitsuba as mi

    from pyrosynth.sim.mitsuba.plugins.emissive_grid import front_transmittances

    integrator = mscene.integrator()
    volumes = getattr(integrator, "volumes", [])
    lams = [float(x) for x in quadrature.wavelengths]
    n = len(lams)
    si = mscene.ray_intersect(rays)
    t_hit = dr.select(si.is_valid(), si.t, dr.inf)
    parts = [v.march_weighted(rays, t_hit, lams, True) for v in volumes]
    L = [mi.Float(0.0) for _ in range(n)]
    LT = [mi.Float(0.0) for _ in range(n)]
    for (La, _, _, LTa), front in zip(parts, front_transmittances(parts, n)):
        for i in range(n):
            L[i] += front[i] * La[i]
            LT[i] += front[i] * LTa[i]
    temps, bands = [], []
    for k in range(quadrature.weights.shape[0]):
        num = mi.Float(0.0)
        den = mi.Float(0.0)
        for i in np.nonzero(quadrature.weights[k])[0]:
            w = float(quadrature.weights[k, i])
            num = dr.fma(LT[int(i)], w, num)
            den = dr.fma(L[int(i)], w, den)
        temps.append(dr.select(den > 0, num / dr.select(den > 0, den, 1.0), dr.nan))
        bands.append(den)
    return temps, bands


def render_los_temperature(
    mscene: Any, quadrature: SpectralQuadrature, sensor_index: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel emission-weighted temperature of one sensor, from pixel-centre rays.

    Sensors that define ``principal_ray(film_pos)`` (the plenoptic sensor) give each pixel
    its principal ray (through the pixel centre and the centre of its microlens, refracted
    by the main lens: the calibration paper's "corresponding ray"); pixels whose principal
    ray does not pass the stop are NaN (radiance 0).  Other sensors are asked for the ray
    through the centre of the pixel and of their aperture sample domain (a pinhole's only ray).

    Returns
    -------
    (ndarray (rows, cols, n_bands), ndarray (rows, cols, n_bands))
        Emission-weighted temperature [K] (NaN where no gas emits or the ray is invalid) and
        the volumes' band radiance [W m⁻² sr⁻¹] along the same rays.
    """
    import drjit as dr
    import mitsuba as mi

    sensor = mscene.sensors()[sensor_index]
    cols, rows = (int(v) for v in sensor.film().size())
    n_bands = quadrature.weights.shape[0]
    temps = np.full((rows, cols, n_bands), np.nan)
    rad = np.zeros((rows, cols, n_bands))
    rows_per_block = max(1, (1 << 20) // cols)
    principal = getattr(sensor, "principal_ray", None)
    geometric = getattr(sensor, "sample_ray_geometric", None)
    for r0 in range(0, rows, rows_per_block):
        nr = min(rows_per_block, rows - r0)
        idx = dr.arange(mi.UInt32, nr * cols)
        x = mi.Float(idx % cols) + 0.5
        y = mi.Float(idx // cols) + dr.opaque(mi.Float, r0) + 0.5
        pos = mi.Point2f(x / cols, y / rows)
        centre = mi.Point2f(0.5, 0.5)
        valid = None
        if principal is not None:
            ray, valid = principal(pos)
        elif geometric is not None:
            ray = geometric(pos, centre)[0]
        else:
            ray = sensor.sample_ray(0.0, 0.5, pos, centre)[0]
        t, b = los_temperature(mscene, quadrature, ray)
        for k in range(n_bands):
            temps[r0 : r0 + nr, :, k] = np.asarray(t[k], dtype=np.float64).reshape(nr, cols)
            rad[r0 : r0 + nr, :, k] = np.asarray(b[k], dtype=np.float64).reshape(nr, cols)
        if valid is not None:
            invalid = ~np.asarray(valid, dtype=bool).reshape(nr, cols)
            temps[r0 : r0 + nr][invalid] = np.nan
            rad[r0 : r0 + nr][invalid] = 0.0
    return temps, rad
