"""Independent realtime runs of one frame: the points built once, then one splat per seed.

Run k of ``runs`` uses seed ``seed + k``; everything else is shared, so the runs differ only by the random choices
(jitter, russian roulette, lens samples) and their spread is the approximation's noise (:mod:`comparisons`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared_scene.identity import identity
from shared_scene.scene import Scene

from .gbuffer import GBuffer
from .lod import ModelPoints, build_lods
from .settings import FrameSettings
from .splat import SplatScene, splat


@dataclass(frozen=True)
class Frames:
    """``runs`` gbuffers of one frame and what ``frame.json`` records of them (:func:`frame_meta`)."""

    runs: list[GBuffer]
    meta: dict
    source: str = "the realtime frames"  # where they are from, for messages (a folder once read back)

    def channels(self) -> list[dict[str, np.ndarray]]:
        """Each run's EXR planes."""
        return [gb.channels() for gb in self.runs]


def build_points(scene: Scene) -> dict[str, ModelPoints]:
    """Every model's LOD point clouds."""
    return {m.name: build_lods(m) for m in scene.models}


def render_frames(
    scene: Scene,
    settings: FrameSettings = FrameSettings(),
    runs: int = 1,
    seed: int = 0,
    frame: int = 0,
    points: SplatScene | None = None,
) -> Frames:
    """``runs`` gbuffers of frame ``frame``, seeds ``seed`` … ``seed + runs - 1``, splatted from ``points`` (built
    from ``scene`` when not given)."""
    if points is None:
        points = SplatScene.of(build_points(scene))
    gbuffers = [splat(points, scene, settings, seed + k, frame) for k in range(runs)]
    return Frames(gbuffers, frame_meta(scene, points, settings, seed, runs, frame))


def instance_voxels(scene: Scene, points: SplatScene) -> list[float]:
    """Each instance's level-0 voxel size in world units (its model's voxel times its scale): the unit of depth
    errors."""
    return [points.voxel0[i.model] * i.scale for i in scene.instances]


def frame_meta(scene: Scene, points: SplatScene, settings: FrameSettings, seed: int, runs: int, frame: int) -> dict:
    """What ``frame.json`` records: the runs, the frame, its seeds and settings, :func:`instance_voxels`, and the
    identity of what was rendered (:mod:`shared_scene.identity`)."""
    return {
        "runs": runs,
        "resolution": list(scene.camera.resolution),
        "frame": frame,
        "seeds": [seed + k for k in range(runs)],
        "settings": settings.as_dict(),
        "instance_voxel": instance_voxels(scene, points),
        "identity": identity(scene, frame * settings.frame_dt),
    }
