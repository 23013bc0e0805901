"""Hierarchical evaluator: an edit list → the field near the surface, in sparse 4³ blocks (DESIGN.md).

The domain is one root cell of ``4^L`` voxels; each level splits every live cell into 4×4×4 children. A cell
carries the list of edits that can still change the field inside it, as flat arrays (``begin``/``end`` into
``index``). For a child with centre ``c`` and half-diagonal ``R`` (of the box of every node its blocks will
sample), every edit and the accumulated field are 1-Lipschitz, so over the box ``d ∈ [d(c) - R, d(c) + R]`` and
``acc ∈ [a(c) - R, a(c) + R]``, where ``a(c)`` is the fold at the centre. Folding the parent's list in order:

  add       dropped when ``d(c) - a(c) ≥ 2R + r``: then ``smin(acc, d, r) = acc`` and its colour weight is 0;
            the prefix is dropped when ``a(c) - d(c) > 2R + r``: then ``smin(acc, d, r) = d``, weight 1;
  subtract  dropped when ``a(c) + d(c) ≥ 2R + r``: then ``smax(acc, -d, r) = acc``;
  paint     dropped when ``d(c) - R ≥ r``: its coverage is 0 throughout.

Dropped edits leave every later fold step unchanged, so the culled fold equals brute force exactly. Within a
kept stroke, a chord whose distance at the centre exceeds the stroke's by more than 2R cannot be the minimum
anywhere in the child, so list entries also narrow each stroke's range of chords (field.edit_ref). A cell whose
``a(c) - R`` exceeds the band (1.5 voxels) is empty, one whose ``a(c) + R`` is below ``-band`` is full; both stop.
Leaves are the surviving cells of 4 voxels. Each folds the 4³ nodes it owns over its own list and takes its apron
(the 5³ samples' upper faces) from the neighbour blocks that own those nodes, folding only the apron rows whose
owner is absent (:func:`_leaf_samples`); samples are stored as a float32 distance and a packed 8-bit material
(sRGB albedo, roughness).
Each level is one pass over each parent's list that writes every child's list into room reserved for it (the
parent's length), then a compaction of the live children's lists (:func:`_split`).
"""

from __future__ import annotations

import math
import time

import drjit as dr
import numpy as np

from ..backend import array_module
from ..scene import Model
from .fold import (
    ADD,
    PAINT,
    SUBTRACT,
    EditTable,
    decode_ref,
    edit_chord_ranges,
    edit_distances,
    edit_ref,
    fold_points,
    smax,
    smin,
)
from .sparse import (
    BLOCK,
    SAMPLES,
    SAMPLES_PER_BLOCK,
    CellLevel,
    EvalStats,
    Grid,
    SparseField,
    node_position,
    pack_material,
    root_size,
)

_m = array_module()
Float, UInt32, Bool, Array3f, Array3u = _m.Float, _m.UInt32, _m.Bool, _m.Array3f, _m.Array3u

BAND_VOXELS = 1.5  # leaves keep blocks within ±1.5 voxels of the surface
SAFETY_VOXELS = 1e-3  # added to every bound, for float rounding in the centre evaluations ...
SAFETY_RELATIVE = 4e-6  # ... plus this times the largest coordinate (float32 spacing there is 6e-8 of it)
EMPTY, SURFACE, FULL = 0, 1, 2


def grid_for(model: Model, resolution: int | None) -> Grid:
    """The grid covering the model's bounds (which hold its surface) with a 2-voxel margin, at the model's voxel
    pitch or ``resolution`` voxels along the longest side of its extent (:meth:`Model.extent`)."""
    lo, hi = model.bounds()
    if resolution is None:
        h = model.voxel_pitch()
    else:
        extent_lo, extent_hi = model.extent()
        h = float(np.max(extent_hi - extent_lo)) / resolution
    origin = lo - 2.0 * h
    dims = tuple(int(math.ceil(float(x) / h)) + 5 for x in hi - lo)
    return Grid(tuple(float(x) for x in origin), h, dims, root_size(dims))


def grid_slack(grid: Grid) -> float:
    """What every bound on the grid adds for float rounding in the centre evaluations (world units)."""
    origin, h = np.array(grid.origin), grid.voxel_size
    return SAFETY_VOXELS * h + SAFETY_RELATIVE * float(np.max(np.abs([origin, origin + np.array(grid.dims) * h])))


