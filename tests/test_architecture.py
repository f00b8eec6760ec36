"""The layout shows the architecture, and the architecture holds.

Every module of the package is parsed (not imported) and its imports of ``pyrosynth`` modules collected, at
module level and inside functions alike (a lazy import is still a dependency). Checked:

- layers: ``scenes`` imports no other part; ``sim`` imports ``scenes`` only; ``sim.physics`` imports no other
  part of ``sim``; ``recon`` imports only ``recon`` and ``sim.physics``, and nothing it reaches through them
  (the transitive closure) is outside those two, so recon never sees ``scenes``, the renderer or ground truth;
- no import cycle between modules;
- no module imports another module's private name, nor a private module of another package;
- no dispatch through ``"module:function"`` strings (``importlib.import_module`` / ``__import__``);
- recon names no ground-truth file.

A second check imports every recon module in a fresh interpreter and asserts that neither Mitsuba, Dr.Jit nor
``pyrosynth.scenes`` was loaded.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PARTS = ("scenes", "sim", "recon", "validation")
#: What each part may import, by module-name prefix (its own modules are always allowed).
ALLOWED = {
    "pyrosynth.scenes": ("pyrosynth.scenes",),
    "pyrosynth.sim.physics": ("pyrosynth.sim.physics", "pyrosynth.scenes"),
    "pyrosynth.sim": ("pyrosynth.sim", "pyrosynth.scenes"),
    "pyrosynth.recon": ("pyrosynth.recon", "pyrosynth.sim.physics"),
    "pyrosynth.validation": (
        "pyrosynth.validation",
        "pyrosynth.recon",
        "pyrosynth.sim",
        "pyrosynth.scenes",
        "pyrosynth",
    ),  # the CLI's --version
}
RENDERER = ("mitsuba", "drjit")
GROUND_TRUTH_WORDS = (
    "ground_truth",
    "groundtruth",
    "truth.exr",
    "gt.exr",
    "fields.npz",
    "microlenses.npz",
    "principal_rays.exr",
    "sensor_truth",
)


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(["pyrosynth", *parts])


def package_modules() -> dict[str, Path]:
    out = {"pyrosynth": ROOT / "__init__.py"}
    for part in PARTS:
        for p in sorted((ROOT / part).rglob("*.py")):
            out[module_name(p)] = p
    return out


MODULES = package_modules()


def resolve(name: str) -> str | None:
    """The package module that ``import name`` (or ``from name import x``) loads last; None outside pyrosynth."""
    if name != "pyrosynth" and not name.startswith("pyrosynth."):
        return None
    while name not in MODULES:
        name = name.rpartition(".")[0]
    return name


def imports_of(tree: ast.AST, here: str) -> list[tuple[str, list[str], int]]:
    """(module, names imported from it, line) for every import statement, relative ones resolved."""
    out = []
    pkg = here if MODULES[here].name == "__init__.py" else here.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, [], node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            names = [a.name for a in node.names]
            out.append((base, names, node.lineno))
            # ``from pkg import module``: the module is a dependency too
            out += [(f"{base}.{n}", [], node.lineno) for n in names if f"{base}.{n}" in MODULES]
    return out


def graph() -> dict[str, set[str]]:
    deps: dict[str, set[str]] = {}
    for mod, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        deps[mod] = {r for name, _, _ in imports_of(tree, mod) if (r := resolve(name)) and r != mod}
    return deps


DEPS = graph()


def part_of(mod: str) -> str:
    for prefix in sorted(ALLOWED, key=len, reverse=True):
        if mod == prefix or mod.startswith(prefix + "."):
            return prefix
    return "pyrosynth"


def violations_of_layers(deps: dict[str, set[str]]) -> list[str]:
    bad = []
    for mod, targets in deps.items():
        part = part_of(mod)
        if part == "pyrosynth":
            continue
        for t in targets:
            if not any(t == a or t.startswith(a + ".") for a in ALLOWED[part]):
                bad.append(f"{mod} imports {t}")
    return sorted(bad)


def cycles(deps: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in deps.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10_000)
    for v in deps:
        if v not in index:
            visit(v)
    return out


def test_every_module_is_in_a_listed_package():
    """pyproject's package list covers every folder that holds modules (else the wheel leaves them out)."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    folders = {module_name(p.parent / "__init__.py") for p in MODULES.values()}
    assert folders <= listed, f"not in pyproject's packages: {sorted(folders - listed)}"
    missing_init = sorted(str(p.parent) for p in MODULES.values() if not (p.parent / "__init__.py").exists())
    assert not missing_init, f"folders without __init__.py: {missing_init}"


def test_layers():
    assert violations_of_layers(DEPS) == []


def test_no_import_cycles():
    assert cycles(DEPS) == []


