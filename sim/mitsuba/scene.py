"""Scene files → validated scene records → Mitsuba scene dictionaries.

Top-level keys of a scene file (TOML): ``name``, ``seed``, ``[render]``,
``[[camera]]`` (this module), ``[[rig]]`` (stereo rigs, :mod:`pyrosynth.sim.cameras.stereo`), the world tables of
:mod:`pyrosynth.scenes.scene_file` (``[[plate]]``, ``[[volume]]``, ``[[flame]]``, ``[[target]]``, ``[[light]]``) and an
optional ``[series]`` (:func:`pyrosynth.scenes.scene_file.expand_series`), which makes the file a series of
scenes (:class:`SceneSeries`).  Anything else is an error.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.scenes.checks import InputTypeError, choice, number, table_list, text
from pyrosynth.scenes.fields import GridField
from pyrosynth.scenes.lights import DirectionalLight, PointLamp, Projector
from pyrosynth.scenes.objects import Plate, UniformVolume, World
from pyrosynth.scenes.scene_file import SERIES_KEY, WORLD_KEYS, check_keys, expand_series, parse_world, read_toml
from pyrosynth.scenes.targets import BlackbodyCavity, Checkerboard
from pyrosynth.sim.cameras.factory import camera_from_dict
from pyrosynth.sim.cameras.pinhole import PinholeCamera
from pyrosynth.sim.mitsuba.variant import DEFAULT_VARIANT, SUPPORTED_VARIANTS

__all__ = ["RenderSettings", "Scene", "SceneSeries", "load_scene", "parse_scene", "parse_series", "mitsuba_scene_dict"]

_SCENE_KEYS = {"name", "seed", "render", "camera", "rig", SERIES_KEY, *WORLD_KEYS}


@dataclass(frozen=True, slots=True, kw_only=True)
class RenderSettings:
    """How to render.

    Parameters
    ----------
    spp : int                       Rays per pixel [-], >= 1. Default 16.
    max_depth : int                 Surface interactions per path; 1 = no reflections, -1 = unbounded. Default 1.
    rr_depth : int                  Interaction from which Russian roulette may end paths. Default 5.
    background_temperature : float  Blackbody surroundings seen by escaping rays [K]; 0 = black. Default 0.
    nodes_per_band : int or "auto"  Gauss wavelength nodes per band [-], 1–40; ``"auto"`` (default) takes the
                                    fewest (≥ 6) that keep blackbody band radiance within 1e-6 of exact over
                                    the scene's emitting temperatures (relative to the hottest).
    step_voxels : float             Volume ray-marching step in voxel edges [-], for ``midpoint``. Default 0.5.
    volume_quadrature : str         ``cells`` (default: the ray cut at the trilinear cells' faces, exact optical
                                    depth and four-point Gauss–Legendre emission on each piece, float32's
                                    floor, 1–2e-5) or ``midpoint`` (equal steps of ``step_voxels``, O(h²):
                                    1.3e-2 and 1.05e-2 on the candle and ethylene presets' flames at 0.5
                                    voxel, at 0.8–1.0× the time).  Images and ground truth both use it.
    volume_estimator : str          ``quadrature`` (the deterministic ``volume_quadrature`` rule; default) or
                                    ``tracking`` (unbiased Monte Carlo collision estimator: ~σ̄ℓ look-ups per
                                    ray instead of ℓ/h, noise falling as 1/√(spp · q)).  Ground truth always
                                    uses the quadrature.
    tracking_density : float        q >= 1 for ``tracking``: collisions per unit majorant optical depth. Default 1.
    variant : str                   Mitsuba variant. Default ``llvm_ad_spectral``.
    """

    spp: int = 16
    max_depth: int = 1
    rr_depth: int = 5
    background_temperature: float = 0.0
    nodes_per_band: int | str = "auto"
    step_voxels: float = 0.5
    volume_quadrature: str = "cells"
    volume_estimator: str = "quadrature"
    tracking_density: float = 1.0
    variant: str = DEFAULT_VARIANT

    def __post_init__(self) -> None:
        def check(key: str, unit: str, **limits: Any) -> None:
            object.__setattr__(self, key, number(getattr(self, key), f"render.{key}", unit, **limits))

        check("spp", "samples per pixel", integer=True, low=1)
        if number(self.max_depth, "render.max_depth", "interactions", integer=True) != -1:
            check("max_depth", "interactions (or -1 for unbounded)", integer=True, low=1)
        check("rr_depth", "interactions", integer=True, low=1)
        check("background_temperature", "K", low=0.0)
        if self.nodes_per_band != "auto":
            check("nodes_per_band", 'nodes (or "auto")', integer=True, low=1, high=40)
        check("step_voxels", "voxel edges", low=0.0, high=4.0, low_open=True)
        choice(self.volume_quadrature, "render.volume_quadrature", ("midpoint", "cells"))
        choice(self.volume_estimator, "render.volume_estimator", ("quadrature", "tracking"))
        check("tracking_density", "collisions per unit majorant optical depth", low=1.0, high=1e4)
        choice(self.variant, "render.variant", SUPPORTED_VARIANTS)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Scene:
    """A validated scene: world, cameras, render settings and seed."""

    name: str
    world: World
    cameras: tuple[PinholeCamera, ...]
    render: RenderSettings
    seed: int = 0
    source: str = ""

    def __post_init__(self) -> None:
        if not self.cameras:
            raise ValueError("a scene needs at least one [[camera]]")
        names = [c.name for c in self.cameras]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"camera names must be unique; repeated: {dup}")
        number(self.seed, "seed", "-", integer=True, low=0)

    def with_overrides(
        self,
        *,
        spp: int | None = None,
        seed: int | None = None,
        variant: str | None = None,
        resolution_scale: float | None = None,
    ) -> Scene:
        """A copy with command-line overrides applied (validated like the file values)."""
        render = self.render
        if spp is not None:
            render = replace(render, spp=spp)
        if variant is not None:
            render = replace(render, variant=variant)
        cams = self.cameras
        if resolution_scale is not None:
            cams = tuple(c.scaled(resolution_scale) for c in cams)
        return replace(self, render=render, cameras=cams, seed=self.seed if seed is None else seed)

    def to_dict(self) -> dict[str, Any]:
        """The fully resolved scene, JSON-ready (for manifests)."""
        return {
            "name": self.name,
            "seed": self.seed,
            "source": self.source,
            "render": asdict(self.render),
            "cameras": [c.to_dict() for c in self.cameras],
            "world": self.world.to_dict(),
        }


def render_settings(t: dict[str, Any]) -> RenderSettings:
    fields = {
        "spp",
        "max_depth",
        "rr_depth",
        "background_temperature",
        "nodes_per_band",
        "step_voxels",
        "volume_quadrature",
        "volume_estimator",
        "tracking_density",
        "variant",
    }
    check_keys(t, fields, "render")
    return RenderSettings(**t)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SceneSeries:
    """A scene file with a ``[series]`` table: one :class:`Scene` per member.

    Parameters
    ----------
    name : str                       The file's scene name.
    parameters : tuple of str        The dotted paths the series sets.
    members : tuple of (label, values, Scene)
                                     Members in order; ``label`` names the member's output folder.
    source : str                     The file.
    """

    name: str
    parameters: tuple[str, ...]
    members: tuple[tuple[str, tuple, Scene], ...]
    source: str = ""

    def with_overrides(self, **overrides: Any) -> SceneSeries:
        """A copy with :meth:`Scene.with_overrides` applied to every member."""
        return replace(
            self, members=tuple((lab, vals, sc.with_overrides(**overrides)) for lab, vals, sc in self.members)
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the members' scenes are in their own manifests)."""
        return {
            "name": self.name,
            "source": self.source,
            "parameters": list(self.parameters),
            "members": [{"label": lab, "values": list(vals), "folder": lab} for lab, vals, _ in self.members],
        }


