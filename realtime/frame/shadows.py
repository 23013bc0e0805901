"""Every light's shadow maps and the frame's visibility from them (the seed's imperfect shadow maps).

Each light is shadowed by the projection it declares (:class:`shared_scene.lights.ShadowProjection`): ``cascades``
(a sun) splatted by the frame's own splatter (:mod:`.cascades`); ``perspective`` (a spot) and ``dual_paraboloid``
(a point light) share one atlas of imperfect shadow maps, each from a sparse random subset of the surface points
(:mod:`.ism`). A light declaring another projection is refused by name. The lookup is :func:`.shadow_map.compare`:
a depth compare with a slope-scaled bias, optionally moved by one stochastic PCF tap per pixel per frame, which TAA
averages.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_array, device_points, opaque_vector
from shared_scene.lights import ShadowProjection, require_implemented
from shared_scene.scene import Scene

from ..settings import FrameSettings
from ..splat import SplatScene
from ..stage_times import StageTimes
from .cascades import cascade_map, sun_cameras
from .ism import PROJECTIONS as ISM_PROJECTIONS
from .ism import ism_atlas
from .shadow_map import ShadowMap, compare, pcf_taps, view_table
from .stage import FrameContext, Output, Stage
from .surface import Surface, to_numpy

_m = array_module()
Float, UInt32, Array3f = _m.Float, _m.UInt32, _m.Array3f

PROJECTIONS = (ShadowProjection.CASCADES, *ISM_PROJECTIONS)  # the lights' shadow projections the frame implements


@dataclass(frozen=True)
class LightMaps:
    """A light's shadow maps, and which one a point is looked up in: a spot's only map, the cascade whose slice
    holds the point's view depth (``splits``: cascade i covers [z_i, z_{i+1})), or the paraboloid whose hemisphere
    holds the point's direction from the light (a point light: two maps)."""

    maps: list[ShadowMap]
    splits: np.ndarray | None = None

    def which(self, p, view_depth):
        """The index (UInt32) of the map each device point p at camera view depth (Float) is looked up in
        (``len(maps)``: none, outside the cascades)."""
        if self.splits is not None:
            i = dr.zeros(UInt32, dr.width(view_depth))
            for z in self.splits[1:-1]:
                i += dr.select(view_depth >= dr.opaque(Float, float(z)), 1, 0)
            near, far = (dr.opaque(Float, float(z)) for z in (self.splits[0], self.splits[-1]))
            outside = (view_depth < near) | (view_depth >= far)
            return dr.select(outside, len(self.maps), i)
        if len(self.maps) == 2:
            front = self.maps[0].view
            o, f = opaque_vector(front.origin), opaque_vector(front.forward)
            return dr.select(dr.dot(p - o, f) >= 0.0, UInt32(0), UInt32(1))
        return dr.zeros(UInt32, dr.width(view_depth))

    def lit(self, p, n, view_depth, bias_texels: float, taps=None):
        """:func:`.shadow_map.compare` of each device point in its map (:meth:`which`), 1 where it has none, as a
        lazy Float; ``taps``: per point (dx, dy) texel offsets of the lookup (:func:`.shadow_map.pcf_taps`). Each
        point gathers its map's numbers and looks up that map alone."""
        if not self.maps:
            return dr.full(Float, 1.0, dr.width(view_depth))
        which = self.which(p, view_depth)
        some = which < len(self.maps)
        index = dr.select(some, which, 0)
        table, atlas = self.table
        view = {key: dr.gather(type(value), value, index) for key, value in table.items() if key != "offset"}
        offset = dr.gather(UInt32, table["offset"], index)
        r = self.maps[0].view.resolution
        return dr.select(some, compare(view, atlas, offset, r, p, n, bias_texels, taps), 1.0)

    @cached_property
    def table(self) -> tuple[dict, object]:
        """Every map's view numbers as device arrays (one entry per map) and their offsets in one atlas: the maps'
        own when they share one, else their texels copied into a new one."""
        table = view_table([m.view for m in self.maps])
        if all(m.atlas is self.maps[0].atlas for m in self.maps):
            table["offset"] = device_array([m.offset for m in self.maps], UInt32)
            return table, self.maps[0].atlas
        size = [dr.width(m.atlas) for m in self.maps]
        starts = np.concatenate([[0], np.cumsum(size)[:-1]]).astype(np.uint32)
        atlas = dr.zeros(Float, int(sum(size)))
        for m, start in zip(self.maps, starts, strict=True):
            dr.scatter(atlas, m.atlas, dr.arange(UInt32, dr.width(m.atlas)) + int(start))
        dr.eval(atlas)
        table["offset"] = device_array(starts + np.array([m.offset for m in self.maps]), UInt32)
        return table, atlas

    def visibility(self, positions, normals, view_depth, bias_texels: float, taps=None) -> np.ndarray:
        """:meth:`lit` of NumPy points (N, 3), normals (N, 3) and view depths (N,), as NumPy."""
        z = device_array(view_depth)
        return self.lit(device_points(positions), device_points(normals), z, bias_texels, taps).numpy()


