"""Dual contouring over the evaluator's sparse band: surface-nets topology, with vertices on the exact surface and on
its sharp edges and corners.

One vertex per sign-change dual voxel (8 grid samples not all of one sign); one quad per grid edge whose ends differ
in sign, joining the four dual voxels around it, wound counter-clockwise seen from outside (the positive end). The
band holds every sign-change voxel (a tested property of the evaluator), so every quad finds its four vertices and
the mesh is closed; vertex placement never changes that topology.

Placement (Hermite data from the exact field, each cell folding its block's list, exact there): every crossing edge
gets its exact zero and the unit gradient there; a cell's quadric (:mod:`offline.qef`) gives its vertex. A smooth cell
(normals within 30°) starts from the QEF minimiser clamped to the cell; a feature cell (an edge or a corner) from its
minimiser, which may lie up to :data:`FEATURE_REACH` voxel outside the cell where the edge passes just by it. Newton
steps ``p ← p - f(p) ∇f / |∇f|²`` then put every vertex on the zero set. A quad with a feature vertex is split along
the diagonal that lies on the surface (:func:`_triangulate`); a face that folds over (against its cells' normals) sends
its feature vertices back to the smooth placement. Faces keep their own flat normals (Mitsuba shades a mesh without
vertex normals by its face normals), so an edge stays sharp in the shading too.
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import EditTable, device_points, fold_points
from shared_scene.field.dual_grid import active_cells, corner_indices, crossing_mean, local_voxel
from shared_scene.field.sparse import BLOCK, SparseField

from .qef import Quadrics

_m = array_module()
Float, UInt32, Array3f, Array3u = _m.Float, _m.UInt32, _m.Array3f, _m.Array3u

NEWTON_STEPS = 4
NEWTON_TOLERANCE = 1e-5  # voxels: a point this close to the zero set takes no further step
GRADIENT_STEP = 0.02  # voxels: the central-difference step of the exact field's gradient
CROSSING_STEPS = 8  # regula-falsi steps for an edge's zero crossing
CROSSING_GRADIENT_STEP = 0.005  # voxels: small, so a crossing near a sharp edge sees one face only
FEATURE_SNAP = 0.25  # voxels: a feature point that projection moves further than this was not on a sharp feature
FEATURE_REACH = 1.5  # voxels: how far outside its cell a feature vertex may sit (where the edge passes just by it)
SLIVER_AREA = 0.05  # voxels²: a flipped face this small stays (reverting its vertices would bevel the edge instead)
OFF_SURFACE = 0.01  # voxels: a projected vertex further than this from the zero set tries its other start
FOLD_REPAIRS = 2  # rounds of returning the feature vertices of folded faces to the smooth placement


@dataclass(frozen=True)
class Mesh:
    vertices: np.ndarray  # (V, 3) float64, world
    faces: np.ndarray  # (F, 3) uint32, counter-clockwise seen from outside
    block_of_vertex: np.ndarray  # (V,) the sparse block whose edit list is exact at the vertex
    sharp: np.ndarray  # (V,) bool: the vertex sits on a sharp feature (edge or corner) placed by its QEF


@dataclass(frozen=True)
class MeshError:
    """Geometric error against the exact field, in voxels of the mesh grid and in degrees."""

    vertex_mean: float
    vertex_max: float
    centroid_mean: float
    centroid_p99: float
    centroid_max: float
    normal_mean_deg: float  # area-weighted, over the faces away from sharp features
    normal_p99_deg: float
    flipped_faces: int = 0  # faces turned more than 90° from ∇f (folds), of any size
    edge_faces: int = 0  # faces with a vertex on a sharp feature (Mesh.sharp), measured apart (area-weighted):
    edge_normal_mean_deg: float | None = None  # None where there are none
    edge_normal_p99_deg: float | None = None


def _active_cells(field: SparseField):
    """Active dual voxels (:mod:`shared_scene.field.dual_grid`): (lower-corner node (C, 3), block (C,), corner
    distances (C, 8))."""
    b, c = active_cells(field)
    if dr.width(b) == 0:
        return np.zeros((0, 3), dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros((0, 8), dtype=np.float32)
    values = np.stack([dr.gather(Float, field.distance, i).numpy() for i in corner_indices(field, b, c)], -1)
    b = b.numpy().astype(np.int64)
    nodes = _block_coords(field)[b] * BLOCK + np.stack(local_voxel(c.numpy().astype(np.int64)), -1)
    return nodes, b, values


def _crossing_mean(values: np.ndarray) -> np.ndarray:
    """:func:`shared_scene.field.dual_grid.crossing_mean` of the (C, 8) corner distances, as (C, 3)."""
    mean = crossing_mean([Float(np.ascontiguousarray(values[:, i])) for i in range(8)])
    return np.stack([c.numpy() for c in mean], -1).astype(np.float64)


def _block_coords(field: SparseField) -> np.ndarray:
    return np.stack([c.numpy() for c in field.block], -1).astype(np.int64)


def _block_keys(field: SparseField) -> tuple[np.ndarray, np.ndarray]:
    blocks = _block_coords(field)
    key = _key(blocks, np.array(field.dims) // BLOCK + 2)
    order = np.argsort(key)
    return key[order], order


def _key(coords: np.ndarray, dims: np.ndarray) -> np.ndarray:
    return coords[:, 0] + dims[0] * (coords[:, 1] + dims[1] * coords[:, 2])


def stored_block(field: SparseField, p: np.ndarray) -> np.ndarray:
    """(N,) the index of the stored block that contains each point (its list is exact there), -1 where none does."""
    keys, order = _block_keys(field)
    coords = np.floor((p - field.origin) / (BLOCK * field.voxel_size)).astype(np.int64)
    k = _key(np.clip(coords, 0, None), np.array(field.dims) // BLOCK + 2)
    pos = np.clip(np.searchsorted(keys, k), 0, max(len(keys) - 1, 0))
    return np.where((keys[pos] == k) & (coords >= 0).all(-1), order[pos], -1)


def exact_samples(field: SparseField, table: EditTable, p: np.ndarray, offsets=(np.zeros(3),)) -> list:
    """The exact field (distance, albedo (N, 3), roughness) at ``p + o`` for each offset o: through the list of the
    stored block that contains p (exact there), or the whole edit list where no stored block does."""
    block = stored_block(field, p)
    stored = block >= 0
    out = [(np.empty(len(p)), np.empty((len(p), 3)), np.empty(len(p))) for _ in offsets]
    for use_lists in (True, False):
        # Points grouped by block, so the lanes of a packet fold the same list.
        sel = np.nonzero(stored if use_lists else ~stored)[0]
        if not sel.size:
            continue
        sel = sel[np.argsort(block[sel], kind="stable")]
        q = p[sel]
        points = tuple(device_points(q + o) for o in offsets)
        if use_lists:
            blocks = UInt32(np.ascontiguousarray(block[sel], dtype=np.uint32))
            begin, end = dr.gather(UInt32, field.edit_begin, blocks), dr.gather(UInt32, field.edit_end, blocks)
            samples = fold_points(table, points, field.edit_index, begin, end)
        else:
            samples = fold_points(table, points)
        for (d, albedo, rough), s in zip(out, samples, strict=True):
            d[sel] = s.distance.numpy()
            albedo[sel] = np.stack([c.numpy() for c in s.albedo], -1)
            rough[sel] = s.roughness.numpy()
    return out


def exact_field(field: SparseField, table: EditTable, p: np.ndarray, offsets=(np.zeros(3),)) -> list[np.ndarray]:
    """The exact distance at ``p + o`` for each offset o (see :func:`exact_samples`)."""
    return [d for d, _, _ in exact_samples(field, table, p, offsets)]


def gradient(field: SparseField, table: EditTable, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(f, ∇f) of the exact field at ``p`` by central differences of step :data:`GRADIENT_STEP` voxel (small
    against curvature, large against float32 rounding of the distances)."""
    e = GRADIENT_STEP * field.voxel_size
    offsets = [np.zeros(3)] + [s * e * np.eye(3)[a] for a in range(3) for s in (1.0, -1.0)]
    f = exact_field(field, table, p, offsets)
    return f[0], np.stack([(f[1 + 2 * a] - f[2 + 2 * a]) / (2 * e) for a in range(3)], -1)


