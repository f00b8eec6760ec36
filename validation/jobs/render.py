"""``pyrosynth render``: a scene file in, a folder of band-radiance images and records out.

Layout of the output folder::

    DIR/manifest.json              resolved scene, seed, package versions, git commit, file list
    DIR/<camera>/radiance.exr      float32, one channel per band, band radiance [W m⁻² sr⁻¹]
    DIR/<camera>/camera.json       camera model, bands with response tables, quadrature nodes
    DIR/ground_truth/              what the world contains (:mod:`pyrosynth.scenes.ground_truth`), plus per
                                   camera the view angle and distance of every plate and target

A scene series (a file with ``[series]``) is rendered member by member into
``DIR/<label>/`` (each laid out as above), with ``DIR/series.json`` listing the members
and their values.

Everything is rendered and written into a staging folder next to ``DIR`` first and
moved into place at the end, so a failure leaves nothing half-written.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.scenes.atomic_write import atomic_path, set_published_modes
from pyrosynth.scenes.checks import folder_name, output_folder
from pyrosynth.scenes.ground_truth import GROUND_TRUTH_DIR, write_ground_truth
from pyrosynth.sim.io.exr import write_exr
from pyrosynth.sim.io.provenance import provenance
from pyrosynth.sim.mitsuba.scene import Scene, SceneSeries, mitsuba_scene_dict
from pyrosynth.sim.physics.spectral import SpectralQuadrature

__all__ = [
    "render_scene",
    "render_series",
    "write_json",
    "sha256_file",
    "publish_staged",
    "ProductContext",
    "ground_truth_extras",
]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ProductContext:
    """What a camera's ``extra_products`` hook gets to write further files into ``folder``.

    Attributes
    ----------
    scene : Scene                 The validated scene.
    camera : object              The camera.
    mitsuba_scene : mitsuba.Scene The loaded Mitsuba scene.
    sensor_index : int           This camera's index in ``mitsuba_scene.sensors()``.
    radiance : ndarray (rows, cols, n_bands)  The rendered band radiance [W m⁻² sr⁻¹].
    quadrature : SpectralQuadrature           The spectral quadrature used.
    folder : Path                The camera's (staging) output folder.
    omit : frozenset[str]        Product files not to write here (a dataset stores them once).
    """

    scene: Scene
    camera: Any
    mitsuba_scene: Any
    sensor_index: int
    radiance: Any
    quadrature: SpectralQuadrature
    folder: Path
    omit: frozenset[str] = frozenset()


def sha256_file(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def write_json(path: str | Path, obj: Any) -> Path:
    """Write JSON (sorted keys, 2-space indent) to ``path`` via a temporary file and rename."""
    path = Path(path)
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(obj, f, indent=2, sort_keys=True, allow_nan=False)
            f.write("\n")
    return path


def publish_staged(stage: Path, out_dir: Path) -> None:
    """Move every entry of ``stage`` into ``out_dir`` (replacing same-named entries), then remove ``stage``.

    Only direct children of ``out_dir`` named by an entry of ``stage`` are ever replaced: nothing outside the
    folder it owns is deleted.
    """
    out_dir = Path(os.path.abspath(out_dir))
    set_published_modes(stage)  # folders 0755, files 0644: the same tree whatever the umask or mkdtemp chose
    if not out_dir.exists():
        os.replace(stage, out_dir)
        return
    for entry in sorted(stage.iterdir()):
        dest = out_dir / entry.name
        if entry.name in ("", ".", "..") or dest.parent != out_dir:  # iterdir never yields these: a bug if so
            raise RuntimeError(f"refusing to publish {entry!r} outside {str(out_dir)!r}")
        if dest.is_dir() and not dest.is_symlink():
            shutil.rmtree(dest)
        os.replace(entry, dest)
    stage.rmdir()


def _published_name(exc: OSError, stage: Path, out_dir: Path) -> OSError:
    """``exc`` with a path inside ``stage`` shown as the path it would have had in ``out_dir``."""
    name = str(exc.filename) if exc.filename is not None else None
    if name is None or not name.startswith(str(stage)) or exc.errno is None:
        return exc
    return type(exc)(exc.errno, exc.strerror, str(out_dir) + name[len(str(stage)) :])


def band_quadrature(bands: Any, nodes: int | str, t_range: tuple[float, float]) -> SpectralQuadrature:
    if nodes == "auto":
        if t_range[0] > 0:
            return SpectralQuadrature.for_scene(bands, *t_range)
        nodes = 8
    return SpectralQuadrature(bands=bands, nodes_per_band=int(nodes))


def ground_truth_extras(scene: Scene) -> tuple[dict[str, float], dict[str, Any]]:
    """Sim-side additions to the ground truth.

    Returns
    -------
    (dict, dict)  Wavelengths [m] at which to store κ of gridded volumes — the centroid
                  ∫ λ S dλ / ∫ S dλ of every band of every camera, labelled ``<bandset>_<channel>`` —
                  and per-camera records: for every plate and target its view angle [deg] between
                  the normal and the line to the camera (two-sided, so in [0, 90]) and distance [m].
    """
    import re

    lams: dict[str, float] = {}
    cams: dict[str, Any] = {}
    objects = [*scene.world.plates, *scene.world.targets]
    for cam in scene.cameras:
        quad = SpectralQuadrature(bands=cam.bands, nodes_per_band=8)  # the centroid needs no more
        for k, ch in enumerate(cam.bands.channels):
            w = quad.weights[k]
            label = re.sub(r"[^A-Za-z0-9_]", "_", f"{cam.bands.name}_{ch.name}")
            lams[label] = float(w @ quad.wavelengths / w.sum())
        pos = getattr(cam, "position", None)
        if pos is None:
            continue
        views = {}
        for obj in objects:
            v = np.subtract(pos, obj.center)
            dist = float(np.linalg.norm(v))
            n = np.asarray(obj.normal) / np.linalg.norm(obj.normal)
            angle = float(np.degrees(np.arccos(np.clip(abs(float(np.dot(n, v))) / dist, 0.0, 1.0))))
            views[obj.name] = {"view_angle_deg": angle, "distance_m": dist}
        cams[cam.name] = {"position_m": list(pos), "objects": views}
    return lams, {"cameras": cams, "kappa_wavelengths_nm": {k: v * 1e9 for k, v in lams.items()}}


def render_scene(
    scene: Scene,
    out_dir: str | Path,
    *,
    progress: Callable[[str], None] | None = None,
    manifest_name: str = "manifest.json",
    timestamp: bool = True,
    extra_manifest: dict[str, Any] | None = None,
    timings: dict[str, float] | None = None,
    omit_products: dict[str, frozenset[str]] | None = None,
) -> dict[str, Path]:
    """Render every camera of ``scene`` and write the output folder.

    Parameters
    ----------
    scene : Scene          A validated scene (overrides already applied).
    out_dir : path         Output folder; created if missing, same-named entries replaced.
    progress : callable    Receives one-line status messages.
    manifest_name : str    File name of the manifest (datasets use ``sample.json``).
    timestamp : bool       Record the creation time; datasets omit it so that the same spec
                           and seed give byte-identical files.
    extra_manifest : dict  Further entries for the manifest (e.g. the sample's parameters).
    timings : dict         If given, receives seconds spent building the Mitsuba scene (``"setup"``),
                           in the renderer (``"render"``), hashing the files for the manifest (``"hash"``)
                           and in total (``"total"``).
    omit_products : dict   Camera name → product files its ``extra_products`` hook skips (datasets
                           store a shared camera's geometry once, ``DIR/cameras/<camera>/``).

    Returns
    -------
    dict  Camera name → path of its ``radiance.exr``, plus ``"manifest"``.
    """
    from pyrosynth.sim.mitsuba.render import render_bands
    from pyrosynth.sim.mitsuba.variant import cpu_threads, use_variant

    say = progress or (lambda _msg: None)
    t_start = time.perf_counter()
    rendering = 0.0
    out_dir = Path(os.path.abspath(output_folder(out_dir)))  # 'x/..' is its parent, staged next to it
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    mi = use_variant(scene.render.variant)
    try:
        mscene = mi.load_dict(mitsuba_scene_dict(scene))
    except RuntimeError as exc:  # errors raised in plugin constructors arrive as RuntimeError
        raise ValueError(str(exc).strip().splitlines()[-1]) from None
    setup = time.perf_counter() - t_start
    t_range = mscene.integrator().temperature_range(mscene)
    if len(mscene.sensors()) != len(scene.cameras):
        raise RuntimeError("Mitsuba scene lost a sensor")

    stage = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.staging-", dir=out_dir.parent))
    umask = os.umask(0)
    os.umask(umask)
    stage.chmod(0o777 & ~umask)
    # radiance files are written while the products are computed, where the process has a second thread
    writer = ThreadPoolExecutor(max_workers=1) if cpu_threads() > 1 else None
    try:
        outputs: dict[str, Path] = {}
        files = []
        writes = []
        for index, cam in enumerate(scene.cameras):
            say(
                f"rendering camera {cam.name!r}: {cam.resolution[0]}x{cam.resolution[1]} px, {scene.render.spp} spp, "
                f"bands {','.join(cam.bands.names)}"
            )
            quad = band_quadrature(cam.bands, scene.render.nodes_per_band, t_range)
            t_render = time.perf_counter()
            image = render_bands(mscene, quad, spp=scene.render.spp, seed=scene.seed, sensor_index=index)
            rendering += time.perf_counter() - t_render
            for k, band in enumerate(cam.bands.names):  # no pixel file ever holds NaN or inf
                n_bad = int(np.count_nonzero(~np.isfinite(image[..., k])))
                if n_bad:
                    raise ValueError(
                        f"camera {cam.name!r} band {band!r}: {n_bad} pixel(s) of the rendered radiance "
                        f"are NaN or infinite; nothing was written (a temperature or size beyond what "
                        f"float32 holds?)"
                    )
            cdir = stage / folder_name(cam.name, "camera name")
            cdir.mkdir()
            meta = {
                "camera": cam.name,
                "quantity": getattr(cam, "pixel_quantity", "band radiance"),
                "unit": "W m^-2 sr^-1",
                "channels": list(cam.bands.names),
                "spp": scene.render.spp,
                "seed": scene.seed,
                "variant": scene.render.variant,
                "scene": scene.name,
            }
            planes = {b: image[..., k] for k, b in enumerate(cam.bands.names)}
            if writer is None:
                write_exr(cdir / "radiance.exr", planes, meta)
            else:
                writes.append(writer.submit(write_exr, cdir / "radiance.exr", planes, meta))  # OpenEXR frees the GIL
            cam_record = cam.to_dict()
            cam_record["radiance_unit"] = "W m^-2 sr^-1"
            cam_record["spectral_quadrature"] = {
                "method": "Gauss-Christoffel per band (measure S(lambda) dlambda)",
                "nodes_per_band": quad.nodes_per_band,
                "wavelength_nm": [float(x) * 1e9 for x in quad.wavelengths],
                "max_relative_error_blackbody_500_5000K": quad.max_error(500.0, 5000.0),
                "scene_temperature_range_K": list(t_range),
                "max_scene_error": quad.max_scene_error(*t_range) if t_range[0] > 0 else None,
            }
            plan = getattr(mscene.integrator(), "source_plan", None)
            if plan is not None and len(plan(quad)[0]) > quad.n_nodes:
                lams_all = plan(quad)[0]
                cam_record["spectral_quadrature"]["line_source_nodes_nm"] = [x * 1e9 for x in lams_all[quad.n_nodes :]]
                cam_record["spectral_quadrature"]["line_sources"] = (
                    "line-spectrum lights (LEDs) are integrated with the Gauss rule of S(lambda) s_line(lambda), "
                    "traced at these extra nodes where only that light counts"
                )
            write_json(cdir / "camera.json", cam_record)
            outputs[cam.name] = out_dir / cam.name / "radiance.exr"
            files += [f"{cam.name}/radiance.exr", f"{cam.name}/camera.json"]
            context = ProductContext(
                scene=scene,
                camera=cam,
                mitsuba_scene=mscene,
                sensor_index=index,
                radiance=image,
                quadrature=quad,
                folder=cdir,
                omit=frozenset((omit_products or {}).get(cam.name, ())),
            )
            files += [f"{cam.name}/{name}" for name in cam.extra_products(context)]
        for w in writes:
            w.result()  # a failed write raises here
        lams, extra = ground_truth_extras(scene)
        gt_files = write_ground_truth(scene.world, stage / GROUND_TRUTH_DIR, wavelengths=lams, extra=extra)
        files += [f"{GROUND_TRUTH_DIR}/{name}" for name in gt_files]
        t_hash = time.perf_counter()
        digests = {f: sha256_file(stage / f) for f in files}
        hashing = time.perf_counter() - t_hash
        manifest: dict[str, Any] = {
            "tool": "pyrosynth render",
            "scene": scene.to_dict(),
            "seed": scene.seed,
            "provenance": provenance(),
            "files": digests,
        }
        if timestamp:
            manifest["created_utc"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        manifest.update(extra_manifest or {})
        write_json(stage / manifest_name, manifest)
        publish_staged(stage, out_dir)
    except OSError as exc:  # name the file as it would have been published (the staging folder is removed)
        raise _published_name(exc, stage, out_dir) from None
    finally:
        if writer is not None:
            writer.shutdown(wait=True)  # nothing is written into the staging folder after it is removed
        if stage.exists():
            shutil.rmtree(stage, ignore_errors=True)
    outputs["manifest"] = out_dir / manifest_name
    if timings is not None:
        timings.update(setup=setup, render=rendering, hash=hashing, total=time.perf_counter() - t_start)
    outputs["ground_truth"] = out_dir / GROUND_TRUTH_DIR
    return outputs


def render_series(
    series: SceneSeries, out_dir: str | Path, *, progress: Callable[[str], None] | None = None
) -> dict[str, Path]:
    """Render every member of ``series`` into ``out_dir/<label>/`` and write ``out_dir/series.json``.

    All members are rendered into one staging folder and moved into place together, so a
    failure leaves nothing half-written.

    Returns
    -------
    dict  ``"<label>/<camera>"`` → path of each member camera's ``radiance.exr``, plus ``"series"``.
    """
    say = progress or (lambda _msg: None)
    out_dir = Path(os.path.abspath(output_folder(out_dir)))
    for label, _, _ in series.members:  # each member is one folder inside DIR, never '..' or a reserved name
        folder_name(label, "series label")
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.staging-", dir=out_dir.parent))
    umask = os.umask(0)
    os.umask(umask)
    stage.chmod(0o777 & ~umask)
    outputs: dict[str, Path] = {}
    try:
        for i, (label, values, scene) in enumerate(series.members):
            say(f"series member {i + 1}/{len(series.members)} {label!r} ({', '.join(map(str, values))})")
            member = render_scene(scene, stage / label, progress=progress)
            for key, path in member.items():
                if key not in ("manifest", "ground_truth"):
                    outputs[f"{label}/{key}"] = out_dir / label / key / path.name
        record = {
            "tool": "pyrosynth render",
            "series": series.to_dict(),
            "provenance": provenance(),
            "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "manifests": {label: sha256_file(stage / label / "manifest.json") for label, _, _ in series.members},
        }
        write_json(stage / "series.json", record)
        publish_staged(stage, out_dir)
    except OSError as exc:
        raise _published_name(exc, stage, out_dir) from None
    finally:
        if stage.exists():
            shutil.rmtree(stage, ignore_errors=True)
    outputs["series"] = out_dir / "series.json"
    return outputs
