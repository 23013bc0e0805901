"""Exact sphere tracing of a scene's field at pixel centres: the independent reference for realtime geometry.

Each instance's ray is taken to model space (``o' = R₀ᵀ (o - T) / s``, ``d' = R₀ᵀ d``; a model distance ``t'`` is
``s t'`` in the world) and marched ``t' ← t' + max(f(o' + t' d'), ε)``. Every edit distance is exact or a
1-Lipschitz under-estimate, so the march never passes the surface; it stops where ``f < ε``. The hit is the
nearest over instances, with the field's albedo and roughness there. Normals are central differences of the exact
field (step 10⁻³ × the model's size), rotated to the world. The pose is the instance's at ``time`` (default 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from .backend import array_module
from .camera import CameraFrame
from .field import EditTable, device_points, evaluate_points, fold
from .motion import instance_pose
from .scene import Scene

_m = array_module()
Float, UInt32, Array3f = _m.Float, _m.UInt32, _m.Array3f

MAX_STEPS = 512
EPSILON = 1e-5  # of the model's size: a ray this close to the zero set has hit it


@dataclass(frozen=True)
class Trace:
    depth: np.ndarray  # (H, W) view depth of the nearest hit, 0 where none
    normal: np.ndarray  # (H, W, 3) world normal of the exact field there
    albedo: np.ndarray  # (H, W, 3) the exact field's albedo at the hit
    roughness: np.ndarray  # (H, W)
    instance: np.ndarray  # (H, W) int, -1 where none
    hit: np.ndarray  # (H, W) bool


def _march(table: EditTable, origin: np.ndarray, direction: np.ndarray, eps: float, t_max: float) -> np.ndarray:
    """Model-space hit distances along unit rays (inf where none within ``t_max``)."""
    o, d = device_points(origin), device_points(direction)
    t = dr.zeros(Float, len(origin))
    done = dr.zeros(_m.Bool, len(origin))

    def body(t, done):
        f = fold(table, o + d * t).distance
        hit = f < eps
        done |= hit | (t > t_max)
        t = dr.select(done, t, t + dr.maximum(f, eps))
        return t, done

    i = UInt32(0)
    i, t, done = dr.while_loop(
        (i, t, done), lambda i, t, done: (i < MAX_STEPS) & ~done, lambda i, t, done: (i + 1, *body(t, done))
    )
    tn = t.numpy().astype(np.float64)
    return np.where(tn <= t_max, tn, np.inf)


def _gradient(table: EditTable, points: np.ndarray, step: float) -> np.ndarray:
    offsets = np.concatenate([np.eye(3), -np.eye(3)]) * step
    probe = (points[None] + offsets[:, None]).reshape(-1, 3)
    f = fold(table, device_points(probe)).distance.numpy().reshape(6, -1)
    g = (f[:3] - f[3:]).T
    return g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-30)


def sphere_trace(scene: Scene, time: float = 0.0) -> Trace:
    """The exact field's first hit through every pixel centre of ``scene.camera`` (module docstring)."""
    frame = CameraFrame.of(scene.camera)
    w, h = scene.camera.resolution
    ys, xs = np.divmod(np.arange(w * h), w)
    origin, direction = frame.pinhole_ray(xs + 0.5, ys + 0.5)
    best = np.full(w * h, np.inf)
    normal, albedo, roughness = np.zeros((w * h, 3)), np.zeros((w * h, 3)), np.zeros(w * h)
    instance = np.full(w * h, -1)
    for i, (table, size, pose, o, d) in enumerate(_model_rays(scene, origin, direction, time)):
        t_model = _march(table, o, d, EPSILON * size, t_max=1e3 * size)
        t_world = t_model * pose.scale
        closer = t_world < best
        if closer.any():
            p = o[closer] + d[closer] * t_model[closer, None]
            normal[closer] = _gradient(table, p, 1e-3 * size) @ pose.rotation.T
            _, albedo[closer], roughness[closer] = evaluate_points(table, p)
            best[closer], instance[closer] = t_world[closer], i
    hit = np.isfinite(best)
    depth = np.where(hit, best, 0.0) * (direction @ frame.forward)
    return Trace(
        depth.reshape(h, w),
        normal.reshape(h, w, 3),
        albedo.reshape(h, w, 3),
        roughness.reshape(h, w),
        instance.reshape(h, w),
        hit.reshape(h, w),
    )


def occluded(scene: Scene, origins: np.ndarray, directions: np.ndarray, lengths: np.ndarray, time: float = 0.0):
    """Whether the exact field of any instance lies on each segment ``origins + t directions``, 0 < t < ``lengths``
    (world units, unit directions; ``inf`` for rays to infinity): the march of the module docstring, per instance,
    in model space."""
    blocked = np.zeros(len(origins), dtype=bool)
    for table, size, pose, o, d in _model_rays(scene, origins, directions, time):
        reach = np.minimum(lengths / pose.scale, 1e3 * size)
        t = _march(table, o, d, EPSILON * size, t_max=float(np.max(reach, initial=0.0)))
        blocked |= t < reach
    return blocked


def _model_rays(scene: Scene, origins: np.ndarray, directions: np.ndarray, time: float):
    """Per instance, in order: its model's edit table (built once per model), the model's size, the instance's pose
    at ``time`` and the world rays in its model space (module docstring)."""
    tables = {}
    for inst in scene.instances:
        model = scene.model(inst.model)
        if model.name not in tables:
            tables[model.name] = EditTable.of(model.edits)
        lo, hi = model.bounds()
        pose = instance_pose(inst, time)
        o = (origins - pose.translation) @ pose.rotation / pose.scale
        yield tables[model.name], float(np.max(hi - lo)), pose, o, directions @ pose.rotation