ROW = 4  # children evaluated per lane: a row along x shares the gathered edit data
CHILDREN = 64  # per cell: 16 lanes of ROW children


def _cull_step(table, index, i, acc, centres, radius):
    """One fold step at a row of child centres: (edit id, chords, distances, keep, dominates, new acc), the last
    four per child."""
    k, first, last = decode_ref(dr.gather(UInt32, index, i))
    ds = edit_distances(table, k, centres, (first, last))
    op = dr.gather(UInt32, table.op, k)
    r = dr.gather(Float, table.blend, k)
    limit = 2.0 * radius + r
    is_add, is_sub, is_paint = op == ADD, op == SUBTRACT, op == PAINT
    keep, dominates, new_acc = [], [], []
    for a, d in zip(acc, ds, strict=True):
        dominates.append(is_add & (a - d > limit))
        keep.append(dr.select(is_add, d - a < limit, dr.select(is_sub, a + d < limit, is_paint & (d - radius < r))))
        new_acc.append(dr.select(is_add, smin(a, d, r), dr.select(is_sub, smax(a, -d, r), a)))
    return k, (first, last), ds, keep, dominates, tuple(new_acc)


SPLIT_BUDGET = 1 << 25  # list entries reserved per chunk of parents in the single pass (128 MB)


def _cull_pass(table, index, begin, end, centres, radius, band, base, length, out):
    """The single pass over each parent's list for a row of children: child j of lane keeps its references, from
    its last dominating add on (a dominating add restarts the list), at ``out[base + j · length:]``, each stroke
    narrowed to the chords that can be its minimum within the child; returns (kept count, status) per child."""

    def body(i, acc, count):
        k, chords, ds, keep, dominates, acc = _cull_step(table, index, i, acc, centres, radius)
        firsts, lasts = edit_chord_ranges(table, k, centres, chords, ds, radius)
        new_count = []
        for j, (kp, dom) in enumerate(zip(keep, dominates, strict=True)):
            c = dr.select(dom, 0, count[j])
            dr.scatter(out, edit_ref(k, firsts[j], lasts[j]), base + j * length + c, active=kp)
            new_count.append(c + dr.select(kp, 1, 0))
        return i + 1, acc, tuple(new_count)

    n = dr.width(begin)
    state = (
        UInt32(begin),
        tuple(dr.full(Float, dr.inf, n) for _ in centres),
        tuple(dr.zeros(UInt32, n) for _ in centres),
    )
    _, acc, count = dr.while_loop(state, lambda i, *_: i < end, body)
    status = [UInt32(dr.select(a - radius > band, EMPTY, dr.select(a + radius < -band, FULL, SURFACE))) for a in acc]
    return count, status


def _copy_lists(source, first, count, target, offset):
    """``target[offset + i] = source[first + i]`` for ``i < count``, per lane."""

    def body(i):
        dr.scatter(target, dr.gather(UInt32, source, first + i), offset + i)
        return (i + 1,)

    dr.while_loop((dr.zeros(UInt32, dr.width(first)),), lambda i: i < count, body)


def _split(table, index, cells, begin, end, size, origin, h, dims, band, slack):
    """One level: the live children (size / 4) of ``cells`` with their culled lists, and the work done.

    One pass over each parent's list writes every child's list into room reserved for it (the parent's length),
    then the live children's lists are compacted; parents go in chunks of at most :data:`SPLIT_BUDGET` reserved
    entries, each compacted before the next is reserved."""
    child_size = size // 4
    step = dr.opaque(Float, child_size * h)
    radius = dr.opaque(Float, 0.5 * math.sqrt(3.0) * child_size * h + slack)
    lengths = np.atleast_1d((end - begin).numpy()).astype(np.int64)
    reserved = np.cumsum(lengths * CHILDREN)  # entries reserved up to and including each parent
    lists, cells_out, begin_out, end_out, at, first = [], [], [], [], 0, 0
    while first < len(lengths):
        before = reserved[first] - lengths[first] * CHILDREN
        stop = max(first + 1, int(np.searchsorted(reserved, before + SPLIT_BUDGET, "right")))
        chunk_cells, count, room, start = _split_chunk(
            table, index, cells, begin, end, first, stop, child_size, step, origin, radius, dims, band
        )
        first = stop
        total = int(dr.sum(count)[0]) if dr.width(count) else 0
        if not total:
            continue
        offset = dr.prefix_sum(count)
        compact = dr.zeros(UInt32, total)
        _copy_lists(room, start, count, compact, offset)
        dr.eval(compact)  # the chunk's reserved room is freed here
        lists.append(compact)
        cells_out.append(chunk_cells)
        begin_out.append(offset + dr.opaque(UInt32, at))
        end_out.append(offset + count + dr.opaque(UInt32, at))
        at += total
    if not lists:
        lists, cells_out, begin_out, end_out = [UInt32(0)], [dr.zeros(Array3u, 0)], [UInt32()], [UInt32()]
    out = dr.concat(lists)
    cells_out = Array3u(*(dr.concat([c[a] for c in cells_out]) for a in range(3)))
    begin_out, end_out = dr.concat(begin_out), dr.concat(end_out)
    dr.eval(out, begin_out, end_out, cells_out)
    return cells_out, begin_out, end_out, out, int(reserved[-1]), at


