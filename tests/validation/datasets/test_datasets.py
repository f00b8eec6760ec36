"""``pyrosynth dataset`` end to end: Dask workers, reruns, determinism, resume after a kill, verify."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from _cli import start_cli as cli

from pyrosynth.sim.io.provenance import git_commit
from pyrosynth.validation.datasets.reader import DatasetReader
from pyrosynth.validation.datasets.runner import run_dataset
from pyrosynth.validation.datasets.writer import DatasetFolderInUse, read_index, verify_dataset

ROOT = Path(__file__).resolve().parents[3]
SMOKE = ROOT / "scenes" / "datasets" / "smoke.toml"
BASE = ROOT / "scenes" / "datasets" / "smoke_scene.toml"


def smoke_text(*, sessions: bool = True) -> str:
    """The smoke spec with its base scene as an absolute path (so it can be written anywhere)."""
    text = SMOKE.read_text().replace('base_scene = "smoke_scene.toml"', f'base_scene = "{BASE}"')
    if not sessions:
        text = "\n".join(line for line in text.splitlines() if not line.startswith("sessions ="))
    return text


_NOT_IDENTITY = ("run_log.jsonl", ".lock")  # what varies between runs by design (timings, timestamps) or holds nothing


def _tree(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` but the run log and the lock (relative path -> bytes)."""
    return {
        p.relative_to(root).as_posix(): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name not in _NOT_IDENTITY
    }


def _assert_same_dataset(a: Path, b: Path, commit_before: dict) -> None:
    """``a`` and ``b`` hold the same files, byte for byte, with the same modes.  Every manifest records the git
    commit, so when the checkout got another commit while the test ran (engineers committing beside it), the
    runs cannot agree and the comparison is left out (CI's checkout does not change)."""
    if git_commit() != commit_before:
        return
    assert _tree(a) == _tree(b) and _modes(a) == _modes(b)


def _modes(root: Path) -> dict[str, int]:
    """Permission bits of every folder and file under ``root`` (the run log and the lock apart)."""
    return {
        p.relative_to(root).as_posix(): p.stat().st_mode & 0o777
        for p in sorted(root.rglob("*"))
        if p.name not in _NOT_IDENTITY
    }


def test_local_cluster_two_workers_then_noop_rerun(tmp_path):
    commit = git_commit()
    out = tmp_path / "ds"
    s = run_dataset(SMOKE, out, workers=2, progress=False, say=lambda m: None)
    assert s["rendered"] == 6 and s["failed"] == 0
    assert verify_dataset(out) == []
    again = run_dataset(SMOKE, out, workers=2, progress=False, say=lambda m: None)
    assert again["rendered"] == 0 and again["skipped"] == 6
    # the same spec and seed in this process (no Dask) gives identical checksums
    serial = tmp_path / "serial"
    run_dataset(SMOKE, serial, workers=0, progress=False, say=lambda m: None)
    a, b = read_index(out), read_index(serial)
    if git_commit() == commit:  # sample.json records the commit: comparable while the checkout stays put
        assert {i: r["files"] for i, r in a.items()} == {i: r["files"] for i, r in b.items()}
    # issue #17, finding 5: every file byte-identical across runs and worker counts (the run log apart), and the
    # same modes: folders 0755, files 0644
    assert set(_modes(out).values()) == {0o755, 0o644}
    assert (out / "run_log.jsonl").exists() and "render_seconds" not in (out / "index.jsonl").read_text()
    _assert_same_dataset(out, serial, commit)
    # reading API: lab view holds frames and nominal data only; ground truth apart
    reader = DatasetReader(out)
    assert len(reader) == 6 and [s.id for s in reader.samples()] == [f"{i:06d}" for i in range(6)]
    view = reader.sample(2)
    lab = view.lab()
    assert set(lab) == {"nir", "plenoptic"}
    assert lab["nir"].kind == "raw" and lab["nir"].frames["NIR"].dtype == np.uint32
    assert lab["nir"].frames["NIR"].shape == (64, 80) and "sample" not in lab["nir"].nominal
    assert lab["plenoptic"].kind in ("raw", "ideal") and lab["plenoptic"].frames
    gt = view.ground_truth()
    assert gt["sample"]["sample"]["params"]["plate.back_plate.temperature"] == 900.0
    assert "ground_truth.exr" in gt["nir"] and "principal_rays.exr" in gt["plenoptic"]
    # the plenoptic camera is the same in every sample: its geometry is stored once, not per sample
    shared = out / "cameras" / "plenoptic"
    assert sorted(p.name for p in shared.iterdir()) == ["manifest.json", "microlenses.npz", "principal_rays.exr"]
    assert not list((out / "samples").rglob("principal_rays.exr")) and not list(
        (out / "samples").rglob("microlenses.npz")
    )
    assert (out / "samples" / "000002" / "plenoptic" / "depth.exr").exists()
    assert gt["sample"]["shared_camera_files"]["plenoptic/principal_rays.exr"] == "cameras/plenoptic/principal_rays.exr"
    assert read_index(out)[0]["files"].keys().isdisjoint({"samples/000000/plenoptic/principal_rays.exr"})
    assert set(reader.calibration_sessions()) == {"darks", "blackbody"}
    assert (out / "calibration" / "blackbody" / "nir" / "session.json").exists()


