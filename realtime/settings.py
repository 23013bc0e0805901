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
    shadows: bool = True  # shadow maps for the spot lights (realtime.frame.shadows); off: every light unshadowed
    shadow_resolution: int = 256  # texels along a side of a spot's shadow map
    shadow_bias: float = 1.5  # depth bias in texels at the texel's depth, scaled by 1 + tan θ
    frame_dt: float = 1.0 / 30.0  # seconds per frame, for moving instances

    def __post_init__(self):
        if not 1 <= self.footprint <= 4:
            raise ClaybenchError(f"FrameSettings.footprint: must be 1 to 4 pixels, not {self.footprint}")
        if not 8 <= self.shadow_resolution <= 8192:
            raise ClaybenchError(f"FrameSettings.shadow_resolution: must be 8 to 8192, not {self.shadow_resolution}")
        for name in ("keep", "spacing", "frame_dt"):
            if not getattr(self, name) > 0:
                raise ClaybenchError(f"FrameSettings.{name}: must be > 0, not {getattr(self, name)}")
