"""Hypothesis strategies shared by the tests: random edits and models covering every primitive and operation, with
drawn shape parameters and blends up to about the model's size."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from pydantic import ValidationError

from shared_scene.primitives import PRIMITIVES
from shared_scene.scene import Model


def _scaled(draw, value):
    """A primitive's default shape parameter, each number scaled by a drawn factor (stroke points also move)."""
    if isinstance(value, tuple):
        return tuple(_scaled(draw, v) for v in value)
    if isinstance(value, bool) or not isinstance(value, float):
        return value
    return value * draw(st.floats(0.3, 2.0)) if value else draw(st.floats(-0.3, 0.3))


@st.composite
def shape(draw, cls) -> dict:
    """Valid shape parameters of primitive ``cls`` around its defaults (draws again where a draw is invalid)."""
    for _ in range(20):
        params = {name: _scaled(draw, cls.model_fields[name].default) for name in cls.shape_fields()}
        try:
            cls(**params)
        except ValidationError:
            continue
        return params
    return {}


@st.composite
def edit(draw, ops=("add", "subtract", "paint")):
    cls = draw(st.sampled_from(PRIMITIVES))
    axis = np.array([draw(st.floats(-1, 1)) for _ in range(3)]) + 1e-3
    angle = draw(st.floats(0, np.pi))
    rotation = (float(np.cos(angle / 2)), *map(float, np.sin(angle / 2) * axis / np.linalg.norm(axis)))
    return cls(
        **draw(shape(cls)),
        op=draw(st.sampled_from(ops)),
        blend=draw(st.sampled_from([0.0, 0.0, 0.02, 0.1, 0.3, 0.6, 1.0])),  # up to about the model's size
        translation=tuple(draw(st.floats(-0.6, 0.6)) for _ in range(3)),
        rotation=rotation,
        scale=draw(st.floats(0.2, 1.0)),
        albedo=tuple(draw(st.floats(0, 1)) for _ in range(3)),
        roughness=draw(st.floats(0, 1)),
    )


@st.composite
def models(draw, max_edits=12):
    edits = [draw(edit(ops=("add",)))] + draw(st.lists(edit(), min_size=1, max_size=max_edits))
    return Model(name="random", edits=tuple(edits), resolution=32)
