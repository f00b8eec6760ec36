"""Flame tomography speed and memory (issue 15): recon's system matrix of the candle on a 64 × 32 × 32 grid from the
R8-like raw, and its non-negative solve.  Target: build + solve < 60 s and < 4 GB peak on the 2-core machine.

The camera is the ``candle_lightfield`` preset's ``raytrix_r8_like`` (3840 × 2160 px of 2.24 µm at ``--scale 1``),
aimed at the flame's middle (z = 27 mm), read out in a window round the flame (``--window`` columns × rows of the
full-resolution sensor, scaled with ``--scale``).  recon's matrix: every pixel inside its micro-image, principal rays
(``--rays-per-pixel`` 1) with the true camera parameters, rows binned ``--binning`` × ``--binning``
(:func:`pyrosynth.recon.tomography.plenoptic_system_matrix`).  The right-hand side is that matrix times the candle's
true emission on the grid (:func:`pyrosynth.sim.truth.tomography.emission_truth`, not timed): the solve's cost does
not depend on where b came from.  Solve: ``nnls`` (``--method projected``: FISTA, ``--iters`` iterations; or
``lsq_linear``; 10 iterations by default, the setting of the tomography cases, whose early stop regularises).  Prints the matrix's shape and nnz, the seconds of each stage, and the peak resident memory
(``resource.getrusage``: ``ru_maxrss``), and the load average (the machine is shared).

Usage: python benchmarks/bench_tomography.py [--scale 1.0] [--window 2500 760] [--binning 1] [--iters 10]
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PRESET = ROOT / "scenes" / "presets" / "candle_lightfield.toml"
GRID = {"bounds_min": (-0.0064, -0.0064, 0.004), "bounds_max": (0.0064, 0.0064, 0.052), "shape": (64, 32, 32)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", type=float, default=1.0, help="read-out scale of the R8 sensor (1 = 2.24 um pixels)")
    ap.add_argument("--window", type=int, nargs=2, default=(2500, 760), help="window [cols rows] at full resolution")
    ap.add_argument("--binning", type=int, default=1)
    ap.add_argument("--rays-per-pixel", type=int, default=1)
    ap.add_argument("--method", default="projected", choices=("projected", "lsq_linear"))
    ap.add_argument("--iters", type=int, default=10, help="projected NNLS iterations (the cases use 10)")
    a = ap.parse_args(argv)

    import tomllib

    import numpy as np

    from pyrosynth.recon.tomography import ReconGrid, plenoptic_system_matrix, solve
    from pyrosynth.scenes.fields import GridField
    from pyrosynth.sim.mitsuba.scene import parse_scene
    from pyrosynth.sim.physics.spectral import SpectralQuadrature
    from pyrosynth.sim.truth.tomography import VoxelGrid, emission_truth
    from pyrosynth.validation.cases.tomography import recon_camera_of

    print(f"load average before: {os.getloadavg()}")
    doc = tomllib.loads(PRESET.read_text(encoding="utf-8"))
    (table,) = doc["camera"]
    table.update(position=[0.0, -0.300, 0.027], look_at=[0.0, 0.0, 0.027])
    scene = parse_scene(doc, PRESET.parent)
    cam = scene.cameras[0]
    if a.scale != 1.0:
        cam = cam.scaled(a.scale)
    cols, rows = (max(1, round(v * a.scale)) for v in a.window)
    cam = cam.cropped((cols, rows))
    field = next(v for v in scene.world.volumes if isinstance(v, GridField))
    grid = ReconGrid(
        bounds_min_m=GRID["bounds_min"], bounds_max_m=GRID["bounds_max"], shape=GRID["shape"], frame="world"
    )
    truth = emission_truth(
        field, SpectralQuadrature(bands=cam.bands, nodes_per_band=8), VoxelGrid.like(grid), supersample=2
    )
    e = truth["emission_G"].ravel()
    t0 = time.perf_counter()
    model = recon_camera_of(cam)
    A, row_pixels = plenoptic_system_matrix(
        model,
        grid,
        rays_per_pixel=a.rays_per_pixel,
        binning=a.binning,
        microlens_focal_lengths_m=tuple(cam.optics.f_MLA),
    )
    t1 = time.perf_counter()
    b = A @ e
    t2 = time.perf_counter()
    opts = {"method": a.method} | ({"max_iter": a.iters} if a.method == "projected" else {})
    x = solve(A, b, solver="nnls", **opts)
    t3 = time.perf_counter()
    peak_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e9  # Linux: kilobytes
    print(
        f"camera: {cam.optics.resolution[0]} x {cam.optics.resolution[1]} px window of "
        f"{cam.optics.pixel_pitch * 1e6:.3g} um, binning {a.binning}, {a.rays_per_pixel} ray(s) per pixel"
    )
    print(f"grid: {GRID['shape']} (nz, ny, nx) = {grid.n_voxels} voxels")
    print(
        f"matrix: {A.shape[0]} x {A.shape[1]}, nnz {A.nnz} ({A.nnz / max(A.shape[0], 1):.1f} per row), "
        f"{(A.data.nbytes + A.indices.nbytes + A.indptr.nbytes) / 1e6:.0f} MB"
    )
    print(
        f"build {t1 - t0:.1f} s, solve ({a.method}{', ' + str(a.iters) + ' iterations' if a.method == 'projected' else ''})"
        f" {t3 - t2:.1f} s, total {t1 - t0 + t3 - t2:.1f} s (target < 60 s)"
    )
    print(f"residual |Ax - b|/|b| {np.linalg.norm(A @ x - b) / np.linalg.norm(b):.3g}")
    print(f"peak resident memory {peak_gb:.2f} GB (target < 4 GB)")
    print(f"load average after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
