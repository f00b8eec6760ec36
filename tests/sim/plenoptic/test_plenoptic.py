"""Plenoptic camera parameters: presets against the papers, validation, the f-number warning, files and tables.

Oracles: the papers' printed numbers (calibration paper Table I and sec. I/III, the
light-field paper sec. 4), the thin-lens equation, Mitsuba's own ``look_at``.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from pyrosynth.sim.plenoptic.camera import PlenopticCamera, look_at_matrix, plenoptic_from_dict
from pyrosynth.sim.plenoptic.optics import PRESETS, FNumberMismatchWarning, PlenopticOptics, preset_parameters
from tests.validation.test_cli import run_cli

SMALL = dict(
    resolution=(64, 48), pixel_pitch=2.24e-6, f_main=35e-3, focus_distance=0.3, l_m=0.28e-3, p=100e-6, f_MLA=(0.42e-3,)
)


def no_warning(**kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return PlenopticOptics(**kw)


def test_r29_like_reproduces_table_I():
    """Table I: l_m = 0.5922 mm, S_v = −2.575 mm, L = 48.63 mm; the 270 mm virtual focal plane; D = 4 mm; matched."""
    o = no_warning(**preset_parameters("r29_like"))
    assert o.resolution == (6576, 4384) and o.pixel_pitch == 5.5e-6
    assert o.L == pytest.approx(48.63e-3, rel=1e-12)
    assert o.l_m == pytest.approx(0.5922e-3, rel=1e-12)
    assert o.S_v_focus == pytest.approx(-2.575e-3, rel=1e-9)  # through f_MLA: 1/S_v = 1/f − 1/l_m
    assert o.focus_distance == pytest.approx(0.270, rel=1e-9)  # thin lens 1/a + 1/(L − S_v) = 1/f_main
    assert o.D == 4e-3 and o.N_main == pytest.approx(o.N_MLA, rel=1e-12)  # eq. 17 by construction of p
    assert o.principal_point_px == (3190.8, 2545.1)
    assert o.derived_dict()["beta_m"] == pytest.approx(0.5922 / -2.575, rel=1e-9)


def test_raytrix_r8_like_matches_light_field_paper():
    o = no_warning(**preset_parameters("raytrix_r8_like"))
    assert o.f_main == 35e-3 and o.pixel_pitch == 2.24e-6 and o.focus_distance == 0.3
    assert o.N_MLA == pytest.approx(2.8, rel=1e-12)  # "F-number of the MLA is 2.8"
    assert o.main_aperture_sides == 5 and o.n_types == 3 and o.mla_layout == "hexagonal"
    # type 0 focuses the 300 mm plane: thin lens twice (eq. 1 main lens, eq. 2 microlens)
    b = 1 / (1 / 35e-3 - 1 / 0.3)
    assert o.L - b == pytest.approx(1 / (1 / 0.42e-3 - 1 / o.l_m), rel=1e-12)
    for t in o.derived_dict()["lens_types"]:
        assert -t["virtual_depth_in_focus"] == pytest.approx([3, 2, 5][t["type"]], rel=1e-9)
    assert all(src for _v, src in PRESETS["raytrix_r8_like"].values())


def test_f_number_mismatch_warning_fires_for_f1_4_with_f2_8_microlenses():
    """Light-field paper sec. 4: f/1.4 main lens, F/2.8 MLA, candle at 300 mm → L/D ≈ 1.55 vs l_m/d = 2.8."""
    kw = preset_parameters("raytrix_r8_like")
    with pytest.warns(FNumberMismatchWarning, match=r"L/D = 1\.55.*l_m/d = 2\.8"):
        o = PlenopticOptics(**{**kw, "D": 35e-3 / 1.4})
    assert not o.derived_dict()["f_numbers_matched"]
    no_warning(**kw)  # matched: silent


@pytest.mark.parametrize("ratio, warns", [(1.049, False), (0.951, False), (1.051, True), (0.949, True)])
def test_f_number_tolerance_is_5_percent(ratio, warns):
    o = no_warning(**SMALL)
    kw = {**SMALL, "D": o.L / (o.N_MLA * ratio)}
    if warns:
        with pytest.warns(FNumberMismatchWarning):
            PlenopticOptics(**kw)
    else:
        no_warning(**kw)


@pytest.mark.parametrize(
    "change, message",
    [
        ({"p": -100e-6}, "p (microlens pitch) must be within (0, 0.1] m; got -0.0001"),
        ({"p": 0.5e-3, "d": 0.5e-3, "resolution": (64, 48)}, "larger than the sensor"),
        ({"focus_distance": -0.3}, "focus behind the lens"),
        ({"focus_distance": 0.02}, "focus behind the lens"),
        ({"d": 120e-6}, "d must be <= pitch"),
        ({"f_MLA": (1e-3, 2e-3)}, "1 or 3 focal lengths"),
        ({"p": 100.0}, "micrometres passed"),
        ({"l_m": 0.0}, "l_m must be within (0, 0.1] m; got 0.0"),
        ({"f_MLA": (0.28e-3,)}, "microlenses focused at infinity"),
        ({"main_aperture_sides": 2}, "main_aperture_sides must be 0"),
        ({"mla_layout": "square"}, "mla_layout must be one of"),
        ({"transmittance": 1.5}, "transmittance must be within (0, 1]"),
        ({"L": 0.04}, "give L or focus_distance, not both"),
    ],
)
def test_invalid_parameters_are_named(change, message):
    with pytest.raises(ValueError) as err:
        PlenopticOptics(**{**SMALL, **change})
    assert message in str(err.value)


def test_parameter_file_round_trip(tmp_path):
    """camera.json's ``parameters`` block is the parameter file: reading it back gives the same optics."""
    o = no_warning(**{**preset_parameters("raytrix_r8_like"), "mla_rotation_deg": 3.0, "mla_offset": (1e-6, -2e-6)})
    text = json.dumps(o.to_dict())
    o2 = PlenopticOptics.from_dict(json.loads(text))
    assert o2.to_dict() == o.to_dict()
    with pytest.raises(ValueError, match="unknown key"):
        PlenopticOptics.from_dict({**o.to_dict(), "focal": 1.0})


