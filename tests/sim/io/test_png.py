"""PNG writer: decoded by hand (chunk CRCs, zlib, filter bytes) back to the same pixels; tone map range."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

from pyrosynth.sim.io.png import tone_map, write_png


def decode(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks = 8, {}
    while pos < len(data):
        n = struct.unpack(">I", data[pos : pos + 4])[0]
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        assert struct.unpack(">I", data[pos + 8 + n : pos + 12 + n])[0] == zlib.crc32(kind + body) & 0xFFFFFFFF
        chunks[kind] = chunks.get(kind, b"") + body
        pos += 12 + n
    cols, rows, depth, colour = struct.unpack(">IIBB", chunks[b"IHDR"][:10])
    ch = {0: 1, 2: 3}[colour]
    raw = np.frombuffer(zlib.decompress(chunks[b"IDAT"]), np.uint8).reshape(rows, 1 + cols * ch)
    assert depth == 8 and np.all(raw[:, 0] == 0)
    return raw[:, 1:].reshape(rows, cols, ch).squeeze()


@pytest.mark.parametrize("shape", [(5, 7), (4, 6, 3)])
def test_png_round_trip(tmp_path, shape):
    img = np.random.default_rng(0).integers(0, 256, shape, dtype=np.uint8)
    write_png(tmp_path / "a.png", img)
    np.testing.assert_array_equal(decode(tmp_path / "a.png"), img)
    with pytest.raises(TypeError):
        write_png(tmp_path / "b.png", img.astype(float))


def test_tone_map_maps_percentile_to_white_and_zero_to_black():
    a = np.linspace(0.0, 2.0, 201)
    t = tone_map(a, percentile=50)
    assert t[0] == 0 and t[-1] == 255 and t.dtype == np.uint8
    assert np.all(np.diff(t.astype(int)) >= 0)


def test_tone_map_overwrite_gives_the_same_image_and_leaves_the_input_alone_by_default():
    rng = np.random.default_rng(3)
    a = rng.lognormal(size=(40, 30, 3)).astype(np.float32)
    a[0, 0, 0], a[1, 1, 1] = np.nan, np.inf
    before = a.copy()
    t = tone_map(a)
    np.testing.assert_array_equal(a, before)  # a copy by default
    np.testing.assert_array_equal(tone_map(a, overwrite=True), t)  # same bytes when working in place
    assert not np.array_equal(a, before, equal_nan=True)  # ... and the input was used as the scratch array
