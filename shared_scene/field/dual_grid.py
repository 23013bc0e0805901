"""The dual grid of a sparse field: the voxels between its samples, the ones the surface crosses, and where.

A dual voxel is the cube of 2×2×2 samples whose lower corner is node ``4b + (x, y, z)`` of block ``b``; ``c = x + 4y +
16z`` numbers the 64 of a block, and the block's apron holds all eight corners (:mod:`shared_scene.field.sparse`).
Corner ``i`` sits at offset ``((i >> 0) & 1, (i >> 1) & 1, (i >> 2) & 1)``; :data:`EDGES` are the 12 corner pairs
that differ along one axis. A voxel is *active* when its corner distances are not all of one sign: the surface
crosses it, and the point builder and the ground-truth mesher each place one point (vertex) in it; the point
builder starts from :func:`crossing_mean`, the mean of the linear zero crossings ``a + (e - a) d_a / (d_a - d_e)`` on
its sign-changing edges.
"""

from __future__ import annotations

import drjit as dr

from ..backend import array_module
from .sparse import BLOCK, SparseField, sample_index

_m = array_module()
Float, UInt32, Bool, Array3f = _m.Float, _m.UInt32, _m.Bool, _m.Array3f

CORNERS = [((i >> 0) & 1, (i >> 1) & 1, (i >> 2) & 1) for i in range(8)]  # (x, y, z) offsets of a voxel's corners
EDGES = [(i, i | (1 << a)) for a in range(3) for i in range(8) if not i & (1 << a)]
VOXELS_PER_BLOCK = BLOCK**3


def local_voxel(c):
    """The (x, y, z) offsets in its block of dual voxel ``c = x + 4y + 16z``."""
    return c % BLOCK, (c // BLOCK) % BLOCK, c // (BLOCK * BLOCK)


def corner_indices(field: SparseField, b, c) -> list:
    """Storage indices of the eight corner samples of dual voxels (b, c), in :data:`CORNERS` order."""
    x, y, z = local_voxel(c)
    return [sample_index(b, x + cx, y + cy, z + cz, field.block_count) for cx, cy, cz in CORNERS]


def active_cells(field: SparseField):
    """(block, local voxel c) of every active dual voxel (module docstring) as UInt32 arrays, ordered by block,
    then c."""
    if field.block_count == 0:
        return UInt32(), UInt32()
    lane = dr.arange(UInt32, field.block_count * VOXELS_PER_BLOCK)
    b, c = lane // VOXELS_PER_BLOCK, lane % VOXELS_PER_BLOCK
    some, every = Bool(False), Bool(True)
    for i in corner_indices(field, b, c):
        negative = dr.gather(Float, field.distance, i) < 0
        some |= negative
        every &= negative
    active = dr.compress(some & ~every)
    return dr.gather(UInt32, b, active), dr.gather(UInt32, c, active)


def crossing_mean(d: list):
    """The mean of the zero crossings on the sign-changing edges of voxels with corner distances ``d`` (eight Float
    arrays, :data:`CORNERS` order), in voxel-local coordinates, as an Array3f."""
    crossing, count = Array3f(0.0), Float(0.0)
    for i, j in EDGES:
        cut = (d[i] < 0) != (d[j] < 0)
        t = d[i] / (d[i] - d[j])
        a, e = Array3f(*(float(v) for v in CORNERS[i])), Array3f(*(float(v) for v in CORNERS[j]))
        crossing += dr.select(cut, a + (e - a) * t, 0.0)
        count += dr.select(cut, 1.0, 0.0)
    return crossing / count


def trilinear(d, u):
    """Trilinear interpolant of the 8 corner values ``d`` at local ``u`` ∈ [0, 1]³, and its gradient."""
    value, grad = Float(0.0), Array3f(0.0)
    for i, (cx, cy, cz) in enumerate(CORNERS):
        wx = u.x if cx else 1.0 - u.x
        wy = u.y if cy else 1.0 - u.y
        wz = u.z if cz else 1.0 - u.z
        sx, sy, sz = (1.0 if cx else -1.0), (1.0 if cy else -1.0), (1.0 if cz else -1.0)
        value += d[i] * wx * wy * wz
        grad += d[i] * Array3f(sx * wy * wz, sy * wx * wz, sz * wx * wy)
    return value, grad
