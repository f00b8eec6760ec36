"""Every preset renders at low resolution and its ground truth round-trips; the calibration presets
also match closed forms (cavity: ε_eff ∫ S B dλ; white plate: ρ/π E cos θ ∫ S s dλ, and its micro-image
centroids are the written micro-image centres; checkerboard: the squares land where the plenoptic
camera's ``project`` puts the recorded corners' square centres); the plenoptic presets are focused on
their subject and their exposures neither saturate nor drown in read noise.

Plenoptic cameras render in the fast tests as a central crop of their sensor (:data:`PLENOPTIC_CROP`,
their own pixel pitch, so micro-images are the full-resolution ones); ``--resolution-scale`` keeps the
sensor's size and enlarges the pixels, which at 0.06 leaves under 3 px per micro-image
(``test_plenoptic_presets_render_with_resolution_scale``)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, ndimage

from pyrosynth.scenes.fields import GridField
from pyrosynth.scenes.ground_truth import read_ground_truth
from pyrosynth.scenes.resources import shipped_path
from pyrosynth.sim.io.exr import read_exr
from pyrosynth.sim.mitsuba.scene import SceneSeries, load_scene
from pyrosynth.sim.physics.light_spectra import spectral_density
from pyrosynth.validation.jobs.render import render_scene, render_series, sha256_file

PRESETS = shipped_path("pyrosynth.scenes", "presets")
NEW = [
    "candle_lightfield",
    "ethylene_lightfield",
    "blackbody_calibration",
    "white_plate",
    "checkerboard_poses",
    "plates_stereo_nir",
    "speckle_plates",
    "plates_stereo_3d",
]


PLENOPTIC = ["candle_lightfield", "ethylene_lightfield", "blackbody_calibration", "white_plate", "checkerboard_poses"]
#: Central crop [cols, rows] of a plenoptic sensor in the fast tests [px] (R8: ~4 x 3 micro-images of 45 px; R29:
#: ~21 x 16 of 9 px).
PLENOPTIC_CROP = (192, 144)


def small(scene, scale: float, crop: tuple[int, int] | None):
    """``scene`` (or every member of a series) with plenoptic cameras cropped to ``crop`` (if given) and the
    other cameras scaled by ``scale``."""

    def camera(c):
        if crop is not None and c.model == "plenoptic":
            return c.cropped(crop)
        return c.scaled(scale) if scale != 1.0 else c

    def shrink(sc):
        return replace(sc, cameras=tuple(camera(c) for c in sc.cameras))

    if isinstance(scene, SceneSeries):
        return replace(scene, members=tuple((lab, vals, shrink(sc)) for lab, vals, sc in scene.members))
    return shrink(scene)


def render_preset(
    name: str, out: Path, scale: float = 0.06, spp: int | None = 1, crop: tuple[int, int] | None = PLENOPTIC_CROP
):
    scene = small(load_scene(PRESETS / f"{name}.toml").with_overrides(spp=spp), scale, crop)
    if isinstance(scene, SceneSeries):
        render_series(scene, out)
        return scene, [(label, sc, out / label) for label, _, sc in scene.members]
    render_scene(scene, out)
    return scene, [(None, scene, out)]


def check_ground_truth(scene, folder: Path) -> dict:
    gt = read_ground_truth(folder / "ground_truth")
    world = scene.world
    assert [p["name"] for p in gt["plates"]] == [p.name for p in world.plates]
    for p, rec in zip(world.plates, gt["plates"]):
        assert rec["temperature_K"] == p.temperature and rec["normal"] == list(p.normal)
        assert rec["material"] == json.loads(json.dumps(p.material.to_dict()))
    for v in world.volumes:
        if isinstance(v, GridField):
            got = gt["fields"][v.name]
            np.testing.assert_allclose(got.temperature, v.temperature, rtol=6e-8)  # float32 storage
            np.testing.assert_allclose(got.absorption, v.absorption, rtol=6e-8)
            assert got.bounds_min == v.bounds_min and got.bounds_max == v.bounds_max
    for t in world.targets:
        rec = next(r for r in gt["targets"] if r["name"] == t.name)
        assert rec["temperature_K"] == t.temperature
        if t.kind == "checkerboard":
            np.testing.assert_array_equal(gt["corners"][t.name], t.corner_positions())
    assert [light["name"] for light in gt["lights"]] == [light.name for light in world.lights]
    for cam in scene.cameras:
        assert set(gt["cameras"][cam.name]["objects"]) == {o.name for o in (*world.plates, *world.targets)}
    manifest = json.loads((folder / "manifest.json").read_text())
    gt_files = [f for f in manifest["files"] if f.startswith("ground_truth/")]
    assert "ground_truth/world.json" in gt_files
    for f in gt_files:
        assert sha256_file(folder / f) == manifest["files"][f]
    return gt


@pytest.mark.parametrize("name", NEW)
def test_preset_renders_and_its_ground_truth_round_trips(tmp_path, name):
    scene, members = render_preset(name, tmp_path / name)
    if isinstance(scene, SceneSeries):
        series = json.loads((tmp_path / name / "series.json").read_text())
        assert [m["label"] for m in series["series"]["members"]] == [m[0] for m in members]
    for _label, sc, folder in members:
        check_ground_truth(sc, folder)
        for cam in sc.cameras:
            channels, meta = read_exr(folder / cam.name / "radiance.exr")
            for img in channels.values():
                assert img.shape == (cam.resolution[1], cam.resolution[0]) and np.all(np.isfinite(img))
                assert img.min() >= 0
            assert max(float(img.max()) for img in channels.values()) > 0
            if cam.model == "plenoptic":
                raw, hdr = read_exr(folder / cam.name / "raw.exr")
                assert raw["raw"].dtype == np.uint32 and raw["raw"].shape == (cam.resolution[1], cam.resolution[0])
                assert (
                    hdr["sensor"]["f_number"] == cam.optics.equivalent_f_number
                    and raw["raw"].max() <= cam.sensor.adc_max
                )


def flat_field_radiance(folder: Path, band: str) -> float:
    """Band radiance [W m⁻² sr⁻¹] of a uniform scene filling a plenoptic camera's view: Σ pixel values / Σ white-image
    values (``white.exr``: pixel values per unit radiance).  Both sums run over every pixel: selecting pixels on the
    noisy white image would bias the ratio."""
    img = read_exr(folder / "radiance.exr")[0][band].astype(float)
    white = read_exr(folder / "white.exr")[0]["white"].astype(float)
    return float(img.sum() / white.sum())


#: (preset, what must be well exposed): the NIR presets image through the stereo NIR rig with InGaAs sensors.
NIR_RIG_PRESETS = ["plates_stereo_nir", "speckle_plates", "checkerboard_poses", "plates_stereo_3d"]


@pytest.mark.parametrize("name", NIR_RIG_PRESETS)
def test_nir_presets_image_through_the_rig_with_sensible_exposure(tmp_path, name):
    """The rig's raw frames: nothing clipped, and what the cameras look at far above the noise floor
    (series: the first and last members, e.g. the plates at 0° and 80°)."""
    scene = load_scene(PRESETS / f"{name}.toml").with_overrides(resolution_scale=0.25, spp=1)
    if isinstance(scene, SceneSeries):
        members = [(label, sc) for label, _, sc in (scene.members[0], scene.members[-1])]
    else:
        members = [(None, scene)]
    for label, sc in members:
        folder = tmp_path / str(label)
        render_scene(sc, folder)
        rig = [c for c in sc.cameras if getattr(c, "rig", None) is not None]
        assert [c.name for c in rig] == ["nir_left", "nir_right"] and all(c.model == "opencv" for c in rig)
        for cam in rig:
            s = cam.sensor
            assert s is not None and s.name == "ingaas_xeva_like"
            raw = read_exr(folder / cam.name / "raw.exr")[0]["NIR"].astype(float)
            good = read_exr(folder / cam.name / "sensor_truth.exr")[0]["defect"] == 0
            seen = np.isfinite(read_exr(folder / cam.name / "ground_truth.exr")[0]["depth"]) & good
            # no saturation: every working pixel below the full-well level (ADC range: 14 bit, 16383 DN)
            assert raw[good].max() < s.offset + s.gain * s.full_well, (label, cam.name)
            # signal well above noise: the mean net signal over the surfaces in view is > 50x the read
            # noise K·σ_read = 23 DN (measured at full resolution: 2.9k-6.5k DN above the 400 DN offset)
            assert raw[seen].mean() - s.offset > 50 * s.gain * s.read_noise, (label, cam.name)


def test_blackbody_calibration_shows_the_cavity_radiance(tmp_path):
    """The aperture fills the cropped view: radiance = ε_eff ∫ S B dλ times the white image."""
    scene, members = render_preset("blackbody_calibration", tmp_path / "bb", spp=4)
    setpoints = []
    for _label, sc, folder in members:
        cavity = sc.world.targets[0]
        setpoints.append(cavity.setpoint_degC)
        cam = sc.cameras[0]
        for ch in cam.bands.channels:
            exact = cavity.emissivity * float(ch.band_radiance(cavity.temperature))
            # two independent Monte Carlo estimates (render and white image) over ~2e4 pixels x 4 spp: observed
            # < 0.2 %; float32 and the 8-node quadrature are far below
            assert flat_field_radiance(folder / cam.name, ch.name) == pytest.approx(exact, rel=1e-2)
    assert setpoints == [800.0, 850.0, 900.0, 950.0, 1000.0]


def lambertian_radiance(sc, ch) -> float:
    """ρ/π E cos θ ∫ S s dλ + ε ∫ S B dλ of the white plate in band ``ch`` (scipy quadrature) [W m⁻² sr⁻¹]."""
    plate, lamp = sc.world.plates[0], sc.world.lights[0]
    cos_i = -float(np.dot(lamp.direction, plate.normal))
    rho = 1 - plate.material.emissivity
    lam = ch.wavelength
    g = lambda x: spectral_density(lamp.spectrum, x) * np.interp(x, lam, ch.response, left=0, right=0)
    band = sum(integrate.quad(g, a, b, epsrel=1e-12)[0] for a, b in zip(lam[:-1], lam[1:]))
    emitted = plate.material.emissivity * float(ch.band_radiance(plate.temperature))
    return rho / math.pi * lamp.irradiance * cos_i * band + emitted


def test_white_plate_is_the_lambertian_closed_form(tmp_path):
    scene, [(_, sc, folder)] = render_preset("white_plate", tmp_path / "w", spp=4)
    for ch in sc.cameras[0].bands.channels:
        # two Monte Carlo estimates (render, white image), ~2e4 pixels x 4 spp: observed < 0.2 %
        assert flat_field_radiance(folder / "raytrix_rgb", ch.name) == pytest.approx(
            lambertian_radiance(sc, ch), rel=1e-2
        )


def micro_image_centroids(w: np.ndarray, level: float, min_area_px: float) -> list[np.ndarray]:
    """Calibration paper eqs. (1)–(2): binarise at 0.8 × ``level``, intensity-weighted centroid (u, v) [px] of each
    micro-image not cut by the image border (and larger than ``min_area_px``)."""
    lab, _ = ndimage.label(w > 0.8 * level)
    rows, cols = w.shape
    out = []
    for idx, sl in enumerate(ndimage.find_objects(lab)):
        inside = lab[sl] == idx + 1
        cut = sl[0].start < 2 or sl[1].start < 2 or sl[0].stop > rows - 2 or sl[1].stop > cols - 2
        if cut or inside.sum() < min_area_px:
            continue
        vv, uu = np.mgrid[sl]
        I = w[sl] * inside
        out.append(np.array([(uu * I).sum(), (vv * I).sum()]) / I.sum())
    return out


def test_white_plate_gives_a_white_image(tmp_path):
    """The preset's raw radiance is a white image: the micro-image centroids of eqs. (1)–(2) (binarised at 0.8 of
    the plateau, intensity-weighted) sit on ``microlenses.npz``'s ``micro_image_centre_px`` (central crop: near the
    axis, where the cos⁴ drift towards the lens centres is ~0.01 px)."""
    scene, [(_, sc, folder)] = render_preset("white_plate", tmp_path / "w", spp=64, crop=(384, 288))
    o = sc.cameras[0].optics
    img = read_exr(folder / "raytrix_rgb" / "radiance.exr")[0]["G"].astype(float)
    table = np.load(folder / "raytrix_rgb" / "microlenses.npz")
    area = math.pi * (o.p * (1 + o.l_m / o.L) / o.pixel_pitch / 2) ** 2
    cents = micro_image_centroids(img, np.median(img[img > 0.5 * img.max()]), 0.2 * area)
    err = np.array([np.hypot(*(table["micro_image_centre_px"] - c).T).min() for c in cents])
    assert len(err) >= 40
    # the 0.2 px holds for the typical micro-image (median observed 0.13 px at 64 spp, 0.09 px at 4096 spp);
    # the worst of the ~53 is ~0.3 px at 64 spp and still 0.15-0.25 px at 4096 spp: at the matched aperture the
    # micro-image edges, blurred by d/2 |l_m/f - 1| (up to 11 px for the f = 0.56 mm type), overlap the neighbours',
    # and the pentagonal stop's vertex-versus-edge asymmetry along v makes that overlap a per-type offset (type 0:
    # +0.12 px in v).  With the stop closed to 85 % (no overlap) the offsets vanish and every centroid is within
    # 0.2 px (test_plenoptic_render: test_r8_white_centroids_sit_on_the_written_centres_...), so the bias is the
    # estimator's on overlapping micro-images, not the written centres'; point spots show no per-type offset either
    assert np.median(err) < 0.2
    assert err.max() < 0.5


def test_checkerboard_squares_land_where_the_camera_projects_them(tmp_path):
    """The plenoptic camera's ``project`` (NumPy thin-lens model, independent of the renderer's sampling) of the
    square centres between the recorded corners: in the fronto-parallel pose every black square's image points
    are darker (flat-fielded by the white image) than every white square's."""
    scene, members = render_preset("checkerboard_poses", tmp_path / "cb", spp=4, crop=(384, 288))
    label, sc, folder = members[0]
    board = sc.world.targets[0]
    cam = next(c for c in sc.cameras if c.name == "rgb")
    o = cam.optics
    img = read_exr(folder / "rgb" / "radiance.exr")[0]["G"].astype(float)
    white = read_exr(folder / "rgb" / "white.exr")[0]["white"].astype(float)
    gt = read_ground_truth(folder / "ground_truth")
    cols, rows = board.inner_corners
    grid = gt["corners"]["board"].reshape(rows, cols, 3)
    s = board.square_size
    F = board.frame()
    centres, colours = [], []
    for j in range(rows - 1):
        for i in range(cols - 1):
            centres.append(grid[j, i] + 0.5 * s * F[:, 0] - 0.5 * s * F[:, 1])  # square between corner rows j, j+1
            colours.append("black" if (i + 1 + j + 1) % 2 == 0 else "white")  # square (i + 1, j + 1) from the top left
    table = cam.microlens_table()
    proj = cam.project(np.array(centres), table)
    radius_px = o.p * (1 + o.l_m / o.L) / o.pixel_pitch / 2
    values = {"black": [], "white": []}
    for k in range(len(proj)):
        u, v = proj.position_px[k]
        c = table.micro_image_centre_px[proj.lens_id[k]]
        if not (proj.in_own_micro_image[k] and proj.unclipped[k] and np.hypot(u - c[0], v - c[1]) < 0.5 * radius_px):
            continue  # keep image points well inside their micro-image (no vignetting, no crosstalk)
        r, q = int(round(v)), int(round(u))
        values[colours[proj.point_index[k]]].append(img[r, q] / white[r, q])
    assert min(len(values["black"]), len(values["white"])) >= 10
    # ink reflects 0.05, paper 0.80 (a 16x contrast); the spots sit ~9 px (0.5 squares) from any edge of their square
    assert max(values["black"]) < 0.5 * min(values["white"])


