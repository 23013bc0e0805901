"""Culling: which (instance, group) and then (instance, cluster) pairs may draw a point this frame.

A pair is kept when its bounding sphere, grown by the splat footprint and the largest circle of confusion over its
depth range, meets the view frustum, when its depth range reaches the depths where its level is drawn
(:func:`level_depths`), and, for clusters, when its normal cone does not face away from every lens point
(the :mod:`realtime.splat` docstring has the formulas).
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_array
from shared_scene.scene import Scene

from ..points import GROUP_SIZE
from ..settings import FrameSettings
from .scene import InstancePoses, SplatScene, apply
from .view import View

_m = array_module()
Float, UInt32, Array3f = _m.Float, _m.UInt32, _m.Array3f


@dataclass(frozen=True)
class Lanes:
    """One lane per (instance, group) or (instance, cluster) pair, as device arrays."""

    instance: object  # UInt32
    index: object  # UInt32: the group's or the cluster's index in the SplatScene
    levels: object  # UInt32: the number of LOD levels of the instance's model
    voxel0: object  # Float: the model's level-0 voxel size

    def width(self) -> int:
        return dr.width(self.index)


@dataclass(frozen=True)
class Visible:
    """The candidate cluster lanes, the indices of those that passed, and the counts along the way."""

    lanes: Lanes
    index: object  # UInt32 into lanes
    counts: dict  # group_pairs, visible_groups, cluster_pairs

    def width(self) -> int:
        return dr.width(self.index)


def group_lanes(points: SplatScene, scene: Scene, skip: frozenset = frozenset()) -> Lanes:
    """Every (instance, group) pair of the scene but those of the models named in ``skip``."""
    inst, group, levels, voxel0 = [np.zeros(0, np.uint32)], [np.zeros(0, np.uint32)], [np.zeros(0, np.uint32)], []
    voxel0.append(np.zeros(0, np.float32))
    for i, instance in enumerate(scene.instances):
        if instance.model in skip:
            continue
        first, end = points.groups[instance.model]
        inst.append(np.full(end - first, i, dtype=np.uint32))
        group.append(np.arange(first, end, dtype=np.uint32))
        levels.append(np.full(end - first, points.levels[instance.model], dtype=np.uint32))
        voxel0.append(np.full(end - first, points.voxel0[instance.model], dtype=np.float32))
    return Lanes(
        device_array(np.concatenate(inst), UInt32), device_array(np.concatenate(group), UInt32),
        device_array(np.concatenate(levels), UInt32), device_array(np.concatenate(voxel0)),
    )  # fmt: skip


def cluster_lanes(points: SplatScene, groups: Lanes, visible_groups) -> Lanes:
    """The (instance, cluster) pairs of the clusters of the visible groups."""
    slot = dr.arange(UInt32, dr.width(visible_groups) * GROUP_SIZE)
    lane = dr.gather(UInt32, visible_groups, slot // GROUP_SIZE)
    group = dr.gather(UInt32, groups.index, lane)
    j = slot % GROUP_SIZE
    valid = dr.compress(j < dr.gather(UInt32, points.group_count, group))
    lane, group, j = (dr.gather(UInt32, v, valid) for v in (lane, group, j))
    cluster = dr.gather(UInt32, points.group_begin, group) + j
    inst = dr.gather(UInt32, groups.instance, lane)
    levels = dr.gather(UInt32, groups.levels, lane)
    return Lanes(inst, cluster, levels, dr.gather(Float, groups.voxel0, lane))


def level_depths(level, levels, voxel0, scale, view: View):
    """The view depths [z_lo, z_hi) where ``clamp(floor(λ), 0, L - 1) = level``: λ(z) ≥ l exactly when
    ``z ≥ 2^(l - lod_bias) · v₀ · scale · f_px / spacing`` (:mod:`realtime.splat`); level 0 reaches z = 0 and the
    last level reaches infinity."""
    unit = voxel0 * scale * (view.f_px / view.spacing) * view.lod_scale
    lf = Float(level)
    z_lo = dr.select(level == 0, 0.0, unit * dr.exp2(lf))
    z_hi = dr.select(level + 1 >= levels, dr.inf, unit * dr.exp2(lf + 1.0))
    return z_lo, z_hi


def world_sphere(lo, hi, inst, scale, poses: InstancePoses):
    """The world-space bounding sphere (centre, radius) of the model-space boxes [lo, hi] of instances ``inst``
    (``scale`` their scales)."""
    return poses.to_world(inst, (lo + hi) * 0.5), dr.norm(hi - lo) * 0.5 * scale


def in_view(lo, hi, level, lanes: Lanes, view: View, settings: FrameSettings, poses: InstancePoses, cone=None):
    """Mask of the boxes [lo, hi] (model space) of the lanes' instances that may draw a point (module docstring):
    in the frustum, at a depth where their level is drawn, and, given ``cone`` (axis, cos), not facing away; every
    lane with ``settings.cull`` off (the kernel's per-point tests then decide alone: the same frame, slower)."""
    if not settings.cull:
        return dr.full(_m.Bool, True, lanes.width())
    inst = lanes.instance
    scale = dr.gather(Float, poses.scale, inst)
    centre, radius = world_sphere(lo, hi, inst, scale, poses)
    rel = centre - view.vec("position")
    z = dr.dot(rel, view.vec("forward"))
    z_near = dr.maximum(z - radius, view.near)
    z_far = z + radius
    grow = radius + view.coc_world(z_near) + view.coc_world(z_far) + (settings.footprint + 1.0) * z_far / view.f_px
    tx, ty = view.tx, view.ty
    x, y = dr.dot(rel, view.vec("right")), dr.dot(rel, view.vec("up"))
    keep = z_far > view.near
    keep &= (dr.abs(x) - z * tx) < grow * dr.sqrt(1.0 + tx * tx)
    keep &= (dr.abs(y) - z * ty) < grow * dr.sqrt(1.0 + ty * ty)
    z_lo, z_hi = level_depths(level, lanes.levels, lanes.voxel0, scale, view)
    keep &= (z_far >= z_lo) & (z_near < z_hi)
    if cone is not None:
        axis = apply(poses.rotation_rows(inst), cone[0])
        r_lens = radius + view.aperture
        sin_a = dr.sqrt(dr.maximum(1.0 - cone[1] * cone[1], 0.0))
        keep &= ~((cone[1] > 0) & (dr.dot(rel, axis) - r_lens > sin_a * (dr.norm(rel) + r_lens)))
    return keep


def visible_clusters(
    points: SplatScene, scene: Scene, settings: FrameSettings, view: View, poses: InstancePoses, skip=frozenset()
):
    """The :class:`Visible` cluster lanes (but those of the models named in ``skip``): groups are culled first, then
    the clusters of the groups that pass."""
    groups = group_lanes(points, scene, skip)
    g = groups.index
    if groups.width() == 0:  # only models without a surface
        return Visible(groups, UInt32(), {"group_pairs": 0, "visible_groups": 0, "cluster_pairs": 0})
    group_in_view = in_view(
        dr.gather(Array3f, points.group_lo, g), dr.gather(Array3f, points.group_hi, g),
        dr.gather(UInt32, points.group_level, g), groups, view, settings, poses,
    )  # fmt: skip
    visible_groups = dr.compress(group_in_view)
    if dr.width(visible_groups) == 0:
        return Visible(groups, UInt32(), {"group_pairs": dr.width(g), "visible_groups": 0, "cluster_pairs": 0})
    lanes = cluster_lanes(points, groups, visible_groups)
    c = lanes.index
    cone = (dr.gather(Array3f, points.cone_axis, c), dr.gather(Float, points.cone_cos, c))
    cluster_in_view = in_view(
        dr.gather(Array3f, points.box_lo, c), dr.gather(Array3f, points.box_hi, c),
        dr.gather(UInt32, points.cluster_level, c), lanes, view, settings, poses, cone,
    )  # fmt: skip
    counts = {"group_pairs": dr.width(g), "visible_groups": dr.width(visible_groups), "cluster_pairs": dr.width(c)}
    return Visible(lanes, dr.compress(cluster_in_view), counts)