def _project(field: SparseField, table: EditTable, p: np.ndarray, blocks: np.ndarray) -> np.ndarray:
    """Newton steps onto the zero set in one Dr.Jit loop, each point folding its own block's list (exact there) and
    kept inside that block; the gradient is the central difference of :func:`gradient`. A point whose |f| is
    within the tolerance takes no further step."""
    if not len(p):
        return p
    order = np.argsort(blocks, kind="stable")  # the lanes of a packet fold the same list
    b = UInt32(np.ascontiguousarray(blocks[order], dtype=np.uint32))
    begin, end = dr.gather(UInt32, field.edit_begin, b), dr.gather(UInt32, field.edit_end, b)
    h = field.voxel_size
    lo = Array3f(
        *(Float(np.ascontiguousarray(c)) for c in (field.origin + _block_coords(field)[blocks[order]] * BLOCK * h).T)
    )
    hi = lo + BLOCK * h
    e = GRADIENT_STEP * h
    axes = [Array3f(*(e if i == a else 0.0 for i in range(3))) for a in range(3)]
    tolerance = NEWTON_TOLERANCE * h

    def step(i, x, done):
        probes = (x, *(x + s * d for d in axes for s in (1.0, -1.0)))
        f = [sample.distance for sample in fold_points(table, probes, field.edit_index, begin, end)]
        g = Array3f(*((f[1 + 2 * a] - f[2 + 2 * a]) / (2 * e) for a in range(3)))
        done |= dr.abs(f[0]) <= tolerance
        moved = dr.clip(x - g * (f[0] / dr.maximum(dr.squared_norm(g), 1e-12)), lo, hi)
        return i + 1, dr.select(done, x, moved), done

    x = device_points(p[order])
    _, x, _ = dr.while_loop(
        (UInt32(0), x, dr.zeros(_m.Bool, len(p))), lambda i, x, done: (i < NEWTON_STEPS) & ~done, step
    )
    out = np.empty_like(p)
    out[order] = np.stack([c.numpy() for c in x], -1)
    return out


