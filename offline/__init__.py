"""Mitsuba 3 ground truth of the same scene file: ``render_reference(scene, ReferenceSettings(...)) -> ReferenceSet``,
its seeds rendered here or spread over an executor's workers (:class:`shared_scene.executors.Executor`).

Importing it neither imports the realtime path nor sets a Mitsuba variant: the variant matching the Dr.Jit backend
is set on first use (:func:`offline.variant.mitsuba_variant`, called where a Mitsuba scene or mesh is built).
"""

from .reference import ReferenceSet, render_reference
from .settings import ReferenceSettings

__all__ = ["ReferenceSet", "ReferenceSettings", "render_reference"]
