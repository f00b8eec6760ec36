"""Files shipped with pyrosynth (presets, suites, specs, band and n,k tables), found with ``importlib.resources``.

They are package data of the package that owns them, so they are found the same way in a checkout, an
editable install and an installed wheel, never by ``__file__`` arithmetic across packages.
"""

from __future__ import annotations

import atexit
import contextlib
from importlib import resources
from pathlib import Path

__all__ = ["shipped_path", "shipped_names", "preset_path", "preset_names"]

_KEEP = contextlib.ExitStack()  # files extracted from a zipped install live until the interpreter exits
atexit.register(_KEEP.close)


def shipped_path(package: str, *parts: str) -> Path:
    """A real file-system path to the data file or folder ``parts`` of ``package`` (e.g. ``"pyrosynth.scenes"``)."""
    res = resources.files(package).joinpath(*parts)
    if isinstance(res, Path):
        return res
    return _KEEP.enter_context(resources.as_file(res))


def shipped_names(package: str, folder: str, suffix: str) -> tuple[str, ...]:
    """Stems of the files ``folder/*suffix`` shipped with ``package``, sorted."""
    res = resources.files(package).joinpath(folder)
    if not res.is_dir():
        return ()
    return tuple(sorted(p.name[: -len(suffix)] for p in res.iterdir() if p.name.endswith(suffix)))


def preset_names() -> tuple[str, ...]:
    """Names of the shipped scene presets (``scenes/presets/*.toml``)."""
    return shipped_names("pyrosynth.scenes", "presets", ".toml")


def preset_path(name: str) -> Path:
    """The scene file of the shipped preset ``name``.

    Raises
    ------
    ValueError  No preset of that name; the message lists the presets.
    """
    if name not in preset_names():
        raise ValueError(f"unknown scene preset {name!r}; shipped presets are {list(preset_names())}")
    return shipped_path("pyrosynth.scenes", "presets", f"{name}.toml")
