"""One trial of a tune: a sequence rendered with a trial's settings, scored against per-frame ground truth, timed.

A :class:`Problem` is what every trial shares: the scene (at the resolution the ground truth was rendered at), the
ground truth of each frame's instant (radiance mean and the variance of that mean), the frames, the warm-up, the
runs and the first seed. :func:`evaluate` renders ``runs`` runs of the sequence with :func:`realtime.render_sequence`
and scores the TAA output of every frame after the warm-up:

- ``relmse``: the relMSE (ε = :data:`comparisons.metrics.REL_MSE_EPSILON`) of each run's frame, averaged over runs
  and frames; the error a tune minimises;
- ``flip``: HDR-FLIP of each run's frame, averaged;
- ``bias2`` and ``noise``: the MSE's parts over the runs (:func:`comparisons.temporal.convergence`), averaged;
- ``ghosting`` (in the disocclusion trails) and ``flicker``, from :func:`comparisons.temporal.temporal_scores`;
- ``ms``: the median over the frames after the warm-up (every run) of the frame's stage milliseconds summed,
  measured in the process that rendered it, whose ``host`` is recorded with it.

The same problem and settings give the same errors bit for bit (every random choice is seeded); ``ms`` is a
measurement.
"""

from __future__ import annotations

import functools
import hashlib
import json
import platform
from dataclasses import dataclass

import numpy as np

from comparisons.metrics import flip, rel_mse
from comparisons.recorded import SequenceRecorder
from realtime import FrameSettings, render_sequence
from shared_scene.scene import Scene


@dataclass(frozen=True)
class Problem:
    """What the trials of one tune share (module docstring): ``reference`` and ``variance`` are (F, H, W, 3)."""

    scene: Scene
    reference: np.ndarray
    variance: np.ndarray
    frames: int
    warmup: int
    runs: int = 2
    seed: int = 0

    def __post_init__(self):
        if not 0 <= self.warmup < self.frames:
            raise ValueError(f"warm-up: {self.warmup} frames of {self.frames}: must leave at least one scored")
        w, h = self.scene.camera.resolution
        if self.reference.shape != (self.frames, h, w, 3):
            raise ValueError(f"reference: {self.reference.shape}, not ({self.frames}, {h}, {w}, 3)")

    @functools.cached_property
    def digest(self) -> str:
        """SHA-256 of what decides every trial's errors but the settings: the scene, the ground truth, the frames,
        warm-up, runs and seed (computed once: a large scene takes a while to hash)."""
        digest = hashlib.sha256(self.scene.model_dump_json().encode())
        digest.update(np.ascontiguousarray(self.reference, dtype=np.float32).tobytes())
        digest.update(json.dumps([self.frames, self.warmup, self.runs, self.seed]).encode())
        return digest.hexdigest()


METRICS = ("relmse", "flip", "bias2", "noise", "ghosting", "flicker", "ms")


def evaluate(problem: Problem, settings: FrameSettings) -> dict:
    """The trial's scores and time (module docstring) as plain floats, with ``host``."""
    recorder, ms = SequenceRecorder(), []
    for frame in render_sequence(problem.scene, settings, problem.frames, problem.runs, problem.seed):
        recorder.add(frame)
        if frame.index >= problem.warmup:
            ms.extend(sum(t.values()) for t in frame.timing_ms)
    recorded = recorder.finish()
    runs, scores = recorded.resolved, recorded.scores(problem.reference, problem.variance)
    scored = range(problem.warmup, problem.frames)
    pairs = [(runs[k, f], problem.reference[f]) for k in range(problem.runs) for f in scored]
    ghost = scores.ghosting
    counted = ghost["pixels"][problem.warmup :] > 0
    return {
        "relmse": float(np.mean([rel_mse(test, ref) for test, ref in pairs])),
        "flip": float(np.mean([flip(test, ref, hdr=True) for test, ref in pairs])),
        "bias2": float(np.mean(scores.bias2[problem.warmup :])),
        "noise": float(np.mean(scores.noise[problem.warmup :])),
        "ghosting": float(np.mean(ghost["mse"][problem.warmup :][counted])) if counted.any() else 0.0,
        "flicker": float(np.mean(scores.flicker[max(problem.warmup - 1, 0) :])),
        "ms": float(np.median(ms)),
        "host": platform.node() or "localhost",
    }
