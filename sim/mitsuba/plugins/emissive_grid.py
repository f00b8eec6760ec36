"""The ``emissive_grid`` medium: gridded T and absorption for emission–absorption transfer.

Mitsuba has no emissive media; this plugin only *holds* a volume and knows how to
integrate the radiative transfer equation without scattering along a ray segment,

    dL_λ/ds = κ_λ(s) (B_λ(T(s)) − L_λ),

for the ``thermal`` integrator, which finds the segments.  The quadrature is
deterministic, by one of two rules (``quadrature``; scenes use ``cells``, this plugin's own default is
``midpoint``, whose images are unchanged from before the ``cells`` rule existed).

``quadrature = "midpoint"``: the segment inside the volume is cut into N = ⌈ℓ/h⌉ equal steps
(h = ``step_voxels`` × the smallest voxel edge), κ and T are sampled at each step's
midpoint (trilinear), and each step is integrated exactly for constant κ and T:

    L ← L + τ · B(T_mid) · (1 − e^(−κ_mid Δs)),   τ ← τ · e^(−κ_mid Δs).

This is the midpoint rule of the optical-depth integral, with a local error O(Δs³)
per step and a global relative error O(h²), set mostly by the kinks of the trilinear field that the steps
straddle (halving h divides the error by 4; the tests measure it).

Empty space and step control come from macrocells (``macrocell_voxels`` = 8 voxels a side):
each holds the largest absorption value g_max of the voxels whose trilinear support reaches
into it (:func:`macrocell_max`), a conservative bound, so a cell with g_max = 0 holds no gas
and is crossed without a step.  In an occupied cell the step is also short enough that every
step's optical depth x = κ_λ Δs stays below ``X_SERIES`` = 0.1 at every wavelength
(Δs <= 0.1 / (g_max · max_λ κ_λ/g)); the step's transmittance and absorptance then come from the
sixth-order series of 1 − e^(−x) (truncation <= 2e-10 relative), with no exponential per step
and wavelength (the running τ_λ restarts from the exact e^(−∫κ_λ ds) in every macrocell).

``quadrature = "cells"`` removes the midpoint rule's O(h²) error, which on a trilinear grid comes mostly from
the kinks of the interpolated field at the planes of voxel centres that every equal step straddles.  The ray is
cut exactly where it crosses those planes (a DDA over the trilinear cells inside each occupied macrocell), so on
each piece κ and T are the cubics of one cell, p(s) = Σ p_i s^i, built from the cell's eight corners.  On a piece,
the optical depth ∫ g ds is the cubic's antiderivative (exact), and the emission ∫ κ_λ B_λ(T) e^(−τ_λ) ds is
four-point Gauss–Legendre (exact to degree 7), the transmittance to each node from that antiderivative.  A piece
is cut into equal sub-pieces so that each holds at most ``X_SERIES`` of optical depth (bounded by the
piece's length times its corners' largest g; the series again) and a change of ln B_λ of about
``CELL_LOG_PLANCK`` at most, and into at least ``cell_subdivisions``.  The first moment needs no correction:
each node carries its own distance.  Its error is float32's: the tests compare L, τ and both weighted integrals
with an independent float64 integration on smooth, rough and sparse random grids, and from cameras up to 3 m
away, within 5e-5 (1–2e-5 measured; rays fainter than 1e-9 of the brightest, through gas near ambient temperature,
are coarser).  The march starts from the ray's entry point, found in world space (a far origin's local transform
would carry float32 rounding of ~|o|·2⁻²⁴ across the ray into every position).

Uniform volumes (scalar ``temperature`` and ``absorption``) are integrated in closed form,
L = B(T)(1 − e^(−κℓ)), with the exact analytic chord ℓ.

``estimator = "tracking"`` replaces the quadrature by an unbiased Monte Carlo estimator
(for images; ground truth always uses the quadrature): tentative collisions are drawn
along the segment as a Poisson process of rate σ̄ = q · max κ_λ (``tracking_density`` q
>= 1 times the majorant over the grid and the wavelengths rendered), and at each
collision s_k, with κ_λ and T taken there,

    L_λ ← L_λ + T̂_λ · (κ_λ/σ̄) · B_λ(T),   T̂_λ ← T̂_λ · (1 − κ_λ/σ̄),

the collision estimator of ∫ τ_λ κ_λ B_λ ds weighted by ratio tracking, whose T̂_λ is
also the returned (unbiased) transmittance.  Its cost per ray is ~σ̄ℓ lookups instead
of ℓ/h; its noise falls as 1/√(spp · q).
"""

from __future__ import annotations

import math
from typing import Any

import drjit as dr
import mitsuba as mi
import numpy as np

from pyrosynth.scenes.checks import choice, finite_array, number, wavelength
from pyrosynth.sim.mitsuba import drjit_physics as drp

__all__ = [
    "make_emissive_grid",
    "soot_spectral_factor",
    "front_transmittances",
    "macrocell_max",
    "lattice_macrocell_max",
    "X_SERIES",
]

#: Largest optical depth of one quadrature step at any wavelength [-]: below it the step's
#: 1 − e^(−x) is the sixth-order series (truncation < x⁷/5040 <= 2e-11 absolute, 2e-10 relative).
X_SERIES = 0.1

#: Largest change of ln B_λ(T) over one sub-piece with ``quadrature = "cells"`` [-], estimated as
#: (c₂/λ_min) ℓ max|T'| / (T_min T_max) with max|T'| and the range of T bounded from the piece's cubic (exact for a
#: linear T).  Four-point Gauss–Legendre integrates s^p e^(δs) on [0, 1] within 1.3e-7 (p = 0) and 2.1e-5 (p = 3,
#: a cubic κ rising from 0) relative at δ = 2; on the tests' random grids the rule then sits at float32's floor.
CELL_LOG_PLANCK = 2.0

_GEOMETRIES = ("box", "sphere")
_MODELS = ("grey", "soot")
_ESTIMATORS = ("quadrature", "tracking")
_QUADRATURES = ("midpoint", "cells")


