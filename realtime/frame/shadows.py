"""Shadow maps splatted from the point clouds by the same splatter as the frame (the seed's imperfect shadow maps),
first for spot lights: a perspective view from the spot along its axis covering its outer cone.

Map: the splatter's gbuffer depth of a ``shadow_resolution``² view (no jitter; the russian roulette thins the points
at the map's own pixel size, the imperfect part), ∞ where nothing is drawn. Lookup of a world point p with normal n:
project p into the map (:meth:`shared_scene.camera.CameraFrame.project`) to (x, y, z); p is lit when
``z ≤ D[⌊y⌋, ⌊x⌋] + b``, with the slope-scaled bias ``b = shadow_bias · texel(z) · (1 + tan θ)``, ``texel(z) =
2 z tan(fov / 2) / R`` a texel's size at depth z and θ the angle between n and the direction to the light; points
outside the map are outside the cone, where the spot gives nothing anyway. Sun cascades and point-light paraboloids
are not built yet: those lights stay unshadowed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared_scene.camera import CameraFrame
from shared_scene.lights.spot import perpendicular_up
from shared_scene.scene import Camera, Scene, Spot

from ..gbuffer import GBuffer
from ..settings import FrameSettings
from ..splat import SplatScene, splat

CONE_MARGIN_DEG = 1.0  # the map covers the outer cone plus this, so its edge texels are inside it


@dataclass(frozen=True)
class ShadowMap:
    camera: Camera  # the light's view
    depth: np.ndarray  # (R, R) view depth along the light's axis, inf where nothing is drawn


def spot_camera(light: Spot, resolution: int) -> Camera:
    d = np.asarray(light.direction, dtype=np.float64)
    d /= np.linalg.norm(d)
    return Camera(
        position=light.position,
        target=tuple(np.asarray(light.position) + d),
        up=tuple(perpendicular_up(d)),
        fov_y=min(2.0 * (light.outer_angle + CONE_MARGIN_DEG), 179.0),
        resolution=(resolution, resolution),
        near_clip=1e-3,
    )


def spot_shadow_map(
    points: SplatScene, scene: Scene, light: Spot, settings: FrameSettings, seed: int, frame: int
) -> ShadowMap:
    """The spot's shadow map of ``scene``'s instances (module docstring)."""
    camera = spot_camera(light, settings.shadow_resolution)
    view = scene.model_copy(update={"camera": camera})
    gb = splat(points, view, settings.replace(jitter=False), seed, frame)
    return ShadowMap(camera, np.where(gb.coverage, gb.depth, np.inf).astype(np.float64))


def spot_visibilities(
    gbuffer: GBuffer, points: SplatScene, scene: Scene, settings: FrameSettings, seed: int, frame: int
) -> dict[int, np.ndarray]:
    """{light index: (H, W) visibility} of every spot light, its map looked up at the gbuffer's covered pixels (1
    elsewhere)."""
    covered = gbuffer.coverage
    out = {}
    for k, light in enumerate(scene.lights):
        if light.type == "spot":
            shadow = spot_shadow_map(points, scene, light, settings, seed, frame)
            v = np.ones(covered.shape)
            v[covered] = visibility(shadow, gbuffer.position[covered], gbuffer.normal[covered], settings.shadow_bias)
            out[k] = v
    return out


def visibility(shadow: ShadowMap, positions: np.ndarray, normals: np.ndarray, bias_texels: float) -> np.ndarray:
    """1 where the points (N, 3) with normals (N, 3) see the light, 0 where the map holds something nearer
    (module docstring)."""
    frame = CameraFrame.of(shadow.camera)
    x, y, z = frame.project(positions)
    r = shadow.depth.shape[0]
    ix, iy = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    inside = (z > 0) & (ix >= 0) & (ix < r) & (iy >= 0) & (iy < r)
    nearest = np.full(len(positions), np.inf)
    nearest[inside] = shadow.depth[iy[inside], ix[inside]]
    towards = frame.position - positions
    towards /= np.maximum(np.linalg.norm(towards, axis=-1, keepdims=True), 1e-12)
    cos = np.clip(np.abs((towards * normals).sum(-1)), 0.05, 1.0)
    texel = 2.0 * z * frame.tan_half_fov / r
    bias = bias_texels * texel * (1.0 + np.sqrt(1.0 - cos * cos) / cos)
    return np.where(~inside | (z <= nearest + bias), 1.0, 0.0)
