"""Jobs as records: what every command's job shares (:class:`Job`), and one record per command for what is its own.

A pipeline function takes ``(scene, job)`` or ``(scene, job, own)``: the :class:`Job` says where the scene came from
(its name in messages, the folder of its sidecars), where the outputs go and whether they may replace files there,
what the job may cost (:class:`Limits`) and who hears of its progress; the command's own record says what to render
and score. Each record checks its fields when made: a :class:`ClaybenchError` names the field that is wrong.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from comparisons import ScoreSettings
from offline import ReferenceSettings
from realtime import FrameSettings
from realtime.settings import TAA_MODES
from shared_scene.errors import ClaybenchError
from tuning.objective import OBJECTIVES
from tuning.search import SAMPLERS
from tuning.space import DEFAULT_SPACE, SearchSpace

from .events import Listener, ignore


@dataclass(frozen=True)
class Limits:
    """What a job may cost before it is refused: hours of ground-truth rendering (estimated from a pilot pass) and
    bytes of memory (None: the memory available now)."""

    max_hours: float | None = 8.0
    memory_bytes: int | None = None


@dataclass(frozen=True)
class Job:
    """What every job shares: the output folder ``out_dir``, the scene's name in messages (``source``) and the
    folder of its sidecars, whether existing outputs may be replaced, the :class:`Limits`, and the listener of its
    events (:mod:`claybench.events`)."""

    out_dir: Path = Path(".")
    source: str = "scene"
    folder: Path = Path(".")
    overwrite: bool = False
    limits: Limits = Limits()
    listen: Listener = ignore

    def __post_init__(self):
        object.__setattr__(self, "out_dir", Path(self.out_dir))
        object.__setattr__(self, "folder", Path(self.folder))

    def into(self, out_dir: Path, **changes) -> Job:
        """The same job writing to ``out_dir``, with ``changes`` to its other fields."""
        return dataclasses.replace(self, out_dir=Path(out_dir), **changes)

    def targets(self, names) -> list[Path]:
        """The paths of ``names`` in the output folder."""
        return [self.out_dir / name for name in names]


@dataclass(frozen=True)
class FrameJob:
    """``runs`` runs (seeds ``seed`` … ``seed + runs - 1``) of frame ``frame`` under ``settings``."""

    settings: FrameSettings = FrameSettings()
    runs: int = 1
    seed: int = 0
    frame: int = 0


@dataclass(frozen=True)
class TruthJob:
    """A reference set under ``settings``, its seeds on the ``executor``'s workers when given
    (:class:`shared_scene.executors.Executor`)."""

    settings: ReferenceSettings = ReferenceSettings()
    executor: object | None = None


@dataclass(frozen=True)
class ScoreJob:
    """``runs`` realtime runs under ``frame`` scored against the ground truth under ``reference`` with ``scoring``,
    and the setting sweeps when ``sweep``."""

    reference: ReferenceSettings = ReferenceSettings()
    frame: FrameSettings = FrameSettings()
    scoring: ScoreSettings = ScoreSettings()
    runs: int = 4
    sweep: bool = True


@dataclass(frozen=True)
class SequenceJob:
    """``frames`` frames × ``runs`` runs (seeds from ``seed``) under ``settings``, once per TAA mode of ``modes``
    (None: the settings' own), at ``scale`` × the camera's resolution; scored against the ground truth of each
    frame's instant under ``reference`` when given (whose scale then is the frames' too)."""

    settings: FrameSettings = FrameSettings()
    frames: int = 32
    runs: int = 1
    seed: int = 0
    modes: tuple[str, ...] | None = None
    reference: ReferenceSettings | None = None
    scale: float = 1.0

    def __post_init__(self):
        if self.modes is None:
            return
        unknown = [m for m in self.modes if m not in TAA_MODES]
        if unknown or not self.modes:
            given = ", ".join(unknown) or "nothing"
            raise ClaybenchError(f"SequenceJob.modes: {given} is not a TAA mode ({', '.join(TAA_MODES)})")

    @property
    def taa_modes(self) -> list[str]:
        """The modes rendered, in order."""
        return list(self.modes or [self.settings.taa])

    @property
    def view_scale(self) -> float:
        """The frames' scale: the reference's with one, else :attr:`scale`."""
        return self.scale if self.reference is None else self.reference.scale


TUNE_REFERENCE = ReferenceSettings(spp=16, seeds=2, mesh_factor=1.0, scale=0.25)  # a tune's default ground truth


@dataclass(frozen=True)
class TuneJob:
    """``trials`` trials over ``space`` with ``sampler`` (:data:`tuning.search.SAMPLERS`), each a sequence of
    ``frames`` frames × ``runs`` runs scored after ``warmup`` frames against the ground truth under ``reference``,
    run on ``scheduler`` (a Dask scheduler, 'local', or None) or in ``processes`` local processes; the
    recommendation within ``budget_ms`` per frame, the lowest error of ``objective``
    (:data:`tuning.objective.OBJECTIVES`: the relMSE against the modelled reference, or against the full one)."""

    budget_ms: float
    trials: int = 24
    space: SearchSpace = DEFAULT_SPACE
    frames: int = 12
    warmup: int = 4
    runs: int = 2
    reference: ReferenceSettings = TUNE_REFERENCE
    scheduler: str | None = None
    processes: int = 0
    sampler: str = "nsga2"
    objective: str = "modelled"

    def __post_init__(self):
        if self.sampler not in SAMPLERS:
            raise ClaybenchError(f"TuneJob.sampler: must be one of {', '.join(SAMPLERS)}, not {self.sampler!r}")
        if self.objective not in OBJECTIVES:
            raise ClaybenchError(
                f"TuneJob.objective (--objective): must be one of {', '.join(OBJECTIVES)}, not {self.objective!r}"
            )
        if not 0 <= self.warmup < self.frames:
            raise ClaybenchError(f"TuneJob.warmup: {self.warmup} leaves none of the {self.frames} frames to score")


def frame_settings(path: Path | None = None, flags: dict | None = None, assignments=()) -> FrameSettings:
    """A command's frame settings, later sources over earlier ones: the defaults, the settings file at ``path``
    (``recommended.json`` of a tune), the ``flags`` given (a field's name → value; a flag given at its default value
    still counts), each ``--set NAME=VALUE`` of ``assignments``."""
    base = FrameSettings() if path is None else FrameSettings.read(path)
    return base.replace(**(flags or {})).assigned(list(assignments))
