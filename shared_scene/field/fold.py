"""The SDF field of a model: the ordered fold of its edits (DESIGN.md, "The SDF field"), in Dr.Jit.

Starting from ``acc = +inf`` (empty) and a black material, each edit with world distance ``d`` and blend
radius ``r`` does:

  add       ``w = blend_weight(acc, d, r)``; ``acc = smin(acc, d, r)``; material ← lerp(material, edit, w)
  subtract  ``acc = smax(acc, -d, r)``; material unchanged
  paint     ``w = blend_weight(0, d, r)`` (the edit's own soft coverage); material ← lerp(material, edit, w)

with ``smin(a, b, r) = min(a, b) - max(r - |a - b|, 0)² / (4r)`` (r = 0: min), ``smax(a, b, r) = -smin(-a, -b, r)``
and ``blend_weight(a, b, r) = clamp(0.5 + 0.5 (a - b) / r, 0, 1)`` (r = 0: 1 where b < a, else 0).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import drjit as dr
import numpy as np

from ..backend import array_module
from ..packing import EditColumns
from ..primitives import OPERATIONS, PARAM_STRIDE, EditBase, rotation_matrix
from ..scene import MAX_EDITS_PER_MODEL
from ..sdf import STROKE_SEGMENTS, primitive_chord_range, primitive_distance

_m = array_module()
Float, UInt32, Bool, Array3f = _m.Float, _m.UInt32, _m.Bool, _m.Array3f

ADD, SUBTRACT, PAINT = (OPERATIONS.index(o) for o in ("add", "subtract", "paint"))


def smin(a, b, r):
    """Polynomial smooth minimum ``min(a, b) - max(r - |a - b|, 0)² / (4r)``; the hard min at r = 0."""
    e = dr.maximum(r - dr.abs(a - b), 0.0)
    return dr.minimum(a, b) - dr.select(r > 0.0, e * e / (4.0 * r), 0.0)


def smax(a, b, r):
    """``-smin(-a, -b, r)``."""
    return -smin(-a, -b, r)


def blend_weight(a, b, r):
    """Weight of the new material b against a: ``clamp(0.5 + 0.5 (a - b) / r, 0, 1)``, a step (b < a) at r = 0."""
    soft = dr.clip(0.5 + 0.5 * (a - b) / r, 0.0, 1.0)
    return dr.select(r > 0.0, soft, dr.select(b < a, 1.0, 0.0))


@dataclass(frozen=True)
class EditTable:
    """A model's edit list on the device, one entry per edit (flattened rows for vectors)."""

    count: int
    primitive: UInt32
    op: UInt32
    params: Float  # count × PARAM_STRIDE
    inv_rotation: Float  # count × 9, world → local, row-major
    translation: Float  # count × 3
    scale: Float
    blend: Float
    albedo: Float  # count × 3
    roughness: Float

    @classmethod
    def of(cls, edits: Sequence[EditBase]) -> EditTable:
        """The table of an edit list (a model's ``edits``), in fold order."""
        return cls.from_columns(EditColumns.from_edits(edits))

    @classmethod
    def from_columns(cls, cols: EditColumns) -> EditTable:
        def f32(a):
            return Float(np.ascontiguousarray(a, dtype=np.float32).ravel())

        inv_rotation = np.swapaxes(rotation_matrix(cols.rotation), -1, -2) if len(cols) else np.zeros((0, 3, 3))
        return cls(
            count=len(cols),
            primitive=UInt32(cols.primitive_ids()),
            op=UInt32(cols.op_ids()),
            params=f32(cols.params),
            inv_rotation=f32(inv_rotation),
            translation=f32(cols.translation),
            scale=f32(cols.scale),
            blend=f32(cols.blend),
            albedo=f32(cols.albedo),
            roughness=f32(cols.roughness),
        )


@dataclass
class FieldSample:
    distance: Float
    albedo: Array3f
    roughness: Float


