"""A sequence kept for scoring as it is rendered (:func:`realtime.render_sequence`), then scored against per-frame
ground truth (:func:`comparisons.temporal.temporal_scores`, ghosting in the trails of
:func:`comparisons.disocclusion.trail_masks`): the one way every sequence is scored, by ``claybench sequence`` and by
a tune's trials alike."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from shared_scene.layers import RADIANCE

from .disocclusion import trail_masks
from .modelled import ModelledReference, light_layers
from .temporal import TemporalScores, temporal_scores

if TYPE_CHECKING:
    from realtime import SequenceFrame


@dataclass(frozen=True)
class RecordedSequence:
    """The runs' TAA radiance and their frames alone (K, F, H, W, 3), run 0's instance ids (F, H, W) and motion
    vectors (F, H, W, 2), the light layers the frames carry (:func:`comparisons.modelled.light_layers`), and the
    coverage TAA resolved (K, F, H, W) where the frames kept it (``taa_coverage``)."""

    resolved: np.ndarray
    raw: np.ndarray
    instance: np.ndarray
    motion: np.ndarray
    layers: tuple[str, ...] = ()
    coverage: np.ndarray | None = None

    def scores(
        self,
        reference: np.ndarray,
        variance: np.ndarray,
        label: str = "",
        modelled: ModelledReference | None = None,
        coverage: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> TemporalScores:
        """Every score over time against ``reference`` (F, H, W, 3) with the ``variance`` of its mean, the
        disoccluded trails scored apart; against the ``modelled`` reference of every frame too, and the resolved
        coverage against the reference's ``coverage`` (mean, variance of the mean; (F, H, W) each), when given."""
        mask = trail_masks(self.instance, self.motion)
        return temporal_scores(
            self.resolved, reference, mask, self.raw, variance, label=label, modelled=modelled,
            resolved_coverage=self.coverage, reference_coverage=coverage,
        )  # fmt: skip


class SequenceRecorder:
    """Keeps what :class:`RecordedSequence` holds of each frame given to :meth:`add`, in order."""

    def __init__(self):
        self.resolved, self.raw, self.instance, self.motion, self.coverage = [], [], [], [], []
        self.layers: tuple[str, ...] = ()

    def add(self, frame: SequenceFrame) -> None:
        self.resolved.append([r[RADIANCE] for r in frame.resolved])
        self.raw.append([r[RADIANCE] for r in frame.raw])
        self.instance.append(frame.gbuffers[0].instance)
        self.motion.append(frame.motion[0])
        if frame.coverage:
            self.coverage.append(frame.coverage)
        self.layers = tuple(light_layers(frame.raw[0]))

    def finish(self) -> RecordedSequence:
        """The frames added so far, runs first."""
        runs_first = (np.stack(images).swapaxes(0, 1) for images in (self.resolved, self.raw))  # (K, F, H, W, 3)
        coverage = np.stack(self.coverage).swapaxes(0, 1) if len(self.coverage) == len(self.resolved) else None
        return RecordedSequence(*runs_first, np.stack(self.instance), np.stack(self.motion), self.layers, coverage)
