"""Hypothesis strategies shared by the tests: random edits and models covering every primitive and operation."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from shared_scene.primitives import PRIMITIVES
from shared_scene.scene import Model


@st.composite
def edit(draw, ops=("add", "subtract", "paint")):
    cls = draw(st.sampled_from(PRIMITIVES))
    axis = np.array([draw(st.floats(-1, 1)) for _ in range(3)]) + 1e-3
    angle = draw(st.floats(0, np.pi))
    rotation = (float(np.cos(angle / 2)), *map(float, np.sin(angle / 2) * axis / np.linalg.norm(axis)))
    return cls(
        op=draw(st.sampled_from(ops)),
        blend=draw(st.sampled_from([0.0, 0.0, 0.02, 0.1, 0.3])),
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
