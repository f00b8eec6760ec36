"""Dataset specifications (TOML): a base scene, parameter sweeps, cameras, sessions, seeds.

.. code-block:: toml

    [dataset]
    name = "smoke"
    base_scene = "../presets/demo.toml"   # relative to this file
    root_seed = 2026
    spp = 2                               # optional override of the scene's [render].spp
    resolution_scale = 0.5                # optional
    cameras = ["rgb", "nir"]              # optional subset of the scene's cameras
    sessions = ["darks", "blackbody"]     # calibration sessions rendered once per dataset (pyrosynth.validation.datasets.sessions)
    samples_per_point = 1                 # seeded random draws per grid point
    license = "cc-by-4.0"                 # optional: the dataset card's licence (SPDX-style id; default cc-by-4.0)
    splits = { train = 0.8, test = 0.2 }  # optional: fractions of the samples, drawn once from the root seed

    [[sweep]]                             # grid axis: every value
    key = "plate.back_plate.temperature"  # path to a value set in the base scene; array tables by name
    values = [800.0, 900.0]

    [[sweep]]                             # random axis: one seeded draw per sample
    key = "volume.flame.procedural.peak_temperature"
    uniform = [1600.0, 2000.0]            # or normal = [mean, std], or choice = [a, b, ...]

Samples are the Cartesian product of the grid axes (first axis slowest) times
``samples_per_point``.  Sample *i* gets its scene seed from
``SeedSequence(root_seed, spawn_key=(i, 0))`` and its random draws from
``SeedSequence(root_seed, spawn_key=(i, 1))``, so a sample's content never depends on
which worker renders it or in what order.  Every sample's scene is built and validated
before anything is rendered.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.scenes.checks import InputTypeError, check_keys, number, table_list, text, vector
from pyrosynth.scenes.resources import preset_path
from pyrosynth.scenes.scene_file import read_toml
from pyrosynth.sim.mitsuba.scene import Scene, parse_scene

__all__ = ["DatasetSpec", "Sweep", "SampleSpec", "load_dataset_spec", "sample_seed", "split_samples", "SPLIT_STREAM"]

#: spawn_key word of the splits' permutation (samples use (i, 0) and (i, 1)) [-].
SPLIT_STREAM = 0x73706C74


def split_samples(root_seed: int, sample_ids: list[str], fractions: dict[str, float]) -> dict[str, list[str]]:
    """Split name -> sample ids, in index order within each split (see :meth:`DatasetSpec.split_of`)."""
    if not fractions:
        return {}
    order = np.random.default_rng(np.random.SeedSequence(root_seed, spawn_key=(SPLIT_STREAM,))).permutation(
        len(sample_ids)
    )
    out, start = {}, 0
    names = list(fractions)
    for k, name in enumerate(names):
        stop = len(sample_ids) if k == len(names) - 1 else start + int(round(fractions[name] * len(sample_ids)))
        out[name] = [sample_ids[i] for i in sorted(order[start:stop])]
        start = stop
    return out


#: A split's name as dataset hubs accept it (and as the card's YAML writes it unquoted).
_SPLIT_NAME = re.compile(r"[A-Za-z0-9_]+(\.[A-Za-z0-9_]+)*")
#: A licence id as dataset hubs and SPDX write them (cc-by-4.0, mit, apache-2.0, other).
_LICENSE_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9.+-]*")


def _license(raw: Any) -> str:
    """``dataset.license``: a licence id (the card's front matter writes it as it is)."""
    value = text(raw, "dataset.license")
    if not _LICENSE_ID.fullmatch(value):
        raise ValueError(
            f"dataset.license must be a licence id (letters, digits, '.', '-', '+'; e.g. cc-by-4.0, mit, other); "
            f"got {value!r}"
        )
    return value


def _splits(raw: Any) -> tuple[tuple[str, float], ...]:
    """``dataset.splits``: a table of split name -> fraction in (0, 1], summing to 1."""
    if not isinstance(raw, dict) or not raw:
        raise InputTypeError(
            f"dataset.splits must be a table of split name = fraction, e.g. {{ train = 0.8, test = 0.2 }}; got {raw!r}"
        )
    out = []
    for name, v in raw.items():
        if not isinstance(name, str) or not _SPLIT_NAME.fullmatch(name):
            raise ValueError(
                f"dataset.splits name {name!r} must be letters, digits and underscores (dots between them), "
                "as dataset hubs name splits, e.g. train, test, validation"
            )
        f = number(v, f"dataset.splits.{name}", "of the samples", low=0.0, high=1.0, low_open=True)
        out.append((text(name, "dataset.splits name"), float(f)))
    total = sum(f for _, f in out)
    if abs(total - 1.0) > 1e-9:
        raise ValueError(f"dataset.splits fractions must sum to 1; got {total!r} ({dict(out)})")
    return tuple(out)


_DATASET_KEYS = {
    "name",
    "base_scene",
    "root_seed",
    "spp",
    "resolution_scale",
    "cameras",
    "sessions",
    "samples_per_point",
    "description",
    "license",
    "splits",
}
_SWEEP_KEYS = {"key", "values", "uniform", "normal", "choice"}


def sample_seed(root_seed: int, index: int, stream: int) -> int:
    """A 31-bit seed for stream ``stream`` of sample ``index`` (SeedSequence spawn keys)."""
    state = np.random.SeedSequence(root_seed, spawn_key=(index, stream)).generate_state(1, np.uint32)[0]
    return int(state) & 0x7FFFFFFF


@dataclass(frozen=True, slots=True, kw_only=True)
class Sweep:
    """One swept scene parameter.

    Parameters
    ----------
    key : str          Dotted path into the scene document (``plate.<name>.temperature``).
    kind : str         ``values`` (grid), ``uniform``, ``normal`` or ``choice`` (random).
    args : tuple       The values, (low, high), (mean, std) or the choices.
    """

    key: str
    kind: str
    args: tuple

    @property
    def is_grid(self) -> bool:
        return self.kind == "values"

    def draw(self, rng: np.random.Generator) -> Any:
        """One random value (random sweeps only)."""
        if self.kind == "uniform":
            return float(rng.uniform(*self.args))
        if self.kind == "normal":
            return float(rng.normal(*self.args))
        if self.kind == "choice":
            return self.args[int(rng.integers(len(self.args)))]
        raise ValueError(f"sweep {self.key!r} is a grid axis, not a random one")

    def to_dict(self) -> dict[str, Any]:
        return {"key": self.key, self.kind: list(self.args)}


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SampleSpec:
    """One sample: its index, identifier, parameter values, seed and validated scene."""

    index: int
    sample_id: str
    params: dict[str, Any]
    seed: int
    scene_doc: dict[str, Any]
    scene: Scene


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class DatasetSpec:
    """A validated dataset specification with every sample expanded."""

    name: str
    source: str
    base_scene_path: str
    base_doc: dict[str, Any]
    root_seed: int
    spp: int | None
    resolution_scale: float | None
    cameras: tuple[str, ...] | None
    sessions: tuple[dict[str, Any], ...]
    samples_per_point: int
    sweeps: tuple[Sweep, ...]
    description: str = ""
    license: str | None = None
    splits: tuple[tuple[str, float], ...] = ()
    samples: tuple[SampleSpec, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        """The resolved spec (JSON-ready), including the base scene document itself."""
        return {
            "name": self.name,
            "description": self.description,
            "base_scene": self.base_scene_path,
            "base_scene_document": self.base_doc,
            "root_seed": self.root_seed,
            "spp": self.spp,
            "resolution_scale": self.resolution_scale,
            "cameras": list(self.cameras) if self.cameras is not None else None,
            "sessions": list(self.sessions),
            "samples_per_point": self.samples_per_point,
            "sweeps": [s.to_dict() for s in self.sweeps],
            "n_samples": len(self.samples),
            # only when declared: the hash of a spec without them stays as it was
            **({"license": self.license} if self.license is not None else {}),
            **({"splits": dict(self.splits)} if self.splits else {}),
        }

    def split_of(self) -> dict[str, list[str]]:
        """Split name -> sample ids (empty without ``splits``): a permutation of the samples drawn from
        ``SeedSequence(root_seed, spawn_key=(SPLIT_STREAM,))``, cut in the declared fractions (rounded; the last
        split takes the rest)."""
        return split_samples(self.root_seed, [s.sample_id for s in self.samples], dict(self.splits))

    @property
    def spec_hash(self) -> str:
        """SHA-256 of the canonical resolved spec: two datasets mix only when these agree."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _resolve(doc: dict[str, Any], key: str) -> tuple[Any, Any]:
    """(container, item key) addressed by a dotted path; list elements are picked by ``name`` or index."""
    parts = key.split(".")
    node: Any = doc
    for depth, part in enumerate(parts[:-1]):
        nxt = None
        if isinstance(node, dict):
            nxt = node.get(part)
        elif isinstance(node, list):
            named = [t for t in node if isinstance(t, dict) and t.get("name") == part]
            if named:
                nxt = named[0]
            elif part.isdigit() and int(part) < len(node):
                nxt = node[int(part)]
        if nxt is None:
            raise ValueError(f"sweep key {key!r}: {'.'.join(parts[: depth + 1])!r} does not exist in the base scene")
        node = nxt
    last = parts[-1]
    if isinstance(node, list):
        if last.isdigit() and int(last) < len(node):
            return node, int(last)
        raise ValueError(f"sweep key {key!r}: {last!r} does not exist in the base scene")
    if not isinstance(node, dict):
        raise ValueError(f"sweep key {key!r}: {'.'.join(parts[:-1])!r} is not a table")
    if last not in node:
        raise ValueError(
            f"sweep key {key!r}: {last!r} does not exist in the base scene "
            f"(a swept value must be set there; present: {sorted(node)})"
        )
    return node, last


def _set(doc: dict[str, Any], key: str, value: Any) -> None:
    container, item = _resolve(doc, key)
    container[item] = value


def _sweep(t: dict[str, Any], i: int, base_doc: dict[str, Any]) -> Sweep:
    where = f"sweep[{i}]"
    check_keys(t, _SWEEP_KEYS, where, {"key"})
    kinds = [k for k in ("values", "uniform", "normal", "choice") if k in t]
    if len(kinds) != 1:
        raise ValueError(
            f"{where} ({t.get('key')!r}) needs exactly one of values, uniform, normal, choice; got {kinds}"
        )
    kind = kinds[0]
    key = text(t["key"], f"{where}.key (a dotted path)")
    _resolve(copy.deepcopy(base_doc), key)
    v = t[kind]
    if kind in ("values", "choice"):
        if not isinstance(v, list):
            raise InputTypeError(f"{where} ({key!r}): {kind} must be a non-empty list; got {v!r}")
        if not v:
            raise ValueError(f"{where} ({key!r}): {kind} must be a non-empty list; got []")
        args = tuple(v)
    elif kind == "uniform":
        args = vector(v, f"{where} ({key!r}) uniform", "unit of the key", 2)
        if not args[0] < args[1]:
            raise ValueError(f"{where} ({key!r}): uniform range is empty, need low < high; got {list(args)}")
    else:
        args = vector(v, f"{where} ({key!r}) normal (mean, standard deviation)", "unit of the key", 2)
        if not args[1] > 0:
            raise ValueError(f"{where} ({key!r}): normal standard deviation must be > 0; got {args[1]!r}")
    return Sweep(key=key, kind=kind, args=args)


def _base_scene_path(ref: str, spec_dir: Path) -> Path:
    if ref.startswith("preset:"):
        return preset_path(ref[7:])
    p = Path(ref)
    return p if p.is_absolute() else spec_dir / p


def load_dataset_spec(path: str | Path) -> DatasetSpec:
    """Read a dataset spec, expand and validate every sample (no rendering).

    Raises
    ------
    FileNotFoundError  Missing spec or base scene.
    ValueError         Unknown key, unknown sweep path, empty range, bad value (names the key).
    """
    path = Path(path)
    doc = read_toml(path, "dataset spec")
    check_keys(doc, {"dataset", "sweep"}, "dataset spec", {"dataset"})
    d = doc["dataset"]
    check_keys(d, _DATASET_KEYS, "dataset", {"name", "base_scene"})
    base_path = _base_scene_path(text(d["base_scene"], "dataset.base_scene"), path.parent)
    base_doc = read_toml(base_path, "dataset.base_scene")

    root_seed = number(d.get("root_seed", 0), "dataset.root_seed", "-", integer=True, low=0)
    spp = d.get("spp")
    if spp is not None:
        number(spp, "dataset.spp", "samples per pixel", integer=True, low=1)
    scale = d.get("resolution_scale")
    if scale is not None:
        scale = number(scale, "dataset.resolution_scale", "-", low=0.0, low_open=True)
    spp_point = number(d.get("samples_per_point", 1), "dataset.samples_per_point", "samples", integer=True, low=1)
    cams = d.get("cameras")
    if cams is not None:
        if not isinstance(cams, list) or not all(isinstance(c, str) for c in cams):
            raise InputTypeError(f"dataset.cameras must be a non-empty list of camera names; got {cams!r}")
        if not cams:
            raise ValueError("dataset.cameras must be a non-empty list of camera names; got []")
        known = [c.get("name") for c in base_doc.get("camera", []) if isinstance(c, dict)]
        unknown = sorted(set(cams) - set(known))
        if unknown:
            raise ValueError(f"dataset.cameras: {unknown} not in the base scene's cameras {known}")
    sessions = d.get("sessions", [])
    if not isinstance(sessions, list):
        raise InputTypeError(f"dataset.sessions must be a list of session names or tables; got {sessions!r}")
    from pyrosynth.validation.datasets.sessions import session_entries

    sessions = [dict(name=n, **params) for n, params in session_entries(sessions)]
    sweeps_raw = table_list(doc.get("sweep", []), "sweep")
    sweeps = tuple(_sweep(t, i, base_doc) for i, t in enumerate(sweeps_raw))
    keys = [s.key for s in sweeps]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise ValueError(f"sweep keys must be unique; repeated: {dup}")

    spec = DatasetSpec(
        name=text(d["name"], "dataset.name"),
        description=d.get("description", "")
        if isinstance(d.get("description", ""), str)
        else text(d["description"], "dataset.description"),
        source=str(path),
        base_scene_path=str(d["base_scene"]),
        base_doc=base_doc,
        root_seed=root_seed,
        spp=spp,
        resolution_scale=float(scale) if scale is not None else None,
        cameras=tuple(cams) if cams is not None else None,
        sessions=tuple(sessions),
        samples_per_point=spp_point,
        sweeps=sweeps,
        license=_license(d["license"]) if "license" in d else None,
        splits=_splits(d["splits"]) if "splits" in d else (),
    )
    spec = _expand(spec, base_path.parent)
    fractions = dict(spec.splits)
    for name, ids in spec.split_of().items():
        if not ids:
            raise ValueError(
                f"dataset.splits.{name} = {fractions[name]!r} of the {len(spec.samples)} samples gives the split "
                "no sample (a larger fraction, fewer splits or more samples)"
            )
    return spec


def _check_random_ranges(spec: DatasetSpec, base_dir: Path) -> None:
    """Every value a ``uniform`` range's ends or a ``choice`` list allows must make a valid scene, so that a
    range reaching into invalid values fails here whatever the seed draws."""
    for sweep in spec.sweeps:
        if sweep.kind not in ("uniform", "choice"):
            continue
        for v in sweep.args:
            doc = copy.deepcopy(spec.base_doc)
            _set(doc, sweep.key, v)
            try:
                parse_scene(doc, base_dir, source=f"{spec.source}#{sweep.key}")
            except (ValueError, InputTypeError, FileNotFoundError) as exc:
                raise ValueError(
                    f"sweep {sweep.key!r}: {sweep.kind} allows {v!r}, which is not a valid value: {exc}"
                ) from None


def _expand(spec: DatasetSpec, base_dir: Path) -> DatasetSpec:
    _check_random_ranges(spec, base_dir)
    grid = [s for s in spec.sweeps if s.is_grid]
    rand = [s for s in spec.sweeps if not s.is_grid]
    points = list(itertools.product(*[s.args for s in grid])) if grid else [()]
    samples = []
    index = 0
    for point in points:
        for _ in range(spec.samples_per_point):
            rng = np.random.default_rng(np.random.SeedSequence(spec.root_seed, spawn_key=(index, 1)))
            params = {s.key: v for s, v in zip(grid, point)}
            params.update({s.key: s.draw(rng) for s in rand})
            doc = copy.deepcopy(spec.base_doc)
            for k, v in params.items():
                _set(doc, k, v)
            if spec.cameras is not None:
                doc["camera"] = [c for c in doc.get("camera", []) if c.get("name") in spec.cameras]
            seed = sample_seed(spec.root_seed, index, 0)
            doc["seed"] = seed
            sid = f"{index:06d}"
            try:
                scene = parse_scene(doc, base_dir, source=f"{spec.source}#sample{sid}")
                scene = scene.with_overrides(spp=spec.spp, resolution_scale=spec.resolution_scale)
            except (ValueError, InputTypeError, FileNotFoundError) as exc:
                shown = ", ".join(f"{k}={v!r}" for k, v in params.items())
                raise ValueError(f"sample {sid} ({shown}): {exc}") from None
            samples.append(SampleSpec(index=index, sample_id=sid, params=params, seed=seed, scene_doc=doc, scene=scene))
            index += 1
    return DatasetSpec(
        **{**{f: getattr(spec, f) for f in spec.__dataclass_fields__ if f != "samples"}, "samples": tuple(samples)}
    )
