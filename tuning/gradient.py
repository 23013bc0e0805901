"""Gradients of a sequence's error with respect to TAA's continuous knobs (α, γ, γ_t), through Dr.Jit's AD.

TAA does not change what a frame draws: the frames' own radiance and geometry are the same for every α and γ. So the
sequence is rendered once (:func:`record`: every run's frames, their geometry and their radiance on the device), and
the error is a function of the knobs alone, replayed over the recording (:func:`replay_loss`):

    L(θ) = mean over runs k and frames f ≥ warm-up of relMSE(TAA_θ(frames ≤ f of run k), R_f)

with relMSE as :func:`comparisons.metrics.rel_mse` (ε = 1e-4), the history carried from frame to frame exactly as
:func:`realtime.frame.taa.temporal_resolve` carries it. ``dr.backward`` gives ∂L/∂θ through every frame's history
(gathers, clips and blends; the validation and the clip boxes' choice of branch are piecewise constant in θ).
:func:`descend` runs Adam on the knobs within their ranges; :func:`replay_loss` at any θ equals the black-box trial's
relMSE (:mod:`tuning.objective`) at the same settings, which is what makes the two comparable.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import drjit as dr
import numpy as np

from comparisons.metrics import REL_MSE_EPSILON
from realtime import FrameSettings, render_sequence
from realtime.frame.taa import CONTINUOUS, FrameState, Geometry, pack, temporal_resolve
from shared_scene.backend import array_module
from shared_scene.field import device_array
from shared_scene.layers import RADIANCE

from .objective import Problem

_m = array_module()
Float, Array3f = _m.Float, _m.Array3f


@dataclass(frozen=True)
class Recording:
    """Every run's frames as TAA takes them: per run, per frame, (its :class:`Geometry`, its radiance as RGBA)."""

    runs: list[list[tuple[Geometry, object]]]


def _rgba(image: np.ndarray):
    return pack(Array3f(*(device_array(image[..., c]) for c in range(3))))


def record(problem: Problem, settings: FrameSettings) -> Recording:
    """The problem's sequence rendered once with ``settings`` (module docstring)."""
    runs = [[] for _ in range(problem.runs)]
    for frame in render_sequence(problem.scene, settings, problem.frames, problem.runs, problem.seed, problem.folder):
        for k, run in enumerate(runs):
            gbuffer, seed = frame.gbuffers[k], problem.seed + k
            geometry = Geometry.of_frame(gbuffer, frame.scene, settings, seed, frame.index, frame.time)
            run.append((geometry, _rgba(frame.raw[k][RADIANCE])))
    return Recording(runs)


def replay_loss(recording: Recording, problem: Problem, settings: FrameSettings, knobs: dict | None = None):
    """L(θ) (module docstring) as a Dr.Jit scalar, the knobs ``knobs`` (name → Float) over the settings' own."""
    references = [_rgba(r) for r in problem.reference]
    pixels = problem.reference.shape[1] * problem.reference.shape[2]
    total = Float(0.0)
    for run in recording.runs:
        state = FrameState()
        for f, (geometry, layer) in enumerate(run):
            out, _ = temporal_resolve(state, geometry, {RADIANCE: layer}, settings, knobs)
            if f >= problem.warmup:
                error = dr.square(out[RADIANCE] - references[f]) / (dr.square(references[f]) + REL_MSE_EPSILON)
                total += dr.sum(error) / (3 * pixels)  # the RGBA images' fourth channel is 0 in both
    return total / (len(recording.runs) * (problem.frames - problem.warmup))


def loss_and_gradient(recording: Recording, problem: Problem, settings: FrameSettings, names) -> tuple[float, dict]:
    """L and ∂L/∂θ for the knobs ``names`` at the settings' values."""
    knobs = {name: Float(getattr(settings, name)) for name in names}
    for value in knobs.values():
        dr.enable_grad(value)
    loss = replay_loss(recording, problem, settings, knobs)
    dr.backward(loss)
    return float(loss[0]), {name: float(dr.grad(v)[0]) for name, v in knobs.items()}


@dataclass(frozen=True)
class Step:
    """One step of :func:`descend`: the knobs, the loss there and its gradient, and the seconds since the start
    (the recording's render included)."""

    knobs: dict
    loss: float
    gradient: dict
    seconds: float


def descend(
    problem: Problem,
    settings: FrameSettings,
    bounds: dict[str, tuple[float, float]],
    steps: int = 20,
    rate: float = 0.05,
) -> list[Step]:
    """Adam (β = 0.9, 0.999) on the knobs of ``bounds`` (name → (low, high), each a :data:`CONTINUOUS` knob), from
    the settings' values, each step's move scaled by its knob's range and clipped to it."""
    unknown = set(bounds) - set(CONTINUOUS)
    if unknown:
        raise ValueError(f"{sorted(unknown)}: not continuous TAA knobs {CONTINUOUS}")
    start = time.perf_counter()
    recording = record(problem, settings)
    moments = {name: (0.0, 0.0) for name in bounds}
    out = []
    for i in range(1, steps + 1):
        loss, gradient = loss_and_gradient(recording, problem, settings, list(bounds))
        out.append(Step({n: getattr(settings, n) for n in bounds}, loss, gradient, time.perf_counter() - start))
        changes = {}
        for name, (low, high) in bounds.items():
            m, v = moments[name]
            m, v = 0.9 * m + 0.1 * gradient[name], 0.999 * v + 0.001 * gradient[name] ** 2
            moments[name] = (m, v)
            step = rate * (high - low) * (m / (1 - 0.9**i)) / (np.sqrt(v / (1 - 0.999**i)) + 1e-12)
            changes[name] = float(np.clip(getattr(settings, name) - step, low, high))
        settings = settings.replace(**changes)
    return out
