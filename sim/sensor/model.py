"""The image sensor: band radiance in, digital numbers out (EMVA 1288 terms), shared by every camera.

Chain, per pixel (i, j) and band b, for integration time t [s]:

1. **Camera equation** (distant object, small field angle, no natural vignetting; the
   optics' transmittance τ and f-number N are the lens's):
   E = π τ L / (4 N²), so the spectral photon irradiance is E_p,λ = π τ L_λ λ / (4 N² h c).
2. **Photons → electrons**.  The band's response S(λ) is a relative *energy*
   responsivity, S ∝ QE(λ)·λ, and :meth:`pyrosynth.sim.physics.spectral.SpectralResponse.quantum_efficiency`
   defines QE(λ) = q · (S(λ)/λ) / m with q the peak QE and m = max(S/λ) [m⁻¹].  Hence
   QE(λ)·λ = (q/m)·S(λ) and the mean photo-electron count is *exactly* linear in the
   band radiance L_b = ∫ L_λ S dλ that the renderer delivers::

       μ_e = A t ∫ QE(λ) E_p,λ dλ = (A t π τ / (4 N²)) · (q / (m h c)) · L_b,

   A = pixel_pitch² [m²] (fill factor and micro-lens gain are folded into q).
   :meth:`SensorModel.electrons_per_band_radiance` returns that factor per band.
3. **PRNU**: μ_e,ij = (1 + prnu·z_ij) μ_e (z ~ N(0, 1) fixed pattern, clipped at 0) — a
   per-pixel QE spread, applied to the mean before shot noise.
4. **Dark current** with DSNU: D_ij ~ Gamma(mean ``dark_current``, rms
   ``dark_current_nonuniformity``) [e⁻/s], fixed pattern; its mean charge D_ij t.
5. **Shot noise**: n_ij ~ Poisson(μ_e,ij + D_ij t) — photo and dark charge are both
   Poisson and independent, so one draw of their sum is exact.  Optionally (``poisson_threshold``)
   N(μ, μ) rounded to whole electrons for large means, for speed.
6. **Full well**: n ← min(n, ``full_well``).
7. **Column striping** (read-out, stereo-NIR paper §4.1): each column c gets the fixed offset
   s_c(t) = z_c (``striping_offset`` + ``striping_rate``·t) [e⁻], z_c ~ N(0, 1) fixed pattern,
   so the striping amplitude (rms over columns) grows linearly with integration time.
8. **Read noise**: + N(0, ``read_noise``²) [e⁻].
9. **Gain and response**: x = K g_b (n + s_c + read) [DN] with K = ``gain`` [DN/e⁻] and g_b the
   band's white-balance gain (``channel_gains``, default 1 for every band); an optional
   non-linearity shared by the bands (:mod:`pyrosynth.sim.sensor.response`; ``gamma``:
   y = y_fs (x/y_fs)^γ; ``knee``: slope ``knee_slope`` above ``knee_dn``; ``power_clip``: the
   power law followed by a soft clip from ``clip_knee`` · y_fs; ``table``: ``response_table``
   interpolated), y_fs = 2^bits − 1 − offset.
10. **ADC**: DN = clip(round(offset + y), 0, 2^bits − 1) as uint32 — saturating, never wrapping.
    With ``output_bit_depth`` (an 8-bit output mode) the frame is delivered on that scale instead:
    DN = clip(round((offset + y) · (2^bits_out − 1)/(2^bits − 1)), 0, 2^bits_out − 1); the ADC's own
    rounding before the camera's look-up table (< 1/16 of an 8-bit step for a 12-bit ADC) is left out.
11. **Defects** (seeded map, stereo-NIR paper §4.1): dead pixels read ``offset`` exactly,
    stuck pixels a fixed level uniform in [0, 2^bits − 1]; both have zero temporal variance.
12. **Bayer mosaic** (optional, ``bayer = "RGGB"``): pixel (even row, even col) records band 0
    (R), (even, odd) and (odd, even) band 1 (G), (odd, odd) band 2 (B).  Without a mosaic every
    band is recorded by the same pixel array, as through a filter wheel: same fixed pattern,
    independent temporal noise.

Randomness: temporal noise comes from the ``rng`` of :meth:`SensorModel.expose` (same seed,
same frame).  Fixed-pattern maps (PRNU, DSNU, striping, defects) come from a separate stream
``SeedSequence(fixed_pattern_seed, spawn_key=(k,))`` with k = 0 dark current, 1 PRNU,
2 columns, 3 defects, 4 stuck levels, so a sensor stays the same camera from frame to frame
and one map does not change when another parameter does.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.scenes.checks import InputTypeError, boolean, choice, number
from pyrosynth.sim.physics.constants import C, H
from pyrosynth.sim.physics.spectral import BandSet, SpectralResponse
from pyrosynth.sim.sensor.response import power_law, power_soft_clip, table_response

__all__ = ["SensorModel", "FixedPattern", "electrons_per_band_radiance", "DEFECT_GOOD", "DEFECT_DEAD", "DEFECT_STUCK"]

#: Defect-map codes [-].
DEFECT_GOOD, DEFECT_DEAD, DEFECT_STUCK = 0, 1, 2
_RESPONSES = ("linear", "gamma", "knee", "power_clip", "table")
_BAYER = ("none", "RGGB")
#: Pixels processed at once (whole rows): bounds temporaries and keeps them in cache [-].
_CHUNK_PIXELS = 1 << 18  # 1 MB of float32: best of 2^16-2^20 on the 28.8 Mpx benchmark frame


def electrons_per_band_radiance(
    response: SpectralResponse,
    *,
    pixel_area: float,
    integration_time: float,
    f_number: float,
    optics_transmittance: float,
) -> float:
    """Mean photo-electrons per unit band radiance for one channel (camera equation × QE).

    Parameters
    ----------
    response : SpectralResponse   Channel with ``quantum_efficiency_peak`` set.
    pixel_area : float            Light-collecting pixel area A [m²].
    integration_time : float      t [s].
    f_number : float              Working f-number N [-].
    optics_transmittance : float  τ [-].

    Returns
    -------
    float  μ_e / L_b [e⁻ per W m⁻² sr⁻¹] = A t π τ q / (4 N² m h c), m = max(S/λ) [m⁻¹].
    """
    if response.quantum_efficiency_peak is None:
        raise ValueError(
            f"band {response.name!r} has no quantum_efficiency_peak [e⁻/photon]; the sensor model needs it "
            "(band-set CSV header 'quantum_efficiency_peak: NAME=0.8')"
        )
    m = float(np.max(response.response / response.wavelength))
    q = float(response.quantum_efficiency_peak)
    return pixel_area * integration_time * math.pi * optics_transmittance / (4.0 * f_number**2) * q / (m * H * C)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class FixedPattern:
    """The fixed-pattern maps of one sensor at one image size (same for every frame).

    Attributes
    ----------
    dark_current : ndarray (rows, cols) float32   D_ij [e⁻/s], >= 0.
    prnu : ndarray (rows, cols) float32           Photo-response gain 1 + prnu·z [-], >= 0.
    column : ndarray (cols,) float32              Striping pattern z_c [-] (× amplitude(t) = e⁻).
    defects : ndarray (rows, cols) uint8          0 good, 1 dead, 2 stuck.
    stuck_level : ndarray (rows, cols) uint32     DN of stuck pixels (0 elsewhere) [DN].
    dead_px, stuck_px : tuple of 2 int arrays    (row indices, column indices) where ``defects`` is 1 and 2
                                                  (for writing frames fast).
    """

    dark_current: NDArray[np.float32]
    prnu: NDArray[np.float32]
    column: NDArray[np.float32]
    defects: NDArray[np.uint8]
    stuck_level: NDArray[np.uint32]
    dead_px: tuple[NDArray[np.intp], NDArray[np.intp]]
    stuck_px: tuple[NDArray[np.intp], NDArray[np.intp]]

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) [px]."""
        return self.defects.shape  # type: ignore[return-value]


