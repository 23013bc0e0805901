"""The loose splatter's kernel: every visible seed's mini point cloud → ``scatter_reduce(Min)`` into the frame's
buffer (the :mod:`realtime.loose` docstring has the formulas)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_array
from shared_scene.scene import Scene

from ..lanes import BATCHES, batched_lanes, walk
from ..sampling import uniform
from ..splat.scene import InstancePoses, apply
from ..splat.view import View
from .brush import LEVELS, MAX_SIDE, level_offsets
from .scene import LooseScene

_m = array_module()
Float, UInt32, UInt64, Bool, Array3f, Int32 = _m.Float, _m.UInt32, _m.UInt64, _m.Bool, _m.Array3f, _m.Int32

LOOSE = 0x80000000  # the slot bit of a loose splat's key: its low 31 bits are the visible pair
MAX_FOOTPRINT = 16  # pixels: a sample's side when the finest mini cloud is spread wider than a pixel


@dataclass(frozen=True)
class Seen:
    """The (instance, seed) pairs of the loose instances that are in front of the camera, in the frame, with their
    world centre, the splat's axes (half-side each), the level of their mini cloud and its samples' side in pixels."""

    instance: object  # UInt32
    seed: object  # UInt32
    centre: object  # Array3f
    axis_u: object  # Array3f, |axis_u| = side / 2
    axis_v: object
    level: object  # UInt32: the mini cloud has 2^level samples per side
    footprint: object  # UInt32
    pairs: int

    def count(self) -> int:
        return dr.width(self.seed)


def seed_pairs(loose: LooseScene, scene: Scene):
    """(instance, seed) lanes of every instance of a loose model."""
    inst, seed = [np.zeros(0, np.uint32)], [np.zeros(0, np.uint32)]
    for i, instance in enumerate(scene.instances):
        if instance.model in loose.models:
            first, end, _ = loose.models[instance.model]
            inst.append(np.full(end - first, i, dtype=np.uint32))
            seed.append(np.arange(first, end, dtype=np.uint32))
    return device_array(np.concatenate(inst), UInt32), device_array(np.concatenate(seed), UInt32)


def splat_axes(loose: LooseScene, seed, inst, view: View, poses: InstancePoses, half):
    """The splat's two half-side axes in the world: the seed's axes along the surface turned by the instance's
    rotation (``orient = surface``), or the view's right and up turned by the seed's angle (``camera``), as
    :func:`shared_scene.splat_seeds.turned` turns them."""
    rotation = poses.rotation_rows(inst)
    u, v = (apply(rotation, dr.gather(Array3f, axis, seed)) for axis in (loose.axis_u, loose.axis_v))
    angle = dr.gather(Float, loose.angle, seed)
    c, s = dr.cos(angle), dr.sin(angle)
    right, up = view.vec("right"), view.vec("up")
    facing = dr.gather(UInt32, loose.facing, seed) == 1
    u = dr.select(facing, c * right + s * up, u)
    v = dr.select(facing, c * up - s * right, v)
    return u * half, v * half


def visible_seeds(loose: LooseScene, scene: Scene, view: View, poses: InstancePoses) -> Seen:
    """The :class:`Seen` pairs: the splat's bounding sphere in front of the near plane and meeting the frustum; its
    mini cloud the smallest whose samples are at most 1/√2 pixel apart, ``k = 2^⌈log2 √2 P⌉`` for a splat of P pixels
    a side (at most :data:`MAX_SIDE`, whose samples then grow to squares of ``⌈√2 P / 64⌉`` pixels): a square grid
    of spacing a leaves no point farther than a/√2 from a sample, so every pixel (which holds a disc of radius ½)
    holds one, however the splat turns."""
    inst, seed = seed_pairs(loose, scene)
    pairs = dr.width(seed)
    if pairs == 0:
        return Seen(UInt32(), UInt32(), Array3f(), Array3f(), Array3f(), UInt32(), UInt32(), 0)
    scale = dr.gather(Float, poses.scale, inst)
    centre = poses.to_world(inst, dr.gather(Array3f, loose.position, seed))
    side = dr.gather(Float, loose.size, seed) * scale
    radius = side * math.sqrt(0.5)
    rel = centre - view.vec("position")
    z = dr.dot(rel, view.vec("forward"))
    x, y = dr.dot(rel, view.vec("right")), dr.dot(rel, view.vec("up"))
    grow = radius + view.coc_world(dr.maximum(z - radius, view.near)) + 2.0 * z / view.f_px
    keep = z - radius > view.near
    keep &= (dr.abs(x) - z * view.tx) < grow * dr.sqrt(1.0 + view.tx * view.tx)
    keep &= (dr.abs(y) - z * view.ty) < grow * dr.sqrt(1.0 + view.ty * view.ty)
    on = dr.compress(keep)
    inst, seed, centre, side, z = (dr.gather(type(a), a, on) for a in (inst, seed, centre, side, z))
    samples = math.sqrt(2.0) * side * view.f_px / z  # the samples a side needs
    level = UInt32(dr.clip(dr.ceil(dr.log2(dr.maximum(samples, 1.0))), 0.0, float(LEVELS - 1)))
    footprint = UInt32(dr.clip(dr.ceil(samples / MAX_SIDE), 1.0, float(MAX_FOOTPRINT)))
    axis_u, axis_v = splat_axes(loose, seed, inst, view, poses, 0.5 * side)
    return Seen(inst, seed, centre, axis_u, axis_v, level, footprint, pairs)


def splat_seeds(loose: LooseScene, view: View, seen: Seen, buffer, size):
    """Every sample of every seen seed's mini cloud kept where ``u < α`` (α its cell's alpha, u a hash of seed,
    frame, the seed and the pixel the sample lands in, shared by the seed's samples there), so that the seed covers
    a pixel with probability ``max α`` over its samples there, and written as ``depth bits << 32 | LOOSE | pair``
    into its footprint's pixels; returns the samples drawn and kept (Python ints)."""
    w, h = size
    v, offset = batched_lanes(seen.count())
    seed = dr.gather(UInt32, seen.seed, v)
    level = dr.gather(UInt32, seen.level, v)
    k = UInt32(1) << level
    count = k * k
    offsets = device_array(level_offsets(), UInt32)
    base = dr.gather(UInt32, loose.brush, seed) * loose.alpha_stride + dr.gather(UInt32, offsets, level)
    centre = dr.gather(Array3f, seen.centre, v)
    axis_u, axis_v = dr.gather(Array3f, seen.axis_u, v), dr.gather(Array3f, seen.axis_v, v)
    footprint = dr.gather(UInt32, seen.footprint, v)
    eye, forward, right, up = (view.vec(n) for n in ("position", "forward", "right", "up"))
    x_scale, y_scale = (0.5 * w) / view.tx, (0.5 * h) / view.ty
    jx, jy = view.jitter
    inv_k = dr.rcp(Float(k))
    key_id = UInt64(v | LOOSE)

    def body(i, drawn, kept):
        j = i * BATCHES + offset
        active = j < count
        alpha = dr.gather(Float, loose.alpha, base + j, active)
        a, b = Float(j % k), Float(j // k)
        su, sv = (a + 0.5) * inv_k * 2.0 - 1.0, (b + 0.5) * inv_k * 2.0 - 1.0
        world = centre + su * axis_u + sv * axis_v
        rel = world - eye
        depth = dr.dot(rel, forward)
        active &= depth > view.near
        drawn += dr.select(active, 1, 0)
        inv_z = dr.rcp(depth)
        px = dr.dot(rel, right) * inv_z * x_scale + (0.5 * w + jx)
        py = (0.5 * h + jy) - dr.dot(rel, up) * inv_z * y_scale
        pixel = UInt32(dr.clip(dr.floor(py), 0, h - 1)) * w + UInt32(dr.clip(dr.floor(px), 0, w - 1))
        active &= uniform(view.seed, view.frame_index, seed, pixel) < alpha
        key = (UInt64(dr.reinterpret_array(UInt32, depth)) << 32) | key_id
        x0 = Int32(dr.floor(px + 0.5 - 0.5 * Float(footprint)))
        y0 = Int32(dr.floor(py + 0.5 - 0.5 * Float(footprint)))

        def write(n):
            x, y = x0 + Int32(n % footprint), y0 + Int32(n // footprint)
            on = (x >= 0) & (x < w) & (y >= 0) & (y < h)
            dr.scatter_reduce(dr.ReduceOp.Min, buffer, key, UInt32(y) * w + UInt32(x), on)
            return (n + 1,)

        dr.while_loop((dr.zeros(UInt32, dr.width(j)),), lambda n: active & (n < footprint * footprint), write)
        kept += dr.select(active, 1, 0)
        return i + 1, drawn, kept

    drawn, kept = walk(offset, count, body)
    dr.eval(drawn, kept)
    return int(dr.sum(drawn)[0]), int(dr.sum(kept)[0])
