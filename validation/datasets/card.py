"""What ``dataset.json`` says of every file, and the dataset card ``README.md`` a dataset hub shows.

:func:`channel_dictionary` lists, per camera, every file kind the dataset holds with its channels, their units
and storage types (the same names and units as the files' own headers).  :func:`dataset_card` renders
``README.md`` from ``dataset.json`` alone (so ``pyrosynth dataset verify`` can regenerate and compare it): YAML
front matter as dataset hubs read it (``license``, ``pretty_name``, ``tags``, ``size_categories``,
``dataset_info.features`` with a ``unit`` each, ``dataset_info.splits`` where the spec declares splits, the
citations of the papers whose set-ups the cameras follow), then a short human description.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pyrosynth.scenes.atomic_write import atomic_path

__all__ = ["channel_dictionary", "dataset_card", "write_dataset_card", "DEFAULT_LICENSE", "PAPERS", "CARD_FILE"]

#: The dataset card's file name, beside ``dataset.json``.
CARD_FILE = "README.md"
#: Licence of a dataset whose spec names none (synthetic data, free to share with attribution).
DEFAULT_LICENSE = "cc-by-4.0"

#: The seed papers whose experimental set-ups the shipped cameras and band sets follow.
PAPERS = {
    "light_field": {
        "title": "Three-dimensional temperature field measurement method based on light field colorimetric thermometry",
        "note": "focused plenoptic (Raytrix R8-like) camera, R/G/B bands, two-colour thermometry of a candle flame",
    },
    "plenoptic_calibration": {
        "title": "Geometric calibration of focused light field camera for 3-D flame temperature measurement",
        "authors": "Jun Sun, Chuanlong Xu, Biao Zhang, Shimin Wang, Md Moinul Hossain, Hong Qi, Heping Tan",
        "venue": "2016 IEEE International Instrumentation and Measurement Technology Conference (I2MTC)",
        "year": 2016,
        "doi": "10.1109/I2MTC.2016.7520580",
        "note": "the focused plenoptic camera model, white images and checkerboard calibration",
    },
    "stereo_nir": {
        "title": "3D Thermal Imaging: An approach towards true field temperature measurement",
        "authors": "Samuel Petrocelli, Thierry Sentenac, Yannick Le Maoult",
        "note": "stereo InGaAs NIR rig, blackbody calibration models, emissivity versus observation angle",
    },
}


def _band_names(camera_entry: dict[str, Any]) -> list[str]:
    return list(camera_entry["radiance.exr"])


def channel_dictionary(scene: Any) -> dict[str, Any]:
    """Per camera of ``scene`` (a sample's scene): ``model``, ``bands`` (band-set name) and every file kind it writes
    -> channel -> ``"quantity [unit], dtype"`` (the per-sample ``ground_truth/`` folder is in docs/ground-truth.md)."""
    volumes = bool(scene.world.volumes)
    cams: dict[str, Any] = {}
    for cam in scene.cameras:
        b = list(cam.bands.names)
        model = getattr(cam, "model", "pinhole")
        entry: dict[str, Any] = {
            "model": model,
            "bands": cam.bands.name,
            "radiance.exr": {
                k: f"{getattr(cam, 'pixel_quantity', 'band radiance')} [W m^-2 sr^-1], float32" for k in b
            },
        }
        sensor = getattr(cam, "sensor", None)
        if sensor is not None:
            raw = ["raw"] if sensor.bayer != "none" else b
            entry["raw.exr"] = {k: "raw digital numbers [DN], uint32" for k in raw}
            entry["sensor_truth.exr"] = {
                "defect": "0 good, 1 dead, 2 stuck [-], uint32",
                "dark_current": "dark current [e-/s], float32",
                "prnu": "photo-response non-uniformity [-], float32",
                "striping": "column offset at this integration time [e-], float32",
            }
        if model == "plenoptic":
            entry["principal_rays.exr"] = {
                **{f"origin.{a}": "principal ray origin on the main-lens plane, world [m], float32" for a in "XYZ"},
                **{f"direction.{a}": "principal ray direction, world, unit [-], float32" for a in "XYZ"},
                "valid": "1 where the ray passes the stop [-], uint32",
                "lens_id": "row of microlenses.npz (4294967295: none) [-], uint32",
            }
            entry["depth.exr"] = {
                "depth": "camera-frame Z of the principal ray's first surface hit [m], float32 (inf: none)",
                "distance": "distance along the ray to it [m], float32",
                "virtual_depth": "S_v / l_m of its main-lens image [-], float32",
            }
            entry["white.exr"] = {"white": "pixel value per unit radiance of a uniform Lambertian field [-], float32"}
            entry["microlenses.npz"] = {
                "id": "[-], int64",
                "ij": "lattice indices [-]",
                "type": "lens type [-]",
                "focal_length_m": "[m]",
                "centre_px": "lens centre on the sensor (u, v) [px]",
                "micro_image_centre_px": "white-image micro-image centre (u, v) [px]",
                "centre_camera_m": "[m], camera frame",
                "centre_world_m": "[m], world frame",
            }
        if model == "opencv":
            entry["calibration.yml"] = {
                "camera_matrix": "K, OpenCV FileStorage [px]",
                "distortion_coefficients": "k1 k2 p1 p2 k3 [-]",
                "R": "world to camera rotation [-]",
                "t": "world to camera translation, x_c = R X + t [m]",
                "rvec": "Rodrigues vector of R [rad]",
                "image_width": "[px]",
                "image_height": "[px]",
            }
            if getattr(cam, "rig", None) is not None:
                entry["stereo.yml"] = {
                    "K1, K2": "camera matrices [px]",
                    "D1, D2": "distortion coefficients [-]",
                    "R": "left to right rotation [-]",
                    "T": "left to right translation, x_right = R x_left + T [m]",
                    "E, F": "essential and fundamental matrices [-]",
                    "baseline_m": "[m]",
                }
        if model != "plenoptic" and getattr(cam, "ground_truth", True):
            gt = {
                "depth": "depth of the hit along the optical axis [m], float32",
                **{f"point_{a}": "hit point, world [m], float32" for a in "xyz"},
                **{f"normal_{a}": "unit surface normal, world, facing the camera [-], float32" for a in "xyz"},
                "observation_angle_deg": "angle from the surface normal [deg], float32",
                "temperature": "true surface temperature [K], float32",
                **{f"emissivity_{k}": "band emissivity at the observation angle [-], float32" for k in b},
                **{f"radiance_temperature_{k}": "band radiance temperature of the surface [K], float32" for k in b},
                "object_id": "1 + plate index, 0 = no plate [-], uint32",
            }
            entry["ground_truth.exr"] = gt
        if volumes:
            entry["los_truth.exr"] = {
                **{f"temperature_{k}": "emission-weighted line-of-sight temperature [K], float32" for k in b},
                **{f"depth_{k}": "emission-weighted depth along the optical axis [m], float32" for k in b},
                **{
                    f"band_radiance_{k}": "band radiance of the volumes along the ray [W m^-2 sr^-1], float32"
                    for k in b
                },
            }
        rgb = set("RGB") <= set(b)
        entry["preview.png"] = {
            ("R, G, B" if rgb else "grey"): "8-bit sRGB tone map of the radiance (99.5th percentile white) [-], uint8"
        }
        cams[cam.name] = entry
    return cams


def _citations(card: dict[str, Any]) -> list[str]:
    """Keys of :data:`PAPERS` whose set-ups the dataset's cameras follow."""
    keys = []
    cams = {k: v for k, v in card.get("channels", {}).items() if isinstance(v, dict) and "model" in v}
    if any(c["model"] == "plenoptic" or c.get("bands") == "rgb_raytrix" for c in cams.values()):
        keys.append("light_field")
    if any(c["model"] == "plenoptic" for c in cams.values()):
        keys.append("plenoptic_calibration")
    if any(c.get("bands") == "ingaas" for c in cams.values()):
        keys.append("stereo_nir")
    return keys


def _yaml_str(s: str) -> str:
    return '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _size_category(n: int) -> str:
    for limit, name in ((1_000, "n<1K"), (10_000, "1K<n<10K"), (100_000, "10K<n<100K"), (1_000_000, "100K<n<1M")):
        if n < limit:
            return name
    return "n>1M"


def dataset_card(card: dict[str, Any]) -> str:
    """``README.md`` of the dataset whose ``dataset.json`` is ``card`` (deterministic: no dates, no paths)."""
    spec = card.get("spec", {})
    name = card["name"]
    license_ = spec.get("license", DEFAULT_LICENSE)
    cams = {k: v for k, v in card.get("channels", {}).items() if isinstance(v, dict) and "model" in v}
    cites = _citations(card)
    y = ["---", f"license: {license_}", f"pretty_name: {_yaml_str(name)}"]
    y += ["tags:", "  - synthetic", "  - radiation-thermometry", "  - pyrosynth"]
    if any("los_truth.exr" in c for c in cams.values()):
        y.append("  - flame")
    y.append(f"size_categories:\n  - {_size_category(int(card.get('n_samples', 0)))}")
    y += ["dataset_info:", "  features:"]
    for cam, entry in cams.items():
        for file, chans in entry.items():
            if not isinstance(chans, dict):
                continue
            for ch, what in chans.items():
                quantity, _, rest = what.rpartition("[")
                unit, _, dtype = rest.partition("]")
                dtype = dtype.strip(" ,").split(" ")[0] or "array"
                y += [
                    f"    - name: {_yaml_str(f'{cam}/{file}:{ch}')}",
                    f"      dtype: {dtype}",
                    f"      unit: {_yaml_str(unit)}",
                    f"      description: {_yaml_str(quantity.strip(' ,') or what)}",
                ]
    splits = card.get("splits") or {}
    if splits:
        y.append("  splits:")
        for split, ids in splits.items():
            y += [f"    - name: {split}", f"      num_examples: {len(ids)}"]
    if cites:
        y.append("citation:")
        for key in cites:
            p = PAPERS[key]
            y.append(f"  - title: {_yaml_str(p['title'])}")
            for field in ("authors", "venue", "year", "doi"):
                if field in p:
                    y.append(f"    {field}: {_yaml_str(str(p[field])) if field != 'year' else p[field]}")
    y.append("---")
    body = [
        "",
        f"# {name}",
        "",
        (spec.get("description") or "A pyrosynth synthetic dataset.").strip(),
        "",
        f"{card.get('n_samples', 0)} samples rendered by pyrosynth from the spec in "
        "`dataset.json` (root seed "
        f"{card.get('root_seed')}); every sample's files and their SHA-256 are in `index.jsonl`; "
        "`pyrosynth dataset verify DIR` checks them.  Units: SI (m, K, W m^-2 sr^-1), as each file's header says.",
        "",
        "## Cameras and files",
        "",
        "| camera | model | bands | files |",
        "|---|---|---|---|",
    ]
    for cam, entry in cams.items():
        files = ", ".join(f"`{f}`" for f, c in entry.items() if isinstance(c, dict))
        body.append(f"| {cam} | {entry['model']} | {entry.get('bands', '')} | {files} |")
    if splits:
        body += ["", "## Splits", ""]
        body += [
            f"- `{s}`: {len(ids)} samples ({', '.join(ids[:8])}{', …' if len(ids) > 8 else ''})"
            for s, ids in splits.items()
        ]
        body.append("")
        body.append("Drawn once from the root seed (`dataset.json` lists every sample of each split).")
    if cites:
        body += ["", "## Citation", "", "The cameras and set-ups follow:", ""]
        for key in cites:
            p = PAPERS[key]
            who = f"{p['authors']}. " if "authors" in p else ""
            where = ", ".join(str(p[f]) for f in ("venue", "year") if f in p)
            doi = f" doi:{p['doi']}" if "doi" in p else ""
            body.append(f"- {who}*{p['title']}*{'. ' + where if where else ''}.{doi} ({p['note']})")
    body.append("")
    return "\n".join(y + body)


def write_dataset_card(root: str | Path, card: dict[str, Any]) -> Path:
    """Write ``root/README.md`` for ``card`` (atomically); returns its path."""
    path = Path(root) / CARD_FILE
    with atomic_path(path) as tmp:
        tmp.write_text(dataset_card(card), encoding="utf-8")
    return path
