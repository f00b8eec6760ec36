"""Calibration targets: a blackbody cavity source and a printed checkerboard (SI).

Both are posed like plates (:mod:`pyrosynth.scenes.objects`: ``center`` with ``normal``/``up`` or
``facing``/``angle_deg``/``tilt_axis``).  The white flat-field target is a plate with the
``white_diffuser`` material under a :class:`~pyrosynth.scenes.lights.DirectionalLight`; the speckle
projector is a :class:`~pyrosynth.scenes.lights.Projector`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pyrosynth.scenes.checks import number, positive, prefixed, temperature, vector
from pyrosynth.scenes.material_presets import material_preset
from pyrosynth.scenes.materials import Material
from pyrosynth.scenes.objects import plate_frame, rectangle_corners, resolve_pose

__all__ = ["BlackbodyCavity", "Checkerboard", "Target", "cavity_effective_emissivity_Gouffe1945", "celsius_to_kelvin"]

#: 0 °C in kelvin [K] (exact, ITS-90).
ZERO_CELSIUS = 273.15


def celsius_to_kelvin(temperature_degC: float, where: str = "temperature_degC") -> float:
    """T [K] from a set-point in degrees Celsius [degC], checked to lie above absolute zero (> -273.15 degC)."""
    return number(temperature_degC, where, "degC", low=-ZERO_CELSIUS, low_open=True) + ZERO_CELSIUS


def cavity_effective_emissivity_Gouffe1945(
    wall_emissivity: float, aperture_diameter: float, cavity_diameter: float, depth: float
) -> float:
    """Effective emissivity of an isothermal, diffusely reflecting cylindrical cavity (Gouffé 1945).

    ε₀ = ε_w / (ε_w (1 − a/A) + a/A),  ε_eff = ε₀ (1 + k),  k = (1 − ε_w)(a/A − a/A₀),

    with a the aperture area, A the whole interior surface (side wall, bottom, front annulus
    and the aperture itself) and A₀ the area of a sphere whose diameter is the cavity depth
    (A. Gouffé, Rev. Opt. 24, 1 (1945); as given by R. E. Bedford in DeWitt & Nutter (eds.),
    *Theory and Practice of Radiation Thermometry*, Wiley 1988, ch. 12).  For a sphere
    (A = A₀) it reduces to the exact integrating-sphere result ε₀.

    Parameters
    ----------
    wall_emissivity : float    ε_w of the wall material [-], in (0, 1].
    aperture_diameter : float  Aperture diameter [m], > 0.
    cavity_diameter : float    Inner diameter of the cylinder [m], >= aperture diameter.
    depth : float              Cavity depth, aperture to bottom [m], > 0.

    Returns
    -------
    float  ε_eff [-].
    """
    ew = number(wall_emissivity, "cavity wall_emissivity", "-", low=0.0, high=1.0, low_open=True)
    d_a, d_c, L = (
        _length(v, f"cavity {key}")
        for v, key in ((aperture_diameter, "aperture_diameter"), (cavity_diameter, "cavity_diameter"), (depth, "depth"))
    )
    if d_c < d_a:
        raise ValueError(f"cavity_diameter {d_c!r} m must be >= aperture_diameter {d_a!r} m")
    a = math.pi * d_a**2 / 4
    A = math.pi * d_c * L + 2 * math.pi * d_c**2 / 4  # side wall + bottom + front face (annulus + aperture)
    A0 = math.pi * L**2
    e0 = ew / (ew * (1 - a / A) + a / A)
    eff = e0 * (1 + (1 - ew) * (a / A - a / A0))
    if not 0 < eff <= 1:
        raise ValueError(
            f"cavity geometry gives an effective emissivity {eff!r} outside (0, 1]: too shallow for Gouffé's formula"
        )
    return eff


def _set_pose(target: Any, where: str) -> None:
    """Resolve a frozen target's pose fields (:func:`pyrosynth.scenes.objects.resolve_pose`) and store them."""
    pose = resolve_pose(
        where, target.center, target.normal, target.up, target.facing, target.angle_deg, target.tilt_axis
    )
    for key, value in zip(("center", "normal", "up", "facing", "tilt_axis"), pose):
        object.__setattr__(target, key, value)
    object.__setattr__(target, "angle_deg", float(target.angle_deg))


