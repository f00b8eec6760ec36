"""Rendering through the plenoptic sensor against the papers' equations and closed-form radiometry.

Oracles: the configuration factor from a differential area to a parallel coaxial-offset
disk (Howell's catalogue; checked here against scipy quadrature) for the camera
equation; the light-field paper's eqs. (5)–(8) and the calibration paper's eqs. (1)–(2)
and (16) applied to rendered images; Mitsuba's stock ``path`` integrator through
``mi.render`` for the sensor's Mitsuba interface.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from scipy import integrate, ndimage

from pyrosynth.sim.physics.spectral import SpectralQuadrature, load_band_set
from pyrosynth.sim.plenoptic.geometry import (
    Lattice,
    candidate_offsets,
    lens_k,
    microlens_table,
    project_camera,
    sensor_xy,
)
from pyrosynth.sim.plenoptic.optics import FNumberMismatchWarning, PlenopticOptics

BASE = dict(
    resolution=(384, 320),
    pixel_pitch=2.24e-6,
    f_main=35e-3,
    focus_distance=0.3,
    l_m=0.28e-3,
    p=100e-6,
    f_MLA=(0.42e-3,),
)
HEX_PENTAGON = dict(BASE, main_aperture_sides=5, main_aperture_rotation_deg=-90.0)
RECT = dict(BASE, mla_layout="rectangular")


def sensor_dict(mi, o):
    from pyrosynth.sim.mitsuba.plugins.plenoptic_sensor import optics_properties

    return {
        "type": "plenoptic",
        **optics_properties(o),
        "to_world": mi.ScalarTransform4f(),
        "film": {"type": "hdrfilm", "width": o.resolution[0], "height": o.resolution[1], "rfilter": {"type": "box"}},
    }


def thermal(shape, T, **extra):
    m = json.dumps({"type": "grey", "emissivity": 1.0})
    return {
        "type": shape,
        "emitter": {"type": "thermal", "material": m, "temperature": T},
        "bsdf": {"type": "kirchhoff", "material": m},
        **extra,
    }


def view_factor_disk(e, h, a):
    """F from a differential area to a parallel disk of radius a at height h, offset e from its axis [-]."""
    e2 = e * e
    return 0.5 * (1 - (e2 + h * h - a * a) / np.sqrt((e2 + h * h + a * a) ** 2 - 4 * a * a * e2))


def test_view_factor_formula_against_quadrature():
    h, a = 0.28e-3, 0.05e-3
    for e in (0.0, 0.02e-3, 0.05e-3, 0.09e-3):
        f = lambda r, t: (
            (h / math.hypot(math.hypot(e - r * math.cos(t), r * math.sin(t)), h)) ** 4 * r / (math.pi * h * h)
        )
        ref = integrate.dblquad(f, 0, 2 * math.pi, 0, a, epsabs=0, epsrel=1e-11)[0]
        assert view_factor_disk(e, h, a) == pytest.approx(ref, rel=1e-9)


def pixel_geometry(o):
    """Per pixel centre: home lens centre, distances to all lenses in reach, in the MLA plane [m]."""
    cols, rows = o.resolution
    v, u = np.mgrid[0:rows, 0:cols].astype(float)
    X, Y = sensor_xy(o, u, v)
    s = o.L / (o.L + o.l_m)
    lat = Lattice.of(o)
    i, j = lat.nearest(X * s, Y * s)
    Mx, My = lat.centre(i, j)
    home = np.hypot(Mx - X * s, My - Y * s)
    other = np.full(X.shape, np.inf)
    for di, dj in candidate_offsets(o) + [(2, 0), (0, 2), (-2, 0), (0, -2), (1, 1), (-1, -1), (2, -1), (-2, 1)]:
        if (di, dj) != (0, 0):
            mx, my = lat.centre(i + di, j + dj)
            other = np.minimum(other, np.hypot(mx - X * s, my - Y * s))
    return X, Y, Mx, My, home, other


@pytest.mark.parametrize("cfg", [HEX_PENTAGON, RECT], ids=["hex-pentagon", "rect-circle"])
def test_uniform_blackbody_gives_the_camera_equation(mi, cfg):
    """A blackbody filling the field: unvignetted pixels show τ B F/sin²θ_m (F: the microlens aperture's view
    factor from the pixel, the cos⁴ fall-off), within 1 %; pixels out of every lens's reach are exactly 0."""
    from pyrosynth.sim.mitsuba.render import render_bands

    o = PlenopticOptics(**cfg, transmittance=0.9)
    T = 1000.0
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "thermal_transfer", "background_temperature": T},
            "sensor": sensor_dict(mi, o),
        }
    )
    bands = load_band_set("ingaas")
    img = render_bands(scene, SpectralQuadrature(bands=bands), spp=256, seed=4)[..., 0]
    B = float(bands["NIR"].band_radiance(T))
    X, Y, Mx, My, home, other = pixel_geometry(o)
    g = 1 + o.L / o.l_m
    blur = abs(lens_k(o, o.f_MLA[0])) * o.d / 2  # radius of a pixel's beam on the main lens
    R_in = o.D / 2 * (math.cos(math.pi / o.main_aperture_sides) if o.main_aperture_sides else 1.0)
    px = o.pixel_pitch * o.L / (o.L + o.l_m) / math.sqrt(2)  # half a pixel diagonal, in the MLA plane
    unvignetted = (g * (home + px) + blur <= R_in) & (g * (other - px) >= o.D / 2 + blur)
    expected = 0.9 * B * view_factor_disk(np.hypot(X - Mx, Y - My), o.l_m, o.d / 2) / o.sin2_theta_m
    ratio = img[unvignetted] / expected[unvignetted]
    assert unvignetted.sum() > 5000
    assert abs(ratio.mean() - 1) < 2e-3  # MC σ of the mean ~1e-5; cos⁴ varies < 1 % across a pixel
    assert np.percentile(np.abs(ratio - 1), 99.5) < 1e-2  # per pixel: MC σ ≈ 0.2 % at 256 spp
    # on a microlens axis the value is τ B (the definition of the unit)
    axis = unvignetted & (np.hypot(X - Mx, Y - My) < o.pixel_pitch)
    np.testing.assert_allclose(img[axis], 0.9 * B, rtol=1e-2)
    dark = g * (np.minimum(home, other) - px) > o.D / 2 + blur
    if o.mla_layout == "rectangular":
        assert dark.sum() > 100  # the corners between four round micro-images
    assert np.all(img[dark] == 0.0)


