"""A plain PLY reader for the tests (header lines, then little-endian float records): what any PLY tool does."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def read_ply_plain(path: Path) -> dict[str, np.ndarray]:
    """Vertex property name → values of a binary little-endian PLY whose properties are all ``float``."""
    data = Path(path).read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    assert header[0] == "ply" and header[1] == "format binary_little_endian 1.0"
    n = int(next(h for h in header if h.startswith("element vertex")).split()[2])
    props = [h.split()[2] for h in header if h.startswith("property")]
    types = [h.split()[1] for h in header if h.startswith("property")]
    assert set(types) == {"float"}
    rec = np.frombuffer(data[end:], dtype="<f4").reshape(n, len(props))
    return {p: rec[:, k] for k, p in enumerate(props)}
