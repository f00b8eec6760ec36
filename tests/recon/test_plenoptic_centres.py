"""Micro-image centres: the lattice fit on synthetic lattices, eqs. 1-2 with the cos⁴ bias removed, the rendered
white images of the simulator's cameras.

Oracles: synthetic lattices with known pitch, rotation and origin (exact to float64); a synthetic white image
drawn from a closed-form model (blurred discs on a known lattice, each times the cos⁴ fall-off about its lens
centre M = pp + (C − pp)/(1 + ε)); the simulator's written micro-image centres (``microlens_table``) for
white images rendered through its cameras.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.special import erfc

from pyrosynth.recon.plenoptic_centres import (
    MicroImageLattice,
    detect_micro_image_centres_Sun2016,
    fit_micro_image_lattice,
)


@pytest.mark.parametrize("layout, theta_deg", [("hexagonal", 0.3), ("hexagonal", -17.0), ("rectangular", 2.0)])
def test_lattice_fit_recovers_a_synthetic_lattice(layout, theta_deg):
    truth = MicroImageLattice(
        origin_px=(301.37, 207.81), pitch_px=11.234, rotation_rad=math.radians(theta_deg), layout=layout
    )
    I, J = np.meshgrid(np.arange(-60, 61), np.arange(-60, 61), indexing="ij")
    ij = np.stack([I.ravel(), J.ravel()], axis=1)
    pts = truth.centres(ij)
    pts = pts[(pts[:, 0] > 0) & (pts[:, 0] < 640) & (pts[:, 1] > 0) & (pts[:, 1] < 480)]
    rng = np.random.default_rng(0)
    noisy = pts + rng.normal(0, 0.3, pts.shape)  # per-micro-image scatter as of coarse peaks
    lat, ij_fit, inl = fit_micro_image_lattice(noisy, layout, (480, 640))
    assert inl.all()
    # the fitted lattice predicts every true centre: n ~ 2400 points of 0.3 px scatter -> ~0.01 px
    np.testing.assert_allclose(lat.centres(ij_fit), pts, atol=0.03)
    assert lat.pitch_px == pytest.approx(11.234, rel=2e-4)


def synthetic_white(shape, lattice, pp, eps, l_m_px, radius, blur):
    """Blurred discs (radius, Gaussian edge blur [px]) at the lattice points, each times cos⁴ about its lens centre
    M = pp + (C − pp)/(1 + ε) (the lens aperture seen under the angle of |x − M|/l_m)."""
    rows, cols = shape
    v, u = np.mgrid[0:rows, 0:cols].astype(float)
    uv = np.stack([u.ravel(), v.ravel()], 1)
    home = lattice.indices(uv)
    W = np.zeros(rows * cols)
    for di in (-1, 0, 1):  # every lens within reach of a pixel, once
        for dj in (-1, 0, 1):
            C = lattice.centres(home + [di, dj])
            M = pp + (C - pp) / (1 + eps)
            r = np.hypot(*(uv - C).T)
            W += 0.5 * erfc((r - radius) / (math.sqrt(2) * blur)) / (1 + ((uv - M) ** 2).sum(1) / l_m_px**2) ** 2
    return W.reshape(rows, cols)


def test_centres_remove_the_cos4_bias_of_a_synthetic_white_image():
    """Micro-images 2000-2800 px from the axis (pp far outside the image), cos⁴ about M with l_m = 125 px and
    ε = 0.0125: a threshold against a flat plateau pulls the centres towards the axis by ~0.2 px here (measured
    below); against the tilted plateau the lattice is within 0.03 px of the truth everywhere (a fit over ~900
    micro-images; the residual is the second-order cos⁴ terms and the binarisation's pixel quantisation)."""
    truth = MicroImageLattice(origin_px=(11.3, 9.7), pitch_px=21.3, rotation_rad=0.02)
    pp = np.array([-1800.0, -1500.0])
    W = synthetic_white((420, 560), truth, pp, eps=0.0125, l_m_px=125.0, radius=9.9, blur=0.8)
    found = detect_micro_image_centres_Sun2016(W, pitch_px=21.3 / 1.0125, layout="hexagonal")
    err = found.centres_px - truth.centres(truth.indices(found.centres_px))
    assert len(found.centres_px) > 400
    assert np.hypot(*err.T).max() < 0.03
    flat = detect_micro_image_centres_Sun2016(W, pitch_px=21.3 / 1.0125, layout="hexagonal", tilt_model=False)
    towards_axis = (
        (flat.centres_px - found.centres_px)
        @ (-(found.centres_px.mean(0) - pp))
        / np.hypot(*(found.centres_px.mean(0) - pp))
    )
    assert towards_axis.mean() > 0.1  # the bias that the plateau tilt removes


def sim_optics(name, **kw):
    from pyrosynth.sim.plenoptic.optics import PlenopticOptics, preset_parameters

    p = {**preset_parameters(name), **kw}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a stopped-down stop: the f-number mismatch is intended
        return PlenopticOptics(**p)


def render_white(mi, o, spp, seed=4):
    from pyrosynth.sim.mitsuba.plugins.plenoptic_sensor import optics_properties

    sensor = mi.load_dict(
        {
            "type": "plenoptic",
            **optics_properties(o),
            "to_world": mi.ScalarTransform4f(),
            "film": {
                "type": "hdrfilm",
                "width": o.resolution[0],
                "height": o.resolution[1],
                "rfilter": {"type": "box"},
            },
        }
    )
    return sensor.render_white(spp, seed)


def score(found, o):
    from pyrosynth.sim.plenoptic.geometry import microlens_table

    table = microlens_table(o)
    _, k = cKDTree(table.micro_image_centre_px).query(found.centres_px)
    return found.centres_px - table.micro_image_centre_px[k], table.lens_type[k]


def test_r29_like_white_image_centres(mi):
    """The calibration paper's camera (round matched stop, one lens type), a 640 x 480 window 1500-2300 px from
    the axis, 16 spp: every centre within 0.02 px of the written ``micro_image_centre_px`` (the full sensor:
    RMS 0.004 px, max 0.007 px, docs/plenoptic-calibration.md)."""
    o = sim_optics("r29_like", resolution=(640, 480), principal_point_px=(-1200.0, -1000.0))
    found = detect_micro_image_centres_Sun2016(render_white(mi, o, 16), pitch_px=o.p / o.pixel_pitch)
    err, _ = score(found, o)
    assert len(err) > 3000
    assert np.hypot(*err.T).max() < 0.02
    assert found.lattice.pitch_px == pytest.approx(o.p * (1 + o.l_m / o.L) / o.pixel_pitch, rel=1e-5)


def test_r8_like_white_image_types_and_centres_stopped_down(mi):
    """The R8-like three-type MLA with its pentagonal stop closed to 80 % (gaps between micro-images), a
    1280 x 768 window 700-2100 px from the axis, 64 spp: the types are identified (the sharpest micro-images
    have the shortest focal length) and the centres are within the issue's 0.1 px RMS of
    ``micro_image_centre_px``, the worst within 0.15 px: the tilt model removes about 2/3 of the cos⁴ bias
    (the remainder, 0.04 px per 1000 px from the axis, is the edge's own cos⁴ weighting, which a plane through
    the plateau does not describe) and ~500 lenses leave ~0.02 px of statistical error at the window's corners
    (full sensor: RMS 0.05 px, max 0.09 px)."""
    base = sim_optics("raytrix_r8_like")
    o = sim_optics("raytrix_r8_like", resolution=(1280, 768), principal_point_px=(-500.0, -500.0), D=0.8 * base.D)
    found = detect_micro_image_centres_Sun2016(
        render_white(mi, o, 64), pitch_px=o.p / o.pixel_pitch, focal_lengths=o.f_MLA
    )
    err, types = score(found, o)
    assert np.all(found.lens_type == types)
    assert np.sqrt(np.mean(np.sum(err**2, axis=1))) < 0.1
    assert np.hypot(*err.T).max() < 0.15


def test_r8_like_matched_stop_overlap_bias_is_reported(mi):
    """At the matched aperture the blurred pentagons overlap: the centres shift by ~0.12 px along v (a vertex on
    one side, an edge on the other; measured over the full sensor, docs/plenoptic-calibration.md).  Pinned here
    as a known limitation: all within 0.2 px, the mean shift along v between 0.05 and 0.2 px."""
    o = sim_optics("raytrix_r8_like", resolution=(768, 512))
    found = detect_micro_image_centres_Sun2016(
        render_white(mi, o, 64), pitch_px=o.p / o.pixel_pitch, focal_lengths=o.f_MLA
    )
    err, types = score(found, o)
    assert np.all(found.lens_type == types)
    assert np.hypot(*err.T).max() < 0.2
    assert 0.05 < err[:, 1].mean() < 0.2


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"pitch_px": 1e-4}, "pitch_px"),
        ({"pitch_px": 20.0, "layout": "square"}, "layout"),
        ({"pitch_px": 20.0, "focal_lengths": [0.4e-3, 0.5e-3]}, "1 or 3"),
        ({"pitch_px": 20.0, "focal_lengths": [0.42]}, "millimetres"),
    ],
)
def test_bad_arguments_are_named(kw, message):
    with pytest.raises(ValueError, match=message):
        detect_micro_image_centres_Sun2016(np.ones((200, 200)), **kw)
