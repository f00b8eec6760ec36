"""The one family of input checks of scenes, sim and validation: kind, finiteness, range, unit, choice, file.

One rule everywhere:

- a value of the wrong kind raises :class:`TypeError` (a bool or a string is never a number, None is
  never a value, a number is not a list, a list is not a name);
- a value of the right kind that is not allowed raises :class:`ValueError` (NaN or ±inf, out of range,
  wrong length or shape, not one of the choices, empty);
- a missing file raises :class:`FileNotFoundError`.

Every message names the parameter or key as the caller writes it (``name``: ``"sensor 'nir': gain"``,
``"flame 'candle'.soot.alpha"``), the rule with its unit, the value received and, where one is known,
the likely slip: ``"soot.reference_wavelength_nm must be within [100, 20000] nm; got 6.5e-07 — metres
passed where nanometres are expected?"``.  Units are written as elsewhere in the package (``m``, ``K``,
``W m^-2``; ``-`` for dimensionless, shown as ``[-]``).

Two wavelength ranges, one per meaning:

- :data:`WAVELENGTH_RANGE_M`, 10 nm – 1 mm: where a value in metres can be a wavelength at all.  Tables of
  optical data (emissivities, n and k) may reach well beyond the cameras' bands, so this range only
  catches unit slips (nanometres or micrometres given as metres, metres converted twice).
- :data:`BAND_RANGE_M`, 100 nm – 20 µm: where the simulator evaluates optics, ultraviolet to thermal
  infrared (the bands of radiation thermometry): the wavelength parameters of models (the soot
  dispersion law's reference wavelength, an LED's peak, the wavelengths of ground-truth κ maps).

:func:`pyrosynth.sim.physics.radiometry.validate_wavelength` (Planck's law on arrays) cannot import this
module (recon reaches it, and recon must not reach ``scenes``); it should accept the same
:data:`WAVELENGTH_RANGE_M`.  ``recon`` keeps its own small copy of these checks (``recon/_checks.py``)
for the same reason.

Scene-file tables are read with :func:`check_keys` and the ``get_*`` readers: a key that is absent takes
its default (or is reported missing), a key that is present goes through the value check under the
name ``"<where>.<key>"``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from contextlib import contextmanager
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "InputError",
    "InputTypeError",
    "WAVELENGTH_RANGE_M",
    "BAND_RANGE_M",
    "TEMPERATURE_MAX_K",
    "WORLD_EXTENT_M",
    "number",
    "positive",
    "temperature",
    "wavelength",
    "wavelength_array",
    "finite_array",
    "vector",
    "choice",
    "boolean",
    "text",
    "folder_name",
    "NAME_MAX_CHARS",
    "RESERVED_NAMES",
    "regular_file",
    "read_text_file",
    "toml_depth",
    "available_memory_bytes",
    "grid_memory",
    "TEXT_FILE_MAX_BYTES",
    "FIELD_FILE_MAX_BYTES",
    "TOML_MAX_DEPTH",
    "output_folder",
    "prefixed",
    "check_keys",
    "table_list",
    "get_number",
    "get_vector",
    "get_choice",
    "get_text",
]


class InputError(Exception):
    """Marks an error in what a user gave (a scene file, a spec, an argument), raised by a check at a boundary.

    The command line prints such an error as one line and exits with status 2; a TypeError or KeyError that
    does not carry this mark is a bug and keeps its traceback.  Bad values are :class:`ValueError` (as the house
    style has it); a value of the wrong kind is :class:`InputTypeError`.
    """


class InputTypeError(InputError, TypeError):
    """A value of the wrong kind in what a user gave (a string where a number is expected, a bool as a name)."""


#: Where a value in metres can be a wavelength at all, 10 nm – 1 mm (catches unit slips) [m].
WAVELENGTH_RANGE_M = (1e-8, 1e-3)
#: Where the simulator evaluates optics, 100 nm – 20 µm (ultraviolet to thermal infrared) [m].
BAND_RANGE_M = (1e-7, 2e-5)
#: Highest temperature any scene may hold [K]: 100 000 K is far above every lab source, flame or arc, and
#: keeps band radiance (about sigma T^4 / pi = 1.8e12 W m^-2 sr^-1) finite in float32 pixel files.
TEMPERATURE_MAX_K = 1e5
#: Half-width of the world any position may lie in [m]: 10 km, far beyond a laboratory or a field site, so that
#: differences of positions keep their precision in float32 ray tracing.
WORLD_EXTENT_M = 1e4
#: Offset between the Celsius and Kelvin scales [K] (exact).
_ZERO_CELSIUS_K = 273.15
_SHOWN_CHARS = 120


# ------------------------------------------------------------------------------ message parts


def _show(value: Any) -> str:
    """The value received, as a message shows it: repr, NumPy scalars as plain numbers, long ones cut."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape}"
    s = repr(value)
    return s if len(s) <= _SHOWN_CHARS else s[: _SHOWN_CHARS - 5] + " ...]"