def _edge_crossings(field: SparseField, table: EditTable, p0: np.ndarray, axis: np.ndarray, d0, d1, blocks):
    """Hermite data of grid edges ``p0 → p0 + h e_axis`` whose stored end distances ``d0``, ``d1`` differ in sign:
    the exact field's zero on the edge by the Illinois variant of regula falsi (bracketed, so it stays on the edge)
    and the unit gradient there by central differences of :data:`CROSSING_GRADIENT_STEP`, each edge folding the list
    of the block of its cell (exact on the cell). Returns (points (E, 3), normals (E, 3))."""
    if not len(p0):
        return np.zeros((0, 3)), np.zeros((0, 3))
    order = np.argsort(blocks, kind="stable")  # the lanes of a packet fold the same list
    b = UInt32(np.ascontiguousarray(blocks[order], dtype=np.uint32))
    begin, end = dr.gather(UInt32, field.edit_begin, b), dr.gather(UInt32, field.edit_end, b)
    h = field.voxel_size
    origin, step = device_points(p0[order]), device_points(h * np.eye(3)[axis[order]])
    tolerance = NEWTON_TOLERANCE * h

    def distance(points):
        return [s.distance for s in fold_points(table, points, field.edit_index, begin, end)]

    def refine(i, ta, fa, tb, fb, t, side, done):
        (f,) = distance((origin + step * t,))
        done |= dr.abs(f) <= tolerance
        on_a = (f < 0) == (fa < 0)  # the new point replaces the end of its own sign
        # Illinois: the end kept twice in a row has its value halved, so the bracket shrinks from both sides.
        fb = dr.select(on_a & (side == 1), fb * 0.5, fb)
        fa = dr.select(~on_a & (side == -1), fa * 0.5, fa)
        ta, fa = dr.select(on_a, t, ta), dr.select(on_a, f, fa)
        tb, fb = dr.select(on_a, tb, t), dr.select(on_a, fb, f)
        side = dr.select(on_a, 1, -1)
        moved = ta - fa * (tb - ta) / (fb - fa)
        return i + 1, ta, fa, tb, fb, dr.select(done, t, moved), side, done

    fa, fb = Float(np.ascontiguousarray(d0[order])), Float(np.ascontiguousarray(d1[order]))
    ta, tb = dr.zeros(Float, len(p0)), Float(1.0) + dr.zeros(Float, len(p0))
    state = (UInt32(0), ta, fa, tb, fb, fa / (fa - fb), dr.zeros(_m.Int32, len(p0)), dr.zeros(_m.Bool, len(p0)))
    t = dr.while_loop(state, lambda i, *rest: (i < CROSSING_STEPS) & ~rest[-1], refine)[5]
    x = origin + step * t
    e = CROSSING_GRADIENT_STEP * h
    f = distance(tuple(x + Array3f(*(s * e if k == a else 0.0 for k in range(3))) for a in range(3) for s in (1, -1)))
    g = dr.normalize(Array3f(*(f[2 * a] - f[2 * a + 1] for a in range(3))))
    points, normals = np.empty_like(p0), np.empty_like(p0)
    points[order] = np.stack([c.numpy() for c in x], -1)
    normals[order] = np.stack([c.numpy() for c in g], -1)
    return points, normals


