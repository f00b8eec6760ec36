"""EXR writing on OpenEXR's thread pool: the same bytes as a one-threaded write, and the same pixels back."""

from __future__ import annotations

import numpy as np


def test_threaded_exr_write_is_byte_identical_and_reads_back(tmp_path):
    import OpenEXR

    from pyrosynth.sim.io.exr import exr_threads, read_exr, write_exr

    rng = np.random.default_rng(3)
    channels = {
        "R": rng.random((301, 257), np.float32),
        "valid": rng.integers(0, 2**32 - 1, (301, 257), dtype=np.uint32),
    }
    threads = exr_threads()
    assert threads >= 1
    write_exr(tmp_path / "threaded.exr", channels, {"unit": "W m^-2 sr^-1"})
    OpenEXR.set_global_thread_count(0)
    try:
        import pyrosynth.sim.io.exr as exr

        # write with no thread pool: exr_threads would restore it, so call OpenEXR the same way directly
        real, exr.exr_threads = exr.exr_threads, lambda: 0
        try:
            write_exr(tmp_path / "serial.exr", channels, {"unit": "W m^-2 sr^-1"})
        finally:
            exr.exr_threads = real
    finally:
        OpenEXR.set_global_thread_count(threads)
    assert (tmp_path / "threaded.exr").read_bytes() == (tmp_path / "serial.exr").read_bytes()
    back, meta = read_exr(tmp_path / "threaded.exr")
    assert meta == {"unit": "W m^-2 sr^-1"}
    np.testing.assert_array_equal(back["R"], channels["R"])
    np.testing.assert_array_equal(back["valid"], channels["valid"])
