"""Sequences: the frames of a moving scene rendered in order, each run carrying its TAA history.

Frame f shows the scene at ``t = f · frame_dt`` (:meth:`Scene.at`: the camera on its path, the instances at their
poses, the animated edits at their keys). A model whose edits changed since the previous frame is evaluated and its
points rebuilt for that frame (``rebuild_ms``); the others keep theirs. Run k uses seed ``seed + k`` for every
frame and carries its own :class:`~realtime.frame.taa.FrameState`, so the runs are independent sequences and their
spread at frame f is the noise left after f frames of accumulation.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import drjit as dr
import numpy as np

from shared_scene.backend import array_module
from shared_scene.scene import Scene

from .frame.fog import Medium
from .frame.sky import sky_of
from .frame.taa import FrameState, Geometry, pack, temporal_resolve
from .frames import layer_images, light_layers
from .gbuffer import GBuffer
from .lod import ModelPoints, build_lods
from .settings import FrameSettings
from .splat import SplatScene, splat
from .stage_times import StageTimes

Array3f = array_module().Array3f

ACCUMULATED = ("direct", "direct.environment", "fog", "AO")  # the histories kept apart with taa_layers


@dataclass(frozen=True)
class SequenceFrame:
    """One frame of every run: its index and instant, the scene as drawn, and per run the gbuffer (read back), the
    frame's own light layers (``raw``), the TAA output (``resolved``: ``radiance``, and with ``taa_layers`` the
    accumulated ``direct.environment``, ``fog`` and ``AO``), the motion vectors (H, W, 2) in pixels from the
    previous frame (0 on the first), whether each pixel's history was used (``history``, (H, W) bool) and each
    stage's milliseconds; ``rebuild_ms``: the models evaluated again for this frame and the milliseconds each took
    (evaluator and points); ``point_total``: the points of every model's LOD clouds."""

    index: int
    time: float
    scene: Scene
    gbuffers: list[GBuffer]
    raw: list[dict[str, np.ndarray]]
    resolved: list[dict[str, np.ndarray]]
    motion: list[np.ndarray]
    history: list[np.ndarray]
    timing_ms: list[dict[str, float]]
    rebuild_ms: dict[str, float]
    point_total: int


class ScenePoints:
    """Every model's LOD clouds for the frame being drawn, rebuilt for the models whose edits changed."""

    def __init__(self):
        self.models: dict[str, tuple] = {}  # name → (the model drawn, its ModelPoints)
        self.packed: SplatScene | None = None

    def update(self, scene: Scene) -> dict[str, float]:
        """The clouds of ``scene``'s models, rebuilt where a model differs from the one last built (an animated
        model between its keys); the milliseconds of each rebuild."""
        rebuilt = {}
        for model in scene.models:
            held = self.models.get(model.name)
            if held is not None and (held[0] is model or held[0] == model):
                continue
            start = time.perf_counter()
            points: ModelPoints = build_lods(model)
            dr.sync_thread()
            rebuilt[model.name] = 1e3 * (time.perf_counter() - start)
            self.models[model.name] = (model, points)
        if rebuilt or self.packed is None:
            self.packed = SplatScene.of({name: held[1] for name, held in self.models.items()})
        return rebuilt


def render_sequence(
    scene: Scene,
    settings: FrameSettings = FrameSettings(),
    frames: int = 32,
    runs: int = 1,
    seed: int = 0,
    folder: Path = Path("."),
) -> Iterator[SequenceFrame]:
    """Frames 0 … ``frames − 1`` of ``scene``, ``runs`` independent runs each (module docstring), one
    :class:`SequenceFrame` at a time; an environment map is read from ``folder``."""
    points = ScenePoints()
    states = [FrameState() for _ in range(runs)]
    sky = sky_of(scene, folder) if settings.lighting and settings.ao else None
    for f in range(frames):
        t = f * settings.frame_dt
        now = scene.at(t)
        rebuild = points.update(now)
        medium = Medium.of(now, t) if settings.lighting and settings.fog else None
        out = SequenceFrame(f, t, now, [], [], [], [], [], [], rebuild, points.packed.point_total)
        for k, state in enumerate(states):
            times = StageTimes()
            with times("splat"):
                gb = splat(points.packed, now, settings, seed + k, f)
            raw = {}
            if settings.lighting:
                raw, _ = light_layers(gb, points.packed, now, settings, sky, medium, seed + k, f, times)
            with times("taa"):
                geometry = Geometry.of_frame(gb, now, settings, seed + k, f, t)
                resolved, reprojection = temporal_resolve(state, geometry, _accumulated(raw, settings), settings)
            out.motion.append(_motion_image(reprojection, gb.shape))
            out.history.append(_history_image(reprojection, gb.shape))
            out.gbuffers.append(gb.without_device())
            out.raw.append(layer_images(raw, gb.shape))
            out.resolved.append(_composed(resolved, gb.shape))
            out.timing_ms.append(times.ms)
        yield out


def _rgba(image):
    """A device image over the pixels (an Array3f, or a Float plane put in all three channels) as the RGBA image TAA
    reads (:func:`realtime.frame.taa.pack`)."""
    return pack(image if isinstance(image, Array3f) else Array3f(image, image, image))


def _accumulated(raw: dict, settings: FrameSettings) -> dict:
    """The layers TAA keeps histories of: the radiance, or with ``taa_layers`` its parts (:data:`ACCUMULATED`:
    the direct light is the radiance less the sky's light and the fog) and the AO."""
    if not raw:
        return {}
    if not settings.taa_layers:
        return {"radiance": _rgba(raw["radiance"])}
    parts = {name: raw[name] for name in ACCUMULATED[1:] if name in raw}
    direct = raw["radiance"] - sum((v for k, v in parts.items() if k != "AO"), Array3f(0.0))
    return {name: _rgba(image) for name, image in {"direct": direct, **parts}.items()}


def _composed(resolved: dict, shape: tuple[int, int]) -> dict[str, np.ndarray]:
    """The resolved RGBA layers as images, the radiance composed from its parts where they were accumulated
    apart."""
    out = {name: image.numpy().reshape(*shape, 4)[..., :3] for name, image in resolved.items()}
    if "AO" in out:
        out["AO"] = out["AO"][..., 0]
    if "direct" in out:
        out["radiance"] = out.pop("direct") + sum((v for k, v in out.items() if k != "AO"), 0.0)
    return out


def _motion_image(reprojection, shape: tuple[int, int]) -> np.ndarray:
    """The motion vectors as an (H, W, 2) image (zeros without a previous frame)."""
    h, w = shape
    if reprojection is None:
        return np.zeros((h, w, 2), dtype=np.float32)
    return np.stack([reprojection.mx.numpy(), reprojection.my.numpy()], -1).reshape(h, w, 2).astype(np.float32)


def _history_image(reprojection, shape: tuple[int, int]) -> np.ndarray:
    """Whether each pixel used its history, as an (H, W) bool image (none on the first frame)."""
    if reprojection is None:
        return np.zeros(shape, dtype=bool)
    return reprojection.valid.numpy().reshape(shape)
