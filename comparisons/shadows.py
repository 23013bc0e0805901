"""Shadow scores: each light's shadow-map visibility against exact visibility at the same points.

At every covered pixel of a run, the point p the frame shaded (the pixel's ray, through its centre less the run's
jitter, at the gbuffer's depth: :mod:`realtime.splat.resolve`, rebuilt from what the EXR stores so a frame in memory
and one read back score the same) is lifted along its normal by ``LIFT`` voxels of the level drawn there (the larger
of the instance's level-0 voxel and the pixel's footprint at its depth times the frame's ``spacing``: the LOD rule
of :mod:`realtime.splat` draws voxels about that size, and its points lie within a voxel of the surface), and a ray
is marched through the exact field towards the light (:func:`shared_scene.trace.occluded`): to a spot's or point
light's position, or against a sun's direction to infinity. V_exact = 1 when nothing lies on it.
Per light, over the covered pixels of all runs: ``disagree`` = P(V ≠ V_exact), ``leak`` = P(V = 1, V_exact = 0)
(light where the exact field casts shadow), ``over`` = P(V = 0, V_exact = 1) (shadow where it is lit), and the
signed ``bias`` = leak − over. Visibility is binary today, so disagree = leak + over.
"""

from __future__ import annotations

import numpy as np

from realtime import Frames
from realtime.sampling import frame_jitter
from shared_scene.camera import CameraFrame
from shared_scene.layers import light_key
from shared_scene.scene import Scene
from shared_scene.trace import occluded

LIFT = 1.5  # voxels of the drawn level along the normal, off the splatted surface before the exact march


def shaded_points(depth: np.ndarray, scene: Scene, jitter: tuple[float, float]) -> np.ndarray:
    """(H, W, 3) world points at view depth ``depth`` (H, W) on the rays through the pixel centres less ``jitter``."""
    frame = CameraFrame.of(scene.camera)
    h, w = depth.shape
    ys, xs = np.divmod(np.arange(w * h), w)
    origin, d = frame.pinhole_ray(xs + 0.5 - jitter[0], ys + 0.5 - jitter[1])
    t = depth.ravel().astype(np.float64) / (d @ frame.forward)
    return (origin + t[:, None] * d).reshape(h, w, 3)


def exact_lit(frames: Frames, scene: Scene) -> list[dict[int, np.ndarray]]:
    """Per run, {light index: V_exact at the run's covered pixels (bool, in row-major order)} for every light the
    run shadowed (module docstring)."""
    meta = frames.meta
    voxel = np.asarray(meta["instance_voxel"], dtype=np.float64)
    camera = CameraFrame.of(scene.camera)
    pixel = 2.0 * camera.tan_half_fov / camera.height  # a pixel's size at unit depth
    out = []
    for gb, seen, seed in zip(frames.runs, frames.visibility, meta["seeds"], strict=True):
        covered = gb.coverage
        jitter = frame_jitter(seed, meta["frame"]) if meta["settings"]["jitter"] else (0.0, 0.0)
        p = shaded_points(gb.depth, scene, jitter)[covered]
        footprint = gb.depth[covered] * pixel * meta["settings"]["spacing"]
        drawn = np.maximum(voxel[gb.instance[covered].astype(np.int64)], footprint)
        lifted = p + (LIFT * drawn)[:, None] * gb.normal[covered]
        run = {}
        for k in seen:
            d, length = scene.lights[k].rays(lifted)
            run[k] = ~occluded(scene, lifted, np.ascontiguousarray(d), length)
        out.append(run)
    return out


def shadow_scores(frames: Frames, scene: Scene, exact: list[dict[int, np.ndarray]] | None = None) -> dict:
    """{``light_<i>``: {pixels, disagree, leak, over, bias}} for every light the frames shadowed (module
    docstring); empty when they carry no visibility. ``exact``: :func:`exact_lit` of the same gbuffers, when
    already traced (frames that differ in their shadow maps alone share it)."""
    if not frames.visibility:
        return {}
    exact = exact if exact is not None else exact_lit(frames, scene)
    counts: dict[int, np.ndarray] = {}  # light -> [pixels, leak, over]
    for gb, seen, lit_exactly in zip(frames.runs, frames.visibility, exact, strict=True):
        covered = gb.coverage
        for k, v in seen.items():
            lit = v[covered] > 0.5
            row = np.array([covered.sum(), (lit & ~lit_exactly[k]).sum(), (~lit & lit_exactly[k]).sum()], dtype=float)
            counts[k] = counts.get(k, 0.0) + row
    out = {}
    for k, (pixels, leak, over) in sorted(counts.items()):
        leak, over = leak / max(pixels, 1.0), over / max(pixels, 1.0)
        out[light_key(k)] = {
            "pixels": int(pixels), "disagree": leak + over, "leak": leak, "over": over, "bias": leak - over,
        }  # fmt: skip
    return out
