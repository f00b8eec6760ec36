"""Spectral responses of camera channels, optional filters, and band quadrature for the renderer.

A *spectral response* S(λ) is a tabulated, dimensionless relative spectral
responsivity in energy units (signal per watt), piecewise linear between samples and
zero outside them.  A channel records *band radiance* L_b = ∫ L_λ S(λ) dλ
[W m⁻² sr⁻¹].  A *band set* is the ordered list of channels a camera records
(``rgb_raytrix``: R, G, B; ``ingaas``: NIR).  Band-set files live in
``sim/data/bands/*.csv`` with their provenance in the header.

:class:`SpectralQuadrature` replaces Monte Carlo wavelength sampling in the renderer:
for each band it places the n nodes and weights of the Gauss–Christoffel rule of
the measure S(λ)dλ, so that ∫ f S dλ = Σ wᵢ f(λᵢ) exactly for polynomial f of degree
≤ 2n−1.  For Planck's law between 500 K and 5000 K over these bands the rule with
n = 12 is accurate to better than 1e-6 relative (see :meth:`SpectralQuadrature.max_error`
and the tests).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.scenes.checks import read_text_file
from pyrosynth.scenes.resources import shipped_names, shipped_path
from pyrosynth.sim.physics import radiometry

__all__ = [
    "SpectralResponse",
    "BandSet",
    "SpectralQuadrature",
    "load_band_set",
    "band_set_names",
    "gauss_christoffel",
    "gauss_from_discrete_measure",
]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SpectralResponse:
    """One channel's relative spectral response, or a filter's transmittance.

    Parameters
    ----------
    name : str                  Channel name (``"R"``, ``"NIR"``).
    wavelength : ndarray (n,)   Sample wavelengths λ [m], strictly increasing.
    response : ndarray (n,)     S(λ) [-], >= 0; piecewise linear, zero outside the table.
    provenance : str            Where the numbers come from.
    quantum_efficiency_peak : float or None
                                Peak quantum efficiency [e⁻/photon] used by the sensor model;
                                QE(λ) = peak · (S(λ)/λ)/max(S/λ).
    """

    name: str
    wavelength: NDArray[np.float64]
    response: NDArray[np.float64]
    provenance: str = ""
    quantum_efficiency_peak: float | None = None

    def __post_init__(self) -> None:
        lam = radiometry.validate_wavelength(self.wavelength, f"wavelength of response {self.name!r}")
        S = np.asarray(self.response, dtype=float)
        if lam.ndim != 1 or S.shape != lam.shape or lam.size < 2:
            raise ValueError(f"response {self.name!r}: wavelength and response must be 1-D of equal length >= 2")
        if not np.all(np.diff(lam) > 0):
            raise ValueError(f"response {self.name!r}: wavelength must be strictly increasing")
        if not np.all(np.isfinite(S)) or np.any(S < 0) or not np.any(S > 0):
            raise ValueError(f"response {self.name!r}: values must be finite, >= 0 and not all zero")
        if self.quantum_efficiency_peak is not None and not 0 < self.quantum_efficiency_peak <= 1:
            raise ValueError(
                f"quantum_efficiency_peak of {self.name!r} must be in (0, 1] e⁻/photon; "
                f"got {self.quantum_efficiency_peak!r}"
            )
        lam = lam.copy()
        S = S.copy()
        lam.flags.writeable = False
        S.flags.writeable = False
        object.__setattr__(self, "wavelength", lam)
        object.__setattr__(self, "response", S)

    def __call__(self, wavelength: ArrayLike) -> NDArray[np.float64]:
        """S at ``wavelength`` [m] (linear interpolation, 0 outside the table) [-]."""
        lam = radiometry.validate_wavelength(wavelength)
        return np.interp(lam, self.wavelength, self.response, left=0.0, right=0.0)

    @property
    def support(self) -> tuple[float, float]:
        """Smallest and largest wavelength where S > 0 [m]."""
        nz = np.nonzero(self.response > 0)[0]
        lo = self.wavelength[max(nz[0] - 1, 0)]
        hi = self.wavelength[min(nz[-1] + 1, self.wavelength.size - 1)]
        return float(lo), float(hi)

    @property
    def peak_wavelength(self) -> float:
        """Wavelength of the maximum of S [m]."""
        return float(self.wavelength[np.argmax(self.response)])

    def band_radiance(self, temperature: ArrayLike, emissivity: ArrayLike | float | None = None) -> NDArray[np.float64]:
        """Band radiance ∫ ε L_λ(T) S dλ [W m⁻² sr⁻¹] of a body at ``temperature`` [K]."""
        return radiometry.band_radiance(temperature, self.wavelength, self.response, emissivity)

    def quantum_efficiency(self, wavelength: ArrayLike) -> NDArray[np.float64]:
        """Quantum efficiency QE(λ) [e⁻/photon] at ``wavelength`` [m]."""
        if self.quantum_efficiency_peak is None:
            raise ValueError(f"response {self.name!r} has no quantum_efficiency_peak")
        # S is piecewise linear, so S(λ)/λ is monotonic on every table interval: its maximum is at a node.
        # QE·λ is then exactly proportional to S, which makes the sensor's photon count exact.
        scale = self.quantum_efficiency_peak / np.max(self.response / self.wavelength)
        lam = radiometry.validate_wavelength(wavelength)
        return scale * np.interp(lam, self.wavelength, self.response, left=0.0, right=0.0) / lam

    def with_filter(self, transmittance: SpectralResponse) -> SpectralResponse:
        """This response multiplied by a filter's transmittance curve (both piecewise linear).

        The product is sampled on the union of both tables plus interval midpoints, so
        the piecewise-linear product differs from the exact product by < 1e-4 of its peak
        for the ≤ 5 nm tables used here.  The result is *not* renormalised.
        """
        grid = np.union1d(self.wavelength, transmittance.wavelength)
        grid = np.union1d(grid, 0.5 * (grid[1:] + grid[:-1]))
        S = np.interp(grid, self.wavelength, self.response, left=0.0, right=0.0)
        F = np.interp(grid, transmittance.wavelength, transmittance.response, left=0.0, right=0.0)
        if np.any(F > 1 + 1e-9):
            raise ValueError(f"filter {transmittance.name!r} transmittance exceeds 1; got max {F.max()!r}")
        if not np.any(S * F > 0):
            raise ValueError(f"filter {transmittance.name!r} does not overlap response {self.name!r}")
        return SpectralResponse(
            name=self.name,
            wavelength=grid,
            response=S * F,
            provenance=f"{self.provenance} | filtered by {transmittance.name}: {transmittance.provenance}",
            quantum_efficiency_peak=self.quantum_efficiency_peak,
        )

    def to_dict(self) -> dict:
        """JSON-ready description (wavelengths in nm, as ``camera.json`` stores them)."""
        return {
            "name": self.name,
            "wavelength_nm": [round(float(v) * 1e9, 6) for v in self.wavelength],
            "response": [float(v) for v in self.response],
            "response_kind": "relative spectral responsivity in energy units, [-]",
            "quantum_efficiency_peak": self.quantum_efficiency_peak,
            "provenance": self.provenance,
        }


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BandSet:
    """The ordered channels of one camera.

    Parameters
    ----------
    name : str                         Band-set name (``"rgb_raytrix"``).
    channels : tuple of SpectralResponse  Channels in output order.
    provenance : str                   Header text of the source file.
    """

    name: str
    channels: tuple[SpectralResponse, ...]
    provenance: str = ""

    def __post_init__(self) -> None:
        if not self.channels:
            raise ValueError(f"band set {self.name!r} has no channels")
        names = [c.name for c in self.channels]
        if len(set(names)) != len(names):
            raise ValueError(f"band set {self.name!r} has duplicate channel names {names}")
        object.__setattr__(self, "channels", tuple(self.channels))

    @property
    def names(self) -> tuple[str, ...]:
        """Channel names in order."""
        return tuple(c.name for c in self.channels)

    def __len__(self) -> int:
        return len(self.channels)

    def __getitem__(self, key: str | int) -> SpectralResponse:
        if isinstance(key, int):
            return self.channels[key]
        for c in self.channels:
            if c.name == key:
                return c
        raise KeyError(f"band set {self.name!r} has no channel {key!r}; channels are {list(self.names)}")

    @property
    def support(self) -> tuple[float, float]:
        """Wavelength range covered by any channel [m]."""
        s = [c.support for c in self.channels]
        return min(a for a, _ in s), max(b for _, b in s)

    def band_radiance(self, temperature: ArrayLike, emissivity: float | None = None) -> NDArray[np.float64]:
        """Band radiance of every channel [W m⁻² sr⁻¹], shape ``temperature.shape + (n_channels,)``."""
        return np.stack([c.band_radiance(temperature, emissivity) for c in self.channels], axis=-1)

    def with_filter(self, transmittance: SpectralResponse, name: str | None = None) -> BandSet:
        """Every channel multiplied by one filter transmittance."""
        return BandSet(
            name=name or f"{self.name}+{transmittance.name}",
            channels=tuple(c.with_filter(transmittance) for c in self.channels),
            provenance=self.provenance,
        )

    def to_dict(self) -> dict:
        """JSON-ready description of every channel."""
        return {"name": self.name, "channels": [c.to_dict() for c in self.channels]}


def band_set_names() -> tuple[str, ...]:
    """Names of the band sets shipped in ``sim/data/bands``."""
    return shipped_names("pyrosynth.sim.physics", "data/bands", ".csv")


def load_band_set(name_or_path: str | Path) -> BandSet:
    """Load a band set by shipped name (``"rgb_raytrix"``, ``"ingaas"``) or from a CSV file.

    The file has ``# key: value`` header lines (``quantum_efficiency_peak: R=0.45 G=0.55``
    gives per-channel peak QE) followed by a CSV table whose first column is
    ``wavelength_nm`` and whose other columns are channels.

    Raises
    ------
    FileNotFoundError  If the name is not shipped and no such file exists.
    ValueError         If the table is malformed.
    """
    p = Path(name_or_path)
    if not p.suffix:
        p = shipped_path("pyrosynth.sim.physics", "data", "bands", f"{name_or_path}.csv")
        if not p.exists():
            raise FileNotFoundError(
                f"unknown band set {str(name_or_path)!r}; shipped band sets are {list(band_set_names())}"
            )
    elif not p.exists():
        raise FileNotFoundError(f"band set file not found: {str(p)!r}")
    meta: dict[str, str] = {}
    header: list[str] = []
    rows: list[list[float]] = []
    columns: list[str] | None = None
    last_key = None
    for raw in read_text_file(p, "band set file").splitlines():  # a regular file of bounded size
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            text = line[1:].strip()
            header.append(text)
            if ":" in text and not raw.startswith("#  "):
                key, value = text.split(":", 1)
                last_key = key.strip()
                meta[last_key] = value.strip()
            elif last_key is not None:
                meta[last_key] += " " + text
            continue
        if columns is None:
            columns = [c.strip() for c in line.split(",")]
            if columns[0] != "wavelength_nm" or len(columns) < 2:
                raise ValueError(
                    f"band set file {str(p)!r}: the first line after the '#' comments must be the CSV "
                    f"header 'wavelength_nm,<channel>,...'; got {len(columns)} column(s) not starting "
                    f"with 'wavelength_nm'"
                )
            continue
        try:
            rows.append([float(v) for v in line.split(",")])
        except ValueError:
            raise ValueError(
                f"band set file {str(p)!r}: table row {len(rows) + 1} is not comma-separated numbers"
            ) from None
    if columns is None or not rows:
        raise ValueError(f"{p}: no table found")
    table = np.array(rows)
    if table.shape[1] != len(columns):
        raise ValueError(f"{p}: rows have {table.shape[1]} values, header names {len(columns)} columns")
    qe: dict[str, float] = {}
    for item in meta.get("quantum_efficiency_peak", "").split():
        k, _, v = item.partition("=")
        qe[k] = float(v)
    provenance = meta.get("provenance", "")
    lam = table[:, 0] * 1e-9
    channels = tuple(
        SpectralResponse(
            name=col,
            wavelength=lam,
            response=table[:, i + 1],
            provenance=provenance,
            quantum_efficiency_peak=qe.get(col),
        )
        for i, col in enumerate(columns[1:])
    )
    return BandSet(name=meta.get("band_set", p.stem), channels=channels, provenance="\n".join(header))


# --------------------------------------------------------------------------- quadrature


def gauss_christoffel(response: SpectralResponse, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Nodes [m] and weights [m] of the n-point Gauss rule for the measure S(λ) dλ.

    Built by the discretised Stieltjes procedure on the exact piecewise-linear measure
    (4-point Gauss–Legendre per table interval) and the Golub–Welsch eigenvalue
    method; the weights are positive and sum to ∫ S dλ.

    Parameters
    ----------
    response : SpectralResponse  The channel.
    n : int                      Number of nodes, 1 ≤ n ≤ 40.

    Returns
    -------
    (ndarray (n,), ndarray (n,))  Nodes λᵢ [m] in increasing order and weights wᵢ [m].
    """
    if not (isinstance(n, int) and 1 <= n <= 40):
        raise ValueError(f"number of quadrature nodes must be an integer in [1, 40]; got {n!r}")
    x, w = radiometry.band_nodes(response.wavelength, response.response)
    return gauss_from_discrete_measure(x, w, n)


