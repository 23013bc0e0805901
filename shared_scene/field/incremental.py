"""Re-evaluation after an edit: the field of a changed edit list from the previous field, recomputing only the cells
where a changed edit matters (Dreams re-evaluates only what an edit touches).

A cell's subtree in the descent (:mod:`.evaluator`), its children's lists, theirs and the leaf blocks' samples, is
a function of three things alone: the cell's culled list, the table rows of the edits that list names, and the
grid. So a cell whose list is the same, entry for entry, in the new model as in the previous one, and names no
changed edit, has the same subtree, bit for bit: it is copied, and only the other cells are split. That is the
region where a changed edit's old or new contribution is not inert. The culling drops an edit from a cell only
where its fold step leaves the accumulated value at the centre unchanged (or a later dominating add restarts the
list), so where a changed edit is dropped in both models every later decision sees the same values and the lists
agree: the cells split again are exactly those whose previous or new list names a changed edit. That holds the
moved edit's boxes, old and new pose, grown by its blend and the band, and the reach of a changed blend or order
through the edits it bridges to; the lists find it without a bound of their own.

The root names every edit and is always split. At each level the new children of the cells split are compared with
the previous level's cells at the same place (:func:`_same_lists`); the level is the previous one's cells under a
copied ancestor or themselves copied, and the new children that differ, in the descent's order
(:func:`descent_order`), so the field, its lists and its stored levels equal a from-scratch evaluation's, array
for array. The leaves that differ are folded anew (their aprons from their own lists where the neighbour was copied:
both are the exact field, :func:`.evaluator._leaf_samples`); the copied leaves keep all 125 samples, since their
lists fold to the field at every sample they hold. The new field lies on the previous one's grid while that grid
holds the model's bounds (the voxels stay put from frame to frame); a model that outgrows it, or whose edit count
changes, is evaluated from scratch.
"""

from __future__ import annotations

import math

import drjit as dr
import numpy as np

from ..backend import array_module
from ..scene import Model
from .evaluator import NO_BLOCK, _block_lookup, _copy_lists, _cull_step, evaluate, grid_slack
from .fold import EDIT_BITS, EditTable
from .sparse import BLOCK, SAMPLES, CellLevel, EvalStats, SparseField

_m = array_module()
Float, UInt32, Bool, Array3f, Array3u = _m.Float, _m.UInt32, _m.Bool, _m.Array3f, _m.Array3u

OCTANTS = [(x, y, z) for z in (1, 3) for y in (1, 3) for x in (1, 3)]  # centres of a leaf's sample box's octants


def changed_edits(previous: Model, model: Model) -> np.ndarray | None:
    """Positions of the edits that differ between two versions of a model, or None where their lists do not line
    up (another length)."""
    if len(previous.edits) != len(model.edits):
        return None
    pairs = zip(previous.edits, model.edits, strict=True)
    return np.array([i for i, (a, b) in enumerate(pairs) if a is not b and a != b], dtype=np.uint32)


def reevaluate(
    previous: SparseField,
    previous_model: Model,
    model: Model,
    resolution: int | None = None,
    tables: tuple[EditTable, EditTable] | None = None,
) -> tuple[SparseField, EvalStats]:
    """``model``'s field on the grid of the ``previous`` field of ``previous_model`` (evaluated with ``keep_levels``),
    as :func:`.evaluator.evaluate` with ``keep_levels`` and that grid gives it (module docstring), while the grid
    holds the model's bounds: the voxels stay where they were from one frame to the next. Otherwise it is
    evaluated from scratch at ``resolution``. ``tables``: the two models' edit tables, where the caller holds
    them."""
    tables = tables or (EditTable.of(previous_model.edits), EditTable.of(model.edits))
    table = tables[1]
    changed = changed_edits(previous_model, model)
    grid = previous.grid
    if previous.levels is None or changed is None or not grid.holds(*model.bounds()):
        return evaluate(model, resolution, table, keep_levels=True)
    mask = dr.zeros(UInt32, max(table.count, 1))
    if len(changed):
        dr.scatter(mask, 1, UInt32(changed))
    return evaluate(model, resolution, table, keep_levels=True, reuse=Reuse(previous, tables, mask), grid=grid)


