"""What the pipeline reports (:mod:`claybench.pipeline`): one record per thing that happened, passed to a listener,
``listen(event)``. The CLI's listener prints them (:class:`claybench.console.Listener`); a script may collect them.

This module imports nothing that selects a backend, so the CLI can load it before it knows one works.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from comparisons import Scores, TemporalScores
    from offline import ReferenceSet
    from offline.pilot import RenderPlan
    from realtime import Frames
    from realtime.lod import ModelPoints
    from shared_scene import Scene
    from tuning.search import TuneResult


@dataclass(frozen=True)
class Section:
    title: str


@dataclass(frozen=True)
class GeometryCompared:
    """The geometry paths side by side (:func:`comparisons.geometry_paths.path_row` rows, and the verdict)."""

    rows: list
    verdict: str


@dataclass(frozen=True)
class Progressed:
    task: str
    done: int
    total: int


@dataclass(frozen=True)
class ModelsListed:
    scene: Scene


@dataclass(frozen=True)
class SlicesWritten:
    model: str
    count: int
    seconds: float
    folder: Path


@dataclass(frozen=True)
class EvaluatorRows:
    rows: list[dict]
    title: str


@dataclass(frozen=True)
class PointsBuilt:
    models: dict[str, ModelPoints]
    seconds: float  # after dr.sync_thread()


@dataclass(frozen=True)
class FramesRendered:
    frames: Frames
    first_ms: float  # the first call, kernel compilation included
    run_ms: float  # each run after it


@dataclass(frozen=True)
class ReferencePlanned:
    plan: RenderPlan


@dataclass(frozen=True)
class ReferenceRendered:
    reference: ReferenceSet


@dataclass(frozen=True)
class ReferenceCached:
    folder: Path


@dataclass(frozen=True)
class Scored:
    scores: Scores


@dataclass(frozen=True)
class SequenceScored:
    scores: dict[str, TemporalScores]  # per TAA mode


@dataclass(frozen=True)
class Tuned:
    result: TuneResult


@dataclass(frozen=True)
class Wrote:
    paths: list[Path]


Listener = Callable[[object], None]


def ignore(event: object) -> None:
    """The default listener."""
