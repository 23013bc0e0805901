"""The brick engine's kernels: the cut and cull of (instance, brick) pairs, each visible brick's screen rectangle,
and per pixel of it a march along the camera ray from the brick's entry to its exit (the :mod:`realtime.bricks`
docstring has the formulas)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_array
from shared_scene.field.dual_grid import CORNERS, trilinear
from shared_scene.field.sparse import BLOCK, SAMPLES
from shared_scene.scene import Scene

from ..lanes import BATCHES, batched_lanes, walk
from ..sampling import uniform
from ..settings import FrameSettings
from ..splat.cull import world_sphere
from ..splat.scene import InstancePoses, apply
from ..splat.view import View
from .atlas import BrickScene, decode_distance

_m = array_module()
Float, UInt8, UInt32, UInt64, Bool, Array3f = _m.Float, _m.UInt8, _m.UInt32, _m.UInt64, _m.Bool, _m.Array3f

MIN_STEP = 0.25  # voxels: the march's shortest step, where the distance is near 0
MAX_STEPS = 40  # a brick's diagonal is 4√3 ≈ 6.9 voxels: 28 shortest steps
REFINE = 2  # regula falsi steps between the last point outside and the first inside
LIPSCHITZ = math.sqrt(3.0)  # of a trilinear interpolant of 1-Lipschitz samples: each partial derivative is ≤ 1
SEAM = 1.0 / 16.0  # voxels the march reaches beyond the brick's box, continuing its outer voxels' interpolants
SEAM_PIXELS = 0.05  # the screen rectangle's margin for the seam and rounding
OVERLAP = 0.01  # a level's hits are kept this fraction of depth beyond its range, so that levels meet without cracks


@dataclass(frozen=True)
class Visible:
    """The visible (instance, brick) pairs: the instance, the brick, its screen rectangle (x0, y0, width, height) in
    pixels clipped to the frame, and the view depths [near, far) where its hits are kept (its level's range grown by
    :data:`OVERLAP`, no nearer than the near plane)."""

    instance: object  # UInt32
    brick: object  # UInt32
    x0: object  # UInt32
    y0: object
    width: object
    height: object
    near: object  # Float
    far: object
    pairs: int  # (instance, brick) pairs before the cull

    def count(self) -> int:
        return dr.width(self.brick)


def brick_pairs(bricks: BrickScene, scene: Scene):
    """(instance, brick) UInt32 lanes of every instance's model's bricks."""
    inst, brick = [np.zeros(0, np.uint32)], [np.zeros(0, np.uint32)]
    for i, instance in enumerate(scene.instances):
        first, end = bricks.models[instance.model]
        inst.append(np.full(end - first, i, dtype=np.uint32))
        brick.append(np.arange(first, end, dtype=np.uint32))
    return device_array(np.concatenate(inst), UInt32), device_array(np.concatenate(brick), UInt32)


def level_range(level, levels, unit):
    """The view depths [z_lo, z_hi) where a brick of ``level`` (of ``levels``) is drawn: the level whose bricks
    cover between ``brick_pixels`` and twice that, ``unit = 4 v₀ · scale · f_px / brick_pixels · 2^(-lod_bias)``
    (module docstring); the first level reaches 0 and the last infinity."""
    lf = Float(level)
    z_lo = dr.select(level == 0, 0.0, unit * dr.exp2(lf))
    z_hi = dr.select(level + 1 >= levels, dr.inf, unit * dr.exp2(lf + 1.0))
    return z_lo, z_hi


def depth_unit(bricks: BrickScene, scene: Scene, settings: FrameSettings, view: View, inst, scale):
    """Per lane of instances ``inst`` (of scales ``scale``): :func:`level_range`'s ``unit``, and the level count."""
    voxel0 = device_array(np.array([bricks.voxel0[i.model] for i in scene.instances], dtype=np.float32))
    levels = device_array(np.array([bricks.levels[i.model] for i in scene.instances], dtype=np.uint32), UInt32)
    unit = dr.gather(Float, voxel0, inst) * (BLOCK * scale) * view.f_px * view.lod_scale
    return unit / dr.opaque(Float, settings.brick_pixels), dr.gather(UInt32, levels, inst)


