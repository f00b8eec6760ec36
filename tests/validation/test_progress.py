"""Progress bars (tqdm): one updating line per stage on a terminal, nothing off a terminal or with --no-progress."""

from __future__ import annotations

import io
from pathlib import Path

from _cli import run_cli as cli

from pyrosynth.validation.progress import Progress

ROOT = Path(__file__).resolve().parents[2]


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_terminal_gets_one_updating_line():
    out = _Terminal()
    bar = Progress(4, "suite demo", stream=out)
    for k in range(4):
        bar.advance(failed=k == 1)
    text = out.getvalue()
    assert "suite demo" in text and "4/4" in text and "failed=1" in text
    assert (
        text.count("\n") <= 1 and text.count("\r") >= 2
    )  # redrawn in place (tqdm: at most every 0.1 s), one line left
    bar.close()  # idempotent
    assert bar.done == 4 and bar.failed == 1


def test_resumed_stages_start_from_what_is_done():
    out = _Terminal()
    Progress(6, "dataset", stream=out, done=4).advance(2)
    assert "6/6" in out.getvalue() and "4/6" in out.getvalue()


def test_no_terminal_no_output():
    out = io.StringIO()  # a log file, a pipe, CI
    with Progress(50, "ablation", stream=out) as bar:
        for _ in range(50):
            bar.advance()
    assert out.getvalue() == ""


def test_validate_writes_no_bar_into_a_log(tmp_path):
    """stderr captured (not a terminal): the case lines, and no bar, no line per update."""
    suite = ROOT / "docs" / "examples" / "my_method" / "suite.toml"
    r = cli("validate", "--suite", str(suite), "--plugin", "my_method", "--out", str(tmp_path / "o"), cwd=suite.parent)
    assert r.returncode == 0, r.stderr
    assert "%|" not in r.stderr and "1/1" not in r.stderr
    assert all(line.startswith("pyrosynth: ") for line in r.stderr.splitlines())
