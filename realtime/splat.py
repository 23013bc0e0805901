"""The compute splatter: point clusters → a 64-bit depth|id buffer → a gbuffer, one call per frame.

Per frame, for every (instance, group) pair of every LOD level, then for the clusters of the groups that pass:

- Cull by the view frustum (the cluster's bounding sphere, grown by the splat footprint and the largest circle of
  confusion over its depth range) and by its normal cone: with axis ``a``, half-angle α (``cos α > 0``) and sphere
  (c, r), every point faces away from every lens point when ``dot(c - e, a) - r' > sin α (|c - e| + r')``,
  ``r' = r + aperture``.
- Pick the level. At view depth z a level-0 voxel covers ``s₀ = v₀ · scale · f_px / z`` pixels; the continuous level
  ``λ = log2(spacing / s₀) + lod_bias`` puts ``spacing`` pixels between voxels. A point of level l is drawn where
  ``clamp(floor(λ), 0, L - 1) = l`` at its own depth, so each place is drawn by one level; a cluster is kept when
  its sphere's λ range reaches that level.
- Drop points facing away: ``dot(n, x - e) > 0.05 |x - e| + A`` (A the lens radius: some lens point may still see
  them).
- Russian roulette: a level-l point is kept at rate ``r = clamp(keep · (s_l / spacing)², ¼, 1)``, so the kept
  splats average one per ``spacing²`` pixels of surface facing the camera and the density is continuous across
  level changes. The choice is stratified along the cluster's Hilbert order: point k is kept when
  ``floor(φ + (k + 1) r) > floor(φ + k r)``, φ uniform per (seed, frame, instance, cluster), so kept points are
  spread evenly over the cluster rather than clumped.
- Splat: the point moves by the frame's sub-pixel jitter (:func:`realtime.sampling.frame_jitter`) and, for a thin
  lens of radius A focused at F, by ``A (1 - F / z) f_px / F`` times a uniform lens-disc sample; it then writes
  ``(float bits of z) << 32 | slot`` with ``scatter_reduce(Min)`` into the ``side × side`` pixels whose centres lie
  within ``side / 2`` of it, ``side = clamp(ceil(footprint · s_l / spacing), footprint, 16)``: the footprint, grown
  where the finest level's voxels cover more than ``spacing`` pixels (closer than the model's resolution supports),
  so close-ups stay closed. Positive floats order as their bits, so the nearest splat wins.
- Gap fill (``fill_gaps``): an empty pixel between two covered neighbours on opposite sides (left-right, up-down,
  or a diagonal pair) whose depths differ by less than :data:`GAP_DEPTH_PIXELS` pixel widths at that depth takes
  the nearer one's key: the stochastic keep leaves such one-pixel gaps on surfaces now and then, and TAA would
  otherwise have to hide them. Gaps between separate surfaces (a depth step) stay open.
- Resolve: each pixel's winning slot gives back (instance, cluster, point); the gbuffer holds its world normal,
  albedo, roughness, instance and point id, coverage, and the view depth where the pixel's ray (through its sample
  position: the pixel centre less the frame jitter) meets the point's tangent plane, clamped to the point's depth ±
  8 × the splat's side in pixel widths (a splat is a small disc facing along its normal, not a camera-facing
  square; the clamp only stops rays that graze the plane).

Slots: the i-th visible (instance, cluster) pair owns the :data:`CLUSTER_SIZE` slots from ``256 i``, one per point
position in the cluster; a splat's key carries its slot, from which the resolve recovers what it drew.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.camera import CameraFrame
from shared_scene.motion import instance_pose
from shared_scene.scene import Scene

from .gbuffer import NO_ID, GBuffer
from .lod import ModelPoints
from .points import CLUSTER_SIZE, GROUP_SIZE, POSITION_BITS, decode, geometry_fields
from .sampling import frame_jitter, uniform

_m = array_module()
Float, UInt32, UInt64, Bool, Array3f = _m.Float, _m.UInt32, _m.UInt64, _m.Bool, _m.Array3f

MIN_KEEP = 0.25
BATCHES = 16  # lanes per (instance, cluster) pair, each walking CLUSTER_SIZE / BATCHES points
GAP_DEPTH_PIXELS = 4.0  # a gap's two neighbours lie on one surface when their depths differ by less than this
GRAZING_SLOPE = 8.0  # the resolve trusts a splat's tangent plane up to this depth change per pixel width
MAX_FOOTPRINT = 16  # pixels: the largest splat side, for points whose voxels cover more than `spacing` pixels
BACKFACE_MARGIN = 0.05  # cos of 87°: points facing further away than this are dropped (normals carry ~2° of error)
EMPTY = 0xFFFFFFFFFFFFFFFF


@dataclass(frozen=True)
class SplatSettings:
    lod_bias: float = 0.0  # added to λ: > 0 draws coarser levels
    keep: float = 1.0  # multiplies the russian-roulette keep rate before it is clamped to [¼, 1]
    spacing: float = 1.0  # target pixels between kept splats: 1 aims at one splat per pixel
    footprint: int = 2  # splat side in pixels
    jitter: bool = True  # per-frame sub-pixel jitter
    fill_gaps: bool = True  # close one-pixel gaps within a surface (module docstring)
    frame_dt: float = 1.0 / 30.0  # seconds per frame, for moving instances

    def __post_init__(self):
        if not 1 <= self.footprint <= 4:
            raise ValueError("footprint: must be 1 to 4 pixels")
        if self.keep <= 0 or self.spacing <= 0:
            raise ValueError("keep and spacing: must be > 0")


@dataclass(frozen=True)
class SplatScene:
    """Every model's LOD clouds in one set of device arrays: points, clusters and groups of all levels, level by
    level, with global indices (a cluster's ``begin`` is a point index, a group's a cluster index)."""

    geometry: object  # UInt32 per point
    material: object  # UInt32 per point
    cluster_begin: object  # UInt32
    cluster_count: object
    box_lo: object
    box_hi: object
    cone_axis: object
    cone_cos: object
    cluster_level: object  # UInt32
    cluster_voxel: object  # Float: the level's voxel size
    group_begin: object  # UInt32
    group_count: object
    group_lo: object
    group_hi: object
    group_level: object
    groups: dict  # model name → (first group, end group)
    levels: dict  # model name → number of levels
    voxel0: dict  # model name → level-0 voxel size
    point_total: int

    @classmethod
    def of(cls, models: dict[str, ModelPoints]) -> SplatScene:
        parts: dict[str, list] = {}

        def add(key, value):
            parts.setdefault(key, []).append(value)

        def v3(arr):
            return np.stack([c.numpy() for c in arr], -1).reshape(-1, 3)

        groups, levels, voxel0 = {}, {}, {}
        points = clusters = group = 0
        for name, mp in models.items():
            first = group
            for level, cloud in enumerate(mp.levels):
                add("geometry", cloud.geometry.numpy())
                add("material", cloud.material.numpy())
                add("cluster_begin", cloud.cluster_begin.numpy() + points)
                add("cluster_count", cloud.cluster_count.numpy())
                add("box_lo", v3(cloud.box_lo))
                add("box_hi", v3(cloud.box_hi))
                add("cone_axis", v3(cloud.cone_axis))
                add("cone_cos", cloud.cone_cos.numpy())
                add("cluster_level", np.full(cloud.cluster_total, level))
                add("cluster_voxel", np.full(cloud.cluster_total, cloud.voxel_size))
                add("group_begin", cloud.group_begin.numpy() + clusters)
                add("group_count", cloud.group_count.numpy())
                add("group_lo", v3(cloud.group_lo))
                add("group_hi", v3(cloud.group_hi))
                add("group_level", np.full(dr.width(cloud.group_begin), level))
                points += cloud.point_count
                clusters += cloud.cluster_total
                group += dr.width(cloud.group_begin)
            groups[name], levels[name], voxel0[name] = (first, group), len(mp.levels), mp.levels[0].voxel_size

        def device(key):
            a = np.concatenate(parts[key]) if key in parts else np.zeros((0, 3) if key.endswith(("lo", "hi")) else 0)
            if a.ndim == 2 or key == "cone_axis":
                return Array3f(
                    *(Float(np.ascontiguousarray(a.reshape(-1, 3)[:, i], dtype=np.float32)) for i in range(3))
                )
            if key in ("cone_cos", "cluster_voxel"):
                return Float(a.astype(np.float32))
            return UInt32(a.astype(np.uint32))

        fields = [f for f in cls.__dataclass_fields__ if f not in ("groups", "levels", "voxel0", "point_total")]
        return cls(**{f: device(f) for f in fields}, groups=groups, levels=levels, voxel0=voxel0, point_total=points)


@dataclass(frozen=True)
class _View:
    """The camera and the frame's knobs as the kernels use them. Every number is an opaque Dr.Jit scalar, so a new
    camera, seed, frame or setting reuses the compiled kernels; ``thin`` (a lens or not) changes their code."""

    frame: CameraFrame
    thin: bool
    f_px: object  # pixels per unit of screen-space tangent
    near: object
    aperture: object
    focus: object
    tx: object  # tan(fov_y / 2) · aspect
    ty: object  # tan(fov_y / 2)
    spacing: object
    keep: object
    lod_scale: object  # 2^(-lod_bias)
    jitter: tuple  # (jx, jy) of this frame, 0 without jitter
    seed: object  # UInt32
    frame_index: object  # UInt32

    @classmethod
    def of(cls, scene: Scene, settings: SplatSettings, seed: int, frame_index: int) -> _View:
        cam = scene.camera
        frame = CameraFrame.of(cam)
        thin = cam.type == "thin_lens"

        def f(x):
            return dr.opaque(Float, float(x))

        jitter = frame_jitter(seed, frame_index) if settings.jitter else (0.0, 0.0)
        return cls(
            frame,
            thin,
            f(frame.height / (2.0 * frame.tan_half_fov)),
            f(cam.near_clip),
            f(cam.aperture_radius if thin else 0.0),
            f(cam.focus_distance or 1.0),
            f(frame.tan_half_fov * frame.aspect),
            f(frame.tan_half_fov),
            f(settings.spacing),
            f(settings.keep),
            f(2.0 ** (-settings.lod_bias)),
            (f(jitter[0]), f(jitter[1])),
            dr.opaque(UInt32, seed & 0xFFFFFFFF),
            dr.opaque(UInt32, frame_index & 0xFFFFFFFF),
        )

    def vec(self, name: str):
        return Array3f(*(dr.opaque(Float, float(x)) for x in getattr(self.frame, name)))


def _instance_arrays(scene: Scene, t: float):
    """Per instance: rotation·scale (Matrix3f rows as 9 Floats), rotation (for normals), translation."""
    poses = [instance_pose(inst, t) for inst in scene.instances]
    sr = np.array([p.scale * p.rotation for p in poses]).reshape(-1, 9)
    rot = np.array([p.rotation for p in poses]).reshape(-1, 9)
    tr = np.array([p.translation for p in poses]).reshape(-1, 3)
    scale = np.array([p.scale for p in poses])
    return (
        Float(sr.ravel().astype(np.float32)),
        Float(rot.ravel().astype(np.float32)),
        Float(tr.ravel().astype(np.float32)),
        Float(scale.astype(np.float32)),
    )


def _gather_matrix(buf, i):
    """Rows of the 3×3 matrices stored row-major, 9 Floats each, at indices ``i``."""
    return [Array3f(*(dr.gather(Float, buf, 9 * i + 3 * r + c) for c in range(3))) for r in range(3)]


def _apply(rows, v):
    """Matrix (rows) × vector."""
    return Array3f(dr.dot(rows[0], v), dr.dot(rows[1], v), dr.dot(rows[2], v))


def _group_lanes(points: SplatScene, scene: Scene):
    """(instance, group, levels, level-0 voxel) per (instance, group) pair, as device arrays."""
    inst, group, levels, voxel0 = [], [], [], []
    for i, instance in enumerate(scene.instances):
        first, end = points.groups[instance.model]
        inst.append(np.full(end - first, i, dtype=np.uint32))
        group.append(np.arange(first, end, dtype=np.uint32))
        levels.append(np.full(end - first, points.levels[instance.model], dtype=np.uint32))
        voxel0.append(np.full(end - first, points.voxel0[instance.model], dtype=np.float32))
    return tuple(t(np.concatenate(v)) for t, v in ((UInt32, inst), (UInt32, group), (UInt32, levels), (Float, voxel0)))


def _cluster_lanes(points: SplatScene, groups, visible_groups):
    """The (instance, cluster, levels, level-0 voxel) pairs of the clusters of the visible groups."""
    slot = dr.arange(UInt32, dr.width(visible_groups) * GROUP_SIZE)
    lane = dr.gather(UInt32, visible_groups, slot // GROUP_SIZE)
    group = dr.gather(UInt32, groups[1], lane)
    j = slot % GROUP_SIZE
    valid = dr.compress(j < dr.gather(UInt32, points.group_count, group))
    lane, group, j = (dr.gather(UInt32, v, valid) for v in (lane, group, j))
    cluster = dr.gather(UInt32, points.group_begin, group) + j
    inst, levels, voxel0 = (dr.gather(type(v), v, lane) for v in (groups[0], groups[2], groups[3]))
    return inst, cluster, levels, voxel0


def _level_depths(level, levels, voxel0, scale, view: _View):
    """The view depths [z_lo, z_hi) where ``clamp(floor(λ), 0, L - 1) = level``: λ(z) ≥ l exactly when
    ``z ≥ 2^(l - lod_bias) · v₀ · scale · f_px / spacing`` (module docstring); level 0 reaches z = 0 and the last
    level reaches infinity."""
    unit = voxel0 * scale * (view.f_px / view.spacing) * view.lod_scale
    lf = Float(level)
    z_lo = dr.select(level == 0, 0.0, unit * dr.exp2(lf))
    z_hi = dr.select(level + 1 >= levels, dr.inf, unit * dr.exp2(lf + 1.0))
    return z_lo, z_hi


def _coc_world(depth, view: _View):
    """Lateral displacement, in metres at ``depth``, of a thin lens's largest circle of confusion there."""
    return view.aperture * dr.abs(depth - view.focus) / view.focus


