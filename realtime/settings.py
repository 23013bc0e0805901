"""``FrameSettings``: every knob of the realtime frame, one frozen record whose ``key()`` names its output.

Every sample count, threshold and on/off switch of the splatter and of each stage of the lit frame (shadows, AO and
the sky's light, fog) is a field with its default; a new stage adds its own here. A field that takes one of a few
values has them once, as a constant here (:data:`TAA_MODES`, …), which the command line and the searches import.
"""

from __future__ import annotations

from dataclasses import dataclass

from shared_scene.errors import ClaybenchError
from shared_scene.settings import AO_DISTANCE, Settings

CASCADE_HOLES = ("close", "enlarge")  # cascade_holes
ISM_HOLES = ("pull_push", "enlarge")  # ism_holes
AO_TRACES = ("both", "zbuffer", "cascades")  # ao_trace
TAA_MODES = ("off", "clamp", "variance", "geometric")  # taa
TAA_HISTORY_FILTERS = ("catmull_rom", "bilinear")  # taa_history_filter
AO_RAYS = (1, 2, 4, 8, 16)  # ao_rays: each ray in its own of the 16 strata (4×4)
AO_CASCADE_SIZES = (16, 32, 64, 128)  # ao_cascade_size
BOUNCE_RAYS = (0, 1, 2, 4, 8, 16)  # bounce_rays: 0 reuses the AO rays
GEOMETRIES = ("splat", "bricks")  # geometry: the main view's gbuffer from the point splatter or the brick engine


