"""Bring your own method (issue 16): entry points, ``--plugin`` and ``run_suite(methods=...)``, on the worked
example of docs/own-method.md (``docs/examples/my_method``).

The fast tests run the example through ``--plugin`` (CLI: validate and ablate) and through ``run_suite(methods=)``
(Python), and check the registries' plumbing; the slow one installs the example package (into a folder of its
own, never into the shared environment) so that its entry point alone adds the method, and runs the example's
own pytest regression tests on a dataset it renders.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from _cli import run_cli as cli

from pyrosynth.recon.registry import METHODS, MethodInfo, active, run_method, using_registries
from pyrosynth.validation.plugins import extensions

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "docs" / "examples" / "my_method"
SUITE = EXAMPLE / "suite.toml"
SOURCE = EXAMPLE / "my_method" / "__init__.py"
GROUPS = ("ratio_band, grey", "ratio_band_median3, grey", "ratio_band_median3, alpha known")


@pytest.fixture
def example_on_path(monkeypatch):
    """The example package importable (as an installed one would be), removed again afterwards."""
    monkeypatch.syspath_prepend(str(EXAMPLE))
    yield
    for name in [m for m in sys.modules if m == "my_method" or m.startswith("my_method.")]:
        del sys.modules[name]


def _passes(scorecard: dict) -> None:
    case = scorecard["cases"][0]
    assert scorecard["passed"], case.get("error", case["checks"])
    assert set(GROUPS) <= set(case["metrics"])


def test_plugin_on_the_command_line(tmp_path):
    """``--plugin my_method``: the suite names the method; provenance has its module, version and source hash."""
    out = tmp_path / "own"
    r = cli("validate", "--suite", str(SUITE), "--plugin", "my_method", "--out", str(out), "--no-progress", cwd=EXAMPLE)
    assert r.returncode == 0, r.stderr
    assert "ratio_band_median3, grey" in r.stdout and "1/1 cases pass" in r.stdout
    card = json.loads((out / "scorecard.json").read_text())
    _passes(card)
    # the example's one run has exact knowledge (knowledge = { oracle = true }): labelled an oracle run, its values
    # in the terminal table's oracle column (the value column blank) and under "exact knowledge (oracle)" in the report
    assert card["cases"][0]["knowledge"]["oracle"] is True
    head, *lines = r.stdout.splitlines()
    value_end, oracle_end = head.index("value") + len("value"), head.index("oracle") + len("oracle")
    rows = [ln for ln in lines if ln.startswith("soot_median3")]
    # three thresholds, the grey assumption's sign check and the self-absorption bias of the slab's own α (info)
    assert len(rows) == 5 and all(ln[value_end - 1] == " " and ln[oracle_end - 1] != " " for ln in rows), r.stdout
    report = (out / "report.html").read_text()
    assert "exact knowledge (oracle)" in report and ">lab knowledge<" not in report
    (ext,) = card["provenance"]["external"]
    assert ext == {
        "kind": "methods",
        "name": "ratio_band_median3",
        "module": "my_method",
        "function": "my_method.ratio_band_median3",
        "version": "0.1.0",  # not installed: the module's __version__
        "source_sha256": hashlib.sha256(SOURCE.read_bytes()).hexdigest(),
        "origin": "--plugin my_method",
    }


def test_without_the_plugin_the_suite_is_refused(tmp_path):
    out = tmp_path / "o"
    r = cli("validate", "--suite", str(SUITE), "--out", str(out))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "ratio_band_median3" in r.stderr and not out.exists()


@pytest.mark.parametrize(
    "plugin, message",
    [
        ("no_such_module_t16", "--plugin 'no_such_module_t16': no module named 'no_such_module_t16'"),
        ("json", "--plugin 'json': the module lists no entries"),
        ("not a module", "not a module name"),
        ("missing_file.py", "--plugin 'missing_file.py': no such file"),
    ],
)
def test_bad_plugins_exit_2_in_one_line(tmp_path, plugin, message):
    r = cli("validate", "--suite", str(SUITE), "--plugin", plugin, "--out", str(tmp_path / "o"))
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and message in r.stderr, r.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "source, message",
    [
        ("raise RuntimeError('boom at import')\n", "cannot import it (RuntimeError: boom at import)"),
        ("import no_such_dependency_t16\nMETHODS = ()\n", "it imports 'no_such_dependency_t16': no such module"),
        (
            "import dataclasses\nfrom pyrosynth.recon.registry import METHODS as B\n"
            "METHODS = (dataclasses.replace(B['ratio_band'], summary='mine'),)\n",
            "method 'ratio_band' is already registered by pyrosynth (pyrosynth.recon.methods.ratio_band)",
        ),
    ],
    ids=["raises", "missing dependency", "clashes with a built-in"],
)
def test_plugin_modules_that_fail_exit_2_in_one_line(tmp_path, source, message):
    """A module whose own code fails at import, or that registers a built-in's name: one line, no traceback."""
    (tmp_path / "bad_plugin_t16.py").write_text(source)
    for plugin in ("bad_plugin_t16", "bad_plugin_t16.py"):
        r = cli("validate", "--suite", str(SUITE), "--plugin", plugin, "--out", str(tmp_path / "o"), cwd=tmp_path)
        assert r.returncode == 2, r.stderr
        assert r.stderr.count("\n") == 1 and f"--plugin {plugin}" in r.stderr.replace("'", ""), r.stderr
        assert message in r.stderr, r.stderr
        assert not (tmp_path / "o").exists()


