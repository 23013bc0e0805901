"""Imperfect shadow maps (Ritschel et al. 2008) of the spots and point lights: every map in one atlas, each splatted
from its own sparse random subset of the scene's surface points.

Maps, by the light's declared shadow projection (:class:`shared_scene.lights.ShadowProjection`): ``perspective``
(a spot) gets one perspective map along its cone's axis over the cone; ``dual_paraboloid`` (a point light) two
maps facing +a and −a (:mod:`.shadow_map` has both projections). Each is ``ism_resolution`` texels a side; map j
occupies ``[j R², (j + 1) R²)`` of the atlas.

Samples: map j draws ``N = ism_points`` samples. Sample i picks an instance with probability ∝ its surface area
``P_k (v₀ s_k)²`` (P_k its model's level-0 points, one per voxel face of surface; v₀ the voxel, s_k the scale) and
one of its model's level-0 points uniformly, from ``uniform(seed, frame, j, i)``: a different subset per map and per
frame, so TAA averages the imperfection away. A sample writes its depth's float bits to its texel by
``scatter_reduce(Min)`` (positive floats order as their bits; the atlas starts at ∞).

Holes between the sparse samples (``ism_holes``):

- ``"pull_push"`` (after Marroquim et al. 2007, which also removes the samples of hidden surfaces that show through
  a sparse front one). Pull builds a pyramid over each map; level l + 1 holds per texel the nearest depth z of its
  4 children, the coverage w of any sample (the children's mean; 1 or 0 at level 0), and the coverage w_z and mean
  depth of the nearest surface: the children within ``4 · 2^l θ z`` of z (θ the map's texel angle,
  ``2 s (1 + kind) / R``, a texel's size per unit depth at most). Push walks each texel's ancestors up to
  ``ism_levels`` levels; the first that holds at least 4 samples (``4^l w ≥ 4``) decides. An empty texel takes the
  nearest surface's mean depth when that surface holds at least half the ancestor's samples (w_z ≥ ½ w); a texel
  behind that surface's tolerance takes it when it holds 60 % of them (a hidden surface's sample seen through a
  hole of the front one); a texel on it keeps its own depth. Holes inside a surface fill, hidden samples go, and
  a silhouette stays in place within the deciding block, to a majority vote of its samples.
- ``"enlarge"``: each sample writes the ``side × side`` texels around it, ``side = clamp(⌈ℓ / t⌉, 1, 16)``, where
  ``ℓ = sqrt(A / N)`` is a sample's share of the scene's surface A = Σ P_k (v₀ s_k)² and t the texel's size there.
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.field import device_array
from shared_scene.lights import Light, ShadowProjection
from shared_scene.lights.spot import perpendicular_up
from shared_scene.scene import Camera, Scene

from ..points import decode
from ..sampling import run_keys, uniform
from ..settings import FrameSettings
from ..splat import SplatScene
from ..splat.kernel import MAX_FOOTPRINT
from ..splat.scene import InstancePoses
from .shadow_map import MapView, ShadowMap, locate, view_table

_m = array_module()
Float, UInt32, Int32, Array3f = _m.Float, _m.UInt32, _m.Int32, _m.Array3f

CONE_MARGIN_DEG = 1.0  # a spot's map covers the outer cone plus this, so its edge texels are inside it
INFINITY_BITS = 0x7F800000
PARABOLOID_AXIS = (0.0, 1.0, 0.0)  # a point light's paraboloids face up and down
MIN_SAMPLES = 4  # push: the first ancestor holding this many samples decides its texels
HOLE_SHARE = 0.5  # push: ... fills a hole with its nearest surface when that holds this share of its samples
HIDDEN_SHARE = 0.6  # push: ... and replaces a texel's hidden surface by it when it holds this share
GAP_TEXELS = 4.0  # pull-push: depths within this many texels (of the level's size) lie on one surface


def perspective_view(light: Light, resolution: int) -> MapView:
    """A perspective map of a local light with a cone (a spot): from its position along the cone's axis, over the
    cone and a margin."""
    d, half_angle = light.cone()
    d = d / np.linalg.norm(d)
    return MapView.of_camera(
        Camera(
            position=light.position,
            target=tuple(np.asarray(light.position) + d),
            up=tuple(perpendicular_up(d)),
            fov_y=min(2.0 * (half_angle + CONE_MARGIN_DEG), 179.0),
            resolution=(resolution, resolution),
            near_clip=1e-3,
        )
    )


def paraboloid_views(light: Light, resolution: int) -> list[MapView]:
    """A local light's dual paraboloid: the maps facing +a and −a (a = :data:`PARABOLOID_AXIS`)."""
    a = np.asarray(PARABOLOID_AXIS)
    up = perpendicular_up(a)
    return [MapView.paraboloid(light.position, s * a, up, resolution) for s in (1.0, -1.0)]


