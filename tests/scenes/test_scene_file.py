"""Scene files: parsing, defaults, strictness."""

from __future__ import annotations

import tomllib

import pytest

from pyrosynth.scenes.scene_file import parse_world


def doc(text: str) -> dict:
    return tomllib.loads(text)


def test_plate_and_volumes_parse():
    w = parse_world(
        doc("""
[[plate]]
name = "p"
center = [0, 0, 0]
size = [0.1, 0.2]
temperature = 900.0
material = { type = "conductor", nk = "Fe" }
[[volume]]
name = "gas"
bounds_min = [-0.01, -0.01, 0.0]
bounds_max = [0.01, 0.01, 0.02]
geometry = "sphere"
temperature = 1500.0
absorption = 20.0
[[volume]]
name = "flame"
procedural = { type = "gaussian_flame", shape = [8, 6, 6] }
soot = { alpha = 1.39 }
""")
    )
    assert [p.name for p in w.plates] == ["p"] and w.plates[0].size == (0.1, 0.2)
    assert [v.name for v in w.volumes] == ["gas", "flame"]
    assert w.volumes[1].soot.alpha == 1.39 and w.volumes[1].shape == (8, 6, 6)


@pytest.mark.parametrize(
    "text, match",
    [
        (
            '[[plate]]\nname="p"\ncenter=[0,0,0]\nsize=[1,1]\nmaterial={type="grey",emissivity=1}',
            "missing required key",
        ),
        (
            '[[plate]]\nname="p"\ncenter=[0,0]\nsize=[1,1]\ntemperature=5.0\nmaterial={type="grey",emissivity=1}',
            r"center must be a list of 3 numbers \[m\]; got \[0, 0\]",
        ),
        (
            '[[plate]]\nname="p"\ncenter=[0,0,0]\nsize=[1,1]\ntemperature=5.0\nnormal=[0,0,0]\nmaterial={type="grey",emissivity=1}',
            "non-zero",
        ),
        (
            '[[volume]]\nname="v"\nbounds_min=[0,0,0]\nbounds_max=[1,1,1]\ntemperature=900.0\nabsorption=-1.0',
            "absorption must be >= 0",
        ),
        ('[[volume]]\nname="v"\nprocedural={type="gaussian_flame"}\ntemperature=5.0', "do not apply"),
        ('[[volume]]\nname="v"\nfield="nope.npz"', "field file not found"),
    ],
)
def test_bad_world_tables(text, match):
    with pytest.raises((ValueError, FileNotFoundError), match=match):
        parse_world(doc(text))


def test_duplicate_names():
    with pytest.raises(ValueError, match="unique"):
        parse_world(
            doc("""
[[plate]]
name = "a"
center = [0, 0, 0]
size = [1, 1]
temperature = 300.0
material = { type = "grey", emissivity = 1 }
[[plate]]
name = "a"
center = [0, 0, 1]
size = [1, 1]
temperature = 300.0
material = { type = "grey", emissivity = 1 }
""")
        )


def test_flame_target_light_tables_parse(world_toml):
    w = parse_world(doc(world_toml))
    silver, grad = w.plates
    assert silver.temperature == pytest.approx(633.15) and silver.angle_deg == 40.0
    assert silver.material.name == "silver_painted_copper"
    assert grad.temperature_map.shape == (4, 32) and grad.temperature == pytest.approx(900.0)
    (flame,) = w.volumes
    assert flame.name == "candle" and flame.shape == (24, 12, 12) and flame.soot.alpha == 1.39
    assert flame.description["type"] == "candle"
    cavity, board = w.targets
    assert cavity.temperature == pytest.approx(1123.15) and cavity.setpoint_degC == 850.0
    assert board.corner_positions().shape == (24, 3)
    lamp, speckle = w.lights
    assert lamp.radiant_flux == 50.0 and speckle.pattern.shape == (48, 64) and speckle.spectrum.narrowband


