"""Dataset throughput: samples per hour with 1 and 2 local Dask workers, and the format's overhead.

Renders the same small sweep (the smoke dataset's plenoptic + NIR sample, 16 samples) twice,
with 1 and 2 workers of one Dr.Jit thread each, into fresh folders; reports samples per hour,
the 2-vs-1 scaling ratio, and the dataset overhead as a fraction of the time spent in the
renderer.  Overhead = serialising the sample's files (every EXR, JSON and NPZ is written again
and timed) + hashing them; computing the camera products (ground truth, sensor exposure, the
plenoptic white image) is work of the simulator and is reported separately.  A plenoptic camera
that no sweep changes has its microlens table and principal rays written once for the dataset
(``DIR/cameras/``); that one-off write is counted in the serialisation time too.

Usage: python benchmarks/bench_dataset.py [--samples 16] [--spp 16]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--spp", type=int, default=16)
    args = ap.parse_args()
    from pyrosynth.validation.datasets.runner import run_dataset

    tmp = Path(tempfile.mkdtemp(prefix="bench-dataset-"))
    spec = tmp / "spec.toml"
    spec.write_text(f"""
[dataset]
name = "bench"
base_scene = "{ROOT / "scenes/datasets/smoke_scene.toml"}"
root_seed = 1
spp = {args.spp}
samples_per_point = {args.samples}
[[sweep]]
key = "volume.flame.procedural.peak_temperature"
uniform = [1600.0, 2000.0]
""")
    results = {}
    try:
        # warm Dr.Jit's on-disk kernel cache so that neither measured run pays for compilation
        run_dataset(spec, tmp / "warm", workers=0, progress=False, say=lambda m: None)
        for workers in (1, 2):
            # one Dr.Jit thread per worker, so that workers are the unit of parallelism being measured
            s = run_dataset(
                spec, tmp / f"w{workers}", workers=workers, threads_per_worker=1, progress=False, say=lambda m: None
            )
            assert s["failed"] == 0
            results[workers] = s
            per_hour = 3600 * s["rendered"] / s["seconds"]
            overhead = (s["write_seconds"] + s["hash_seconds"]) / s["render_seconds"]
            print(
                f"workers={workers}: {s['rendered']} samples in {s['seconds']:.1f} s = {per_hour:.0f} samples/h; "
                f"scene setup {s['setup_seconds']:.1f} s, render {s['render_seconds']:.1f} s, "
                f"products and files {s['write_seconds']:.2f} s, hash {s['hash_seconds']:.2f} s "
                f"({100 * overhead:.1f} % of render time, camera products included; overhead proper below)"
            )
        io = _serialisation_seconds(tmp / "w1")
        s1 = results[1]
        print(
            f"serialisation of all {s1['rendered']} samples' files {io:.2f} s + hashing {s1['hash_seconds']:.2f} s "
            f"= {100 * (io + s1['hash_seconds']) / s1['render_seconds']:.2f} % of render time (target < 5 %); "
            f"camera products (truth, sensor, white image) {s1['write_seconds'] - io:.1f} s"
        )
        scaling = results[1]["seconds"] / results[2]["seconds"]
        per_sample = {w: r["render_seconds"] / r["rendered"] for w, r in results.items()}
        print(
            f"scaling 1 -> 2 workers (wall time, cluster start-up included): {scaling:.2f}x (target >= 1.8x, issue 18)"
        )
        print(
            f"renderer time per sample: {per_sample[1]:.2f} s alone, {per_sample[2]:.2f} s with two workers side by "
            f"side -> ideal-scheduling bound {2 * per_sample[1] / per_sample[2]:.2f}x; overhead target < 5 %"
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _serialisation_seconds(root: Path) -> float:
    """Seconds to write every file of every sample, and the shared camera files, again (EXR through pyrosynth.sim.io.exr,
    JSON, NPZ)."""
    import json
    import time

    import numpy as np

    from pyrosynth.sim.io.exr import read_exr, write_exr

    out = Path(tempfile.mkdtemp(prefix="rewrite-"))
    total = 0.0
    try:
        # the samples' files and the camera geometry stored once for the dataset (amortised over its samples)
        for i, f in enumerate(sorted([*(root / "samples").rglob("*"), *(root / "cameras").rglob("*")])):
            if not f.is_file():
                continue
            dest = out / f"{i}{f.suffix}"
            if f.suffix == ".exr":
                ch, meta = read_exr(f)
                t0 = time.perf_counter()
                write_exr(dest, ch, meta)
            elif f.suffix == ".json":
                doc = json.loads(f.read_text())
                t0 = time.perf_counter()
                dest.write_text(json.dumps(doc, indent=2, sort_keys=True))
            elif f.suffix == ".npz":
                with np.load(f) as z:
                    arrays = {k: z[k] for k in z.files}
                t0 = time.perf_counter()
                np.savez_compressed(dest, **arrays)
            else:
                data = f.read_bytes()
                t0 = time.perf_counter()
                dest.write_bytes(data)
            total += time.perf_counter() - t0
    finally:
        shutil.rmtree(out, ignore_errors=True)
    return total


if __name__ == "__main__":
    main()
