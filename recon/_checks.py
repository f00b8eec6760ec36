"""Argument checks shared by the reconstruction modules (internal).

Every public function of :mod:`recon` validates at its boundary with these helpers, so
messages always name the parameter, the value received and its unit.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.sim.physics.radiometry import validate_temperature, validate_wavelength

__all__ = [
    "describe",
    "finite_array",
    "positive_array",
    "positive_scalar",
    "temperature_array",
    "wavelength_scalar",
    "frozen_array",
    "frozen_mapping",
    "ReadOnlyMapping",
    "celsius_to_kelvin",
]

#: Offset between the Celsius and Kelvin scales [K].
ZERO_CELSIUS_K = 273.15


def describe(a: NDArray[np.float64]) -> str:
    """Short description of an array's values for error messages."""
    a = np.asarray(a, dtype=float)
    if a.size == 1:
        return repr(float(a.reshape(-1)[0]))
    if a.size == 0:
        return "an empty array"
    finite = a[np.isfinite(a)]
    span = f"values in [{finite.min()!r}, {finite.max()!r}]" if finite.size else "no finite values"
    n_bad = a.size - finite.size
    return span + (f" and {n_bad} non-finite" if n_bad else "")


def finite_array(value: ArrayLike, name: str, unit: str) -> NDArray[np.float64]:
    """``value`` as a float array; raises ValueError naming ``name`` if any entry is NaN or infinite."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be numbers [{unit}]; got {type(value).__name__}") from None
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite [{unit}]; got {describe(a)}")
    return a


def positive_array(value: ArrayLike, name: str, unit: str) -> NDArray[np.float64]:
    """``value`` as a float array of finite values > 0."""
    a = finite_array(value, name, unit)
    if a.size and not np.all(a > 0):
        raise ValueError(f"{name} must be > 0 {unit}; got {describe(a)}")
    return a


def positive_scalar(value: Any, name: str, unit: str) -> float:
    """``value`` as a finite float > 0."""
    a = positive_array(value, name, unit)
    if a.ndim != 0 and a.size != 1:
        raise ValueError(f"{name} must be one number [{unit}]; got shape {a.shape}")
    return float(a.reshape(-1)[0])


def temperature_array(value: ArrayLike, name: str = "temperature") -> NDArray[np.float64]:
    """``value`` as absolute temperatures [K] (finite, > 0; hints at °C slips)."""
    return validate_temperature(value, name)


def wavelength_scalar(value: Any, name: str = "wavelength") -> float:
    """``value`` as one wavelength in metres (hints at nanometre slips)."""
    lam = validate_wavelength(value, name)
    if lam.size != 1:
        raise ValueError(f"{name} must be one wavelength [m]; got shape {lam.shape}")
    return float(lam.reshape(-1)[0])


def frozen_array(value: ArrayLike, name: str, unit: str, ndim: int | None = None) -> NDArray[np.float64]:
    """A read-only float64 copy of ``value`` (finite), optionally of a given dimension."""
    a = np.array(finite_array(value, name, unit), dtype=float)
    if ndim is not None and a.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-D array [{unit}]; got shape {a.shape}")
    a.flags.writeable = False
    return a


class ReadOnlyMapping(Mapping):
    """A read-only dict that pickles (``types.MappingProxyType`` does not, and results and
    inputs must travel to Dask workers)."""

    __slots__ = ("_data",)
    _data: dict[Any, Any]

    def __init__(self, data: Mapping[Any, Any] | None = None) -> None:
        object.__setattr__(self, "_data", dict(data or {}))

    def __getitem__(self, key: Any) -> Any:
        return self._data[key]

    def __iter__(self) -> Iterator[Any]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("ReadOnlyMapping is immutable")

    def __repr__(self) -> str:
        return repr(self._data)

    def __reduce__(self):
        return (ReadOnlyMapping, (self._data,))


def frozen_mapping(value: Mapping[str, Any], name: str) -> Mapping[str, Any]:
    """A read-only copy of a mapping with str keys."""
    if not isinstance(value, Mapping):
        raise TypeError(f"{name} must be a mapping of channel name to array; got {type(value).__name__}")
    for k in value:
        if not isinstance(k, str):
            raise TypeError(f"{name} keys must be channel names (str); got {k!r}")
    return ReadOnlyMapping(value)


def celsius_to_kelvin(value_degC: ArrayLike, name: str = "temperature_degC") -> NDArray[np.float64]:
    """Temperatures typed in degrees Celsius [°C] as kelvin [K] (T = t + 273.15); must be above −273.15 °C."""
    t = finite_array(value_degC, name, "°C")
    if t.size and not np.all(t > -ZERO_CELSIUS_K):
        raise ValueError(f"{name} must be above -273.15 °C; got {describe(t)}")
    return t + ZERO_CELSIUS_K
