"""The splatter's input: every model's LOD point clouds packed into one set of device arrays (:class:`SplatScene`),
and each instance's pose at one instant (:class:`InstancePoses`)."""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_array
from shared_scene.motion import instance_pose
from shared_scene.scene import Scene

from ..bricks.atlas import BrickScene
from ..lod import ModelPoints
from ..loose.scene import LooseScene

_m = array_module()
Float, UInt32, Array3f = _m.Float, _m.UInt32, _m.Array3f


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
    point_cluster: object  # UInt32: each point's cluster
    groups: dict  # model name → (first group, end group)
    levels: dict  # model name → number of levels
    voxel0: dict  # model name → level-0 voxel size
    surface: dict  # model name → (first point, point count) of its level 0, one point per voxel face of surface
    clouds: dict  # model name → per level (first point, point count, voxel size)
    point_total: int
    bricks: BrickScene | None = None  # every model's bricks, where every model was built with them
    loose: LooseScene | None = None  # the loose models' seeds (realtime.loose), where there is one

    @classmethod
    def of(cls, models: dict[str, ModelPoints]) -> SplatScene:
        parts: dict[str, list] = {}

        def add(key, value):
            parts.setdefault(key, []).append(value)

        def v3(arr):
            return np.stack([c.numpy() for c in arr], -1).reshape(-1, 3)

        groups, levels, voxel0, surface, clouds = {}, {}, {}, {}, {}
        points = clusters = group = 0
        for name, mp in models.items():
            first = group
            clouds[name] = []
            for level, cloud in enumerate(mp.levels):
                clouds[name].append((points, cloud.point_count, cloud.voxel_size))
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
                add("point_cluster", cloud.cluster_of_point().numpy() + clusters)
                points += cloud.point_count
                clusters += cloud.cluster_total
                group += dr.width(cloud.group_begin)
            groups[name], levels[name], voxel0[name] = (first, group), len(mp.levels), mp.levels[0].voxel_size
            surface[name] = clouds[name][0][:2]

        def device(key):
            a = np.concatenate(parts[key]) if key in parts else np.zeros((0, 3) if key.endswith(("lo", "hi")) else 0)
            if a.ndim == 2 or key == "cone_axis":
                return Array3f(
                    *(Float(np.ascontiguousarray(a.reshape(-1, 3)[:, i], dtype=np.float32)) for i in range(3))
                )
            if key in ("cone_cos", "cluster_voxel"):
                return Float(a.astype(np.float32))
            return UInt32(a.astype(np.uint32))

        fields = [
            f
            for f in cls.__dataclass_fields__
            if f not in ("groups", "levels", "voxel0", "surface", "clouds", "point_total", "bricks", "loose")
        ]
        bricked = all(m.bricks is not None for m in models.values())
        loose = {n: (m.seeds, m.style, m.brush) for n, m in models.items() if m.seeds is not None}
        return cls(
            **{f: device(f) for f in fields},
            groups=groups,
            levels=levels,
            voxel0=voxel0,
            surface=surface,
            clouds=clouds,
            point_total=points,
            bricks=BrickScene.of({n: m.bricks for n, m in models.items()}) if bricked else None,
            loose=LooseScene.of(loose) if loose else None,
        )


@dataclass(frozen=True)
class InstancePoses:
    """Every instance's pose at one instant, on the device: ``world = linear · p + translation`` for a model-space
    point p, normals turn by ``rotation``; matrices are row-major, 9 Floats per instance."""

    linear: object  # Float: rotation · scale
    rotation: object  # Float
    translation: object  # Float, 3 per instance
    scale: object  # Float

    @classmethod
    def at(cls, scene: Scene, t: float) -> InstancePoses:
        poses = [instance_pose(inst, t) for inst in scene.instances]
        linear = np.array([p.scale * p.rotation for p in poses]).reshape(-1, 9)
        rotation = np.array([p.rotation for p in poses]).reshape(-1, 9)
        translation = np.array([p.translation for p in poses]).reshape(-1, 3)
        scale = np.array([p.scale for p in poses])
        return cls(*(device_array(a) for a in (linear, rotation, translation, scale)))

    def linear_rows(self, i) -> list:
        return matrix_rows(self.linear, i)

    def rotation_rows(self, i) -> list:
        return matrix_rows(self.rotation, i)

    def to_world(self, i, p):
        """Model-space points ``p`` of instances ``i`` in world space."""
        return apply(self.linear_rows(i), p) + dr.gather(Array3f, self.translation, i)


def matrix_rows(buf, i) -> list:
    """Rows of the 3×3 matrices stored row-major, 9 Floats each, at indices ``i``."""
    return [Array3f(*(dr.gather(Float, buf, 9 * i + 3 * r + c) for c in range(3))) for r in range(3)]


def apply(rows, v):
    """Matrix (rows) × vector."""
    return Array3f(dr.dot(rows[0], v), dr.dot(rows[1], v), dr.dot(rows[2], v))