def test_flame_render_grid_resamples_conservatively():
    w = parse_world(
        doc('[[flame]]\nname="f"\ntype="ethylene_coflow"\nshape=[40,16,16]\noversample=1\nrender_grid={shape=[20,8,8]}')
    )
    g = w.volumes[0]
    assert g.shape == (20, 8, 8) and g.description["resampled"]["method"] == "average"


@pytest.mark.parametrize(
    "text, match",
    [
        (
            '[[flame]]\nname="f"\ntype="candle"\npeak_soot_volume_fraction=-1e-6',
            "peak_soot_volume_fraction must be >= 0",
        ),
        ('[[flame]]\nname="f"\ntype="candle"\nflame_height=nan', "flame_height must be finite"),
        ('[[flame]]\nname="f"\ntype="bonfire"', "type must be one of"),
        ('[[flame]]\nname="f"\ntype="candle"\nframe=2', "unknown key"),
        (
            '[[plate]]\nname="p"\ncenter=[0,0,0]\nsize=[1,1]\ntemperature=500.0\nmaterial="black_coating"\n'
            "facing=[0,-1,0]\nangle_deg=90.0",
            r"angle_deg must be within \(-90, 90\)",
        ),
        (
            '[[plate]]\nname="p"\ncenter=[0,0,0]\nsize=[1,1]\ntemperature=500.0\nmaterial="unobtainium"',
            "unknown material preset",
        ),
        (
            '[[plate]]\nname="p"\ncenter=[0,0,0]\nsize=[1,1]\ntemperature=500.0\nmaterial="black_coating"\n'
            "normal=[0,-1,0]\nfacing=[0,-1,0]",
            "not both",
        ),
        (
            '[[plate]]\nname="p"\ncenter=[0,0,0]\nsize=[1,1]\ntemperature=500.0\nmaterial="black_coating"\nangle_deg=10.0',
            "need 'facing'",
        ),
        (
            '[[plate]]\nname="p"\ncenter=[0,0,0]\nsize=[1,1]\ntemperature=500.0\ntemperature_degC=300.0\n'
            'material="black_coating"',
            "only one of",
        ),
        ('[[target]]\nname="c"\ntype="blackbody_cavity"\ncenter=[0,0,0]', "exactly one of 'setpoint_degC'"),
        ('[[target]]\nname="c"\ntype="checkerboard"\ncenter=[0,0,0]', "missing required key"),
        (
            '[[light]]\nname="l"\ntype="point"\nposition=[0,0,0]\nradiant_flux=5.0\n'
            'spectrum={type="gaussian",peak_nm=940.0,fwhm_nm=-5.0}',
            "fwhm",
        ),
        (
            '[[light]]\nname="l"\ntype="projector"\nposition=[0,0,0]\nlook_at=[0,1,0]\nfov_deg=30.0\n'
            'radiant_intensity=1.0\nspectrum={type="gaussian",peak_nm=940.0,fwhm_nm=50.0}\n'
            'pattern={type="random_cloud",fill=1.0}',
            r"fill must be within \(0, 1\) \[-\]; got 1.0",
        ),
    ],
)
def test_bad_new_tables(text, match):
    with pytest.raises(ValueError, match=match):
        parse_world(doc(text))


def test_series_expansion(world_toml):
    WORLD = world_toml
    from pyrosynth.scenes.scene_file import expand_series

    d = doc(
        WORLD + '[series]\nname = "setpoint"\nset = ["target.cavity.setpoint_degC"]\nvalues = [800.0, 850.0, 1000.0]\n'
    )
    members = expand_series(d)
    assert [m[0] for m in members] == ["setpoint_800", "setpoint_850", "setpoint_1000"]
    temps = [parse_world(m[2]).targets[0].temperature for m in members]
    assert temps == pytest.approx([1073.15, 1123.15, 1273.15])
    assert members[0][2]["name"] == "w_setpoint_800" and "series" not in members[0][2]
    assert d["target"][0]["setpoint_degC"] == 850.0  # the base document is not modified
    two = expand_series(
        doc(
            WORLD + '[series]\nset = ["plate.silver.angle_deg", "light.lamp.spectrum.temperature"]\n'
            "values = [[0.0, 2800.0], [30.0, 3200.0]]\n"
        )
    )
    assert [m[0] for m in two] == ["member_000", "member_001"]
    w = parse_world(two[1][2])
    assert w.plates[0].angle_deg == 30.0 and w.lights[0].spectrum.temperature == 3200.0
    assert expand_series(doc(WORLD)) is None


