"""``ReferenceSettings``: everything that changes a ground-truth reference set, one frozen record whose ``key()``
(with the scene's content) names the cached set (:mod:`offline.reference`)."""

from __future__ import annotations

from dataclasses import dataclass

from shared_scene.errors import ClaybenchError
from shared_scene.layers import RADIANCE
from shared_scene.settings import AO_DISTANCE, Settings

LIMITS = {  # field → (smallest, largest) allowed value
    "spp": (1, 1 << 20),
    "one_bounce_spp": (0, 1 << 20),
    "seeds": (2, 1024),  # at least 2: the reference's own variance needs two independent seeds
    "max_depth": (1, 1024),
    "ao_distance": (0.0, 1e6),
    "mesh_factor": (0.125, 8.0),
    "scale": (0.01, 4.0),
    "time": (0.0, 1e6),
}


@dataclass(frozen=True)
class ReferenceSettings(Settings):
    spp: int = 64  # samples per pixel of each seed of the radiance
    # … and of the one-bounce pass (every other stage, AO and the AOVs); 0: chosen by the pilot (offline.pilot) so
    # that every light stage's noise floor is at most the radiance's
    one_bounce_spp: int = 0
    seeds: int = 4  # independent seeds: the mean and the variance of that mean
    max_depth: int = 8  # path-tracing depth of the full radiance
    ao_distance: float = AO_DISTANCE  # metres: ambient-occlusion ray length
    mesh_factor: float = 2.0  # mesh resolution as a multiple of each model's own
    scale: float = 1.0  # image size as a multiple of the camera's
    time: float = 0.0  # the instant rendered, seconds (Scene.at): the camera on its path, instances, animated edits

    def stage_spp(self, stage: str) -> int:
        """Samples per pixel of each seed of ``stage``: ``spp`` for the radiance, ``one_bounce_spp`` for the rest."""
        return self.spp if stage == RADIANCE else self.one_bounce_spp

    def __post_init__(self):
        for name, (lo, hi) in LIMITS.items():
            value = getattr(self, name)
            if not lo <= value <= hi:
                raise ClaybenchError(f"ReferenceSettings.{name}: {value} is outside [{lo}, {hi}]")
