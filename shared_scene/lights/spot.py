"""A spot light: intensity I · colour inside ``inner_angle`` of its axis, falling linearly in angle to 0 at
``outer_angle`` (Mitsuba's ``spot``: ``beam_width`` = inner, ``cutoff_angle`` = outer), ``I · colour · falloff / d²``
at distance d. Shadowed by a perspective imperfect shadow map over its outer cone, its fog sampled equi-angularly
within that cone."""

from __future__ import annotations

import math
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from ..primitives import Direction, NonNegative, Vec3
from .base import Category, FogSampling, Light, ShadowProjection, drjit_vectors
from .point import local_rays


def spot_falloff(cos_theta, inner_deg: float, outer_deg: float):
    """``clamp((outer - θ) / (outer - inner), 0, 1)``, θ the angle from the axis, for numpy values or Dr.Jit arrays."""
    if isinstance(cos_theta, np.ndarray | float | int):
        theta = np.degrees(np.arccos(np.clip(cos_theta, -1.0, 1.0)))
        return np.clip((outer_deg - theta) / (outer_deg - inner_deg), 0.0, 1.0)
    dr, _ = drjit_vectors()
    theta = dr.acos(dr.clip(cos_theta, -1.0, 1.0)) * (180.0 / math.pi)
    return dr.clip((outer_deg - theta) / (outer_deg - inner_deg), 0.0, 1.0)


def perpendicular_up(d: np.ndarray) -> list[float]:
    """An up vector for a view along ``d``: +y unless ``d`` is within about 26° of it, then +x."""
    up = np.array([0.0, 1.0, 0.0]) if abs(d[1]) < 0.9 * np.linalg.norm(d) else np.array([1.0, 0.0, 0.0])
    return up.tolist()


class Spot(Light):
    """Spot light: full ``intensity`` inside ``inner_angle``, falling to 0 at ``outer_angle`` (half-angles, degrees),
    linearly in angle between them (:func:`spot_falloff`)."""

    category: ClassVar = Category.LOCAL
    shadow: ClassVar = ShadowProjection.PERSPECTIVE
    fog_sampling: ClassVar = FogSampling.EQUIANGULAR

    type: Literal["spot"] = "spot"
    position: Vec3
    direction: Direction
    intensity: NonNegative = 10.0
    colour: tuple[NonNegative, NonNegative, NonNegative] = (1.0, 1.0, 1.0)
    inner_angle: Annotated[float, Field(ge=0, lt=90)] = 20.0
    outer_angle: Annotated[float, Field(gt=0, lt=90)] = 30.0

    @model_validator(mode="after")
    def _cone(self):
        if self.inner_angle >= self.outer_angle:
            raise ValueError("inner_angle: must be < outer_angle")
        return self

    def incident(self, p):
        """(unit direction from the points ``p`` towards the light, ``I · colour · falloff / d²``)."""
        dr, Array3f = drjit_vectors()
        to_light = Array3f(*(float(v) for v in self.position)) - p
        d2 = dr.squared_norm(to_light)
        towards = to_light * dr.rsqrt(d2)
        axis = dr.normalize(Array3f(*(float(v) for v in self.direction)))
        falloff = spot_falloff(-dr.dot(towards, axis), self.inner_angle, self.outer_angle)
        return towards, Array3f(*(self.intensity * float(c) for c in self.colour)) * (falloff / d2)

    def rays(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return local_rays(self.position, p)

    def cone(self) -> tuple[np.ndarray, float]:
        return np.asarray(self.direction, dtype=np.float64), self.outer_angle

    def emitter(self) -> dict:
        """The Mitsuba emitter; its ``to_world`` needs Mitsuba (with a variant set) at call time."""
        import mitsuba as mi

        d = np.asarray(self.direction, dtype=np.float64)
        return {
            "type": "spot",
            "to_world": mi.ScalarTransform4f().look_at(
                origin=list(self.position), target=(np.asarray(self.position) + d).tolist(), up=perpendicular_up(d)
            ),
            "intensity": {"type": "rgb", "value": [self.intensity * c for c in self.colour]},
            "beam_width": self.inner_angle,
            "cutoff_angle": self.outer_angle,
        }