PROJECTIONS = {  # the imperfect shadow maps' projections: a light's maps' views
    ShadowProjection.PERSPECTIVE: lambda light, r: [perspective_view(light, r)],
    ShadowProjection.DUAL_PARABOLOID: paraboloid_views,
}


def ism_views(scene: Scene, resolution: int) -> dict[int, list[MapView]]:
    """{light index: its maps' views} of every light shadowed by one of the :data:`PROJECTIONS`, in atlas order."""
    lights = enumerate(scene.lights)
    return {k: PROJECTIONS[light.shadow](light, resolution) for k, light in lights if light.shadow in PROJECTIONS}


def surface_table(points: SplatScene, scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Per instance the first level-0 point and the count of its model, the CDF of the instances' surface areas,
    and the total area A (module docstring)."""
    first = np.array([points.surface[i.model][0] for i in scene.instances], dtype=np.uint32)
    count = np.array([points.surface[i.model][1] for i in scene.instances], dtype=np.uint32)
    area = count * np.array([(points.voxel0[i.model] * i.scale) ** 2 for i in scene.instances])
    total = float(area.sum())
    return first, count, np.cumsum(area) / max(total, 1e-30), total


def ism_atlas(
    points: SplatScene, scene: Scene, settings: FrameSettings, seed: int, frame: int
) -> dict[int, list[ShadowMap]]:
    """{light index: its maps} of every spot and point light, all in one atlas (module docstring)."""
    views = ism_views(scene, settings.ism_resolution)
    flat = [v for vs in views.values() for v in vs]
    if not flat:
        return {}
    r = settings.ism_resolution
    atlas = dr.full(UInt32, INFINITY_BITS, len(flat) * r * r)
    first, count, cdf, area = surface_table(points, scene)
    if area > 0:
        _splat_samples(points, scene, settings, flat, atlas, (first, count, cdf, area), seed, frame)
    depth = dr.reinterpret_array(Float, atlas)
    if settings.ism_holes == "pull_push":
        angles = device_array([2.0 * v.tan_half * (1 + v.kind) / r for v in flat])
        depth = pull_push(depth, angles, r, settings.ism_levels)
    dr.eval(depth)
    out, j = {}, 0
    for k, vs in views.items():
        out[k] = [ShadowMap(v, depth, (j + i) * r * r) for i, v in enumerate(vs)]
        j += len(vs)
    return out


def _splat_samples(points, scene, settings, views, atlas, table, seed, frame):
    """Draw every map's samples and write them into the atlas (module docstring)."""
    r, n = settings.ism_resolution, settings.ism_points
    first, count, cdf, area = table
    lane = dr.arange(UInt32, len(views) * n)
    j = lane // n

    view = {key: dr.gather(type(value), value, j) for key, value in view_table(views).items()}
    cdf_d, first_d, count_d = device_array(cdf), device_array(first, UInt32), device_array(count, UInt32)
    keys = run_keys(seed, frame)
    u = uniform(*keys, j, lane % n)
    inst = dr.binary_search(0, len(cdf) - 1, lambda k: dr.gather(Float, cdf_d, k) <= u)
    v = uniform(*keys, 0x15A1, lane)
    total = dr.gather(UInt32, count_d, inst)
    point = dr.gather(UInt32, first_d, inst) + dr.minimum(UInt32(Float(total) * v), total - 1)
    cluster = dr.gather(UInt32, points.point_cluster, point)
    position = decode(points, point, cluster)[0]
    world = InstancePoses.at(scene, frame * settings.frame_dt).to_world(inst, position)
    x, y, depth, den, front = locate(view, r, world)
    key = dr.reinterpret_array(UInt32, depth)
    base = j * (r * r)
    if settings.ism_holes == "enlarge":
        texel = 2.0 * view["tan_half"] * den / r
        share = dr.opaque(Float, float(np.sqrt(area / n)))
        side = UInt32(dr.clip(dr.ceil(share / texel), 1, MAX_FOOTPRINT))
    else:
        side = dr.full(UInt32, 1, dr.width(lane))
    x0 = Int32(dr.floor(x + 0.5 - 0.5 * Float(side)))
    y0 = Int32(dr.floor(y + 0.5 - 0.5 * Float(side)))

    def body(i):
        tx, ty = x0 + Int32(i % side), y0 + Int32(i // side)
        on = front & (tx >= 0) & (tx < r) & (ty >= 0) & (ty < r)
        dr.scatter_reduce(dr.ReduceOp.Min, atlas, key, base + UInt32(ty * r + tx), on)
        return (i + 1,)

    dr.while_loop((dr.zeros(UInt32, dr.width(lane)),), lambda i: front & (i < side * side), body)


def pull_push(depth, angles, r: int, levels: int):
    """The atlas with each map's holes filled (module docstring, ``"pull_push"``); ``angles``: each map's texel
    angle θ (Float, one per map)."""
    maps = dr.width(angles)
    covered = dr.isfinite(depth)
    level0 = Pyramid(depth, dr.select(covered, 1.0, 0.0), dr.select(covered, depth, 0.0), dr.select(covered, 1.0, 0.0))
    pyramid, side = [level0], r
    for level in range(1, min(levels, int(np.log2(r))) + 1):
        pyramid.append(_pull(pyramid[-1], angles, maps, side, level))
        side //= 2
    texel = dr.arange(UInt32, maps * r * r)
    m, x, y = texel // (r * r), texel % r, (texel // r) % r
    angle = dr.gather(Float, angles, m)
    out, done = depth, dr.zeros(_m.Bool, dr.width(texel))
    for level, p in enumerate(pyramid[1:], start=1):
        side_l = r >> level
        parent = m * (side_l * side_l) + (y >> level) * side_l + (x >> level)
        z_p, w_p = dr.gather(Float, p.nearest, parent, ~done), dr.gather(Float, p.coverage, parent, ~done)
        decide = ~done & (w_p * (1 << 2 * level) >= MIN_SAMPLES)
        behind = depth > z_p * (1.0 + GAP_TEXELS * (1 << level) * angle)
        share = dr.select(covered, HIDDEN_SHARE, HOLE_SHARE)
        near_w = dr.gather(Float, p.near_coverage, parent, decide)
        take = decide & behind & (near_w >= share * w_p)
        out = dr.select(take, dr.gather(Float, p.near_depth, parent, take) / near_w, out)
        done |= decide
    return out


@dataclass(frozen=True)
class Pyramid:
    """One pull level, per texel: the nearest depth, the coverage of the surface at that depth (its texels within
    the tolerance) and their coverage-weighted depth sum, and the coverage of anything."""

    nearest: object
    near_coverage: object
    near_depth: object
    coverage: object


def _pull(fine: Pyramid, angles, maps: int, side: int, level: int) -> Pyramid:
    """One pull step to ``level`` over 2×2 blocks (module docstring)."""
    half = side // 2
    texel = dr.arange(UInt32, maps * half * half)
    m, x, y = texel // (half * half), texel % half, (texel // half) % half
    children = [m * (side * side) + (2 * y + dy) * side + 2 * x + dx for dy in (0, 1) for dx in (0, 1)]
    z_c = [dr.gather(Float, fine.nearest, c) for c in children]
    near = dr.minimum(dr.minimum(z_c[0], z_c[1]), dr.minimum(z_c[2], z_c[3]))
    reach = near * (1.0 + GAP_TEXELS * (1 << level) * dr.gather(Float, angles, m))
    w_near, wz_near, w_all = Float(0.0), Float(0.0), Float(0.0)
    for c, zc in zip(children, z_c, strict=True):
        on = zc <= reach
        w_near += dr.select(on, dr.gather(Float, fine.near_coverage, c), 0.0)
        wz_near += dr.select(on, dr.gather(Float, fine.near_depth, c), 0.0)
        w_all += dr.gather(Float, fine.coverage, c)
    out = Pyramid(near, 0.25 * w_near, 0.25 * wz_near, 0.25 * w_all)
    dr.eval(out.nearest, out.near_coverage, out.near_depth, out.coverage)
    return out
