"""Every example in README.md and docs/*.md runs as written.

The fenced code blocks of each page are collected by their language:

- ``python`` / ``py``: executed in this process, each block in a fresh namespace, its stdout captured;
- ``sh`` / ``bash`` / ``shell``: run with ``bash -euo pipefail``;
- ``console``: its ``$ `` lines are run as one bash script (the other lines are output, not compared);
- anything else (``text`` for usage synopses, ``toml`` for file contents, ...) is not run; ``toml`` blocks
  must parse.

An HTML comment on the line right before an opening fence marks the block:

- ``<!-- not-run: REASON -->``: never run here (REASON is required, e.g. "starts a cluster");
- ``<!-- slow: REASON -->``: run only by the slow test (``-m slow``);
- ``<!-- output -->`` before a ``text`` block: the stdout of the run block just before it must equal it.

The blocks of one page run in order (the fast test all but the slow ones, the slow test all of them) in one
working folder: a temporary folder holding symbolic links to the checkout's top-level entries, so the repository
paths the examples use (``scenes/datasets/smoke.toml``, ``.ci/libllvm.sh``) resolve, while what they write
(``out/...``) lands in the temporary folder and never in the checkout. ``.venv`` there is the environment running these tests, and its ``bin/`` is first on PATH; the
tests set ``BROWSER=true`` (a browser that opens nothing) for the tour's last step.

Also checked: every repository path and ``pyrosynth.*`` name a page quotes exists, every relative link
resolves, the README starts with its two commands and stays short, and its tour is run.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib
import io
import os
import re
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = (README, *sorted((ROOT / "docs").glob("*.md")))
PYTHON = {"python", "py"}
SHELL = {"sh", "bash", "shell", "console"}
#: The README is what a newcomer reads in five minutes (issue #11).
README_MAX_LINES = 200
#: Wall-clock limit of one shell block [s]; the slowest (the full default suite) takes ~70 s on 2 cores.
BLOCK_TIMEOUT_S = 900
#: Top-level entries of the checkout that the examples' working folder does not link to.
NOT_LINKED = {".git", ".venv", "out", ".pytest_cache", "__pycache__", "build"}

_FENCE = re.compile(r"^(\s*)(`{3,}|~{3,})\s*([\w+-]*)\s*$")
_MARKER = re.compile(r"^\s*<!--\s*(not-run|slow|output)\s*(?::(.*?))?\s*-->\s*$")
_MARKER_LIKE = re.compile(r"^\s*<!--\s*(not[ _-]?run|slow|output|skip)\b", re.IGNORECASE)


@dataclass(frozen=True, slots=True, kw_only=True)
class Block:
    """One fenced code block of a page."""

    page: Path
    line: int  # 1-based line of the opening fence
    lang: str
    code: str
    marker: str | None  # "not-run", "slow", "output" or None
    reason: str
    expected: str | None = None  # the output block that follows it, if any

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"

    @property
    def runs(self) -> bool:
        return self.lang in PYTHON | SHELL and self.marker != "not-run"


def _closes(fence: str, line: str) -> bool:
    """Whether ``line`` closes a code block opened with ``fence`` (same character, at least as many)."""
    return re.fullmatch(rf"\s*{re.escape(fence[0])}{{{len(fence)},}}\s*", line) is not None


def _prose_lines(lines: list[str]) -> list[int]:
    """Indices of the lines outside code blocks."""
    keep, fence = [], None
    for n, line in enumerate(lines):
        if fence is not None:
            fence = None if _closes(fence, line) else fence
        elif m := _FENCE.match(line):
            fence = m.group(2)
        else:
            keep.append(n)
    return keep


def _prose(page: Path) -> str:
    """The page without its code blocks."""
    lines = page.read_text(encoding="utf-8").splitlines()
    return "\n".join(lines[n] for n in _prose_lines(lines))


def parse_page(page: Path) -> list[Block]:
    """The fenced blocks of ``page``, in order; an ``output`` block is attached to the run block before it."""
    lines = page.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, fence, lang = m.groups()
        j = i + 1
        while j < len(lines) and not _closes(fence, lines[j]):
            j += 1
        assert j < len(lines), f"{page.name}:{i + 1}: unclosed code fence"
        code = "\n".join(line[len(indent) :] if line.startswith(indent) else line for line in lines[i + 1 : j])
        marker, reason = None, ""
        mm = _MARKER.match(lines[i - 1]) if i > 0 else None
        if mm:
            marker, reason = mm.group(1), (mm.group(2) or "").strip()
        if page == README and i == 0:  # the README's opening block: its two commands, which CI itself runs
            marker, reason = "not-run", README_TOP_REASON
        blocks.append(Block(page=page, line=i + 1, lang=lang.lower(), code=code + "\n", marker=marker, reason=reason))
        i = j + 1
    out: list[Block] = []
    for b in blocks:
        if b.marker == "output":
            assert out and out[-1].runs and out[-1].expected is None, (
                f"{b.where}: an output block must follow a block that runs"
            )
            out.append(dataclasses.replace(out.pop(), expected=b.code))
        else:
            out.append(b)
    return out


#: Why the README's opening block (``make demo``, ``make test``) is not run here: it opens the page with no
#: marker line above it, and the commands run anyway — ``.ci/run`` calls ``make test`` (which would run this
#: test again) and the slow example below runs the main job.
README_TOP_REASON = "CI runs `make test` itself (it would recurse here); the slow docs example runs the main job"

BLOCKS = {page: parse_page(page) for page in PAGES}


def _page_id(page: Path) -> str:
    return str(page.relative_to(ROOT))


def _sandbox(tmp_path: Path) -> Path:
    """A working folder that sees the checkout's files through symbolic links (outputs stay in it)."""
    for entry in ROOT.iterdir():
        if entry.name not in NOT_LINKED:
            (tmp_path / entry.name).symlink_to(entry)
    (tmp_path / ".venv").symlink_to(Path(sys.prefix))
    return tmp_path


