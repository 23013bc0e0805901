"""A sun's shadow cascades: maps splatted from the point clouds by the frame's own splatter.

Splits: the camera's view depths over the scene's box, [z_0, z_N], split by the practical scheme
``z_i = λ z_0 (z_N / z_0)^{i/N} + (1 − λ)(z_0 + (z_N − z_0) i / N)`` (λ = ``cascade_lambda``, N = ``cascades``).
Cascade i covers the bounding sphere (centre c, radius r) of the frustum slice [z_i, z_{i+1}], its centre snapped
to whole texels across the sun so a moving camera does not make the map's edges crawl. Its map looks along the
sun's direction from ``c − SUN_DISTANCE · r · d``, with the field of view that spans r at c: a perspective view so
distant that its rays diverge by at most atan(1 / SUN_DISTANCE) (0.06°), the splatter's near-orthographic
projection, with every caster between the sun and the sphere in front of it. A point is looked up in the first
cascade whose slice holds its view depth.

Map: the splatter's depth of the cascade's square view (``cascade_resolution`` texels a side; no jitter; the
russian roulette thins the points at the map's own pixel size, the imperfect part), ∞ where nothing is drawn.
Holes between thinned splats (``cascade_holes``): ``"enlarge"`` draws the frame's splats, ``footprint`` texels a
side, which overlap but overhang a silhouette by a texel; ``"close"`` draws one-texel splats and fills the holes by
a morphological closing (:func:`closing`), which keeps silhouettes in place.
"""

from __future__ import annotations

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.camera import CameraFrame
from shared_scene.lights import Sun
from shared_scene.lights.spot import perpendicular_up
from shared_scene.motion import instance_pose
from shared_scene.scene import Camera, Scene

from ..settings import FrameSettings
from ..splat import SplatScene
from ..splat.splatter import splat_depth
from .shadow_map import MapView, ShadowMap

_m = array_module()
Float, UInt32, Int32 = _m.Float, _m.UInt32, _m.Int32

SUN_DISTANCE = 1000.0  # a cascade's view sits this many sphere radii from its centre


def cascade_splits(near: float, far: float, count: int, lam: float) -> np.ndarray:
    """The practical split scheme's N + 1 view depths (module docstring)."""
    i = np.arange(count + 1) / count
    return lam * near * (far / near) ** i + (1.0 - lam) * (near + (far - near) * i)


def box_corners(lo, hi) -> np.ndarray:
    """The 8 corners (8, 3) of the box [lo, hi]."""
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def instance_boxes(scene: Scene, t: float) -> np.ndarray:
    """(N, 2, 3): each instance's world box at time ``t`` (low, high corner), the box of its model box's corners
    posed."""
    corners = [instance_pose(inst, t).apply(box_corners(*scene.model(inst.model).bounds())) for inst in scene.instances]
    return np.stack([np.stack([c.min(0), c.max(0)]) for c in corners])


def scene_box(scene: Scene, t: float) -> tuple[np.ndarray, np.ndarray]:
    """The world box of every instance's model box at time ``t``."""
    boxes = instance_boxes(scene, t)
    return boxes[:, 0].min(0), boxes[:, 1].max(0)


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


def cascade_map(points: SplatScene, scene: Scene, camera: Camera, settings: FrameSettings, seed: int, frame: int):
    """The depth map of ``scene``'s instances seen from ``camera`` (a cascade's view), ∞ where nothing is drawn,
    its holes handled as ``settings.cascade_holes`` says (module docstring; the closing subsumes the splatter's
    gap fill)."""
    view = scene.model_copy(update={"camera": camera})
    close = settings.cascade_holes == "close"
    drawn = settings.replace(jitter=False, footprint=1, fill_gaps=False) if close else settings.replace(jitter=False)
    r = camera.resolution[0]
    depth = splat_depth(points, view, drawn, seed, frame)
    return ShadowMap(MapView.of_camera(camera), closing(depth, r, r) if close else depth)


def closing(depth, h: int, w: int):
    """The 3×3 morphological closing of a depth map's nearness (a Float of h × w texels): each texel takes the
    nearest depth of its 3×3, then the farthest of those. A hole narrower than two texels inside a surface is
    filled; a silhouette against what lies behind it grows by one texel and shrinks back by one, so it stays where
    it was."""
    near = _window(dr.minimum, depth, h, w)
    dr.eval(near)
    out = _window(dr.maximum, near, h, w)
    dr.eval(out)
    return out


def _window(op, image, h: int, w: int):
    """``op`` over each texel's 3×3 neighbourhood (edges clamped)."""
    i = dr.arange(UInt32, h * w)
    x, y = Int32(i % w), Int32(i // w)
    out = image
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            xs, ys = dr.clip(x + dx, 0, w - 1), dr.clip(y + dy, 0, h - 1)
            out = op(out, dr.gather(Float, image, UInt32(ys * w + xs)))
    return out
