"""Independent realtime runs of one frame: the points built once, then one splat per seed.

Run k of ``runs`` uses seed ``seed + k``; everything else is shared, so the runs differ only by the random choices
(jitter, russian roulette, lens samples) and their spread is the approximation's noise (:mod:`comparisons`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from shared_scene.identity import identity
from shared_scene.imageio import exr_plane, stage_prefix
from shared_scene.scene import Scene

from .frame.shading import direct_light
from .frame.shadows import spot_visibilities
from .gbuffer import GBuffer
from .lod import ModelPoints, build_lods
from .settings import FrameSettings
from .splat import SplatScene, splat


@dataclass(frozen=True)
class Frames:
    """``runs`` gbuffers of one frame, each run's light layers (``radiance`` and ``direct.light_<i>``, (H, W, 3);
    none with lighting off) and what ``frame.json`` records of them (:func:`frame_meta`)."""

    runs: list[GBuffer]
    meta: dict
    source: str = "the realtime frames"  # where they are from, for messages (a folder once read back)
    layers: list[dict[str, np.ndarray]] = field(default_factory=list)

    def channels(self) -> list[dict[str, np.ndarray]]:
        """Each run's EXR planes: the gbuffer's, then ``R G B`` (radiance) and ``direct.light_<i>.R …``."""
        out = []
        for k, gb in enumerate(self.runs):
            planes = gb.channels()
            for name, image in (self.layers[k] if self.layers else {}).items():
                planes.update({f"{stage_prefix(name)}{c}": exr_plane(image[..., i]) for i, c in enumerate("RGB")})
            out.append(planes)
        return out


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
    layers = (
        [lit(gb, points, scene, settings, seed + k, frame) for k, gb in enumerate(gbuffers)]
        if settings.lighting
        else []
    )
    return Frames(gbuffers, frame_meta(scene, points, settings, seed, runs, frame), layers=layers)


def lit(gbuffer: GBuffer, points: SplatScene, scene: Scene, settings: FrameSettings, seed: int, frame: int) -> dict:
    """The light layers of one run: the deferred direct light, each spot's visibility from its shadow map (with
    shadows on)."""
    visibility = spot_visibilities(gbuffer, points, scene, settings, seed, frame) if settings.shadows else {}
    return direct_light(gbuffer, scene, visibility)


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
