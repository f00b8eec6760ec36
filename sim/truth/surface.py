"""Per-pixel ground truth of the surfaces a camera sees, from its pixel-centre rays.

For every pixel the camera's own Mitsuba sensor gives the ray through the pixel centre
(film position ((c + ½)/cols, (r + ½)/rows), aperture centre), so distortion and any other
sensor geometry are included; ``scene.ray_intersect`` finds the first surface (volumes are
transparent here: ground truth is for surfaces).  Channels (float32 unless stated; NaN where
the ray hits nothing, and for the emission quantities where the surface is at 0 K):

=============================  ======  ====================================================
``depth``                       m      (p − C)·a, C the centre of projection, a the optical axis
``point_x/y/z``                 m      hit point p, world frame
``normal_x/y/z``                -      unit geometric normal n at p, world frame, facing the camera
``observation_angle_deg``       deg    θ = arccos(n·(−d)), d the unit ray direction
``temperature``                 K      true surface temperature T(u, v) (uniform or temperature map)
``emissivity_<band>``           -      ε_b = ∫ ε(λ, θ) B(λ, T) S dλ / ∫ B(λ, T) S dλ (Planck-weighted)
``radiance_temperature_<band>`` K      T_R with ∫ B(λ, T_R) S dλ = ∫ ε(λ, θ) B(λ, T) S dλ
``object_id``                   -      uint32: 1 + index of the plate in the scene, 0 = nothing
=============================  ======  ====================================================

T_R is the band radiance temperature of the surface's *own emission* (the stereo-NIR paper's
eq. 1 integrated over the band); reflections of other surfaces are not in it.  The band
integrals are composite Gauss–Legendre on the response table (:func:`_band_emissivity`),
independent of the render's quadrature.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from pyrosynth.sim.physics import radiometry
from pyrosynth.sim.physics.emissivity import directional_emissivity
from pyrosynth.sim.physics.spectral import BandSet

__all__ = [
    "pixel_centre_rays",
    "surface_ground_truth",
    "write_ground_truth",
]

#: Grid of cosθ and of 1/T on which the band emissivity is tabulated before spline interpolation [-].
_COS_NODES, _INV_T_NODES = 257, 65


def pixel_centre_rays(sensor: Any, resolution: tuple[int, int]) -> tuple[Any, NDArray[np.float64], NDArray[np.float64]]:
    """The Mitsuba rays through the pixel centres of ``sensor``, and their origins and directions [m], [-].

    A sensor with ``principal_ray`` (the plenoptic camera) gives each pixel's principal ray; pinhole
    and distorted-pinhole sensors their ray through the pixel centre.

    Returns
    -------
    (mitsuba.Ray3f, ndarray (rows·cols, 3), ndarray (rows·cols, 3))  rows outer, columns inner.
    """
    import drjit as dr
    import mitsuba as mi

    cols, rows = resolution
    idx = dr.arange(mi.UInt32, cols * rows)
    film = mi.Point2f((mi.Float(idx % cols) + 0.5) / cols, (mi.Float(idx // cols) + 0.5) / rows)
    centre = mi.Point2f(0.5, 0.5)
    principal = getattr(sensor, "principal_ray", None)  # plenoptic: through the microlens centre
    geometric = getattr(sensor, "sample_ray_geometric", None)
    if principal is not None:
        ray, _ = principal(film)
    elif geometric is not None:
        ray, _ = geometric(film, centre)
    else:
        ray, _ = sensor.sample_ray(0.0, 0.5, film, centre)
        ray = mi.Ray3f(ray)
    return ray, _rows3(ray.o), _rows3(ray.d)


def _rows3(v: Any) -> NDArray[np.float64]:
    """A Dr.Jit 3-vector array as an (n, 3) float64 array."""
    return np.asarray(v, dtype=np.float64).reshape(3, -1).T


def _camera_frame(sensor: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centre of projection [m] and unit optical axis [-] of a sensor whose local +z looks forward."""
    M = np.asarray(sensor.world_transform().matrix, dtype=np.float64)[..., 0]
    axis = M[:3, 2] / np.linalg.norm(M[:3, 2])
    return M[:3, 3], axis


