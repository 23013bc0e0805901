"""Where a sequence's history is wrong by geometry: the pixels disoccluded in the last few frames.

Pixel p of frame t is *disoccluded* when none of the 3×3 pixels around the one nearest to ``p − m_t(p)`` in frame
t − 1 (m the exact motion vectors, :mod:`realtime.frame.taa`) shows p's instance (or nothing, where p shows
nothing), or that pixel lies off the screen: what p shows now was not within a pixel of where it came from. The
pixel of slack keeps a silhouette that moves by the sub-pixel jitter out of the mask; a disocclusion's first pixel
beside the occluder, and an instance uncovering another part of itself, are not counted; nor are the holes the
stochastic splat leaves in a surface (:func:`splat_holes`), which are the splat's noise, not disocclusions.

Its *age* counts the frames since it last was: ``age_t(p) = 0`` if disoccluded, else ``age_{t−1}`` at
``p − m_t(p)`` plus one (frame 0 has no history: every pixel starts old). The trail mask of frame t is
``age < window``: the disoccluded pixels and those a history could still hold a wrong value at, ``window`` frames
on (1/α frames is a history's memory). The mask is computed from the runs' geometry alone, so every TAA mode is
scored on the same pixels.
"""

from __future__ import annotations

import numpy as np

from realtime.frame.taa import HOLE_NEIGHBOURS
from realtime.gbuffer import NO_ID

OLD = np.iinfo(np.int32).max // 2  # the age of a pixel with no disocclusion yet


def disoccluded(instance: np.ndarray, previous: np.ndarray, motion: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels of a frame (instance ids (H, W), motion vectors (H, W, 2) in pixels) that the previous
    frame (``previous`` ids) did not show (module docstring)."""
    h, w = instance.shape
    (row, column), inside = _source(motion)
    ids = instance.astype(np.int64)
    seen = np.zeros((h, w), dtype=bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            there = previous.astype(np.int64)[np.clip(row + dy, 0, h - 1), np.clip(column + dx, 0, w - 1)]
            seen |= there == ids
    return ~(seen & inside) & ~splat_holes(instance)


def splat_holes(instance: np.ndarray) -> np.ndarray:
    """(H, W) bool: empty pixels with at least :data:`realtime.frame.taa.HOLE_NEIGHBOURS` of their 8 neighbours
    covered, holes the stochastic splat left in a surface (:func:`realtime.frame.taa.splat_hole`)."""
    covered = np.pad(instance != NO_ID, 1, mode="edge")
    h, w = instance.shape
    count = sum(covered[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dx or dy)
    return (instance == NO_ID) & (count >= HOLE_NEIGHBOURS)


def _source(motion: np.ndarray):
    """((row, column) of the pixel nearest ``p − m(p)`` for every pixel p, clamped; whether it is on screen)."""
    h, w = motion.shape[:2]
    y, x = np.mgrid[0:h, 0:w]
    sx, sy = np.floor(x + 0.5 - motion[..., 0]), np.floor(y + 0.5 - motion[..., 1])
    inside = (sx >= 0) & (sx < w) & (sy >= 0) & (sy < h)
    return (np.clip(sy, 0, h - 1).astype(np.intp), np.clip(sx, 0, w - 1).astype(np.intp)), inside


def trail_masks(instances: np.ndarray, motion: np.ndarray, window: int = 8) -> np.ndarray:
    """(F, H, W) bool: each frame's pixels disoccluded within its last ``window`` frames (module docstring), from
    the frames' instance ids (F, H, W) and motion vectors (F, H, W, 2)."""
    out = np.zeros(instances.shape, dtype=bool)
    age = np.full(instances.shape[1:], OLD, dtype=np.int64)
    for t in range(1, len(instances)):
        source, _ = _source(motion[t])
        age = np.where(disoccluded(instances[t], instances[t - 1], motion[t]), 0, age[source] + 1)
        out[t] = age < window
    return out
