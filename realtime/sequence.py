"""Sequences: the frames of a moving scene rendered in order, each run carrying its TAA history.

Frame f shows the scene at ``t = f · frame_dt`` (:meth:`Scene.at`: the camera on its path, the instances at their
poses, the animated edits at their keys). A model whose edits changed since the previous frame is evaluated again
where they reach and its points rebuilt for that frame (``rebuild_ms``; :func:`.lod.build_lods` from the previous
build); the others keep theirs. Run k uses seed ``seed + k`` for every
frame and carries its own :class:`~realtime.frame.taa.FrameState`, so the runs are independent sequences and their
spread at frame f is the noise left after f frames of accumulation.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import drjit as dr
import numpy as np

from shared_scene.layers import AO, RADIANCE
from shared_scene.scene import Scene

from .frame import STAGES, Stage
from .frame.driver import FrameRun, run_frame
from .frame.fog import Medium
from .frame.sky import sky_of
from .frame.taa import FrameState
from .frame.taa_coverage import CoverageStage
from .frames import layer_images
from .gbuffer import GBuffer
from .lod import ModelPoints, build_lods
from .settings import FrameSettings
from .splat import SplatScene


@dataclass(frozen=True)
class SequenceFrame:
    """One frame of every run: its index and instant, the scene as drawn, and per run the gbuffer (read back), the
    frame's own light layers (``raw``), the TAA output (``resolved``: ``radiance``, and with ``taa_layers`` the
    accumulated ``direct.environment``, ``fog`` and ``AO``), the motion vectors (H, W, 2) in pixels from the
    previous frame (0 on the first), whether each pixel's history was used (``history``, (H, W) bool) and each
    stage's milliseconds; ``rebuild_ms``: the models evaluated again for this frame and the milliseconds each took
    (evaluator and points); ``point_total``: the points of every model's LOD clouds; ``coverage``: with
    ``taa_coverage``, per run the coverage TAA resolved (H, W) (:mod:`.frame.taa_coverage`), else empty."""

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
    coverage: list[np.ndarray] = field(default_factory=list)


class ScenePoints:
    """Every model's LOD clouds for the frame being drawn, rebuilt for the models whose edits changed; those of the
    ``animated`` models (names) from their previous build. With ``remember`` it keeps the clouds of every instant it
    drew (:meth:`at`), so the sequences of a tune's trials, which share the scene, build each instant once; a single
    sequence holds only the current ones."""

    def __init__(self, animated=frozenset(), remember: bool = False, bricks: bool = False, folder: Path = Path(".")):
        self.animated = frozenset(animated)
        self.folder = Path(folder)  # where a loose model's texture is read
        self.remember = remember
        self.bricks = bricks  # build each model's bricks too (realtime.bricks)
        self.models: dict[str, tuple] = {}  # name → (the model drawn, its ModelPoints)
        self.packed: SplatScene | None = None
        self.instants: dict[float, tuple[SplatScene, dict[str, float]]] = {}  # t → (packed clouds, rebuild ms)

    def at(self, t: float, scene: Scene) -> tuple[SplatScene, dict[str, float]]:
        """The packed clouds of ``scene`` (the sequence's scene at ``t``) and the milliseconds each model's rebuild
        took for that instant: measured when it was first drawn, and given again with the clouds remembered since."""
        if t in self.instants:
            return self.instants[t]
        rebuilt = self.update(scene)
        drawn = (self.packed, rebuilt)
        if self.remember:
            self.instants[t] = drawn
        return drawn

    def update(self, scene: Scene) -> dict[str, float]:
        """The clouds of ``scene``'s models, rebuilt where a model differs from the one last built (an animated
        model between its keys); the milliseconds of each rebuild."""
        rebuilt = {}
        for model in scene.models:
            held = self.models.get(model.name)
            if held is not None and (held[0] is model or held[0] == model):
                continue
            start = time.perf_counter()
            previous = held[1] if held is not None and model.name in self.animated else None
            points: ModelPoints = build_lods(
                model, keep=model.name in self.animated, previous=previous, bricks=self.bricks, folder=self.folder
            )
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
    stages: tuple[Stage, ...] = STAGES,
    points: ScenePoints | None = None,
) -> Iterator[SequenceFrame]:
    """Frames 0 … ``frames − 1`` of ``scene``, ``runs`` independent runs each (module docstring) through ``stages``
    (:func:`.frame.driver.run_frame`, TAA the last), one :class:`SequenceFrame` at a time; an environment map and
    loose models' textures are read from ``folder``. ``points``: the clouds of an earlier sequence of the same scene,
    whose instants are not built again (:meth:`ScenePoints.at`)."""
    animated = (m.name for m in scene.models if m.animated)
    points = points or ScenePoints(animated, bricks=settings.geometry == "bricks", folder=folder)
    states = [FrameState() for _ in range(runs)]
    sky = sky_of(scene, folder) if settings.lighting and settings.ao else None
    for f in range(frames):
        t = f * settings.frame_dt
        now = scene.at(t)
        packed, rebuild = points.at(t, now)
        medium = Medium.of(now, t) if settings.lighting and settings.fog else None
        out = SequenceFrame(f, t, now, [], [], [], [], [], [], rebuild, packed.point_total)
        for k, state in enumerate(states):
            run = run_frame(packed, now, settings, seed + k, f, medium=medium, sky=sky, state=state, stages=stages)
            resolved, reprojection = run.products["taa"]
            shape = run.gbuffer.shape
            out.motion.append(_motion_image(reprojection, shape))
            out.history.append(_history_image(reprojection, shape))
            out.gbuffers.append(run.gbuffer.without_device())
            out.raw.append(layer_images(run.layers, shape))
            out.resolved.append(_composed(resolved, run, shape))
            out.timing_ms.append(run.timing_ms)
            if CoverageStage.name in run.products:
                out.coverage.append(run.products[CoverageStage.name].numpy().reshape(shape))
        yield out


def _composed(resolved: dict, run: FrameRun, shape: tuple[int, int]) -> dict[str, np.ndarray]:
    """The resolved RGBA layers as images: the radiance, or with ``taa_layers`` the radiance composed from the
    resolved shares and every resolved layer the frame writes (``direct.environment``, ``fog``, ``AO``)."""
    out = {name: image.numpy().reshape(*shape, 4)[..., :3] for name, image in resolved.items()}
    if RADIANCE in out:
        return {RADIANCE: out[RADIANCE]}
    composed = {name: out[name] for name in out if name in run.layers}
    if AO in composed:
        composed[AO] = composed[AO][..., 0]
    if run.shares:
        composed[RADIANCE] = sum(out[name] for name in run.shares)
    return composed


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
