"""The noise and bias each realtime approximation introduces, measured against the ground truth:
``score(frames, reference, ScoreSettings(...)) -> Scores``, written by :func:`comparisons.io.write_scores` with the
appendices a layer above adds (:class:`comparisons.io.Appendix`); over the frames of a sequence,
``temporal_scores(runs, references, mask, raw) -> TemporalScores`` (:mod:`.temporal`). The reports' pages are built
from one HTML kit (:mod:`comparisons.html`)."""

from .score import Scores, ScoreSettings, score
from .temporal import TemporalScores, temporal_scores

__all__ = ["ScoreSettings", "Scores", "TemporalScores", "score", "temporal_scores"]
