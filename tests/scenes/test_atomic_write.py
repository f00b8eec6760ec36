"""Atomic writes and published modes (:mod:`pyrosynth.scenes.atomic_write`)."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from pyrosynth.scenes.atomic_write import FILE_MODE, FOLDER_MODE, atomic_path, set_published_modes


def test_atomic_path_publishes_whole_files_with_mode_0644(tmp_path: Path):
    old = os.umask(0o077)  # a strict umask must not make a published file private
    try:
        with atomic_path(tmp_path / "a.json") as tmp:
            tmp.write_text("{}")
    finally:
        os.umask(old)
    assert (tmp_path / "a.json").read_text() == "{}" and (tmp_path / "a.json").stat().st_mode & 0o777 == FILE_MODE
    with pytest.raises(RuntimeError):
        with atomic_path(tmp_path / "b.json") as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]  # nothing half-written, no temporary left


def test_a_failed_write_names_the_file_not_its_temporary(tmp_path: Path):
    """Issue #17: disk full while writing -> the error names the file being written."""
    with pytest.raises(OSError) as info:
        with atomic_path(tmp_path / "x.json") as tmp:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp))
    assert info.value.errno == errno.ENOSPC and info.value.filename == str(tmp_path / "x.json")
    assert list(tmp_path.iterdir()) == []


def test_set_published_modes(tmp_path: Path):
    (tmp_path / "d").mkdir(mode=0o700)
    (tmp_path / "d" / "f").write_text("x")
    (tmp_path / "d" / "f").chmod(0o600)
    set_published_modes(tmp_path / "d")
    assert (tmp_path / "d").stat().st_mode & 0o777 == FOLDER_MODE == 0o755
    assert (tmp_path / "d" / "f").stat().st_mode & 0o777 == FILE_MODE == 0o644
