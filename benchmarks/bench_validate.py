"""Time of the default validation suite by stage: render, sensor, recon, scoring, report.

Target (issue 7): rendering dominates; recon and scoring together under 10 % of it; the
whole suite under 10 minutes on the 2-core machine.

Usage: python benchmarks/bench_validate.py [--suite default] [--out DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--suite", default="default")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    from pyrosynth.validation.validate import run_suite

    out = args.out or Path(tempfile.mkdtemp(prefix="bench-validate-"))
    t0 = time.perf_counter()
    card, _ = run_suite(args.suite, out, progress=False, say=lambda m: None)
    wall = time.perf_counter() - t0
    t = card["timings_seconds"]
    print(f"suite {card['suite']}: {card['summary']}, wall {wall:.1f} s (target < 600 s)")
    for stage in ("render", "sensor", "recon", "scoring", "report"):
        print(f"  {stage:<8} {t.get(stage, 0.0):7.1f} s")
    ratio = (t["recon"] + t["scoring"]) / t["render"]
    print(f"(recon + scoring) / render = {ratio:.3f} (target < 0.10)")
    for case in card["cases"]:
        tc = case.get("timings", {})
        print(f"  {case['name']:<22} " + ", ".join(f"{k} {v:.1f} s" for k, v in sorted(tc.items())))


if __name__ == "__main__":
    main()
