"""The one family of input checks: wrong kind → TypeError, bad value → ValueError naming key, value and unit."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from pyrosynth.scenes import checks
from pyrosynth.scenes.checks import (
    BAND_RANGE_M,
    FIELD_FILE_MAX_BYTES,
    NAME_MAX_CHARS,
    RESERVED_NAMES,
    TEMPERATURE_MAX_K,
    TEXT_FILE_MAX_BYTES,
    TOML_MAX_DEPTH,
    WAVELENGTH_RANGE_M,
    WORLD_EXTENT_M,
    InputError,
    InputTypeError,
    available_memory_bytes,
    boolean,
    check_keys,
    choice,
    finite_array,
    folder_name,
    get_choice,
    get_number,
    get_text,
    get_vector,
    grid_memory,
    number,
    output_folder,
    positive,
    prefixed,
    read_text_file,
    regular_file,
    table_list,
    temperature,
    text,
    toml_depth,
    vector,
    wavelength,
    wavelength_array,
)

NOT_NUMBERS = [True, False, np.bool_(True), "1.0", None, [1.0], {"v": 1.0}]


def test_every_public_name_is_tested_here():
    tested = {name for name in checks.__all__ if name in globals()}
    assert tested == set(checks.__all__)


# ------------------------------------------------------------------------------ number


@pytest.mark.parametrize("value", NOT_NUMBERS)
def test_number_refuses_what_is_not_a_number_with_a_type_error(value):
    with pytest.raises(TypeError, match=r"sensor 'a': gain must be a number \[DN/e-\]; got "):
        number(value, "sensor 'a': gain", "DN/e-")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float32("nan")])
def test_number_refuses_nan_and_infinity(value):
    with pytest.raises(ValueError, match=r"gain must be a finite number \[DN/e-\]; got"):
        number(value, "gain", "DN/e-")
    with pytest.raises(ValueError, match=r"gain must be finite and > 0 DN/e-; got"):
        number(value, "gain", "DN/e-", low=0.0, low_open=True)


def test_number_accepts_python_and_numpy_numbers_as_float():
    for v in (2, 2.5, np.float32(2.5), np.int64(2), np.array(2.5)):
        got = number(v, "x", "m")
        assert type(got) is float and got == float(v)
    assert number(math.inf, "t", "e-", low=100.0, infinite=True) == math.inf
    with pytest.raises(ValueError, match="must be >= 100"):
        number(-math.inf, "t", "e-", low=100.0, infinite=True)
    with pytest.raises(ValueError, match="finite"):
        number(math.nan, "t", "e-", infinite=True)  # NaN never passes


@pytest.mark.parametrize(
    "low_open, high_open, inside, outside, rule",
    [
        (False, False, [0.0, 0.5, 1.0], [-1e-12, 1.0 + 1e-12], r"within \[0, 1\]"),
        (True, False, [1e-12, 1.0], [0.0], r"within \(0, 1\]"),
        (False, True, [0.0, 0.999], [1.0], r"within \[0, 1\)"),
        (True, True, [0.5], [0.0, 1.0], r"within \(0, 1\)"),
    ],
)
def test_number_range_ends_open_or_closed(low_open, high_open, inside, outside, rule):
    for v in inside:
        assert number(v, "fill", "-", low=0.0, high=1.0, low_open=low_open, high_open=high_open) == v
    for v in outside:
        with pytest.raises(ValueError, match=rf"^pattern fill must be {rule} \[-\]; got {v!r}$"):
            number(v, "pattern fill", "-", low=0.0, high=1.0, low_open=low_open, high_open=high_open)


def test_number_one_sided_ranges_and_the_likely_slip():
    with pytest.raises(ValueError, match=r"^sensor 'a': read_noise must be >= 0 e- rms; got -1.0$"):
        number(-1.0, "sensor 'a': read_noise", "e- rms", low=0.0)
    with pytest.raises(ValueError, match=r"^dt must be < 10 s; got 10.0$"):
        number(10.0, "dt", "s", high=10.0, high_open=True)
    with pytest.raises(ValueError, match=r"pitch must be <= 0.001 m; got 30.0 — micrometres passed"):
        number(30.0, "pitch", "m", high=1e-3, hint="micrometres passed where metres are expected?")
    with pytest.raises(ValueError, match=r"got 1e-09 — too small\?$"):  # below: the other hint
        number(1e-9, "pitch", "m", low=1e-7, high=1e-3, hint="never shown", hint_below="too small?")


def test_number_integer():
    assert number(np.int32(3), "bit_depth", "bit", integer=True, low=1, high=24) == 3
    for v in (3.0, "3", True, None):
        with pytest.raises(TypeError, match=r"bit_depth must be an integer \[bit\]; got"):
            number(v, "bit_depth", "bit", integer=True)
    with pytest.raises(ValueError, match=r"^bit_depth must be an integer within \[1, 24\] bit; got 25$"):
        number(25, "bit_depth", "bit", integer=True, low=1, high=24)


def test_positive():
    assert positive(0.5, "radius", "m") == 0.5
    with pytest.raises(ValueError, match=r"^radius must be > 0 m; got 0.0$"):
        positive(0.0, "radius", "m")
    with pytest.raises(ValueError, match=r"radius must be within \(0, 10\] m; got 50.0 — millimetres"):
        positive(50.0, "radius", "m", high=10.0, hint="millimetres passed where metres are expected?")
    with pytest.raises(TypeError):
        positive("0.5", "radius", "m")


def test_temperature_hints_at_celsius():
    assert temperature(300, "T") == 300.0
    assert temperature(0.0, "T", allow_zero=True) == 0.0
    with pytest.raises(ValueError, match=r"^plate 'p' temperature must be > 0 K; got -20.0 — degrees Celsius"):
        temperature(-20.0, "plate 'p' temperature")
    with pytest.raises(ValueError, match=r"^T must be > 0 K; got -300.0$"):  # below absolute zero in °C too: no hint
        temperature(-300.0, "T")
    with pytest.raises(ValueError, match=r"within \(0, 10000\] K; got 20000.0"):
        temperature(20000.0, "T", high=10000.0)
    # issue #17: every temperature has a ceiling that keeps rendered radiance finite (a plate at 1e30 K)
    assert temperature(TEMPERATURE_MAX_K, "T") == TEMPERATURE_MAX_K and WORLD_EXTENT_M == 1e4
    with pytest.raises(ValueError, match=r"^T must be <= 100000 K; got 1e\+30 — beyond any lab source"):
        temperature(1e30, "T")
    for v in (None, True, "300 K"):
        with pytest.raises(TypeError, match=r"T must be a number \[K\]"):
            temperature(v, "T")


# ------------------------------------------------------------------------------ wavelengths


def test_wavelength_ranges_and_slips():
    assert WAVELENGTH_RANGE_M == (1e-8, 1e-3) and BAND_RANGE_M == (1e-7, 2e-5)
    assert wavelength(650e-9, "peak", band=True) == 650e-9
    assert wavelength(650.0, "peak_nm", "nm", band=True) == 650.0
    assert wavelength(5e-4, "table end") == 5e-4  # any wavelength, not a band one
    with pytest.raises(ValueError, match=r"^peak must be within \[1e-07, 2e-05\] m; got 0.0005 — nano"):
        wavelength(5e-4, "peak", band=True)
    with pytest.raises(ValueError, match=r"^peak must be within \[1e-08, 0.001\] m; got 650.0 — nanometres or micro"):
        wavelength(650.0, "peak")
    with pytest.raises(ValueError, match=r"got 6.5e-16 — metres converted from nanometres twice\?$"):
        wavelength(6.5e-16, "peak")
    with pytest.raises(
        ValueError,
        match=r"^soot.reference_wavelength_nm must be within \[100, 20000\] nm; got 6.5e-07 "
        r"— metres passed where nanometres are expected\?$",
    ):
        wavelength(650e-9, "soot.reference_wavelength_nm", "nm", band=True)
    with pytest.raises(TypeError, match=r"peak must be a number \[m\]"):
        wavelength("650e-9", "peak")
    with pytest.raises(ValueError, match="finite"):
        wavelength(math.nan, "peak")
    with pytest.raises(ValueError, match="unit must be 'm' or 'nm'"):
        wavelength(650.0, "peak", "um")


def test_wavelength_array():
    lam = wavelength_array([400.0, 500.0, 900.0], "wavelength_nm", "nm", increasing=True)
    assert lam.dtype == np.float64 and lam.tolist() == [400.0, 500.0, 900.0]
    with pytest.raises(ValueError, match=r"strictly increasing \[m\]"):
        wavelength_array([5e-7, 4e-7], "wavelength", increasing=True)
    with pytest.raises(
        ValueError,
        match=r"^wavelength must be within \[1e-08, 0.001\] m; "
        r"got values in \[400.0, 900.0\] — nanometres",
    ):
        wavelength_array([400.0, 900.0], "wavelength")
    with pytest.raises(ValueError, match="at least one wavelength"):
        wavelength_array([], "wavelength")
    with pytest.raises(ValueError, match="1-D"):
        wavelength_array([[5e-7]], "wavelength")
    with pytest.raises(TypeError):
        wavelength_array(["500"], "wavelength")


# ------------------------------------------------------------------------------ arrays and vectors


def test_finite_array():
    a = finite_array([[1, 2], [3, 4]], "K", "px", shape=(2, 2), low=0.0, read_only=True)
    assert a.dtype == np.float64 and not a.flags.writeable
    src = np.ones(3)
    assert finite_array(src, "x", "m") is not src  # a copy: the caller's array stays its own
    for bad in ([True, False], ["1", "2"], [None, 1.0], [[1.0, 2.0], [3.0]], None):
        with pytest.raises(TypeError, match=r"^camera_matrix must be an array of numbers \[px\]"):
            finite_array(bad, "camera_matrix", "px")
    with pytest.raises(ValueError, match=r"^camera_matrix must have shape \(3, 3\) \[px\]; got shape \(2, 2\)$"):
        finite_array(np.eye(2), "camera_matrix", "px", shape=(3, 3))
    with pytest.raises(ValueError, match=r"must be a 2-D array \[K\]; got shape \(4,\)"):
        finite_array(np.ones(4), "map", "K", ndim=2)
    with pytest.raises(
        ValueError,
        match=r"^map must be finite \[K\]; got values in \[1.0, 1.0\] and 1 NaN or "
        r"infinite$",
    ):
        finite_array([1.0, np.nan], "map", "K")
    with pytest.raises(ValueError, match=r"^map must be finite \[K\]; got inf$"):
        finite_array([np.inf], "map", "K")
    with pytest.raises(ValueError, match=r"^map must be finite \[K\]; got no finite values and 2 NaN or infinite$"):
        finite_array([np.inf, np.nan], "map", "K")
    with pytest.raises(ValueError, match=r"^eps must be within \[0, 1\] \[-\]; got values in \[0.5, 1.5\]$"):
        finite_array([0.5, 1.5], "eps", "-", low=0.0, high=1.0)
    with pytest.raises(ValueError, match=r"^eps must be > 0 \[-\]; got 0.0$"):
        finite_array([0.0], "eps", "-", low=0.0, low_open=True)
    assert finite_array([], "empty", "m").size == 0  # nothing to be out of range


def test_vector():
    assert vector([1, 2, 3.5], "position", "m") == (1.0, 2.0, 3.5)
    assert vector(np.array([1.0, 2.0]), "size", "m", 2) == (1.0, 2.0)
    assert vector([4, 5], "resolution", "px", 2, integer=True, low=1) == (4, 5)
    assert vector([1.0], "levels", "-", None) == (1.0,)
    for bad in ("1,2,3", 3.0, None, {"x": 1}):
        with pytest.raises(TypeError, match=r"^position must be a list of 3 numbers \[m\]; got"):
            vector(bad, "position", "m")
    with pytest.raises(ValueError, match=r"^position must be a list of 3 numbers \[m\]; got \[1, 2\] \(2 values\)$"):
        vector([1, 2], "position", "m")
    with pytest.raises(ValueError, match=r"^levels must be a non-empty list of numbers \[-\]"):
        vector([], "levels", "-", None)
    with pytest.raises(TypeError, match=r"^position\[1\] must be a number \[m\]; got True$"):
        vector([0.0, True, 0.0], "position", "m")
    with pytest.raises(ValueError, match=r"^position\[2\] must be a finite number \[m\]; got nan$"):
        vector([0.0, 0.0, math.nan], "position", "m")
    with pytest.raises(ValueError, match=r"^resolution\[0\] must be an integer >= 1 px; got 0$"):
        vector([0, 5], "resolution", "px", 2, integer=True, low=1)
    with pytest.raises(TypeError, match=r"^shape\[0\] must be an integer \[voxels\]; got 2.0$"):
        vector([2.0, 2, 2], "shape", "voxels", integer=True)


# ------------------------------------------------------------------------------ choices, flags, names


def test_choice():
    assert choice("RGGB", "bayer", ("none", "RGGB")) == "RGGB"
    with pytest.raises(ValueError, match=r"^sensor 'a': bayer must be one of \['none', 'RGGB'\]; got 'GRBG'$"):
        choice("GRBG", "sensor 'a': bayer", ("none", "RGGB"))
    for bad in (3, None, ["RGGB"]):
        with pytest.raises(TypeError, match=r"bayer must be one of \['none', 'RGGB'\]; got"):
            choice(bad, "bayer", ("none", "RGGB"))
    assert choice(2, "sides", (0, 2, 3)) == 2  # non-string options: anything comparable
    with pytest.raises(ValueError, match="one of"):
        choice(1, "sides", (0, 2, 3))


def test_boolean():
    assert boolean(True, "noise") is True and boolean(np.bool_(False), "noise") is False
    for bad in (1, 0, "true", None):
        with pytest.raises(TypeError, match=r"^noise must be true or false; got"):
            boolean(bad, "noise")


def test_text_and_folder_name():
    assert text("candle", "name") == "candle"
    with pytest.raises(ValueError, match=r"^name must be a non-empty string; got ''$"):
        text("", "name")
    for bad in (None, 3, ["a"]):
        with pytest.raises(TypeError, match="must be a non-empty string"):
            text(bad, "name")
    assert folder_name("nir_left", "camera name") == "nir_left"
    assert folder_name("angle_30.5", "series label") == "angle_30.5"
    assert folder_name("x" * NAME_MAX_CHARS, "camera name") and "ground_truth" in RESERVED_NAMES
    # the one rule for every name that becomes a path: safe set, no . or .., length, reserved names (issue #17)
    for bad in ("", "a/b", ".", "..", ".hidden", "a\\b", "-rf", "a b", "a\x00b", "x" * 65, "é"):
        with pytest.raises(ValueError, match=r"^camera name must be a name of 1 to 64 letters, digits"):
            folder_name(bad, "camera name")
    for reserved in ("ground_truth", "manifest.json", "cameras", "samples", "calibration", "Ground_Truth"):
        with pytest.raises(ValueError, match=r"^camera name '.*' is reserved by the output layout"):
            folder_name(reserved, "camera name")
    for bad in (7, True, None, ["a"]):
        with pytest.raises(TypeError, match="must be a name of 1 to 64"):
            folder_name(bad, "camera name")


def test_table_list():
    assert table_list({"name": "a"}, "camera") == [{"name": "a"}] and table_list([], "camera") == []
    for bad in (False, 3, "nir"):
        with pytest.raises(InputTypeError, match=r"^'camera' must be an array of tables \(\[\[camera\]\]\)"):
            table_list(bad, "camera")


# ------------------------------------------------------------------------------ files and folders


def test_regular_file(tmp_path: Path):
    f = tmp_path / "scene.toml"
    f.write_text("x = 1\n")
    assert regular_file(str(f), "scene file") == f
    with pytest.raises(FileNotFoundError, match=r"^scene file not found: '.*nope.toml'$"):
        regular_file(tmp_path / "nope.toml", "scene file")
    with pytest.raises(ValueError, match=r"^scene file must be a regular file; '.*' is a folder$"):
        regular_file(tmp_path, "scene file")
    with pytest.raises(TypeError, match=r"scene file must be a path \(str or Path\); got 3"):
        regular_file(3, "scene file")
    # issue #17: a FIFO (would hang), a device (/dev/zero: endless), a too-long file, a NUL in the path
    os.mkfifo(tmp_path / "fifo")
    with pytest.raises(ValueError, match=r"^scene file must be a regular file; '.*fifo' is a FIFO"):
        regular_file(tmp_path / "fifo", "scene file")
    with pytest.raises(ValueError, match=r"^scene file must be a regular file; '/dev/zero' is a character device"):
        regular_file("/dev/zero", "scene file")
    with pytest.raises(ValueError, match=r"is 6 bytes; at most 5 are read"):
        regular_file(f, "scene file", max_bytes=5)
    with pytest.raises(ValueError, match=r"^field file must be a path without NUL characters"):
        regular_file("a\x00b", "field file")


def test_read_text_file_and_toml_depth(tmp_path: Path):
    f = tmp_path / "s.toml"
    f.write_text("x = 1\n")
    assert read_text_file(f, "scene file") == "x = 1\n" and TEXT_FILE_MAX_BYTES == 16 << 20
    with pytest.raises(ValueError, match="at most 3 are read"):
        read_text_file(f, "scene file", max_bytes=3)
    f.write_bytes(b"x = '\xff'")
    with pytest.raises(ValueError, match=r"is not UTF-8 text \(byte 5\)"):
        read_text_file(f, "scene file")
    deep: list = []
    node = deep
    for _ in range(TOML_MAX_DEPTH + 1):
        node.append([])
        node = node[0]
    assert toml_depth({"a": [[1]]}, "scene file") == {"a": [[1]]}
    with pytest.raises(ValueError, match=r"^scene file nests tables and arrays more than 32 levels deep$"):
        toml_depth({"a": deep}, "scene file")


def test_grid_memory_is_estimated_before_allocating():
    assert available_memory_bytes() > 0 and FIELD_FILE_MAX_BYTES == 4 << 30
    assert grid_memory(1000, "shape", bytes_per_voxel=8, available=10**6) == 8000
    with pytest.raises(
        ValueError,
        match=r"^procedural.shape: a grid of 1073741824 voxels needs about 103.1 GB of "
        r"memory; this machine has 16.0 GB available",
    ):
        grid_memory(1024**3, "procedural.shape", available=16 * 10**9)


def test_input_errors_are_marked():
    """Issue #17: the checks' wrong kinds carry InputError, so the command line tells them from a bug's TypeError."""
    with pytest.raises(InputTypeError) as info:
        number("1", "x", "m")
    assert isinstance(info.value, TypeError) and isinstance(info.value, InputError)
    with pytest.raises(InputTypeError):
        with prefixed("camera 'c'"):
            number(True, "x", "m")
    with pytest.raises(TypeError) as bug:  # a plain TypeError inside a prefixed block passes untouched
        with prefixed("camera 'c'"):
            len(3)  # type: ignore[arg-type]
    assert not isinstance(bug.value, InputError) and "camera" not in str(bug.value)


