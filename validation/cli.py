"""The ``pyrosynth`` command line.

Bad input (missing file, unknown key, out-of-range value, wrong unit) prints one line
``pyrosynth: error: …`` on stderr and exits with status 2, leaving nothing written; an
operating-system failure (permission, no space, file too large, name too long) prints one
line naming the path and the error and exits with status 1, after the run removed what it
staged.  Any other exception is a bug and keeps its traceback.
Warnings (e.g. mismatched plenoptic f-numbers) print one line ``pyrosynth: warning: …``.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
import warnings
from pathlib import Path

__all__ = ["main", "build_parser"]


def _user_errors() -> tuple[type[BaseException], ...]:
    """What a user's input causes: bad values (ValueError), the checks' wrong kinds (InputError), missing files,
    bad TOML.  A plain TypeError or KeyError is a bug and keeps its traceback."""
    from pyrosynth.scenes.checks import InputError

    return (ValueError, InputError, FileNotFoundError, tomllib.TOMLDecodeError)


def _os_error_line(exc: OSError) -> str:
    """One line for an operating-system failure: the path(s) and the system's words (no space, permission, ...)."""
    paths = " -> ".join(repr(str(p)) for p in (exc.filename, exc.filename2) if p is not None)
    why = exc.strerror or str(exc) or type(exc).__name__
    return f"{paths}: {why}" if paths else why


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, status 2 (argparse's own convention)
        self.exit(2, f"{self.prog}: error: {message}\n")


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def _nonneg_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {v}")
    return v


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {v}")
    return v


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``pyrosynth``."""
    from pyrosynth import __version__

    p = _Parser(prog="pyrosynth", description="Physically based synthetic data for 3D radiation thermometry.")
    p.add_argument("--version", action="version", version=f"pyrosynth {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = sub.add_parser("render", help="render a scene file to band-radiance EXR images")
    r.add_argument(
        "scene",
        type=Path,
        help="scene file (TOML), or the name of a shipped preset (e.g. blackbody_plate); "
        "a file with a [series] table renders every member into DIR/<label>/",
    )
    r.add_argument("--out", type=Path, required=True, help="output folder")
    r.add_argument("--spp", type=_positive_int, help="rays per pixel (overrides [render].spp)")
    r.add_argument("--resolution-scale", type=_positive_float, help="scale every camera's resolution, e.g. 0.25")
    r.add_argument("--seed", type=_nonneg_int, help="random seed (same seed, same output)")
    r.add_argument("--variant", help="Mitsuba variant (default llvm_ad_spectral; cuda_ad_spectral on a GPU)")
    v = sub.add_parser(
        "validate",
        help="the main job: render, reconstruct and score a validation suite",
        description="Render the suite's data, run the reconstruction methods, score them against "
        "ground truth; print the scorecard, write DIR/scorecard.json and DIR/report.html.",
    )
    v.add_argument("--suite", default="default", help="built-in suite name or suite file (default: default)")
    v.add_argument("--out", type=Path, required=True, help="output folder")
    v.add_argument("--check", action="store_true", help="exit 1 when any case breaks a threshold (for CI)")
    v.add_argument("--case", action="append", help="run only this case (repeatable)")
    v.add_argument("--no-progress", action="store_true", help="no progress bar")
    v.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="MODULE",
        help="import MODULE (a module name or a .py file) that lists methods, calibration models or steps "
        "the suite may name (repeatable; docs/own-method.md)",
    )
    v.add_argument(
        "--keep",
        action="store_true",
        help="keep each case's inputs and recon outputs under DIR/cases/<case>/ (e.g. the stereo case's "
        "lab sessions and surface.npz, surface.ply, stereo.yml per angle)",
    )
    o = v.add_mutually_exclusive_group()
    o.add_argument(
        "--oracle",
        dest="oracle",
        action="store_const",
        const=True,
        default=None,
        help="also run every case with exact knowledge (the oracle upper bound), whatever the suite says",
    )
    o.add_argument(
        "--no-oracle",
        dest="oracle",
        action="store_const",
        const=False,
        help="skip the oracle runs (faster; the report then shows the lab-knowledge run alone)",
    )
    a = sub.add_parser(
        "ablate",
        help="sweep factors of a validation case across seeds; metrics.csv and plots",
        description="pyrosynth ablate SPEC.toml --out DIR: every setting x seed of a case",
    )
    a.add_argument("spec", type=Path, help="ablation spec (TOML), or the name of a shipped one (e.g. nir_read_noise)")
    a.add_argument("--out", type=Path, required=True, help="output folder")
    a.add_argument(
        "--workers", type=_nonneg_int, default=0, help="local Dask worker processes (default 0: in this process)"
    )
    a.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://HOST:8786")
    a.add_argument("--no-progress", action="store_true", help="no progress bar")
    a.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="MODULE",
        help="import MODULE (a module name or a .py file) that lists methods, calibration models or steps "
        "the case may name (repeatable; docs/own-method.md)",
    )
    rc = sub.add_parser("recon", help="run a reconstruction pipeline on a lab's recordings (session folders)")
    rsub = rc.add_subparsers(dest="pipeline", required=True, parser_class=_Parser)
    st = rsub.add_parser(
        "stereo",
        help="stereo NIR 3D thermometry: calibrate, match, triangulate, true temperature",
        description="pyrosynth recon stereo --lab LAB MEASUREMENT... --out DIR: the rig calibrated "
        "on LAB/checkerboard, each measurement's speckle matched and triangulated, "
        "OUT/<measurement>/surface.npz, surface.ply, stereo.yml (docs/stereo.md)",
    )
    st.add_argument(
        "measurements",
        nargs="+",
        type=Path,
        help="measurement session folders (shots projector_on, projector_off, optionally thermal)",
    )
    st.add_argument(
        "--lab",
        type=Path,
        required=True,
        help="folder holding checkerboard/, darks/, intensity_series/ and (for temperatures) blackbody/",
    )
    st.add_argument("--out", type=Path, required=True, help="output folder")
    st.add_argument(
        "--emissivity",
        help="ε(λ, θ) of the surface for true temperatures: a number (grey) or a .npz "
        "with wavelength_m, angle_deg, emissivity (n_wavelength x n_angle); without it only T_R",
    )
    st.add_argument(
        "--blackbody-emissivity",
        type=float,
        default=1.0,
        help="stated emissivity of the calibration blackbody (default 1.0)",
    )
    st.add_argument("--calibration-model", default="ew3", help="radiometric calibration model (default ew3)")
    st.add_argument("--matcher", default="sgbm_refined", help="stereo matcher (sgbm_refined or sift_epipolar)")
    st.add_argument(
        "--normal-radius-mm",
        type=_positive_float,
        default=10.0,
        help="radius of the PCA neighbourhood of the normals [mm] (default 10)",
    )
    st.add_argument(
        "--match-on",
        choices=("speckle", "thermal"),
        default="speckle",
        help="match the speckle (projector on minus off, default) or the thermal images",
    )
    pc = rsub.add_parser(
        "plenoptic-calibrate",
        help="focused plenoptic calibration: micro-image centres, corners, modified Zhang, 3D corners",
        description="pyrosynth recon plenoptic-calibrate --white WHITE --boards BOARDS --datasheet "
        "FILE --out DIR: micro-image centres from the white images, the board's corners "
        "in the micro-images, the calibration paper's modified Zhang method and a bundle "
        "adjustment, 3D corners by the light-field paper's eqs. 5-8; writes "
        "OUT/plenoptic_calibration.json (docs/plenoptic-calibration.md)",
    )
    pc.add_argument("--white", type=Path, required=True, help="white-image session folder (shots white_*, dark_*)")
    pc.add_argument("--boards", type=Path, required=True, help="checkerboard session folder (shots pose_*, dark)")
    pc.add_argument(
        "--datasheet",
        type=Path,
        required=True,
        help="the camera's data sheet (JSON: pixel_pitch, resolution, f_main, f_number, mla_pitch, f_MLA, "
        "mla_layout[, mla_pitch_sigma_rel]; SI units)",
    )
    pc.add_argument("--camera", help="the plenoptic camera's name in the sessions (default: their only one)")
    pc.add_argument("--out", type=Path, required=True, help="output folder")
    _tomography_parser(rsub)
    d = sub.add_parser(
        "dataset",
        help="render a dataset spec (resumable, on Dask); 'dataset verify DIR' checks one",
        description="pyrosynth dataset SPEC.toml --out DIR  |  pyrosynth dataset verify DIR",
    )
    d.add_argument("spec", help="dataset spec (TOML), the name of a shipped one (e.g. smoke), or the word 'verify'")
    d.add_argument("folder", nargs="?", type=Path, help="(verify) dataset folder")
    d.add_argument("--out", type=Path, help="dataset folder")
    d.add_argument(
        "--workers", type=_nonneg_int, help="local Dask worker processes (0 = no Dask; default: one per core)"
    )
    d.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://HOST:8786")
    d.add_argument("--force", action="store_true", help="replace a folder holding a dataset of another spec")
    d.add_argument("--no-progress", action="store_true", help="no progress line")
    return p


def _validate(args: argparse.Namespace) -> int:
    from pyrosynth.scenes.checks import output_folder
    from pyrosynth.validation.suite import load_suite
    from pyrosynth.validation.validate import format_scorecard, run_suite

    output_folder(args.out, "--out")
    plugins = tuple(args.plugin)
    suite = load_suite(args.suite, plugins=plugins)
    scorecard, _ = run_suite(
        suite,
        args.out,
        progress=not args.no_progress,
        only=args.case,
        oracle=args.oracle,
        keep=args.keep,
        plugins=plugins,
    )
    print(format_scorecard(scorecard))
    print(f"scorecard: {args.out / 'scorecard.json'}")
    print(f"report:    {args.out / 'report.html'}")
    return 1 if args.check and not scorecard["passed"] else 0


def _ablate(args: argparse.Namespace) -> int:
    from pyrosynth.scenes.checks import output_folder
    from pyrosynth.validation.ablation import load_ablation, run_ablation

    output_folder(args.out, "--out")
    plugins = tuple(args.plugin)
    spec = load_ablation(_shipped_or_path(args.spec, "ablations", "ablation spec"), plugins=plugins)
    result = run_ablation(
        spec,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
        plugins=plugins,
    )
    print(f"metrics: {args.out / 'metrics.csv'} ({result['rows']} rows)")
    for plot in result["plots"]:
        print(f"plot:    {args.out / plot}")
    for f in result["failures"]:
        print(f"failed:  {f['setting']} seed {f['seed']}: {f['error']}")
    return 0 if not result["failures"] else 1


def _dataset(args: argparse.Namespace) -> int:
    if args.spec == "verify":
        from pyrosynth.validation.datasets.writer import verify_dataset

        if args.folder is None:
            raise ValueError("usage: pyrosynth dataset verify DIR")
        for flag, value in (("--out", args.out), ("--workers", args.workers), ("--scheduler", args.scheduler)):
            if value is not None:
                raise ValueError(f"pyrosynth dataset verify takes only DIR; {flag} does not apply")
        problems = verify_dataset(args.folder)
        for line in problems:
            print(line)
        print(f"{args.folder}: {'OK' if not problems else f'{len(problems)} problem(s)'}")
        return 0 if not problems else 1
    if args.out is None:
        raise ValueError("--out DIR is required: pyrosynth dataset SPEC.toml --out DIR")
    if args.folder is not None:
        raise ValueError(f"unexpected argument {str(args.folder)!r}")
    from pyrosynth.validation.datasets.runner import run_dataset
    from pyrosynth.validation.datasets.spec import load_dataset_spec
    from pyrosynth.validation.datasets.writer import DatasetFolderInUse

    spec = load_dataset_spec(_shipped_or_path(Path(args.spec), "datasets", "dataset spec"))  # checks every sample
    try:
        summary = run_dataset(
            spec,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            force=args.force,
            progress=not args.no_progress,
        )
    except DatasetFolderInUse as exc:  # the library names its parameter (force=True); here it is the flag
        raise ValueError(f"{exc.problem}; use --force to replace it") from None
    print(
        f"{args.out}: {summary['rendered']} rendered, {summary['skipped']} already complete, "
        f"{summary['failed']} failed in {summary['seconds']:.1f} s"
    )
    return 0 if summary["failed"] == 0 and not summary["failed_sessions"] else 1


def _shipped_or_path(arg: Path, folder: str, what: str) -> Path:
    """A file named on the command line: a path, or else the name of a file shipped in ``scenes/<folder>/``."""
    from pyrosynth.scenes.resources import shipped_names, shipped_path

    if not arg.is_file() and not arg.suffix and len(arg.parts) == 1:  # a bare name (a folder of it: e.g. --out)
        names = shipped_names("pyrosynth.scenes", folder, ".toml")
        if str(arg) in names:
            return shipped_path("pyrosynth.scenes", folder, f"{arg}.toml")
        if not arg.exists():
            raise FileNotFoundError(f"{what} not found: {str(arg)!r}, nor is it a shipped one ({', '.join(names)})")
    return arg


def _scene_file(arg: Path) -> Path:
    """The scene file named on the command line: a path, or else the name of a shipped preset."""
    return _shipped_or_path(arg, "presets", "scene file")


def _render(args: argparse.Namespace) -> int:
    from pyrosynth.sim.mitsuba.scene import SceneSeries, load_scene
    from pyrosynth.validation.jobs.render import render_scene, render_series

    scene = load_scene(_scene_file(args.scene)).with_overrides(
        spp=args.spp, seed=args.seed, variant=args.variant, resolution_scale=args.resolution_scale
    )
    say = lambda m: print(f"pyrosynth: {m}", file=sys.stderr)  # noqa: E731
    if isinstance(scene, SceneSeries):
        outputs = render_series(scene, args.out, progress=say)
    else:
        outputs = render_scene(scene, args.out, progress=say)
    for name, path in outputs.items():
        print(f"{name}: {path}")
    return 0


def _recon_plenoptic(args: argparse.Namespace) -> int:
    from pyrosynth.scenes.checks import output_folder
    from pyrosynth.validation.plenoptic_lab import calibrate_plenoptic_lab, read_datasheet, write_plenoptic_calibration

    output_folder(args.out, "--out")
    res = calibrate_plenoptic_lab(args.white, args.boards, read_datasheet(args.datasheet), camera=args.camera)
    args.out.mkdir(parents=True, exist_ok=True)
    path = write_plenoptic_calibration(res, args.out / "plenoptic_calibration.json")
    I, s = res.calibration.intrinsics, res.calibration.sigma
    print(
        f"calibration: {path} ({len(res.corners)} board images, mean reprojection "
        f"{max(r['mean'] for r in res.calibration.reprojection):.3f} px at most)"
    )
    print(
        f"f {I.f * 1e3:.4f} ± {s['f'] * 1e3:.4f} mm, L {I.L * 1e3:.4f} ± {s['L'] * 1e3:.4f} mm, "
        f"l_m {I.l_m * 1e3:.5f} ± {s['l_m'] * 1e3:.5f} mm, (u0, v0) ({I.principal_point_px[0]:.1f}, "
        f"{I.principal_point_px[1]:.1f}) px"
    )
    for label in res.missed:
        print(f"board not found: {label}")
    return 0


def _floats(text: str, n: int, what: str, unit: str) -> tuple[float, ...]:
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{what} must be {n} numbers separated by commas [{unit}]; got {text!r}"
        ) from None
    if len(v) != n:
        raise argparse.ArgumentTypeError(f"{what} must be {n} numbers separated by commas [{unit}]; got {text!r}")
    return v


def _tomography_parser(rsub: argparse._SubParsersAction) -> None:
    t = rsub.add_parser(
        "tomography",
        help="flame tomography from one plenoptic exposure: system matrix, solve, voxel temperatures",
        description="pyrosynth recon tomography --flame FLAME --blackbody BLACKBODY --calibration "
        "plenoptic_calibration.json --bounds X0,Y0,Z0,X1,Y1,Z1 --shape NZ,NY,NX --out DIR: each band's "
        "pixels' principal rays (calibration paper eqs. 21-23) through the grid, one solve per band, the "
        "two-colour ratio per voxel; writes OUT/tomography.npz (docs/tomography.md)",
    )
    t.add_argument("--flame", type=Path, required=True, help="flame session folder (a lit shot 'flame', dark shots)")
    t.add_argument("--blackbody", type=Path, required=True, help="blackbody session folder (set-points, dark shots)")
    t.add_argument("--calibration", type=Path, required=True, help="plenoptic_calibration.json of the camera")
    t.add_argument(
        "--bounds",
        type=lambda s: _floats(s, 6, "--bounds", "m"),
        required=True,
        help="grid corners xmin,ymin,zmin,xmax,ymax,zmax in the camera frame [m] (OpenCV: x right, y down, z forward)",
    )
    t.add_argument("--shape", type=lambda s: _floats(s, 3, "--shape", "voxels"), required=True, help="voxels nz,ny,nx")
    t.add_argument("--solver", default="nnls", help="lsqr, damped_lsqr, nnls (default) or tv")
    t.add_argument(
        "--solver-option", action="append", default=[], metavar="KEY=VALUE", help="a solver option (repeatable)"
    )
    t.add_argument("--rays-per-pixel", type=_positive_int, default=1, help="rays across the microlens (default 1)")
    t.add_argument("--binning", type=_positive_int, default=1, help="rows of b x b sensor pixels (default 1)")
    t.add_argument("--alpha", type=float, default=1.39, help="soot alpha the lab assumes (default 1.39)")
    t.add_argument(
        "--temperature", choices=("ratio", "planck"), default="ratio", help="two-colour ratio or eq. 24 with --kappa"
    )
    t.add_argument("--kappa", type=_positive_float, help="soot absorption coefficient at the R band [m^-1] (eq. 24)")
    t.add_argument(
        "--bands-file",
        type=Path,
        help="the camera's nominal band table (CSV, wavelength_nm + one column per band); default: the band set the "
        "session names (for rendered data: the rendering bands, exact knowledge)",
    )
    t.add_argument(
        "--fit-band-shift",
        type=_positive_float,
        metavar="NM",
        help="also move each band by up to NM nm to the shift the blackbody set-points' growth with T asks for "
        "(>= 3 set-points at distinct temperatures; the temperatures then use the moved bands)",
    )
    t.add_argument(
        "--emission-fraction", type=_positive_float, default=0.05, help="voxels below it of the peak get NaN"
    )
    t.add_argument("--out", type=Path, required=True, help="output folder")


def _recon_tomography(args: argparse.Namespace) -> int:
    from types import SimpleNamespace

    import numpy as np

    from pyrosynth.recon.tomography import ReconGrid
    from pyrosynth.scenes.checks import output_folder
    from pyrosynth.sim.physics.spectral import load_band_set
    from pyrosynth.validation.lab import nominal_camera
    from pyrosynth.validation.tomography_lab import (
        band_radiance_images,
        fitted_nominal,
        read_lab_session,
        read_plenoptic_calibration,
        reconstruct_tomography,
        write_tomography,
    )

    output_folder(args.out, "--out")
    shape = tuple(int(n) for n in args.shape)
    if any(n != m or n < 1 for n, m in zip(shape, args.shape)):
        raise ValueError(f"--shape must be three integers >= 1 (nz, ny, nx); got {list(args.shape)}")
    if max(abs(v) for v in args.bounds) > 10.0:
        raise ValueError(f"--bounds must be in metres (|value| <= 10 m); got {list(args.bounds)} — millimetres passed?")
    grid = ReconGrid(bounds_min_m=args.bounds[:3], bounds_max_m=args.bounds[3:], shape=shape, frame="camera")
    options = {}
    for item in args.solver_option:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--solver-option must be KEY=VALUE; got {item!r}")
        try:
            options[key] = float(value) if any(c in value for c in ".eE") else int(value)
        except ValueError:
            options[key] = value
    cal = read_plenoptic_calibration(args.calibration)
    index = read_lab_session(args.flame, "flame")
    rec = next((c for c in index["cameras"] if c["name"] == cal.camera_name), None)
    if rec is None:
        raise ValueError(
            f"the calibration is of camera {cal.camera_name!r}; the flame session has cameras "
            f"{[c['name'] for c in index['cameras']]}"
        )
    bands = load_band_set(args.bands_file if args.bands_file is not None else rec["band_set"])
    nominal = nominal_camera(SimpleNamespace(name=cal.camera_name, bands=bands))
    need = ("R", "G") if args.temperature == "ratio" else ("R",)
    radiance, info = band_radiance_images(
        args.flame, args.blackbody, cal, nominal, bands=need, fit_shift_nm=args.fit_band_shift
    )
    nominal = fitted_nominal(nominal, info)  # the moved bands, where --fit-band-shift moved them
    res = reconstruct_tomography(
        radiance,
        cal.camera,
        grid,
        nominal,
        alpha=args.alpha,
        solver=args.solver,
        solver_options=options,
        rays_per_pixel=args.rays_per_pixel,
        binning=args.binning,
        microlens_focal_lengths_m=cal.microlens_focal_lengths_m,
        temperature=args.temperature,
        kappa=args.kappa,
        fraction=args.emission_fraction,
    )
    res.info.update(
        {
            "flame": str(args.flame),
            "blackbody": str(args.blackbody),
            "calibration": str(args.calibration),
            "radiometry": info,
            "bands": str(args.bands_file) if args.bands_file is not None else f"session band set {rec['band_set']!r}",
        }
    )
    args.out.mkdir(parents=True, exist_ok=True)
    path = write_tomography(res, args.out / "tomography.npz")
    if args.bands_file is None:
        print(
            f"note: bands from the session's band set {rec['band_set']!r} (for rendered data the rendering bands "
            "themselves, exact knowledge); pass --bands-file with the data sheet's curves for a lab run"
        )
    T = res.temperature_K[res.valid]
    print(
        f"tomography: {path} ({grid.shape[0]} x {grid.shape[1]} x {grid.shape[2]} voxels, solver {args.solver}, "
        f"{res.valid.sum()} voxels with a temperature, frame {grid.frame})"
    )
    for b in res.rows:
        moved = info["bands"][b].get("band_shift_nm")
        shift = "" if moved is None else f", band moved {moved:+.2f} nm"
        print(f"band {b}: {res.rows[b]} rows, {res.nnz[b]} non-zeros, {info['bands'][b]['pixels']} pixels{shift}")
    if T.size:
        print(f"temperature: median {float(np.median(T)):.1f} K, range {float(T.min()):.1f} .. {float(T.max()):.1f} K")
    return 0


def _recon(args: argparse.Namespace) -> int:
    if args.pipeline == "plenoptic-calibrate":
        return _recon_plenoptic(args)
    if args.pipeline == "tomography":
        return _recon_tomography(args)
    from pyrosynth.recon.stereo_pipeline import StereoPipeline
    from pyrosynth.scenes.checks import output_folder
    from pyrosynth.validation.stereo_lab import read_emissivity_table, reconstruct_lab

    output_folder(args.out, "--out")
    pipeline = StereoPipeline(matcher=args.matcher, normal_radius_m=args.normal_radius_mm * 1e-3)
    table = None if args.emissivity is None else read_emissivity_table(args.emissivity)
    say = lambda m: print(f"pyrosynth: {m}", file=sys.stderr)  # noqa: E731
    rec = reconstruct_lab(
        args.lab,
        args.measurements,
        args.out,
        pipeline=pipeline,
        emissivity=table,
        calibration_model=args.calibration_model,
        match_on=args.match_on,
        radiometry_options={"calibrator_emissivity": args.blackbody_emissivity},
        say=say,
    )
    print(
        f"calibration: {args.out / 'stereo.yml'} (RMS {rec.calibration.rms_px:.3f} px, baseline "
        f"{rec.calibration.baseline_m * 1e3:.2f} mm)"
    )
    for name, files in rec.files.items():
        for kind, path in files.items():
            print(f"{name} {kind}: {path}")
    return 0


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:  # noqa: ANN001
    print(f"pyrosynth: warning: {str(message).strip().splitlines()[0]}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            if args.command == "render":
                return _render(args)
            if args.command == "dataset":
                return _dataset(args)
            if args.command == "validate":
                return _validate(args)
            if args.command == "ablate":
                return _ablate(args)
            if args.command == "recon":
                return _recon(args)
    except _user_errors() as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"pyrosynth: error: {msg}", file=sys.stderr)
        return 2
    except OSError as exc:  # permission, no space, file too large, name too long: what was staged is removed
        print(f"pyrosynth: error: {_os_error_line(exc)}", file=sys.stderr)
        return 1
    return 1


if __name__ == "__main__":
    sys.exit(main())