def _band_emissivity(material: Any, channel: Any, cos: NDArray, T: NDArray) -> tuple[NDArray, NDArray]:
    """Band emissivity ε_b [-] and emitted band radiance ∫ ε B S dλ [W m⁻² sr⁻¹] per pixel.

    The band integral uses 4-point Gauss–Legendre on every interval of the response table
    (exact for S piecewise linear; ~1e-8 even across kinks of tabulated n, k).  It is
    separable, Σᵢ wᵢ ε(λᵢ, cosθ) B(λᵢ, T), so ε is tabulated once on a grid of cosθ (and the
    Planck weights on a grid of 1/T for temperature maps) and the smooth ratio ε_b is
    interpolated by cubic splines (error < 1e-9 on 257 × 65 nodes).
    """
    from scipy.interpolate import CubicSpline, RectBivariateSpline

    x, w = radiometry.band_nodes(channel.wavelength, channel.response)
    cos_grid = np.linspace(0.0, 1.0, _COS_NODES)
    E = directional_emissivity(material, x[None, :], cos_grid[:, None])  # (n_cos, n_λ)
    t_lo, t_hi = float(T.min()), float(T.max())
    if t_hi - t_lo <= 1e-9 * t_hi:
        Bw = w * radiometry.planck_radiance(x, t_hi)
        eps = CubicSpline(cos_grid, (E @ Bw) / Bw.sum())(cos)
        return eps, eps * Bw.sum()
    inv_T = np.linspace(1.0 / t_hi, 1.0 / t_lo, _INV_T_NODES)
    Bw = w[None, :] * radiometry.planck_radiance(x[None, :], 1.0 / inv_T[:, None])  # (n_T, n_λ)
    den = Bw.sum(axis=1)
    eps = RectBivariateSpline(cos_grid, inv_T, (E @ Bw.T) / den[None, :], kx=3, ky=3).ev(cos, 1.0 / T)
    return eps, eps * np.exp(CubicSpline(inv_T, np.log(den))(1.0 / T))


