"""The brick atlas: the evaluator's leaf blocks that the surface crosses, their samples quantised, in one set of
device arrays for every model and level (:class:`BrickScene`).

A brick is one leaf block of the sparse field (:mod:`shared_scene.field.sparse`): 4³ voxels, whose 5³ samples
include the one-sample apron on the upper side, so every trilinear lookup inside the brick stays in it. Only blocks
holding samples of both signs once quantised are kept. Sample ``(x, y, z)`` of brick ``i`` is at
``125 i + x + 5 y + 25 z``.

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
    """One level's bricks in model space: brick i spans ``origin + h · [4 block_i, 4 block_i + 4]``; the voxels of
    it that the surface crosses lie within voxels ``[cells_lo_i, cells_hi_i)`` of it, and the gradient of its
    trilinear field there within the cone (``cone_axis_i``, ``cone_cos_i``; cos ≤ 0: no useful cone)
    (:func:`surface_bounds`)."""

    voxel_size: float
    origin: np.ndarray  # (3,)
    block: np.ndarray  # (n, 3) int: the bricks' block coordinates
    code: object  # UInt8, 125 per brick
    material: object  # UInt32, 125 per brick
    cells_lo: np.ndarray  # (n, 3) int in [0, 4)
    cells_hi: np.ndarray  # (n, 3) int in (0, 4]
    cone_axis: np.ndarray  # (n, 3) unit
    cone_cos: np.ndarray  # (n,)

    @property
    def count(self) -> int:
        return len(self.block)


def build_bricks(field: SparseField) -> BrickLevel:
    """The bricks of ``field`` (module docstring)."""
    n = field.block_count
    none = np.zeros((0, 3), np.int64)
    origin = np.asarray(field.origin)
    empty = BrickLevel(field.voxel_size, origin, none, UInt8(), UInt32(), none, none, none, none[:, 0])
    if n == 0:
        return empty
    lane = dr.arange(UInt32, n * SAMPLES_PER_BLOCK)
    b, s = lane // SAMPLES_PER_BLOCK, lane % SAMPLES_PER_BLOCK
    index = sample_index(b, s % SAMPLES, (s // SAMPLES) % SAMPLES, s // (SAMPLES * SAMPLES), n)
    d = dr.gather(Float, field.distance, index)
    every = UInt8(dr.round(dr.clip(d / (RANGE * field.voxel_size), -1.0, 1.0) * STEPS) + (STEPS + 1))
    sign = (every.numpy() <= STEPS).reshape(n, SAMPLES_PER_BLOCK)  # negative once quantised
    crossed = np.flatnonzero(sign.any(axis=1) & (~sign).any(axis=1))
    if len(crossed) == 0:
        return empty
    keep = device_array(
        (crossed[:, None] * SAMPLES_PER_BLOCK + np.arange(SAMPLES_PER_BLOCK)).reshape(-1).astype(np.uint32), UInt32
    )
    code = dr.gather(UInt8, every, keep)
    material = dr.gather(UInt32, field.material, dr.gather(UInt32, index, keep))
    dr.eval(code, material)
    blocks = np.stack([c.numpy() for c in field.block], -1).astype(np.int64)[crossed]
    bounds = surface_bounds(code.numpy().reshape(-1, SAMPLES, SAMPLES, SAMPLES).astype(np.float64) - (STEPS + 1))
    return BrickLevel(field.voxel_size, np.asarray(field.origin, dtype=np.float64), blocks, code, material, *bounds)


def surface_bounds(d: np.ndarray):
    """Per brick of samples ``d`` (n, z, y, x), any positive multiple of its distances: (cells_lo, cells_hi) (n, 3)
    (x, y, z), the bounds of its voxels whose corners change sign, and the cone (axis (n, 3), cos (n,)) holding the
    gradient of its trilinear field anywhere in those voxels.

    In a voxel, ``∂f/∂x`` is a bilinear blend of the four x-edge differences (and so for y and z), so every gradient
    there lies in the box of the edges' ranges per axis; a circular cone holding a box's eight corners holds the box
    (it is convex). The axis is the normalised centre of the union of the active voxels' boxes, the cos the least
    over that union's corners: a brick whose cone faces away from the eye has no crossing from outside to inside
    along any camera ray, the only crossings the march draws."""
    negative = d < 0
    corners = [negative[:, z : z + 4, y : y + 4, x : x + 4] for z in (0, 1) for y in (0, 1) for x in (0, 1)]
    active = np.any(corners, axis=0) & ~np.all(corners, axis=0)  # (n, 4, 4, 4) z, y, x
    lo, hi = np.zeros((len(d), 3), np.int64), np.zeros((len(d), 3), np.int64)
    for axis, reduce in ((0, (1, 2)), (1, (1, 3)), (2, (2, 3))):  # x, y, z of (n, z, y, x)
        along = active.any(axis=reduce)  # (n, 4) along this axis
        lo[:, axis] = np.argmax(along, axis=1)
        hi[:, axis] = 4 - np.argmax(along[:, ::-1], axis=1)
    g_lo, g_hi = np.empty((len(d), 3)), np.empty((len(d), 3))
    edges = (d[:, :, :, 1:] - d[:, :, :, :-1], d[:, :, 1:, :] - d[:, :, :-1, :], d[:, 1:] - d[:, :-1])
    for axis, e in enumerate(edges):
        cell = [e[:, z : z + 4, y : y + 4, x : x + 4] for z, y, x in _edge_offsets(axis)]
        low, high = np.min(cell, axis=0), np.max(cell, axis=0)
        g_lo[:, axis] = np.where(active, low, np.inf).min(axis=(1, 2, 3))
        g_hi[:, axis] = np.where(active, high, -np.inf).max(axis=(1, 2, 3))
    centre = 0.5 * (g_lo + g_hi)
    axis = centre / np.maximum(np.linalg.norm(centre, axis=1, keepdims=True), 1e-12)
    cos = np.full(len(d), np.inf)
    for corner in range(8):
        g = np.where([(corner >> a) & 1 for a in range(3)], g_hi, g_lo)
        cos = np.minimum(cos, (g * axis).sum(1) / np.maximum(np.linalg.norm(g, axis=1), 1e-12))
    return lo, hi, axis, cos


def _edge_offsets(axis: int) -> list[tuple[int, int, int]]:
    """The (z, y, x) offsets, within a voxel, of the four edges along ``axis`` (0 x, 1 y, 2 z) as the edge-difference
    arrays of :func:`surface_bounds` index them."""
    pairs = [(a, b) for a in (0, 1) for b in (0, 1)]
    if axis == 0:
        return [(z, y, 0) for z, y in pairs]
    if axis == 1:
        return [(z, 0, x) for z, x in pairs]
    return [(0, y, x) for y, x in pairs]


def decode_distance(code, voxel_size):
    """Distances (Float) of distance codes (UInt32 or UInt8) of bricks of voxel ``voxel_size``."""
    return (Float(code) - float(STEPS + 1)) * (RANGE / STEPS) * voxel_size


@dataclass(frozen=True)
class BrickScene:
    """Every model's bricks, level by level, in one set of device arrays, in each model's space: brick i's samples
    from ``lo_i`` (its lower corner) with voxel ``h_i``, its level, the box ``[box_lo_i, box_hi_i]`` of its voxels the
    surface crosses, its gradient cone, and its 125 codes and materials from ``125 i``."""

    lo: object  # Array3f
    box_lo: object  # Array3f
    box_hi: object  # Array3f
    cone_axis: object  # Array3f
    cone_cos: object  # Float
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
        parts: dict[str, list] = {k: [] for k in ("lo", "box_lo", "box_hi", "cone_axis", "cone_cos", "level", "voxel")}
        codes, materials, ranges, levels, voxel0, counts = [], [], {}, {}, {}, {}
        first = 0
        for name, bricks in models.items():
            for index, b in enumerate(bricks):
                corner = b.origin[None, :] + BLOCK * b.voxel_size * b.block
                parts["lo"].append(corner)
                parts["box_lo"].append(corner + b.voxel_size * b.cells_lo)
                parts["box_hi"].append(corner + b.voxel_size * b.cells_hi)
                parts["cone_axis"].append(b.cone_axis)
                parts["cone_cos"].append(b.cone_cos)
                parts["level"].append(np.full(b.count, index))
                parts["voxel"].append(np.full(b.count, b.voxel_size))
                codes.append(b.code)
                materials.append(b.material)
            total = sum(b.count for b in bricks)
            ranges[name], levels[name] = (first, first + total), len(bricks)
            voxel0[name], counts[name] = bricks[0].voxel_size, tuple(b.count for b in bricks)
            first += total

        def device(key):
            if key in ("level", "voxel", "cone_cos"):
                a = np.concatenate(parts[key]) if parts[key] else np.zeros(0)
                return UInt32(a.astype(np.uint32)) if key == "level" else Float(a.astype(np.float32))
            a = np.concatenate(parts[key]) if parts[key] else np.zeros((0, 3))
            return Array3f(*(Float(np.ascontiguousarray(a[:, i], dtype=np.float32)) for i in range(3)))

        arrays = {k: device(k) for k in parts}
        return cls(
            **arrays, code=_joined(UInt8, codes), material=_joined(UInt32, materials), models=ranges, levels=levels,
            voxel0=voxel0, counts=counts,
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