@functools.lru_cache(maxsize=2)
def _fixed_pattern(
    seed: int, rows: int, cols: int, mu: float, sd: float, prnu_rms: float, dead: float, stuck: float, adc_max: int
) -> FixedPattern:
    streams = [np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(k,))) for k in range(5)]
    if mu > 0 and sd > 0:  # Gamma: non-negative with the given mean and rms
        dark = streams[0].standard_gamma((mu / sd) ** 2, size=(rows, cols), dtype=np.float32) * np.float32(sd**2 / mu)
    else:
        dark = np.full((rows, cols), mu, np.float32)
    prnu = streams[1].standard_normal((rows, cols), dtype=np.float32)
    prnu *= np.float32(prnu_rms)
    prnu += np.float32(1.0)
    np.maximum(prnu, 0.0, out=prnu)
    column = streams[2].standard_normal(cols, dtype=np.float32)
    n = rows * cols
    n_dead = round(dead * n)
    n_stuck = min(round(stuck * n), n - n_dead)
    defects = np.zeros(n, np.uint8)
    chosen = streams[3].choice(n, size=n_dead + n_stuck, replace=False)
    defects[chosen[:n_dead]] = DEFECT_DEAD
    defects[chosen[n_dead:]] = DEFECT_STUCK
    stuck_level = np.zeros(n, np.uint32)
    stuck_level[chosen[n_dead:]] = streams[4].integers(0, adc_max, size=n_stuck, endpoint=True, dtype=np.uint32)
    maps = (dark, prnu, column, defects, stuck_level)
    for a in maps:
        a.flags.writeable = False  # shared by every sensor with the same key
    dead_px = np.divmod(np.sort(chosen[:n_dead]), cols)
    stuck_px = np.divmod(np.sort(chosen[n_dead:]), cols)
    for a in (*dead_px, *stuck_px):
        a.flags.writeable = False
    return FixedPattern(
        dark_current=dark,
        prnu=prnu,
        column=column,
        defects=defects.reshape(rows, cols),
        stuck_level=stuck_level.reshape(rows, cols),
        dead_px=dead_px,
        stuck_px=stuck_px,
    )


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SensorModel:
    """A linear (optionally non-linear) photon-counting image sensor with fixed-pattern defects.

    Parameters
    ----------
    name : str                       Preset or user name.
    pixel_pitch : float              Square pixel pitch [m]; A = pitch² (e.g. 30e-6).
    integration_time : float         Exposure t [s], in (0, 10].
    f_number : float                 Working f-number of the lens N [-], >= 0.5.
    optics_transmittance : float     Lens (and window) transmittance τ [-], in (0, 1].
    full_well : float                Full-well capacity [e⁻], > 0.
    read_noise : float               Temporal dark noise σ_d0 [e⁻ rms], >= 0.
    dark_current : float             Mean dark current μ_D [e⁻/s], >= 0.
    dark_current_nonuniformity : float
                                     DSNU: rms of the per-pixel dark current [e⁻/s], >= 0.
    prnu : float                     PRNU: rms relative photo-response spread [-], in [0, 0.5].
    gain : float                     System gain K [DN/e⁻], > 0.
    bit_depth : int                  ADC resolution [bit], 1–24 (float32 holds integers to 2²⁴ exactly).
    offset : float                   Black level [DN], in [0, 2^bits − 1].
    dead_pixel_fraction : float      Fraction of dead pixels [-], in [0, 1].
    stuck_pixel_fraction : float     Fraction of stuck pixels [-], in [0, 1]; dead + stuck <= 1.
    striping_offset : float          Column-striping rms at t = 0 [e⁻], >= 0.
    striping_rate : float            Growth of the column-striping rms with t [e⁻/s], >= 0.
    bayer : str                      ``"none"`` or ``"RGGB"`` (needs 3 bands R, G, B in that order).
    response : str                   ``"linear"``, ``"gamma"``, ``"knee"``, ``"power_clip"`` or ``"table"``.
    gamma : float                    Exponent of the ``gamma`` and ``power_clip`` responses [-], > 0.
    knee_dn : float                  Start of the ``knee`` compression, above offset [DN], > 0.
    knee_slope : float               Slope above the knee [-], in (0, 1].
    clip_knee : float                Start of the ``power_clip`` soft clip, as a fraction of y_fs [-], in (0, 1];
                                     1: no soft clip (the ADC clips hard).
    response_table : tuple of (float, float)
                                     The ``table`` response: (linear DN in, DN out) pairs above black level [DN],
                                     >= 2, DN in strictly increasing, DN out non-decreasing.
    channel_gains : tuple of float   White balance: analog gain of each band relative to ``gain`` [-], > 0, one per
                                     band (checked at exposure); empty: 1 for every band.
    output_bit_depth : int           Bits of the delivered frame [bit], 1–24 (e.g. 8 for an 8-bit output mode); 0:
                                     the ADC's ``bit_depth``.
    fixed_pattern_seed : int         Seed of the fixed-pattern maps: the identity of this sensor, >= 0.
    poisson_threshold : float        Mean charge from which shot noise is drawn as N(μ, μ) rounded to whole
                                     electrons instead of Poisson(μ) [e⁻], >= 100; default ∞ (exact Poisson
                                     everywhere).  Mean and variance stay exact; the neglected skewness is
                                     1/√μ (≤ 3 % of a σ at 1000 e⁻).  Three times faster on large frames.
    temporal_noise : bool            False: no shot and no read noise — each pixel reads its mean charge,
                                     rounded by the ADC (noise-free references, ablations). Default true.
    source : str                     Where the numbers come from.
    """

    name: str = "custom"
    pixel_pitch: float
    integration_time: float
    f_number: float
    optics_transmittance: float = 0.9
    full_well: float
    read_noise: float
    dark_current: float = 0.0
    dark_current_nonuniformity: float = 0.0
    prnu: float = 0.0
    gain: float
    bit_depth: int
    offset: float = 0.0
    dead_pixel_fraction: float = 0.0
    stuck_pixel_fraction: float = 0.0
    striping_offset: float = 0.0
    striping_rate: float = 0.0
    bayer: str = "none"
    response: str = "linear"
    gamma: float = 1.0
    knee_dn: float = 1.0
    knee_slope: float = 1.0
    clip_knee: float = 1.0
    response_table: tuple[tuple[float, float], ...] = ()
    channel_gains: tuple[float, ...] = ()
    output_bit_depth: int = 0
    fixed_pattern_seed: int = 0
    poisson_threshold: float = math.inf
    temporal_noise: bool = True
    source: str = ""

    def __post_init__(self) -> None:
        w = f"sensor {self.name!r}:"

        def check(key: str, unit: str, **limits: Any) -> None:
            object.__setattr__(self, key, number(getattr(self, key), f"{w} {key}", unit, **limits))

        check("pixel_pitch", "m", low=1e-7, high=1e-3, hint="micrometres passed where metres are expected?")
        check(
            "integration_time",
            "s",
            low=0.0,
            high=10.0,
            low_open=True,
            hint="milliseconds passed where seconds are expected?",
        )
        check("f_number", "-", low=0.5)
        check("optics_transmittance", "-", low=0.0, high=1.0, low_open=True)
        check("full_well", "e-", low=0.0, low_open=True)
        check("read_noise", "e- rms", low=0.0)
        check("dark_current", "e-/s", low=0.0)
        check("dark_current_nonuniformity", "e-/s rms", low=0.0)
        check("prnu", "-", low=0.0, high=0.5)
        check("gain", "DN/e-", low=0.0, low_open=True)
        check("bit_depth", "bit", integer=True, low=1, high=24)
        check("offset", "DN", low=0.0, high=self.adc_max)
        check("dead_pixel_fraction", "-", low=0.0, high=1.0)
        check("stuck_pixel_fraction", "-", low=0.0, high=1.0)
        if self.dead_pixel_fraction + self.stuck_pixel_fraction > 1:
            raise ValueError(
                f"sensor {self.name!r}: dead_pixel_fraction + stuck_pixel_fraction must be <= 1; got "
                f"{self.dead_pixel_fraction!r} + {self.stuck_pixel_fraction!r}"
            )
        check("striping_offset", "e- rms", low=0.0)
        check("striping_rate", "e-/s rms", low=0.0)
        choice(self.bayer, f"{w} bayer", _BAYER)
        choice(self.response, f"{w} response", _RESPONSES)
        check("gamma", "-", low=0.0, low_open=True)
        check("knee_dn", "DN", low=0.0, low_open=True)
        check("knee_slope", "-", low=0.0, high=1.0, low_open=True)
        check("clip_knee", "-", low=0.0, high=1.0, low_open=True)
        self._check_response_table(w)
        if isinstance(self.channel_gains, (str, bytes)) or not hasattr(self.channel_gains, "__iter__"):
            raise InputTypeError(
                f"{w} channel_gains must be a list of numbers [-], one per band; got {self.channel_gains!r}"
            )
        object.__setattr__(
            self,
            "channel_gains",
            tuple(
                number(g, f"{w} channel_gains[{i}]", "-", low=0.0, low_open=True)
                for i, g in enumerate(self.channel_gains)
            ),
        )
        check("output_bit_depth", "bit", integer=True, low=0, high=24)
        check("poisson_threshold", "e-", low=100.0, infinite=True)  # inf: exact Poisson everywhere
        object.__setattr__(self, "temporal_noise", boolean(self.temporal_noise, f"{w} temporal_noise"))
        check("fixed_pattern_seed", "-", integer=True, low=0)

    def _check_response_table(self, w: str) -> None:
        t = self.response_table
        if isinstance(t, (str, bytes)) or not hasattr(t, "__iter__"):
            raise InputTypeError(f"{w} response_table must be a list of [DN in, DN out] pairs [DN]; got {t!r}")
        pairs = []
        for i, row in enumerate(t):
            if isinstance(row, (str, bytes)) or not hasattr(row, "__len__") or len(row) != 2:
                raise InputTypeError(f"{w} response_table[{i}] must be a [DN in, DN out] pair [DN]; got {row!r}")
            pairs.append(
                (
                    number(row[0], f"{w} response_table[{i}][0]", "DN"),
                    number(row[1], f"{w} response_table[{i}][1]", "DN"),
                )
            )
        object.__setattr__(self, "response_table", tuple(pairs))
        if self.response == "table" and len(pairs) < 2:
            raise ValueError(
                f"{w} response 'table' needs response_table with >= 2 [DN in, DN out] pairs [DN]; got {len(pairs)}"
            )
        if pairs:
            x, y = np.array(pairs).T
            if not np.all(np.diff(x) > 0):
                raise ValueError(f"{w} response_table DN in must be strictly increasing [DN]; got {x.tolist()}")
            if not np.all(np.diff(y) >= 0):
                raise ValueError(f"{w} response_table DN out must be non-decreasing [DN]; got {y.tolist()}")

    # ------------------------------------------------------------------ derived values
    @property
    def adc_max(self) -> int:
        """Largest digital number 2^bits − 1 [DN]."""
        return (1 << int(self.bit_depth)) - 1

    @property
    def output_max(self) -> int:
        """Largest digital number of the delivered frame [DN]: 2^output_bit_depth − 1, else :attr:`adc_max`."""
        return (1 << int(self.output_bit_depth)) - 1 if self.output_bit_depth else self.adc_max

    @property
    def pixel_area(self) -> float:
        """A = pixel_pitch² [m²]."""
        return self.pixel_pitch**2

    def striping_amplitude(self, integration_time: float | None = None) -> float:
        """Column-striping rms striping_offset + striping_rate·t [e⁻] at ``integration_time`` [s] (default own t)."""
        t = self.integration_time if integration_time is None else integration_time
        return self.striping_offset + self.striping_rate * t

    def electrons_per_band_radiance(self, bands: BandSet) -> NDArray[np.float64]:
        """Mean photo-electrons per unit band radiance, per band [e⁻ per W m⁻² sr⁻¹], shape (n_bands,)."""
        return np.array(
            [
                electrons_per_band_radiance(
                    ch,
                    pixel_area=self.pixel_area,
                    integration_time=self.integration_time,
                    f_number=self.f_number,
                    optics_transmittance=self.optics_transmittance,
                )
                for ch in bands.channels
            ]
        )

    def with_overrides(self, **changes: Any) -> SensorModel:
        """A copy with some parameters changed (validated again)."""
        d = self.parameters()
        unknown = sorted(set(changes) - set(d))
        if unknown:
            raise ValueError(f"sensor {self.name!r}: unknown parameter(s) {unknown}; allowed: {sorted(d)}")
        d.update(changes)
        return SensorModel(**d)

    def parameters(self) -> dict[str, Any]:
        """Constructor parameters by name."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.init}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description with units (for ``camera.json`` and EXR headers)."""
        d = self.parameters()
        if d["poisson_threshold"] == math.inf:
            d["poisson_threshold"] = None  # JSON has no infinity: None = exact Poisson everywhere
        d["units"] = {
            "pixel_pitch": "m",
            "integration_time": "s",
            "full_well": "e-",
            "read_noise": "e- rms",
            "dark_current": "e-/s",
            "dark_current_nonuniformity": "e-/s rms",
            "prnu": "-",
            "gain": "DN/e-",
            "bit_depth": "bit",
            "offset": "DN",
            "striping_offset": "e- rms",
            "striping_rate": "e-/s rms",
            "knee_dn": "DN",
            "poisson_threshold": "e-",
            "clip_knee": "-",
            "response_table": "DN",
            "channel_gains": "-",
            "output_bit_depth": "bit",
        }
        d["response_table"] = [list(p) for p in self.response_table]
        d["channel_gains"] = list(self.channel_gains)
        d["adc_max_dn"] = self.adc_max
        d["camera_equation"] = "mu_e = A t pi tau q L_b / (4 N^2 m h c), m = max(S/lambda)"
        return d

    # ------------------------------------------------------------------ fixed pattern
    def fixed_pattern(self, shape: tuple[int, int]) -> FixedPattern:
        """The fixed-pattern maps for an image of ``shape`` = (rows, cols) [px].

        They depend on the seed, the shape, and the DSNU, PRNU, defect and bit-depth parameters
        only (not on the integration time), and are cached on that key, so a series of shots
        with changing integration times reuses them.
        """
        rows, cols = (int(v) for v in shape)
        return _fixed_pattern(
            self.fixed_pattern_seed,
            rows,
            cols,
            self.dark_current,
            self.dark_current_nonuniformity,
            self.prnu,
            self.dead_pixel_fraction,
            self.stuck_pixel_fraction,
            self.adc_max,
        )

    # ------------------------------------------------------------------ the chain
    def mean_electrons(self, radiance: ArrayLike, bands: BandSet) -> NDArray[np.float64]:
        """Noise-free photo-electrons μ_e before PRNU [e⁻], same shape as ``radiance`` (…, n_bands)."""
        L = np.asarray(radiance, dtype=float)
        return L * self.electrons_per_band_radiance(bands)

    def expose(
        self, radiance: ArrayLike, bands: BandSet, *, rng: np.random.Generator | int | None = None
    ) -> NDArray[np.uint32]:
        """One raw frame from a band-radiance image.

        Parameters
        ----------
        radiance : array_like (rows, cols, n_bands)  Band radiance at the lens [W m⁻² sr⁻¹], >= 0
                                                     (the renderer's ``radiance.exr``).
        bands : BandSet                              The bands of those channels (for QE).
        rng : Generator | int | None                 Temporal-noise randomness; same seed ⇒ same frame.

        Returns
        -------
        ndarray uint32  Digital numbers [DN]: shape (rows, cols) with a Bayer mosaic,
                        else (rows, cols, n_bands).
        """
        L = np.asarray(radiance)
        if L.ndim != 3 or L.shape[2] != len(bands):
            raise ValueError(f"radiance must have shape (rows, cols, {len(bands)}) [W m^-2 sr^-1]; got {L.shape}")
        if L.dtype.kind not in "biuf":
            raise InputTypeError(f"radiance must be a numeric array [W m^-2 sr^-1]; got dtype {L.dtype}")
        # two reductions instead of a frame of booleans: a NaN makes the minimum NaN (not >= 0), inf the maximum inf
        if L.size and not (L.min() >= 0 and L.max() < np.inf):
            raise ValueError("radiance must be finite and >= 0 W m^-2 sr^-1")
        rows, cols, nb = L.shape
        if self.channel_gains and len(self.channel_gains) != nb:
            raise ValueError(
                f"sensor {self.name!r}: channel_gains has {len(self.channel_gains)} value(s), the bands "
                f"{list(bands.names)} need {nb} [-]"
            )
        k = self.electrons_per_band_radiance(bands)
        fp = self.fixed_pattern((rows, cols))
        shot_rng, read_rng = np.random.default_rng(rng).spawn(2)
        if self.bayer == "RGGB":
            if nb != 3:
                raise ValueError(
                    f"sensor {self.name!r}: a Bayer mosaic needs 3 bands (R, G, B); got {list(bands.names)}"
                )
            out = np.empty((rows, cols), np.uint32)

            k32 = k.astype(np.float32)

            def mosaic(sl: slice) -> NDArray[np.float32]:
                mu = np.empty((sl.stop - sl.start, cols), np.float32)
                even = sl.start % 2 == 0
                for dy in (0, 1):
                    r = 0 if (dy == 0) == even else 1  # first row of the chunk with parity dy
                    for dx in (0, 1):
                        b = 2 * dy + dx - (dy == 1)  # R G / G B
                        np.multiply(L[sl][r::2, dx::2, b], k32[b], out=mu[r::2, dx::2])
                return mu

            self._to_dn(mosaic, out, fp, shot_rng, read_rng)
            return out
        out = np.empty((rows, cols, nb), np.uint32)
        for b in range(nb):
            self._to_dn(
                lambda sl: L[sl, :, b].astype(np.float32) * np.float32(k[b]),
                out[..., b],
                fp,
                shot_rng,
                read_rng,
                band=b,
            )
        return out

    def _white_balance(self, v: NDArray[np.float32], row0: int, band: int | None) -> None:
        """Multiply ``v`` (rows from ``row0``) in place by the bands' ``channel_gains`` (the RGGB mosaic's
        band at each pixel when ``band`` is None)."""
        g = np.asarray(self.channel_gains, np.float32)
        if band is not None:
            v *= g[band]
            return
        even = row0 % 2 == 0
        for dy in (0, 1):
            r = 0 if (dy == 0) == even else 1
            for dx in (0, 1):
                v[r::2, dx::2] *= g[2 * dy + dx - (dy == 1)]  # R G / G B

    def _to_dn(
        self,
        mu_of_rows: Any,
        out: NDArray[np.uint32],
        fp: FixedPattern,
        shot_rng: np.random.Generator,
        read_rng: np.random.Generator,
        band: int | None = None,
    ) -> None:
        """Fill ``out`` (rows, cols) with DN from the mean photo-electrons ``mu_of_rows(row slice)`` [e⁻]
        (a fresh float32 array this method may overwrite); ``band`` is the band index, None for the RGGB mosaic."""
        rows, cols = out.shape
        stripes = fp.column * np.float32(self.striping_amplitude())
        fw, gain, off, top = np.float32(self.full_well), np.float32(self.gain), np.float32(self.offset), self.output_max
        rescale = np.float32(self.output_max / self.adc_max) if self.output_bit_depth else None
        cap = self.full_well + 50.0 * math.sqrt(self.full_well) + 100.0  # P(Poisson(cap) <= full_well) < 1e-300
        t = np.float32(self.integration_time)
        step = max(1, _CHUNK_PIXELS // cols)
        scratch = np.empty((min(step, rows), cols), np.float32)
        noise = np.empty((min(step, rows), cols), np.float32)  # normal draws land here (no allocation per chunk)
        for r0 in range(0, rows, step):
            sl = slice(r0, min(rows, r0 + step))
            mu = mu_of_rows(sl)
            mu *= fp.prnu[sl]
            dark = np.multiply(fp.dark_current[sl], t, out=scratch[: mu.shape[0]])
            mu += dark
            np.minimum(mu, np.float32(cap), out=mu)
            z = noise[: mu.shape[0]]
            v = self._shot(mu, shot_rng, z) if self.temporal_noise else mu.astype(np.float32)
            np.minimum(v, fw, out=v)
            v += stripes
            if self.read_noise > 0 and self.temporal_noise:
                read_rng.standard_normal(dtype=np.float32, out=z)
                z *= np.float32(self.read_noise)
                v += z
            v *= gain
            if self.channel_gains:
                self._white_balance(v, sl.start, band)
            v = self._response(v)
            v += off
            if rescale is not None:
                v *= rescale
            np.rint(v, out=v)
            np.clip(v, 0.0, float(top), out=v)
            out[sl] = v
        if rescale is None:
            out[fp.dead_px] = np.uint32(round(self.offset))
            out[fp.stuck_px] = fp.stuck_level[fp.stuck_px]
        else:
            out[fp.dead_px] = np.uint32(round(self.offset * float(rescale)))
            out[fp.stuck_px] = np.rint(fp.stuck_level[fp.stuck_px] * float(rescale)).astype(np.uint32)

    def _shot(self, mu: NDArray[np.float32], rng: np.random.Generator, z: NDArray[np.float32]) -> NDArray[np.float32]:
        """Charge [e⁻] with shot noise: Poisson(μ), or N(μ, μ) rounded where μ >= poisson_threshold
        (``mu`` float32, overwritten; ``z`` a C-contiguous float32 scratch array of its shape)."""
        if self.poisson_threshold == math.inf:
            return rng.poisson(mu).astype(np.float32)
        high = mu >= self.poisson_threshold
        n_high = int(np.count_nonzero(high))
        if n_high == mu.size:  # the common case on bright frames: no masking
            rng.standard_normal(dtype=np.float32, out=z)
        else:  # the same draws, in the same order, as N(0, 1) at the high pixels only; 0 elsewhere
            z.fill(0.0)
            if n_high:
                z[high] = rng.standard_normal(n_high, dtype=np.float32)
        v = np.sqrt(mu)
        v *= z
        v += mu  # μ + √μ z, rounded to whole electrons
        np.rint(v, out=v)
        if n_high < mu.size:
            low = np.logical_not(high, out=high)
            v[low] = rng.poisson(mu[low])
        return v

    def _response(self, x: NDArray[np.float32]) -> NDArray[np.float32]:
        """Non-linear response on the signal above offset [DN] → [DN]."""
        if self.response == "linear":
            return x
        if self.response == "gamma":
            return power_law(x, self.adc_max - self.offset, self.gamma)
        if self.response == "power_clip":
            return power_soft_clip(x, self.adc_max - self.offset, self.gamma, self.clip_knee)
        if self.response == "table":
            x_in, y_out = np.array(self.response_table, np.float64).T
            return table_response(x, x_in, y_out)
        kn = np.float32(self.knee_dn)
        return np.where(x > kn, kn + np.float32(self.knee_slope) * (x - kn), x).astype(np.float32)

    def response_curve(self, signal_dn: ArrayLike) -> NDArray[np.float64]:
        """The noise-free response y(x) [DN above offset] of a linear signal x [DN above offset]."""
        return self._response(np.asarray(signal_dn, np.float32)).astype(np.float64)
