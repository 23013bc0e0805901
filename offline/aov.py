"""Per-pixel geometry references and ambient occlusion, by tracing the shared camera's rays through Mitsuba.

Each pixel averages ``spp`` rays at uniformly jittered positions in its footprint (the box filter of the
radiance references). AOVs: view-space depth (along the camera's forward axis), shading normal, albedo and
roughness (the mesh's per-vertex attributes) and coverage, each averaged over the pixel's hits (coverage: the
fraction of rays that hit). Ambient occlusion at a point with normal n: ``AO = 1 - E[V]`` where V = 1 when a
cosine-distributed ray from the point hits geometry within ``max_distance``. Rays are traced in bands of image rows
of at most :data:`MAX_RAYS` rays, one Dr.Jit kernel per band (camera rays from the scene's sensor, hits, attributes,
AO rays and the per-pixel means), so memory stays bounded at any resolution and spp.
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from shared_scene.camera import CameraFrame
from shared_scene.scene import Camera

from .render import mean_and_variance

MAX_RAYS = 1 << 22  # camera rays traced at once


@dataclass(frozen=True)
class AOVs:
    depth: np.ndarray  # (H, W) view-space depth, averaged over hits
    normal: np.ndarray  # (H, W, 3) shading normal, averaged over hits (not renormalised)
    albedo: np.ndarray  # (H, W, 3)
    roughness: np.ndarray  # (H, W)
    coverage: np.ndarray  # (H, W) fraction of the pixel's rays that hit


def aov_mean_and_variance(runs: list[AOVs], spp: int) -> tuple[AOVs, AOVs]:
    """The mean of K independent AOV renders and the unbiased variance of that mean, field by field, by
    :func:`offline.render.mean_and_variance`."""
    fields = {f: mean_and_variance([getattr(r, f) for r in runs], spp) for f in AOVs.__dataclass_fields__}
    return AOVs(**{f: r.mean for f, r in fields.items()}), AOVs(**{f: r.variance for f, r in fields.items()})


def _row_bands(camera: Camera, spp: int) -> list[tuple[int, int]]:
    """Consecutive row ranges [y0, y1) of at most :data:`MAX_RAYS` rays (at least one row each)."""
    w, h = camera.resolution
    rows = max(1, MAX_RAYS // (w * spp))
    return [(y, min(h, y + rows)) for y in range(0, h, rows)]


def _camera_hits(mi_scene: mi.Scene, camera: Camera, spp: int, seed: int, rows: tuple[int, int]):
    """``spp`` rays per pixel of image rows [y0, y1), pixel-major, at uniformly jittered positions (and lens points)
    through the scene's sensor (the shared camera: ``tests/test_camera.py``), with what they hit and the sampler,
    which carries on for the AO rays. Lane ``i`` of the image is stream ``i`` of a PCG32 seeded by ``seed``."""
    w, h = camera.resolution
    first = rows[0] * w * spp
    lane = dr.arange(mi.UInt32, (rows[1] - rows[0]) * w * spp)
    rng = mi.PCG32(dr.width(lane), mi.UInt64(seed), mi.UInt64(lane + first))
    pixel = lane // spp + rows[0] * w
    x, y = mi.Float(pixel % w) + rng.next_float32(), mi.Float(pixel // w) + rng.next_float32()
    lens = mi.Point2f(rng.next_float32(), rng.next_float32())
    ray, _ = mi_scene.sensors()[0].sample_ray(0.0, 0.5, mi.Point2f(x / w, y / h), lens)
    return mi_scene.ray_intersect(ray), rng


def _pixel_means(hit, spp: int, w: int, *fields) -> list[np.ndarray]:
    """The mean over each pixel's ``spp`` consecutive lanes of each field (an array or a tuple of them) where
    ``hit`` (0 where none hit), as (rows, W) or (rows, W, k), and last the fraction of lanes that hit: all from one
    kernel."""
    weight = dr.select(hit, 1.0, 0.0)
    count = dr.block_sum(weight, spp)
    columns = [f if isinstance(f, tuple) else (f,) for f in fields]
    means = [[dr.block_sum(c * weight, spp) / dr.maximum(count, 1.0) for c in f] for f in columns]
    dr.eval(count, means)
    out = [np.stack([c.numpy() for c in f], -1).astype(np.float64).reshape(-1, w, len(f)) for f in means]
    return [o[..., 0] if o.shape[-1] == 1 else o for o in out] + [count.numpy().astype(np.float64).reshape(-1, w) / spp]


def render_aovs(mi_scene: mi.Scene, camera: Camera, spp: int, seed: int = 0) -> AOVs:
    """Geometry AOVs of the scene from ``camera`` (see the module docstring)."""
    bands = [_aov_band(mi_scene, camera, spp, seed, rows) for rows in _row_bands(camera, spp)]
    return AOVs(*(np.concatenate(parts) for parts in zip(*bands, strict=True)))


def _aov_band(mi_scene: mi.Scene, camera: Camera, spp: int, seed: int, rows: tuple[int, int]) -> list[np.ndarray]:
    """The :class:`AOVs` fields, in order, for image rows [y0, y1)."""
    si, _ = _camera_hits(mi_scene, camera, spp, seed, rows)
    hit = si.is_valid()
    frame = CameraFrame.of(camera)
    depth = dr.dot(si.p - mi.Point3f(*map(float, frame.position)), mi.Vector3f(*map(float, frame.forward)))
    albedo = si.shape.eval_attribute_3("vertex_albedo", si, hit)
    rough = si.shape.eval_attribute_1("vertex_roughness", si, hit)
    return _pixel_means(hit, spp, camera.resolution[0], depth, tuple(si.sh_frame.n), tuple(albedo), rough)


def _occluded(mi_scene: mi.Scene, p, n, u, max_distance: float, active):
    """Whether a cosine-distributed ray about ``n`` from ``p`` (offset along n) with square sample ``u`` hits
    geometry within ``max_distance``."""
    d = mi.Frame3f(n).to_world(mi.warp.square_to_cosine_hemisphere(u))
    lo, hi = mi_scene.bbox().min, mi_scene.bbox().max
    offset = 1e-4 * max(1.0, *(abs(float(v)) for v in (*lo, *hi)))
    ray = mi.Ray3f(p + offset * n, d)
    ray.maxt = mi.Float(max_distance)
    return mi_scene.ray_test(ray, mi.Bool(active))


def ambient_occlusion(
    mi_scene: mi.Scene, points: np.ndarray, normals: np.ndarray, samples: int, max_distance: float, seed: int = 0
) -> np.ndarray:
    """AO at each point: the unoccluded fraction of ``samples`` cosine-distributed rays (see the module docstring)."""
    rng = np.random.default_rng(seed)
    n = np.repeat(normals, samples, axis=0)
    p = np.repeat(points, samples, axis=0)
    u = rng.random((len(p), 2))
    blocked = _occluded(
        mi_scene, mi.Point3f(*_columns(p)), mi.Vector3f(*_columns(n)), mi.Point2f(*_columns(u)), max_distance, True
    )
    return 1.0 - np.asarray(blocked).reshape(len(points), samples).mean(-1)


def _columns(a: np.ndarray) -> list:
    return [mi.Float(np.ascontiguousarray(c, dtype=np.float32)) for c in a.T]


def render_ao(mi_scene: mi.Scene, camera: Camera, spp: int, max_distance: float, seed: int = 0) -> np.ndarray:
    """(H, W) ambient occlusion, one AO ray per camera ray, averaged over the pixel's hits."""
    w = camera.resolution[0]
    bands = []
    for rows in _row_bands(camera, spp):
        si, rng = _camera_hits(mi_scene, camera, spp, seed, rows)
        hit = si.is_valid()
        u = mi.Point2f(rng.next_float32(), rng.next_float32())
        blocked = _occluded(mi_scene, si.p, si.sh_frame.n, u, max_distance, hit)
        bands.append(_pixel_means(hit, spp, w, dr.select(blocked, 0.0, 1.0))[0])
    return np.concatenate(bands)