def _shell_env(sandbox: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{sandbox / '.venv' / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["BROWSER"] = "true"  # `python -m webbrowser` then opens nothing
    if "DRJIT_LIBLLVM_PATH" not in env:
        found = subprocess.run(["bash", str(ROOT / ".ci" / "libllvm.sh")], capture_output=True, text=True)
        if found.returncode == 0:
            env["DRJIT_LIBLLVM_PATH"] = found.stdout.strip()
    return env


def _run_python(block: Block, cwd: Path) -> str:
    code = "\n" * block.line + block.code  # tracebacks then give the page's own line numbers
    buf = io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stdout(buf):
        exec(compile(code, str(block.page), "exec"), {"__name__": "docs_example"})  # noqa: S102 - our own docs
    return buf.getvalue()


def _run_shell(block: Block, cwd: Path, env: dict[str, str]) -> str:
    script = block.code
    if block.lang == "console":
        script = "\n".join(line[2:] for line in block.code.splitlines() if line.startswith("$ "))
    r = subprocess.run(
        ["bash", "-euo", "pipefail", "-c", script],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=BLOCK_TIMEOUT_S,
    )
    if r.returncode != 0:
        pytest.fail(
            f"{block.where}: exit status {r.returncode}\n{script}\n--- stdout\n{r.stdout[-3000:]}"
            f"\n--- stderr\n{r.stderr[-3000:]}"
        )
    return r.stdout


def _run_page(page: Path, tmp_path: Path, *, slow: bool) -> None:
    out_existed = (ROOT / "out").exists()
    sandbox = _sandbox(tmp_path)
    env = _shell_env(sandbox)
    for block in BLOCKS[page]:
        if not block.runs or (block.marker == "slow" and not slow):
            continue
        stdout = _run_python(block, sandbox) if block.lang in PYTHON else _run_shell(block, sandbox, env)
        if block.expected is not None:
            assert stdout.strip() == block.expected.strip(), f"{block.where}: printed\n{stdout}"
    assert out_existed or not (ROOT / "out").exists(), f"{_page_id(page)} wrote into the checkout's out/"


FAST_PAGES = [p for p in PAGES if any(b.runs and b.marker != "slow" for b in BLOCKS[p])]
SLOW_PAGES = [p for p in PAGES if any(b.runs and b.marker == "slow" for b in BLOCKS[p])]


@pytest.mark.parametrize("page", FAST_PAGES, ids=_page_id)
def test_examples_run(page, tmp_path):
    _run_page(page, tmp_path, slow=False)


@pytest.mark.slow
@pytest.mark.parametrize("page", SLOW_PAGES, ids=_page_id)
def test_examples_run_with_the_slow_ones(page, tmp_path):
    _run_page(page, tmp_path, slow=True)


def test_every_fence_names_its_language_and_every_marker_its_reason():
    for page in PAGES:
        lines = page.read_text(encoding="utf-8").splitlines()
        for n in _prose_lines(lines):
            line = lines[n]
            if _MARKER_LIKE.search(line):
                m = _MARKER.match(line)
                assert m, f"{page.name}:{n + 1}: malformed marker {line.strip()!r}"
                assert n + 1 < len(lines) and _FENCE.match(lines[n + 1]), (
                    f"{page.name}:{n + 1}: a marker belongs on the line right before a code fence"
                )
        for b in BLOCKS[page]:
            assert b.lang, f"{b.where}: a code fence must name its language (text for a synopsis)"
            if b.marker in ("not-run", "slow"):
                assert b.reason, f"{b.where}: a {b.marker} marker needs a reason: <!-- {b.marker}: REASON -->"
                assert b.lang in PYTHON | SHELL, f"{b.where}: {b.marker} marker on a {b.lang} block, which never runs"


def test_toml_blocks_parse():
    for page in PAGES:
        for b in BLOCKS[page]:
            if b.lang == "toml":
                tomllib.loads(b.code)


def test_readme_starts_with_its_two_commands_and_its_tour_runs():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines; the docs/ pages hold the reference"
    first = BLOCKS[README][0]
    assert first.line == 1, "README.md must start with its two commands"
    assert first.lang == "sh" and first.marker == "not-run"
    commands = [line.split("#")[0].strip() for line in first.code.splitlines() if line.split("#")[0].strip()]
    assert commands == ["make demo", "make test"]
    text = "\n".join(lines)
    start = text.index("\n## A five-command tour")
    end = text.index("\n## ", start + 1)
    first_line, last_line = text[:start].count("\n") + 1, text[:end].count("\n") + 1
    tour = [b for b in BLOCKS[README] if first_line < b.line < last_line]
    assert len(tour) >= 5 and all(b.runs and b.marker is None for b in tour), [b.where for b in tour]


def _slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower().replace("`", "")).replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    return {_slug(m) for m in re.findall(r"^#{1,6} (.+)$", _prose(page), flags=re.MULTILINE)}


def test_links_resolve_and_the_readme_links_every_page():
    readme_targets = set()
    for page in PAGES:
        for target in re.findall(r"\]\(([^)\s]+)\)", _prose(page)):
            if re.match(r"^[a-z]+:", target):
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            assert dest.exists(), f"{_page_id(page)}: link to a missing {target!r}"
            if anchor and dest.suffix == ".md":
                assert anchor in _anchors(dest), f"{_page_id(page)}: no heading for the anchor in {target!r}"
            if page == README:
                readme_targets.add(dest)
    assert set(PAGES[1:]) <= readme_targets, "README.md must link every docs/ page"


_REPO_PATH = re.compile(r"`((?:scenes|sim|recon|validation|tests|benchmarks|docs|\.ci)/[^`\s<>…]*)`")
_NAME = re.compile(r"`(pyrosynth(?:\.\w+)+)")


def _resolve(name: str) -> object:
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(name)


def test_quoted_repository_paths_and_names_exist():
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for rel in sorted(set(_REPO_PATH.findall(text))):
            found = list(ROOT.glob(rel)) if "*" in rel else (ROOT / rel).exists()
            assert found, f"{_page_id(page)} quotes {rel!r}, which is not in the repository"
        for name in sorted(set(_NAME.findall(text))):
            try:
                _resolve(name)
            except (ImportError, AttributeError) as exc:
                pytest.fail(f"{_page_id(page)} quotes {name!r}: {exc}")