@dataclass(frozen=True)
class _Quads:
    """The dual quads of the crossing grid edges: ``ring`` (Q, 4) cell indices, counter-clockwise seen from outside;
    ``lower`` (Q,) the cell whose lower corner starts the edge, ``axis`` (Q,) its direction."""

    ring: np.ndarray
    lower: np.ndarray
    axis: np.ndarray


def _quads(nodes: np.ndarray, values: np.ndarray, key: np.ndarray, dims: np.ndarray) -> _Quads:
    """One quad per grid edge whose ends differ in sign (the module docstring), found through the sorted cell keys."""
    rings, lowers, axes = [], [], []
    unit = np.eye(3, dtype=np.int64)
    for a in range(3):
        b, c = (a + 1) % 3, (a + 2) % 3
        lo_val, hi_val = values[:, 0], values[:, 1 << a]  # the cell's edge from its lower corner along a
        lower = np.nonzero((lo_val < 0) != (hi_val < 0))[0]
        start = nodes[lower]
        ids = []
        for cell in (start, start - unit[b], start - unit[b] - unit[c], start - unit[c]):
            k = _key(cell, dims)
            pos = np.clip(np.searchsorted(key, k), 0, len(key) - 1)
            if not np.array_equal(key[pos], k):
                raise RuntimeError("surface nets: a sign-change voxel is missing from the sparse band")
            ids.append(pos)
        ring = np.stack(ids, -1)
        outward = lo_val[lower] < 0  # inside at the lower end: the surface faces +a
        rings.append(np.where(outward[:, None], ring, ring[:, ::-1]))
        lowers.append(lower)
        axes.append(np.full(len(lower), a))
    return _Quads(np.concatenate(rings), np.concatenate(lowers), np.concatenate(axes))


def _triangulate(field: SparseField, table: EditTable, ring, vertices, placed, normal) -> np.ndarray:
    """Two triangles per quad, split along one diagonal. A quad with a feature vertex (``placed``) takes the split
    that folds fewer faces (:func:`_flipped`), then the one whose diagonal's midpoint lies closer to the exact surface
    (across a sharp edge the other diagonal cuts through the solid or the air); every other quad, and a tie, the
    shorter diagonal."""
    splits = [(ring[:, [0, 1, 2]], ring[:, [0, 2, 3]]), (ring[:, [0, 1, 3]], ring[:, [1, 2, 3]])]  # along 02, 13
    d02 = np.sum((vertices[ring[:, 0]] - vertices[ring[:, 2]]) ** 2, -1)
    d13 = np.sum((vertices[ring[:, 1]] - vertices[ring[:, 3]]) ** 2, -1)
    along02 = d02 <= d13
    feature = np.nonzero(placed[ring].any(-1))[0]
    if len(feature):
        h, v = field.voxel_size, vertices[ring[feature]]
        folds02, folds13 = (
            sum(_flipped(t[feature], vertices, normal, h).astype(int) for t in split) for split in splits
        )
        f02, f13 = (np.abs(exact_field(field, table, 0.5 * (v[:, i] + v[:, i + 2]))[0]) for i in (0, 1))
        closer = np.where(np.abs(f02 - f13) > NEWTON_TOLERANCE * h, f02 < f13, along02[feature])
        along02[feature] = np.where(folds02 != folds13, folds02 < folds13, closer)
    pick = along02[:, None]
    return np.concatenate([np.where(pick, a, b) for a, b in zip(*splits, strict=True)]).astype(np.uint32)


