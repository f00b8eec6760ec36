"""The report in a real browser (issue 16): headless Chromium at 1400 px, nothing overflows, every image loads.

Debian's ``chromium`` is installed here when missing (``apt-get``, as CI runs as root; ``.ci/setup.sh`` installs it
too).  The report is the one ``pyrosynth validate`` writes for the default suite's ``grey_plates_ratio`` case
(maps, a curve, wide metric tables) and the worked example's soot case (docs/own-method.md).  A script added to a
copy of the page writes what it measured into the title, which ``--dump-dom`` prints; a screenshot is taken at the
same width (``PYROSYNTH_REPORT_SCREENSHOT=PATH`` keeps a copy).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
WIDTH_PX = 1400

_PROBE = """<script>
window.addEventListener('load', () => {
  const d = document.documentElement;
  const imgs = Array.from(document.images);
  const result = {
    scrollWidth: d.scrollWidth,
    innerWidth: window.innerWidth,
    images: imgs.length,
    unloaded: imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.alt),
    noAlt: imgs.filter(i => !i.alt).length,
    h1: document.querySelectorAll('h1').length,
  };
  document.title = 'PYROSYNTH-CHECK ' + JSON.stringify(result);
});
</script>"""


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None and shutil.which("apt-get") and os.geteuid() == 0:
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        subprocess.run(["apt-get", "update", "-qq"], check=False, env=env, capture_output=True, timeout=600)
        subprocess.run(
            ["apt-get", "install", "-y", "-qq", "chromium"], check=False, env=env, capture_output=True, timeout=900
        )
        exe = shutil.which("chromium")
    if exe is None:
        pytest.fail("headless Chromium is needed: apt-get install chromium (Debian), or run .ci/setup.sh as root")
    return exe


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    """report.html of two real cases, as ``pyrosynth validate`` writes it."""
    from pyrosynth.validation.suite import load_suite
    from pyrosynth.validation.validate import run_suite

    out = tmp_path_factory.mktemp("report")
    default = load_suite("default")
    example = load_suite(
        ROOT / "docs/examples/my_method/suite.toml",
        plugins=(str(ROOT / "docs/examples/my_method/my_method/__init__.py"),),
    )
    from dataclasses import replace

    suite = replace(
        default, name="browser", cases=(*[c for c in default.cases if c.name == "grey_plates_ratio"], *example.cases)
    )
    card, _ = run_suite(
        suite,
        out,
        oracle=False,
        progress=False,
        say=lambda m: None,
        plugins=(str(ROOT / "docs/examples/my_method/my_method/__init__.py"),),
    )
    assert len(card["cases"]) == 2
    return out / "report.html"


def _browser(exe: str, tmp: Path, *args: str) -> subprocess.CompletedProcess:
    argv = [
        exe,
        "--headless=new",
        "--no-sandbox",  # CI runs as root
        "--disable-gpu",
        "--hide-scrollbars",
        f"--user-data-dir={tmp / 'profile'}",
        "--virtual-time-budget=15000",
        *args,
    ]
    return subprocess.run(argv, capture_output=True, text=True, timeout=180)


def test_report_fits_1400_px_and_every_image_loads(report, tmp_path):
    exe = _chromium()
    page = tmp_path / "probe.html"
    page.write_text(report.read_text(encoding="utf-8").replace("</body>", _PROBE + "</body>"), encoding="utf-8")
    r = _browser(exe, tmp_path, f"--window-size={WIDTH_PX},1000", "--dump-dom", page.as_uri())
    m = re.search(r"<title>PYROSYNTH-CHECK (.*?)</title>", r.stdout, flags=re.S)
    assert m, f"the page's probe did not run: {r.stderr[-2000:]}"
    result = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert result["innerWidth"] == WIDTH_PX
    assert result["scrollWidth"] <= WIDTH_PX, f"the page is {result['scrollWidth']} px wide: something overflows"
    assert result["images"] >= 1 and result["unloaded"] == [], result
    assert result["noAlt"] == 0 and result["h1"] == 1
    shot = tmp_path / "report_1400.png"
    r = _browser(exe, tmp_path, f"--window-size={WIDTH_PX},2400", f"--screenshot={shot}", report.as_uri())
    assert shot.exists() and shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", r.stderr[-2000:]
    keep = os.environ.get("PYROSYNTH_REPORT_SCREENSHOT")
    if keep:
        shutil.copyfile(shot, keep)