def test_different_root_seed_changes_the_noise(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(
        smoke_text(sessions=False)
        .replace("samples_per_point = 2", "samples_per_point = 1")
        .replace("values = [800.0, 900.0, 1000.0]", "values = [800.0]")
    )
    run_dataset(spec, tmp_path / "a", workers=0, progress=False, say=lambda m: None)
    spec.write_text(spec.read_text().replace("root_seed = 2026", "root_seed = 2027"))
    run_dataset(spec, tmp_path / "b", workers=0, progress=False, say=lambda m: None)
    ra = DatasetReader(tmp_path / "a").sample(0).lab()["nir"].frames["NIR"]
    rb = DatasetReader(tmp_path / "b").sample(0).lab()["nir"].frames["NIR"]
    assert not np.array_equal(ra, rb)


def test_refuses_other_spec_without_force(tmp_path):
    out = tmp_path / "ds"
    spec = tmp_path / "s.toml"
    spec.write_text(smoke_text(sessions=False).replace("values = [800.0, 900.0, 1000.0]", "values = [800.0]"))
    run_dataset(spec, out, workers=0, progress=False, say=lambda m: None)
    spec.write_text(spec.read_text().replace("values = [800.0]", "values = [850.0]"))
    # the library names its parameter, the command line its flag
    with pytest.raises(
        DatasetFolderInUse,
        match=r"^dataset folder '.*' holds dataset .* different spec .*; "
        r"force=True replaces it$",
    ) as info:
        run_dataset(spec, out, workers=0, progress=False, say=lambda m: None)
    assert "--" not in str(info.value)
    p = cli("dataset", str(spec), "--out", str(out), "--workers", "0")
    _, err = p.communicate(timeout=300)
    assert p.returncode == 2 and "different spec" in err and "use --force to replace it" in err
    assert "force=True" not in err
    p = cli("dataset", str(spec), "--out", str(out), "--workers", "0", "--force", "--no-progress")
    p.communicate(timeout=300)
    assert p.returncode == 0
    assert read_index(out)[0]["params"]["plate.back_plate.temperature"] == 850.0


def test_dataset_folder_must_be_a_folder_and_empty_or_a_dataset(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(smoke_text(sessions=False))
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ValueError, match=r"^dataset folder '.*file' is a file, not a folder$"):
        run_dataset(spec, f, workers=0, progress=False, say=lambda m: None)
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "notes.txt").write_text("")
    with pytest.raises(
        DatasetFolderInUse,
        match=r"is not empty and holds no dataset.json; choose an empty folder; "
        r"force=True replaces it$",
    ):
        run_dataset(spec, junk, workers=0, progress=False, say=lambda m: None)


def test_killed_run_resumes_to_a_verified_dataset(tmp_path):
    commit = git_commit()
    out = tmp_path / "ds"
    spec = tmp_path / "s.toml"
    # at 8 spp a smoke sample takes about a second: enough time to kill the run mid-way
    spec.write_text(smoke_text(sessions=False).replace("samples_per_point = 2", "samples_per_point = 2\nspp = 8"))
    p = cli("dataset", str(spec), "--out", str(out), "--workers", "0", "--no-progress", start_new_session=True)
    deadline = time.time() + 240
    while time.time() < deadline:
        if len(read_index(out)) >= 2:
            break
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGKILL)
    p.communicate()
    done = read_index(out)
    assert 2 <= len(done) < 6, "the run must be interrupted mid-way for this test to mean anything"
    p = cli("dataset", str(spec), "--out", str(out), "--workers", "0", "--no-progress")
    _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err
    assert f"{len(done)} complete" in err
    assert verify_dataset(out) == []
    assert not list((out / "samples").glob(".*staging*"))
    # issue #17, finding 5: killed and resumed is byte-identical, file by file, to an uninterrupted run
    whole = tmp_path / "whole"
    run_dataset(spec, whole, workers=0, progress=False, say=lambda m: None)
    _assert_same_dataset(out, whole, commit)


