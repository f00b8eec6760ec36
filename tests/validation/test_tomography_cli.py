"""``pyrosynth recon tomography`` on a tiny rendered case: the candle through a 160 x 112 px window of the R8-like
plenoptic camera (2 spp), a blackbody session through the same window (8 spp: its flat field must not be
Monte Carlo noise), and a plenoptic_calibration.json of the true
optics (the calibration's own accuracy is issue 14's; here it is a given).

Oracles: the noise-free band radiance the renderer wrote next to each shot (``radiance.exr``, ground truth the
command never reads) flat-fielded by the blackbody's, against the command's DN -> radiance step; the file layout of
TOMO_API.md; bad input exits 2 with one line and writes nothing.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from _cli import run_cli

BOUNDS = "--bounds=-0.0018,-0.0012,0.294,0.0018,0.0012,0.306"


@pytest.fixture(scope="module")
def lab(tmp_path_factory) -> Path:
    from pyrosynth.sim.plenoptic.geometry import microlens_table
    from pyrosynth.validation.cases.harness import build, load_doc, with_cameras
    from pyrosynth.validation.sessions.plenoptic import exposure_for_level
    from pyrosynth.validation.sessions.recipes import Session, Shot, flat_blackbody_scene, record_session

    out = tmp_path_factory.mktemp("tomo_lab")
    doc, base = load_doc("preset:candle_lightfield")
    doc = with_cameras(doc, [doc["camera"][0]], {"spp": 2})
    scene = build(doc, base)
    cam = scene.cameras[0].cropped((160, 112))
    scene = replace(scene, cameras=(cam,))
    t = cam.sensor.integration_time
    dark = Shot(label="dark", integration_time=t, frames=2, dark=True)
    flame = Session(
        name="flame", scene=scene, shots=(Shot(label="flame", integration_time=t), dark), surface_truth=False
    )
    record_session(flame, out / "flame")
    bb = flat_blackbody_scene((cam,), distance=0.3, size=0.2, temperature=1273.15, spp=8)
    # the lab exposes the blackbody near full scale (its own integration time) and averages frames: the flat
    # field's noise enters every pixel's radiance
    t_bb = exposure_for_level(cam, [c.band_radiance(1273.15) for c in cam.bands.channels], 0.7)
    hot = Shot(label="T1273K", integration_time=t_bb, frames=4, plate_temperatures=(("blackbody", 1273.15),))
    dark_bb = Shot(label="dark", integration_time=t_bb, frames=4, dark=True)
    record_session(Session(name="blackbody", scene=bb, shots=(hot, dark_bb), surface_truth=False), out / "blackbody")
    # a set-point series for the band-shift fit: four temperatures, each exposed near full scale (as a lab does;
    # at one exposure the coolest G set-point would hold ~2 % of the hottest's signal), a dark per exposure
    series = []
    for T in (1073.15, 1143.15, 1208.15, 1273.15):
        t_T = exposure_for_level(cam, [c.band_radiance(T) for c in cam.bands.channels], 0.7)
        series += [
            Shot(label=f"T{T:.0f}K", integration_time=t_T, frames=4, plate_temperatures=(("blackbody", T),)),
            Shot(label=f"dark{T:.0f}K", integration_time=t_T, frames=4, dark=True),
        ]
    record_session(
        Session(name="blackbody", scene=bb, shots=tuple(series), surface_truth=False), out / "blackbody_series"
    )
    o = cam.optics
    table = microlens_table(o)
    rec = {
        "camera": cam.name,
        "parameters": {
            "f": {"value": o.f_main},
            "L": {"value": o.L},
            "l_m": {"value": o.l_m},
            "u0": {"value": o.principal_point_px[0]},
            "v0": {"value": o.principal_point_px[1]},
            "micro_image_pitch": {"value": o.p * (1 + o.l_m / o.L) / o.pixel_pitch},
        },
        "micro_image_centres_px": table.micro_image_centre_px.tolist(),
        "lens_type": table.lens_type.tolist(),
        "micro_image_radius_px": o.D * o.l_m / o.L / 2 / o.pixel_pitch,
        "datasheet": {
            "pixel_pitch": o.pixel_pitch,
            "resolution": list(o.resolution),
            "f_MLA": list(o.f_MLA),
            "mla_layout": o.mla_layout,
        },
    }
    (out / "plenoptic_calibration.json").write_text(json.dumps(rec))
    return out


def _args(lab: Path, out: Path, *more: str) -> list[str]:
    return [
        "recon",
        "tomography",
        "--flame",
        str(lab / "flame"),
        "--blackbody",
        str(lab / "blackbody"),
        "--calibration",
        str(lab / "plenoptic_calibration.json"),
        BOUNDS,
        "--shape",
        "6,4,6",
        "--out",
        str(out),
        *more,
    ]


def test_writes_the_tomography_file(lab, tmp_path):
    out = tmp_path / "out"
    r = run_cli(*_args(lab, out))
    assert r.returncode == 0, r.stderr
    z = np.load(out / "tomography.npz")
    assert {"temperature_K", "valid", "emission_R", "emission_G", "bounds_min_m", "bounds_max_m", "frame"} <= set(z)
    assert str(z["frame"]) == "camera" and str(z["solver"]) == "nnls" and z["shape"].tolist() == [6, 4, 6]
    np.testing.assert_allclose(z["bounds_min_m"], [-0.0018, -0.0012, 0.294])
    T, valid = z["temperature_K"], z["valid"]
    assert T.shape == (6, 4, 6) and valid.any()
    assert np.all(np.isfinite(T[valid])) and np.all(np.isnan(T[~valid]))
    assert np.all(z["emission_R"] >= 0)  # the non-negative solve
    # emission inside the flame only where it was solved above 5 % of the peak
    assert np.all(z["emission_R"][valid] >= 0.05 * z["emission_R"].max())
    rec = json.loads(str(z["record"]))
    assert rec["grid"]["shape"] == [6, 4, 6] and rec["solver"] == "nnls" and rec["rows"]["R"] > 1000
    assert rec["radiometry"]["bands"]["G"]["pixels"] > 0 and "git" in rec["provenance"]


def test_dn_to_radiance_matches_the_flat_fielded_rendered_radiance(lab):
    from pyrosynth.sim.io.exr import read_exr
    from pyrosynth.sim.physics.spectral import load_band_set
    from pyrosynth.validation.lab import nominal_camera
    from pyrosynth.validation.tomography_lab import band_radiance_images, read_plenoptic_calibration

    cal = read_plenoptic_calibration(lab / "plenoptic_calibration.json")
    nominal = nominal_camera(SimpleNamespace(name=cal.camera_name, bands=load_band_set("rgb_raytrix")))
    rad, info = band_radiance_images(lab / "flame", lab / "blackbody", cal, nominal)
    flame, _ = read_exr(lab / "flame" / cal.camera_name / "flame" / "radiance.exr")
    bb, _ = read_exr(lab / "blackbody" / cal.camera_name / "T1273K" / "radiance.exr")
    for band in ("R", "G"):
        good = np.isfinite(rad[band])
        assert good.sum() == info["bands"][band]["pixels"] > 1000
        good &= bb[band] > 0  # a noise spike's flat field (one pixel in ~5000) has no noise-free counterpart
        ref = flame[band][good] / bb[band][good] * float(nominal[band].band_radiance(1273.15))
        bright = ref > np.percentile(ref, 75)  # the flame's pixels, well above the read noise
        ratio = rad[band][good][bright] / ref[bright]
        # the frames' sensor noise (shot + read: ~10 % per G pixel of the flame) and the flat field's (~2 %);
        # the Monte Carlo noise is common to both sides (the frames are exposures of radiance.exr); median < 2 %
        assert abs(np.median(ratio) - 1) < 0.02, (band, np.median(ratio))


def _one_error_line(r, out, message):
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pyrosynth: error:") and message in lines[0], lines
    assert not out.exists()


def test_a_grid_no_ray_crosses(lab, tmp_path):
    out = tmp_path / "out"
    args = _args(lab, out)
    args[args.index(BOUNDS)] = "--bounds=0.5,0.5,0.29,0.6,0.6,0.31"
    _one_error_line(run_cli(*args), out, "crosses the grid")


def test_bounds_in_millimetres(lab, tmp_path):
    out = tmp_path / "out"
    args = _args(lab, out)
    args[args.index(BOUNDS)] = "--bounds=-1.8,-1.2,294,1.8,1.2,306"
    _one_error_line(run_cli(*args), out, "millimetres")


def test_a_calibration_of_another_resolution_or_camera(lab, tmp_path):
    rec = json.loads((lab / "plenoptic_calibration.json").read_text())
    other = tmp_path / "lab"
    shutil.copytree(lab, other)
    rec["datasheet"]["resolution"] = [160, 120]
    (other / "plenoptic_calibration.json").write_text(json.dumps(rec))
    out = tmp_path / "out"
    _one_error_line(run_cli(*_args(other, out)), out, "is for 160 x 120 px")
    rec["datasheet"]["resolution"] = [160, 112]
    rec["camera"] = "r29"
    (other / "plenoptic_calibration.json").write_text(json.dumps(rec))
    _one_error_line(run_cli(*_args(other, out)), out, "calibration is of camera 'r29'")


def test_an_exposure_without_the_bands(lab, tmp_path):
    from pyrosynth.sim.io.exr import read_exr, write_exr

    other = tmp_path / "lab"
    shutil.copytree(lab, other)
    for f in (other / "flame").rglob("frame_*.exr"):  # a monochrome read-out: one NIR channel, no mosaic
        ch, meta = read_exr(f)
        write_exr(f, {"NIR": ch["raw"]}, {**meta, "bayer": "none", "channels": ["NIR"]})
    out = tmp_path / "out"
    _one_error_line(run_cli(*_args(other, out)), out, "the method needs ['R', 'G']")


def test_a_matrix_above_the_memory(lab, tmp_path):
    out = tmp_path / "out"
    _one_error_line(run_cli(*_args(lab, out, "--rays-per-pixel", "100000000")), out, "GiB available")


def test_a_grid_too_fine_for_the_memory(lab, tmp_path):
    """4000^3 voxels: the solve's per-voxel vectors (~6 TB), not the matrix (a few M non-zeros), exceed the memory;
    it used to end in numpy's MemoryError (exit 1) inside the solver."""
    out = tmp_path / "out"
    args = _args(lab, out)
    args[args.index("6,4,6")] = "4000,4000,4000"
    _one_error_line(run_cli(*args), out, "64000000000 voxels x 96 B")


