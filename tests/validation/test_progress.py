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


def test_a_message_during_a_bar_gets_a_line_of_its_own(monkeypatch):
    """``pyrosynth: case ...`` while the suite's bar is drawn: the bar is cleared, the line printed, the bar drawn
    again below it (without beside_bars the message began right after the bar's text, on its line)."""
    import sys

    from pyrosynth.validation.progress import beside_bars

    out = _Terminal()
    monkeypatch.setattr(sys, "stderr", out)
    bar = Progress(3, "suite demo")
    beside_bars(lambda m: print(f"pyrosynth: {m}", file=sys.stderr))("case one")
    text = out.getvalue()
    at = text.index("pyrosynth: case one\n")
    assert "0/3" in text[:at] and "0/3" in text[at:], text  # drawn before, drawn again after
    assert text[at - 1] == "\r" and text[:at].rstrip("\r").endswith(" " * 10), text  # the bar's line blanked first
    bar.close()