def _gather3(buf, k):
    return Array3f(*(dr.gather(Float, buf, 3 * k + i) for i in range(3)))


# A culled list holds edit references: the edit id and the stroke chords ``first ≤ j < last`` it still needs.
EDIT_BITS = 18
assert MAX_EDITS_PER_MODEL <= 1 << EDIT_BITS


def edit_ref(k, first=0, last=STROKE_SEGMENTS):
    """``k | first << 18 | last << 23`` (UInt32)."""
    return UInt32(k) | (UInt32(first) << EDIT_BITS) | (UInt32(last) << (EDIT_BITS + 5))


def decode_ref(ref):
    """(edit id, first chord, last chord) of :func:`edit_ref` words."""
    return ref & ((1 << EDIT_BITS) - 1), (ref >> EDIT_BITS) & 31, ref >> (EDIT_BITS + 5)


def _local_points(table: EditTable, k, points: Sequence):
    rows = [Array3f(*(dr.gather(Float, table.inv_rotation, 9 * k + 3 * r + c) for c in range(3))) for r in range(3)]
    scale = dr.gather(Float, table.scale, k)
    t = _gather3(table.translation, k)
    local = []
    for p in points:
        q = p - t
        local.append(Array3f(dr.dot(rows[0], q), dr.dot(rows[1], q), dr.dot(rows[2], q)) / scale)
    return tuple(local), scale


def edit_distances(table: EditTable, k, points: Sequence, chords=(0, STROKE_SEGMENTS)) -> tuple:
    """World-space signed distances of edit ``k`` (UInt32 per lane) at each of ``points`` (Array3f each).

    The edit's transform and parameters are gathered once per lane for all the points, which is what makes
    several points per lane cheaper than one. ``chords`` limits a stroke to a range of its chords.
    """
    local, scale = _local_points(table, k, points)
    prim = dr.gather(UInt32, table.primitive, k)
    return tuple(scale * d for d in primitive_distance(prim, local, table.params, k * PARAM_STRIDE, chords))


def edit_chord_ranges(table: EditTable, k, points: Sequence, chords, distances, radius) -> tuple:
    """Per point: the stroke chords of edit ``k`` that can matter within ``radius`` (world) of it, given the
    edit's ``distances`` there (see :func:`shared_scene.sdf.stroke_chord_range`); other edits keep ``chords``."""
    local, scale = _local_points(table, k, points)
    prim = dr.gather(UInt32, table.primitive, k)
    local_d = tuple(d / scale for d in distances)
    return primitive_chord_range(prim, local, table.params, k * PARAM_STRIDE, chords, local_d, radius / scale)


def edit_distance(table: EditTable, k, p):
    """World-space signed distance of edit ``k`` (UInt32 per lane) at world point ``p``."""
    return edit_distances(table, k, (p,))[0]


