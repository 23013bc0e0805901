"""Every light's shadow maps and the frame's visibility from them (the seed's imperfect shadow maps).

A sun gets cascades splatted by the frame's own splatter (:mod:`.cascades`); the spots and point lights share one
atlas of imperfect shadow maps, each from a sparse random subset of the surface points (:mod:`.ism`): a spot's
perspective map, a point light's dual paraboloid. The lookup is :func:`.shadow_map.lit`: a depth compare with a
slope-scaled bias, optionally moved by one stochastic PCF tap per pixel per frame, which TAA averages.
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_points
from shared_scene.scene import Scene

from ..gbuffer import GBuffer
from ..settings import FrameSettings
from ..splat import SplatScene
from ..stage_times import StageTimes
from .cascades import cascade_map, sun_cameras
from .ism import ism_atlas
from .shadow_map import ShadowMap, lit, pcf_taps

_m = array_module()
Float, UInt32 = _m.Float, _m.UInt32


@dataclass(frozen=True)
class LightMaps:
    """A light's shadow maps, and which one a point is looked up in: a spot's only map, the cascade whose slice
    holds the point's view depth (``splits``: cascade i covers [z_i, z_{i+1})), or the paraboloid whose hemisphere
    holds the point's direction from the light (a point light: two maps)."""

    maps: list[ShadowMap]
    splits: np.ndarray | None = None

    def which(self, positions: np.ndarray, view_depth: np.ndarray) -> np.ndarray:
        """The index of the map each point (N, 3) at camera view depth (N,) is looked up in (``len(maps)``: none,
        outside the cascades)."""
        if self.splits is not None:
            i = np.searchsorted(self.splits, view_depth, side="right") - 1
            return np.where(i < 0, len(self.maps), i)
        if len(self.maps) == 2:
            front = self.maps[0].view
            return np.where((positions - front.origin) @ front.forward >= 0, 0, 1)
        return np.zeros(len(positions), dtype=np.int64)

    def visibility(self, positions, normals, view_depth, bias_texels: float, taps=None, device=None) -> np.ndarray:
        """:func:`.shadow_map.lit` of each point in its map (:meth:`which`); 1 where it has none. ``taps``: per
        point (dx, dy) texel offsets of the lookup (:func:`.shadow_map.pcf_taps`); ``device``: the positions and
        normals already uploaded (Array3f pair). One kernel for all the maps."""
        which = UInt32(np.ascontiguousarray(self.which(positions, view_depth), dtype=np.uint32))
        p, n = device or (device_points(positions), device_points(normals))
        out = dr.full(Float, 1.0, len(positions))
        for i, shadow in enumerate(self.maps):
            out = dr.select(which == i, lit(shadow, p, n, bias_texels, taps), out)
        return out.numpy().astype(np.float64)


def sun_maps(points: SplatScene, scene: Scene, light, settings: FrameSettings, seed: int, frame: int) -> LightMaps:
    """A sun's cascades (:mod:`.cascades`)."""
    splits, cameras = sun_cameras(scene, light, settings, frame * settings.frame_dt)
    return LightMaps([cascade_map(points, scene, c, settings, seed, frame) for c in cameras], splits=splits)


def light_maps(points: SplatScene, scene: Scene, settings: FrameSettings, seed: int, frame: int, times=None):
    """{light index: :class:`LightMaps`} of every light (module docstring); ``times`` gets each sun's cascades as
    ``shadow.light_<i>`` and the atlas of the others as ``shadow.ism``."""
    times = times or StageTimes()
    out = {}
    for k, light in enumerate(scene.lights):
        if light.type == "sun":
            with times(f"shadow.light_{k}"):
                out[k] = sun_maps(points, scene, light, settings, seed, frame)
    if any(light.type != "sun" for light in scene.lights):
        with times("shadow.ism"):
            out.update({k: LightMaps(maps) for k, maps in ism_atlas(points, scene, settings, seed, frame).items()})
    return out


def visibilities(
    gbuffer: GBuffer,
    points: SplatScene,
    scene: Scene,
    settings: FrameSettings,
    seed: int,
    frame: int,
    times: StageTimes | None = None,
) -> dict[int, np.ndarray]:
    """{light index: (H, W) visibility} of every light, from its maps at the gbuffer's covered pixels (1
    elsewhere); ``times`` gets the maps' passes (:func:`light_maps`) and each light's lookup as
    ``shadow.lookup_<i>``."""
    covered = gbuffer.coverage
    p, n, z = gbuffer.position[covered], gbuffer.normal[covered], gbuffer.depth[covered]
    pixel = UInt32(np.flatnonzero(covered).astype(np.uint32))
    device = (device_points(p), device_points(n))
    dr.eval(device)  # uploaded once for every light
    times = times or StageTimes()
    maps = light_maps(points, scene, settings, seed, frame, times)
    out = {}
    for k in range(len(scene.lights)):
        with times(f"shadow.lookup_{k}"):
            taps = pcf_taps(settings.shadow_pcf, seed, frame, k, pixel)
            out[k] = np.ones(covered.shape)
            out[k][covered] = maps[k].visibility(p, n, z, settings.shadow_bias, taps, device)
    return out