def _split_chunk(table, index, cells, begin, end, first, stop, child_size, step, origin, radius, dims, band):
    """Parents ``first ≤ p < stop`` of one level: (live child cells, their kept counts, the reserved lists, the
    first entry of each live child's list there)."""
    n_lanes = (stop - first) * (CHILDREN // ROW)
    lane = dr.arange(UInt32, n_lanes)
    parent, row = lane // 16 + dr.opaque(UInt32, first), lane % 16
    base = dr.gather(Array3u, cells, parent) * 4 + Array3u(0, row % 4, row // 4)
    coords = [base + Array3u(j, 0, 0) for j in range(ROW)]
    # Box of every node a child's blocks sample: nodes [size·c, size·c + size] (see sparse_field).
    centres = tuple(origin + (Array3f(c) + 0.5) * step for c in coords)
    p_begin, p_end = dr.gather(UInt32, begin, parent), dr.gather(UInt32, end, parent)
    length = p_end - p_begin
    lane_base = dr.prefix_sum(length * ROW)  # exclusive: the lane's reserved entries start here
    lists = dr.zeros(UInt32, max(int(dr.sum(length)[0]) * ROW, 1))
    count, status = _cull_pass(table, index, p_begin, p_end, centres, radius, band, lane_base, length, lists)
    dr.eval(count, status, lists)
    live = [(st == SURFACE) & dr.all(c * child_size < dims) for st, c in zip(status, coords, strict=True)]
    # Per-child arrays in child order (lane · ROW + j), then compaction of the live ones.
    child_id = [lane * ROW + j for j in range(ROW)]
    flat = [dr.zeros(t, n_lanes * ROW) for t in (Bool, UInt32, UInt32, Array3u)]
    for j in range(ROW):
        for target, value in zip(flat, (live[j], count[j], lane_base + j * length, coords[j]), strict=True):
            dr.scatter(target, value, child_id[j])
    keep = dr.compress(flat[0])
    return dr.gather(Array3u, flat[3], keep), dr.gather(UInt32, flat[1], keep), lists, dr.gather(UInt32, flat[2], keep)


LEAF_CHUNK = 1 << 16  # blocks folded per kernel launch: bounds the loop's temporaries
NO_BLOCK = 0xFFFFFFFF


def _apron_rows() -> np.ndarray:
    """The apron of a block (its 5³ samples less the 4³ nodes it owns) as 16 rows of 4 nodes, each row owned by
    one neighbour: (16, 3, 3) of (first node, step, neighbour offset). Rows 0-11 are the faces x, y, z = 4, four
    rows each; rows 12-14 the edges where two of them are 4; row 15 the corner (4, 4, 4), its 4 nodes one."""
    rows = []
    for axis in range(3):
        along, across = [a for a in range(3) if a != axis]
        for r in range(BLOCK):
            first, step, offset = [0, 0, 0], [0, 0, 0], [0, 0, 0]
            first[axis], first[across], step[along], offset[axis] = BLOCK, r, 1, 1
            rows.append((first, step, offset))
    for along in range(3):
        first, step = [BLOCK] * 3, [0, 0, 0]
        first[along], step[along] = 0, 1
        rows.append((first, step, [int(v == BLOCK) for v in first]))
    rows.append(([BLOCK] * 3, [0, 0, 0], [1, 1, 1]))
    return np.array(rows, dtype=np.uint32)


APRON_ROWS = _apron_rows()


def _apron_places() -> np.ndarray:
    """For each of the 5³ samples of a block, keyed ``(x · 5 + y) · 5 + z``: (apron row, position in the row), or
    (16, 0) for the 4³ nodes the block owns."""
    out = np.full((SAMPLES**3, 2), (len(APRON_ROWS), 0), dtype=np.uint32)
    for r, (first, step, _) in enumerate(APRON_ROWS):
        for i in range(BLOCK):
            key = ((first + step * i) * (SAMPLES * SAMPLES, SAMPLES, 1)).sum()
            if out[key, 0] == len(APRON_ROWS):  # the corner's 4 nodes are one: the first keeps it
                out[key] = (r, i)
    return out


APRON_PLACES = _apron_places()
MISSING = 1 << 31  # a row source with this bit is a folded row's index, not a neighbour block


def _leaf_samples(table, index, blocks, begin, end, origin, h):
    """Every block's 5³ samples in the x-major layout of sparse_field: (distance, material, apron rows folded).

    A block folds only the 4³ nodes it owns, over its own list. Its apron comes in rows of 4 nodes owned by one
    neighbour each (:data:`APRON_ROWS`): a row whose neighbour block exists is read from it; only the others are
    folded, over the block's own list, which holds for every node the block samples. Every list folds to the
    brute-force field exactly, so a row read from a neighbour is the one the block would fold. The layout is
    written one x-plane at a time: the owned nodes of slab x (two lanes per block and slab, 8 nodes each) are
    folded just before plane x is laid out from them and from the folded rows, and freed after it (slab 0 after
    plane 4, which reads it too), so the layout holds one slab beside the samples. (16 nodes per lane folded
    head_1k's owned nodes at 512 in 1.46 s against 1.63 s for 8, but head_50k at 1024 took 90.6 s against 57.8 s.)"""
    n_blocks = dr.width(blocks)
    if not n_blocks:  # a model with no surface at this resolution
        return dr.zeros(Float, 0), dr.zeros(UInt32, 0), 0

    def fold_into(d_out, m_out, b, nodes, places):
        """Fold the nodes (Array3u in the block, one per point of the lane) of blocks ``b`` into ``places``."""
        origin_node = dr.gather(Array3u, blocks, b) * BLOCK
        points = tuple(node_position(origin, h, origin_node + n) for n in nodes)
        samples = fold_points(
            table, points, edit_index=index, begin=dr.gather(UInt32, begin, b), end=dr.gather(UInt32, end, b)
        )
        values = [(s.distance, pack_material(s.albedo, s.roughness)) for s in samples]
        dr.eval(values)  # the loop runs once, then its outputs are placed
        for (d, m), place in zip(values, places, strict=True):
            dr.scatter(d_out, d, place)
            dr.scatter(m_out, m, place)
        dr.eval(d_out, m_out)

    def own_slab(x):
        """(distance, material) of every block's owned nodes (x, y, z), at ``b · 16 + z · 4 + y``."""
        d, m = dr.zeros(Float, n_blocks * BLOCK**2), dr.zeros(UInt32, n_blocks * BLOCK**2)
        for first, count in _chunks(2 * n_blocks, 4 * LEAF_CHUNK):
            lane = dr.arange(UInt32, count) + dr.opaque(UInt32, first)  # b · 2 + half of the slab
            b, z0 = lane // 2, (lane % 2) * 2
            nodes = [Array3u(x, y, z0 + z) for z in range(2) for y in range(BLOCK)]
            fold_into(d, m, b, nodes, [b * BLOCK**2 + n.z * BLOCK + n.y for n in nodes])
        return d, m

    rows = len(APRON_ROWS)
    start, step, offset = ([UInt32(APRON_ROWS[:, part, a]) for a in range(3)] for part in range(3))
    slot = dr.arange(UInt32, n_blocks * rows)
    b, r = slot // rows, slot % rows
    source = _block_lookup(blocks)(dr.gather(Array3u, blocks, b) + Array3u(*(dr.gather(UInt32, c, r) for c in offset)))
    missing = dr.compress(source == NO_BLOCK)
    folded = dr.width(missing)
    miss = dr.zeros(Float, max(folded, 1) * BLOCK), dr.zeros(UInt32, max(folded, 1) * BLOCK)
    if folded:
        dr.scatter(source, dr.arange(UInt32, folded) | MISSING, missing)
        for first, count in _chunks(folded, LEAF_CHUNK * rows):
            k = dr.arange(UInt32, count) + dr.opaque(UInt32, first)
            at = dr.gather(UInt32, missing, k)
            row = dr.gather(UInt32, r, at)
            first_node, node_step = (Array3u(*(dr.gather(UInt32, c, row) for c in part)) for part in (start, step))
            nodes = [first_node + node_step * i for i in range(BLOCK)]
            fold_into(*miss, dr.gather(UInt32, b, at), nodes, [k * BLOCK + i for i in range(BLOCK)])
    dr.eval(source)
    del slot, b, r, missing
    distance, material = dr.zeros(Float, n_blocks * SAMPLES_PER_BLOCK), dr.zeros(UInt32, n_blocks * SAMPLES_PER_BLOCK)
    slab = own_slab(0)
    for x in (0, BLOCK, 1, 2, 3):  # plane 4 reads slab 0 too
        if x not in (0, BLOCK):
            slab = None  # freed before the next is folded
            slab = own_slab(x)
        _lay_out_plane(distance, material, x, slab, miss, source, offset, n_blocks)
    return distance, material, folded


def band_voxels(distance, block_count: int, h: float) -> int:
    """Owned nodes of the blocks within ±1.5 voxels of the surface (the seed's VoxelCount)."""
    if not block_count:
        return 0
    plane = SAMPLES * SAMPLES
    lane = dr.arange(UInt32, plane * block_count)  # one x-plane of every block: x < 4 are the owned ones
    row = lane % plane
    owned = (row % SAMPLES < BLOCK) & (row // SAMPLES < BLOCK)
    band = dr.opaque(Float, BAND_VOXELS * h)
    count = 0
    for x in range(BLOCK):
        d = dr.gather(Float, distance, lane + dr.opaque(UInt32, x * plane * block_count))
        count += int(dr.count(owned & (dr.abs(d) <= band))[0])
    return count


def _lay_out_plane(distance, material, x, slab, miss, source, offset, n_blocks):
    """Plane x of the 5³ samples of every block (x-major layout of sparse_field), each read from slab x of the
    owned nodes (x mod 4: the block's, or a neighbour's) or from a folded apron row; the lanes find their block and
    sample by constant divisors."""
    rows, plane = len(APRON_ROWS), SAMPLES * SAMPLES
    lane = dr.arange(UInt32, n_blocks * plane)
    b, y, z = lane // plane, lane % SAMPLES, (lane % plane) // SAMPLES
    row, position = (dr.gather(UInt32, UInt32(APRON_PLACES[:, c]), (x * SAMPLES + y) * SAMPLES + z) for c in range(2))
    owned = row == rows
    row_source = dr.gather(UInt32, source, b * rows + row, ~owned)
    folded = ~owned & ((row_source & MISSING) != 0)
    shift = Array3u(*(dr.gather(UInt32, c, row, ~owned) * BLOCK for c in offset))  # 0 where the block owns it
    node = dr.select(owned, b, row_source) * BLOCK**2 + (z - shift.z) * BLOCK + (y - shift.y)
    at = dr.select(folded, (row_source & (MISSING - 1)) * BLOCK + position, node)
    target = lane + dr.opaque(UInt32, x * plane * n_blocks)
    for out, values, own in ((distance, miss[0], slab[0]), (material, miss[1], slab[1])):
        dr.scatter(
            out,
            dr.select(folded, dr.gather(type(out), values, at, folded), dr.gather(type(out), own, at, ~folded)),
            target,
        )
    dr.eval(distance, material)


def _chunks(n: int, size: int = LEAF_CHUNK):
    """(first, count) of each chunk of ``size`` of ``n`` items (blocks, by default)."""
    return [(first, min(size, n - first)) for first in range(0, n, size)]


def _block_lookup(blocks):
    """``owner(c)``: the index of the block at block coordinates ``c`` (Array3u, each at or above some block's),
    or :data:`NO_BLOCK`: a dense grid over the blocks' bounding box and one cell beyond it on the upper side (4
    bytes per cell: at most 70 MB for a surface that spans a 1024³ grid)."""
    if not dr.width(blocks):
        return lambda c: dr.full(UInt32, NO_BLOCK, dr.width(c))
    lo = [int(dr.min(v)[0]) for v in blocks]
    size = [int(dr.max(v)[0]) - low + 2 for v, low in zip(blocks, lo, strict=True)]
    grid = dr.full(UInt32, NO_BLOCK, size[0] * size[1] * size[2])
    low = Array3u(*(dr.opaque(UInt32, v) for v in lo))
    sx, sy, sz = (dr.opaque(UInt32, n) for n in size)

    def cell(c):
        return (c.z * sy + c.y) * sx + c.x

    dr.scatter(grid, dr.arange(UInt32, dr.width(blocks)), cell(blocks - low))

    def owner(c):
        c = c - low
        inside = (c.x < sx) & (c.y < sy) & (c.z < sz)
        return dr.select(inside, dr.gather(UInt32, grid, cell(c), inside), NO_BLOCK)

    return owner


def evaluate(
    model: Model,
    resolution: int | None = None,
    table: EditTable | None = None,
    keep_levels: bool = False,
    reuse=None,
    grid: Grid | None = None,
):
    """The model's field near its surface → (:class:`SparseField`, :class:`EvalStats`).

    ``resolution`` is voxels along the longest side of the bounds (default: the model's own sampling), or ``grid``
    (one that holds the model's bounds: :meth:`Grid.holds`) the grid itself. ``keep_levels`` keeps every level's
    cells and lists in the field (:attr:`SparseField.levels`). ``reuse``
    (:class:`shared_scene.field.incremental.Reuse`, for a previous field on the same grid) takes each level's new
    cells, hands back the level with the previous one's unchanged cells merged in and the cells still to split,
    and gives the leaves' samples from both.
    """
    table = table or EditTable.of(model.edits)
    grid = grid or grid_for(model, resolution)
    origin, h, dims = np.array(grid.origin), grid.voxel_size, grid.dims
    origin_v = Array3f(*grid.origin)
    dims_v = Array3u(*(dr.opaque(UInt32, n) for n in dims))
    slack = grid_slack(grid)
    band = dr.opaque(Float, BAND_VOXELS * h + slack)
    dr.sync_thread()
    start_time = time.perf_counter()

    cells = Array3u(UInt32(0), UInt32(0), UInt32(0))
    begin, end = dr.opaque(UInt32, 0), dr.opaque(UInt32, table.count)
    index = edit_ref(dr.arange(UInt32, table.count))
    size, cell_evals, levels, kept = grid.root, 0, [], []
    while size > BLOCK:
        if dr.width(cells):
            cells, begin, end, index, work, entries = _split(
                table, index, cells, begin, end, size, origin_v, h, dims_v, band, slack
            )
        else:
            cells, begin, end, index, work, entries = dr.zeros(Array3u, 0), UInt32(), UInt32(), UInt32(), 0, 0
        size //= 4
        cell_evals += work
        level = CellLevel(size, cells, begin, end, index)
        if reuse is not None:
            level, (cells, begin, end, index) = reuse.merge(level)
        levels.append({"size": size, "live": level.count, "list_entries": entries, "split": dr.width(cells)})
        kept.append(level)
    leaves = kept[-1] if kept else CellLevel(BLOCK, cells, begin, end, index)
    distance, material, apron_folds = _leaf_samples(table, index, cells, begin, end, origin, h)
    if reuse is not None:
        distance, material = reuse.samples(distance, material)
    n_blocks = leaves.count
    voxels = band_voxels(distance, n_blocks, h)
    dr.sync_thread()
    elapsed = time.perf_counter() - start_time
    lo, hi = model.extent()
    stats = EvalStats(
        ElementCount=table.count,
        BlockCount=n_blocks,
        BlockEvalCount=int(dr.sum(leaves.end - leaves.begin)[0]) if n_blocks else 0,
        VoxelCount=voxels,
        EvaluatorTime=elapsed,
        Resolution=int(round(float(np.max(hi - lo)) / h)),
        CellEvalCount=cell_evals,
        ApronRowFolds=apron_folds,
        ReusedBlocks=n_blocks - dr.width(cells),
        levels=levels,
    )
    field = SparseField(
        origin,
        h,
        dims,
        n_blocks,
        leaves.cells,
        distance,
        material,
        leaves.begin,
        leaves.end,
        leaves.index,
        tuple(kept) if keep_levels else None,
    )
    return field, stats
