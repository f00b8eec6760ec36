"""Running the ``pyrosynth`` command line from the tests, as a user would (a subprocess of this Python)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def _argv_env(args: tuple[str, ...]) -> tuple[list[str], dict[str, str]]:
    env = dict(os.environ)  # pyrosynth is installed (editable): no PYTHONPATH, as for a user
    return [sys.executable, "-m", "pyrosynth.validation.cli", *args], env


def run_cli(*args: str, cwd: Path = ROOT, timeout: float = 900) -> subprocess.CompletedProcess:
    """Run ``pyrosynth ARGS`` to the end; stdout and stderr captured as text."""
    argv, env = _argv_env(args)
    return subprocess.run(argv, capture_output=True, text=True, cwd=cwd, env=env, timeout=timeout)


def start_cli(*args: str, **kw: Any) -> subprocess.Popen:
    """Start ``pyrosynth ARGS`` and return at once (for killing it mid-way); pipes for stdout and stderr."""
    argv, env = _argv_env(args)
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env, **kw)


#: The smallest scene the command-line tests render: one 8 x 6 px NIR camera and a 1000 K grey plate.
TINY_SCENE = """
name = "t"
[render]
spp = 2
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
"""
