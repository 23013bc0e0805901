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

from .frame.fog import Medium, fog_layer
from .frame.shading import direct_light
from .frame.shadows import light_maps, visibilities, visibility_planes
from .gbuffer import GBuffer
from .lod import ModelPoints, build_lods
from .settings import FrameSettings
from .splat import SplatScene, splat
from .stage_times import StageTimes

VISIBILITY = "V.light_"  # EXR plane of a light's visibility: V.light_<i>


@dataclass(frozen=True)
class Frames:
    """``runs`` gbuffers of one frame, each run's light layers (``radiance``, ``direct.light_<i>`` and, in fog,
    ``fog``, (H, W, 3); none with lighting off) and what ``frame.json`` records of them (:func:`frame_meta`, and
    ``timing_ms``: per run, the milliseconds of each stage, :mod:`realtime.stage_times`; the first run's include
    kernel compilation)."""

    runs: list[GBuffer]
    meta: dict
    source: str = "the realtime frames"  # where they are from, for messages (a folder once read back)
    layers: list[dict[str, np.ndarray]] = field(default_factory=list)
    visibility: list[dict[int, np.ndarray]] = field(default_factory=list)  # per run: light index -> (H, W) in [0, 1]

    def channels(self) -> list[dict[str, np.ndarray]]:
        """Each run's EXR planes: the gbuffer's, then ``R G B`` (radiance), ``direct.light_<i>.R …`` and each
        shadowed light's visibility ``V.light_<i>``."""
        out = []
        for k, gb in enumerate(self.runs):
            planes = gb.channels()
            for name, image in (self.layers[k] if self.layers else {}).items():
                planes.update({f"{stage_prefix(name)}{c}": exr_plane(image[..., i]) for i, c in enumerate("RGB")})
            for light, v in (self.visibility[k] if self.visibility else {}).items():
                planes[f"{VISIBILITY}{light}"] = exr_plane(v)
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
    from ``scene`` when not given), and with lighting on each run's deferred direct light, every light's visibility
    from its shadow maps (with shadows on)."""
    if points is None:
        points = SplatScene.of(build_points(scene))
    medium = Medium.of(scene, frame * settings.frame_dt) if settings.lighting and settings.fog else None
    gbuffers, layers, seen, timing = [], [], [], []
    for k in range(runs):
        times = StageTimes()
        with times("splat"):
            gbuffers.append(splat(points, scene, settings, seed + k, frame))
        if settings.lighting:
            gb = gbuffers[-1]
            maps = light_maps(points, scene, settings, seed + k, frame, times) if settings.shadows else {}
            visibility = visibilities(gb, maps, settings, seed + k, frame, times)
            with times("shading"):
                layers.append(direct_light(gb, scene, visibility, medium))
            if medium is not None:
                with times("fog"):
                    layers[-1]["fog"] = fog_layer(gb, scene, medium, settings, maps, seed + k, frame)
                    layers[-1]["radiance"] = layers[-1]["radiance"] + layers[-1]["fog"]
            planes = {}
            if visibility:
                with times("shadow.planes"):
                    planes = visibility_planes(visibility, gb.coverage)
            seen.append(planes)
        timing.append(times.ms)
    meta = frame_meta(scene, points, settings, seed, runs, frame)
    return Frames(gbuffers, {**meta, "timing_ms": timing}, layers=layers, visibility=seen if any(seen) else [])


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