def _flipped(faces: np.ndarray, vertices: np.ndarray, normal: np.ndarray, h: float) -> np.ndarray:
    """Faces facing against the summed crossing normals of their three cells (folded by a misplaced vertex), but for
    slivers under :data:`SLIVER_AREA`: a vertex that crowds its neighbour on an edge line folds such a sliver, and
    reverting it would bevel the edge for several voxels, which costs far more of the surface."""
    tri = vertices[faces]
    face_normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    sliver = np.linalg.norm(face_normal, axis=-1) <= 2 * SLIVER_AREA * h * h
    return (np.einsum("ij,ij->i", face_normal, normal[faces].sum(1)) < 0) & ~sliver


def surface_nets(field: SparseField, table: EditTable, features: bool = True) -> Mesh:
    """The closed, consistently wound triangle mesh of the zero set of ``field`` (see the module docstring);
    ``features=False`` is plain surface nets, every vertex projected from its cell's mean of linear edge crossings
    (:func:`shared_scene.field.dual_grid.crossing_mean`), which bevels sharp edges; it still marks the feature
    vertices ``sharp``, so :func:`mesh_error` can tell what the bevel costs."""
    nodes, blocks, values = _active_cells(field)
    if len(nodes) == 0:  # the surface misses every stored block
        empty = np.zeros(0, dtype=bool)
        return Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint32), np.zeros(0, dtype=np.int64), empty)
    dims = np.array(field.dims, dtype=np.int64) + BLOCK
    key = _key(nodes, dims)
    order = np.argsort(key)
    key, nodes, blocks, values = key[order], nodes[order], blocks[order], values[order]
    quads = _quads(nodes, values, key, dims)

    h, corner = field.voxel_size, field.origin + nodes * field.voxel_size
    lower_value = values[quads.lower, 0]
    upper_value = values[quads.lower, 1 << quads.axis]
    p, n = _edge_crossings(field, table, corner[quads.lower], quads.axis, lower_value, upper_value, blocks[quads.lower])
    quadrics = Quadrics.accumulate(len(nodes), quads.ring.ravel(), np.repeat(p, 4, 0), np.repeat(n, 4, 0))
    # Feature cells: the QEF minimiser, within reach of the cell, projected through the list of the block that holds
    # it. One out of reach, or one that projection moves far (a smooth, tightly curved cell), is no feature.
    sharp = quadrics.feature_rank() >= 2
    qef_point = quadrics.minimiser(corner, corner + h)
    minimiser = qef_point[sharp]
    qef = np.clip(minimiser, corner[sharp] - FEATURE_REACH * h, corner[sharp] + (1 + FEATURE_REACH) * h)
    home = stored_block(field, qef)
    on_feature = _project(field, table, qef, np.where(home >= 0, home, blocks[sharp]))
    snapped = (np.linalg.norm(on_feature - qef, axis=-1) <= FEATURE_SNAP * h) & (qef == minimiser).all(-1)
    snapped &= np.abs(exact_field(field, table, on_feature)[0]) <= OFF_SURFACE * h
    sharp[sharp] = snapped
    smooth_start = np.clip(qef_point, corner, corner + h) if features else corner + _crossing_mean(values) * h
    placed = sharp.copy() if features else np.zeros_like(sharp)
    vertices = np.empty_like(smooth_start)
    if features:
        vertices[sharp] = on_feature[snapped]
    vertices[~placed] = _project(field, table, smooth_start[~placed], blocks[~placed])
    # A smooth vertex left off the surface (a thin sheet's opposite normals) retries from the crossing mean.
    smooth = np.nonzero(~placed)[0]
    off = np.abs(exact_field(field, table, vertices[smooth])[0]) if features else np.zeros(len(smooth))
    miss, off = smooth[off > OFF_SURFACE * h], off[off > OFF_SURFACE * h]
    if len(miss):
        retry = _project(field, table, corner[miss] + _crossing_mean(values[miss]) * h, blocks[miss])
        closer = np.abs(exact_field(field, table, retry)[0]) < off
        vertices[miss[closer]] = retry[closer]
    faces = _triangulate(field, table, quads.ring, vertices, placed, quadrics.normal)
    # A folded face returns its feature vertices that sit outside their cells to the smooth placement, or, where it
    # has none, all of its feature vertices.
    for _ in range(FOLD_REPAIRS):
        folded = faces[_flipped(faces, vertices, quadrics.normal, h)]
        outside = placed & ~((vertices >= corner) & (vertices <= corner + h)).all(-1)
        strays = outside[folded].any(-1)
        moved = np.zeros_like(placed)
        moved[folded[strays].ravel()] = True
        moved &= outside
        moved[folded[~strays].ravel()] = True
        moved &= placed
        if not moved.any():
            break
        placed &= ~moved
        vertices[moved] = _project(field, table, smooth_start[moved], blocks[moved])
        faces = _triangulate(field, table, quads.ring, vertices, placed, quadrics.normal)
    return Mesh(vertices, faces, blocks, placed if features else sharp)


