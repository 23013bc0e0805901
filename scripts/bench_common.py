"""What the benchmark scripts share: the in-run reference C, raw ``scatter_reduce(Min)`` of sorted keys, and the
many-lights scene."""

from __future__ import annotations

import time

import numpy as np


def raw_scatter_seconds(count: int, pixels: int, repeats: int = 5) -> list[float]:
    """Seconds of each of ``repeats`` ``scatter_reduce(Min)`` of ``count`` precomputed UInt64 keys at sorted pixel
    indices into a buffer of ``pixels`` (each after ``dr.sync_thread()``, the keys and buffer evaluated first)."""
    import drjit as dr

    from shared_scene.backend import array_module

    m = array_module()
    rng = np.random.default_rng(0)
    index = m.UInt32(np.sort(rng.integers(0, pixels, count)).astype(np.uint32))
    key = m.UInt64(rng.integers(0, 2**63, count, dtype=np.uint64))
    dr.eval(index, key)
    out = []
    for _ in range(repeats):
        buffer = dr.full(m.UInt64, 0xFFFFFFFFFFFFFFFF, pixels)
        dr.eval(buffer)
        dr.sync_thread()
        start = time.perf_counter()
        dr.scatter_reduce(dr.ReduceOp.Min, buffer, key, index)
        dr.eval(buffer)
        dr.sync_thread()
        out.append(time.perf_counter() - start)
    return out


def c_milliseconds() -> float:
    """C, the in-run reference of the benchmarks: the median of 7 :func:`raw_scatter_seconds` of 5M sorted keys into
    1280×720, in milliseconds."""
    return float(np.median(raw_scatter_seconds(5_000_000, 1280 * 720, repeats=7))) * 1e3


def lights_scene():
    """``head_1k`` under a sun, 4 spots around it and 2 point lights."""
    from shared_scene import builtin
    from shared_scene.lights import Point, Spot, Sun

    scene = builtin.get("head_1k")
    spots = tuple(
        Spot(position=(1.2 * np.cos(a), 1.0, 1.2 * np.sin(a)), direction=(-np.cos(a), -0.8, -np.sin(a)), intensity=6.0)
        for a in np.linspace(0.3, 2.8, 4)
    )
    points = (Point(position=(0.8, 0.6, 0.9), intensity=2.0), Point(position=(-0.9, 0.2, 0.8), intensity=2.0))
    return scene.model_copy(update={"lights": (Sun(direction=(-0.3, -1.0, -0.4)), *spots, *points)})
