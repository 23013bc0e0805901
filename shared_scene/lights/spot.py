"""A spot light: intensity I · colour inside ``inner_angle`` of its axis, falling linearly in angle to 0 at
``outer_angle`` (Mitsuba's ``spot``: ``beam_width`` = inner, ``cutoff_angle`` = outer), ``I · colour · falloff / d²``
at distance d."""

from __future__ import annotations

import math

import drjit as dr
import numpy as np

from ..backend import array_module
from ..scene import Spot

_m = array_module()
Array3f = _m.Array3f


def spot_falloff(cos_theta, inner_deg: float, outer_deg: float):
    """``clamp((outer - θ) / (outer - inner), 0, 1)``, θ the angle from the axis, for numpy values or Dr.Jit arrays."""
    if isinstance(cos_theta, np.ndarray | float | int):
        theta = np.degrees(np.arccos(np.clip(cos_theta, -1.0, 1.0)))
        return np.clip((outer_deg - theta) / (outer_deg - inner_deg), 0.0, 1.0)
    theta = dr.acos(dr.clip(cos_theta, -1.0, 1.0)) * (180.0 / math.pi)
    return dr.clip((outer_deg - theta) / (outer_deg - inner_deg), 0.0, 1.0)


def incident(light: Spot, p):
    """(unit direction from the points ``p`` towards the light, ``I · colour · falloff / d²``)."""
    to_light = Array3f(*(float(v) for v in light.position)) - p
    d2 = dr.squared_norm(to_light)
    towards = to_light * dr.rsqrt(d2)
    axis = dr.normalize(Array3f(*(float(v) for v in light.direction)))
    falloff = spot_falloff(-dr.dot(towards, axis), light.inner_angle, light.outer_angle)
    return towards, Array3f(*(light.intensity * float(c) for c in light.colour)) * (falloff / d2)


def perpendicular_up(d: np.ndarray) -> list[float]:
    """An up vector for a view along ``d``: +y unless ``d`` is within about 26° of it, then +x."""
    up = np.array([0.0, 1.0, 0.0]) if abs(d[1]) < 0.9 * np.linalg.norm(d) else np.array([1.0, 0.0, 0.0])
    return up.tolist()


def emitter(light: Spot) -> dict:
    """The Mitsuba emitter; its ``to_world`` needs Mitsuba (with a variant set) at call time."""
    import mitsuba as mi

    d = np.asarray(light.direction, dtype=np.float64)
    return {
        "type": "spot",
        "to_world": mi.ScalarTransform4f().look_at(
            origin=list(light.position), target=(np.asarray(light.position) + d).tolist(), up=perpendicular_up(d)
        ),
        "intensity": {"type": "rgb", "value": [light.intensity * c for c in light.colour]},
        "beam_width": light.inner_angle,
        "cutoff_angle": light.outer_angle,
    }