def surface_ground_truth(
    mitsuba_scene: Any, sensor_index: int, resolution: tuple[int, int], plates: tuple, bands: BandSet
) -> tuple[dict[str, NDArray], dict[str, Any]]:
    """Ground-truth channels (name → (rows, cols) array) and their header for one sensor.

    Parameters
    ----------
    mitsuba_scene : mitsuba.Scene  Loaded from :func:`pyrosynth.sim.mitsuba.scene.mitsuba_scene_dict` (shape ids = plate names).
    sensor_index : int             Which sensor.
    resolution : (cols, rows)      Image size [px].
    plates : tuple of Plate        The world's plates, in scene order (materials, object ids).
    bands : BandSet                The camera's bands.
    """
    import drjit as dr
    import mitsuba as mi

    cols, rows = resolution
    sensor = mitsuba_scene.sensors()[sensor_index]
    ray, o, d = pixel_centre_rays(sensor, resolution)
    si = mitsuba_scene.ray_intersect(ray)
    valid = np.asarray(si.is_valid(), dtype=bool)
    p, n = _rows3(si.p), _rows3(si.n)
    rid = np.asarray(dr.reinterpret_array(mi.UInt32, si.shape), dtype=np.int64)
    by_name = {pl.name: i for i, pl in enumerate(plates)}
    object_id = np.zeros(valid.size, np.uint32)
    T_dr = mi.Float(np.nan)
    for shape in mitsuba_scene.shapes():
        sid = int(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(shape))[0])
        mask = valid & (rid == sid)
        if shape.id() in by_name:
            object_id[mask] = by_name[shape.id()] + 1
        em = shape.emitter()
        hit_shape = mi.Bool(mask)
        if em is not None and hasattr(em, "temperature_at"):
            T_dr = dr.select(hit_shape, em.temperature_at(si.uv), T_dr)
        else:
            T_dr = dr.select(hit_shape, 0.0, T_dr)
    temperature = np.asarray(T_dr, dtype=np.float64)
    temperature = np.where(valid, temperature, np.nan)

    cam_centre, axis = _camera_frame(sensor)
    depth = np.where(valid, (p - cam_centre) @ axis, np.nan)
    cos = np.einsum("ij,ij->i", n, -d)
    n = np.where(cos[:, None] < 0, -n, n)
    cos = np.abs(cos)
    theta = np.where(valid, np.degrees(np.arccos(np.clip(cos, 0.0, 1.0))), np.nan)

    inverters = [radiometry.BandInverter(wavelength=ch.wavelength, response=ch.response) for ch in bands.channels]
    lo_L = bands.band_radiance(inverters[0].t_min * (1 + 1e-9))
    hi_L = bands.band_radiance(inverters[0].t_max * (1 - 1e-9))
    eps_b = np.full((valid.size, len(bands)), np.nan)
    t_rad = np.full((valid.size, len(bands)), np.nan)
    for i, plate in enumerate(plates):
        j = np.nonzero((object_id == i + 1) & (temperature > 0))[0]
        if j.size == 0:
            continue
        for k, ch in enumerate(bands.channels):
            eps_b[j, k], num = _band_emissivity(plate.material, ch, cos[j], temperature[j])
            ok = (num > lo_L[k]) & (num < hi_L[k])
            t_rad[j[ok], k] = inverters[k](num[ok])

    def img(a: NDArray) -> NDArray[np.float32]:
        return a.reshape(rows, cols).astype(np.float32)

    channels: dict[str, NDArray] = {"depth": img(depth)}
    units = {"depth": "m"}
    for k, axis_name in enumerate("xyz"):
        channels[f"point_{axis_name}"] = img(np.where(valid, p[:, k], np.nan))
        channels[f"normal_{axis_name}"] = img(np.where(valid, n[:, k], np.nan))
        units[f"point_{axis_name}"] = "m"
        units[f"normal_{axis_name}"] = "-"
    channels["observation_angle_deg"] = img(theta)
    channels["temperature"] = img(temperature)
    units.update(observation_angle_deg="deg", temperature="K")
    for k, name in enumerate(bands.names):
        channels[f"emissivity_{name}"] = img(eps_b[:, k])
        channels[f"radiance_temperature_{name}"] = img(t_rad[:, k])
        units[f"emissivity_{name}"] = "-"
        units[f"radiance_temperature_{name}"] = "K"
    channels["object_id"] = object_id.reshape(rows, cols)
    units["object_id"] = "- (uint32; 1 + plate index; 0 = no plate: nothing, or a calibration target)"
    header = {
        "quantity": "per-pixel surface ground truth from pixel-centre rays",
        "units": units,
        "object_ids": {str(i + 1): pl.name for i, pl in enumerate(plates)},
        "definitions": {
            "depth": "(p - C) . optical_axis, world frame [m]",
            "normal": "geometric normal at p facing the camera, world frame",
            "observation_angle_deg": "arccos(n . (-d)), d unit pixel-centre ray direction",
            "emissivity": "band emissivity, Planck-weighted at the true T: int eps B S / int B S",
            "radiance_temperature": "band radiance temperature of the surface's own emission (no reflections)",
            "nan": "no surface (or a surface at 0 K for the emission quantities)",
        },
        "camera_centre_m": cam_centre.tolist(),
        "optical_axis": axis.tolist(),
        "band_integral": "4-point Gauss-Legendre on every response-table interval; splines in cos(theta), 1/T",
    }
    return channels, header


def write_ground_truth(context: Any) -> str:
    """Write ``ground_truth.exr`` for the camera of a :class:`pyrosynth.validation.jobs.render.ProductContext`; returns its name."""
    from pyrosynth.sim.io.exr import write_exr

    cam = context.camera
    channels, header = surface_ground_truth(
        context.mitsuba_scene, context.sensor_index, cam.resolution, context.scene.world.plates, cam.bands
    )
    header["camera"] = cam.name
    write_exr(context.folder / "ground_truth.exr", channels, header)
    return "ground_truth.exr"
