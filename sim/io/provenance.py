"""What made an output: package versions, the git commit of this source tree, the platform."""

from __future__ import annotations

import functools
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path

__all__ = ["package_versions", "git_commit", "provenance"]

_PACKAGES = ("pyrosynth", "mitsuba", "drjit", "numpy", "scipy", "colour-science", "OpenEXR")


@functools.cache
def package_versions() -> dict[str, str]:
    """Installed versions of the packages that shape the output."""
    out = {"python": sys.version.split()[0]}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


@functools.cache
def git_commit() -> dict[str, object]:
    """Commit of the source tree this package runs from, and whether it has local changes."""
    root = Path(__file__).resolve().parents[2]  # the package root: a checkout's top level
    try:
        top = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--show-toplevel"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        if Path(top).resolve() != root:  # an installed copy that happens to sit inside some other repository
            raise subprocess.SubprocessError(top)
        sha = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        dirty = (
            subprocess.run(
                ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                capture_output=True,
                text=True,
                timeout=10,
                check=True,
            ).stdout.strip()
            != ""
        )
        return {"commit": sha, "dirty": dirty}
    except (OSError, subprocess.SubprocessError):
        return {"commit": "unknown (not a git checkout)", "dirty": None}


def provenance() -> dict[str, object]:
    """Versions, git commit and platform, for manifests."""
    return {"versions": package_versions(), "git": git_commit(), "platform": platform.platform()}
