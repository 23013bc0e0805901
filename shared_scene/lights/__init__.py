"""The lights, one module per type behind one interface (:mod:`.base`: a category, a shadow projection, a fog
sampling, ``incident``, ``rays``, ``emitter``, ``cone``), each owning its scene-file record, its realtime profile
and its Mitsuba emitter, defined once for both renderers: :mod:`.sun`, :mod:`.spot`, :mod:`.point`, and the
environment's types in :mod:`.environment`. A new light type is a module here and one entry in :data:`AnyLight`."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from .base import Category, FogSampling, Light, ShadowProjection, require_implemented
from .environment import (
    ConstantEnvironment,
    Environment,
    EnvironmentLight,
    EnvironmentMap,
    GradientSky,
    latlong_directions,
)
from .point import Point
from .spot import Spot, spot_falloff
from .sun import Sun

AnyLight = Annotated[Sun | Spot | Point, Field(discriminator="type")]  # a record of Scene.lights

__all__ = [
    "AnyLight",
    "Category",
    "ConstantEnvironment",
    "Environment",
    "EnvironmentLight",
    "EnvironmentMap",
    "FogSampling",
    "GradientSky",
    "Light",
    "Point",
    "ShadowProjection",
    "Spot",
    "Sun",
    "latlong_directions",
    "require_implemented",
    "spot_falloff",
]