def subject_distance(sc, cam) -> float:
    """Distance [m] along the optical axis from the main lens to the centre of what the preset looks at
    (its flame's grid, or its target, or its plate)."""
    w = sc.world
    axis = np.subtract(cam.look_at, cam.position)
    axis = axis / np.linalg.norm(axis)
    if w.volumes:
        v = w.volumes[0]
        centre = 0.5 * (np.array(v.bounds_min) + np.array(v.bounds_max))
    else:
        centre = np.array((w.targets or w.plates)[0].center)
    return float(np.dot(centre - np.array(cam.position), axis))


@pytest.mark.parametrize("name", PLENOPTIC)
def test_plenoptic_presets_are_focused_on_their_subject(name):
    """The subject lies in the camera's focused range: between the sharp planes of its lens types (three for the
    R8), or within 1 % of the one sharp plane (R29); and the image-side f-numbers are matched (no warning)."""
    scene = load_scene(PRESETS / f"{name}.toml")
    sc = scene.members[0][2] if isinstance(scene, SceneSeries) else scene
    cam = next(c for c in sc.cameras if c.model == "plenoptic")
    planes = [t["object_distance_in_focus"] for t in cam.optics.derived_dict()["lens_types"]]
    a = subject_distance(sc, cam)
    if len(planes) == 1:
        assert a == pytest.approx(planes[0], rel=1e-2)
    else:
        assert min(planes) <= a <= max(planes)
    assert cam.optics.derived_dict()["f_numbers_matched"]
    assert cam.sensor is not None and cam.sensor.f_number == cam.optics.equivalent_f_number


