"""Tomography solvers against exact solutions of small systems.

Oracles: a consistent full-rank system (every solver returns its x exactly); the Tikhonov normal equations
solved densely (numpy); Lawson & Hanson's active-set NNLS (``scipy.optimize.nnls``, an independent algorithm)
and the Karush–Kuhn–Tucker conditions; total-variation denoising of a two-level step, whose solution is known in
closed form (each level moves towards the other by λ/n of its length n).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize import nnls as nnls_active_set

from pyrosynth.recon.tomography_solvers import SOLVERS, solve


def _system(rows=80, cols=30, density=0.3, rng=0):
    g = np.random.default_rng(rng)
    A = sp.random(rows, cols, density=density, random_state=g, format="csr") * 1e-3  # path lengths ~ mm [m]
    A = A + sp.eye(rows, cols, format="csr") * 1e-3  # full column rank
    return A.tocsr(), g


def test_registry_names_and_options():
    assert SOLVERS.names() == ("lsqr", "damped_lsqr", "nnls", "tv")
    A, _ = _system()
    with pytest.raises(ValueError, match="unknown tomography solver"):
        solve(A, np.ones(80), solver="art")
    with pytest.raises(ValueError, match="no option"):
        solve(A, np.ones(80), solver="lsqr", damp=1.0)
    with pytest.raises(ValueError, match="one entry per row"):
        solve(A, np.ones(79), solver="lsqr")


@pytest.mark.parametrize(
    ("solver", "option", "value"),
    [
        ("nnls", "max_iter", -5),  # range(-5) is empty: x = 0 silently
        ("nnls", "max_iter", 2.5),
        ("nnls", "max_iter", "abc"),
        ("nnls", "tol", 0.0),
        ("nnls", "lipschitz", -1.0),
        ("lsqr", "iter_lim", 0),
        ("damped_lsqr", "damp", -0.1),
        ("damped_lsqr", "atol", float("nan")),
        ("tv", "lam", -1e-3),
        ("tv", "niter_outer", 0),
    ],
)
def test_numeric_options_out_of_range_are_refused_naming_option_and_value(solver, option, value):
    A, _ = _system()
    with pytest.raises(ValueError, match=rf"option {option} must be .*; got {re.escape(repr(value))}$"):
        solve(A, np.ones(80), solver=solver, **{option: value})


@pytest.mark.parametrize(
    ("solver", "options"),
    [
        ("lsqr", {"atol": 1e-14, "btol": 1e-14}),
        ("damped_lsqr", {"damp": 0.0, "atol": 1e-14, "btol": 1e-14}),
        ("nnls", {"method": "lsq_linear", "tol": 1e-10}),
        ("nnls", {"method": "projected", "max_iter": 20000, "tol": 1e-13}),
    ],
)
def test_well_posed_system_is_solved_exactly(solver, options):
    A, g = _system()
    x = g.uniform(1e5, 1e6, 30)  # emission [W m^-3 sr^-1]
    got = solve(A, A @ x, solver=solver, **options)
    np.testing.assert_allclose(got, x, rtol=1e-7)  # iterative solvers' stopping tolerance, condition ~10


def test_damped_lsqr_equals_the_tikhonov_normal_equations():
    A, g = _system(rows=40, cols=60, rng=1)  # under-determined: damping makes it unique
    b = g.uniform(0, 1, 40)
    c = np.sqrt((A.multiply(A)).sum(axis=0).max())
    for damp in (1e-3, 1e-1):
        Ad = A.toarray()
        ref = np.linalg.solve(Ad.T @ Ad + (damp * c) ** 2 * np.eye(60), Ad.T @ b)
        got = solve(A, b, solver="damped_lsqr", damp=damp, atol=1e-15, btol=1e-15, iter_lim=10000)
        np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-9 * np.abs(ref).max())


@pytest.mark.parametrize("method", ["lsq_linear", "projected"])
def test_nnls_with_active_bounds_equals_active_set_nnls_and_meets_kkt(method):
    A, g = _system(rows=50, cols=40, density=0.4, rng=2)
    x = g.uniform(-1, 1, 40)  # half the unconstrained solution negative: the bound is active
    b = A @ x + g.normal(0, 1e-5, 50)
    ref, _ = nnls_active_set(A.toarray(), b)
    opts = {"method": method, "tol": 1e-14, "max_iter": 200000 if method == "projected" else 2000}
    got = solve(A, b, solver="nnls", **opts)
    assert np.all(got >= 0)
    assert np.sum(ref == 0) >= 5
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-6 * np.abs(ref).max())  # stopping tolerance
    grad = A.T @ (A @ got - b)  # KKT: gradient >= 0 where x = 0, = 0 where x > 0
    scale = np.abs(A.T @ b).max()
    assert np.all(grad[got == 0] >= -1e-6 * scale)
    assert np.all(np.abs(grad[got > 1e-6 * got.max()]) <= 1e-6 * scale)
    unconstrained = solve(A, b, solver="lsqr", atol=1e-14, btol=1e-14)
    assert np.min(unconstrained) < 0


@pytest.mark.parametrize("shape", [None, (32, 2, 3)])
def test_tv_denoises_a_step_as_the_closed_form(shape):
    """A = I, b a step of two levels along the first axis (constant across the others, ``shape``): anisotropic TV
    separates into identical 1-D problems, each level moving by λ/n towards the other (n its length)."""
    pytest.importorskip("pylops")
    n1, n2, high, low = 12, 20, 3.0, 1.0
    step = np.r_[np.full(n1, high), np.full(n2, low)]
    b = step if shape is None else np.repeat(step, 6)
    lam = 0.02
    got = solve(
        sp.eye(b.size, format="csr"),
        b,
        solver="tv",
        shape=shape,
        lam=lam,
        niter_outer=150,
        niter_inner=1,
        lsqr_iter=20,
        split=3.0,
    )
    lam_abs = lam * np.linalg.norm(b)  # the solver's λ is relative to c² ‖b‖ (c = 1 here)
    ref = np.r_[np.full(n1, high - lam_abs / n1), np.full(n2, low + lam_abs / n2)]
    ref = ref if shape is None else np.repeat(ref, 6)
    np.testing.assert_allclose(got, ref, atol=1e-5 * (high - low))  # split Bregman after 150 outer iterations


def test_lipschitz_constant_bounds_the_largest_singular_value():
    from pyrosynth.recon.tomography_solvers import lipschitz_constant

    for rng in range(3):
        A, _ = _system(rows=120, cols=50, rng=rng)
        true = np.linalg.norm(A.toarray(), 2) ** 2  # dense SVD (LAPACK)
        L = lipschitz_constant(A)
        assert true <= L <= 1.05 * true * (1 + 1e-9)  # a step 1/L never exceeds 1/‖A‖², at most 5 % shorter
    A, g = _system()
    x = g.uniform(1e5, 1e6, 30)
    got = solve(A, A @ x, solver="nnls", lipschitz=lipschitz_constant(A), max_iter=20000, tol=1e-13)
    np.testing.assert_allclose(got, x, rtol=1e-7)


def test_projected_nnls_iterates_a_float32_matrix_in_float32():
    A, g = _system(rows=120, cols=50, rng=5)
    x = g.uniform(1e5, 1e6, 50)
    b = A @ x
    opts = {"max_iter": 20000, "tol": 1e-12}
    got32 = solve(A.astype(np.float32), b, solver="nnls", **opts)
    got64 = solve(A, b, solver="nnls", **opts)
    assert got32.dtype == np.float64
    np.testing.assert_allclose(got64, x, rtol=1e-7)
    np.testing.assert_allclose(got32, x, rtol=1e-4)  # float32 products (6e-8) amplified by the conditioning


def test_check_solver_refuses_before_any_matrix_exists():
    from pyrosynth.recon.tomography_solvers import check_solver

    assert check_solver("nnls", {"max_iter": 10}).name == "nnls"
    with pytest.raises(ValueError, match="no option"):
        check_solver("nnls", {"max_iterr": 10})
    with pytest.raises(ValueError, match=r"option lam must be a finite number >= 0 \[-\]; got -1"):
        check_solver("tv", {"lam": -1})
    with pytest.raises(ValueError, match="unknown tomography solver"):
        check_solver("art", {})
    with pytest.raises(
        ValueError, match=r"option shape must be a sequence of integers >= 1 \(nz, ny, nx\) \[voxels\]; got 1"
    ):
        check_solver("tv", {"shape": 1})  # from the command line: an int, not the grid's (nz, ny, nx)
    assert check_solver("tv", {"shape": (4, 3, 2)}).name == "tv"
