"""Objects in the world: heated plates, uniform gas volumes, and the world that holds them (SI).

Conventions: world +z is up; lengths in metres; temperatures in kelvin.  A plate is a
rectangle centred at ``center`` whose emitting faces look along ``normal`` and
``-normal`` (plates emit from both faces); ``up`` fixes its in-plane rotation.  Its
surface parameterisation (u, v) ∈ [0, 1]² runs along the width (u, "right" =
up × normal) and the height (v, along ``up``); temperature maps are indexed
``[row = v, col = u]`` with row 0 at v = 0.

Poses: besides ``normal``/``up``, a plate (or target) can be turned towards a point:
``facing`` (e.g. the camera position) and ``angle_deg`` rotate the normal from the line of
sight (centre → ``facing``) by the angle about ``tilt_axis`` (right-handed, default the
world vertical +z), like a rotation stage; the axis's component along the line of sight is
removed, so the angle between the normal and the line of sight is exactly ``|angle_deg|``,
which must be below 90° (at 90° the plate is edge-on).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pyrosynth.scenes.checks import TEMPERATURE_MAX_K, WORLD_EXTENT_M, choice, finite_array, number, temperature, vector
from pyrosynth.scenes.fields import ABSORPTION_MODELS, GridField, SootOptics
from pyrosynth.scenes.materials import Material

__all__ = [
    "Plate",
    "UniformVolume",
    "Volume",
    "World",
    "plate_frame",
    "facing_normal",
    "effective_tilt_axis",
    "resolve_pose",
    "rectangle_corners",
    "set_look_at_pose",
]


def set_look_at_pose(obj: object, where: str, direction: str, need: str) -> None:
    """Validate a frozen object's ``position``, ``look_at`` [m] and ``up`` and store them as float tuples.

    ``direction`` names the look direction in the error for an ``up`` parallel to it, ``need`` ends the
    error for ``look_at`` = ``position`` (e.g. "viewing direction", "the camera needs a viewing direction").
    """
    world = {"low": -WORLD_EXTENT_M, "high": WORLD_EXTENT_M, "hint": "millimetres passed where metres are expected?"}
    p = vector(obj.position, f"{where} position", "m", **world)  # type: ignore[attr-defined]
    t = vector(obj.look_at, f"{where} look_at", "m", **world)  # type: ignore[attr-defined]
    u = vector(obj.up, f"{where} up", "-", low=-1e6, high=1e6)  # type: ignore[attr-defined]
    d = np.subtract(t, p)
    if np.linalg.norm(d) == 0:
        raise ValueError(f"{where}: look_at equals position {list(p)} [m]; {need}")
    if np.linalg.norm(np.cross(d, u)) < 1e-9 * np.linalg.norm(d) * np.linalg.norm(u):
        raise ValueError(f"{where}: up {u} is parallel to the {direction}")
    object.__setattr__(obj, "position", p)
    object.__setattr__(obj, "look_at", t)
    object.__setattr__(obj, "up", u)


def _unit(v: tuple[float, float, float], name: str) -> NDArray[np.float64]:
    a = np.array(v, dtype=float)
    n = np.linalg.norm(a)
    if n == 0:
        raise ValueError(f"{name} must be a non-zero vector; got {v!r}")
    return a / n


def plate_frame(normal: tuple[float, float, float], up: tuple[float, float, float]) -> NDArray[np.float64]:
    """Orthonormal columns (right, up', normal) of a plate's frame [-], shape (3, 3)."""
    n = _unit(normal, "normal")
    u = _unit(up, "up")
    right = np.cross(u, n)
    if np.linalg.norm(right) < 1e-9:
        raise ValueError(f"plate 'up' {up} must not be parallel to its normal {normal}")
    right /= np.linalg.norm(right)
    up2 = np.cross(n, right)
    return np.stack([right, up2, n], axis=1)


def facing_normal(
    center: tuple[float, float, float],
    facing: tuple[float, float, float],
    angle_deg: float,
    tilt_axis: tuple[float, float, float] = (0.0, 0.0, 1.0),
    where: str = "plate",
) -> NDArray[np.float64]:
    """Unit normal turned by ``angle_deg`` about ``tilt_axis`` away from the line of sight to ``facing`` [-].

    Parameters
    ----------
    center, facing : (x, y, z)  Object centre and the point it faces (a camera) [m].
    angle_deg : float           Rotation [deg], |angle| < 90.
    tilt_axis : (x, y, z)       Rotation axis [-]; its component along the line of sight is removed
                                (:func:`effective_tilt_axis`).
    where : str                 Name for error messages.

    Returns
    -------
    ndarray (3,)  n = v cos θ + (a × v) sin θ, v the unit line of sight, a the unit axis (Rodrigues, a ⊥ v).
    """
    edge_on = "at 90 degrees the plate is edge-on to the camera, beyond it faces away"
    a = number(
        angle_deg,
        f"{where} angle_deg",
        "deg",
        low=-90.0,
        high=90.0,
        low_open=True,
        high_open=True,
        hint=edge_on,
        hint_below=edge_on,
    )
    v = np.subtract(facing, center).astype(float)
    if np.linalg.norm(v) == 0:
        raise ValueError(f"{where}: 'facing' {tuple(facing)} equals its centre")
    v /= np.linalg.norm(v)
    ax = effective_tilt_axis(center, facing, tilt_axis, where)
    th = math.radians(a)
    n = v * math.cos(th) + np.cross(ax, v) * math.sin(th)
    return n / np.linalg.norm(n)


def effective_tilt_axis(center: tuple, facing: tuple, tilt_axis: tuple, where: str = "plate") -> NDArray[np.float64]:
    """The unit tilt axis actually used: ``tilt_axis`` minus its component along the line of sight [-].

    Projecting keeps the angle between normal and line of sight exactly ``|angle_deg|`` when the
    camera is slightly above or below the object and the axis is the world vertical.
    """
    v = np.subtract(facing, center).astype(float)
    v /= np.linalg.norm(v)
    ax = _unit(tilt_axis, f"{where} tilt_axis")
    ax = ax - np.dot(ax, v) * v
    if np.linalg.norm(ax) < 1e-3:
        raise ValueError(
            f"{where} tilt_axis {tuple(float(x) for x in tilt_axis)} is (nearly) parallel to the line of "
            f"sight {tuple(round(float(x), 6) for x in v)} from the centre to 'facing'"
        )
    return ax / np.linalg.norm(ax)


def resolve_pose(
    where: str, center: tuple, normal: tuple, up: tuple, facing: tuple | None, angle_deg: float, tilt_axis: tuple
) -> tuple[tuple[float, float, float], ...]:
    """Validated (center, normal, up, facing or None, tilt_axis) of an object given either a normal or a facing point.

    With ``facing`` the normal comes from :func:`facing_normal`; ``up`` is kept unless it is
    parallel to that normal, in which case the tilt axis (in the object's plane) is used.
    """
    center = vector(center, f"{where} center", "m")
    up = vector(up, f"{where} up", "-")
    tilt = vector(tilt_axis, f"{where} tilt_axis", "-")
    if facing is None:
        if number(angle_deg, f"{where} angle_deg", "deg") != 0.0:
            raise ValueError(f"{where}: angle_deg needs 'facing' (the point the angle is measured to)")
        normal = vector(normal, f"{where} normal", "-")
        plate_frame(normal, up)
        return center, normal, up, None, tilt
    facing = vector(facing, f"{where} facing", "m")
    n = facing_normal(center, facing, angle_deg, tilt, where)
    tilt = tuple(float(x) for x in effective_tilt_axis(center, facing, tilt, where))
    if np.linalg.norm(np.cross(_unit(up, f"{where} up"), n)) < 1e-6:
        up = tilt
    return center, tuple(float(x) for x in n), up, facing, tilt  # type: ignore[return-value]


def rectangle_corners(center: tuple, frame: NDArray[np.float64], size: tuple[float, float]) -> list[list[float]]:
    """World corners (u, v) = (0, 0), (1, 0), (1, 1), (0, 1) of a rectangle [m]."""
    c = np.asarray(center)
    w, h = size
    out = []
    for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        out.append((c + frame[:, 0] * su * w / 2 + frame[:, 1] * sv * h / 2).tolist())
    return out


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Plate:
    """A heated opaque rectangle.

    Parameters
    ----------
    name : str                   Unique object name.
    center : (x, y, z)           Centre [m].
    size : (width, height)       Edge lengths [m], > 0.
    normal : (x, y, z)           Face normal (any length, not zero). Default (0, −1, 0).
    up : (x, y, z)               In-plane "up" hint. Default (0, 0, 1).
    material : Material          Surface material (:mod:`pyrosynth.scenes.materials`).
    temperature : float          Uniform temperature [K], > 0.
    temperature_map : ndarray (rows, cols) or None
                                 Temperature over (v, u) [K]; overrides ``temperature`` when given
                                 (:mod:`pyrosynth.scenes.temperature_maps`).
    temperature_map_info : dict or None
                                 How the map was made (for the records).
    facing : (x, y, z) or None   Point the plate is turned towards [m]; replaces ``normal`` (see module doc).
    angle_deg : float            Rotation from facing it squarely [deg], |angle| < 90. Default 0.
    tilt_axis : (x, y, z)        Axis of that rotation [-], perpendicular to the line of sight. Default (0, 0, 1).
    """

    name: str
    center: tuple[float, float, float]
    size: tuple[float, float]
    material: Material
    normal: tuple[float, float, float] = (0.0, -1.0, 0.0)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    temperature: float = 293.15
    temperature_map: NDArray[np.float64] | None = None
    temperature_map_info: dict | None = None
    facing: tuple[float, float, float] | None = None
    angle_deg: float = 0.0
    tilt_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        pose = resolve_pose(
            f"plate {self.name!r}", self.center, self.normal, self.up, self.facing, self.angle_deg, self.tilt_axis
        )
        for key, value in zip(("center", "normal", "up", "facing", "tilt_axis"), pose):
            object.__setattr__(self, key, value)
        object.__setattr__(self, "angle_deg", float(self.angle_deg))
        w = f"plate {self.name!r}"
        object.__setattr__(
            self,
            "size",
            vector(
                self.size,
                f"{w} size",
                "m",
                2,
                low=0.0,
                low_open=True,
                high=100.0,
                hint="millimetres passed where metres are expected?",
            ),
        )
        if self.temperature_map is None:
            object.__setattr__(self, "temperature", temperature(self.temperature, f"{w} temperature"))
        else:
            object.__setattr__(self, "temperature", float(self.temperature))
            object.__setattr__(
                self,
                "temperature_map",
                finite_array(
                    finite_array(self.temperature_map, f"{w} temperature_map", "K", ndim=2, low=0.0),
                    f"{w} temperature_map",
                    "K",
                    high=TEMPERATURE_MAX_K,
                    read_only=True,
                ),
            )
        plate_frame(self.normal, self.up)

    def to_world(self) -> NDArray[np.float64]:
        """4×4 matrix taking Mitsuba's rectangle [−1, 1]² × {0} to this plate [m]."""
        frame = plate_frame(self.normal, self.up)
        M = np.eye(4)
        M[:3, 0] = frame[:, 0] * self.size[0] / 2
        M[:3, 1] = frame[:, 1] * self.size[1] / 2
        M[:3, 2] = frame[:, 2]
        M[:3, 3] = self.center
        return M

    def to_dict(self) -> dict:
        """JSON-ready description."""
        d = {
            "type": "plate",
            "name": self.name,
            "center_m": list(self.center),
            "size_m": list(self.size),
            "normal": list(self.normal),
            "up": list(self.up),
            "temperature_K": self.temperature,
            "material": self.material.to_dict(),
            "corners_m": rectangle_corners(self.center, plate_frame(self.normal, self.up), self.size),
            "corner_order": "(u, v) = (0, 0), (1, 0), (1, 1), (0, 1); u along right = up x normal, v along up",
        }
        if self.facing is not None:
            d.update(facing_m=list(self.facing), angle_deg=self.angle_deg, tilt_axis=list(self.tilt_axis))
        if self.temperature_map is not None:
            d["temperature_map_shape"] = list(self.temperature_map.shape)
            d["temperature_map_range_K"] = [float(self.temperature_map.min()), float(self.temperature_map.max())]
            d["temperature_map_info"] = dict(self.temperature_map_info or {})
        return d


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class UniformVolume:
    """A homogeneous emitting–absorbing gas filling a box or the ellipsoid inscribed in it.

    Parameters
    ----------
    name : str                  Unique object name.
    bounds_min, bounds_max : (x, y, z)   Box corners [m].
    geometry : str              ``"box"`` or ``"sphere"`` (inscribed ellipsoid).
    temperature : float         T [K], > 0.
    absorption : float          κ [m⁻¹] (``grey``) or f_v [-] (``soot``), >= 0.
    absorption_model : str      ``"grey"`` or ``"soot"``.
    soot : SootOptics           Soot optics for the ``soot`` model.
    """

    name: str
    bounds_min: tuple[float, float, float]
    bounds_max: tuple[float, float, float]
    temperature: float
    absorption: float
    geometry: str = "box"
    absorption_model: str = "grey"
    soot: SootOptics = SootOptics()

    def __post_init__(self) -> None:
        w = f"volume {self.name!r}"
        lo = vector(self.bounds_min, f"{w} bounds_min", "m")
        hi = vector(self.bounds_max, f"{w} bounds_max", "m")
        if not all(b > a for a, b in zip(lo, hi)):
            raise ValueError(
                f"volume {self.name!r}: bounds_max must exceed bounds_min on every axis [m]; got bounds_min "
                f"{list(lo)}, bounds_max {list(hi)}"
            )
        object.__setattr__(self, "bounds_min", lo)
        object.__setattr__(self, "bounds_max", hi)
        choice(self.geometry, f"{w} geometry", ("box", "sphere"))
        choice(self.absorption_model, f"{w} absorption_model", ABSORPTION_MODELS)
        object.__setattr__(self, "temperature", temperature(self.temperature, f"{w} temperature"))
        object.__setattr__(self, "absorption", number(self.absorption, f"{w} absorption", "m^-1 or -", low=0.0))

    def to_dict(self) -> dict:
        """JSON-ready description."""
        return {
            "type": "uniform_volume",
            "name": self.name,
            "bounds_min_m": list(self.bounds_min),
            "bounds_max_m": list(self.bounds_max),
            "geometry": self.geometry,
            "temperature_K": self.temperature,
            "absorption": self.absorption,
            "absorption_model": self.absorption_model,
            "soot": self.soot.to_dict(),
        }


Volume = GridField | UniformVolume


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class World:
    """Everything in a scene except the cameras.

    Parameters
    ----------
    plates : tuple of Plate       Opaque heated rectangles.
    volumes : tuple of Volume     Emitting gas volumes, flames included (must not overlap).
    targets : tuple of Target     Calibration targets (:mod:`pyrosynth.scenes.targets`).
    lights : tuple of Light       Lamps and projectors (:mod:`pyrosynth.scenes.lights`).
    """

    plates: tuple[Plate, ...] = ()
    volumes: tuple[Volume, ...] = ()
    targets: tuple = ()
    lights: tuple = ()

    def __post_init__(self) -> None:
        names = [o.name for o in (*self.plates, *self.volumes, *self.targets, *self.lights)]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"object names must be unique; repeated: {dup}")

    def to_dict(self) -> dict:
        """JSON-ready description of every object (grids summarised, not inlined)."""
        vols = []
        for v in self.volumes:
            vols.append(v.to_dict() if isinstance(v, UniformVolume) else {"type": "grid_field", **v.meta()})
        return {
            "plates": [p.to_dict() for p in self.plates],
            "volumes": vols,
            "targets": [t.to_dict() for t in self.targets],
            "lights": [light.to_dict() for light in self.lights],
        }
