"""Files a plenoptic camera writes next to ``radiance.exr`` with every render.

A dataset whose samples share the camera stores ``microlenses.npz`` and ``principal_rays.exr``
(:data:`CAMERA_GEOMETRY_FILES`, which depend on the camera alone) once, in ``DIR/cameras/<camera>/``,
and its samples omit them (``ProductContext.omit``).

=====================  ===================================================================
file                   content
=====================  ===================================================================
``microlenses.npz``    one row per microlens that can light the sensor: ``id``, ``ij``
                       (lattice indices), ``type``, ``focal_length_m``, ``centre_px``
                       (lens centre projected orthogonally onto the sensor, (u, v) [px]),
                       ``micro_image_centre_px`` (white-image micro-image centre,
                       C = M(1 + l_m/L) [px]), ``centre_camera_m``, ``centre_world_m`` [m]
``principal_rays.exr`` per pixel, float32: ``origin.X/Y/Z`` (world, on the main-lens plane
                       [m]), ``direction.X/Y/Z`` (world, unit); uint32: ``valid`` (1 where
                       the ray through the pixel centre and its lens centre passes the
                       stop), ``lens_id`` (row of ``microlenses.npz``; 4294967295 = none)
``depth.exr``          float32 per pixel, from the principal ray's first surface hit (plates;
                       volumes are not surfaces): ``depth`` (camera-frame Z of the hit, along
                       the optical axis from the main lens [m]), ``distance`` (along the ray
                       [m]), ``virtual_depth`` (S_v/l_m of the hit's main-lens image [-]);
                       +inf where there is no hit or the ray is invalid
``white.exr``          channel ``white``: the pixel values a uniform Lambertian field of
                       radiance 1 W m⁻² sr⁻¹ would give [-] (flat field; multiply by a band
                       radiance for that band), same spp and seed as the render
``preview.png``        8-bit sRGB tone-mapped raw image (bands R, G, B as colour, else the
                       first band as grey), 99.5th percentile = white; micro-images visible
=====================  ===================================================================
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.scenes.atomic_write import atomic_path
from pyrosynth.sim.io.exr import write_exr
from pyrosynth.sim.io.png import tone_map, write_png
from pyrosynth.sim.mitsuba.variant import cpu_threads
from pyrosynth.sim.plenoptic.geometry import NO_LENS

__all__ = ["write_products", "write_camera_geometry", "write_microlenses", "PRODUCT_FILES", "CAMERA_GEOMETRY_FILES"]

#: Pixels whose principal rays are computed and traced at once (whole rows) [-].
_TRACE_BLOCK_PIXELS = 1 << 20

PRODUCT_FILES = ("microlenses.npz", "principal_rays.exr", "depth.exr", "white.exr", "preview.png")


def _surface_hits(mitsuba_scene: Any, origin: np.ndarray, direction: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Distance [m] along each ray to the first surface (inf where none or not valid), rays (n, 3)."""
    import drjit as dr
    import mitsuba as mi

    o = mi.Point3f(*(origin[:, k].astype(np.float32) for k in range(3)))
    d = mi.Vector3f(*(direction[:, k].astype(np.float32) for k in range(3)))
    si = mitsuba_scene.ray_intersect(mi.Ray3f(o, d), mi.Bool(valid))
    t = dr.select(si.is_valid(), si.t, dr.inf)
    return np.asarray(t, dtype=np.float64)


#: Products that depend on the camera alone (optics and pose), not on the scene: a dataset whose
#: samples share the camera stores them once (``DIR/cameras/<camera>/``) instead of per sample.
CAMERA_GEOMETRY_FILES = ("microlenses.npz", "principal_rays.exr")

_RAY_NAMES = ("origin.X", "origin.Y", "origin.Z", "direction.X", "direction.Y", "direction.Z")


def _write_microlenses(camera: Any, table: Any, folder: Path) -> None:
    M = camera.to_world()
    with atomic_path(folder / "microlenses.npz") as tmp:
        np.savez_compressed(
            tmp,
            id=np.arange(len(table), dtype=np.int64),
            ij=table.ij,
            type=table.lens_type,
            focal_length_m=table.focal_length,
            centre_px=table.centre_px,
            micro_image_centre_px=table.micro_image_centre_px,
            centre_camera_m=table.centre_camera,
            centre_world_m=table.centre_camera @ M[:3, :3].T + M[:3, 3],
        )


def _write_rays(camera: Any, rays: dict[str, np.ndarray], folder: Path) -> None:
    write_exr(
        folder / "principal_rays.exr",
        rays,
        {
            "camera": camera.name,
            "frame": "world",
            "unit": "m",
            "no_lens": int(NO_LENS),
            "definition": "ray through the pixel centre and the centre of its microlens (nearest micro-image "
            "centre), refracted by the main lens; origin on the main-lens plane",
        },
    )


#: Most blocks :func:`_in_order_ahead` computes at once (each ~0.2 GB at its peak for 1 Mpx of principal rays) [-].
_AHEAD = 4


def _in_order_ahead(f: Callable[[Any], Any], items: list) -> Iterator[Any]:
    """``f(item)`` of each item, in order, computed by one worker thread per thread of :func:`cpu_threads` (at most
    :data:`_AHEAD`), with at most that many results computed or waiting (NumPy releases the interpreter lock in its
    array loops, so the principal rays of the next blocks are computed while the caller traces the current one
    through the Mitsuba scene).  One thread: inline."""
    workers = min(len(items), cpu_threads(), _AHEAD)
    if workers <= 1:
        yield from map(f, items)
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        pending = deque(pool.submit(f, item) for item in items[:workers])
        for item in items[workers:]:
            yield pending.popleft().result()
            pending.append(pool.submit(f, item))
        while pending:
            yield pending.popleft().result()


