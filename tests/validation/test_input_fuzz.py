"""Property-based fuzzing of the scene and dataset-spec loaders (issue #17): whatever a file holds, the outcome is
a valid scene (spec) or one user-input error (exit 2, one line); never another exception (a traceback), and
nothing is written outside the output folder.

Inputs are good documents mutated by Hypothesis: values replaced by values of every TOML kind (numbers at the
extremes, NaN and inf, strings that are paths, ``..``, reserved names, NUL, long names, lists, tables), keys
deleted, unknown keys added; and raw text that may not even be TOML.  The documents are written as TOML files and
read through the public loaders, as the command line reads them.  The default run tries a few hundred documents;
``-m slow`` tries thousands and renders the valid scenes with ``pyrosynth render`` in this process.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pyrosynth.sim.mitsuba.scene import Scene, SceneSeries, load_scene
from pyrosynth.validation.cli import _user_errors, main
from pyrosynth.validation.datasets.spec import DatasetSpec, load_dataset_spec

ROOT = Path(__file__).resolve().parents[2]
BASE_SCENE = ROOT / "scenes" / "datasets" / "smoke_scene.toml"

SCENE = """
name = "t"
seed = 3
[render]
spp = 1
[[camera]]
name = "nir"
bands = "ingaas"
resolution = [8, 6]
fov_deg = 20.0
position = [0.0, -0.5, 0.0]
look_at = [0.0, 0.0, 0.0]
[[plate]]
name = "p"
center = [0.0, 0.0, 0.0]
size = [0.4, 0.4]
temperature = 1000.0
material = { type = "grey", emissivity = 0.5 }
[[volume]]
name = "v"
procedural = { type = "gaussian_flame", shape = [8, 4, 4], peak_temperature = 1800.0 }
[series]
set = ["plate.p.temperature"]
values = [900.0, 1000.0]
labels = ["a", "b"]
"""

SPEC = f"""
[dataset]
name = "fuzz"
base_scene = "{BASE_SCENE}"
root_seed = 1
samples_per_point = 1
sessions = [{{ name = "darks", frames = 1 }}]
[[sweep]]
key = "plate.back_plate.temperature"
values = [800.0, 900.0]
[[sweep]]
key = "volume.flame.procedural.peak_temperature"
uniform = [1600.0, 2000.0]
"""

#: Strings that have broken path and name handling before, or could.
NASTY = [
    "",
    ".",
    "..",
    "../x",
    "a/b",
    "/",
    "ground_truth",
    "manifest.json",
    "cameras",
    "samples",
    "calibration",
    "/dev/zero",
    "/etc/passwd",
    "/proc/self/mem",
    "/tmp",
    "a\x00b",
    "x" * 300,
    "nir",
    "p",
    "ingaas",
    "grey",
    "0.0",
    "1e30",
    "true",
    "gaussian_flame",
    "plate.p.temperature",
    "smoke_scene.toml",
    "C:\\x",
    "é",
]
KEYS = [
    "name",
    "type",
    "temperature",
    "size",
    "center",
    "shape",
    "bands",
    "resolution",
    "position",
    "spp",
    "values",
    "labels",
    "set",
    "field",
    "procedural",
    "material",
    "emissivity",
    "seed",
    "colour",
    "key",
]

_scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.sampled_from([0, 1, 2, -1, 1024, 10**6]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e30, -1e30, 1e-30, 5e-324, 1e308, 273.15, 1e5, 1e5 + 1]),
    st.sampled_from(NASTY),
    st.text(max_size=12),
)
_values = st.recursive(
    _scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.one_of(st.sampled_from(KEYS), st.text(min_size=1, max_size=6)), inner, max_size=3),
    ),
    max_leaves=12,
)


def _toml_value(v: Any) -> str:
    """``v`` as a TOML value (inline tables and arrays)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a TOML basic string (\uXXXX escapes)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(doc: dict[str, Any]) -> str:
    """A document as TOML text: every top-level key on its line, everything below inline."""
    return "".join(f"{json.dumps(k)} = {_toml_value(v)}\n" for k, v in doc.items())


def _slots(doc: Any, path: tuple = ()) -> list[tuple]:
    """Every place in ``doc`` a mutation can hit: the path of each table entry and list element."""
    out = []
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for k, v in items:
        out.append(path + (k,))
        out += _slots(v, path + (k,))
    return out


@st.composite
def mutated(draw: Any, base: dict[str, Any]) -> dict[str, Any]:
    """``base`` with one to three mutations: a value replaced, an entry deleted, or an unknown key added."""
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        slots = _slots(doc)
        if not slots:
            break
        path = draw(st.sampled_from(slots))
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        op = draw(st.sampled_from(["replace", "replace", "delete", "add"]))
        if op == "replace":
            parent[path[-1]] = draw(_values)
        elif op == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.sampled_from(KEYS))] = draw(_values)
        else:
            parent.append(draw(_values))
    return doc


