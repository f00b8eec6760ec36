"""Emissive-volume rendering speed: ours (``thermal_transfer``) vs Mitsuba's ``volpath``.

A 512×512 image of a 128³ soot-flame grid at 16 spp, RGB bands.  Ours integrates
emission and absorption at 8 Gauss nodes per band (24 wavelengths, no spectral noise),
twice: with the deterministic midpoint quadrature (``estimator = "quadrature"``, the
default: noise-free, a lookup every half voxel) and with the unbiased collision estimator
(``estimator = "tracking"``, q = 1: Monte Carlo like ``volpath``; its pixel noise and its
mean's deviation from the quadrature image are printed);
and a third time with the ``cells`` rule (``quadrature = "cells"``: pieces cut at the trilinear cells' faces,
exact optical depth, four-point Gauss–Legendre emission), whose accuracy and the midpoint's are printed against
the cells image with every piece cut in four (the cells figure is its convergence in sub-pieces; the tests
compare the rule with an independent float64 integration);
``volpath`` renders the same grid as an absorbing-only heterogeneous medium (σ_t = κ at
650 nm, albedo 0) in front of a uniform environment, through a ``specfilm`` with the same
three responses (4 sampled wavelengths per ray).  Same resolution, same spp, one run.
Each renderer is run once to compile its kernels, then timed ``--repeat`` times (default 3), ours and
``volpath`` alternating so that both see the same load; it prints min/median/max of each and the median of
the per-round ratios (the machine is shared: the load average is printed before and after).

``--step-study`` adds the quadrature's error against a 0.125-voxel image at 0.25–2 voxel steps (O(h²)),
``--scaling`` the quadrature's time against its work: grid 64³–256³ (fixed image and spp), spp 4–64 and
image 128²–512², each with the log-log slope (1 = linear).

``--flame ethylene`` renders the ``ethylene_lightfield`` preset's flame instead of the plume, ``--flame candle``
the ``candle_lightfield`` preset's (the camera placed so that the box fills ~90 % of the field).
``--absorption-scale S`` multiplies the flame's soot by S: an optically thick medium (every renderer's cost then
grows with the optical depth: ours places a step or sub-piece per 0.1 of it, ``volpath`` draws null collisions
under the grid's majorant).

Usage: python benchmarks/bench_volume.py [--res 512] [--grid 128] [--spp 16] [--repeat 3] [--variant V] [--step-study] [--scaling]
       [--flame gaussian|ethylene|candle] [--absorption-scale S]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.error = lambda message: ap.exit(2, f"{ap.prog}: error: {message}\n")  # type: ignore[method-assign]  # one line
    ap.add_argument("--res", type=int, default=512, help="image width and height [px] (default 512)")
    ap.add_argument("--grid", type=int, default=128, help="the plume's grid edge [voxels] (default 128)")
    ap.add_argument("--spp", type=int, default=16, help="samples per pixel (default 16)")
    ap.add_argument("--nodes", type=int, default=8, help="spectral quadrature nodes per band (default 8)")
    ap.add_argument(
        "--flame",
        choices=("gaussian", "ethylene", "candle"),
        default="gaussian",
        help="gaussian: the --grid^3 soot plume (default); ethylene: the ethylene_lightfield preset's flame "
        "(160 x 48 x 48 voxels, its thin soot annulus); candle: the candle_lightfield preset's flame (128 x 48 x 48); "
        "--grid ignored for both",
    )
    ap.add_argument("--repeat", type=int, default=3, help="timed rounds (ours and volpath alternate)")
    ap.add_argument("--variant", default="llvm_ad_spectral", help="Mitsuba variant (cuda_ad_spectral on a GPU)")
    ap.add_argument(
        "--scaling",
        action="store_true",
        help="also time the quadrature against grid size (64-256^3), spp (4-64) and image size (128-512^2)",
    )
    ap.add_argument(
        "--step-study",
        action="store_true",
        help="also time the quadrature at step_voxels 0.25, 1 and 2 against a 0.125-voxel reference",
    )
    ap.add_argument(
        "--absorption-scale",
        type=float,
        default=1.0,
        help="multiply the flame's soot by this factor (> 0) for an optically thick medium (both renderers)",
    )
    args = ap.parse_args()
    for name, unit in (("res", "px"), ("grid", "voxels"), ("spp", "samples per pixel"), ("nodes", "per band")):
        if getattr(args, name) < 1:
            ap.error(f"--{name} must be >= 1 [{unit}]; got {getattr(args, name)}")
    if args.repeat < 1:
        ap.error(f"--repeat must be >= 1 [rounds]; got {args.repeat}")
    if not 0 < args.absorption_scale < float("inf"):
        ap.error(f"--absorption-scale must be finite and > 0 [-]; got {args.absorption_scale}")
    print(f"load average (1, 5, 15 min): {' '.join(f'{v:.2f}' for v in os.getloadavg())} on {os.cpu_count()} cores")

    from pyrosynth.sim.mitsuba.variant import use_variant

    mi = use_variant(args.variant)
    print(f"variant {args.variant}")
    import drjit as dr

    from pyrosynth.scenes.fields import SootOptics, gaussian_flame
    from pyrosynth.scenes.flames import candle_flame, ethylene_coflow_flame
    from pyrosynth.sim.mitsuba.render import render_bands
    from pyrosynth.sim.physics.spectral import SpectralQuadrature, load_band_set

    n = args.grid
    if args.flame == "ethylene":  # as scenes/presets/ethylene_lightfield.toml
        f = ethylene_coflow_flame(shape=(160, 48, 48), oversample=2, soot=SootOptics(e_m=0.26, alpha=1.0))
    elif args.flame == "candle":  # as scenes/presets/candle_lightfield.toml
        f = candle_flame(shape=(128, 48, 48), oversample=2, soot=SootOptics(e_m=0.26, alpha=1.0))
    else:
        f = gaussian_flame(shape=(n, n, n), radius=0.006, height=0.05, peak_soot_volume_fraction=4e-6)
    if args.absorption_scale != 1.0:
        f = dataclasses.replace(f, absorption=f.absorption * args.absorption_scale)
    lo, hi = np.array(f.bounds_min), np.array(f.bounds_max)
    M = np.eye(4)
    M[:3, :3] = np.diag(hi - lo)
    M[:3, 3] = lo
    centre = (lo + hi) / 2
    # the plume 0.2 m away (as before); a taller flame's box filling ~90 % of the 16° field
    distance = 0.2 if args.flame == "gaussian" else 0.55 * float(np.max(hi - lo)) / np.tan(np.radians(8.0))
    sensor = {
        "type": "perspective",
        "fov": 16.0,
        "to_world": mi.ScalarTransform4f().look_at(
            origin=[centre[0], -distance, centre[2]], target=list(centre), up=[0, 0, 1]
        ),
        "film": {"type": "hdrfilm", "width": args.res, "height": args.res},
    }
    bands = load_band_set("rgb_raytrix")

    # ---- ours, both estimators
    quad = SpectralQuadrature(bands=bands, nodes_per_band=args.nodes)
    images = {}

    def ours_scene(
        estimator: str, step_voxels: float, field=f, res: int = args.res, rule: str = "midpoint", sub: int = 1
    ):
        flo, fhi = np.array(field.bounds_min), np.array(field.bounds_max)
        Mf = np.eye(4)
        Mf[:3, :3] = np.diag(fhi - flo)
        Mf[:3, 3] = flo
        grid = {
            "type": "emissive_grid",
            "temperature": mi.TensorXf(field.temperature.astype(np.float32)[..., None]),
            "absorption": mi.TensorXf(field.absorption.astype(np.float32)[..., None]),
            "absorption_model": "soot",
            "step_voxels": step_voxels,
            "estimator": estimator,
            "quadrature": rule,
            "cell_subdivisions": sub,
            "to_world": mi.ScalarTransform4f(Mf.tolist()),
        }
        scene = mi.load_dict(
            {
                "type": "scene",
                "integrator": {"type": "thermal_transfer", "max_depth": 1, "flame": grid},
                "sensor": dict(sensor, film={"type": "hdrfilm", "width": res, "height": res}),
            }
        )
        render_bands(scene, quad, spp=1, seed=0)  # compile
        return scene

    def timed(scene, spp: int = args.spp) -> tuple[float, np.ndarray]:
        t0 = time.perf_counter()
        image = render_bands(scene, quad, spp=spp, seed=1)
        return time.perf_counter() - t0, image

    def ours(estimator: str, step_voxels: float) -> tuple[float, np.ndarray]:
        return timed(ours_scene(estimator, step_voxels))

    # ---- volpath, absorbing-only heterogeneous medium on the same grid
    kappa650 = f.soot.absorption_coefficient(650e-9, f.absorption).astype(np.float32)
    film = {"type": "specfilm", "width": args.res, "height": args.res}
    for ch in bands.channels:
        film[ch.name] = {
            "type": "irregular",
            "wavelengths": ", ".join(f"{x * 1e9:.3f}" for x in ch.wavelength),
            "values": ", ".join(f"{v:.6f}" for v in ch.response),
        }
    vsensor = dict(sensor, film=film)
    # Mitsuba's cube spans [-1, 1]^3: map it onto the flame box
    C = np.eye(4)
    C[:3, :3] = np.diag((hi - lo) / 2)
    C[:3, 3] = centre
    vol = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "volpath", "max_depth": 8},
            "sensor": vsensor,
            "env": {"type": "constant", "radiance": 1.0},
            "box": {
                "type": "cube",
                "to_world": mi.ScalarTransform4f(C.tolist()),
                "bsdf": {"type": "null"},
                "interior": {
                    "type": "heterogeneous",
                    "albedo": 0.0,
                    "scale": 1.0,
                    "sigma_t": {
                        "type": "gridvolume",
                        "grid": mi.VolumeGrid(kappa650[..., None]),
                        "to_world": mi.ScalarTransform4f(C.tolist()).translate([-1, -1, -1]).scale(2),
                    },
                },
            },
        }
    )
    np.asarray(mi.render(vol, spp=1, seed=0))
    dr.sync_thread()

    def t_volpath() -> float:
        t0 = time.perf_counter()
        np.asarray(mi.render(vol, spp=args.spp, seed=1))  # the copy waits for the asynchronous kernels
        return time.perf_counter() - t0

    scenes = {e: ours_scene(e, 0.5) for e in ("quadrature", "tracking")}
    scenes["cells"] = ours_scene("quadrature", 0.5, rule="cells")
    runs: dict[str, list[float]] = {"quadrature": [], "tracking": [], "cells": [], "volpath": []}
    cpu: dict[str, list[float]] = {k: [] for k in runs}  # CPU time of all threads: less sensitive to the load
    for _ in range(max(1, args.repeat)):  # alternate, so that all three see the same load
        for estimator, scene in scenes.items():
            c0 = time.process_time()
            t, images[estimator] = timed(scene)
            runs[estimator].append(t)
            cpu[estimator].append(time.process_time() - c0)
        c0 = time.process_time()
        runs["volpath"].append(t_volpath())
        cpu["volpath"].append(time.process_time() - c0)
    t_vol = float(np.median(runs["volpath"]))
    timings = {e: float(np.median(runs[e])) for e in scenes}

    def spread(ts: list[float]) -> str:
        return f"{min(ts):6.2f} / {np.median(ts):6.2f} / {max(ts):6.2f} s"

    rays = args.res * args.res * args.spp
    print(
        f"image {args.res}x{args.res}, {args.flame} flame on {'x'.join(map(str, f.temperature.shape))} voxels, "
        f"{args.spp} spp, {rays / 1e6:.1f} M camera rays; "
        f"min / median / max of {len(runs['volpath'])} alternating rounds"
    )
    rule = {"quadrature": "midpoint", "tracking": "tracking", "cells": "cells"}  # the rows' names
    for estimator in scenes:
        ratio = np.median(np.array(runs[estimator]) / np.array(runs["volpath"]))
        print(
            f"thermal_transfer, {rule[estimator]:10s} ({quad.n_nodes} wavelengths, emission+absorption): "
            f"{spread(runs[estimator])}  ({rays / timings[estimator] / 1e6:.2f} Mrays/s)   "
            f"ratio to volpath (median of rounds) {ratio:.2f}"
        )
        cratio = np.median(np.array(cpu[estimator]) / np.array(cpu["volpath"]))
        print(f"    CPU time {spread(cpu[estimator])}, ratio to volpath's CPU time (median of rounds) {cratio:.2f}")
    print(
        f"volpath (4 sampled wavelengths, absorption only):                   {spread(runs['volpath'])}  "
        f"({rays / t_vol / 1e6:.2f} Mrays/s)   (target: ratio <= 1)"
    )
    print(f"    CPU time {spread(cpu['volpath'])}")
    exact, mc = images["quadrature"][..., 0], images["tracking"][..., 0]
    bright = exact > 0.1 * exact.max()
    # accuracy of both deterministic rules against the cells rule with every piece cut in four (its error
    # falls as the sub-pieces' eighth power; an independent float64 integration checks it in the tests)
    _, fine = timed(ours_scene("quadrature", 0.5, rule="cells", sub=4))
    for name in ("quadrature", "cells"):
        e = np.abs(images[name][bright] / fine[bright] - 1)
        print(
            f"{'midpoint, 0.5 voxel' if name == 'quadrature' else 'cells':20s}: max relative difference to the cells "
            f"image cut in 4 {e.max():.2e}, 99th percentile {np.percentile(e, 99):.2e} (pixels > 10 % of peak, "
            "all bands)"
        )
    print(
        f"flame peak band radiance R: {exact.max():.4g} W m^-2 sr^-1; tracking vs the midpoint rule: "
        f"total R {mc.sum() / exact.sum() - 1:+.2e}, pixel noise (rms rel., pixels > 10 % of peak) "
        f"{np.sqrt(np.mean((mc[bright] / exact[bright] - 1) ** 2)):.1%}"
    )
    if args.step_study:  # the quadrature's step error (O(h²)) against its time
        _, ref = ours("quadrature", 0.125)
        R = ref[..., 0]
        e = np.abs(fine[..., 0][bright] / R[bright] - 1).max()
        print(f"the 0.125-voxel midpoint image's own max relative difference to the cells image cut in 4: {e:.2e}")
        for h in (0.25, 0.5, 1.0, 2.0):
            t, img = (timings["quadrature"], images["quadrature"]) if h == 0.5 else ours("quadrature", h)
            err = np.max(np.abs(img[..., 0][bright] / R[bright] - 1))
            print(
                f"quadrature step {h:5.3g} voxel: {t:6.2f} s (ratio to volpath {t / t_vol:.2f}); max relative "
                f"difference to the 0.125-voxel image {err:.2e} (pixels > 10 % of peak), total R {img[..., 0].sum() / R.sum() - 1:+.2e}"
            )
    if args.scaling:
        scaling(args, ours_scene, timed, f)
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


def slope(work: list[float], seconds: list[float]) -> float:
    """Log-log slope of time against work: 1 = linear."""
    return float(np.polyfit(np.log(work), np.log(seconds), 1)[0])


def scaling(args: argparse.Namespace, ours_scene, timed, flame) -> None:
    """The quadrature's CPU time (all threads; on a shared machine it follows our work, wall time the load)
    against its work; each point the best of two runs."""
    from pyrosynth.scenes.fields import gaussian_flame

    def cpu(scene, spp: int) -> float:
        c0 = time.process_time()
        timed(scene, spp)
        return time.process_time() - c0

    def best(scene, spp: int) -> float:
        return min(cpu(scene, spp) for _ in range(2))

    res, spp = 256, 4
    rows = []
    for g in (64, 128, 256):
        fg = gaussian_flame(shape=(g, g, g), radius=0.006, height=0.05, peak_soot_volume_fraction=4e-6)
        rows.append((g, best(ours_scene("quadrature", 0.5, fg, res), spp)))
    print(f"scaling (CPU time), grid (image {res}^2, {spp} spp): " + ", ".join(f"{g}^3 {t:.2f} s" for g, t in rows))
    print(
        f"  log-log slope against voxels along a ray (n): {slope([g for g, _ in rows], [t for _, t in rows]):.2f} "
        "(1 = linear in the steps per ray)"
    )
    scene = ours_scene("quadrature", 0.5, flame, res)
    rows = [(s, best(scene, s)) for s in (4, 16, 64)]
    print(
        f"scaling (CPU time), spp (image {res}^2, grid {args.grid}^3): "
        + ", ".join(f"{s} spp {t:.2f} s" for s, t in rows)
    )
    print(f"  log-log slope against spp: {slope([s for s, _ in rows], [t for _, t in rows]):.2f} (1 = linear)")
    rows = [(r, best(ours_scene("quadrature", 0.5, flame, r), spp)) for r in (128, 256, 512)]
    print(
        f"scaling (CPU time), pixels ({spp} spp, grid {args.grid}^3): " + ", ".join(f"{r}^2 {t:.2f} s" for r, t in rows)
    )
    print(f"  log-log slope against pixels: {slope([r * r for r, _ in rows], [t for _, t in rows]):.2f} (1 = linear)")


if __name__ == "__main__":
    main()