class Reuse:
    """What a re-evaluation takes from the previous field, level by level (module docstring)."""

    def __init__(self, previous: SparseField, tables: tuple[EditTable, EditTable], changed):
        self.field = previous
        self.previous = {level.size: level for level in previous.levels}
        self.root = previous.grid.root
        self.tables = tables  # (previous, new)
        self.changed = changed  # UInt32 per edit: 1 where it changed
        self.copied_above = None  # the previous cells copied at the level above (Array3u), None at the root
        self.sources = None  # of the last level merged, per cell: (from the previous level: Bool, its index there or
        # its position among the cells split anew)

    def merge(self, level: CellLevel) -> tuple[CellLevel, tuple]:
        """The level as a from-scratch evaluation has it, from ``level`` (the new children of the cells split), and
        the cells of it still to split (cells, begin, end, index)."""
        old = self.previous[level.size]
        copied = dr.zeros(Bool, old.count)
        if self.copied_above is not None and old.count and dr.width(self.copied_above):
            copied |= _block_lookup(self.copied_above)(old.cells // 4) != NO_BLOCK
        same = dr.zeros(Bool, level.count)
        if level.count and old.count:
            at = _block_lookup(old.cells)(level.cells)
            same, last = _same_lists(level, old, at, at != NO_BLOCK, self.changed)
            names_changed = last != 0
            if level.size == BLOCK:
                same &= ~names_changed | self._inert_changes(level, same & names_changed, last)
            else:
                same &= ~names_changed
            dr.eval(same)  # read twice below: its loops run once
            dr.scatter(copied, True, at, same)
        kept = dr.compress(copied)
        self.copied_above = dr.gather(Array3u, old.cells, kept)
        fresh = dr.compress(~same)
        merged, self.sources = _union(self.root, old, kept, level, fresh)
        split = tuple(dr.gather(type(a), a, fresh) for a in (level.cells, level.begin, level.end))
        return merged, (*split, level.index)  # their lists stay where the split wrote them

    def _inert_changes(self, level: CellLevel, active, last):
        """Per leaf of ``level`` (where ``active``): every changed edit its list names (the last one ends at entry
        ``last``) is inert, in both versions, on each octant of the leaf's sample box (the culling's test,
        :func:`.evaluator._cull_step`, at the octants' centres and half-diagonal ``√3 h``). Inert steps leave the
        fold's value and material unchanged at every sample, so the leaf's samples are the previous ones."""
        h = self.field.voxel_size
        origin = Array3f(*(dr.opaque(Float, float(x)) for x in self.field.origin))
        corner = Array3f(level.cells * BLOCK)
        centres = tuple(origin + (corner + Array3f(*o)) * dr.opaque(Float, h) for o in OCTANTS)
        radius = dr.opaque(Float, math.sqrt(3.0) * h + grid_slack(self.field.grid))
        new, old = self.tables[1], self.tables[0]

        def body(i, acc, inert):
            k, _, _, keep, _, after = _cull_step(new, level.index, i, acc, centres, radius)
            keep_old = _cull_step(old, level.index, i, acc, centres, radius)[3]
            changed = dr.gather(UInt32, self.changed, k) != 0
            for kept_new, kept_old in zip(keep, keep_old, strict=True):
                inert &= ~changed | ~(kept_new | kept_old)
            return i + 1, tuple(dr.select(changed, a, b) for a, b in zip(acc, after, strict=True)), inert

        n = level.count
        state = (UInt32(level.begin), tuple(dr.full(Float, dr.inf, n) for _ in OCTANTS), Bool(active))
        _, _, inert = dr.while_loop(state, lambda i, acc, inert: inert & (i < last), body)
        return inert

    def samples(self, distance, material) -> tuple:
        """The leaves' (distance, material) in the merged order: the copied leaves' from the previous field, the
        new ones' from ``distance`` and ``material`` (theirs alone, x-major as sparse_field lays them out)."""
        from_old, source = self.sources
        return tuple(
            _interleave(from_old, source, a, b)
            for a, b in ((self.field.distance, distance), (self.field.material, material))
        )


def _same_lists(level: CellLevel, old: CellLevel, at, active, changed):
    """Per cell of ``level`` (where ``active``): (its list equals, entry for entry, that of cell ``at`` of ``old``;
    the end of its last entry that names a changed edit, 0 for none)."""
    begin, end = level.begin, level.end
    old_begin, old_end = dr.gather(UInt32, old.begin, at, active), dr.gather(UInt32, old.end, at, active)
    n = end - begin
    same = active & (n == old_end - old_begin)

    def body(i, same, last):
        ref = dr.gather(UInt32, level.index, begin + i, same)
        same &= ref == dr.gather(UInt32, old.index, old_begin + i, same)
        names = same & (dr.gather(UInt32, changed, ref & ((1 << EDIT_BITS) - 1), same) != 0)
        return i + 1, same, dr.select(names, begin + i + 1, last)

    state = (dr.zeros(UInt32, dr.width(n)), same, dr.zeros(UInt32, dr.width(n)))
    _, same, last = dr.while_loop(state, lambda i, same, last: same & (i < n), body)
    return same, last


def _assemble(size: int, parts) -> CellLevel:
    """A level whose cells and lists are copied from ``parts``: (level, the indices of its cells taken, their
    positions in the output) each."""
    n = sum(dr.width(source) for _, source, _ in parts)
    cells, counts = dr.zeros(Array3u, n), dr.zeros(UInt32, n)
    for level, source, at in parts:
        if dr.width(source):
            dr.scatter(cells, dr.gather(Array3u, level.cells, source), at)
            dr.scatter(counts, dr.gather(UInt32, level.end, source) - dr.gather(UInt32, level.begin, source), at)
    begin = dr.prefix_sum(counts) if n else UInt32()
    total = int(dr.sum(counts)[0]) if n else 0
    index = dr.zeros(UInt32, max(total, 1))
    for level, source, at in parts:
        if dr.width(source):
            first = dr.gather(UInt32, level.begin, source)
            _copy_lists(level.index, first, dr.gather(UInt32, counts, at), index, dr.gather(UInt32, begin, at))
    end = begin + counts if n else UInt32()
    dr.eval(cells, begin, end, index)
    return CellLevel(size, cells, begin, end, index)


def _union(root: int, old: CellLevel, kept, new: CellLevel, fresh) -> tuple[CellLevel, tuple]:
    """The cells ``kept`` of ``old`` and ``fresh`` of ``new``, in the descent's order, and per merged cell (whether
    it comes from ``old``; its index in ``old``, or its position in ``fresh``: the order the leaves are folded in)."""
    n_kept = dr.width(kept)
    indices = [np.atleast_1d(i.numpy()).astype(np.int64) for i in (kept, fresh)]
    cells = [np.stack([c.numpy() for c in level.cells], -1).reshape(-1, 3) for level in (old, new)]
    order = descent_order(np.concatenate([c[i] for c, i in zip(cells, indices, strict=True)]), new.size, root)
    place = np.empty(len(order), dtype=np.uint32)
    place[order] = np.arange(len(order))
    source = np.concatenate([indices[0], np.arange(len(indices[1]))])[order].astype(np.uint32)
    parts = [(old, kept, UInt32(place[:n_kept])), (new, fresh, UInt32(place[n_kept:]))]
    return _assemble(new.size, parts), (Bool(order < n_kept), UInt32(source))


def _interleave(from_old, source, old_values, new_values):
    """The samples of the merged blocks (x-major, sparse_field's layout), block j's from block ``source[j]`` of the
    previous samples where ``from_old[j]``, else of the new ones."""
    out_count = dr.width(source)
    plane = SAMPLES * SAMPLES
    old_count, new_count = (dr.width(v) // (SAMPLES * plane) for v in (old_values, new_values))
    out = dr.zeros(type(old_values), out_count * SAMPLES * plane)
    if not out_count:
        return out
    lane = dr.arange(UInt32, out_count * plane)
    b, rest = lane // plane, lane % plane
    old = dr.gather(Bool, from_old, b)
    at = dr.gather(UInt32, source, b) * plane + rest
    for x in range(SAMPLES):
        value = dr.gather(type(old_values), old_values, at + dr.opaque(UInt32, x * plane * old_count), old)
        if new_count:
            fresh = dr.gather(type(old_values), new_values, at + dr.opaque(UInt32, x * plane * new_count), ~old)
            value = dr.select(old, value, fresh)
        dr.scatter(out, value, lane + dr.opaque(UInt32, x * plane * out_count))
    dr.eval(out)
    return out


def descent_order(cells: np.ndarray, size: int, root: int) -> np.ndarray:
    """The permutation that puts cells (an (N, 3) array of cell coordinates at ``size`` voxels) in the descent's
    order: a cell's children follow one another by ``(z · 4 + y) · 4 + x``, after the children of the cells before
    it, so the order is lexicographic in the base-4 digits of the coordinates, top level first, z before y before
    x."""
    digits = 0
    while size * 4**digits < root:
        digits += 1
    c = np.asarray(cells, dtype=np.uint64).reshape(-1, 3)
    key = np.zeros(len(c), dtype=np.uint64)
    for d in reversed(range(digits)):
        shift = np.uint64(2 * d)
        three = np.uint64(3)
        digit = ((c[:, 2] >> shift) & three) * np.uint64(16) + ((c[:, 1] >> shift) & three) * np.uint64(4)
        key = key * np.uint64(64) + digit + ((c[:, 0] >> shift) & three)
    return np.argsort(key, kind="stable")
