"""The SDF field of a model and its sparse sampler, the one definition both renderers use.

- :mod:`.fold`: the field itself, the ordered fold of the edits (DESIGN.md, "The SDF field"), in Dr.Jit;
- :mod:`.evaluator`: the hierarchical evaluator, the field sampled near its surface in sparse 4³ blocks;
- :mod:`.sparse`: what the evaluator hands on (:class:`SparseField`, :class:`EvalStats`);
- :mod:`.dual_grid`: the voxels between the samples that the surface crosses, for the point builder and the mesher.

Importing it selects the Dr.Jit backend (:mod:`shared_scene.backend`). The boxes that bound the field are NumPy and
lie beside it, for the scene's records (:mod:`shared_scene.bounds`).
"""

from .evaluator import evaluate
from .fold import (
    ADD,
    EDIT_BITS,
    PAINT,
    SUBTRACT,
    EditTable,
    FieldSample,
    blend_weight,
    device_array,
    device_points,
    evaluate_points,
    fold,
    fold_points,
    opaque_vector,
    smax,
    smin,
)
from .sparse import EvalStats, SparseField

__all__ = [
    "ADD",
    "EDIT_BITS",
    "PAINT",
    "SUBTRACT",
    "EditTable",
    "EvalStats",
    "FieldSample",
    "SparseField",
    "blend_weight",
    "device_array",
    "device_points",
    "evaluate",
    "evaluate_points",
    "fold",
    "fold_points",
    "opaque_vector",
    "smax",
    "smin",
]