def visible_bricks(bricks: BrickScene, scene: Scene, settings: FrameSettings, view: View, poses: InstancePoses):
    """The :class:`Visible` pairs: the brick's eight corners in front of the near plane, its rectangle meeting the
    frame, and its depth range meeting its level's (grown by :data:`OVERLAP`)."""
    inst, brick = brick_pairs(bricks, scene)
    pairs = dr.width(brick)
    w, h = scene.camera.resolution
    if pairs == 0:
        return Visible(*(UInt32() for _ in range(6)), Float(), Float(), 0)
    lo, hi = dr.gather(Array3f, bricks.box_lo, brick), dr.gather(Array3f, bricks.box_hi, brick)
    x_lo, y_lo, z_lo = Float(dr.inf), Float(dr.inf), Float(dr.inf)
    x_hi, y_hi, z_hi = Float(-dr.inf), Float(-dr.inf), Float(-dr.inf)
    for c in CORNERS:
        corner = Array3f(*(hi[a] if c[a] else lo[a] for a in range(3)))
        x, y, z = view.project(poses.to_world(inst, corner))
        x_lo, x_hi, y_lo, y_hi = dr.minimum(x_lo, x), dr.maximum(x_hi, x), dr.minimum(y_lo, y), dr.maximum(y_hi, y)
        z_lo, z_hi = dr.minimum(z_lo, z), dr.maximum(z_hi, z)
    # pixel i samples i + 0.5 - jitter: the pixels whose samples lie in [x_lo, x_hi], grown by the lens's largest
    # circle of confusion over the box's depths, A f_px |1/z - 1/F|, and by the seam the march reaches beyond the box
    z_near = dr.maximum(z_lo, view.near)
    coc = dr.maximum(dr.abs(dr.rcp(z_near) - dr.rcp(view.focus)), dr.abs(dr.rcp(z_hi) - dr.rcp(view.focus)))
    reach = view.aperture * view.f_px * coc + SEAM_PIXELS
    jx, jy = view.jitter
    x0 = dr.maximum(dr.ceil(x_lo - reach - 0.5 + jx), 0.0)
    y0 = dr.maximum(dr.ceil(y_lo - reach - 0.5 + jy), 0.0)
    x1 = dr.minimum(dr.floor(x_hi + reach - 0.5 + jx) + 1.0, float(w))
    y1 = dr.minimum(dr.floor(y_hi + reach - 0.5 + jy) + 1.0, float(h))
    unit, levels = depth_unit(bricks, scene, settings, view, inst, dr.gather(Float, poses.scale, inst))
    near, far = level_range(dr.gather(UInt32, bricks.level, brick), levels, unit)
    near, far = dr.maximum(near * (1.0 - OVERLAP), view.near), far * (1.0 + OVERLAP)
    keep = (z_lo > view.near) & (x1 > x0) & (y1 > y0) & (z_hi >= near) & (z_lo < far)
    if settings.cull:
        keep &= ~faces_away(bricks, brick, inst, lo, hi, view, poses)
    on = dr.compress(keep)
    x0, y0 = dr.gather(UInt32, UInt32(x0), on), dr.gather(UInt32, UInt32(y0), on)
    width = dr.gather(UInt32, UInt32(x1), on) - x0
    height = dr.gather(UInt32, UInt32(y1), on) - y0
    near, far = dr.gather(Float, near, on), dr.gather(Float, far, on)
    return Visible(dr.gather(UInt32, inst, on), dr.gather(UInt32, brick, on), x0, y0, width, height, near, far, pairs)


def faces_away(bricks: BrickScene, brick, inst, lo, hi, view: View, poses: InstancePoses):
    """Whether the gradient cone of each brick (:func:`.atlas.surface_bounds`) faces away from every lens point
    over its box [lo, hi]: the splatter's test (:mod:`realtime.splat`), ``dot(c - e, a) - r' > sin α (|c - e| +
    r')``, so that no camera ray crosses from outside to inside there."""
    centre, radius = world_sphere(lo, hi, inst, dr.gather(Float, poses.scale, inst), poses)
    rel = centre - view.vec("position")
    axis = apply(poses.rotation_rows(inst), dr.gather(Array3f, bricks.cone_axis, brick))
    cos = dr.gather(Float, bricks.cone_cos, brick)
    r_lens = radius + view.aperture
    sin_a = dr.sqrt(dr.maximum(1.0 - cos * cos, 0.0))
    return (cos > 0) & (dr.dot(rel, axis) - r_lens > sin_a * (dr.norm(rel) + r_lens))


