"""8-bit PNG files from NumPy arrays (zlib only), and a tone map for previews of radiance images."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from pyrosynth.scenes.atomic_write import atomic_path

__all__ = ["write_png", "tone_map"]


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def write_png(path: str | Path, image: ArrayLike) -> Path:
    """Write an 8-bit grey (rows, cols) or RGB (rows, cols, 3) uint8 image as PNG, atomically."""
    a = np.asarray(image)
    if a.dtype != np.uint8:
        raise TypeError(f"write_png needs uint8 pixels; got {a.dtype}")
    if a.ndim == 2:
        colour, channels = 0, 1
    elif a.ndim == 3 and a.shape[2] == 3:
        colour, channels = 2, 3
    else:
        raise ValueError(f"write_png needs shape (rows, cols) or (rows, cols, 3); got {a.shape}")
    rows, cols = a.shape[:2]
    raw = np.zeros((rows, 1 + cols * channels), np.uint8)  # filter byte 0 (None) per scanline
    raw[:, 1:] = a.reshape(rows, cols * channels)
    body = (
        b"\x89PNG\r\n\x1a\n"
        + _chunk(b"IHDR", struct.pack(">IIBBBBB", cols, rows, 8, colour, 0, 0, 0))
        + _chunk(b"IDAT", zlib.compress(raw.tobytes(), 6))
        + _chunk(b"IEND", b"")
    )
    path = Path(path)
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(body)
    return path


def tone_map(image: ArrayLike, *, percentile: float = 99.5, overwrite: bool = False) -> np.ndarray:
    """uint8 sRGB-encoded image of a linear image (rows, cols[, 3]) scaled so that ``percentile`` of
    its positive values maps to white (one scale for all channels, so colours keep their ratios).
    Works in float32, in place, so that 28.8-megapixel previews stay small in memory: on a copy of
    ``image``, or with ``overwrite`` on ``image`` itself when it is a float32 array (then left changed)."""
    x = np.asarray(image, dtype=np.float32) if overwrite else np.array(image, dtype=np.float32)
    np.nan_to_num(x, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
    pos = x[x > 0]
    scale = float(np.percentile(pos, percentile, overwrite_input=True)) if pos.size else 1.0
    del pos
    x *= np.float32(1.0 / scale if scale > 0 else 1.0)
    np.clip(x, 0.0, 1.0, out=x)
    low = x <= 0.0031308
    lin = x[low] * np.float32(12.92)
    np.power(x, np.float32(1 / 2.4), out=x)
    x *= np.float32(1.055)
    x -= np.float32(0.055)
    x[low] = lin
    x *= np.float32(255)
    np.rint(x, out=x)
    return x.astype(np.uint8)
