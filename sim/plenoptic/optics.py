"""The focused plenoptic camera's optics: parameters (the papers' names, SI), presets, validation.

The model (Sun et al. 2016, "Geometric calibration of focused light field camera",
Fig. 1, eqs. 17, 21–22; the light-field colorimetric-thermometry paper, Fig. 1,
eqs. 1–8) is a thin main lens, a thin-lens microlens array (MLA) and a sensor, all
parallel and centred on one optical axis:

==============  ============================================================  ======
name            meaning                                                       unit
==============  ============================================================  ======
``f_main``      focal length of the main lens                                 m
``D``           main-lens aperture diameter (circumscribed circle of a        m
                polygonal stop); default: matched to the MLA, D = L·d/l_m
``L``           distance main lens – MLA (calibration paper's L)               m
``l_m``         distance MLA – sensor (calibration paper's l_m, the light-     m
                field paper's L_4)
``p``           microlens pitch (centre-to-centre distance)                   m
``d``           microlens aperture diameter, ≤ p (default p)                  m
``f_MLA``       microlens focal length(s): 1 value, or 3 for three lens types  m
``S_v``         distance MLA – virtual image plane, signed: > 0 when the main  m
                lens images in front of the MLA (Keplerian), < 0 when behind
                it, on the sensor's side (Galilean; Raytrix; the calibration
                paper's −2.575 mm)
``beta_m``      l_m/S_v (calibration paper eq. 16) = 1/β₂ of the light-field    -
                paper (β₂ = L_3/L_4 = S_v/l_m)
==============  ============================================================  ======

Coordinates inside the camera ("camera frame", metres): the main lens is the plane
Z = 0, the scene is at Z > 0 (Mitsuba's sensor frame: +Z looks into the scene), the
MLA is the plane Z = −L, the sensor Z = −(L + l_m).  In-plane axes are the sensor's:
+X along image columns (u), +Y along image rows (v).  Pixel (u, v) in OpenCV's
convention (pixel centres at integers) lies at X = (u − u₀)·pixel_pitch,
Y = (v − v₀)·pixel_pitch, (u₀, v₀) being where the optical axis meets the sensor.  The
raw image shows the scene upright (the sensor is read out the way a camera presents
its inverted image).  In-plane angles (MLA rotation, polygon stop rotation) run from
+X towards +Y.

Microlens lattice: centres M_ij = O + R(θ)(i·a₁ + j·a₂) in the MLA plane, with
a₁ = p(1, 0) and a₂ = p(1/2, √3/2) (hexagonal) or p(0, 1) (rectangular), O the offset,
θ the rotation.  With three types, lens (i, j) has type (i − j) mod 3 (in a hexagonal
lattice no two neighbours share a type).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from pyrosynth.scenes.checks import choice, number, positive, vector
from pyrosynth.sim.cameras.tables import camera_resolution

__all__ = [
    "PlenopticOptics",
    "FNumberMismatchWarning",
    "PRESETS",
    "preset_parameters",
    "PIXEL_VALUE_DEFINITION",
    "F_NUMBER_TOLERANCE",
]

#: Relative difference of the image-side f-numbers L/D and l_m/d above which the camera warns (eq. 17).
F_NUMBER_TOLERANCE = 0.05

#: What a pixel value of this camera means (also written to ``camera.json``).
PIXEL_VALUE_DEFINITION = (
    "irradiance-equivalent band radiance [W m^-2 sr^-1]: the pixel's mean irradiance E divided by "
    "pi*sin^2(theta_m), sin^2(theta_m) = (d/2)^2/((d/2)^2 + l_m^2), i.e. the irradiance that a uniform "
    "Lambertian field of radiance 1 gives on the axis of a fully transmitting microlens of diameter d at "
    "distance l_m. A uniform blackbody of band radiance B filling the field gives tau*B in a pixel on a "
    "microlens axis whose beam passes the main-lens stop, tau*B*F/sin^2(theta_m) elsewhere (F: view factor "
    "of the microlens aperture from the pixel, the cos^4 fall-off), and 0 in the gaps between micro-images"
)


class FNumberMismatchWarning(UserWarning):
    """The image-side f-numbers of the main lens (L/D) and the microlenses (l_m/d) differ by > 5 %."""


_LAYOUTS = ("hexagonal", "rectangular")


def _length(name: str, v: Any, high: float) -> float:
    """A length of the optics [m]: > 0 and <= ``high`` (larger is likely millimetres or micrometres)."""
    return positive(
        v,
        f"plenoptic camera: {name}",
        "m",
        high=high,
        hint="millimetres or micrometres passed where metres are expected?",
    )


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PlenopticOptics:
    """Optics and sensor geometry of a focused plenoptic camera (see the module docstring).

    Parameters
    ----------
    resolution : (cols, rows)          Sensor size [px], each >= 1.
    pixel_pitch : float                Pixel pitch [m] (square pixels).
    f_main : float                     Main-lens focal length [m].
    L : float | None                   Main lens – MLA distance [m].  Give ``L`` or ``focus_distance``.
    focus_distance : float | None      Object distance [m] from the main lens that lens type 0 images sharply
                                       onto the sensor; sets L = b + S_v0 with 1/b = 1/f_main − 1/focus_distance
                                       and 1/S_v0 = 1/f_MLA[0] − 1/l_m (thin-lens eq. 21).
    l_m : float                        MLA – sensor distance [m].
    p : float                          Microlens pitch [m].
    d : float | None                   Microlens aperture diameter [m], (0, p]; default p.
    f_MLA : tuple of 1 or 3 floats     Microlens focal lengths per type [m].
    D : float | None                   Main-lens aperture diameter [m]; default matched, D = L·d/l_m (eq. 17).
    main_aperture_sides : int          0: circular stop; n >= 3: regular n-gon inscribed in the circle of diameter D.
    main_aperture_rotation_deg : float Angle of one polygon vertex from +X towards +Y [deg].
    mla_layout : str                   ``"hexagonal"`` or ``"rectangular"``.
    mla_rotation_deg : float           Rotation θ of the lattice [deg].
    mla_offset : (x, y)                Lattice origin O relative to the optical axis [m].
    principal_point_px : (u0, v0) | None
                                       Where the optical axis meets the sensor [px]; default the centre
                                       ((cols − 1)/2, (rows − 1)/2).
    transmittance : float              Transmittance τ of main lens × microlens [-], (0, 1]. Default 1.
    """

    resolution: tuple[int, int]
    pixel_pitch: float
    f_main: float
    l_m: float
    p: float
    f_MLA: tuple[float, ...]
    L: float | None = None
    focus_distance: float | None = None
    d: float | None = None
    D: float | None = None
    main_aperture_sides: int = 0
    main_aperture_rotation_deg: float = 0.0
    mla_layout: str = "hexagonal"
    mla_rotation_deg: float = 0.0
    mla_offset: tuple[float, float] = (0.0, 0.0)
    principal_point_px: tuple[float, float] | None = None
    transmittance: float = 1.0

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("resolution", camera_resolution(self.resolution, "plenoptic camera:"))
        set_("pixel_pitch", _length("pixel_pitch", self.pixel_pitch, 1e-3))
        set_("f_main", _length("f_main", self.f_main, 10.0))
        set_("l_m", _length("l_m", self.l_m, 0.1))
        set_("p", _length("p (microlens pitch)", self.p, 0.1))
        d = self.p if self.d is None else _length("d (microlens diameter)", self.d, 0.1)
        if d > self.p * (1 + 1e-12):
            raise ValueError(
                f"plenoptic camera: microlens diameter d must be <= pitch p = {self.p!r} m "
                f"(neighbouring lenses would overlap); got {d!r} m"
            )
        set_("d", d)
        width, height = self.sensor_size
        if self.p > min(width, height):
            raise ValueError(
                f"plenoptic camera: microlens pitch p = {self.p!r} m is larger than the sensor "
                f"({width:.4g} m x {height:.4g} m)"
            )
        f_mla = self.f_MLA if isinstance(self.f_MLA, (tuple, list, np.ndarray)) else (self.f_MLA,)
        f_mla = tuple(_length(f"f_MLA[{i}]", f, 0.1) for i, f in enumerate(f_mla))
        if len(f_mla) not in (1, 3):
            raise ValueError(
                f"plenoptic camera: f_MLA must hold 1 or 3 focal lengths [m] (lens types); got {len(f_mla)}"
            )
        set_("f_MLA", f_mla)

        if self.focus_distance is not None:
            a = number(self.focus_distance, "plenoptic camera: focus_distance", "m")
            if a <= 0:
                raise ValueError(
                    f"plenoptic camera: focus_distance must be > 0 m in front of the main lens; got {a!r} m "
                    "(focus behind the lens)"
                )
            if a <= self.f_main:
                raise ValueError(
                    f"plenoptic camera: focus_distance {a!r} m must exceed f_main = {self.f_main!r} m "
                    "(closer objects have no real image: focus behind the lens)"
                )
            if abs(1 / f_mla[0] - 1 / self.l_m) < 1e-9 / self.l_m:
                raise ValueError(
                    "plenoptic camera: f_MLA[0] equals l_m (microlenses focused at infinity, an unfocused "
                    "plenoptic camera): give L instead of focus_distance"
                )
            s_v0 = 1.0 / (1.0 / f_mla[0] - 1.0 / self.l_m)
            b = 1.0 / (1.0 / self.f_main - 1.0 / a)
            L_focus = b + s_v0
            if self.L is not None and not math.isclose(float(self.L), L_focus, rel_tol=1e-9):
                raise ValueError(
                    f"plenoptic camera: give L or focus_distance, not both; L = {self.L!r} m contradicts "
                    f"focus_distance = {a!r} m (which gives L = {L_focus!r} m)"
                )
            if L_focus <= self.l_m:
                raise ValueError(
                    f"plenoptic camera: focus_distance {a!r} m puts the MLA at L = {L_focus!r} m, not "
                    f"beyond l_m = {self.l_m!r} m from the main lens"
                )
            set_("focus_distance", a)
            set_("L", L_focus)
        elif self.L is None:
            raise ValueError("plenoptic camera: give L (main lens – MLA distance [m]) or focus_distance [m]")
        else:
            set_("L", _length("L", self.L, 10.0))
            s_v0 = self.S_v_focus
            b = self.L - s_v0
            if math.isfinite(s_v0) and b > self.f_main:
                set_("focus_distance", 1.0 / (1.0 / self.f_main - 1.0 / b))
        if self.L <= self.l_m:
            raise ValueError(f"plenoptic camera: L = {self.L!r} m must exceed l_m = {self.l_m!r} m")

        D = self.L * self.d / self.l_m if self.D is None else _length("D (main aperture diameter)", self.D, 10.0)
        set_("D", D)
        n = number(
            self.main_aperture_sides,
            "plenoptic camera: main_aperture_sides (0: circle)",
            "-",
            integer=True,
            low=0,
            high=64,
        )
        if n in (1, 2):
            raise ValueError(
                f"plenoptic camera: main_aperture_sides must be 0 (circle) or an integer in [3, 64]; got {n!r}"
            )
        set_("main_aperture_sides", n)
        set_(
            "main_aperture_rotation_deg",
            number(self.main_aperture_rotation_deg, "plenoptic camera: main_aperture_rotation_deg", "deg"),
        )
        choice(self.mla_layout, "plenoptic camera: mla_layout", _LAYOUTS)
        set_("mla_rotation_deg", number(self.mla_rotation_deg, "plenoptic camera: mla_rotation_deg", "deg"))
        set_("mla_offset", vector(self.mla_offset, "plenoptic camera: mla_offset", "m", 2))
        cols, rows = self.resolution
        pp = ((cols - 1) / 2, (rows - 1) / 2) if self.principal_point_px is None else self.principal_point_px
        set_("principal_point_px", vector(pp, "plenoptic camera: principal_point_px", "px", 2))
        set_(
            "transmittance",
            number(self.transmittance, "plenoptic camera: transmittance", "-", low=0.0, high=1.0, low_open=True),
        )
        self.check_f_numbers()

    # ----------------------------------------------------------------------- derived
    @property
    def sensor_size(self) -> tuple[float, float]:
        """Sensor width and height [m]."""
        return self.resolution[0] * self.pixel_pitch, self.resolution[1] * self.pixel_pitch

    @property
    def n_types(self) -> int:
        """Number of microlens types (1 or 3) [-]."""
        return len(self.f_MLA)

    @property
    def S_v_focus(self) -> float:
        """S_v of the plane that lens type 0 focuses onto the sensor: 1/S_v = 1/f_MLA[0] − 1/l_m [m]."""
        inv = 1.0 / self.f_MLA[0] - 1.0 / self.l_m
        return math.inf if inv == 0 else 1.0 / inv

    @property
    def N_main(self) -> float:
        """Image-side f-number of the main lens, L/D (calibration paper eq. 17) [-]."""
        return self.L / self.D

    @property
    def N_MLA(self) -> float:
        """Image-side f-number of the microlenses, l_m/d (eq. 17) [-]."""
        return self.l_m / self.d

    @property
    def f_number_main(self) -> float:
        """Photographic (object-side) f-number of the main lens, f_main/D [-]."""
        return self.f_main / self.D

    @property
    def sin2_theta_m(self) -> float:
        """sin²θ_m = (d/2)²/((d/2)² + l_m²): the normalisation of pixel values [-]."""
        a = self.d / 2
        return a * a / (a * a + self.l_m * self.l_m)

    @property
    def equivalent_f_number(self) -> float:
        """The f-number N of the camera equation E = π L/(4N²) for this camera's pixel values, 1/(2 sin θ_m) [-].

        A pixel value V is E/(π sin²θ_m), so a sensor model fed with V needs π/(4N²) = π sin²θ_m (and τ = 1:
        the optics' transmittance is already in V).  Close to the image-side f-number l_m/d of the microlenses:
        N = √(1/4 + (l_m/d)²).
        """
        return 0.5 / math.sqrt(self.sin2_theta_m)

    def image_distance(self, object_distance: Any) -> np.ndarray:
        """Main-lens image distance b, 1/b = 1/f_main − 1/a (eq. 1 / eq. 21) [m]; inf where a = f_main."""
        a = np.asarray(object_distance, dtype=float)
        with np.errstate(divide="ignore"):
            return 1.0 / (1.0 / self.f_main - 1.0 / a)

    def S_v_of(self, object_distance: Any) -> np.ndarray:
        """S_v = L − b of an object plane at distance a [m] in front of the main lens (signed, see module)."""
        return self.L - self.image_distance(object_distance)

    def check_f_numbers(self) -> bool:
        """Warn (:class:`FNumberMismatchWarning`) when L/D and l_m/d differ by more than 5 %; True when matched."""
        rel = self.N_main / self.N_MLA - 1.0
        if abs(rel) > F_NUMBER_TOLERANCE:
            side = "micro-images overlap (crosstalk)" if rel < 0 else "micro-images shrink, gaps widen"
            warnings.warn(
                f"plenoptic camera: image-side f-numbers differ by {100 * rel:+.1f} %: main lens L/D = {self.N_main:.3g}, "
                f"microlenses l_m/d = {self.N_MLA:.3g} (eq. 17 wants them equal; {side})",
                FNumberMismatchWarning,
                stacklevel=4,  # check_f_numbers ← __post_init__ ← __init__ ← the caller
            )
            return False
        return True

    def scaled(self, factor: float) -> PlenopticOptics:
        """The same optics read out at ``factor`` times the resolution (same sensor area, pitch / factor)."""
        factor = positive(factor, "resolution scale", "-")
        cols, rows = self.resolution
        c2, r2 = max(1, round(cols * factor)), max(1, round(rows * factor))
        pitch = self.pixel_pitch * cols / c2
        u0, v0 = self.principal_point_px
        pp = ((u0 + 0.5) * self.pixel_pitch / pitch - 0.5, (v0 + 0.5) * self.pixel_pitch / pitch - 0.5)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FNumberMismatchWarning)  # already said for these optics
            return replace(self, resolution=(c2, r2), pixel_pitch=pitch, principal_point_px=pp)

    def cropped(self, resolution: tuple[int, int]) -> PlenopticOptics:
        """The central ``resolution`` = (cols, rows) pixels of this sensor: same pixel pitch, lenses and
        micro-images; the principal point moves with the crop (by whole pixels: the crop starts at column
        (cols − cols')//2 and row (rows − rows')//2 of the full sensor)."""
        cols, rows = self.resolution
        c2, r2 = vector(resolution, "plenoptic camera: crop resolution", "px", 2, integer=True, low=1)
        if c2 > cols or r2 > rows:
            raise ValueError(
                f"plenoptic camera: crop resolution must be within the sensor's [{cols}, {rows}] px; "
                f"got {list(resolution)!r}"
            )
        u0, v0 = self.principal_point_px
        pp = (u0 - (cols - c2) // 2, v0 - (rows - r2) // 2)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FNumberMismatchWarning)  # already said for these optics
            return replace(self, resolution=(c2, r2), principal_point_px=pp)

    # ----------------------------------------------------------------------- records
    def to_dict(self) -> dict[str, Any]:
        """The parameter file (``camera.json``'s ``parameters``): the papers' names, SI units."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PlenopticOptics:
        """Optics from :meth:`to_dict` output (unknown keys are errors)."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"plenoptic camera parameters: unknown key(s) {unknown}; allowed: {sorted(names)}")
        kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()}
        return cls(**kw)

    def derived_dict(self) -> dict[str, Any]:
        """Derived quantities for ``camera.json`` (SI; names after the papers)."""
        s_v = self.S_v_focus
        b = self.L - s_v
        types = []
        for t, f in enumerate(self.f_MLA):
            inv = 1.0 / f - 1.0 / self.l_m
            sv = math.inf if inv == 0 else 1.0 / inv
            bt = self.L - sv
            a = 1.0 / (1.0 / self.f_main - 1.0 / bt) if bt != self.f_main else math.inf
            types.append(
                {
                    "type": t,
                    "f_MLA": f,
                    "S_v_in_focus": sv,
                    "virtual_depth_in_focus": sv / self.l_m,
                    "object_distance_in_focus": a if a > 0 else None,
                }
            )
        out = {
            "S_v": s_v,
            "b": b,
            "beta_m": self.l_m / s_v,
            "beta_2": s_v / self.l_m,
            "N_main_image_side": self.N_main,
            "N_MLA_image_side": self.N_MLA,
            "f_number_main": self.f_number_main,
            "f_numbers_matched": abs(self.N_main / self.N_MLA - 1.0) <= F_NUMBER_TOLERANCE,
            "micro_image_pitch": self.p * (1 + self.l_m / self.L),
            "micro_image_pitch_px": self.p * (1 + self.l_m / self.L) / self.pixel_pitch,
            "sin2_theta_m": self.sin2_theta_m,
            "sensor_size": list(self.sensor_size),
            "lens_types": types,
        }
        return _finite_or_none(out)


def _finite_or_none(obj: Any) -> Any:
    """``obj`` with non-finite floats replaced by None (JSON has no inf)."""
    if isinstance(obj, dict):
        return {k: _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite_or_none(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


# ------------------------------------------------------------------------------ presets

#: Preset parameters, each value with its source.
PRESETS: dict[str, dict[str, tuple[Any, str]]] = {
    "raytrix_r8_like": {
        "resolution": (
            (3840, 2160),
            "assumed: an 8-megapixel (UHD) sensor, as the model name R8 suggests; the paper states only the pixel size",
        ),
        "pixel_pitch": (2.24e-6, "light-field paper, sec. 4: 'the single pixel size of the CCD is 2.24 um'"),
        "f_main": (35e-3, "light-field paper, sec. 4: main lens 'short focal length of 35 mm'"),
        "focus_distance": (0.300, "light-field paper, sec. 4: the candle 300 mm from the camera"),
        "p": (100e-6, "assumed: typical order of Raytrix microlens pitch (not stated in the paper)"),
        "d": (100e-6, "assumed: d = p (touching round lenses)"),
        "l_m": (
            2.8 * 100e-6,
            "derived: MLA 'F-number 2.8' (light-field paper, sec. 4) read as the image-side "
            "working f-number l_m/d of calibration paper eq. 17, which all three lens types share",
        ),
        "f_MLA": (
            (0.42e-3, 0.56e-3, 0.35e-3),
            "derived: the three types focus at virtual depths -S_v/l_m = 3, 2, 5 "
            "(1/f = 1/l_m + 1/S_v); the spread is assumed",
        ),
        "main_aperture_sides": (5, "light-field paper, secs. 3-4: pentagonal diaphragm, pentagonal micro-images"),
        "main_aperture_rotation_deg": (-90.0, "assumed: one vertex towards -Y (image up)"),
        "mla_layout": ("hexagonal", "Raytrix cameras: hexagonal MLA with three lens types"),
        # D: matched (default).  The paper's 'aperture coefficient of 1.4' is the lens's largest aperture; a
        # five-bladed iris only draws pentagons when stopped down, so the working stop is taken as matched
        # (L/D = l_m/d).  Set main_f_number = 1.4 to see the mismatch warning and the crosstalk.
    },
    "r29_like": {
        "resolution": (
            (6576, 4384),
            "calibration paper, sec. III: 4384 x 6576 pixels (rows x cols: u0 = 3190.8 "
            "is near the middle of 6576 columns)",
        ),
        "pixel_pitch": (5.5e-6, "calibration paper, sec. III: pixel 5.5 x 5.5 um"),
        "L": (48.63e-3, "calibration paper, Table I: L = 48.63 mm"),
        "l_m": (0.5922e-3, "calibration paper, Table I: l_m printed '0.592 .2', read as 0.5922 mm"),
        "f_MLA": (
            (1.0 / (1.0 / 0.5922e-3 + 1.0 / -2.575e-3),),
            "derived: one lens type focused at Table I's S_v = -2.575 mm, 1/f = 1/l_m + 1/S_v (0.769 mm)",
        ),
        "f_main": (
            1.0 / (1.0 / 0.270 + 1.0 / (48.63e-3 + 2.575e-3)),
            "derived: the virtual focal plane 270 mm from the camera (sec. I) is conjugate to the virtual "
            "image plane at b = L - S_v = 51.205 mm, 1/f = 1/a + 1/b (43.04 mm)",
        ),
        "D": (4e-3, "calibration paper, sec. I: 'diameter of main lens aperture of 4 mm'"),
        "p": (0.5922e-3 * 4e-3 / 48.63e-3, "derived: matched f-numbers (eq. 17), p = d = l_m D/L (48.7 um)"),
        "principal_point_px": ((3190.8, 2545.1), "calibration paper, Table I: u0, v0"),
        "mla_layout": ("hexagonal", "Raytrix cameras: hexagonal MLA"),
        "main_aperture_sides": (0, "assumed: circular stop (not stated)"),
    },
}


def preset_parameters(name: str) -> dict[str, Any]:
    """The parameter values of preset ``name`` (without their sources)."""
    if name not in PRESETS:
        raise ValueError(f"plenoptic camera: preset must be one of {sorted(PRESETS)}; got {name!r}")
    return {k: v for k, (v, _src) in PRESETS[name].items()}
