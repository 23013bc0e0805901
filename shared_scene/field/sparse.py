"""What the evaluator hands on: the field sampled near the surface, block by block, and the seed's stats.

Sampling: node ``n = (i, j, k)`` of the grid sits at ``origin + n · voxel_size``. Leaf block ``b`` owns the 4³
nodes ``4b + [0, 4)³`` and stores ``SAMPLES³ = 5³`` samples ``4b + [0, 5)³``: its own nodes plus an apron of one
node on the upper side, so every dual voxel (2×2×2 nodes) with its lower corner in the block, its zero crossing
and the gradient of its trilinear interpolant can be taken from the block alone.

Layout (x-major planes, as the evaluator produces them): sample ``(x, y, z)`` of block ``b`` of ``B`` is at
``x · 25 B + b · 25 + z · 5 + y``; :func:`sample_index` and :func:`sample_coordinates` are the two directions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import drjit as dr
import numpy as np

from ..backend import array_module

_m = array_module()
Float, UInt32, Array3f = _m.Float, _m.UInt32, _m.Array3f

BLOCK = 4  # voxels per block side
SAMPLES = BLOCK + 1  # samples per block side (the apron adds one)
SAMPLES_PER_BLOCK = SAMPLES**3


@dataclass(frozen=True)
class Grid:
    """The lattice a model is sampled on: node ``n`` at ``origin + n · voxel_size``, ``dims`` nodes per axis, inside
    one root cell of ``root`` voxels (a power of 4). Two evaluations on equal grids sample the same points."""

    origin: tuple[float, float, float]
    voxel_size: float
    dims: tuple[int, int, int]
    root: int

    def holds(self, lo: np.ndarray, hi: np.ndarray) -> bool:
        """Whether the box [lo, hi] (a model's bounds) lies inside the grid with the 2-voxel margin that
        :func:`shared_scene.field.evaluator.grid_for` gives it on every side (3 nodes on the upper one), to the
        rounding of that function's own arithmetic."""
        origin, h = np.array(self.origin), self.voxel_size
        low, high = origin + 2.0 * h, origin + (np.array(self.dims) - 3) * h
        rounding = 1e-12 * (1.0 + np.abs(origin).max() + h * max(self.dims))
        return bool(np.all(lo >= low - rounding) and np.all(hi <= high + rounding))


@dataclass(frozen=True)
class CellLevel:
    """One level of the evaluator's descent: its live cells of ``size`` voxels (Array3u cell coordinates, in the
    descent's order) and their culled edit lists (cell i's is ``index[begin[i]:end[i]]``)."""

    size: int
    cells: object  # Array3u
    begin: object  # UInt32 per cell
    end: object
    index: object  # UInt32 edit references (shared_scene.field.fold.edit_ref)

    @property
    def count(self) -> int:
        return dr.width(self.begin)


@dataclass(frozen=True)
class SparseField:
    origin: np.ndarray  # (3,) world position of node (0, 0, 0)
    voxel_size: float
    dims: tuple[int, int, int]  # nodes per axis covering the model's bounds
    block_count: int
    block: object  # Array3u: block coordinates (node = 4 · block)
    distance: object  # Float, block_count × SAMPLES_PER_BLOCK
    material: object  # UInt32, same layout: pack_material(albedo, roughness)
    edit_begin: object  # UInt32 per block: the block's culled edit list is edit_index[edit_begin:edit_end]
    edit_end: object
    edit_index: object  # UInt32
    # Every level of the descent below the root, the leaves last (kept on request, for re-evaluation after an
    # edit: shared_scene.field.incremental); None when not kept.
    levels: tuple[CellLevel, ...] | None = None

    @property
    def grid(self) -> Grid:
        return Grid(tuple(float(x) for x in self.origin), self.voxel_size, tuple(self.dims), root_size(self.dims))

    def node_position(self, node):
        """World position (Array3f) of grid nodes (Array3u): the one formula every sampler of this grid uses."""
        return node_position(self.origin, self.voxel_size, node)

    def sample_nodes(self) -> np.ndarray:
        """(block_count × 125, 3) integer node coordinates of every stored sample, in storage order."""
        blocks = np.stack([c.numpy() for c in self.block], -1).astype(np.int64)
        x, b, y, z = sample_coordinates(np.arange(self.block_count * SAMPLES_PER_BLOCK), self.block_count)
        return BLOCK * blocks[b] + np.stack([x, y, z], -1)

    def block_samples(self, values: np.ndarray) -> np.ndarray:
        """Stored per-sample values (numpy, storage order) rearranged as [block, z, y, x]."""
        planes = np.asarray(values).reshape(SAMPLES, self.block_count, SAMPLES, SAMPLES, *np.shape(values)[1:])
        return np.moveaxis(planes, 0, 3)


def root_size(dims) -> int:
    """Voxels along the side of the smallest root cell (4^L voxels, at least a block) that holds ``dims``."""
    root = BLOCK
    while root < max(dims):
        root *= 4
    return root


def pack_material(albedo, roughness):
    """One UInt32 per sample: sRGB-encoded 8-bit albedo in bits 0-23, linear 8-bit roughness in bits 24-31."""

    def byte(v):
        return UInt32(dr.round(dr.clip(v, 0.0, 1.0) * 255.0))

    srgb = dr.select(albedo <= 0.0031308, 12.92 * albedo, 1.055 * dr.power(dr.maximum(albedo, 1e-9), 1 / 2.4) - 0.055)
    return byte(srgb.x) | (byte(srgb.y) << 8) | (byte(srgb.z) << 16) | (byte(roughness) << 24)


def unpack_material(material):
    """(linear albedo Array3f, roughness Float) of :func:`pack_material` words."""
    srgb = Array3f(*(Float((material >> s) & 0xFF) / 255.0 for s in (0, 8, 16)))
    albedo = dr.select(srgb <= 0.04045, srgb / 12.92, dr.power((srgb + 0.055) / 1.055, 2.4))
    return albedo, Float(material >> 24) / 255.0


def sample_index(b, x, y, z, block_count: int):
    """Storage index of sample (x, y, z) ∈ [0, 5)³ of block ``b``. The plane stride is opaque: a model whose block
    count changes from frame to frame (an animated one) reuses the kernels."""
    rows = SAMPLES * SAMPLES
    return x * dr.opaque(UInt32, rows * block_count) + b * rows + z * SAMPLES + y


def sample_coordinates(index, block_count: int):
    """(x, b, y, z) of a storage index: the inverse of :func:`sample_index`."""
    rows = SAMPLES * SAMPLES
    x, rest = index // (rows * block_count), index % (rows * block_count)
    b, row = rest // rows, rest % rows
    return x, b, row % SAMPLES, row // SAMPLES


def node_position(origin: np.ndarray, voxel_size: float, node):
    """``origin + node · voxel_size`` in float32, with opaque constants so one kernel serves every grid."""
    if dr.width(node) == 0:  # Dr.Jit refuses arithmetic between empty arrays and scalars
        return Array3f()
    o = Array3f(*(dr.opaque(Float, float(x)) for x in origin))
    return o + Array3f(node) * dr.opaque(Float, voxel_size)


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
    ApronRowFolds: int = (
        0  # apron rows of 4 nodes folded because no block owns them (the rest are read from their owners)
    )
    ReusedBlocks: int = 0  # leaf blocks copied from the previous field by a re-evaluation (incremental)
    ClusterCount: int | None = None  # point clusters built from this field (realtime.points; None until built)
    BrickCount: int | None = None  # 4³ bricks holding at least one point (None until built)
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
            "ApronRowFolds": self.ApronRowFolds,
            "ReusedBlocks": self.ReusedBlocks,
            "ClusterCount": self.ClusterCount,
            "BrickCount": self.BrickCount,
            "Resolution": self.Resolution,
        }
