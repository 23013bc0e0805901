"""The interface every light type implements, as pbrt's ``Light``: what the integrators must branch on is data.

A light record declares, as class constants,

- ``category``: :class:`Category`, what kind of emitter it is (pbrt's ``LightType``): ``directional`` (from one
  direction at infinity: it has ``direction``, the way its light travels), ``local`` (from a point in the scene: it
  has ``position``) or ``environment`` (from every direction);
- ``shadow``: :class:`ShadowProjection`, how the realtime frame shadows it (a sun's cascades, a perspective or a
  dual-paraboloid imperfect shadow map, the environment's occlusion by AO rays);
- ``fog_sampling``: :class:`FogSampling`, how the realtime fog estimates its single scattering (a stratified
  march, equi-angular samples, the sky probes);

and implements ``incident(p)`` (what reaches device points, for the realtime shader), ``rays(p)`` (exact
directions and distances for NumPy points, for the exact visibility the shadow scores use), ``emitter()`` (the
Mitsuba emitter of the ground truth) and ``cone()`` (the cone outside which it emits nothing, if any). The realtime
stages implement each projection and each sampling once and branch on these declarations, never on a type name;
a declaration they do not implement is refused by name (:func:`require_implemented`).
"""

from __future__ import annotations

from abc import abstractmethod
from enum import StrEnum
from typing import ClassVar

import numpy as np

from ..errors import ClaybenchError
from ..primitives import Record


class Category(StrEnum):
    DIRECTIONAL = "directional"
    LOCAL = "local"
    ENVIRONMENT = "environment"


class ShadowProjection(StrEnum):
    CASCADES = "cascades"
    PERSPECTIVE = "perspective"
    DUAL_PARABOLOID = "dual_paraboloid"
    OCCLUSION = "occlusion"


class FogSampling(StrEnum):
    MARCH = "march"
    EQUIANGULAR = "equiangular"
    PROBES = "probes"


CATEGORY_OF = {  # what each projection and sampling assumes of the light
    ShadowProjection.CASCADES: Category.DIRECTIONAL,
    ShadowProjection.PERSPECTIVE: Category.LOCAL,
    ShadowProjection.DUAL_PARABOLOID: Category.LOCAL,
    ShadowProjection.OCCLUSION: Category.ENVIRONMENT,
    FogSampling.MARCH: Category.DIRECTIONAL,
    FogSampling.EQUIANGULAR: Category.LOCAL,
    FogSampling.PROBES: Category.ENVIRONMENT,
}


def check_declarations(cls) -> None:
    """A ``TypeError`` when a light type's shadow projection or fog sampling assumes another category (a march
    towards infinity for a local light, say): a declaration the frame does not know is refused when used."""
    for name in ("shadow", "fog_sampling"):
        value = getattr(cls, name, None)
        if value in CATEGORY_OF and CATEGORY_OF[value] != cls.category:
            raise TypeError(f"{cls.__name__}.{name}: {value} is for {CATEGORY_OF[value]} lights, not {cls.category}")


class Light(Record):
    """A light of ``Scene.lights`` (module docstring)."""

    category: ClassVar[Category]
    shadow: ClassVar[ShadowProjection]
    fog_sampling: ClassVar[FogSampling]

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs):
        super().__pydantic_init_subclass__(**kwargs)
        check_declarations(cls)

    @abstractmethod
    def incident(self, p):
        """(unit directions from the device points ``p`` (Array3f) towards the light, what a surface facing it
        receives there), as Array3f."""

    @abstractmethod
    def rays(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unit directions (N, 3) from the points ``p`` (N, 3) towards the light and the distances to it (∞ at
        infinity), in float64."""

    @abstractmethod
    def emitter(self) -> dict:
        """The Mitsuba emitter (a ``load_dict`` dictionary); it may need Mitsuba with a variant set."""

    def cone(self) -> tuple[np.ndarray, float] | None:
        """(axis, half-angle in degrees) of the cone about ``position`` outside which the light emits nothing, the
        axis as the record gives it (callers normalise it in their own precision); None where it emits in every
        direction."""
        return None


def drjit_vectors():
    """(``drjit``, the backend's Array3f), imported when a light's realtime profile is first evaluated: the records
    load without Dr.Jit (:mod:`shared_scene`)."""
    import drjit

    from ..backend import array_module

    return drjit, array_module().Array3f


def require_implemented(light, k: int, what: str, declaration: str, implemented) -> None:
    """A :class:`ClaybenchError` naming ``lights[k]`` when it is not a :class:`Light` or its ``declaration``
    (``category``, ``shadow``, ``fog_sampling``) is none of the ``implemented`` ones of ``what`` uses it."""
    if not isinstance(light, Light):
        raise ClaybenchError(f"lights[{k}]: {type(light).__name__} is not a light type (shared_scene.lights.Light)")
    value = getattr(light, declaration)
    if value not in implemented:
        choices = ", ".join(str(v) for v in implemented)
        raise ClaybenchError(f"lights[{k}].{declaration}: {what} implements {choices}, not {str(value)!r}")
