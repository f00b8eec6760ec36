"""Shared machinery of the validation cases: scenes from presets, rendering, exposure, lab frames.

The cases render with ``sim`` in memory, expose the band radiance through each camera's
sensor model, and hand ``recon`` only the digital numbers and the settings a lab chose.
:class:`StageTimer` books the seconds of each stage (render, sensor, recon, scoring).
"""

from __future__ import annotations

import contextlib
import copy
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.recon.lab_data import Frame
from pyrosynth.recon.preprocessing import demosaic_bilinear
from pyrosynth.scenes.checks import number
from pyrosynth.scenes.resources import preset_path
from pyrosynth.scenes.scene_file import read_toml
from pyrosynth.sim.mitsuba.scene import Scene, SceneSeries, mitsuba_scene_dict, parse_scene, parse_series

__all__ = [
    "StageTimer",
    "shared_renders",
    "load_doc",
    "set_path",
    "with_cameras",
    "build",
    "render",
    "expose",
    "lab_frame",
    "disc_roi",
    "radiance_of_blackbody",
    "auto_exposure",
    "LONGEST_EXPOSURE_S",
]

#: The longest exposure a case's lab sets [s] (auto-exposure and the exposure for a level stop there).
LONGEST_EXPOSURE_S = 10.0


class StageTimer:
    """Seconds per stage, accumulated with ``with timer("render"): ...``, and the case's seed.

    ``seed`` (the case parameter ``seed``, default 0) enters every render and exposure of the
    case, so that ablations can repeat a case over independent noise realisations.
    """

    def __init__(self, seed: int = 0) -> None:
        number(seed, "case seed", "-", integer=True, low=0)
        self.seconds: dict[str, float] = {}
        self.seed = seed

    @contextlib.contextmanager
    def __call__(self, stage: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[stage] = self.seconds.get(stage, 0.0) + time.perf_counter() - t0


def load_doc(ref: str) -> tuple[dict[str, Any], Path]:
    """A scene document by ``"preset:<name>"`` or path, and the folder its relative paths start from."""
    path = preset_path(ref[7:]) if ref.startswith("preset:") else Path(ref)
    return read_toml(path, "scene file"), path.parent


def set_path(doc: dict[str, Any], key: str, value: Any) -> None:
    """Set a dotted path (``target.cavity.setpoint_degC``; array tables picked by name) in a document."""
    parts = key.split(".")
    node: Any = doc
    for part in parts[:-1]:
        if isinstance(node, list):
            node = next(t for t in node if t.get("name") == part)
        else:
            node = node[part]
    node[parts[-1]] = value


def with_cameras(
    doc: dict[str, Any], cameras: list[dict[str, Any]], render: dict[str, Any] | None = None
) -> dict[str, Any]:
    """A copy of ``doc`` whose cameras are ``cameras`` (rigs removed) and whose [render] is updated."""
    out = copy.deepcopy(doc)
    out.pop("rig", None)
    out.pop("series", None)
    out["camera"] = copy.deepcopy(cameras)
    if render:
        out.setdefault("render", {}).update(render)
    return out


def build(doc: dict[str, Any], base_dir: Path) -> Scene:
    """A validated scene from a document (a series document is refused here)."""
    if "series" in doc:
        raise ValueError("build() takes a single scene; expand the series first")
    return parse_scene(doc, base_dir)


def build_series(doc: dict[str, Any], base_dir: Path) -> SceneSeries:
    """The members of a series document."""
    return parse_series(doc, base_dir)


_SHARED: dict[str, tuple[Any, dict[str, np.ndarray]]] | None = None


@contextlib.contextmanager
def shared_renders() -> Iterator[None]:
    """Inside this block :func:`render` renders each distinct scene once: a case's lab-knowledge run and its
    oracle run see the very same radiance (what the lab knows changes nothing in the world)."""
    global _SHARED
    before, _SHARED = _SHARED, {}
    try:
        yield
    finally:
        _SHARED = before


def _arrays(obj: Any, seen: set[int]) -> Iterator[np.ndarray]:
    """Every numpy array reachable from ``obj`` through dataclass fields, slots, tuples, lists and dicts."""
    import dataclasses

    if id(obj) in seen or obj is None or isinstance(obj, (str, bytes, int, float, bool)):
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        yield obj
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from _arrays(v, seen)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            yield from _arrays(v, seen)
    elif dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            yield from _arrays(getattr(obj, f.name, None), seen)


def _scene_key(scene: Scene, timer: StageTimer) -> str:
    """A digest of everything a render depends on: the resolved scene, every array it holds in full (volumes,
    temperature maps, projector patterns, band tables), the case seed."""
    import hashlib
    import json

    h = hashlib.sha256(json.dumps(scene.to_dict(), sort_keys=True, default=str).encode())
    for a in _arrays((scene.world, scene.cameras), set()):
        h.update(str((a.dtype, a.shape)).encode())
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(str(timer.seed).encode())
    return h.hexdigest()


def render(scene: Scene, timer: StageTimer) -> tuple[Any, dict[str, np.ndarray]]:
    """Render every camera of ``scene``; returns the Mitsuba scene and camera name → band radiance (rows, cols, bands)."""
    if _SHARED is not None:
        key = _scene_key(scene, timer)
        if key not in _SHARED:
            _SHARED[key] = _render(scene, timer)
        mscene, images = _SHARED[key]
        return mscene, {k: v.copy() for k, v in images.items()}
    return _render(scene, timer)


def _render(scene: Scene, timer: StageTimer) -> tuple[Any, dict[str, np.ndarray]]:
    from pyrosynth.sim.mitsuba.render import render_bands
    from pyrosynth.sim.mitsuba.variant import use_variant
    from pyrosynth.validation.jobs.render import band_quadrature

    with timer("render"):
        mi = use_variant(scene.render.variant)
        mscene = mi.load_dict(mitsuba_scene_dict(scene))
        t_range = mscene.integrator().temperature_range(mscene)
        images = {}
        for i, cam in enumerate(scene.cameras):
            quad = band_quadrature(cam.bands, scene.render.nodes_per_band, t_range)
            seed = scene.seed + 1_000_003 * timer.seed
            images[cam.name] = render_bands(mscene, quad, spp=scene.render.spp, seed=seed, sensor_index=i)
    return mscene, images


def expose(
    camera: Any,
    radiance: np.ndarray,
    timer: StageTimer,
    *,
    integration_time: float | None = None,
    seed: int = 0,
    frames: int = 1,
) -> list[np.ndarray]:
    """``frames`` raw frames [DN] of ``camera`` (its sensor model) seeing ``radiance``."""
    sensor = camera.sensor
    if sensor is None:
        raise ValueError(f"camera {camera.name!r} has no sensor model; give it one in the case's camera table")
    if integration_time is not None:
        sensor = sensor.with_overrides(integration_time=float(integration_time))
    with timer("sensor"):
        return [
            sensor.expose(radiance, camera.bands, rng=np.random.SeedSequence(seed, spawn_key=(timer.seed, f)))
            for f in range(frames)
        ]


def lab_frame(
    camera: Any, dn: np.ndarray | list[np.ndarray], integration_time: float, dark: dict[str, np.ndarray] | None = None
) -> Frame:
    """The frame a lab works with: channel images (demosaiced when the sensor has a Bayer mosaic),
    averaged over repeated frames, with the ADC range of the datasheet as saturation level."""
    stack = np.mean(np.stack([np.asarray(d, np.float64) for d in (dn if isinstance(dn, list) else [dn])]), axis=0)
    names = camera.bands.names
    if stack.ndim == 2:  # a mosaic: the lab's camera software demosaics it
        planes = demosaic_bilinear(stack, pattern=camera.sensor.bayer)
        signals = {n: planes[..., k] for k, n in enumerate(names)}
    else:
        signals = {n: stack[..., k] for k, n in enumerate(names)}
    sat = float(camera.sensor.output_max)  # 2^bits − 1 of the delivered frame (8 bit for an 8-bit output mode)
    return Frame(signals=signals, integration_time=integration_time, dark=dark, saturation_dn=sat)


def disc_roi(image: np.ndarray, fraction: float = 0.5) -> np.ndarray:
    """The central part of the brightest blob (a cavity aperture): the pixels above half the image
    maximum that lie within ``fraction`` of the blob's radius around its centroid.  This is what a
    lab marks on its calibration images; on a plenoptic raw image it keeps the inside of the
    micro-images and leaves out the dark gaps between them ("only the grayscale values within the
    pentagon area are read", light-field paper §3)."""
    img = np.nan_to_num(np.asarray(image, float))
    hot = img > 0.5 * img.max()
    if not hot.any():
        raise ValueError("no bright region in the image")
    rr, cc = np.nonzero(hot)
    r0, c0 = rr.mean(), cc.mean()
    radius = np.sqrt(np.ptp(rr) * np.ptp(cc) / 4.0 + 1.0)  # from the blob's extent (gaps inside do not shrink it)
    R, C = np.mgrid[: img.shape[0], : img.shape[1]]
    roi = ((R - r0) ** 2 + (C - c0) ** 2 <= (fraction * radius) ** 2) & hot
    if not roi.any():
        roi[int(round(r0)), int(round(c0))] = True
    return roi


def radiance_of_blackbody(camera: Any, temperature: float, emissivity: float = 1.0) -> float:
    """Band radiance of the camera's first band for a grey body [W m⁻² sr⁻¹] (sim side, for exposure choice)."""
    return float(camera.bands.channels[0].band_radiance(temperature, emissivity))


def auto_exposure(
    cam: Any, image: np.ndarray, timer: StageTimer, level: float, *, preview_time: float | None = None
) -> float:
    """The lab's auto-exposure [s]: a noisy preview frame at the camera's set integration time (or ``preview_time``
    [s]), the 99.9th percentile of its brightest band above the offset scaled to ``level`` of the ADC range (the
    preview shortened 4x while it clips), never longer than :data:`LONGEST_EXPOSURE_S` (10 s).  From a dim preview
    the read noise lifts the percentile, so the time falls short of the level; a second call with the first's time
    as ``preview_time`` lands on it.  In the delivered frame's digital numbers (an 8-bit output mode rescales the
    ADC's range and black level); the rescale assumes a linear response."""
    s = cam.sensor
    if s.response != "linear":
        raise ValueError(
            f"auto-exposure: camera {cam.name!r} has a {s.response!r} response; it scales the time linearly "
            "(give the camera a linear sensor response)"
        )
    scale = s.output_max / s.adc_max
    black = float(s.offset) * scale
    full = float(s.output_max) - black
    t = float(s.integration_time if preview_time is None else preview_time)
    for _ in range(12):
        prev = lab_frame(cam, expose(cam, image, timer, integration_time=t, seed=4, frames=1), t)
        net = max(float(np.percentile(prev.signals[b] - black, 99.9)) for b in cam.bands.names)
        if net < 0.95 * full:
            return float(min(LONGEST_EXPOSURE_S, t * level * full / max(net, 1.0)))
        t /= 4.0
    raise ValueError(f"auto-exposure: the preview still clips at {t:.3g} s")
