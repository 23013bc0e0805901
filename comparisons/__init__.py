"""The noise and bias each realtime approximation introduces, measured against the ground truth:
``score(frames, reference, ScoreSettings(...)) -> Scores``, written by :func:`comparisons.io.write_scores`."""

from .score import Scores, ScoreSettings, score

__all__ = ["ScoreSettings", "Scores", "score"]
