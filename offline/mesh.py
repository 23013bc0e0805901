"""Surface nets over the evaluator's sparse band, with vertices projected onto the exact surface.

One vertex per sign-change dual voxel (8 grid samples not all of one sign), first at the mean of its edge
crossings, then moved onto the zero set by Newton steps ``p ← p - f(p) ∇f / |∇f|²`` of the exact field (the
vertex's block list, which is exact inside the block). One quad per grid edge whose ends differ in sign,
joining the four dual voxels around it, wound counter-clockwise seen from outside (the positive end); each
quad is split into two triangles along its shorter diagonal. The band holds every sign-change voxel (a tested
property of the evaluator), so every quad finds its four vertices and the mesh is closed.
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import EditTable, device_points, fold_points
from shared_scene.field.dual_grid import active_cells, corner_indices, crossing_mean, local_voxel
from shared_scene.field.sparse import BLOCK, SparseField

_m = array_module()
Float, UInt32, Array3f, Array3u = _m.Float, _m.UInt32, _m.Array3f, _m.Array3u

NEWTON_STEPS = 4
NEWTON_TOLERANCE = 1e-5  # voxels: a point this close to the zero set takes no further step
GRADIENT_STEP = 0.02  # voxels: the central-difference step of the exact field's gradient


@dataclass(frozen=True)
class Mesh:
    vertices: np.ndarray  # (V, 3) float64, world
    faces: np.ndarray  # (F, 3) uint32, counter-clockwise seen from outside
    block_of_vertex: np.ndarray  # (V,) the sparse block whose edit list is exact at the vertex


@dataclass(frozen=True)
class MeshError:
    """Geometric error against the exact field, in voxels of the mesh grid and in degrees."""

    vertex_mean: float
    vertex_max: float
    centroid_mean: float
    centroid_p99: float
    centroid_max: float
    normal_mean_deg: float
    normal_p99_deg: float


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
    """:func:`shared_scene.field.dual_grid.crossing_mean` in float64 of the (C, 8) corner distances."""
    mean = crossing_mean([_m.Float64(np.ascontiguousarray(values[:, i], dtype=np.float64)) for i in range(8)])
    return np.stack([v.numpy() for v in mean], -1)


def _block_coords(field: SparseField) -> np.ndarray:
    return np.stack([c.numpy() for c in field.block], -1).astype(np.int64)


def _block_keys(field: SparseField) -> tuple[np.ndarray, np.ndarray]:
    blocks = _block_coords(field)
    key = _key(blocks, np.array(field.dims) // BLOCK + 2)
    order = np.argsort(key)
    return key[order], order


def _key(coords: np.ndarray, dims: np.ndarray) -> np.ndarray:
    return coords[:, 0] + dims[0] * (coords[:, 1] + dims[1] * coords[:, 2])


def exact_samples(field: SparseField, table: EditTable, p: np.ndarray, offsets=(np.zeros(3),)) -> list:
    """The exact field (distance, albedo (N, 3), roughness) at ``p + o`` for each offset o: through the list of the
    stored block that contains p (exact there), or the whole edit list where no stored block does."""
    h = field.voxel_size
    keys, order = _block_keys(field)
    coords = np.floor((p - field.origin) / (BLOCK * h)).astype(np.int64)
    k = _key(np.clip(coords, 0, None), np.array(field.dims) // BLOCK + 2)
    pos = np.clip(np.searchsorted(keys, k), 0, max(len(keys) - 1, 0))
    stored = (keys[pos] == k) & (coords >= 0).all(-1)
    block = np.where(stored, order[pos], -1)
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


def surface_nets(field: SparseField, table: EditTable) -> Mesh:
    """The closed, consistently wound triangle mesh of the zero set of ``field`` (see the module docstring)."""
    nodes, blocks, values = _active_cells(field)
    if len(nodes) == 0:  # the surface misses every stored block
        return Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint32), np.zeros(0, dtype=np.int64))
    dims = np.array(field.dims, dtype=np.int64) + BLOCK
    key = _key(nodes, dims)
    order = np.argsort(key)
    key, nodes, blocks, values = key[order], nodes[order], blocks[order], values[order]

    local = _crossing_mean(values)
    vertices = _project(field, table, field.origin + (nodes + local) * field.voxel_size, blocks)

    quads = []
    for a in range(3):
        b, c = (a + 1) % 3, (a + 2) % 3
        lo_val, hi_val = values[:, 0], values[:, 1 << a]  # the cell's edge from its lower corner along a
        crossing = (lo_val < 0) != (hi_val < 0)
        start = nodes[crossing]
        ring = [
            start,
            start - np.eye(3, dtype=np.int64)[b],
            start - np.eye(3, dtype=np.int64)[b] - np.eye(3, dtype=np.int64)[c],
            start - np.eye(3, dtype=np.int64)[c],
        ]
        ids = []
        for cell in ring:
            k = _key(cell, dims)
            pos = np.clip(np.searchsorted(key, k), 0, len(key) - 1)
            if not np.array_equal(key[pos], k):
                raise RuntimeError("surface nets: a sign-change voxel is missing from the sparse band")
            ids.append(pos)
        quad = np.stack(ids, -1)
        outward = lo_val[crossing] < 0  # inside at the lower end: the surface faces +a
        quads.append(np.where(outward[:, None], quad, quad[:, ::-1]))
    quads = np.concatenate(quads)
    d02 = np.sum((vertices[quads[:, 0]] - vertices[quads[:, 2]]) ** 2, -1)
    d13 = np.sum((vertices[quads[:, 1]] - vertices[quads[:, 3]]) ** 2, -1)
    split = (d02 <= d13)[:, None]
    tri_a = np.where(split, quads[:, [0, 1, 2]], quads[:, [0, 1, 3]])
    tri_b = np.where(split, quads[:, [0, 2, 3]], quads[:, [1, 2, 3]])
    faces = np.concatenate([tri_a, tri_b]).astype(np.uint32)
    return Mesh(vertices, faces, blocks)


def unmatched_edges(faces: np.ndarray) -> int:
    """Directed edges without an opposite partner (multiset difference): 0 for a closed, consistently wound mesh."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]).astype(np.int64)
    n = int(e.max()) + 1
    forward = np.sort(e[:, 0] * n + e[:, 1])
    backward = np.sort(e[:, 1] * n + e[:, 0])
    if len(forward) != len(backward):
        return abs(len(forward) - len(backward))
    return int(np.count_nonzero(forward != backward))


