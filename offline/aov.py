"""Per-pixel geometry references and ambient occlusion at the camera rays' hits (traced by
:mod:`offline.one_bounce`).

AOVs: view-space depth (along the camera's forward axis), shading normal, albedo and roughness (the mesh's
per-vertex attributes) and coverage, each averaged over the pixel's hits (coverage: the fraction of its rays that
hit). Ambient occlusion at a point with normal n: ``AO = 1 - E[V]`` where V = 1 when a cosine-distributed ray from
the point hits geometry within ``max_distance``.
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from shared_scene.camera import CameraFrame

from .render import mean_and_variance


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


def aov_fields(si, hit, frame: CameraFrame):
    """Per ray: view depth along ``frame``'s forward axis, shading normal, albedo and roughness at the hit ``si``
    (meaningful where ``hit``)."""
    depth = dr.dot(si.p - mi.Point3f(*map(float, frame.position)), mi.Vector3f(*map(float, frame.forward)))
    albedo = si.shape.eval_attribute_3("vertex_albedo", si, hit)
    rough = si.shape.eval_attribute_1("vertex_roughness", si, hit)
    return depth, si.sh_frame.n, albedo, rough


def ao_ray(mi_scene: mi.Scene, p, n, u, max_distance: float):
    """The cosine-distributed ray about ``n`` from ``p`` (offset along n) with square sample ``u``, reaching
    ``max_distance``."""
    d = mi.Frame3f(n).to_world(mi.warp.square_to_cosine_hemisphere(u))
    lo, hi = mi_scene.bbox().min, mi_scene.bbox().max
    offset = 1e-4 * max(1.0, *(abs(float(v)) for v in (*lo, *hi)))
    ray = mi.Ray3f(p + offset * n, d)
    ray.maxt = mi.Float(max_distance)
    return ray


def occluded(mi_scene: mi.Scene, p, n, u, max_distance: float, active):
    """Whether the AO ray (:func:`ao_ray`) hits geometry within ``max_distance``."""
    return mi_scene.ray_test(ao_ray(mi_scene, p, n, u, max_distance), mi.Bool(active))


def ambient_occlusion(
    mi_scene: mi.Scene, points: np.ndarray, normals: np.ndarray, samples: int, max_distance: float, seed: int = 0
) -> np.ndarray:
    """AO at each point: the unoccluded fraction of ``samples`` cosine-distributed rays (see the module docstring)."""
    rng = np.random.default_rng(seed)
    n = np.repeat(normals, samples, axis=0)
    p = np.repeat(points, samples, axis=0)
    u = rng.random((len(p), 2))
    blocked = occluded(
        mi_scene, mi.Point3f(*_columns(p)), mi.Vector3f(*_columns(n)), mi.Point2f(*_columns(u)), max_distance, True
    )
    return 1.0 - np.asarray(blocked).reshape(len(points), samples).mean(-1)


def _columns(a: np.ndarray) -> list:
    return [mi.Float(np.ascontiguousarray(c, dtype=np.float32)) for c in a.T]
