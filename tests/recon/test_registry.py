"""The method registry and the lab-data containers: names, metadata, wiring and validation."""

from __future__ import annotations

import inspect

import numpy as np
import pytest
from _lab import NIR_CAMERA, RGB_CAMERA, SET_POINTS_K, T_EXPOSURE, nir_camera, rgb_camera

from pyrosynth.recon import methods
from pyrosynth.recon.lab_data import Frame
from pyrosynth.recon.methods import MethodInputs, TemperatureResult
from pyrosynth.recon.registry import (
    CALIBRATION_MODELS,
    METHODS,
    MethodInfo,
    available_methods,
    calibrate_camera,
    get_method,
    run_method,
)


@pytest.fixture(scope="module")
def rgb_inputs():
    cal = calibrate_camera("band_response", rgb_camera().series(SET_POINTS_K, T_EXPOSURE), RGB_CAMERA)
    frame = Frame(
        signals={c: np.full((2, 3), rgb_camera().body(c, 1150.0, T_EXPOSURE)) for c in "RGB"},
        integration_time=T_EXPOSURE,
    )
    return MethodInputs(frame=frame, camera=RGB_CAMERA, calibration=cal)


def test_available_methods():
    assert available_methods() == ("ratio_Wien", "ratio_band", "radiance_temperature", "true_Wien", "true_band")


def test_unknown_method_lists_the_available_ones(rgb_inputs):
    with pytest.raises(
        ValueError,
        match="unknown method 'ratio_planck'; available: ratio_Wien, ratio_band, "
        "radiance_temperature, true_Wien, true_band",
    ):
        run_method("ratio_planck", rgb_inputs)
    with pytest.raises(TypeError, match="must be a string"):
        get_method(3)


def test_unknown_option_is_refused(rgb_inputs):
    with pytest.raises(ValueError, match=r"has no option\(s\) \['emissivity'\]"):
        run_method("ratio_band", rgb_inputs, emissivity=0.5)


@pytest.mark.parametrize("name", available_methods())
def test_metadata_matches_the_function(name):
    info = get_method(name)
    params = inspect.signature(info.function).parameters
    kw = {k: p.default for k, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY}
    # every documented option exists with the same default, and nothing undocumented
    assert dict(info.options) == kw
    assert info.calibration in ("temperature", "spectral_radiance", "band_radiance")
    assert info.channels in (1, 2)
    assert info.reference


def test_calibration_registry_metadata_matches_the_fits():
    series = rgb_camera().series(SET_POINTS_K, T_EXPOSURE)
    for name in CALIBRATION_MODELS.names():
        info = CALIBRATION_MODELS[name]
        params = inspect.signature(info.fit).parameters
        kw = {k: p.default for k, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY}
        assert dict(info.options) == kw
        model = info.fit(series, RGB_CAMERA["R"])
        for capability in info.provides:  # what the registry promises, the fitted model has
            assert callable(getattr(model, capability))
        assert model.kind == name


def test_run_method_is_the_function(rgb_inputs):
    a = run_method("ratio_band", rgb_inputs, alpha=0.5)
    b = methods.ratio_band(rgb_inputs, alpha=0.5)
    np.testing.assert_array_equal(a.temperature, b.temperature)
    assert isinstance(a, TemperatureResult) and a.method == "ratio_band"
    assert a.options["alpha"] == 0.5 and a.options["channels"] == ("R", "G")


def test_a_new_method_is_added_without_touching_the_registry_module(rgb_inputs):
    def hottest_channel(inputs, *, scale=1.0):
        T = run_method("radiance_temperature", inputs, channel="R").temperature * scale
        return TemperatureResult(temperature=T, method="hottest", options={"scale": scale})

    extended = METHODS.with_entry(
        MethodInfo(
            name="hottest",
            function=hottest_channel,
            summary="test",
            reference="none",
            channels=1,
            calibration="temperature",
            options={"scale": 1.0},
        )
    )
    assert "hottest" in extended and "hottest" not in METHODS
    r = run_method("hottest", rgb_inputs, registry=extended, scale=2.0)
    assert r.temperature == pytest.approx(2 * 1150.0, rel=1e-6)
    with pytest.raises(ValueError, match="already registered"):
        extended.with_entry(extended["hottest"])


