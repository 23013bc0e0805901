"""An isotropic point light of intensity I · colour (W/sr): at distance d it delivers ``I · colour / d²`` to a
surface facing it; Mitsuba's ``point`` emitter."""

from __future__ import annotations

import drjit as dr

from ..backend import array_module
from ..scene import Point

_m = array_module()
Array3f = _m.Array3f


def incident(light: Point, p):
    """(unit direction from the points ``p`` towards the light, ``I · colour / d²``)."""
    to_light = Array3f(*(float(v) for v in light.position)) - p
    d2 = dr.squared_norm(to_light)
    return to_light * dr.rsqrt(d2), Array3f(*(light.intensity * float(c) for c in light.colour)) / d2


def emitter(light: Point) -> dict:
    return {
        "type": "point",
        "position": list(light.position),
        "intensity": {"type": "rgb", "value": [light.intensity * c for c in light.colour]},
    }
