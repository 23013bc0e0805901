"""C, the in-run reference of every time claybench reports: ``scatter_reduce(Min)`` of 5M precomputed UInt64 keys
at sorted pixel indices into a 1280×720 buffer. Machines of one kind differ several-fold on the same Dr.Jit
workload, so times are stated in units of C measured in the same run."""

from __future__ import annotations

import time

import drjit as dr
import numpy as np

from shared_scene.backend import array_module

_m = array_module()


def raw_scatter_seconds(count: int, pixels: int, repeats: int = 5) -> list[float]:
    """Seconds of each of ``repeats`` ``scatter_reduce(Min)`` of ``count`` precomputed UInt64 keys at sorted pixel
    indices into a buffer of ``pixels`` (each after ``dr.sync_thread()``, the keys and buffer evaluated first)."""
    rng = np.random.default_rng(0)
    index = _m.UInt32(np.sort(rng.integers(0, pixels, count)).astype(np.uint32))
    key = _m.UInt64(rng.integers(0, 2**63, count, dtype=np.uint64))
    dr.eval(index, key)
    out = []
    for _ in range(repeats):
        buffer = dr.full(_m.UInt64, 0xFFFFFFFFFFFFFFFF, pixels)
        dr.eval(buffer)
        dr.sync_thread()
        start = time.perf_counter()
        dr.scatter_reduce(dr.ReduceOp.Min, buffer, key, index)
        dr.eval(buffer)
        dr.sync_thread()
        out.append(time.perf_counter() - start)
    return out


def c_milliseconds() -> float:
    """C: the median of 7 :func:`raw_scatter_seconds` of 5M sorted keys into
    1280×720, in milliseconds."""
    return float(np.median(raw_scatter_seconds(5_000_000, 1280 * 720, repeats=7))) * 1e3
