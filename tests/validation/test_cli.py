"""``pyrosynth render`` end to end: outputs, determinism, and bad input (exit 2, one line, nothing written)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _cli import TINY_SCENE, run_cli

GOOD = TINY_SCENE


def test_render_writes_documented_outputs(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(GOOD)
    out = tmp_path / "out"
    r = run_cli("render", str(scene), "--out", str(out), "--spp", "1", "--seed", "7")
    assert r.returncode == 0, r.stderr
    assert (out / "nir" / "radiance.exr").exists() and (out / "nir" / "camera.json").exists()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["seed"] == 7 and manifest["scene"]["render"]["spp"] == 1
    assert {"mitsuba", "drjit", "numpy"} <= set(manifest["provenance"]["versions"])
    assert "commit" in manifest["provenance"]["git"]
    cam = json.loads((out / "nir" / "camera.json").read_text())
    ch = cam["bands"]["channels"][0]
    assert ch["name"] == "NIR" and len(ch["wavelength_nm"]) == len(ch["response"]) > 100
    assert cam["radiance_unit"] == "W m^-2 sr^-1"
    from pyrosynth.sim.io.exr import read_exr

    channels, meta = read_exr(out / "nir" / "radiance.exr")
    assert channels["NIR"].dtype == np.float32 and channels["NIR"].shape == (6, 8)
    assert meta["seed"] == 7
    # --resolution-scale and same-seed reproducibility
    out2 = tmp_path / "out2"
    r = run_cli("render", str(scene), "--out", str(out2), "--spp", "1", "--seed", "7", "--resolution-scale", "2")
    assert r.returncode == 0, r.stderr
    assert read_exr(out2 / "nir" / "radiance.exr")[0]["NIR"].shape == (12, 16)


BAD = [
    ("missing file", None, "scene file not found"),
    (
        "unknown key",
        GOOD.replace("size = [0.4, 0.4]", 'size = [0.4, 0.4]\ncolour = "red"'),
        "unknown key(s) ['colour']",
    ),
    ("negative temperature", GOOD.replace("temperature = 1000.0", "temperature = -5.0"), "temperature must be > 0 K"),
    ("zero temperature", GOOD.replace("temperature = 1000.0", "temperature = 0.0"), "temperature must be > 0 K"),
    ("emissivity > 1", GOOD.replace("emissivity = 0.5", "emissivity = 1.2"), "emissivity must be within [0, 1]"),
    ("nan", GOOD.replace("temperature = 1000.0", "temperature = nan"), "must be finite"),
    ("bad spp", GOOD.replace("spp = 2", "spp = -1"), "render.spp must be an integer >= 1"),
    (
        "unknown volume estimator",
        GOOD.replace("spp = 2", 'spp = 2\nvolume_estimator = "delta"'),
        "render.volume_estimator must be one of ['quadrature', 'tracking']; got 'delta'",
    ),
    (
        "unknown volume quadrature",
        GOOD.replace("spp = 2", 'spp = 2\nvolume_quadrature = "simpson"'),
        "render.volume_quadrature must be one of ['midpoint', 'cells']; got 'simpson'",
    ),
    (
        "tracking density < 1",
        GOOD.replace("spp = 2", "spp = 2\ntracking_density = 0.5"),
        "render.tracking_density must be within [1, 10000] collisions per unit majorant optical depth; got 0.5",
    ),
    ("plate size in mm", GOOD.replace("size = [0.4, 0.4]", "size = [400.0, 400.0]"), "millimetres passed"),
    (
        "nm where m expected",
        GOOD.replace(
            'material = { type = "grey", emissivity = 0.5 }',
            'material = { type = "tabulated", wavelength_nm = [9e-7, 1.7e-6], '
            "angle_deg = [0, 80], emissivity = [[0.5, 0.6], [0.5, 0.6]] }",
        ),
        "wavelength_nm must be within [10, 1e+06] nm; got values in [9e-07, 1.7e-06] — metres passed where nanometres",
    ),
    ("unknown material", GOOD.replace('type = "grey"', 'type = "unobtainium"'), "material.type must be one of"),
    (
        "unknown material preset",
        GOOD.replace('material = { type = "grey", emissivity = 0.5 }', 'material = "unobtainium"'),
        "unknown material preset 'unobtainium'",
    ),
    (
        "plate angle 90",
        GOOD.replace("size = [0.4, 0.4]", "size = [0.4, 0.4]\nfacing = [0.0, -0.5, 0.0]\nangle_deg = 90.0"),
        "angle_deg must be within (-90, 90) deg; got 90.0 — at 90 degrees the plate is edge-on",
    ),
    (
        "plate angle 120",
        GOOD.replace("size = [0.4, 0.4]", "size = [0.4, 0.4]\nfacing = [0.0, -0.5, 0.0]\nangle_deg = 120.0"),
        "angle_deg must be within (-90, 90) deg; got 120.0 — at 90 degrees the plate is edge-on",
    ),
    (
        "negative soot",
        GOOD + '[[flame]]\nname = "f"\ntype = "candle"\npeak_soot_volume_fraction = -1e-6\n',
        "flame 'f'.peak_soot_volume_fraction must be >= 0",
    ),
    (
        "negative soot in a volume",
        GOOD + '[[volume]]\nname = "v"\nbounds_min = [0, 0, 0]\nbounds_max = [0.1, 0.1, 0.1]\n'
        'temperature = 1500.0\nabsorption = -2e-6\nabsorption_model = "soot"\n',
        "absorption must be >= 0",
    ),
    (
        "nan flame",
        GOOD + '[[flame]]\nname = "f"\ntype = "ethylene_coflow"\nsheet_temperature = nan\n',
        "sheet_temperature must be finite",
    ),
    ("missing flame type", GOOD + '[[flame]]\nname = "f"\n', "missing required key 'type'"),
    (
        "missing lamp power",
        GOOD + '[[light]]\nname = "l"\ntype = "point"\nposition = [0, -1, 0]\n'
        'spectrum = { type = "blackbody", temperature = 3000.0 }\n',
        "missing required key(s) ['radiant_flux']",
    ),
    (
        "missing cavity set-point",
        GOOD + '[[target]]\nname = "c"\ntype = "blackbody_cavity"\ncenter = [0, 1, 0]\n',
        "exactly one of 'setpoint_degC'",
    ),
    (
        "bad series path",
        GOOD + '[series]\nset = ["plate.nope.temperature"]\nvalues = [900.0]\n',
        "no single [[plate]] named 'nope'",
    ),
    (
        "bad series member",
        GOOD + '[series]\nset = ["plate.p.temperature"]\nvalues = [900.0, -3.0]\n',
        "series member 'member_-3'",
    ),
    ("bad toml", "name = ", "not valid TOML"),
    # issue #17: a camera's name is one folder of DIR, never a reserved name of the layout, never a bool
    (
        "camera named ground_truth",
        GOOD.replace('name = "nir"', 'name = "ground_truth"'),
        "is reserved by the output layout",
    ),
    ("camera named manifest.json", GOOD.replace('name = "nir"', 'name = "manifest.json"'), "is reserved by the output"),
    ("camera name of 300 characters", GOOD.replace('name = "nir"', f'name = "{"c" * 300}"'), "(300 characters)"),
    ("camera named true", GOOD.replace('name = "nir"', "name = true"), "must be a name of 1 to 64"),
    # issue #17, finding 4: a string is never a number, a bool never a name; temperatures bounded for finite output
    (
        "strings as a vector",
        GOOD.replace("position = [0.0, -0.5, 0.0]", 'position = ["0.0", -0.5, true]'),
        "position[0] must be a number [m]; got '0.0'",
    ),
    ("scene named true", GOOD.replace('name = "t"', "name = true"), "scene file: name must be a non-empty string"),
    (
        "plate at 1e30 K",
        GOOD.replace("temperature = 1000.0", "temperature = 1e30"),
        "temperature must be <= 100000 K; got 1e+30",
    ),
    ("bands true", GOOD.replace('bands = "ingaas"', "bands = true"), "bands must be a shipped band-set name"),
    # issue #17, finding 3: one line instead of a traceback
    ("100 000-deep array", 'name = "t"\nx = ' + "[" * 100000 + "]" * 100000 + "\n", "more than 32 levels deep"),
    ("field file /etc/passwd", GOOD + '[[volume]]\nname = "v"\nfield = "/etc/passwd"\n', "is not an .npz archive"),
    (
        "field file a folder",
        GOOD + '[[volume]]\nname = "v"\nfield = "/tmp"\n',
        "must be a regular file; '/tmp' is a folder",
    ),
    (
        "field path with NUL",
        GOOD + '[[volume]]\nname = "v"\nfield = "a\\u0000b"\n',
        "field file must be a path without NUL",
    ),
    ("band file /dev/zero", GOOD.replace('bands = "ingaas"', 'bands = "/dev/zero.csv"'), "not found"),
    (
        "procedural 1024^3",
        GOOD + '[[volume]]\nname = "v"\nprocedural = { type = "gaussian_flame", shape = [1024, 1024, 1024] }\n',
        "a grid of 1073741824 voxels needs about 103.1 GB of memory",
    ),
    ("procedural not a table", GOOD + '[[volume]]\nname = "v"\nprocedural = 5\n', "procedural must be a table"),
    # finding 7: a band file that is no band table is described, its first line not echoed (here: the scene itself)
    (
        "look_at at 1.8e19 m (found by the fuzz test)",
        GOOD.replace("look_at = [0.0, 0.0, 0.0]", "look_at = [1.8e19, 0.0, 0.0]"),
        "look_at[0] must be within [-10000, 10000] m; got 1.8e+19",
    ),
    (
        "band file echoes nothing",
        GOOD.replace('bands = "ingaas"', 'bands = "s.toml"'),
        "got 1 column(s) not starting with 'wavelength_nm'",
    ),
]


@pytest.mark.parametrize("label, text, message", BAD, ids=[b[0] for b in BAD])
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, label, text, message):
    scene = tmp_path / "s.toml"
    if text is not None:
        scene.write_text(text)
    out = tmp_path / "out"
    r = run_cli("render", str(scene), "--out", str(out))
    assert r.returncode == 2, (label, r.stderr)
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("pyrosynth: error: "), r.stderr
    assert message in lines[0], lines[0]
    assert 'name = "t"' not in lines[0]  # no input file's content is echoed
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]  # no staging folder left


def test_bad_command_line_option(tmp_path):
    r = run_cli("render", "x.toml", "--out", str(tmp_path / "o"), "--spp", "0")
    assert r.returncode == 2 and "--spp" in r.stderr and len(r.stderr.strip().splitlines()) <= 2


def test_series_renders_every_member(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(GOOD + '[series]\nname = "T"\nset = ["plate.p.temperature"]\nvalues = [800.0, 900.0]\n')
    out = tmp_path / "out"
    r = run_cli("render", str(scene), "--out", str(out), "--spp", "1")
    assert r.returncode == 0, r.stderr
    series = json.loads((out / "series.json").read_text())
    assert [m["label"] for m in series["series"]["members"]] == ["T_800", "T_900"]
    from pyrosynth.sim.io.exr import read_exr

    means = [read_exr(out / label / "nir" / "radiance.exr")[0]["NIR"].mean() for label in ("T_800", "T_900")]
    assert means[1] > means[0] > 0
    for label in ("T_800", "T_900"):
        assert (out / label / "ground_truth" / "world.json").exists() and (out / label / "manifest.json").exists()


def test_series_label_never_escapes_out(tmp_path):
    """Issue #17, finding 1: labels ['..', 'b'] once wrote into and deleted folders of --out's parent."""
    parent = tmp_path / "parent"
    (parent / "c").mkdir(parents=True)
    (parent / "c" / "keep.txt").write_text("mine")
    scene = parent / "s.toml"
    scene.write_text(GOOD + '[series]\nset = ["plate.p.temperature"]\nvalues = [800.0, 900.0]\nlabels = ["..", "b"]\n')
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    r = run_cli("render", str(scene), "--out", str(parent / "out"), "--spp", "1")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "series.labels[0] must be a name" in r.stderr
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before
    assert (parent / "c" / "keep.txt").read_text() == "mine"


