"""Procedural flames: semi-empirical axisymmetric laminar diffusion flames (not CFD).

The fields are built from documented analytic profiles, not by solving the reacting
Navier–Stokes equations; they give flames of the right size, structure and
temperature/soot range for testing reconstructions, not a prediction for a burner.

Laminar flame (:class:`LaminarFlameModel`)
------------------------------------------
* **Mixture fraction.**  A round fuel jet diffusing into air with a uniform axial velocity u
  and diffusivity D is, far enough from the port, a point-source plume (the Burke–Schumann /
  Roper picture; S. P. Burke & T. E. W. Schumann, Ind. Eng. Chem. 20, 998 (1928);
  F. G. Roper, Combust. Flame 29, 219 (1977)):
  Z(r, z) = Z_st (L'/z') exp(−(r²/w²)(L'/z')), z' = z + z₀, w² = 4 D L'/u.
  Its stoichiometric contour (the flame sheet) is r_f² = w² (z'/L') ln(L'/z'), closing on the
  axis at the flame height L_f = L' − z₀.  The virtual origin z₀ and w are fixed by the flame
  sheet's radius at the port (``base_radius``) and its largest radius (``max_radius``,
  reached at z' = L'/e) — a fitted shape standing in for the buoyant necking that a
  uniform-velocity solution misses.  Near the port the plume is blended with a fuel core,
  Z ← Z + (1 − Z) c, c = exp(−z/ℓ_c)(1 − r²/r_f²)₊ (ℓ_c = ``core_length``·L_f), so that the fuel
  leaves the port at Z = 1 (cold) as it does in a real burner; c vanishes outside the sheet,
  which the blend therefore leaves in place.
* **Flame height** of a circular-port burner, when not given: Roper's correlation
  L_f = 1330 s m⁻² · Q_F (T∞/T_F) / ln(1 + 1/S), Q_F the fuel volume flow [m³ s⁻¹], S the molar
  stoichiometric air/fuel ratio (F. G. Roper, C. Smith & A. C. Cunningham, Combust. Flame 29,
  227 (1977); S. R. Turns, *An Introduction to Combustion*, ch. 9).  For the Santoro flame
  (3.85 cm³ s⁻¹ ethylene, S = 14.28) it gives 76 mm; Santoro et al. report ≈ 88 mm visible.
* **Temperature** from the Burke–Schumann state relation with a finite envelope: on the lean
  side T rises linearly in Z from T∞ at Z_e = ``envelope_fraction``·Z_st to the sheet
  temperature T_f at Z_st (T_f below the adiabatic value to account for radiative loss); on
  the rich side T = T_F + (T_f − T_F)((1 − Z)/(1 − Z_st))^n, n = ``rich_exponent`` (1 is
  Burke–Schumann; n > 1 is an empirical cooling of the pyrolysing core, used for the candle's
  dark zone).  Outside the envelope (Z < Z_e) T = T∞ exactly.
* **Soot** lives on the rich side of the sheet in a mixture-fraction window
  Z_st < Z < b Z_st (f ∝ sin²(π ln(Z/Z_st)/ln b), peak at √b Z_st), in the spirit of the
  observation that soot in laminar diffusion flames forms in a narrow band on the fuel side
  of the reaction zone (J. H. Kent & H. Gg. Wagner, Combust. Sci. Technol. 41, 245 (1984);
  R. J. Santoro, H. G. Semerjian & R. A. Dobbins, Combust. Flame 51, 203 (1983)); times a
  height factor rising (smoothstep) from the inception height to the growth height and easing
  to ``soot_tip_fraction`` at the tip, so that the axis soot of the upper flame stays below
  the annulus peak, as Santoro et al. measured.  Low in
  the flame the window is an annulus just inside the sheet; higher up it reaches the axis,
  and it closes at the flame tip, so the luminous height is L_f.  f_v is scaled so that its
  maximum is ``peak_soot_volume_fraction``, and it is exactly zero outside the window.

Flicker: :mod:`pyrosynth.scenes.flicker` (a seeded perturbation of these flames).

Sampling
--------
Fields are evaluated on a grid ``oversample`` times finer per axis and box-averaged onto the
voxels (sorted sums, so mirror- and 90°-rotated voxels get bit-identical values: axisymmetric
flames are exactly symmetric on the grid).  The box covers the luminous flame and its hot
envelope up to ``top_fraction``·L_f; the hot plume above it (soot-free, so not emitting
under the soot absorption model) is cut at the box top.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pyrosynth.scenes.checks import number, positive, vector
from pyrosynth.scenes.fields import GridField, SootOptics

__all__ = [
    "LaminarFlameModel",
    "roper_flame_height",
    "candle_flame_model",
    "ethylene_flame_model",
    "sample_flame",
    "sample_on_grid",
    "check_grid",
    "candle_flame",
    "ethylene_coflow_flame",
    "FLAME_TYPES",
]

#: Flame types a scene file's ``[[flame]]`` table accepts.
FLAME_TYPES = ("candle", "ethylene_coflow", "flickering")


def roper_flame_height(
    fuel_flow: float,
    stoichiometric_air_fuel_ratio: float,
    *,
    fuel_temperature: float = 300.0,
    ambient_temperature: float = 300.0,
) -> float:
    """Visible flame height of a circular-port laminar jet flame (Roper et al. 1977 correlation).

    L_f = 1330 s m⁻² · Q_F (T∞/T_F) / ln(1 + 1/S).

    Parameters
    ----------
    fuel_flow : float                     Fuel volume flow Q_F [m³ s⁻¹], > 0 (3.85 cm³/s = 3.85e-6).
    stoichiometric_air_fuel_ratio : float Molar stoichiometric air/fuel ratio S [-] (ethylene 14.28).
    fuel_temperature, ambient_temperature : float   T_F and T∞ [K].

    Returns
    -------
    float  L_f [m].
    """
    fuel_flow = positive(
        fuel_flow, "fuel_flow", "m^3/s", high=1e-2, high_open=True, hint="cm³/s passed where m³/s are expected?"
    )
    positive(stoichiometric_air_fuel_ratio, "stoichiometric_air_fuel_ratio", "-")
    return (
        1330.0
        * fuel_flow
        * (ambient_temperature / fuel_temperature)
        / math.log(1.0 + 1.0 / stoichiometric_air_fuel_ratio)
    )


def _smoothstep(x: NDArray) -> NDArray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


@dataclass(frozen=True, slots=True, kw_only=True)
class LaminarFlameModel:
    """An axisymmetric laminar diffusion flame on a round port (semi-empirical; see the module doc).

    Lengths are measured from the port exit (z = 0) and the flame axis (r = 0).

    Parameters
    ----------
    flame_height : float        L_f, flame-sheet (and luminous) height [m], in (0, 2).
    base_radius : float         Flame-sheet radius at the port exit [m], > 0.
    max_radius : float          Largest flame-sheet radius [m], > ``base_radius``.
    stoichiometric_mixture_fraction : float   Z_st [-], in (0, 1).  Ethylene–air 0.0637.
    sheet_temperature : float   T_f on the flame sheet [K].
    fuel_temperature : float    T_F of the fuel at Z = 1 [K].
    ambient_temperature : float T∞ [K].
    envelope_fraction : float   Z_e / Z_st, edge of the hot envelope [-], in (0, 1).
    rich_exponent : float       n of the rich-side state relation [-], in [1, 5].
    peak_soot_volume_fraction : float   Maximum f_v [-] (1 ppm = 1e-6), in [0, 1e-4].
    soot_window : float         b, soot between Z_st and b·Z_st [-], > 1.
    soot_inception_height, soot_growth_height : float
                                Fractions of L_f where soot starts and where its height factor reaches 1 [-].
    soot_tip_fraction : float   Height factor at the tip [-], in (0, 1]: < 1 lets soot on the axis
                                (upper flame) stay below the annulus peak, as measured by Santoro et al.
    core_length : float         ℓ_c / L_f, decay length of the fuel core above the port [-], in [0, 1].
    label : str                 What this represents (records).
    """

    flame_height: float
    base_radius: float
    max_radius: float
    stoichiometric_mixture_fraction: float = 0.0637
    sheet_temperature: float = 1950.0
    fuel_temperature: float = 300.0
    ambient_temperature: float = 295.0
    envelope_fraction: float = 0.25
    rich_exponent: float = 1.0
    peak_soot_volume_fraction: float = 8e-6
    soot_window: float = 4.0
    soot_inception_height: float = 0.05
    soot_growth_height: float = 0.35
    soot_tip_fraction: float = 0.6
    core_length: float = 0.15
    label: str = "laminar diffusion flame"
    _plume: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        def check(name: str, lo: float, hi: float, unit: str, lo_open: bool = True) -> None:
            object.__setattr__(
                self, name, number(getattr(self, name), f"flame {name}", unit, low=lo, high=hi, low_open=lo_open)
            )

        check("flame_height", 0.0, 2.0, "m")
        check("base_radius", 0.0, 0.5, "m")
        check("max_radius", 0.0, 0.5, "m")
        if self.max_radius <= self.base_radius:
            raise ValueError(f"flame max_radius {self.max_radius!r} m must exceed base_radius {self.base_radius!r} m")
        check("stoichiometric_mixture_fraction", 0.0, 0.999, "-")
        for key in ("sheet_temperature", "fuel_temperature", "ambient_temperature"):
            check(key, 0.0, 5000.0, "K")
        if self.sheet_temperature <= max(self.fuel_temperature, self.ambient_temperature):
            raise ValueError("flame sheet_temperature must exceed fuel_temperature and ambient_temperature")
        check("envelope_fraction", 0.0, 0.999, "-")
        check("rich_exponent", 1.0, 5.0, "-", lo_open=False)
        check("peak_soot_volume_fraction", 0.0, 1e-4, "-", lo_open=False)
        check("soot_window", 1.0, 100.0, "-")
        check("soot_inception_height", 0.0, 1.0, "-", lo_open=False)
        check("soot_growth_height", 0.0, 1.0, "-")
        if self.soot_growth_height <= self.soot_inception_height:
            raise ValueError(
                "flame soot_growth_height must exceed soot_inception_height (fractions of the flame height)"
            )
        check("soot_tip_fraction", 0.0, 1.0, "-")
        check("core_length", 0.0, 1.0, "-", lo_open=False)
        object.__setattr__(self, "_plume", self._solve_plume())
        object.__setattr__(self, "_plume", (*self._plume, self._soot_norm()))

    # -- geometry of the plume --------------------------------------------------------
    def _geometry(self) -> tuple[float, float, float]:
        """(L' [m], z₀ [m], w² [m²]) of the point-source plume."""
        return self._plume[:3]

    def _solve_plume(self) -> tuple[float, float, float]:
        from scipy.optimize import brentq

        target = (self.base_radius / self.max_radius) ** 2 / math.e  # s ln(1/s) at the port, s = z₀/L' < 1/e
        s0 = brentq(lambda s: s * math.log(1.0 / s) - target, 1e-12, 1.0 / math.e, xtol=1e-15, rtol=1e-14)
        L = self.flame_height / (1.0 - s0)
        return L, s0 * L, math.e * self.max_radius**2

    def mixture_fraction(self, r: Any, z: Any) -> NDArray[np.float64]:
        """Mixture fraction Z [-] at radius r [m] and height z above the port [m] (0 below the port)."""
        L, z0, w2 = self._geometry()
        r = np.asarray(r, float)
        z = np.asarray(z, float)
        zp = np.maximum(z + z0, 1e-12 * L)
        ratio = L / zp
        Z = np.minimum(self.stoichiometric_mixture_fraction * ratio * np.exp(-(r * r / w2) * ratio), 1.0)
        if self.core_length > 0:
            rf2 = np.clip(w2 * (zp / L) * np.log(ratio), 0.0, None)
            inside = np.clip(1.0 - r * r / np.where(rf2 > 0, rf2, 1.0), 0.0, 1.0) * (rf2 > 0)
            c = np.exp(-np.clip(z, 0.0, None) / (self.core_length * self.flame_height)) * inside
            Z = Z + (1.0 - Z) * c
        return np.where(z >= 0, Z, 0.0)

    def temperature_of_mixture_fraction(self, Z: Any) -> NDArray[np.float64]:
        """State relation T(Z) [K] (see the module doc)."""
        Z = np.asarray(Z, float)
        zst, ze = self.stoichiometric_mixture_fraction, self.envelope_fraction * self.stoichiometric_mixture_fraction
        Tf, TF, Ta = self.sheet_temperature, self.fuel_temperature, self.ambient_temperature
        lean = Ta + (Tf - Ta) * np.clip((Z - ze) / (zst - ze), 0.0, 1.0)
        rich = TF + (Tf - TF) * np.clip((1.0 - Z) / (1.0 - zst), 0.0, 1.0) ** self.rich_exponent
        return np.where(Z < zst, lean, rich)

    def flame_sheet_radius(self, z: Any) -> NDArray[np.float64]:
        """Radius of the stoichiometric contour r_f(z) [m] (0 above the tip)."""
        L, z0, w2 = self._geometry()
        s = (np.asarray(z, float) + z0) / L
        return np.sqrt(np.clip(w2 * s * np.log(1.0 / np.clip(s, 1e-300, None)), 0.0, None)) * (s < 1)

    def envelope_radius(self, z: Any) -> NDArray[np.float64]:
        """Radius of the hot envelope Z = Z_e at height z [m]; T = T∞ beyond it."""
        L, z0, w2 = self._geometry()
        s = (np.asarray(z, float) + z0) / L
        arg = np.log(1.0 / (self.envelope_fraction * np.clip(s, 1e-300, None)))
        return np.sqrt(np.clip(w2 * s * arg, 0.0, None))

    def _soot_shape(self, Z: NDArray, z: NDArray) -> NDArray:
        zst, b = self.stoichiometric_mixture_fraction, self.soot_window
        x = np.log(np.clip(Z, 1e-300, None) / zst) / math.log(b)
        window = np.where((x > 0) & (x < 1), np.sin(np.pi * np.clip(x, 0.0, 1.0)) ** 2, 0.0)
        zeta = np.asarray(z, float) / self.flame_height
        zi, zg = self.soot_inception_height, self.soot_growth_height
        h = _smoothstep((zeta - zi) / (zg - zi)) * (
            1.0 - (1.0 - self.soot_tip_fraction) * _smoothstep((zeta - zg) / (1.0 - zg))
        )
        return window * h

    def _soot_norm(self) -> float:
        """max over the flame of the unscaled soot shape (1-D scan along z: the window's max over r is
        1 where the axis value reaches √b Z_st, else the axis value's window) [-]."""
        z = np.linspace(0.0, self.flame_height, 20001)
        Zax = self.mixture_fraction(0.0, z)
        zc = math.sqrt(self.soot_window) * self.stoichiometric_mixture_fraction
        best = self._soot_shape(np.where(Zax >= zc, zc, Zax), z)
        return float(best.max())

    def temperature(self, r: Any, z: Any) -> NDArray[np.float64]:
        """T [K] at radius r [m] and height z [m]."""
        return self.temperature_of_mixture_fraction(self.mixture_fraction(r, z))

    def soot_volume_fraction(self, r: Any, z: Any) -> NDArray[np.float64]:
        """f_v [-] at radius r [m] and height z [m]; exactly 0 outside the soot window."""
        return self.fields(r, z)[1]

    def fields(self, r: Any, z: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(T [K], f_v [-]) at radius r [m] and height z [m]."""
        Z = self.mixture_fraction(r, z)
        T = self.temperature_of_mixture_fraction(Z)
        if self.peak_soot_volume_fraction == 0:
            return T, np.zeros(T.shape)
        return T, self.peak_soot_volume_fraction * self._soot_shape(Z, z) / self._plume[3]

    def box_half_width(self, top: float) -> float:
        """Largest hot-envelope radius between the port and height ``top`` [m]."""
        z = np.linspace(0.0, top, 4001)
        return float(self.envelope_radius(z).max())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters (SI: m, K)."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if not f.name.startswith("_")}
        d["units"] = "lengths m, temperatures K, soot volume fraction -, soot_window and heights as fractions"
        return d


def candle_flame_model(**overrides: Any) -> LaminarFlameModel:
    """A paraffin candle: L_f = 45 mm, ≈ 10 mm wide, sheet at 1670 K, cooler core from 800 K.

    Defaults and their reasons: height and width from the issue (40–50 mm tall, ~10 mm wide);
    T_f = 1670 K (≈ 1400 °C, the commonly quoted maximum of a candle flame); wax vapour leaves
    the wick at T_F = 800 K; ``rich_exponent`` 2 keeps the pyrolysis core dark and cool
    (800–1300 K over its lower part; the light-field paper's thermocouples read 789–1098 K in
    the flame, used only as a plausibility check); Z_st = 0.063 (paraffin C₂₅H₅₂–air); peak
    f_v = 3 ppm (order of magnitude for a candle, not a measurement); ambient 295.65 K
    (the paper's 22.5 °C room).
    """
    params: dict[str, Any] = dict(
        flame_height=0.045,
        base_radius=0.003,
        max_radius=0.005,
        stoichiometric_mixture_fraction=0.063,
        sheet_temperature=1670.0,
        fuel_temperature=800.0,
        ambient_temperature=295.65,
        rich_exponent=2.0,
        peak_soot_volume_fraction=3e-6,
        soot_window=3.0,
        soot_inception_height=0.15,
        soot_growth_height=0.4,
        soot_tip_fraction=0.7,
        core_length=0.2,
        label="candle (paraffin) flame, semi-empirical",
    )
    params.update(overrides)
    return LaminarFlameModel(**params)


def ethylene_flame_model(*, fuel_flow_cm3_s: float = 3.85, **overrides: Any) -> LaminarFlameModel:
    """A Santoro-like laminar ethylene co-flow flame (11.1 mm fuel tube).

    Defaults: L_f from :func:`roper_flame_height` for ``fuel_flow_cm3_s`` (3.85 cm³/s, Santoro's
    non-smoking flame: 76 mm), unless ``flame_height`` is given; base radius 5.55 mm (the tube),
    max radius 6.5 mm; T_f = 1950 K (peak temperatures of 1900–2000 K reported for this flame);
    peak f_v = 8 ppm in the annulus (Santoro et al. 1983 measured of order 10 ppm);
    Z_st = 0.0637; fuel and air at room temperature.
    """
    positive(fuel_flow_cm3_s, "fuel_flow_cm3_s", "cm^3/s", high=1e4, high_open=True)
    params: dict[str, Any] = dict(
        flame_height=roper_flame_height(fuel_flow_cm3_s * 1e-6, 14.28),
        base_radius=0.00555,
        max_radius=0.0065,
        stoichiometric_mixture_fraction=0.0637,
        sheet_temperature=1950.0,
        fuel_temperature=295.0,
        ambient_temperature=295.0,
        rich_exponent=1.0,
        peak_soot_volume_fraction=8e-6,
        soot_window=2.5,
        soot_inception_height=0.05,
        soot_growth_height=0.4,
        soot_tip_fraction=0.6,
        core_length=0.15,
        label=f"Santoro-like laminar ethylene co-flow flame, {fuel_flow_cm3_s:g} cm^3/s, semi-empirical",
    )
    params.update(overrides)
    return LaminarFlameModel(**params)


def check_grid(shape: Any, oversample: Any) -> tuple[tuple[int, int, int], int]:
    """Validated grid ``(nz, ny, nx)`` [voxels] and oversampling factor [-]."""
    shp = vector(shape, "flame shape", "voxels", integer=True, low=2, high=1024)
    m = number(oversample, "flame oversample (evaluations per voxel edge)", "-", integer=True, low=1, high=4)
    return shp, m  # type: ignore[return-value]


def _block_mean(a: NDArray, m: int) -> NDArray:
    """Mean over m×m×m blocks with a permutation-invariant (sorted) sum."""
    if m == 1:
        return a
    nz, ny, nx = (s // m for s in a.shape)
    b = a.reshape(nz, m, ny, m, nx, m).transpose(0, 2, 4, 1, 3, 5).reshape(nz, ny, nx, m**3)
    return np.sort(b, axis=-1).sum(axis=-1) / m**3


Evaluator = Callable[[NDArray, NDArray, NDArray], tuple[NDArray, NDArray]]


def sample_on_grid(
    evaluate: Evaluator, *, base: tuple, half_width: float, top: float, shape: tuple[int, int, int], oversample: int
) -> tuple[NDArray, NDArray, tuple, tuple]:
    """Evaluate (T, f_v) = evaluate(dx, dy, z) on the oversampled grid and box-average onto voxels."""
    nz, ny, nx = shape
    m = oversample
    hx, hy, hz = 2 * half_width / nx, 2 * half_width / ny, top / nz
    # offsets from the axis as exact half-integers times one spacing: mirrored points are exact negatives
    fx = (np.arange(nx * m) + 0.5 - nx * m / 2) * (hx / m)
    fy = (np.arange(ny * m) + 0.5 - ny * m / 2) * (hy / m)
    fz = (np.arange(nz * m) + 0.5) * (hz / m)
    T = np.empty(shape)
    fv = np.empty(shape)
    chunk = max(1, 2_000_000 // (nx * ny * m**3))  # voxel layers per evaluation batch (bounded memory)
    for k0 in range(0, nz, chunk):
        k1 = min(nz, k0 + chunk)
        Z, Y, X = np.meshgrid(fz[k0 * m : k1 * m], fy, fx, indexing="ij")
        t, f = evaluate(X, Y, Z)
        T[k0:k1] = _block_mean(t, m)
        fv[k0:k1] = _block_mean(f, m)
    lo = (base[0] - nx * hx / 2, base[1] - ny * hy / 2, base[2])
    hi = (base[0] + nx * hx / 2, base[1] + ny * hy / 2, base[2] + top)
    return T, fv, lo, hi


def sample_flame(
    model: LaminarFlameModel,
    *,
    base: tuple[float, float, float] = (0.0, 0.0, 0.0),
    shape: tuple[int, int, int] = (128, 48, 48),
    oversample: int = 2,
    top_fraction: float = 1.2,
    soot: SootOptics = SootOptics(),
    name: str = "flame",
    kind: str = "laminar",
) -> GridField:
    """A laminar flame on a regular grid: T [K] and f_v [-], axis vertical through ``base``.

    Parameters
    ----------
    model : LaminarFlameModel   The flame.
    base : (x, y, z)            Port-exit centre [m].
    shape : (nz, ny, nx)        Voxels [-]; nx = ny keeps the 90° symmetry exact.
    oversample : int            Evaluations per voxel edge (1–4), box-averaged.
    top_fraction : float        Box height in flame heights [-], in [1, 3].
    soot : SootOptics           Soot optics (E(m), α).
    name : str                  Field name.
    kind : str                  Flame type (records).
    """
    shape, m = check_grid(shape, oversample)
    top_fraction = number(top_fraction, "top_fraction", "flame heights", low=1.0, high=3.0)
    b = vector(base, "flame base", "m")
    top = top_fraction * model.flame_height
    half = 1.02 * model.box_half_width(top)

    def evaluate(X: NDArray, Y: NDArray, Z: NDArray) -> tuple[NDArray, NDArray]:
        return model.fields(np.sqrt(X * X + Y * Y), Z)

    T, fv, lo, hi = sample_on_grid(evaluate, base=b, half_width=half, top=top, shape=shape, oversample=m)
    desc = {
        "type": kind,
        "model": model.to_dict(),
        "base_m": list(b),
        "oversample": m,
        "axisymmetric": True,
        "generator": "pyrosynth.scenes.flames.sample_flame",
    }
    return GridField(
        temperature=T,
        absorption=fv,
        bounds_min=lo,
        bounds_max=hi,
        absorption_model="soot",
        soot=soot,
        name=name,
        description=desc,
    )


def candle_flame(
    *,
    base: tuple[float, float, float] = (0.0, 0.0, 0.0),
    shape: tuple[int, int, int] = (128, 48, 48),
    oversample: int = 2,
    soot: SootOptics = SootOptics(),
    name: str = "candle",
    **model: Any,
) -> GridField:
    """The candle of :func:`candle_flame_model` (keyword overrides go to the model) on a grid."""
    return sample_flame(
        candle_flame_model(**model), base=base, shape=shape, oversample=oversample, soot=soot, name=name, kind="candle"
    )


def ethylene_coflow_flame(
    *,
    base: tuple[float, float, float] = (0.0, 0.0, 0.0),
    shape: tuple[int, int, int] = (160, 48, 48),
    oversample: int = 2,
    soot: SootOptics = SootOptics(),
    name: str = "ethylene",
    **model: Any,
) -> GridField:
    """The ethylene flame of :func:`ethylene_flame_model` (keyword overrides go to the model) on a grid."""
    return sample_flame(
        ethylene_flame_model(**model),
        base=base,
        shape=shape,
        oversample=oversample,
        soot=soot,
        name=name,
        kind="ethylene_coflow",
    )
