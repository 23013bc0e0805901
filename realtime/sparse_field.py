"""What the evaluator hands on: the field sampled near the surface, block by block, and the seed's stats.

Sampling: node ``n = (i, j, k)`` of the grid sits at ``origin + n · voxel_size``. Leaf block ``b`` owns the 4³
nodes ``4b + [0, 4)³`` and stores ``SAMPLES³ = 5³`` samples ``4b + [0, 5)³``: its own nodes plus an apron of one
node on the upper side, so every dual voxel (2×2×2 nodes) with its lower corner in the block, its zero crossing
and the gradient of its trilinear interpolant can be taken from the block alone. Samples of block ``b`` are at
``b · 125 + (z · 5 + y) · 5 + x``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import drjit as dr
import numpy as np

from shared_scene.backend import array_module

_m = array_module()

BLOCK = 4  # voxels per block side
SAMPLES = BLOCK + 1  # samples per block side (the apron adds one)
SAMPLES_PER_BLOCK = SAMPLES**3


@dataclass(frozen=True)
class SparseField:
    origin: np.ndarray  # (3,) world position of node (0, 0, 0)
    voxel_size: float
    dims: tuple[int, int, int]  # nodes per axis covering the model's bounds
    block_count: int
    block: object  # Array3u: block coordinates (node = 4 · block)
    distance: object  # Float, block_count × SAMPLES_PER_BLOCK
    albedo: object  # Array3f, same layout
    roughness: object  # Float, same layout
    edit_begin: object  # UInt32 per block: the block's culled edit list is edit_index[edit_begin:edit_end]
    edit_end: object
    edit_index: object  # UInt32

    def node_position(self, node):
        """World position (Array3f) of grid nodes (Array3u): the one formula every sampler of this grid uses."""
        return node_position(self.origin, self.voxel_size, node)

    def sample_nodes(self) -> np.ndarray:
        """(block_count × 125, 3) integer node coordinates of every stored sample, in storage order."""
        blocks = np.stack([c.numpy() for c in self.block], -1).astype(np.int64)
        local = np.stack(np.meshgrid(*[np.arange(SAMPLES)] * 3, indexing="ij")[::-1], -1).reshape(-1, 3)
        return (BLOCK * blocks[:, None, :] + local[None, :, :]).reshape(-1, 3)


def node_position(origin: np.ndarray, voxel_size: float, node):
    """``origin + node · voxel_size`` in float32, with opaque constants so one kernel serves every grid."""
    o = _m.Array3f(*(dr.opaque(_m.Float, float(x)) for x in origin))
    return o + _m.Array3f(node) * dr.opaque(_m.Float, voxel_size)


@dataclass
class EvalStats:
    """The seed's evaluator columns; ``BlockEvalCount`` counts (leaf block, edit) pairs kept after culling."""

    ElementCount: int
    BlockCount: int
    BlockEvalCount: int
    VoxelCount: int  # stored block nodes within ±1.5 voxels of the surface
    EvaluatorTime: float  # seconds, after dr.sync_thread()
    Resolution: int
    CellEvalCount: int = 0  # (cell, edit) interval evaluations on the way down, all levels
    levels: list[dict] = field(default_factory=list)

    @property
    def TimePerPrimPerBlock(self) -> float:
        return self.EvaluatorTime / max(self.BlockEvalCount, 1)

    @property
    def CullingEfficiency(self) -> float:
        """``1 - BlockEvalCount / (ElementCount · BlockCount)``."""
        return 1.0 - self.BlockEvalCount / max(self.ElementCount * self.BlockCount, 1)

    def row(self) -> dict:
        return {
            "ElementCount": self.ElementCount,
            "BlockCount": self.BlockCount,
            "BlockEvalCount": self.BlockEvalCount,
            "VoxelCount": self.VoxelCount,
            "EvaluatorTime": self.EvaluatorTime,
            "TimePerPrimPerBlock": self.TimePerPrimPerBlock,
            "CullingEfficiency": self.CullingEfficiency,
            "CellEvalCount": self.CellEvalCount,
            "Resolution": self.Resolution,
        }
