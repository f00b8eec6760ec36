"""OpenCV ``FileStorage`` files (``calibration.yml``, ``stereo.yml``), written atomically."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.scenes.atomic_write import atomic_path

__all__ = ["write_filestorage"]


def write_filestorage(path: Path, entries: dict[str, Any]) -> Path:
    """Write ``entries`` (matrices, numbers, strings) with ``cv2.FileStorage`` (format from the suffix), atomically."""
    import cv2

    with atomic_path(path) as tmp:
        fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE)
        try:
            for key, value in entries.items():
                if isinstance(value, str):
                    fs.write(key, value)
                elif isinstance(value, (int, np.integer)):
                    fs.write(key, int(value))
                elif np.ndim(value) == 0:
                    fs.write(key, float(value))
                else:
                    fs.write(key, np.atleast_2d(np.asarray(value, dtype=np.float64)))
        finally:
            fs.release()
    return path
