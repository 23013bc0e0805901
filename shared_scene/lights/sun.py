"""The sun: a directional light of irradiance E · colour (W/m² on a surface facing it), travelling along
``direction``; Mitsuba's ``directional`` emitter."""

from __future__ import annotations

import drjit as dr

from ..backend import array_module
from ..scene import Sun

_m = array_module()
Array3f = _m.Array3f


def incident(light: Sun, p):
    """(unit direction from the points ``p`` (Array3f) towards the light, what a surface facing it receives: E ·
    colour), as Array3f literals that broadcast against ``p``."""
    towards = -dr.normalize(Array3f(*(float(v) for v in light.direction)))
    return towards, Array3f(*(light.irradiance * float(c) for c in light.colour))


def emitter(light: Sun) -> dict:
    """The Mitsuba emitter (a ``load_dict`` dictionary)."""
    return {
        "type": "directional",
        "direction": list(light.direction),
        "irradiance": {"type": "rgb", "value": [light.irradiance * c for c in light.colour]},
    }