def gauss_from_discrete_measure(
    x: NDArray[np.float64], w: NDArray[np.float64], n: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """n-point Gauss rule of a measure given as a fine discrete rule (nodes ``x`` [m], weights ``w`` > 0).

    Discretised Stieltjes recurrence and Golub–Welsch; used by :func:`gauss_christoffel` and for
    product measures such as S(λ)·s_LED(λ) dλ (:mod:`pyrosynth.sim.physics.light_spectra`).

    Returns
    -------
    (ndarray (n,), ndarray (n,))  Nodes [m] increasing and weights (same unit as ``w``).
    """
    x = np.asarray(x, float)
    w = np.asarray(w, float)
    if x.shape != w.shape or x.ndim != 1 or x.size < n or np.any(w < 0) or not np.any(w > 0):
        raise ValueError(f"discrete measure needs >= {n} nodes with weights >= 0, not all 0; got {x.size} nodes")
    c, h = 0.5 * (x.max() + x.min()), 0.5 * (x.max() - x.min())
    t = (x - c) / h
    alpha = np.zeros(n)
    beta = np.zeros(n)
    p_prev = np.zeros_like(t)
    p = np.ones_like(t)
    norm_prev = 1.0
    for k in range(n):
        norm = np.sum(w * p * p)
        alpha[k] = np.sum(w * t * p * p) / norm
        beta[k] = norm if k == 0 else norm / norm_prev
        p_next = (t - alpha[k]) * p - (beta[k] if k > 0 else 0.0) * p_prev
        scale = np.sqrt(np.sum(w * p_next * p_next)) or 1.0  # rescale to avoid overflow; ratios unchanged
        p_prev, p, norm_prev = p / scale, p_next / scale, norm / scale**2
    J = np.diag(alpha) + np.diag(np.sqrt(beta[1:]), 1) + np.diag(np.sqrt(beta[1:]), -1)
    nodes, vecs = np.linalg.eigh(J)
    weights = beta[0] * vecs[0, :] ** 2
    return c + h * nodes, weights


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SpectralQuadrature:
    """Deterministic spectral quadrature of a band set: band_k = Σᵢ W[k, i] L(λᵢ).

    Each band gets its own ``nodes_per_band`` Gauss–Christoffel nodes; the renderer
    evaluates radiance at all nodes of all bands and contracts with ``weights``.

    Parameters
    ----------
    bands : BandSet        The camera's channels.
    nodes_per_band : int   Gauss nodes per channel (default 12).

    Attributes
    ----------
    wavelengths : ndarray (n_nodes,)        Node wavelengths λᵢ [m].
    weights : ndarray (n_bands, n_nodes)    Weights [m]; radiance per metre × weight = W m⁻² sr⁻¹.
    """

    bands: BandSet
    nodes_per_band: int = 12
    wavelengths: NDArray[np.float64] = field(init=False)
    weights: NDArray[np.float64] = field(init=False)

    def __post_init__(self) -> None:
        lams, cols = [], []
        for k, ch in enumerate(self.bands.channels):
            x, w = gauss_christoffel(ch, self.nodes_per_band)
            lams.append(x)
            col = np.zeros((len(self.bands), x.size))
            col[k] = w
            cols.append(col)
        object.__setattr__(self, "wavelengths", np.concatenate(lams))
        object.__setattr__(self, "weights", np.concatenate(cols, axis=1))

    @property
    def n_nodes(self) -> int:
        """Total number of wavelength nodes [-]."""
        return int(self.wavelengths.size)

    def integrate(self, spectral_radiance: ArrayLike) -> NDArray[np.float64]:
        """Band radiance [W m⁻² sr⁻¹] from L_λ at the nodes [W m⁻² sr⁻¹ m⁻¹], last axis = nodes."""
        return np.asarray(spectral_radiance, float) @ self.weights.T

    def max_error(self, t_min: float = 500.0, t_max: float = 5000.0, n: int = 64) -> float:
        """Largest relative error of the rule for blackbody band radiance over [t_min, t_max] K [-]."""
        T = np.geomspace(t_min, t_max, n)
        exact = self.bands.band_radiance(T)
        approx = self.integrate(radiometry.planck_radiance(self.wavelengths[None, :], T[:, None]))
        return float(np.max(np.abs(approx / exact - 1.0)))

    def max_scene_error(self, t_min: float, t_max: float, n: int = 64) -> float:
        """Largest blackbody band-radiance error over [t_min, t_max] K, relative to each band's
        radiance at t_max — the error that matters in a scene whose hottest emitter is at t_max [-]."""
        T = np.geomspace(t_min, t_max, n) if t_max > t_min else np.array([t_max])
        exact = self.bands.band_radiance(T)
        approx = self.integrate(radiometry.planck_radiance(self.wavelengths[None, :], T[:, None]))
        return float(np.max(np.abs(approx - exact) / exact[-1:]))

    @classmethod
    def for_scene(
        cls, bands: BandSet, t_min: float, t_max: float, rtol: float = 1e-6, n_min: int = 6, n_max: int = 16
    ) -> SpectralQuadrature:
        """The fewest nodes per band (n_min…n_max) whose :meth:`max_scene_error` is below ``rtol``.

        ``n_min = 6`` keeps a margin for integrands that are not pure Planck (emissivity
        tables, soot dispersion, transmittance), which the test suite checks separately.

        Parameters
        ----------
        bands : BandSet          The camera's channels.
        t_min, t_max : float     Coldest and hottest emitting temperature in the scene [K], > 0.
        rtol : float             Error bound relative to the band radiance at t_max [-].
        """
        if not (0 < t_min <= t_max):
            raise ValueError(f"need 0 K < t_min <= t_max; got {t_min!r} K, {t_max!r} K")
        q = cls(bands=bands, nodes_per_band=n_min)
        for n in range(n_min + 1, n_max + 1):
            if q.max_scene_error(t_min, t_max) < rtol:
                break
            q = cls(bands=bands, nodes_per_band=n)
        return q
