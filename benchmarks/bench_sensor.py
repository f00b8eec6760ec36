"""Sensor-model throughput on a full plenoptic RGB frame, and a stereo-NIR pair render at 64 spp.

1. ``cmos_rgb_plenoptic`` on a 4384 × 6576 × 3 band-radiance frame (Bayer RGGB; the preset draws
   shot noise above 1000 e⁻ from the normal approximation): time per frame (target < 2 s on one
   core; NumPy, no per-pixel Python), the one-off fixed-pattern generation, the same with exact
   Poisson everywhere, and without a mosaic (three band planes).
2. The ``plates_stereo_nir`` preset (member ``angle_60``: the flat blackbody and the silver-painted
   plate at 360 °C, turned 60°) through its ``stereo_nir_lab`` rig (2 × 320 × 256, InGaAs sensors)
   at 64 spp: render time, camera rays per second, Mitsuba load, and the time of the per-camera
   products (raw frame, sensor truth, ground truth, calibration files).

The machine may be shared: the load average is printed first, for reading the figures.

Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_sensor.py [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")


import numpy as np  # noqa: E402


def bench_sensor(shape: tuple[int, int], repeats: int) -> None:
    from pyrosynth.sim.physics.spectral import load_band_set
    from pyrosynth.sim.sensor.presets import sensor_preset

    rgb = load_band_set("rgb_raytrix")
    rows, cols = shape
    # a 1150–1400 K gradient: 300 e⁻ (B) to beyond the 20 ke⁻ full well (R) at 0.3 ms, f/1.4
    L = np.empty((rows, cols, 3), np.float32)
    L[:] = rgb.band_radiance(np.linspace(1150.0, 1400.0, cols))[None, :, :].astype(np.float32)
    for label, sensor in (
        ("Bayer, preset", sensor_preset("cmos_rgb_plenoptic")),
        ("Bayer, exact", sensor_preset("cmos_rgb_plenoptic", poisson_threshold=np.inf)),
        ("3 planes", sensor_preset("cmos_rgb_plenoptic", bayer="none")),
    ):
        t0 = time.perf_counter()
        sensor.fixed_pattern((rows, cols))
        t_fp = time.perf_counter() - t0
        times = []
        for k in range(repeats):
            t0 = time.perf_counter()
            dn = sensor.expose(L, rgb, rng=k)
            times.append(time.perf_counter() - t0)
        mpx = rows * cols / 1e6
        print(
            f"sensor {label:13s} {cols}x{rows}: {min(times):.2f} s/frame best, {np.median(times):.2f} s median, "
            f"{max(times):.2f} s max of {repeats} ({mpx / min(times):.1f} Mpx/s), fixed pattern once {t_fp:.2f} s; "
            f"DN range {int(dn.min())}..{int(dn.max())}"
        )
    # time against pixels: quarter, half and full frame (the preset), best of the repeats
    sensor = sensor_preset("cmos_rgb_plenoptic")
    points = []
    for f in (0.25, 0.5, 1.0):
        r = max(2, int(round(rows * f / 2)) * 2)
        sensor.fixed_pattern((r, cols))
        best = min(_timed(lambda: sensor.expose(L[:r], rgb, rng=k)) for k in range(repeats))
        points.append((r * cols, best))
    slope = np.polyfit(np.log([p for p, _ in points]), np.log([t for _, t in points]), 1)[0]
    print(
        "sensor scaling (Bayer, preset): "
        + ", ".join(f"{p / 1e6:.1f} Mpx {t:.2f} s ({t / p * 1e9:.0f} ns/px)" for p, t in points)
        + f"; log-log slope {slope:.2f} (1 = linear)"
    )


def _timed(f) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def bench_stereo(spp: int, member: str = "angle_60") -> None:
    from pyrosynth.sim.mitsuba.scene import load_scene
    from pyrosynth.validation.jobs.render import render_scene

    series = load_scene(Path(__file__).resolve().parents[1] / "scenes" / "presets" / "plates_stereo_nir.toml")
    scene = next(sc for label, _, sc in series.members if label == member).with_overrides(spp=spp)
    left = scene.cameras[0]
    timings: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        render_scene(scene, Path(tmp) / "out", timings=timings)
    rays = sum(c.resolution[0] * c.resolution[1] for c in scene.cameras) * spp
    products = timings["total"] - timings["setup"] - timings["render"]
    print(
        f"plates_stereo_nir {member}: stereo pair {len(scene.cameras)}x{left.resolution[0]}x{left.resolution[1]} at "
        f"{spp} spp (max_depth {scene.render.max_depth}): render {timings['render']:.1f} s "
        f"({rays / timings['render'] / 1e6:.2f} M camera rays/s), Mitsuba load {timings['setup']:.1f} s, "
        f"raw/sensor-truth/ground-truth/calibration products {products:.1f} s, total {timings['total']:.1f} s"
    )


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--quick", action="store_true", help="a quarter-size sensor frame and 8 spp, for a smoke run")
    p.add_argument("--repeat", type=int, default=5, help="frames timed per sensor configuration")
    p.add_argument("--no-stereo", action="store_true", help="leave out the stereo-NIR render")
    args = p.parse_args()
    print(f"load average (1, 5, 15 min): {' '.join(f'{v:.2f}' for v in os.getloadavg())} on {os.cpu_count()} cores")
    bench_sensor((1096, 1644) if args.quick else (4384, 6576), repeats=args.repeat)
    if not args.no_stereo:
        bench_stereo(8 if args.quick else 64)
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
