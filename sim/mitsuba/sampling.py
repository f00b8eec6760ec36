"""Random numbers for many sampling blocks in one kernel launch.

A render draws its random numbers in sampling blocks of rows, each seeded on its own (the same seed gives the
same image on CPU); tracing a kernel costs the interpreter ~20 ms, so several blocks share a launch.
:class:`BlockSampler` gives every lane the numbers Mitsuba's ``independent`` sampler would give it when seeded
for its own block.  (Its own module: the render loop and the plenoptic sensor plugin both use it.)
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

__all__ = ["BlockSampler", "LAUNCH_BLOCKS", "launches"]

#: Sampling blocks traced in one kernel launch [-]: bounds memory for any sensor size, and spreads the
#: interpreter's tracing of each launch (~20 ms, one core) over more rays.
LAUNCH_BLOCKS = 8


class BlockSampler:
    """``next_1d`` / ``next_2d`` giving, lane by lane, the numbers of Mitsuba's ``independent`` sampler seeded per
    sampling block (``seed(block_seed, block_lanes)``: PCG32 with state and stream from the Tiny Encryption
    Algorithm of (seed, lane index within the block)), for several blocks in one launch."""

    DRJIT_STRUCT = {"rng": None}  # a PyTree: symbolic loops carry the generator's state

    def __init__(self, rng: Any = None) -> None:  # Dr.Jit makes copies with no arguments
        self.rng = rng

    @classmethod
    def for_blocks(cls, seeds: list[int], block_lanes: int, lanes: int) -> BlockSampler:
        """``seeds``: one per block of ``block_lanes`` consecutive lanes (the last may be shorter), ``lanes`` in all."""
        import drjit as dr
        import mitsuba as mi

        idx = dr.arange(mi.UInt32, int(lanes))
        size = dr.opaque(mi.UInt32, int(block_lanes))
        block = idx // size
        local = idx - block * size
        table = list(seeds) + [0] * (len(seeds) < 2)  # one seed or several: the same kernel (a 1-entry array differs)
        seed = dr.gather(mi.UInt32, mi.UInt32(np.asarray(table, np.uint32)), block)
        v0, v1 = mi.sample_tea_32(seed, local)
        rng = mi.PCG32()
        rng.seed(initstate=v0, initseq=v1)
        return cls(rng)

    def next_1d(self, active: Any = True) -> Any:
        return self.rng.next_float32(active)

    def next_2d(self, active: Any = True) -> Any:
        import mitsuba as mi

        u = self.next_1d(active)
        return mi.Point2f(u, self.next_1d(active))


def launches(
    rows: int, cols: int, spp: int, block_lanes: int, block_seed: Callable[[int], int]
) -> Iterator[tuple[int, int, BlockSampler]]:
    """The kernel launches of a ``rows`` × ``cols`` image at ``spp`` rays per pixel: sampling blocks of whole rows
    (as many as fit ``block_lanes`` rays, at least one), block ``b`` seeded with ``block_seed(b)``,
    :data:`LAUNCH_BLOCKS` of them per launch.  Yields ``(first row, rows, sampler)``; the launch's lanes are its
    rows' pixels in order, ``spp`` consecutive lanes per pixel."""
    rows_per_block = max(1, min(rows, block_lanes // (cols * spp)))
    starts = list(range(0, rows, rows_per_block))
    per_launch = LAUNCH_BLOCKS
    for first in range(0, len(starts), per_launch):
        blocks = range(first, min(first + per_launch, len(starts)))
        r0 = starts[first]
        nr = min(rows, starts[blocks[-1]] + rows_per_block) - r0
        seeds = [block_seed(b) for b in blocks]
        yield r0, nr, BlockSampler.for_blocks(seeds, rows_per_block * cols * spp, nr * cols * spp)
