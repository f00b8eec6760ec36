"""Importing Mitsuba the way this project needs it: libLLVM 19, a variant, our plugins.

Dr.Jit 1.5's LLVM backend crashes with Debian's libLLVM 14/15 ("Cannot select
fmaximum"); it must load libLLVM 19.  :func:`use_variant` points
``DRJIT_LIBLLVM_PATH`` at it when the user has not, sets the variant and registers
the pyrosynth plugins (``thermal`` emitter, ``kirchhoff`` BSDF, ``emissive_grid``
medium, ``thermal`` integrator, ``plenoptic`` sensor).  Nothing happens at import time.
"""

from __future__ import annotations

import glob
import os
import sys
from typing import Any

__all__ = ["use_variant", "find_libllvm", "cpu_threads", "DEFAULT_VARIANT", "SUPPORTED_VARIANTS"]

DEFAULT_VARIANT = "llvm_ad_spectral"
SUPPORTED_VARIANTS = ("llvm_ad_spectral", "cuda_ad_spectral", "scalar_spectral")

_registered: set[str] = set()


def cpu_threads() -> int:
    """Threads this process may keep busy [-]: Dr.Jit's thread count once it is imported (a dataset or ablation
    worker sets it to its share of the cores), else the usable cores.  The render's NumPy side (products computed
    beside the kernels, files written in the background) stays within it, so one worker of one thread stays one
    thread."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    dr = sys.modules.get("drjit")
    if dr is not None and hasattr(dr, "thread_count"):
        return max(1, min(cores, int(dr.thread_count())))
    return max(1, cores)


def find_libllvm() -> str | None:
    """Path of a libLLVM 19 shared library on this machine, or None [-]."""
    patterns = [
        "/usr/lib/*-linux-gnu/libLLVM-19.so*",
        "/usr/lib/*-linux-gnu/libLLVM.so.19*",
        "/usr/lib/llvm-19/lib/libLLVM*.so*",
        "/usr/local/lib/libLLVM-19.so*",
    ]
    for pat in patterns:
        hits = sorted(glob.glob(pat))
        if hits:
            return hits[0]
    return None


def use_variant(variant: str = DEFAULT_VARIANT) -> Any:
    """Import Mitsuba, set ``variant`` and register the pyrosynth plugins once per variant.

    Parameters
    ----------
    variant : str  A Mitsuba variant; the project supports the spectral ones.

    Returns
    -------
    module  The ``mitsuba`` module with the variant set.

    Raises
    ------
    ValueError    Unknown or unsupported variant, or a CUDA variant without a GPU.
    RuntimeError  LLVM variant requested but no libLLVM 19 found (install ``libllvm19``).
    """
    if variant not in SUPPORTED_VARIANTS:
        raise ValueError(f"variant must be one of {list(SUPPORTED_VARIANTS)}; got {variant!r}")
    if variant.startswith("llvm") and "drjit" not in sys.modules and not os.environ.get("DRJIT_LIBLLVM_PATH"):
        path = find_libllvm()
        if path is None:
            raise RuntimeError(
                "Dr.Jit's LLVM backend needs libLLVM 19 (Debian's 14/15 crash): "
                "run 'apt-get install libllvm19' or set DRJIT_LIBLLVM_PATH"
            )
        os.environ["DRJIT_LIBLLVM_PATH"] = path
    import mitsuba as mi

    try:
        mi.set_variant(variant)
    except ImportError as exc:  # e.g. a CUDA variant on a machine without an NVIDIA GPU and driver
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ValueError(
            f"variant {variant!r} cannot start on this machine ({reason}); use {DEFAULT_VARIANT} (CPU)"
        ) from None
    if variant not in _registered:
        from pyrosynth.sim.mitsuba.plugins import register_all

        register_all()
        _registered.add(variant)
    return mi
