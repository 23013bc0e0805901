"""One trial of a tune: a sequence rendered with a trial's settings, scored against per-frame ground truth, timed.

A :class:`Problem` is what every trial shares: the scene (at the resolution the ground truth was rendered at), the
ground truth of each frame's instant (radiance mean and the variance of that mean), its modelled reference, the frames,
the warm-up, the runs and the first seed. The modelled reference (:mod:`comparisons.modelled`) sums the reference stages
of every light layer the frame's stages may write for the scene (:func:`realtime.frame.frame_layers`), whatever a
trial's settings switch on: one target for every trial, so that a trial that switches a stage off pays for the light it
drops instead of being scored against less. :func:`evaluate` renders ``runs`` runs of the sequence with
:func:`realtime.render_sequence` and scores the TAA output of every frame after the warm-up:

- ``relmse``: the relMSE (ε = :data:`comparisons.metrics.REL_MSE_EPSILON`) of each run's frame against the full
  reference, averaged over runs and frames; ``relmse_modelled``: the same against the modelled reference; a tune
  minimises one of them (:data:`OBJECTIVES`), and every trial keeps both, so a tune of either objective reuses it;
- ``flip``: HDR-FLIP of each run's frame against the full reference, averaged;
- ``bias2`` and ``noise``: the MSE's parts over the runs (:func:`comparisons.temporal.convergence`), averaged;
  ``bias2_modelled``: the squared bias against the modelled reference;
- ``ghosting`` (in the disocclusion trails) and ``flicker``, from :func:`comparisons.temporal.temporal_scores`;
- ``ms``: the median over the frames after the warm-up (every run) of the frame's stage milliseconds summed, and
  of the rebuild of the models that moved since the frame before (an animated model re-evaluated and its points
  built again: a frame's cost), measured in the process that rendered it, whose ``host`` is recorded with it.

The same problem and settings give the same errors bit for bit (every random choice is seeded); ``ms`` is a
measurement. No setting changes the points (:func:`realtime.lod.build_lods` takes none), so the trials of one
problem in one process share them: each instant's clouds are built by the first trial that draws it, with the
rebuild milliseconds it measured, and the later trials draw them again (:class:`realtime.sequence.ScenePoints`,
:data:`HELD_PROBLEMS` problems held at once), as they reuse the compiled kernels.
"""

from __future__ import annotations

import functools
import hashlib
import json
import platform
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from comparisons.metrics import flip, rel_mse
from comparisons.modelled import ModelledReference, light_layers, over_frames, unmodelled_share
from comparisons.recorded import SequenceRecorder
from realtime import FrameSettings, render_sequence
from realtime.frame import frame_layers
from realtime.sequence import ScenePoints
from shared_scene.scene import Scene

if TYPE_CHECKING:
    from offline import ReferenceSet


@dataclass(frozen=True)
class Problem:
    """What the trials of one tune share (module docstring): ``reference`` and ``variance`` are (F, H, W, 3), and so
    is the ``modelled`` reference."""

    scene: Scene
    reference: np.ndarray
    variance: np.ndarray
    modelled: ModelledReference
    frames: int
    warmup: int
    runs: int = 2
    seed: int = 0
    folder: Path = Path(".")  # where the scene's environment map and textures are read

    def __post_init__(self):
        if not 0 <= self.warmup < self.frames:
            raise ValueError(f"warm-up: {self.warmup} frames of {self.frames}: must leave at least one scored")
        w, h = self.scene.camera.resolution
        for name, image in (("reference", self.reference), ("modelled", self.modelled.mean)):
            if image.shape != (self.frames, h, w, 3):
                raise ValueError(f"{name}: {image.shape}, not ({self.frames}, {h}, {w}, 3)")

    @classmethod
    def of(
        cls, scene: Scene, truth: list[ReferenceSet], warmup: int, runs: int = 2, seed: int = 0, folder=Path(".")
    ) -> Problem:
        """The problem of ``scene`` (at the ground truth's scale, its files in ``folder``) against the ground truth
        of each frame, ``truth``: their radiance and its variance, and their modelled reference (module
        docstring)."""
        layers = light_layers(frame_layers(scene))
        mean, variance = np.stack([r.radiance.mean for r in truth]), np.stack([r.radiance.variance for r in truth])
        modelled = over_frames(layers, [r.channels() for r in truth])
        return cls(scene, mean, variance, modelled, len(truth), warmup, runs, seed, Path(folder))

    @functools.cached_property
    def digest(self) -> str:
        """SHA-256 of what decides every trial's errors but the settings: the scene, the ground truth and its
        modelled reference, the frames, warm-up, runs and seed (computed once: a large scene takes a while to
        hash)."""
        digest = hashlib.sha256(self.scene.model_dump_json().encode())
        for image in (self.reference, self.modelled.mean):
            digest.update(np.ascontiguousarray(image, dtype=np.float32).tobytes())
        digest.update(json.dumps([self.frames, self.warmup, self.runs, self.seed, self.modelled.stages]).encode())
        return digest.hexdigest()

    @property
    def unmodelled_share(self) -> float | None:
        """What the modelled reference leaves out of the full one, in % of its mean, averaged over the frames
        scored; None where the full reference is black."""
        scored = slice(self.warmup, None)
        share = float(np.mean(unmodelled_share(self.reference[scored], self.modelled.mean[scored])))
        return share if np.isfinite(share) else None


