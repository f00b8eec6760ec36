"""Reading the world part of a scene file (TOML): plates, volumes, flames, targets, lights; series.

A scene file's top level holds ``name``, ``seed``, ``[render]`` and ``[[camera]]``
(read by :mod:`pyrosynth.sim.mitsuba.scene`) and the world tables read here.  Every key is checked:
unknown keys, missing keys, NaN and out-of-range values are errors naming the
table, the key, the value and its unit.  The README documents every key.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.scenes.checks import (
    TEMPERATURE_MAX_K,
    TOML_MAX_DEPTH,
    InputTypeError,
    check_keys,
    folder_name,
    get_number,
    get_text,
    get_vector,
    grid_memory,
    prefixed,
    read_text_file,
    table_list,
    toml_depth,
    vector,
)
from pyrosynth.scenes.fields import GridField, gaussian_flame, load_field
from pyrosynth.scenes.material_tables import material_from_dict
from pyrosynth.scenes.objects import Plate, UniformVolume, World
from pyrosynth.scenes.scene_tables import (
    POSE_KEYS,
    parse_flame,
    parse_light,
    parse_target,
    pose_from_table,
    soot_from_table,
)
from pyrosynth.scenes.targets import celsius_to_kelvin
from pyrosynth.scenes.temperature_maps import temperature_map_from_dict

__all__ = ["WORLD_KEYS", "parse_world", "check_keys", "expand_series", "SERIES_KEY", "read_toml"]


def read_toml(path: str | Path, what: str = "file") -> dict[str, Any]:
    """The parsed TOML document at ``path``.

    Raises
    ------
    FileNotFoundError  ``{what} not found: 'path'``.
    ValueError         ``{what} 'path' is not valid TOML: …`` (with the line and column of the slip), or a folder.
    """
    import tomllib

    text = read_text_file(path, what)  # a regular file of bounded size: never a FIFO, a device or a folder
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{what} {str(path)!r} is not valid TOML: {exc}") from None
    except RecursionError:  # arrays nested thousands deep
        raise ValueError(
            f"{what} {str(path)!r} nests tables and arrays more than {TOML_MAX_DEPTH} levels deep"
        ) from None
    return toml_depth(doc, f"{what} {str(path)!r}")


def _plate(t: dict, where: str) -> Plate:
    allowed = {"name", "size", "temperature", "temperature_degC", "temperature_map", "material"} | POSE_KEYS
    check_keys(t, allowed, where, {"name", "center", "size", "material"})
    given = [k for k in ("temperature", "temperature_degC", "temperature_map") if k in t]
    if not given:
        raise ValueError(
            f"{where}: missing required key 'temperature' [K] (or 'temperature_degC' [degC], "
            "or a 'temperature_map' table)"
        )
    if len(given) > 1:
        raise ValueError(
            f"{where}: give only one of 'temperature' [K], 'temperature_degC' [degC] and 'temperature_map'; got {given}"
        )
    material = material_from_dict(t["material"], f"{where}.material")
    size = get_vector(t, "size", where, "m", length=2)
    tmap, info = None, None
    if "temperature_map" in t:
        tmap, info = temperature_map_from_dict(t["temperature_map"], size, f"{where}.temperature_map")
        T = float(tmap.mean())
    elif "temperature_degC" in t:
        T = celsius_to_kelvin(t["temperature_degC"], f"{where}.temperature_degC")
    else:
        T = get_number(t, "temperature", where, "K", low=0.0, low_open=True)
    return Plate(
        name=get_text(t, "name", where),
        size=size,
        temperature=T,
        temperature_map=tmap,
        temperature_map_info=info,
        material=material,
        **pose_from_table(t, where),
    )


def _volume(t: dict, where: str, base_dir: Path) -> GridField | UniformVolume:
    allowed = {
        "name",
        "geometry",
        "bounds_min",
        "bounds_max",
        "temperature",
        "absorption",
        "absorption_model",
        "soot",
        "field",
        "procedural",
    }
    check_keys(t, allowed, where, {"name"})
    name = folder_name(t["name"], f"{where}.name")  # names its ground-truth file
    sources = [k for k in ("field", "procedural") if k in t]
    if len(sources) > 1:
        raise ValueError(f"{where}: give one of 'field' (an .npz file) or 'procedural', not both")
    soot = soot_from_table(t.get("soot"), f"{where}.soot")
    if sources:
        extra = sorted(set(t) & {"bounds_min", "bounds_max", "temperature", "absorption", "geometry"})
        if extra:
            raise ValueError(f"{where}: key(s) {extra} do not apply to a gridded volume (they come from the field)")
    if "field" in t:
        path = Path(t["field"])
        path = path if path.is_absolute() else base_dir / path
        f = load_field(path)
        model = t.get("absorption_model", f.absorption_model)
        return GridField(
            temperature=f.temperature,
            absorption=f.absorption,
            bounds_min=f.bounds_min,
            bounds_max=f.bounds_max,
            absorption_model=model,
            soot=soot if "soot" in t else f.soot,
            name=name,
        )
    if "procedural" in t:
        w = f"{where}.procedural"
        check_keys(
            t["procedural"],
            {
                "type",
                "base",
                "radius",
                "height",
                "peak_temperature",
                "ambient_temperature",
                "peak_soot_volume_fraction",
                "shape",
            },
            w,
        )
        p = dict(t["procedural"])
        kind = p.pop("type", None)
        if kind != "gaussian_flame":
            raise ValueError(f"{w}.type must be 'gaussian_flame'; got {kind!r}")
        kw: dict[str, Any] = {}
        for key, unit, lo in (
            ("radius", "m", 0.0),
            ("height", "m", 0.0),
            ("peak_temperature", "K", 0.0),
            ("ambient_temperature", "K", 0.0),
            ("peak_soot_volume_fraction", "-", 0.0),
        ):
            if key in p:
                kw[key] = get_number(
                    p,
                    key,
                    w,
                    unit,
                    low=lo,
                    low_open=key != "peak_soot_volume_fraction",
                    high=TEMPERATURE_MAX_K if unit == "K" else None,
                )
        if "base" in p:
            kw["base"] = vector(p["base"], f"{w}.base", "m")
        if "shape" in p:
            kw["shape"] = vector(p["shape"], f"{w}.shape", "voxels", integer=True, low=2, high=1024)
            grid_memory(int(np.prod(kw["shape"])), f"{w}.shape {list(kw['shape'])}")  # before allocating
        return gaussian_flame(soot=soot, name=name, **kw)
    check_keys(t, allowed, where, {"name", "bounds_min", "bounds_max", "temperature", "absorption"})
    return UniformVolume(
        name=name,
        bounds_min=t["bounds_min"],
        bounds_max=t["bounds_max"],
        geometry=t.get("geometry", "box"),
        temperature=get_number(t, "temperature", where, "K", low=0.0, low_open=True, high=TEMPERATURE_MAX_K),
        absorption=get_number(t, "absorption", where, "m^-1 or -", low=0.0),
        absorption_model=t.get("absorption_model", "grey"),
        soot=soot,
    )


#: Scene-file table name → (parser(table, where, base_dir), World field it fills).
_TABLES: dict[str, tuple[Any, str]] = {
    "plate": (lambda t, where, base: _plate(t, where), "plates"),
    "volume": (_volume, "volumes"),
    "flame": (parse_flame, "volumes"),
    "target": (parse_target, "targets"),
    "light": (parse_light, "lights"),
}


def parse_world(doc: dict[str, Any], base_dir: str | Path = ".") -> World:
    """Build the :class:`~pyrosynth.scenes.objects.World` from a parsed scene file.

    Parameters
    ----------
    doc : dict        The whole parsed TOML document; only :data:`WORLD_KEYS` are read.
    base_dir : path   Directory that relative file paths (``field = "x.npz"``) are relative to.
    """
    base = Path(base_dir)
    collected: dict[str, list] = {fld: [] for _, fld in _TABLES.values()}
    for key, (parse, fld) in _TABLES.items():
        for i, t in enumerate(table_list(doc.get(key, []), key)):
            where = f"{key}[{i}]" if not isinstance(t, dict) or "name" not in t else f"{key} {t['name']!r}"
            with prefixed(where):
                collected[fld].append(parse(t, where, base))
    return World(**{fld: tuple(v) for fld, v in collected.items()})


#: Top-level scene-file keys that describe the world.
WORLD_KEYS = tuple(_TABLES)


# ------------------------------------------------------------------------------------ series

#: Top-level key of a scene series.
SERIES_KEY = "series"


def _set_path(doc: dict[str, Any], path: str, value: Any, where: str) -> None:
    """Set ``value`` at ``table.object.key[.subkey…]`` (array tables, by object name) or ``table.key…``."""
    parts = path.split(".") if isinstance(path, str) else []
    if len(parts) < 2 or not all(parts):
        raise ValueError(
            f"{where} must be a dotted path 'table.object.key' (e.g. 'target.cavity.setpoint_degC'); got {path!r}"
        )
    if parts[0] == SERIES_KEY or parts[0] not in doc:
        raise ValueError(f"{where}: the scene has no table {parts[0]!r} (path {path!r})")
    node = doc[parts[0]]
    rest = parts[1:]
    if isinstance(node, list):
        if len(rest) < 2:
            raise ValueError(f"{where}: path {path!r} must name an object and a key: '{parts[0]}.<name>.<key>'")
        hits = [t for t in node if isinstance(t, dict) and t.get("name") == rest[0]]
        if len(hits) != 1:
            names = [t.get("name") for t in node if isinstance(t, dict)]
            raise ValueError(f"{where}: no single [[{parts[0]}]] named {rest[0]!r} (path {path!r}); names are {names}")
        node, rest = hits[0], rest[1:]
    for key in rest[:-1]:
        child = node.setdefault(key, {}) if isinstance(node, dict) else None
        if not isinstance(child, dict):
            raise ValueError(f"{where}: {key!r} in path {path!r} is not a table")
        node = child
    if not isinstance(node, dict):
        raise ValueError(f"{where}: path {path!r} does not end in a table key")
    node[rest[-1]] = value


def _label(value: Any) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return ""
    return f"{value:g}".replace("+", "")  # 1e+30 -> 1e30: a label names a folder


def expand_series(doc: dict[str, Any]) -> list[tuple[str, tuple, dict[str, Any]]] | None:
    """The members of a scene series, or None when ``doc`` has no ``[series]`` table.

    ``[series]`` has ``set`` (dotted paths ``table.object.key`` of the values to replace, e.g.
    ``"target.cavity.setpoint_degC"`` or ``"plate.silver.angle_deg"``; a path may go into
    sub-tables), ``values`` (one entry per member: the value itself when ``set`` has one path,
    else a list with one value per path), and optional ``name`` (label prefix, default
    ``"member"``) and ``labels`` (one folder-safe label per member; default the prefix and
    the value, ``angle_30``, for one numeric path, else the prefix and the index).

    Returns
    -------
    list of (label, values, member document)  Each member is the document without ``[series]``,
    with the values set and ``name`` suffixed by the label.
    """
    import copy

    if SERIES_KEY not in doc:
        return None
    s = doc[SERIES_KEY]
    check_keys(s, {"name", "set", "values", "labels"}, SERIES_KEY, {"set", "values"})
    prefix = folder_name(s.get("name", "member"), "series.name")
    paths = s["set"] if isinstance(s["set"], list) else [s["set"]]
    if not paths or not all(isinstance(p, str) for p in paths):
        raise ValueError(f"series.set must be a list of dotted paths (strings); got {s['set']!r}")
    values = s["values"]
    if not isinstance(values, list) or not values:
        raise ValueError(f"series.values must be a non-empty list (one entry per member); got {values!r}")
    members_values = []
    for i, v in enumerate(values):
        if len(paths) == 1:
            members_values.append((v,))
        elif isinstance(v, list) and len(v) == len(paths):
            members_values.append(tuple(v))
        else:
            raise ValueError(
                f"series.values[{i}] must be a list of {len(paths)} values (one per 'set' path); got {v!r}"
            )
    if "labels" in s:
        labels = s["labels"]
        if not isinstance(labels, list):
            raise InputTypeError(f"series.labels must be a list of {len(values)} names; got {labels!r}")
        if len(labels) != len(values):
            raise ValueError(f"series.labels must be a list of {len(values)} names (one per member); got {len(labels)}")
        labels = [folder_name(x, f"series.labels[{i}]") for i, x in enumerate(labels)]
    elif len(paths) == 1 and all(_label(v[0]) for v in members_values):
        labels = [f"{prefix}_{_label(v[0])}" for v in members_values]
    else:
        labels = [f"{prefix}_{i:03d}" for i in range(len(values))]
    labels = [folder_name(x, "series member label") for x in labels]  # a generated label obeys the rule too
    if len({x.lower() for x in labels}) != len(labels):
        raise ValueError(f"series member labels must be unique (regardless of case); got {labels}")
    base = {k: v for k, v in doc.items() if k != SERIES_KEY}
    out = []
    for label, vals in zip(labels, members_values):
        member = copy.deepcopy(base)
        for j, (path, v) in enumerate(zip(paths, vals)):
            _set_path(member, path, copy.deepcopy(v), f"series.set[{j}]")
        member["name"] = f"{base.get('name', 'scene')}_{label}"
        out.append((label, vals, member))
    return out
