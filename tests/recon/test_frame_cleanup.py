"""Frame clean-up against constructed frames: known defects and a known linear-in-t dark signal."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.recon.frame_cleanup import FrameCleanup, fit_frame_cleanup


def _camera(rng=0):
    gen = np.random.default_rng(rng)
    rows, cols = 24, 32
    dark0 = 400.0 + gen.normal(0, 3, (rows, cols))
    rate = 2e5 * (1 + 0.1 * gen.random((rows, cols)))  # DN/s
    dead = np.zeros((rows, cols), bool)
    dead[5, 7] = dead[10, 20] = dead[0, 0] = True
    return dark0, rate, dead


def test_cleanup_finds_the_defects_and_subtracts_the_dark_exactly():
    dark0, rate, dead = _camera()
    gen = np.random.default_rng(1)
    times = np.repeat([1e-5, 3e-5, 1e-4, 3e-4], 4)
    darks = dark0 + rate * times[:, None, None] + gen.normal(0, 0.5, (len(times),) + dark0.shape)
    levels = np.linspace(1000, 9000, 8)
    series = levels[:, None, None] + gen.normal(0, 20, (8,) + dark0.shape)  # live pixels follow the scene
    series[:, dead] = 1234.0  # dead: frozen
    darks[:, dead] = 1234.0
    c = fit_frame_cleanup(series, darks, times)
    np.testing.assert_array_equal(c.defective, dead)
    # a frame linear in row and column on top of the dark: the net signal is that plane, the dead pixels restored
    rr, cc = np.mgrid[0:24, 0:32]
    scene = 2000 + 10.0 * rr + 5.0 * cc
    raw = scene + dark0 + rate * 5e-5
    raw[dead] = 1234.0
    net = c.net(raw, 5e-5)
    inner = np.zeros(dead.shape, bool)
    inner[1:-1, 1:-1] = True  # the corner pixel [0, 0] has only 3 neighbours: proximity fill is not exact there
    # dark model: a quadratic fitted to 16 darks with 0.5 DN noise -> ~0.3 DN at 50 us
    np.testing.assert_allclose(net[inner], scene[inner], atol=1.5)
    frame = c.frame(raw, 5e-5)
    np.testing.assert_allclose(frame.net("NIR"), net, atol=1e-9)  # restored(raw) - restored(dark) = restored(net)


def test_cleanup_checks_its_parts():
    dark0, rate, dead = _camera()
    c = fit_frame_cleanup(np.stack([dark0 * k for k in (1, 2, 3)]), np.stack([dark0] * 3), [1e-5, 2e-5, 3e-5])
    with pytest.raises(ValueError, match="does not match"):
        c.net(np.zeros((3, 3)), 1e-5)
    with pytest.raises(TypeError, match="DarkModel"):
        FrameCleanup(defective=dead, dark="dark")