def fold_points(table: EditTable, points: Sequence, edit_index=None, begin=None, end=None) -> list[FieldSample]:
    """The field at several world points per lane (each an Array3f), folding the same edits for all of them.

    Edit ``i`` of the fold is the reference ``edit_index[i]`` (:func:`edit_ref`) when an index list is given (a
    per-cell culled list), else ``i``, for ``begin ≤ i < end``; ``begin``/``end`` default to the whole list and
    may be per-lane UInt32 arrays.
    """
    n = dr.width(points[0])
    # Opaque bounds: one compiled kernel serves every list length.
    begin = dr.opaque(UInt32, 0) if begin is None else UInt32(begin)
    if end is None:
        end = dr.opaque(UInt32, table.count if edit_index is None else dr.width(edit_index))

    def body(i, acc, albedo, roughness):
        if edit_index is None:
            k, chords = i, (0, STROKE_SEGMENTS)
        else:
            k, first, last = decode_ref(dr.gather(UInt32, edit_index, i))
            chords = (first, last)
        ds = edit_distances(table, k, points, chords)
        op = dr.gather(UInt32, table.op, k)
        r = dr.gather(Float, table.blend, k)
        colour, rough = _gather3(table.albedo, k), dr.gather(Float, table.roughness, k)
        is_add, is_sub, is_paint = op == ADD, op == SUBTRACT, op == PAINT
        acc, albedo, roughness = list(acc), list(albedo), list(roughness)
        for j, d in enumerate(ds):
            a = acc[j]
            w = dr.select(is_add, blend_weight(a, d, r), dr.select(is_paint, blend_weight(0.0, d, r), 0.0))
            acc[j] = dr.select(is_add, smin(a, d, r), dr.select(is_sub, smax(a, -d, r), a))
            albedo[j] = dr.lerp(albedo[j], colour, w)
            roughness[j] = dr.lerp(roughness[j], rough, w)
        return i + 1, tuple(acc), tuple(albedo), tuple(roughness)

    m = len(points)
    init = (
        dr.full(UInt32, 0, n) + begin,
        tuple(dr.full(Float, dr.inf, n) for _ in range(m)),
        tuple(dr.zeros(Array3f, n) for _ in range(m)),
        tuple(dr.zeros(Float, n) for _ in range(m)),
    )
    _, acc, albedo, roughness = dr.while_loop(init, lambda i, *_: i < end, body)
    return [FieldSample(*s) for s in zip(acc, albedo, roughness, strict=True)]


def fold(table: EditTable, p, edit_index=None, begin=None, end=None) -> FieldSample:
    """The field at world points ``p`` (Array3f): :func:`fold_points` with one point per lane."""
    return fold_points(table, (p,), edit_index, begin, end)[0]


def device_points(points: np.ndarray) -> Array3f:
    """(N, 3) numpy points as an Array3f of 64-byte aligned float32 columns (see :func:`_aligned`), opaque as
    :func:`device_array`'s (a single point is not folded into a kernel)."""
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    return Array3f(*(device_array(pts[:, i]) for i in range(3)))


def device_array(a, kind=None):
    """A NumPy array (or anything ``np.asarray`` takes) as a flat Dr.Jit array of ``kind`` (default Float: float32;
    UInt32 and Bool take uint32 and bool), uploaded from a 64-byte aligned copy (see :func:`_aligned`) and opaque,
    so a new upload reuses the compiled kernels."""
    kind = kind or Float
    dtype = {Float: np.float32, UInt32: np.uint32, Bool: np.bool_}[kind]
    out = kind(_aligned(np.asarray(a, dtype=dtype).ravel()))
    dr.make_opaque(out)  # a single value is never folded into a kernel as a constant
    return out


def opaque_vector(v) -> Array3f:
    """A 3-vector as an Array3f of opaque scalars: a new camera or light position reuses the compiled kernels
    (Python floats would be folded into them as constants)."""
    return Array3f(*(dr.opaque(Float, float(c)) for c in v))


def _aligned(a: np.ndarray, alignment: int = 64) -> np.ndarray:
    """A contiguous copy of ``a`` at a 64-byte boundary: Dr.Jit keys compiled kernels on input alignment, so
    this keeps one kernel for every call instead of one per numpy allocation."""
    raw = np.empty(a.size * a.itemsize + alignment, dtype=np.uint8)
    start = -raw.ctypes.data % alignment
    out = raw[start : start + a.size * a.itemsize].view(a.dtype)
    out[:] = a.ravel()
    return out


def evaluate_points(table: EditTable, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Convenience for hosts and tests: the field at (M, 3) points → distance (M,), albedo (M, 3), roughness (M,)."""
    s = fold(table, device_points(points))
    dr.eval(s.distance, s.albedo, s.roughness)
    return s.distance.numpy().copy(), np.stack([c.numpy() for c in s.albedo], -1).copy(), s.roughness.numpy().copy()