def test_mitsuba_render_with_stock_path_integrator_agrees(mi):
    """``mi.render`` (sensor.sample_ray, Mitsuba's own ``path`` integrator and ``specfilm``) vs render_bands."""
    from pyrosynth.sim.mitsuba.render import render_bands

    o = PlenopticOptics(**dict(HEX_PENTAGON, resolution=(160, 128)))
    bands = load_band_set("ingaas")
    ch = bands["NIR"]
    plate = thermal("rectangle", 1100.0, to_world=mi.ScalarTransform4f().translate([0, 0, 0.3]).scale(0.05))
    film = {
        "type": "specfilm",
        "width": 160,
        "height": 128,
        "rfilter": {"type": "box"},
        "NIR": {
            "type": "irregular",
            "wavelengths": ", ".join(f"{x * 1e9:.4f}" for x in ch.wavelength),
            "values": ", ".join(f"{v:.8f}" for v in ch.response),
        },
    }
    stock = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "path", "max_depth": 2},
            "sensor": dict(sensor_dict(mi, o), film=film),
            "plate": plate,
        }
    )
    ref = np.array(mi.render(stock, spp=64, seed=1))[..., 0]
    ours = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "thermal_transfer", "max_depth": 1},
            "sensor": sensor_dict(mi, o),
            "plate": plate,
        }
    )
    img = render_bands(ours, SpectralQuadrature(bands=bands), spp=64, seed=1)[..., 0]
    sigma = ref.std() / math.sqrt(ref.size)
    assert abs(ref.mean() - img.mean()) < 5 * sigma + 3e-3 * img.mean()  # 5σ + specfilm λ-sampling noise
    assert np.corrcoef(ref.ravel(), img.ravel())[0, 1] > 0.95  # same micro-image pattern