@pytest.mark.slow
@pytest.mark.parametrize("kill_after", [0, 1, 3, 5])
def test_killed_at_any_point_resumes_byte_identical(tmp_path, kill_after):
    """Issue #17: killed while the sessions record (0) or after 1, 3 or 5 of 6 samples, then resumed (twice: a run
    killed again at once), the dataset equals an uninterrupted run file by file."""
    spec = tmp_path / "s.toml"
    spec.write_text(smoke_text().replace("samples_per_point = 2", "samples_per_point = 2\nspp = 8"))
    out = tmp_path / "ds"
    commit = git_commit()
    for _ in range(2):
        p = cli("dataset", str(spec), "--out", str(out), "--workers", "0", "--no-progress", start_new_session=True)
        deadline = time.time() + 240
        while time.time() < deadline and p.poll() is None:
            if (kill_after == 0 and (out / "calibration").exists()) or (
                kill_after and len(read_index(out)) >= kill_after
            ):
                break
            time.sleep(0.02)
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
    p = cli("dataset", str(spec), "--out", str(out), "--workers", "0", "--no-progress")
    _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err
    whole = tmp_path / "whole"
    run_dataset(spec, whole, workers=0, progress=False, say=lambda m: None)
    assert verify_dataset(out) == []
    _assert_same_dataset(out, whole, commit)