def parse_series(doc: dict[str, Any], base_dir: str | Path = ".", source: str = "") -> SceneSeries:
    """A :class:`SceneSeries` from a parsed scene document with a ``[series]`` table."""
    unknown = sorted(set(doc) - _SCENE_KEYS)
    if unknown:
        raise ValueError(f"scene file: unknown top-level key(s) {unknown}; allowed: {sorted(_SCENE_KEYS)}")
    members = []
    for label, values, member in expand_series(doc) or []:
        try:
            members.append((label, values, parse_scene(member, base_dir, source)))
        except ValueError as exc:
            raise ValueError(f"series member {label!r}: {exc}") from None
    if not members:
        raise ValueError("scene file has no [series] table")
    paths = doc[SERIES_KEY]["set"]
    return SceneSeries(
        name=text(doc.get("name", Path(source).stem if source else "series"), "scene file: name"),
        parameters=tuple(paths if isinstance(paths, list) else [paths]),
        members=tuple(members),
        source=source,
    )


def parse_scene(doc: dict[str, Any], base_dir: str | Path = ".", source: str = "") -> Scene:
    """A :class:`Scene` from a parsed scene document (the TOML as a dict) without ``[series]``."""
    unknown = sorted(set(doc) - _SCENE_KEYS)
    if unknown:
        raise ValueError(f"scene file: unknown top-level key(s) {unknown}; allowed: {sorted(_SCENE_KEYS)}")
    if SERIES_KEY in doc:
        raise ValueError("this scene file has a [series] table: read it with load_scene or parse_series")
    cams = table_list(doc.get("camera", []), "camera")
    cameras = tuple(
        camera_from_dict(c, f"camera {c.get('name', i)!r}" if isinstance(c, dict) else f"camera[{i}]", base_dir)
        for i, c in enumerate(cams)
    )
    rigs = doc.get("rig", [])
    if rigs:
        from pyrosynth.sim.cameras.stereo import rig_cameras

        for i, r in enumerate(table_list(rigs, "rig")):
            where = f"rig {r.get('name', i)!r}" if isinstance(r, dict) else f"rig[{i}]"
            cameras += rig_cameras(r, where, base_dir)
    return Scene(
        name=text(doc.get("name", Path(source).stem if source else "scene"), "scene file: name"),
        world=parse_world(doc, base_dir),
        cameras=cameras,
        render=render_settings(doc.get("render", {})),
        seed=doc.get("seed", 0),
        source=source,
    )