def sun_maps(points: SplatScene, scene: Scene, light, settings: FrameSettings, seed: int, frame: int) -> LightMaps:
    """A directional light's cascades (:mod:`.cascades`)."""
    splits, cameras = sun_cameras(scene, light, settings, frame * settings.frame_dt)
    return LightMaps([cascade_map(points, scene, c, settings, seed, frame) for c in cameras], splits=splits)


def light_maps(points: SplatScene, scene: Scene, settings: FrameSettings, seed: int, frame: int, times=None):
    """{light index: :class:`LightMaps`} of every light (module docstring); ``times`` gets each cascaded light's maps as
    ``shadow.light_<i>`` and the atlas of the others as ``shadow.ism``."""
    times = times or StageTimes()
    out = {}
    for k, light in enumerate(scene.lights):
        require_implemented(light, k, "the realtime shadows", "shadow", PROJECTIONS)
        if light.shadow == ShadowProjection.CASCADES:
            with times(f"shadow.light_{k}"):
                out[k] = sun_maps(points, scene, light, settings, seed, frame)
    if any(light.shadow in ISM_PROJECTIONS for light in scene.lights):
        with times("shadow.ism"):
            out.update({k: LightMaps(maps) for k, maps in ism_atlas(points, scene, settings, seed, frame).items()})
    return out


def visibilities(
    surface: Surface, maps: dict, settings: FrameSettings, seed: int, frame: int, times=None
) -> dict[int, object]:
    """{light index: visibility of the surface's covered pixels} of every light with ``maps`` (:func:`light_maps`):
    device Floats in the pixels' row-major order (:func:`visibility_planes` makes images of them); ``times`` gets
    each light's lookup as ``shadow.lookup_<i>``."""
    times = times or StageTimes()
    out = {}
    for k in maps:
        with times(f"shadow.lookup_{k}"):
            taps = pcf_taps(settings.shadow_pcf, seed, frame, k, surface.pixel)
            out[k] = maps[k].lit(surface.p, surface.n, surface.z, settings.shadow_bias, taps)
            dr.eval(out[k])
    return out


def visibility_planes(visibility: dict[int, object], surface: Surface) -> dict[int, np.ndarray]:
    """:func:`visibilities` as (H, W) images, 1 where nothing is drawn."""
    return {k: to_numpy(surface.image(v, 1.0), surface.shape) for k, v in visibility.items()}


class ShadowMaps(Stage):
    """Every light's shadow maps (:func:`light_maps`), timed per cascaded light and for the atlas."""

    name, timer = "shadow.maps", None

    def timers(self, scene: Scene) -> tuple[str, ...]:
        lights = enumerate(scene.lights)
        cascaded = [f"shadow.light_{k}" for k, light in lights if light.shadow == ShadowProjection.CASCADES]
        return (*cascaded, "shadow.ism")

    def enabled(self, ctx: FrameContext) -> bool:
        return ctx.settings.lighting and ctx.settings.shadows

    def run(self, ctx: FrameContext) -> Output:
        return Output(products=light_maps(ctx.points, ctx.scene, ctx.settings, ctx.seed, ctx.frame, ctx.times))


class ShadowLookup(Stage):
    """Each shadowed light's visibility at the covered pixels (:func:`visibilities`), timed per light."""

    name, timer = "shadow.lookup", None

    def timers(self, scene: Scene) -> tuple[str, ...]:
        return tuple(f"shadow.lookup_{k}" for k in range(len(scene.lights)))

    def enabled(self, ctx: FrameContext) -> bool:
        return ctx.drawn and "shadow.maps" in ctx.products

    def run(self, ctx: FrameContext) -> Output:
        maps = ctx.products["shadow.maps"]
        return Output(products=visibilities(ctx.surface, maps, ctx.settings, ctx.seed, ctx.frame, ctx.times))


class VisibilityPlanes(Stage):
    """The lights' visibility as (H, W) images for the frame EXR (:func:`visibility_planes`)."""

    name = timer = "shadow.planes"

    def enabled(self, ctx: FrameContext) -> bool:
        return bool(ctx.products.get("shadow.lookup"))

    def run(self, ctx: FrameContext) -> Output:
        return Output(products=visibility_planes(ctx.products["shadow.lookup"], ctx.surface))
