"""Shadow maps splatted from the point clouds by the same splatter as the frame (the seed's imperfect shadow maps):
a perspective view from each spot along its axis covering its outer cone, and cascades for each sun.

Sun cascades: the camera's view depths over the scene's box, [z_0, z_N], split by the practical scheme
``z_i = λ z_0 (z_N / z_0)^{i/N} + (1 − λ)(z_0 + (z_N − z_0) i / N)`` (λ = ``cascade_lambda``, N = ``cascades``).
Cascade i covers the bounding sphere (centre c, radius r) of the frustum slice [z_i, z_{i+1}], its centre snapped
to whole texels across the sun so a moving camera does not make the map's edges crawl. Its map looks along the
sun's direction from ``c − SUN_DISTANCE · r · d``, with the field of view that spans r at c: a perspective view so
distant that its rays diverge by at most atan(1 / SUN_DISTANCE) (0.06°), the splatter's near-orthographic
projection, with every caster between the sun and the sphere in front of it. A point is looked up in the first
cascade whose slice holds its view depth.

Map: the splatter's gbuffer depth of a light's square view (a spot's is ``shadow_resolution`` texels a side; no
jitter; the russian roulette thins the points at the map's own pixel size, the imperfect part), ∞ where nothing is
drawn. Holes between thinned splats (``shadow_holes``): ``"enlarge"`` draws the frame's splats, ``footprint``
texels a side, which overlap but overhang a silhouette by a texel; ``"close"`` draws one-texel splats and fills the
holes by a morphological closing (:func:`closing`), which keeps silhouettes in place.

Lookup of a world point p with normal n: project p into the map (:meth:`shared_scene.camera.CameraFrame.project`)
to (x, y, z); p is lit when ``z ≤ D[⌊y⌋, ⌊x⌋] + b``, with the slope-scaled bias
``b = shadow_bias · texel(z) · (1 + s)``: ``texel(z) = 2 z tan(fov / 2) / R`` is a texel's size at depth z, and
``s = (|n·r| + |n·u|) z / |n·(p − o)|`` the depth the surface's tangent plane gains over one texel across and one up
in the map's own projection (o, r, u: the view's position, right and up axes), so the bias follows the slope at a
map's corners as at its centre. Points outside a spot's map are outside its cone, where the spot gives nothing
anyway. Stochastic PCF (``shadow_pcf`` > 0) moves each pixel's lookup by a uniform offset within ± that many
texels, new each frame: one binary tap per pixel per frame, which TAA averages into a box-filtered edge.

Point lights: a cube of six 90° views along ±x, ±y, ±z (``point_resolution``² each); a point is looked up in the
face of its direction's largest component. The seed's dual paraboloid would take two maps, but the splatter
projects in perspective only.
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.camera import CameraFrame
from shared_scene.field import device_points
from shared_scene.lights.spot import perpendicular_up
from shared_scene.motion import instance_pose
from shared_scene.scene import Camera, Point, Scene, Spot, Sun

from ..gbuffer import GBuffer
from ..sampling import uniform
from ..settings import FrameSettings
from ..splat import SplatScene, splat
from ..stage_times import StageTimes

_m = array_module()
Float, UInt32, Array3f = _m.Float, _m.UInt32, _m.Array3f

CONE_MARGIN_DEG = 1.0  # the map covers the outer cone plus this, so its edge texels are inside it
MIN_FACING = 0.05  # |cos| between a normal and the view ray below which the slope is held (grazing surfaces)
SUN_DISTANCE = 1000.0  # a cascade's view sits this many sphere radii from its centre
CUBE_AXES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64)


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


def cascade_splits(near: float, far: float, count: int, lam: float) -> np.ndarray:
    """The practical split scheme's N + 1 view depths (module docstring)."""
    i = np.arange(count + 1) / count
    return lam * near * (far / near) ** i + (1.0 - lam) * (near + (far - near) * i)


def box_corners(lo, hi) -> np.ndarray:
    """The 8 corners (8, 3) of the box [lo, hi]."""
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def scene_box(scene: Scene, t: float) -> tuple[np.ndarray, np.ndarray]:
    """The world box of every instance's model box at time ``t``."""
    corners = np.concatenate(
        [instance_pose(inst, t).apply(box_corners(*scene.model(inst.model).bounds())) for inst in scene.instances]
    )
    return corners.min(0), corners.max(0)


