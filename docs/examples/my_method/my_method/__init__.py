"""A temperature method from outside pyrosynth: the two-colour band ratio, then a 3 x 3 median.

Two ways pyrosynth finds it:

- installed (``pip install docs/examples/my_method``), through the entry point ``pyrosynth.methods`` in this
  package's ``pyproject.toml``, which names :data:`RATIO_BAND_MEDIAN3`;
- not installed, with ``pyrosynth validate --plugin my_method`` (or ``--plugin path/to/my_method/__init__.py``):
  the module lists its entries in :data:`METHODS`.

Importing this module registers nothing; it only defines the entry.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import ndimage

from pyrosynth.recon.methods import DEFAULT_MIN_SIGNAL_FRACTION, MethodInputs, TemperatureResult, ratio_band
from pyrosynth.recon.registry import MethodInfo

__version__ = "0.1.0"
__all__ = ["ratio_band_median3", "RATIO_BAND_MEDIAN3", "METHODS"]


def ratio_band_median3(
    inputs: MethodInputs,
    *,
    channels: tuple[str, str] = ("R", "G"),
    alpha: float = 0.0,
    min_signal_fraction: float = DEFAULT_MIN_SIGNAL_FRACTION,
) -> TemperatureResult:
    """Two-colour temperature from the band-radiance ratio (pyrosynth's ``ratio_band``), then the median of
    each pixel's 3 x 3 neighbourhood over the pixels that have a temperature (shot noise down, edges kept).

    Parameters
    ----------
    inputs : MethodInputs        One exposure, as the lab has it.
    channels : (str, str)        The two channels of the ratio.
    alpha : float                Emissivity exponent, ε ∝ λ^-α [-] (0: grey).
    min_signal_fraction : float  Signal threshold (pyrosynth.recon.methods) [-].

    Returns
    -------
    TemperatureResult  Temperature [K] (rows, cols); NaN where ``ratio_band`` gives none.
    """
    raw = ratio_band(inputs, channels=channels, alpha=alpha, min_signal_fraction=min_signal_fraction)
    T = raw.temperature
    with warnings.catch_warnings():  # a window with no temperature at all: NaN, as wanted
        warnings.simplefilter("ignore", RuntimeWarning)
        filled = ndimage.generic_filter(T, np.nanmedian, size=3, mode="nearest")
    T = np.where(np.isfinite(T), filled, np.nan)  # a pixel without its own temperature gets none
    return TemperatureResult(
        temperature=T,
        method="ratio_band_median3",
        options=dict(raw.options),
        details={**raw.details, "ratio_band_temperature": raw.temperature},
    )


#: The registry entry: what the harness needs to know to run the method.
RATIO_BAND_MEDIAN3 = MethodInfo(
    name="ratio_band_median3",
    function=ratio_band_median3,
    summary="two-colour band ratio (ratio_band), then a NaN-aware 3 x 3 median of the temperature",
    reference="light-field paper eqs. 14-15 (as ratio_band); the median is this package's",
    channels=2,
    calibration="band_radiance",
    options={"channels": ("R", "G"), "alpha": 0.0, "min_signal_fraction": DEFAULT_MIN_SIGNAL_FRACTION},
)

#: For ``--plugin my_method``: the entries this module adds, by registry.
METHODS = (RATIO_BAND_MEDIAN3,)