def test_scaled_keeps_sensor_area_and_optics():
    o = no_warning(**preset_parameters("raytrix_r8_like"))
    s = o.scaled(0.25)
    assert s.resolution == (960, 540)
    np.testing.assert_allclose(s.sensor_size, o.sensor_size, rtol=1e-12)
    assert (s.L, s.D, s.p, s.l_m) == (o.L, o.D, o.p, o.l_m)
    # the optical axis still meets the sensor at the same physical point (its centre here)
    assert s.principal_point_px == pytest.approx(((960 - 1) / 2, (540 - 1) / 2), abs=1e-9)


def test_cropped_keeps_pixels_and_micro_images():
    """A central crop: same pixel pitch and optics; every lens's micro-image centre moves by the crop's offset."""
    from pyrosynth.sim.plenoptic.geometry import microlens_table

    o = no_warning(**preset_parameters("r29_like"))
    c = o.cropped((200, 150))
    du, dv = (6576 - 200) // 2, (4384 - 150) // 2
    assert c.resolution == (200, 150) and c.pixel_pitch == o.pixel_pitch and (c.D, c.p) == (o.D, o.p)
    assert c.L == pytest.approx(o.L, rel=1e-15)  # re-derived from the focus distance: round-off
    assert c.principal_point_px == pytest.approx((3190.8 - du, 2545.1 - dv), abs=1e-9)
    full, crop = microlens_table(o), microlens_table(c)
    k = full.ids(crop.ij[:, 0], crop.ij[:, 1])
    assert len(crop) > 100 and np.all(k >= 0)
    np.testing.assert_allclose(crop.micro_image_centre_px, full.micro_image_centre_px[k] - [du, dv], atol=1e-9)
    for bad, kind in [((0, 10), ValueError), ((7000, 10), ValueError), ((10.5, 10), TypeError)]:  # 10.5: not an integer
        with pytest.raises(kind, match="crop resolution"):
            o.cropped(bad)


def test_sensor_takes_the_cameras_f_number_pixel_and_transmittance():
    """Pixel values are E/(π sin²θ_m): the sensor's camera equation π τ/(4N²) must equal π sin²θ_m with τ = 1, i.e.
    N = 1/(2 sin θ_m) = √(1/4 + (l_m/d)²) (exact for a disk of diameter d at distance l_m)."""
    from pyrosynth.sim.physics.constants import C, H
    from pyrosynth.sim.plenoptic.camera import plenoptic_sensor_model

    cam = plenoptic_from_dict(
        dict(TABLE, resolution=[96, 64], sensor={"preset": "cmos_rgb_plenoptic", "gain": 1.0}), "camera 'lf'"
    )
    o, s = cam.optics, cam.sensor
    assert s.f_number == pytest.approx(math.sqrt(0.25 + (o.l_m / o.d) ** 2), rel=1e-12)
    assert s.pixel_pitch == o.pixel_pitch == 2.24e-6 and s.optics_transmittance == 1.0 and s.gain == 1.0
    ch = cam.bands["G"]
    m = float(np.max(ch.response / ch.wavelength))
    direct = s.pixel_area * s.integration_time * math.pi * o.sin2_theta_m * ch.quantum_efficiency_peak / (m * H * C)
    assert s.electrons_per_band_radiance(cam.bands)[1] == pytest.approx(direct, rel=1e-12)
    assert cam.to_dict()["sensor"]["f_number"] == s.f_number
    assert cam.scaled(0.5).sensor.pixel_pitch == s.pixel_pitch  # previews keep the full-resolution pixel
    for key in ("f_number", "pixel_pitch", "optics_transmittance"):
        with pytest.raises(ValueError, match=f"'{key}'.*set by the plenoptic camera"):
            plenoptic_sensor_model({"preset": "cmos_rgb_plenoptic", key: 0.5}, o, "camera 'lf'")
    with pytest.raises(ValueError, match="needs f_number"):
        PlenopticCamera(
            name="lf",
            bands=cam.bands,
            optics=o,
            position=(0, -0.3, 0),
            look_at=(0, 0, 0),
            sensor=s.with_overrides(f_number=1.4),
        )


