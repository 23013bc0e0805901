"""The names of the light layers both renderers write: each realtime layer is named after the reference stage that
isolates it, and is scored against the reference stage of its name (:mod:`comparisons.radiance`).

- :data:`RADIANCE`: the whole frame (EXR ``R G B``);
- :func:`direct` of an emitter key: that emitter alone, one bounce, the fog attenuating but not scattering; the keys
  are :func:`light_key` of ``Scene.lights[i]`` and :data:`ENVIRONMENT` where the environment emits;
- :data:`FOG`: the fog's single scattering from every emitter;
- :data:`INDIRECT`: the light of paths with exactly one interreflection (camera → x₁ → x₂ → emitter), every
  emitter's, the fog attenuating;
- :data:`AO`: ambient occlusion, a plane rather than a light;
- :data:`RESIDUAL`: what the reference's radiance holds beyond the sum of its stages (higher bounces, light the
  stages leave out), reported rather than matched.

Any other name a stage writes is a layer too (EXR ``<name>.R …``), scored wherever a reference has a stage of it.
"""

from __future__ import annotations

RADIANCE = "radiance"
FOG = "fog"
AO = "AO"
INDIRECT = "indirect"
RESIDUAL = "residual"
ENVIRONMENT = "environment"  # the emitter key of the environment


def light_key(i: int) -> str:
    """The emitter key of ``Scene.lights[i]``."""
    return f"light_{i}"


def direct(key: str) -> str:
    """The layer of one emitter's direct light."""
    return f"direct.{key}"
