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
