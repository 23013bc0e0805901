"""A model's splat style: ``tight`` (no ``style``: sub-pixel microsplats on the surface, :mod:`realtime.splat`) or
``loose``, the seed's megasplats (:mod:`realtime.loose`): every ``spacing`` voxels a seed point of the surface
carries a square splat of side ``size`` metres, textured by a built-in ``brush`` or a PNG ``texture`` in the scene's
folder (alpha and colour, :mod:`shared_scene.splat_brush`; a texture replaces the brush), oriented along the
surface or facing the camera, its size and tint jittered per seed, and optionally with inner ``layers`` drawn
under the outer one (the talk's inner tinted layer).

Brushes (alpha over the splat's square, u, v ∈ [0, 1]², r the distance from its centre in half-sides):
``disc`` (1 inside r < 1), ``soft_disc`` ((1 - r²)² inside), ``square`` (1 everywhere), ``dab`` (a soft disc
streaked along u: ``(1 - r²)² · (0.6 + 0.4 cos(6π v))``). Their colour is white; a texture's multiplies the seed's
albedo and tint.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator

from .primitives import NonNegative, Positive, PositiveVec3, Record, RelativePath, relative_path
from .timeline import is_unset

BRUSHES = ("disc", "soft_disc", "square", "dab")
ORIENTATIONS = ("surface", "camera")
MAX_LAYERS = 4


class SplatLayer(Record):
    """An inner layer: its seeds ``inset`` voxels inside the surface (along the normal), its tint multiplying the
    seed's albedo, its splats ``size`` times the style's."""

    inset: NonNegative = 1.0
    tint: PositiveVec3 = (1.0, 1.0, 1.0)
    size: Positive = 1.0


class LooseStyle(Record):
    """The loose end (module docstring)."""

    kind: Literal["loose"] = "loose"
    spacing: Annotated[float, Field(ge=1.0, le=64.0)] = 4.0  # voxels (level 0) between seed points
    size: Positive = 0.05  # metres: the side of a splat
    brush: Literal[BRUSHES] = "soft_disc"
    texture: RelativePath | None = Field(None, exclude_if=is_unset)  # a PNG in the scene's folder, for the brush
    orient: Literal[ORIENTATIONS] = "surface"
    size_jitter: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.0  # a seed's size is size · (1 + j · (2u - 1))
    tint_jitter: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.0  # a seed's tint is 1 + j · (2u - 1) per channel
    layers: Annotated[tuple[SplatLayer, ...], Field(max_length=MAX_LAYERS)] = ()

    @field_validator("texture")
    @classmethod
    def _texture_path(cls, v):
        if v is not None and not v.lower().endswith(".png"):
            raise ValueError("must name a .png file")
        return v if v is None else relative_path(v)


def brush_alpha(brush: str, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The brush's alpha at (u, v) ∈ [0, 1]² (module docstring)."""
    r2 = (2.0 * u - 1.0) ** 2 + (2.0 * v - 1.0) ** 2
    if brush == "disc":
        return (r2 < 1.0).astype(np.float64)
    if brush == "soft_disc":
        return np.clip(1.0 - r2, 0.0, 1.0) ** 2
    if brush == "square":
        return np.ones_like(u)
    if brush == "dab":
        return np.clip(1.0 - r2, 0.0, 1.0) ** 2 * (0.6 + 0.4 * np.cos(6.0 * np.pi * v))
    raise ValueError(f"brush {brush!r}: must be one of {BRUSHES}")
