"""The resolve: each pixel's winning key → the gbuffer (the :mod:`realtime.splat` docstring, "Resolve")."""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module

from ..gbuffer import NO_ID, GBuffer
from ..loose.kernel import LOOSE, Seen
from ..points import CLUSTER_SIZE, decode
from ..settings import FrameSettings
from .cull import Visible
from .kernel import EMPTY, splat_side
from .scene import InstancePoses, SplatScene, apply
from .view import View

_m = array_module()
Float, UInt32, UInt64, Array3f = _m.Float, _m.UInt32, _m.UInt64, _m.Array3f

GRAZING_SLOPE = 8.0  # the resolve trusts a splat's tangent plane up to this depth change per pixel width


def winners(
    points: SplatScene,
    settings: FrameSettings,
    view: View,
    poses: InstancePoses,
    visible: Visible,
    buffer,
    seen: Seen | None = None,
) -> Winners | None:
    """Per covered pixel of the buffer (``pixel``, their indices), lazily: the winning (instance, point), its world
    normal, albedo and roughness, the pixel's ray (depth 1 along the view's axis), and the depth where the ray meets
    the point's tangent plane (module docstring). A loose splat's key (its slot's :data:`LOOSE` bit set) gives its
    seed's (``seen``, :mod:`realtime.loose`): the seed's normal, albedo and roughness, its id ``LOOSE | seed``, and
    the depth its sample was drawn at. Only the covered pixels are resolved; None when none is."""
    pixel = dr.compress(buffer != UInt64(EMPTY))
    if dr.width(pixel) == 0:
        return None
    key = dr.gather(UInt64, buffer, pixel)
    slot = UInt32(key & UInt64(NO_ID))
    point_depth = dr.reinterpret_array(Float, UInt32(key >> 32))
    loose = (slot & LOOSE) != 0 if seen is not None else dr.zeros(_m.Bool, dr.width(slot))
    n = dr.width(slot)
    if visible.width():
        tight = ~loose
        lane = dr.gather(UInt32, visible.index, slot // CLUSTER_SIZE, tight)
        inst = dr.gather(UInt32, visible.lanes.instance, lane, tight)
        cluster = dr.gather(UInt32, visible.lanes.index, lane, tight)
        point = dr.gather(UInt32, points.cluster_begin, cluster, tight) + slot % CLUSTER_SIZE
        position, normal, albedo, roughness = decode(points, point, cluster, tight)
    else:  # only loose splats were drawn
        inst, cluster, point = dr.zeros(UInt32, n), dr.zeros(UInt32, n), dr.zeros(UInt32, n)
        position, normal, albedo, roughness = (
            dr.zeros(Array3f, n),
            dr.zeros(Array3f, n),
            dr.zeros(Array3f, n),
            dr.zeros(Float, n),
        )
    if seen is not None:
        pair = slot & ~UInt32(LOOSE)
        seed = dr.gather(UInt32, seen.seed, pair, loose)
        inst = dr.select(loose, dr.gather(UInt32, seen.instance, pair, loose), inst)
        normal = dr.select(loose, dr.gather(Array3f, points.loose.normal, seed, loose), normal)
        albedo = dr.select(loose, dr.gather(Array3f, points.loose.albedo, seed, loose), albedo)
        roughness = dr.select(loose, dr.gather(Float, points.loose.roughness, seed, loose), roughness)
        point = dr.select(loose, seed | LOOSE, point)
    normal = apply(poses.rotation_rows(inst), normal)
    world = poses.to_world(inst, position)
    ray = view.pixel_ray(pixel)
    plane_depth = dr.dot(world - view.vec("position"), normal) / dr.dot(ray, normal)
    s_l = dr.gather(Float, points.cluster_voxel, cluster) * dr.gather(Float, poses.scale, inst)
    side = splat_side(s_l * view.f_px / point_depth, settings.footprint, view)
    reach = GRAZING_SLOPE * Float(side) * point_depth / view.f_px
    near = point_depth if view.caster else point_depth - reach  # a caster's splat is never nearer than its point
    depth = dr.select(dr.isfinite(plane_depth), dr.clip(plane_depth, near, point_depth + reach), point_depth)
    depth = dr.select(loose, point_depth, depth)
    if seen is not None and points.loose.coloured:
        albedo = dr.select(loose, albedo * splat_colour(points, seen, pair, seed, view, ray, depth, loose), albedo)
    return Winners(pixel, inst, point, normal, albedo, roughness, ray, depth)


def splat_colour(points: SplatScene, seen: Seen, pair, seed, view: View, ray, depth, active):
    """The colour of a loose splat's brush where the pixel's ray meets the splat's plane, at
    ``(u, v) = ((1 + d·a_u / |a_u|²) / 2, (1 + d·a_v / |a_v|²) / 2)`` for d the hit's offset from the seed's centre
    and a_u, a_v its half-side axes (the mini cloud's and the reference square's texture coordinates); a ray along
    the plane takes the sample's depth instead."""
    centre = dr.gather(Array3f, seen.centre, pair, active)
    axis_u, axis_v = (dr.gather(Array3f, a, pair, active) for a in (seen.axis_u, seen.axis_v))
    eye = view.vec("position")
    normal = dr.cross(axis_u, axis_v)
    t = dr.dot(centre - eye, normal) / dr.dot(ray, normal)
    d = eye + dr.select(dr.isfinite(t) & (t > 0.0), t, depth) * ray - centre
    u = dr.clip(0.5 + 0.5 * dr.dot(d, axis_u) / dr.squared_norm(axis_u), 0.0, 1.0)
    v = dr.clip(0.5 + 0.5 * dr.dot(d, axis_v) / dr.squared_norm(axis_v), 0.0, 1.0)
    return points.loose.colour(dr.gather(UInt32, points.loose.brush, seed, active), u, v, active)


@dataclass(frozen=True)
class Winners:
    """:func:`winners`, each a lazy device array over the covered pixels ``pixel``."""

    pixel: object
    instance: object
    point: object
    normal: object
    albedo: object
    roughness: object
    ray: object
    depth: object


def resolve(
    points: SplatScene,
    settings: FrameSettings,
    view: View,
    poses: InstancePoses,
    visible: Visible,
    buffer,
    size,
    seen: Seen | None = None,
) -> GBuffer:
    """The gbuffer of the winning keys (module docstring, and :func:`winners` for loose splats), held as its covered
    pixels on the device (:meth:`GBuffer.on_device`)."""
    w, h = size
    win = winners(points, settings, view, poses, visible, buffer, seen)
    if win is None:
        return empty_gbuffer(w, h)
    device = {
        "pixel": win.pixel,
        "position": view.vec("position") + win.depth * win.ray,
        "depth": win.depth,
        "normal": win.normal,
        "albedo": win.albedo,
        "roughness": win.roughness,
        "instance": win.instance,
        "point": win.point,
    }
    dr.eval(*device.values())
    return GBuffer.on_device((h, w), device, {"covered_pixels": dr.width(win.pixel)})


def resolve_depth(points: SplatScene, settings: FrameSettings, view: View, poses: InstancePoses, visible, buffer):
    """The winning keys' depths alone, ∞ where nothing is drawn: a shadow map's texels, left on the device."""
    win = winners(points, settings, view, poses, visible, buffer)
    out = dr.full(Float, dr.inf, dr.width(buffer))
    if win is not None:
        dr.scatter(out, win.depth, win.pixel)
    return out


def empty_gbuffer(w: int, h: int) -> GBuffer:
    """The gbuffer of a frame in which nothing is drawn."""
    zeros, ids = np.zeros((h, w), dtype=np.float32), np.full((h, w), NO_ID, dtype=np.uint32)
    rgb = np.zeros((h, w, 3), dtype=np.float32)
    cov = np.zeros((h, w), dtype=bool)
    return GBuffer(zeros, rgb, rgb.copy(), zeros.copy(), ids, ids.copy(), cov, {"covered_pixels": 0}, rgb.copy())
