"""What the lab's data-sheet bands and set-points cost the default suite's band methods (docs/knowledge.md).

A Monte Carlo over lab-knowledge seeds through recon's own calibration and inversion, noise-free and isolated:
the calibration series is the exact band radiance at the true set-points, fitted with the lab's data-sheet
band (``fit_band_response``: gain and offset, as the suite's pipelines; for ``candle_tomography`` with each band's
shift fitted too, and read with the fitted bands), then inverted at the test temperatures.
Prints, per quantity, the standard deviation and the 99.73 % quantile of |error| (the 3σ coverage the
thresholds use), and the set-point accuracy's cost at its bound.

Run: ``.venv/bin/python docs/budgets/knowledge_costs.py [N_SEEDS]`` (default 300; about a minute).
"""

from __future__ import annotations

import sys

import numpy as np

from pyrosynth.recon.lab_data import BlackbodySeries
from pyrosynth.recon.radiometric_calibration import fit_band_response
from pyrosynth.recon.ratio import band_ratio_inverter
from pyrosynth.sim.physics.spectral import load_band_set
from pyrosynth.validation.knowledge import LabKnowledge

RGB, NIR = load_band_set("rgb_raytrix"), load_band_set("ingaas")
T_EXPOSURE = 1e-3  # [s]; any value: the fits are linear in it


def _series(bands, names, cal_T, typed_T):
    return BlackbodySeries(
        temperature=typed_T,
        integration_time=T_EXPOSURE,
        signals={n: 1e6 * T_EXPOSURE * bands[n].band_radiance(cal_T) for n in names},
    )


def ratio_error(
    kn: LabKnowledge,
    cal_T: np.ndarray,
    test_T: np.ndarray,
    typed_T: np.ndarray | None = None,
    fit_shift_nm: float | None = None,
):
    """Relative error [%] of the R/G band-ratio temperature at ``test_T`` after a cavity calibration at ``cal_T``;
    with ``fit_shift_nm`` the lab fits each band's shift on the series and reads with the fitted bands
    (``candle_tomography``'s ``fit_band_shift_nm``)."""
    sheet = {c.name: kn.datasheet_channel(c, camera="rgb") for c in (RGB["R"], RGB["G"])}
    ser = _series(RGB, "RG", cal_T, cal_T if typed_T is None else typed_T)
    m = {n: fit_band_response(ser, sheet[n], fit_shift_nm=fit_shift_nm) for n in "RG"}
    used = sheet if fit_shift_nm is None else {n: m[n].band for n in "RG"}
    inv = band_ratio_inverter(used["R"], used["G"], 0.0)
    L = {n: m[n].band_radiance(1e6 * T_EXPOSURE * RGB[n].band_radiance(test_T), T_EXPOSURE) for n in "RG"}
    return 100 * (inv(L["R"] / L["G"]) / test_T - 1)


def fitted_ratio_error(kn: LabKnowledge, cal_T: np.ndarray, test_T: np.ndarray, typed_T: np.ndarray | None = None):
    """:func:`ratio_error` with the bands fitted within ±10 nm."""
    return ratio_error(kn, cal_T, test_T, typed_T, fit_shift_nm=10.0)


def nir_error(kn: LabKnowledge, cal_T: np.ndarray, test_T: np.ndarray, typed_T: np.ndarray | None = None):
    """Relative error [%] of the NIR radiance temperature (band-response calibration) at ``test_T``."""
    sheet = kn.datasheet_channel(NIR["NIR"], camera="nir")
    ser = _series(NIR, ["NIR"], cal_T, cal_T if typed_T is None else typed_T)
    m = fit_band_response(ser, sheet)
    L = m.band_radiance(1e6 * T_EXPOSURE * NIR["NIR"].band_radiance(test_T), T_EXPOSURE)
    return 100 * (sheet.band_temperature(L) / test_T - 1)


def main(n: int = 300) -> None:
    cavity = np.arange(800.0, 1001.0, 50.0) + 273.15
    in_range = np.arange(800.0, 1001.0, 25.0) + 273.15
    rows = {
        "ratio_band, max over 800-1000 °C": (ratio_error, cavity, in_range, True),
        "ratio_band at 1200 K": (ratio_error, cavity, np.array([1200.0]), False),
        "ratio_band at 1700 K": (ratio_error, cavity, np.array([1700.0]), False),
        "ratio_band at 1800 K": (ratio_error, cavity, np.array([1800.0]), False),
        # candle_tomography: the bands fitted on the cavity (+-10 nm), read at the candle's hottest flame voxel
        "ratio_band at 1662 K, bands fitted (+-10 nm)": (fitted_ratio_error, cavity, np.array([1662.0]), False),
        "NIR band response, max over 800-1000 °C": (nir_error, cavity, in_range, True),
        "NIR band response at 633 K (plates, 573-698 K)": (
            nir_error,
            np.array([573.15, 598.15, 623.15, 648.15, 673.15, 698.15]),
            np.array([633.15]),
            False,
        ),
    }
    print(f"data-sheet bands ({n} seeds): std and 99.73 % quantile of |error| [%]")
    for label, (f, cal, test, take_max) in rows.items():
        e = np.array([f(LabKnowledge(seed=s), cal, test) for s in range(n)])
        e = np.abs(e).max(axis=1) if take_max else np.abs(e[:, 0])
        print(f"  {label:50s} std {np.std(e):.3f}  q99.73 {np.percentile(e, 99.73):.3f}")
    print("set-point accuracy at its bound (+-0.25 % of the reading in °C, exact bands), max |error| [%]")
    exact = LabKnowledge(oracle=True)
    for label, (f, cal, test, _take_max) in rows.items():
        worst = max(
            float(np.max(np.abs(f(exact, cal, test, typed_T=273.15 + (cal - 273.15) * (1 + s * 0.0025)))))
            for s in (-1, 1)
        )
        print(f"  {label:50s} {worst:.3f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 300)