def _in_view(lo, hi, level, lanes, view: _View, settings: SplatSettings, inst_arrays, cone=None):
    """Mask of the boxes [lo, hi] (model space) of the lanes' instances that may draw a point (module docstring):
    in the frustum, at a depth where their level is drawn, and, given ``cone`` (axis, cos), not facing away."""
    sr, rot, tr, scale_buf = inst_arrays
    inst, _, levels, voxel0 = lanes
    scale = dr.gather(Float, scale_buf, inst)
    centre = _apply(_gather_matrix(sr, inst), (lo + hi) * 0.5) + dr.gather(Array3f, tr, inst)
    radius = dr.norm(hi - lo) * 0.5 * scale
    rel = centre - view.vec("position")
    z = dr.dot(rel, view.vec("forward"))
    z_near = dr.maximum(z - radius, view.near)
    z_far = z + radius
    grow = radius + _coc_world(z_near, view) + _coc_world(z_far, view) + (settings.footprint + 1.0) * z_far / view.f_px
    tx, ty = view.tx, view.ty
    x, y = dr.dot(rel, view.vec("right")), dr.dot(rel, view.vec("up"))
    keep = z_far > view.near
    keep &= (dr.abs(x) - z * tx) < grow * dr.sqrt(1.0 + tx * tx)
    keep &= (dr.abs(y) - z * ty) < grow * dr.sqrt(1.0 + ty * ty)
    z_lo, z_hi = _level_depths(level, levels, voxel0, scale, view)
    keep &= (z_far >= z_lo) & (z_near < z_hi)
    if cone is not None:
        axis = _apply(_gather_matrix(rot, inst), cone[0])
        r_lens = radius + view.aperture
        sin_a = dr.sqrt(dr.maximum(1.0 - cone[1] * cone[1], 0.0))
        keep &= ~((cone[1] > 0) & (dr.dot(rel, axis) - r_lens > sin_a * (dr.norm(rel) + r_lens)))
    return keep


