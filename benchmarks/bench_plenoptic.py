"""Plenoptic sensor speed and memory: a full-resolution ``raytrix_r8_like`` raw render of the ``candle_lightfield``
preset next to Mitsuba's stock ``perspective`` camera with the same pixel count, spp and field of view.

Scene: the preset as written (the semi-empirical candle of ``pyrosynth.scenes.flames``, 45 mm, 128×48×48 voxels, 300 mm from
the camera, 0.5-voxel ray-marching steps, 22.5 °C background) with the spp overridden; the perspective camera
takes the plenoptic camera's pose and the field of view of its virtual image plane.  Both cameras go through
:func:`pyrosynth.sim.mitsuba.render.render_bands` with the ``thermal_transfer`` integrator, RGB bands at 8 Gauss nodes each
(24 wavelengths per ray).  Each camera renders in a fresh process (kernel compilation, ~1 s, is included), which
reports its wall and CPU time (all threads; the fairer measure on a shared machine), rays per second and peak
resident memory (``ru_maxrss``: NumPy, Dr.Jit's LLVM buffers and everything else; NumPy's own peak from
``tracemalloc`` separately).  With ``--repeat N`` the cameras alternate N times and the run of each with the least
CPU time is compared.  The plenoptic process also times the products written with every render (ground truth,
white image, preview, and the preset sensor's raw frame).  The load average before and after is printed: the
development machine is shared.

``--r29`` instead runs the whole ``pyrosynth render ethylene_lightfield --spp 16`` (the R29-like 28.8 Mpx raw with
all its products, issue 18's target: < 2 min wall on 2 cores at >= 180 % CPU, < 4 GB) in a child process and
prints its wall time, CPU use (user + system over wall), peak resident memory and camera rays per wall second;
``--scale`` applies as ``--resolution-scale`` (a quick check at 0.25).

Usage: python benchmarks/bench_plenoptic.py [--scale 1.0] [--spp 16] [--repeat 1] [--variant llvm_ad_spectral] [--r29]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


PRESET = ROOT / "scenes" / "presets" / "candle_lightfield.toml"


def scene_doc(camera: str, spp: int, variant: str) -> dict:
    import tomllib

    from pyrosynth.sim.plenoptic.camera import plenoptic_from_dict

    doc = tomllib.loads(PRESET.read_text(encoding="utf-8"))
    doc["render"].update(spp=spp, variant=variant)
    (table,) = doc["camera"]
    if camera == "perspective":
        o = plenoptic_from_dict(table, "camera", PRESET.parent).optics
        b = o.L - o.S_v_focus  # the virtual image plane: the field a pinhole at the main lens would see
        doc["camera"] = [
            {
                "name": "perspective",
                "model": "pinhole",
                "bands": "rgb_raytrix",
                "resolution": list(o.resolution),
                "fov_deg": 2 * math.degrees(math.atan(o.sensor_size[0] / 2 / b)),
                **{k: table[k] for k in ("position", "look_at", "up")},
            }
        ]
    return doc


def child(camera: str, scale: float, spp: int, variant: str) -> dict:
    import drjit as dr

    from pyrosynth.sim.mitsuba.render import render_bands
    from pyrosynth.sim.mitsuba.scene import mitsuba_scene_dict, parse_scene
    from pyrosynth.sim.mitsuba.variant import use_variant
    from pyrosynth.sim.physics.spectral import SpectralQuadrature
    from pyrosynth.validation.jobs.render import ProductContext

    mi = use_variant(variant)
    scene = parse_scene(scene_doc(camera, spp, variant), PRESET.parent)
    if scale != 1.0:
        scene = scene.with_overrides(resolution_scale=scale)
    cam = scene.cameras[0]
    mscene = mi.load_dict(mitsuba_scene_dict(scene))
    quad = SpectralQuadrature(bands=cam.bands, nodes_per_band=scene.render.nodes_per_band)
    tracemalloc.start()
    t0, c0 = time.perf_counter(), time.process_time()
    image = render_bands(mscene, quad, spp=spp, seed=scene.seed)  # returns NumPy: the kernels have finished
    dr.sync_thread()
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    numpy_peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    out = {
        "camera": camera,
        "resolution": list(cam.resolution),
        "spp": spp,
        "seconds": seconds,
        "cpu_seconds": cpu,
        "rays": cam.resolution[0] * cam.resolution[1] * spp,
        "numpy_peak_bytes": numpy_peak,
        "lit_pixels": float((image[..., 0] > 0).mean()),
        "render_peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
    }
    if camera == "plenoptic":
        with tempfile.TemporaryDirectory() as tmp:
            ctx = ProductContext(
                scene=scene,
                camera=cam,
                mitsuba_scene=mscene,
                sensor_index=0,
                radiance=image,
                quadrature=quad,
                folder=Path(tmp),
            )
            t0 = time.perf_counter()
            names = cam.extra_products(ctx)
            out["products_seconds"] = time.perf_counter() - t0
            out["products_bytes"] = sum((Path(tmp) / n).stat().st_size for n in names)
    out["peak_rss_bytes"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scale", type=float, default=1.0, help="resolution scale (1 = full 3840x2160)")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--variant", default="llvm_ad_spectral")
    ap.add_argument("--child", choices=["plenoptic", "perspective"], help=argparse.SUPPRESS)
    ap.add_argument("--r29", action="store_true", help="time the whole R29-like raw render of ethylene_lightfield")
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.scale, args.spp, args.variant)))
        return
    if args.r29:
        r29(args.scale, args.spp, args.variant)
        return

    load = os.getloadavg()
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    runs: dict[str, list[dict]] = {"plenoptic": [], "perspective": []}
    for _ in range(args.repeat):
        for cam in runs:
            r = subprocess.run(
                [
                    sys.executable,
                    __file__,
                    "--child",
                    cam,
                    "--scale",
                    str(args.scale),
                    "--spp",
                    str(args.spp),
                    "--variant",
                    args.variant,
                ],
                capture_output=True,
                text=True,
                env=env,
            )
            if r.returncode != 0:
                sys.exit(f"{cam} run failed:\n{r.stderr}")
            runs[cam].append(json.loads(r.stdout.strip().splitlines()[-1]))
    best = {cam: min(rs, key=lambda r: r["cpu_seconds"]) for cam, rs in runs.items()}
    p, q = best["plenoptic"], best["perspective"]
    print(
        f"candle_lightfield preset, {p['resolution'][0]}x{p['resolution'][1]} px, {args.spp} spp, "
        f"{p['rays'] / 1e6:.0f} M camera rays, RGB x 8 nodes, {args.variant}, {os.cpu_count()} CPU threads"
    )
    for name, r in best.items():
        times = ", ".join(f"{x['seconds']:.1f}/{x['cpu_seconds']:.1f}" for x in runs[name])
        print(
            f"  {name:12s} wall {r['seconds']:7.1f} s  CPU {r['cpu_seconds']:7.1f} s  "
            f"({r['rays'] / r['seconds'] / 1e6:5.2f} M rays/s wall, {r['rays'] / r['cpu_seconds'] / 1e6:5.2f} per CPU s)  "
            f"peak RSS render {r['render_peak_rss_bytes'] / 2**30:5.2f} GiB, with products "
            f"{r['peak_rss_bytes'] / 2**30:5.2f} GiB  NumPy peak {r['numpy_peak_bytes'] / 2**30:5.2f} GiB  "
            f"lit pixels {100 * r['lit_pixels']:.0f} %  runs wall/CPU [{times}] s"
        )
    print(
        f"  load average (1, 5, 15 min) before {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, after "
        + " ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    print(
        f"  ratio plenoptic / perspective: CPU time {p['cpu_seconds'] / q['cpu_seconds']:.2f}, "
        f"wall time {p['seconds'] / q['seconds']:.2f}   (target <= 1.5)"
    )
    print(
        f"  peak memory plenoptic: raw render {p['render_peak_rss_bytes'] / 2**30:.2f} GiB, with products "
        f"{p['peak_rss_bytes'] / 2**30:.2f} GiB   (target < 8)"
    )
    print(
        f"  plenoptic products (microlenses, principal rays, depth, white, preview, raw, sensor truth): "
        f"{p['products_seconds']:.1f} s, "
        f"{p['products_bytes'] / 2**20:.0f} MiB"
    )


def r29(scale: float, spp: int, variant: str) -> None:
    """``pyrosynth render ethylene_lightfield`` in a child process: wall, CPU use, peak memory, rays per second."""
    exe = Path(sys.executable).with_name("pyrosynth")
    load = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [
            str(exe),
            "render",
            "ethylene_lightfield",
            "--spp",
            str(spp),
            "--variant",
            variant,
            "--out",
            f"{tmp}/out",
        ]
        if scale != 1.0:
            cmd += ["--resolution-scale", str(scale)]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if r.returncode != 0:
            sys.exit(f"render failed:\n{r.stderr}")
        size = sum(f.stat().st_size for f in Path(tmp, "out").rglob("*") if f.is_file())
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    rows, cols = round(4384 * scale), round(6576 * scale)
    rays = rows * cols * spp
    print(
        f"ethylene_lightfield (r29_like, ~{cols}x{rows} px, {spp} spp, {variant}): wall {wall:.1f} s, CPU {cpu:.1f} s "
        f"= {100 * cpu / wall:.0f} % of one core (target >= 180 %, < 120 s), peak RSS {after.ru_maxrss / 2**20:.2f} GiB "
        f"(target < 4), {rays / wall / 1e6:.2f} M camera rays/s wall, {size / 2**20:.0f} MiB written; load average "
        f"before {load[0]:.2f}, after {os.getloadavg()[0]:.2f}"
    )


if __name__ == "__main__":
    main()
