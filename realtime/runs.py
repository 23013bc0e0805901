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


def frame_meta(scene: Scene, models: dict[str, ModelPoints], settings: SplatSettings, seed: int, runs: int, frame: int):
    """What ``frame.json`` records: the frame, its seeds and settings, and each instance's level-0 voxel size in
    world units (the model's voxel times the instance's scale), the unit of depth errors."""
    return {
        "resolution": list(scene.camera.resolution),
        "frame": frame,
        "seeds": [seed + k for k in range(runs)],
        "settings": dataclasses.asdict(settings),
        "instance_voxel": [models[i.model].levels[0].voxel_size * i.scale for i in scene.instances],
    }