def render_point_source(mi, o, P, radius=0.15e-3, spp=64):
    from pyrosynth.sim.mitsuba.render import render_bands

    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "thermal_transfer", "max_depth": 1},
            "sensor": sensor_dict(mi, o),
            "src": thermal("sphere", 2000.0, center=list(P), radius=radius),
        }
    )
    return render_bands(scene, SpectralQuadrature(bands=load_band_set("ingaas")), spp=spp, seed=2)[..., 0]


def centroid(img, u, v, r=10.0):
    vv, uu = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    win = (uu - u) ** 2 + (vv - v) ** 2 < r * r
    w = img[win]
    return np.array([(uu[win] * w).sum() / w.sum(), (vv[win] * w).sum() / w.sum()])


def test_point_source_spots_follow_project_and_the_light_field_equations(mi):
    """A small hot sphere in the sharp plane (rect MLA, the light-field paper's square lenses):
    spot centroids = project() within 0.1 px; spacing p(1 + 1/β₂) (eq. 6); eqs. (7)–(8) give the source back
    within 0.5 %; eq. (16) of the calibration paper gives β_m = l_m/S_v."""
    o = PlenopticOptics(**RECT)
    table = microlens_table(o)
    a = o.focus_distance
    b = float(o.image_distance(a))
    V = np.array([1.5, -0.5]) * o.p * b / o.L  # the cone axis meets the MLA at a cell centre: four whole spots
    P = np.array([-V[0] * a / b, -V[1] * a / b, a])
    img = render_point_source(mi, o, P)
    proj = project_camera(o, table, P[None])
    whole = proj.unclipped
    assert whole.sum() == 4 and len(proj) > 4
    spots = {
        tuple(table.ij[k]): (centroid(img, *pos), pos) for k, pos in zip(proj.lens_id[whole], proj.position_px[whole])
    }
    for measured, predicted in spots.values():
        assert np.hypot(*(measured - predicted)) < 0.1  # the issue's bound; observed ~0.05 px
    (i, j) = min(spots)
    x_mn, x_mn1 = spots[(i, j)][0], spots[(i + 1, j + 1)][0]
    S_v = float(o.S_v_of(a))
    beta_2 = S_v / o.l_m
    spacing_px = o.p * (1 + 1 / beta_2) / o.pixel_pitch
    np.testing.assert_allclose(x_mn1 - x_mn, [spacing_px, spacing_px], atol=0.15)  # two centroids, 0.1 px each

    # eq. (7): virtual point from the two spots (metres, sensor frame; the paper's Z runs towards the sensor)
    to_m = lambda uv: np.array(sensor_xy(o, *uv))
    X3, X3n = to_m(x_mn), to_m(x_mn1)
    D = table.centre_camera[table.ids(np.array([i]), np.array([j]))[0], :2]
    f_mla, Z_D, Z_A3 = o.f_MLA[0], o.L, o.L + o.l_m
    XY_A2 = D - o.p * (X3 - D) / (X3n - X3 - o.p)
    Z_A2_focus = Z_D + f_mla * (Z_A3 - Z_D) / (f_mla + Z_D - Z_A3)
    # depth from the measured spacing instead (eq. 5): β₂ = p/(Δ − p), L_3 = β₂ L_4 = Z_D − Z_A2
    Z_A2_disparity = Z_D - o.p / np.mean(X3n - X3 - o.p) * o.l_m
    for Z_A2 in (Z_A2_focus, Z_A2_disparity):
        # eq. (8) with the main lens at the origin O
        scale = o.f_main / (o.f_main - Z_A2)
        A1 = np.array([XY_A2[0] * scale, XY_A2[1] * scale, -(Z_A2 * scale)])  # back to Z into the scene
        assert np.linalg.norm(A1 - P) < 5e-3 * np.linalg.norm(P)  # the issue's 0.5 %

    # eq. (16): β_m from two image points in lenses with different u, with the written lens centres
    (m1, (u1, _)), (m2, (u2, _)) = [(k, spots[k][0]) for k in ((i, j), (i + 1, j))]
    Mu = {k: table.centre_px[table.ids(np.array([k[0]]), np.array([k[1]]))[0], 0] for k in (m1, m2)}
    beta_m = (u1 - u2) / (Mu[m1] - Mu[m2]) - 1
    assert beta_m == pytest.approx(o.l_m / S_v, abs=0.2 / abs(Mu[m1] - Mu[m2]))  # two 0.1 px centroids