def test_cavity_exposure_leaves_headroom():
    """The hottest set-point cannot saturate: the brightest a pixel of a plenoptic camera can be is τ B (a pixel on
    a microlens axis, README), so its charge is at most electrons_per_band_radiance × ε_eff B(1000 °C)."""
    scene = load_scene(PRESETS / "blackbody_calibration.toml")
    _, _, sc = scene.members[-1]
    cam, cavity = sc.cameras[0], sc.world.targets[0]
    s = cam.sensor
    B = np.array([cavity.emissivity * float(ch.band_radiance(cavity.temperature)) for ch in cam.bands.channels])
    electrons = s.electrons_per_band_radiance(cam.bands) * cam.optics.transmittance * B
    assert cavity.setpoint_degC == 1000.0 and electrons.max() < 0.5 * s.full_well
    assert s.offset + s.gain * electrons.max() < 0.5 * s.adc_max


def test_plenoptic_presets_render_with_resolution_scale(tmp_path):
    """``--resolution-scale`` on a plenoptic preset: the same sensor area with larger pixels renders, and the
    sensor keeps its full-resolution pixel (preview frames read the full-resolution DN levels)."""
    scene, [(_, sc, folder)] = render_preset("candle_lightfield", tmp_path / "c", scale=0.03, crop=None)
    cam = sc.cameras[0]
    assert cam.resolution == (115, 65) and cam.sensor.pixel_pitch == 2.24e-6
    raw, hdr = read_exr(folder / "raytrix_rgb" / "raw.exr")
    assert raw["raw"].shape == (65, 115) and hdr["bayer"] == "RGGB"
    rad = read_exr(folder / "raytrix_rgb" / "radiance.exr")[0]["R"]
    assert rad.max() > 0


