"""Measurement (issue 15's claim): clipping an unconstrained LSQR solution vs the non-negative solve, on a phantom.

A synthetic axisymmetric flame (hot sheath 1000–1800 K around a cooler core, soot κ up to 50 m⁻¹ at 600 nm with
α = 1.39) on a 24 × 16 × 16 grid of 8 mm, 520.7 mm in front of a 200 × 150 px window of the r29-like plenoptic camera
(principal rays, recon's own matrix: no model error), band emission ∫ κ_λ B_λ(T) S dλ of the shipped R and G
bands; b = A e + Gaussian noise of σ = 0.3 %, 1 % and 3 % of the peak row.  Scored inside the true flame (both
bands' true emission >= 5 % of their peak): mean |ΔT|/T of the two-colour ratio.  ``-s`` prints the table that
docs/tomography.md quotes; the assertions hold what was measured with margins for the noise draw.
"""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.recon.camera_data import NominalChannel
from pyrosynth.recon.tomography import (
    ReconGrid,
    plenoptic_system_matrix,
    solve,
    valid_voxels,
    voxel_temperature_ratio,
)

ALPHA = 1.39
Z0 = 0.5207


def _phantom(grid):
    C = grid.centres()
    x, y, z = C[..., 0], C[..., 1], C[..., 2] - Z0
    r = np.hypot(x, z)  # the flame's axis along the camera's y (vertical in the image)
    h = np.clip((y + 0.004) / 0.008, 0, 1)
    T = 1000 + 800 * np.exp(-(((r - 0.0018) / 0.0012) ** 2)) * np.sin(np.pi * h) ** 0.5
    kappa = 50.0 * np.exp(-(((r - 0.0015) / 0.0015) ** 2)) * np.sin(np.pi * h)  # [m^-1] at 600 nm
    return T, kappa


def _emission(T, kappa, ch):
    from pyrosynth.sim.physics.radiometry import band_radiance

    s = (ch.wavelength / 600e-9) ** -ALPHA
    return kappa * s.max() * band_radiance(T, ch.wavelength, ch.response, s / s.max())


@pytest.mark.slow
def test_clipped_lsqr_and_nnls_inside_the_flame():
    from test_tomography_matrix import _camera

    from pyrosynth.sim.physics.spectral import load_band_set

    cam, _ = _camera(resolution=(200, 150))
    bands = {
        c.name: NominalChannel(name=c.name, wavelength=c.wavelength, response=c.response, effective_wavelength=6e-7)
        for c in load_band_set("rgb_raytrix").channels
    }
    g = ReconGrid(
        bounds_min_m=(-0.004, -0.004, Z0 - 0.004), bounds_max_m=(0.004, 0.004, Z0 + 0.004), shape=(24, 16, 16)
    )
    T, kappa = _phantom(g)
    e = {b: _emission(T, kappa, bands[b]) for b in ("R", "G")}
    inside = valid_voxels(e["R"]) & valid_voxels(e["G"])
    A, _ = plenoptic_system_matrix(cam, g, dtype=np.float64)
    rng = np.random.default_rng(0)
    rows = []
    for noise in (0.003, 0.01, 0.03):
        sol = {}
        for b in ("R", "G"):
            y0 = A @ e[b].ravel()
            y = y0 + rng.normal(0, noise * y0.max(), y0.shape)
            x = solve(A, y, solver="lsqr").reshape(g.shape)
            sol["lsqr", b] = x
            sol["negative", b] = float(np.mean(x < 0))
            sol["nnls", b] = solve(A, y, solver="nnls").reshape(g.shape)
        out = {"noise": noise, "negative_fraction": 0.5 * (sol["negative", "R"] + sol["negative", "G"])}
        for name in ("lsqr", "nnls"):
            xR, xG = np.maximum(sol[name, "R"], 0), np.maximum(sol[name, "G"], 0)  # clipping (a no-op for nnls)
            Tr = voxel_temperature_ratio(xR, xG, bands["R"], bands["G"], ALPHA, valid=inside)
            err = np.abs(Tr[inside] - T[inside]) / T[inside]
            own = valid_voxels(xR) & valid_voxels(xG)
            out[name] = {
                "mean_pct": 100 * float(np.nanmean(err)),
                "no_T_pct": 100 * float(np.mean(np.isnan(err))),
                "own_valid": int(own.sum()),
                "own_valid_outside": int((own & ~inside).sum()),
            }
        rows.append(out)
    print(f"\ninside the true flame: {int(inside.sum())} of {g.n_voxels} voxels; {A.shape[0]} rows")
    for r in rows:
        print(
            f"noise {100 * r['noise']:.1f} %: LSQR negative in {100 * r['negative_fraction']:.0f} % of voxels; "
            f"clipped LSQR {r['lsqr']['mean_pct']:.1f} % ({r['lsqr']['no_T_pct']:.1f} % without T), "
            f"NNLS {r['nnls']['mean_pct']:.1f} % ({r['nnls']['no_T_pct']:.1f} %); voxels >= 5 % of the solved peak: "
            f"LSQR {r['lsqr']['own_valid']} ({r['lsqr']['own_valid_outside']} outside the flame), "
            f"NNLS {r['nnls']['own_valid']} ({r['nnls']['own_valid_outside']} outside)"
        )
    for r in rows:
        # measured: the two within 0.5 percentage points, both <= 6 % (the toy: 23 % vs 4 %)
        assert abs(r["lsqr"]["mean_pct"] - r["nnls"]["mean_pct"]) < 1.5
        assert max(r["lsqr"]["mean_pct"], r["nnls"]["mean_pct"]) < 8.0
        # one view, ±3° of aperture: the solved emission spreads in depth beyond the flame
        assert r["nnls"]["own_valid_outside"] > 0.5 * inside.sum()