def _trace(camera: Any, table: Any, mitsuba_scene: Any | None) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Principal-ray channels of every pixel and, with a Mitsuba scene, their depth channels (else empty)."""
    o = camera.optics
    M = camera.to_world()
    cols, rows = o.resolution
    rays = {n: np.empty((rows, cols), np.float32) for n in _RAY_NAMES}
    rays["valid"] = np.empty((rows, cols), np.uint32)
    rays["lens_id"] = np.empty((rows, cols), np.uint32)
    depth = (
        {n: np.empty((rows, cols), np.float32) for n in ("depth", "distance", "virtual_depth")}
        if mitsuba_scene is not None
        else {}
    )
    step = max(1, _TRACE_BLOCK_PIXELS // cols)
    slices = [slice(r0, min(rows, r0 + step)) for r0 in range(0, rows, step)]
    for sl, r in zip(slices, _in_order_ahead(lambda sl: camera.principal_rays(table, sl), slices)):
        for k in range(3):
            rays[_RAY_NAMES[k]][sl] = r["origin"][..., k]
            rays[_RAY_NAMES[3 + k]][sl] = r["direction"][..., k]
        rays["valid"][sl] = r["valid"]
        rays["lens_id"][sl] = np.where(r["lens_id"] >= 0, r["lens_id"], NO_LENS).astype(np.uint32)
        if mitsuba_scene is None:
            continue
        n = r["valid"].size
        t = _surface_hits(
            mitsuba_scene, r["origin"].reshape(n, 3), r["direction"].reshape(n, 3), r["valid"].reshape(n)
        ).reshape(r["valid"].shape)
        z = t * (r["direction"] @ M[:3, 2])  # distance times the direction's camera-frame Z
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            b = o.image_distance(z)
            sv = np.where(np.isfinite(z), (o.L - b) / o.l_m, np.inf)
        depth["depth"][sl], depth["distance"][sl], depth["virtual_depth"][sl] = (
            np.where(np.isfinite(t), z, np.inf),
            t,
            sv,
        )
    return rays, depth


def write_microlenses(camera: Any, folder: str | Path) -> str:
    """Write ``microlenses.npz`` of ``camera`` into ``folder`` (the lens table without the per-pixel rays, which
    for a full 29 Mpx sensor take ~1 GB); returns its name."""
    _write_microlenses(camera, camera.microlens_table(), Path(folder))
    return "microlenses.npz"


def write_camera_geometry(camera: Any, folder: str | Path) -> list[str]:
    """Write :data:`CAMERA_GEOMETRY_FILES` of ``camera`` into ``folder``; returns their names."""
    folder = Path(folder)
    table = camera.microlens_table()
    _write_microlenses(camera, table, folder)
    rays, _ = _trace(camera, table, None)
    _write_rays(camera, rays, folder)
    return list(CAMERA_GEOMETRY_FILES)


def write_products(camera: Any, context: Any) -> list[str]:
    """Write :data:`PRODUCT_FILES` into ``context.folder``, except those named in ``context.omit``
    (a dataset storing the camera geometry once); returns the names written."""
    folder = context.folder
    omit = set(getattr(context, "omit", ()))
    img = np.asarray(context.radiance)
    if cpu_threads() <= 1:
        _write_geometry_products(camera, context, folder, omit)
        _write_preview(camera, img, folder)
    else:
        with ThreadPoolExecutor(max_workers=1) as background:  # the preview needs the radiance only: NumPy, 1 core
            preview = background.submit(_write_preview, camera, img, folder)
            _write_geometry_products(camera, context, folder, omit)
            preview.result()
    return [f for f in PRODUCT_FILES if f not in omit]


def _write_preview(camera: Any, img: np.ndarray, folder: Path) -> None:
    names_b = list(camera.bands.names)
    if all(c in names_b for c in "RGB"):
        rgb = np.stack([img[..., names_b.index(c)] for c in "RGB"], axis=-1).astype(np.float32, copy=False)
        write_png(folder / "preview.png", tone_map(rgb, overwrite=True))  # the stack is ours to overwrite
    else:
        write_png(folder / "preview.png", tone_map(img[..., 0]))


def _write_geometry_products(camera: Any, context: Any, folder: Path, omit: set) -> None:
    table = camera.microlens_table()
    if "microlenses.npz" not in omit:
        _write_microlenses(camera, table, folder)
    rays, depth = _trace(camera, table, context.mitsuba_scene)
    if "principal_rays.exr" not in omit:
        _write_rays(camera, rays, folder)
    del rays  # 8 full-sensor channels (0.9 GB for 28.8 Mpx): gone before the white image and the preview
    write_exr(
        folder / "depth.exr",
        depth,
        {
            "camera": camera.name,
            "frame": "world",
            "unit": "m",
            "scene": context.scene.name,
            "definition": "depth: camera-frame Z of the principal ray's first surface hit [m]; distance: "
            "along the ray [m]; virtual_depth: S_v/l_m of the hit's main-lens image [-]; inf: no hit",
        },
    )
    del depth

    sensor = context.mitsuba_scene.sensors()[context.sensor_index]
    white = sensor.render_white(context.scene.render.spp, context.scene.seed)
    write_exr(
        folder / "white.exr",
        {"white": white},
        {
            "camera": camera.name,
            "quantity": "pixel value per unit radiance of a uniform Lambertian field",
            "unit": "-",
            "spp": context.scene.render.spp,
            "seed": context.scene.seed,
        },
    )