def test_verify_catches_truncated_and_edited_files(tmp_path):
    out = tmp_path / "ds"
    spec = tmp_path / "s.toml"
    spec.write_text(smoke_text().replace("values = [800.0, 900.0, 1000.0]", "values = [800.0]"))
    run_dataset(spec, out, workers=0, progress=False, say=lambda m: None)
    # a line that is no sample record (what a killed run leaves) is reported, and the next run repairs it
    from pyrosynth.validation.datasets.writer import repair_index

    idx = out / "index.jsonl"
    lines = idx.read_text().splitlines()
    idx.write_text("\n".join([lines[0], '{"index": 1, "st', *lines[1:]]) + "\n")
    assert any("index.jsonl line 2: not a sample record" in p for p in verify_dataset(out))
    assert repair_index(out) == 1 and verify_dataset(out) == [] and len(read_index(out)) == 2
    exr = out / "samples" / "000000" / "nir" / "radiance.exr"
    data = exr.read_bytes()
    exr.write_bytes(data[: len(data) // 2])
    cam = out / "samples" / "000001" / "nir" / "camera.json"
    cam.write_text(cam.read_text().replace('"pinhole"', '"pinhoIe"'))
    problems = verify_dataset(out)
    assert any("000000/nir/radiance.exr: corrupt" in p for p in problems)
    assert any("000001/nir/camera.json: corrupt" in p for p in problems)
    p = cli("dataset", "verify", str(out))
    stdout, _ = p.communicate(timeout=120)
    assert p.returncode == 1 and "2 problem(s)" in stdout
    (out / "samples" / "000000" / "sample.json").unlink()
    assert any("sample.json: missing" in p for p in verify_dataset(out))
    frame = next((out / "calibration" / "darks" / "nir").rglob("frame_0000.exr"))
    frame.write_bytes(frame.read_bytes()[:-10])
    assert any("calibration/darks/nir" in p and "corrupt" in p for p in verify_dataset(out))
    rays = out / "cameras" / "plenoptic" / "principal_rays.exr"
    rays.write_bytes(rays.read_bytes()[:-10])
    assert any("cameras/plenoptic/principal_rays.exr: corrupt" in p for p in verify_dataset(out))
    (out / "cameras" / "plenoptic" / "microlenses.npz").unlink()
    assert any("cameras/plenoptic/microlenses.npz: missing" in p for p in verify_dataset(out))
    (out / "cameras" / "plenoptic" / "manifest.json").write_text("{")
    assert any("cameras/plenoptic/manifest.json: not a valid manifest" in p for p in verify_dataset(out))
    run_dataset(spec, out, workers=0, progress=False, say=lambda m: None)  # writes the damaged camera folder again
    assert not any("cameras/" in p for p in verify_dataset(out))


def _edit_card(root: Path, edit) -> None:
    card = json.loads((root / "dataset.json").read_text())
    edit(card)
    (root / "dataset.json").write_text(json.dumps(card, indent=2, sort_keys=True) + "\n")


def _other_specs_card(tmp_path: Path, text: str) -> bytes:
    """The dataset.json another spec (another root seed) writes: what a refused --force run once left behind."""
    from pyrosynth.validation.datasets.spec import load_dataset_spec
    from pyrosynth.validation.datasets.writer import prepare_dataset_folder

    other = tmp_path / "other.toml"
    other.write_text(text.replace("root_seed = 2026", "root_seed = 99"))
    return (prepare_dataset_folder(load_dataset_spec(other), tmp_path / "other_ds") / "dataset.json").read_bytes()


def test_verify_catches_every_tampering_of_card_sessions_and_listing(tmp_path):
    """Issue #17, finding 6: verify's blind spots. Each tampering, applied to a copy of a good dataset, is reported."""
    import shutil

    spec = tmp_path / "s.toml"
    text = smoke_text().replace("values = [800.0, 900.0, 1000.0]", "values = [800.0]")
    spec.write_text(text)
    good = tmp_path / "good"
    run_dataset(spec, good, workers=0, progress=False, say=lambda m: None)
    assert verify_dataset(good) == []
    card_bytes = _other_specs_card(tmp_path, text)
    tamperings = {
        "n_samples 2 -> 1": (lambda d: _edit_card(d, lambda c: c.update(n_samples=1)), "n_samples 1 differs"),
        "camera dropped from channels": (
            lambda d: _edit_card(d, lambda c: c["channels"].pop("nir")),
            "differ from dataset.json channels",
        ),
        "root_seed edited": (lambda d: _edit_card(d, lambda c: c.update(root_seed=7)), "root_seed 7 differs"),
        "spec's root_seed edited": (
            lambda d: _edit_card(d, lambda c: c["spec"].update(root_seed=7)),
            "spec_hash does not match",
        ),
        "sessions removed": (
            lambda d: _edit_card(d, lambda c: c["spec"].update(sessions=[])),
            "spec_hash does not match",
        ),
        "another spec's dataset.json": (
            lambda d: (d / "dataset.json").write_bytes(card_bytes),
            "made with another dataset.json",
        ),
        "session manifest deleted": (
            lambda d: (d / "calibration" / "darks" / "nir" / "manifest.json").unlink(),
            "calibration/darks/nir/manifest.json: missing",
        ),
        "session camera folder deleted": (
            lambda d: shutil.rmtree(d / "calibration" / "blackbody" / "nir"),
            "calibration/blackbody/nir: missing",
        ),
        "extra file in a sample": (
            lambda d: (d / "samples" / "000001" / "nir" / "notes.txt").write_text("x"),
            "samples/000001/nir/notes.txt: not listed",
        ),
        "extra session": (lambda d: (d / "calibration" / "white").mkdir(), "calibration/white: not a session"),
    }
    caught = {}
    for label, (tamper, expected) in tamperings.items():
        copy = tmp_path / label.replace(" ", "_").replace("'", "").replace(">", "")
        shutil.copytree(good, copy)
        tamper(copy)
        problems = verify_dataset(copy)
        caught[label] = any(expected in p for p in problems)
        assert caught[label], (label, problems)
    assert sum(caught.values()) == len(tamperings) == 10


def test_camera_geometry_is_shared_only_when_no_sample_changes_the_camera(tmp_path):
    """The smoke sweep leaves the plenoptic camera alone: its geometry is shared.  A sweep over the
    camera's pose changes the principal rays, so they stay with each sample (the pinhole NIR camera has
    no camera-only products either way)."""
    from pyrosynth.validation.datasets.spec import load_dataset_spec
    from pyrosynth.validation.datasets.writer import shared_cameras

    spec = tmp_path / "s.toml"
    spec.write_text(smoke_text(sessions=False))
    assert shared_cameras(load_dataset_spec(spec)) == {"plenoptic": ["microlenses.npz", "principal_rays.exr"]}
    spec.write_text(
        smoke_text(sessions=False)
        + """
[[sweep]]
key = "camera.plenoptic.position"
values = [[0.0, -0.300, 0.0225], [0.0, -0.310, 0.0225]]
"""
    )
    assert shared_cameras(load_dataset_spec(spec)) == {}


def test_a_second_run_on_the_same_folder_is_refused(tmp_path):
    """Issue #17, finding 2: the lock is taken before anything in the folder is touched, --force included, so a
    refused run (another spec, force=True) leaves the running dataset's card and files as they were."""
    from pyrosynth.validation.datasets.writer import dataset_lock

    spec = tmp_path / "s.toml"
    spec.write_text(
        smoke_text(sessions=False)
        .replace("samples_per_point = 2", "samples_per_point = 1")
        .replace("values = [800.0, 900.0, 1000.0]", "values = [800.0]")
    )
    other = tmp_path / "other.toml"
    other.write_text(spec.read_text().replace("root_seed = 2026", "root_seed = 7"))
    out = tmp_path / "ds"
    run_dataset(spec, out, workers=0, progress=False, say=lambda m: None)
    before = _tree(out)
    with dataset_lock(out):  # as another process's run would hold it
        for s, force in ((spec, False), (other, True), (other, False)):
            with pytest.raises(ValueError, match="being written by another 'pyrosynth dataset' run"):
                run_dataset(s, out, workers=0, progress=False, force=force, say=lambda m: None)
        assert _tree(out) == before
    assert run_dataset(spec, out, workers=0, progress=False, say=lambda m: None)["skipped"] == 1
    # two first runs racing on an empty folder: the second gets the lock message, not "not empty"
    fresh = tmp_path / "fresh"
    with dataset_lock(fresh):
        with pytest.raises(ValueError, match="being written by another"):
            run_dataset(spec, fresh, workers=0, progress=False, say=lambda m: None)
        assert [p.name for p in fresh.iterdir()] == [".lock"]


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda t: t.replace("plate.back_plate.temperature", "plate.back_plate.colour"), "does not exist"),
        (lambda t: t.replace("values = [800.0, 900.0, 1000.0]", "values = []"), "non-empty"),
        (
            lambda t: t.replace("samples_per_point = 2", "samples_per_point = 2\nspp = -1"),
            "spp must be an integer >= 1",
        ),
        (
            lambda t: t.replace('{ name = "darks", frames = 4 }', '{ name = "darks", frames = 0 }'),
            "frames must be an integer",
        ),
        (
            lambda t: t.replace('{ name = "darks", frames = 4 }', '{ name = "darks", integration_times_s = [-1e-4] }'),
            "integration_times_s[0] must be within (0, 10] s; got -0.0001",
        ),
        (
            lambda t: t.replace(
                '{ name = "blackbody", frames = 2 }', '{ name = "blackbody", setpoints_degC = [-300.0] }'
            ),
            "setpoints_degC[0] must be > -273.15 degC; got -300.0",
        ),
    ],
)
def test_bad_spec_exits_2_before_rendering(tmp_path, edit, match):
    spec = tmp_path / "s.toml"
    spec.write_text(edit(smoke_text()))
    out = tmp_path / "ds"
    p = cli("dataset", str(spec), "--out", str(out))
    _, err = p.communicate(timeout=120)
    assert p.returncode == 2 and match in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def _raise(code: int):
    """A stand-in for a write that fails with ``code`` (ENOSPC: disk full, EACCES: read-only)."""

    def fail(path, *a, **kw):
        raise OSError(code, os.strerror(code), str(path))

    return fail