def load_scene(path: str | Path) -> Scene | SceneSeries:
    """Read and validate a scene file (a :class:`SceneSeries` when it has a ``[series]`` table).

    Raises
    ------
    FileNotFoundError  Missing file.
    ValueError         Malformed TOML or invalid content (message names the key and value).
    """
    path = Path(path)
    doc = read_toml(path, "scene file")
    if SERIES_KEY in doc:
        return parse_series(doc, path.parent, str(path))
    return parse_scene(doc, path.parent, str(path))


# ------------------------------------------------------------------------------- to Mitsuba


def _plate_dict(mi: Any, plate: Plate) -> dict[str, Any]:
    material = json.dumps(plate.material.to_dict())
    # object_name keeps the dictionaries of identical plates distinct (mi.load_dict merges equal ones)
    emitter: dict[str, Any] = {"type": "thermal", "material": material, "object_name": plate.name}
    if plate.temperature_map is not None:  # the map replaces the uniform temperature (which would go unread)
        emitter["temperature_map"] = mi.TensorXf(plate.temperature_map.astype(np.float32))
    else:
        emitter["temperature"] = plate.temperature
    return {
        "type": "rectangle",
        "id": plate.name,
        "to_world": mi.ScalarTransform4f(plate.to_world().tolist()),
        "emitter": emitter,
        "bsdf": {"type": "kirchhoff", "material": material},
    }


def _box_transform(mi: Any, lo: tuple, hi: tuple) -> Any:
    M = np.eye(4)
    M[:3, :3] = np.diag(np.subtract(hi, lo))
    M[:3, 3] = lo
    return mi.ScalarTransform4f(M.tolist())


def _volume_dict(mi: Any, vol: GridField | UniformVolume, r: RenderSettings) -> dict[str, Any]:
    soot = vol.soot
    d: dict[str, Any] = {
        "type": "emissive_grid",
        "to_world": _box_transform(mi, vol.bounds_min, vol.bounds_max),
        "absorption_model": vol.absorption_model,
        "soot_e_m": soot.e_m,
        "soot_alpha": soot.alpha,
        "reference_wavelength_nm": soot.reference_wavelength * 1e9,
        "step_voxels": r.step_voxels,
        "quadrature": r.volume_quadrature,
        "estimator": r.volume_estimator,
        "tracking_density": r.tracking_density,
    }
    if isinstance(vol, UniformVolume):
        d.update(geometry=vol.geometry, temperature=vol.temperature, absorption=vol.absorption)
    else:
        d.update(
            geometry="box",
            temperature=mi.TensorXf(vol.temperature.astype(np.float32)[..., None]),
            absorption=mi.TensorXf(vol.absorption.astype(np.float32)[..., None]),
        )
    return d


def _frame_transform(mi: Any, center: tuple, frame: np.ndarray, sx: float, sy: float) -> Any:
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2] = frame[:, 0] * sx, frame[:, 1] * sy, frame[:, 2]
    M[:3, 3] = center
    return mi.ScalarTransform4f(M.tolist())


def _thermal_pair(material: Any, temperature: float, name: str) -> tuple[dict, dict]:
    m = json.dumps(material.to_dict())
    return (
        {"type": "thermal", "material": m, "temperature": temperature, "object_name": name},
        {"type": "kirchhoff", "material": m},
    )


