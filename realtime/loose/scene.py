"""Every loose model's seeds and every brush's mini point clouds in one set of device arrays (:class:`LooseScene`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_array, device_points
from shared_scene.splat_seeds import Seeds
from shared_scene.splat_style import BRUSHES, ORIENTATIONS, LooseStyle

from .brush import mini_clouds

_m = array_module()
Float, UInt32 = _m.Float, _m.UInt32


@dataclass(frozen=True)
class LooseScene:
    """Seeds of every loose model, model by model (``models``: name → (first, end, style)), in model space; the
    mini clouds of every brush one after the other, :data:`shared_scene.splat_style.BRUSHES` order, each
    ``alpha_stride`` samples."""

    position: object  # Array3f
    normal: object  # Array3f
    albedo: object  # Array3f
    roughness: object  # Float
    size: object  # Float
    angle: object  # Float
    axis_u: object  # Array3f: the splat's axes along the surface (shared_scene.splat_seeds.tangent_axes)
    axis_v: object
    brush: object  # UInt32: the seed's brush, an index into BRUSHES
    facing: object  # UInt32: 1 where the seed's splat faces the camera
    alpha: object  # Float: every brush's mini clouds
    alpha_stride: int
    models: dict  # name → (first seed, end seed, LooseStyle)

    @property
    def count(self) -> int:
        return sum(end - first for first, end, _ in self.models.values())

    @classmethod
    def of(cls, models: dict[str, tuple[Seeds, LooseStyle]]) -> LooseScene:
        clouds = [mini_clouds(b) for b in BRUSHES]
        keys = ("position", "normal", "albedo", "roughness", "size", "angle", "axis_u", "axis_v")
        parts: dict[str, list] = {k: [] for k in keys}
        brush, facing, ranges, first = [], [], {}, 0
        for name, (seeds, style) in models.items():
            for key in parts:
                parts[key].append(getattr(seeds, key))
            brush.append(np.full(seeds.count, BRUSHES.index(style.brush), dtype=np.uint32))
            facing.append(np.full(seeds.count, ORIENTATIONS.index(style.orient), dtype=np.uint32))
            ranges[name] = (first, first + seeds.count, style)
            first += seeds.count

        def cat(key, width):
            return np.concatenate(parts[key]) if parts[key] else np.zeros((0, 3) if width == 3 else 0)

        return cls(
            device_points(cat("position", 3)), device_points(cat("normal", 3)), device_points(cat("albedo", 3)),
            device_array(cat("roughness", 1)), device_array(cat("size", 1)), device_array(cat("angle", 1)),
            device_points(cat("axis_u", 3)), device_points(cat("axis_v", 3)),
            device_array(np.concatenate(brush) if brush else np.zeros(0, np.uint32), UInt32),
            device_array(np.concatenate(facing) if facing else np.zeros(0, np.uint32), UInt32),
            device_array(np.concatenate(clouds)), len(clouds[0]), ranges,
        )  # fmt: skip
