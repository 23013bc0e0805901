"""The ground truth of a loose model: the same splats as geometry. Each seed (:mod:`shared_scene.splat_seeds`, the
realtime splatter's own) is one square of its size, centred on it, its axes those the realtime splatter draws
(:func:`splat_axes`: the tangent plane of the seed's normal, or the view plane of the reference's camera for
``orient = camera``, turned by the seed's angle), its texture coordinates (u, v) ∈ [0, 1]² running along them as the
mini clouds' samples do, the seed's normal at its four vertices (the shading normal, as the realtime gbuffer takes
it) and the seed's albedo and roughness. Its opacity is the brush's alpha as a bitmap of :data:`TEXELS`² texels at
their centres (:func:`brush_bitmap`): Mitsuba's ``mask`` over the project's BSDF for the radiance, and the
one-bounce pass's own lookups (:mod:`offline.opacity`)."""

from __future__ import annotations

import mitsuba as mi
import numpy as np

from shared_scene.camera import CameraFrame
from shared_scene.field import evaluate
from shared_scene.scene import Camera, Model
from shared_scene.splat_seeds import Seeds, seeds_of, turned
from shared_scene.splat_style import BRUSHES, brush_alpha

from .mesh import Mesh
from .variant import mitsuba_variant

TEXELS = 256  # per side of a brush's opacity bitmap


def model_seeds(model: Model) -> Seeds:
    """The seeds of a loose model, from its level-0 field (the model's own sampling), as the realtime build takes
    them."""
    field, _ = evaluate(model)
    return seeds_of(field, model.style)


def splat_axes(seeds: Seeds, camera: Camera, facing: bool) -> tuple[np.ndarray, np.ndarray]:
    """Each seed's two half-side axes, as :func:`realtime.loose.kernel.splat_axes` forms them: its axes along the
    surface (model space), or for ``facing`` the camera's right and up turned by its angle. Those are world axes
    placed in the model's space, so they face the camera for an instance that is not rotated; a rotated instance
    turns its squares with it, where the realtime's keep facing the camera."""
    u, v = seeds.axis_u, seeds.axis_v
    if facing:
        frame = CameraFrame.of(camera)
        right, up = (np.broadcast_to(np.asarray(a, dtype=np.float64), u.shape) for a in (frame.right, frame.up))
        u, v = turned(right, up, seeds.angle)
    half = 0.5 * seeds.size[:, None]
    return u * half, v * half


def splat_mesh(model: Model, camera: Camera):
    """The loose model's splats as one mesh of squares (module docstring): (Mesh, per-vertex albedo, roughness,
    normal, uv)."""
    seeds = model_seeds(model)
    u, v = splat_axes(seeds, camera, model.style.orient == "camera")
    corners = [(-1, -1, 0.0, 0.0), (1, -1, 1.0, 0.0), (1, 1, 1.0, 1.0), (-1, 1, 0.0, 1.0)]
    vertices = np.stack([seeds.position + a * u + b * v for a, b, _, _ in corners], 1).reshape(-1, 3)
    uv = np.tile(np.array([(s, t) for _, _, s, t in corners]), (seeds.count, 1))
    first = 4 * np.arange(seeds.count, dtype=np.uint32)[:, None]
    faces = np.concatenate([first + [0, 1, 2], first + [0, 2, 3]], 1).reshape(-1, 3)
    repeat = np.repeat
    mesh = Mesh(vertices, faces.astype(np.uint32), np.zeros(len(vertices), np.int64), np.zeros(len(vertices), bool))
    return mesh, repeat(seeds.albedo, 4, 0), repeat(seeds.roughness, 4), repeat(seeds.normal, 4, 0), uv, seeds


def brush_bitmap(brush: str) -> dict:
    """The brush's alpha at the centres of :data:`TEXELS`² texels, row v (v = 0 the first), as a ``load_dict``
    bitmap texture (linear, clamped at the edges)."""
    mitsuba_variant()
    t = (np.arange(TEXELS) + 0.5) / TEXELS
    u, v = np.meshgrid(t, t)
    alpha = brush_alpha(brush, u, v).astype(np.float32)[..., None]
    return {"type": "bitmap", "bitmap": mi.Bitmap(alpha), "raw": True, "wrap_mode": "clamp"}


def brush_index(brush: str) -> int:
    """The ``face_brush`` attribute of a brush's splats: 1 + its index in BRUSHES (0: an opaque surface)."""
    return 1 + BRUSHES.index(brush)
