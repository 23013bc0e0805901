"""``FrameSettings``: every knob of the realtime frame, one frozen record whose ``key()`` names its output.

Today the frame is the splatted gbuffer (:mod:`realtime.splat`); the lighting, shadow, AO, fog and TAA stages add
their sample counts, thresholds and on/off switches here as they land, each with a default.
"""

from __future__ import annotations

from dataclasses import dataclass

from shared_scene.errors import ClaybenchError
from shared_scene.settings import Settings


@dataclass(frozen=True)
class FrameSettings(Settings):
    lod_bias: float = 0.0  # added to the continuous LOD λ: > 0 draws coarser levels
    keep: float = 1.0  # multiplies the russian-roulette keep rate before it is clamped to [¼, 1]
    spacing: float = 1.0  # target pixels between kept splats: 1 aims at one splat per pixel
    footprint: int = 2  # splat side in pixels
    jitter: bool = True  # per-frame sub-pixel jitter
    fill_gaps: bool = True  # close one-pixel gaps within a surface (realtime.splat)
    cull: bool = True  # cull groups and clusters (frustum, normal cone, LOD depth range); off: every cluster runs
    lighting: bool = True  # deferred direct light (realtime.frame.shading); off: the gbuffer alone
    shadows: bool = True  # every light's shadow maps (realtime.frame.shadows); off: no light is shadowed
    shadow_pcf: float = 0.0  # stochastic PCF: one lookup per pixel jittered within ± this many texels, new each frame
    shadow_bias: float = 1.5  # depth bias in texels at the texel's depth, scaled by 1 + the slope (shadows)
    ism_resolution: int = 128  # texels along a side of each imperfect shadow map (spots, point lights' paraboloids)
    ism_points: int = 65536  # surface samples splatted into each imperfect shadow map
    ism_holes: str = "pull_push"  # imperfect shadow maps' holes: "pull_push" or "enlarge" (splats of a sample's share)
    ism_levels: int = 3  # pull-push: holes are filled from at most this many pyramid levels up
    cascades: int = 3  # sun shadow cascades over the camera's view depths
    cascade_resolution: int = 512  # texels along a side of each cascade's map
    cascade_holes: str = "close"  # cascades: "close" (1-texel splats, holes closed) or "enlarge" (footprint splats)
    cascade_lambda: float = 0.7  # cascade splits: 1 logarithmic, 0 uniform in view depth
    fog: bool = True  # the fog's single scattering and transmittance (realtime.frame.fog), where the scene has fog
    fog_samples: int = 1  # equi-angular samples per pixel per frame for each spot and point light in the fog
    fog_sun_steps: int = 4  # stratified march steps per pixel per frame for each sun in the fog
    frame_dt: float = 1.0 / 30.0  # seconds per frame, for moving instances

    def __post_init__(self):
        if not 1 <= self.footprint <= 4:
            raise ClaybenchError(f"FrameSettings.footprint: must be 1 to 4 pixels, not {self.footprint}")
        if not 8 <= self.cascade_resolution <= 8192:
            raise ClaybenchError(f"FrameSettings.cascade_resolution: must be 8 to 8192, not {self.cascade_resolution}")
        r = self.ism_resolution
        if not (8 <= r <= 1024 and r & (r - 1) == 0):
            raise ClaybenchError(f"FrameSettings.ism_resolution: must be a power of two from 8 to 1024, not {r}")
        if not 1 <= self.ism_points <= 1 << 22:
            raise ClaybenchError(f"FrameSettings.ism_points: must be 1 to {1 << 22}, not {self.ism_points}")
        if not 0 <= self.ism_levels <= 10:
            raise ClaybenchError(f"FrameSettings.ism_levels: must be 0 to 10, not {self.ism_levels}")
        for name, kinds in (("cascade_holes", ("close", "enlarge")), ("ism_holes", ("pull_push", "enlarge"))):
            if getattr(self, name) not in kinds:
                raise ClaybenchError(f"FrameSettings.{name}: must be one of {kinds}, not {getattr(self, name)!r}")
        if not 1 <= self.cascades <= 4:
            raise ClaybenchError(f"FrameSettings.cascades: must be 1 to 4, not {self.cascades}")
        if not 0.0 <= self.cascade_lambda <= 1.0:
            raise ClaybenchError(f"FrameSettings.cascade_lambda: must be 0 to 1, not {self.cascade_lambda}")
        if not 0.0 <= self.shadow_pcf <= 8.0:
            raise ClaybenchError(f"FrameSettings.shadow_pcf: must be 0 to 8 texels, not {self.shadow_pcf}")
        for name in ("fog_samples", "fog_sun_steps"):
            if not 1 <= getattr(self, name) <= 64:
                raise ClaybenchError(f"FrameSettings.{name}: must be 1 to 64, not {getattr(self, name)}")
        for name in ("keep", "spacing", "frame_dt"):
            if not getattr(self, name) > 0:
                raise ClaybenchError(f"FrameSettings.{name}: must be > 0, not {getattr(self, name)}")
