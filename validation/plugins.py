"""Methods from outside pyrosynth: entry points, ``--plugin`` modules and registries handed to the harness.

Three ways in, one result (an :class:`Extensions`: extended registries put in use with
:func:`pyrosynth.recon.registry.using_registries`, and what each external entry is):

1. **Entry points** of an installed package, one group per registry (:data:`KINDS`)::

       [project.entry-points."pyrosynth.methods"]
       ratio_band_median3 = "my_method:RATIO_BAND_MEDIAN3"   # a MethodInfo (or a list of them)

2. **A plugin module** (``pyrosynth validate --plugin MODULE``, ``pyrosynth ablate --plugin MODULE``): a
   dotted module name on ``sys.path`` (the current folder included) or a path to a ``.py`` file.  The
   module lists its entries in module-level tuples named as the registries (``METHODS``,
   ``CALIBRATION_MODELS``, ``STEREO_MATCHERS``, ``TOMOGRAPHY_SOLVERS``, ...; :data:`KINDS`); importing it registers nothing
   anywhere.
3. **Python**: ``run_suite(..., methods=..., calibration_models=...)`` with entries (or a registry
   extended by ``Registry.with_entry``).

An entry whose name is already taken by another entry is refused (ValueError); the same object
arriving twice (an entry point also given as ``--plugin``) counts once.  Provenance records each
external entry's module, its function, the version of the distribution that holds it and the SHA-256
of its module's source file.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import inspect
import sys
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from pyrosynth.recon.registry import Registry, active, using_registries

__all__ = ["KINDS", "Kind", "ExternalEntry", "Extensions", "extensions", "kinds"]


@dataclass(frozen=True, slots=True)
class Kind:
    """One extensible registry: its keyword, entry-point group, plugin-module attribute and entry type."""

    keyword: str  #: ``run_suite`` keyword (``methods``)
    group: str  #: entry-point group (``pyrosynth.methods``)
    attribute: str  #: plugin-module attribute (``METHODS``)
    registry: Registry  #: the built-in registry
    entry_type: type  #: the class of its entries


#: Keywords of the extensible registries (the 3D steps' too).
KINDS: tuple[str, ...] = (
    "methods",
    "calibration_models",
    "frame_cleanups",
    "stereo_calibrations",
    "stereo_matchers",
    "normal_estimators",
    "plenoptic_steps",
    "tomography_solvers",
)


def kinds() -> dict[str, Kind]:
    """Every extensible registry by keyword (imports the recon modules that hold them)."""
    from pyrosynth.recon.plenoptic_steps import PLENOPTIC_STEPS, PlenopticStepInfo
    from pyrosynth.recon.registry import CALIBRATION_MODELS, METHODS, CalibrationModelInfo, MethodInfo
    from pyrosynth.recon.stereo_pipeline import (
        FRAME_CLEANUPS,
        NORMAL_ESTIMATORS,
        STEREO_CALIBRATIONS,
        STEREO_MATCHERS,
        StepInfo,
    )
    from pyrosynth.recon.tomography_solvers import SOLVERS, SolverInfo

    table = {
        "methods": (METHODS, MethodInfo),
        "calibration_models": (CALIBRATION_MODELS, CalibrationModelInfo),
        "frame_cleanups": (FRAME_CLEANUPS, StepInfo),
        "stereo_calibrations": (STEREO_CALIBRATIONS, StepInfo),
        "stereo_matchers": (STEREO_MATCHERS, StepInfo),
        "normal_estimators": (NORMAL_ESTIMATORS, StepInfo),
        "plenoptic_steps": (PLENOPTIC_STEPS, PlenopticStepInfo),
        "tomography_solvers": (SOLVERS, SolverInfo),
    }
    return {
        k: Kind(keyword=k, group=f"pyrosynth.{k}", attribute=k.upper(), registry=reg, entry_type=cls)
        for k, (reg, cls) in table.items()
    }


@dataclass(frozen=True, slots=True, kw_only=True)
class ExternalEntry:
    """What provenance records of one entry from outside the package.

    Parameters
    ----------
    kind : str            Registry keyword (``methods``).
    name : str            Entry name.
    module : str          Module that provided it (the plugin module, the entry point's module; for an entry
                          handed in from Python, its function's module).
    function : str        Its function's qualified name (``module.name``).
    version : str         Version of the distribution holding the module (or the module's ``__version__``).
    source_sha256 : str   SHA-256 of the module's source file.
    origin : str          How it came in: ``entry point NAME (DIST)``, ``--plugin MODULE`` or ``python``.
    """

    kind: str
    name: str
    module: str
    function: str
    version: str
    source_sha256: str
    origin: str

    def record(self) -> dict[str, str]:
        """JSON-ready."""
        return {
            "kind": self.kind,
            "name": self.name,
            "module": self.module,
            "function": self.function,
            "version": self.version,
            "source_sha256": self.source_sha256,
            "origin": self.origin,
        }


@dataclass(frozen=True, slots=True)
class Extensions:
    """Registries extended with entries from outside, and those entries."""

    registries: tuple[Registry, ...]
    external: tuple[ExternalEntry, ...]

    @contextmanager
    def active(self) -> Iterator[Extensions]:
        """Put the extended registries in use for the block."""
        with using_registries(*self.registries):
            yield self

    def record(self) -> list[dict[str, str]]:
        """Provenance of the external entries (JSON-ready)."""
        return [e.record() for e in self.external]


def _function(info: Any) -> Any:
    return getattr(info, "function", None) or getattr(info, "fit", None)


def _qualname(info: Any) -> str:
    fn = _function(info)
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', repr(fn))}"


def _source_sha256(module_name: str) -> str:
    mod = sys.modules.get(module_name)
    try:
        path = inspect.getsourcefile(mod) if mod is not None else None
    except TypeError:  # a built-in module
        path = None
    if not path or not Path(path).is_file():
        return "unknown"
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@functools.cache
def _packages_distributions() -> Mapping[str, list[str]]:
    return metadata.packages_distributions()


def _version(module_name: str, dist: Any = None) -> str:
    if dist is not None:
        return f"{dist.metadata['Name']} {dist.version}"
    top = module_name.split(".")[0]
    names = _packages_distributions().get(top, [])
    for n in names:
        try:
            return f"{n} {metadata.version(n)}"
        except metadata.PackageNotFoundError:
            continue
    v = getattr(sys.modules.get(top), "__version__", None)
    return str(v) if v is not None else "unknown (not an installed distribution)"


def _entries(obj: Any, kind: Kind, where: str) -> list[Any]:
    """``obj`` as a list of entries of ``kind`` (one entry, a sequence of them, or a Registry)."""
    if isinstance(obj, Registry):
        items = [obj.entries[n] for n in obj.names()]
    elif isinstance(obj, kind.entry_type):
        items = [obj]
    elif isinstance(obj, Iterable) and not isinstance(obj, (str, bytes, Mapping)):
        items = list(obj)
    else:
        raise ValueError(
            f"{where}: expected a {kind.entry_type.__name__} or a sequence of them for {kind.keyword}; "
            f"got {type(obj).__name__}"
        )
    for it in items:
        if not isinstance(it, kind.entry_type):
            raise ValueError(
                f"{where}: {kind.keyword} entries must be {kind.registry.what} entries "
                f"({kind.entry_type.__module__}.{kind.entry_type.__name__}); got {type(it).__name__}"
            )
    return items


class _PluginError(ValueError):
    """A ``--plugin`` argument that names no importable module (the message names it)."""


def _import_plugin(spec: str) -> Any:
    """A ``--plugin`` module: a dotted name (the current folder is searched too) or a ``.py`` file."""
    try:
        if spec.endswith(".py"):
            path = Path(spec).resolve()
            if not path.is_file():
                raise _PluginError(f"--plugin {spec!r}: no such file")
            package = path.name == "__init__.py"  # a package's folder: imported under the folder's name
            name = path.parent.name if package else path.stem
            if name in sys.modules and getattr(sys.modules[name], "__file__", None) == str(path):
                return sys.modules[name]
            mspec = importlib.util.spec_from_file_location(
                name, path, submodule_search_locations=[str(path.parent)] if package else None
            )
            if mspec is None or mspec.loader is None:
                raise _PluginError(f"--plugin {spec!r}: not an importable Python file")
            mod = importlib.util.module_from_spec(mspec)
            sys.modules[name] = mod
            try:
                mspec.loader.exec_module(mod)
            except BaseException:
                del sys.modules[name]
                raise
            return mod
        if not spec or not all(part.isidentifier() for part in spec.split(".")):
            raise _PluginError(f"--plugin {spec!r}: not a module name (a.b.c) or a .py file")
        cwd = str(Path.cwd())
        if cwd not in sys.path and "" not in sys.path:
            sys.path.append(cwd)  # as `python -m` would: a module beside the user finds its way in
        return importlib.import_module(spec)
    except ModuleNotFoundError as exc:
        if exc.name is not None and (spec.endswith(".py") or not (spec + ".").startswith(exc.name + ".")):
            raise ValueError(f"--plugin {spec!r}: cannot import it (it imports {exc.name!r}: no such module)") from None
        raise ValueError(f"--plugin {spec!r}: no module named {exc.name!r}") from None
    except _PluginError:
        raise
    except Exception as exc:  # noqa: BLE001 - the module's own code failed (ImportError, SyntaxError, a raise): one line
        raise ValueError(f"--plugin {spec!r}: cannot import it ({type(exc).__name__}: {exc})") from None


def extensions(
    *,
    plugins: Iterable[str] = (),
    entry_points: bool = True,
    **given: Any,
) -> Extensions:
    """The registries in use (:func:`pyrosynth.recon.registry.active`) extended from outside.

    Parameters
    ----------
    plugins : iterable of str   Plugin modules (module docstring, way 2).
    entry_points : bool         Read the installed packages' entry points (way 1).
    **given                     Keyword of :data:`KINDS` -> an entry, a sequence of entries or a registry
                                (way 3; a registry's entries that the built-in one lacks are its external ones).

    Raises
    ------
    ValueError  An unknown keyword, a module that cannot be imported or lists no entries, an entry of the wrong
                type, a name taken by another entry, an entry point that fails to load.
    """
    table = kinds()
    unknown = sorted(set(given) - set(table))
    if unknown:
        raise ValueError(f"unknown registry keyword(s) {unknown}; extensible registries are {list(table)}")
    # kind -> list of (entry, origin, distribution, module that provided it)
    found: dict[str, list[tuple[Any, str, Any, str | None]]] = {k: [] for k in table}
    if entry_points:
        installed = metadata.entry_points()
        for k, kind in table.items():
            for ep in installed.select(group=kind.group):
                dist = getattr(ep, "dist", None)
                origin = f"entry point {ep.name!r} of group {kind.group}" + (
                    f" ({dist.metadata['Name']})" if dist is not None else ""
                )
                try:
                    obj = ep.load()
                except Exception as exc:  # noqa: BLE001 - a broken installed package: one line, naming it
                    raise ValueError(f"{origin}: {ep.value!r} fails to load ({type(exc).__name__}: {exc})") from None
                found[k] += [(e, origin, dist, ep.module) for e in _entries(obj, kind, origin)]
    for spec in plugins:
        mod = _import_plugin(str(spec))
        listed = [k for k, kind in table.items() if hasattr(mod, kind.attribute)]
        if not listed:
            names = ", ".join(kind.attribute for kind in table.values())
            raise ValueError(f"--plugin {spec!r}: the module lists no entries (module-level {names})")
        for k in listed:
            kind = table[k]
            where = f"--plugin {spec!r} {kind.attribute}"
            entries = _entries(getattr(mod, kind.attribute), kind, where)
            found[k] += [(e, f"--plugin {spec}", None, mod.__name__) for e in entries]
    for k, obj in given.items():
        if obj is None:
            continue
        kind = table[k]
        found[k] += [(e, "python", None, None) for e in _entries(obj, kind, f"{k}=")]
    registries, external = [], []
    for k, items in found.items():
        if not items:
            continue
        kind = table[k]
        reg = active(kind.registry)
        came_from: dict[str, str] = {}
        for info, origin, dist, provider in items:
            have = reg.entries.get(info.name)
            if have is info or kind.registry.entries.get(info.name) is info:
                continue  # arrived twice (entry point and --plugin), or a built-in entry of a handed registry
            if have is not None:
                by = came_from.get(info.name) or ("pyrosynth" if info.name in kind.registry else "the registry in use")
                raise ValueError(
                    f"{origin}: {kind.registry.what} {info.name!r} is already registered by {by} ({_qualname(have)})"
                )
            came_from[info.name] = origin
            reg = reg.with_entry(info)
            module = provider or getattr(_function(info), "__module__", None) or "unknown"
            external.append(
                ExternalEntry(
                    kind=k,
                    name=info.name,
                    module=module,
                    function=_qualname(info),
                    version=_version(module, dist),
                    source_sha256=_source_sha256(module),
                    origin=origin,
                )
            )
        registries.append(reg)
    # entries already in use from an enclosing block are external too: provenance keeps them
    for k, kind in table.items():
        in_use = active(kind.registry)
        if in_use is kind.registry:
            continue
        for name in in_use.names():
            if name not in kind.registry and not any(e.kind == k and e.name == name for e in external):
                module = getattr(_function(in_use[name]), "__module__", None) or "unknown"
                external.append(
                    ExternalEntry(
                        kind=k,
                        name=name,
                        module=module,
                        function=_qualname(in_use[name]),
                        version=_version(module),
                        source_sha256=_source_sha256(module),
                        origin="in use (using_registries)",
                    )
                )
    return Extensions(registries=tuple(registries), external=tuple(external))