@pytest.mark.slow
@pytest.mark.parametrize("name", NEW)
def test_preset_renders_at_full_resolution(tmp_path, name):
    """The presets as written (full resolution, their spp): finite, non-negative, ground truth intact; the plenoptic
    cameras' raw frames have no saturated pixel and (but for the cavity below 1000 °C: dim at the paper's 0.3 ms) a
    bright part whose mean net R signal is > 10x the read noise."""
    scene, members = render_preset(name, tmp_path / name, scale=1.0, spp=None, crop=None)
    for _label, sc, folder in members:
        check_ground_truth(sc, folder)
        for cam in sc.cameras:
            channels = read_exr(folder / cam.name / "radiance.exr")[0]
            for img in channels.values():
                assert np.all(np.isfinite(img)) and img.min() >= 0 and img.max() > 0
            if cam.model == "plenoptic":
                s = cam.sensor
                dn = read_exr(folder / cam.name / "raw.exr")[0]["raw"].astype(float)
                good = read_exr(folder / cam.name / "sensor_truth.exr")[0]["defect"] == 0
                assert dn[good].max() < s.adc_max  # stuck pixels aside, nothing saturates
                R = channels["R"][0::2, 0::2]  # the RGGB mosaic's R sites
                bright = (R > 0.05 * R.max()) & good[0::2, 0::2]
                net = dn[0::2, 0::2][bright].mean() - s.offset
                if name != "blackbody_calibration" or sc.world.targets[0].setpoint_degC == 1000.0:  # 950 °C: ~6x
                    assert net > 10 * s.read_noise * s.gain