def _visible_lanes(points: SplatScene, scene: Scene, settings: SplatSettings, view: _View, inst_arrays):
    """(the candidate (instance, cluster) lanes, the indices of the visible ones, counts): groups first, then
    clusters."""
    groups = _group_lanes(points, scene)
    g = groups[1]
    if dr.width(g) == 0:  # only models without a surface
        return groups, UInt32(), {"group_pairs": 0, "visible_groups": 0, "cluster_pairs": 0}
    in_view = _in_view(
        dr.gather(Array3f, points.group_lo, g), dr.gather(Array3f, points.group_hi, g),
        dr.gather(UInt32, points.group_level, g), groups, view, settings, inst_arrays,
    )  # fmt: skip
    visible_groups = dr.compress(in_view)
    if dr.width(visible_groups) == 0:
        return groups, UInt32(), {"group_pairs": dr.width(g), "visible_groups": 0, "cluster_pairs": 0}
    lanes = _cluster_lanes(points, groups, visible_groups)
    c = lanes[1]
    cone = (dr.gather(Array3f, points.cone_axis, c), dr.gather(Float, points.cone_cos, c))
    in_view = _in_view(
        dr.gather(Array3f, points.box_lo, c), dr.gather(Array3f, points.box_hi, c),
        dr.gather(UInt32, points.cluster_level, c), lanes, view, settings, inst_arrays, cone,
    )  # fmt: skip
    visible = dr.compress(in_view)
    counts = {"group_pairs": dr.width(g), "visible_groups": dr.width(visible_groups), "cluster_pairs": dr.width(c)}
    return lanes, visible, counts


