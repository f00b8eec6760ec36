"""OpenEXR files: single-part, lossless ZIP, float32 or uint32 channels, JSON metadata.

Written with the ``OpenEXR`` package (``mi.Bitmap.write`` can hang with one Dr.Jit
thread).  Metadata goes into one string attribute, ``pyrosynth``, holding JSON, since
EXR float attributes are 32-bit.  Files are written to a temporary name and renamed,
so a reader never sees half a file.  OpenEXR compresses (and decompresses) the blocks of
a file on its global thread pool, one thread per core this process may use
(:func:`exr_threads`; the files are byte-identical to a one-threaded write).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.scenes.atomic_write import atomic_path

__all__ = ["write_exr", "read_exr", "exr_threads", "METADATA_ATTRIBUTE"]

#: Name of the EXR header attribute holding the JSON metadata.
METADATA_ATTRIBUTE = "pyrosynth"


def exr_threads() -> int:
    """Give OpenEXR's global thread pool one thread per thread this process may use
    (:func:`pyrosynth.sim.mitsuba.variant.cpu_threads`: a one-thread dataset worker compresses on one) unless it
    has threads already (the pool is per process; OpenEXR's default is none); returns the thread count [-]."""
    import OpenEXR

    from pyrosynth.sim.mitsuba.variant import cpu_threads

    if OpenEXR.global_thread_count() == 0:
        OpenEXR.set_global_thread_count(cpu_threads())
    return int(OpenEXR.global_thread_count())


def write_exr(path: str | Path, channels: dict[str, np.ndarray], metadata: dict[str, Any] | None = None) -> Path:
    """Write channels (each of shape (rows, cols), float32 or uint32) to ``path`` atomically.

    Parameters
    ----------
    path : path            Destination ``.exr``.
    channels : dict        Channel name → 2-D array; float arrays are stored as float32,
                           unsigned integer arrays as uint32.
    metadata : dict        JSON-serialisable metadata stored in the ``pyrosynth`` attribute.

    Returns
    -------
    Path  The written file.
    """
    import OpenEXR

    path = Path(path)
    if not channels:
        raise ValueError("write_exr needs at least one channel")
    shapes = {np.asarray(a).shape for a in channels.values()}
    if len(shapes) != 1 or len(next(iter(shapes))) != 2:
        raise ValueError(f"EXR channels must share one 2-D shape (rows, cols); got {sorted(shapes)}")
    data = {}
    for name, a in channels.items():
        a = np.asarray(a)
        if a.dtype.kind == "u":
            data[name] = np.ascontiguousarray(a, dtype=np.uint32)
        elif a.dtype.kind == "f":
            data[name] = np.ascontiguousarray(a, dtype=np.float32)
        else:
            raise TypeError(f"EXR channel {name!r} must be float or unsigned int; got {a.dtype}")
    header = {
        "compression": OpenEXR.ZIP_COMPRESSION,
        "type": OpenEXR.scanlineimage,
        METADATA_ATTRIBUTE: json.dumps(metadata or {}, sort_keys=True),
    }
    exr_threads()
    with atomic_path(path) as tmp:
        with OpenEXR.File(header, data) as f:
            f.write(str(tmp))
    return path


def read_exr(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Channels (name → (rows, cols) array) and the JSON metadata of an EXR file.

    Raises
    ------
    FileNotFoundError  Missing file.
    """
    import OpenEXR

    exr_threads()

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"EXR file not found: {str(path)!r}")
    with OpenEXR.File(str(path), separate_channels=True) as f:
        text = str(f.header().get(METADATA_ATTRIBUTE, "{}"))
        channels = {name: np.array(ch.pixels) for name, ch in f.channels().items()}
    meta = json.loads(text)
    return channels, meta
