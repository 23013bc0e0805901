"""The sun: a directional light of irradiance E · colour (W/m² on a surface facing it), travelling along
``direction``; Mitsuba's ``directional`` emitter. Shadowed by cascades, its fog marched."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np

from ..primitives import Direction, NonNegative
from .base import Category, FogSampling, Light, ShadowProjection, drjit_vectors


class Sun(Light):
    """Directional light; ``direction`` is the direction the light travels (from the sun into the scene)."""

    category: ClassVar = Category.DIRECTIONAL
    shadow: ClassVar = ShadowProjection.CASCADES
    fog_sampling: ClassVar = FogSampling.MARCH

    type: Literal["sun"] = "sun"
    direction: Direction = (-0.4, -1.0, -0.3)
    irradiance: NonNegative = 3.0
    colour: tuple[NonNegative, NonNegative, NonNegative] = (1.0, 1.0, 1.0)

    def incident(self, p):
        """(−direction normalised, E · colour), as Array3f literals that broadcast against ``p``."""
        dr, Array3f = drjit_vectors()
        towards = -dr.normalize(Array3f(*(float(v) for v in self.direction)))
        return towards, Array3f(*(self.irradiance * float(c) for c in self.colour))

    def rays(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = -np.asarray(self.direction, dtype=np.float64)
        return np.broadcast_to(d / np.linalg.norm(d), p.shape), np.full(len(p), np.inf)

    def emitter(self) -> dict:
        return {
            "type": "directional",
            "direction": list(self.direction),
            "irradiance": {"type": "rgb", "value": [self.irradiance * c for c in self.colour]},
        }
