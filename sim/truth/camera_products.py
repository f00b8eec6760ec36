"""Products every camera with a sensor model writes next to ``radiance.exr``: raw frames, sensor truth, ground truth.

``raw.exr``
    The digital numbers of one exposure of the camera's sensor (:mod:`pyrosynth.sim.sensor.model`), stored as
    **uint32 DN**: one channel per band (``NIR``; ``R``, ``G``, ``B``), or one channel ``raw``
    holding the Bayer mosaic (pattern in the header).  Header: camera, integration time [s],
    gain [DN/e⁻], bit depth, offset [DN], the scene seed, the full sensor record, the noise
    seed (entropy and spawn key), electrons per unit band radiance.
``sensor_truth.exr``
    The fixed pattern that made it (for validating calibration methods, never for ``recon``):
    ``defect`` (uint32: 0 good, 1 dead, 2 stuck), ``dark_current`` [e⁻/s], ``prnu`` [-],
    ``striping`` [e⁻] (column offset at this integration time, repeated down the rows).
``ground_truth.exr``
    :mod:`pyrosynth.sim.truth.surface`.
``los_truth.exr``
    Every camera of a scene with volumes (pinhole, OpenCV, plenoptic): per band the emission-weighted
    line-of-sight temperature and depth and the volumes' band radiance (:func:`pyrosynth.sim.truth.volume.write_los_truth`).
``preview.png``
    8-bit sRGB tone-mapped radiance (bands R, G, B as colour, else the first band as grey), 99.5th percentile =
    white (:func:`write_preview`; a plenoptic camera writes its own, with its other products).

Noise seed: the temporal noise of camera number i (in scene order) of a scene with seed s is
``numpy.random.SeedSequence(s, spawn_key=(i, RAW_STREAM))`` — independent of the render's
Monte Carlo stream (``spawn_key=(i, block)``) and of every other camera.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pyrosynth.sim.io.exr import write_exr
from pyrosynth.sim.sensor.model import SensorModel

__all__ = [
    "write_camera_products",
    "write_preview",
    "write_raw",
    "raw_record",
    "sensor_truth_record",
    "raw_seed",
    "RAW_STREAM",
]

#: spawn_key word of the raw-frame noise stream (the render's streams use block numbers) [-].
RAW_STREAM = 0x72617700


def raw_seed(scene_seed: int, camera_index: int, *more: int) -> np.random.SeedSequence:
    """The seed sequence of a camera's raw-frame noise (``more``: e.g. shot and frame of a session)."""
    return np.random.SeedSequence(scene_seed, spawn_key=(camera_index, RAW_STREAM, *more))


def raw_record(
    camera: Any,
    sensor: SensorModel,
    radiance: Any,
    seed: np.random.SeedSequence,
    extra_header: dict[str, Any] | None = None,
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Channels and header of one raw frame of ``camera`` exposed to ``radiance`` [W m⁻² sr⁻¹] with noise ``seed``."""
    dn = sensor.expose(radiance, camera.bands, rng=np.random.default_rng(seed))
    channels = {"raw": dn} if dn.ndim == 2 else {b: dn[..., k] for k, b in enumerate(camera.bands.names)}
    header = {
        "camera": camera.name,
        "quantity": "raw digital numbers",
        "unit": "DN",
        "dtype": "uint32",
        "channels": list(channels),
        "bayer": sensor.bayer,
        "bayer_sites": (
            "(even row, even col) R, (even, odd) and (odd, even) G, (odd, odd) B" if sensor.bayer == "RGGB" else None
        ),
        "integration_time_s": sensor.integration_time,
        "gain_dn_per_electron": sensor.gain,
        "bit_depth": sensor.bit_depth,
        "offset_dn": sensor.offset,
        "noise_seed": {
            "entropy": int(seed.entropy),
            "spawn_key": [int(k) for k in seed.spawn_key],
            "rule": "numpy.random.SeedSequence(entropy, spawn_key=spawn_key)",
        },
        "fixed_pattern_seed": sensor.fixed_pattern_seed,
        "electrons_per_band_radiance": dict(
            zip(camera.bands.names, sensor.electrons_per_band_radiance(camera.bands).tolist())
        ),
        "sensor": sensor.to_dict(),
        **(extra_header or {}),
    }
    return channels, header


def write_raw(context: Any, sensor: SensorModel) -> str:
    """Expose ``sensor`` to ``context.radiance`` and write ``raw.exr``; returns the file name."""
    seed = raw_seed(context.scene.seed, context.sensor_index)
    channels, header = raw_record(
        context.camera,
        sensor,
        context.radiance,
        seed,
        {"seed": context.scene.seed, "camera_index": context.sensor_index},
    )
    write_exr(context.folder / "raw.exr", channels, header)
    return "raw.exr"


def sensor_truth_record(camera: Any, sensor: SensorModel, shape: tuple[int, int]) -> tuple[dict, dict]:
    """Channels and header of ``sensor_truth.exr`` for an image of ``shape`` = (rows, cols) [px]."""
    rows, cols = shape
    fp = sensor.fixed_pattern((rows, cols))
    channels = {
        "defect": fp.defects.astype(np.uint32),
        "dark_current": fp.dark_current,
        "prnu": fp.prnu,
        "striping": np.broadcast_to(fp.column * np.float32(sensor.striping_amplitude()), (rows, cols)),
    }
    header = {
        "camera": camera.name,
        "quantity": "fixed-pattern truth of the sensor (not for reconstruction)",
        "units": {
            "defect": "0 good, 1 dead, 2 stuck (uint32)",
            "dark_current": "e-/s",
            "prnu": "-",
            "striping": "e- (column offset at this integration time)",
        },
        "fixed_pattern_seed": sensor.fixed_pattern_seed,
        "integration_time_s": sensor.integration_time,
    }
    return channels, header


def _write_sensor_truth(context: Any, sensor: SensorModel) -> str:
    channels, header = sensor_truth_record(context.camera, sensor, context.radiance.shape[:2])
    write_exr(context.folder / "sensor_truth.exr", channels, header)
    return "sensor_truth.exr"


def write_preview(context: Any) -> str:
    """Write ``preview.png`` of ``context.radiance``; returns its name."""
    from pyrosynth.sim.io.png import tone_map, write_png

    img = np.asarray(context.radiance)
    names = list(context.camera.bands.names)
    rgb = np.stack([img[..., names.index(c)] for c in "RGB"], axis=-1) if set("RGB") <= set(names) else img[..., 0]
    write_png(context.folder / "preview.png", tone_map(rgb))
    return "preview.png"


def write_camera_products(
    context: Any, *, sensor: SensorModel | None, ground_truth: bool, preview: bool = True
) -> list[str]:
    """Write ``raw.exr`` and ``sensor_truth.exr`` (with a sensor), ``ground_truth.exr`` (when asked),
    ``los_truth.exr`` (a scene with volumes) and ``preview.png`` (``preview``)."""
    files = []
    if sensor is not None:
        files += [write_raw(context, sensor), _write_sensor_truth(context, sensor)]
    if ground_truth:
        from pyrosynth.sim.truth.surface import write_ground_truth

        files.append(write_ground_truth(context))
    if context.scene.world.volumes:
        from pyrosynth.sim.truth.volume import write_los_truth

        files.append(write_los_truth(context))
    if preview:
        files.append(write_preview(context))
    return files