def test_method_checks_what_it_needs(rgb_inputs):
    with pytest.raises(ValueError, match="has no band_radiance"):
        cubic = calibrate_camera("cubic_greylevel", rgb_camera().series(SET_POINTS_K, T_EXPOSURE), RGB_CAMERA)
        run_method("ratio_band", MethodInputs(frame=rgb_inputs.frame, camera=RGB_CAMERA, calibration=cubic))
    with pytest.raises(ValueError, match="no calibration for channel 'G'"):
        run_method(
            "ratio_Wien",
            MethodInputs(frame=rgb_inputs.frame, camera=RGB_CAMERA, calibration={"R": rgb_inputs.calibration["R"]}),
        )
    with pytest.raises(ValueError, match="pass channel="):
        run_method("radiance_temperature", rgb_inputs)
    with pytest.raises(ValueError, match="has no channel 'NIR'"):
        run_method("ratio_band", rgb_inputs, channels=("R", "NIR"))
    with pytest.raises(ValueError, match="two different channels"):
        run_method("ratio_band", rgb_inputs, channels=("R", "R"))


def test_nir_single_channel_default():
    cal = calibrate_camera("ew2", nir_camera().series(SET_POINTS_K, 1e-4), NIR_CAMERA)
    frame = Frame(signals={"NIR": np.array([[nir_camera().body("NIR", 1100.0, 1e-4)]])}, integration_time=1e-4)
    r = run_method("radiance_temperature", MethodInputs(frame=frame, camera=NIR_CAMERA, calibration=cal))
    assert r.options["channel"] == "NIR"
    assert r.temperature[0, 0] == pytest.approx(1100.0, rel=2e-3)  # the 0.2 %


# --------------------------------------------------------------------------- containers


def test_frame_validation():
    with pytest.raises(ValueError, match="same shape"):
        Frame(signals={"R": np.zeros((2, 3)), "G": np.zeros((3, 2))}, integration_time=1e-3)
    with pytest.raises(ValueError, match="does not match"):
        Frame(signals={"R": np.zeros((2, 3))}, dark={"R": np.zeros((3, 3))}, integration_time=1e-3)
    with pytest.raises(ValueError, match="integration_time must be > 0 s"):
        Frame(signals={"R": np.zeros((2, 3))}, integration_time=-1e-3)
    with pytest.raises(ValueError, match="must be finite"):
        Frame(signals={"R": np.array([np.nan])}, integration_time=1e-3)
    with pytest.raises(TypeError, match="mapping"):
        Frame(signals=np.zeros((2, 3)), integration_time=1e-3)
    f = Frame(signals={"R": np.array([[10.0, 4095.0]])}, dark={"R": 2.0}, integration_time=1e-3, saturation_dn=4095)
    np.testing.assert_array_equal(f.net("R"), [[8.0, np.nan]])
    with pytest.raises(ValueError, match="no channel 'G'"):
        f.net("G")


def test_inputs_validation(rgb_inputs):
    with pytest.raises(ValueError, match=r"calibration\['G'\] is a model of channel 'R'"):
        MethodInputs(frame=rgb_inputs.frame, camera=RGB_CAMERA, calibration={"G": rgb_inputs.calibration["R"]})
    with pytest.raises(TypeError, match="Frame"):
        MethodInputs(frame={"R": 1}, camera=RGB_CAMERA, calibration={})
    with pytest.raises(ValueError, match="nanometres"):
        from pyrosynth.recon.camera_data import NominalChannel

        NominalChannel(name="X", wavelength=[500.0, 600.0], response=[1.0, 1.0], effective_wavelength=550e-9)


def test_inputs_results_models_and_registries_pickle(rgb_inputs):
    """The harness ships these to Dask workers: they must survive pickling unchanged."""
    import pickle

    back = pickle.loads(pickle.dumps(rgb_inputs))
    a = run_method("ratio_band", rgb_inputs)
    b = run_method("ratio_band", back)
    np.testing.assert_array_equal(a.temperature, b.temperature)
    r = pickle.loads(pickle.dumps(a))
    assert r.options == a.options and r.method == "ratio_band"
    assert pickle.loads(pickle.dumps(METHODS)).names() == METHODS.names()
    for name in ("ew3", "power", "polynomial"):
        m = calibrate_camera(name, nir_camera().series(SET_POINTS_K, 1e-4), NIR_CAMERA)["NIR"]
        m2 = pickle.loads(pickle.dumps(m))
        assert m2.temperature(1e4, 1e-4) == m.temperature(1e4, 1e-4)


def test_dark_that_would_enlarge_the_image_is_refused():
    with pytest.raises(ValueError, match="does not match"):
        Frame(signals={"R": np.zeros(3)}, dark={"R": np.zeros((2, 3))}, integration_time=1e-3)
