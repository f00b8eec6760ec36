"""pyrosynth as a user installs it: a wheel built from the repository, in a fresh virtual environment.

The wheel is built from a copy of the repository's files (tracked and untracked-but-not-ignored), installed
with its dependencies into a new virtual environment outside the checkout, and run from a folder outside the
checkout. Slow (it installs Mitsuba and friends from the package index or pip's cache): `.ci/run` runs it.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
VERSION = PYPROJECT["project"]["version"]
#: Shipped files a user's first commands need (each a path inside the wheel).
SHIPPED = (
    "pyrosynth/validation/suites/default.toml",
    "pyrosynth/scenes/presets/blackbody_plate.toml",
    "pyrosynth/scenes/presets/candle_lightfield.toml",
    "pyrosynth/scenes/ablations/nir_read_noise.toml",
    "pyrosynth/scenes/datasets/smoke.toml",
    "pyrosynth/scenes/datasets/smoke_scene.toml",
    "pyrosynth/scenes/data/nk/Ag.csv",
    "pyrosynth/sim/physics/data/bands/ingaas.csv",
    "pyrosynth/sim/physics/data/bands/rgb_raytrix.csv",
)


def _run(argv: list[str], **kw) -> subprocess.CompletedProcess:
    return subprocess.run(argv, capture_output=True, text=True, timeout=1200, **kw)


def _copy_sources(dest: Path) -> None:
    files = _run(["git", "-C", str(ROOT), "ls-files", "-co", "--exclude-standard"], check=True).stdout.split("\n")
    for rel in filter(None, files):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("wheel")
    _copy_sources(tmp / "src")
    r = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp / "dist"), str(tmp / "src")])
    assert r.returncode == 0, r.stderr[-3000:]
    (whl,) = (tmp / "dist").glob("pyrosynth-*.whl")
    return whl


@pytest.mark.slow
def test_wheel_holds_one_namespace_and_the_shipped_data(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names}
    assert tops == {"pyrosynth", f"pyrosynth-{VERSION}.dist-info"}, sorted(tops)
    missing = [f for f in SHIPPED if f not in names]
    assert missing == []
    assert not [n for n in names if n.startswith(("pyrosynth/tests/", "pyrosynth/benchmarks/", "pyrosynth/docs/"))]


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory) -> Path:
    env_dir = tmp_path_factory.mktemp("venv") / "env"
    base = getattr(sys, "_base_executable", sys.executable)
    r = _run([base, "-m", "venv", str(env_dir)])
    assert r.returncode == 0, r.stderr
    r = _run([str(env_dir / "bin" / "python"), "-m", "pip", "install", "-q", str(wheel)])
    assert r.returncode == 0, r.stderr[-3000:]
    return env_dir


def _user_env(venv: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = os.pathsep.join(
        [str(venv / "bin"), *(p for p in env.get("PATH", "").split(os.pathsep) if not p.startswith(str(ROOT)))]
    )
    return env


@pytest.mark.slow
def test_installed_wheel_runs_outside_the_checkout(venv, tmp_path):
    env, cwd = _user_env(venv), tmp_path
    py, cli = str(venv / "bin" / "python"), str(venv / "bin" / "pyrosynth")
    r = _run([cli, "--version"], cwd=cwd, env=env)
    assert r.returncode == 0 and r.stdout.strip() == f"pyrosynth {VERSION}", (r.stdout, r.stderr)
    r = _run([py, "-c", "import pyrosynth; print(pyrosynth.__file__)"], cwd=cwd, env=env)
    assert r.returncode == 0 and str(venv) in r.stdout and not r.stderr
    r = _run([py, "-c", "import pyrosynth"], cwd=cwd, env=env)
    assert r.returncode == 0 and r.stdout == "" and r.stderr == ""  # importing prints nothing
    for generic in ("recon", "sim", "scenes", "validation"):
        r = _run([py, "-c", f"import {generic}"], cwd=cwd, env=env)
        assert r.returncode != 0 and "ModuleNotFoundError" in r.stderr, generic
    r = _run([cli, "validate", "--case", "blackbody_setpoints", "--out", "val", "--no-progress"], cwd=cwd, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    card = json.loads((cwd / "val" / "scorecard.json").read_text())
    assert [c["name"] for c in card["cases"]] == ["blackbody_setpoints"] and card["passed"]
    r = _run(
        [cli, "render", "blackbody_plate", "--out", "bb", "--resolution-scale", "0.1", "--spp", "1"], cwd=cwd, env=env
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert sorted(p.parent.name for p in (cwd / "bb").glob("*/radiance.exr")), r.stdout
