"""The scene format both renderers read, the one definition of the SDF field, and what every layer above shares:
the executors that spread independent jobs over workers (:mod:`shared_scene.executors`).

``load``/``save`` and the records live here without Dr.Jit (the lights' in :mod:`shared_scene.lights`, one
interface for every type; the layer names both renderers write in :mod:`shared_scene.layers`), with the boxes that
bound each model's field (:mod:`shared_scene.bounds`, NumPy); the field itself (:mod:`shared_scene.field`,
:mod:`shared_scene.sdf`) selects the Dr.Jit backend (:mod:`shared_scene.backend`) when first imported.
"""

from .errors import ClaybenchError, SceneError
from .io import load, save, to_json
from .scene import Scene

__all__ = ["ClaybenchError", "Scene", "SceneError", "load", "save", "to_json"]