@dataclass(frozen=True)
class FrameSettings(Settings):
    geometry: str = "splat"  # the main view's gbuffer: "splat" (realtime.splat) or "bricks" (realtime.bricks)
    brick_pixels: float = 4.0  # bricks: the projected brick side the LOD cut aims at, in pixels (1× to 2× of it)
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
    fog_sky_steps: int = 2  # stratified march steps per pixel per frame for the sky's light in the fog
    fog_sky_probes: int = 8  # sky probes along each side of the fog's box (realtime.frame.sky_probes)
    fog_sky_rays: int = 32  # rays per sky probe per frame
    ao: bool = True  # AO and the environment's light (realtime.frame.ao, .environment); off: neither
    ao_rays: int = 1  # cosine-distributed AO rays per pixel per frame
    ao_distance: float = AO_DISTANCE  # metres an AO ray reaches: the reference's ReferenceSettings.ao_distance
    ao_trace: str = "both"  # what the AO rays march: "both" (z-buffer, then voxel cascades), "zbuffer" or "cascades"
    ao_screen_steps: int = 8  # z-buffer samples per AO ray
    ao_thickness: float = 0.25  # metres behind a z-buffer surface that still count as inside it
    ao_depth_bias: float = 0.5  # z-buffer depth bias in pixels' footprint at the surface's depth
    ao_handoff: float = 4.0  # where the z-buffer hands the ray to the cascades, in voxels of the finest one
    ao_lift: float = 1.7320508075688772  # cascades: the march starts this many voxels off the surface, along its normal
    ao_cascades: int = 4  # nested voxel cascades around the camera
    ao_cascade_size: int = 64  # voxels along a side of each cascade
    bounce: bool = True  # light between surfaces (realtime.frame.bounce), gathered along the AO rays; needs ao
    bounce_cascade_size: int = 32  # cells along a side of each radiance cascade (at most ao_cascade_size)
    bounce_rays: int = 0  # rays per pixel per frame gathering the bounce: 0 the AO rays, else its own (8×8 strata)
    bounce_distance: float = 4.0  # metres the bounce's rays reach, marching its cascades beyond ao_distance
    bounce_filter: int = 2  # the bounce's bilateral filter radius in pixels; 0: unfiltered
    frame_dt: float = 1.0 / 30.0  # seconds per frame, for moving instances
    taa: str = "geometric"  # history validation (realtime.frame.taa): "off", "clamp", "variance" or "geometric"
    taa_alpha: float = 0.1  # weight of the current frame (geometric: its floor, after 1/n)
    taa_gamma: float = 1.0  # variance clip: the box is the neighbourhood's mean ± γσ in YCoCg
    taa_temporal_gamma: float = 2.0  # geometric: the box widens by this many of the pixel's temporal deviations
    taa_history_filter: str = "catmull_rom"  # history resampling: "catmull_rom" (4×4) or "bilinear"
    taa_luma_weight: bool = False  # weigh current and history by 1 / (1 + luma) (Karis)
    taa_anti_flicker: bool = False  # colour modes: Playdead's feedback from the luma difference instead of α
    taa_feedback_min: float = 0.88  # anti-flicker: history weight where current and history differ most
    taa_feedback_max: float = 0.97  # anti-flicker: history weight where they agree
    taa_depth_tolerance: float = 3.0  # geometric test: depth slack in pixel footprints, divided by max(|n·v|, 0.1)
    taa_normal_tolerance: float = 0.0  # geometric test: least cosine between current and history normals (0: a flip)
    taa_instance_test: bool = True  # geometric test: the history must show the same instance
    taa_depth_reject: bool = False  # colour modes: drop history that fails the geometric test too
    taa_layers: bool = False  # direct light, sky light, AO and fog each in their own history, composed after
    taa_coverage: bool = False  # the gbuffer's coverage through the same TAA (realtime.frame.taa_coverage)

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
        choices = (
            ("geometry", GEOMETRIES),
            ("cascade_holes", CASCADE_HOLES),
            ("ism_holes", ISM_HOLES),
            ("ao_trace", AO_TRACES),
            ("taa", TAA_MODES),
            ("taa_history_filter", TAA_HISTORY_FILTERS),
        )
        for name, kinds in choices:
            if getattr(self, name) not in kinds:
                raise ClaybenchError(f"FrameSettings.{name}: must be one of {kinds}, not {getattr(self, name)!r}")
        if not 1.0 <= self.brick_pixels <= 64.0:
            raise ClaybenchError(f"FrameSettings.brick_pixels: must be 1 to 64 pixels, not {self.brick_pixels}")
        if not 1 <= self.cascades <= 4:
            raise ClaybenchError(f"FrameSettings.cascades: must be 1 to 4, not {self.cascades}")
        if not 0.0 <= self.cascade_lambda <= 1.0:
            raise ClaybenchError(f"FrameSettings.cascade_lambda: must be 0 to 1, not {self.cascade_lambda}")
        if not 0.0 <= self.shadow_pcf <= 8.0:
            raise ClaybenchError(f"FrameSettings.shadow_pcf: must be 0 to 8 texels, not {self.shadow_pcf}")
        if not 1 <= self.fog_sky_rays <= 1024:
            raise ClaybenchError(f"FrameSettings.fog_sky_rays: must be 1 to 1024, not {self.fog_sky_rays}")
        c = self.ao_cascade_size
        if c not in AO_CASCADE_SIZES:
            raise ClaybenchError(f"FrameSettings.ao_cascade_size: must be {_either(AO_CASCADE_SIZES)}, not {c}")
        if self.bounce_cascade_size not in AO_CASCADE_SIZES or self.bounce_cascade_size > c:
            raise ClaybenchError(
                f"FrameSettings.bounce_cascade_size: must be {_either(AO_CASCADE_SIZES)} and at most ao_cascade_size "
                f"({c}), not {self.bounce_cascade_size}"
            )
        if self.bounce_rays not in BOUNCE_RAYS:
            raise ClaybenchError(f"FrameSettings.bounce_rays: must be {_either(BOUNCE_RAYS)}, not {self.bounce_rays}")
        if not 0 <= self.bounce_filter <= 8:
            raise ClaybenchError(f"FrameSettings.bounce_filter: must be 0 to 8 pixels, not {self.bounce_filter}")
        if not 1 <= self.ao_cascades <= 8:
            raise ClaybenchError(f"FrameSettings.ao_cascades: must be 1 to 8, not {self.ao_cascades}")
        if self.ao_rays not in AO_RAYS:
            raise ClaybenchError(
                f"FrameSettings.ao_rays: must be {_either(AO_RAYS)} (of {AO_RAYS[-1]} strata), not {self.ao_rays}"
            )
        for name in ("fog_samples", "fog_sun_steps", "fog_sky_steps", "fog_sky_probes", "ao_screen_steps"):
            if not 1 <= getattr(self, name) <= 64:
                raise ClaybenchError(f"FrameSettings.{name}: must be 1 to 64, not {getattr(self, name)}")
        for name in ("taa_alpha", "taa_feedback_min", "taa_feedback_max"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ClaybenchError(f"FrameSettings.{name}: must be in (0, 1], not {getattr(self, name)}")
        if self.taa_feedback_min > self.taa_feedback_max:
            raise ClaybenchError("FrameSettings.taa_feedback_min: must be <= taa_feedback_max")
        if not -1.0 <= self.taa_normal_tolerance <= 1.0:
            raise ClaybenchError(
                f"FrameSettings.taa_normal_tolerance: must be -1 to 1, not {self.taa_normal_tolerance}"
            )
        for name in (
            "ao_thickness",
            "ao_depth_bias",
            "ao_handoff",
            "ao_lift",
            "taa_gamma",
            "taa_temporal_gamma",
            "taa_depth_tolerance",
        ):
            if not getattr(self, name) >= 0:
                raise ClaybenchError(f"FrameSettings.{name}: must be >= 0, not {getattr(self, name)}")
        for name in ("keep", "spacing", "frame_dt", "ao_distance", "bounce_distance"):
            if not getattr(self, name) > 0:
                raise ClaybenchError(f"FrameSettings.{name}: must be > 0, not {getattr(self, name)}")


def _either(values: tuple) -> str:
    """``1, 2, 4 or 8``."""
    return ", ".join(map(str, values[:-1])) + f" or {values[-1]}"
