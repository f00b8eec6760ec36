"""Regression tests of ratio_band_median3 on the example's dataset, read through pyrosynth's DatasetReader.

Only what a lab has goes into the method: each sample's raw frame (``SampleView.lab()``), the dataset's dark and
blackbody sessions, the camera's data-sheet bands.  The plate's true temperature (the sample's parameters) is
used for scoring only.
"""

from __future__ import annotations

import numpy as np
import pytest
from my_method import RATIO_BAND_MEDIAN3

from pyrosynth.recon.camera_data import NominalCamera, NominalChannel
from pyrosynth.recon.lab_data import Frame
from pyrosynth.recon.methods import MethodInputs
from pyrosynth.recon.registry import METHODS, calibrate_camera, run_method
from pyrosynth.sim.physics.spectral import load_band_set
from pyrosynth.validation.datasets.reader import DatasetReader
from pyrosynth.validation.lab import EFFECTIVE_WAVELENGTHS, blackbody_series, centre_roi, dark_levels

#: The built-in methods and this package's one.
REGISTRY = METHODS.with_entry(RATIO_BAND_MEDIAN3)
#: Per-pixel scatter of the median against the plain ratio's: the median of 9 independent normal values has
#: 1.25 / 3 = 0.42 of their standard deviation; overlapping windows correlate neighbours (measured 0.39-0.46 on
#: this dataset), 0.6 leaves room for another noise draw.
SCATTER_RATIO = 0.6


def nominal_rgb() -> NominalCamera:
    """The camera as its data sheet gives it: the band set and the lab's effective wavelengths."""
    bands = load_band_set("rgb_raytrix")
    return NominalCamera(
        name="rgb",
        channels=tuple(
            NominalChannel(
                name=c.name,
                wavelength=c.wavelength,
                response=c.response,
                effective_wavelength=EFFECTIVE_WAVELENGTHS[c.name],
            )
            for c in bands.channels
        ),
    )


@pytest.fixture(scope="module")
def lab(dataset):
    """Calibration from the dataset's sessions, and every sample's frame with its true plate temperature."""
    reader = DatasetReader(dataset)
    sessions = reader.calibration_sessions()
    darks = dark_levels(sessions["darks"] / "rgb", "rgb")
    series = blackbody_series(sessions["blackbody"] / "rgb", "rgb", roi=centre_roi((12, 16)), darks=darks)
    camera = nominal_rgb()
    calibration = calibrate_camera("band_response", series, camera, channels=("R", "G"))
    frames = []
    for sample in reader.samples():
        cam = sample.lab()["rgb"]
        t = float(cam.metadata["integration_time_s"])
        dark = darks[round(t, 12)]
        frame = Frame(
            signals={k: v.astype(float) for k, v in cam.frames.items()},
            integration_time=t,
            dark={k: np.full(v.shape, dark[k]) for k, v in cam.frames.items()},
        )
        frames.append((sample.params["plate.plate.temperature"], frame))
    return camera, calibration, frames


def _temperatures(lab, method):
    camera, calibration, frames = lab
    out = []
    for truth, frame in frames:
        res = run_method(method, MethodInputs(frame=frame, camera=camera, calibration=calibration), registry=REGISTRY)
        out.append((truth, res.temperature))
    return out


def test_reads_the_plate_temperature_of_every_sample(lab):
    """The view's median temperature is the plate's: within 3 standard errors of the plain ratio's per-pixel
    scatter (the sensor's shot noise, ~2.5 % per pixel at 1150 K) plus 0.2 % for the calibration (band-response
    fit on five set-points, its extrapolation by < 0.1 % outside 1073-1273 K)."""
    plain = dict(_temperatures(lab, "ratio_band"))
    for truth, T in _temperatures(lab, "ratio_band_median3"):
        assert np.isfinite(T).all(), "the plate fills the view: every pixel has a temperature"
        tolerance = 3 * np.std(plain[truth]) / np.sqrt(T.size) + 0.002 * truth
        assert abs(np.median(T) - truth) <= tolerance, f"{truth} K: median {np.median(T):.1f} K"


def test_less_scatter_and_no_larger_error_than_ratio_band(lab):
    """The median's point: less scatter than the plain ratio it filters, and no larger mean error."""
    plain = _temperatures(lab, "ratio_band")
    median = _temperatures(lab, "ratio_band_median3")
    for (truth, a), (_, b) in zip(plain, median, strict=True):
        assert np.std(b) <= SCATTER_RATIO * np.std(a), f"{truth} K: {np.std(b):.1f} K vs {np.std(a):.1f} K"
        assert np.mean(np.abs(b - truth)) <= np.mean(np.abs(a - truth)), f"{truth} K"


def test_no_temperature_where_the_ratio_has_none(lab):
    """A pixel without a signal gets no temperature; the median never fills it from its neighbours."""
    camera, calibration, frames = lab
    _, frame = frames[-1]
    signals = {k: v.copy() for k, v in frame.signals.items()}
    signals["G"][5, 7] = 0.0  # a dead pixel: below the dark, no net signal
    dead = Frame(signals=signals, integration_time=frame.integration_time, dark=frame.dark)
    res = run_method(
        "ratio_band_median3", MethodInputs(frame=dead, camera=camera, calibration=calibration), registry=REGISTRY
    )
    assert np.isnan(res.temperature[5, 7]) and np.isfinite(np.delete(res.temperature.ravel(), 5 * 16 + 7)).all()
    assert np.isnan(res.details["ratio_band_temperature"][5, 7])
