"""EXR writing on OpenEXR's thread pool: the same bytes as a one-threaded write, and the same pixels back."""

from __future__ import annotations

import numpy as np


def test_threaded_exr_write_is_byte_identical_and_reads_back(tmp_path, monkeypatch):
    import OpenEXR

    import pyrosynth.sim.io.exr as exr

    rng = np.random.default_rng(3)
    channels = {
        "R": rng.random((301, 257), np.float32),
        "valid": rng.integers(0, 2**32 - 1, (301, 257), dtype=np.uint32),
    }
    threads = exr.exr_threads()
    assert threads >= 1
    exr.write_exr(tmp_path / "threaded.exr", channels, {"unit": "W m^-2 sr^-1"})
    OpenEXR.set_global_thread_count(0)
    try:
        with monkeypatch.context() as m:  # no thread pool: keep write_exr from starting it again
            m.setattr(exr, "exr_threads", lambda: 0)
            exr.write_exr(tmp_path / "serial.exr", channels, {"unit": "W m^-2 sr^-1"})
    finally:
        OpenEXR.set_global_thread_count(threads)
    assert (tmp_path / "threaded.exr").read_bytes() == (tmp_path / "serial.exr").read_bytes()
    back, meta = exr.read_exr(tmp_path / "threaded.exr")
    assert meta == {"unit": "W m^-2 sr^-1"}
    np.testing.assert_array_equal(back["R"], channels["R"])
    np.testing.assert_array_equal(back["valid"], channels["valid"])
