"""The brick atlas: the evaluator's leaf blocks that the surface crosses, their samples quantised, in one set of
device arrays for every model and level (:class:`BrickScene`).

A brick is one leaf block of the sparse field (:mod:`shared_scene.field.sparse`): 4³ voxels, whose 5³ samples
include the one-sample apron on the upper side, so every trilinear lookup inside the brick stays in it. Only blocks
holding samples of both signs are kept. Sample ``(x, y, z)`` of brick ``i`` is at ``125 i + x + 5 y + 25 z``.

Distance (8 bits): ``q = round(clamp(d / (R h), -1, 1) · 127) + 128``, R = :data:`RANGE` voxels. Every corner of a
voxel the surface crosses lies within √3 h of the zero set of a 1-Lipschitz field, so with R = 2 > √3 no such corner
is clamped: the quantisation moves the surface by at most half a step, ``R h / 254 ≈ 0.008 h``; the clamp only
shortens the steps a march takes far from it. Material: the field's own word per sample
(:func:`shared_scene.field.sparse.pack_material`). So a brick is :data:`BRICK_BYTES` bytes, its box and level
apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_array
from shared_scene.field.sparse import BLOCK, SAMPLES, SAMPLES_PER_BLOCK, SparseField, sample_index

_m = array_module()
Float, UInt8, UInt32, Array3f = _m.Float, _m.UInt8, _m.UInt32, _m.Array3f

RANGE = 2.0  # voxels: the distance codes' reach (module docstring)
STEPS = 127  # codes per side of zero
BRICK_BYTES = SAMPLES_PER_BLOCK * (1 + 4)  # a distance code and a material word per sample


@dataclass(frozen=True)
class BrickLevel:
    """One level's bricks in model space: brick i spans ``origin + h · [4 block_i, 4 block_i + 4]``."""

    voxel_size: float
    origin: np.ndarray  # (3,)
    block: np.ndarray  # (n, 3) int: the bricks' block coordinates
    code: object  # UInt8, 125 per brick
    material: object  # UInt32, 125 per brick

    @property
    def count(self) -> int:
        return len(self.block)


def build_bricks(field: SparseField) -> BrickLevel:
    """The bricks of ``field`` (module docstring)."""
    n = field.block_count
    empty = BrickLevel(field.voxel_size, np.asarray(field.origin), np.zeros((0, 3), np.int64), UInt8(), UInt32())
    if n == 0:
        return empty
    lane = dr.arange(UInt32, n * SAMPLES_PER_BLOCK)
    b, s = lane // SAMPLES_PER_BLOCK, lane % SAMPLES_PER_BLOCK
    index = sample_index(b, s % SAMPLES, (s // SAMPLES) % SAMPLES, s // (SAMPLES * SAMPLES), n)
    d = dr.gather(Float, field.distance, index)
    sign = (d < 0).numpy().reshape(n, SAMPLES_PER_BLOCK)
    negative, positive = sign.any(axis=1), (~sign).any(axis=1)
    crossed = np.flatnonzero(negative & positive)
    if len(crossed) == 0:
        return empty
    keep = device_array(
        (crossed[:, None] * SAMPLES_PER_BLOCK + np.arange(SAMPLES_PER_BLOCK)).reshape(-1).astype(np.uint32), UInt32
    )
    d = dr.gather(Float, d, keep)
    code = UInt8(dr.round(dr.clip(d / (RANGE * field.voxel_size), -1.0, 1.0) * STEPS) + (STEPS + 1))
    material = dr.gather(UInt32, field.material, dr.gather(UInt32, index, keep))
    dr.eval(code, material)
    blocks = np.stack([c.numpy() for c in field.block], -1).astype(np.int64)[crossed]
    return BrickLevel(field.voxel_size, np.asarray(field.origin, dtype=np.float64), blocks, code, material)


def decode_distance(code, voxel_size):
    """Distances (Float) of distance codes (UInt32 or UInt8) of bricks of voxel ``voxel_size``."""
    return (Float(code) - float(STEPS + 1)) * (RANGE / STEPS) * voxel_size


@dataclass(frozen=True)
class BrickScene:
    """Every model's bricks, level by level, in one set of device arrays: brick i's box ``[lo_i, lo_i + 4 h_i]``
    in its model's space, its level and voxel ``h_i``, and its 125 codes and materials from ``125 i``."""

    lo: object  # Array3f
    level: object  # UInt32
    voxel: object  # Float
    code: object  # UInt8
    material: object  # UInt32
    models: dict  # model name → (first brick, end brick)
    levels: dict  # model name → number of levels
    voxel0: dict  # model name → level-0 voxel size
    counts: dict  # model name → bricks per level

    @property
    def count(self) -> int:
        return dr.width(self.level)

    @classmethod
    def of(cls, models: dict[str, tuple[BrickLevel, ...]]) -> BrickScene:
        lo, level, voxel, codes, materials = [], [], [], [], []
        ranges, levels, voxel0, counts = {}, {}, {}, {}
        first = 0
        for name, bricks in models.items():
            for index, b in enumerate(bricks):
                lo.append(b.origin[None, :] + BLOCK * b.voxel_size * b.block)
                level.append(np.full(b.count, index, dtype=np.uint32))
                voxel.append(np.full(b.count, b.voxel_size, dtype=np.float32))
                codes.append(b.code)
                materials.append(b.material)
            total = sum(b.count for b in bricks)
            ranges[name], levels[name] = (first, first + total), len(bricks)
            voxel0[name], counts[name] = bricks[0].voxel_size, tuple(b.count for b in bricks)
            first += total
        corner = np.concatenate(lo) if lo else np.zeros((0, 3))
        return cls(
            Array3f(*(Float(np.ascontiguousarray(corner[:, i], dtype=np.float32)) for i in range(3))),
            UInt32(np.concatenate(level) if level else np.zeros(0, np.uint32)),
            Float(np.concatenate(voxel) if voxel else np.zeros(0, np.float32)),
            _joined(UInt8, codes),
            _joined(UInt32, materials),
            ranges, levels, voxel0, counts,
        )  # fmt: skip


def _joined(kind, arrays: list):
    """The device arrays one after the other (a copy on the device)."""
    arrays = [a for a in arrays if dr.width(a)]
    if not arrays:
        return kind()
    out = dr.empty(kind, sum(dr.width(a) for a in arrays))
    offset = 0
    for a in arrays:
        dr.scatter(out, a, dr.arange(UInt32, dr.width(a)) + offset)
        offset += dr.width(a)
    dr.eval(out)
    return out
