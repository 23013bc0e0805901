"""Ground-truth radiance with its own noise: K independent seeds give the mean and the variance of that mean.

For seeds k = 1..K with images X_k: ``mean = Σ X_k / K`` and ``variance = Σ (X_k - mean)² / (K (K - 1))``, the
unbiased estimate of the mean's variance per pixel and channel: the reference's noise floor.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import mitsuba as mi
import numpy as np

from shared_scene.errors import ClaybenchError, ClaybenchWarning, DamagedEntry
from shared_scene.field import EditTable, evaluate
from shared_scene.field.sizing import MESHER_BYTES_PER_BLOCK, estimated_blocks, require_memory
from shared_scene.scene import Model, Scene

from .mesh import exact_samples, mesh_error, surface_nets
from .mesh_cache import cache_path, read_ply, write_ply
from .translate import Isolate, ModelMesh, mitsuba_scene

MESH_RESOLUTION_FACTOR = 2  # ground-truth meshes are this much finer than the model's own sampling
ERROR_SAMPLE_FACES = 200_000  # faces sampled to measure a mesh's geometric error
MAX_WAVEFRONT = 1 << 24  # paths per mi.render call: Mitsuba holds all w·h·spp of them in memory at once


@dataclass(frozen=True)
class Reference:
    mean: np.ndarray  # (H, W, 3) linear radiance
    variance: np.ndarray  # (H, W, 3) variance of the mean
    spp: int
    seeds: int


def model_mesh(
    model: Model, factor: float = MESH_RESOLUTION_FACTOR, cache: bool = True, memory_cap: int | None = None
) -> ModelMesh:
    """The model's dual-contoured mesh (:func:`offline.mesh.surface_nets`) at ``factor`` × its resolution (at least 8
    voxels), with the exact material at the vertices.

    Read from the PLY cache when present (``cache``); otherwise the memory is estimated first (a coarse
    evaluation) and a job over ``memory_cap`` bytes (default: the memory available now) is refused before it
    starts.
    """
    resolution = max(8, round(factor * model.sampled_resolution()))
    path = cache_path(model, resolution)
    if cache and path.is_file():
        try:
            return read_ply(path)
        except DamagedEntry as exc:
            warnings.warn(f"{path}: damaged cache entry, {exc}; rebuilding it", ClaybenchWarning, stacklevel=2)
    table = EditTable.of(model.edits)
    blocks = estimated_blocks(model, resolution, table)
    what, advice = f"meshing model {model.name!r} at {resolution}^3", "lower the model's resolution or --mesh-factor"
    require_memory(what, blocks * MESHER_BYTES_PER_BLOCK, memory_cap, advice)
    field, _ = evaluate(model, resolution, table=table)
    mesh = surface_nets(field, table)
    if len(mesh.faces) == 0:
        raise ClaybenchError(f"model {model.name!r}: no surface at resolution {resolution}; nothing to render")
    _, albedo, roughness = exact_samples(field, table, mesh.vertices)[0]
    result = ModelMesh(mesh, albedo, roughness, mesh_error(field, table, mesh, max_faces=ERROR_SAMPLE_FACES))
    if cache:
        write_ply(path, result)
    return result


def render(
    scene: Scene,
    folder: Path,
    spp: int,
    seeds: int,
    max_depth: int = 8,
    isolate: Isolate = Isolate(),
    meshes: dict[str, ModelMesh] | None = None,
    less_depth: int | None = None,
) -> Reference:
    """Path-traced radiance of ``scene`` over ``seeds`` independent seeds of ``spp`` samples each; with
    ``less_depth``, each seed's image less the same seed's at that depth: the light of the paths longer than
    ``less_depth`` and at most ``max_depth`` (the same seed draws the same numbers along the shared part of each
    path, so the difference is that light sample by sample, and its spread over the seeds is its variance)."""
    if seeds < 2:
        raise ValueError("seeds: at least 2 are needed to estimate the reference's own variance")
    meshes = meshes or {m.name: model_mesh(m) for m in scene.models}
    mi_scene = mitsuba_scene(scene, folder, meshes, spp, max_depth=max_depth, isolate=isolate)
    images = [render_seed(mi_scene, spp, k) for k in range(seeds)]
    if less_depth is not None:
        shorter = mitsuba_scene(scene, folder, meshes, spp, max_depth=less_depth, isolate=isolate)
        images = [image - render_seed(shorter, spp, k) for k, image in enumerate(images)]
    return mean_and_variance(images, spp)


def spp_passes(pixels: int, spp: int) -> list[int]:
    """``spp`` split into near-equal passes of at most :data:`MAX_WAVEFRONT` paths over ``pixels`` pixels."""
    count = min(spp, -(-pixels * spp // MAX_WAVEFRONT))
    return [spp // count + (j < spp % count) for j in range(count)]


def render_seed(mi_scene: mi.Scene, spp: int, seed: int) -> np.ndarray:
    """One independent image of ``spp`` samples per pixel, rendered in :func:`spp_passes`; pass j of P uses Mitsuba's
    seed ``seed·P + j``, so different ``seed`` values never share a pass, and the passes' spp-weighted mean is the
    image (a pixel's mean of all its samples)."""
    w, h = mi_scene.sensors()[0].film().crop_size()
    passes = spp_passes(int(w) * int(h), spp)
    total = sum(
        n * np.asarray(mi.render(mi_scene, spp=n, seed=seed * len(passes) + j), dtype=np.float64)
        for j, n in enumerate(passes)
    )
    return total / spp


def mean_and_variance(images: list[np.ndarray], spp: int) -> Reference:
    """The mean of K independent images and the unbiased variance of that mean (module docstring)."""
    stack = np.stack(images)
    k = len(stack)
    mean = stack.mean(0)
    return Reference(mean, ((stack - mean) ** 2).sum(0) / (k * (k - 1)), spp, k)
