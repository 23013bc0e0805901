"""The Dreams-style realtime path in Dr.Jit: evaluator, point clouds, splatter, deferred frame.

Importing it selects the Dr.Jit backend (:mod:`shared_scene.backend`).
"""

from shared_scene.field import evaluate
from shared_scene.field.sparse import EvalStats, SparseField

__all__ = ["EvalStats", "SparseField", "evaluate"]