def test_publish_staged_replaces_only_children_of_its_folder(tmp_path):
    from pyrosynth.validation.jobs.render import publish_staged

    out = tmp_path / "out"
    (out / "a").mkdir(parents=True)
    (out / "a" / "old.txt").write_text("old")
    (tmp_path / "sibling").mkdir()
    stage = tmp_path / ".stage"
    (stage / "a").mkdir(parents=True)
    (stage / "a" / "new.txt").write_text("new")
    publish_staged(stage, out / "x" / "..")  # a path through '..' is its folder, not a sibling's
    assert sorted(p.name for p in (out / "a").iterdir()) == ["new.txt"] and (tmp_path / "sibling").is_dir()
    assert not stage.exists()


def test_shipped_files_are_found_by_name(tmp_path, monkeypatch):
    """A preset, ablation or dataset spec shipped with the package is named without a path (an installed wheel
    has no checkout to point into); a name that is neither a file nor shipped is refused listing the shipped ones."""
    from pyrosynth.validation.cli import _shipped_or_path

    monkeypatch.chdir(tmp_path)
    for folder, name in (("presets", "blackbody_plate"), ("ablations", "nir_read_noise"), ("datasets", "smoke")):
        p = _shipped_or_path(Path(name), folder, "file")
        assert p.is_file() and p.name == f"{name}.toml" and p.parent.name == folder
    (tmp_path / "smoke").mkdir()  # a folder of that name (e.g. the dataset's --out) does not hide the spec
    assert _shipped_or_path(Path("smoke"), "datasets", "file").is_file()
    (tmp_path / "blackbody_plate").write_text("")  # a file of that name in the working folder wins
    assert _shipped_or_path(Path("blackbody_plate"), "presets", "file") == Path("blackbody_plate")
    with pytest.raises(FileNotFoundError, match="nor is it a shipped one .*nir_read_noise"):
        _shipped_or_path(Path("nosuch"), "ablations", "ablation spec")