def _length(v: Any, name: str) -> float:
    """A target dimension [m]: > 0 and at most 10 m (a larger one is likely millimetres)."""
    return positive(v, name, "m", high=10.0, hint="millimetres passed where metres are expected?")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BlackbodyCavity:
    """A cavity blackbody source, seen as its aperture: a grey, Lambertian disc of ε_eff at T.

    Parameters
    ----------
    name : str                 Unique name.
    center : (x, y, z)         Aperture centre [m].
    normal, up, facing, angle_deg, tilt_axis
                               Pose, as for :class:`~pyrosynth.scenes.objects.Plate`.
    temperature : float        Cavity temperature T [K], > 0.
    setpoint_degC : float or None  The set-point as typed on the controller [°C] (records only).
    aperture_diameter : float  Aperture diameter [m]. Default 0.025.
    cavity_diameter : float    Inner diameter [m]. Default 0.025.
    cavity_depth : float       Depth [m]. Default 0.15.
    wall_emissivity : float    ε_w of the cavity wall [-]. Default 0.8 (graphite: 0.7–0.9 in the VIS–NIR
                               depending on grade and finish; a model value).
    effective_emissivity : float or None
                               ε_eff override [-] (e.g. a certificate value, or 1.0 as the light-field
                               paper assumes); None: :func:`cavity_effective_emissivity_Gouffe1945`.
    """

    name: str
    center: tuple[float, float, float]
    temperature: float
    normal: tuple[float, float, float] = (0.0, -1.0, 0.0)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    facing: tuple[float, float, float] | None = None
    angle_deg: float = 0.0
    tilt_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    setpoint_degC: float | None = None
    aperture_diameter: float = 0.025
    cavity_diameter: float = 0.025
    cavity_depth: float = 0.15
    wall_emissivity: float = 0.8
    effective_emissivity: float | None = None

    kind = "blackbody_cavity"

    def __post_init__(self) -> None:
        w = f"target {self.name!r}"
        _set_pose(self, w)
        object.__setattr__(self, "temperature", temperature(self.temperature, f"{w} temperature"))
        for key in ("aperture_diameter", "cavity_diameter", "cavity_depth"):
            object.__setattr__(self, key, _length(getattr(self, key), f"{w} {key}"))
        if self.effective_emissivity is not None:
            e = number(self.effective_emissivity, f"{w} effective_emissivity", "-", low=0.0, high=1.0, low_open=True)
            object.__setattr__(self, "effective_emissivity", e)
        with prefixed(w):
            self.emissivity  # noqa: B018 - validates the geometry

    @property
    def emissivity(self) -> float:
        """Effective emissivity of the aperture ε_eff [-]."""
        if self.effective_emissivity is not None:
            return self.effective_emissivity
        return cavity_effective_emissivity_Gouffe1945(
            self.wall_emissivity, self.aperture_diameter, self.cavity_diameter, self.cavity_depth
        )

    @property
    def material(self) -> Material:
        """The aperture's material: grey, Lambertian, ε = ε_eff."""
        from pyrosynth.scenes.materials import DiffuseMaterial

        return DiffuseMaterial(emissivity=self.emissivity, name=f"{self.name}_aperture")

    def frame(self) -> NDArray[np.float64]:
        """Columns (right, up, normal) of the aperture's frame [-]."""
        return plate_frame(self.normal, self.up)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        d = {
            "type": self.kind,
            "name": self.name,
            "center_m": list(self.center),
            "normal": list(self.normal),
            "up": list(self.up),
            "temperature_K": self.temperature,
            "setpoint_degC": self.setpoint_degC,
            "aperture_diameter_m": self.aperture_diameter,
            "cavity_diameter_m": self.cavity_diameter,
            "cavity_depth_m": self.cavity_depth,
            "wall_emissivity": self.wall_emissivity,
            "effective_emissivity": self.emissivity,
            "emissivity_model": "given"
            if self.effective_emissivity is not None
            else "Gouffe (1945) isothermal diffuse cylindrical cavity",
            "material": self.material.to_dict(),
            "geometry": "aperture rendered as a Lambertian grey disc of the effective emissivity",
        }
        if self.facing is not None:
            d.update(facing_m=list(self.facing), angle_deg=self.angle_deg, tilt_axis=list(self.tilt_axis))
        return d


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Checkerboard:
    """A printed checkerboard: (cols + 1) × (rows + 1) squares inside a white margin.

    Inner corner (i, j), i = 0 … cols − 1 left to right and j = 0 … rows − 1 top to bottom as
    seen from the front (the side ``normal`` points to), sits at
    ``center + right·(i − (cols − 1)/2)·s + up·((rows − 1)/2 − j)·s``.  The square at the top
    left (outside corner (0, 0)) is black.  In the board frame (OpenCV convention: x right,
    y down, z into the board) corner (i, j) is at (i·s, j·s, 0).

    Parameters
    ----------
    name : str                  Unique name.
    center : (x, y, z)          Centre of the pattern [m].
    normal, up, facing, angle_deg, tilt_axis
                                Pose, as for :class:`~pyrosynth.scenes.objects.Plate`.
    inner_corners : (cols, rows)  Inner-corner count [-], each >= 2. Default (22, 10).
    square_size : float         Square edge s [m], > 0.
    margin : float or None      White border around the squares [m], >= 0. Default: one square.
    temperature : float         Board temperature [K], > 0. Default 293.15.
    white, black : Material     Paper and ink. Default presets ``white_paper`` and ``black_toner``.
    """

    name: str
    center: tuple[float, float, float]
    square_size: float
    normal: tuple[float, float, float] = (0.0, -1.0, 0.0)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    facing: tuple[float, float, float] | None = None
    angle_deg: float = 0.0
    tilt_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    inner_corners: tuple[int, int] = (22, 10)
    margin: float | None = None
    temperature: float = 293.15
    white: Material | None = None
    black: Material | None = None

    kind = "checkerboard"

    def __post_init__(self) -> None:
        w = f"target {self.name!r}"
        _set_pose(self, w)
        object.__setattr__(
            self,
            "inner_corners",
            vector(self.inner_corners, f"{w} inner_corners", "-", 2, integer=True, low=2, high=1000),
        )
        object.__setattr__(self, "square_size", _length(self.square_size, f"{w} square_size"))
        margin = (
            self.square_size if self.margin is None else number(self.margin, f"{w} margin", "m", low=0.0, high=10.0)
        )
        object.__setattr__(self, "margin", margin)
        object.__setattr__(self, "temperature", temperature(self.temperature, f"{w} temperature"))
        if self.white is None:
            object.__setattr__(self, "white", material_preset("white_paper"))
        if self.black is None:
            object.__setattr__(self, "black", material_preset("black_toner"))

    def frame(self) -> NDArray[np.float64]:
        """Columns (right, up, normal) of the board's frame [-]."""
        return plate_frame(self.normal, self.up)

    @property
    def pattern_size(self) -> tuple[float, float]:
        """Width and height of the squared area [m]."""
        cols, rows = self.inner_corners
        return (cols + 1) * self.square_size, (rows + 1) * self.square_size

    @property
    def size(self) -> tuple[float, float]:
        """Board width and height including the margin [m]."""
        pw, ph = self.pattern_size
        return pw + 2 * self.margin, ph + 2 * self.margin

    def corner_positions(self) -> NDArray[np.float64]:
        """World positions of the inner corners, row by row from the top-left [m], shape (rows·cols, 3)."""
        cols, rows = self.inner_corners
        F = self.frame()
        s = self.square_size
        i, j = np.meshgrid(np.arange(cols), np.arange(rows))
        a = ((i - (cols - 1) / 2) * s).ravel()
        b = (((rows - 1) / 2 - j) * s).ravel()
        return np.asarray(self.center) + np.outer(a, F[:, 0]) + np.outer(b, F[:, 1])

    def object_points(self) -> NDArray[np.float64]:
        """Inner corners in the board frame (x right, y down, z into the board) [m], shape (rows·cols, 3)."""
        cols, rows = self.inner_corners
        i, j = np.meshgrid(np.arange(cols), np.arange(rows))
        return np.stack([i.ravel() * self.square_size, j.ravel() * self.square_size, np.zeros(i.size)], axis=1)

    def board_to_world(self) -> NDArray[np.float64]:
        """4×4 matrix taking board-frame points (:meth:`object_points`) to world coordinates [m]."""
        F = self.frame()
        M = np.eye(4)
        M[:3, 0], M[:3, 1], M[:3, 2] = F[:, 0], -F[:, 1], -F[:, 2]
        M[:3, 3] = self.corner_positions()[0]
        return M

    def quads(self) -> dict[str, NDArray[np.float64]]:
        """World corners of every black and white quad [m]: ``{"black": (n, 4, 3), "white": (m, 4, 3)}``.

        Squares tile the pattern exactly (no overlap); the white margin is four more quads.
        Each quad's corners run counter-clockwise seen from the front.
        """
        cols, rows = self.inner_corners
        F = self.frame()
        c = np.asarray(self.center)
        s = self.square_size
        pw, ph = self.pattern_size

        def quad(x0: float, x1: float, y0: float, y1: float) -> NDArray[np.float64]:
            pts = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
            return np.array([c + x * F[:, 0] + y * F[:, 1] for x, y in pts])

        out: dict[str, list] = {"black": [], "white": []}
        for b in range(rows + 1):  # square row, from the top
            for a in range(cols + 1):
                x0 = -pw / 2 + a * s
                y1 = ph / 2 - b * s
                out["black" if (a + b) % 2 == 0 else "white"].append(quad(x0, x0 + s, y1 - s, y1))
        m = self.margin
        if m > 0:
            W, H = pw / 2 + m, ph / 2 + m
            out["white"] += [
                quad(-W, W, ph / 2, H),
                quad(-W, W, -H, -ph / 2),
                quad(-W, -pw / 2, -ph / 2, ph / 2),
                quad(pw / 2, W, -ph / 2, ph / 2),
            ]
        return {k: np.array(v) for k, v in out.items()}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description, including every inner corner in world coordinates."""
        d = {
            "type": self.kind,
            "name": self.name,
            "center_m": list(self.center),
            "normal": list(self.normal),
            "up": list(self.up),
            "inner_corners_cols_rows": list(self.inner_corners),
            "square_size_m": self.square_size,
            "margin_m": self.margin,
            "size_m": list(self.size),
            "temperature_K": self.temperature,
            "white": self.white.to_dict(),
            "black": self.black.to_dict(),
            "board_corners_m": rectangle_corners(self.center, self.frame(), self.size),
            "corner_order": "row by row from the top-left inner corner as seen from the front",
            "corners_world_m": self.corner_positions().tolist(),
            "object_points_board_m": self.object_points().tolist(),
            "board_to_world": self.board_to_world().tolist(),
            "top_left_square": "black",
        }
        if self.facing is not None:
            d.update(facing_m=list(self.facing), angle_deg=self.angle_deg, tilt_axis=list(self.tilt_axis))
        return d


Target = BlackbodyCavity | Checkerboard