def test_look_at_matrix_equals_mitsuba(mi):
    args = ([0.1, -0.3, 0.02], [0.0, 0.05, 0.03], [0.0, 0.2, 1.0])
    ours = look_at_matrix(*args)
    theirs = np.array(mi.ScalarTransform4f().look_at(origin=args[0], target=args[1], up=args[2]).matrix)
    np.testing.assert_allclose(ours, theirs, atol=1e-6)  # Mitsuba's scalar transform is float32


TABLE = {
    "name": "lf",
    "model": "plenoptic",
    "preset": "raytrix_r8_like",
    "position": [0.0, -0.3, 0.0],
    "look_at": [0.0, 0.0, 0.0],
}


def test_scene_table_preset_and_overrides():
    cam = plenoptic_from_dict(dict(TABLE, resolution=[96, 64], L=0.04), "camera 'lf'")
    assert isinstance(cam, PlenopticCamera) and cam.resolution == (96, 64)
    assert cam.optics.L == 0.04 and cam.optics.focus_distance != 0.3  # L replaced the preset's focus distance
    assert cam.bands.names == ("R", "G", "B")
    with pytest.warns(FNumberMismatchWarning):
        cam = plenoptic_from_dict(dict(TABLE, main_f_number=1.4), "camera 'lf'")
    assert cam.optics.D == pytest.approx(35e-3 / 1.4)
    for bad, kind, msg in [
        ({"focal": 1}, ValueError, "unknown key(s) ['focal']"),
        ({"L": 0.04, "focus_distance": 0.3}, ValueError, "not both"),
        ({"preset": "r99"}, ValueError, "preset must be one of"),
        ({"f_MLA": "x"}, TypeError, "f_MLA[0] must be a number [m]; got 'x'"),
    ]:  # wrong kind
        with pytest.raises(kind) as err:
            plenoptic_from_dict(dict(TABLE, **bad), "camera 'lf'")
        assert msg in str(err.value) and str(err.value).startswith("camera 'lf'")
    del_preset = {k: v for k, v in TABLE.items() if k != "preset"}
    with pytest.raises(ValueError, match="missing key"):
        plenoptic_from_dict(del_preset, "camera 'lf'")


SCENE = """
name = "lf"
[render]
spp = 1
[[camera]]
name = "lf"
model = "plenoptic"
preset = "raytrix_r8_like"
resolution = [120, 90]
position = [0.0, -0.3, 0.0]
look_at = [0.0, 0.0, 0.0]
EXTRA
[[plate]]
name = "p"
center = [0.0, 0.0, 0.0]
size = [0.1, 0.1]
temperature = 1000.0
material = { type = "grey", emissivity = 1.0 }
"""


@pytest.mark.parametrize(
    "extra, message",
    [
        ("p = -1e-4", "p (microlens pitch) must be within (0, 0.1] m; got -0.0001"),
        ("p = 2e-3\nd = 2e-3", "larger than the sensor"),
        ("focus_distance = -0.3", "focus behind the lens"),
        ('sensor = { preset = "cmos_rgb_plenoptic", f_number = 1.4 }', "set by the plenoptic camera"),
    ],
)
def test_cli_rejects_invalid_camera_with_exit_2(tmp_path, extra, message):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE.replace("EXTRA", extra))
    r = run_cli("render", str(scene), "--out", str(tmp_path / "out"))
    assert r.returncode == 2
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("pyrosynth: error: camera 'lf'") and message in lines[0], r.stderr
    assert not (tmp_path / "out").exists()


def test_cli_warns_in_one_line_for_f1_4(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE.replace("EXTRA", "main_f_number = 1.4"))
    r = run_cli("render", str(scene), "--out", str(tmp_path / "out"), "--spp", "1")
    assert r.returncode == 0, r.stderr
    warn = [line for line in r.stderr.splitlines() if "warning" in line]
    assert len(warn) == 1 and warn[0].startswith("pyrosynth: warning: plenoptic camera: image-side f-numbers"), r.stderr
    assert math.isfinite(
        json.loads((tmp_path / "out" / "lf" / "camera.json").read_text())["derived"]["N_main_image_side"]
    )