def splat(
    points: SplatScene,
    scene: Scene,
    settings: SplatSettings = SplatSettings(),
    seed: int = 0,
    frame: int = 0,
    profile: bool = False,
) -> GBuffer:
    """Splat every instance of ``scene`` into a gbuffer for frame ``frame`` (module docstring).

    ``stats`` counts the (instance, group) pairs, the visible groups, their (instance, cluster) pairs, the visible
    ones, the points they hold (``points_visited``), the kept splats and their pixel writes; with ``profile`` it
    also holds each phase's milliseconds (``ms``), each phase synchronised before and after, so the phases do not
    overlap as they otherwise may."""
    clock = _Clock(profile)
    view = _View.of(scene, settings, seed, frame)
    w, h = scene.camera.resolution
    inst_arrays = _instance_arrays(scene, frame * settings.frame_dt)
    lanes, visible, counts = _visible_lanes(points, scene, settings, view, inst_arrays)
    n_visible = dr.width(visible)
    clock.lap("cull", visible)
    buffer = dr.full(UInt64, EMPTY, w * h)
    kept = writes = 0
    if n_visible:
        kept, writes = _splat_points(points, settings, view, inst_arrays, lanes, visible, buffer, (w, h))
        clock.lap("splat", buffer, kept, writes)
        kept, writes = int(kept[0]), int(writes[0])
    if settings.fill_gaps and n_visible:
        buffer = _fill_gaps(buffer, view, (w, h))
        clock.lap("fill", buffer)
    gbuffer = (
        _resolve(points, settings, view, inst_arrays, lanes, visible, buffer, (w, h)) if n_visible else _empty(w, h)
    )
    clock.lap("resolve")
    visited = (
        int(dr.sum(dr.gather(UInt32, points.cluster_count, dr.gather(UInt32, lanes[1], visible)))[0])
        if n_visible
        else 0
    )
    gbuffer.stats.update(**counts, visible_clusters=n_visible, points_visited=visited, splats=kept, writes=writes)
    if profile:
        gbuffer.stats["ms"] = clock.ms
    return gbuffer


