"""Atomic file writing: write to a temporary name in the destination folder, then rename.

A reader (or a resumed run) therefore sees either the old file or the complete new
one, never half a file.  Temporary files get ordinary permissions (umask applies).
"""

from __future__ import annotations

import contextlib
import os
import uuid
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_path", "set_published_modes", "FOLDER_MODE", "FILE_MODE"]

#: Permissions of every published folder and file, whatever the umask or the temporary-file functions chose, so
#: that the same inputs give the same tree (``tempfile.mkdtemp`` makes folders 0700).
FOLDER_MODE = 0o755
FILE_MODE = 0o644


def set_published_modes(root: str | Path) -> None:
    """Give ``root`` and everything under it (symbolic links excepted) :data:`FOLDER_MODE` / :data:`FILE_MODE`."""
    root = Path(root)
    for p in [root, *root.rglob("*")]:
        if p.is_symlink():
            continue
        p.chmod(FOLDER_MODE if p.is_dir() else FILE_MODE)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on normal exit rename it onto ``path``.

    On an exception the temporary file is removed and ``path`` is left untouched.
    The temporary name keeps the destination's suffix (``.x.exr`` → ``.x.<id>.tmp.exr``)
    so that libraries choosing a format by suffix still work.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{uuid.uuid4().hex[:12]}.tmp{path.suffix}")
    try:
        yield tmp
        if tmp.exists():
            tmp.chmod(FILE_MODE)
        os.replace(tmp, path)
    except OSError as exc:  # no space, permission, ...: name the file being written, not its temporary name
        if exc.errno is not None and str(exc.filename) == str(tmp):
            raise type(exc)(exc.errno, exc.strerror, str(path)) from None
        raise
    finally:
        if tmp.exists():
            tmp.unlink()
