"""The splat kernel: every point of the visible clusters → ``scatter_reduce(Min)`` of ``depth bits << 32 | slot``
into the frame's UInt64 buffer, then the gap fill (the :mod:`realtime.splat` docstring has the formulas)."""

from __future__ import annotations

import math

import drjit as dr

from shared_scene.backend import array_module

from ..lanes import BATCHES, batched_lanes, walk
from ..points import CLUSTER_SIZE, POSITION_BITS, geometry_fields
from ..sampling import uniform
from ..settings import FrameSettings
from .cull import Visible, level_depths, world_sphere
from .scene import InstancePoses, SplatScene, apply
from .view import View

_m = array_module()
Float, UInt32, UInt64, Bool, Array3f = _m.Float, _m.UInt32, _m.UInt64, _m.Bool, _m.Array3f

MIN_KEEP = 0.25
GAP_DEPTH_PIXELS = 4.0  # a gap's two neighbours lie on one surface when their depths differ by less than this
MAX_FOOTPRINT = 16  # pixels: the largest splat side, for points whose voxels cover more than `spacing` pixels
BACKFACE_MARGIN = 0.05  # cos of 87°: points facing further away than this are dropped (normals carry ~2° of error)
EMPTY = 0xFFFFFFFFFFFFFFFF


def splat_points(
    points: SplatScene, settings: FrameSettings, view: View, poses: InstancePoses, visible: Visible, buffer, size
):
    """Splat the points of the visible lanes; returns the kept splats, their pixel writes and the points the
    windows visited (module docstring).

    Each visible (instance, cluster) pair gets :data:`BATCHES` consecutive SIMD lanes that load its transform and
    box once and bound the cluster's keep rate by its nearest depth (the window below); at step i lane j
    splats the window's point ``i · BATCHES + j``, so the per-point work is one gather of the geometry word, the
    arithmetic and the writes, the lanes of a cluster stop together, and they write into the cluster's own small
    patch of pixels, which keeps the atomics coherent."""
    lanes = visible.lanes
    w, h = size
    vis, offset = batched_lanes(visible.width())
    lane = dr.gather(UInt32, visible.index, vis)
    inst = dr.gather(UInt32, lanes.instance, lane)
    cluster = dr.gather(UInt32, lanes.index, lane)
    count = dr.gather(UInt32, points.cluster_count, cluster)
    begin = dr.gather(UInt32, points.cluster_begin, cluster)
    lo, hi = dr.gather(Array3f, points.box_lo, cluster), dr.gather(Array3f, points.box_hi, cluster)
    step = (hi - lo) / float((1 << POSITION_BITS) - 1)
    m = poses.linear_rows(inst)
    origin = apply(m, lo) + dr.gather(Array3f, poses.translation, inst)
    axes = [Array3f(m[r].x * step.x, m[r].y * step.y, m[r].z * step.z) for r in range(3)]  # world = origin + A q
    rotation = poses.rotation_rows(inst)
    scale = dr.gather(Float, poses.scale, inst)
    voxel0, levels = dr.gather(Float, lanes.voxel0, lane), dr.gather(UInt32, lanes.levels, lane)
    level = dr.gather(UInt32, points.cluster_level, cluster)
    z_lo, z_hi = level_depths(level, levels, voxel0, scale, view)
    voxel_px = dr.gather(Float, points.cluster_voxel, cluster) * scale * view.f_px  # s_l · depth
    eye, forward, right, up = (view.vec(n) for n in ("position", "forward", "right", "up"))
    centre, radius = world_sphere(lo, hi, inst, scale, poses)
    nearest = dr.maximum(dr.maximum(dr.dot(centre - eye, forward) - radius, z_lo), view.near)
    u = uniform(view.seed, view.frame_index, inst, cluster)
    first, lead, length = keep_window(u, count, keep_rate(voxel_px / nearest, view))
    x_scale, y_scale = (0.5 * w) / view.tx, (0.5 * h) / view.ty  # pixels per unit of x / z and y / z
    jx, jy = view.jitter
    fp = settings.footprint

    def write(key, x, y, on):
        on &= (x >= 0) & (x < w) & (y >= 0) & (y < h)
        dr.scatter_reduce(dr.ReduceOp.Min, buffer, key, UInt32(y) * w + UInt32(x), on)

    def body(i, kept, writes):
        j = i * BATCHES + offset
        active = j < length
        k = first + j
        k = dr.select(k >= count, k - count, k)
        q, normal = geometry_fields(dr.gather(UInt32, points.geometry, begin + k, active))
        world = origin + apply(axes, q)
        rel = world - eye
        depth = dr.dot(rel, forward)
        active &= depth > view.near
        world_normal = apply(rotation, normal)
        active &= dr.dot(world_normal, rel) <= BACKFACE_MARGIN * dr.norm(rel) + view.aperture
        active &= (depth >= z_lo) & (depth < z_hi)
        inv_depth = dr.rcp(depth)
        s_l = voxel_px * inv_depth
        side = splat_side(s_l, fp, view)
        inv_z = inv_depth
        if view.caster:
            half = 0.5 * Float(side) * depth / view.f_px
            rel -= half * (dr.abs(dr.dot(world_normal, right)) + dr.abs(dr.dot(world_normal, up))) * world_normal
            inv_z = dr.rcp(dr.dot(rel, forward))
        active &= lead + Float(j) < keep_rate(s_l, view) * Float(count)
        px = dr.dot(rel, right) * inv_z * x_scale + (0.5 * w + jx)
        py = (0.5 * h + jy) - dr.dot(rel, up) * inv_z * y_scale
        slot = vis * CLUSTER_SIZE + k
        if view.thin:
            u1, u2 = (
                uniform(view.seed, view.frame_index, 0x1E45, slot),
                uniform(view.seed, view.frame_index, 0x1E46, slot),
            )
            radius = view.aperture * (1.0 - view.focus / depth) * view.f_px / view.focus
            disc_r, phi = dr.sqrt(u1), 2.0 * math.pi * u2
            px -= radius * disc_r * dr.cos(phi)
            py -= radius * disc_r * dr.sin(phi)
        key = (UInt64(dr.reinterpret_array(UInt32, depth)) << 32) | UInt64(slot)
        x0 = _m.Int32(dr.floor(px + 0.5 - 0.5 * Float(side)))
        y0 = _m.Int32(dr.floor(py + 0.5 - 0.5 * Float(side)))
        base = active & (side == fp)
        for dy in range(fp):
            for dx in range(fp):
                write(key, x0 + dx, y0 + dy, base)

        def grown(j):
            write(key, x0 + _m.Int32(j % side), y0 + _m.Int32(j // side), Bool(True))
            return (j + 1,)

        dr.while_loop((dr.zeros(UInt32, dr.width(k)),), lambda j: active & (side > fp) & (j < side * side), grown)
        kept += dr.select(active, 1, 0)
        writes += dr.select(active, side * side, 0)
        return i + 1, kept, writes

    kept, writes = walk(offset, length, body)
    visited = dr.select(offset == 0, length, 0)
    dr.eval(kept, writes, visited)  # with the scatters in one kernel: summed one by one, each sum reruns the loop
    return dr.sum(kept), dr.sum(writes), dr.sum(visited)


def keep_window(u, count, rate_max):
    """The window of a cluster's ``count`` points that may be kept this frame: the window starts at ``s = u ·
    count`` (u uniform per cluster and frame) on the circle of ranks; rank ``(first + j) mod count``, ``first =
    ⌈s⌉``, lies ``lead + j`` into it (``lead = first - s``), and a point of rate r is kept when ``lead + j < r ·
    count``. Each point is then kept with probability r, and a constant rate keeps r · count points on average, a
    stratified set (the points are stored in bit-reversed order, :mod:`realtime.points`). Returns (first, lead,
    length): ``length = min(count, ⌈rate_max · count - lead⌉)`` ranks cover every rate up to ``rate_max``."""
    window = u * Float(count)
    first = UInt32(dr.ceil(window))
    lead = Float(first) - window
    return first, lead, dr.minimum(count, UInt32(dr.ceil(rate_max * Float(count) - lead)))


def keep_rate(s_l, view: View):
    """The Russian-roulette keep rate ``clamp(keep · (s_l / spacing)², ¼, 1)`` of points whose voxel covers ``s_l``
    pixels (module docstring)."""
    return dr.clip(view.keep * dr.square(s_l / view.spacing), MIN_KEEP, 1.0)


def splat_side(s_l, footprint: int, view: View):
    """The splat's side in pixels, for a level whose voxel covers ``s_l`` pixels (module docstring)."""
    return UInt32(dr.clip(dr.ceil(footprint * s_l / view.spacing), footprint, MAX_FOOTPRINT))


def fill_gaps(buffer, view: View, size):
    """The buffer with one-pixel gaps within a surface closed (module docstring), evaluated.

    Written from the covered side: each covered pixel p, for each of the four axes d, offers ``min(key(p),
    key(p + 2d))`` to the empty pixel p + d when p + 2d is covered at a close depth, by ``scatter_reduce(Min)``;
    so the work is per covered pixel, not per pixel of the frame."""
    w, h = size
    p = dr.compress(buffer != UInt64(EMPTY))
    if dr.width(p) == 0:  # nothing drawn: no gap to close
        dr.eval(buffer)
        return buffer
    x, y = _m.Int32(p % w), _m.Int32(p // w)
    a = dr.gather(UInt64, buffer, p)
    za = dr.reinterpret_array(Float, UInt32(a >> 32))
    out = UInt64(buffer)
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
        inside = (x + 2 * dx < w) & (y + 2 * dy >= 0) & (y + 2 * dy < h)
        gap = UInt32((y + dy) * w + (x + dx))
        b = dr.gather(UInt64, buffer, UInt32((y + 2 * dy) * w + (x + 2 * dx)), inside)
        zb = dr.reinterpret_array(Float, UInt32(b >> 32))
        on = inside & (dr.gather(UInt64, buffer, gap, inside) == UInt64(EMPTY)) & (b != UInt64(EMPTY))
        on &= dr.abs(za - zb) < GAP_DEPTH_PIXELS * dr.minimum(za, zb) / view.f_px
        dr.scatter_reduce(dr.ReduceOp.Min, out, dr.minimum(a, b), gap, on)
    dr.eval(out)
    return out
