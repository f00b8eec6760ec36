"""Ground truth: everything a scene's world contains, as one JSON record plus array files.

Layout of a ground-truth folder (the render job writes it as ``DIR/ground_truth/``)::

    world.json                          every object: geometry and pose (SI, world frame), temperatures,
                                        materials and emissivity models (with preset descriptions),
                                        checkerboard corners in world coordinates, lights; file names
    volume_<i>_<name>.npz               gridded fields: temperature (nz, ny, nx) [K], absorption (f_v [-]
                                        for soot, κ [m⁻¹] for grey), bounds_min_m, bounds_max_m, JSON meta
                                        (soot optics E(m), α, λ_ref; the flame model's parameters), and
                                        kappa_<label>_per_m: κ [m⁻¹] at the wavelengths asked for
    plate_<i>_<name>_temperature.npz    temperature_K (rows, cols) of a plate's map, row 0 at v = 0
    light_<i>_<name>_pattern.npz        transmittance (rows, cols) of a projector's pattern, row 0 at the top

Arrays are float32, the precision the renderer uses, so they are exactly what was rendered.
:func:`read_ground_truth` reads it all back.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.scenes.atomic_write import atomic_path
from pyrosynth.scenes.checks import wavelength
from pyrosynth.scenes.fields import GridField, load_field
from pyrosynth.scenes.lights import Projector
from pyrosynth.scenes.material_presets import MATERIAL_PRESETS
from pyrosynth.scenes.objects import World

__all__ = ["GROUND_TRUTH_DIR", "FORMAT", "world_records", "write_ground_truth", "read_ground_truth"]

#: Folder name of the ground truth inside a render's output folder.
GROUND_TRUTH_DIR = "ground_truth"
#: Format tag written into ``world.json``.
FORMAT = "pyrosynth-ground-truth-1"


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name)[:80] or "object"


def _preset_info(material_record: dict) -> dict | None:
    p = MATERIAL_PRESETS.get(material_record.get("name", ""))
    return None if p is None else {"name": p.name, "kind": p.kind, "description": p.description}


def world_records(world: World) -> dict[str, Any]:
    """JSON-ready records of every object of ``world`` (SI units; arrays other than corners summarised)."""
    d = world.to_dict()
    for plate in d["plates"]:
        info = _preset_info(plate["material"])
        if info:
            plate["material_preset"] = info
    for target in d["targets"]:
        for key in ("white", "black"):
            if key in target:
                info = _preset_info(target[key])
                if info:
                    target[f"{key}_preset"] = info
    d["format"] = FORMAT
    d["conventions"] = {
        "frame": "world, +z up",
        "lengths": "m",
        "temperatures": "K (set-points also in degC)",
        "angles": "deg",
        "wavelengths": "nm in records, m in code",
    }
    return d


def _json(path: Path, obj: Any) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(obj, f, indent=2, sort_keys=True, allow_nan=False)
            f.write("\n")


def write_ground_truth(
    world: World,
    folder: str | Path,
    *,
    wavelengths: dict[str, float] | None = None,
    extra: dict[str, Any] | None = None,
) -> list[str]:
    """Write ``world``'s ground truth into ``folder`` (created if missing).

    Parameters
    ----------
    world : World                 The scene's world.
    folder : path                 Destination.
    wavelengths : dict or None    Label → wavelength [m] at which to store κ of every gridded volume (e.g.
                                  each camera band's centroid), as ``kappa_<label>_per_m``; within the band
                                  range [1e-7, 2e-5] (:data:`pyrosynth.scenes.checks.BAND_RANGE_M`).
    extra : dict or None          More JSON-ready records merged into ``world.json`` (the render job
                                  adds per-camera view angles).

    Returns
    -------
    list of str  The file names written, relative to ``folder``.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    lams: dict[str, float] = {}
    for label, lam in (wavelengths or {}).items():
        if not isinstance(label, str) or not re.fullmatch(r"[A-Za-z0-9_]+", label):
            raise ValueError(f"ground-truth wavelength label must be letters, digits and _; got {label!r}")
        lams[label] = wavelength(lam, f"ground-truth wavelength {label!r}", band=True)
    records = world_records(world)
    files: list[str] = []
    for i, (vol, rec) in enumerate(zip(world.volumes, records["volumes"])):
        if not isinstance(vol, GridField):
            continue
        name = f"volume_{i:02d}_{_safe(vol.name)}.npz"
        kappa = {f"kappa_{label}_per_m": vol.absorption_coefficient(float(lam)) for label, lam in lams.items()}
        vol.save(folder / name, extra_arrays=kappa)
        rec["file"] = name
        rec["kappa_arrays"] = {
            f"kappa_{label}_per_m": {"wavelength_nm": float(lam) * 1e9} for label, lam in lams.items()
        }
        files.append(name)
    for i, (plate, rec) in enumerate(zip(world.plates, records["plates"])):
        if plate.temperature_map is None:
            continue
        name = f"plate_{i:02d}_{_safe(plate.name)}_temperature.npz"
        with atomic_path(folder / name) as tmp, open(tmp, "wb") as f:
            np.savez_compressed(f, temperature_K=plate.temperature_map.astype(np.float32))
        rec["temperature_map_file"] = name
        rec["temperature_map_layout"] = "[row, col] = [v, u] at texel centres ((index + 0.5) / n), row 0 at v = 0"
        files.append(name)
    for i, (light, rec) in enumerate(zip(world.lights, records["lights"])):
        if not isinstance(light, Projector):
            continue
        name = f"light_{i:02d}_{_safe(light.name)}_pattern.npz"
        with atomic_path(folder / name) as tmp, open(tmp, "wb") as f:
            np.savez_compressed(f, transmittance=light.pattern.astype(np.float32))
        rec["pattern_file"] = name
        files.append(name)
    records.update(extra or {})
    _json(folder / "world.json", records)
    return ["world.json", *files]


def read_ground_truth(folder: str | Path) -> dict[str, Any]:
    """Read a ground-truth folder back.

    Returns
    -------
    dict  ``world.json``'s records, plus ``"fields"`` (volume name → GridField), ``"kappa"``
          (volume name → {array name: ndarray}), ``"temperature_maps"`` (plate name → ndarray [K]),
          ``"patterns"`` (light name → ndarray) and ``"corners"`` (checkerboard name → ndarray (n, 3) [m]).

    Raises
    ------
    FileNotFoundError  Missing folder or file.
    ValueError         Not a pyrosynth ground-truth folder.
    """
    folder = Path(folder)
    path = folder / "world.json"
    if not path.exists():
        raise FileNotFoundError(f"ground-truth record not found: {str(path)!r}")
    rec = json.loads(path.read_text(encoding="utf-8"))
    if rec.get("format") != FORMAT:
        raise ValueError(f"{str(path)!r} is not a {FORMAT} record (format {rec.get('format')!r})")
    rec["fields"], rec["kappa"], rec["temperature_maps"], rec["patterns"], rec["corners"] = {}, {}, {}, {}, {}
    for v in rec["volumes"]:
        if "file" in v:
            rec["fields"][v["name"]] = load_field(folder / v["file"])
            with np.load(folder / v["file"], allow_pickle=False) as z:
                rec["kappa"][v["name"]] = {k: z[k].astype(np.float64) for k in v.get("kappa_arrays", {})}
    for p in rec["plates"]:
        if "temperature_map_file" in p:
            with np.load(folder / p["temperature_map_file"], allow_pickle=False) as z:
                rec["temperature_maps"][p["name"]] = z["temperature_K"].astype(np.float64)
    for light in rec["lights"]:
        if "pattern_file" in light:
            with np.load(folder / light["pattern_file"], allow_pickle=False) as z:
                rec["patterns"][light["name"]] = z["transmittance"].astype(np.float64)
    for t in rec["targets"]:
        if t.get("type") == "checkerboard":
            rec["corners"][t["name"]] = np.array(t["corners_world_m"], dtype=float)
    return rec
