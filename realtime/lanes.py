"""Work items walked by SIMD lanes: :data:`BATCHES` consecutive lanes per item, lane j of an item taking its units
``j, j + BATCHES, j + 2 · BATCHES, …`` at steps 0, 1, 2, …, so that an item's lanes load its data once, stop
together and write near each other. The splatter's clusters, the brick engine's screen rectangles and the loose
splatter's mini clouds are walked so."""

from __future__ import annotations

import drjit as dr

from shared_scene.backend import array_module

UInt32 = array_module().UInt32

BATCHES = 16  # lanes per work item


def batched_lanes(items: int):
    """(item, offset) of every lane of ``items`` work items: lane ``BATCHES · item + offset``."""
    lane = dr.arange(UInt32, items * BATCHES)
    return lane // BATCHES, lane % BATCHES


def walk(offset, count, body):
    """The two per-lane UInt32 tallies that ``body(i, first, second) → (i + 1, first, second)`` leaves, run in one
    symbolic loop from zero tallies while the lane's unit ``i · BATCHES + offset`` lies below its item's ``count``
    (lazy: evaluate them with what the body scatters)."""
    zeros = dr.zeros(UInt32, dr.width(offset))
    _, first, second = dr.while_loop(
        (UInt32(0), zeros, UInt32(zeros)), lambda i, first, second: i * BATCHES + offset < count, body
    )
    return first, second
