"""Gridded 3-D fields of temperature and absorption, their files, and a simple procedural flame.

A :class:`GridField` is a box in world space (axis-aligned, SI metres) with values at
voxel centres of an ``(nz, ny, nx)`` grid: temperature T [K] and either the soot
volume fraction f_v [-] (``absorption_model = "soot"``, κ_λ = 6πE(m) f_v/λ ·
(λ_ref/λ)^(α−1)) or the absorption coefficient κ [m⁻¹] (``"grey"``).  World +z is up.

Files are ``.npz`` with arrays ``temperature``, ``absorption``, ``bounds_min_m``,
``bounds_max_m`` and a JSON string ``meta`` (model and soot optics).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pyrosynth.scenes.atomic_write import atomic_path
from pyrosynth.scenes.checks import (
    FIELD_FILE_MAX_BYTES,
    TEMPERATURE_MAX_K,
    choice,
    finite_array,
    number,
    positive,
    regular_file,
    vector,
    wavelength,
)

__all__ = [
    "GridField",
    "SootOptics",
    "load_field",
    "gaussian_flame",
    "resample_field",
    "ABSORPTION_MODELS",
    "RESAMPLING_METHODS",
]

ABSORPTION_MODELS = ("grey", "soot")
RESAMPLING_METHODS = ("average", "trilinear")


@dataclass(frozen=True, slots=True, kw_only=True)
class SootOptics:
    """Optical properties of soot in the Rayleigh limit.

    Parameters
    ----------
    e_m : float                    Absorption function E(m) [-], in (0, 1]. Default 0.26.
    alpha : float                  Dispersion exponent α, κ_λ ∝ λ^(−α) [-]; 1 = constant E(m),
                                   1.39 = Hottel–Broughton (visible). Default 1.
    reference_wavelength : float   λ_ref where κ_λ = 6πE(m)f_v/λ holds for any α [m], within the band range
                                   [1e-7, 2e-5] (:data:`pyrosynth.scenes.checks.BAND_RANGE_M`). Default 650e-9.
    """

    e_m: float = 0.26
    alpha: float = 1.0
    reference_wavelength: float = 650e-9

    def __post_init__(self) -> None:
        object.__setattr__(self, "e_m", number(self.e_m, "soot E(m)", "-", low=0.0, high=1.0, low_open=True))
        object.__setattr__(self, "alpha", number(self.alpha, "soot dispersion exponent alpha", "-", low=0.0, high=4.0))
        object.__setattr__(
            self, "reference_wavelength", wavelength(self.reference_wavelength, "soot reference_wavelength", band=True)
        )

    def absorption_coefficient(self, wavelength: Any, soot_volume_fraction: Any) -> NDArray[np.float64]:
        """κ_λ [m⁻¹] for wavelength [m] and f_v [-] (broadcast)."""
        lam = np.asarray(wavelength, dtype=float)
        fv = np.asarray(soot_volume_fraction, dtype=float)
        return 6.0 * np.pi * self.e_m * fv / lam * (self.reference_wavelength / lam) ** (self.alpha - 1.0)

    def to_dict(self) -> dict[str, float]:
        """JSON-ready form (reference wavelength in nm)."""
        return {"e_m": self.e_m, "alpha": self.alpha, "reference_wavelength_nm": self.reference_wavelength * 1e9}


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class GridField:
    """Temperature and absorption on a regular grid filling an axis-aligned box.

    Parameters
    ----------
    temperature : ndarray (nz, ny, nx)   T [K], >= 0.
    absorption : ndarray (nz, ny, nx)    f_v [-] (soot) or κ [m⁻¹] (grey), >= 0.
    bounds_min, bounds_max : tuple of 3 floats
                                         Box corners (x, y, z) [m].
    absorption_model : str               ``"soot"`` or ``"grey"``.
    soot : SootOptics                    Soot optics (used by the ``soot`` model).
    name : str                           Label.
    description : dict or None           JSON-ready record of what made the field (a flame model's
                                         parameters and sources); kept in files and ground truth.
    """

    temperature: NDArray[np.float64]
    absorption: NDArray[np.float64]
    bounds_min: tuple[float, float, float]
    bounds_max: tuple[float, float, float]
    absorption_model: str = "soot"
    soot: SootOptics = SootOptics()
    name: str = "field"
    description: dict | None = None

    def __post_init__(self) -> None:
        w = f"field {self.name!r}:"
        T = finite_array(self.temperature, f"{w} temperature", "K", ndim=3, low=0.0)
        finite_array(T, f"{w} temperature", "K", high=TEMPERATURE_MAX_K)  # the ceiling, reported on its own
        soot = self.absorption_model == "soot"
        g = finite_array(
            self.absorption,
            f"{w} {'soot volume fraction f_v' if soot else 'absorption coefficient'}",
            "-" if soot else "m^-1",
            shape=T.shape,
            low=0.0,
        )
        choice(self.absorption_model, f"field {self.name!r}: absorption_model", ABSORPTION_MODELS)
        lo = vector(self.bounds_min, f"field {self.name!r}: bounds_min", "m")
        hi = vector(self.bounds_max, f"field {self.name!r}: bounds_max", "m")
        if not all(b > a for a, b in zip(lo, hi)):
            raise ValueError(
                f"field {self.name!r}: bounds_max must exceed bounds_min on every axis [m]; got {lo}, {hi}"
            )
        if max(abs(v) for v in lo + hi) > 100:
            raise ValueError(
                f"field {self.name!r}: bounds beyond ±100 m — millimetres passed where metres are expected?"
            )
        for a in (T, g):
            a.flags.writeable = False
        object.__setattr__(self, "temperature", T)
        object.__setattr__(self, "absorption", g)
        object.__setattr__(self, "bounds_min", lo)
        object.__setattr__(self, "bounds_max", hi)

    @property
    def shape(self) -> tuple[int, int, int]:
        """Grid shape (nz, ny, nx) [-]."""
        return tuple(self.temperature.shape)  # type: ignore[return-value]

    @property
    def voxel_size(self) -> tuple[float, float, float]:
        """Voxel edge lengths (dx, dy, dz) [m]."""
        nz, ny, nx = self.shape
        return tuple((b - a) / n for a, b, n in zip(self.bounds_min, self.bounds_max, (nx, ny, nz)))  # type: ignore[return-value]

    def centres(self) -> tuple[NDArray, NDArray, NDArray]:
        """Voxel-centre coordinates x (nx,), y (ny,), z (nz,) [m]."""
        nz, ny, nx = self.shape
        out = []
        for a, b, n in zip(self.bounds_min, self.bounds_max, (nx, ny, nz)):
            h = (b - a) / n
            out.append(a + h * (np.arange(n) + 0.5))
        return tuple(out)  # type: ignore[return-value]

    def sample(self, points: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Trilinear (T [K], absorption) at world points (..., 3) [m].

        Values sit at voxel centres and are held constant beyond the outermost centres
        (clamped), exactly as the renderer's 3-D textures; outside the box the absorption
        is 0 and the temperature that of the nearest face.
        """
        p = np.asarray(points, dtype=float)
        lo, hi = np.array(self.bounds_min), np.array(self.bounds_max)
        nz, ny, nx = self.shape
        n = np.array([nx, ny, nz], float)
        u = (p - lo) / (hi - lo) * n - 0.5
        u = np.clip(u, 0.0, n - 1)
        i0 = np.minimum(np.floor(u).astype(int), np.maximum(n.astype(int) - 2, 0))
        f = u - i0
        out = []
        for grid in (self.temperature, self.absorption):
            acc = np.zeros(p.shape[:-1])
            for dz in (0, 1):
                for dy in (0, 1):
                    for dx in (0, 1):
                        w = (
                            (f[..., 0] if dx else 1 - f[..., 0])
                            * (f[..., 1] if dy else 1 - f[..., 1])
                            * (f[..., 2] if dz else 1 - f[..., 2])
                        )
                        ix = np.minimum(i0[..., 0] + dx, nx - 1)
                        iy = np.minimum(i0[..., 1] + dy, ny - 1)
                        iz = np.minimum(i0[..., 2] + dz, nz - 1)
                        acc += w * grid[iz, iy, ix]
            out.append(acc)
        inside = np.all((p >= lo) & (p <= hi), axis=-1)
        return out[0], np.where(inside, out[1], 0.0)

    def absorption_coefficient(self, wavelength: float) -> NDArray[np.float64]:
        """κ_λ on the grid [m⁻¹] at ``wavelength`` [m]."""
        if self.absorption_model == "grey":
            return np.array(self.absorption)
        return self.soot.absorption_coefficient(wavelength, self.absorption)

    def meta(self) -> dict[str, Any]:
        """Non-array description (model, optics, bounds, shape)."""
        return {
            "name": self.name,
            "absorption_model": self.absorption_model,
            "absorption_unit": "-" if self.absorption_model == "soot" else "m^-1",
            "soot": self.soot.to_dict(),
            "bounds_min_m": list(self.bounds_min),
            "bounds_max_m": list(self.bounds_max),
            "shape_zyx": list(self.shape),
            "temperature_unit": "K",
            "layout": "arrays [z, y, x], values at voxel centres bounds_min + (index + 0.5) * voxel_size",
            "description": dict(self.description or {}),
        }

    def save(self, path: str | Path, extra_arrays: dict[str, NDArray] | None = None) -> Path:
        """Write the field to ``path`` (.npz) atomically; returns the path.

        Arrays are stored as float32, the precision the renderer uses.  ``extra_arrays``
        (e.g. κ at a wavelength, ``kappa_650nm_per_m``) are stored alongside; they must not
        reuse the field's own array names.
        """
        path = Path(path)
        extra = dict(extra_arrays or {})
        clash = sorted(set(extra) & {"temperature", "absorption", "bounds_min_m", "bounds_max_m", "meta"})
        if clash:
            raise ValueError(f"extra array names {clash} clash with the field's own arrays")
        with atomic_path(path) as tmp, open(tmp, "wb") as f:
            np.savez_compressed(
                f,
                temperature=self.temperature.astype(np.float32),
                absorption=self.absorption.astype(np.float32),
                bounds_min_m=np.array(self.bounds_min),
                bounds_max_m=np.array(self.bounds_max),
                meta=np.array(json.dumps(self.meta())),
                **{k: np.asarray(v, dtype=np.float32) for k, v in extra.items()},
            )
        return path