def sun_cameras(scene: Scene, light: Sun, settings: FrameSettings, t: float = 0.0) -> tuple[np.ndarray, list[Camera]]:
    """The cascade splits and each cascade's view of the sun (module docstring); no cascade when the scene's box
    lies wholly behind the camera."""
    eye = CameraFrame.of(scene.camera)
    lo, hi = scene_box(scene, t)
    depths = (box_corners(lo, hi) - eye.position) @ eye.forward
    near = max(scene.camera.near_clip, depths.min())
    far = min(scene.camera.far_clip, depths.max())
    if far <= near:
        return np.zeros(0), []
    splits = cascade_splits(near, far, settings.cascades, settings.cascade_lambda)
    d = np.asarray(light.direction, dtype=np.float64)
    d /= np.linalg.norm(d)
    up = np.asarray(perpendicular_up(d), dtype=np.float64)
    across = np.cross(d, up)
    across /= np.linalg.norm(across)
    up = np.cross(across, d)
    tx, ty = eye.tan_half_fov * eye.aspect, eye.tan_half_fov
    cameras = []
    for z0, z1 in zip(splits[:-1], splits[1:], strict=True):
        corners = np.array(
            [eye.position + z * (eye.forward + sx * tx * eye.right + sy * ty * eye.up)
             for z in (z0, z1) for sx in (-1, 1) for sy in (-1, 1)]
        )  # fmt: skip
        centre = corners.mean(0)
        radius = float(np.linalg.norm(corners - centre, axis=-1).max())
        texel = 2.0 * radius / settings.cascade_resolution
        centre = centre + sum(axis * (texel * np.round(centre @ axis / texel) - centre @ axis) for axis in (across, up))
        distance = SUN_DISTANCE * radius
        cameras.append(
            Camera(
                position=tuple(centre - distance * d),
                target=tuple(centre),
                up=tuple(up),
                fov_y=float(np.degrees(2.0 * np.arctan(1.0 / SUN_DISTANCE))),
                resolution=(settings.cascade_resolution,) * 2,
                near_clip=1e-3 * radius,
                far_clip=2.0 * distance + float(np.linalg.norm(hi - lo)),
            )
        )
    return splits, cameras


def light_map(points: SplatScene, scene: Scene, camera: Camera, settings: FrameSettings, seed: int, frame: int):
    """The depth map of ``scene``'s instances seen from ``camera`` (a light's view), ∞ where nothing is drawn, its
    holes handled as ``settings.shadow_holes`` says (module docstring)."""
    view = scene.model_copy(update={"camera": camera})
    close = settings.shadow_holes == "close"
    gb = splat(points, view, settings.replace(jitter=False, footprint=1 if close else settings.footprint), seed, frame)
    depth = np.where(gb.coverage, gb.depth, np.inf).astype(np.float64)
    return ShadowMap(camera, closing(depth) if close else depth)


def closing(depth: np.ndarray) -> np.ndarray:
    """The 3×3 morphological closing of a depth map's nearness: each texel takes the nearest depth of its 3×3, then
    the farthest of those. A hole narrower than two texels inside a surface is filled; a silhouette against what lies
    behind it grows by one texel and shrinks back by one, so it stays where it was."""
    h, w = depth.shape
    near = _window(dr.minimum, Float(np.ascontiguousarray(depth.ravel(), dtype=np.float32)), h, w)
    dr.eval(near)
    return _window(dr.maximum, near, h, w).numpy().astype(np.float64).reshape(h, w)


def _window(op, image, h: int, w: int):
    """``op`` over each texel's 3×3 neighbourhood (edges clamped)."""
    i = dr.arange(UInt32, h * w)
    x, y = _m.Int32(i % w), _m.Int32(i // w)
    out = image
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            xs, ys = dr.clip(x + dx, 0, w - 1), dr.clip(y + dy, 0, h - 1)
            out = op(out, dr.gather(Float, image, UInt32(ys * w + xs)))
    return out


def cube_cameras(light: Point, resolution: int) -> list[Camera]:
    """The six faces' views of the point light, in :data:`CUBE_AXES` order (module docstring)."""
    return [
        Camera(
            position=light.position,
            target=tuple(np.asarray(light.position) + axis),
            up=tuple(perpendicular_up(axis)),
            fov_y=90.0,
            resolution=(resolution, resolution),
            near_clip=1e-3,
        )
        for axis in CUBE_AXES
    ]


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
    elsewhere); ``times`` gets each light's pass as ``shadow.light_<i>``."""
    covered = gbuffer.coverage
    p, n, z = gbuffer.position[covered], gbuffer.normal[covered], gbuffer.depth[covered]
    pixel = UInt32(np.flatnonzero(covered).astype(np.uint32))
    device = (device_points(p), device_points(n))
    dr.eval(device)  # uploaded once for every light
    times = times or StageTimes()
    out = {}
    for k, light in enumerate(scene.lights):
        with times(f"shadow.light_{k}"):
            maps = light_maps(points, scene, light, settings, seed, frame)
            taps = pcf_taps(settings.shadow_pcf, seed, frame, k, pixel)
            out[k] = np.ones(covered.shape)
            out[k][covered] = maps.visibility(p, n, z, settings.shadow_bias, taps, device)
    return out