def soot_spectral_factor(wavelength: Any, e_m: float, alpha: float, reference_wavelength: float) -> Any:
    """κ_λ / f_v for Rayleigh soot with dispersion: 6π E(m)/λ · (λ_ref/λ)^(α−1) [m⁻¹].

    α = 1 is constant E(m) (κ ∝ 1/λ); Hottel–Broughton's visible value is α = 1.39.
    ``wavelength`` [m] is a float or a Dr.Jit array; ``reference_wavelength`` [m].
    """
    if isinstance(wavelength, float):
        return 6.0 * math.pi * e_m / wavelength * (reference_wavelength / wavelength) ** (alpha - 1.0)
    return (6.0 * math.pi * e_m) * dr.rcp(wavelength) * dr.power(reference_wavelength * dr.rcp(wavelength), alpha - 1.0)


def front_transmittances(parts: list, n: int) -> list[list]:
    """For each volume's march result ``(L, tau, t0, ...)`` along the same rays, the transmittance of the
    volumes the ray enters before it (per wavelength): emission of volume a reaches the origin as
    front[a] · L_a.  Volumes must not overlap; equal entry distances are ordered by index."""
    import mitsuba as mi

    fronts = []
    for a, pa in enumerate(parts):
        front = [mi.Float(1.0) for _ in range(n)]
        for b, pb in enumerate(parts):
            if b != a:
                before = (pb[2] < pa[2]) | ((pb[2] == pa[2]) & (b < a))
                for i in range(n):
                    front[i] = dr.select(before, front[i] * pb[1][i], front[i])
        fronts.append(front)
    return fronts