def camera_ray(view: View, pixel, x, y):
    """The ray (origin, direction with unit depth along the view axis) of each pixel's sample: through the pixel
    centre less the frame's jitter, and for a thin lens from a lens point (a uniform disc sample per seed, frame and
    pixel) through the point at the focus depth on the pinhole ray."""
    eye = view.vec("position")
    w, h = view.frame.width, view.frame.height
    sx = ((Float(x) + 0.5 - view.jitter[0]) * (2.0 / w) - 1.0) * view.tx
    sy = (1.0 - (Float(y) + 0.5 - view.jitter[1]) * (2.0 / h)) * view.ty
    direction = view.vec("forward") + sx * view.vec("right") + sy * view.vec("up")
    if not view.thin:
        return eye, direction
    u1, u2 = uniform(view.seed, view.frame_index, 0xB41C, pixel), uniform(view.seed, view.frame_index, 0xB41D, pixel)
    r, phi = view.aperture * dr.sqrt(u1), 2.0 * math.pi * u2
    lens = r * dr.cos(phi) * view.vec("right") + r * dr.sin(phi) * view.vec("up")
    return eye + lens, direction - lens / view.focus


def model_ray(poses: InstancePoses, inst, origin, direction):
    """The world ray ``origin + τ direction`` in the model space of instances ``inst``: ``p = Rᵀ (x − T) / s``,
    with the same parameter τ."""
    rows = poses.rotation_rows(inst)
    transposed = [Array3f(rows[0][c], rows[1][c], rows[2][c]) for c in range(3)]
    inv_scale = dr.rcp(dr.gather(Float, poses.scale, inst))
    t = dr.gather(Array3f, poses.translation, inst)
    return apply(transposed, origin - t) * inv_scale, apply(transposed, direction) * inv_scale


def corner_distances(bricks: BrickScene, brick, voxel, u, active=True):
    """The eight corner distances (in :data:`CORNERS` order) of the voxels holding local points ``u`` ∈ [0, 4]³
    (in voxels) of ``brick`` (of voxel ``voxel``), the index of each voxel's lower corner sample, and ``u`` local to
    that voxel."""
    cell = dr.clip(dr.floor(u), 0.0, float(BLOCK - 1))
    base = brick * (SAMPLES**3) + UInt32(cell.x) + SAMPLES * UInt32(cell.y) + SAMPLES * SAMPLES * UInt32(cell.z)
    d = [
        decode_distance(dr.gather(UInt8, bricks.code, base + (cx + SAMPLES * (cy + SAMPLES * cz)), active), voxel)
        for cx, cy, cz in CORNERS
    ]
    return d, base, u - cell