def test_output_folder(tmp_path: Path):
    assert output_folder(tmp_path / "new") == tmp_path / "new"  # absent: fine, nothing is created
    assert not (tmp_path / "new").exists()
    assert output_folder(tmp_path) == tmp_path
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises(ValueError, match=r"^output folder '.*file' is a file, not a folder$"):
        output_folder(f)
    with pytest.raises(ValueError, match=r"^dataset folder '.*file' is a file"):
        output_folder(f, "dataset folder")
    with pytest.raises(ValueError, match=r"^output folder '.*file/sub/dir' lies under '.*file', which is a file"):
        output_folder(f / "sub" / "dir")
    with pytest.raises(TypeError):
        output_folder(None)


def test_prefixed_keeps_the_kind_and_names_the_place_once():
    with pytest.raises(TypeError, match=r"^flame 'f': soot.alpha must be a number \[-\]; got 'x'$"):
        with prefixed("flame 'f'"):
            number("x", "soot.alpha", "-")
    with pytest.raises(ValueError, match=r"^flame 'f'.shape must be"):  # already starts with the place
        with prefixed("flame 'f'"):
            vector([1, 2], "flame 'f'.shape", "voxels")
    with pytest.raises(KeyError):  # anything else passes untouched
        with prefixed("here"):
            {}["missing"]


