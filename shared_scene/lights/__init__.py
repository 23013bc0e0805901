"""The lights, one module per type with one small interface, defined once for both renderers:
``incident(light, p) -> (direction towards the light, what a surface facing it receives)`` for the realtime shader,
and ``emitter(light) -> dict``, the Mitsuba emitter of the ground truth. The gradient sky lives in :mod:`.sky`.
"""

from __future__ import annotations

from . import point, spot, sun
from .sky import environment_latlong, gradient_sky_radiance, latlong_directions
from .spot import spot_falloff

MODULES = {"sun": sun, "spot": spot, "point": point}


def incident(light, p):
    """:func:`incident` of the light's own module."""
    return MODULES[light.type].incident(light, p)


def emitter(light) -> dict:
    """:func:`emitter` of the light's own module."""
    return MODULES[light.type].emitter(light)


__all__ = [
    "MODULES",
    "emitter",
    "environment_latlong",
    "gradient_sky_radiance",
    "incident",
    "latlong_directions",
    "spot_falloff",
]
