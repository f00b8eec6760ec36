"""Ground truth for flames: emission-weighted line-of-sight temperature per pixel.

For a ray through emitting–absorbing volumes and band k with quadrature weights W_ki,

    T_k = Σᵢ W_ki ∫ jᵢ(s) e^(−τᵢ(s)) T(s) ds  /  Σᵢ W_ki ∫ jᵢ(s) e^(−τᵢ(s)) ds,   jᵢ = κᵢ Bᵢ(T),

the temperature of the gas weighted by how much of the band radiance reaching the
camera it emits.  It is what a single-line-of-sight pyrometer would call "the"
temperature of the ray, and what pixel-wise reconstructions are scored against.
Pixels whose ray meets no emitting gas are NaN.  Surfaces are ignored (they have
their own ground truth).

The emission-weighted depth of band k is the same average of the emitting point's depth along the camera's
optical axis a from its centre C, z(s) = (o − C)·a + s (d·a) for the ray o + s d.  Its weight, the first
moment ∫ s j_i e^(−τ_i) ds, is accumulated in the same march as the radiance and the temperature weight (each
step's emission placed at its attenuated mean distance; a uniform volume in closed form), and the volumes are
combined with the transmittance of those in front.
``los_truth.exr`` (:func:`write_los_truth`) holds both maps of every camera of a scene with volumes.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from pyrosynth.sim.physics.spectral import SpectralQuadrature

__all__ = [
    "los_temperature",
    "render_los_temperature",
    "los_depth",
    "render_los_truth",
    "write_los_truth",
    "los_truth",
]

#: Band radiance below which a pixel counts as seeing no gas, relative to the band's brightest pixel [-]: fainter
#: values come from gas near ambient temperature whose Planck terms are float32 subnormals, and those depend on the
#: CPU's denormal mode (a Dask worker's differs from the main process's): below it, files would not be
#: byte-identical across workers, and the values mean nothing anyway.
LOS_FLOOR = 1e-9


def los_temperature(mscene: Any, quadrature: SpectralQuadrature, rays: Any) -> tuple[list, list]:
    """Emission-weighted temperature [K] and volume band radiance [W m⁻² sr⁻¹] along ``rays``, per band.

    Volumes are composed in the order the ray enters them (they must not overlap), and
    the first opaque surface hit ends the ray.
    """
    temps, bands, _ = _los(mscene, quadrature, rays, moments=False)
    return temps, bands


def los_truth(mscene: Any, quadrature: SpectralQuadrature, rays: Any) -> tuple[list, list, list]:
    """Emission-weighted temperature [K], volume band radiance [W m⁻² sr⁻¹] and emission-weighted distance s̄ [m]
    along ``rays`` (unit directions), per band, from one march of each volume (:meth:`march_moments`): NaN
    temperature and distance where no gas emits.  Volumes combine as in :func:`los_temperature`."""
    return _los(mscene, quadrature, rays, moments=True)


def _los(mscene: Any, quadrature: SpectralQuadrature, rays: Any, moments: bool) -> tuple[list, list, list]:
    """(temperatures, band radiances, distances) per band: one march of each volume (with the first moment where
    ``moments``; else the distances are an empty list), composed front to back, weighted by the quadrature."""
    import drjit as dr
    import mitsuba as mi

    from pyrosynth.sim.mitsuba.plugins.emissive_grid import front_transmittances

    volumes = getattr(mscene.integrator(), "volumes", [])
    lams = [float(x) for x in quadrature.wavelengths]
    n = len(lams)
    si = mscene.ray_intersect(rays)
    t_hit = dr.select(si.is_valid(), si.t, dr.inf)
    march = "march_moments" if moments else "march_weighted"
    parts = [getattr(v, march)(rays, t_hit, lams, True) for v in volumes]
    sums = [[mi.Float(0.0) for _ in range(n)] for _ in range(3 if moments else 2)]  # L, LT (, LS)
    for part, front in zip(parts, front_transmittances(parts, n)):
        for acc, own in zip(sums, (part[0], *part[3:])):
            for i in range(n):
                acc[i] += front[i] * own[i]
    temps, bands, dists = [], [], []
    for k in range(quadrature.weights.shape[0]):
        num = [mi.Float(0.0) for _ in sums[1:]]
        den = mi.Float(0.0)
        for i in np.nonzero(quadrature.weights[k])[0]:
            w = float(quadrature.weights[k, i])
            num = [dr.fma(acc[int(i)], w, x) for acc, x in zip(sums[1:], num)]
            den = dr.fma(sums[0][int(i)], w, den)
        safe = dr.select(den > 0, den, 1.0)
        temps.append(dr.select(den > 0, num[0] / safe, dr.nan))
        if moments:
            dists.append(dr.select(den > 0, num[1] / safe, dr.nan))
        bands.append(den)
    return temps, bands, dists


def los_depth(mscene: Any, quadrature: SpectralQuadrature, rays: Any) -> list:
    """Emission-weighted distance s̄ [m] along ``rays`` of the band radiance the volumes send to the origin, per
    band (NaN where no gas emits): the third list of :func:`los_truth`."""
    return los_truth(mscene, quadrature, rays)[2]


def render_los_truth(
    mscene: Any,
    quadrature: SpectralQuadrature,
    sensor_index: int = 0,
    *,
    centre: Any = None,
    axis: Any = None,
) -> dict[str, np.ndarray]:
    """Per-pixel line-of-sight truth of one sensor, on the rays of :func:`render_los_temperature`.

    Parameters
    ----------
    centre, axis : (3,) array_like   The camera's centre C [m] and optical axis a (unit, world frame); default
                                     the sensor's ``to_world`` (local origin, local +z).

    Returns
    -------
    dict  float32 arrays: ``temperature`` (rows, cols, n_bands) [K], ``depth`` (rows, cols, n_bands) [m] (the
          emission-weighted (p − C)·a), ``band_radiance`` (rows, cols, n_bands) [W m⁻² sr⁻¹] of the volumes; NaN
          (radiance 0) where no gas emits, the ray is invalid or the band radiance is below :data:`LOS_FLOOR` of the
          band's peak.
    """
    import mitsuba as mi

    sensor = mscene.sensors()[sensor_index]
    if centre is None or axis is None:
        M = np.array(sensor.world_transform().matrix, dtype=np.float64).reshape(4, 4)
        centre = M[:3, 3] if centre is None else centre
        axis = M[:3, 2] if axis is None else axis
    C = np.asarray(centre, dtype=np.float64)
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    out = _render_rays(
        mscene,
        sensor,
        lambda ray: _truth_on_rays(mscene, quadrature, ray, C, a),
        quadrature.weights.shape[0],
        mi,
    )
    L = out["band_radiance"]
    peak = np.max(L, axis=(0, 1), initial=0.0).astype(np.float64)
    faint = L < LOS_FLOOR * peak  # broadcast over the bands (compared in float64)
    L[faint] = 0.0
    for key in ("temperature", "depth"):
        out[key][faint] = np.nan
    return out


def _truth_on_rays(mscene: Any, quadrature: SpectralQuadrature, ray: Any, C: np.ndarray, a: np.ndarray):
    import drjit as dr

    t, b, s_bar = los_truth(mscene, quadrature, ray)
    offset = (ray.o.x - float(C[0])) * float(a[0]) + (ray.o.y - float(C[1])) * float(a[1])
    offset = offset + (ray.o.z - float(C[2])) * float(a[2])
    cos = ray.d.x * float(a[0]) + ray.d.y * float(a[1]) + ray.d.z * float(a[2])
    z = [dr.fma(s, cos, offset) for s in s_bar]
    return {"temperature": t, "band_radiance": b, "depth": z}


def _pixel_ray_blocks(sensor: Any, block_pixels: int, mi: Any) -> Iterator[tuple[int, int, Any, Any]]:
    """Each pixel's ray, in blocks of whole rows of about ``block_pixels``: ``(first row, rows, ray, valid)``.

    The plenoptic sensor's ``principal_ray(film_pos)`` (``valid``: the ray passes the stop), else the ray through the
    pixel centre and the centre of the sensor's aperture domain (``valid`` None)."""
    import drjit as dr

    cols, rows = (int(v) for v in sensor.film().size())
    rows_per_block = max(1, block_pixels // cols)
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
        yield r0, nr, ray, valid


def _render_rays(mscene: Any, sensor: Any, trace: Any, n_bands: int, mi: Any) -> dict[str, np.ndarray]:
    """``trace(rays) -> {name: [per-band Float]}`` on each pixel's ray (principal ray, or the pixel centre's)."""

    cols, rows = (int(v) for v in sensor.film().size())
    out: dict[str, np.ndarray] = {}
    for r0, nr, ray, valid in _pixel_ray_blocks(sensor, 1 << 20, mi):
        res = trace(ray)
        invalid = None if valid is None else ~np.asarray(valid, dtype=bool).reshape(nr, cols)
        for name, per_band in res.items():
            if name not in out:  # allocated once, float32 (what the renderer computes), each band's plane contiguous
                planes = np.full((n_bands, rows, cols), 0.0 if name == "band_radiance" else np.nan, np.float32)
                out[name] = np.moveaxis(planes, 0, -1)  # a (rows, cols, n_bands) view: [..., k] needs no copy
            arr = out[name]
            for k in range(n_bands):
                arr[r0 : r0 + nr, :, k] = np.asarray(per_band[k], dtype=np.float32).reshape(nr, cols)
            if invalid is not None:
                arr[r0 : r0 + nr][invalid] = 0.0 if name == "band_radiance" else np.nan
    return out


def write_los_truth(context: Any) -> str:
    """Write ``los_truth.exr`` for the camera of a :class:`pyrosynth.validation.jobs.render.ProductContext` (a
    scene with volumes); returns its name.  Channels per band b: ``temperature_<b>`` [K], ``depth_<b>`` [m],
    ``band_radiance_<b>`` [W m⁻² sr⁻¹] (float32; NaN / 0 where the pixel's ray meets no emitting gas)."""
    from pyrosynth.sim.io.exr import write_exr

    truth = render_los_truth(context.mitsuba_scene, context.quadrature, context.sensor_index)
    names = list(context.camera.bands.names)
    channels: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for key, unit in (("temperature", "K"), ("depth", "m"), ("band_radiance", "W m^-2 sr^-1")):
        for k, b in enumerate(names):
            channels[f"{key}_{b}"] = truth[key][..., k]  # float32, contiguous: written without a copy
            units[f"{key}_{b}"] = unit
    principal = hasattr(context.mitsuba_scene.sensors()[context.sensor_index], "principal_ray")
    header = {
        "camera": context.camera.name,
        "scene": context.scene.name,
        "quantity": "emission-weighted line-of-sight truth of the volumes, per band",
        "units": units,
        "rays": "each pixel's principal ray (NaN where it misses the stop)" if principal else "pixel-centre rays",
        "definition": "temperature_<b>: sum_i W_bi int j_i e^-tau_i T ds / sum_i W_bi int j_i e^-tau_i ds "
        "(j_i = kappa_i B_i(T)); depth_<b>: the same average of (p - C).a, the emitting point's depth along the "
        "optical axis a from the camera centre C [m]; band_radiance_<b>: the volumes' band radiance reaching the "
        "camera along the ray (surfaces excluded); NaN (0) where no gas emits",
        "depth_method": "first moment int s j_i e^-tau_i ds accumulated in the radiance's own march",
        "floor": f"pixels below {LOS_FLOOR:g} of the band's peak band radiance count as no gas",
    }
    write_exr(context.folder / "los_truth.exr", channels, header)
    return "los_truth.exr"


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
    import mitsuba as mi

    sensor = mscene.sensors()[sensor_index]
    cols, rows = (int(v) for v in sensor.film().size())
    n_bands = quadrature.weights.shape[0]
    temps = np.full((rows, cols, n_bands), np.nan)
    rad = np.zeros((rows, cols, n_bands))
    for r0, nr, ray, valid in _pixel_ray_blocks(sensor, 1 << 20, mi):
        t, b = los_temperature(mscene, quadrature, ray)
        for k in range(n_bands):
            temps[r0 : r0 + nr, :, k] = np.asarray(t[k], dtype=np.float64).reshape(nr, cols)
            rad[r0 : r0 + nr, :, k] = np.asarray(b[k], dtype=np.float64).reshape(nr, cols)
        if valid is not None:
            invalid = ~np.asarray(valid, dtype=bool).reshape(nr, cols)
            temps[r0 : r0 + nr][invalid] = np.nan
            rad[r0 : r0 + nr][invalid] = 0.0
    return temps, rad