# ------------------------------------------------------------------------------ tables


def test_check_keys():
    check_keys({"a": 1}, {"a", "b"}, "t", {"a"})
    with pytest.raises(TypeError, match=r"^t must be a table; got list$"):
        check_keys([1], {"a"}, "t")
    with pytest.raises(ValueError, match=r"^t: unknown key\(s\) \['c'\]; allowed keys are \['a', 'b'\]$"):
        check_keys({"c": 1}, {"a", "b"}, "t")
    with pytest.raises(ValueError, match=r"^t: missing required key\(s\) \['a'\]$"):
        check_keys({}, {"a", "b"}, "t", {"a"})


def test_table_readers_name_table_and_key():
    t = {"radius": 0.01, "shape": [4, 4, 4], "type": "candle", "name": "c", "bad": "x"}
    assert get_number(t, "radius", "flame 'c'", "m", low=0.0) == 0.01
    assert get_number(t, "height", "flame 'c'", "m", 0.05) == 0.05  # absent: the default, unchecked
    with pytest.raises(ValueError, match=r"^flame 'c': missing required key 'height' \(a number \[m\]\)$"):
        get_number(t, "height", "flame 'c'", "m")
    with pytest.raises(TypeError, match=r"^flame 'c'.bad must be a number \[m\]; got 'x'$"):
        get_number(t, "bad", "flame 'c'", "m")
    with pytest.raises(ValueError, match=r"^flame 'c'.radius must be > 1 m; got 0.01$"):
        get_number(t, "radius", "flame 'c'", "m", low=1.0, low_open=True)
    assert get_vector(t, "shape", "flame 'c'", "voxels", integer=True) == (4, 4, 4)
    assert get_vector(t, "base", "flame 'c'", "m", (0, 0, 0)) == (0, 0, 0)
    with pytest.raises(ValueError, match="missing required key 'base'"):
        get_vector(t, "base", "flame 'c'", "m")
    assert get_choice(t, "type", "flame 'c'", ("candle", "ethylene")) == "candle"
    assert get_choice(t, "method", "flame 'c'", ("average",), "average") == "average"
    with pytest.raises(ValueError, match=r"^flame 'c'.type must be one of \['ethylene'\]; got 'candle'$"):
        get_choice(t, "type", "flame 'c'", ("ethylene",))
    assert get_text(t, "name", "flame 'c'") == "c"
    with pytest.raises(ValueError, match="missing required key 'label'"):
        get_text(t, "label", "flame 'c'")