def mesh_error(field: SparseField, table: EditTable, mesh: Mesh, max_faces: int | None = None) -> MeshError:
    """|f| at vertices and face centroids (voxels) and the angle between face normals and ∇f at centroids; over a
    seeded random subset of ``max_faces`` faces (and their vertices) when given."""
    h = field.voxel_size
    faces = mesh.faces
    if max_faces is not None and len(faces) > max_faces:
        faces = faces[np.random.default_rng(0).choice(len(faces), max_faces, replace=False)]
        mesh = Mesh(mesh.vertices, faces, mesh.block_of_vertex)
    tri = mesh.vertices[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(normal, axis=-1)
    keep = area > 0
    normal = normal[keep] / area[keep, None]
    f_c, grad = gradient(field, table, tri.mean(1)[keep])
    grad /= np.maximum(np.linalg.norm(grad, axis=-1, keepdims=True), 1e-12)
    angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(grad, normal), axis=-1), np.sum(grad * normal, -1)))
    fv = np.abs(exact_field(field, table, mesh.vertices[np.unique(faces)])[0]) / h
    fc = np.abs(f_c) / h
    return MeshError(
        vertex_mean=float(fv.mean()),
        vertex_max=float(fv.max()),
        centroid_mean=float(fc.mean()),
        centroid_p99=float(np.percentile(fc, 99)),
        centroid_max=float(fc.max()),
        normal_mean_deg=float(angle.mean()),
        normal_p99_deg=float(np.percentile(angle, 99)),
    )
