"""Point clouds from the sparse field: one point per surface voxel, in Hilbert-ordered clusters of ≤ 256 points.

Points. A dual voxel (2×2×2 samples) whose corner distances change sign holds one point, placed on the voxel's
trilinear surface with its normal and material there (:func:`shared_scene.field.surface_points.surface_points`, which
a loose model's seeds take too).

Clusters. Points are sorted by the Hilbert index of their voxel, which puts the 4³ bricks in Hilbert order and the
points of a brick on the curve's run through it. The order is cut into runs of consecutive bricks in which each
brick lies within :data:`JUMP_BRICKS` = 2 of the previous one (Chebyshev distance in brick units); a longer jump
starts a new run, and each run is cut into clusters of :data:`CLUSTER_SIZE` points (the last one partially filled),
so a cluster never spans a jump. (Within 1 brick, head_1k's clusters were 53 % full on average; within 2, 74 %:
12,587 clusters instead of 17,516 at 512, splatting 8 % faster, for boxes that quantise positions to 0.097 voxels
mean, 0.38 max, instead of 0.082 and 0.28.) Inside a cluster the points are stored in the bit-reversed order of
their rank along the run (:func:`_bit_reverse`), so any window of consecutive ranks (wrapping round) is a
stratified subset of the cluster: the splatter keeps a fraction r of a cluster by drawing a window of r · count.
A cluster stores its bounding box and its normal cone (axis = normalised mean normal, ``cone_cos`` = the smallest
``dot(n, axis)`` over its points).

Hierarchy. Consecutive runs of :data:`GROUP_SIZE` clusters (Hilbert order keeps them close together) form groups
with the union of their boxes: the splatter culls groups first and looks at the clusters of the surviving ones.

Packing (8 bytes per point). ``geometry``: the position quantised in the cluster's box to 6 bits per axis (bits
0-17) and the octahedral normal in 7 bits per component (bits 18-31), on :data:`NORMAL_LEVELS` = 127 levels per
component, an odd count: the grid holds 0 and ±1, so the six axes and the octahedron's edges decode exactly (on 128
levels +y came back 0.455° off, at every pixel of a flat floor). ``material``: the field's own word
(:func:`shared_scene.field.sparse.pack_material`: sRGB8 albedo, roughness8). Roughness travels in the material word,
where it keeps 8 bits, rather than in the geometry word, where it would leave the normal 4 bits fewer.
Each normal takes the grid point that decodes nearest to it among the four around it (:func:`octahedral_quantise`).
Decode errors: position ≤ half a quantisation step (box extent / 126 per axis); normal ≤ 1.3° (measured over
200k random directions: 0.635° mean, 1.27° max, against 0.674° and 1.89° for rounding on 128 levels;
:func:`decode_error` measures both on a cloud).
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_array
from shared_scene.field.dual_grid import active_cells, local_voxel
from shared_scene.field.sparse import BLOCK, SparseField, pack_material, unpack_material
from shared_scene.field.surface_points import surface_points

from .hilbert import hilbert_index

_m = array_module()
Float, UInt32, Bool, Array3f, Array2f = _m.Float, _m.UInt32, _m.Bool, _m.Array3f, _m.Array2f

CLUSTER_BITS = 8
CLUSTER_SIZE = 1 << CLUSTER_BITS
GROUP_SIZE = 32  # clusters per group of the culling hierarchy
JUMP_BRICKS = 2
POSITION_BITS = 6
NORMAL_BITS = 7
NORMAL_LEVELS = (1 << NORMAL_BITS) - 1  # odd: the grid holds the axes (module docstring)


@dataclass(frozen=True)
class PointCloud:
    """The points of one model at one resolution, in model space, with their clusters (module docstring)."""

    voxel_size: float
    geometry: object  # UInt32 per point: position in the cluster box | octahedral normal
    material: object  # UInt32 per point: pack_material
    cluster_begin: object  # UInt32 per cluster: its points are [begin, begin + count)
    cluster_count: object  # UInt32 per cluster, ≤ CLUSTER_SIZE
    box_lo: object  # Array3f per cluster
    box_hi: object  # Array3f per cluster
    cone_axis: object  # Array3f per cluster, unit
    cone_cos: object  # Float per cluster: cos of the cone's half-angle (≤ -1 + ε: no useful cone)
    brick_count: int  # 4³ bricks holding at least one point
    group_begin: object  # UInt32 per group: its clusters are [begin, begin + count)
    group_count: object  # UInt32 per group, ≤ GROUP_SIZE
    group_lo: object  # Array3f per group: the union of its clusters' boxes
    group_hi: object

    @property
    def point_count(self) -> int:
        return dr.width(self.geometry)

    @property
    def cluster_total(self) -> int:
        return dr.width(self.cluster_begin)

    @property
    def bytes_per_point(self) -> float:
        """Storage of the points themselves (the geometry and material words); cluster records excluded."""
        return float(dr.itemsize_v(self.geometry) + dr.itemsize_v(self.material))

    def cluster_of_point(self):
        """UInt32 cluster index of every point (expanded from the cluster ranges)."""
        counts = self.cluster_count.numpy().astype(np.int64)
        return UInt32(np.repeat(np.arange(len(counts), dtype=np.uint32), counts))


def octahedral_encode(n):
    """Unit normals → two [-1, 1] coordinates of the octahedral map."""
    p = n / (dr.abs(n.x) + dr.abs(n.y) + dr.abs(n.z))
    fold = Array2f(
        (1.0 - dr.abs(p.y)) * dr.select(p.x >= 0, 1.0, -1.0), (1.0 - dr.abs(p.x)) * dr.select(p.y >= 0, 1.0, -1.0)
    )
    return dr.select(p.z >= 0, Array2f(p.x, p.y), fold)


def octahedral_decode(e):
    """The inverse of :func:`octahedral_encode`, normalised."""
    z = 1.0 - dr.abs(e.x) - dr.abs(e.y)
    t = dr.maximum(-z, 0.0)
    x = e.x + dr.select(e.x >= 0, -t, t)
    y = e.y + dr.select(e.y >= 0, -t, t)
    return dr.normalize(Array3f(x, y, z))


def _quantise(v, levels: int):
    """v ∈ [0, 1] → UInt32 in [0, levels - 1], rounded."""
    return UInt32(dr.round(dr.clip(v, 0.0, 1.0) * float(levels - 1)))


def pack_geometry(position, normal, lo, hi):
    """Position in the box [lo, hi] (6 bits per axis) and octahedral normal (:data:`NORMAL_LEVELS` levels per
    component) → UInt32."""
    u = (position - lo) / dr.maximum(hi - lo, 1e-30)
    positions = 1 << POSITION_BITS
    word = _quantise(u.x, positions)
    word |= _quantise(u.y, positions) << POSITION_BITS
    word |= _quantise(u.z, positions) << (2 * POSITION_BITS)
    q = octahedral_quantise(normal)
    word |= q.x << (3 * POSITION_BITS)
    word |= q.y << (3 * POSITION_BITS + NORMAL_BITS)
    return word


def octahedral_quantise(n):
    """The grid point (Array2u, each in [0, NORMAL_LEVELS − 1]) whose decoded normal is nearest to the unit normal
    n, among the four around its octahedral coordinates (Cigolle et al. 2014's precise encoding): the mean error
    drops below rounding's."""
    e = (octahedral_encode(n) * 0.5 + 0.5) * float(NORMAL_LEVELS - 1)
    lo = dr.clip(dr.floor(e), 0.0, NORMAL_LEVELS - 2.0)
    best, best_cos = _m.Array2u(UInt32(lo.x), UInt32(lo.y)), Float(-2.0)
    for dx in (0, 1):
        for dy in (0, 1):
            g = Array2f(lo.x + dx, lo.y + dy)
            cos = dr.dot(octahedral_decode(g * (2.0 / (NORMAL_LEVELS - 1)) - 1.0), n)
            better = cos > best_cos
            best = dr.select(better, _m.Array2u(UInt32(g.x), UInt32(g.y)), best)
            best_cos = dr.select(better, cos, best_cos)
    return best


def geometry_fields(word):
    """(quantised position Array3f with components in [0, 2^6 - 1], unit normal Array3f) of :func:`pack_geometry`
    words; the position in the box [lo, hi] is ``lo + q (hi - lo) / 63``."""
    pmask, nmask = (1 << POSITION_BITS) - 1, (1 << NORMAL_BITS) - 1
    q = Array3f(*(Float((word >> (a * POSITION_BITS)) & pmask) for a in range(3)))
    shift = 3 * POSITION_BITS
    e = Array2f(Float((word >> shift) & nmask), Float((word >> (shift + NORMAL_BITS)) & nmask))
    e = e * (2.0 / (NORMAL_LEVELS - 1)) - 1.0
    return q, octahedral_decode(e)


def unpack_geometry(word, lo, hi):
    """(position Array3f, unit normal Array3f) of :func:`pack_geometry` words in boxes [lo, hi]."""
    q, normal = geometry_fields(word)
    return lo + q * ((hi - lo) / float((1 << POSITION_BITS) - 1)), normal


@dataclass(frozen=True)
class SurfacePoints:
    """Unpacked points in cluster order, before packing: what :func:`decode` should give back."""

    position: object  # Array3f, model space
    normal: object  # Array3f, unit
    material: object  # UInt32
    voxel: object  # Array3u: the dual voxel (its lower-corner node) holding the point


def _surface_points(field: SparseField, b, c) -> SurfacePoints:
    """Place the points of dual voxels (b, c) on the surface (module docstring)."""
    position, normal, albedo, roughness, node = surface_points(field, b, c)
    return SurfacePoints(position, normal, pack_material(albedo, roughness), node)


def _clusters(field: SparseField, b, c) -> tuple[np.ndarray, np.ndarray, int]:
    """(Order of the points, cluster index per ordered point, brick count): Hilbert order, bit-reversed within each
    cluster (module docstring)."""
    blocks = np.stack([v.numpy() for v in field.block], -1).astype(np.int64)[b.numpy()]
    cn = c.numpy().astype(np.int64)
    voxels = blocks * BLOCK + np.stack(local_voxel(cn), -1)
    bits = max(1, int(np.ceil(np.log2(max(int(voxels.max(initial=0)) + 1, 2)))))
    order = np.argsort(hilbert_index(voxels, bits), kind="stable")
    brick = blocks[order]
    new_brick = np.ones(len(order), dtype=bool)
    new_brick[1:] = np.any(brick[1:] != brick[:-1], axis=1)
    starts = np.flatnonzero(new_brick)
    jump = np.ones(len(starts), dtype=bool)
    jump[1:] = np.abs(brick[starts[1:]] - brick[starts[:-1]]).max(axis=1) > JUMP_BRICKS
    run_start = starts[jump]
    first_of_run = np.zeros(len(order), dtype=np.int64)
    first_of_run[run_start] = 1
    run = np.cumsum(first_of_run) - 1
    rank = np.arange(len(order)) - run_start[run]
    run_clusters = -(-np.diff(np.append(run_start, len(order))) // CLUSTER_SIZE)
    cluster = (np.concatenate([[0], np.cumsum(run_clusters)[:-1]])[run] + rank // CLUSTER_SIZE).astype(np.uint32)
    within = np.argsort(cluster.astype(np.int64) * CLUSTER_SIZE + _bit_reverse(rank % CLUSTER_SIZE), kind="stable")
    return order[within], cluster[within], len(starts)


def _bit_reverse(k: np.ndarray) -> np.ndarray:
    """The :data:`CLUSTER_BITS`-bit reversal of ``k``: the radical-inverse (van der Corput) order of a cluster's
    points, in which every window of consecutive ranks is spread evenly along the cluster's Hilbert run."""
    out = np.zeros_like(k)
    for bit in range(CLUSTER_BITS):
        out |= ((k >> bit) & 1) << (CLUSTER_BITS - 1 - bit)
    return out


def build(field: SparseField) -> tuple[PointCloud, SurfacePoints]:
    """The point cloud of ``field`` (module docstring), and its unpacked points for measuring the packing."""
    b, c = active_cells(field)
    if dr.width(b) == 0:
        empty = PointCloud(
            field.voxel_size, UInt32(), UInt32(), UInt32(), UInt32(), Array3f(), Array3f(), Array3f(),
            Float(), 0, UInt32(), UInt32(), Array3f(), Array3f(),
        )  # fmt: skip
        return empty, SurfacePoints(Array3f(), Array3f(), UInt32(), _m.Array3u())
    order, cluster_np, bricks = _clusters(field, b, c)
    order_v = device_array(order, UInt32)  # aligned and opaque: one kernel for every frame of an animated model
    pts = _surface_points(field, dr.gather(UInt32, b, order_v), dr.gather(UInt32, c, order_v))
    cluster = device_array(cluster_np, UInt32)
    m = int(cluster_np[-1]) + 1
    lo = dr.full(Array3f, dr.inf, m)
    hi = dr.full(Array3f, -dr.inf, m)
    dr.scatter_reduce(dr.ReduceOp.Min, lo, pts.position, cluster)
    dr.scatter_reduce(dr.ReduceOp.Max, hi, pts.position, cluster)
    axis = dr.zeros(Array3f, m)
    dr.scatter_reduce(dr.ReduceOp.Add, axis, pts.normal, cluster)
    length = dr.norm(axis)
    axis = dr.select(length > 1e-6, axis / length, Array3f(0.0, 0.0, 1.0))
    cone_cos = dr.full(Float, 1.0, m)
    dr.scatter_reduce(dr.ReduceOp.Min, cone_cos, dr.dot(pts.normal, dr.gather(Array3f, axis, cluster)), cluster)
    counts = np.bincount(cluster_np, minlength=m).astype(np.uint32)
    begin = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.uint32)
    geometry = pack_geometry(pts.position, pts.normal, dr.gather(Array3f, lo, cluster), dr.gather(Array3f, hi, cluster))
    dr.eval(geometry, pts.position, pts.normal, pts.material, lo, hi, axis, cone_cos)
    groups = -(-m // GROUP_SIZE)
    group_of_cluster = dr.arange(UInt32, m) // GROUP_SIZE
    group_lo = dr.full(Array3f, dr.inf, groups)
    group_hi = dr.full(Array3f, -dr.inf, groups)
    dr.scatter_reduce(dr.ReduceOp.Min, group_lo, lo, group_of_cluster)
    dr.scatter_reduce(dr.ReduceOp.Max, group_hi, hi, group_of_cluster)
    group_begin = np.arange(groups, dtype=np.uint32) * GROUP_SIZE
    group_count = np.minimum(GROUP_SIZE, m - group_begin).astype(np.uint32)
    dr.eval(group_lo, group_hi)
    cloud = PointCloud(
        field.voxel_size, geometry, pts.material, UInt32(begin), UInt32(counts), lo, hi, axis, cone_cos,
        bricks, UInt32(group_begin), UInt32(group_count), group_lo, group_hi,
    )  # fmt: skip
    return cloud, pts


def decode(cloud, point, cluster, active=True):
    """(model-space position, unit normal, albedo, roughness) of points (UInt32) of the given clusters (UInt32);
    ``cloud`` is a :class:`PointCloud` or anything with its point and cluster arrays (a ``SplatScene``)."""
    word = dr.gather(UInt32, cloud.geometry, point, active)
    lo = dr.gather(Array3f, cloud.box_lo, cluster, active)
    position, normal = unpack_geometry(word, lo, dr.gather(Array3f, cloud.box_hi, cluster, active))
    albedo, roughness = unpack_material(dr.gather(UInt32, cloud.material, point, active))
    return position, normal, albedo, roughness


@dataclass(frozen=True)
class DecodeError:
    """Packing error over every point: position in voxels (Euclidean), normal in degrees."""

    position_mean: float
    position_max: float
    normal_mean_deg: float
    normal_max_deg: float


def decode_error(cloud: PointCloud, exact: SurfacePoints) -> DecodeError:
    """How far :func:`decode` lands from the unpacked points (module docstring)."""
    if cloud.point_count == 0:
        return DecodeError(0.0, 0.0, 0.0, 0.0)
    p, n, _, _ = decode(cloud, dr.arange(UInt32, cloud.point_count), cloud.cluster_of_point())
    dp = (dr.norm(p - exact.position) / cloud.voxel_size).numpy()
    cosine = dr.clip(dr.dot(n, exact.normal), -1.0, 1.0)
    dn = np.degrees(np.arccos(cosine.numpy()))
    return DecodeError(float(dp.mean()), float(dp.max()), float(dn.mean()), float(dn.max()))