def test_bad_plugin_on_ablate_exits_2(tmp_path):
    spec = tmp_path / "abl.toml"
    spec.write_text(
        f'[ablation]\nname = "a"\nsuite = "{SUITE}"\ncase = "soot_median3"\n[[factor]]\nkey = "alpha"\nvalues = [1.39]\n'
    )
    r = cli("ablate", str(spec), "--plugin", "no_such_module_t16", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no module named" in r.stderr, r.stderr
    assert not (tmp_path / "o").exists()


def test_plugin_file_and_ablate(tmp_path):
    """A plugin given as a .py file, on ``ablate``: the workers import it, ablation.json records it."""
    plugin = tmp_path / "copy_plugin.py"
    plugin.write_text(
        "from pyrosynth.recon.registry import METHODS as _BUILT_IN, MethodInfo\n"
        "from pyrosynth.recon.methods import ratio_band\n"
        "_b = _BUILT_IN['ratio_band']\n"
        "METHODS = (MethodInfo(name='ratio_band_copy', function=ratio_band, summary='a copy', reference='-',\n"
        "                      channels=2, calibration='band_radiance', options=_b.options),)\n"
    )
    suite = tmp_path / "suite.toml"
    suite.write_text(
        SUITE.read_text()
        .replace('method = "ratio_band_median3"', 'method = "ratio_band_copy"')
        .replace("ratio_band_median3, ", "ratio_band_copy, ")
    )
    spec = tmp_path / "abl.toml"
    spec.write_text(
        f'[ablation]\nname = "a"\nsuite = "{suite}"\ncase = "soot_median3"\nmetric = "max_rel_pct"\n'
        '[[factor]]\nkey = "alpha"\nvalues = [1.39]\n'
    )
    out = tmp_path / "abl"
    r = cli("ablate", str(spec), "--plugin", str(plugin), "--out", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    rec = json.loads((out / "ablation.json").read_text())
    assert rec["failures"] == []
    (ext,) = rec["provenance"]["external"]
    assert ext["name"] == "ratio_band_copy" and ext["module"] == "copy_plugin"
    assert ext["function"] == "pyrosynth.recon.methods.ratio_band"
    assert ext["source_sha256"] == hashlib.sha256(plugin.read_bytes()).hexdigest()
    assert "ratio_band_copy, grey" in (out / "metrics.csv").read_text()


def test_run_suite_with_methods(tmp_path, example_on_path):
    """The Python way: ``run_suite(..., methods=[...])``, nothing installed, nothing monkeypatched."""
    from my_method import RATIO_BAND_MEDIAN3

    from pyrosynth.validation.validate import run_suite

    card, results = run_suite(SUITE, tmp_path / "py", methods=[RATIO_BAND_MEDIAN3], progress=False, say=lambda m: None)
    _passes(card)
    assert [e["origin"] for e in card["provenance"]["external"]] == ["python"]
    # the two grey pipelines read the same slab: the median moves a uniform image by almost nothing
    m = card["cases"][0]["metrics"]
    assert m["ratio_band_median3, grey"]["bias_K"] == pytest.approx(m["ratio_band, grey"]["bias_K"], abs=0.05)
    # and the registry in use is the built-in one again
    assert "ratio_band_median3" not in active(METHODS)
    # a registry extended by with_entry does the same
    card2, _ = run_suite(
        SUITE,
        tmp_path / "py2",
        methods=METHODS.with_entry(RATIO_BAND_MEDIAN3),
        progress=False,
        say=lambda m: None,
    )
    assert card2["passed"] and [e["name"] for e in card2["provenance"]["external"]] == ["ratio_band_median3"]


def _info(name: str) -> MethodInfo:
    b = METHODS["ratio_band"]
    return MethodInfo(
        name=name, function=b.function, summary="-", reference="-", channels=2, calibration="band_radiance"
    )


def test_registries_in_use_nest_and_restore():
    extra = METHODS.with_entry(_info("m_a"))
    assert active(METHODS) is METHODS
    with using_registries(extra):
        assert "m_a" in active(METHODS)
        with extensions(entry_points=False, methods=[_info("m_b")]).active() as ext:
            assert {"m_a", "m_b"} <= set(active(METHODS))
            assert {e.name for e in ext.external} == {"m_a", "m_b"}
        assert "m_b" not in active(METHODS)
    assert active(METHODS) is METHODS
    with pytest.raises(ValueError, match="unknown method 'm_a'"):
        run_method("m_a", None)  # type: ignore[arg-type]


def test_extension_errors():
    with pytest.raises(ValueError, match="'ratio_band' is already registered"):
        extensions(entry_points=False, methods=[_info("ratio_band")])
    with pytest.raises(ValueError, match="methods entries must be method entries"):
        extensions(entry_points=False, methods=[object()])
    with pytest.raises(ValueError, match="unknown registry keyword"):
        extensions(entry_points=False, solvers=[])
    same = _info("m_same")
    ext = extensions(entry_points=False, methods=[same, same])  # the same object twice counts once
    assert [e.name for e in ext.external] == ["m_same"]


def test_3d_steps_swap_too():
    """A stereo matcher from outside: the pipeline accepts its name inside the block, and only there."""
    from pyrosynth.recon.stereo_pipeline import STEREO_MATCHERS, StepInfo, StereoPipeline

    base = STEREO_MATCHERS["sift_epipolar"]
    mine = StepInfo(name="my_matcher", function=base.function, summary="-", reference="-", options=base.options)
    with extensions(entry_points=False, stereo_matchers=[mine]).active() as ext:
        assert StereoPipeline(matcher="my_matcher").matcher_options["ratio"] == 0.8
        assert ext.record()[0]["kind"] == "stereo_matchers"
    with pytest.raises(ValueError, match="unknown stereo matcher 'my_matcher'"):
        StereoPipeline(matcher="my_matcher")


@pytest.mark.slow
def test_installed_package_adds_its_method_by_entry_point(tmp_path):
    """pip-install the example (into a folder of its own), run the suite with no --plugin, then the example's own
    regression tests on the dataset it renders (~30 s on 2 cores)."""
    site, src = tmp_path / "site", tmp_path / "src"
    shutil.copytree(EXAMPLE, src, ignore=shutil.ignore_patterns("__pycache__", "build", "*.egg-info"))  # builds litter
    pip = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps"]  # setuptools from pip's cache or index
    r = subprocess.run([*pip, "--target", str(site), str(src)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    env = {**os.environ, "PYTHONPATH": str(site)}
    out = tmp_path / "ep"
    argv = [sys.executable, "-m", "pyrosynth.validation.cli", "validate", "--suite", str(SUITE), "--out", str(out)]
    r = subprocess.run([*argv, "--no-progress"], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    card = json.loads((out / "scorecard.json").read_text())
    _passes(card)
    (ext,) = card["provenance"]["external"]
    assert ext["origin"] == "entry point 'ratio_band_median3' of group pyrosynth.methods (pyrosynth-my-method)"
    assert ext["version"] == "pyrosynth-my-method 0.1.0"
    r = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", str(EXAMPLE / "tests")],
        capture_output=True,
        text=True,
        env={**env, "MY_METHOD_DATASET": ""},
        cwd=EXAMPLE,
        timeout=900,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "3 passed" in r.stdout


def test_tomography_solver_from_outside():
    """A tomography solver from outside: ``solve`` finds it by name inside the block."""
    import numpy as np

    from pyrosynth.recon.tomography_solvers import SOLVERS, SolverInfo, solve

    base = SOLVERS["lsqr"]
    mine = SolverInfo(**{f: getattr(base, f) for f in base.__slots__ if f != "name"}, name="my_lsqr")
    import scipy.sparse as sp

    A, b = sp.csr_matrix(np.eye(3)), np.array([1.0, 2.0, 3.0])
    with extensions(entry_points=False, tomography_solvers=[mine]).active():
        x = solve(A, b, solver="my_lsqr")
    assert np.allclose(np.asarray(getattr(x, "emission", x)), b)
    with pytest.raises(ValueError, match="my_lsqr"):
        solve(A, b, solver="my_lsqr")
    # the flame_tomography case's `solver` parameter accepts it only while it is registered
    from pyrosynth.validation.case_params import _tomography_solver

    with extensions(entry_points=False, tomography_solvers=[mine]).active():
        _tomography_solver("my_lsqr", "case.params.solver")
    with pytest.raises(ValueError, match=r"case\.params\.solver must be one of .*got 'my_lsqr'"):
        _tomography_solver("my_lsqr", "case.params.solver")


def test_a_calibration_model_from_outside(tmp_path):
    """``run_suite(calibration_models=[...])``: a suite's pipeline names an outside calibration model (here the
    built-in band_response under another name, so it must score as band_response does); without it, refused."""
    import dataclasses

    from pyrosynth.recon.registry import CALIBRATION_MODELS
    from pyrosynth.validation.validate import run_suite

    mine = dataclasses.replace(CALIBRATION_MODELS["band_response"], name="my_band_response")
    suite = tmp_path / "suite.toml"
    text = SUITE.read_text()
    text = text[: text.index("pipelines = [")] + (
        'pipelines = [\n    { calibration = "band_response", method = "ratio_band", group = "ratio_band, grey" },\n'
        '    { calibration = "my_band_response", method = "ratio_band", group = "mine" },\n]\n'
    )
    text = text.replace('{ group = "ratio_band_median3, grey"', '{ group = "mine"')
    suite.write_text("\n".join(ln for ln in text.splitlines() if "ratio_band_median3, alpha known" not in ln))
    with pytest.raises(ValueError, match="my_band_response"):
        run_suite(suite, tmp_path / "refused", progress=False, say=lambda m: None)
    card, _ = run_suite(suite, tmp_path / "o", calibration_models=[mine], progress=False, say=lambda m: None)
    assert card["passed"], card["cases"][0]["checks"]
    m = card["cases"][0]["metrics"]
    assert m["mine"]["bias_K"] == pytest.approx(m["ratio_band, grey"]["bias_K"], abs=1e-9)
    (ext,) = card["provenance"]["external"]
    assert ext["kind"] == "calibration_models" and ext["name"] == "my_band_response" and ext["origin"] == "python"