def unmatched_edges(faces: np.ndarray) -> int:
    """Directed edges without an opposite partner (multiset difference): 0 for a closed, consistently wound mesh,
    the empty one included."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]).astype(np.int64)
    if not len(e):
        return 0
    n = int(e.max()) + 1
    forward = np.sort(e[:, 0] * n + e[:, 1])
    backward = np.sort(e[:, 1] * n + e[:, 0])
    if len(forward) != len(backward):
        return abs(len(forward) - len(backward))
    return int(np.count_nonzero(forward != backward))


def mesh_error(field: SparseField, table: EditTable, mesh: Mesh, max_faces: int | None = None) -> MeshError:
    """|f| at vertices and face centroids (voxels) and the angle between face normals and ∇f at centroids, weighted
    by face area (a sliver's normal is noise and shades next to nothing: per face, the slivers that dual contouring
    leaves along an edge line would rule the percentiles), apart for faces touching a sharp vertex; over a seeded
    random subset of ``max_faces`` faces (and their vertices) when given."""
    h = field.voxel_size
    faces = mesh.faces
    if max_faces is not None and len(faces) > max_faces:
        faces = faces[np.random.default_rng(0).choice(len(faces), max_faces, replace=False)]
    tri = mesh.vertices[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(normal, axis=-1)
    keep = area > 0
    normal, area = normal[keep] / area[keep, None], area[keep]
    f_c, grad = gradient(field, table, tri.mean(1)[keep])
    grad /= np.maximum(np.linalg.norm(grad, axis=-1, keepdims=True), 1e-12)
    angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(grad, normal), axis=-1), np.sum(grad * normal, -1)))
    at_edge = mesh.sharp[faces[keep]].any(-1)
    fv = np.abs(exact_field(field, table, mesh.vertices[np.unique(faces)])[0]) / h
    fc = np.abs(f_c) / h
    return MeshError(
        vertex_mean=float(fv.mean()),
        vertex_max=float(fv.max()),
        centroid_mean=float(fc.mean()),
        centroid_p99=float(np.percentile(fc, 99)),
        centroid_max=float(fc.max()),
        normal_mean_deg=_weighted(np.average, angle[~at_edge], area[~at_edge]) or 0.0,
        normal_p99_deg=_weighted(_weighted_p99, angle[~at_edge], area[~at_edge]) or 0.0,
        flipped_faces=int(np.count_nonzero(angle > 90.0)),
        edge_faces=int(np.count_nonzero(at_edge)),
        edge_normal_mean_deg=_weighted(np.average, angle[at_edge], area[at_edge]),
        edge_normal_p99_deg=_weighted(_weighted_p99, angle[at_edge], area[at_edge]),
    )


def _weighted(statistic, values: np.ndarray, weights: np.ndarray) -> float | None:
    """``statistic(values, weights=weights)`` as a float, None where there are no values."""
    return float(statistic(values, weights=weights)) if values.size else None


def _weighted_p99(values: np.ndarray, weights: np.ndarray) -> float:
    """The smallest value below which at least 99 % of the total weight lies."""
    order = np.argsort(values)
    cumulative = np.cumsum(weights[order])
    return values[order][np.searchsorted(cumulative, 0.99 * cumulative[-1])]