METRICS = ("relmse", "relmse_modelled", "flip", "bias2", "bias2_modelled", "noise", "ghosting", "flicker", "ms")
OBJECTIVES = {"modelled": "relmse_modelled", "radiance": "relmse"}  # a tune's objective → the metric it minimises


HELD_PROBLEMS = 2  # problems whose points a process keeps for its next trials
_POINTS: OrderedDict[str, ScenePoints] = OrderedDict()  # Problem.digest → the clouds its trials drew


def problem_points(problem: Problem, bricks: bool = False) -> ScenePoints:
    """The clouds this process's trials of ``problem`` drew (module docstring), with each model's bricks where
    ``bricks`` (a trial of the brick engine); the least recently used problem's are let go beyond
    :data:`HELD_PROBLEMS`."""
    key = f"{problem.digest}:{'bricks' if bricks else 'points'}"
    if key not in _POINTS:
        animated = (m.name for m in problem.scene.models if m.animated)
        _POINTS[key] = ScenePoints(animated, remember=True, bricks=bricks, folder=problem.folder)
        while len(_POINTS) > HELD_PROBLEMS:
            _POINTS.popitem(last=False)
    _POINTS.move_to_end(key)
    return _POINTS[key]


def evaluate(problem: Problem, settings: FrameSettings) -> dict:
    """The trial's scores and time (module docstring) as plain floats, with ``host``."""
    recorder, ms = SequenceRecorder(), []
    points = problem_points(problem, settings.geometry == "bricks")
    scene, folder = problem.scene, problem.folder
    for frame in render_sequence(scene, settings, problem.frames, problem.runs, problem.seed, folder, points=points):
        recorder.add(frame)
        if frame.index >= problem.warmup:
            rebuild = sum(frame.rebuild_ms.values()) if frame.index else 0.0  # frame 0's is the scene's loading
            ms.extend(sum(t.values()) + rebuild for t in frame.timing_ms)
    recorded = recorder.finish()
    runs = recorded.resolved
    scores = recorded.scores(problem.reference, problem.variance, modelled=problem.modelled)
    scored = [(k, f) for k in range(problem.runs) for f in range(problem.warmup, problem.frames)]

    def mean_over_scored(metric, reference: np.ndarray) -> float:
        return float(np.mean([metric(runs[k, f], reference[f]) for k, f in scored]))

    ghost = scores.ghosting
    counted = ghost["pixels"][problem.warmup :] > 0
    return {
        "relmse": mean_over_scored(rel_mse, problem.reference),
        "relmse_modelled": mean_over_scored(rel_mse, problem.modelled.mean),
        "flip": mean_over_scored(lambda test, ref: flip(test, ref, hdr=True), problem.reference),
        "bias2": float(np.mean(scores.bias2[problem.warmup :])),
        "bias2_modelled": float(np.mean(scores.modelled["bias2"][problem.warmup :])),
        "noise": float(np.mean(scores.noise[problem.warmup :])),
        "ghosting": float(np.mean(ghost["mse"][problem.warmup :][counted])) if counted.any() else 0.0,
        "flicker": float(np.mean(scores.flicker[max(problem.warmup - 1, 0) :])),
        "ms": float(np.median(ms)),
        "host": platform.node() or "localhost",
    }
