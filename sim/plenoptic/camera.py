"""The focused plenoptic camera as a scene camera: pose, scene-file table, Mitsuba sensor, projection.

Scene files select it with ``model = "plenoptic"`` in a ``[[camera]]`` table (keys in
README.md, "plenoptic camera"); the optics live in :class:`pyrosynth.sim.plenoptic.optics.PlenopticOptics`,
the geometry in :mod:`pyrosynth.sim.plenoptic.geometry`, the ray tracing in the ``plenoptic``
sensor plugin (:mod:`pyrosynth.sim.mitsuba.plugins.plenoptic_sensor`) and the files written with every
render in :mod:`pyrosynth.sim.plenoptic.products`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.scenes.checks import InputTypeError, check_keys, number, positive, prefixed, vector
from pyrosynth.sim.cameras.tables import bands_from_table, camera_name, set_look_at_pose
from pyrosynth.sim.physics.spectral import BandSet
from pyrosynth.sim.plenoptic.geometry import (
    ImagePoints,
    MicrolensTable,
    microlens_table,
    principal_rays_camera,
    project_camera,
)
from pyrosynth.sim.plenoptic.optics import PIXEL_VALUE_DEFINITION, PRESETS, PlenopticOptics, preset_parameters

__all__ = [
    "PlenopticCamera",
    "plenoptic_from_dict",
    "plenoptic_sensor_model",
    "look_at_matrix",
    "OPTICS_KEYS",
    "SENSOR_KEYS_FROM_OPTICS",
]


def look_at_matrix(position: Any, target: Any, up: Any) -> np.ndarray:
    """4×4 camera-to-world matrix of Mitsuba's ``look_at`` (columns: +X = left of the view, +Y = up,
    +Z = viewing direction, origin) [m]."""
    p, t, u = (np.asarray(v, float) for v in (position, target, up))
    d = (t - p) / np.linalg.norm(t - p)
    left = np.cross(u, d)
    left /= np.linalg.norm(left)
    new_up = np.cross(d, left)
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = left, new_up, d, p
    return M


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PlenopticCamera:
    """A focused plenoptic camera placed in the world.

    Parameters
    ----------
    name : str                    Unique camera name (output folder name).
    bands : BandSet               Channels it records (three for RGB; a Bayer mosaic is a sensor-model matter).
    optics : PlenopticOptics      Lenses, MLA and sensor (SI).
    position : (x, y, z)          Main-lens centre [m].
    look_at : (x, y, z)           A point on the optical axis [m].
    up : (x, y, z)                Up hint: image rows run against it [-]. Default (0, 0, 1).
    preset : str | None           Name of the preset the optics started from (recorded only).
    sensor : SensorModel | None   Sensor model producing ``raw.exr`` (:mod:`pyrosynth.sim.sensor.model`); its ``f_number`` must
                                  be ``optics.equivalent_f_number`` and its ``optics_transmittance`` 1
                                  (:func:`plenoptic_sensor_model` sets them, and its pixel pitch to the
                                  optics'). Default None.
    tomography_truth : TomographyTruthSpec | None
                                  A recon grid on which every render also writes the true system matrix and
                                  emission (``system_matrix.npz``, ``emission_truth.npz``:
                                  :mod:`pyrosynth.sim.truth.tomography`). Default None.
    """

    name: str
    bands: BandSet
    optics: PlenopticOptics
    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    preset: str | None = None
    sensor: Any = None
    tomography_truth: Any = None

    model = "plenoptic"
    #: What the pixel values of ``radiance.exr`` are.
    pixel_quantity = "irradiance-equivalent band radiance"

    def __post_init__(self) -> None:
        camera_name(self.name)
        if not isinstance(self.optics, PlenopticOptics):
            raise InputTypeError(
                f"camera {self.name!r}: optics must be a PlenopticOptics; got {type(self.optics).__name__}"
            )
        set_look_at_pose(self)
        if self.sensor is not None:
            from pyrosynth.sim.sensor.model import SensorModel

            if not isinstance(self.sensor, SensorModel):
                raise InputTypeError(
                    f"camera {self.name!r}: sensor must be a SensorModel; got {type(self.sensor).__name__}"
                )
            n = self.optics.equivalent_f_number
            if not math.isclose(self.sensor.f_number, n, rel_tol=1e-9) or self.sensor.optics_transmittance != 1.0:
                raise ValueError(
                    f"camera {self.name!r}: the sensor of a plenoptic camera needs f_number = 1/(2 sin "
                    f"theta_m) = {n!r} and optics_transmittance = 1; got {self.sensor.f_number!r} and "
                    f"{self.sensor.optics_transmittance!r} (use plenoptic_sensor_model)"
                )

    # ------------------------------------------------------------------------ protocol
    @property
    def resolution(self) -> tuple[int, int]:
        """(cols, rows) [px]."""
        return self.optics.resolution

    def to_world(self) -> np.ndarray:
        """4×4 camera-frame-to-world matrix (camera frame of :mod:`pyrosynth.sim.plenoptic.optics`) [m]."""
        return look_at_matrix(self.position, self.look_at, self.up)

    def scaled(self, factor: float) -> PlenopticCamera:
        """The same camera read out at ``factor`` times the resolution (same sensor area and optics).

        The sensor model keeps its full-resolution pixel (as a pinhole camera's does), so a preview reads
        the DN levels of the full-resolution frame; below a few pixels per micro-image the raw image no
        longer resolves micro-images (use :meth:`cropped` for small images that do).
        """
        return replace(self, optics=self.optics.scaled(factor))

    def cropped(self, resolution: tuple[int, int]) -> PlenopticCamera:
        """The same camera with only the central ``resolution`` = (cols, rows) pixels of its sensor
        (:meth:`pyrosynth.sim.plenoptic.optics.PlenopticOptics.cropped`): same pixels and micro-images, a smaller field."""
        return replace(self, optics=self.optics.cropped(resolution))

    def mitsuba_dict(self) -> dict[str, Any]:
        """Mitsuba ``plenoptic`` sensor dictionary (needs the variant set)."""
        import mitsuba as mi

        from pyrosynth.sim.mitsuba.plugins.plenoptic_sensor import optics_properties

        cols, rows = self.resolution
        return {
            "type": "plenoptic",
            "id": self.name,
            **optics_properties(self.optics),
            "to_world": mi.ScalarTransform4f(self.to_world().tolist()),
            "film": {"type": "hdrfilm", "width": cols, "height": rows, "rfilter": {"type": "box"}},
        }

    def extra_products(self, context: Any) -> list[str]:
        """Ground truth, white image and preview written with every render (:mod:`pyrosynth.sim.plenoptic.products`);
        with a sensor also ``raw.exr`` and ``sensor_truth.exr`` (:mod:`pyrosynth.sim.truth.camera_products`)."""
        from pyrosynth.sim.plenoptic.products import write_products
        from pyrosynth.sim.truth.camera_products import write_camera_products

        out = write_products(self, context) + write_camera_products(
            context, sensor=self.sensor, ground_truth=False, preview=False
        )
        if self.tomography_truth is not None:
            from pyrosynth.sim.truth.tomography import write_tomography_truth

            out += write_tomography_truth(self, context)
        return out

    @property
    def geometry_files(self) -> tuple[str, ...]:
        """Products that depend on this camera alone (optics, pose), not on the scene or the sensor."""
        from pyrosynth.sim.plenoptic.products import CAMERA_GEOMETRY_FILES

        return CAMERA_GEOMETRY_FILES

    def geometry_key(self) -> str:
        """JSON of everything :attr:`geometry_files` depend on: equal keys, identical files."""
        return json.dumps(
            {"name": self.name, "to_world": self.to_world().tolist(), "parameters": self.optics.to_dict()},
            sort_keys=True,
        )

    def write_geometry(self, folder: Any) -> list[str]:
        """Write :attr:`geometry_files` into ``folder`` (:func:`pyrosynth.sim.plenoptic.products.write_camera_geometry`)."""
        from pyrosynth.sim.plenoptic.products import write_camera_geometry

        return write_camera_geometry(self, folder)

    def to_dict(self) -> dict[str, Any]:
        """The ``camera.json`` description: pose, the parameter file (papers' names, SI) and derived values."""
        o = self.optics
        units = {
            "resolution": "px",
            "pixel_pitch": "m",
            "f_main": "m",
            "l_m": "m",
            "p": "m",
            "f_MLA": "m",
            "L": "m",
            "focus_distance": "m",
            "d": "m",
            "D": "m",
            "main_aperture_sides": "-",
            "main_aperture_rotation_deg": "deg",
            "mla_layout": "-",
            "mla_rotation_deg": "deg",
            "mla_offset": "m",
            "principal_point_px": "px",
            "transmittance": "-",
        }
        out = {
            "name": self.name,
            "model": self.model,
            "preset": self.preset,
            "resolution_px": list(self.resolution),
            "position_m": list(self.position),
            "look_at_m": list(self.look_at),
            "up": list(self.up),
            "to_world": self.to_world().tolist(),
            "camera_frame": "main lens Z=0, scene Z>0, MLA Z=-L, sensor Z=-(L+l_m); X along columns, Y along rows; "
            "pixel (u, v) at X=(u-u0)*pixel_pitch, Y=(v-v0)*pixel_pitch (OpenCV pixel centres)",
            "parameters": o.to_dict(),
            "parameter_units": units,
            "derived": o.derived_dict(),
            "pixel_value": PIXEL_VALUE_DEFINITION,
            "pixel_filter": "box (each pixel integrates over its area)",
            "bands": self.bands.to_dict(),
            "sensor": None if self.sensor is None else self.sensor.to_dict(),
        }
        if self.tomography_truth is not None:
            out["tomography_truth"] = self.tomography_truth.to_dict()
        if self.sensor is not None:
            out["sensor_optics"] = (
                f"sensor f_number = 1/(2 sin theta_m) = {o.equivalent_f_number:.6g} and "
                "optics_transmittance = 1 (the optics' transmittance is in the pixel value): "
                "irradiance E = pi sin^2(theta_m) x pixel value"
            )
        if self.preset is not None:
            sources = {}
            for k, (v, src) in PRESETS[self.preset].items():
                ours = getattr(o, k)
                same = tuple(ours) == tuple(v) if isinstance(v, tuple) else ours == v
                sources[k] = src if same else "set in the scene file (overrides the preset)"
            out["parameter_sources"] = sources
        return out

    # ------------------------------------------------------------------------ geometry
    def microlens_table(self) -> MicrolensTable:
        """Every microlens that can light the sensor (see :func:`pyrosynth.sim.plenoptic.geometry.microlens_table`)."""
        return microlens_table(self.optics)

    def world_to_camera(self, points_world: Any) -> np.ndarray:
        """Camera-frame coordinates (n, 3) [m] of world points (n, 3) [m]."""
        P = np.atleast_2d(np.asarray(points_world, float))
        M = self.to_world()
        return (P - M[:3, 3]) @ M[:3, :3]

    def project(self, points_world: Any, table: MicrolensTable | None = None) -> ImagePoints:
        """All corresponding image points (microlens id and sub-pixel position) of world points (n, 3) [m]."""
        return project_camera(self.optics, table or self.microlens_table(), self.world_to_camera(points_world))

    def principal_rays(self, table: MicrolensTable | None = None, rows: slice | None = None) -> dict[str, np.ndarray]:
        """Principal rays of the pixel centres of ``rows`` in world coordinates (see
        :func:`pyrosynth.sim.plenoptic.geometry.principal_rays_camera`): ``origin`` [m], ``direction``, ``valid``, ``lens_id``."""
        r = principal_rays_camera(self.optics, table or self.microlens_table(), rows)
        M = self.to_world()
        r["origin"] = r["origin"] @ M[:3, :3].T + M[:3, 3]
        r["direction"] = r["direction"] @ M[:3, :3].T
        return r


#: Optics keys of a ``[[camera]]`` table with ``model = "plenoptic"`` (besides ``main_f_number``).
OPTICS_KEYS = (
    "resolution",
    "pixel_pitch",
    "f_main",
    "l_m",
    "p",
    "f_MLA",
    "L",
    "focus_distance",
    "d",
    "D",
    "main_aperture_sides",
    "main_aperture_rotation_deg",
    "mla_layout",
    "mla_rotation_deg",
    "mla_offset",
    "principal_point_px",
    "transmittance",
)
_ALTERNATIVES = (("L", "focus_distance"), ("D", "main_f_number"))
#: Sensor-model parameters a plenoptic camera sets from its optics (a ``sensor`` table must not give them).
SENSOR_KEYS_FROM_OPTICS = ("pixel_pitch", "f_number", "optics_transmittance")


def plenoptic_sensor_model(value: Any, optics: PlenopticOptics, where: str) -> Any:
    """The sensor model of a plenoptic camera from a ``sensor`` value (preset name or table, :mod:`pyrosynth.sim.sensor.presets`).

    The camera sets three of its parameters: ``pixel_pitch`` = the optics' pixel pitch [m], ``f_number`` =
    :attr:`~pyrosynth.sim.plenoptic.optics.PlenopticOptics.equivalent_f_number` (1/(2 sin θ_m): the pixel values are
    irradiance / (π sin²θ_m)) and ``optics_transmittance`` = 1 (the optics' ``transmittance`` is already in
    the pixel values); a ``sensor`` table that gives any of them is an error.
    """
    from pyrosynth.sim.sensor.presets import sensor_from_table

    if isinstance(value, dict):
        fixed = sorted(set(value) & set(SENSOR_KEYS_FROM_OPTICS))
        if fixed:
            raise ValueError(
                f"{where}.sensor: {fixed} are set by the plenoptic camera (pixel_pitch: the optics'; "
                "f_number = 1/(2 sin theta_m) of the microlenses; optics_transmittance = 1, the camera's "
                "transmittance being in its pixel values): set pixel_pitch or transmittance on the camera"
            )
    return sensor_from_table(value, where).with_overrides(
        pixel_pitch=optics.pixel_pitch, f_number=optics.equivalent_f_number, optics_transmittance=1.0
    )


#: Units of the optics keys of a camera table (the others: resolution [px], mla_layout, main_aperture_sides).
_UNITS = {
    "principal_point_px": "px",
    "main_aperture_rotation_deg": "deg",
    "mla_rotation_deg": "deg",
    "transmittance": "-",
    "main_f_number": "-",
}


def _table_value(key: str, v: Any, where: str) -> Any:
    unit = _UNITS.get(key, "m")
    if key == "resolution":
        return vector(v, f"{where}.{key}", "px", 2, integer=True)
    if key in ("mla_offset", "principal_point_px"):
        return vector(v, f"{where}.{key}", unit, 2)
    if key == "f_MLA":
        return vector(v if isinstance(v, list) else [v], f"{where}.{key}", "m", None)
    if key == "mla_layout":
        return v
    if key == "main_aperture_sides":
        return number(v, f"{where}.{key} (0: circle)", "-", integer=True)
    return number(v, f"{where}.{key}", unit)


def plenoptic_from_dict(t: dict[str, Any], where: str, base_dir: str | Path = ".") -> PlenopticCamera:
    """A :class:`PlenopticCamera` from its scene-file table: ``preset`` plus overrides (README.md)."""
    allowed = {
        "name",
        "model",
        "bands",
        "filter",
        "position",
        "look_at",
        "up",
        "preset",
        "main_f_number",
        "sensor",
        "tomography_truth",
        *OPTICS_KEYS,
    }
    check_keys(t, allowed, where, {"name", "position", "look_at"})
    with prefixed(where):
        preset = t.get("preset")
        kw = preset_parameters(preset) if preset is not None else {}
        for a, b in _ALTERNATIVES:
            if a in t and b in t:
                raise ValueError(f"give {a} or {b}, not both")
            if a in t or b in t:
                kw.pop(a, None)
                kw.pop(b, None)
        for key in OPTICS_KEYS:
            if key in t:
                kw[key] = _table_value(key, t[key], where)
        if "main_f_number" in t:
            n = positive(t["main_f_number"], f"{where}.main_f_number (f_main/D)", "-")
            if "f_main" not in kw:
                raise ValueError("main_f_number needs f_main (D = f_main/main_f_number)")
            kw["D"] = kw["f_main"] / n
        missing = sorted({"resolution", "pixel_pitch", "f_main", "l_m", "p", "f_MLA"} - set(kw))
        if missing:
            raise ValueError(f"missing key(s) {missing} (or give preset = one of {sorted(PRESETS)})")
        optics = PlenopticOptics(**kw)
        bands = bands_from_table({"bands": "rgb_raytrix", **t}, base_dir)  # RGB unless told otherwise
        sensor = plenoptic_sensor_model(t["sensor"], optics, where) if "sensor" in t else None
        tomo = None
        if "tomography_truth" in t:
            from pyrosynth.sim.truth.tomography import TomographyTruthSpec

            tomo = TomographyTruthSpec.from_table(t["tomography_truth"], f"{where}.tomography_truth")
        return PlenopticCamera(
            name=t["name"],
            bands=bands,
            optics=optics,
            position=t["position"],
            look_at=t["look_at"],
            up=t.get("up", (0.0, 0.0, 1.0)),
            preset=preset,
            sensor=sensor,
            tomography_truth=tomo,
        )
