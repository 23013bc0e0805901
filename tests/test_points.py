"""Point clouds: one point per surface voxel on the surface, Hilbert-ordered clusters, packing within its bounds."""

from __future__ import annotations

import drjit as dr
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from strategies import models

from realtime.hilbert import hilbert_index
from realtime.lod import build_lods, level_resolutions
from realtime.points import (
    CLUSTER_SIZE,
    GROUP_SIZE,
    JUMP_BRICKS,
    POSITION_BITS,
    build,
    decode_error,
    geometry_fields,
    octahedral_decode,
    octahedral_encode,
    pack_geometry,
)
from shared_scene.backend import array_module
from shared_scene.field import EditTable, evaluate, evaluate_points
from shared_scene.field.sparse import unpack_material
from shared_scene.primitives import Cuboid, Ellipsoid, Markoid, Torus
from shared_scene.scene import Model

_m = array_module()
Array3f, Array2f, Float, UInt32 = _m.Array3f, _m.Array2f, _m.Float, _m.UInt32


def np3(v) -> np.ndarray:
    return np.stack([c.numpy() for c in v], -1).astype(np.float64)


def table_of(model):
    return EditTable.of(model.edits)


@pytest.mark.parametrize("bits", [1, 2, 4])
def test_hilbert_index_is_a_face_adjacent_bijection_with_aligned_runs(bits):
    n = 1 << bits
    cells = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3)
    h = hilbert_index(cells, bits)
    assert np.array_equal(np.sort(h), np.arange(n**3, dtype=np.uint64))
    walk = cells[np.argsort(h)]
    assert np.all(np.abs(np.diff(walk, axis=0)).sum(1) == 1)  # each step moves to a face neighbour
    if bits >= 2:
        brick = walk // 2  # every aligned 2³ sub-cube is one run of 8 consecutive indices
        runs = np.flatnonzero(np.any(np.diff(brick, axis=0) != 0, axis=1)) + 1
        assert np.all(np.diff(np.concatenate([[0], runs, [len(walk)]])) == 8)


def dense_sign_change_voxels(model, field) -> int:
    """Sign-change dual voxels of the exact field sampled densely on the evaluator's own grid."""
    nodes = np.stack(np.meshgrid(*[np.arange(n) for n in field.dims], indexing="ij"), -1).reshape(-1, 3)
    u = _m.Array3u(*(UInt32(np.ascontiguousarray(nodes[:, i], dtype=np.uint32)) for i in range(3)))
    p = np3(field.node_position(u))  # the evaluator's own float32 node formula: the same sample points
    d = evaluate_points(table_of(model), p)[0].reshape(field.dims) < 0
    corners = [
        d[x : d.shape[0] - 1 + x, y : d.shape[1] - 1 + y, z : d.shape[2] - 1 + z] for x, y, z in np.ndindex(2, 2, 2)
    ]
    some, every = np.logical_or.reduce(corners), np.logical_and.reduce(corners)
    return int((some & ~every).sum())


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(models())
def test_one_point_per_sign_change_voxel(model):
    field, _ = evaluate(model, 24)
    assume(np.prod(field.dims) < 2e6)  # a dense count over very loose bounds would take minutes
    cloud, _ = build(field)
    assert cloud.point_count == dense_sign_change_voxels(model, field)


def test_points_lie_on_the_sphere_with_its_normals():
    model = Model(
        name="ball", edits=(Ellipsoid(radii=(0.5,) * 3, albedo=(0.2, 0.6, 0.3), roughness=0.7),), resolution=48
    )
    field, _ = evaluate(model)
    _, pts = build(field)
    p, n = np3(pts.position), np3(pts.normal)
    r = np.linalg.norm(p, axis=1)
    assert np.abs(r - 0.5).max() < 0.02 * field.voxel_size  # the trilinear surface of a sphere at 48 voxels
    angle = np.degrees(np.arccos(np.clip((n * p / r[:, None]).sum(1), -1, 1)))
    assert angle.max() < 2.0
    albedo, roughness = unpack_material(pts.material)
    np.testing.assert_allclose(np3(albedo), np.broadcast_to([0.2, 0.6, 0.3], p.shape), atol=3e-3)  # 8-bit sRGB
    np.testing.assert_allclose(roughness.numpy(), 0.7, atol=0.5 / 255)