def pcf_taps(radius: float, seed: int, frame: int, light: int, pixel):
    """Stochastic PCF: per pixel, one tap offset uniformly in [−radius, radius]² texels, drawn anew for each seed,
    frame and light (TAA averages the taps into a filtered edge); None without PCF (radius 0)."""
    if radius <= 0.0:
        return None
    u, v = (uniform(seed, frame, light, axis, pixel) for axis in (0x7063_6678, 0x7063_6679))
    return (2.0 * u - 1.0) * radius, (2.0 * v - 1.0) * radius


@dataclass(frozen=True)
class LightMaps:
    """A light's shadow maps, and which one a point is looked up in: a spot's only map, the cascade whose slice
    holds the point's view depth (``splits``: cascade i covers [z_i, z_{i+1})), or the cube face of the point's
    direction from ``centre`` (the point light)."""

    maps: list[ShadowMap]
    splits: np.ndarray | None = None
    centre: np.ndarray | None = None

    def which(self, positions: np.ndarray, view_depth: np.ndarray) -> np.ndarray:
        """The index of the map each point (N, 3) at camera view depth (N,) is looked up in (``len(maps)``: none,
        outside the cascades)."""
        if self.splits is not None:
            i = np.searchsorted(self.splits, view_depth, side="right") - 1
            return np.where(i < 0, len(self.maps), i)
        if self.centre is not None:
            return np.argmax((positions - self.centre) @ CUBE_AXES.T, axis=-1)
        return np.zeros(len(positions), dtype=np.int64)

    def visibility(self, positions, normals, view_depth, bias_texels: float, taps=None, device=None) -> np.ndarray:
        """:func:`visibility` of each point in its map (:meth:`which`); 1 where it has none. ``taps``: per point
        (dx, dy) texel offsets of the lookup (:func:`pcf_taps`); ``device``: the positions and normals already
        uploaded (Array3f pair). One kernel for all the maps."""
        which = UInt32(np.ascontiguousarray(self.which(positions, view_depth), dtype=np.uint32))
        p, n = device or (device_points(positions), device_points(normals))
        out = dr.full(Float, 1.0, len(positions))
        for i, shadow in enumerate(self.maps):
            out = dr.select(which == i, _lit(shadow, p, n, bias_texels, taps), out)
        return out.numpy().astype(np.float64)


def light_maps(points: SplatScene, scene: Scene, light, settings: FrameSettings, seed: int, frame: int) -> LightMaps:
    """The shadow maps of ``light`` over ``scene``'s instances (module docstring)."""

    def draw(cameras):
        return [light_map(points, scene, c, settings, seed, frame) for c in cameras]

    if light.type == "spot":
        return LightMaps(draw([spot_camera(light, settings.shadow_resolution)]))
    if light.type == "sun":
        splits, cameras = sun_cameras(scene, light, settings, frame * settings.frame_dt)
        return LightMaps(draw(cameras), splits=splits)
    return LightMaps(draw(cube_cameras(light, settings.point_resolution)), centre=np.asarray(light.position))


def visibility(shadow: ShadowMap, positions: np.ndarray, normals: np.ndarray, bias_texels: float) -> np.ndarray:
    """1 where the points (N, 3) with normals (N, 3) see the light, 0 where the map holds something nearer
    (module docstring)."""
    return _lit(shadow, device_points(positions), device_points(normals), bias_texels).numpy().astype(np.float64)


def _lit(shadow: ShadowMap, p, n, bias_texels: float, taps=None):
    """:func:`visibility` on device arrays, as a lazy Float, each lookup moved by ``taps`` (dx, dy) texels."""
    frame = CameraFrame.of(shadow.camera)
    o, forward, right, up = (Array3f(*map(float, v)) for v in (frame.position, frame.forward, frame.right, frame.up))
    r = shadow.depth.shape[0]
    rel = p - o
    z = dr.dot(rel, forward)
    sx, sy = dr.dot(rel, right) / z, dr.dot(rel, up) / z
    x = (sx / (frame.tan_half_fov * frame.aspect) + 1.0) * (0.5 * r)
    y = (1.0 - sy / frame.tan_half_fov) * (0.5 * r)
    if taps is not None:
        x, y = x + taps[0], y + taps[1]
    ix, iy = _m.Int32(dr.floor(x)), _m.Int32(dr.floor(y))
    inside = (z > 0) & (ix >= 0) & (ix < r) & (iy >= 0) & (iy < r)
    depth = Float(np.ascontiguousarray(shadow.depth.ravel(), dtype=np.float32))
    nearest = dr.gather(Float, depth, UInt32(dr.select(inside, iy * r + ix, 0)), inside)
    facing = dr.maximum(dr.abs(dr.dot(rel, n)), MIN_FACING * dr.norm(rel))
    slope = (dr.abs(dr.dot(n, right)) + dr.abs(dr.dot(n, up))) * z / facing
    bias = bias_texels * (2.0 * frame.tan_half_fov / r) * z * (1.0 + slope)
    return dr.select(~inside | (z <= nearest + bias), 1.0, 0.0)
