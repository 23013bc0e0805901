"""Per-pixel geometry references and ambient occlusion, by tracing the shared camera's rays through Mitsuba.

Each pixel averages ``spp`` rays at uniformly jittered positions in its footprint (the box filter of the
radiance references). AOVs: view-space depth (along the camera's forward axis), shading normal, albedo and
roughness (the mesh's per-vertex attributes) and coverage, each averaged over the pixel's hits (coverage: the
fraction of rays that hit). Ambient occlusion at a point with normal n: ``AO = 1 - E[V]`` where V = 1 when a
cosine-distributed ray from the point hits geometry within ``max_distance``. Rays are traced in bands of image rows
of at most :data:`MAX_RAYS` rays, so memory stays bounded at any resolution and spp.
"""

from __future__ import annotations

from dataclasses import dataclass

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


def _camera_rays(camera: Camera, spp: int, rng: np.random.Generator, rows: tuple[int, int]):
    """``spp`` jittered rays per pixel of image rows [y0, y1), pixel-major."""
    frame = CameraFrame.of(camera)
    w = camera.resolution[0]
    ys, xs = np.divmod(np.repeat(np.arange(rows[0] * w, rows[1] * w), spp), w)
    px, py = xs + rng.random(xs.size), ys + rng.random(ys.size)
    if camera.type == "thin_lens":
        o, d = frame.thin_lens_ray(px, py, rng.random((xs.size, 2)), camera.aperture_radius, camera.focus_distance)
    else:
        o, d = frame.pinhole_ray(px, py)
    return frame, o, d


def _ray(o: np.ndarray, d: np.ndarray, maxt=None) -> mi.Ray3f:
    ray = mi.Ray3f(
        mi.Point3f(*np.ascontiguousarray(o.T, dtype=np.float32)),
        mi.Vector3f(*np.ascontiguousarray(d.T, dtype=np.float32)),
    )
    if maxt is not None:
        ray.maxt = mi.Float(np.ascontiguousarray(maxt, dtype=np.float32))
    return ray


def _np3(v) -> np.ndarray:
    return np.stack([np.asarray(c, dtype=np.float64) for c in v], -1)


def _pixel_mean(values: np.ndarray, hit: np.ndarray, w: int, spp: int) -> np.ndarray:
    v = values.reshape(-1, w, spp, values.shape[-1])
    m = hit.reshape(-1, w, spp, 1)
    total = (v * m).sum(2)
    count = m.sum(2)
    out = np.where(count > 0, total / np.maximum(count, 1), 0.0)
    return out[..., 0] if out.shape[-1] == 1 else out


def render_aovs(mi_scene: mi.Scene, camera: Camera, spp: int, seed: int = 0) -> AOVs:
    """Geometry AOVs of the scene from ``camera`` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    bands = [_aov_band(mi_scene, camera, spp, rng, rows) for rows in _row_bands(camera, spp)]
    return AOVs(*(np.concatenate(parts) for parts in zip(*bands, strict=True)))


def _aov_band(mi_scene: mi.Scene, camera: Camera, spp: int, rng: np.random.Generator, rows: tuple[int, int]):
    """The :class:`AOVs` fields, in order, for image rows [y0, y1)."""
    w = camera.resolution[0]
    frame, o, d = _camera_rays(camera, spp, rng, rows)
    si = mi_scene.ray_intersect(_ray(o, d))
    hit = np.asarray(si.is_valid())
    t = np.asarray(si.t, dtype=np.float64)
    depth = np.where(hit, t, 0.0) * (d @ frame.forward)
    albedo = _np3(si.shape.eval_attribute_3("vertex_albedo", si, si.is_valid()))
    rough = np.asarray(si.shape.eval_attribute_1("vertex_roughness", si, si.is_valid()), dtype=np.float64)
    normal = _np3(si.sh_frame.n)
    return (
        _pixel_mean(depth[:, None], hit, w, spp),
        _pixel_mean(normal, hit, w, spp),
        _pixel_mean(albedo, hit, w, spp),
        _pixel_mean(rough[:, None], hit, w, spp),
        hit.reshape(-1, w, spp).mean(-1),
    )


def ambient_occlusion(
    mi_scene: mi.Scene, points: np.ndarray, normals: np.ndarray, samples: int, max_distance: float, seed: int = 0
) -> np.ndarray:
    """AO at each point: the unoccluded fraction of ``samples`` cosine-distributed rays (see the module docstring)."""
    rng = np.random.default_rng(seed)
    n = np.repeat(normals, samples, axis=0)
    p = np.repeat(points, samples, axis=0)
    u = rng.random((len(p), 2))
    local = np.asarray(mi.warp.square_to_cosine_hemisphere(mi.Point2f(*u.T.astype(np.float32))))
    frame = mi.Frame3f(mi.Vector3f(*np.ascontiguousarray(n.T, dtype=np.float32)))
    d = _np3(frame.to_world(mi.Vector3f(*local)))
    offset = 1e-4 * max(1.0, float(np.abs(points).max()))
    blocked = np.asarray(mi_scene.ray_test(_ray(p + offset * n, d, np.full(len(p), max_distance))))
    return 1.0 - blocked.reshape(len(points), samples).mean(-1)


def render_ao(mi_scene: mi.Scene, camera: Camera, spp: int, max_distance: float, seed: int = 0) -> np.ndarray:
    """(H, W) ambient occlusion, one AO ray per camera ray, averaged over the pixel's hits."""
    w = camera.resolution[0]
    rng = np.random.default_rng(seed)
    bands = []
    for rows in _row_bands(camera, spp):
        _, o, d = _camera_rays(camera, spp, rng, rows)
        si = mi_scene.ray_intersect(_ray(o, d))
        hit = np.asarray(si.is_valid())
        ao = np.zeros(len(o))
        if hit.any():
            p, n = _np3(si.p)[hit], _np3(si.sh_frame.n)[hit]
            ao[hit] = ambient_occlusion(mi_scene, p, n, 1, max_distance, int(rng.integers(1 << 62)))
        bands.append(_pixel_mean(ao[:, None], hit, w, spp))
    return np.concatenate(bands)