def _outcome(load: Any, path: Path, kinds: tuple[type, ...]) -> str:
    """``"valid"`` when ``load(path)`` returns one of ``kinds``, ``"refused"`` for one user-input error with a
    non-empty first line; any other exception fails the test (the command line would print a traceback)."""
    try:
        result = load(path)
    except _user_errors() as exc:
        assert str(exc).strip().splitlines()[0], f"an empty message from {type(exc).__name__}"
        return "refused"
    assert isinstance(result, kinds)
    return "valid"


def _files(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*")}


COUNTS: dict[str, dict[str, int]] = {}


@pytest.fixture(scope="module", autouse=True)
def _report_counts():
    """Print the outcomes per loader when the module is done (shown with ``pytest -s``): the fuzz counts."""
    yield
    print("\nfuzz outcomes:", json.dumps(COUNTS, sort_keys=True))


def _count(name: str, outcome: str) -> None:
    COUNTS.setdefault(name, {}).setdefault(outcome, 0)
    COUNTS[name][outcome] += 1


_FAST = settings(
    max_examples=250,
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
_SLOW = settings(
    max_examples=3000,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
_BASE_SCENE_DOC = tomllib.loads(SCENE)
_BASE_SPEC_DOC = tomllib.loads(SPEC)


def _scene_property(tmp_path: Path, doc: dict[str, Any], render: bool) -> None:
    work = tmp_path / "w"
    work.mkdir(exist_ok=True)
    scene = work / "s.toml"
    scene.write_text(to_toml(doc), encoding="utf-8")
    before = _files(tmp_path)
    outcome = _outcome(load_scene, scene, (Scene, SceneSeries))
    _count("scene", outcome)
    assert _files(tmp_path) == before  # reading writes nothing
    if render and outcome == "valid":
        out = work / "out"
        loaded = load_scene(scene)
        members = loaded.members if isinstance(loaded, SceneSeries) else [("", (), loaded)]
        if sum(c.resolution[0] * c.resolution[1] for _, _, m in members for c in m.cameras) > 4096:
            _count("scene", "valid, too large to render here")
            return
        rc = main(["render", str(scene), "--out", str(out), "--spp", "1"])
        assert rc in (0, 2)
        _count("scene", f"rendered, exit {rc}")
        outside = {f for f in _files(tmp_path) - before if not f.startswith("w/out")}
        assert not outside, f"written outside --out: {sorted(outside)}"
        import shutil

        shutil.rmtree(out, ignore_errors=True)


def _spec_property(tmp_path: Path, doc: dict[str, Any]) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text(to_toml(doc), encoding="utf-8")
    before = _files(tmp_path)
    _count("spec", _outcome(load_dataset_spec, spec, (DatasetSpec,)))
    assert _files(tmp_path) == before


@_FAST
@given(doc=mutated(_BASE_SCENE_DOC))
def test_mutated_scene_files_are_valid_or_one_line(tmp_path: Path, doc: dict[str, Any]) -> None:
    _scene_property(tmp_path, doc, render=False)


@_FAST
@given(doc=mutated(_BASE_SPEC_DOC))
def test_mutated_dataset_specs_are_valid_or_one_line(tmp_path: Path, doc: dict[str, Any]) -> None:
    _spec_property(tmp_path, doc)


@_FAST
@given(
    data=st.one_of(
        st.text(max_size=200).map(str.encode),
        st.binary(max_size=200),
        st.sampled_from(
            [
                b"[",
                b"a = [" * 50,
                b'name = "t"\n' * 2,
                b"[[camera]]\n[camera]",
                b"a = 1979-05-27",
                b"\xff\xfe",
                SCENE.encode() + b"\x00",
            ]
        ),
    )
)
def test_any_bytes_as_a_scene_file_are_valid_or_one_line(tmp_path: Path, data: bytes) -> None:
    scene = tmp_path / "s.toml"
    scene.write_bytes(data)
    _count("bytes", _outcome(load_scene, scene, (Scene, SceneSeries)))


@pytest.mark.slow
@_SLOW
@given(doc=mutated(_BASE_SCENE_DOC))
def test_mutated_scene_files_thousands_rendered(tmp_path: Path, doc: dict[str, Any]) -> None:
    _scene_property(tmp_path, doc, render=True)


@pytest.mark.slow
@_SLOW
@given(doc=mutated(_BASE_SPEC_DOC))
def test_mutated_dataset_specs_thousands(tmp_path: Path, doc: dict[str, Any]) -> None:
    _spec_property(tmp_path, doc)


def test_the_toml_writer_round_trips() -> None:
    """The test's own TOML writer writes what tomllib reads back (NaN compared as NaN)."""
    doc = {"a": [1, 2.5, "x\x00y", True, {"b": float("inf")}], "c": {"d": "..", "e": -0.0}}
    assert tomllib.loads(to_toml(doc)) == doc
    assert math.isnan(tomllib.loads(to_toml({"n": float("nan")}))["n"])