@pytest.mark.parametrize(
    "series, match",
    [
        ('set = ["target.nope.setpoint_degC"]\nvalues = [1.0]', "no single"),
        ('set = ["bogus.cavity.x"]\nvalues = [1.0]', "no table 'bogus'"),
        ('set = ["a.b", "c.d"]\nvalues = [1.0]', r"values\[0\] must be a list of 2"),
        ('set = ["target.cavity.setpoint_degC"]\nvalues = []', "non-empty"),
        ('set = ["target.cavity.setpoint_degC"]\nvalues = [1.0, 2.0]\nlabels = ["a", "a"]', "unique"),
        ('set = ["target.cavity.setpoint_degC"]\nvalues = [1.0]\ncolour = 3', "unknown key"),
        # issue #17: a label is one folder inside DIR: never '.', '..', a path, a reserved name or too long
        (
            'set = ["target.cavity.setpoint_degC"]\nvalues = [1.0, 2.0]\nlabels = ["..", "b"]',
            r"series.labels\[0\] must be a name",
        ),
        ('set = ["target.cavity.setpoint_degC"]\nvalues = [1.0]\nlabels = ["."]', r"series.labels\[0\] must be a name"),
        (
            'set = ["target.cavity.setpoint_degC"]\nvalues = [1.0]\nlabels = ["a/../b"]',
            r"series.labels\[0\] must be a name",
        ),
        (
            'set = ["target.cavity.setpoint_degC"]\nvalues = [1.0]\nlabels = ["ground_truth"]',
            "reserved by the output layout",
        ),
        (
            'set = ["target.cavity.setpoint_degC"]\nvalues = [1.0]\nlabels = ["manifest.json"]',
            "reserved by the output layout",
        ),
        ('set = ["target.cavity.setpoint_degC"]\nvalues = [1.0, 2.0]\nlabels = ["a", "A"]', "unique"),
        ('name = ".."\nset = ["target.cavity.setpoint_degC"]\nvalues = [1.0]', r"series.name must be a name"),
        (f'name = "{"x" * 70}"\nset = ["target.cavity.setpoint_degC"]\nvalues = [1.0]', r"series.name must be a name"),
    ],
)
def test_bad_series(series, match, world_toml):
    from pyrosynth.scenes.scene_file import expand_series

    WORLD = world_toml
    with pytest.raises(ValueError, match=match):
        expand_series(doc(WORLD + "[series]\n" + series + "\n"))


def test_flickering_flame_table_is_seeded():
    text = (
        '[[flame]]\nname="fl"\ntype="flickering"\nbase_flame="candle"\nframe=2\nn_frames=4\nseed=3\n'
        "shape=[16,8,8]\noversample=1\ncorrelation_length=0.003\n"
    )
    a = parse_world(doc(text)).volumes[0]
    b = parse_world(doc(text)).volumes[0]
    c = parse_world(doc(text.replace("seed=3", "seed=4"))).volumes[0]
    assert a.description["frame"] == 2 and a.description["base_model"]["label"].startswith("candle")
    import numpy as np

    assert np.array_equal(a.absorption, b.absorption) and not np.array_equal(a.absorption, c.absorption)
    with pytest.raises(ValueError, match="frame must be an integer within"):
        parse_world(doc(text.replace("frame=2", "frame=4")))
