"""The realtime frame over the splatted gbuffer: an explicit, ordered tuple of stages (:data:`STAGES`), each one
module's, run over one frozen context by :func:`.driver.run_frame` (the contract: :mod:`.stage`). Each stage writes
its layers under the names of the reference stages that isolate them (:mod:`shared_scene.layers`), so every
approximation is scored alone and in the final image:

- :mod:`.shadows`: every light's shadow maps (a sun's cascades, :mod:`.cascades`; the imperfect shadow maps of the
  others, :mod:`.ism`), then their visibility at the covered pixels;
- :mod:`.shading`: deferred direct light with the ground truth's BSDF, ``direct.light_<i>``;
- :mod:`.voxels`: the 1-bit voxel cascades the AO rays and the sky probes march;
- :mod:`.ao`: stochastic AO and the sky's occlusion, ``AO``;
- :mod:`.bounce`: light between surfaces, the seed's RGB emissive cascades gathered along the AO rays, ``indirect``;
- :mod:`.environment`: the sky's light, ``direct.environment``;
- :mod:`.sky_probes` and :mod:`.fog`: the fog's single scattering, ``fog``;
- :mod:`.taa`: TAA over a sequence's run;
- :mod:`.taa_coverage`: with ``taa_coverage``, the gbuffer's coverage through the same TAA, for its scores.

The order is the frame: a stage reads the products of those before it (``ctx.products[name]``).
"""

from __future__ import annotations

from shared_scene.errors import ClaybenchError
from shared_scene.layers import RADIANCE
from shared_scene.scene import Scene

from .ao import OcclusionStage
from .bounce import BounceStage
from .environment import EnvironmentStage
from .fog import FogStage
from .shading import DirectLight
from .shadows import ShadowLookup, ShadowMaps, VisibilityPlanes
from .sky_probes import SkyProbeStage
from .stage import FrameContext, Output, Stage
from .taa import TemporalStage
from .taa_coverage import CoverageStage
from .voxels import VoxelCascadeStage

STAGES: tuple[Stage, ...] = (
    ShadowMaps(),
    ShadowLookup(),
    DirectLight(),
    VoxelCascadeStage(),
    OcclusionStage(),
    BounceStage(),
    EnvironmentStage(),
    SkyProbeStage(),
    FogStage(),
    VisibilityPlanes(),
    TemporalStage(),
    CoverageStage(),
)
SPLAT, SURFACE = "splat", "surface"  # the timers of what the driver does before the stages: the gbuffer, its pixels
BEFORE_STAGES = (SPLAT, SURFACE)


def stage_named(name: str, stages: tuple[Stage, ...] = STAGES) -> Stage:
    """The stage of that name; a :class:`ClaybenchError` naming the stages when none is."""
    for stage in stages:
        if stage.name == name:
            return stage
    raise ClaybenchError(f"no frame stage {name!r} (the stages: {', '.join(s.name for s in stages)})")


def stage_ms(timing: dict[str, float], names, scene: Scene, stages: tuple[Stage, ...] = STAGES) -> float:
    """The milliseconds of one run's ``timing`` that the named stages spent (0 for a timer of a stage that did not
    run); a :class:`ClaybenchError` for a name no stage has, and for a timer no stage of ``stages`` declares."""
    known = set(BEFORE_STAGES) | {t for s in stages for t in s.timers(scene)}
    unknown = sorted(set(timing) - known)
    if unknown:
        raise ClaybenchError(f"timers {', '.join(unknown)}: no frame stage declares them")
    return sum(timing.get(t, 0.0) for name in names for t in stage_named(name, stages).timers(scene))


def frame_layers(scene: Scene, stages: tuple[Stage, ...] = STAGES) -> list[str]:
    """Every layer the stages may write for ``scene``, the radiance first."""
    return [RADIANCE, *dict.fromkeys(layer for s in stages for layer in s.layers(scene))]


__all__ = ["STAGES", "FrameContext", "Output", "Stage", "frame_layers", "stage_ms", "stage_named"]