def test_hexagonal_spots_follow_eq_5_along_lattice_vectors(mi):
    """Eq. (5) in vector form for any lens pair: x_k − x_j = (M_k − M_j)(1 + β_m)."""
    o = PlenopticOptics(**dict(BASE, mla_rotation_deg=11.0))
    table = microlens_table(o)
    a = o.focus_distance
    b = float(o.image_distance(a))
    P = np.array([0.6e-3, 0.25e-3, a])
    img = render_point_source(mi, o, P)
    proj = project_camera(o, table, P[None])
    k = proj.lens_id[proj.unclipped]
    assert len(k) >= 2
    meas = np.array([centroid(img, *pos) for pos in proj.position_px[proj.unclipped]])
    np.testing.assert_allclose(meas, proj.position_px[proj.unclipped], atol=0.1)
    beta_m = o.l_m / float(o.S_v_of(a))
    for n in range(1, len(k)):
        dM = table.centre_px[k[n]] - table.centre_px[k[0]]
        np.testing.assert_allclose(meas[n] - meas[0], dM * (1 + beta_m), atol=0.15)
    assert b > 0


def white_image(mi, o, spp, seed=3):
    sensor = mi.load_dict(sensor_dict(mi, o))
    return sensor.render_white(spp, seed)


def white_centroids(w, o, table):
    """Calibration paper eqs. (1)–(2) on a white image: binarise at 0.8 of the plateau, intensity-weighted centroid
    (u, v) [px] of each micro-image not cut by the sensor edge (nor a noise speck), and the row of the microlens
    table whose written micro-image centre is nearest."""
    level = np.median(w[w > 0.5 * w.max()])
    lab, _ = ndimage.label(w > 0.8 * level)
    rows, cols = w.shape
    area = math.pi * (o.p * (1 + o.l_m / o.L) / o.pixel_pitch / 2) ** 2
    cents = []
    for idx, sl in enumerate(ndimage.find_objects(lab)):
        inside = lab[sl] == idx + 1
        if (
            sl[0].start < 2
            or sl[1].start < 2
            or sl[0].stop > rows - 2
            or sl[1].stop > cols - 2
            or inside.sum() < 0.2 * area
        ):
            continue
        vv, uu = np.mgrid[sl]
        I = w[sl] * inside
        cents.append([(uu * I).sum() / I.sum(), (vv * I).sum() / I.sum()])
    cents = np.array(cents)
    nearest = np.array([np.hypot(*(table.micro_image_centre_px - c).T).argmin() for c in cents], int)
    return cents, nearest


def test_white_image_is_the_same_with_blocks_launched_together(mi, monkeypatch):
    """render_white's sampling blocks (seeded one by one) launched one at a time or eight together: the same
    image bit for bit (11 blocks of 7 rows at block_lanes = 7 x 160 x 4, the last of 2)."""
    from pyrosynth.sim.mitsuba import sampling

    o = PlenopticOptics(**dict(HEX_PENTAGON, resolution=(160, 72)))
    sensor = mi.load_dict(sensor_dict(mi, o))
    images = []
    for k in (1, 8):
        monkeypatch.setattr(sampling, "LAUNCH_BLOCKS", k)
        images.append(sensor.render_white(4, 3, block_lanes=7 * 160 * 4))
    assert images[0].max() > 0
    np.testing.assert_array_equal(images[0], images[1])