def test_disk_full_and_read_only_dataset_folder(tmp_path, monkeypatch, capsys):
    """Issue #17, fault injection: the card cannot be written (read-only folder) -> exit 1, one line naming the
    file; a sample's files cannot be written (disk full) -> the sample is recorded as failed, its staging folder
    removed, and the run exits 1."""
    import errno

    import pyrosynth.validation.datasets.writer as writer
    import pyrosynth.validation.jobs.render as job
    from pyrosynth.validation.cli import main

    spec = tmp_path / "s.toml"
    spec.write_text(
        smoke_text(sessions=False)
        .replace("samples_per_point = 2", "samples_per_point = 1")
        .replace("values = [800.0, 900.0, 1000.0]", "values = [800.0]")
    )
    with monkeypatch.context() as m:
        m.setattr(writer, "write_json", _raise(errno.EACCES))
        rc = main(["dataset", str(spec), "--out", str(tmp_path / "ro"), "--workers", "0", "--no-progress"])
    err = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert rc == 1 and err == [f"pyrosynth: error: {str(tmp_path / 'ro' / 'dataset.json')!r}: Permission denied"]
    with monkeypatch.context() as m:
        m.setattr(job, "write_exr", _raise(errno.ENOSPC))
        rc = main(["dataset", str(spec), "--out", str(tmp_path / "full"), "--workers", "0", "--no-progress"])
    assert rc == 1 and "1 failed" in capsys.readouterr().out
    assert read_index(tmp_path / "full")[0]["status"] == "failed"
    assert not [p for p in (tmp_path / "full").rglob("*staging*")]
    assert any("status 'failed'" in p for p in verify_dataset(tmp_path / "full"))
