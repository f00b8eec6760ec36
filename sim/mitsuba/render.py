"""Render band-radiance images with the ``thermal_transfer`` integrator and deterministic spectral quadrature.

The render loop is ours rather than Mitsuba's film pipeline so that a camera can
record any number of bands with no wavelength noise, large sensors render in
blocks of bounded memory, and results are bit-reproducible for a seed on CPU.
Each pixel receives ``spp`` rays through uniformly jittered positions inside its
area (a box-filtered pixel, i.e. the pixel integrates irradiance over its area);
the sum over a pixel's samples is a sequential ``dr.block_sum``, so the order of
floating-point additions never depends on threads.  The random numbers come in sampling
blocks of rows (:data:`BLOCK_LANES` rays, each block's own seed); :data:`LAUNCH_BLOCKS` of
them are traced in one kernel launch by :class:`~pyrosynth.sim.mitsuba.sampling.BlockSampler`, which draws each block's
numbers as Mitsuba's ``independent`` sampler seeded for that block would, so the image does
not depend on how many blocks share a launch.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pyrosynth.scenes.checks import number
from pyrosynth.sim.mitsuba import sampling
from pyrosynth.sim.physics.spectral import SpectralQuadrature

__all__ = ["render_bands", "BLOCK_LANES"]

#: Rays of one sampling block [-]: each block's random numbers are Mitsuba's independent sampler seeded with the
#: block's own seed (so the same seed gives the same image whatever
#: :data:`pyrosynth.sim.mitsuba.sampling.LAUNCH_BLOCKS` is).
BLOCK_LANES = 1 << 20


def _seed32(seed: int, *words: int) -> int:
    return int(np.random.SeedSequence(seed, spawn_key=tuple(words)).generate_state(1, np.uint32)[0])


def render_bands(
    scene: Any,
    quadrature: SpectralQuadrature,
    *,
    spp: int,
    seed: int = 0,
    sensor_index: int = 0,
    block_lanes: int = BLOCK_LANES,
    jitter: bool = True,
) -> np.ndarray:
    """Band-radiance image of one sensor of a Mitsuba scene whose integrator is ``thermal_transfer``.

    Parameters
    ----------
    scene : mitsuba.Scene          Scene loaded with the ``thermal_transfer`` integrator.
    quadrature : SpectralQuadrature  The camera's bands and their wavelength nodes.
    spp : int                      Rays per pixel [-], >= 1.
    seed : int                     Seed; the same seed gives the same image on CPU variants.
    sensor_index : int             Which of ``scene.sensors()`` to render.
    block_lanes : int              Rays of one sampling block [-] (whole rows, at least one); a kernel launch traces
                                   up to :data:`~pyrosynth.sim.mitsuba.sampling.LAUNCH_BLOCKS` blocks.
    jitter : bool                  Jitter sample positions over the pixel area (box filter, default);
                                   False puts every sample at the pixel centre (point sampling).

    Returns
    -------
    ndarray of shape (rows, cols, n_bands), float64
        Pixel-averaged band radiance [W m⁻² sr⁻¹], multiplied by the sensor's
        geometric ray weight (1 for pinhole cameras; transmission and vignetting for
        the plenoptic sensor).
    """
    import drjit as dr
    import mitsuba as mi

    from pyrosynth.sim.mitsuba.plugins import CLASSES

    number(spp, "spp", "samples per pixel", integer=True, low=1)
    integrator = scene.integrator()
    if not isinstance(integrator, CLASSES["integrator"]):
        raise ValueError("render_bands needs a scene whose integrator is 'thermal_transfer'")
    sensors = scene.sensors()
    if not 0 <= sensor_index < len(sensors):
        raise ValueError(f"sensor_index {sensor_index} out of range: the scene has {len(sensors)} sensors")
    sensor = sensors[sensor_index]
    cols, rows = (int(v) for v in sensor.film().size())
    n_bands = quadrature.weights.shape[0]
    geometric = getattr(sensor, "sample_ray_geometric", None)

    image = np.zeros((rows, cols, n_bands), dtype=np.float64)
    for r0, nr, sampler in sampling.launches(rows, cols, spp, block_lanes, lambda b: _seed32(seed, sensor_index, b)):
        idx = dr.arange(mi.UInt32, nr * cols * spp)
        pix = idx // spp
        x = mi.Float(pix % cols)
        y = mi.Float(pix // cols) + dr.opaque(mi.Float, r0)
        offset = sampler.next_2d() if jitter else mi.Point2f(0.5, 0.5)
        film_pos = mi.Point2f((x + offset.x) / cols, (y + offset.y) / rows)
        aperture = sampler.next_2d()
        if geometric is not None:
            ray, weight = geometric(film_pos, aperture)
            active = weight > 0.0  # blocked rays (weight 0) are not traced
        else:
            ray, _ = sensor.sample_ray(0.0, 0.5, film_pos, aperture)
            weight, active = (
                1.0,
                True,
            )  # stock pinhole/thin-lens sensors: their weight is the wavelength sampling weight
        bands = integrator.band_radiance(scene, sampler, ray, quadrature, active)
        sums = [dr.block_sum(b * weight, spp) for b in bands]
        dr.eval(*sums)
        for k, s in enumerate(sums):
            image[r0 : r0 + nr, :, k] = np.asarray(s, dtype=np.float64).reshape(nr, cols) / spp
    return image