def load_field(path: str | Path) -> GridField:
    """Read a :class:`GridField` written by :meth:`GridField.save`.

    Raises
    ------
    FileNotFoundError  Missing file.
    ValueError         Missing arrays or invalid values.
    """
    import zipfile

    path = regular_file(path, "field file", max_bytes=FIELD_FILE_MAX_BYTES)
    try:
        with open(path, "rb") as f:
            magic = f.read(4)
    except OSError as exc:  # permission, or a file the system will not read (/proc/self/mem): name the path
        raise type(exc)(exc.errno, exc.strerror, str(path)) from None
    if magic != b"PK\x03\x04":  # an .npz is a zip archive; np.load would offer pickle advice
        raise ValueError(f"field file {str(path)!r} is not an .npz archive (as GridField.save writes)")
    try:
        z = np.load(path, allow_pickle=False)
    except (ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ValueError(f"field file {str(path)!r} is not a readable .npz archive ({type(exc).__name__})") from None
    with z:
        missing = {"temperature", "absorption", "bounds_min_m", "bounds_max_m", "meta"} - set(z.files)
        if missing:
            raise ValueError(f"field file {str(path)!r} lacks arrays {sorted(missing)}")
        try:
            meta = json.loads(str(z["meta"]))
        except (ValueError, zipfile.BadZipFile) as exc:
            raise ValueError(f"field file {str(path)!r}: 'meta' is not JSON ({type(exc).__name__})") from None
        if not isinstance(meta, dict):
            raise ValueError(f"field file {str(path)!r}: 'meta' must be a JSON object")
        soot = meta.get("soot", {})
        return GridField(
            temperature=z["temperature"].astype(np.float64),
            absorption=z["absorption"].astype(np.float64),
            bounds_min=tuple(z["bounds_min_m"]),
            bounds_max=tuple(z["bounds_max_m"]),
            absorption_model=meta.get("absorption_model", "soot"),
            soot=SootOptics(
                e_m=soot.get("e_m", 0.26),
                alpha=soot.get("alpha", 1.0),
                reference_wavelength=soot.get("reference_wavelength_nm", 650.0) * 1e-9,
            ),
            name=meta.get("name", path.stem),
            description=meta.get("description") or None,
        )


def gaussian_flame(
    *,
    base: tuple[float, float, float] = (0.0, 0.0, 0.0),
    radius: float = 5e-3,
    height: float = 40e-3,
    peak_temperature: float = 1800.0,
    ambient_temperature: float = 300.0,
    peak_soot_volume_fraction: float = 2e-6,
    shape: tuple[int, int, int] = (64, 32, 32),
    soot: SootOptics = SootOptics(),
    name: str = "gaussian_flame",
) -> GridField:
    """A smooth axisymmetric soot plume, for demos and tests (not a combustion model).

    T(r, z) = T_amb + (T_peak − T_amb) · exp(−(r/σ(z))²) · h(z), with σ(z) = R·(0.4 + 0.6 ζ^0.5),
    ζ = (z − z₀)/H, h(z) = sin(π ζ)^0.6; f_v = f_peak · exp(−((r − 0.6σ)/(0.35σ))²) · sin(π ζ)²,
    i.e. a soot annulus inside the hot region.  Soot is zero outside the box; the axis
    is vertical through ``base``.

    Parameters
    ----------
    base : (x, y, z)                   Burner exit centre [m].
    radius : float                     Plume radius scale R [m].
    height : float                     Plume height H [m].
    peak_temperature, ambient_temperature : float   [K].
    peak_soot_volume_fraction : float  f_v peak [-] (1 ppm = 1e-6).
    shape : (nz, ny, nx)               Grid size [-].
    soot : SootOptics                  Soot optics.
    """
    radius, height = (
        positive(
            v,
            f"gaussian flame {label}",
            "m",
            high=10.0,
            high_open=True,
            hint="millimetres passed where metres are expected?",
        )
        for label, v in (("radius", radius), ("height", height))
    )
    nz, ny, nx = shape
    lo = (base[0] - 1.6 * radius, base[1] - 1.6 * radius, base[2])
    hi = (base[0] + 1.6 * radius, base[1] + 1.6 * radius, base[2] + height)
    xs = lo[0] + (hi[0] - lo[0]) * (np.arange(nx) + 0.5) / nx
    ys = lo[1] + (hi[1] - lo[1]) * (np.arange(ny) + 0.5) / ny
    zs = lo[2] + (hi[2] - lo[2]) * (np.arange(nz) + 0.5) / nz
    Z, Y, X = np.meshgrid(zs, ys, xs, indexing="ij")
    r = np.hypot(X - base[0], Y - base[1])
    zeta = np.clip((Z - base[2]) / height, 0.0, 1.0)
    sigma = radius * (0.4 + 0.6 * np.sqrt(zeta))
    profile = np.sin(np.pi * zeta) ** 0.6
    T = ambient_temperature + (peak_temperature - ambient_temperature) * np.exp(-((r / sigma) ** 2)) * profile
    fv = peak_soot_volume_fraction * np.exp(-(((r - 0.6 * sigma) / (0.35 * sigma)) ** 2)) * np.sin(np.pi * zeta) ** 2
    fv[fv < 1e-4 * peak_soot_volume_fraction] = 0.0
    return GridField(
        temperature=T, absorption=fv, bounds_min=lo, bounds_max=hi, absorption_model="soot", soot=soot, name=name
    )


def _overlap_matrix(
    src_lo: float, src_hi: float, n_src: int, dst_lo: float, dst_hi: float, n_dst: int
) -> NDArray[np.float64]:
    """W[i, j] = length of (target cell i ∩ source cell j) / length of target cell i [-]."""
    se = np.linspace(src_lo, src_hi, n_src + 1)
    de = np.linspace(dst_lo, dst_hi, n_dst + 1)
    lo = np.maximum(de[:-1, None], se[None, :-1])
    hi = np.minimum(de[1:, None], se[None, 1:])
    return np.clip(hi - lo, 0.0, None) / np.diff(de)[:, None]


def _linear_matrix(
    src_lo: float, src_hi: float, n_src: int, dst_lo: float, dst_hi: float, n_dst: int
) -> tuple[NDArray, NDArray]:
    """(W, inside): linear interpolation weights from source centres to target centres, clamped
    inside the source box (as the renderer's texture), and which target centres lie inside it."""
    h = (src_hi - src_lo) / n_src
    x = dst_lo + (dst_hi - dst_lo) * (np.arange(n_dst) + 0.5) / n_dst
    inside = (x >= src_lo) & (x <= src_hi)
    u = np.clip((x - src_lo) / h - 0.5, 0.0, n_src - 1.0)
    near = np.abs(u - np.round(u)) < 1e-9  # a target centre on a source centre takes that value alone
    u[near] = np.round(u[near])
    j = np.minimum(np.floor(u).astype(int), max(n_src - 2, 0))
    f = u - j
    W = np.zeros((n_dst, n_src))
    W[np.arange(n_dst), j] += 1.0 - f
    W[np.arange(n_dst), np.minimum(j + 1, n_src - 1)] += f
    return W, inside


def resample_field(
    field: GridField,
    *,
    bounds_min: tuple[float, float, float],
    bounds_max: tuple[float, float, float],
    shape: tuple[int, int, int],
    method: str = "average",
    fill_temperature: float | None = None,
) -> GridField:
    """The field on another regular grid (a render grid), without negative overshoot.

    Methods
    -------
    ``average``    Conservative: each target voxel gets the volume-weighted mean of the source
                   voxels it overlaps (space outside the source box counts as f_v = 0 and
                   T = ``fill_temperature``).  ∫ absorption dV is preserved exactly wherever the
                   target box covers the source; use it to coarsen.
    ``trilinear``  Point samples at the target voxel centres, trilinear between source centres
                   and clamped at the source faces (what the renderer does); outside the source
                   box absorption is 0 and T = ``fill_temperature``.  Use it to refine.

    Both are convex combinations of source values (and the fill), so the result is >= 0
    and within the source's range.  Separable: one weight matrix per axis.

    Parameters
    ----------
    field : GridField          Source.
    bounds_min, bounds_max : (x, y, z)   Target box [m].
    shape : (nz, ny, nx)       Target grid [-], each in 1..2048.
    method : str               ``"average"`` or ``"trilinear"``.
    fill_temperature : float or None     T outside the source box [K]; default the source's minimum T.
    """
    choice(method, "resampling method", RESAMPLING_METHODS)
    shp = vector(shape, "target shape", "voxels", integer=True, low=1, high=2048)
    lo = vector(bounds_min, "target bounds_min", "m")
    hi = vector(bounds_max, "target bounds_max", "m")
    if not all(b > a for a, b in zip(lo, hi)):
        raise ValueError(f"target bounds_max must exceed bounds_min on every axis [m]; got {lo}, {hi}")
    T_fill = (
        float(field.temperature.min())
        if fill_temperature is None
        else number(fill_temperature, "fill_temperature", "K", low=0.0)
    )
    nz, ny, nx = field.shape
    src = [(field.bounds_min[a], field.bounds_max[a], n) for a, n in zip(range(3), (nx, ny, nz))]
    dst = [(lo[a], hi[a], n) for a, n in zip(range(3), shp[::-1])]
    mats, cover = [], []
    for (s0, s1, ns), (d0, d1, nd) in zip(src, dst):
        if method == "average":
            W = _overlap_matrix(s0, s1, ns, d0, d1, nd)
            cover.append(W.sum(axis=1))
        else:
            W, inside = _linear_matrix(s0, s1, ns, d0, d1, nd)
            W[~inside] = 0.0
            cover.append(inside.astype(float))
        mats.append(W)
    Wx, Wy, Wz = mats

    def apply(a: NDArray) -> NDArray:
        return np.einsum("kz,jy,ix,zyx->kji", Wz, Wy, Wx, a, optimize=True)

    weight = cover[2][:, None, None] * cover[1][None, :, None] * cover[0][None, None, :]
    g = np.maximum(apply(field.absorption), 0.0)  # convex weights: >= 0 up to rounding, which the clip removes
    T = apply(field.temperature) + (1.0 - weight) * T_fill
    T = np.clip(T, min(T_fill, float(field.temperature.min())), max(T_fill, float(field.temperature.max())))
    return GridField(
        temperature=T,
        absorption=g,
        bounds_min=lo,
        bounds_max=hi,
        absorption_model=field.absorption_model,
        soot=field.soot,
        name=field.name,
        description={**(field.description or {}), "resampled": {"method": method, "shape_zyx": list(shp)}},
    )