def test_a_truncated_frame_file(lab, tmp_path):
    broken = tmp_path / "lab"
    shutil.copytree(lab, broken)
    frame = sorted((broken / "flame").rglob("flame/*.exr"))[0]
    frame.write_bytes(frame.read_bytes()[:1000])
    out = tmp_path / "out"
    args = _args(lab, out)
    args[args.index(str(lab / "flame"))] = str(broken / "flame")
    _one_error_line(run_cli(*args), out, "is not a readable OpenEXR image")


def test_a_solver_option_out_of_range(lab, tmp_path):
    out = tmp_path / "out"
    r = run_cli(*_args(lab, out, "--solver-option", "max_iter=-5"))
    _one_error_line(r, out, "option max_iter must be an integer >= 1 [iterations]; got -5")


def test_cone_rays_binning_and_solver_options(lab, tmp_path):
    out = tmp_path / "out"
    r = run_cli(
        *_args(lab, out, "--rays-per-pixel", "4", "--binning", "4", "--solver", "damped_lsqr"),
        "--solver-option",
        "damp=0.05",
    )
    assert r.returncode == 0, r.stderr
    z = np.load(out / "tomography.npz")
    rec = json.loads(str(z["record"]))
    assert rec["rays_per_pixel"] == 4 and rec["binning"] == 4 and rec["solver_options"] == {"damp": 0.05}
    assert str(z["solver"]) == "damped_lsqr"
    # 4 x 4 bins hold 4 R sites (RGGB): about a quarter of the pixels' rows
    assert rec["rows"]["R"] < 0.3 * rec["radiometry"]["bands"]["R"]["pixels"]


