"""An isotropic point light of intensity I · colour (W/sr): at distance d it delivers ``I · colour / d²`` to a
surface facing it; Mitsuba's ``point`` emitter. Shadowed by a dual-paraboloid imperfect shadow map, its fog sampled
equi-angularly."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np

from ..primitives import NonNegative, Vec3
from .base import Category, FogSampling, Light, ShadowProjection, drjit_vectors


def local_rays(position, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions (N, 3) from the points ``p`` towards ``position`` and the distances to it, in float64."""
    to_light = np.asarray(position, dtype=np.float64) - p
    length = np.linalg.norm(to_light, axis=-1)
    return to_light / np.maximum(length, 1e-12)[:, None], length


class Point(Light):
    """Isotropic point light of ``intensity`` W/sr."""

    category: ClassVar = Category.LOCAL
    shadow: ClassVar = ShadowProjection.DUAL_PARABOLOID
    fog_sampling: ClassVar = FogSampling.EQUIANGULAR

    type: Literal["point"] = "point"
    position: Vec3
    intensity: NonNegative = 10.0
    colour: tuple[NonNegative, NonNegative, NonNegative] = (1.0, 1.0, 1.0)

    def incident(self, p):
        """(unit direction from the points ``p`` towards the light, ``I · colour / d²``)."""
        dr, Array3f = drjit_vectors()
        to_light = Array3f(*(float(v) for v in self.position)) - p
        d2 = dr.squared_norm(to_light)
        return to_light * dr.rsqrt(d2), Array3f(*(self.intensity * float(c) for c in self.colour)) / d2

    def rays(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return local_rays(self.position, p)

    def emitter(self) -> dict:
        return {
            "type": "point",
            "position": list(self.position),
            "intensity": {"type": "rgb", "value": [self.intensity * c for c in self.colour]},
        }