def _empty(w: int, h: int) -> GBuffer:
    """The gbuffer of a frame in which nothing is drawn."""
    zeros, ids = np.zeros((h, w), dtype=np.float32), np.full((h, w), NO_ID, dtype=np.uint32)
    rgb = np.zeros((h, w, 3), dtype=np.float32)
    cov = np.zeros((h, w), dtype=bool)
    return GBuffer(zeros, rgb, rgb.copy(), zeros.copy(), ids, ids.copy(), cov, {"covered_pixels": 0})


class _Clock:
    """Phase timings after ``dr.sync_thread()`` (only when profiling; otherwise it does nothing)."""

    def __init__(self, on: bool):
        self.on, self.ms = on, {}
        if on:
            dr.sync_thread()
            self.start = time.perf_counter()

    def lap(self, name: str, *arrays) -> None:
        if not self.on:
            return
        dr.eval(*arrays)
        dr.sync_thread()
        now = time.perf_counter()
        self.ms[name] = (now - self.start) * 1e3
        self.start = now


def _splat_points(points, settings, view, inst_arrays, lanes, visible, buffer, size):
    """Splat the points of the visible lanes; returns the kept splats and their pixel writes (module docstring).

    Each visible (instance, cluster) pair gets :data:`BATCHES` consecutive SIMD lanes that load its transform and
    box once; at step i lane j splats point ``i · BATCHES + j``, so the per-point work is one gather of the geometry
    word, the arithmetic and the writes, and neighbouring lanes write neighbouring pixels (points in Hilbert order),
    which keeps the atomics coherent."""
    sr, rot, tr, scale_buf = inst_arrays
    lane_inst, lane_cluster, lane_levels, lane_voxel0 = lanes
    w, h = size
    batch = dr.arange(UInt32, dr.width(visible) * BATCHES)
    vis = batch // BATCHES
    lane = dr.gather(UInt32, visible, vis)
    inst = dr.gather(UInt32, lane_inst, lane)
    cluster = dr.gather(UInt32, lane_cluster, lane)
    count = dr.gather(UInt32, points.cluster_count, cluster)
    begin = dr.gather(UInt32, points.cluster_begin, cluster)
    lo = dr.gather(Array3f, points.box_lo, cluster)
    step = (dr.gather(Array3f, points.box_hi, cluster) - lo) / float((1 << POSITION_BITS) - 1)
    m = _gather_matrix(sr, inst)
    origin = _apply(m, lo) + dr.gather(Array3f, tr, inst)
    axes = [Array3f(m[r].x * step.x, m[r].y * step.y, m[r].z * step.z) for r in range(3)]  # world = origin + A q
    rotation = _gather_matrix(rot, inst)
    scale = dr.gather(Float, scale_buf, inst)
    voxel0, levels = dr.gather(Float, lane_voxel0, lane), dr.gather(UInt32, lane_levels, lane)
    level = dr.gather(UInt32, points.cluster_level, cluster)
    z_lo, z_hi = _level_depths(level, levels, voxel0, scale, view)
    voxel_px = dr.gather(Float, points.cluster_voxel, cluster) * scale * view.f_px  # s_l · depth
    phase = uniform(view.seed, view.frame_index, inst, cluster)
    eye, forward, right, up = (view.vec(n) for n in ("position", "forward", "right", "up"))
    tx, ty = view.tx, view.ty
    jx, jy = view.jitter
    fp = settings.footprint
    offset = batch % BATCHES

    def write(key, x, y, on):
        on &= (x >= 0) & (x < w) & (y >= 0) & (y < h)
        dr.scatter_reduce(dr.ReduceOp.Min, buffer, key, UInt32(y) * w + UInt32(x), on)

    def body(i, kept, writes):
        k = i * BATCHES + offset
        active = k < count
        q, normal = geometry_fields(dr.gather(UInt32, points.geometry, begin + k, active))
        world = origin + _apply(axes, q)
        rel = world - eye
        depth = dr.dot(rel, forward)
        active &= depth > view.near
        active &= dr.dot(_apply(rotation, normal), rel) <= BACKFACE_MARGIN * dr.norm(rel) + view.aperture
        active &= (depth >= z_lo) & (depth < z_hi)
        s_l = voxel_px / depth
        rate = dr.clip(view.keep * dr.square(s_l / view.spacing), MIN_KEEP, 1.0)
        kf = Float(k)
        active &= dr.floor(phase + (kf + 1.0) * rate) > dr.floor(phase + kf * rate)
        px = (dr.dot(rel, right) / depth / tx + 1.0) * (0.5 * w) + jx
        py = (1.0 - dr.dot(rel, up) / depth / ty) * (0.5 * h) + jy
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
        side = _splat_side(s_l, fp, view)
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

    zeros = dr.zeros(UInt32, dr.width(batch))
    _, kept, writes = dr.while_loop(
        (UInt32(0), zeros, UInt32(zeros)),
        lambda i, kept, writes: i * BATCHES + offset < count,
        body,
    )
    return dr.sum(kept), dr.sum(writes)