def march(bricks: BrickScene, view: View, poses: InstancePoses, visible: Visible, buffer, size):
    """Every pixel of every visible brick's rectangle marched (:func:`march_ray`), each hit written as ``depth bits
    << 32 | visible index`` into ``buffer`` by ``scatter_reduce(Min)``; returns the pixels marched and the hits
    written (Python ints).

    Each visible brick gets :data:`BATCHES` consecutive lanes; at step i lane j takes pixel ``16 i + j`` of the
    rectangle, so a brick's lanes write into its own patch of pixels. A pixel whose buffer already holds a depth in
    front of the ray's entry into the brick is not marched (that read may race a write: it only ever skips a march
    whose hit could not win)."""
    w, _ = size
    v, offset = batched_lanes(visible.count())
    inst, brick = dr.gather(UInt32, visible.instance, v), dr.gather(UInt32, visible.brick, v)
    x0, y0 = dr.gather(UInt32, visible.x0, v), dr.gather(UInt32, visible.y0, v)
    rw = dr.gather(UInt32, visible.width, v)
    area = rw * dr.gather(UInt32, visible.height, v)
    lo = dr.gather(Array3f, bricks.lo, brick)
    voxel = dr.gather(Float, bricks.voxel, brick)
    apron = SEAM * voxel
    box_lo, box_hi = dr.gather(Array3f, bricks.box_lo, brick) - apron, dr.gather(Array3f, bricks.box_hi, brick) + apron
    near, far = dr.gather(Float, visible.near, v), dr.gather(Float, visible.far, v)

    def body(i, marched, hits):
        j = i * BATCHES + offset
        active = j < area
        x, y = x0 + j % rw, y0 + j // rw
        pixel = y * w + x
        o, d = model_ray(poses, inst, *camera_ray(view, pixel, x, y))
        inv = dr.rcp(d)
        t_a, t_b = (box_lo - o) * inv, (box_hi - o) * inv
        t0 = dr.maximum(dr.max(dr.minimum(t_a, t_b)), near)
        t1 = dr.minimum(dr.min(dr.maximum(t_a, t_b)), far)
        active &= t0 < t1
        written = UInt32(dr.gather(UInt64, buffer, pixel, active) >> 32)  # positive depths order as their bits
        active &= dr.reinterpret_array(UInt32, t0) < written
        marched += dr.select(active, 1, 0)
        tau, hit = march_ray(bricks, brick, voxel, o, d, lo, t0, t1, active)
        key = (UInt64(dr.reinterpret_array(UInt32, tau)) << 32) | UInt64(v)
        dr.scatter_reduce(dr.ReduceOp.Min, buffer, key, pixel, hit)
        hits += dr.select(hit, 1, 0)
        return i + 1, marched, hits

    marched, hits = walk(offset, area, body)
    dr.eval(marched, hits)
    return int(dr.sum(marched)[0]), int(dr.sum(hits)[0])


def march_ray(bricks: BrickScene, brick, voxel, o, d, lo, t0, t1, active):
    """(τ, hit) of the first crossing from outside (f ≥ 0) to inside (f < 0) of the brick's trilinear field f along
    ``o + τ d``, τ ∈ [t0, t1], for the ``active`` lanes: steps of ``max(f / √3, MIN_STEP voxels)`` (a step of f / √3
    cannot pass a zero of a √3-Lipschitz field), at most :data:`MAX_STEPS`, then :data:`REFINE` regula falsi steps
    between the last point outside and the first inside. A march that starts inside must leave before it can hit."""
    speed = dr.norm(d) / voxel  # voxels per unit of τ

    def field(tau):
        corners, _, local = corner_distances(bricks, brick, voxel, (o + tau * d - lo) / voxel, active)
        return trilinear(corners, local)[0]

    def step(tau, f, outside, a, fa, hit, done, n):
        inside = f < 0
        hit = outside & inside
        outside |= ~inside
        a, fa = dr.select(inside, a, tau), dr.select(inside, fa, f)
        done = hit | (tau >= t1)
        tau = dr.select(done, tau, dr.minimum(tau + dr.maximum(dr.abs(f) / (LIPSCHITZ * voxel), MIN_STEP) / speed, t1))
        f = dr.select(done, f, field(tau))
        return tau, f, outside, a, fa, hit, done, n + 1

    def running(tau, f, outside, a, fa, hit, done, n):
        return active & ~done & (n < MAX_STEPS)

    f0 = field(t0)
    false = dr.zeros(Bool, dr.width(f0))
    start = (Float(t0), f0, Bool(false), Float(t0), Float(f0), Bool(false), Bool(false), dr.zeros(UInt32, dr.width(f0)))
    b, fb, _, a, fa, hit, _, _ = dr.while_loop(start, running, step)
    for _ in range(REFINE):
        m = a + (b - a) * (fa / (fa - fb))
        fm = field(m)
        inside = fm < 0
        b, fb = dr.select(inside, m, b), dr.select(inside, fm, fb)
        a, fa = dr.select(inside, a, m), dr.select(inside, fa, fm)
    return a + (b - a) * (fa / (fa - fb)), hit & active
