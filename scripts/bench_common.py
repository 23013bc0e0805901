"""What the benchmark scripts share: the in-run reference C and raw ``scatter_reduce(Min)`` of sorted keys
(:mod:`realtime.scatter_rate`, which the command line's timings use too), a call timed between syncs, and the
many-lights scene."""

from __future__ import annotations

import time

import drjit as dr
import numpy as np

from realtime.scatter_rate import c_milliseconds, raw_scatter_seconds

__all__ = ["c_milliseconds", "lights_scene", "raw_scatter_seconds", "synced_ms"]


def synced_ms(function, *args):
    """``(function(*args), milliseconds)``: the call timed from a ``dr.sync_thread()`` to the next, so that the
    Dr.Jit work it launched is inside the time."""
    dr.sync_thread()
    start = time.perf_counter()
    out = function(*args)
    dr.sync_thread()
    return out, (time.perf_counter() - start) * 1e3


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