def test_white_image_centroids_are_the_written_micro_image_centres(mi):
    """Calibration paper eqs. (1)–(2): binarise the white image, take intensity-weighted centroids of the
    micro-images; they match ``micro_image_centre_px`` within 0.2 px (not the lens centres, off axis)."""
    # the pentagonal stop leaves gaps between micro-images (a round matched stop on a hexagonal MLA does not)
    o = PlenopticOptics(**dict(HEX_PENTAGON, resolution=(448, 320), mla_rotation_deg=4.0))
    table = microlens_table(o)
    w = white_image(mi, o, spp=512)
    cents, k = white_centroids(w, o, table)
    err_image = np.hypot(*(cents - table.micro_image_centre_px[k]).T)
    err_lens = np.hypot(*(cents - table.centre_px[k]).T)
    assert len(err_image) > 30
    assert err_image.max() < 0.2  # the issue's bound; observed max ~0.15 px (MC noise, cos⁴ asymmetry)
    assert err_lens.max() > 1.0  # the lens centres sit (1 + l_m/L) closer to the axis: > 1 px at the edge here


def test_crosstalk_appears_when_f_numbers_do_not_match(mi):
    """f/1.4 with F/2.8 microlenses (the light-field paper's numbers): micro-images overlap; matched: they do not."""
    matched = PlenopticOptics(**dict(HEX_PENTAGON, resolution=(256, 192)))
    with pytest.warns(FNumberMismatchWarning):
        wide = PlenopticOptics(**dict(HEX_PENTAGON, resolution=(256, 192), D=35e-3 / 1.4))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FNumberMismatchWarning)
        w_wide = white_image(mi, wide, spp=64)
    w_matched = white_image(mi, matched, spp=64)
    assert (w_matched > 1.3).mean() < 1e-3  # a lone micro-image gives <= 1 (noise at 64 spp aside)
    assert (w_wide > 1.3).mean() > 0.1  # two lenses light the same pixels
    proj = project_camera(wide, microlens_table(wide), np.array([[0.1e-3, 0.05e-3, 0.3]]))
    assert not proj.in_own_micro_image.all()  # image points landing in a neighbour's micro-image


