"""Every loose model's seeds and every brush's mini point clouds and colour texels in one set of device arrays
(:class:`LooseScene`)."""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_array, device_points
from shared_scene.splat_brush import Brush, brush_index, scene_brushes
from shared_scene.splat_seeds import Seeds
from shared_scene.splat_style import ORIENTATIONS, LooseStyle

from .brush import mini_clouds

_m = array_module()
Float, UInt32, Int32, Array3f = _m.Float, _m.UInt32, _m.Int32, _m.Array3f


@dataclass(frozen=True)
class LooseScene:
    """Seeds of every loose model, model by model (``models``: name → (first, end, style)), in model space; the
    mini clouds of every brush (:func:`shared_scene.splat_brush.scene_brushes` order) one after the other, each
    ``alpha_stride`` samples; and with ``coloured`` every brush's colour texels (a built-in's one white texel), row
    by row from ``texel_first`` of its ``texel_size`` (width, height)."""

    position: object  # Array3f
    normal: object  # Array3f
    albedo: object  # Array3f
    roughness: object  # Float
    size: object  # Float
    angle: object  # Float
    axis_u: object  # Array3f: the splat's axes along the surface (shared_scene.splat_seeds.tangent_axes)
    axis_v: object
    brush: object  # UInt32: the seed's brush, an index into the scene's brushes
    facing: object  # UInt32: 1 where the seed's splat faces the camera
    alpha: object  # Float: every brush's mini clouds
    alpha_stride: int
    models: dict  # name → (first seed, end seed, LooseStyle)
    coloured: bool  # whether any brush has a colour other than white
    texels: object  # Array3f: every brush's linear colour texels
    texel_first: object  # UInt32 per brush
    texel_size: object  # (UInt32, UInt32) per brush: width, height

    @property
    def count(self) -> int:
        return sum(end - first for first, end, _ in self.models.values())

    def colour(self, brush, u, v, active):
        """The brush's colour at (u, v), bilinear between texel centres and clamped at the edges, as
        :func:`shared_scene.splat_brush.bilinear` reads it."""
        w, h = (dr.gather(UInt32, a, brush, active) for a in self.texel_size)
        first = dr.gather(UInt32, self.texel_first, brush, active)
        x, y = u * Float(w) - 0.5, v * Float(h) - 0.5
        x0, y0 = dr.floor(x), dr.floor(y)
        fx, fy = x - x0, y - y0

        def at(dx, dy):
            i = dr.clip(Int32(x0) + dx, 0, Int32(w) - 1)
            j = dr.clip(Int32(y0) + dy, 0, Int32(h) - 1)
            return dr.gather(Array3f, self.texels, first + UInt32(j) * w + UInt32(i), active)

        top = at(0, 0) * (1.0 - fx) + at(1, 0) * fx
        bottom = at(0, 1) * (1.0 - fx) + at(1, 1) * fx
        return top * (1.0 - fy) + bottom * fy

    @classmethod
    def of(cls, models: dict[str, tuple[Seeds, LooseStyle, Brush]]) -> LooseScene:
        brushes = scene_brushes(b for _, _, b in models.values())
        clouds = [mini_clouds(b) for b in brushes]
        keys = ("position", "normal", "albedo", "roughness", "size", "angle", "axis_u", "axis_v")
        parts: dict[str, list] = {k: [] for k in keys}
        brush, facing, ranges, first = [], [], {}, 0
        for name, (seeds, style, b) in models.items():
            for key in parts:
                parts[key].append(getattr(seeds, key))
            brush.append(np.full(seeds.count, brush_index(brushes, b), dtype=np.uint32))
            facing.append(np.full(seeds.count, ORIENTATIONS.index(style.orient), dtype=np.uint32))
            ranges[name] = (first, first + seeds.count, style)
            first += seeds.count
        texels = [np.ones((1, 1, 3)) if b.texels is None else b.texels[..., :3] for b in brushes]
        sizes = np.array([t.shape[1::-1] for t in texels], dtype=np.uint32)
        starts = np.concatenate([[0], np.cumsum([t.shape[0] * t.shape[1] for t in texels])[:-1]]).astype(np.uint32)

        def cat(key, width):
            return np.concatenate(parts[key]) if parts[key] else np.zeros((0, 3) if width == 3 else 0)

        return cls(
            device_points(cat("position", 3)), device_points(cat("normal", 3)), device_points(cat("albedo", 3)),
            device_array(cat("roughness", 1)), device_array(cat("size", 1)), device_array(cat("angle", 1)),
            device_points(cat("axis_u", 3)), device_points(cat("axis_v", 3)),
            device_array(np.concatenate(brush) if brush else np.zeros(0, np.uint32), UInt32),
            device_array(np.concatenate(facing) if facing else np.zeros(0, np.uint32), UInt32),
            device_array(np.concatenate(clouds)), len(clouds[0]), ranges,
            any(b.coloured for b in brushes), device_points(np.concatenate([t.reshape(-1, 3) for t in texels])),
            device_array(starts, UInt32), (device_array(sizes[:, 0], UInt32), device_array(sizes[:, 1], UInt32)),
        )  # fmt: skip
