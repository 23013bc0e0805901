"""The seeds of a loose model (:mod:`shared_scene.splat_style`), defined once for the realtime splatter
(:mod:`realtime.loose`) and the ground truth of the same splats.

Surface points: one per dual voxel of the model's sparse field that the surface crosses, as the realtime point
clouds place theirs (:mod:`shared_scene.field.surface_points`). Seeds: of the points in each cell of a grid of
``spacing`` voxels laid from the model's origin, the one nearest the cell's centre, so the same seeds come back at
every frame of a model that does not change. Each seed hashes its index (a 32-bit integer hash, the same on every
machine) into its size ``size · (1 + j_s (2u - 1))``, tint ``1 + j_t (2u - 1)`` per channel and rotation 2πu; each
inner layer adds a copy of every seed ``inset`` voxels inside along its normal, its albedo times the layer's tint,
its size times the layer's.
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import numpy as np

from .field.dual_grid import active_cells
from .field.sparse import SparseField
from .field.surface_points import surface_points
from .splat_style import LooseStyle, SplatLayer


@dataclass(frozen=True)
class Seeds:
    """A loose model's seeds in model space (NumPy, one row per seed, the outer layer first, then each inner one)."""

    position: np.ndarray  # (n, 3)
    normal: np.ndarray  # (n, 3) unit
    albedo: np.ndarray  # (n, 3) linear, tinted
    roughness: np.ndarray  # (n,)
    size: np.ndarray  # (n,) metres (model space): the splat's side
    angle: np.ndarray  # (n,) radians: the brush's rotation about its normal (or the view axis)
    layer: np.ndarray  # (n,) int: 0 the outer layer
    axis_u: np.ndarray  # (n, 3) unit, model space: the splat's u axis along the surface (tangent_axes)
    axis_v: np.ndarray  # (n, 3) unit: its v axis, n × u

    @property
    def count(self) -> int:
        return len(self.size)


def hash_unit(index: np.ndarray, salt: int) -> np.ndarray:
    """A uniform number in [0, 1) per integer ``index``: lowbias32 of ``index · 0x9E3779B1 + salt`` (mod 2³²)."""
    x = (index.astype(np.uint64) * np.uint64(0x9E3779B1) + np.uint64(salt)) & np.uint64(0xFFFFFFFF)
    x ^= x >> np.uint64(16)
    x = (x * np.uint64(0x7FEB352D)) & np.uint64(0xFFFFFFFF)
    x ^= x >> np.uint64(15)
    x = (x * np.uint64(0x846CA68B)) & np.uint64(0xFFFFFFFF)
    x ^= x >> np.uint64(16)
    return x.astype(np.float64) / 2.0**32


def surface_positions(field: SparseField) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(position, normal, albedo, roughness) of one point per crossed dual voxel (module docstring), NumPy."""
    b, c = active_cells(field)
    if dr.width(b) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
    position, normal, albedo, roughness, _ = surface_points(field, b, c)

    def rows(v):
        return np.stack([x.numpy() for x in v], -1).astype(np.float64)

    return rows(position), rows(normal), rows(albedo), roughness.numpy().astype(np.float64)


def turned(t1: np.ndarray, t2: np.ndarray, angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The frame (t1, t2) turned by ``angle`` about its normal: ``(cos a t1 + sin a t2, cos a t2 - sin a t1)``."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    return c * t1 + s * t2, c * t2 - s * t1


def tangent_axes(normal: np.ndarray, angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A splat's axes along the surface: ``t1 = normalise(h × n)`` (h = x, or y where n is near x), ``t2 = n × t1``,
    :func:`turned` by its angle, in the model's space (an instance turns them with its rotation)."""
    helper = np.where((np.abs(normal[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    t1 = np.cross(helper, normal)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return turned(t1, np.cross(normal, t1), angle)


def stratified(position: np.ndarray, cell: float) -> np.ndarray:
    """Indices of the points nearest the centre of each occupied cell of a grid of side ``cell`` from the origin,
    in cell order."""
    if not len(position):
        return np.zeros(0, dtype=np.int64)
    grid = np.floor(position / cell).astype(np.int64)
    distance = np.linalg.norm(position - (grid + 0.5) * cell, axis=1)
    order = np.lexsort((distance, grid[:, 2], grid[:, 1], grid[:, 0]))
    g = grid[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = np.any(g[1:] != g[:-1], axis=1)
    return order[first]


def seeds_of(field: SparseField, style: LooseStyle) -> Seeds:
    """The seeds of a model sampled as ``field`` (its level 0) under ``style`` (module docstring)."""
    position, normal, albedo, roughness = surface_positions(field)
    picked = stratified(position, style.spacing * field.voxel_size)
    parts = []
    for k, layer in enumerate((SplatLayer(inset=0.0), *style.layers)):
        index = np.arange(len(picked), dtype=np.int64) + k * len(picked)
        tint = 1.0 + style.tint_jitter * (2.0 * np.stack([hash_unit(index, 3 * c + 1) for c in range(3)], -1) - 1.0)
        size = style.size * layer.size * (1.0 + style.size_jitter * (2.0 * hash_unit(index, 7) - 1.0))
        parts.append(
            (
                position[picked] - layer.inset * field.voxel_size * normal[picked],
                normal[picked],
                albedo[picked] * np.asarray(layer.tint) * tint,
                roughness[picked],
                size,
                2.0 * np.pi * hash_unit(index, 11),
                np.full(len(picked), k),
            )
        )
    columns = [np.concatenate(column) for column in zip(*parts, strict=True)]
    return Seeds(*columns, *tangent_axes(columns[1], columns[5]))