def _splat_side(s_l, footprint: int, view: _View):
    """The splat's side in pixels, for a level whose voxel covers ``s_l`` pixels (module docstring)."""
    return UInt32(dr.clip(dr.ceil(footprint * s_l / view.spacing), footprint, MAX_FOOTPRINT))


def _fill_gaps(buffer, view: _View, size):
    """The buffer with one-pixel gaps within a surface closed (module docstring)."""
    w, h = size
    pixel = dr.arange(UInt32, w * h)
    x, y = _m.Int32(pixel % w), _m.Int32(pixel // w)
    empty = dr.gather(UInt64, buffer, pixel) == UInt64(EMPTY)
    out = dr.gather(UInt64, buffer, pixel)
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
        inside = (x - dx >= 0) & (x + dx < w) & (y - dy >= 0) & (y + dy < h) & (y + dy >= 0) & (y - dy < h)
        a = dr.gather(UInt64, buffer, UInt32((y - dy) * w + (x - dx)), empty & inside)
        b = dr.gather(UInt64, buffer, UInt32((y + dy) * w + (x + dx)), empty & inside)
        za = dr.reinterpret_array(Float, UInt32(a >> 32))
        zb = dr.reinterpret_array(Float, UInt32(b >> 32))
        both = (a != UInt64(EMPTY)) & (b != UInt64(EMPTY))
        close = dr.abs(za - zb) < GAP_DEPTH_PIXELS * dr.minimum(za, zb) / view.f_px
        out = dr.select(empty & inside & both & close, dr.minimum(out, dr.minimum(a, b)), out)
    return out


def _resolve(points, settings, view, inst_arrays, lanes, visible, buffer, size) -> GBuffer:
    """The gbuffer of the winning keys (module docstring)."""
    sr, rot, tr, scale_buf = inst_arrays
    lane_inst, lane_cluster, _, _ = lanes
    w, h = size
    covered = buffer != UInt64(EMPTY)
    slot = UInt32(buffer & UInt64(NO_ID))
    point_depth = dr.reinterpret_array(Float, UInt32(buffer >> 32))
    lane = dr.gather(UInt32, visible, slot // CLUSTER_SIZE, covered)
    inst = dr.gather(UInt32, lane_inst, lane, covered)
    cluster = dr.gather(UInt32, lane_cluster, lane, covered)
    point = dr.gather(UInt32, points.cluster_begin, cluster, covered) + slot % CLUSTER_SIZE
    position, normal, albedo, roughness = decode(points, point, cluster, covered)
    rows = _gather_matrix(rot, inst)
    normal = _apply(rows, normal)
    world = _apply(_gather_matrix(sr, inst), position) + dr.gather(Array3f, tr, inst)
    pixel = dr.arange(UInt32, w * h)
    sx = ((Float(pixel % w) + 0.5 - view.jitter[0]) * (2.0 / w) - 1.0) * view.tx
    sy = (1.0 - (Float(pixel // w) + 0.5 - view.jitter[1]) * (2.0 / h)) * view.ty
    ray = view.vec("forward") + sx * view.vec("right") + sy * view.vec("up")  # depth 1 along forward
    eye = view.vec("position")
    plane_depth = dr.dot(world - eye, normal) / dr.dot(ray, normal)
    s_l = dr.gather(Float, points.cluster_voxel, cluster, covered) * dr.gather(Float, scale_buf, inst, covered)
    side = _splat_side(s_l * view.f_px / point_depth, settings.footprint, view)
    reach = GRAZING_SLOPE * Float(side) * point_depth / view.f_px
    depth = dr.select(
        dr.isfinite(plane_depth), dr.clip(plane_depth, point_depth - reach, point_depth + reach), point_depth
    )
    channels = {
        "depth": dr.select(covered, depth, 0.0),
        "normal": dr.select(covered, normal, 0.0),
        "albedo": dr.select(covered, albedo, 0.0),
        "roughness": dr.select(covered, roughness, 0.0),
        "instance": dr.select(covered, inst, NO_ID),
        "point": dr.select(covered, point, NO_ID),
        "coverage": covered,
    }
    dr.eval(*channels.values())
    images = {k: v.numpy().reshape(h, w) for k, v in channels.items() if not isinstance(v, Array3f)}
    images.update({k: dr.ravel(v).numpy().reshape(h, w, 3) for k, v in channels.items() if isinstance(v, Array3f)})
    return GBuffer(**images, stats={"covered_pixels": int(images["coverage"].sum())})
