"""Checked reading of scene-file table values: every error names the table, key, value and unit."""

from __future__ import annotations

import math
from typing import Any

__all__ = ["check_keys", "is_number", "number", "integer", "vector", "choice", "string"]


def check_keys(table: dict[str, Any], allowed: set[str], where: str, required: set[str] = frozenset()) -> None:
    """Raise ValueError for keys of ``table`` not in ``allowed`` or missing ``required`` ones."""
    if not isinstance(table, dict):
        raise ValueError(f"{where} must be a table; got {type(table).__name__}")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; allowed keys are {sorted(allowed)}")
    missing = sorted(required - set(table))
    if missing:
        raise ValueError(f"{where}: missing required key(s) {missing}")


def is_number(v: Any) -> bool:
    """Whether ``v`` is a finite int or float (not a bool)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def number(table: dict, key: str, where: str, unit: str, default: float | None = None, *, lo: float | None = None,
           hi: float | None = None, lo_open: bool = False, hi_open: bool = False) -> float:
    """``table[key]`` as a finite float within [lo, hi] (open ends as asked), or ``default`` when absent."""
    if key not in table:
        if default is None:
            raise ValueError(f"{where}: missing required key {key!r} [{unit}]")
        return default
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{where}.{key} must be a number [{unit}]; got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{where}.{key} must be finite [{unit}]; got {v!r}")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ValueError(f"{where}.{key} must be {'>' if lo_open else '>='} {lo:g} {unit}; got {v!r} {unit}")
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise ValueError(f"{where}.{key} must be {'<' if hi_open else '<='} {hi:g} {unit}; got {v!r} {unit}")
    return v


def integer(table: dict, key: str, where: str, default: int | None = None, *, lo: int | None = None,
            hi: int | None = None) -> int:
    """``table[key]`` as an int within [lo, hi], or ``default`` when absent."""
    if key not in table:
        if default is None:
            raise ValueError(f"{where}: missing required key {key!r} (an integer)")
        return default
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError(f"{where}.{key} must be an integer; got {v!r}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ValueError(f"{where}.{key} must be an integer within [{lo}, {hi}]; got {v!r}")
    return v


def vector(table: dict, key: str, where: str, unit: str, default: Any = None, n: int = 3) -> tuple[float, ...]:
    """``table[key]`` as a tuple of ``n`` finite floats, or ``default`` when absent."""
    if key not in table:
        if default is None:
            raise ValueError(f"{where}: missing required key {key!r} ({n} numbers [{unit}])")
        return tuple(default)
    v = table[key]
    if not isinstance(v, (list, tuple)) or len(v) != n or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v):
        raise ValueError(f"{where}.{key} must be {n} finite numbers [{unit}]; got {v!r}")
    out = tuple(float(x) for x in v)
    if not all(math.isfinite(x) for x in out):
        raise ValueError(f"{where}.{key} must be {n} finite numbers [{unit}]; got {v!r}")
    return out


def choice(table: dict, key: str, where: str, options: tuple[str, ...], default: str | None = None) -> str:
    """``table[key]`` as one of ``options``, or ``default`` when absent."""
    if key not in table:
        if default is None:
            raise ValueError(f"{where}: missing required key {key!r} (one of {list(options)})")
        return default
    v = table[key]
    if v not in options:
        raise ValueError(f"{where}.{key} must be one of {list(options)}; got {v!r}")
    return v


def string(table: dict, key: str, where: str) -> str:
    """``table[key]`` as a non-empty string."""
    if key not in table:
        raise ValueError(f"{where}: missing required key {key!r}")
    v = table[key]
    if not isinstance(v, str) or not v:
        raise ValueError(f"{where}.{key} must be a non-empty string; got {v!r}")
    return v
