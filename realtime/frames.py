"""Independent realtime runs of one frame: the points built once, then one splat per seed.

Run k of ``runs`` uses seed ``seed + k``; everything else is shared, so the runs differ only by the random choices
(jitter, russian roulette, lens samples) and their spread is the approximation's noise (:mod:`comparisons`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from shared_scene.identity import identity
from shared_scene.imageio import exr_plane, stage_prefix
from shared_scene.scene import Scene

from .frame import STAGES, Stage
from .frame.driver import run_frame
from .frame.fog import Medium
from .frame.sky import sky_of
from .frame.surface import to_numpy
from .gbuffer import GBuffer
from .lod import ModelPoints, build_lods
from .settings import FrameSettings
from .splat import SplatScene

VISIBILITY = "V.light_"  # EXR plane of a light's visibility: V.light_<i>


@dataclass(frozen=True)
class Frames:
    """``runs`` gbuffers of one frame, each run's light layers (the stages' layers, :mod:`realtime.frame`:
    ``radiance``, ``direct.light_<i>``, ``direct.environment``, ``fog`` as (H, W, 3), ``AO`` as (H, W); none with
    lighting off) and what ``frame.json`` records of them (:func:`frame_meta`, and ``timing_ms``: per run, the
    milliseconds of each stage's timers, :mod:`realtime.stage_times`; the first run's include kernel compilation)."""

    runs: list[GBuffer]
    meta: dict
    source: str = "the realtime frames"  # where they are from, for messages (a folder once read back)
    layers: list[dict[str, np.ndarray]] = field(default_factory=list)
    visibility: list[dict[int, np.ndarray]] = field(default_factory=list)  # per run: light index -> (H, W) in [0, 1]

    def channels(self) -> list[dict[str, np.ndarray]]:
        """Each run's EXR planes: the gbuffer's, then ``R G B`` (radiance), ``<layer>.R …`` of every other light
        layer, ``AO``, and each shadowed light's visibility ``V.light_<i>``."""
        out = []
        for k, gb in enumerate(self.runs):
            planes = gb.channels()
            for name, image in (self.layers[k] if self.layers else {}).items():
                if image.ndim == 2:
                    planes[name] = exr_plane(image)
                    continue
                planes.update({f"{stage_prefix(name)}{c}": exr_plane(image[..., i]) for i, c in enumerate("RGB")})
            for light, v in (self.visibility[k] if self.visibility else {}).items():
                planes[f"{VISIBILITY}{light}"] = exr_plane(v)
            out.append(planes)
        return out


def build_points(scene: Scene, bricks: bool = False, folder: Path = Path(".")) -> dict[str, ModelPoints]:
    """Every model's LOD point clouds, and with ``bricks`` their bricks (:mod:`realtime.bricks`); a loose model's
    texture is read from ``folder``."""
    return {m.name: build_lods(m, bricks=bricks, folder=folder) for m in scene.models}


def render_frames(
    scene: Scene,
    settings: FrameSettings = FrameSettings(),
    runs: int = 1,
    seed: int = 0,
    frame: int = 0,
    points: SplatScene | None = None,
    folder: Path = Path("."),
    stages: tuple[Stage, ...] = STAGES,
) -> Frames:
    """``runs`` gbuffers of frame ``frame``, the scene at its instant ``frame · frame_dt`` (:meth:`Scene.at`),
    seeds ``seed`` … ``seed + runs - 1``, splatted from ``points`` (built from the scene at that instant when not
    given), and with lighting each run's light layers from ``stages`` (:func:`.frame.driver.run_frame`); an
    environment map and loose models' textures are read from ``folder``."""
    t = frame * settings.frame_dt
    original, scene = scene, scene.at(t)  # what is drawn is the instant; the record names the scene asked for
    if points is None:
        points = SplatScene.of(build_points(scene, bricks=settings.geometry == "bricks", folder=folder))
    medium = Medium.of(scene, t) if settings.lighting and settings.fog else None
    sky = sky_of(scene, folder) if settings.lighting and settings.ao else None
    gbuffers, layers, seen, timing = [], [], [], []
    for k in range(runs):
        run = run_frame(points, scene, settings, seed + k, frame, medium=medium, sky=sky, stages=stages)
        if settings.lighting:
            layers.append(layer_images(run.layers, run.gbuffer.shape))
            seen.append(run.products.get("shadow.planes", {}))
        gbuffers.append(run.gbuffer.without_device())
        timing.append(run.timing_ms)
    meta = frame_meta(original, points, settings, seed, runs, frame)
    return Frames(gbuffers, {**meta, "timing_ms": timing}, layers=layers, visibility=seen if any(seen) else [])


def layer_images(images: dict, shape: tuple[int, int]) -> dict[str, np.ndarray]:
    """A run's device layers read back: (H, W, 3), and a plane (``AO``) (H, W)."""
    return {name: to_numpy(v, shape) for name, v in images.items()}


def instance_voxels(scene: Scene, points: SplatScene) -> list[float]:
    """Each instance's level-0 voxel size in world units (its model's voxel times its scale): the unit of depth
    errors."""
    return [points.voxel0[i.model] * i.scale for i in scene.instances]


FRAME_META_KEYS = ("runs", "resolution", "frame", "seeds", "settings", "instance_voxel", "identity")  # frame_meta's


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