def _cavity_dict(mi: Any, cavity: BlackbodyCavity) -> dict[str, Any]:
    """The aperture as a Lambertian grey disc of the effective emissivity at the cavity temperature."""
    emitter, bsdf = _thermal_pair(cavity.material, cavity.temperature, cavity.name)
    r = cavity.aperture_diameter / 2
    return {
        "type": "disk",
        "id": cavity.name,
        "to_world": _frame_transform(mi, cavity.center, cavity.frame(), r, r),
        "emitter": emitter,
        "bsdf": bsdf,
    }


def _quad_mesh(mi: Any, name: str, quads: np.ndarray, material: Any, temperature: float) -> Any:
    """One triangle mesh holding many quads (n, 4, 3) [m], with a thermal emitter and Kirchhoff BSDF."""
    emitter, bsdf = _thermal_pair(material, temperature, name)
    props = mi.Properties()
    props["emitter"] = mi.load_dict(emitter)
    props["bsdf"] = mi.load_dict(bsdf)
    n = len(quads)
    base = 4 * np.arange(n, dtype=np.uint32)[:, None]
    faces = np.concatenate([base + np.array([0, 1, 2], np.uint32), base + np.array([0, 2, 3], np.uint32)], axis=1)
    mesh = mi.Mesh(name, 4 * n, 2 * n, props, has_vertex_normals=False, has_vertex_texcoords=False)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(quads.reshape(-1).astype(np.float32))
    params["faces"] = mi.UInt32(faces.reshape(-1))
    params.update()
    return mesh


def _light_dict(mi: Any, light: Any) -> dict[str, Any]:
    spectrum = json.dumps(light.spectrum.to_dict())
    if isinstance(light, PointLamp):
        return {
            "type": "lamp",
            "kind": "point",
            "position": mi.ScalarPoint3f(list(light.position)),
            "power": light.radiant_flux,
            "spectrum": spectrum,
        }
    if isinstance(light, DirectionalLight):
        return {
            "type": "lamp",
            "kind": "directional",
            "direction": mi.ScalarVector3f(list(light.direction)),
            "power": light.irradiance,
            "spectrum": spectrum,
        }
    if isinstance(light, Projector):
        return {
            "type": "pattern_projector",
            "fov": light.fov_deg,
            "intensity": light.radiant_intensity,
            "to_world": mi.ScalarTransform4f().look_at(
                origin=list(light.position), target=list(light.look_at), up=list(light.up)
            ),
            "pattern": mi.TensorXf(light.pattern.astype(np.float32)[..., None]),
            "spectrum": spectrum,
        }
    raise InputTypeError(f"unknown light {type(light).__name__}")


def mitsuba_scene_dict(scene: Scene) -> dict[str, Any]:
    """The Mitsuba scene dictionary: every camera as a sensor (``id`` = camera name), the
    ``thermal_transfer`` integrator holding the volumes and the lights, plates as ``thermal``
    rectangles, cavity apertures as ``thermal`` discs, checkerboards as two ``thermal`` meshes
    (black and white quads).  Needs :func:`pyrosynth.sim.mitsuba.variant.use_variant` first.
    """
    import mitsuba as mi

    r = scene.render
    integrator: dict[str, Any] = {
        "type": "thermal_transfer",
        "max_depth": r.max_depth,
        "rr_depth": r.rr_depth,
        "background_temperature": r.background_temperature,
    }
    for i, v in enumerate(scene.world.volumes):
        integrator[f"volume_{i:03d}_{v.name}"] = _volume_dict(mi, v, r)
    for i, light in enumerate(scene.world.lights):
        integrator[f"light_{i:03d}_{light.name}"] = _light_dict(mi, light)
    d: dict[str, Any] = {"type": "scene", "integrator": integrator}
    for i, cam in enumerate(scene.cameras):
        d[f"sensor_{i:03d}"] = cam.mitsuba_dict()
    for i, plate in enumerate(scene.world.plates):
        d[f"shape_{i:03d}_{plate.name}"] = _plate_dict(mi, plate)
    for i, target in enumerate(scene.world.targets):
        key = f"target_{i:03d}_{target.name}"
        if isinstance(target, BlackbodyCavity):
            d[key] = _cavity_dict(mi, target)
        elif isinstance(target, Checkerboard):
            for colour, quads in target.quads().items():
                material = target.black if colour == "black" else target.white
                d[f"{key}_{colour}"] = _quad_mesh(mi, f"{target.name}_{colour}", quads, material, target.temperature)
        else:
            raise InputTypeError(f"unknown target {type(target).__name__}")
    return d