def trilinear(field, voxel: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The trilinear interpolant of the stored samples at points ``p``, each in dual voxel ``voxel`` (its lower
    corner node), in NumPy: an independent evaluation of the surface the points are meant to lie on."""
    stored = dict(zip(map(tuple, field.sample_nodes()), field.distance.numpy(), strict=True))
    t = (p - field.origin) / field.voxel_size - voxel
    out = np.zeros(len(p))
    for corner in np.ndindex(2, 2, 2):
        weight = np.prod([t[:, a] if c else 1.0 - t[:, a] for a, c in enumerate(corner)], axis=0)
        out += weight * np.array([stored[tuple(v)] for v in voxel + corner])
    return out


THIN_TORUS = Model(  # found by hypothesis: a tube one voxel thick, whose trilinear surface lies 0.13 h off the true one
    name="thin", edits=(Torus(major_radius=0.3, minor_radius=0.02),), resolution=32
)


NESTED_TORI = Model(  # found by hypothesis: Newton's clamp held 4 points on a voxel face 0.066 h off the surface
    name="nested",
    edits=(
        Torus(scale=0.5, major_radius=0.4, minor_radius=0.0625),
        Torus(major_radius=0.4, minor_radius=0.1),
    ),
    resolution=32,
)


FAR_BOUNDS = Model(  # found by hypothesis: a blend far larger than its shape puts the grid's origin 130 m out
    name="far",
    edits=(Ellipsoid(radii=(0.3,) * 3), Markoid(blend=1.0, scale=0.2, powers=(8.0, 8.0, 8.0))),
    resolution=32,
)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(models())
@example(model=THIN_TORUS)
@example(model=NESTED_TORI)
@example(model=FAR_BOUNDS)
def test_points_lie_on_the_trilinear_surface(model):
    """Each point is a zero of its dual voxel's trilinear interpolant, to 1e-4 h and the float32 rounding of its
    position (4 ulp of the largest coordinate: a blend far larger than its shape puts the grid's origin far out).
    The Newton steps converged, or the bisection found the points the clamp held on a face; a point left at its
    crossings' mean would be up to a voxel off it."""
    field, _ = evaluate(model, 32)
    _, pts = build(field)
    if dr.width(pts.position) == 0:
        return
    p = np3(pts.position).astype(np.float64)
    f = trilinear(field, np3(pts.voxel).astype(np.int64), p)
    rounding = 4 * np.spacing(np.float32(max(np.abs(field.origin).max(), np.abs(p).max())))
    assert np.abs(f).max() < 1e-4 * field.voxel_size + rounding


@pytest.mark.parametrize("voxels", [1.0, 1.5, 2.5, 4.0])
def test_the_trilinear_surface_is_off_the_true_one_by_the_interpolation_error(voxels):
    """On a tube of minor radius r, trilinear interpolation misses the curved field by about h² f''/8 = h²/(8 r):
    the points' median |f| is that, to 25 %. (The bound 0.1 h once asserted holds only where r > 1.25 h: a tube one
    voxel thick, found by hypothesis, sits 0.13 h off; the points are right and the bound was not.)"""
    h = 0.6 / 32
    model = Model(name="tube", edits=(Torus(major_radius=0.3, minor_radius=voxels * h),), voxel_size=h)
    field, _ = evaluate(model)
    _, pts = build(field)
    d = evaluate_points(table_of(model), np3(pts.position))[0]
    expected = field.voxel_size**2 / (8 * voxels * h)
    assert abs(np.median(np.abs(d)) / expected - 1.0) < 0.25


def test_clusters_partition_hilbert_ordered_bricks_without_spanning_jumps():
    """Clusters cut the Hilbert order at jumps, each stored in bit-reversed rank order, with boxes, cones, groups."""
    model = Model(
        name="m",
        edits=(
            Ellipsoid(radii=(0.5, 0.35, 0.4)),
            Torus(major_radius=0.3, minor_radius=0.08, translation=(0, 0.5, 0)),
            Cuboid(half_extents=(0.1,) * 3, translation=(0.9, 0, 0)),
        ),
        resolution=64,
    )
    field, _ = evaluate(model)
    cloud, pts = build(field)
    begin, count = cloud.cluster_begin.numpy().astype(np.int64), cloud.cluster_count.numpy().astype(np.int64)
    assert count.max() <= CLUSTER_SIZE and count.min() >= 1
    assert begin[0] == 0 and np.all(begin[1:] == begin[:-1] + count[:-1]) and begin[-1] + count[-1] == cloud.point_count
    cluster = np.repeat(np.arange(len(count)), count)
    voxel = np3(pts.voxel).astype(np.int64)
    curve = hilbert_index(voxel, int(np.ceil(np.log2(voxel.max() + 1)))).astype(np.int64)
    run = np.lexsort((curve, cluster))  # each cluster's points along the curve
    rank = np.empty_like(run)
    rank[run] = np.arange(len(run)) - begin[cluster[run]]
    reversed_rank = np.array([int(f"{r:08b}"[::-1], 2) for r in rank])
    assert np.all(np.diff(reversed_rank)[cluster[1:] == cluster[:-1]] > 0)  # stored in bit-reversed rank order
    brick = voxel[run] // 4
    assert np.all(np.diff(hilbert_index(brick, 8).astype(np.int64)) >= 0)  # bricks in Hilbert order
    step = np.abs(np.diff(brick, axis=0)).max(1)
    same = cluster[1:] == cluster[:-1]
    assert step[same].max() <= JUMP_BRICKS  # no cluster spans a jump
    full_before_jump = count[:-1] == CLUSTER_SIZE  # a cluster that ends short is followed by a jump
    short_end = begin[1:][~full_before_jump]
    assert np.all(step[short_end - 1] > JUMP_BRICKS)
    assert cloud.brick_count == len(np.unique(brick, axis=0))
    lo, hi, p, n = np3(cloud.box_lo), np3(cloud.box_hi), np3(pts.position), np3(pts.normal)
    assert np.all(p >= lo[cluster] - 1e-7) and np.all(p <= hi[cluster] + 1e-7)
    axis, cos = np3(cloud.cone_axis), cloud.cone_cos.numpy()
    assert np.all((n * axis[cluster]).sum(1) >= cos[cluster] - 1e-5)
    g_begin, g_count = cloud.group_begin.numpy().astype(np.int64), cloud.group_count.numpy().astype(np.int64)
    assert g_count.max() <= GROUP_SIZE and g_begin[0] == 0 and g_begin[-1] + g_count[-1] == cloud.cluster_total
    assert np.all(g_begin[1:] == g_begin[:-1] + g_count[:-1])
    group = np.repeat(np.arange(len(g_count)), g_count)  # the hierarchy: group boxes hold their clusters' boxes
    assert np.all(np3(cloud.group_lo)[group] <= lo) and np.all(np3(cloud.group_hi)[group] >= hi)


def test_packing_round_trips_within_its_bounds():
    model = Model(
        name="m",
        edits=(Ellipsoid(radii=(0.5, 0.3, 0.4)), Cuboid(half_extents=(0.3,) * 3, translation=(0.4, 0, 0), blend=0.1)),
        resolution=64,
    )
    field, _ = evaluate(model)
    cloud, pts = build(field)
    err = decode_error(cloud, pts)
    extent = (np3(cloud.box_hi) - np3(cloud.box_lo)).max() / field.voxel_size
    step = extent / ((1 << POSITION_BITS) - 1)
    assert err.position_max <= np.sqrt(3) * step / 2 + 1e-4
    assert err.normal_max_deg < 2.0 and err.normal_mean_deg < 1.0
    assert cloud.bytes_per_point == 8.0 and dr.width(cloud.geometry) == dr.width(cloud.material) == cloud.point_count


def test_octahedral_normals_cover_the_sphere():
    rng = np.random.default_rng(4)
    v = rng.normal(size=(20000, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    n = Array3f(*(Float(np.ascontiguousarray(v[:, i], dtype=np.float32)) for i in range(3)))
    back = np3(octahedral_decode(octahedral_encode(n)))
    assert np.abs(back - v).max() < 1e-5


def packed_normals(v: np.ndarray) -> np.ndarray:
    """Unit normals (N, 3) through :func:`pack_geometry` and back."""
    n = Array3f(*(Float(np.ascontiguousarray(v[:, i], dtype=np.float32)) for i in range(3)))
    origin = Array3f(0.0, 0.0, 0.0)
    _, back = geometry_fields(pack_geometry(origin + 0.5, n, origin, origin + 1.0))
    return np3(back)


def test_packed_normals_keep_the_axes_exactly_and_err_less_than_rounding():
    """The six axes decode exactly (a flat floor's normal is +y, not 0.455° off as on 128 levels); over 200k random
    directions the error is at most 1.3° and its mean below 0.674°, what rounding on 128 levels gave (measured
    0.635° and 1.27°)."""
    axes = np.concatenate([np.eye(3), -np.eye(3)])
    assert np.array_equal(packed_normals(axes), axes)
    rng = np.random.default_rng(0)
    v = rng.normal(size=(200_000, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    angle = np.degrees(np.arccos(np.clip((packed_normals(v) * v).sum(1), -1.0, 1.0)))
    assert angle.max() < 1.3 and angle.mean() < 0.674, (angle.max(), angle.mean())


def test_each_level_is_its_own_evaluation():
    """Level l is the cloud of the field evaluated at resolution / 2^l (not a decimation of level 0)."""
    model = Model(name="m", edits=(Ellipsoid(radii=(0.5, 0.35, 0.4)),), resolution=64)
    lods = build_lods(model)
    assert lods.resolutions == tuple(level_resolutions(model)) == (64, 32, 16)
    for res, cloud, stats in zip(lods.resolutions, lods.levels, lods.stats, strict=True):
        direct, _ = build(evaluate(model, res)[0])
        assert np.array_equal(cloud.geometry.numpy(), direct.geometry.numpy())
        assert stats.ClusterCount == cloud.cluster_total and stats.BrickCount == cloud.brick_count
    counts = [c.point_count for c in lods.levels]
    assert all(2.5 < a / b < 6 for a, b in zip(counts, counts[1:], strict=False))  # a surface: ≈ 4× per level


def test_a_level_that_loses_a_thin_feature_is_dropped():
    """A slab thinner than a coarse voxel vanishes from that level's sign changes; the level is not kept."""
    slab = Model(name="slab", edits=(Cuboid(half_extents=(2.0, 0.03, 2.0)),), resolution=128)
    lods = build_lods(slab)
    assert lods.resolutions[-1] >= 32 and all(c.point_count > 0 for c in lods.levels)