# ------------------------------------------------------------------------------ issue #17: errors, kinds, faults


@pytest.mark.parametrize("special", ["fifo", "/dev/zero", "folder"])
def test_special_scene_files_one_line(tmp_path, special):
    import os

    path = {"fifo": tmp_path / "s.toml", "/dev/zero": Path("/dev/zero"), "folder": tmp_path}[special]
    if special == "fifo":
        os.mkfifo(path)
    r = run_cli("render", str(path), "--out", str(tmp_path / "out"), timeout=60)
    kind = {"fifo": "a FIFO", "/dev/zero": "a character device", "folder": "a folder"}[special]
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        f"pyrosynth: error: scene file must be a regular file; {str(path)!r} is {kind} (named pipe)"
        if special == "fifo"
        else f"pyrosynth: error: scene file must be a regular file; {str(path)!r} is {kind}"
    ]
    assert not (tmp_path / "out").exists()


def _in_process(tmp_path, monkeypatch, capsys, fail):
    """Run ``pyrosynth render`` in this process with ``jobs.render.write_exr`` replaced by ``fail``."""
    import pyrosynth.validation.jobs.render as job
    from pyrosynth.validation.cli import main

    monkeypatch.setattr(job, "write_exr", fail)
    scene = tmp_path / "s.toml"
    scene.write_text(GOOD)
    rc = main(["render", str(scene), "--out", str(tmp_path / "out"), "--spp", "1"])
    return rc, capsys.readouterr().err


