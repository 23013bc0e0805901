"""One Mitsuba scene for every stage that shares its surfaces: the stage's isolation set through the scene's own
parameters instead of a scene (and a BVH) of its own.

An emitter a stage leaves out gets ``sampling_weight = 0`` (emitter sampling never picks it, and picks the kept
ones with their relative weights, as in a scene without it) and zero emission (rays that escape or hit it gather
nothing); the fog's single-scattering albedo is set where the stage sets it. Every other parameter keeps the value
the scene was built with, and :meth:`StageParameters.apply` always starts from those, so stages do not leak into
one another. Path depth and ``hide_emitters`` belong to the integrator, built per stage by
:func:`offline.translate.integrator`.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from .translate import Isolate

EMISSION = ("irradiance.value", "intensity.value", "radiance.value", "scale")  # per Mitsuba emitter type
MEDIUM_ALBEDO = ".albedo.value.value"  # a homogeneous medium's albedo texture; BSDFs here have none


class StageParameters:
    """The traversable parameters of ``mi_scene`` that isolate a stage (module docstring), for the emitters named by
    ``emitter_keys`` (:func:`offline.translate.emitters`)."""

    def __init__(self, mi_scene: mi.Scene, emitter_keys):
        self.params = mi.traverse(mi_scene)
        keys = set(self.params.keys())
        self.emitters = {
            e: [f"{e}.sampling_weight"] + [f"{e}.{p}" for p in EMISSION if f"{e}.{p}" in keys] for e in emitter_keys
        }
        self.media = [k for k in keys if k.endswith(MEDIUM_ALBEDO) and ".bsdf." not in k]
        # Copies: assigning a parameter writes into the array the scene holds, which would change a kept reference.
        self.base = {k: _copy(self.params[k]) for k in (*(k for ks in self.emitters.values() for k in ks), *self.media)}

    def apply(self, isolate: Isolate) -> None:
        """Set the scene's parameters to what ``isolate`` keeps (its ``lights`` and ``fog_albedo``; a stage that
        replaces the BSDF needs a scene of its own)."""
        if isolate.bsdf is not None:
            raise ValueError("a stage that replaces the BSDF needs a scene of its own")
        for emitter, keys in self.emitters.items():
            kept = isolate.lights is None or emitter in isolate.lights
            for k in keys:
                self.params[k] = _copy(self.base[k]) if kept else 0.0 * self.base[k]
        for k in self.media:
            fog = self.base[k] if isolate.fog_albedo is None else 0.0 * self.base[k] + isolate.fog_albedo
            self.params[k] = _copy(fog)
        self.params.update()


def _copy(value):
    """A parameter's value that no later assignment can change: Python numbers as they are, arrays copied."""
    return value if isinstance(value, int | float) else dr.copy(value)
