"""Fit the ``raytrix_r8_lightfield`` sensor preset to Table 1 of the light-field paper (issue 12).

Run from the repository root (with the project's virtual environment)::

    python docs/fits/lightfield_table1.py            # fit and print the preset's values
    python docs/fits/lightfield_table1.py --bands    # also rewrite sim/physics/data/bands/rgb_raytrix_nir.csv

The band set ``rgb_raytrix_nir`` (the R8-like colour sensor *without* an IR-cut filter) is
written by :func:`band_table` from the analytic model in its header.  The fit: the noise-free
mean electrons of an on-axis pixel seeing a blackbody at 800–1000 °C through that band set and
the preset's optics (camera equation, :meth:`SensorModel.electrons_per_band_radiance`), then the
recorded grey value (offset + y)/(2^12 − 1), y = power_soft_clip(K g_b μ_e) — the model of
:mod:`pyrosynth.sim.sensor.response` — with the white-balance gains g_R, g_G, g_B, the exponent γ,
the soft-clip knee k and the black level (offset) free; minimax of the relative error over the
15 entries of Table 1 (a smooth L8 norm, then a check of the maximum).  The validation case
``lightfield_table1`` then renders and exposes the preset with noise and checks the match.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares, minimize

#: Table 1 of the light-field paper: grey values of the cavity at 800, 850, ..., 1000 °C (R, G, B) [-].
TABLE1_DEGC = (800.0, 850.0, 900.0, 950.0, 1000.0)
TABLE1 = (
    (0.137, 0.118, 0.145),
    (0.235, 0.201, 0.243),
    (0.404, 0.326, 0.396),
    (0.796, 0.675, 0.801),
    (0.992, 0.902, 0.977),
)

#: Band model (see the CSV header): visible peaks/widths of rgb_raytrix, NIR leak onset and level.
_VIS = {"R": (610.0, 28.0, 24.0), "G": (530.0, 30.0, 32.0), "B": (460.0, 26.0, 30.0)}
_ONSET_NM = {"R": 650.0, "G": 790.0, "B": 800.0}
_LEAK, _ONSET_WIDTH_NM, _SI_START_NM, _SI_WIDTH_NM = 0.5, 15.0, 700.0, 250.0


def band_table(step_nm: float = 2.0) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Wavelengths [nm] and the peak-normalised responses S_R, S_G, S_B [-] of ``rgb_raytrix_nir``."""
    lam = np.arange(380.0, 1100.0 + step_nm / 2, step_nm)
    si = np.where(lam > _SI_START_NM, np.exp(-(((lam - _SI_START_NM) / _SI_WIDTH_NM) ** 2)), 1.0)
    out = {}
    for k, (p, left, right) in _VIS.items():
        vis = np.exp(-0.5 * ((lam - p) / np.where(lam < p, left, right)) ** 2)
        S = vis + _LEAK * si / (1.0 + np.exp(-(lam - _ONSET_NM[k]) / _ONSET_WIDTH_NM))
        out[k] = S / S.max()
    return lam, out


def write_bands(path: Path) -> None:
    """Rewrite the band-set CSV: its header (kept from the file) and the table of :func:`band_table`."""
    header = [line for line in path.read_text(encoding="utf-8").splitlines() if line.startswith("#")]
    lam, S = band_table()
    rows = [f"{l:.1f},{S['R'][i]:.8f},{S['G'][i]:.8f},{S['B'][i]:.8f}" for i, l in enumerate(lam)]
    path.write_text("\n".join([*header, "wavelength_nm,R,G,B", *rows]) + "\n", encoding="utf-8")


def mean_electrons(sensor, bands) -> np.ndarray:
    """Noise-free photo-electrons of an on-axis pixel, shape (5 set-points, 3 bands) [e⁻]."""
    k = sensor.electrons_per_band_radiance(bands)
    T = np.array(TABLE1_DEGC) + 273.15
    return np.array([[float(ch.band_radiance(t)) * k[i] for i, ch in enumerate(bands.channels)] for t in T])


def grey_values(
    e: np.ndarray, *, gain: float, channel_gains, gamma: float, clip_knee: float, offset: float, bit_depth: int = 12
) -> np.ndarray:
    """Recorded grey values (offset + y)/(2^bits − 1) [-] of mean electrons ``e`` (…, 3) [e⁻]."""
    from pyrosynth.sim.sensor.response import power_soft_clip

    top = 2**bit_depth - 1
    x = (e * gain * np.asarray(channel_gains)).astype(np.float32)
    y = power_soft_clip(x, top - offset, gamma, clip_knee).astype(np.float64)
    return np.minimum(offset + y, top) / top


def fit(sensor, bands) -> dict:
    """The fitted channel_gains, gamma, clip_knee and offset [DN of the 12-bit scale] and the errors [%]."""
    e = mean_electrons(sensor, bands)
    tab = np.array(TABLE1)
    top = sensor.adc_max

    def unpack(th):
        return dict(
            channel_gains=tuple(float(v) for v in np.exp(th[:3])),
            gamma=float(th[3]),
            clip_knee=float(th[4]),
            offset=float(th[5]) * top,
        )

    def residual(th):
        return (grey_values(e, gain=sensor.gain, **unpack(th)) / tab - 1).ravel()

    lo, hi = [-3.0, -3.0, -3.0, 0.3, 0.05, 0.0], [3.0, 3.0, 3.0, 3.0, 1.0, 0.2]
    best = None
    for g0 in (0.8, 1.2, 1.6):  # least squares from a few starts, then minimax (L8) from the best
        for k0 in (0.5, 0.7, 0.9):
            res = least_squares(residual, [0.5, 0.3, 0.8, g0, k0, 0.05], bounds=(lo, hi))
            if best is None or res.cost < best.cost:
                best = res

    def cost(th):
        if np.any(th < lo) or np.any(th > hi):
            return np.inf
        return float(np.sum(residual(th) ** 8)) ** 0.125

    best = minimize(
        cost, best.x, method="Nelder-Mead", options={"maxiter": 20000, "maxfev": 20000, "xatol": 1e-8, "fatol": 1e-12}
    )
    p = unpack(best.x)
    err = 100 * (grey_values(e, gain=sensor.gain, **p) / tab - 1)
    return {**p, "errors_pct": err, "electrons": e}


def main(argv: list[str]) -> int:
    from pyrosynth.sim.physics.spectral import load_band_set
    from pyrosynth.sim.sensor.presets import sensor_preset

    if "--bands" in argv:
        write_bands(Path(__file__).resolve().parents[2] / "sim" / "physics" / "data" / "bands" / "rgb_raytrix_nir.csv")
    sensor = sensor_preset("raytrix_r8_lightfield")
    r = fit(sensor, load_band_set("rgb_raytrix_nir"))
    np.set_printoptions(precision=4, suppress=True)
    print("mean electrons (rows 800..1000 degC; R, G, B):\n", r["electrons"].round(0))
    print(f"channel_gains = [{', '.join(f'{g:.4f}' for g in r['channel_gains'])}]")
    print(
        f"gamma = {r['gamma']:.4f}\nclip_knee = {r['clip_knee']:.4f}\noffset = {r['offset']:.2f}  # DN of the 12-bit scale"
    )
    print(
        "error vs Table 1 [%]:\n",
        r["errors_pct"].round(2),
        "\nmax |error| [%]:",
        np.abs(r["errors_pct"]).max().round(2),
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
