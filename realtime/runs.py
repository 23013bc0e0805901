"""Independent realtime runs of one frame: the points built once, then one splat per seed.

Run k of ``runs`` uses seed ``seed + k``; everything else is shared, so the runs differ only by the random choices
(jitter, russian roulette, lens samples) and their spread is the approximation's noise (:mod:`comparisons`).
"""

from __future__ import annotations

import dataclasses

from shared_scene.scene import Scene

from .lod import ModelPoints, build_lods
from .splat import SplatScene, SplatSettings, splat


def build_points(scene: Scene) -> dict[str, ModelPoints]:
    """Every model's LOD point clouds."""
    return {m.name: build_lods(m) for m in scene.models}


def render_runs(points: SplatScene, scene: Scene, settings: SplatSettings, seed: int, runs: int, frame: int):
    """``runs`` gbuffers of frame ``frame``, seeds ``seed`` … ``seed + runs - 1``."""
    return [splat(points, scene, settings, seed + k, frame) for k in range(runs)]


def instance_voxels(scene: Scene, points: SplatScene) -> list[float]:
    """Each instance's level-0 voxel size in world units (its model's voxel times its scale): the unit of depth
    errors."""
    return [points.voxel0[i.model] * i.scale for i in scene.instances]


def frame_meta(scene: Scene, points: SplatScene, settings: SplatSettings, seed: int, runs: int, frame: int) -> dict:
    """What ``frame.json`` records: the frame, its seeds and settings, and :func:`instance_voxels`."""
    return {
        "resolution": list(scene.camera.resolution),
        "frame": frame,
        "seeds": [seed + k for k in range(runs)],
        "settings": dataclasses.asdict(settings),
        "instance_voxel": instance_voxels(scene, points),
    }