def macrocell_max(g: np.ndarray, size: int) -> np.ndarray:
    """Per macrocell of ``size`` voxels a side, the largest value of ``g`` (nz, ny, nx) that trilinear
    interpolation can return anywhere inside it [unit of g], shape (⌈nz/size⌉, ⌈ny/size⌉, ⌈nx/size⌉).

    With values at voxel centres, a point of macrocell k (voxel coordinates [k·size, (k+1)·size] on
    each axis) interpolates voxels k·size − 1 … (k+1)·size, clamped to the grid; an interpolated value
    is a convex combination of its corners, so it never exceeds their maximum and is 0 where they are
    all 0 (for g >= 0).
    """
    from scipy.ndimage import maximum_filter

    grown = maximum_filter(np.asarray(g), size=3, mode="nearest")  # voxel i gets max over i-1 … i+1
    pad = [(0, -(-n // size) * size - n) for n in grown.shape]
    grown = np.pad(grown, pad, mode="edge")
    nz, ny, nx = (n // size for n in grown.shape)
    return grown.reshape(nz, size, ny, size, nx, size).max(axis=(1, 3, 5))


#: Four-point Gauss–Legendre (node, weight) pairs on [0, 1]: exact for polynomials of degree <= 7.
_GAUSS4 = tuple(
    zip(
        ((np.polynomial.legendre.leggauss(4)[0] + 1) / 2).tolist(),
        (np.polynomial.legendre.leggauss(4)[1] / 2).tolist(),
    )
)


def _trilinear_cubic(c: list, a: Any, b: Any) -> list:
    """Coefficients [p0, p1, p2, p3] of the trilinear interpolation along a line, p(s) = Σ p_i s^i: the
    corners ``c`` ordered x fastest (c[(z·2 + y)·2 + x]), the cell weights w(s) = a + b s per axis."""
    # along x: four lines, then along y: two quadratics, then along z: one cubic
    lines = []
    for yz in range(4):
        c0, c1 = c[2 * yz], c[2 * yz + 1]
        dc = c1 - c0
        lines.append([dr.fma(a.x, dc, c0), b.x * dc])
    quads = []
    for z in range(2):
        p, q = lines[2 * z], lines[2 * z + 1]
        e = [q[0] - p[0], q[1] - p[1]]
        quads.append([dr.fma(a.y, e[0], p[0]), dr.fma(a.y, e[1], dr.fma(b.y, e[0], p[1])), b.y * e[1]])
    p, q = quads
    e = [q[i] - p[i] for i in range(3)]
    return [
        dr.fma(a.z, e[0], p[0]),
        dr.fma(a.z, e[1], dr.fma(b.z, e[0], p[1])),
        dr.fma(a.z, e[2], dr.fma(b.z, e[1], p[2])),
        b.z * e[2],
    ]


def _cubic(p: list, s: Any) -> Any:
    """p(s) = Σ p_i s^i for the coefficients [p0, p1, p2, p3] (Horner)."""
    return dr.fma(dr.fma(dr.fma(p[3], s, p[2]), s, p[1]), s, p[0])


def _cubic_integral(p: list, s: Any) -> Any:
    """∫₀^s p(u) du for the coefficients [p0, p1, p2, p3]."""
    return s * (p[0] + s * (p[1] * 0.5 + s * (p[2] * (1.0 / 3.0) + s * p[3] * 0.25)))


def _largest(values: list) -> Any:
    """The largest of ``values`` (Python floats or Dr.Jit arrays, lane by lane)."""
    top = values[0]
    for v in values[1:]:
        top = max(top, v) if isinstance(v, float) and isinstance(top, float) else dr.maximum(top, v)
    return top


#: The "never" distance of a DDA axis the ray does not move along [m].
_NEVER = 1e30


def _dda_axes(dq: Any) -> tuple[Any, Any, Any, Any, Any]:
    """Per axis of a 3-D DDA over cells of unit size in coordinates q = q0 + t dq: (moving up; not moving, |dq| <
    1e-12; 1/dq, _NEVER where not moving; the step ±1; the distance between crossings, _NEVER where not moving)."""
    pos = dq > 0
    tiny = dr.abs(dq) < 1e-12
    inv_dq = dr.select(tiny, _NEVER, dr.rcp(dr.select(tiny, 1.0, dq)))
    step = dr.select(pos, mi.Vector3i(1), mi.Vector3i(-1))
    return pos, tiny, inv_dq, step, dr.abs(inv_dq)


def _start_dda(q0: Any, dq: Any, t0: Any, dims: tuple) -> tuple[Any, Any, Any, Any]:
    """The start of a 3-D DDA over cells of unit size in coordinates q = q0 + (t − t0) dq: (the cell holding q0,
    clamped to ``dims``; the step ±1 per axis; the distance between crossings per axis; the next crossing per axis),
    an axis with |dq| < 1e-12 never crossed."""
    pos, tiny, inv_dq, step, t_delta = _dda_axes(dq)
    cell = mi.Vector3i(dr.clip(mi.Vector3i(dr.floor(q0)), 0, mi.Vector3i(dims[0] - 1, dims[1] - 1, dims[2] - 1)))
    t_next = dr.select(tiny, _NEVER, t0 + (mi.Vector3f(cell) + dr.select(pos, 1.0, 0.0) - q0) * inv_dq)
    return cell, step, t_delta, t_next


def _macrocell_bound(cell: Any, t_next: Any, t1: Any, dims: tuple, bounds: Any, active: Any) -> tuple[Any, Any]:
    """(where the ray leaves ``cell``, capped at ``t1``; the cell's absorption bound from the flat table
    ``bounds`` of ``dims`` cells, x fastest)."""
    t_exit = dr.minimum(dr.minimum(dr.minimum(t_next.x, t_next.y), t_next.z), t1)
    flat = (cell.z * dims[1] + cell.y) * dims[0] + cell.x
    return t_exit, dr.gather(mi.Float, bounds, mi.UInt32(flat), active)


def _dda_step(cell: Any, t_next: Any, step: Any, t_delta: Any) -> Any:
    """One step of a 3-D DDA: move ``cell`` (Vector3i, in place) across the face whose crossing ``t_next``
    (Vector3f, in place) comes first, by ``step`` (±1 per axis), and push that axis's crossing on by
    ``t_delta``.  Returns the axis crossed."""
    ax = dr.select(t_next.x <= dr.minimum(t_next.y, t_next.z), 0, dr.select(t_next.y <= t_next.z, 1, 2))
    for k in range(3):
        hit_k = ax == k
        cell[k] = dr.select(hit_k, cell[k] + step[k], cell[k])
        t_next[k] = dr.select(hit_k, t_next[k] + t_delta[k], t_next[k])
    return ax


def _next_macrocell(cell: Any, t_next: Any, step: Any, t_delta: Any, dims: tuple) -> tuple[Any, Any]:
    """:func:`_dda_step` over macrocells: (the axis crossed, whether the new cell lies inside ``dims``)."""
    ax = _dda_step(cell, t_next, step, t_delta)
    inside = (cell.x >= 0) & (cell.y >= 0) & (cell.z >= 0)
    inside &= (cell.x < dims[0]) & (cell.y < dims[1]) & (cell.z < dims[2])
    return ax, inside


def lattice_macrocell_max(g: np.ndarray, size: int) -> np.ndarray:
    """Per macrocell of ``size`` trilinear cells a side, the largest value of ``g`` (nz, ny, nx) that any of its
    cells can interpolate [unit of g], shape (nz // size + 1, ny // size + 1, nx // size + 1).

    Cell k spans grid coordinate u in [k, k + 1] (k = −1 … n − 1, values at voxel centres u = 0 … n − 1) and
    interpolates voxels k and k + 1, clamped.  Macrocell M holds cells M·size − 1 … (M + 1)·size − 2, so it reads
    voxels M·size − 1 … (M + 1)·size − 1 (clamped): 0 means no gas anywhere inside it.
    """
    out = np.asarray(g)
    for axis in range(3):
        n = out.shape[axis]
        count = n // size + 1
        # ext[j] = g[clamp(j − 1)] for j = 0 … count·size, so macrocell M reads ext[M·size … (M + 1)·size]
        idx = np.clip(np.arange(count * size + 1) - 1, 0, n - 1)
        ext = np.take(out, idx, axis=axis)
        body = np.take(ext, np.arange(count * size), axis=axis)
        new_shape = out.shape[:axis] + (count, size) + out.shape[axis + 1 :]
        block = body.reshape(new_shape).max(axis=axis + 1)
        after = np.take(ext, (np.arange(count) + 1) * size, axis=axis)
        out = np.maximum(block, after)
    return out


def _as_grid(value: Any, name: str) -> np.ndarray | float:
    if isinstance(value, (int, float)):
        return float(value)
    a = np.array(value, dtype=np.float64)
    if a.ndim == 4 and a.shape[-1] == 1:
        a = a[..., 0]
    if a.ndim != 3 or min(a.shape) < 1:
        raise ValueError(f"emissive_grid: {name} must be a scalar or a 3-D grid (nz, ny, nx); got shape {a.shape}")
    return finite_array(a, f"emissive_grid: {name}", "K" if name == "temperature" else "m^-1 or -")


def make_emissive_grid() -> type:
    """Define the ``emissive_grid`` medium class for the current Mitsuba variant."""

    class EmissiveGrid(mi.Medium):
        """``emissive_grid`` — an emitting–absorbing, non-scattering volume in local-thermodynamic equilibrium.

        The grid spans the unit cube [0, 1]³ of its local frame; ``to_world`` places it.
        Arrays are indexed ``[z, y, x]`` (Mitsuba's grid layout) with values at voxel
        centres, interpolated trilinearly and clamped at the faces.

        Parameters
        ----------
        to_world : transform      Local unit cube → world [m].  Default identity.
        geometry : str            ``box`` (the cube) or ``sphere`` (the inscribed ball/ellipsoid).
        temperature : float or tensor (nz, ny, nx)
                                  Gas temperature T [K], >= 0.
        absorption : float or tensor (nz, ny, nx)
                                  ``grey``: absorption coefficient κ [m⁻¹] (same at every λ);
                                  ``soot``: soot volume fraction f_v [-]; >= 0.
        absorption_model : str    ``grey`` (default) or ``soot``.
        soot_e_m : float          Soot absorption function E(m) [-]. Default 0.26.
        soot_alpha : float        Dispersion exponent α in κ_λ ∝ λ^(−α) [-]. Default 1 (constant E(m)).
        reference_wavelength_nm : float
                                  λ_ref where the dispersion law equals 6πE(m)f_v/λ [nm]. Default 650.
        step_voxels : float       Midpoint-rule step as a fraction of the smallest voxel edge [-]. Default 0.5.
        crop : bool               Shrink the grid to the voxels with κ > 0 (plus a one-voxel margin),
                                  which changes nothing in the result and skips empty space. Default true.
        macrocell_voxels : int    Edge of the occupancy cells used to skip empty space inside the grid
                                  [voxels]. Default 8.
        quadrature : str          The deterministic rule: ``midpoint`` (equal steps of ``step_voxels``, default)
                                  or ``cells`` (pieces cut at the trilinear cells' faces; see the module).
        cell_subdivisions : int   With ``cells``: at least this many equal sub-pieces per piece [-], 1–64.
                                  Default 1 (convergence studies raise it).
        estimator : str           ``quadrature`` (deterministic rule above, default) or ``tracking``
                                  (unbiased collision estimator with ratio tracking; see the module).
        tracking_density : float  q >= 1: tentative collisions per unit majorant optical depth [-].
                                  Default 1.
        """

        def __init__(self, props: mi.Properties) -> None:
            super().__init__(props)
            keys = props.keys()
            self.geometry = props.get("geometry", "box") if "geometry" in keys else "box"
            choice(self.geometry, "emissive_grid: geometry", _GEOMETRIES)
            self.model = props.get("absorption_model", "grey") if "absorption_model" in keys else "grey"
            choice(self.model, "emissive_grid: absorption_model", _MODELS)
            if "temperature" not in keys or "absorption" not in keys:
                raise ValueError("emissive_grid: needs both 'temperature' [K] and 'absorption' (κ [m⁻¹] or f_v [-])")
            T = _as_grid(props["temperature"], "temperature")
            g = _as_grid(props["absorption"], "absorption")
            if np.min(T) < 0:
                raise ValueError(f"emissive_grid: temperature must be >= 0 K; got min {np.min(T)!r} K")
            if np.min(g) < 0:
                what = "soot volume fraction f_v [-]" if self.model == "soot" else "absorption coefficient κ [m⁻¹]"
                raise ValueError(f"emissive_grid: {what} must be >= 0; got min {np.min(g)!r}")
            self.e_m = float(props.get("soot_e_m", 0.26)) if "soot_e_m" in keys else 0.26
            self.alpha = float(props.get("soot_alpha", 1.0)) if "soot_alpha" in keys else 1.0
            ref_nm = float(props.get("reference_wavelength_nm", 650.0)) if "reference_wavelength_nm" in keys else 650.0
            self.reference_wavelength = (
                wavelength(ref_nm, "emissive_grid: reference_wavelength_nm", "nm", band=True) * 1e-9
            )
            number(self.e_m, "emissive_grid: soot_e_m", "-", low=0.0, high=1.0, low_open=True)
            self.step_voxels = float(props.get("step_voxels", 0.5)) if "step_voxels" in keys else 0.5
            number(self.step_voxels, "emissive_grid: step_voxels", "voxel edges", low=0.0, high=4.0, low_open=True)
            self.estimator = props.get("estimator", "quadrature") if "estimator" in keys else "quadrature"
            choice(self.estimator, "emissive_grid: estimator", _ESTIMATORS)
            self.tracking_density = float(props.get("tracking_density", 1.0)) if "tracking_density" in keys else 1.0
            number(
                self.tracking_density,
                "emissive_grid: tracking_density",
                "collisions per unit majorant optical depth",
                low=1.0,
                high=1e4,
            )
            self.quadrature = props.get("quadrature", "midpoint") if "quadrature" in keys else "midpoint"
            choice(self.quadrature, "emissive_grid: quadrature", _QUADRATURES)
            sub = props.get("cell_subdivisions", 1) if "cell_subdivisions" in keys else 1
            self.cell_subdivisions = int(
                number(sub, "emissive_grid: cell_subdivisions", "sub-pieces per piece", integer=True, low=1, high=64)
            )
            crop = bool(props.get("crop", True)) if "crop" in keys else True
            to_world = props.get("to_world", mi.ScalarTransform4f()) if "to_world" in keys else mi.ScalarTransform4f()
            self.to_world_matrix = np.array(to_world.matrix, dtype=np.float64)

            self.uniform = isinstance(T, float) and isinstance(g, float)
            shape = None
            if not self.uniform:
                shape = next(a.shape for a in (T, g) if not isinstance(a, float))
                T = np.broadcast_to(T, shape) if isinstance(T, float) else T
                g = np.broadcast_to(g, shape) if isinstance(g, float) else g
                if T.shape != g.shape:
                    raise ValueError(f"emissive_grid: temperature grid {T.shape} and absorption grid {g.shape} differ")
                lo = np.zeros(3, int)
                hi = np.array(shape[::-1])  # (nx, ny, nz)
                if crop and self.geometry == "box" and np.any(g > 0):
                    nz_idx = np.nonzero(g > 0)
                    lo = np.maximum(np.array([nz_idx[2].min(), nz_idx[1].min(), nz_idx[0].min()]) - 1, 0)
                    hi = np.minimum(np.array([nz_idx[2].max(), nz_idx[1].max(), nz_idx[0].max()]) + 2, hi)
                    sl = (slice(lo[2], hi[2]), slice(lo[1], hi[1]), slice(lo[0], hi[0]))
                    T, g = T[sl], g[sl]
                full = np.array(shape[::-1], float)
                # sub-box [lo/full, hi/full] of the unit cube, re-expressed as its own unit cube
                scale = (hi - lo) / full
                offset = lo / full
                sub = np.eye(4)
                sub[:3, :3] = np.diag(scale)
                sub[:3, 3] = offset
                self.to_world_matrix = self.to_world_matrix @ sub
                data = np.stack([T, g], axis=-1).astype(np.float32)
                self.grid_shape = data.shape[:3]
                # the texture serves the midpoint rule and the tracking estimator; the cells rule gathers corners
                if self.quadrature == "midpoint" or self.estimator == "tracking":
                    self._texture = mi.Texture3f(
                        mi.TensorXf(np.ascontiguousarray(data)),
                        filter_mode=dr.FilterMode.Linear,
                        wrap_mode=dr.WrapMode.Clamp,
                    )
                if self.quadrature == "cells":  # (T, g) pairs for the corner gathers
                    self._voxels = mi.Float(np.ascontiguousarray(data).ravel())
                self._build_macrocells(g, int(props.get("macrocell_voxels", 8)) if "macrocell_voxels" in keys else 8)
                edges = np.linalg.norm(self.to_world_matrix[:3, :3], axis=0) / np.array(self.grid_shape[::-1], float)
                self.step_length = self.step_voxels * float(edges.min())
                self.temperature_range = (float(T.min()), float(T.max()))
                self.absorption_max = float(g.max())
            else:
                self.T_value, self.g_value = T, g
                self.step_length = float("inf")
                self.temperature_range = (T, T)
                self.absorption_max = g
            self._to_local = mi.Transform4f(np.linalg.inv(self.to_world_matrix).tolist())

        def _build_macrocells(self, g: np.ndarray, size: int) -> None:
            """Macrocell bounds of the rule's walk: the largest absorption value any point of a cell can interpolate;
            0 marks a cell without gas.  The midpoint rule's cells have voxel faces (:func:`macrocell_max`), the
            cells rule's lie on its trilinear cells' lattice (:func:`lattice_macrocell_max`)."""
            number(size, "emissive_grid: macrocell_voxels", "voxels", integer=True, low=1, high=64)
            if self.quadrature == "cells":
                lattice = lattice_macrocell_max(g, size).astype(np.float32)
                self._lattice_size = size
                self._lattice_dims = (lattice.shape[2], lattice.shape[1], lattice.shape[0])
                self._lattice_max = mi.Float(lattice.ravel())
                self.occupied_fraction = float(np.mean(lattice > 0))
                return
            nz, ny, nx = g.shape
            gmax = macrocell_max(g, size).astype(np.float32)
            self._cell_dims = (gmax.shape[2], gmax.shape[1], gmax.shape[0])
            self._cells_per_unit = (nx / size, ny / size, nz / size)
            self._cell_max = mi.Float(gmax.ravel())
            self.occupied_fraction = float(np.mean(gmax > 0))

        # -- spectral absorption -------------------------------------------------------
        def spectral_factor(self, wavelength: Any) -> Any:
            """κ_λ per unit grid value [m⁻¹ per unit of ``absorption``] at λ [m]."""
            if self.model == "grey":
                return 1.0
            return soot_spectral_factor(wavelength, self.e_m, self.alpha, self.reference_wavelength)

        # -- geometry ----------------------------------------------------------------------
        def segment(self, ray: Any, t_max: Any, active: Any) -> tuple[Any, Any, Any, Any, Any]:
            """(t0, t1, valid, local origin, local direction) of the ray inside the volume [m]."""
            o = self._to_local @ ray.o
            d = self._to_local @ ray.d
            if self.geometry == "box":
                inv = dr.rcp(d)
                ta = (0.0 - o) * inv
                tb = (1.0 - o) * inv
                tmin = dr.minimum(ta, tb)
                tmax = dr.maximum(ta, tb)
                t0 = dr.maximum(dr.maximum(tmin.x, tmin.y), tmin.z)
                t1 = dr.minimum(dr.minimum(tmax.x, tmax.y), tmax.z)
                ok = t1 > t0
            else:
                oc = o - 0.5
                a = dr.squared_norm(d)
                b = 2.0 * dr.dot(oc, d)
                c = dr.squared_norm(oc) - 0.25
                disc = b * b - 4.0 * a * c
                ok = disc > 0
                sq = dr.sqrt(dr.maximum(disc, 0.0))
                # numerically stable roots
                q = -0.5 * (b + dr.copysign(sq, b))
                r0 = q / a
                r1 = c / dr.select(q != 0, q, 1.0)
                t0 = dr.minimum(r0, r1)
                t1 = dr.maximum(r0, r1)
            t0 = dr.maximum(t0, 0.0)
            t1 = dr.minimum(t1, t_max)
            valid = active & ok & (t1 > t0)
            return t0, t1, valid, o, d

        # -- transfer --------------------------------------------------------------------
        def _per_wavelength(self, wavelengths: list) -> tuple:
            """(n, κ_λ factors, Planck factors, L = 0 and τ = 1 accumulators) for the wavelengths [m]."""
            n = len(wavelengths)
            factors = [self.spectral_factor(lam) for lam in wavelengths]
            planck = [drp.planck_factors(lam) for lam in wavelengths]
            return n, factors, planck, [mi.Float(0.0) for _ in range(n)], [mi.Float(1.0) for _ in range(n)]

        def march(
            self, ray: Any, t_max: Any, wavelengths: list, active: Any, sampler: Any = None
        ) -> tuple[list, list, Any]:
            """Emission and transmittance of the volume along ``ray`` up to ``t_max``.

            Returns ``(L, tau, t0)``: lists over ``wavelengths`` of the emitted radiance
            reaching the ray origin [W m⁻² sr⁻¹ m⁻¹] and of the transmittance [-], and
            the entry distance [m].  With ``estimator = "tracking"`` and a ``sampler``, L and
            tau are unbiased Monte Carlo estimates; otherwise the deterministic quadrature.
            """
            if self.estimator == "tracking" and sampler is not None and not self.uniform:
                L, tau, t0 = self._track(ray, t_max, wavelengths, active, sampler)
                return L, tau, t0
            L, tau, t0 = self._march(ray, t_max, wavelengths, active, False)[:3]
            return L, tau, t0

        def march_weighted(self, ray: Any, t_max: Any, wavelengths: list, active: Any) -> tuple[list, list, Any, list]:
            """As :meth:`march`, plus ∫ j_λ e^(−τ_λ) T ds per wavelength [W m⁻² sr⁻¹ m⁻¹ K]
            (j_λ = κ_λ B_λ(T)): divided by L it is the emission-weighted line-of-sight temperature.
            """
            return self._march(ray, t_max, wavelengths, active, True)[:4]

        def march_moments(
            self, ray: Any, t_max: Any, wavelengths: list, active: Any
        ) -> tuple[list, list, Any, list, list]:
            """As :meth:`march_weighted`, plus the first moment ∫ s j_λ e^(−τ_λ) ds per wavelength
            [W m⁻² sr⁻¹ m⁻¹ m] (s the distance along the ray from its origin, for a unit direction): divided by
            L it is the emission-weighted distance.  Each quadrature step contributes its emission at the
            mean distance of an exponentially attenuated step, s_mid − ds·ξ/12 (ξ its optical depth; the
            next term is ds·ξ³/720 <= 1.4e-6 ds); a uniform volume, the closed form t₀L + Bℓ h(κℓ)
            (:func:`pyrosynth.sim.mitsuba.drjit_physics.slab_moment_fraction`)."""
            return self._march(ray, t_max, wavelengths, active, True, True)

        def _march(
            self, ray: Any, t_max: Any, wavelengths: list, active: Any, weighted: bool, moment: bool = False
        ) -> tuple:
            """(L, tau, t0, LT, LS) by the volume's quadrature rule (``midpoint`` or ``cells``)."""
            if self.quadrature == "cells" and not self.uniform:
                return self._march_cells(ray, t_max, wavelengths, active, weighted, moment)
            return self._march_midpoint(ray, t_max, wavelengths, active, weighted, moment)

        @dr.syntax
        def _march_midpoint(
            self, ray: Any, t_max: Any, wavelengths: list, active: Any, weighted: bool, moment: bool
        ) -> tuple:
            t0, t1, valid, o, d = self.segment(ray, t_max, active)
            n, factors, planck, L, tau = self._per_wavelength(wavelengths)
            LT = [mi.Float(0.0) for _ in range(n if weighted else 0)]
            LS = [mi.Float(0.0) for _ in range(n if moment else 0)]
            f_max = _largest(factors)  # largest κ_λ per unit grid value over the wavelengths
            length = dr.select(valid, t1 - t0, 0.0)
            if self.uniform:
                for i in range(n):
                    B = drp.planck_radiance(wavelengths[i], self.T_value)
                    x = (self.g_value * factors[i]) * length
                    L[i] = B * drp.one_minus_exp_neg(x)
                    tau[i] = dr.exp(-x)
                for i in range(len(LT)):
                    LT[i] = L[i] * self.T_value
                for i in range(len(LS)):
                    B = drp.planck_radiance(wavelengths[i], self.T_value)
                    x = (self.g_value * factors[i]) * length
                    LS[i] = dr.select(valid, t0, 0.0) * L[i] + B * length * drp.slab_moment_fraction(x)
            else:
                # DDA over macrocells; march only through cells that hold absorbing gas
                scale = mi.Vector3f(self._cells_per_unit)
                q0 = dr.fma(d, t0, o) * scale
                dq = d * scale
                dims = self._cell_dims
                cell, step_i, t_delta, t_next = _start_dda(q0, dq, t0, dims)
                t = mi.Float(t0)
                depth = mi.Float(0.0)  # ∫ g ds so far (the returned τ_λ = exp(−s_λ · depth))
                trans = [mi.Float(1.0) for _ in range(n)]  # running τ_λ up to the current step
                alive = mi.Bool(valid)
                while alive:
                    # the running τ restarts from the exact exp(−s·depth) in every macrocell, so its float32
                    # rounding builds up over one cell's steps (≤ ~30) rather than the whole ray
                    for i in range(n):
                        trans[i] = dr.exp(-factors[i] * depth)
                    t_exit, g_max = _macrocell_bound(cell, t_next, t1, dims, self._cell_max, alive)
                    seg = dr.maximum(t_exit - t, 0.0)
                    # step control: at most step_length, and an optical depth <= X_SERIES per step
                    need = dr.maximum(seg / self.step_length, seg * g_max * (f_max * (1.0 / X_SERIES)))
                    steps = dr.select(alive & (g_max > 0) & (seg > 0), dr.ceil(need), 0.0)
                    n_steps = mi.UInt32(steps)
                    ds = seg / dr.maximum(steps, 1.0)
                    j = mi.UInt32(0)
                    while j < n_steps:
                        p = dr.fma(d, t + (mi.Float(j) + 0.5) * ds, o)
                        v = self._texture.eval(p)
                        x = v[1] * ds
                        inv_T = dr.rcp(dr.maximum(v[0], 1e-3))  # T → 0 gives exp → inf, B → 0 exactly
                        for i in range(n):
                            a, b = planck[i]
                            B = a * dr.rcp(dr.exp(b * inv_T) - 1.0)
                            # the step's optical depth xi <= X_SERIES (step control): its absorptance
                            # 1 − e^(−xi) is the series, its transmittance 1 minus that (no exponential)
                            xi = factors[i] * x
                            absorbed = drp.one_minus_exp_neg_series(xi)
                            dL = B * trans[i] * absorbed
                            trans[i] *= 1.0 - absorbed
                            L[i] += dL
                            if weighted:
                                LT[i] += dL * v[0]
                            if moment:  # the step's emission at its attenuated mean distance
                                s_mean = t + (mi.Float(j) + 0.5) * ds - ds * xi * (1.0 / 12.0)
                                LS[i] += dL * s_mean
                        depth += x
                        j += 1
                    # advance to the next macrocell along the axis whose boundary comes first
                    _, inside = _next_macrocell(cell, t_next, step_i, t_delta, dims)
                    t = t_exit
                    alive &= (t < t1) & inside
                tau = [dr.exp(-f * depth) for f in factors]
            return L, tau, dr.select(valid, t0, dr.inf), LT, LS

        @dr.syntax
        def _march_cells(
            self, ray: Any, t_max: Any, wavelengths: list, active: Any, weighted: bool, moment: bool
        ) -> tuple:
            """:meth:`_march` with ``quadrature = "cells"``: the ray is cut where it crosses the planes of voxel
            centres, so that on each piece κ and T are the cubics of one trilinear cell; the optical depth is
            integrated exactly (the cubic's antiderivative) and the emission by four-point Gauss–Legendre; see the
            module for the sub-pieces."""
            t0, _, valid, _, _ = self.segment(ray, t_max, active)
            # the march starts from the entry point, moved to in world space, and the chord is found again from
            # there: from a camera far from the grid (in units of the box) the local origin's float32 rounding,
            # ~|o|·2⁻²⁴ across the ray, would move every position by up to ~1e-4 voxel at the presets' distances (a
            # first-order error in g and T), and t₁ − t₀ would lose ~ulp(t₁) of the chord; the entry point's own
            # rounding is relative to the box's scale, and an error along the ray moves nothing
            t_shift = dr.select(valid, t0, 0.0)
            entry = mi.Ray3f(ray)
            entry.o = dr.fma(ray.d, t_shift, ray.o)
            t0, t1, valid, o, d = self.segment(entry, t_max - t_shift, valid)
            n, factors, planck, L, tau = self._per_wavelength(wavelengths)
            LT = [mi.Float(0.0) for _ in range(n if weighted else 0)]
            LS = [mi.Float(0.0) for _ in range(n if moment else 0)]
            f_max = _largest(factors)  # largest κ_λ per unit grid value over the wavelengths
            b_max = _largest([pf[1] for pf in planck])  # the largest c₂/λ
            # the trilinear cells: grid coordinates u = p n − 1/2, cell k spanning u in [k, k + 1] (k = −1 … n − 1;
            # the half cells at the faces are clamped, their two corners the same voxel)
            nx, ny, nz = (int(v) for v in self.grid_shape[::-1])
            shape = mi.Vector3f(float(nx), float(ny), float(nz))
            u_o = o * shape - 0.5
            du = d * shape
            upos, utiny, inv_du, k_step, t_cell_delta = _dda_axes(du)
            # macrocells on the cells' lattice (:func:`lattice_macrocell_max`): macrocell M spans u in
            # [M S − 1, (M + 1) S − 1], so its faces are faces of cells and no piece is cut twice
            size = float(self._lattice_size)
            q0 = (dr.fma(du, t0, u_o) + 1.0) * (1.0 / size)
            dq = du * (1.0 / size)
            dims = self._lattice_dims
            cell, step_i, t_delta, t_next = _start_dda(q0, dq, t0, dims)
            entered = mi.Int32(-1)  # the axis whose face the ray last crossed into a macrocell (−1: the box's)
            top = mi.Vector3i(nx - 1, ny - 1, nz - 1)
            t = mi.Float(t0)
            depth = mi.Float(0.0)  # ∫ g ds so far
            trans = [mi.Float(1.0) for _ in range(n)]
            alive = mi.Bool(valid)
            while alive:
                for i in range(n):
                    trans[i] = dr.exp(-factors[i] * depth)
                t_exit, g_max = _macrocell_bound(cell, t_next, t1, dims, self._lattice_max, alive)
                busy = alive & (g_max > 0) & (t_exit > t)
                # DDA over the trilinear cells of this macrocell's stretch [t, t_exit]: it starts on a face of
                # voxels (u half-integer) and each piece ends where the ray meets the next plane of voxel centres
                t_c = mi.Float(t)
                k = mi.Vector3i(dr.floor(dr.fma(du, t_c, u_o)))
                # on the face just crossed u is an integer: the first cell is known, not rounded
                first = dr.select(upos, cell * self._lattice_size - 1, (cell + 1) * self._lattice_size - 2)
                for kk in range(3):
                    k[kk] = dr.select(entered == kk, first[kk], k[kk])
                t_cell = dr.select(utiny, _NEVER, (mi.Vector3f(k) + dr.select(upos, 1.0, 0.0) - u_o) * inv_du)
                while busy:
                    t_end = dr.minimum(dr.minimum(dr.minimum(t_cell.x, t_cell.y), t_cell.z), t_exit)
                    length = dr.maximum(t_end - t_c, 0.0)
                    lo = dr.clip(k, 0, top)
                    hi = dr.clip(k + 1, 0, top)
                    # weights along the piece: w(s) = a + b s, s from the piece's start
                    a = dr.fma(du, t_c, u_o) - mi.Vector3f(k)
                    corners = []
                    for cz in (lo.z, hi.z):
                        for cy in (lo.y, hi.y):
                            for cx in (lo.x, hi.x):
                                idx = mi.UInt32((cz * ny + cy) * nx + cx)
                                corners.append(dr.gather(mi.Vector2f, self._voxels, idx, busy))
                    T_poly = _trilinear_cubic([c[0] for c in corners], a, du)
                    g_poly = _trilinear_cubic([c[1] for c in corners], a, du)
                    D_end = _cubic_integral(g_poly, length)
                    # sub-pieces: each holds at most X_SERIES of optical depth at every wavelength (the corners bound
                    # g, so length·g_top bounds any sub-piece's ∫g whatever the cubic's shape), and ln B_λ changes by
                    # at most about CELL_LOG_PLANCK over each: (c₂/λ) ∫|T'|/T² ds, estimated as
                    # (c₂/λ) ℓ max|T'| / (T_min T_max) with max|T'| and the range bounded from the cubic (exact for
                    # a linear T); T_min is kept >= T_max/2, where B is already e^(−c₂/(λ T_max)) times smaller
                    g_top = corners[0][1]
                    for c in corners[1:]:
                        g_top = dr.maximum(g_top, c[1])
                    T_var = length * (
                        dr.abs(T_poly[1]) + length * (dr.abs(T_poly[2]) + length * dr.abs(T_poly[3]))
                    )  # >= |T(s) − T(0)| on the piece
                    T_top = T_poly[0] + T_var
                    T_bot = dr.maximum(T_poly[0] - T_var, 0.5 * T_top)
                    slope = dr.abs(T_poly[1]) + length * (2.0 * dr.abs(T_poly[2]) + 3.0 * length * dr.abs(T_poly[3]))
                    spread = (length * slope) * dr.rcp(dr.maximum(T_bot * T_top, 1.0)) * (b_max / CELL_LOG_PLANCK)
                    need = dr.maximum(length * g_top * (f_max * (1.0 / X_SERIES)), float(self.cell_subdivisions))
                    need = dr.maximum(need, spread)
                    # a cell whose eight corners hold no gas interpolates none: no sub-piece (exact, and most
                    # of an occupied macrocell around a thin flame sheet)
                    m = dr.select(busy & (length > 0) & (g_top > 0), dr.ceil(need), 0.0)
                    h = length / dr.maximum(m, 1.0)
                    j = mi.UInt32(0)
                    n_sub = mi.UInt32(m)
                    D_a = mi.Float(0.0)  # ∫ g from the piece's start to the sub-piece's start
                    while j < n_sub:
                        s_a = mi.Float(j) * h
                        s_b = s_a + h
                        D_b = _cubic_integral(g_poly, s_b)
                        # τ_λ κ_λ/g c₁/λ⁵ at the sub-piece's start: each node multiplies in g, the Planck
                        # denominator and its own attenuation
                        amp = [trans[i] * (factors[i] * planck[i][0]) for i in range(n)]
                        for node, weight in _GAUSS4:
                            s = dr.fma(h, node, s_a)
                            g_s = _cubic(g_poly, s)
                            T_s = _cubic(T_poly, s)
                            D_s = _cubic_integral(g_poly, s)
                            w = (weight * h) * g_s
                            inv_T = dr.rcp(dr.maximum(T_s, 1e-3))
                            x = D_s - D_a
                            for i in range(n):
                                att = drp.exp_neg_series(factors[i] * x)  # <= X_SERIES
                                dL = (amp[i] * w) * dr.rcp(dr.exp(planck[i][1] * inv_T) - 1.0) * att
                                L[i] += dL
                                if weighted:
                                    LT[i] += dL * T_s
                                if moment:
                                    LS[i] += dL * (t_c + s)
                        for i in range(n):
                            trans[i] *= 1.0 - drp.one_minus_exp_neg_series(factors[i] * (D_b - D_a))
                        D_a = D_b
                        j += 1
                    depth += dr.select(busy, D_end, 0.0)
                    t_c = dr.maximum(t_end, t_c)
                    _dda_step(k, t_cell, k_step, t_cell_delta)
                    busy &= t_c < t_exit
                # advance to the next macrocell
                ax, inside = _next_macrocell(cell, t_next, step_i, t_delta, dims)
                entered = mi.Int32(ax)
                t = t_exit
                alive &= (t < t1) & inside
            tau = [dr.exp(-f * depth) for f in factors]
            for i in range(len(LS)):  # the first moment about the ray's own origin
                LS[i] += t_shift * L[i]
            return L, tau, dr.select(valid, t0 + t_shift, dr.inf), LT, LS

        @dr.syntax
        def _track(self, ray: Any, t_max: Any, wavelengths: list, active: Any, sampler: Any) -> tuple:
            t0, t1, valid, o, d = self.segment(ray, t_max, active)
            n, factors, planck, L, tau = self._per_wavelength(wavelengths)
            f_max = _largest(factors)  # largest κ_λ per unit grid value over the wavelengths
            # majorant [m⁻¹]: trilinear interpolation never exceeds the largest voxel value
            sigma = mi.Float(f_max) * (self.tracking_density * self.absorption_max)
            inv_sigma = dr.rcp(dr.maximum(sigma, 1e-30))
            t = mi.Float(t0)
            alive = mi.Bool(valid & (sigma > 0))
            while alive:
                u = sampler.next_1d(alive)
                t = t - dr.log(1.0 - u) * inv_sigma
                alive &= t < t1
                v = self._texture.eval(dr.fma(d, t, o), alive)
                inv_T = dr.rcp(dr.maximum(v[0], 1e-3))
                g = dr.select(alive, v[1] * inv_sigma, 0.0)
                for i in range(n):
                    a, b = planck[i]
                    r = factors[i] * g  # κ_λ / σ̄ <= 1
                    L[i] += tau[i] * r * (a * dr.rcp(dr.exp(b * inv_T) - 1.0))
                    tau[i] *= 1.0 - r
            return L, tau, dr.select(valid, t0, dr.inf)

        # -- Mitsuba medium interface -------------------------------------------------------
        # No shape ever holds this medium, but Mitsuba's volumetric integrators dispatch over
        # every registered medium instance, so the interface must exist: an empty medium.
        def intersect_aabb(self, ray: Any) -> tuple[Any, Any, Any]:
            return mi.Bool(False), mi.Float(dr.inf), mi.Float(-dr.inf)

        def get_majorant(self, mei: Any, active: Any = True) -> Any:
            return mi.UnpolarizedSpectrum(0.0)

        def get_scattering_coefficients(self, mei: Any, active: Any = True) -> tuple[Any, Any, Any]:
            zero = mi.UnpolarizedSpectrum(0.0)
            return zero, zero, zero

        def to_string(self) -> str:
            return f"EmissiveGrid[geometry={self.geometry}, model={self.model}, uniform={self.uniform}]"

        def traverse(self, callback: Any) -> None:
            pass

        def parameters_changed(self, keys: Any = None) -> None:
            pass

    return EmissiveGrid
