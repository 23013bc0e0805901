"""The modelled reference: the sum of the reference stages that a realtime frame carries with its settings, so that
the light the frame leaves out (higher bounces, whatever no stage of it models) is named apart from, and never
compensated by, the bias of an approximation.

A run's light layers are its layers (or the stages among its planes, :func:`shared_scene.imageio.stage_names`) but
the radiance and the AO plane: each ``direct.<emitter>``, ``fog``, ``indirect`` (:mod:`shared_scene.layers`).
The modelled stages are those light layers of which the reference has a stage, by name (so that a frame and the
same frame read back from its EXR, whose channels are in another order, sum alike); the others are
``unmatched`` (named, not summed: the frame models light that the modelled reference then lacks). Per pixel and
channel:

    M = Σ_s R_s,   σ_M² = (Σ_s σ_s)²,

the variance an upper bound of the variance of M's mean (Cauchy–Schwarz, Var(Σ_s X_s) ≤ (Σ_s sd(X_s))²), exact for
one stage and for stages perfectly correlated. The stages come from one pass over the same camera rays
(:mod:`offline.one_bounce`), so within a seed they are correlated, and the variance of the sum's mean is the variance
over the seeds of each seed's sum, which the reference set does not store; the sum of the variances would be exact
only for independent stages, and understates the noise of positively correlated ones. The bound never does: a
verdict against M (:mod:`comparisons.verdict`) errs towards "within noise", and the squared bias
(:mod:`comparisons.decompose`) has at most ``(Σ_s σ_s)² − Σ_s σ_s²`` more subtracted than it should.

The unmodelled share is what M leaves out of the full reference R, over the counted pixels and the channels, in % of
R's mean: ``100 · Σ (R − M) / Σ R``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from shared_scene.imageio import stage_image
from shared_scene.layers import AO, RADIANCE


@dataclass(frozen=True)
class ModelledReference:
    """The modelled reference of one frame (H, W, 3) or of a sequence's frames (F, H, W, 3) (module docstring)."""

    stages: tuple[str, ...]  # the reference stages summed
    unmatched: tuple[str, ...]  # the run's light layers the reference has no stage of
    mean: np.ndarray
    variance: np.ndarray  # the bound (Σ_s σ_s)²

    def describe(self) -> dict:
        """What ``scores.json`` records of it: ``stages`` and ``unmatched``."""
        return {"stages": list(self.stages), "unmatched": list(self.unmatched)}


def light_layers(names: Iterable[str]) -> list[str]:
    """The light layers among a run's layer names (a frame's layers, or :func:`shared_scene.imageio.stage_names` of
    its planes): all but the radiance and the AO plane."""
    return [name for name in names if name not in (RADIANCE, AO)]


def modelled_reference(layers: Iterable[str], reference: dict[str, np.ndarray]) -> ModelledReference:
    """The sum of the stages of ``reference`` (its planes) named among ``layers`` (module docstring); an image of
    zeros when none is."""
    layers = list(layers)
    stages = tuple(sorted(name for name in layers if stage_image(reference, name) is not None))
    shape = stage_image(reference, RADIANCE).shape
    mean, variance, sd = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    for name in stages:  # (Σ_s σ_s)², each stage adding σ_s² + 2 σ_s Σ_{t before s} σ_t: one stage's own exactly
        mean += stage_image(reference, name).astype(np.float64)
        v = np.maximum(stage_image(reference, name, variance=True).astype(np.float64), 0.0)
        variance += v + 2.0 * sd * np.sqrt(v)
        sd += np.sqrt(v)
    unmatched = tuple(name for name in layers if name not in stages)
    return ModelledReference(stages, unmatched, mean, variance)


def over_frames(layers: Iterable[str], references: Sequence[dict[str, np.ndarray]]) -> ModelledReference:
    """The modelled reference of a sequence, (F, H, W, 3): that of ``layers`` in each frame's reference (its
    planes); every frame's sums the same stages (one scene)."""
    layers = list(layers)
    frames = [modelled_reference(layers, planes) for planes in references]
    mean, variance = np.stack([f.mean for f in frames]), np.stack([f.variance for f in frames])
    return ModelledReference(frames[0].stages, frames[0].unmatched, mean, variance)


def unmodelled_share(full, modelled, counted=None):
    """``100 · Σ (R − M) / Σ R`` over the counted pixels (``counted`` (…, H, W), all without it) and the channels of
    images (…, H, W, 3): a float for one image, an array over the leading axes of several; NaN where Σ R = 0."""
    full, modelled = np.asarray(full, dtype=np.float64), np.asarray(modelled, dtype=np.float64)
    weight = np.ones(full.shape[:-1]) if counted is None else np.asarray(counted, dtype=np.float64)
    axes = (-3, -2, -1)
    total = (full * weight[..., None]).sum(axes)
    missing = ((full - modelled) * weight[..., None]).sum(axes)
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(total != 0, 100.0 * missing / total, np.nan)
    return float(share) if share.ndim == 0 else share
