"""Solvers of the tomography system A x = b (eq. 23 of the calibration paper), by name.

All work on a ``scipy.sparse`` matrix A (n_rows, n_voxels) [m] and the rows' band radiances b [W m⁻² sr⁻¹] and
return the band emission x [W m⁻³ sr⁻¹] per voxel, on the CPU.

=============== ================================================================ ================================
name            minimises                                                        how
=============== ================================================================ ================================
``lsqr``        ‖A x − b‖²                                                       ``scipy.sparse.linalg.lsqr``
                                                                                 (the paper); x may be < 0
``damped_lsqr`` ‖A x − b‖² + damp² ‖x‖²  (Tikhonov)                              ``lsqr(damp=...)``
``nnls``        ‖A x − b‖², x >= 0                                               ``scipy.optimize.lsq_linear``
                                                                                 (trf + lsmr), or ``method=
                                                                                 "projected"``: FISTA with the
                                                                                 projection on x >= 0
``tv``          ½‖A x − b‖² + λ Σ_axes ‖D_axis x‖₁  (anisotropic total variation) PyLops split Bregman (the
                                                                                 optional extra ``tomo``)
=============== ================================================================ ================================

Each solver works on b/‖b‖ with the columns of A left as they are (path lengths [m]), so its tolerances are
relative; the result is scaled back.  ``damp`` and ``lam`` are relative to the scale of the problem (``damp`` ×
the largest column norm c of A; ``lam`` × c² ‖b‖): the same options suit a 1 mm and a 10 mm voxel, a dim and a
bright flame.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import lsq_linear

from pyrosynth.recon._checks import ReadOnlyMapping, finite_array
from pyrosynth.recon.registry import Registry, active

__all__ = [
    "SolverInfo",
    "SOLVERS",
    "solve",
    "check_solver",
    "lsqr_solve",
    "damped_lsqr_solve",
    "nnls_solve",
    "tv_solve",
    "lipschitz_constant",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class SolverInfo:
    """A registered tomography solver.

    Parameters
    ----------
    name : str           Registry name (``solver="nnls"``).
    function : callable  ``function(A, b, **options) -> x`` (n_voxels,) [W m⁻³ sr⁻¹].
    summary : str        One line on what it minimises.
    reference : str      Paper / library.
    nonnegative : bool   Its solution is >= 0 by construction.
    options : mapping    Option names and their defaults.
    """

    name: str
    function: Callable[..., Any]
    summary: str
    reference: str
    nonnegative: bool = False
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "options", ReadOnlyMapping(dict(self.options)))


def _system(A: Any, b: ArrayLike, keep_float32: bool = False) -> tuple[sp.csr_matrix, NDArray[np.float64], float]:
    if not sp.issparse(A):
        raise TypeError(f"A must be a scipy.sparse matrix; got {type(A).__name__}")
    # one cast up front: a float32 matrix would be upcast in every product with a float64 vector
    keep = keep_float32 and A.dtype == np.float32
    A = sp.csr_matrix(A, dtype=np.float32 if keep else np.float64)
    y = finite_array(b, "b (band radiance per row)", "W m^-2 sr^-1").reshape(-1)
    if y.shape != (A.shape[0],):
        raise ValueError(f"b must have one entry per row of A ({A.shape[0]}); got shape {y.shape}")
    scale = float(np.linalg.norm(y))
    return A, y / scale if scale > 0 else y, scale if scale > 0 else 1.0


def _column_scale(A: sp.csr_matrix) -> float:
    """The largest column norm of A [m] (the scale ``damp`` and ``lam`` are relative to)."""
    sq = np.asarray(A.multiply(A).sum(axis=0)).reshape(-1)
    return float(np.sqrt(sq.max())) if sq.size and sq.max() > 0 else 1.0


def lsqr_solve(A: Any, b: ArrayLike, *, atol: float = 1e-8, btol: float = 1e-8, iter_lim: int | None = None):
    """Unconstrained least squares by LSQR (Paige & Saunders 1982; the calibration paper's solver)."""
    A, y, s = _system(A, b)
    x = spla.lsqr(A, y, atol=atol, btol=btol, iter_lim=iter_lim)[0]
    return np.asarray(x, float) * s


def damped_lsqr_solve(
    A: Any, b: ArrayLike, *, damp: float = 1e-2, atol: float = 1e-8, btol: float = 1e-8, iter_lim: int | None = None
):
    """Tikhonov: min ‖A x − b‖² + (damp·c)² ‖x‖², c = the largest column norm of A [m]; LSQR's ``damp``."""
    A, y, s = _system(A, b)
    d = float(damp) * _column_scale(A)
    x = spla.lsqr(A, y, damp=d, atol=atol, btol=btol, iter_lim=iter_lim)[0]
    return np.asarray(x, float) * s


def lipschitz_constant(A: Any, iterations: int = 30) -> float:
    """‖A‖₂² [m²] estimated for a gradient step: power iteration on AᵀA from the vector of ones (deterministic;
    for a non-negative A it starts near the Perron vector, so it converges in a few steps) × 1.05, capped by the
    upper bound ‖A‖₁‖A‖_∞ (largest column sum × largest row sum of |A|)."""
    A = sp.csr_matrix(A)
    if A.dtype not in (np.float32, np.float64):
        A = A.astype(np.float64)
    absA = abs(A)
    col, row = np.asarray(absA.sum(axis=0)).ravel(), np.asarray(absA.sum(axis=1)).ravel()
    bound = float(col.max(initial=0.0)) * float(row.max(initial=0.0))
    v = np.full(A.shape[1], 1.0 / np.sqrt(max(A.shape[1], 1)), A.dtype)
    est = 0.0
    for _ in range(int(iterations)):
        w = A.T @ (A @ v)
        est = float(np.linalg.norm(w))
        if est == 0.0:
            return 1.0 if bound == 0.0 else bound
        v = w / est
    return min(1.05 * est, bound) if bound > 0 else 1.05 * est


def _fista_nonnegative(
    A: sp.csr_matrix, y: NDArray, *, max_iter: int, tol: float, lipschitz: float | None
) -> NDArray[np.float64]:
    """min ‖A x − y‖², x >= 0 by accelerated projected gradient (Beck & Teboulle 2009), step 1/‖A‖₂²."""
    At = A.T.tocsr()
    L = lipschitz_constant(A) if lipschitz is None else float(lipschitz)
    y = y.astype(A.dtype)  # a float32 A iterates in float32 (half the memory traffic; 6e-8 relative per product)
    x = np.zeros(A.shape[1], A.dtype)
    z, t = x.copy(), 1.0
    for _ in range(max_iter):
        g = At @ (A @ z - y)
        x_new = np.maximum(z - g / L, 0.0)
        t_new = 0.5 * (1.0 + float(np.sqrt(1.0 + 4.0 * t * t)))
        z = x_new + ((t - 1.0) / t_new) * (x_new - x)
        step = float(np.linalg.norm(x_new - x))
        x, t = x_new, t_new
        if step <= tol * max(float(np.linalg.norm(x)), 1e-300):
            break
    return x.astype(np.float64)


def nnls_solve(
    A: Any,
    b: ArrayLike,
    *,
    method: str = "projected",
    tol: float = 1e-6,
    max_iter: int | None = None,
    lipschitz: float | None = None,
):
    """Non-negative least squares min ‖A x − b‖², x >= 0.

    ``method="projected"`` (default): FISTA with the projection on x >= 0, stopped when a step changes x by less
    than ``tol`` relative or after ``max_iter`` (default 2000) iterations — on a 4000-row plenoptic system it
    reaches a lower residual in 0.5 s than ``lsq_linear`` does in 55 s;
    ``method="lsq_linear"``: ``scipy.optimize.lsq_linear(bounds=(0, inf), method="trf", lsq_solver="lsmr")`` with
    ``tol`` (exact on small systems, slow on large ones: each of its iterations runs LSMR to convergence).
    ``lipschitz``: ‖A‖₂² [m²] for the projected step (default :func:`lipschitz_constant`; pass it to reuse one
    estimate over several solves with the same A and b scaled alike — note b is scaled by 1/‖b‖, A is not).
    """
    A, y, s = _system(A, b, keep_float32=method == "projected")
    if method == "lsq_linear":
        res = lsq_linear(A, y, bounds=(0.0, np.inf), method="trf", lsq_solver="lsmr", tol=tol, max_iter=max_iter)
        x = np.maximum(res.x, 0.0)
    elif method == "projected":
        x = _fista_nonnegative(A, y, max_iter=2000 if max_iter is None else int(max_iter), tol=tol, lipschitz=lipschitz)
    else:
        raise ValueError(f"nnls method must be 'lsq_linear' or 'projected'; got {method!r}")
    return np.asarray(x, float) * s


def tv_solve(
    A: Any,
    b: ArrayLike,
    *,
    shape: tuple[int, ...] | None = None,
    lam: float = 1e-3,
    split: float = 1.0,
    niter_outer: int = 50,
    niter_inner: int = 5,
    lsqr_iter: int = 50,
):
    """Anisotropic total variation: min ½‖A x − b‖² + λ Σ_axes ‖D_axis x‖₁ by split Bregman (PyLops).

    ``shape`` is the grid's (nz, ny, nx) (default: a 1-D signal); D_axis are forward differences (no edge term);
    λ = ``lam`` × c² × ‖b‖, c the largest column norm of A (λ is ``lam`` c² on b/‖b‖: ``lam`` does not depend
    on the units of A or b);
    ``split`` × c² weighs the splitting terms (convergence speed only).  Needs PyLops (``pyrosynth[tomo]``).
    """
    try:
        import pylops
        from pylops.optimization.sparsity import splitbregman
    except ImportError:  # pragma: no cover - the extra is installed in CI
        raise ImportError("solver 'tv' needs PyLops: pip install 'pyrosynth[tomo]' (pylops>=2.2,<3)") from None
    A, y, s = _system(A, b)
    dims = (A.shape[1],) if shape is None else tuple(int(n) for n in shape)
    if int(np.prod(dims)) != A.shape[1]:
        raise ValueError(f"tv: shape {dims} has {int(np.prod(dims))} voxels; A has {A.shape[1]} columns")
    c2 = _column_scale(A) ** 2
    regs = [
        pylops.FirstDerivative(dims, axis=a, kind="forward", edge=False, dtype="float64")
        for a in range(len(dims))
        if dims[a] > 1
    ]
    # PyLops minimises mu/2 ‖y − Op x‖² + Σ ε_i² ‖R_i x‖₁ (its SplitBregman notes): mu = 1, ε_i = √λ
    x = splitbregman(
        pylops.MatrixMult(A, dtype="float64"),
        y,
        regs,
        x0=np.zeros(A.shape[1]),
        niter_outer=int(niter_outer),
        niter_inner=int(niter_inner),
        mu=1.0,
        epsRL1s=[float(np.sqrt(float(lam) * c2))] * len(regs),
        lambdaRL1s=[float(split) * c2] * len(regs),
        tol=0.0,
        kwargs_solver={"iter_lim": int(lsqr_iter), "atol": 1e-12, "btol": 1e-12},
    )[0]
    return np.asarray(x, float).reshape(-1) * s


#: The tomography solvers (``solve(A, b, solver=name)``).
SOLVERS = Registry(
    "tomography solver",
    {
        "lsqr": SolverInfo(
            name="lsqr",
            function=lsqr_solve,
            summary="unconstrained least squares (LSQR); negative emission possible",
            reference="calibration paper (Sun et al. 2016) eq. 23 solved by LSQR; Paige & Saunders 1982",
            options={"atol": 1e-8, "btol": 1e-8, "iter_lim": None},
        ),
        "damped_lsqr": SolverInfo(
            name="damped_lsqr",
            function=damped_lsqr_solve,
            summary="Tikhonov-damped least squares (LSQR's damp, relative to A's largest column norm)",
            reference="Tikhonov 1963; scipy.sparse.linalg.lsqr(damp)",
            options={"damp": 1e-2, "atol": 1e-8, "btol": 1e-8, "iter_lim": None},
        ),
        "nnls": SolverInfo(
            name="nnls",
            function=nnls_solve,
            summary="non-negative least squares (projected FISTA, or lsq_linear trf+lsmr)",
            reference="scipy.optimize.lsq_linear; Beck & Teboulle 2009",
            nonnegative=True,
            options={"method": "projected", "tol": 1e-6, "max_iter": None, "lipschitz": None},
        ),
        "tv": SolverInfo(
            name="tv",
            function=tv_solve,
            summary="anisotropic total variation by split Bregman (PyLops, optional extra 'tomo')",
            reference="Goldstein & Osher 2009; pylops.optimization.sparsity.splitbregman",
            options={"shape": None, "lam": 1e-3, "split": 1.0, "niter_outer": 50, "niter_inner": 5, "lsqr_iter": 50},
        ),
    },
)


def solve(A: Any, b: ArrayLike, *, solver: str = "nnls", registry: Registry | None = None, **options: Any):
    """Band emission x (n_voxels,) [W m⁻³ sr⁻¹] of A x = b by solver ``solver`` (ValueError for an unknown name or
    option; ``registry`` defaults to the solvers in use, :func:`pyrosynth.recon.registry.active`, so a solver from
    outside the package joins through :mod:`pyrosynth.validation.plugins`)."""
    info = check_solver(solver, options, registry=registry)
    return info.function(A, b, **options)


def check_solver(solver: str, options: Mapping[str, Any], *, registry: Registry | None = None) -> SolverInfo:
    """The :class:`SolverInfo` of ``solver`` after checking its options (ValueError, one line, for an unknown name
    or option or a built-in solver's numeric option out of range) — cheap, so a caller can check before building A."""
    registry = active(SOLVERS) if registry is None else registry
    info = registry[solver]
    registry.check_options(solver, dict(options))
    if info.function in _BUILTIN:
        _check_values(solver, options)
    return info


#: The built-in solvers' numeric options: (kind, unit); "count" = an integer >= 1 (or None: the default),
#: "positive" = a finite number > 0, "nonnegative" = a finite number >= 0.
_NUMERIC_OPTIONS: dict[str, tuple[str, str]] = {
    "max_iter": ("count", "iterations"),
    "iter_lim": ("count", "iterations"),
    "niter_outer": ("count", "iterations"),
    "niter_inner": ("count", "iterations"),
    "lsqr_iter": ("count", "iterations"),
    "tol": ("positive", "-"),
    "atol": ("nonnegative", "-"),
    "btol": ("nonnegative", "-"),
    "lipschitz": ("positive", "m^2"),
    "damp": ("nonnegative", "-"),
    "lam": ("nonnegative", "-"),
    "split": ("positive", "-"),
}

_BUILTIN = (lsqr_solve, damped_lsqr_solve, nnls_solve, tv_solve)


def _check_values(solver: str, options: Mapping[str, Any]) -> None:
    """ValueError (one line: solver, option, value, unit) for a built-in solver's numeric option out of range
    (e.g. ``max_iter=-5`` would return x = 0 silently)."""
    for key, value in options.items():
        if key == "shape" and value is not None:  # tv's grid shape (nz, ny, nx): the caller's grid, never a number
            dims = list(value) if isinstance(value, (tuple, list, np.ndarray)) else None
            if not dims or not all(
                isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 1 for n in dims
            ):
                raise ValueError(
                    f"tomography solver {solver!r}: option shape must be a sequence of integers >= 1 (nz, ny, nx) "
                    f"[voxels]; got {value!r}"
                )
            continue
        if key not in _NUMERIC_OPTIONS or value is None:
            continue
        kind, unit = _NUMERIC_OPTIONS[key]
        if kind == "count":
            ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 1
            need = "an integer >= 1"
        else:
            ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
            ok = ok and bool(np.isfinite(value)) and (value > 0 if kind == "positive" else value >= 0)
            need = "a finite number > 0" if kind == "positive" else "a finite number >= 0"
        if not ok:
            raise ValueError(f"tomography solver {solver!r}: option {key} must be {need} [{unit}]; got {value!r}")