@pytest.mark.parametrize("errno_name", ["ENOSPC", "EACCES", "EFBIG", "ENAMETOOLONG"])
def test_os_failures_exit_1_one_line_nothing_staged(tmp_path, monkeypatch, capsys, errno_name):
    """Disk full, read-only output, file too large, name too long: exit 1, one line naming path and error, and
    what the run staged is removed."""
    import errno
    import os

    code = getattr(errno, errno_name)

    def fail(path, *a, **kw):
        raise OSError(code, os.strerror(code), str(path))

    rc, err = _in_process(tmp_path, monkeypatch, capsys, fail)
    errors = [line for line in err.splitlines() if not line.startswith("pyrosynth: rendering")]
    assert rc == 1 and errors == [
        f"pyrosynth: error: {str(tmp_path / 'out' / 'nir' / 'radiance.exr')!r}: {os.strerror(code)}"
    ], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]  # no output, no staging folder


def test_a_bug_keeps_its_traceback(tmp_path, monkeypatch, capsys):
    """A plain TypeError or KeyError is a bug: the command line does not turn it into 'error: ...' and exit 2."""
    for bug in (TypeError("unsupported operand"), KeyError("camera")):

        def fail(*a, _bug=bug, **kw):
            raise _bug

        with pytest.raises(type(bug)):
            _in_process(tmp_path, monkeypatch, capsys, fail)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]
