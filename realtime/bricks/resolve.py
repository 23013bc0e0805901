"""The brick engine's resolve: each covered pixel's winning key → its brick, the hit on the pixel's ray at the key's
depth, and there the trilinear field's gradient (the normal) and the trilinear blend of the corners' materials."""

from __future__ import annotations

import drjit as dr

from shared_scene.backend import array_module
from shared_scene.field.dual_grid import trilinear
from shared_scene.field.sparse import SAMPLES, unpack_material

from ..gbuffer import NO_ID, GBuffer
from ..splat.kernel import EMPTY
from ..splat.resolve import empty_gbuffer
from ..splat.scene import InstancePoses, apply
from ..splat.view import View
from .atlas import BrickScene
from .march import CORNERS, Visible, camera_ray, corner_distances, model_ray

_m = array_module()
Float, UInt32, UInt64, Array3f = _m.Float, _m.UInt32, _m.UInt64, _m.Array3f


def resolve(bricks: BrickScene, view: View, poses: InstancePoses, visible: Visible, buffer, size) -> GBuffer:
    """The gbuffer of the winning keys, held as its covered pixels on the device (:meth:`GBuffer.on_device`): the
    position ``origin + τ direction`` of the pixel's ray (the march's own, so the same point), the view depth τ, the
    world normal ``R ∇f / |∇f|``, albedo and roughness, the instance, and the brick as the ``point`` id."""
    w, h = size
    pixel = dr.compress(buffer != UInt64(EMPTY))
    if dr.width(pixel) == 0:
        return empty_gbuffer(w, h)
    key = dr.gather(UInt64, buffer, pixel)
    v = UInt32(key & UInt64(NO_ID))
    tau = dr.reinterpret_array(Float, UInt32(key >> 32))
    inst, brick = dr.gather(UInt32, visible.instance, v), dr.gather(UInt32, visible.brick, v)
    origin, direction = camera_ray(view, pixel, pixel % w, pixel // w)
    o, d = model_ray(poses, inst, origin, direction)
    voxel = dr.gather(Float, bricks.voxel, brick)
    u = (o + tau * d - dr.gather(Array3f, bricks.lo, brick)) / voxel
    corners, base, local = corner_distances(bricks, brick, voxel, u)
    _, gradient = trilinear(corners, local)
    albedo, roughness = Array3f(0.0), Float(0.0)
    for cx, cy, cz in CORNERS:
        weight = (local.x if cx else 1.0 - local.x) * (local.y if cy else 1.0 - local.y)
        weight *= local.z if cz else 1.0 - local.z
        a, r = unpack_material(dr.gather(UInt32, bricks.material, base + (cx + SAMPLES * (cy + SAMPLES * cz))))
        albedo += weight * a
        roughness += weight * r
    device = {
        "pixel": pixel,
        "position": origin + tau * direction,
        "depth": tau,
        "normal": dr.normalize(apply(poses.rotation_rows(inst), gradient)),
        "albedo": albedo,
        "roughness": roughness,
        "instance": inst,
        "point": brick,
    }
    dr.eval(*device.values())
    return GBuffer.on_device((h, w), device, {"covered_pixels": dr.width(pixel)})
