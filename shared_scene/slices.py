"""Axis-aligned slices of a model's field through the centre of its bounds, for inspection.

The picture: outside, grey bands every 4 voxels whose brightness falls with distance; inside, the field's
albedo (display-encoded) darkened with depth; the zero level set drawn in black, one pixel wide.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .field import EditTable, evaluate_points
from .imageio import linear_to_srgb
from .scene import Model

PLANES = {"xy": (0, 1, 2), "xz": (0, 2, 1), "zy": (2, 1, 0)}  # (horizontal axis, vertical axis, normal axis)


@dataclass(frozen=True)
class FieldSlice:
    plane: str
    distance: np.ndarray  # (H, W), metres
    albedo: np.ndarray  # (H, W, 3), linear
    pixel_size: float  # metres per pixel


def field_slice(table: EditTable, model: Model, plane: str, size: int = 256) -> FieldSlice:
    """Sample the field on ``plane`` through the centre of the model's bounds; the longer side gets ``size`` px."""
    u, v, w = PLANES[plane]
    lo, hi = model.bounds()
    pad = 0.05 * (hi - lo)
    lo, hi = lo - pad, hi + pad
    pixel = max(hi[u] - lo[u], hi[v] - lo[v]) / size
    width, height = (max(1, round((hi[a] - lo[a]) / pixel)) for a in (u, v))
    pts = np.zeros((height, width, 3))
    pts[..., u] = lo[u] + (np.arange(width) + 0.5)[None, :] * pixel
    pts[..., v] = hi[v] - (np.arange(height) + 0.5)[:, None] * pixel  # image rows go down
    pts[..., w] = 0.5 * (lo[w] + hi[w])
    d, albedo, _ = evaluate_points(table, pts.reshape(-1, 3))
    return FieldSlice(plane, d.reshape(height, width), albedo.reshape(height, width, 3), float(pixel))


def slice_image(s: FieldSlice, voxel: float) -> np.ndarray:
    """Render a :class:`FieldSlice` as a display image (H, W, 3) in [0, 1]; ``voxel`` sets the band spacing."""
    d = s.distance
    bands = 0.75 + 0.15 * np.cos(2 * np.pi * d / (4 * voxel))
    outside = (bands * np.exp(-np.maximum(d, 0) / (40 * voxel)))[..., None] * np.array([0.85, 0.88, 0.92])
    inside = linear_to_srgb(s.albedo) * (0.55 + 0.45 * np.exp(d / (20 * voxel)))[..., None]
    img = np.where((d < 0)[..., None], inside, outside)
    sign = d < 0
    edge = np.zeros_like(sign)
    edge[:, 1:] |= sign[:, 1:] != sign[:, :-1]
    edge[1:, :] |= sign[1:, :] != sign[:-1, :]
    img[edge] = 0.0
    return img