def _describe(a: NDArray[np.float64]) -> str:
    """The values of an array, as a message shows them."""
    if a.size == 1:
        return repr(float(a.reshape(-1)[0]))
    if a.size == 0:
        return "an empty array"
    finite = a[np.isfinite(a)]
    span = f"values in [{float(finite.min())!r}, {float(finite.max())!r}]" if finite.size else "no finite values"
    n_bad = a.size - finite.size
    return span + (f" and {n_bad} NaN or infinite" if n_bad else "")


def _unit(unit: str) -> str:
    """A unit after a rule (``> 0 m``); dimensionless as ``[-]``."""
    return "[-]" if unit in ("", "-") else unit


def _bracketed(unit: str) -> str:
    """A unit in brackets (``a number [m]``)."""
    return f"[{unit or '-'}]"


def _fmt(x: float) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def _rule(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    if low is not None and high is not None:
        return f"within {'(' if low_open else '['}{_fmt(low)}, {_fmt(high)}{')' if high_open else ']'}"
    if low is not None:
        return f"{'>' if low_open else '>='} {_fmt(low)}"
    if high is not None:
        return f"{'<' if high_open else '<='} {_fmt(high)}"
    return "finite"


def _outside(v: float, low: float | None, high: float | None, low_open: bool, high_open: bool) -> int:
    """-1 below the range, +1 above it, 0 inside."""
    if low is not None and (v < low or (low_open and v == low)):
        return -1
    if high is not None and (v > high or (high_open and v == high)):
        return 1
    return 0


# ------------------------------------------------------------------------------ numbers


def number(
    value: Any,
    name: str,
    unit: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    integer: bool = False,
    infinite: bool = False,
    hint: str | None = None,
    hint_below: str | None = None,
) -> Any:
    """``value`` as a float (an int with ``integer``) within the range given.

    Parameters
    ----------
    value : Any               What was received.
    name : str                The parameter or key, for the message.
    unit : str                Its unit (``"-"`` when dimensionless).
    low, high : float or None Ends of the allowed range [``unit``]; None = unbounded.
    low_open, high_open : bool  Whether the ends themselves are excluded. Default closed.
    integer : bool            Ask for an int (a float, even 2.0, is the wrong kind).
    infinite : bool           Let ±inf through (to the range check). NaN is always refused.
    hint, hint_below : str or None
                              The likely slip, added to the message for a value above ``high``
                              (e.g. ``"millimetres passed where metres are expected?"``) or below ``low``.

    Raises
    ------
    TypeError   Not a number (a bool, a string, None, a list), or not an int with ``integer``.
    ValueError  NaN, ±inf, or outside the range.
    """
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if integer:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise InputTypeError(f"{name} must be an integer {_bracketed(unit)}; got {_show(value)}")
        v: Any = int(value)
        what = "an integer "
    else:
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InputTypeError(f"{name} must be a number {_bracketed(unit)}; got {_show(value)}")
        v = float(value)
        if math.isnan(v) or (math.isinf(v) and not infinite):
            rule = (
                f"a finite number {_bracketed(unit)}"
                if low is None and high is None
                else f"finite and {_rule(low, high, low_open, high_open)} {_unit(unit)}"
            )
            raise ValueError(f"{name} must be {rule}; got {_show(value)}")
        what = ""
    side = _outside(v, low, high, low_open, high_open)
    if side:
        slip = hint if side > 0 else hint_below
        rule = f"{what}{_rule(low, high, low_open, high_open)} {_unit(unit)}"
        raise ValueError(f"{name} must be {rule}; got {_show(value)}" + (f" — {slip}" if slip else ""))
    return v


def positive(
    value: Any, name: str, unit: str, *, high: float | None = None, high_open: bool = False, hint: str | None = None
) -> float:
    """``value`` as a finite float > 0 (and <= ``high``); see :func:`number`."""
    return number(value, name, unit, low=0.0, low_open=True, high=high, high_open=high_open, hint=hint)


def temperature(
    value: Any, name: str, *, allow_zero: bool = False, high: float | None = None, hint: str | None = None
) -> float:
    """``value`` as an absolute temperature [K]: finite, > 0 (>= 0 with ``allow_zero``), <= ``high``
    (default :data:`TEMPERATURE_MAX_K`, so that what is rendered stays finite).

    A value between −273.15 and 0 is reported as likely degrees Celsius.
    """
    v = number(value, name, "K")
    celsius = "degrees Celsius passed where kelvin are expected?" if -_ZERO_CELSIUS_K < v < 0 else None
    if high is None:  # the ceiling of every scene, reported on its own
        number(v, name, "K", low=0.0, low_open=not allow_zero, hint_below=celsius)
        return number(
            v,
            name,
            "K",
            high=TEMPERATURE_MAX_K,
            hint=hint or "beyond any lab source; the ceiling keeps the rendered radiance finite",
        )
    return number(v, name, "K", low=0.0, low_open=not allow_zero, high=high, hint=hint, hint_below=celsius)


def _wavelength_slip(v: float, unit: str, lo: float, hi: float) -> str:
    """The likely unit slip of a wavelength ``v`` outside [lo, hi] (all [``unit``])."""
    if unit == "nm":
        return " — metres passed where nanometres are expected?" if 0 < v < lo * 1e-3 else ""
    if v > hi:
        return " — nanometres or micrometres passed where metres are expected?"
    if 0 < v < 1e-12:
        return " — metres converted from nanometres twice?"
    return ""


def _wavelength_limits(unit: str, band: bool) -> tuple[float, float, float]:
    if unit not in ("m", "nm"):
        raise ValueError(f"wavelength unit must be 'm' or 'nm'; got {unit!r}")
    lo, hi = BAND_RANGE_M if band else WAVELENGTH_RANGE_M
    scale = 1.0 if unit == "m" else 1e9
    return lo, hi, scale


def wavelength(value: Any, name: str, unit: str = "m", *, band: bool = False) -> float:
    """``value`` as one wavelength [``unit``: ``"m"`` or ``"nm"``] within :data:`WAVELENGTH_RANGE_M`,
    or within :data:`BAND_RANGE_M` with ``band`` (see the module docstring); the message names the
    likely unit slip."""
    lo, hi, scale = _wavelength_limits(unit, band)
    v = number(value, name, unit)
    if not lo * scale <= v <= hi * scale:
        raise ValueError(
            f"{name} must be within [{lo * scale:g}, {hi * scale:g}] {unit}; got {_show(value)}"
            f"{_wavelength_slip(v, unit, lo * scale, hi * scale)}"
        )
    return v


def wavelength_array(
    value: Any, name: str, unit: str = "m", *, band: bool = False, increasing: bool = False
) -> NDArray[np.float64]:
    """``value`` as a non-empty 1-D float array of wavelengths [``unit``], each as :func:`wavelength`
    checks it, strictly increasing with ``increasing``."""
    lo, hi, scale = _wavelength_limits(unit, band)
    lam = finite_array(value, name, unit, ndim=1)
    if lam.size == 0:
        raise ValueError(f"{name} must hold at least one wavelength [{unit}]; got an empty array")
    if lam.min() < lo * scale or lam.max() > hi * scale:
        worst = float(lam.max()) if lam.max() > hi * scale else float(lam.min())
        raise ValueError(
            f"{name} must be within [{lo * scale:g}, {hi * scale:g}] {unit}; got {_describe(lam)}"
            f"{_wavelength_slip(worst, unit, lo * scale, hi * scale)}"
        )
    if increasing and not np.all(np.diff(lam) > 0):
        raise ValueError(f"{name} must be strictly increasing [{unit}]; got {_show(lam.tolist())}")
    return lam


def finite_array(
    value: Any,
    name: str,
    unit: str,
    *,
    shape: tuple[int, ...] | None = None,
    ndim: int | None = None,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    read_only: bool = False,
) -> NDArray[np.float64]:
    """``value`` as a new float64 array of finite values (of the shape or dimension asked, within the range).

    Raises
    ------
    TypeError   Not readable as an array of numbers (strings, bools, None, ragged lists).
    ValueError  Wrong shape or dimension, NaN or ±inf, a value outside the range.
    """
    try:
        raw = np.asarray(value)
    except ValueError:  # ragged nesting
        raise InputTypeError(
            f"{name} must be an array of numbers {_bracketed(unit)} with rows of equal length; got {_show(value)}"
        ) from None
    if raw.dtype.kind not in "iuf":
        raise InputTypeError(f"{name} must be an array of numbers {_bracketed(unit)}; got {_show(value)}")
    a = np.array(raw, dtype=np.float64)
    if shape is not None and a.shape != tuple(shape):
        raise ValueError(f"{name} must have shape {tuple(shape)} {_bracketed(unit)}; got shape {a.shape}")
    if ndim is not None and a.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-D array {_bracketed(unit)}; got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite {_bracketed(unit)}; got {_describe(a)}")
    if a.size and (
        _outside(float(a.min()), low, high, low_open, high_open)
        or _outside(float(a.max()), low, high, low_open, high_open)
    ):
        raise ValueError(f"{name} must be {_rule(low, high, low_open, high_open)} {_unit(unit)}; got {_describe(a)}")
    if read_only:
        a.flags.writeable = False
    return a


def vector(value: Any, name: str, unit: str, length: int | None = 3, **limits: Any) -> tuple[Any, ...]:
    """``value`` (a list, tuple or 1-D array) as a tuple of ``length`` numbers (any number >= 1 when
    ``length`` is None), each checked by :func:`number` with ``limits`` and named ``name[i]``.

    Raises
    ------
    TypeError   Not a list, or an element that is not a number.
    ValueError  The wrong number of elements, or an element refused by :func:`number`.
    """
    what = "integers" if limits.get("integer") else "numbers"
    count = f"{length} {what}" if length is not None else f"a non-empty list of {what}"
    if isinstance(value, np.ndarray) and value.ndim == 1:
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        raise InputTypeError(
            f"{name} must be {'a list of ' if length is not None else ''}{count} {_bracketed(unit)}; got {_show(value)}"
        )
    if (length is not None and len(value) != length) or not value:
        raise ValueError(
            f"{name} must be {'a list of ' if length is not None else ''}{count} {_bracketed(unit)}; "
            f"got {_show(value)} ({len(value)} values)"
        )
    return tuple(number(x, f"{name}[{i}]", unit, **limits) for i, x in enumerate(value))


# ------------------------------------------------------------------------------ names, flags, choices


def choice(value: Any, name: str, options: Any) -> Any:
    """``value`` if it is one of ``options`` (a value of another kind than all-string options is a TypeError)."""
    opts = tuple(options)
    if opts and all(isinstance(o, str) for o in opts) and not isinstance(value, str):
        raise InputTypeError(f"{name} must be one of {list(opts)}; got {_show(value)}")
    if value not in opts:
        raise ValueError(f"{name} must be one of {list(opts)}; got {_show(value)}")
    return value


def boolean(value: Any, name: str) -> bool:
    """``value`` if it is true or false (a bool; 0 and 1 are numbers, not flags)."""
    if not isinstance(value, (bool, np.bool_)):
        raise InputTypeError(f"{name} must be true or false; got {_show(value)}")
    return bool(value)


def text(value: Any, name: str) -> str:
    """``value`` if it is a non-empty string."""
    if not isinstance(value, str):
        raise InputTypeError(f"{name} must be a non-empty string; got {_show(value)}")
    if not value:
        raise ValueError(f"{name} must be a non-empty string; got ''")
    return value


#: Longest name that becomes a path component (camera, series label, volume, session, shot, case) [characters].
NAME_MAX_CHARS = 64
#: Names the output layouts reserve (render, series, dataset, session folders): no camera, label or session may
#: take them, or its files would merge with the layout's own.  Compared without regard to case.
RESERVED_NAMES = frozenset(
    {
        "ground_truth",
        "manifest.json",
        "series.json",
        "cameras",
        "samples",
        "calibration",
        "dataset.json",
        "index.jsonl",
        "sample.json",
        "camera.json",
        "radiance.exr",
        "run_log.jsonl",
        "session.json",
        "sensor_truth.exr",
        "shots.json",
    }
)
_NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")


def folder_name(value: Any, name: str) -> str:
    """``value`` if it can name one file or folder of an output layout.

    The one rule for every name that becomes a path (cameras, series labels, volumes, sessions, shots,
    cases): letters, digits, ``_``, ``.`` and ``-``, starting with a letter, digit or ``_`` (so never
    ``.``, ``..`` or a hidden name), at most :data:`NAME_MAX_CHARS` characters, and none of the
    :data:`RESERVED_NAMES` of the output layouts.

    Raises
    ------
    TypeError   Not a string (a bool, a number, a list).
    ValueError  Empty, a character outside the set, too long, or reserved.
    """
    rule = (
        f"{name} must be a name of 1 to {NAME_MAX_CHARS} letters, digits, '_', '.' or '-', not starting with '.' or '-'"
    )
    if not isinstance(value, str):
        raise InputTypeError(f"{rule}; got {_show(value)}")
    if len(value) > NAME_MAX_CHARS:
        raise ValueError(f"{rule}; got {_show(value)} ({len(value)} characters)")
    if not _NAME_RE.fullmatch(value):
        raise ValueError(f"{rule}; got {_show(value)}")
    if value.lower() in RESERVED_NAMES:
        raise ValueError(
            f"{name} {value!r} is reserved by the output layout (reserved: {', '.join(sorted(RESERVED_NAMES))})"
        )
    return value


# ------------------------------------------------------------------------------ files and folders


#: Largest text input file (scene file, spec, suite, band or filter table) read [bytes]: 16 MiB.
TEXT_FILE_MAX_BYTES = 16 << 20
#: Largest gridded-field file (.npz) read [bytes]: 4 GiB (its grids are estimated against memory too).
FIELD_FILE_MAX_BYTES = 4 << 30
#: Deepest nesting of tables and arrays in a TOML input file [levels].
TOML_MAX_DEPTH = 32
_GRID_BYTES_PER_VOXEL = 96  # peak while a procedural grid is built (tracemalloc: 89 B per voxel for a flame)


def _path(path: Any, name: str) -> Path:
    if not isinstance(path, (str, PathLike)):
        raise InputTypeError(f"{name} must be a path (str or Path); got {_show(path)}")
    if "\x00" in str(path):
        raise ValueError(f"{name} must be a path without NUL characters; got {_show(str(path))}")
    return Path(path)


def _kind_of(mode: int) -> str:
    import stat

    for test, what in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return what
    return "not a regular file"


def regular_file(path: Any, name: str, *, max_bytes: int | None = None) -> Path:
    """``path`` as a :class:`~pathlib.Path` of an existing regular file (at most ``max_bytes`` long).

    Raises
    ------
    TypeError          Not a str or path.
    FileNotFoundError  ``"{name} not found: 'path'"``.
    ValueError         ``path`` is a folder, a FIFO, a device (``/dev/zero``) or a socket; longer than
                       ``max_bytes``; holds a NUL character.
    """
    import stat

    p = _path(path, name)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise FileNotFoundError(f"{name} not found: {str(p)!r}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{name} must be a regular file; {str(p)!r} is {_kind_of(st.st_mode)}")
    if max_bytes is not None and st.st_size > max_bytes:
        raise ValueError(f"{name} {str(p)!r} is {st.st_size} bytes; at most {max_bytes} are read")
    return p


def read_text_file(path: Any, name: str, *, max_bytes: int = TEXT_FILE_MAX_BYTES) -> str:
    """The UTF-8 text of the regular file ``path`` (see :func:`regular_file`), read to at most ``max_bytes``.

    Raises
    ------
    FileNotFoundError, TypeError  As :func:`regular_file`.
    ValueError   Not a regular file, too long (also when it grows while read, as ``/proc`` files may), not UTF-8.
    """
    p = regular_file(path, name, max_bytes=max_bytes)
    try:
        with open(p, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:  # permission, or a file the system will not read (/proc/self/mem): name the path
        raise type(exc)(exc.errno, exc.strerror, str(p)) from None
    if len(data) > max_bytes:
        raise ValueError(f"{name} {str(p)!r} is longer than the {max_bytes} bytes that are read")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{name} {str(p)!r} is not UTF-8 text (byte {exc.start})") from None


def toml_depth(doc: Any, name: str, max_depth: int = TOML_MAX_DEPTH) -> Any:
    """``doc`` (a parsed TOML document) if its tables and arrays nest at most ``max_depth`` deep (walked without
    recursion)."""
    stack = [(doc, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > max_depth:
            raise ValueError(f"{name} nests tables and arrays more than {max_depth} levels deep")
        if isinstance(node, dict):
            stack.extend((v, depth + 1) for v in node.values())
        elif isinstance(node, list):
            stack.extend((v, depth + 1) for v in node)
    return doc


def available_memory_bytes() -> int:
    """Memory this machine can give a new allocation [bytes]: ``MemAvailable`` of ``/proc/meminfo``, else the
    physical memory."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    import os

    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 1 << 62


def grid_memory(
    voxels: int, name: str, *, bytes_per_voxel: int = _GRID_BYTES_PER_VOXEL, available: int | None = None
) -> int:
    """The estimated memory of building a grid of ``voxels`` cells [bytes], refused when it exceeds half of
    what the machine has (:func:`available_memory_bytes`), with the estimate in the message."""
    need = int(voxels) * int(bytes_per_voxel)
    have = available_memory_bytes() if available is None else int(available)
    if need > have // 2:
        raise ValueError(
            f"{name}: a grid of {voxels} voxels needs about {need / 1e9:.1f} GB of memory; this machine "
            f"has {have / 1e9:.1f} GB available (at most half is used): choose a coarser shape"
        )
    return need


def output_folder(path: Any, name: str = "output folder") -> Path:
    """``path`` as a :class:`~pathlib.Path` where a folder can be written: absent, or a folder (never a file).

    Raises
    ------
    TypeError   Not a str or path.
    ValueError  ``"{name} 'path' is a file, not a folder"``, or ``"... lies under 'parent', which is a file"``.
    """
    p = _path(path, name)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{name} {str(p)!r} is a file, not a folder")
    for parent in p.parents:  # the nearest existing ancestor must be a folder too
        if parent.exists():
            if not parent.is_dir():
                raise ValueError(f"{name} {str(p)!r} lies under {str(parent)!r}, which is a file, not a folder")
            break
    return p


@contextmanager
def prefixed(where: str) -> Iterator[None]:
    """Put ``where: `` in front of the message of a TypeError or ValueError raised inside the block
    (unless it starts with ``where`` already), keeping its kind: a check deep inside a table names the table."""
    try:
        yield
    except (InputTypeError, ValueError) as exc:  # a plain TypeError is a bug: it passes untouched
        msg = str(exc)
        kind = InputTypeError if isinstance(exc, TypeError) else ValueError
        raise kind(msg if msg.startswith(where) else f"{where}: {msg}") from None


# ------------------------------------------------------------------------------ tables (scene files, specs)


def table_list(value: Any, where: str) -> list[Any]:
    """``value`` as a list of entries of an array of tables (``[[camera]]``): a list, or one table alone."""
    if isinstance(value, dict):
        return [value]
    if not isinstance(value, list):
        raise InputTypeError(f"'{where}' must be an array of tables ([[{where}]]); got {type(value).__name__}")
    return value


def check_keys(table: Any, allowed: set[str], where: str, required: set[str] = frozenset()) -> None:
    """TypeError unless ``table`` is a table (dict); ValueError for a key not in ``allowed``, or one of ``required``
    missing."""
    if not isinstance(table, dict):
        raise InputTypeError(f"{where} must be a table; got {type(table).__name__}")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; allowed keys are {sorted(allowed)}")
    missing = sorted(set(required) - set(table))
    if missing:
        raise ValueError(f"{where}: missing required key(s) {missing}")


def get_number(table: dict, key: str, where: str, unit: str, default: Any = None, **limits: Any) -> Any:
    """``table[key]`` checked by :func:`number` (``limits`` as there) as ``"<where>.<key>"``, or ``default``
    when absent (ValueError when absent and ``default`` is None)."""
    if key not in table:
        if default is None:
            kind = "an integer" if limits.get("integer") else "a number"
            raise ValueError(f"{where}: missing required key {key!r} ({kind} {_bracketed(unit)})")
        return default
    return number(table[key], f"{where}.{key}", unit, **limits)


def get_vector(
    table: dict, key: str, where: str, unit: str, default: Any = None, length: int | None = 3, **limits: Any
) -> tuple[Any, ...]:
    """``table[key]`` checked by :func:`vector`, or ``tuple(default)`` when absent (None: required)."""
    if key not in table:
        if default is None:
            what = f"{length or 'a list of'} numbers {_bracketed(unit)}"
            raise ValueError(f"{where}: missing required key {key!r} ({what})")
        return tuple(default)
    return vector(table[key], f"{where}.{key}", unit, length, **limits)


def get_choice(table: dict, key: str, where: str, options: Any, default: str | None = None) -> Any:
    """``table[key]`` checked by :func:`choice`, or ``default`` when absent (None: required)."""
    if key not in table:
        if default is None:
            raise ValueError(f"{where}: missing required key {key!r} (one of {list(options)})")
        return default
    return choice(table[key], f"{where}.{key}", options)


def get_text(table: dict, key: str, where: str) -> str:
    """``table[key]`` checked by :func:`text` (required)."""
    if key not in table:
        raise ValueError(f"{where}: missing required key {key!r} (a non-empty string)")
    return text(table[key], f"{where}.{key}")
