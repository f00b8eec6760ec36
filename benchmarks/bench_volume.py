"""Emissive-volume rendering speed: ours (``thermal_transfer``) vs Mitsuba's ``volpath``.

A 512×512 image of a 128³ soot-flame grid at 16 spp, RGB bands.  Ours integrates
emission and absorption at 8 Gauss nodes per band (24 wavelengths, no spectral noise),
twice: with the deterministic midpoint quadrature (``estimator = "quadrature"``, the
default: noise-free, a lookup every half voxel) and with the unbiased collision estimator
(``estimator = "tracking"``, q = 1: Monte Carlo like ``volpath``; its pixel noise and its
mean's deviation from the quadrature image are printed);
``volpath`` renders the same grid as an absorbing-only heterogeneous medium (σ_t = κ at
650 nm, albedo 0) in front of a uniform environment, through a ``specfilm`` with the same
three responses (4 sampled wavelengths per ray).  Same resolution, same spp, one run.
Each renderer is run once to compile its kernels, then timed on a second run.

Usage: python benchmarks/bench_volume.py [--res 512] [--grid 128] [--spp 16] [--step-study]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--res", type=int, default=512)
    ap.add_argument("--grid", type=int, default=128)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--nodes", type=int, default=8)
    ap.add_argument(
        "--step-study",
        action="store_true",
        help="also time the quadrature at step_voxels 0.25, 1 and 2 against a 0.125-voxel reference",
    )
    args = ap.parse_args()

    from pyrosynth.sim.mitsuba.variant import use_variant

    mi = use_variant("llvm_ad_spectral")
    import drjit as dr

    from pyrosynth.scenes.fields import gaussian_flame
    from pyrosynth.sim.mitsuba.render import render_bands
    from pyrosynth.sim.physics.spectral import SpectralQuadrature, load_band_set

    n = args.grid
    f = gaussian_flame(shape=(n, n, n), radius=0.006, height=0.05, peak_soot_volume_fraction=4e-6)
    lo, hi = np.array(f.bounds_min), np.array(f.bounds_max)
    M = np.eye(4)
    M[:3, :3] = np.diag(hi - lo)
    M[:3, 3] = lo
    centre = (lo + hi) / 2
    sensor = {
        "type": "perspective",
        "fov": 16.0,
        "to_world": mi.ScalarTransform4f().look_at(
            origin=[centre[0], -0.2, centre[2]], target=list(centre), up=[0, 0, 1]
        ),
        "film": {"type": "hdrfilm", "width": args.res, "height": args.res},
    }
    bands = load_band_set("rgb_raytrix")

    # ---- ours, both estimators
    quad = SpectralQuadrature(bands=bands, nodes_per_band=args.nodes)
    timings, images = {}, {}

    def ours(estimator: str, step_voxels: float) -> tuple[float, np.ndarray]:
        grid = {
            "type": "emissive_grid",
            "temperature": mi.TensorXf(f.temperature.astype(np.float32)[..., None]),
            "absorption": mi.TensorXf(f.absorption.astype(np.float32)[..., None]),
            "absorption_model": "soot",
            "step_voxels": step_voxels,
            "estimator": estimator,
            "to_world": mi.ScalarTransform4f(M.tolist()),
        }
        scene = mi.load_dict(
            {
                "type": "scene",
                "integrator": {"type": "thermal_transfer", "max_depth": 1, "flame": grid},
                "sensor": sensor,
            }
        )
        render_bands(scene, quad, spp=1, seed=0)  # compile
        t0 = time.perf_counter()
        image = render_bands(scene, quad, spp=args.spp, seed=1)
        return time.perf_counter() - t0, image

    for estimator in ("quadrature", "tracking"):
        timings[estimator], images[estimator] = ours(estimator, 0.5)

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
    t0 = time.perf_counter()
    np.asarray(mi.render(vol, spp=args.spp, seed=1))  # the copy waits for the asynchronous kernels
    t_vol = time.perf_counter() - t0

    rays = args.res * args.res * args.spp
    print(f"image {args.res}x{args.res}, grid {n}^3, {args.spp} spp, {rays / 1e6:.1f} M camera rays")
    for estimator, t in timings.items():
        print(
            f"thermal_transfer, {estimator:10s} ({quad.n_nodes} wavelengths, emission+absorption): {t:7.2f} s  "
            f"({rays / t / 1e6:.2f} Mrays/s)   ratio to volpath {t / t_vol:.2f}"
        )
    print(
        f"volpath (4 sampled wavelengths, absorption only):                   {t_vol:7.2f} s  "
        f"({rays / t_vol / 1e6:.2f} Mrays/s)   (target: ratio <= 1)"
    )
    exact, mc = images["quadrature"][..., 0], images["tracking"][..., 0]
    bright = exact > 0.1 * exact.max()
    print(
        f"flame peak band radiance R: {exact.max():.4g} W m^-2 sr^-1; tracking vs quadrature: "
        f"total R {mc.sum() / exact.sum() - 1:+.2e}, pixel noise (rms rel., pixels > 10 % of peak) "
        f"{np.sqrt(np.mean((mc[bright] / exact[bright] - 1) ** 2)):.1%}"
    )
    if args.step_study:  # the quadrature's step error (O(h²)) against its time
        _, ref = ours("quadrature", 0.125)
        R = ref[..., 0]
        for h in (0.25, 0.5, 1.0, 2.0):
            t, img = (timings["quadrature"], images["quadrature"]) if h == 0.5 else ours("quadrature", h)
            err = np.max(np.abs(img[..., 0][bright] / R[bright] - 1))
            print(
                f"quadrature step {h:5.3g} voxel: {t:6.2f} s (ratio to volpath {t / t_vol:.2f}); max relative "
                f"difference to the 0.125-voxel image {err:.2e} (pixels > 10 % of peak), total R {img[..., 0].sum() / R.sum() - 1:+.2e}"
            )


if __name__ == "__main__":
    main()