def test_recon_reaches_only_recon_and_physics():
    """The transitive closure of recon's imports stays inside recon and sim.physics, and never reaches scenes."""
    seen, todo = set(), [m for m in MODULES if m.startswith("pyrosynth.recon")]
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo += DEPS[m]
    outside = sorted(
        m
        for m in seen
        if not m.startswith(("pyrosynth.recon", "pyrosynth.sim.physics")) and m not in ("pyrosynth", "pyrosynth.sim")
    )
    assert outside == []


def private_imports(tree: ast.AST, mod: str) -> list[str]:
    """Imports of another module's private names, or of a private module outside its own package."""
    own_pkg = mod if MODULES[mod].name == "__init__.py" else mod.rpartition(".")[0]
    bad = []
    for name, names, line in imports_of(tree, mod):
        target = resolve(name)
        if target is None or target == mod:
            continue
        private_mod = any(p.startswith("_") for p in target.split(".")[1:])
        target_pkg = target.rpartition(".")[0] if MODULES[target].name != "__init__.py" else target
        if private_mod and not own_pkg.startswith(target_pkg):
            bad.append(f"line {line}: private module {target}")
        bad += [
            f"line {line}: {target}.{n}"
            for n in names
            if n.startswith("_") and not n.startswith("__") and f"{target}.{n}" not in MODULES
        ]
    # a private name reached through an imported module: ``from pyrosynth.x import m`` / ``import ... as m``
    # then ``m._name``
    aliases: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for a in node.names:
                if f"{node.module}.{a.name}" in MODULES:
                    aliases[a.asname or a.name] = f"{node.module}.{a.name}"
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.asname and a.name in MODULES:
                    aliases[a.asname] = a.name
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in aliases
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
            and aliases[node.value.id] != mod
        ):
            bad.append(f"line {node.lineno}: {aliases[node.value.id]}.{node.attr}")
    return bad


@pytest.mark.parametrize("mod", sorted(MODULES), ids=str)
def test_no_private_names_across_modules(mod):
    assert private_imports(ast.parse(MODULES[mod].read_text(encoding="utf-8")), mod) == []


#: Modules that import by name on purpose: ``--plugin MODULE`` imports the user's own module, named on the command
#: line (the package's own code never dispatches through a string).
IMPORTS_BY_NAME = {"pyrosynth.validation.plugins"}


@pytest.mark.parametrize("mod", sorted(set(MODULES) - IMPORTS_BY_NAME), ids=str)
def test_no_string_dispatch(mod):
    tree = ast.parse(MODULES[mod].read_text(encoding="utf-8"))
    calls = [
        n.lineno
        for n in ast.walk(tree)
        if isinstance(n, ast.Call)
        and getattr(n.func, "id", getattr(n.func, "attr", "")) in ("import_module", "__import__")
    ]
    assert calls == [], f"importlib dispatch at lines {calls}"


@pytest.mark.parametrize("mod", sorted(m for m in MODULES if m.startswith("pyrosynth.recon")), ids=str)
def test_recon_never_names_ground_truth(mod):
    tree = ast.parse(MODULES[mod].read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            low = node.value.lower()
            assert not any(w in low for w in GROUND_TRUTH_WORDS), f"string {node.value[:60]!r}"


def test_recon_imports_load_no_renderer_and_no_scenes():
    mods = sorted(m for m in MODULES if m.startswith("pyrosynth.recon"))
    code = (
        "import sys\n"
        + "".join(f"import {m}\n" for m in mods)
        + "bad = [m for m in sys.modules if m.split('.')[0] in ('mitsuba', 'drjit') or m.startswith('pyrosynth.scenes')"
        " or (m.startswith('pyrosynth.sim.') and not m.startswith('pyrosynth.sim.physics'))]\nprint(bad)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_the_checks_can_fail():
    """Each checker catches a planted violation."""
    planted = {
        "pyrosynth.recon.a": {"pyrosynth.scenes.fields"},
        "pyrosynth.sim.physics.b": {"pyrosynth.sim.mitsuba.render"},
        "pyrosynth.scenes.c": {"pyrosynth.sim.physics.radiometry"},
    }
    assert violations_of_layers(planted) == [
        "pyrosynth.recon.a imports pyrosynth.scenes.fields",
        "pyrosynth.scenes.c imports pyrosynth.sim.physics.radiometry",
        "pyrosynth.sim.physics.b imports pyrosynth.sim.mitsuba.render",
    ]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    tree = ast.parse("from pyrosynth.sim.mitsuba.scene import _hidden\nfrom pyrosynth.recon._checks import describe\n")
    assert private_imports(tree, "pyrosynth.validation.suite") == [
        "line 1: pyrosynth.sim.mitsuba.scene._hidden",
        "line 2: private module pyrosynth.recon._checks",
    ]
    assert private_imports(ast.parse("from pyrosynth.recon._checks import describe\n"), "pyrosynth.recon.ratio") == []
    tree = ast.parse("from pyrosynth.sim.physics import radiometry as rad\nrad._hidden(1)\n")
    assert private_imports(tree, "pyrosynth.sim.truth.surface") == ["line 2: pyrosynth.sim.physics.radiometry._hidden"]