def test_render_scene_writes_plenoptic_ground_truth(tmp_path):
    """End to end: files, depth of a plate at a known distance, virtual depth, principal rays, white, preview."""
    from pyrosynth.sim.io.exr import read_exr
    from pyrosynth.sim.mitsuba.scene import parse_scene
    from pyrosynth.validation.jobs.render import render_scene

    doc = {
        "name": "gt",
        "seed": 3,
        "render": {"spp": 4},
        "camera": [
            {
                "name": "lf",
                "model": "plenoptic",
                "preset": "raytrix_r8_like",
                "resolution": [192, 144],
                "position": [0.0, -0.3, 0.01],
                "look_at": [0.0, 0.0, 0.01],
                "up": [0.0, 0.0, 1.0],
            }
        ],
        "plate": [
            {
                "name": "p",
                "center": [0.0, 0.0, 0.01],
                "size": [0.1, 0.1],
                "normal": [0.0, -1.0, 0.0],
                "temperature": 1200.0,
                "material": {"type": "grey", "emissivity": 1.0},
            }
        ],
    }
    scene = parse_scene(doc)
    out = render_scene(scene, tmp_path / "o")
    folder = tmp_path / "o" / "lf"
    manifest = json.loads((tmp_path / "o" / "manifest.json").read_text())
    for f in (
        "radiance.exr",
        "camera.json",
        "microlenses.npz",
        "principal_rays.exr",
        "depth.exr",
        "white.exr",
        "preview.png",
    ):
        assert (folder / f).exists() and f"lf/{f}" in manifest["files"]
    cam = scene.cameras[0]
    o = cam.optics
    rays, meta = read_exr(folder / "principal_rays.exr")
    valid = rays["valid"] == 1
    assert 0.3 < valid.mean() < 1.0 and meta["frame"] == "world"
    depth, _ = read_exr(folder / "depth.exr")
    np.testing.assert_allclose(depth["depth"][valid], 0.3, rtol=1e-5)  # the plate, perpendicular at 0.3 m; float32
    np.testing.assert_allclose(depth["virtual_depth"][valid], float(o.S_v_of(0.3)) / o.l_m, rtol=1e-4)
    assert np.all(np.isinf(depth["depth"][~valid]))
    # origins on the main-lens plane, directions towards the plate
    O = np.stack([rays[f"origin.{c}"][valid] for c in "XYZ"], axis=1)
    D = np.stack([rays[f"direction.{c}"][valid] for c in "XYZ"], axis=1)
    np.testing.assert_allclose(cam.world_to_camera(O)[:, 2], 0.0, atol=1e-7)
    assert np.all(D[:, 1] > 0.99)
    # the principal ray of a pixel hits the plate where project() sees the hit point through that pixel's lens
    hit = O + D * depth["distance"][valid][:, None]
    ids = rays["lens_id"][valid]
    pick = np.arange(0, len(hit), max(1, len(hit) // 50))
    proj = cam.project(hit[pick])
    vv, uu = np.nonzero(valid)
    for n, p in enumerate(pick):
        sel = (proj.point_index == n) & (proj.lens_id == ids[p])
        np.testing.assert_allclose(proj.position_px[sel][0], [uu[p], vv[p]], atol=2e-3)  # float32 origins
    table = np.load(folder / "microlenses.npz")
    np.testing.assert_allclose(table["micro_image_centre_px"], cam.microlens_table().micro_image_centre_px)
    white, _ = read_exr(folder / "white.exr")
    radiance, meta = read_exr(folder / "radiance.exr")
    assert meta["quantity"] == "irradiance-equivalent band radiance"
    B = float(cam.bands["R"].band_radiance(1200.0))
    assert radiance["R"].mean() == pytest.approx(B * white["white"].mean(), rel=0.02)  # two MC estimates, 4 spp
    png = (folder / "preview.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and int.from_bytes(png[16:20], "big") == 192
    assert out["lf"] == folder / "radiance.exr"
    # the camera-only files a dataset stores once are the files a render writes, byte for byte
    from pyrosynth.sim.plenoptic.products import write_camera_geometry

    shared = tmp_path / "shared"
    shared.mkdir()
    assert write_camera_geometry(cam, shared) == ["microlenses.npz", "principal_rays.exr"]
    for f in ("microlenses.npz", "principal_rays.exr"):
        assert (shared / f).read_bytes() == (folder / f).read_bytes(), f


def test_three_lens_types_image_a_point_where_project_says(mi):
    """The raytrix_r8_like MLA (three focal lengths 0.42/0.56/0.35 mm, pentagonal stop): spots of a point source at
    three depths sit where project() puts them for every lens type — no type is offset (mean over ~30 spots each
    within 0.1 px; observed <= 0.05 px at 256 spp) — and the sharp spots of the 0.35 mm type, in focus at these
    depths, each within 0.1 px (observed 0.08 px).  The blurred spots of the other types scatter more (0.2-0.5 px:
    their blur discs, up to 11 px, reach the micro-image edge and the neighbours' spots)."""
    from pyrosynth.sim.plenoptic.optics import preset_parameters

    o = PlenopticOptics(**{**preset_parameters("raytrix_r8_like"), "resolution": (384, 320)})
    table = microlens_table(o)
    offsets: dict[int, list] = {0: [], 1: [], 2: []}
    for P in ([0.2e-3, 0.1e-3, 0.26], [-0.3e-3, 0.2e-3, 0.24], [0.1e-3, -0.25e-3, 0.22]):
        P = np.array(P)
        img = render_point_source(mi, o, P, spp=256)
        proj = project_camera(o, table, P[None])
        for k, pos in zip(proj.lens_id[proj.unclipped], proj.position_px[proj.unclipped]):
            offsets[int(table.lens_type[k])].append(centroid(img, *pos, r=14.0) - pos)
    for t, v in offsets.items():
        v = np.array(v)
        assert len(v) >= 20, t
        assert np.hypot(*v.mean(axis=0)) < 0.1, (t, v.mean(axis=0))
    sharp = np.array(offsets[int(np.argmin(o.f_MLA))])
    assert np.hypot(*sharp.T).max() < 0.1


@pytest.mark.parametrize("sides", [5, 0])
def test_r8_white_centroids_sit_on_the_written_centres_when_micro_images_do_not_overlap(mi, sides):
    """The three-type R8 MLA with its stop closed to 85 % (gaps between micro-images): eqs. (1)–(2) centroids sit on
    ``micro_image_centre_px`` within the issue's 0.2 px (observed max 0.19–0.20 px, median 0.06–0.08 px at 256 spp),
    with no offset per lens type (observed <= 0.03 px), pentagonal or round stop.  At the matched aperture the
    blurred micro-image edges overlap their neighbours', and the pentagon's vertex-versus-edge asymmetry along v
    turns that overlap into a per-type offset of up to 0.12 px (test_presets: the white_plate preset)."""
    from pyrosynth.sim.plenoptic.optics import preset_parameters

    base = PlenopticOptics(**{**preset_parameters("raytrix_r8_like"), "resolution": (384, 288)})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FNumberMismatchWarning)
        o = PlenopticOptics(
            **{
                **preset_parameters("raytrix_r8_like"),
                "resolution": (384, 288),
                "main_aperture_sides": sides,
                "D": 0.85 * base.D,
            }
        )
    table = microlens_table(o)
    cents, k = white_centroids(white_image(mi, o, spp=256), o, table)
    offsets, types = cents - table.micro_image_centre_px[k], table.lens_type[k]
    assert len(offsets) > 40 and set(types) == {0, 1, 2}
    assert np.hypot(*offsets.T).max() < 0.2
    for t in range(3):
        assert np.hypot(*offsets[types == t].mean(axis=0)) < 0.06


def test_in_order_ahead_keeps_the_order_and_bounds_what_waits(monkeypatch):
    """Results come back in the items' order however long each takes, with at most ``cpu_threads()`` computed ahead."""
    import threading
    import time

    from pyrosynth.sim.plenoptic import products

    monkeypatch.setattr(products, "cpu_threads", lambda: 3)
    lock, running, peak, started = threading.Lock(), [0], [0], [0]

    def f(k):
        with lock:
            running[0] += 1
            started[0] += 1
            peak[0] = max(peak[0], running[0])
        time.sleep(0.002 * ((7 * k) % 5))  # later items often finish first
        with lock:
            running[0] -= 1
        return k * k

    got, ahead = [], 0
    for r in products._in_order_ahead(f, list(range(20))):
        time.sleep(0.003)  # a slow consumer: the workers must not run further ahead than 3
        with lock:
            ahead = max(ahead, started[0] - len(got))
        got.append(r)
    assert got == [k * k for k in range(20)]
    assert 1 < peak[0] <= 3 and ahead <= 3, (peak, ahead)
    monkeypatch.setattr(products, "cpu_threads", lambda: 64)  # many cores: still at most _AHEAD blocks at once
    started[0], peak[0] = 0, 0
    assert list(products._in_order_ahead(f, list(range(12)))) == [k * k for k in range(12)]
    assert peak[0] <= products._AHEAD
    monkeypatch.setattr(products, "cpu_threads", lambda: 1)
    assert list(products._in_order_ahead(f, [2, 1])) == [4, 1]  # one thread: inline


def test_render_products_are_the_same_bytes_with_one_thread_and_two(tmp_path, mi, monkeypatch):
    """The overlapped products (principal rays ahead in worker threads, the preview and the radiance file in the
    background) write the same files as the one-thread path: a flame, a plenoptic camera with a sensor, blocks of
    a few rows."""
    from pyrosynth.scenes.resources import preset_path
    from pyrosynth.sim.mitsuba import variant
    from pyrosynth.sim.mitsuba.scene import load_scene
    from pyrosynth.sim.plenoptic import products
    from pyrosynth.validation.jobs.render import render_scene

    monkeypatch.setattr(products, "_TRACE_BLOCK_PIXELS", 4096)  # ~20 blocks of rows
    scene = load_scene(preset_path("ethylene_lightfield")).with_overrides(spp=1, resolution_scale=0.05)
    digests = {}
    for threads in (1, 2):  # the threads the products may use, whatever the machine has
        monkeypatch.setattr(products, "cpu_threads", lambda n=threads: n)
        monkeypatch.setattr(variant, "cpu_threads", lambda n=threads: n)  # render_scene's background writer
        out = render_scene(scene, tmp_path / f"t{threads}", timestamp=False)
        digests[threads] = json.loads(out["manifest"].read_text())["files"]
    assert "lightfield_rgb/los_truth.exr" in digests[1] and "lightfield_rgb/preview.png" in digests[1]
    assert digests[1] == digests[2]