def test_band_shift_fit_finds_a_data_sheet_off_by_3_nm(lab, tmp_path):
    """``--fit-band-shift 10`` on a four-set-point series: with the camera's own bands the fitted shift is ~0; with a
    data sheet whose curves sit 3 nm to the blue (``--bands-file``), the fit moves them back by ~+3 nm, and the
    temperatures follow the moved bands (closer to the own-bands run than without the fit)."""
    from pyrosynth.sim.physics.spectral import load_band_set

    bands = load_band_set("rgb_raytrix")
    sheet = tmp_path / "sheet.csv"
    lam = bands.channels[0].wavelength
    rows = ["wavelength_nm," + ",".join(c.name for c in bands.channels)]
    for k, x in enumerate(lam):
        rows.append(f"{(x - 3e-9) * 1e9:.6f}," + ",".join(f"{c.response[k]:.9g}" for c in bands.channels))
    sheet.write_text("\n".join(rows) + "\n")

    def run(out, *more):
        args = _args(lab, out, *more)
        args[args.index(str(lab / "blackbody"))] = str(lab / "blackbody_series")
        r = run_cli(*args)
        assert r.returncode == 0, r.stderr
        z = np.load(out / "tomography.npz")
        return z["temperature_K"], json.loads(str(z["record"]))["radiometry"]["bands"]

    T_own, own = run(tmp_path / "own", "--fit-band-shift", "10")
    T_off, _ = run(tmp_path / "off", "--bands-file", str(sheet))
    T_fit, fit = run(tmp_path / "fit", "--bands-file", str(sheet), "--fit-band-shift", "10")
    for b in ("R", "G"):
        # measured: 0.025 nm with the own bands, 3.025 nm with the data sheet (four set-points x ~5000 pixels)
        assert abs(own[b]["band_shift_nm"]) < 0.2, own[b]  # the camera's own bands: no shift wanted
        assert abs(fit[b]["band_shift_nm"] - 3.0) < 0.2, fit[b]  # the data sheet's 3 nm put back
    both = np.isfinite(T_own) & np.isfinite(T_off) & np.isfinite(T_fit)
    assert both.sum() > 5
    off = np.median(np.abs(T_off[both] / T_own[both] - 1))
    fitted = np.median(np.abs(T_fit[both] / T_own[both] - 1))
    assert fitted < 0.2 * off, (fitted, off)  # measured: 6.7e-5 against 1.6e-3


def test_band_shift_fit_needs_a_set_point_series(lab, tmp_path):
    out = tmp_path / "out"
    _one_error_line(
        run_cli(*_args(lab, out, "--fit-band-shift", "10")), out, "fit with fit_shift_nm needs >= 3 set-points"
    )
